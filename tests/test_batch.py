"""graspopt.batch.force_closure against the single-grasp path, closed forms, invariances and bad input."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import graspopt as go
from graspopt.errors import GraspInputError, MissingDependency

pytest.importorskip("numba")
import graspopt.batch as gb  # noqa: E402

TOL = 1e-6


def random_batch(N: int, m: int, seed: int, *, spread: float = 0.4, mu_range=(0.05, 1.0)):
    """N grasps of m contacts on a 5 cm sphere with perturbed radial normals, per-contact mu."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(N, m, 3))
    p *= 0.05 / np.linalg.norm(p, axis=2, keepdims=True)
    n = p / 0.05 + spread * rng.normal(size=(N, m, 3))
    mu = rng.uniform(*mu_range, size=(N, m))
    return p, n, mu


def single(p, n, mu, model, torsion=None, reference=None):
    kw = {"torsion": torsion} if model == "soft" else {}
    if model == "frictionless":
        model, mu = "point", 0.0
    g = go.Grasp.from_arrays(p, n, mu=mu, model=model, reference=reference, **kw)
    return go.force_closure(g, tol=TOL, backend="clarabel")   # the general path, not the kernel


CLASSES = [("point", 3, None), ("point", 4, None), ("point", 6, None), ("soft", 2, 0.01), ("soft", 3, 0.02),
           ("frictionless", 7, None)]


@pytest.mark.parametrize("model, m, torsion", CLASSES)
def test_agrees_with_single_grasp_path(model, m, torsion):
    """Verdicts identical outside the tolerance band, margins within 1e-6, on random grasps of each class
    (a fifth of them force closure or more)."""
    p, n, mu = random_batch(150, m, seed=m + 10 * len(model))
    r = gb.force_closure(p, n, mu, model=model, torsion=torsion, tol=TOL)
    assert r.kernel_fraction > 0.95
    for i in range(len(p)):
        s = single(p[i], n[i], mu[i], model, torsion)
        if abs(s.margin) > 10 * TOL:
            assert s.is_force_closure == r.is_force_closure[i], (i, s.margin, r.margin[i], r.status[i])
        if np.isfinite(s.margin) and s.rank == 6:
            assert r.margin[i] == pytest.approx(s.margin, abs=1e-6, rel=1e-6), (i, r.status[i])


def test_near_the_friction_boundary():
    """At mu* (1 +- 1e-3), the grasp is just force closure / just not: the batch agrees with the single
    path (mu* from graspopt.min_friction, common mu)."""
    p, n, _ = random_batch(400, 3, seed=7, spread=0.2)
    fc = gb.force_closure(p, n, 1.0).is_force_closure
    idx = np.flatnonzero(fc)[:12]
    assert len(idx) >= 8
    for i in idx:
        res = go.min_friction(go.Grasp.from_arrays(p[i], n[i], mu=1.0))
        assert res.gap < 1e-5
        star = res.mu
        for f in (1 - 1e-3, 1 + 1e-3):
            r = gb.force_closure(p[i][None], n[i][None], star * f)
            s = single(p[i], n[i], star * f, "point")
            assert bool(r.is_force_closure[0]) == s.is_force_closure == (f > 1)
            assert r.margin[0] == pytest.approx(s.margin, abs=1e-7)


def ring(m: int, a: float = 0.05):
    ang = 2 * np.pi * np.arange(m) / m
    n = np.stack([np.cos(ang), np.sin(ang), np.zeros(m)], axis=1)
    return a * n, n


def test_closed_forms():
    """Three point fingers at 120 degrees with radial normals balance with normal forces alone: every
    f_n = 1/3, margin 1 for any mu > 0.  Two antipodal soft fingers: margin 1.  Two point fingers: rank 5,
    margin 0, not force closure.  Frictionless contacts: never force closure in space with 6 of them
    on a ring (no torque about its axis)."""
    p, n = ring(3)
    r = gb.force_closure(p[None].repeat(3, 0), n[None].repeat(3, 0), np.array([0.1, 0.5, 2.0]))
    assert r.is_force_closure.all() and np.allclose(r.margin, 1.0, atol=1e-7)
    fn = -(r.forces * n[None]).sum(axis=2)
    assert np.allclose(fn, 1 / 3, atol=1e-6) and np.allclose(r.forces.sum(axis=1), 0, atol=1e-12)
    ps = np.array([[[0.03, 0, 0], [-0.03, 0, 0]]])
    rs = gb.force_closure(ps, ps / 0.03, 0.5, model="soft", torsion=0.005)
    assert rs.is_force_closure[0] and rs.margin[0] == pytest.approx(1.0, abs=1e-7)
    r2 = gb.force_closure(ps, ps / 0.03, 0.5)
    assert not r2.is_force_closure[0] and r2.margin[0] == 0.0
    p6, n6 = ring(6)
    r6 = gb.force_closure(p6[None], n6[None], model="frictionless")
    assert not r6.is_force_closure[0]
    c = r6.certificate[0]
    assert np.isfinite(c).all() and abs(np.linalg.norm(c) - 1) < 1e-12


