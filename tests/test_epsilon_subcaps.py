"""Spoiled caps (graspopt.quality._subcaps): where a hull's radial bound can fall short of a level, and the
split of the global part of the regional epsilon bound into caps around them."""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go
from graspopt.quality._hull import hull_facets
from graspopt.quality._subcaps import angles, covering_caps, facet_vertices, spoiled_radii


def ring(m: int, mu: float = 0.5, a: float = 0.05) -> go.Grasp:
    ang = 2 * np.pi * np.arange(m) / m
    n = np.stack([np.cos(ang), np.sin(ang), np.zeros(m)], axis=1)
    return go.Grasp.from_arrays(a * n, n, mu=mu)


def _unit(X):
    return X / np.linalg.norm(X, axis=-1, keepdims=True)


def _polytope(seed: int, D: int = 5, n: int = 60):
    """A random polytope around the origin (points at distance 0.8-1.2) and its checked facets."""
    rng = np.random.default_rng(seed)
    P = _unit(rng.normal(size=(n, D))) * rng.uniform(0.8, 1.2, size=(n, 1))
    return rng, P, hull_facets(P, shrink_first=False)


def _near(rng, centers, radii, per: int):
    """Directions at random angles up to ``radii`` around each unit row of ``centers``."""
    D = centers.shape[1]
    W = rng.normal(size=(len(centers), per, D))
    W -= np.einsum("npd,nd->np", W, centers)[..., None] * centers[:, None, :]
    W = _unit(W)
    t = radii[:, None] * rng.uniform(0, 1, size=(len(centers), per))
    return (np.cos(t)[..., None] * centers[:, None, :] + np.sin(t)[..., None] * W).reshape(-1, D)


@pytest.mark.parametrize("seed", range(5))
def test_support_reaches_the_level_outside_the_spoiled_caps(seed):
    """At a level a little above the inradius, every sampled direction where the support of the points is
    below the level lies in the spoiled cap of a facet below it; outside the covering caps the support is
    at least the level.  Directions are sampled at random and densely around the low facets' normals."""
    rng, P, f = _polytope(seed)
    s = float(np.quantile(f.offsets, 0.05))        # about 5 % of the facets are below the level
    low = f.offsets < s
    alpha = spoiled_radii(f.offsets[low], s)
    U = np.vstack([_unit(rng.normal(size=(40000, P.shape[1]))), _near(rng, f.normals[low], 1.5 * alpha, 300)])
    support = (U @ P.T).max(axis=1)
    short = support < s
    assert short.any()                              # the test looks where the bound can fail
    inside_spoiled = np.zeros(len(U), dtype=bool)
    for n, a in zip(f.normals[low], alpha):       # few low facets: a loop in the test only
        inside_spoiled |= angles(U, n) < a
    assert inside_spoiled[short].all()
    covers = covering_caps(f.normals[low], f.offsets[low], s, max_caps=len(alpha), max_radius=np.pi)
    assert covers is not None
    covered = np.zeros(len(U), dtype=bool)
    for c, r in covers:
        covered |= angles(U, c) <= r
    assert (support[~covered] >= s * (1 - 1e-12)).all()


@pytest.mark.parametrize("seed", range(5))
def test_covering_caps_contain_every_spoiled_cap(seed):
    """The boundary of every spoiled cap lies inside one covering cap, and the caps are never wider than
    ``GROW`` times the widest spoiled cap (plus the padding)."""
    from graspopt.quality import _subcaps

    rng, P, f = _polytope(seed)
    s = float(np.quantile(f.offsets, 0.1))
    low = f.offsets < s
    N, b = f.normals[low], f.offsets[low]
    alpha = spoiled_radii(b, s)
    covers = covering_caps(N, b, s, max_caps=len(b), max_radius=np.pi)
    assert covers is not None and 1 <= len(covers) <= len(b)
    W = rng.normal(size=(len(N), 64, N.shape[1]))
    W -= np.einsum("npd,nd->np", W, N)[..., None] * N[:, None, :]
    W = _unit(W)
    edge = np.cos(alpha)[:, None, None] * N[:, None, :] + np.sin(alpha)[:, None, None] * W
    for k in range(len(N)):
        assert any((angles(edge[k], c) <= r).all() for c, r in covers)
    assert max(r for _, r in covers) <= _subcaps.GROW * alpha.max() + 3 * _subcaps.ANGLE_PAD


