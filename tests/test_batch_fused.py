"""The one-pass compiled path of graspopt.batch.force_closure: its checks, early exits and launches."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")
import graspopt.batch as gb  # noqa: E402
from graspopt.batch import _certify, _force_closure  # noqa: E402

from test_batch import TOL, _contact_wrenches, random_batch, single  # noqa: E402


def test_frictionless_grasps_below_six_contacts_go_to_the_single_path():
    """Fewer frictionless contacts than wrench dimensions: rank below 6, never force closure; decided by
    graspopt.force_closure (the kernel used to fail on the negative kernel dimension)."""
    p, n, _ = random_batch(4, 4, seed=12)
    r = gb.force_closure(p, n, model="frictionless")
    assert (r.status == "single grasp").all() and not r.is_force_closure.any()
    for i in range(4):
        assert r.margin[i] == single(p[i], n[i], 0.0, "frictionless").margin


@pytest.mark.parametrize("model, m, torsion", [("point", 3, None), ("point", 4, None), ("soft", 3, 0.01)])
def test_verdict_mode_answers_check_independently(model, m, torsion):
    """margin_tol=inf (early witnesses and early separating wrenches): the kernel decides nearly every grasp,
    the verdicts equal the exact mode's, witnesses balance in their cones with unit total normal force,
    certificates pair non-negatively (to 10 tol) with sampled boundary wrenches of every contact."""
    p, n, mu = random_batch(300, m, seed=31 + m)
    quick = gb.force_closure(p, n, mu, model=model, torsion=torsion, margin_tol=np.inf)
    exact = gb.force_closure(p, n, mu, model=model, torsion=torsion)
    assert quick.kernel_fraction > 0.97
    band = np.abs(exact.margin) <= 10 * TOL
    assert (quick.is_force_closure == exact.is_force_closure)[~band].all()
    unit_n = n / np.linalg.norm(n, axis=2, keepdims=True)
    yes, no = np.flatnonzero(quick.is_force_closure), np.flatnonzero(~quick.is_force_closure)
    assert len(yes) > 20 and len(no) > 20
    f = quick.forces[yes]
    fn = -(f * unit_n[yes]).sum(axis=2)
    ft = np.linalg.norm(f + fn[:, :, None] * unit_n[yes], axis=2)
    assert np.allclose(fn.sum(axis=1), 1.0, atol=1e-12) and np.abs(f.sum(axis=1)).max() < 1e-12
    if model == "point":
        assert (mu[yes] * fn - ft >= 0).all()
        centroid = p.mean(axis=1)
        for i in no[:40]:
            c = quick.certificate[i]
            W = np.concatenate([_contact_wrenches(p[i, j:j + 1], n[i, j:j + 1], mu[i, j], centroid[i])
                                for j in range(m)])
            assert abs(np.linalg.norm(c) - 1) < 1e-12 and (W @ c >= -100 * TOL * np.linalg.norm(W, axis=1)).all()
    else:
        assert (fn - np.hypot(ft / mu[yes], quick.torsion_moments[yes] / torsion) >= 0).all()


def test_compiled_checks_reject_answers_that_do_not_hold():
    """The checks of _certify recompute from the inputs: a witness moved off balance by 1e-6 or a
    certificate turned around fails them."""
    p, n, mu = random_batch(200, 3, seed=4)
    r = gb.force_closure(p, n, mu)
    unit_n = np.ascontiguousarray(n / np.linalg.norm(n, axis=2, keepdims=True))
    tor = np.zeros_like(mu)
    g = int(np.flatnonzero(r.is_force_closure)[0])
    f = r.forces[g].copy()
    s, ok = _certify.witness_margin(p, unit_n, mu, tor, g, f, np.zeros(3), False)
    assert ok and s == pytest.approx(r.margin[g], abs=1e-12)
    f[0, 1] += 1e-6
    assert not _certify.witness_margin(p, unit_n, mu, tor, g, f, np.zeros(3), False)[1]
    h = int(np.flatnonzero(~r.is_force_closure & (r.status == "kernel"))[0])
    ref = p[h].mean(axis=0)
    assert _certify.certificate_margin(p, unit_n, mu, tor, ref, h, r.certificate[h], False) >= -10 * TOL
    assert _certify.certificate_margin(p, unit_n, mu, tor, ref, h, -r.certificate[h], False) < -10 * TOL


def test_serial_and_parallel_launches_give_identical_rows(monkeypatch):
    p, n, mu = random_batch(500, 4, seed=8)
    monkeypatch.setattr(_force_closure, "SERIAL_BELOW", 0)
    par = gb.force_closure(p, n, mu)
    monkeypatch.setattr(_force_closure, "SERIAL_BELOW", 10**9)
    ser = gb.force_closure(p, n, mu)
    for name in ("is_force_closure", "margin", "forces", "certificate"):
        assert np.array_equal(getattr(par, name), getattr(ser, name), equal_nan=True), name
    assert list(par.status) == list(ser.status)


def test_reference_point_moves_only_the_certificate_torques():
    """Certificates about another reference: the same wrench with torques moved, c_t x (ref - ref0) added
    to the force part (up to the common normalisation)."""
    p, n, mu = random_batch(100, 3, seed=14)
    a = gb.force_closure(p, n, mu)
    ref = np.array([0.2, -0.1, 0.05])
    b = gb.force_closure(p, n, mu, reference=ref)
    assert np.array_equal(a.is_force_closure, b.is_force_closure)
    rows = np.flatnonzero(~a.is_force_closure & (a.status == "kernel"))
    ca, cb = a.certificate[rows], b.certificate[rows]
    moved = np.concatenate([ca[:, :3] + np.cross(ca[:, 3:], ref - p[rows].mean(axis=1)), ca[:, 3:]], axis=1)
    moved /= np.linalg.norm(moved, axis=1)[:, None]
    assert np.allclose(moved, cb, atol=1e-9)
