"""min_friction, distribute_forces and wrench_resistance do not depend on the scale, position or
orientation of the grasp, on a far torque reference or on the contact order (normalised frame)."""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go

MU = 0.5
# (scale, translation, far reference offset): each combined with a rotation and a contact permutation
MOVES = [(1e-12, 3e-12, 0.0), (1e-12, 0.0, 1e-6), (1e-200, 2e-200, 0.0), (1e-6, 0.0, 0.0),
         (1e6, -4e7, 0.0), (1.0, 0.0, 1e6), (1e150, 1e151, 0.0), (1e150, 0.0, 1e156)]


def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _base(m: int = 4, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Points on the unit sphere, outward normals tilted from the radial direction."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(m, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    n = p - 0.2 * rng.normal(size=(m, 3))
    return p, n / np.linalg.norm(n, axis=1, keepdims=True)


def _moved(p: np.ndarray, n: np.ndarray, move: tuple[float, float, float], k: int, mu: float = MU,
           **kw: object) -> tuple[go.Grasp, np.ndarray, np.ndarray, float]:
    """The grasp scaled by s, rotated, translated, reordered, with the reference at centroid + far offset.

    Returns the grasp, the rotation, the permutation and s.
    """
    s, shift, far = move
    R = _rotation(k)
    perm = np.random.default_rng(k).permutation(len(p))
    pts = s * (p[perm] @ R.T) + shift
    ref = s * (p.mean(axis=0) @ R.T) + shift + far * (R @ np.array([0.6, 0.0, 0.8]))
    g = go.Grasp.from_arrays(pts, n[perm] @ R.T, mu=mu, reference=ref, **kw)  # type: ignore[arg-type]
    return g, R, perm, s


def _world_wrench(R: np.ndarray, s: float, w: np.ndarray, far: float, g: go.Grasp) -> np.ndarray:
    """The scale-1 wrench ``w`` (torque about the centroid) seen in the moved grasp (torque about its reference)."""
    f, t = R @ w[:3], s * (R @ w[3:])
    lever = g.points.mean(axis=0) - g.reference     # centroid relative to the (far) reference
    return np.concatenate([f, t + np.cross(lever, f)]) if far else np.concatenate([f, t])


def _dual_margins(g: go.Grasp, c: np.ndarray, mu: float) -> np.ndarray:
    """``g_n - mu ||g_t||`` of ``G_i' c`` per point contact, relative to ``|G_i' c|`` (>= 0: in the dual cone)."""
    gi = (g.grasp_map().T @ c).reshape(-1, 3)
    gn = -(gi * g.normals).sum(axis=1)
    gt = gi + gn[:, None] * g.normals
    return (gn - mu * np.linalg.norm(gt, axis=1)) / np.maximum(np.linalg.norm(gi, axis=1), 1e-300)


def test_min_friction_force_closure_invariant() -> None:
    """mu and its certified bracket; the certificate is in every dual cone of the world grasp at ``lower``."""
    p, n = _base()
    ref = go.min_friction(go.Grasp.from_arrays(p, n, mu=MU))
    assert 0.1 < ref.mu < 0.2 and ref.gap < 1e-6
    for k, move in enumerate(MOVES):
        g, _, _, _ = _moved(p, n, move, k)
        r = go.min_friction(g)
        assert r.gap < 1e-6, move
        assert r.mu == pytest.approx(ref.mu, rel=2e-6), move
        # both brackets are certified to contain mu*: they overlap
        assert r.lower <= ref.mu * (1 + 1e-9) and ref.lower <= r.mu * (1 + 1e-9), move
        assert r.certificate is not None and _dual_margins(g, r.certificate, r.lower).min() >= -1e-7, move


def test_min_friction_certificate_separates_in_the_world() -> None:
    """A grasp that no friction closes: the certificate is orthogonal to every contact wrench of the world grasp."""
    p = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    n = p.copy()
    for k, move in enumerate(MOVES):
        g, _, _, _ = _moved(p, n, move, k)
        r = go.min_friction(g)
        assert r.mu == np.inf and r.certificate is not None, move
        c = r.certificate
        assert np.linalg.norm(c) == pytest.approx(1.0), move
        gi = (g.grasp_map().T @ c).reshape(-1, 3)
        # two hard fingers on a line: G_i' c = 0, relative to the size of its terms
        scale = np.abs(g.grasp_map()).max(axis=1) @ np.abs(c)
        assert np.abs(gi).max() <= 1e-9 * scale, move


def test_min_friction_wrench_invariant() -> None:
    p, n = _base()
    w = np.array([0.2, 0.0, -1.0, 0.1, -0.05, 0.02])   # torque about the centroid at scale 1
    ref = go.min_friction(go.Grasp.from_arrays(p, n, mu=MU), wrench=w)
    assert 0.05 < ref.mu < 2.0 and ref.mu / ref.lower - 1 < 2e-6
    for k, move in enumerate(MOVES):
        g, R, _, s = _moved(p, n, move, k)
        ww = _world_wrench(R, s, w, move[2], g)
        r = go.min_friction(g, wrench=ww)
        assert r.mu == pytest.approx(ref.mu, rel=5e-6), move
        assert r.lower <= ref.mu * (1 + 1e-9) and ref.lower <= r.mu * (1 + 1e-9), move
        # Farkas certificate at lower: c . w_ext > 0 while c is in every dual cone there
        c = r.certificate
        assert c is not None and c @ ww > 0 and _dual_margins(g, c, r.lower).min() >= -1e-7, move


def _distribution_case(g1: go.Grasp, g: go.Grasp, w: np.ndarray, ww: np.ndarray, R: np.ndarray,
                       perm: np.ndarray) -> None:
    for objective in ("min_total_normal", "min_max_normal", "min_norm"):
        ref = go.distribute_forces(g1, w, objective=objective)
        r = go.distribute_forces(g, ww, objective=objective)
        assert ref.feasible and r.feasible
        assert r.objective_value == pytest.approx(ref.objective_value, rel=1e-6)
        f = r.forces
        bal = g.grasp_map() @ f.ravel() + ww
        assert np.abs(bal[:3]).max() <= 1e-7 * np.abs(f).sum()
        assert np.abs(bal[3:]).max() <= 1e-7 * (np.abs(g.grasp_map()[3:]) @ np.abs(f.ravel())).max()
        if objective == "min_norm":   # strictly convex: the forces themselves are unique
            assert f == pytest.approx(ref.forces[perm] @ R.T, abs=1e-5 * np.abs(ref.forces).max())
    lim = go.distribute_forces(g1, w, objective="max_margin", max_normal_force=5.0)
    r = go.distribute_forces(g, ww, objective="max_margin", max_normal_force=5.0)
    assert r.feasible and r.objective_value == pytest.approx(lim.objective_value, rel=1e-6)
    assert r.normal_forces.max() <= 5.0 * (1 + 1e-8)


def test_distribute_forces_invariant() -> None:
    """Objective values, unique (min_norm) forces and balance at the world grasp, pure force and with torque."""
    p, n = _base()
    g1 = go.Grasp.from_arrays(p, n, mu=MU)
    for k, move in enumerate(MOVES):
        g, R, perm, s = _moved(p, n, move, k)
        for w in (np.array([0, 0, -1.0, 0, 0, 0]), np.array([0.3, -0.2, -1.0, 0.05, 0.1, -0.08])):
            try:
                _distribution_case(g1, g, w, _world_wrench(R, s, w, move[2], g), R, perm)
            except AssertionError as exc:
                raise AssertionError(f"{move}, {w}") from exc


def test_distribute_forces_certificate_invariant() -> None:
    """Low friction cannot hold the weight: checked Farkas certificate against the world wrench and cones."""
    p, n = _base()
    mu = 0.1   # below mu* (about 0.158) for this wrench
    w = np.array([0.2, 0.0, -1.0, 0.1, -0.05, 0.02])
    assert not go.distribute_forces(go.Grasp.from_arrays(p, n, mu=mu), w).feasible
    for k, move in enumerate(MOVES):
        g, R, _, s = _moved(p, n, move, k, mu=mu)
        ww = _world_wrench(R, s, w, move[2], g)
        for kw in ({}, {"max_normal_force": 100.0}):
            r = go.distribute_forces(g, ww, **kw)  # type: ignore[arg-type]
            assert not r.feasible and r.certificate is not None, move
            c = r.certificate
            assert c @ ww > 0, move                            # c . w_ext > 0 ...
            dm = _dual_margins(g, c, mu)
            if not kw:
                assert dm.min() >= -1e-7, move                 # ... while c . (G f) >= 0 for admissible f
            else:                                              # ... or >= -sum f_max max(0, -dm_i)
                gi = np.linalg.norm((g.grasp_map().T @ c).reshape(-1, 3), axis=1)
                assert c @ ww > 100.0 * (np.maximum(0.0, -dm) * gi).sum(), move


def test_wrench_resistance_invariant() -> None:
    p, n = _base()
    w = np.array([0.2, 0.0, -1.0, 0.0, 0.0, 0.0])
    ref = go.wrench_resistance(go.Grasp.from_arrays(p, n, mu=MU), w)
    assert ref.value > 0.1
    for k, move in enumerate(MOVES):
        g, R, _, s = _moved(p, n, move, k)
        ww = _world_wrench(R, s, w, move[2], g)
        r = go.wrench_resistance(g, ww)
        big = np.abs(ww).max()
        ratio = big * np.linalg.norm(ww / big) / np.linalg.norm(w)   # |ww| / |w| without overflow
        # the largest multiple of the direction resisted, value / |direction|, is what is invariant
        assert r.value / ratio == pytest.approx(ref.value, rel=1e-6), move
        assert r.dual_bound / ratio == pytest.approx(ref.dual_bound, rel=1e-6), move
        u = ww / big / np.linalg.norm(ww / big)
        assert np.abs(g.grasp_map()[:3] @ r.forces.ravel() + r.value * u[:3]).max() <= 1e-6 * (1 + r.value), move


def test_soft_torsion_moments_scale() -> None:
    """Soft fingers: torsional moments scale with s (N m); min_norm's objective does not."""
    p, n = _base(3, seed=4)
    w = np.array([0, 0, -1.0, 0, 0, 0])
    g1 = go.Grasp.from_arrays(p, n, mu=MU, model="soft", torsion=0.3)
    ref = go.distribute_forces(g1, w, objective="min_norm")
    for s in (1e-12, 1e150):
        g = go.Grasp.from_arrays(s * p, n, mu=MU, model="soft", torsion=0.3 * s)
        r = go.distribute_forces(g, w, objective="min_norm")
        assert r.feasible == ref.feasible
        if ref.feasible:
            assert r.objective_value == pytest.approx(ref.objective_value, rel=1e-6)
            assert r.torsion_moments == pytest.approx(s * ref.torsion_moments, abs=1e-6 * s)
        fc1, fc = go.min_friction(g1), go.min_friction(g)
        assert fc.mu == pytest.approx(fc1.mu, rel=2e-6)
        if fc1.torsion_moments is not None:
            assert fc.torsion_moments is not None
            assert np.abs(fc.torsion_moments).max() <= 10 * s


def test_quality_metrics_invariant() -> None:
    """Metrics measuring torques per torque scale: the default scale follows the grasp down to 1e-160 m."""
    from graspopt import quality as q

    p, n = _base()
    g1 = go.Grasp.from_arrays(p, n, mu=MU)
    metrics = [lambda g: q.epsilon(g).value, lambda g: q.epsilon(g, norm="Linf").value,
               lambda g: q.volume(g).value, lambda g: q.isotropy(g).value,
               lambda g: q.min_singular_value(g).value, lambda g: q.min_weight(g).value]
    ref = [f(g1) for f in metrics]
    assert min(ref) > 0.05
    for s in (1e-13, 1e-160, 1e150):
        g = go.Grasp.from_arrays(s * p, n, mu=MU)
        assert q.default_torque_scale(g) == pytest.approx(s * q.default_torque_scale(g1), rel=1e-12)
        assert [f(g) for f in metrics] == pytest.approx(ref, rel=1e-6), s


def test_task_resistance_invariant() -> None:
    """Task polytopes and ellipsoids whose torques scale with the grasp (about a moved reference)."""
    from graspopt import quality as q

    p, n = _base()
    V = np.vstack([np.eye(6), -np.eye(6)[:3]]) * np.array([1, 1, 1, 0.1, 0.1, 0.1])
    A = np.diag([1.0, 0.5, 0.5, 0.05, 0.05, 0.1])
    c0 = np.array([0, 0, -0.5, 0.01, 0, 0])
    g1 = go.Grasp.from_arrays(p, n, mu=MU)
    ref_v = q.task_resistance(g1, V).value
    ref_e = q.task_resistance(g1, q.TaskEllipsoid(c0, A)).value
    assert ref_v > 0.05 and ref_e > 0.05
    for k, move in enumerate(MOVES):
        g, R, _, s = _moved(p, n, move, k)
        Vw = np.array([_world_wrench(R, s, v, move[2], g) for v in V])
        cw = _world_wrench(R, s, c0, move[2], g)
        Aw = np.array([_world_wrench(R, s, a, move[2], g) for a in A.T]).T   # the map is linear
        assert q.task_resistance(g, Vw).value == pytest.approx(ref_v, rel=1e-6), move
        assert q.task_resistance(g, q.TaskEllipsoid(cw, Aw)).value == pytest.approx(ref_e, rel=1e-6), move


def test_planar_invariant() -> None:
    """Planar grasps: the torque is a scalar, scaling with s; translated by 2 s."""
    p = np.array([[1.0, 0.1], [-0.9, 0.2], [0.1, -1.0]])
    n = p / np.linalg.norm(p, axis=1, keepdims=True) + np.array([[0, 0.2], [0.1, 0], [0.2, 0]])
    w = np.array([0.1, -1.0, 0.05])
    g1 = go.Grasp.from_arrays(p, n, mu=0.4)
    ref = (go.distribute_forces(g1, w).objective_value, go.min_friction(g1).mu, go.wrench_resistance(g1, w).value)
    for s in (1e-13, 1e-200, 1e150):
        g = go.Grasp.from_arrays(s * p + 2 * s, n, mu=0.4)
        ws = np.array([w[0], w[1], s * w[2]])
        ratio = np.hypot(np.hypot(ws[0], ws[1]), ws[2]) / np.linalg.norm(w)
        got = (go.distribute_forces(g, ws).objective_value, go.min_friction(g).mu,
               go.wrench_resistance(g, ws).value / ratio)
        assert got == pytest.approx(ref, rel=2e-6), s
