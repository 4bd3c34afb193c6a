"""The problems/ library: file format, error messages, the analytic suite on every backend,
``graspopt solve`` exit codes and the sampled suites."""

from __future__ import annotations

import argparse
import json
import math
import random
import re
from pathlib import Path

import numpy as np
import pytest

import graspopt as go
from graspopt import problemfile as pf

ROOT = Path(__file__).resolve().parents[1]
ANALYTIC = sorted((ROOT / "problems" / "analytic").glob("*.toml"))
SAMPLED_CLASSES = ("soft2", "soft3", "soft4", "point3", "point4", "point5", "point6", "point7", "point8",
                   "frictionless7", "frictionless8", "mixed")
EXACT_BACKENDS = go.available_backends(conic_only=True)

KNOWN_SOLVER_ERRORS: set = set()  # min_friction(wrench=...) failures reported here were fixed

GOOD = """\
format = "graspopt.problem/1"
name = "ring"
wrench = [0.0, 0.0, -1.962, 0.0, 0.0, 0.0]

[contact_defaults]
mu = 0.5

[[contacts]]
position = [0.05, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]

[[contacts]]
position = [-0.025, 0.04330127018922193, 0.0]
normal = [-0.5, 0.8660254037844386, 0.0]

[[contacts]]
position = [-0.025, -0.04330127018922193, 0.0]
normal = [-0.5, -0.8660254037844386, 0.0]
model = "point"

[[analysis]]
kind = "force_closure"
expect.is_force_closure = { value = true, source = "closed form", derivation = "normal squeeze, rank 6" }
expect.margin = { value = 1.0, rtol = 1e-6, source = "closed form", derivation = "f_n = 1/3 each" }

[[analysis]]
kind = "wrench_resistance"
direction = [0, 0, -1, 0, 0, 0]
expect.resistance = { value = 0.5, source = "closed form", derivation = "mu * sum f_n" }
"""


def line_of(text: str, needle: str, nth: int = 1) -> int:
    """1-based line of the nth line containing ``needle``."""
    hits = [k for k, ln in enumerate(text.splitlines(), 1) if needle in ln]
    return hits[nth - 1]