def test_covering_caps_refuses_what_it_cannot_localise():
    N = _unit(np.random.default_rng(0).normal(size=(4, 6)))
    assert covering_caps(N, np.array([0.9, 0.9, 0.0, 0.9]), 1.0, 8, 1.0) is None      # origin not inside
    assert covering_caps(N, np.array([0.9, 0.9, 0.5, 0.9]), 1.0, 8, 0.5) is None      # 1.05 rad too wide
    assert covering_caps(N, np.full(4, 0.999), 1.0, 1, 1.0) is None                  # 4 apart, 1 allowed
    assert covering_caps(N[:0], np.zeros(0), 1.0, 8, 1.0) is None
    one = covering_caps(N[:1], np.array([0.999]), 1.0, 8, 1.0)
    assert one is not None and len(one) == 1 and np.allclose(one[0][0], N[0])
    assert one[0][1] == pytest.approx(1.2 * (np.arccos(0.999) + 1e-7), rel=1e-12)   # GROW (arccos + pad)


def test_facet_vertices_are_the_vertices_of_the_facets_in_the_cap():
    rng, P, f = _polytope(3)
    c = f.normals[int(np.argmin(f.offsets))]
    rows = facet_vertices(f.normals, f.simplices, len(P) - 5, c, 0.3)
    near = angles(f.normals, c) <= 0.3
    expect = np.unique(f.simplices[near])
    assert np.array_equal(rows, expect[expect < len(P) - 5])


def test_ring_72_splits_the_global_hull():
    """Five fingers at 72 degrees: the global hull's second build is short of the level only near a few
    directions (6 spoiled caps, at most 0.17 rad); certifying it outside them and giving them caps of their
    own replaces its third build (about 25 000 facets).  About 88 000 facets in all, 112 000 before.  The
    bracket must contain the exact value, between the k = 48 inscribed and circumscribed pyramid values."""
    g = ring(5)
    q = go.quality.epsilon(g, rtol=1e-3)
    inner = go.quality.epsilon(g, cones=("inner", 48), method="hull").value
    outer = go.quality.epsilon(g, cones=("outer", 48), method="hull").value
    assert q.converged and q.upper - q.lower <= 1e-3 * q.upper
    assert q.lower <= outer * (1 + 1e-9) and q.upper >= inner * (1 - 1e-9)
    assert q.facets < 100_000


def _random_grasps(n: int, seed: int):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        m = int(rng.integers(3, 6))
        p = _unit(rng.normal(size=(m, 3)))
        g = go.Grasp.from_arrays(0.05 * p, p + 0.25 * rng.normal(size=(m, 3)), mu=0.5)
        if go.force_closure(g).is_force_closure:
            out.append(g)
    return out


def test_forced_splits_agree_with_the_single_hull(monkeypatch):
    """Random grasps with the regional bound from the start and the global hull split whenever its spoiled
    caps can be covered at all, against one hull of all points: both are certified brackets, so they
    overlap; and the split did happen."""
    from graspopt.quality import _epa

    grasps = _random_grasps(10, seed=11)
    monkeypatch.setattr(_epa, "REGIONAL_POINTS", 10**9)
    single = [go.quality.epsilon(g, rtol=1e-3) for g in grasps]
    monkeypatch.setattr(_epa, "REGIONAL_POINTS", 0)
    monkeypatch.setattr(_epa, "SPLIT_CAPS", 1000)
    monkeypatch.setattr(_epa, "SPLIT_RADIUS", 1.5)
    monkeypatch.setattr(_epa, "SPLIT_COST", 1e9)
    splits = []
    original = _epa._split_global

    def counted(*args):
        out = original(*args)
        splits.append(out is not None)
        return out

    monkeypatch.setattr(_epa, "_split_global", counted)
    split = [go.quality.epsilon(g, rtol=1e-3) for g in grasps]
    assert sum(splits) >= 3
    for a, b in zip(single, split):
        assert b.converged and b.upper - b.lower <= 1e-3 * b.upper
        assert a.upper >= b.lower * (1 - 1e-9) and b.upper >= a.lower * (1 - 1e-9)
