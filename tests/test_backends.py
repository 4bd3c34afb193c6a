"""Conformance of every available backend with Clarabel.

Each backend solves hand-built programs (LP, SOCP, QP, QP with a cone,
primal infeasible LP and SOCP, unbounded LP and SOCP) and force-closure
programs of real grasps; its status and objective must match Clarabel's,
and its answer is checked in numpy here, independently of the backends'
own checks: ``s = b - A x`` in ``K``, ``P x + q + A'z = 0`` with ``z`` in
``K*`` (Clarabel's sign convention), complementarity, and Farkas / ray
certificates for infeasible and unbounded programs.  LP/QP-only backends
are skipped on programs with second-order cones.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import graspopt as go
from graspopt import backends
from graspopt.backends import clarabel_
from graspopt.cones import build_layout
from graspopt.errors import GraspInputError
from graspopt.analysis.common import rank_info
from graspopt.formulations import force_closure_program
from graspopt.program import Status, build_program

BACKENDS = go.available_backends()
CONIC = go.available_backends(conic_only=True)


def fc_program(layout, nu=None):
    """The force-closure margin program of ``layout`` (kernel coordinates)."""
    return force_closure_program(layout, rank_info(layout).kernel, nu).program


def tol_for(name: str) -> float:
    """Agreement tolerance with Clarabel (objective, margins)."""
    return 1e-3 if backends.info(name).first_order else 1e-6


def check_tol_for(name: str, program=None) -> float:
    """Tolerance of the numpy feasibility / KKT checks."""
    info = backends.info(name)
    # ECOS has no quadratic objective: the epigraph cone ``t >= x'Px`` (direct, and the
    # reformulations of cvxpy and qpsolvers) gives x and the duals only to ~sqrt(tolerance)
    if program is not None and program.P_diag is not None and not info.qp_duals_accurate:
        return 1e-3
    return 1e-4 if info.first_order else 1e-6


# ---------------------------------------------------------------- programs

def _program(key: str, A: np.ndarray, b, q, cones, P_diag=None):
    A = np.asarray(A, dtype=float)
    rows, cols = np.nonzero(A)
    return build_program(("test_backends", key), rows, cols, A[rows, cols], A.shape,
                         np.asarray(b, dtype=float), np.asarray(q, dtype=float), tuple(cones),
                         None if P_diag is None else np.asarray(P_diag, dtype=float), name=key)


def hand_programs() -> dict:
    """Small programs with known answers (objective in the comment)."""
    progs = {}
    # LP: min -x1 - 2x2 - 3x3, sum x = 1, x >= 0, x3 <= 0.4  -> -2.4
    progs["lp"] = _program("lp", [[1, 1, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1], [0, 0, 1]],
                           [1, 0, 0, 0, 0.4], [-1, -2, -3], (("zero", 1), ("nonneg", 4)))
    # SOCP: min x1 + x2 + 0.5 x4, x3 = 1, x1 >= -0.5, x4 >= 0, ||(x1, x2)|| <= x3, ||(x1, x2, x4)|| <= 2
    #   -> -0.5 - sqrt(0.75)
    progs["socp"] = _program("socp", [[0, 0, 1, 0],
                                      [-1, 0, 0, 0], [0, 0, 0, -1],
                                      [0, 0, -1, 0], [-1, 0, 0, 0], [0, -1, 0, 0],
                                      [0, 0, 0, 0], [-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, -1]],
                             [1, 0.5, 0, 0, 0, 0, 2, 0, 0, 0], [1, 1, 0, 0.5],
                             (("zero", 1), ("nonneg", 2), ("soc", 3), ("soc", 4)))
    # QP: min x1^2 + x2^2/2 - 2x1 - 3x2 + x3, sum x = 2, x >= 0  -> x = (1/3, 5/3, 0), -25/6
    progs["qp"] = _program("qp", [[1, 1, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]], [2, 0, 0, 0],
                           [-2, -3, 1], (("zero", 1), ("nonneg", 3)), P_diag=[2, 1, 0])
    # QP + SOC: min |x|^2/2 - 2x1 - 2x2, x3 = 0.5, ||(x1, x2)|| <= 1  -> 0.625 - 2 sqrt(2)
    progs["qp_soc"] = _program("qp_soc", [[0, 0, 1], [0, 0, 0], [-1, 0, 0], [0, -1, 0]], [0.5, 1, 0, 0],
                               [-2, -2, 0], (("zero", 1), ("soc", 3)), P_diag=[1, 1, 1])
    # infeasible LP: x1 + x2 = 1, x1 <= 0.2, x2 <= 0.3
    progs["lp_infeasible"] = _program("lp_inf", [[1, 1], [1, 0], [0, 1]], [1, 0.2, 0.3], [1, 1],
                                      (("zero", 1), ("nonneg", 2)))
    # infeasible SOCP: x3 = 1, x1 >= 2, ||(x1, x2)|| <= x3
    progs["socp_infeasible"] = _program("socp_inf", [[0, 0, 1], [-1, 0, 0], [0, 0, -1], [-1, 0, 0], [0, -1, 0]],
                                        [1, -2, 0, 0, 0], [1, 0, 0], (("zero", 1), ("nonneg", 1), ("soc", 3)))
    # unbounded LP: min -x1, x1 = x2, x2 >= 0
    progs["lp_unbounded"] = _program("lp_unb", [[1, -1], [0, -1]], [0, 0], [-1, 0], (("zero", 1), ("nonneg", 1)))
    # unbounded SOCP: min -x1, ||(x1, x3)|| <= x2, x3 = 0
    progs["socp_unbounded"] = _program("socp_unb", [[0, 0, 1], [0, -1, 0], [-1, 0, 0], [0, 0, -1]], [0, 0, 0, 0],
                                       [-1, 0, 0], (("zero", 1), ("soc", 3)))
    return progs


def _sphere_grasp(seed: int) -> go.Grasp:
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(4, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    return go.Grasp.from_arrays(pts, pts + 0.3 * rng.normal(size=(4, 3)), mu=0.5)


def grasps() -> dict:
    """Real grasps: force closure, not force closure, infeasible margin program, rank deficient, soft, planar."""
    ang = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
    ring = np.c_[np.cos(ang), np.sin(ang), np.zeros(3)]
    ang2 = np.array([0.3, 2.2, 4.0])
    planar = np.c_[np.cos(ang2), np.sin(ang2)]
    return {
        # normals normalised once, as the grasp stored them before unit normals were kept bit for bit:
        # cvxpy:CLARABEL's KKT residual on this program is ~3e-5 (above the 1e-6 check) for most
        # 1-ulp variants of these normals, so the bits are pinned
        "ring3": go.Grasp.from_arrays(ring, ring / np.linalg.norm(ring, axis=1, keepdims=True), mu=0.5),
        "same_side3": go.Grasp.from_arrays(ring, np.tile([0.0, 0.0, 1.0], (3, 1)), mu=0.5),
        "sphere4_fc": _sphere_grasp(0),
        "sphere4_nfc": _sphere_grasp(1),
        "sphere4_nfc2": _sphere_grasp(6),
        "antipodal2": go.Grasp.from_arrays([[1.0, 0, 0], [-1.0, 0, 0]], [[1.0, 0, 0], [-1.0, 0, 0]], mu=0.5),
        "soft2": go.Grasp.from_arrays([[1.0, 0, 0], [-1.0, 0, 0]], [[1.0, 0, 0], [-1.0, 0, 0]], mu=0.5,
                                      model="soft", torsion=0.01),
        "planar3": go.Grasp.from_arrays(planar, planar, mu=0.3),
    }


def all_programs() -> dict:
    progs = hand_programs()
    for gname, g in grasps().items():
        progs[f"fc_exact_{gname}"] = fc_program(build_layout(g, "exact"))
        progs[f"fc_inner8_{gname}"] = fc_program(build_layout(g, ("inner", 8)))
    return progs


PROGRAMS = all_programs()
GRASPS = grasps()
_REF: dict = {}


def reference(pname: str):
    if pname not in _REF:
        _REF[pname] = clarabel_.solve(PROGRAMS[pname])
    return _REF[pname]


def has_soc(program) -> bool:
    return any(k == "soc" for k, _ in program.cones)


# ---------------------------------------------------------------- numpy checks

def cone_gap(program, v: np.ndarray, *, dual: bool) -> float:
    """Largest violation of ``v in K`` (or ``K*``), block by block."""
    worst, i = 0.0, 0
    for kind, d in program.cones:
        blk = v[i:i + d]
        if kind == "zero":
            worst = max(worst, 0.0 if dual else float(np.abs(blk).max()))
        elif kind == "nonneg":
            worst = max(worst, float(np.maximum(-blk, 0).max()))
        else:
            worst = max(worst, float(np.linalg.norm(blk[1:]) - blk[0]))
        i += d
    return worst


def check_solution(program, sol, tol: float) -> None:
    A, b, q = program.dense_A(), program.b, program.q
    P = np.zeros(program.n) if program.P_diag is None else program.P_diag
    x, z = sol.x, sol.z
    assert np.isfinite(x).all() and np.isfinite(z).all()
    s = b - A @ x
    scale = 1 + max(np.abs(b).max(), np.abs(q).max(), np.abs(x).max(), np.abs(z).max())
    # Clarabel returns its own slack; the other backends return b - A x
    assert np.abs(sol.s - s).max() <= tol * scale
    assert cone_gap(program, s, dual=False) <= tol * scale, "x is not primal feasible"
    assert np.abs(P * x + q + A.T @ z).max() <= tol * scale, "P x + q + A'z != 0 (dual sign convention)"
    assert cone_gap(program, z, dual=True) <= tol * scale, "z is not in K*"
    assert abs(s @ z) <= 10 * tol * scale, "complementarity s'z = 0 fails"
    assert sol.objective == pytest.approx(0.5 * P @ (x * x) + q @ x, rel=1e-9, abs=1e-9)


def check_farkas(program, z: np.ndarray, tol: float) -> None:
    assert np.isfinite(z).all()
    bz = program.b @ z
    assert bz < 0, "b'z must be negative"
    z = z / -bz
    A = program.dense_A()
    assert np.abs(A.T @ z).max() <= tol * max(1, np.abs(A).max()), "A'z != 0"
    assert cone_gap(program, z, dual=True) <= tol, "certificate not in K*"


def check_ray(program, x: np.ndarray, tol: float) -> None:
    assert np.isfinite(x).all()
    qx = program.q @ x
    assert qx < 0, "q'x must be negative"
    x = x / -qx
    A = program.dense_A()
    if program.P_diag is not None:
        assert np.abs(program.P_diag * x).max() <= tol
    assert cone_gap(program, -(A @ x), dual=False) <= tol * max(1, np.abs(A).max()), "-A x not in K"


def _base(status: str) -> str:
    return status[len("almost_"):] if status.startswith("almost_") else status


# ---------------------------------------------------------------- tests

def test_registry_lists_every_installed_backend_family():
    from graspopt._optional import available

    assert "clarabel" in BACKENDS   # a core dependency
    for name, module in (("qoco", "qoco"), ("ecos", "ecos"), ("scs", "scs"), ("highs", "highspy")):
        assert (name in BACKENDS) == available(module), name
    assert any(n.startswith("cvxpy:") for n in BACKENDS) == available("cvxpy")
    assert any(n.startswith("qpsolvers:") for n in BACKENDS) == available("qpsolvers")
    assert set(CONIC) == {n for n in BACKENDS if backends.supports_soc(n)}


@pytest.mark.parametrize("pname", list(hand_programs()))
def test_reference_answers(pname):
    """Clarabel itself on the hand-built programs (known optima)."""
    known = {"lp": -2.4, "socp": -0.5 - np.sqrt(0.75), "qp": -25 / 6, "qp_soc": 0.625 - 2 * np.sqrt(2)}
    sol = reference(pname)
    if pname in known:
        assert sol.status == "solved" and sol.objective == pytest.approx(known[pname], abs=1e-7)
    elif "infeasible" in pname:
        assert sol.status == "primal_infeasible"
    else:
        assert sol.status == "dual_infeasible"


@pytest.mark.parametrize("pname", list(PROGRAMS))
@pytest.mark.parametrize("name", BACKENDS)
def test_conformance(name, pname):
    program = PROGRAMS[pname]
    _, solve = backends.get(name)
    sol = solve(program)
    assert sol.backend == name
    assert sol.x.shape == (program.n,) and sol.z.shape == (program.n_rows,) and sol.s.shape == (program.n_rows,)
    if has_soc(program) and not backends.supports_soc(name):
        assert sol.status == "unsupported"
        pytest.skip(f"{name} takes no second-order cones")
    ref = reference(pname)
    tol = tol_for(name)
    assert _base(sol.status) == _base(ref.status), f"{name}: {sol.status} ({sol.raw_status}) vs {ref.status}"
    if ref.status == "solved":
        assert sol.objective == pytest.approx(ref.objective, rel=tol, abs=tol)
        check_solution(program, sol, check_tol_for(name, program))
    elif ref.status == "primal_infeasible":
        check_farkas(program, sol.z, check_tol_for(name))
        assert np.isnan(sol.objective)
    else:
        check_ray(program, sol.x, check_tol_for(name))
        assert np.isnan(sol.objective)
    assert sol.iterations >= 0 and sol.solve_time >= 0


@pytest.mark.parametrize("accuracy", ["low", "high"])
@pytest.mark.parametrize("name", BACKENDS)
def test_accuracy_levels(name, accuracy):
    pname = "socp" if backends.supports_soc(name) else "lp"
    program = PROGRAMS[pname]
    sol = backends.solve(program, name, accuracy=accuracy, max_iter=100, time_limit=2.0)
    assert sol.status in ("solved", "almost_solved"), sol.raw_status
    tol = 1e-3 if accuracy == "low" else tol_for(name)
    assert sol.objective == pytest.approx(reference(pname).objective, rel=tol, abs=tol)


@pytest.mark.parametrize("accuracy", ["extreme", "medium", None])
@pytest.mark.parametrize("name", BACKENDS)
def test_bad_accuracy_is_an_input_error(name, accuracy):
    """Every backend, the default one included, checks ``accuracy`` through its declaration."""
    with pytest.raises(GraspInputError, match="^accuracy: expected one of"):
        backends.solve(PROGRAMS["lp"], name, accuracy=accuracy)


@pytest.mark.parametrize("name", BACKENDS)
def test_backends_declare_themselves(name):
    """The registry answers from each module's BackendInfo; statuses are Status members."""
    info = backends.info(name)
    assert info.name == name
    assert info.cones >= {"zero", "nonneg"} and info.cones <= {"zero", "nonneg", "soc"}
    assert backends.supports_soc(name) == ("soc" in info.cones) == (name in CONIC)
    assert set(info.tolerances) == set(info.certificate_tolerances) == {"default", "high", "low"}
    assert info.tolerance("high") < info.tolerance("default") < info.tolerance("low")
    assert info.first_order == (info.tolerance("default") > 1e-8)
    for pname in ("lp", "lp_infeasible", "socp"):
        sol = backends.solve(PROGRAMS[pname], name)
        assert isinstance(sol.status, Status)
        assert sol.status == str(sol.status) and f"{sol.status}" == sol.status.value


