"""graspopt.force_closure through the compiled kernel: when it is used, agreement with Clarabel, the
certificates it returns, invariances and threads."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import graspopt as go
from graspopt.analysis import _kernel_route

pytest.importorskip("numba")

TOL = 1e-6


def sphere_grasp(rng, m, model="point", spread=0.4, scale=0.05):
    p = rng.normal(size=(m, 3))
    p *= scale / np.linalg.norm(p, axis=1, keepdims=True)
    n = p / scale + spread * rng.normal(size=(m, 3))
    mu = rng.uniform(0.05, 1.0, size=m)
    kw = {"torsion": rng.uniform(0.002, 0.02, size=m) * scale / 0.05} if model == "soft" else {}
    return go.Grasp.from_arrays(p, n, mu=mu, model=model, **kw)


def primitive_wrenches(g: go.Grasp, k: int = 16) -> np.ndarray:
    """Wrenches (about the reference) of forces on each contact's cone boundary, unit normal force."""
    t1, t2 = go.grasp.tangent_basis(g.normals)
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    f = (-g.normals[:, None] + g.mu[:, None, None] * (np.cos(a)[None, :, None] * t1[:, None]
                                                      + np.sin(a)[None, :, None] * t2[:, None]))
    r = np.broadcast_to((g.points - g.reference)[:, None], f.shape)
    return np.concatenate([f, np.cross(r, f)], axis=2).reshape(-1, 6)


def assert_witness(g: go.Grasp, r) -> None:
    f = r.forces
    r_arm = g.points - g.reference
    torque = np.cross(r_arm, f).sum(axis=0)
    if r.torsion_moments is not None:
        torque = torque - (g.normals * r.torsion_moments[:, None]).sum(axis=0)
    assert np.abs(f.sum(axis=0)).max() < 1e-9 and np.abs(torque).max() < 1e-9 * g.extent
    fn = -(f * g.normals).sum(axis=1)
    assert fn.sum() == pytest.approx(1.0, abs=1e-12)
    ft = np.linalg.norm(f + fn[:, None] * g.normals, axis=1)
    over = ft / g.mu
    if r.torsion_moments is not None:
        over = np.hypot(over, r.torsion_moments / g.torsion)
    assert g.m * (fn - over).min() == pytest.approx(r.margin, abs=1e-9)


@pytest.mark.parametrize("model,m", [("point", 2), ("point", 3), ("point", 4), ("point", 6), ("point", 8),
                                     ("soft", 2), ("soft", 3), ("soft", 4)])
def test_agrees_with_clarabel(model, m):
    rng = np.random.default_rng(100 + m + 10 * (model == "soft"))
    used = 0
    for _ in range(40):
        g = sphere_grasp(rng, m, model)
        a = go.force_closure(g, tol=TOL)
        b = go.force_closure(g, tol=TOL, backend="clarabel")
        used += a.backend == "kernel"
        if abs(b.margin) > 1e-5:
            assert a.is_force_closure == b.is_force_closure
        if np.isfinite(b.margin):
            assert a.margin == pytest.approx(b.margin, abs=1e-7, rel=1e-7)
            if a.is_force_closure and b.is_force_closure:
                # both are measured from checked witnesses (lower bounds); the kernel's is within 1e-9
                assert a.margin >= b.margin - 1e-9
        else:
            assert a.margin == b.margin
        if a.backend != "kernel":
            continue
        assert a.rank == 6 and a.solves == 1
        if a.is_force_closure:
            assert a.certificate is None
            assert_witness(g, a)
        else:
            assert a.forces is None
            c = a.certificate
            assert np.linalg.norm(c) == pytest.approx(1.0)
            if model == "point":
                assert (primitive_wrenches(g) @ c).min() >= -10 * TOL * (1 + g.mu.max())
    assert used >= 30 if (model, m) != ("point", 2) else used == 0   # two point contacts: rank 5


def test_used_only_where_it_applies(monkeypatch):
    rng = np.random.default_rng(1)
    g = sphere_grasp(rng, 3)
    assert go.force_closure(g).backend == "kernel"
    assert go.force_closure(g, backend="clarabel").backend == "clarabel"
    assert go.force_closure(g, cones=("inner", 8)).backend == "clarabel"
    big = sphere_grasp(rng, _kernel_route.MAX_CONTACTS + 1)
    assert go.force_closure(big).backend == "clarabel"
    mixed = go.Grasp.from_arrays(g.points, g.normals, mu=0.5, model=["point", "soft", "point"], torsion=0.005)
    assert go.force_closure(mixed).backend == "clarabel"
    tiny_mu = go.Grasp.from_arrays(g.points, g.normals, mu=1e-5)
    assert go.force_closure(tiny_mu).backend == "clarabel"
    monkeypatch.setenv("GRASPOPT_KERNEL", "off")
    assert go.force_closure(g).backend == "clarabel"


