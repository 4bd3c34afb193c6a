"""The regional lower bound of the exact epsilon (graspopt.quality._regions) on symmetric grasps."""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go


def ring(m: int, mu: float = 0.5, a: float = 0.05) -> go.Grasp:
    """m point contacts evenly on a circle of radius a in the xy-plane, normals radial."""
    ang = 2 * np.pi * np.arange(m) / m
    n = np.stack([np.cos(ang), np.sin(ang), np.zeros(m)], axis=1)
    return go.Grasp.from_arrays(a * n, n, mu=mu)


def test_ring_120_is_certified_with_few_facets():
    """Three fingers at 120 degrees: 12 equally weak directions.  One hull of all the samples needed about
    750 000 facets over its rounds; the regional hulls stay far below.  The bracket must contain the
    exact value, which lies between the k = 64 inscribed and circumscribed pyramid values (inner <= exact
    <= outer, both exact polytope values from the full hull)."""
    g = ring(3)
    q = go.quality.epsilon(g, rtol=1e-3)
    inner = go.quality.epsilon(g, cones=("inner", 64), method="hull").value
    outer = go.quality.epsilon(g, cones=("outer", 64), method="hull").value
    assert q.converged and q.lower <= q.upper and q.upper - q.lower <= 1e-3 * q.upper
    assert q.lower <= outer * (1 + 1e-9) and q.upper >= inner * (1 - 1e-9)
    assert q.facets < 75_000       # about 18 000 with the symmetry's image caps (53 000 without)


@pytest.mark.parametrize("m, max_facets", [(5, 160_000), (6, 270_000)])
def test_larger_rings_converge_with_few_facets(m, max_facets):
    q = go.quality.epsilon(ring(m), rtol=1e-3)
    inner = go.quality.epsilon(ring(m), cones=("inner", 48), method="hull").value
    outer = go.quality.epsilon(ring(m), cones=("outer", 48), method="hull").value
    assert q.converged and q.upper - q.lower <= 1e-3 * q.upper
    assert q.lower <= outer * (1 + 1e-9) and q.upper >= inner * (1 - 1e-9)
    # one hull of all points: about 800 000; regional: about 56 000 (m = 5) and 34 000 (m = 6) with the
    # symmetry's image caps (90 000 and 215 000 without)
    assert q.facets < max_facets