def _write(tmp_path, text, name="p.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# =========================================================================== round trip
@pytest.mark.parametrize("path", ANALYTIC, ids=[p.stem for p in ANALYTIC])
def test_analytic_files_round_trip(path, tmp_path):
    p1 = pf.load_problem(path)
    out = pf.dump_problem(p1, tmp_path / "again.toml")
    p2 = pf.load_problem(out)
    assert p1 == p2
    assert pf.dumps_problem(p2) == pf.dumps_problem(p1)  # dumping is stable


def test_round_trip_every_feature(tmp_path):
    """Planar and spatial, all models, limits, a Jacobian, pyramids, labels, odd strings, inf, every source."""
    exps = (pf.Expectation("is_force_closure", False, None, None, "literature",
                           citation='A. Author, "Quotes \\ and\ttabs", 1999, Table 2'),
            pf.Expectation("margin", -0.125, 0.0, 1e-12, "reference solve", solver="clarabel, high accuracy",
                           note="multi\nline 'note' with ''' inside"),
            pf.Expectation("rank", 6, None, None, "closed form", derivation="ünïcode — derivation\nline 2\n"))
    analyses = (pf.AnalysisSpec("force_closure", label="a label", cones=("inner", 8), tol=1e-7, expect=exps),
                pf.AnalysisSpec("min_friction", with_wrench=True, cones=("outer", 5), expect=(
                    pf.Expectation("mu_star", math.inf, 1e-6, 1e-9, "closed form", derivation="rank 5"),)),
                pf.AnalysisSpec("distribute_forces", objective="max_margin", expect=(
                    pf.Expectation("feasible", True, None, None, "closed form", derivation="d"),
                    pf.Expectation("objective_value", 1.5e-300, 1e-3, 0.0, "closed form", derivation="d"))),
                pf.AnalysisSpec("wrench_resistance", direction=(0.0, 0.0, 1.0, 1e-30, -2.5, 3.0)))
    g = go.Grasp.from_arrays([[0.1, 0.2, 0.3], [-1e-3, 2e5, 3.3333333333333335], [0.5, -0.5, 0.0]],
                             [[0.3, -0.4, 1.2], [1, 2, 3], [0, 0, -1]], mu=[0.25, 0.0, 1e-8],
                             model=["soft", "frictionless", "point"], torsion=[0.004, 0.0, 0.0],
                             reference=[0.1, -0.2, 0.3])
    prob = pf.Problem(grasp=g, analyses=analyses, name='odd "name"', description="line 1\nline 2'",
                      wrench=(1.0, -2.0, 3.0, 0.0, 0.0, 1e-3), max_normal_force=(10.0, 20.0, 30.5),
                      hand_jacobian=tuple(tuple(float(i * 3 + j) for j in range(3)) for i in range(9)),
                      joint_torque_limits=(1.0, 2.0, 3.0))
    path = pf.dump_problem(prob, tmp_path / "all.toml", header="a header\n  with indentation")
    text = Path(path).read_text()
    assert text.startswith("# a header\n#   with indentation\n")
    back = pf.load_problem(path)
    assert back == prob
    assert back.path == str(path)
    # planar, scalar limit
    pg = go.planar.grasp([[0.0625, 0.0], [-0.0625, 0.03125]], [[1, 0], [-1, 0]], mu=0.3)
    pp = pf.Problem(grasp=pg, analyses=(pf.AnalysisSpec("min_friction"),), name="planar", wrench=(0.0, -1.0, 0.0),
                    max_normal_force=4.0)
    assert pf.loads_problem(pf.dumps_problem(pp)) == pp


def test_problems_differ_when_a_field_differs():
    p = pf.loads_problem(GOOD, "good.toml")
    assert p == pf.loads_problem(GOOD, "elsewhere.toml")  # the path is not compared
    assert p != pf.loads_problem(GOOD.replace("mu = 0.5", "mu = 0.6"))
    assert p != pf.loads_problem(GOOD.replace('value = 0.5, source', 'value = 0.25, source'))
    assert p != pf.loads_problem(GOOD.replace('name = "ring"', 'name = "ring2"'))


def test_format_md_example_loads_and_passes():
    text = (ROOT / "graspopt" / "data" / "problem_format.md").read_text()
    example = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    prob = pf.loads_problem(example, "FORMAT.md")
    assert len(prob.grasp.points) == 3 and prob.max_normal_force == 20.0
    outcomes = pf.run_problem(prob)
    assert [o.kind for o in outcomes] == ["force_closure", "min_friction", "distribute_forces", "wrench_resistance"]
    assert all(o.passed for o in outcomes)
    assert outcomes[3].values["resistance"] > 0


def test_defaults_are_applied():
    p = pf.loads_problem(GOOD)
    assert p.grasp.mu.tolist() == [0.5, 0.5, 0.5] and p.grasp.models == ("point",) * 3
    assert p.analyses[0].cones == ("exact", 0) and p.analyses[0].tol is None
    margin = p.analyses[0].expect[1]
    assert (margin.rtol, margin.atol) == (1e-6, pf.DEFAULT_ATOL)
    np.testing.assert_allclose(p.grasp.reference, p.grasp.points.mean(axis=0))  # centroid by default


# =========================================================================== bad files
def _error(tmp_path, text, name="bad.toml") -> pf.ProblemFileError:
    path = _write(tmp_path, text, name)
    with pytest.raises(pf.ProblemFileError) as info:
        pf.load_problem(path)
    err = info.value
    assert isinstance(err, go.GraspInputError) and isinstance(err, ValueError)
    assert str(err).startswith(f"{path}:{err.line}: {err.field}: ")
    return err


def test_syntax_error_names_file_line_and_key(tmp_path):
    text = GOOD.replace("mu = 0.5", "mu = 0.5.3")
    err = _error(tmp_path, text)
    assert err.line == line_of(text, "mu = 0.5.3")
    assert err.field == "mu"
    assert "TOML syntax error" in str(err)


def test_syntax_error_unterminated_string(tmp_path):
    text = GOOD + '\n[[analysis]]\nkind = "force_closure\n'
    err = _error(tmp_path, text)
    assert err.line == line_of(text, 'kind = "force_closure', 1 + GOOD.count('kind = "force_closure"'))
    assert err.field == "kind"


def test_unknown_field(tmp_path):
    text = GOOD.replace('model = "point"', 'model = "point"\nfriction = 0.3')
    err = _error(tmp_path, text)
    assert (err.line, err.field) == (line_of(text, "friction = 0.3"), "contacts[2].friction")
    assert "unknown field 'friction'" in str(err) and "allowed here" in str(err)


def test_unknown_top_level_field_suggests_a_name(tmp_path):
    text = GOOD.replace('name = "ring"', 'name = "ring"\nwrenche = [0, 0, 0, 0, 0, 0]')
    err = _error(tmp_path, text)
    assert (err.line, err.field) == (line_of(text, "wrenche"), "wrenche")
    assert "did you mean 'wrench'" in str(err)


def test_wrong_type(tmp_path):
    text = GOOD.replace("normal = [-0.5, 0.8660254037844386, 0.0]", 'normal = [-0.5, "up", 0.0]')
    err = _error(tmp_path, text)
    assert (err.line, err.field) == (line_of(text, '"up"'), "contacts[1].normal[1]")
    assert "expected a number, got string 'up'" in str(err)


def test_wrong_type_in_inline_expectation(tmp_path):
    text = GOOD.replace("value = 1.0, rtol", 'value = "one", rtol')
    err = _error(tmp_path, text)
    assert (err.line, err.field) == (line_of(text, '"one"'), "analysis[0].expect.margin.value")


def test_missing_contacts(tmp_path):
    head, rest = GOOD.split("[[contacts]]", 1)
    text = head + "[[analysis]]" + rest.split("[[analysis]]", 1)[1]
    err = _error(tmp_path, text)
    assert (err.line, err.field) == (1, "contacts")
    assert "missing required field" in str(err)


def test_missing_normal_points_at_its_table(tmp_path):
    text = GOOD.replace("normal = [1.0, 0.0, 0.0]\n", "")
    err = _error(tmp_path, text)
    assert (err.line, err.field) == (line_of(text, "[[contacts]]"), "contacts[0].normal")


def test_bad_model(tmp_path):
    text = GOOD.replace('model = "point"', 'model = "hard"')
    err = _error(tmp_path, text)
    assert (err.line, err.field) == (line_of(text, 'model = "hard"'), "contacts[2].model")
    assert "'frictionless', 'point', 'soft'" in str(err)


@pytest.mark.parametrize("old, new, needle, field, words", [
    ("mu = 0.5", "mu = -0.5", "mu = -0.5", "contact_defaults.mu", "must be >= 0"),
    ('model = "point"', 'model = "soft"', ("[[contacts]]", 3), "contacts[2].torsion", "torsion > 0"),
    ("position = [-0.025, -0.04330127018922193, 0.0]", "position = [0.05, 0.0, 0.0]",
     ("position = [0.05, 0.0, 0.0]", 2), "contacts[2].position", "coincides with contacts[0].position"),
    ("position = [-0.025, 0.04330127018922193, 0.0]", "position = [-0.025, 0.04330127018922193]",
     "position = [-0.025, 0.04330127018922193]", "contacts[1].position", "expected 3 numbers"),
    ('direction = [0, 0, -1, 0, 0, 0]', 'direction = [0, 0, -1]', "direction = [0, 0, -1]",
     "analysis[1].direction", "expected 6 numbers"),
    ('derivation = "mu * sum f_n"', 'citation = "x"', 'citation = "x"', "analysis[1].expect.resistance.derivation",
     "required"),
    ("expect.resistance", "expect.resistence", "expect.resistence", "analysis[1].expect.resistence",
     "did you mean 'resistance'"),
    ('kind = "wrench_resistance"', 'kind = "wrench_resistance"\ncones = ["inner", 2]', 'cones = ["inner", 2]',
     "analysis[1].cones", "k >= 3"),
    ('value = true, source', 'value = true, rtol = 0.1, source', "rtol = 0.1",
     "analysis[0].expect.is_force_closure.rtol", "tolerance does not apply"),
    ('kind = "wrench_resistance"', 'kind = "distribute_forces"\nobjective = "max_margin"', 'objective = "max_margin"',
     "analysis[1].objective", "max_normal_force"),
])
def test_field_errors(tmp_path, old, new, needle, field, words):
    text = GOOD.replace(old, new, 1)
    if "distribute_forces" in new:
        text = text.replace("direction = [0, 0, -1, 0, 0, 0]\n", "").replace(
            'expect.resistance = { value = 0.5, source = "closed form", derivation = "mu * sum f_n" }\n', "")
    err = _error(tmp_path, text)
    assert err.field == field
    assert err.line == (line_of(text, *needle) if isinstance(needle, tuple) else line_of(text, needle))
    assert words in str(err)


def test_missing_file_and_directory_errors(tmp_path):
    with pytest.raises(pf.ProblemFileError, match="no such problem file"):
        pf.load_problem(tmp_path / "nope.toml")
    with pytest.raises(pf.ProblemFileError, match="no \\*.toml"):
        pf.expand_paths([str(tmp_path)])


# =========================================================================== analytic suite, every backend
def _analytic_cases():
    return [pytest.param(p, b, id=f"{p.stem}-{b}") for p in ANALYTIC for b in EXACT_BACKENDS]


@pytest.mark.slow
@pytest.mark.parametrize("path, backend", _analytic_cases())
def test_analytic_problem_passes(path, backend):
    prob = pf.load_problem(path)
    assert all(e.source == "closed form" and e.derivation for a in prob.analyses for e in a.expect)
    outcomes = pf.run_problem(prob, backend=backend)
    errors = [o for o in outcomes if o.error is not None]
    if errors and prob.name in KNOWN_SOLVER_ERRORS and all(o.error.startswith("SolverError") for o in errors):
        assert all(o.passed for o in outcomes if o.error is None)
        pytest.xfail(f"known graspopt bug (min_friction with a wrench): {errors[0].error[:120]}")
    bad = [(o.kind, o.index, o.error, [(c.quantity, c.got, c.expected) for c in o.checks if not c.passed])
           for o in outcomes if not o.passed]
    assert not bad, bad


def test_analytic_suite_size_and_coverage():
    probs = [pf.load_problem(p) for p in ANALYTIC]
    assert len(probs) >= 30
    models = {m for p in probs for m in p.grasp.models}
    assert models == {"frictionless", "point", "soft", "elliptic"}
    assert {p.grasp.dim for p in probs} == {2, 3}
    kinds = {a.kind for p in probs for a in p.analyses}
    assert kinds == set(pf.KINDS)
    exps = [(a, e) for p in probs for a in p.analyses for e in a.expect]
    assert any(e.quantity == "on_boundary" and e.value for _, e in exps)
    assert any(e.quantity == "mu_star" and e.value == math.inf for _, e in exps)
    assert any(a.cones[0] != "exact" for a, _ in exps)


def test_make_analytic_is_up_to_date():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, str(ROOT / "problems" / "analytic" / "make_analytic.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


LITERATURE = sorted((ROOT / "problems" / "literature").glob("*.toml"))


def test_literature_suite_documented():
    readme = (ROOT / "problems" / "literature" / "README.md").read_text()
    assert "citation" in readme
    if not LITERATURE:
        assert "no published example could be verified" in readme


@pytest.mark.parametrize("path", LITERATURE, ids=[p.stem for p in LITERATURE])
def test_literature_problem_passes(path):  # pragma: no cover - the suite is empty for now
    prob = pf.load_problem(path)
    assert all(e.source == "literature" and e.citation for a in prob.analyses for e in a.expect)
    assert all(o.passed for o in pf.run_problem(prob))


# =========================================================================== graspopt solve
def _solve(argv) -> int:
    """Parse like the graspopt command does and return its exit status (2 for bad input)."""
    parser = argparse.ArgumentParser(prog="graspopt")
    pf.add_solve_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["solve", *map(str, argv)])
    try:
        return int(args.func(args))
    except ValueError as exc:
        print(f"graspopt: error: {exc}")
        return 2


def test_solve_exit_zero_when_all_met(tmp_path, capsys):
    good = _write(tmp_path, GOOD, "good.toml")
    out = tmp_path / "res.json"
    assert _solve([good, ROOT / "problems" / "analytic" / "point_ring3_tilt03.toml", "--out", out]) == 0
    text = capsys.readouterr().out
    for col in ("file", "analysis", "value", "expected", "pass"):
        assert col in text.splitlines()[0]
    assert "FAIL" not in text and "0 not met" in text
    data = json.loads(out.read_text())
    assert data["summary"]["not_met"] == 0 and data["summary"]["met"] == data["summary"]["expectations"] == 6
    assert {r["quantity"] for r in data["results"]} >= {"is_force_closure", "margin", "resistance", "mu_star"}
    assert all(r["pass"] for r in data["results"])


def test_solve_exit_nonzero_when_an_expectation_fails(tmp_path, capsys):
    bad = _write(tmp_path, GOOD.replace("value = 0.5, source", "value = 0.6, source"), "wrong.toml")
    good = _write(tmp_path, GOOD, "good.toml")
    out = tmp_path / "res.json"
    assert _solve([good, bad, "--out", out]) == 1
    text = capsys.readouterr().out
    assert "FAIL" in text and "1 not met" in text
    failed = [r for r in json.loads(out.read_text())["results"] if r["pass"] is False]
    assert [(Path(r["file"]).name, r["quantity"], r["expected"]) for r in failed] == [("wrong.toml", "resistance",
                                                                                        0.6)]


def test_solve_exit_nonzero_on_solver_error(tmp_path, monkeypatch):
    def boom(*a, **k):
        raise go.SolverError("no verified answer", status="numerical_error", backend="clarabel")

    monkeypatch.setattr("graspopt.analysis.distribution.wrench_resistance", boom)
    good = _write(tmp_path, GOOD, "good.toml")
    assert _solve([good]) == 1
    outcomes = pf.run_problem(pf.load_problem(good))
    assert outcomes[1].error.startswith("SolverError") and not outcomes[1].passed and outcomes[0].passed


def test_solve_malformed_file_is_exit_two_and_runs_nothing(tmp_path, capsys):
    good = _write(tmp_path, GOOD, "good.toml")
    broken = _write(tmp_path, GOOD.replace('model = "point"', 'model = "hard"'), "broken.toml")
    assert _solve([good, broken]) == 2
    out = capsys.readouterr().out
    assert f"{broken}:" in out and "contacts[2].model" in out and "pass" not in out


def test_solve_directory_and_unknown_backend(tmp_path):
    _write(tmp_path, GOOD, "a.toml")
    _write(tmp_path, GOOD, "b.toml")
    assert _solve([tmp_path]) == 0
    assert _solve([tmp_path, "--backend", "no-such-solver"]) == 2


def test_solve_through_the_graspopt_command_when_wired(tmp_path):
    from graspopt import cli

    if "add_solve_parser" not in Path(cli.__file__).read_text():
        pytest.skip("graspopt.cli does not register the solve sub-command yet")
    good = _write(tmp_path, GOOD, "good.toml")
    bad = _write(tmp_path, GOOD.replace("value = 0.5, source", "value = 0.6, source"), "wrong.toml")
    assert cli.main(["solve", str(good)]) == 0
    assert cli.main(["solve", str(good), str(bad)]) == 1
    assert cli.main(["solve", str(_write(tmp_path, "contacts = 3", "x.toml"))]) == 2


# =========================================================================== sampled suites
@pytest.mark.parametrize("cls", SAMPLED_CLASSES)
def test_sampled_class_loads(cls):
    path = ROOT / "problems" / "sampled" / f"{cls}.jsonl"
    probs = pf.load_sampled(cls)
    assert len(probs) >= 1000
    assert pf.load_sampled(path)[0].id == probs[0].id
    ids = [p.id for p in probs]
    assert len(set(ids)) == len(ids)
    first = json.loads(path.open().readline())
    assert tuple(first) == pf.SAMPLED_SCHEMA_KEYS  # the schema the benchmark reads, in order
    assert tuple(first["reference_values"]) == pf.REFERENCE_KEYS
    verdicts = {p.reference_values["is_force_closure"] for p in probs}
    assert verdicts == {True, False}
    for p in probs[:50]:
        g = p.grasp()
        assert g.m == len(p.points) and g.dim == 3
        assert p.reference.shape == (3,) and p.wrench.shape == (6,)


def test_sampled_suite_is_compact():
    folder = ROOT / "problems" / "sampled"
    total = sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())
    assert total < 20e6, total