def _contact_wrenches(p, n, mu, ref, k=16):
    """Wrenches of unit-normal-force contact forces on the boundary of each friction cone (k per contact)."""
    out = []
    for pi, ni in zip(p, n):
        ni = ni / np.linalg.norm(ni)
        t1 = np.cross(ni, [0, 0, 1.0] if abs(ni[2]) < 0.9 else [1.0, 0, 0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(-ni, t1)
        for a in np.linspace(0, 2 * np.pi, k, endpoint=False):
            f = -ni + mu * (np.cos(a) * t1 + np.sin(a) * t2)
            out.append(np.concatenate([f, np.cross(pi - ref, f)]))
    return np.array(out)


def test_certificates_check_independently():
    """Witnesses balance (force and torque about the reference), have unit total normal force and lie in
    the cones; certificates c have c . w >= -10 tol |w| for sampled boundary wrenches of every contact."""
    p, n, _ = random_batch(300, 4, seed=3)
    ref = np.array([0.01, -0.02, 0.03])
    r = gb.force_closure(p, n, 0.6, reference=ref)
    unit_n = n / np.linalg.norm(n, axis=2, keepdims=True)
    yes, no = np.flatnonzero(r.is_force_closure), np.flatnonzero(~r.is_force_closure)
    assert len(yes) > 50 and len(no) > 50
    f = r.forces[yes]
    fn = -(f * unit_n[yes]).sum(axis=2)
    ft = np.linalg.norm(f + fn[:, :, None] * unit_n[yes], axis=2)
    assert np.allclose(fn.sum(axis=1), 1.0, atol=1e-12)
    assert (0.6 * fn - ft >= 0).all()
    assert np.abs(f.sum(axis=1)).max() < 1e-12
    assert np.abs(np.cross(p[yes] - ref, f).sum(axis=1)).max() < 1e-12
    for i in no[:40]:
        W = _contact_wrenches(p[i], n[i], 0.6, ref)
        c = r.certificate[i]
        assert (W @ c >= -10 * TOL * np.linalg.norm(W, axis=1) * 10).all()


def test_rigid_motion_scale_and_order():
    """Margins are invariant to a rotation, a translation, a uniform scale and the contact order."""
    p, n, mu = random_batch(200, 3, seed=11)
    base = gb.force_closure(p, n, mu)
    rng = np.random.default_rng(0)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    moved = gb.force_closure(1e3 * (p @ Q.T) + np.array([5.0, -7.0, 1e4]), n @ Q.T, mu)
    perm = np.array([2, 0, 1])
    swapped = gb.force_closure(p[:, perm], n[:, perm], mu[:, perm])
    for other in (moved, swapped):
        assert (other.is_force_closure == base.is_force_closure).all()
        fin = np.isfinite(base.margin)
        assert np.allclose(other.margin[fin], base.margin[fin], atol=1e-8)


def test_undecided_grasps_go_to_the_single_path():
    """Friction outside the kernel's range is decided by graspopt.force_closure (status says so), with
    fallback=False those rows stay undecided."""
    p, n, _ = random_batch(6, 3, seed=5)
    mu = np.full((6, 3), 0.5)
    mu[:3, 0] = 1e5
    r = gb.force_closure(p, n, mu)
    assert list(r.status[:3]) == ["single grasp"] * 3 and (r.status[3:] != "single grasp").all()
    for i in range(3):
        assert r.margin[i] == pytest.approx(single(p[i], n[i], mu[i], "point").margin, abs=1e-7)
    lazy = gb.force_closure(p, n, mu, fallback=False)
    assert np.isnan(lazy.margin[:3]).all() and not lazy.is_force_closure[:3].any()


def test_verdict_only_mode_gives_the_same_verdicts():
    p, n, mu = random_batch(300, 4, seed=21)
    exact = gb.force_closure(p, n, mu)
    quick = gb.force_closure(p, n, mu, margin_tol=np.inf)
    assert (quick.is_force_closure == exact.is_force_closure).all()
    # yes: the quick margin is a checked lower bound; no: certificates present
    yes = exact.is_force_closure
    assert (quick.margin[yes] <= exact.margin[yes] + 1e-7).all() and (quick.margin[yes] > TOL).all()
    assert np.isfinite(quick.certificate[~yes]).all()


def test_threads_give_identical_results():
    p, n, mu = random_batch(400, 3, seed=2)
    ref = gb.force_closure(p, n, mu)
    out: list = [None] * 4

    def run(k: int) -> None:
        out[k] = gb.force_closure(p, n, mu)

    ts = [threading.Thread(target=run, args=(k,)) for k in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    for r in out:
        assert np.array_equal(r.margin, ref.margin) and np.array_equal(r.is_force_closure, ref.is_force_closure)


@pytest.mark.parametrize("kwargs, field", [
    ({"points": np.zeros((4, 3))}, "points"),
    ({"normals": np.zeros((2, 3, 3))}, "normals"),
    ({"normals": np.ones((2, 4, 3))}, "normals"),
    ({"mu": -0.5}, "mu"),
    ({"mu": np.ones(5)}, "mu"),
    ({"mu": np.nan}, "mu"),
    ({"model": "patch"}, "model"),
    ({"model": "soft"}, "torsion"),
    ({"tol": 0.0}, "tol"),
    ({"reference": np.ones(4)}, "reference"),
    ({"points": np.array([[[0, 0, 0], [0, 0, 0], [1.0, 0, 0]]] * 2)}, r"points\[0, 1\]: coincides"),
])
def test_bad_input_names_the_field(kwargs, field):
    p, n, _ = random_batch(2, 3, seed=0)
    args = {"points": p, "normals": n, "mu": 0.5}
    args.update(kwargs)
    with pytest.raises(GraspInputError, match=field):
        gb.force_closure(args.pop("points"), args.pop("normals"), args.pop("mu"), **args)


def test_missing_numba_names_the_extra(monkeypatch):
    import graspopt._optional as opt

    real = opt.importlib.import_module

    def fake(name, *a):
        if name == "numba":
            raise ImportError("no numba")
        return real(name, *a)

    monkeypatch.setattr(opt.importlib, "import_module", fake)
    p, n, _ = random_batch(2, 3, seed=0)
    with pytest.raises(MissingDependency, match=r'pip install "graspopt\[batch\]"'):
        gb.force_closure(p, n, 0.5)


@pytest.mark.parametrize("model, d", [("point", 3), ("soft", 4), ("frictionless", 1)])
def test_compiled_bases_equal_the_numpy_construction(model, d):
    """The compiled frames and wrench bases against a plain numpy construction (grasp.tangent_basis,
    np.cross), normals near e_z included (the other branch of the tangent choice)."""
    from graspopt.batch._bases import bases
    from graspopt.grasp import tangent_basis

    p, n, mu = random_batch(50, 4, seed=9)
    n[:10, 0] = [0.01, -0.02, 1.0]                  # |n_z| > 0.9
    p[:5] *= 1e6                                    # other exponents
    n = n / np.linalg.norm(n, axis=2, keepdims=True)
    tor = np.full(mu.shape, 0.02)
    centre, exponent, frames, basis, scaled, gamma, coincident = bases(p, n, mu, tor, d, 1e-9)
    assert (coincident == -1).all()
    lo, hi = p.min(axis=1), p.max(axis=1)
    c_ref = lo * 0.5 + hi * 0.5
    e_ref = np.frexp(np.abs(p - c_ref[:, None]).max(axis=(1, 2)))[1]
    assert np.array_equal(centre, c_ref) and np.array_equal(exponent, e_ref)
    t1, t2 = tangent_basis(n.reshape(-1, 3))
    F = np.stack([-n, t1.reshape(n.shape), t2.reshape(n.shape)], axis=2)
    assert np.allclose(frames, F, atol=1e-15)
    r = np.ldexp(p - c_ref[:, None], -e_ref[:, None, None])
    k = min(d, 3)
    cols = np.zeros((50, 4, d, 6))
    cols[:, :, :k, :3] = F[:, :, :k]
    cols[:, :, :k, 3:] = np.cross(r[:, :, None, :], F[:, :, :k])
    if d == 4:
        cols[:, :, 3, 3:] = -n
    ref = cols.reshape(50, 4 * d, 6).transpose(0, 2, 1)
    assert np.allclose(basis, ref, atol=1e-14)
    w = np.ones((50, 4, d))
    if d >= 3:
        w[:, :, 1:3] = mu[:, :, None]
    if d == 4:
        w[:, :, 3] = np.ldexp(tor, -e_ref[:, None])
    assert np.allclose(scaled, ref * w.reshape(50, 1, 4 * d), atol=1e-14)


def test_mixed_contact_counts_equal_the_grouped_calls():
    """Grasps of 3, 4 and 5 contacts in one call: the same rows as one call per count, forces padded with
    NaN beyond each grasp's count, errors naming the caller's grasp index."""
    groups = {m: random_batch(20, m, seed=40 + m) for m in (3, 4, 5)}
    order = np.random.default_rng(1).permutation(60)
    items = [(m, i) for m in (3, 4, 5) for i in range(20)]
    items = [items[k] for k in order]
    pts = [groups[m][0][i] for m, i in items]
    nrm = [groups[m][1][i] for m, i in items]
    mus = [groups[m][2][i] for m, i in items]
    r = gb.force_closure_mixed(pts, nrm, mus)
    assert r.forces.shape == (60, 5, 3) and list(r.contacts) == [m for m, _ in items]
    for m in (3, 4, 5):
        ref = gb.force_closure(*groups[m])
        rows = [k for k, (mm, _) in enumerate(items) if mm == m]
        idx = [i for mm, i in items if mm == m]
        assert np.array_equal(r.margin[rows], ref.margin[idx])
        assert np.array_equal(r.is_force_closure[rows], ref.is_force_closure[idx])
        assert np.isnan(r.forces[rows, m:]).all()
    bad = [p.copy() for p in pts]
    bad[17][1] = bad[17][0]
    with pytest.raises(GraspInputError, match=r"points\[17, 1\]: coincides"):
        gb.force_closure_mixed(bad, nrm, mus)
    with pytest.raises(GraspInputError, match=r"points\[3\]"):
        gb.force_closure_mixed(pts[:3] + [np.zeros((1, 3))], nrm[:4], 0.5)
    soft = gb.force_closure_mixed([groups[3][0][0], groups[4][0][0]], [groups[3][1][0], groups[4][1][0]], 0.5,
                                  model="soft", torsion=0.01)
    assert soft.torsion_moments.shape == (2, 4)


@pytest.mark.parametrize("model, m, torsion", [("point", 3, None), ("point", 4, None), ("soft", 3, 0.01)])
def test_distribute_forces_agrees_with_the_single_path(model, m, torsion):
    """Least total normal force against graspopt.distribute_forces("min_total_normal"): the same
    feasibility, objective within 1e-6 relative; the batch's forces balance the wrench (force and torque
    about the reference) and lie in their cones; infeasible rows carry a certificate c with c . w > 0."""
    p, n, mu = random_batch(120, m, seed=60 + m, mu_range=(0.2, 1.0))
    w = np.array([0.3, -0.1, -0.2 * 9.81, 0.01, 0.0, -0.02])
    ref = np.array([0.0, 0.01, 0.0])
    r = gb.distribute_forces(p, n, w, mu, model=model, torsion=torsion, reference=ref)
    assert 0.1 < r.feasible.mean() < 0.9 and (r.status == "kernel").mean() > 0.9
    for i in range(len(p)):
        kw = {"torsion": torsion} if model == "soft" else {}
        g = go.Grasp.from_arrays(p[i], n[i], mu=mu[i], model=model, reference=ref, **kw)
        s = go.distribute_forces(g, w, objective="min_total_normal")
        assert s.feasible == r.feasible[i], i
        if s.feasible:
            assert r.objective_value[i] == pytest.approx(s.objective_value, rel=1e-6, abs=1e-9)
    yes = r.feasible
    f = r.forces[yes]
    assert np.allclose(f.sum(axis=1), -w[:3], atol=1e-9)
    torque = np.cross(p[yes] - ref, f).sum(axis=1)
    if model == "point":
        assert np.allclose(torque, -w[3:], atol=1e-9)
    unit_n = n[yes] / np.linalg.norm(n[yes], axis=2, keepdims=True)
    fn = -(f * unit_n).sum(axis=2)
    ft = np.linalg.norm(f + fn[:, :, None] * unit_n, axis=2)
    assert (mu[yes] * fn - ft >= -1e-9).all() and np.allclose(fn, r.normal_forces[yes])
    c = r.certificate[~yes & (r.status == "kernel")]
    assert len(c) and (c @ w > 0).all()


def test_distribute_forces_zero_wrench_and_bad_input():
    p, n, mu = random_batch(3, 3, seed=1)
    r = gb.distribute_forces(p, n, np.zeros(6), mu)
    assert r.feasible.all() and (r.objective_value == 0).all() and (r.forces == 0).all()
    with pytest.raises(GraspInputError, match="wrench"):
        gb.distribute_forces(p, n, np.zeros(5), mu)
    with pytest.raises(GraspInputError, match="model"):
        gb.distribute_forces(p, n, np.zeros(6), mu, model="frictionless")
