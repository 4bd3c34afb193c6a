"""graspopt.min_friction through the compiled route: when it is used, agreement with Clarabel's brackets,
the certificates it returns (checked here in numpy), invariances and threads."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import graspopt as go
from graspopt.analysis import _mf_route
from graspopt.analysis._friction_search import REL_GAP

pytest.importorskip("numba")


def sphere_grasp(rng, m, model="point", spread=0.4, scale=0.05):
    p = rng.normal(size=(m, 3))
    p *= scale / np.linalg.norm(p, axis=1, keepdims=True)
    n = p / scale + spread * rng.normal(size=(m, 3))
    kw = {"torsion": rng.uniform(0.002, 0.02, size=m) * scale / 0.05} if model == "soft" else {}
    return go.Grasp.from_arrays(p, n, mu=0.5, model=model, **kw)


def near_squeeze(rng, tilt=1e-3):
    """An almost antipodal pair (normals tilted by ~tilt) and a third contact anywhere: mu* is about the
    pair's tangent, the third contact idles at the optimum."""
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    q = rng.normal(size=3)
    q *= 0.05 / np.linalg.norm(q)
    p = np.array([0.05 * u, -0.05 * u, q])
    n = np.array([u + tilt * rng.normal(size=3), -u + tilt * rng.normal(size=3), q / 0.05 + 0.5 * rng.normal(size=3)])
    return go.Grasp.from_arrays(p, n, mu=0.5)


def witness_root(g, r):
    """Numpy: the witness balances, has unit normal sum, every contact pushes; its root ``max ||f_t|| /
    sqrt(f_n^2 - (tau / torsion)^2)``."""
    f = r.forces
    torque = np.cross(g.points - g.reference, f).sum(axis=0)
    if r.torsion_moments is not None:
        torque = torque - (g.normals * r.torsion_moments[:, None]).sum(axis=0)
    assert np.abs(f.sum(axis=0)).max() < 1e-9 and np.abs(torque).max() < 1e-9 * g.extent
    fn = -(f * g.normals).sum(axis=1)
    assert fn.sum() == pytest.approx(1.0, abs=1e-12) and fn.min() >= 1e-9
    ft = np.linalg.norm(f + fn[:, None] * g.normals, axis=1)
    room = fn ** 2 - ((r.torsion_moments / g.torsion) ** 2 if r.torsion_moments is not None else 0.0)
    assert room.min() > 0
    return float((ft / np.sqrt(room)).max())


def certificate_margin(g, c, mu):
    """Numpy: the smallest dual-cone margin of the world wrench ``c`` (torques about the reference) at ``mu``,
    per unit of the largest contact pairing."""
    v = c[:3] + np.cross(c[3:], g.points - g.reference)
    vn = -(v * g.normals).sum(axis=1)
    vt = np.linalg.norm(v + vn[:, None] * g.normals, axis=1)
    tq = g.torsion * (g.normals @ c[3:]) if g.uniform_model == "soft" else 0.0
    return float((vn - np.hypot(mu * vt, tq)).min() / np.abs(v).max())


def assert_certified(g, r):
    """The bracket of a kernel answer, measured again here: upper end from the witness, lower end from the
    certificate, width below REL_GAP."""
    assert r.backend == "kernel" and r.status == "solved"
    assert r.mu == pytest.approx(witness_root(g, r), rel=1e-12)
    c = r.certificate
    assert np.linalg.norm(c) == pytest.approx(1.0)
    assert certificate_margin(g, c, r.lower) >= -1e-8
    assert certificate_margin(g, c, r.lower * (1 + 1e-6)) < 0   # the lower end is the certificate's root
    assert 0 < r.lower <= r.mu <= r.lower * (1 + REL_GAP) and r.gap == pytest.approx(r.mu / r.lower - 1)


def assert_agrees(a, b):
    """Two certified brackets of the same mu* overlap, and the kernel's is within Clarabel's tolerance.

    Overlap to 1e-9 (relative): on nearly degenerate optima (a contact pushing with a share near 1e-9 of
    the load, pairings near 1e-8 of the largest) ends measured to rounding resolve mu* to about that."""
    assert a.lower <= b.mu * (1 + 1e-9) and b.lower <= a.mu * (1 + 1e-9)
    assert a.mu == pytest.approx(b.mu, rel=2e-6)


CLASSES = [("point", 3, 40, 0.85), ("point", 4, 40, 0.3), ("point", 6, 10, 0.0), ("soft", 2, 30, 0.6),
           ("soft", 3, 10, 0.0)]


@pytest.mark.parametrize("model,m,count,share", CLASSES)
def test_agrees_with_clarabel(model, m, count, share):
    rng = np.random.default_rng(200 + m + 10 * (model == "soft"))
    used = 0
    for _ in range(count):
        g = sphere_grasp(rng, m, model)
        a = go.min_friction(g)
        b = go.min_friction(g, backend="clarabel")
        assert b.backend == "clarabel"
        if not np.isfinite(b.mu):
            assert a.mu == np.inf
            continue
        assert_agrees(a, b)
        if a.backend == "kernel":
            used += 1
            assert_certified(g, a)
    # the route takes 2-4 point contacts and two soft fingers, and closes most of them
    assert used >= share * count if share else used == 0


