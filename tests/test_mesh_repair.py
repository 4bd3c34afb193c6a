"""Loading real-world meshes: open scans, flipped faces, loose parts, wrong units.

These run on the core install (no python-fcl, no matplotlib): repair needs trimesh and networkx only.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt.mesh import MeshRepairWarning, MeshUnitsWarning

SPHERE = trimesh.creation.icosphere(subdivisions=3, radius=0.04)


def _holed(mesh, mask):
    m = mesh.copy()
    m.update_faces(~mask)
    m.remove_unreferenced_vertices()
    assert not m.is_watertight
    return m


def _closed_and_outward(obj):
    m = obj.mesh
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0
    # outward: every face normal points away from the (convex) object's centre
    c = m.triangles_center - m.center_mass
    assert ((c * m.face_normals).sum(axis=1) > 0).all()


def test_one_missing_face_is_closed_with_a_warning():
    holed = _holed(SPHERE, np.arange(len(SPHERE.faces)) == 5)
    with pytest.warns(MeshRepairWarning, match="closed 1 hole"):
        obj = go.ObjectMesh.from_trimesh(holed)
    _closed_and_outward(obj)
    assert obj.mesh.volume == pytest.approx(SPHERE.volume, rel=1e-12)   # the triangle comes back exactly
    assert any("closed 1 hole" in n for n in obj.notes)


def test_open_bottom_of_a_scan_is_capped():
    holed = _holed(SPHERE, SPHERE.triangles_center[:, 2] < -0.03)     # a scan that never saw the base
    with pytest.warns(MeshRepairWarning, match="closed 1 hole"):
        obj = go.ObjectMesh.from_trimesh(holed)
    _closed_and_outward(obj)
    # the cap is a fan over the hole: the volume lies between the cut sphere's and the sphere's
    assert 0.9 * SPHERE.volume < obj.mesh.volume < SPHERE.volume


def test_two_holes_are_both_closed():
    holed = _holed(SPHERE, np.abs(SPHERE.triangles_center[:, 2]) > 0.035)
    with pytest.warns(MeshRepairWarning, match="closed 2 holes"):
        obj = go.ObjectMesh.from_trimesh(holed)
    _closed_and_outward(obj)


def test_a_flipped_face_is_turned_back():
    m = SPHERE.copy()
    f = m.faces.copy()
    f[7] = f[7][::-1]
    m.faces = f
    assert not m.is_winding_consistent
    with pytest.warns(MeshRepairWarning, match="flipped 1 of 1280"):
        obj = go.ObjectMesh.from_trimesh(m)
    _closed_and_outward(obj)


def test_a_mesh_wound_inward_is_inverted_silently():
    m = SPHERE.copy()
    m.invert()
    with warnings.catch_warnings():
        warnings.simplefilter("error")    # a wholly inverted mesh is common: a note, no warning
        obj = go.ObjectMesh.from_trimesh(m)
    _closed_and_outward(obj)
    assert any("flipped 1280" in n for n in obj.notes)


def test_two_separate_parts_keep_the_larger_with_a_warning():
    debris = trimesh.creation.box((0.01, 0.01, 0.01))
    debris.apply_translation([0.2, 0, 0])
    both = trimesh.util.concatenate([SPHERE, debris])
    with pytest.warns(MeshRepairWarning, match="largest of 2 separate parts"):
        obj = go.ObjectMesh.from_trimesh(both)
    assert len(obj.mesh.faces) == len(SPHERE.faces)
    assert obj.mesh.volume == pytest.approx(SPHERE.volume, rel=1e-12)


def test_holed_file_loads_through_the_file_reader(tmp_path):
    holed = _holed(SPHERE, np.arange(len(SPHERE.faces)) == 11)
    path = tmp_path / "scan.obj"
    holed.export(path)
    with pytest.warns(MeshRepairWarning, match=r"scan\.obj: mesh repaired: closed 1 hole"):
        obj = go.ObjectMesh.load(path)
    _closed_and_outward(obj)
    assert obj.source == str(path) and len(obj.sha256) == 64


def test_holed_scan_gives_verified_multifinger_grasps():
    holed = _holed(SPHERE, SPHERE.triangles_center[:, 2] < -0.03)
    with pytest.warns(MeshRepairWarning):
        res = go.synthesize_multifinger(holed, 3, mu=0.5, top_k=3, n_starts=6, n_iters=4, seed=0)
    assert len(res) == 3
    for g in res:
        assert go.force_closure(g.grasp).margin == pytest.approx(g.scores["margin"], abs=1e-6)
    assert any("closed 1 hole" in n for n in res.mesh_notes)


def test_unrepaired_mesh_is_refused_by_the_constructor():
    holed = _holed(SPHERE, np.arange(len(SPHERE.faces)) == 5)
    with pytest.raises(go.MeshError, match="from_trimesh"):
        go.ObjectMesh(holed)
    with pytest.raises(go.MeshError, match="trimesh.Trimesh"):
        go.ObjectMesh("not a mesh")
    assert go.ObjectMesh(SPHERE.copy()).mesh.is_watertight     # a closed, outward mesh is accepted as is


def test_millimetre_mesh_warns_about_units():
    mm = SPHERE.copy()
    mm.apply_scale(1000.0)
    with pytest.warns(MeshUnitsWarning, match="units='mm'"):
        obj = go.ObjectMesh.from_trimesh(mm)
    assert any("138.6 m across" in n for n in obj.notes)   # the bounding-box diagonal
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        go.ObjectMesh.from_trimesh(mm, scale=1e-3)               # in metres now: no warning


def test_mesh_errors_name_the_field(tmp_path):
    with pytest.raises(go.MeshError, match="path: .* is a folder"):
        go.ObjectMesh.load(tmp_path)
    with pytest.raises(go.MeshError, match="path: expected a file name"):
        go.ObjectMesh.load(3)
    with pytest.raises(go.GraspInputError, match="scale"):
        go.ObjectMesh.from_trimesh(SPHERE, scale="2")
    with pytest.raises(go.GraspInputError, match="obj: expected an ObjectMesh"):
        go.synthesize_multifinger(np.zeros((3, 3)), 3)


def test_sampling_is_even_and_quiet(capsys, caplog):
    obj = go.ObjectMesh.from_trimesh(trimesh.creation.box((0.2, 0.01, 0.01)))   # thin: even sampling rejects
    p, n, f = obj.sample_surface(600, seed=0)
    assert 0 < len(p) <= 600 and np.allclose(np.linalg.norm(n, axis=1), 1)
    out = capsys.readouterr()
    assert "only got" not in out.out + out.err and "only got" not in caplog.text
    p2, _, _ = obj.sample_surface(600, seed=0)
    assert np.array_equal(p, p2)
