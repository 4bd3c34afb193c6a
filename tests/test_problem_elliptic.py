"""Elliptic contacts in problem files: ``mu2`` and ``tangent`` read, checked, written back exactly,
and the analytic elliptic problems against their closed forms."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import graspopt as go
from graspopt import problemfile as pf
from graspopt.grasp import tangent_basis

ROOT = Path(__file__).resolve().parents[1]
ANALYTIC = ROOT / "problems" / "analytic"

PADS = """\
format = "graspopt.problem/1"
name = "pads"
wrench = [0.0, 0.0, -2.0, 0.0, 0.0, 0.0]

[contact_defaults]
mu = 0.8
model = "elliptic"

[[contacts]]
position = [0.05, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
mu2 = 0.4
tangent = [0.3, 0.0, 1.0]

[[contacts]]
position = [-0.05, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
mu2 = 0.4
tangent = [0.0, 0.0, 2.0]

[[analysis]]
kind = "distribute_forces"
objective = "min_total_normal"
"""


def line_of(text: str, needle: str, nth: int = 1) -> int:
    return [k for k, ln in enumerate(text.splitlines(), 1) if needle in ln][nth - 1]


def _error(text: str) -> pf.ProblemFileError:
    with pytest.raises(pf.ProblemFileError) as info:
        pf.loads_problem(text, "bad.toml")
    err = info.value
    assert str(err).startswith(f"bad.toml:{err.line}: {err.field}: ")
    return err


# =========================================================================== reading
def test_mu2_and_tangent_are_read():
    g = pf.loads_problem(PADS).grasp
    assert g.models == ("elliptic", "elliptic")
    assert g.mu.tolist() == [0.8, 0.8] and g.mu2.tolist() == [0.4, 0.4]
    # the tangent is projected onto the tangent plane and normalised: both pads get t1 = e_z
    np.testing.assert_array_equal(g.tangent, [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    # the pads hold 2 N along t1: each needs N = 1/mu (not the isotropic 1/0.4 or a silent point contact)
    out = pf.run_problem(pf.loads_problem(PADS))[0]
    assert out.values["objective_value"] == pytest.approx(2.0 / 0.8, rel=1e-6)
    across = pf.loads_problem(PADS.replace("tangent = [0.3, 0.0, 1.0]", "tangent = [0.0, 1.0, 0.0]")
                              .replace("tangent = [0.0, 0.0, 2.0]", "tangent = [0.0, -3.0, 0.0]"))
    out = pf.run_problem(across)[0]
    assert out.values["objective_value"] == pytest.approx(2.0 / 0.4, rel=1e-6)   # the load is along t2 now


def test_mu2_defaults_to_mu_then_contact_defaults():
    text = PADS.replace("mu2 = 0.4\n", "", 1)
    assert pf.loads_problem(text).grasp.mu2.tolist() == [0.8, 0.4]
    text = text.replace('model = "elliptic"', 'model = "elliptic"\nmu2 = 0.2')
    assert pf.loads_problem(text).grasp.mu2.tolist() == [0.2, 0.4]   # the contact's own mu2 wins


def test_mu2_is_ignored_by_isotropic_models():
    """As in Grasp.from_arrays: a point contact's friction is isotropic, whatever mu2 says."""
    text = PADS.replace('model = "elliptic"', 'model = "point"')
    g = pf.loads_problem(text).grasp
    assert g.models == ("point", "point") and g.mu2.tolist() == [0.8, 0.8]
    ref = go.Grasp.from_arrays(g.points, g.normals, mu=0.8, model="point", mu2=0.4, tangent=g.tangent)
    np.testing.assert_array_equal(ref.mu2, g.mu2)
    assert "mu2" not in pf.dumps_problem(pf.loads_problem(text))


def test_contacts_without_a_tangent_keep_the_default_frame():
    text = PADS.replace("tangent = [0.0, 0.0, 2.0]\n", "")
    g = pf.loads_problem(text).grasp
    np.testing.assert_array_equal(g.tangent[1], tangent_basis(g.normals[1:])[0][0])
    np.testing.assert_array_equal(g.tangent[0], [0.0, 0.0, 1.0])


# =========================================================================== errors
@pytest.mark.parametrize("old, new, needle, field, words", [
    ("mu2 = 0.4", "mu2 = -0.4", "mu2 = -0.4", "contacts[0].mu2", "must be >= 0"),
    ("mu2 = 0.4", 'mu2 = "0.4"', 'mu2 = "0.4"', "contacts[0].mu2", "expected a number"),
    ("mu2 = 0.4", "mu2 = 0.0", "mu2 = 0.0", "contacts[0].mu2", "both > 0 or both 0"),
    ("mu2 = 0.4", "mu2 = 1e-10", "mu2 = 1e-10", "contacts[0].mu2", "both > 0 or both 0"),
    ('model = "elliptic"', 'model = "elliptic"\nmu2 = -1.0', "mu2 = -1.0", "contact_defaults.mu2", "must be >= 0"),
    ("tangent = [0.0, 0.0, 2.0]", "tangent = [0.0, 2.0]", "tangent = [0.0, 2.0]", "contacts[1].tangent",
     "expected 3 numbers"),
    ("tangent = [0.0, 0.0, 2.0]", "tangent = [-2.0, 0.0, 0.0]", "tangent = [-2.0, 0.0, 0.0]", "contacts[1].tangent",
     "parallel to the normal"),
    ("tangent = [0.0, 0.0, 2.0]", "tangent = [0.0, 0.0, 0.0]", "tangent = [0.0, 0.0, 0.0]", "contacts[1].tangent",
     "zero or parallel"),
    ("tangent = [0.0, 0.0, 2.0]", "tangent = [0.0, 0.0, inf]", "tangent = [0.0, 0.0, inf]",
     "contacts[1].tangent[2]", "must be finite"),
    ("tangent = [0.3, 0.0, 1.0]", "tangents = [0.3, 0.0, 1.0]", "tangents =", "contacts[0].tangents",
     "did you mean 'tangent'"),
])
def test_field_errors(old, new, needle, field, words):
    text = PADS.replace(old, new, 1)
    err = _error(text)
    assert (err.field, err.line) == (field, line_of(text, needle))
    assert words in str(err)


def test_elliptic_needs_both_coefficients_zero_or_positive_from_the_defaults():
    text = PADS.replace("mu2 = 0.4\n", "").replace('model = "elliptic"', 'model = "elliptic"\nmu2 = 0.0')
    err = _error(text)
    assert (err.field, err.line) == ("contact_defaults.mu2", line_of(text, "mu2 = 0.0"))
    # both zero: a frictionless elliptic contact is fine
    g = pf.loads_problem(text.replace("mu = 0.8", "mu = 0.0")).grasp
    assert g.mu.tolist() == [0.0, 0.0] and g.mu2.tolist() == [0.0, 0.0]


PLANAR = """\
[[contacts]]
position = [0.05, 0.0]
normal = [1.0, 0.0]
mu = 0.5
{extra}

[[analysis]]
kind = "force_closure"
"""


@pytest.mark.parametrize("extra, field, words", [
    ("tangent = [0.0, 1.0, 0.0]", "contacts[0].tangent", "only for spatial grasps"),
    ('model = "elliptic"', "contacts[0].model", "'elliptic' contacts are spatial only"),
])
def test_planar_grasps_have_no_elliptic_contacts(extra, field, words):
    text = PLANAR.format(extra=extra)
    err = _error(text)
    assert (err.field, err.line) == (field, line_of(text, extra))
    assert words in str(err)


# =========================================================================== writing
def test_round_trip_is_bit_for_bit():
    rng = np.random.default_rng(7)
    for trial in range(60):
        m = int(rng.integers(1, 6))
        models = list(rng.choice(["point", "elliptic", "soft", "frictionless"], size=m))
        g = go.Grasp.from_arrays(rng.normal(size=(m, 3)), rng.normal(size=(m, 3)), mu=rng.uniform(0.1, 2, m),
                                 model=models, torsion=0.01, mu2=rng.uniform(0.1, 2, m),
                                 tangent=rng.normal(size=(m, 3)) if trial % 3 else None)
        p = pf.Problem(grasp=g, analyses=(pf.AnalysisSpec("force_closure"),), name="x")
        text = pf.dumps_problem(p)
        back = pf.loads_problem(text)
        assert back == p
        for field in ("points", "normals", "mu", "mu2", "torsion"):
            np.testing.assert_array_equal(getattr(back.grasp, field), getattr(g, field))
        assert (back.grasp.tangent is None) == (g.tangent is None)
        if g.tangent is not None:
            np.testing.assert_array_equal(back.grasp.tangent, g.tangent)
        np.testing.assert_array_equal(back.grasp.frames(), g.frames())
        assert pf.dumps_problem(back) == text
        assert text.count("mu2 = ") == models.count("elliptic")


def test_problems_differ_in_mu2_and_tangent():
    p = pf.loads_problem(PADS)
    assert p != pf.loads_problem(PADS.replace("mu2 = 0.4", "mu2 = 0.5", 1))
    assert p != pf.loads_problem(PADS.replace("tangent = [0.3, 0.0, 1.0]", "tangent = [0.0, 1.0, 0.0]"))
    assert p != pf.loads_problem(PADS.replace("tangent = [0.3, 0.0, 1.0]\n", "").replace("tangent = [0.0, 0.0, 2.0]\n",
                                                                                          ""))


def test_a_grasp_rebuilt_from_its_own_tangents_is_unchanged():
    """A projected unit axis has t . n ~ 1e-15, not 0: it must be kept as it is, not projected again."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        g = go.Grasp.from_arrays(rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), mu=0.5, model="elliptic",
                                 mu2=0.3, tangent=rng.normal(size=(3, 3)))
        again = go.Grasp.from_arrays(g.points, g.normals, mu=g.mu, model="elliptic", mu2=g.mu2, tangent=g.tangent)
        np.testing.assert_array_equal(again.tangent, g.tangent)


# =========================================================================== the analytic elliptic problems
def _expected(prob: pf.Problem) -> dict[tuple[int, str], float]:
    return {(k, e.quantity): e.value for k, a in enumerate(prob.analyses) for e in a.expect}


def test_analytic_pads_against_the_closed_form():
    prob = pf.load_problem(ANALYTIC / "elliptic_pads_weight.toml")
    g = prob.grasp
    assert g.models == ("elliptic", "elliptic") and prob.wrench is not None
    W = -prob.wrench[2]
    mu, mu2 = g.mu[0], g.mu2[0]
    assert mu2 < mu
    phi = math.atan2(g.tangent[0, 1], g.tangent[0, 2])     # t1 = (0, sin phi, cos phi)
    np.testing.assert_allclose(g.tangent, [[0.0, math.sin(phi), math.cos(phi)]] * 2, atol=1e-15)
    total = W * math.hypot(math.cos(phi) / mu, math.sin(phi) / mu2)
    exp = _expected(prob)
    assert exp[(0, "objective_value")] == pytest.approx(total, rel=1e-14)
    assert exp[(1, "objective_value")] == pytest.approx(total / 2, rel=1e-14)
    outs = pf.run_problem(prob)
    assert all(o.passed for o in outs)
    assert outs[0].values["objective_value"] == pytest.approx(total, rel=1e-6)
    assert outs[1].values["objective_value"] == pytest.approx(total / 2, rel=1e-6)
    # the anisotropy matters: the isotropic pads of either coefficient need another force
    for iso in (mu, mu2):
        point = go.distribute_forces(go.Grasp.from_arrays(g.points, g.normals, mu=iso), np.array(prob.wrench))
        assert abs(point.objective_value - total) > 0.1 * total


def test_analytic_slope_against_the_closed_form():
    prob = pf.load_problem(ANALYTIC / "elliptic_slope_single_min_friction.toml")
    g = prob.grasp
    assert prob.wrench is not None
    W = -prob.wrench[2]
    n = g.normals[0]
    alpha = math.acos(-n[2])                                   # n = (-sin alpha, 0, -cos alpha)
    uphill = np.array([-math.cos(alpha), 0.0, math.sin(alpha)])
    psi = math.atan2(g.tangent[0, 1], float(g.tangent[0] @ uphill))
    q = g.mu2[0] / g.mu[0]
    mu_star = math.tan(alpha) * math.hypot(math.cos(psi), math.sin(psi) / q)
    exp = _expected(prob)
    assert exp[(0, "mu_star")] == pytest.approx(mu_star, rel=1e-12)
    assert exp[(1, "objective_value")] == pytest.approx(W * math.cos(alpha), rel=1e-14)
    outs = pf.run_problem(prob)
    assert all(o.passed for o in outs)
    assert outs[0].values["mu_star"] == pytest.approx(mu_star, rel=1e-6)
    assert not math.isclose(mu_star, math.tan(alpha), rel_tol=0.05)   # not the isotropic tan(alpha)
