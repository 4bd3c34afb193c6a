"""Mesh synthesis: every returned grasp is re-checked here, independently of the code that found it."""

from pathlib import Path

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt.mesh import primitive
from needs import FCL

MESHES = Path(__file__).resolve().parents[1] / "problems" / "meshes"


@pytest.fixture(scope="module")
def cylinder():
    return go.ObjectMesh.load(MESHES / "pb_toys_cylinder.obj")


@pytest.fixture(scope="module")
def bottle():
    return go.ObjectMesh.load(MESHES / "tm_fuze.obj")


@pytest.fixture(scope="module")
def cracker():
    return go.ObjectMesh.load(MESHES / "ycb_003_cracker_box.obj")


def _on_surface(obj, pts, normals):
    """Distances to the surface and the angle between the normal given and the closest face's normal."""
    q, d, tri = trimesh.proximity.closest_point(obj.mesh, pts)
    fn = obj.mesh.face_normals[tri]
    return d, np.arccos(np.clip((fn * normals).sum(axis=1), -1, 1))


def _jaw_collides(obj, gripper, g):
    """Independent collision test with trimesh's CollisionManager on box meshes."""
    man = trimesh.collision.CollisionManager()
    man.add_object("object", obj.mesh)
    boxes = gripper.boxes(np.array([g.width]))[0]
    hit = False
    for lo, hi in boxes:
        T = g.pose.copy()
        T[:3, 3] = g.pose[:3, :3] @ (0.5 * (lo + hi)) + g.pose[:3, 3]
        box = trimesh.creation.box(extents=hi - lo, transform=T)
        hit |= man.in_collision_single(box)
        hit |= bool(obj.mesh.contains(T[:3, 3][None])[0])
    return hit


def check_antipodal_result(obj, gripper, res, mu):
    assert len(res) > 0, res.reason
    for g in res:
        d, ang = _on_surface(obj, g.points, g.normals)
        assert d.max() <= 1e-6 * obj.size
        assert ang.max() <= 1e-6
        assert gripper.min_width <= g.width <= gripper.max_width
        assert g.width == pytest.approx(np.linalg.norm(g.points[1] - g.points[0]), rel=1e-9)
        axis = (g.points[1] - g.points[0]) / g.width
        phi = np.arctan(mu)
        assert np.arccos(np.clip(-g.normals[0] @ axis, -1, 1)) <= phi + 1e-9
        assert np.arccos(np.clip(g.normals[1] @ axis, -1, 1)) <= phi + 1e-9
        assert np.allclose(g.pose[:3, 0], axis, atol=1e-9) and np.allclose(g.pose[:3, 3], g.center)
        assert abs(g.pose[:3, 2] @ axis) < 1e-9
        fresh = go.force_closure(g.grasp)
        assert fresh.is_force_closure == (g.scores["margin"] > fresh.tol)
        assert fresh.margin == pytest.approx(g.scores["margin"], abs=1e-6)
        assert not _jaw_collides(obj, gripper, g)


@FCL
def test_antipodal_on_real_meshes(cylinder, bottle):
    gripper = go.ParallelJawGripper(max_width=0.085)
    for obj in (cylinder, bottle):
        res = go.synthesize_antipodal(obj, gripper, mu=0.5, top_k=6, seed=0, n_samples=300)
        check_antipodal_result(obj, gripper, res, 0.5)


@FCL
def test_antipodal_cracker_box_scan(cracker):
    gripper = go.ParallelJawGripper(max_width=0.085)
    res = go.synthesize_antipodal(cracker, gripper, mu=0.5, top_k=5, seed=1)
    check_antipodal_result(cracker, gripper, res, 0.5)
    # the box is 72 mm thick: every grasp closes across the thin dimension
    assert all(abs(g.axis[0]) > 0.95 for g in res)


