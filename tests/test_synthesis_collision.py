"""Gripper collision checks: the fcl BVH is built once per mesh, the numpy shortcuts are exact and spare
the BVH queries where the object is far from a box."""

from pathlib import Path

import numpy as np
import pytest

import graspopt as go
from needs import FCL

MESHES = Path(__file__).resolve().parents[1] / "problems" / "meshes"
pytestmark = FCL


@pytest.fixture(scope="module")
def tiny_box():
    """The YCB cracker box scaled to 5.6 mm: every palm pose is far from it (relative to its size)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return go.ObjectMesh.load(MESHES / "ycb_003_cracker_box.obj", scale=0.02)


class _Counter:
    def __init__(self, fn):
        self.fn, self.calls = fn, 0

    def __call__(self, *a, **k):
        self.calls += 1
        return self.fn(*a, **k)


def test_bvh_is_built_once_per_mesh(monkeypatch):
    """Two runs on two ObjectMesh objects of the same mesh build one BVH (the cache is keyed by the
    mesh's arrays, not by the object)."""
    import fcl

    go.clear_caches()
    count = _Counter(fcl.BVHModel)
    monkeypatch.setattr(fcl, "BVHModel", count)
    for _ in range(2):
        obj = go.ObjectMesh.load(MESHES / "pb_toys_cylinder.obj")
        r = go.synthesize_antipodal(obj, mu=0.5, top_k=2, n_samples=80, seed=0)
        assert len(r) >= 1
    assert count.calls == 1


def test_far_object_needs_no_distance_queries(tiny_box, monkeypatch):
    """On an object much smaller than the gripper the palm's clearance comes from the exact numpy test
    (the whole object in one face region of the palm), not from one BVH distance query per pose."""
    import fcl

    go.clear_caches()
    dist = _Counter(fcl.distance)
    monkeypatch.setattr(fcl, "distance", dist)
    r = go.synthesize_antipodal(tiny_box, mu=0.5, top_k=3, seed=0)
    assert len(r) == 3
    assert r.stats["poses_checked"] > 100
    assert dist.calls <= 0.05 * r.stats["poses_checked"]


def test_numpy_shortcuts_agree_with_fcl(tiny_box):
    """The face-region distance equals the smallest vertex distance and fcl's distance (to fcl's
    tolerance), and a separated box has no fcl contact."""
    import fcl

    from graspopt.synthesis.collision import collider
    from graspopt.synthesis.gripper import poses

    col = collider(tiny_box)
    gripper = go.ParallelJawGripper()
    rng = np.random.default_rng(0)
    P = 200
    axis = rng.normal(size=(P, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    appr = np.cross(axis, rng.normal(size=(P, 3)))
    appr /= np.linalg.norm(appr, axis=1, keepdims=True)
    centre = tiny_box.center_mass + rng.normal(scale=0.01, size=(P, 3))
    T = poses(centre, axis, appr)
    width = np.full(P, 0.006)
    boxes = gripper.boxes(width)
    centres = col._centres(boxes, T)
    fast = col.face_region_distance(boxes, T, centres, 2)
    sep = col.separated(boxes, T, centres)
    assert np.isfinite(fast).sum() > 20 and sep.sum() > 50
    objs = col._objects(boxes)
    for p in range(P):
        for b in range(3):
            objs[b].setTransform(fcl.Transform(T[p, :3, :3], centres[p, b]))
        if np.isfinite(fast[p]):
            # every mesh vertex by brute force (an upper bound, attained in a face region), and fcl's
            # GJK distance (exact to its tolerance, a few micrometres)
            loc = (tiny_box.mesh.vertices - centres[p, 2]) @ T[p, :3, :3]
            half = 0.5 * (boxes[p, 2, 1] - boxes[p, 2, 0])
            brute = np.linalg.norm(np.maximum(np.abs(loc) - half, 0.0), axis=1).min()
            assert fast[p] == pytest.approx(brute, rel=1e-9)
            gjk = fcl.distance(col._obj, objs[2], fcl.DistanceRequest(), fcl.DistanceResult())
            assert abs(fast[p] - gjk) <= 2e-5 * max(1.0, fast[p] / 0.01)
        for b in np.flatnonzero(sep[p]):
            assert not fcl.collide(col._obj, objs[b], fcl.CollisionRequest(), fcl.CollisionResult())