def test_near_degenerate_sets():
    rng = np.random.default_rng(9)
    used = 0
    for k in range(30):
        g = near_squeeze(rng, tilt=10.0 ** -(1 + k % 5))
        a, b = go.min_friction(g), go.min_friction(g, backend="clarabel")
        assert_agrees(a, b)
        if a.backend == "kernel":
            used += 1
            assert_certified(g, a)
    # many of these optima leave the ends a few 1e-9 apart at best: the general path decides those
    assert used >= 8


def test_mu_zero_and_infinite_go_to_the_general_path():
    # three fingers squeezing in a plane: force closure for every mu > 0 (the general path decides mu = 0)
    a = np.linspace(0, 2 * np.pi, 3, endpoint=False)
    p = 0.05 * np.c_[np.cos(a), np.sin(a), np.zeros(3)]
    r = go.min_friction(go.Grasp.from_arrays(p, p, mu=0.5))
    assert r.mu == 0.0 and r.backend != "kernel"
    # every contact on the upper hemisphere pushing down: no friction suffices
    p = 0.05 * np.array([[0.6, 0, 0.8], [-0.3, 0.5, 0.81], [-0.3, -0.5, 0.81]])
    r = go.min_friction(go.Grasp.from_arrays(p, np.tile([0, 0, 1.0], (3, 1)), mu=0.5))
    assert r.mu == np.inf and r.backend != "kernel"


def test_used_only_where_it_applies(monkeypatch):
    rng = np.random.default_rng(1)
    g = sphere_grasp(rng, 3)
    assert go.min_friction(g).backend == "kernel"
    assert go.min_friction(g, backend="clarabel").backend == "clarabel"
    assert go.min_friction(g, cones=("inner", 8)).backend == "clarabel"
    assert go.min_friction(g, wrench=[0, 0, -1, 0, 0, 0]).backend == "clarabel"
    assert go.min_friction(sphere_grasp(rng, 5)).backend == "clarabel"
    mixed = go.Grasp.from_arrays(g.points, g.normals, mu=0.5, model=["point", "soft", "point"], torsion=0.005)
    assert go.min_friction(mixed).backend == "clarabel"
    idle = go.Grasp.from_arrays(g.points, g.normals, mu=0.5, model=["point", "frictionless", "point"])
    assert go.min_friction(idle).backend == "clarabel"
    elliptic = go.Grasp.from_arrays(g.points, g.normals, mu=0.5, model="elliptic", mu2=0.3)
    assert go.min_friction(elliptic).backend == "clarabel"
    monkeypatch.setenv("GRASPOPT_KERNEL", "off")
    assert go.min_friction(g).backend == "clarabel"


def test_a_check_that_fails_goes_to_the_general_path(monkeypatch):
    rng = np.random.default_rng(4)
    g = sphere_grasp(rng, 3)
    assert go.min_friction(g).backend == "kernel"
    # no wrench is in every dual cone to -1e300: the lower end's check rejects every certificate
    monkeypatch.setattr(_mf_route, "CERTIFICATE_ATOL", -1e300)
    r = go.min_friction(g)
    assert r.backend == "clarabel" and r.solves >= 1


@pytest.mark.parametrize("model,m", [("point", 3), ("point", 4), ("soft", 2)])
@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e4])
def test_rigid_motion_scale_and_order(model, m, scale):
    rng = np.random.default_rng(7 + m)
    from scipy.spatial.transform import Rotation

    used = 0
    for _ in range(6):
        g = sphere_grasp(rng, m, model, spread=0.3)
        ref = go.min_friction(g)
        R = Rotation.random(random_state=rng).as_matrix()
        t = 10 * scale * rng.normal(size=3)
        perm = rng.permutation(m)
        kw = {"torsion": scale * g.torsion[perm]} if model == "soft" else {}
        moved = go.Grasp.from_arrays(scale * g.points[perm] @ R.T + t, g.normals[perm] @ R.T, mu=0.5,
                                     model=model, **kw)
        r = go.min_friction(moved)
        if not np.isfinite(ref.mu):
            assert r.mu == np.inf
            continue
        assert_agrees(r, ref)
        if r.backend == "kernel":
            used += 1
            assert_certified(moved, r)
    assert used >= 3


def test_threads_give_the_serial_answers():
    rng = np.random.default_rng(3)
    grasps = [sphere_grasp(rng, 3) for _ in range(30)] + [sphere_grasp(rng, 2, "soft") for _ in range(10)]
    serial = [go.min_friction(g) for g in grasps]
    assert sum(r.backend == "kernel" for r in serial) >= 30
    out: dict[int, list] = {}

    def work(k: int) -> None:
        out[k] = [go.min_friction(g) for g in grasps]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(4):
        for a, b in zip(out[k], serial):
            assert (a.mu, a.lower, a.backend) == (b.mu, b.lower, b.backend)
            if a.backend == "kernel":
                assert np.array_equal(a.forces, b.forces) and np.array_equal(a.certificate, b.certificate)