@FCL
def test_box_best_grasps_are_across_opposite_faces():
    obj = primitive("box", extents=(0.05, 0.12, 0.04))
    gripper = go.ParallelJawGripper(max_width=0.085)
    res = go.synthesize_antipodal(obj, gripper, mu=0.4, top_k=5, seed=0)
    check_antipodal_result(obj, gripper, res, 0.4)
    for g in res[:3]:
        assert np.max(np.abs(g.axis)) > 1 - 1e-9            # along a box axis
        assert g.normals[0] @ g.normals[1] < -1 + 1e-9      # opposite faces
        assert g.scores["mu_star"] < 1e-6 and g.scores["margin"] > 0.99


@FCL
def test_sphere_pairs_are_diametral():
    r = 0.03
    obj = primitive("sphere", radius=r)
    gripper = go.ParallelJawGripper(max_width=0.085)
    res = go.synthesize_antipodal(obj, gripper, mu=0.3, top_k=5, seed=0)
    check_antipodal_result(obj, gripper, res, 0.3)
    for g in res[:3]:
        # the closing line passes through the centre and the width is the diameter (up to faceting)
        assert np.linalg.norm(np.cross(g.points[0], g.axis)) < 0.03 * r
        assert g.width == pytest.approx(2 * r, rel=0.02)


@FCL
def test_same_seed_same_grasps(cylinder):
    a = go.synthesize_antipodal(cylinder, mu=0.5, top_k=4, seed=3, n_samples=200)
    b = go.synthesize_antipodal(cylinder, mu=0.5, top_k=4, seed=3, n_samples=200)
    assert len(a) == len(b) > 0
    for x, y in zip(a, b):
        assert np.array_equal(x.points, y.points) and np.array_equal(x.pose, y.pose)


@FCL
def test_gripper_too_small_gives_empty_result_with_reason(cylinder):
    res = go.synthesize_antipodal(cylinder, go.ParallelJawGripper(max_width=0.01), mu=0.5, seed=0, n_samples=200)
    assert len(res) == 0 and "opening" in res.reason


def test_multifinger_grasps(cylinder):
    res = go.synthesize_multifinger(cylinder, 3, mu=0.5, top_k=4, n_starts=8, n_iters=10, seed=0)
    assert len(res) > 0, res.reason
    min_d = res.parameters["min_distance"]
    for i, g in enumerate(res):
        d, ang = _on_surface(cylinder, g.points, g.normals)
        assert d.max() <= 1e-6 * cylinder.size and ang.max() <= 1e-6
        fresh = go.force_closure(g.grasp)
        assert fresh.is_force_closure == g.scores["force_closure"]
        assert fresh.margin == pytest.approx(g.scores["margin"], abs=1e-6)
        pair = np.linalg.norm(g.points[:, None] - g.points[None], axis=2)[np.triu_indices(3, 1)]
        assert pair.min() >= res.parameters["min_spacing"] - 1e-12
        for h in list(res)[:i]:
            dd = np.linalg.norm(g.points[:, None] - h.points[None], axis=2)
            assert max(dd.min(axis=1).max(), dd.min(axis=0).max()) >= min_d
    margins = [g.scores["margin"] for g in res]
    assert margins == sorted(margins, reverse=True)


def test_local_search_beats_sampling_at_equal_budget():
    obj = primitive("cylinder", radius=0.03, height=0.1)
    kw = dict(mu=0.3, top_k=1, n_starts=8, n_iters=12, n_candidates=40)
    best_ls, best_s = [], []
    for seed in range(3):
        ls = go.synthesize_multifinger(obj, 3, seed=seed, local_search=True, **kw)
        sa = go.synthesize_multifinger(obj, 3, seed=seed, local_search=False, **kw)
        assert abs(ls.stats["evaluations"] - sa.stats["evaluations"]) <= kw["n_starts"]  # same budget
        best_ls.append(ls[0].scores["margin"])
        best_s.append(sa[0].scores["margin"])
    assert np.mean(best_ls) > np.mean(best_s)


