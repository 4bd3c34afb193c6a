"""3-D scenes (:mod:`graspopt.scene`): geometry names, cone and box placement, GLB round trip, mesh lookup."""

from __future__ import annotations

import hashlib
import io
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt import scene as gs
from graspopt.io import grasps_to_dict
from graspopt.mesh import primitive
from graspopt.synthesis import ParallelJawGripper, SynthesisResult, synthesize_antipodal, synthesize_multifinger

GRIPPER = ParallelJawGripper(max_width=0.085, jaw_depth=0.05, finger_thickness=0.01)


@pytest.fixture(scope="module")
def box():
    """A 60 x 40 x 100 mm box."""
    return primitive("box")


@pytest.fixture(scope="module")
def jaw_result(box):
    pytest.importorskip("fcl", reason='parallel-jaw synthesis needs pip install "graspopt[synthesis]"')
    res = synthesize_antipodal(box, GRIPPER, mu=0.5, n_samples=60, top_k=3, seed=0)
    assert len(res) >= 2
    return res


@pytest.fixture(scope="module")
def finger_result():
    sphere = primitive("sphere", subdivisions=2)
    res = synthesize_multifinger(sphere, 3, mu=0.5, top_k=2, n_starts=4, local_search=False, seed=0)
    assert len(res) >= 1
    return sphere, res


def world_vertices(scene: trimesh.Scene, name: str) -> np.ndarray:
    """Vertices of the node ``name`` in the scene's world frame."""
    T, geom = scene.graph.get(name)
    v = np.asarray(scene.geometry[geom].vertices, dtype=float)
    return v @ T[:3, :3].T + T[:3, 3]


def raises(field: str):
    return pytest.raises(go.GraspInputError, match=r"^" + re.escape(field) + ":")


# =========================================================================== names and counts
def test_result_scene_parallel_jaw_names(box, jaw_result):
    sc = jaw_result.scene(obj=box)
    names = set(sc.geometry)
    expected = {"object"} | {f"grasp{k}/{part}" for k in range(len(jaw_result))
                             for part in ("cone0", "cone1", "normals", "jaw1", "jaw2", "palm")}
    assert names == expected
    assert set(sc.graph.nodes_geometry) == expected
    assert len(sc.geometry["object"].faces) == len(box.mesh.faces)
    assert isinstance(sc.geometry["grasp0/normals"], trimesh.path.Path3D)


def test_result_scene_top(box, jaw_result):
    sc = jaw_result.scene(obj=box, top=1)
    assert sorted(sc.geometry) == ["grasp0/cone0", "grasp0/cone1", "grasp0/jaw1", "grasp0/jaw2",
                                   "grasp0/normals", "grasp0/palm", "object"]
    for bad in (0, -1, 1.5, True, "2"):
        with raises("top"):
            jaw_result.scene(obj=box, top=bad)


def test_result_scene_multifinger_has_fingertips(finger_result):
    sphere, res = finger_result
    sc = res.scene(obj=sphere)
    for k, g in enumerate(res):
        for i in range(g.grasp.m):
            tip = world_vertices(sc, f"grasp{k}/fingertip{i}")
            centre = tip.mean(axis=0)
            r = np.linalg.norm(tip - centre, axis=1)
            np.testing.assert_allclose(r, r[0], rtol=1e-6)               # a sphere ...
            np.testing.assert_allclose(centre, g.points[i] + r[0] * g.normals[i], atol=1e-9)   # ... touching
            assert f"grasp{k}/cone{i}" in sc.geometry
        assert f"grasp{k}/jaw1" not in sc.geometry


def test_synthesized_grasp_scene(box, jaw_result):
    sc = jaw_result[0].scene(obj=box, gripper=GRIPPER)
    assert set(sc.geometry) == {"object", "cone0", "cone1", "normals", "jaw1", "jaw2", "palm"}
    assert set(jaw_result[0].scene().geometry) == {"cone0", "cone1", "normals", "jaw1", "jaw2", "palm"}


def test_normals_are_outward_segments(box, jaw_result):
    g = jaw_result[0]
    sc = gs.grasp_scene(g.grasp, obj=box)
    path = sc.geometry["normals"]
    seg = np.asarray(path.vertices)[np.array([e.points for e in path.entities])]      # (m, 2, 3)
    np.testing.assert_allclose(seg[:, 0], g.points, atol=1e-12)
    d = seg[:, 1] - seg[:, 0]
    np.testing.assert_allclose(d / np.linalg.norm(d, axis=1, keepdims=True), g.normals, atol=1e-9)


