"""ObjectMesh.project: exact closest surface points (graspopt._closest) against brute force over every triangle."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from trimesh.triangles import closest_point as triangle_closest

import graspopt as go
from graspopt._closest import closest_points, surface_index

MESHES = sorted((Path(__file__).resolve().parents[1] / "problems" / "meshes").glob("*.obj"))


def _brute(triangles: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest triangle, over all triangles."""
    out = np.empty(len(p))
    for i, x in enumerate(p):
        q = triangle_closest(triangles, np.repeat(x[None], len(triangles), axis=0))
        out[i] = np.linalg.norm(q - x, axis=1).min()
    return out


@pytest.mark.parametrize("path", MESHES, ids=lambda p: p.stem)
def test_project_is_the_nearest_point_of_all_triangles(path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        obj = go.ObjectMesh.load(path)
    rng = np.random.default_rng(3)
    # near the surface (as local search and robust sampling ask), a few mm off, and far inside / outside
    s, _ = trimesh.sample.sample_surface(obj.mesh, 40, seed=2)
    ext = float(np.ptp(obj.mesh.bounds, axis=0).max())
    p = np.concatenate([s + 2e-4 * rng.normal(size=s.shape), s + 3e-3 * rng.normal(size=s.shape),
                        obj.mesh.bounds.mean(axis=0) + ext * (rng.random((10, 3)) - 0.5) * 1.5])
    q, n, d, f = obj.project(p)
    tri = obj.mesh.triangles
    np.testing.assert_allclose(d, _brute(tri, p), rtol=0, atol=1e-12 * ext)
    np.testing.assert_allclose(np.linalg.norm(q - p, axis=1), d, rtol=0, atol=1e-12 * ext)
    # the returned point lies on the returned face, and the normal is that face's
    on_face = triangle_closest(tri[f], q)
    np.testing.assert_allclose(on_face, q, rtol=0, atol=1e-12 * ext)
    np.testing.assert_array_equal(n, obj.face_normals[f])


def test_edge_ties_go_to_the_face_that_faces_the_point() -> None:
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    index = surface_index(np.asarray(box.triangles), np.asarray(box.face_normals))
    # off the edge x = y = 1, nearer the x = 1 plane's direction, then nearer y = 1's
    p = np.array([[1.3, 1.1, 0.2], [1.1, 1.3, -0.4], [1.2, 0.5, 0.1]])
    q, d, f = closest_points(index, p)
    np.testing.assert_allclose(q, [[1.0, 1.0, 0.2], [1.0, 1.0, -0.4], [1.0, 0.5, 0.1]], atol=1e-15)
    np.testing.assert_allclose(d, [np.hypot(0.3, 0.1), np.hypot(0.1, 0.3), 0.2], atol=1e-15)
    normals = np.asarray(box.face_normals)[f]
    np.testing.assert_allclose(normals, [[1, 0, 0], [0, 1, 0], [1, 0, 0]], atol=1e-12)


def test_a_few_large_triangles_among_many_small_ones() -> None:
    # a fine sphere cap next to one large triangle: two covering-radius classes, and far points that
    # the first nearest samples do not settle (the bounded and ball queries)
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.01)
    big = np.array([[[0.05, -0.5, -0.5], [0.05, 0.5, -0.5], [0.05, 0.0, 0.5]]])
    tri = np.concatenate([np.asarray(sphere.triangles), big])
    normals = np.concatenate([np.asarray(sphere.face_normals), [[1.0, 0.0, 0.0]]])
    index = surface_index(tri, normals)
    assert len(index.trees) >= 2
    rng = np.random.default_rng(0)
    p = rng.normal(size=(60, 3)) * np.array([0.05, 0.3, 0.3])
    q, d, f = closest_points(index, p)
    np.testing.assert_allclose(d, _brute(tri, p), rtol=0, atol=1e-13)


def test_empty_and_single_point() -> None:
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    index = surface_index(np.asarray(box.triangles), np.asarray(box.face_normals))
    q, d, f = closest_points(index, np.zeros((0, 3)))
    assert q.shape == (0, 3) and d.shape == (0,) and f.shape == (0,)
    q, d, f = closest_points(index, np.array([0.1, 0.2, 0.9]))
    np.testing.assert_allclose(q, [[0.1, 0.2, 0.5]], atol=1e-15)
    np.testing.assert_allclose(d, [0.4], atol=1e-15)