@FCL
def test_json_round_trip(tmp_path, cylinder):
    res = go.synthesize_antipodal(cylinder, mu=0.5, top_k=3, seed=0, n_samples=200)
    path = go.save_grasps(res, tmp_path / "g.json")
    back = go.load_grasps(path)
    assert back.pipeline == "antipodal" and back.mesh_sha256 == cylinder.sha256
    for a, b in zip(res, back):
        assert np.array_equal(a.grasp.points, b.grasp.points)
        assert np.array_equal(a.grasp.normals, b.grasp.normals)
        assert a.grasp.models == b.grasp.models and np.array_equal(a.grasp.torsion, b.grasp.torsion)
        assert np.array_equal(a.pose, b.pose)
        assert go.force_closure(b.grasp).margin == pytest.approx(a.scores["margin"], abs=1e-9)
    with pytest.raises(go.GraspInputError, match="schema"):
        (tmp_path / "bad.json").write_text('{"schema": "other"}')
        go.load_grasps(tmp_path / "bad.json")


def test_mesh_loading_errors(tmp_path):
    with pytest.raises(go.MeshError, match="no such mesh file"):
        go.ObjectMesh.load(tmp_path / "missing.obj")
    bad = tmp_path / "garbage.stl"
    bad.write_bytes(b"\x00\x01 not a mesh")
    with pytest.raises(go.MeshError):
        go.ObjectMesh.load(bad)
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    with pytest.raises(go.MeshError):
        go.ObjectMesh.load(empty)
    with pytest.raises(go.GraspInputError, match="units"):
        go.ObjectMesh.load(MESHES / "pb_domino.obj", units="furlong")


def test_units_scale_the_mesh():
    a = go.ObjectMesh.load(MESHES / "pb_domino.obj")
    with pytest.warns(go.mesh.MeshUnitsWarning, match="outside 5 mm"):   # a 5.7 cm domino read as mm: 57 um
        b = go.ObjectMesh.load(MESHES / "pb_domino.obj", units="mm")
    assert b.size == pytest.approx(a.size * 1e-3, rel=1e-12)


def test_open_scan_keeps_largest_watertight_component():
    with pytest.warns(UserWarning, match="separate parts"):
        obj = go.ObjectMesh.load(MESHES / "ycb_009_gelatin_box.obj")
    assert obj.mesh.is_watertight and obj.mesh.volume > 0


def test_parameters_out_of_range(cylinder):
    with pytest.raises(go.GraspInputError, match="max_width"):
        go.ParallelJawGripper(max_width=-1)
    with pytest.raises(go.GraspInputError, match="min_width"):
        go.ParallelJawGripper(max_width=0.05, min_width=0.06)
    with pytest.raises(go.GraspInputError, match="mu"):
        go.synthesize_antipodal(cylinder, mu=-0.1)
    with pytest.raises(go.GraspInputError, match="top_k"):
        go.synthesize_antipodal(cylinder, top_k=0)
    with pytest.raises(go.GraspInputError, match="n_fingers"):
        go.synthesize_multifinger(cylinder, 1)
    with pytest.raises(go.GraspInputError, match="objective"):
        go.synthesize_multifinger(cylinder, 3, objective="prettiest")


@FCL
def test_torus_antipodal_and_multifinger():
    """A torus (non-convex, genus 1): grasps across the tube or across the hole, all re-checked."""
    obj = primitive("torus", major_radius=0.04, minor_radius=0.012)
    gripper = go.ParallelJawGripper(max_width=0.085)
    res = go.synthesize_antipodal(obj, gripper, mu=0.5, top_k=4, seed=0, n_samples=400)
    check_antipodal_result(obj, gripper, res, 0.5)
    hands = go.synthesize_multifinger(obj, 4, mu=0.5, top_k=2, n_starts=6, n_iters=8, seed=0)
    assert len(hands) > 0
    d, _ = _on_surface(obj, hands[0].points, hands[0].normals)
    assert d.max() <= 1e-6 * obj.size
