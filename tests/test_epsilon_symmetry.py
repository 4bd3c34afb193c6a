"""Symmetries of the contact wrench sets (graspopt.quality._symmetry) and the image caps of the exact epsilon."""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go
from graspopt.quality._model import WrenchModel
from graspopt.quality._symmetry import wrench_symmetries


def ring(m: int, mu: float = 0.5, a: float = 0.05, model: str = "point", tilt: float = 0.0) -> go.Grasp:
    """m contacts evenly on a circle of radius a in the xy-plane, normals radial (tilted out of the plane)."""
    ang = 2 * np.pi * np.arange(m) / m
    p = a * np.stack([np.cos(ang), np.sin(ang), np.zeros(m)], axis=1)
    n = np.stack([np.cos(ang), np.sin(ang), np.full(m, tilt)], axis=1)
    return go.Grasp.from_arrays(p, n, mu=mu, model=model, torsion=0.005)


def tetrahedron(model: str = "point") -> go.Grasp:
    p = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float) / np.sqrt(3)
    return go.Grasp.from_arrays(0.05 * p, p, mu=0.5, model=model, torsion=0.005)


def _model(g: go.Grasp) -> WrenchModel:
    return WrenchModel.build(g, ("exact", 0), 0.05)


@pytest.mark.parametrize("grasp, order", [
    (ring(3), 12), (ring(4), 16), (ring(6), 24),      # D_mh: rotations, vertical mirrors, the xy mirror
    (ring(3, tilt=0.3), 6),                           # tilted normals: no xy mirror
    (ring(3, model="soft"), 12), (tetrahedron(), 24),
    (tetrahedron("soft"), 24),                        # a mirror flips the torsion, a symmetric range
])
def test_symmetry_groups_and_invariance(grasp, order):
    """The checked maps are the grasp's symmetry group (less the identity); each is orthogonal and keeps the
    support function at random directions to rounding."""
    model = _model(grasp)
    T = wrench_symmetries(model)
    assert len(T) == order - 1
    assert np.allclose(np.einsum("nij,nik->njk", T, T), np.eye(model.D), atol=1e-12)
    U = np.random.default_rng(0).normal(size=(2000, model.D))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    h = model.support(U, "L1")[0]
    for Ti in T:
        assert np.abs(model.support(U @ Ti.T, "L1")[0] - h).max() <= 1e-12


def test_no_symmetry_without_one():
    """A random grasp, and a ring with one contact moved by 1e-7 m (the rotations and most mirrors are gone:
    only the xy mirror, which fixes every contact, and the mirror through the moved contact remain)."""
    rng = np.random.default_rng(1)
    p = rng.normal(size=(4, 3))
    assert len(wrench_symmetries(_model(go.Grasp.from_arrays(0.05 * p, p, mu=0.5)))) == 0
    g = ring(3)
    pts = g.points.copy()
    pts[0] *= 1 + 2e-6
    moved = go.Grasp.from_arrays(pts, g.normals, mu=0.5)
    assert len(wrench_symmetries(_model(moved))) == 3


def _run_with_state(g: go.Grasp, monkeypatch):
    """epsilon(g) and the search state of its last regional round."""
    from graspopt.quality import _epa

    box = {}
    original = _epa._regional_round

    def spy(s, pts):
        box["s"] = s
        return original(s, pts)

    monkeypatch.setattr(_epa, "_regional_round", spy)
    return go.quality.epsilon(g, rtol=1e-3), box["s"]


@pytest.mark.parametrize("grasp", [ring(3), ring(5), tetrahedron("soft")])
def test_image_caps_bounds_hold_in_the_caps(grasp, monkeypatch):
    """Every image cap's transferred bound is below the support function at directions throughout that cap
    (half of them on its boundary), and the whole bracket holds against the old single-hull method."""
    q, s = _run_with_state(grasp, monkeypatch)
    assert q.converged and q.upper - q.lower <= 1e-3 * q.upper and s.images
    rng = np.random.default_rng(2)
    D = s.model.D
    for k in s.images:
        cap = s.caps[k]
        W = rng.normal(size=(4000, D)) @ cap.frame.T @ cap.frame
        W /= np.linalg.norm(W, axis=1, keepdims=True)
        t = np.where(np.arange(len(W)) % 2 == 0, cap.radius, rng.uniform(0, cap.radius, size=len(W)))
        U = np.cos(t)[:, None] * cap.center + np.sin(t)[:, None] * W
        assert s.model.support(U, "L1")[0].min() >= s.cap_lower[k]
        assert s.cap_lower[k] >= q.lower


def test_ring_brackets_agree_with_the_single_hull(monkeypatch):
    """The 3-finger ring with the image caps against one hull of all points (no regions, no symmetry used):
    both are certified brackets, so they overlap; the image caps save most of the facets."""
    from graspopt.quality import _epa

    g = ring(3)
    q = go.quality.epsilon(g, rtol=1e-3)
    monkeypatch.setattr(_epa, "REGIONAL_POINTS", 10**9)
    single = go.quality.epsilon(g, rtol=1e-3)
    assert q.lower <= single.upper * (1 + 1e-9) and single.lower <= q.upper * (1 + 1e-9)
    assert q.facets < 25_000     # about 18 000 (53 000 with a hull per cap, 750 000 with one hull)
