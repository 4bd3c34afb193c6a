"""graspopt.batch.min_friction: closed forms, agreement with graspopt.min_friction, invariances, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go
from graspopt.errors import GraspInputError

pytest.importorskip("numba")
import graspopt.batch as gb  # noqa: E402

REL = 1e-6


def random_grasps(N: int, m: int, seed: int, spread: float = 0.6):
    """N grasps of m contacts on a 5 cm sphere with perturbed radial (outward) normals."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(N, m, 3))
    p /= np.linalg.norm(p, axis=2, keepdims=True)
    n = p + spread * rng.normal(size=(N, m, 3))
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    return 0.05 * p, n


def tilted_pair(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two contacts at x = -+2 cm whose outward normals lean by theta from the contact line, in opposite
    senses about z: a squeeze along the line needs ||f_t|| / f_n = tan(theta) at both."""
    N = len(theta)
    p = np.zeros((N, 2, 3))
    p[:, 0, 0], p[:, 1, 0] = -0.02, 0.02
    n = np.zeros((N, 2, 3))
    n[:, 0, 0], n[:, 0, 1] = -np.cos(theta), np.sin(theta)
    n[:, 1, 0], n[:, 1, 1] = np.cos(theta), np.sin(theta)
    return p, n


def test_two_soft_fingers_closed_form():
    """Two soft fingers leaning by theta from their common line: mu* = tan(theta), bracket below 1e-6."""
    theta = np.deg2rad(np.array([3.0, 10.0, 25.0, 40.0, 60.0]))
    p, n = tilted_pair(theta)
    r = gb.min_friction(p, n, model="soft", torsion=0.004)
    assert (r.status == "kernel").all()
    assert np.all(r.gap <= REL)
    np.testing.assert_allclose(r.mu, np.tan(theta), rtol=2e-6)
    assert np.all(r.lower <= np.tan(theta) * (1 + 1e-7)) and np.all(r.mu >= np.tan(theta) * (1 - 1e-7))


@pytest.mark.parametrize("model, m, torsion", [("point", 3, None), ("point", 4, None), ("soft", 3, 0.005)])
def test_brackets_agree_with_single_grasp_path(model, m, torsion):
    """On random grasps the kernel closes most brackets to 1e-6, and every bracket overlaps
    graspopt.min_friction's within that tolerance."""
    p, n = random_grasps(120, m, seed=3 + m)
    r = gb.min_friction(p, n, model=model, torsion=torsion)
    assert r.kernel_fraction >= 0.8
    assert np.all(r.lower <= r.mu)
    for i in range(len(p)):
        s = go.min_friction(go.Grasp.from_arrays(p[i], n[i], mu=1.0, model=model, torsion=torsion or 0.0))
        assert r.lower[i] <= s.mu * (1 + REL) and s.lower <= r.mu[i] * (1 + REL), (i, r.status[i], r.lower[i],
                                                                                     r.mu[i], s.lower, s.mu)
        if r.status[i] == "kernel":
            assert r.gap[i] <= REL


def test_ends_are_certified_by_force_closure():
    """Just above the upper end the grasps are force closure; just below the lower end they are not
    (batch force closure, an independent program)."""
    p, n = random_grasps(300, 3, seed=11)
    r = gb.min_friction(p, n)
    k = (r.status == "kernel") & np.isfinite(r.mu) & (r.lower > 0)
    above = gb.force_closure(p[k], n[k], (r.mu[k] * (1 + 1e-3))[:, None], tol=1e-9)
    below = gb.force_closure(p[k], n[k], (r.lower[k] * (1 - 1e-3))[:, None], tol=1e-9)
    assert above.is_force_closure.all()
    assert not below.is_force_closure.any()


def test_rigid_motion_scale_and_contact_order():
    """mu* does not change when the grasp moves rigidly, is scaled, or its contacts are relabelled."""
    p, n = random_grasps(80, 3, seed=5)
    base = gb.min_friction(p, n)
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    moved = gb.min_friction(3.0 * p @ q.T + np.array([0.4, -1.0, 2.0]), n @ q.T)
    perm = [2, 0, 1]
    shuffled = gb.min_friction(p[:, perm], n[:, perm])
    for other in (moved, shuffled):
        both = np.isfinite(base.mu) & np.isfinite(other.mu)
        assert both.mean() > 0.9
        np.testing.assert_allclose(other.mu[both], base.mu[both], rtol=2 * REL)


def test_without_fallback_brackets_stay_valid():
    """fallback=False returns the kernel's unfinished brackets, still ordered, marked 'single grasp'."""
    p, n = random_grasps(200, 4, seed=8)
    r = gb.min_friction(p, n, fallback=False, max_solves=3)
    assert (r.status == "single grasp").any()
    assert np.all(r.lower <= r.mu)
    full = gb.min_friction(p, n)
    ok = np.isfinite(full.mu)
    assert np.all(r.mu[ok] >= full.lower[ok] * (1 - REL)) and np.all(r.lower[ok] <= full.mu[ok] * (1 + REL))


@pytest.mark.parametrize("kwargs, field", [({"model": "frictionless"}, "model"), ({"rel_gap": 0.0}, "rel_gap"),
                                           ({"tol": -1.0}, "tol"), ({"max_solves": 0}, "max_solves"),
                                           ({"max_solves": 2.5}, "max_solves")])
def test_bad_options(kwargs, field):
    p, n = random_grasps(2, 3, seed=1)
    with pytest.raises(GraspInputError, match=field):
        gb.min_friction(p, n, **kwargs)


def test_bad_arrays():
    p, n = random_grasps(2, 3, seed=1)
    with pytest.raises(GraspInputError, match="normals"):
        gb.min_friction(p, n[:, :2])
    p[1, 0, 0] = np.nan
    with pytest.raises(GraspInputError, match="points"):
        gb.min_friction(p, n)


def pair_roots(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(N, 3): per pair of contacts (0 1, 0 2, 1 2), the friction a squeeze along their line needs
    (the larger tangent of the angles between the squeeze and the inward normals; inf if it cannot push)."""
    out = np.full((len(p), 3), np.inf)
    for col, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
        u = p[:, j] - p[:, i]
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        ci, cj = -(u * n[:, i]).sum(axis=1), (u * n[:, j]).sum(axis=1)
        sign = np.where(ci > 0, 1.0, -1.0)
        ci, cj = sign * ci, sign * cj
        ok = (ci > 0) & (cj > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.maximum(np.sqrt(1 - ci ** 2) / ci, np.sqrt(1 - cj ** 2) / cj)
        out[ok, col] = t[ok]
    return out


def plane_roots(p, n):
    """Per grasp of three point contacts, the largest tangent of a normal's elevation off the contacts'
    plane (every internal force lies in that plane)."""
    N = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    z = np.abs(np.einsum("gij,gj->gi", n, N))
    return (z / np.sqrt(1 - z ** 2)).max(axis=1)


def test_three_point_contacts_closed_by_the_compiled_search():
    """Three point contacts: the compiled search closes at least 99% of the brackets (the per-trial
    search closed about 96%); where it needed no trial (the pair closed form) mu* is the best pair's
    squeeze tangent, computed here independently, and the single-grasp path agrees."""
    p, n = random_grasps(1500, 3, seed=21)
    r = gb.min_friction(p, n, fallback=False)
    assert r.kernel_fraction >= 0.99
    closed = np.flatnonzero((r.status == "kernel") & (r.solves == 0))
    assert len(closed) > 0.15 * len(p)
    unit = n / np.linalg.norm(n, axis=2, keepdims=True)
    pair, plane = pair_roots(p, unit).min(axis=1), plane_roots(p, unit)
    # every internal force lies in the contacts' plane: no bracket ends below the plane bound
    kernel = r.status == "kernel"
    assert (r.mu[kernel] >= plane[kernel] * (1 - 1e-12)).all()
    # the closed forms close a bracket on the best squeeze tangent or on the plane bound
    on_pair = np.isclose(r.mu[closed], pair[closed], rtol=REL, atol=0)
    on_plane = np.isclose(r.mu[closed], plane[closed], rtol=REL, atol=0)
    assert (on_pair | on_plane).all()
    assert on_pair.sum() > 0.15 * len(p) and on_plane.sum() > 0.15 * len(p)
    for i in closed[:25]:
        s = go.min_friction(go.Grasp.from_arrays(p[i], n[i], mu=1.0))
        assert r.lower[i] <= s.mu * (1 + REL) and s.lower <= r.mu[i] * (1 + REL)


@pytest.mark.parametrize("tilt", [0.05, 0.3, 0.7])
def test_three_point_contacts_held_by_their_plane(tilt):
    """Three contacts on an equilateral triangle, normals pointing away from its centre, the first one
    tilted by ``tilt`` radians out of the plane: the internal forces lie in the plane, so mu* is
    ``tan(tilt)`` (forces towards the centre); the closed form brackets it without a trial, and the
    bracket is invariant under a rigid motion."""
    ang = np.array([0.0, 2.0, 4.0]) * np.pi / 3
    p = 0.04 * np.stack([np.cos(ang), np.sin(ang), np.zeros(3)], axis=1)
    n = p / 0.04
    n[0] = np.cos(tilt) * n[0] + np.sin(tilt) * np.array([0.0, 0.0, 1.0])
    rot, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))
    P = np.stack([p, p @ rot.T + 0.2])
    Nn = np.stack([n, n @ rot.T])
    r = gb.min_friction(P, Nn, fallback=False)
    assert (r.status == "kernel").all() and (r.solves == 0).all()
    np.testing.assert_allclose(r.mu, np.tan(tilt), rtol=1e-9)
    np.testing.assert_allclose(r.lower, np.tan(tilt), rtol=1e-9)
    s = go.min_friction(go.Grasp.from_arrays(p, n, mu=1.0))
    assert s.lower <= np.tan(tilt) * (1 + REL) and np.tan(tilt) <= s.mu * (1 + REL)


def test_collinear_contacts_need_infinite_friction():
    """Three collinear point contacts cannot resist a rotation about their line: mu* is infinite (the
    single-grasp path's answer), with a squeeze between the outer pair fitting every cone; the batch
    returns that bracket instead of failing in the per-trial search's balancing."""
    p = np.array([[-0.02, 0.0, 0.0], [0.0, 0.0, 0.0], [0.02, 0.0, 0.0]])
    n = np.array([[-1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [1.0, 0.1, 0.0]])
    r = gb.min_friction(np.stack([p, p + 0.1]), np.stack([n, n]))
    assert np.isinf(r.mu).all() and np.isinf(r.lower).all()
    s = go.min_friction(go.Grasp.from_arrays(p, n, mu=1.0))
    assert np.isinf(s.mu)
