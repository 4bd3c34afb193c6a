"""The grouped numpy box-against-mesh test of the closing motion (graspopt.poses._boxhit) against fcl's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import graspopt as go
from graspopt.mesh import primitive
from graspopt.poses import _boxhit
from graspopt.poses._sweep import swept_boxes
from graspopt.quality.robust_pose import pose_samples
from graspopt.synthesis.collision import collider
from graspopt.synthesis.gripper import ParallelJawGripper
from needs import FCL

pytestmark = FCL
ROOT = Path(__file__).resolve().parents[1]
TOP_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]).T   # x = world x, z = world -z


@pytest.fixture(scope="module")
def fuze():
    return go.ObjectMesh.load(ROOT / "problems" / "meshes" / "tm_fuze.obj")


def _nominal(obj):
    return go.synthesize_antipodal(obj, mu=0.5, top_k=1, seed=0)[0].pose


def _gripper_boxes(poses, rng):
    """The swept boxes of the default gripper at random stops, parts ordered [palm, jaw 1, jaw 2]."""
    stops = np.stack([-0.0425 + 0.04 * rng.random(len(poses)), 0.0425 - 0.04 * rng.random(len(poses))], axis=1)
    return swept_boxes(ParallelJawGripper(), stops)[:, [2, 0, 1]]


@pytest.mark.parametrize("spread", [1.0, 3.0])
def test_numpy_test_agrees_with_fcl_on_perturbed_poses(fuze, spread):
    """The samples of robust_pose (about 20 % of them collide at 3x the default sigmas)."""
    rng = np.random.default_rng(5)
    T = pose_samples(_nominal(fuze), 0.002 * spread, 0.035 * spread, 150, rng)
    boxes = _gripper_boxes(T, rng)
    outside = rng.random((len(T), 3)) < 0.5
    for flags in (None, outside):
        fast = _boxhit.boxes_collide(fuze, boxes, T, flags)
        exact = collider(fuze).boxes_collide(boxes, T, flags)
        assert fast is not None
        np.testing.assert_array_equal(fast, exact)
    assert 0 < exact.sum() < len(T)


def test_numpy_test_agrees_with_fcl_on_random_boxes_around_a_box():
    box = primitive("box", extents=(0.05, 0.04, 0.1))
    rng = np.random.default_rng(2)
    P = 400
    T = np.tile(np.eye(4), (P, 1, 1))
    T[:, :3, :3] = Rotation.random(P, random_state=3).as_matrix()
    T[:, :3, 3] = (rng.random((P, 3)) - 0.5) * [0.1, 0.08, 0.16]
    boxes = np.stack([-0.02 * rng.random((P, 3, 3)), 0.02 * rng.random((P, 3, 3))], axis=2)
    fast = _boxhit.boxes_collide(box, boxes, T)
    exact = collider(box).boxes_collide(boxes, T)
    assert fast is not None
    np.testing.assert_array_equal(fast, exact)
    assert 0 < exact.sum() < P


def test_touching_counts_a_gap_does_not_and_a_box_inside_collides():
    """Face z = 0.05 of the box: a box resting on it meets it (closed sets), one 1 nm above does not; a box
    wholly inside the object touches no triangle and still collides (its centre is inside)."""
    obj = primitive("box", extents=(0.05, 0.04, 0.1))
    T = np.tile(np.eye(4), (3, 1, 1))
    T[:, 2, 3] = [0.06, 0.06 + 1e-9, 0.0]
    boxes = np.tile(np.array([[-0.01, -0.01, -0.01], [0.01, 0.01, 0.01]]), (3, 1, 1, 1))
    np.testing.assert_array_equal(_boxhit.boxes_collide(obj, boxes, T), [True, False, True])
    # the caller's proof that the box holds an outside point skips the containment test
    np.testing.assert_array_equal(_boxhit.boxes_collide(obj, boxes, T, np.ones((3, 1), dtype=bool)),
                                  [True, False, False])


def test_spread_out_poses_are_left_to_fcl_and_closures_do_not_change(fuze, monkeypatch):
    """Poses all over the object are declined (None); close_jaws_batch gives the same closures either way."""
    rng = np.random.default_rng(4)
    P = 300
    T = np.tile(np.eye(4), (P, 1, 1))
    T[:, :3, :3] = Rotation.random(P, random_state=4).as_matrix()
    T[:, :3, 3] = fuze.mesh.sample(P, seed=4)
    assert _boxhit.boxes_collide(fuze, _gripper_boxes(T, rng), T) is None
    near = pose_samples(_nominal(fuze), 0.006, 0.1, 100, rng)
    fast = go.close_jaws_batch(fuze, near)
    monkeypatch.setattr(_boxhit, "SPREAD_PAIRS", 0)        # every call declined: fcl decides
    slow = go.close_jaws_batch(fuze, near)
    np.testing.assert_array_equal(fast.status, slow.status)
    assert 0 < (fast.status == "collision").sum() < 100


@pytest.mark.parametrize("gap", [0.0, 1e-12, 1e-9, 1e-6])
def test_the_compiled_cull_keeps_every_box_the_exact_stage_hits(gap, monkeypatch):
    """The numba cull (its own rounding, a margin of 1e-10 of the coordinates) never drops a box the exact
    numpy stage finds on a triangle: boxes resting on a face of a box or reaching into it, or a gap above it
    (below the margin, or above it), tilted by about 1e-8 rad (corners 1e-10 m up or down); with and
    without the cull the verdicts are the same."""
    pytest.importorskip("numba")
    obj = primitive("box", extents=(0.05, 0.04, 0.1))
    rng = np.random.default_rng(8)
    P = 300
    T = np.tile(np.eye(4), (P, 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(1e-8 * rng.standard_normal((P, 3))).as_matrix()
    T[:, :3, 3] = np.c_[0.02 * (rng.random((P, 2)) - 0.5), np.full(P, 0.06 + gap)]
    boxes = np.tile(np.array([[-0.01, -0.01, -0.01], [0.01, 0.01, 0.01]]), (P, 1, 1, 1))
    boxes[:, :, 0, 2] -= rng.random((P, 1)) * 1e-4 * (gap == 0)       # some boxes reach into the face
    culled = _boxhit.boxes_collide(obj, boxes, T)
    exact = collider(obj).boxes_collide(boxes, T)
    _exact_stage_only(monkeypatch)
    np.testing.assert_array_equal(culled, _boxhit.boxes_collide(obj, boxes, T))
    if gap >= 1e-9:
        np.testing.assert_array_equal(culled, exact)
    # every tilted box dips a corner about 1e-10 m down: into the face across a gap of 1e-12, not 1e-9
    assert culled.sum() == {0.0: P, 1e-12: P, 1e-9: 0, 1e-6: 0}[gap]


def _exact_stage_only(monkeypatch):
    """Every box to the exact numpy stage (no compiled scan)."""
    monkeypatch.setattr(_boxhit, "_may_touch", lambda arrays, fids, centre, half, R, lo, hi, kinds: (
                        [np.arange(b, len(centre), kinds) for b in range(kinds)], np.zeros(0, dtype=np.int64)))


@pytest.mark.parametrize("name, spread", [("tm_fuze", 1.0), ("tm_fuze", 3.0), ("ycb_003_cracker_box", 1.0),
                                          ("ycb_003_cracker_box", 2.0)])
def test_the_compiled_scan_settles_boxes_as_the_exact_stage_does(name, spread, monkeypatch):
    """The compiled scan (graspopt.poses._boxhit_kernel.may_touch) calls boxes apart or hit with its own
    rounding and tolerances far above it: on the swept boxes of perturbed poses stopped at their closures
    (the pads touching) or a couple of millimetres off them (deeper in, or short), every verdict is the
    exact numpy stage's, and the scan does settle boxes both ways."""
    pytest.importorskip("numba")
    from graspopt.poses import _boxhit_kernel

    obj = go.ObjectMesh.load(ROOT / "problems" / "meshes" / f"{name}.obj")
    rng = np.random.default_rng(6)
    T = pose_samples(_nominal(obj), 0.002 * spread, 0.035 * spread, 100, rng)   # robust_pose's samples
    closed = go.close_jaws_batch(obj, T)
    stops = np.where(closed.ok[:, None], closed.jaw_positions, [-0.0425, 0.0425])
    stops += rng.normal(scale=0.002, size=stops.shape) * (rng.random((len(T), 1)) < 0.5)
    boxes = swept_boxes(ParallelJawGripper(), np.clip(stops, -0.0425, 0.0425))[:, [2, 0, 1]]
    settled = []
    scan = _boxhit_kernel.may_touch
    monkeypatch.setattr(_boxhit_kernel, "may_touch", lambda *a: settled.append(scan(*a)) or settled[-1])
    fast = _boxhit.boxes_collide(obj, boxes, T)
    _exact_stage_only(monkeypatch)
    exact = _boxhit.boxes_collide(obj, boxes, T)
    assert fast is not None and exact is not None
    np.testing.assert_array_equal(fast, exact)
    assert 0 < exact.sum() < len(T)
    assert (settled[0] == 2).sum() > 10 and (settled[0] == 0).sum() > 10