def test_frictionless_contacts_in_a_point_grasp():
    rng = np.random.default_rng(5)
    used = 0
    for _ in range(30):
        g0 = sphere_grasp(rng, 6, spread=0.2)
        models = ["frictionless", "point", "frictionless", "point", "point", "point"]
        g = go.Grasp.from_arrays(g0.points, g0.normals, mu=g0.mu, model=models)
        a, b = go.force_closure(g), go.force_closure(g, backend="clarabel")
        used += a.backend == "kernel"
        assert a.is_force_closure == b.is_force_closure
        assert a.margin == pytest.approx(b.margin, abs=1e-7)
        if a.backend == "kernel" and a.is_force_closure:
            assert np.abs(np.cross(a.forces[[0, 2]], g.normals[[0, 2]])).max() < 1e-12   # normal forces only
    assert used >= 15


def test_rank_deficient_goes_to_the_general_path():
    # two point contacts: rank 5 at most (no torque about the line through them)
    g = go.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], [[1, 0, 0], [-1, 0, 0]], mu=0.5)
    r = go.force_closure(g)
    assert r.backend == "clarabel" and r.rank == 5 and not r.is_force_closure


def test_closed_form_two_soft_fingers():
    # leaning by theta: force closure iff tan(theta) < mu; margin for an antipodal pair: 1 (pure squeeze)
    g = go.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], [[1, 0, 0], [-1, 0, 0]], mu=0.5, model="soft",
                             torsion=0.005)
    r = go.force_closure(g)
    assert r.backend == "kernel" and r.margin == pytest.approx(1.0, abs=1e-9)
    assert_witness(g, r)
    for theta, fc in ((0.45, True), (0.48, False)):   # atan(0.5) = 0.4636
        n = [[np.cos(theta), np.sin(theta), 0], [-1, 0, 0]]
        r = go.force_closure(go.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], n, mu=0.5, model="soft",
                                                  torsion=0.005))
        assert r.backend == "kernel" and r.is_force_closure is fc


@pytest.mark.parametrize("scale", [1e-9, 1e-3, 1.0, 1e6])
def test_rigid_motion_scale_and_order(scale):
    rng = np.random.default_rng(7)
    from scipy.spatial.transform import Rotation

    for _ in range(5):
        g = sphere_grasp(rng, 4, "point", spread=0.3)
        ref = go.force_closure(g, backend="clarabel")
        R = Rotation.random(random_state=rng).as_matrix()
        t = 10 * scale * rng.normal(size=3)
        perm = rng.permutation(4)
        moved = go.Grasp.from_arrays(scale * g.points[perm] @ R.T + t, g.normals[perm] @ R.T, mu=g.mu[perm])
        r = go.force_closure(moved)
        assert r.backend == "kernel"
        assert r.is_force_closure == ref.is_force_closure
        assert r.margin == pytest.approx(ref.margin, abs=1e-7, rel=1e-7)
        if not r.is_force_closure:
            # the certificate rotates with the grasp (torques about the moved reference)
            c = r.certificate
            back = np.concatenate([c[:3] @ R, c[3:] @ R])
            w = primitive_wrenches(g)
            w[:, 3:] *= scale   # torques of the scaled grasp
            assert (w @ back / np.linalg.norm(w, axis=1)).min() >= -1e-4


def test_threads_give_the_serial_answers():
    rng = np.random.default_rng(3)
    grasps = [sphere_grasp(rng, 3) for _ in range(60)]
    serial = [go.force_closure(g).margin for g in grasps]
    out: dict[int, list[float]] = {}

    def work(k: int) -> None:
        out[k] = [go.force_closure(g).margin for g in grasps]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(out[k] == serial for k in range(4))


def test_loose_certificates_go_to_the_general_path(monkeypatch):
    # four frictionless contacts, the margin at 0: the barrier's separating wrench misses a dual cone by
    # ~1e-7 (inside the general criterion of 10 tol, but far less accurate than Clarabel's)
    p = [[1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 1, 1], [-1, 0, 0], [1, 1, 0]]
    n = [[0.95782629, 0, -0.28734789], [0, -1, 0], [0, 0, 1], [0, 0.70710678, 0.70710678],
         [-0.95782629, 0, 0.28734789], [0.70710678, 0.70710678, 0]]
    g = go.Grasp.from_arrays(p, n, mu=[0, 1, 0, 0, 0, 1])
    r = go.force_closure(g)
    assert r.backend == "clarabel" and not r.is_force_closure
    assert (primitive_wrenches(g) @ r.certificate).min() >= -1e-8
    monkeypatch.setattr(_kernel_route, "CERTIFICATE_ATOL", np.inf)
    loose = go.force_closure(g)
    assert loose.backend == "kernel" and not loose.is_force_closure
    assert (primitive_wrenches(g) @ loose.certificate).min() < -1e-8