def _agrees(p: pf.SampledProblem) -> list:
    """Disagreements of a fresh default solve with the stored reference values."""
    ref = p.reference_values
    g = p.grasp()
    out = []
    fc = go.force_closure(g)
    if abs(ref["margin"]) >= 1e-5 and fc.is_force_closure != ref["is_force_closure"]:
        out.append(("is_force_closure", fc.is_force_closure, ref["is_force_closure"]))
    if not (fc.margin == ref["margin"] or abs(fc.margin - ref["margin"]) <= 1e-6 + 1e-6 * abs(ref["margin"])):
        out.append(("margin", fc.margin, ref["margin"]))
    mf = go.min_friction(g)
    want = ref["mu_star"]
    if math.isinf(want) or math.isinf(mf.mu):
        ok = mf.mu == want
    else:
        # the answer is a certified bracket [lower, mu]: the reference must lie in it
        slack = 1e-5 * want + 1e-8
        ok = mf.lower - slack <= want <= mf.mu + slack
    if not ok:
        out.append(("mu_star", mf.mu, want))
    d = go.distribute_forces(g, p.wrench, objective="min_total_normal")
    want = ref["min_total_normal"]
    if (want is None) == d.feasible or (want is not None and abs(d.objective_value - want) > 1e-6 * abs(want) + 1e-9):
        out.append(("min_total_normal", d.objective_value if d.feasible else None, want))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("cls", SAMPLED_CLASSES)
def test_sampled_subset_matches_reference_values(cls):
    probs = pf.load_sampled(cls)
    subset = random.Random(f"test_problems/{cls}").sample(probs, 20)
    bad = {}
    for p in subset:
        try:
            diff = _agrees(p)
        except go.SolverError as exc:
            diff = [("SolverError", str(exc)[:100], None)]
        if diff:
            bad[p.id] = diff
    assert not bad, bad