def test_first_order_backends_get_loose_boundary_tolerances():
    from graspopt.analysis.common import default_tol

    for name in BACKENDS:
        assert default_tol(name) == (1e-4 if backends.info(name).first_order else 1e-6)
    assert backends.info("clarabel").first_order is False
    if "scs" in BACKENDS:
        assert backends.info("scs").first_order is True


def test_clarabel_updates_numbers_changed_in_place():
    """A cached Clarabel solver is updated by value: ``b`` and ``q`` changed in place are seen."""
    base = PROGRAMS["lp"]
    b, q = base.b.copy(), base.q.copy()
    program = _program("lp_in_place", base.dense_A(), b, q, base.cones)
    first = clarabel_.solve(program)
    assert first.objective == pytest.approx(-2.4, abs=1e-7)
    b *= 2.0          # the same arrays, new numbers: min -x1 - 2x2 - 3x3, sum x = 2, x3 <= 0.8
    q[2] = -1.0       # now x2 is the best: -4
    again = clarabel_.solve(program)
    fresh = backends.solve(_program("lp_in_place_fresh", base.dense_A(), b.copy(), q.copy(), base.cones))
    assert again.objective == pytest.approx(fresh.objective, abs=1e-9) == pytest.approx(-4.0, abs=1e-7)