# =========================================================================== cone geometry
@pytest.mark.parametrize("mu", [0.3, 0.5, 1.0, 2.5])
def test_cone_apex_axis_and_half_angle(mu):
    p = np.array([[0.01, -0.02, 0.03], [0.0, 0.05, 0.0]])
    n = np.array([[0.0, 0.0, 1.0], [1.0, 2.0, -2.0]]) / np.array([[1.0], [3.0]])
    g = go.Grasp.from_arrays(p, n, mu=mu)
    sc = gs.grasp_scene(g)
    for i in range(2):
        v = world_vertices(sc, f"cone{i}")
        np.testing.assert_allclose(v[0], p[i], atol=1e-15)              # the apex is the contact
        d = v[1:] - p[i]
        depth = -(d @ n[i])                                             # along -n: into the object
        assert np.all(depth > 0)
        np.testing.assert_allclose(depth, depth[0], rtol=1e-12)         # a circular rim square to the axis
        radial = np.linalg.norm(d + depth[:, None] * n[i], axis=1)
        np.testing.assert_allclose(np.arctan2(radial, depth), np.arctan(mu), rtol=1e-10)
        centre = v[1:].mean(axis=0)                                     # the axis runs along -n
        np.testing.assert_allclose((p[i] - centre) / np.linalg.norm(p[i] - centre), n[i], atol=1e-12)
        assert len(sc.geometry[f"cone{i}"].faces) == gs.CONE_SEGMENTS   # open: no base cap


