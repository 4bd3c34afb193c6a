"""Parallel-jaw synthesis: support plane, approach cone, filling top_k, units, per-stage counts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt.mesh import MeshUnitsWarning
from graspopt.synthesis.antipodal import STAGES
from graspopt.synthesis.constraints import ApproachCone, SupportPlane
from needs import FCL

pytestmark = FCL
BOTTLE = Path(__file__).resolve().parents[1] / "graspopt" / "data" / "meshes" / "tm_fuze.obj"


@pytest.fixture(scope="module")
def bottle():
    return go.ObjectMesh.load(BOTTLE)


def _mug():
    """A thin-walled cup standing on z = 0: 8 cm across, 10 cm tall, 3 mm wall, 5 mm base."""
    profile = np.array([[0, 0], [0.04, 0], [0.04, 0.1], [0.037, 0.1], [0.037, 0.005], [0, 0.005]])
    return trimesh.creation.revolve(profile, sections=48)


def _lowest_box_corner(gripper, g, normal, point):
    """Independent check: lowest height of any jaw/palm box corner above the plane."""
    boxes = gripper.boxes(np.array([g.width]))[0]                      # (3, 2, 3)
    idx = np.array(np.meshgrid([0, 1], [0, 1], [0, 1])).reshape(3, -1).T  # 8 corners
    corners = np.stack([boxes[:, idx[:, k], k] for k in range(3)], axis=-1)  # (3, 8, 3)
    world = corners.reshape(-1, 3) @ g.pose[:3, :3].T + g.pose[:3, 3]
    return float(((world - point) @ normal).min())


def test_support_plane_keeps_the_whole_gripper_above_the_table(bottle):
    gripper = go.ParallelJawGripper()
    zmin = float(bottle.mesh.vertices[:, 2].min())
    free = go.synthesize_antipodal(bottle, gripper, mu=0.5, top_k=10, seed=0)
    # without a table, the best grasps close around the base from below
    assert min(_lowest_box_corner(gripper, g, np.array([0, 0, 1.0]), np.array([0, 0, zmin])) for g in free) < 0
    res = go.synthesize_antipodal(bottle, gripper, mu=0.5, top_k=10, seed=0, support_plane="below")
    assert len(res) == 10 and res.stats["rejected"]["support_plane"] > 0
    for g in res:
        assert _lowest_box_corner(gripper, g, np.array([0, 0, 1.0]), np.array([0, 0, zmin])) >= -1e-12
    assert res.parameters["support_plane"] == [[0.0, 0.0, zmin], [0.0, 0.0, 1.0]]
    tilted = ([0, 0, zmin + 0.05], [0.0, 0.3, 1.0])                  # any plane, any normal length
    res2 = go.synthesize_antipodal(bottle, gripper, mu=0.5, top_k=5, seed=0, support_plane=tilted)
    n = np.array([0.0, 0.3, 1.0]) / np.linalg.norm([0.0, 0.3, 1.0])
    assert len(res2) > 0
    assert all(_lowest_box_corner(gripper, g, n, np.array(tilted[0])) >= -1e-12 for g in res2)


def test_approach_cone_limits_the_approach_direction(bottle):
    axis, angle = np.array([0, 0, -1.0]), 0.6
    res = go.synthesize_antipodal(bottle, mu=0.5, top_k=5, seed=0, approach_cone=(axis, angle),
                                  support_plane="below")
    assert len(res) > 0
    for g in res:
        assert g.approach @ axis >= np.cos(angle) - 1e-9
        assert np.allclose(g.pose[:3, 2], g.approach) and abs(g.approach @ g.axis) < 1e-9
    # the grasps are at the top of the bottle (the only place reachable from above)
    assert min(g.center[2] for g in res) > 0.15


def test_constraint_arguments_are_checked(bottle):
    for bad, field in ((((0, 0, 0), 0.5), "approach_cone\\[0\\]"), (((0, 0, 1), 4.0), "approach_cone\\[1\\]"),
                       ("up", "approach_cone")):
        with pytest.raises(go.GraspInputError, match=field):
            go.synthesize_antipodal(bottle, approach_cone=bad)
    for bad, field in (("above", "support_plane"), (((0, 0), (0, 0, 1)), "support_plane\\[0\\]"),
                       (((0, 0, 0), (0, 0, 0)), "support_plane\\[1\\]")):
        with pytest.raises(go.GraspInputError, match=field):
            go.synthesize_antipodal(bottle, support_plane=bad)
    assert ApproachCone.parse(((0, 0, 2), 0.5)).axis == (0.0, 0.0, 1.0)
    assert ApproachCone((0, 0, -2), 1.0).axis == (0.0, 0.0, -1.0)          # built directly: normalised too
    with pytest.raises(go.GraspInputError, match="approach_cone\\[0\\]"):
        ApproachCone((0, 0, 0), 1.0)
    plane = SupportPlane.parse(((1, 2, 3), (0, 0, 5)))
    assert plane.normal == (0.0, 0.0, 1.0) and plane.point == (1.0, 2.0, 3.0)


def test_top_k_is_filled_by_sampling_again_until_the_budget_is_spent():
    mug = _mug()
    one = go.synthesize_antipodal(mug, mu=0.5, top_k=50, seed=0, support_plane="below", n_samples=600,
                                  max_samples=600)
    assert one.stats["rounds"] == 1 and len(one) < 50
    assert "found" in one.reason and "budget max_samples=600 is spent" in one.reason
    more = go.synthesize_antipodal(mug, mu=0.5, top_k=50, seed=0, support_plane="below", n_samples=600)
    assert more.stats["rounds"] > 1 and len(more) > len(one)
    assert more.stats["top_k_reached"] == (len(more) == 50)
    if len(more) < 50:
        assert f"found {len(more)} of top_k=50" in more.reason
    few = go.synthesize_antipodal(mug, mu=0.5, top_k=3, seed=0, support_plane="below")
    assert len(few) == 3 and few.reason == "" and few.stats["rounds"] == 1


def test_every_candidate_is_counted_at_the_stage_that_dropped_it(bottle):
    res = go.synthesize_antipodal(bottle, mu=0.5, top_k=10, seed=0, support_plane="below",
                                  approach_cone=((0, 0, -1), 1.3))
    st, rej = res.stats, res.stats["rejected"]
    assert set(rej) == set(STAGES)
    dropped = sum(rej[k] for k in ("no_exit", "width", "antipodal", "duplicate", "not_checked", "approach",
                                   "support_plane", "collision"))
    assert dropped + st["collision_free"] == st["rays"]
    assert st["scored"] == st["collision_free"]
    assert rej["suppressed"] + rej["below_top_k"] + st["returned"] == st["scored"]
    assert st["returned"] == len(res)


def test_millimetre_mesh_is_reported_as_a_units_problem():
    mug = _mug()
    mug.apply_scale(1000.0)
    with pytest.warns(MeshUnitsWarning):
        res = go.synthesize_antipodal(mug, mu=0.5, top_k=5, seed=0, max_samples=1200)
    assert len(res) == 0
    assert "is the mesh in metres?" in res.reason and "units='mm'" in res.reason
    assert "collides" not in res.reason


def test_a_trimesh_and_a_path_are_accepted(bottle):
    a = go.synthesize_antipodal(bottle, mu=0.5, top_k=3, seed=1, n_samples=200)
    b = go.synthesize_antipodal(trimesh.load(BOTTLE, force="mesh"), mu=0.5, top_k=3, seed=1, n_samples=200)
    c = go.synthesize_antipodal(str(BOTTLE), mu=0.5, top_k=3, seed=1, n_samples=200)
    assert len(a) == len(b) == len(c) == 3
    for x, y, z in zip(a, b, c):
        assert np.allclose(x.points, y.points, atol=1e-9) and np.allclose(x.points, z.points, atol=1e-9)


def test_a_holed_scan_gives_verified_parallel_jaw_grasps():
    """An open scan (the base never seen by the scanner) is closed on loading and then grasped."""
    from graspopt.mesh import MeshRepairWarning

    mug = _mug()
    open_scan = mug.copy()
    open_scan.update_faces(~(open_scan.triangles_center[:, 2] < 1e-9))      # drop the base's faces
    open_scan.remove_unreferenced_vertices()
    assert not open_scan.is_watertight
    with pytest.warns(MeshRepairWarning, match="closed 1 hole"):
        res = go.synthesize_antipodal(open_scan, mu=0.5, top_k=5, seed=0, support_plane="below")
    assert len(res) == 5
    for g in res:
        assert go.force_closure(g.grasp).margin == pytest.approx(g.scores["margin"], abs=1e-6)