@pytest.mark.parametrize("name", BACKENDS)
def test_repeated_solves_of_one_structure(name):
    """Cached solvers (data updates) give the answers of fresh ones, also after an infeasible program."""
    _, solve = backends.get(name)
    spec = "exact" if backends.supports_soc(name) else ("inner", 8)
    seq = ["sphere4_fc", "sphere4_nfc", "sphere4_fc", "sphere4_nfc2"]
    tol = tol_for(name)
    for gname in seq:
        program = fc_program(build_layout(GRASPS[gname], spec))
        ref = clarabel_.solve(program)
        sol = solve(program)
        assert sol.status == ref.status
        assert sol.objective == pytest.approx(ref.objective, rel=tol, abs=tol)
    # same A, new b and q (SCS's update path): scaled costs and right-hand sides
    base = PROGRAMS["lp"]
    for k in (1.0, 2.0, 0.5):
        program = _program("lp", base.dense_A(), base.b * k, base.q * (1 + k), base.cones)
        sol = solve(program)
        assert sol.status == "solved"
        assert sol.objective == pytest.approx(clarabel_.solve(program).objective, rel=tol, abs=tol)
    # same structure: feasible -> infeasible -> feasible (QOCO must not report the stale solution)
    feas = [fc_program(build_layout(GRASPS[g], spec)) for g in ("ring3", "same_side3", "ring3")]
    for program, status in zip(feas, ("solved", "primal_infeasible", "solved")):
        assert _base(solve(program).status) == status