def test_mu_override_and_frictionless_contacts():
    p = np.array([[0.02, 0.0, 0.0], [-0.02, 0.0, 0.0]])
    g = go.Grasp.from_arrays(p, p / 0.02, mu=[0.0, 0.4])
    assert set(gs.grasp_scene(g).geometry) == {"cone1", "normals"}      # no cone for mu = 0
    sc = gs.grasp_scene(g, mu=1.2)
    v = world_vertices(sc, "cone0")
    d = v[1:] - p[0]
    depth = -(d @ np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(np.linalg.norm(d[:, 1:], axis=1) / depth, 1.2, rtol=1e-10)
    with raises("mu"):
        gs.grasp_scene(g, mu=-1.0)


def test_planar_grasp_lies_in_z0():
    ang = np.radians([90.0, 210.0, 330.0])
    p = 0.03 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    sc = gs.grasp_scene(go.Grasp.from_arrays(p, p, mu=0.3))
    v = world_vertices(sc, "cone0")
    np.testing.assert_allclose(v[0], [p[0, 0], p[0, 1], 0.0])
    np.testing.assert_allclose(v[1:].mean(axis=0)[2], 0.0, atol=1e-15)


# =========================================================================== gripper boxes
def test_jaw_boxes_are_where_gripper_boxes_says(box, jaw_result):
    """Box corners in the scene == the corners of ParallelJawGripper.boxes(width) moved by the pose."""
    sc = jaw_result.scene(obj=box)
    gripper = ParallelJawGripper(**jaw_result.parameters["gripper"])
    assert gripper == GRIPPER
    bits = (np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1
    for k, g in enumerate(jaw_result):
        boxes = gripper.boxes(np.array([g.width]))[0]
        for b, name in enumerate(("jaw1", "jaw2", "palm")):
            corners = np.where(bits == 1, boxes[b, 1], boxes[b, 0]) @ g.pose[:3, :3].T + g.pose[:3, 3]
            got = world_vertices(sc, f"grasp{k}/{name}")
            assert got.shape == (8, 3)
            dist = np.linalg.norm(got[:, None, :] - corners[None, :, :], axis=2)     # (8, 8)
            assert np.all(dist.min(axis=0) < 1e-12) and np.all(dist.min(axis=1) < 1e-12)
        # the jaws sit outside the contacts along the closing axis, on either side
        j1 = world_vertices(sc, f"grasp{k}/jaw1").mean(axis=0) - g.center
        j2 = world_vertices(sc, f"grasp{k}/jaw2").mean(axis=0) - g.center
        assert j1 @ g.axis < -g.width / 2 < 0 < g.width / 2 < j2 @ g.axis


def test_default_gripper_when_the_result_records_none(box, jaw_result):
    bare = SynthesisResult(jaw_result.grasps)                      # no parameters
    sc = bare.scene(obj=box, top=1)
    w = jaw_result[0].width
    boxes = ParallelJawGripper().boxes(np.array([w]))[0]
    extent = np.ptp(world_vertices(sc, "grasp0/jaw1") @ jaw_result[0].pose[:3, :3], axis=0)
    np.testing.assert_allclose(extent, boxes[0, 1] - boxes[0, 0], atol=1e-12)
    broken = SynthesisResult(jaw_result.grasps, parameters={"gripper": {"max_width": -1.0}})
    with raises("parameters.gripper"):
        broken.scene(obj=box)


# =========================================================================== export
def test_glb_export_round_trip(box, jaw_result):
    sc = jaw_result.scene(obj=box)
    data = sc.export(file_type="glb")
    assert isinstance(data, bytes) and data[:4] == b"glTF"
    back = trimesh.load(io.BytesIO(data), file_type="glb")
    assert isinstance(back, trimesh.Scene)
    assert set(back.geometry) == set(sc.geometry)
    np.testing.assert_allclose(world_vertices(back, "grasp0/cone0"), world_vertices(sc, "grasp0/cone0"),
                               atol=1e-6)   # glTF stores float32
    assert back.geometry["object"].visual.material.alphaMode == "BLEND"   # the object stays see-through


def test_export_to_file(tmp_path, finger_result):
    sphere, res = finger_result
    out = tmp_path / "grasps.glb"
    res.scene(obj=sphere).export(str(out))
    back = trimesh.load(str(out))
    assert "grasp0/fingertip0" in back.geometry and "object" in back.geometry


# =========================================================================== which mesh
@pytest.fixture()
def mesh_file(tmp_path, box):
    path = tmp_path / "box.stl"
    box.mesh.export(str(path))
    return path


def test_mesh_from_object_mesh_field_then_from_the_file(box, jaw_result, mesh_file, tmp_path):
    sha = hashlib.sha256(mesh_file.read_bytes()).hexdigest()
    res = SynthesisResult(jaw_result.grasps, "", {}, dict(jaw_result.parameters), str(mesh_file), sha,
                          "antipodal", 1.0, ())
    assert res.object_mesh is None                                 # positional construction still works
    sc = res.scene()                                               # loads mesh_source
    np.testing.assert_allclose(np.sort(world_vertices(sc, "object"), axis=0),
                               np.sort(np.asarray(box.mesh.vertices), axis=0), atol=1e-6)
    # the mesh field wins over the file, and is not serialised
    sphere = primitive("sphere", subdivisions=1)
    with_mesh = SynthesisResult(jaw_result.grasps, "", {}, dict(jaw_result.parameters), str(mesh_file), sha,
                                "antipodal", 1.0, (), sphere)
    assert len(with_mesh.scene().geometry["object"].faces) == len(sphere.mesh.faces)
    assert "object_mesh=" not in repr(with_mesh)
    d_with, d_without = grasps_to_dict(with_mesh), grasps_to_dict(res)
    assert set(d_with) == set(d_without) and d_with["mesh"] == d_without["mesh"]
    # the obj argument wins over both
    assert len(with_mesh.scene(obj=box).geometry["object"].faces) == len(box.mesh.faces)


def test_no_mesh_anywhere(jaw_result, mesh_file, tmp_path):
    with raises("obj") as info:
        SynthesisResult(jaw_result.grasps).scene()
    assert "records no mesh file" in str(info.value)
    gone = SynthesisResult(jaw_result.grasps, mesh_source=str(tmp_path / "gone.stl"))
    with raises("obj") as info:
        gone.scene()
    assert "does not exist" in str(info.value)
    changed = SynthesisResult(jaw_result.grasps, mesh_source=str(mesh_file), mesh_sha256="0" * 64)
    with raises("obj") as info:
        changed.scene()
    assert "changed" in str(info.value)
    broken = tmp_path / "broken.stl"
    broken.write_bytes(b"not a mesh")
    with raises("obj"):
        SynthesisResult(jaw_result.grasps, mesh_source=str(broken)).scene()


def test_bad_arguments(box, jaw_result):
    with raises("obj"):
        jaw_result.scene(obj=box.mesh)
    with raises("grasp"):
        gs.grasp_scene("grasp")
    with raises("grasp"):
        gs.synthesized_grasp_scene(jaw_result[0].grasp)
    with raises("gripper"):
        jaw_result[0].scene(gripper="robotiq")
    with raises("result"):
        gs.result_scene([jaw_result[0]])


def test_scene_needs_no_matplotlib(box):
    code = ("import sys; sys.modules['matplotlib'] = None\n"
            "import numpy as np, graspopt\n"
            "from graspopt.mesh import primitive\n"
            "g = graspopt.Grasp.from_arrays(np.eye(3) * 0.02, np.eye(3))\n"
            "sc = graspopt.scene.grasp_scene(g, obj=primitive('box'))\n"
            "print(sorted(sc.geometry), len(sc.export(file_type='glb')) > 1000)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert out.stdout.strip() == "['cone0', 'cone1', 'cone2', 'normals', 'object'] True"
    with open(gs.__file__) as fh:
        assert "import matplotlib" not in fh.read()


def test_symbol_size_follows_small_grasps_on_large_objects():
    p = np.array([[0.5, 0.0, 0.0], [0.5, 0.03, 0.04]])                  # spread 0.05 m
    assert gs.symbol_size(1.0, [p]) == pytest.approx(0.2)
    assert gs.symbol_size(0.1, [p]) == pytest.approx(0.1)
    assert gs.symbol_size(0.3, [p[:1]]) == pytest.approx(0.3)            # a lone contact: the object's size
    assert gs.symbol_size(None, [p]) == pytest.approx(0.05)
    big = primitive("box", extents=(1.0, 1.0, 1.0))
    g = go.Grasp.from_arrays(p, [[1.0, 0.0, 0.0]] * 2, mu=0.5)
    v = world_vertices(gs.grasp_scene(g, obj=big), "cone0")
    np.testing.assert_allclose(-(v[1:] - p[0]) @ [1.0, 0.0, 0.0], gs.CONE_FRACTION * 0.2, rtol=1e-12)