def _random_grasps(n: int, seed: int):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        m = int(rng.integers(3, 6))
        p = rng.normal(size=(m, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        g = go.Grasp.from_arrays(0.05 * p, p + 0.25 * rng.normal(size=(m, 3)), mu=0.5)
        if go.force_closure(g).is_force_closure:
            out.append(g)
    return out


def test_regional_and_single_hull_brackets_agree(monkeypatch):
    """The same random grasps with the regional bound forced from the start and with one hull of all
    points throughout (the single-hull method): both are certified brackets, so they must overlap."""
    from graspopt.quality import _epa

    grasps = _random_grasps(12, seed=5)
    monkeypatch.setattr(_epa, "REGIONAL_POINTS", 10**9)
    single = [go.quality.epsilon(g, rtol=1e-3) for g in grasps]
    monkeypatch.setattr(_epa, "REGIONAL_POINTS", 0)
    regional = [go.quality.epsilon(g, rtol=1e-3) for g in grasps]
    for a, b in zip(single, regional):
        assert b.converged and b.upper - b.lower <= 1e-3 * b.upper
        assert a.upper >= b.lower * (1 - 1e-9) and b.upper >= a.lower * (1 - 1e-9)


def test_cap_points_bound_the_support_where_they_must():
    """Far points: support <= 0 on the cap; virtual points: support < s outside every cap, >= s inside."""
    from graspopt.quality._regions import Cap, cap_of, virtual_points

    rng = np.random.default_rng(3)
    v = rng.normal(size=6)
    cap = Cap.around(v, 0.25)
    assert np.allclose(cap.frame @ cap.frame.T, np.eye(5)) and np.allclose(cap.frame @ cap.center, 0)
    U = rng.normal(size=(20000, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    # directions in the cap: rotate towards the centre
    t = rng.uniform(0, 0.25, size=len(U))
    W = U - (U @ cap.center)[:, None] * cap.center
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    inside = np.cos(t)[:, None] * cap.center + np.sin(t)[:, None] * W
    F = cap.far_points(1.0)
    assert (inside @ F.T).max() <= 1e-12
    s = 0.3
    V = virtual_points([cap], s)
    outside = U[cap_of([cap], U) < 0]
    assert (outside @ V.T).max() < s and (inside @ V.T).min() >= s * (1 - 1e-12)


def _cap_directions(cap, rng, n: int, radius: float):
    """n unit directions in the cap of angular radius ``radius`` around ``cap.center``, half of them on its
    boundary (where the radial bound is tightest)."""
    W = rng.normal(size=(n, len(cap.center))) @ cap.frame.T @ cap.frame
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    t = np.where(np.arange(n) % 2 == 0, radius, rng.uniform(0, radius, size=n))
    return np.cos(t)[:, None] * cap.center + np.sin(t)[:, None] * W


@pytest.mark.parametrize("seed", range(6))
def test_cap_radial_bound_holds_on_the_cap(seed):
    """A local hull of random points near the cap's direction plus its far points: at every sampled
    direction of the cap, the support of the real points is at least the radial bound (the smallest
    enlarged offset), and that bound is at least the plain smallest offset.  A bound that forgot the
    clamp at ``theta < r`` or used ``cos(theta)`` would exceed the support at boundary directions."""
    from graspopt.quality._hull import hull_facets
    from graspopt.quality._regions import Cap

    rng = np.random.default_rng(seed)
    D = 6
    v = rng.normal(size=D)
    cap = Cap.around(v, 0.25)
    Q = cap.center + 0.35 * rng.normal(size=(40, D))     # a cloud around the center, at distance about 1
    far = cap.far_points(float(np.linalg.norm(Q, axis=1).max()))
    f = hull_facets(np.vstack([Q, far]))
    bound = cap.bound_offsets(f.normals, f.offsets)
    lower = float(bound.min())
    assert lower >= float(f.offsets.min())
    # random directions of the cap, the facet normals inside it (where the support equals the offset), and
    # the cap's closest direction to every facet normal outside it (where the radial bound is tightest)
    theta = np.arccos(np.clip(f.normals @ cap.center, -1, 1))
    W = f.normals - np.outer(f.normals @ cap.center, cap.center)
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    nearest = np.cos(cap.radius) * cap.center + np.sin(cap.radius) * W[theta > cap.radius]
    U = np.vstack([_cap_directions(cap, rng, 40000, cap.radius), f.normals[theta <= cap.radius], nearest])
    support = (U @ Q.T).max(axis=1)
    assert lower > 0 and support.min() >= lower * (1 - 1e-9)
    # facet by facet: the enlarged offset never exceeds b / (n . u) at a direction u of the cap
    dots = f.normals @ U.T
    ratio = np.where(dots > 0, f.offsets[:, None] / np.where(dots > 0, dots, 1.0), np.inf).min(axis=1)
    assert (bound <= ratio * (1 + 1e-9)).all()


def test_cap_bound_offsets_closed_form():
    """b / cos(max(0, theta - r)); unchanged inside the cap; inf beyond 90 degrees from it; b <= 0 kept."""
    from graspopt.quality._regions import Cap

    cap = Cap.around(np.eye(6)[0], 0.25)
    ang = np.array([0.0, 0.2, 0.25, 0.5, 1.0, 0.25 + np.pi / 2 + 1e-6, 0.5])
    N = np.cos(ang)[:, None] * np.eye(6)[0] + np.sin(ang)[:, None] * np.eye(6)[1]
    b = np.array([1.0, 1.0, 1.0, 1.0, 2.0, 1.0, -0.5])
    out = cap.bound_offsets(N, b)
    expect = [1.0, 1.0, 1.0, 1 / np.cos(0.25), 2 / np.cos(0.75), np.inf, -0.5]
    assert np.allclose(out[:5], expect[:5], rtol=1e-12) and out[5] == np.inf and out[6] == -0.5