@pytest.mark.parametrize("gname", list(GRASPS))
@pytest.mark.parametrize("cones", ["exact", ("inner", 8)], ids=["exact", "inner8"])
@pytest.mark.parametrize("name", BACKENDS)
def test_force_closure_agrees_with_clarabel(name, cones, gname):
    g = GRASPS[gname]
    if cones == "exact" and not backends.supports_soc(name):
        with pytest.raises(GraspInputError, match="LP/QP solver"):
            go.force_closure(g, cones=cones, backend=name)
        pytest.skip(f"{name} takes no exact friction cones")
    ref = go.force_closure(g, cones=cones)
    res = go.force_closure(g, cones=cones, backend=name)
    assert res.backend == name, f"fell back to {res.backend} ({res.status})"
    assert res.is_force_closure == ref.is_force_closure
    if np.isinf(ref.margin):
        assert res.margin == ref.margin
    else:
        tol = tol_for(name)
        assert res.margin == pytest.approx(ref.margin, rel=tol, abs=tol)
    assert (res.certificate is None) == (ref.certificate is None)


@pytest.mark.parametrize("name", BACKENDS)
def test_solvers_are_silent(name, capfd):
    _, solve = backends.get(name)
    for program in PROGRAMS.values():
        solve(program)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_import_and_first_solves_print_nothing():
    """HiGHS prints a banner when the first Highs object of a process is created."""
    code = ("import graspopt as go\n"
            "from graspopt import backends\n"
            "import numpy as np\n"
            "from graspopt.cones import build_layout\n"
            "from graspopt.analysis.common import rank_info\n"
            "from graspopt.formulations import force_closure_program\n"
            "pts = np.array([[1.0, 0, 0], [-0.5, 0.8, 0], [-0.5, -0.8, 0]])\n"
            "lay = build_layout(go.Grasp.from_arrays(pts, pts), ('inner', 8))\n"
            "p = force_closure_program(lay, rank_info(lay).kernel).program\n"
            "for name in reversed(go.available_backends()):\n"
            "    backends.solve(p, name)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         cwd=Path(__file__).resolve().parents[1])
    assert res.returncode == 0, res.stderr
    assert res.stdout == "" and res.stderr == ""


@pytest.mark.parametrize("pname", ["lp", "socp", "qp", "qp_soc", "fc_exact_sphere4_fc", "fc_inner8_soft2"])
def test_one_residual_computation(pname):
    """ConicProgram.residuals against dense numpy, and its three users reading the same numbers."""
    from graspopt.backends._common import kkt_violation
    from graspopt.benchmark import program_checks
    from graspopt.certificates import duality_gap

    program = PROGRAMS[pname]
    sol = reference(pname)
    assert sol.status == "solved"
    A, b, q = program.dense_A(), program.b, program.q
    P = np.zeros(program.n) if program.P_diag is None else program.P_diag
    x = sol.x + 1e-3 * np.sin(np.arange(program.n))          # off the optimum: residuals are not ~0
    z = sol.z + 1e-3 * np.cos(np.arange(program.n_rows))
    s = b - A @ x
    nz = sum(d for k, d in program.cones if k == "zero")
    r = program.residuals(x, z)
    assert r.equality == pytest.approx(np.abs(s[:nz]).max(initial=0.0), rel=1e-12, abs=1e-15)
    # the cone part alone: s with its zero rows blanked
    assert r.cone == pytest.approx(cone_gap(program, np.r_[np.zeros(nz), s[nz:]], dual=False), rel=1e-12, abs=1e-15)
    assert r.stationarity == pytest.approx(np.abs(P * x + q + A.T @ z).max(), rel=1e-12)
    assert r.dual_cone == pytest.approx(cone_gap(program, z, dual=True), rel=1e-12, abs=1e-15)
    pobj, dobj = 0.5 * x @ (P * x) + q @ x, -0.5 * x @ (P * x) - b @ z
    assert r.gap == pytest.approx(abs(pobj - dobj) / (1 + abs(pobj)), rel=1e-9)
    # the backends' guard, the analyses' certificate check and the benchmark read the same residuals
    rel_dual = max(r.stationarity / (1 + np.abs(q).max()), r.dual_cone / (1 + np.abs(z).max()))
    assert kkt_violation(program, x, z) == (r.primal / (1 + np.abs(b).max()), rel_dual)
    dg = duality_gap(program, x, z)
    assert (dg["primal"], dg["dual"], dg["gap"]) == (r.primal, r.dual, r.gap)
    assert dg["objective"] == r.primal_objective == pytest.approx(pobj, rel=1e-12)
    chk = program_checks(program, type(sol)(sol.status, x, z, s, pobj, 0, 0.0, "test"))
    assert chk["primal_residual"] == r.equality / (1 + np.abs(b).max())
    assert chk["cone_violation"] == r.cone / (1 + np.abs(b).max())
    assert chk["dual_residual"] == r.dual / (1 + np.abs(q).max()) and chk["gap"] == r.gap


def test_patterns_are_keyed_by_value():
    """Two patterns of one structure are the same cache key (no identity-keyed caches)."""
    from graspopt.program import Pattern

    pat = PROGRAMS["lp"].A_pattern
    twin = Pattern(key=pat.key, shape=pat.shape, indptr=pat.indptr.copy(), indices=pat.indices.copy(),
                   perm=pat.perm.copy())
    assert twin is not pat and twin == pat and hash(twin) == hash(pat) and {pat: 1}[twin] == 1
    other = Pattern(key=("other",), shape=pat.shape, indptr=pat.indptr, indices=pat.indices, perm=pat.perm)
    assert other != pat
