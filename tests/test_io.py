"""Grasp files (``graspopt.grasps/1``): validation of every field, exact round trips, mesh location.

Everything here runs on the core install: the synthesis results are built by
hand (no mesh library, no collision checker), and the "mesh" is a small text
file whose bytes only matter for the SHA-256.
"""

from __future__ import annotations

import builtins
import copy
import hashlib
import json
import math
import os
import re
import shutil
import sys

import numpy as np
import pytest

import graspopt as go
from graspopt.io import grasps_to_dict, load_grasps, resolve_mesh, save_grasps
from graspopt.synthesis.results import SynthesisResult, SynthesizedGrasp

MESH_BYTES = b"# a stand-in mesh file\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def jaw_pose(center, axis, approach) -> np.ndarray:
    """Gripper pose with columns (axis, approach x axis, approach, center)."""
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = axis, np.cross(approach, axis), approach, center
    return T


def jaw_grasp(p1, p2, approach, *, model, torsion, scores) -> SynthesizedGrasp:
    """A parallel-jaw grasp closing from ``p1`` to ``p2`` (normals point away from the centre)."""
    p1, p2, approach = (np.asarray(v, dtype=float) for v in (p1, p2, approach))
    axis = (p2 - p1) / np.linalg.norm(p2 - p1)
    g = go.Grasp.from_arrays([p1, p2], [-axis, axis], mu=0.5, model=model, torsion=torsion,
                             reference=[0.0, 0.0, 0.01])
    center = 0.5 * (p1 + p2)
    return SynthesizedGrasp(grasp=g, points=g.points.copy(), normals=g.normals.copy(), scores=scores,
                            center=center, axis=axis, approach=approach, width=float(np.linalg.norm(p2 - p1)),
                            pose=jaw_pose(center, axis, approach))


def finger_grasp() -> SynthesizedGrasp:
    """A three-finger grasp (no jaw fields)."""
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(3, 3)) * 0.03
    nrm = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    g = go.Grasp.from_arrays(pts, nrm, mu=[0.3, 0.7, 1e-12], model=["point", "point", "frictionless"],
                             reference=[0.001, -0.002, 0.003])
    return SynthesizedGrasp(grasp=g, points=g.points.copy(), normals=g.normals.copy(),
                            scores={"margin": -np.inf, "mu_star": np.inf, "force_closure": False, "epsilon": 0.0,
                                    "custom": np.nan})


def make_result(mesh_source: str | None, sha: str | None = None) -> SynthesisResult:
    """Three grasps: two jaw grasps (soft, point) and a three-finger grasp; inf scores included."""
    a = jaw_grasp([0.031, 0.002, 0.012], [-0.029, -0.001, 0.012], [0.0, 0.0, 1.0], model="soft", torsion=0.0041,
                  scores={"margin": 0.31, "mu_star": 0.1234567890123, "clearance": np.inf, "antipodal_angle": 0.05})
    b = jaw_grasp([0.0, 0.04, 0.0], [0.0, -0.04, 0.0], [0.6, 0.0, 0.8], model="point", torsion=0.0,
                  scores={"margin": 0.0, "mu_star": np.inf, "clearance": 0.002, "antipodal_angle": 0.0})
    return SynthesisResult((a, b, finger_grasp()), "", {"time_total": 0.25, "limit": np.inf},
                           {"mu": 0.5, "max_width": 0.085, "budget": -np.inf, "gripper": {"pad_radius": 0.01}},
                           mesh_source, sha, "antipodal", 0.001, ("merged 3 duplicate vertices (UV seams)",))


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """``tmp/meshes/box.obj``, an empty ``tmp/out`` and ``tmp/elsewhere``; the working folder is ``tmp``."""
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "box.obj").write_bytes(MESH_BYTES)
    (tmp_path / "out").mkdir()
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def result(tree):
    return make_result(os.path.join("meshes", "box.obj"), hashlib.sha256(MESH_BYTES).hexdigest())


@pytest.fixture
def doc(result, tree):
    """A valid grasp-file document (as JSON data)."""
    return json.loads(json.dumps(grasps_to_dict(result, tree / "out")))


def assert_same(a: SynthesisResult, b: SynthesisResult) -> None:
    """Bitwise equal grasps, scores (inf and nan included), parameters and stats."""
    assert len(a) == len(b)
    for s, t in zip(a, b):
        for name in ("points", "normals", "mu", "torsion", "reference"):
            x, y = getattr(s.grasp, name), getattr(t.grasp, name)
            assert x.dtype == y.dtype == np.float64 and np.array_equal(x, y), name
        assert s.grasp.models == t.grasp.models
        assert np.array_equal(s.points, t.points) and np.array_equal(s.normals, t.normals)
        for name in ("center", "axis", "approach", "pose"):
            x, y = getattr(s, name), getattr(t, name)
            assert (x is None and y is None) or np.array_equal(x, y), name
        assert s.width == t.width
        assert s.scores.keys() == t.scores.keys()
        for k in s.scores:
            x, y = s.scores[k], t.scores[k]
            assert type(x) is type(y) and (x == y or (math.isnan(x) and math.isnan(y))), k
    assert a.parameters == b.parameters and a.stats == b.stats
    assert (a.pipeline, a.reason, a.mesh_sha256, a.mesh_scale, a.mesh_notes) == \
           (b.pipeline, b.reason, b.mesh_sha256, b.mesh_scale, b.mesh_notes)


# ====================================================================== round trips
def test_round_trip_is_exact(result, tree):
    path = save_grasps(result, tree / "out" / "g.json")
    back = load_grasps(path)
    assert_same(result, back)
    assert back[1].scores["mu_star"] == math.inf and back[2].scores["margin"] == -math.inf
    assert back.parameters["budget"] == -math.inf and back.stats["limit"] == math.inf
    assert back[2].pose is None and back[2].width is None
    # the file stores inf as the string "inf" and nothing JSON cannot represent
    text = (tree / "out" / "g.json").read_text(encoding="utf-8")
    assert '"mu_star": "inf"' in text and "Infinity" not in text and "NaN" not in text


def test_round_trip_twice_is_stable(result, tree):
    first = load_grasps(save_grasps(result, tree / "out" / "a.json"))
    second = load_grasps(save_grasps(first, tree / "elsewhere" / "b.json"))
    assert_same(first, second)
    assert second.mesh_source == first.mesh_source == str(tree / "meshes" / "box.obj")


def test_analysis_of_loaded_grasp_is_identical(result, tree):
    back = load_grasps(save_grasps(result, tree / "out" / "g.json"))
    for s, t in zip(result, back):
        a, b = go.force_closure(s.grasp), go.force_closure(t.grasp)
        assert a.margin == b.margin and a.is_force_closure == b.is_force_closure


def test_optional_fields_null_or_missing_and_unknown_keys(doc, tree):
    for e in doc["grasps"]:
        for key in ("center", "axis", "approach", "width", "pose"):
            e[key] = None
        del e["rank"]
        e["future_field"] = {"anything": [1, "x"]}
    del doc["grasps"][0]["center"]
    doc["mesh"] = None
    for key in ("graspopt_version", "created", "conventions", "pipeline", "parameters", "stats", "reason"):
        del doc[key]
    doc["added_later"] = 5
    path = tree / "out" / "min.json"
    path.write_text(json.dumps(doc))
    back = load_grasps(path)
    assert len(back) == 3 and all(s.pose is None and s.center is None for s in back)
    assert back.mesh_source is None and back.mesh_path is None and back.mesh_scale == 1.0
    assert (back.pipeline, back.reason, back.parameters, back.stats) == ("", "", {}, {})


def test_empty_grasp_list_with_reason(tree):
    res = SynthesisResult((), "no force-closure grasp found at mu=0.1", {}, {}, None, None, "multifinger")
    back = load_grasps(save_grasps(res, tree / "out" / "empty.json"))
    assert len(back) == 0 and back.reason == res.reason and back.pipeline == "multifinger"


def test_strings_are_not_turned_into_numbers(doc, tree):
    doc["reason"] = "inf"
    doc["mesh"]["notes"] = ["nan"]
    path = tree / "out" / "s.json"
    path.write_text(json.dumps(doc))
    back = load_grasps(path)
    assert back.reason == "inf" and back.mesh_notes == ("nan",)


def test_utf8_bom_is_accepted(doc, tree):
    path = tree / "out" / "bom.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(doc).encode())
    assert len(load_grasps(path)) == 3


# ====================================================================== corrupt files
def _set(path: str, value):
    """An edit that sets ``doc[path]`` (dotted, with [i] indices) to ``value``."""
    def edit(doc):
        *head, last = _keys(path)
        node = doc
        for k in head:
            node = node[k]
        node[last] = value
    return edit


def _del(path: str):
    def edit(doc):
        *head, last = _keys(path)
        node = doc
        for k in head:
            node = node[k]
        del node[last]
    return edit


def _keys(path: str) -> list:
    out = []
    for part in path.replace("]", "").split("."):
        name, *idx = part.split("[")
        if name:
            out.append(name)
        out.extend(int(i) for i in idx)
    return out


def _pose_edit(i: int, fn):
    def edit(doc):
        T = np.array(doc["grasps"][i]["pose"])
        doc["grasps"][i]["pose"] = fn(T).tolist()
    return edit


def _reflect(T):
    T = T.copy()
    T[:3, 1] *= -1.0   # still orthonormal, columns 1 and 3 unchanged: a reflection
    return T


def _stretch(T):
    T = T.copy()
    T[:3, 1] *= 1.01
    return T


def _coincide(doc):
    cs = doc["grasps"][2]["contacts"]
    cs[1]["position"] = list(cs[0]["position"])


def _raw(text: bytes):
    return text


CORRUPT = [
    # --- the file itself
    ("not-utf8", "path", _raw(b'{"schema": "graspopt.grasps/1", "reason": "\xff\xfe"}')),
    ("latin1", "path", _raw('{"schema": "graspopt.grasps/1", "reason": "caf\u00e9"}'.encode("latin-1"))),
    ("not-json", "path", _raw(b'{"schema": "graspopt.grasps/1", grasps: []}')),
    ("truncated", "path", _raw(b'{"schema": "graspopt.grasps/1", "grasps": [{"rank": 1, ')),
    ("empty-file", "path", _raw(b"")),
    ("top-level-list", "path", _raw(b"[]")),
    ("top-level-string", "path", _raw(b'"graspopt.grasps/1"')),
    ("top-level-null", "path", _raw(b"null")),
    # --- schema and top-level fields
    ("schema-missing", "schema", _del("schema")),
    ("schema-wrong", "schema", _set("schema", "other")),
    ("schema-newer", "schema", _set("schema", "graspopt.grasps/2")),
    ("schema-number", "schema", _set("schema", 1)),
    ("grasps-missing", "grasps", _del("grasps")),
    ("grasps-object", "grasps", _set("grasps", {"0": {}})),
    ("pipeline-number", "pipeline", _set("pipeline", 5)),
    ("reason-null", "reason", _set("reason", None)),
    ("parameters-list", "parameters", _set("parameters", [1, 2])),
    ("stats-string", "stats", _set("stats", "fast")),
    # --- mesh
    ("mesh-list", "mesh", _set("mesh", ["box.obj"])),
    ("mesh-path-number", "mesh.path", _set("mesh.path", 5)),
    ("mesh-path-empty", "mesh.path", _set("mesh.path", "")),
    ("mesh-absolute-path-list", "mesh.absolute_path", _set("mesh.absolute_path", ["/a"])),
    ("mesh-sha-short", "mesh.sha256", _set("mesh.sha256", "abc123")),
    ("mesh-sha-not-hex", "mesh.sha256", _set("mesh.sha256", "z" * 64)),
    ("mesh-scale-string", "mesh.scale", _set("mesh.scale", "0.001")),
    ("mesh-scale-negative", "mesh.scale", _set("mesh.scale", -1.0)),
    ("mesh-scale-bool", "mesh.scale", _set("mesh.scale", True)),
    ("mesh-notes-string", "mesh.notes", _set("mesh.notes", "repaired")),
    ("mesh-notes-number", "mesh.notes[0]", _set("mesh.notes[0]", 3)),
    # --- grasps and contacts
    ("grasp-list", "grasps[1]", _set("grasps[1]", [1, 2])),
    ("rank-zero", "grasps[0].rank", _set("grasps[0].rank", 0)),
    ("rank-string", "grasps[0].rank", _set("grasps[0].rank", "1")),
    ("contacts-missing", "grasps[0].contacts", _del("grasps[0].contacts")),
    ("contacts-empty", "grasps[2].contacts", _set("grasps[2].contacts", [])),
    ("contacts-object", "grasps[2].contacts", _set("grasps[2].contacts", {"position": [0, 0, 0]})),
    ("contact-not-object", "grasps[1].contacts[0]", _set("grasps[1].contacts[0]", [0.0, 0.0, 0.0])),
    ("position-missing", "grasps[2].contacts[1].position", _del("grasps[2].contacts[1].position")),
    ("position-four", "grasps[2].contacts[1].position", _set("grasps[2].contacts[1].position", [0, 0, 0, 1])),
    ("position-nested", "grasps[2].contacts[1].position", _set("grasps[2].contacts[1].position", [[0], [0], [1]])),
    ("position-null-entry", "grasps[2].contacts[1].position", _set("grasps[2].contacts[1].position[2]", None)),
    ("normal-two", "grasps[2].contacts[0].normal", _set("grasps[2].contacts[0].normal", [1, 0])),
    ("normal-zero", "grasps[2].contacts[0].normal", _set("grasps[2].contacts[0].normal", [0, 0, 0])),
    ("normal-string", "grasps[2].contacts[0].normal", _set("grasps[2].contacts[0].normal", "up")),
    ("normal-string-entry", "grasps[2].contacts[0].normal", _set("grasps[2].contacts[0].normal", [1, "0", 0])),
    ("normal-bool-entry", "grasps[2].contacts[0].normal", _set("grasps[2].contacts[0].normal", [True, 0, 0])),
    ("coincident", "grasps[2].contacts[1].position", _coincide),
    ("mu-string", "grasps[1].contacts[1].mu", _set("grasps[1].contacts[1].mu", "0.5")),
    ("mu-bool", "grasps[1].contacts[1].mu", _set("grasps[1].contacts[1].mu", True)),
    ("mu-negative", "grasps[1].contacts[1].mu", _set("grasps[1].contacts[1].mu", -0.1)),
    ("mu-inf", "grasps[1].contacts[1].mu", _set("grasps[1].contacts[1].mu", "inf")),
    ("mu-null", "grasps[1].contacts[1].mu", _set("grasps[1].contacts[1].mu", None)),
    ("mu-missing", "grasps[1].contacts[1].mu", _del("grasps[1].contacts[1].mu")),
    ("model-unknown", "grasps[0].contacts[0].model", _set("grasps[0].contacts[0].model", "sticky")),
    ("model-number", "grasps[0].contacts[0].model", _set("grasps[0].contacts[0].model", 1)),
    ("model-missing", "grasps[0].contacts[0].model", _del("grasps[0].contacts[0].model")),
    ("torsion-negative", "grasps[1].contacts[0].torsion", _set("grasps[1].contacts[0].torsion", -0.01)),
    ("torsion-soft-zero", "grasps[0].contacts[1].torsion", _set("grasps[0].contacts[1].torsion", 0.0)),
    ("torsion-string", "grasps[0].contacts[1].torsion", _set("grasps[0].contacts[1].torsion", "4 mm")),
    ("reference-missing", "grasps[0].reference", _del("grasps[0].reference")),
    ("reference-two", "grasps[0].reference", _set("grasps[0].reference", [0.0, 0.0])),
    # --- scores
    ("scores-missing", "grasps[0].scores", _del("grasps[0].scores")),
    ("scores-list", "grasps[0].scores", _set("grasps[0].scores", [0.3, 0.1])),
    ("mu-star-word", "grasps[0].scores.mu_star", _set("grasps[0].scores.mu_star", "high")),
    ("mu-star-negative", "grasps[0].scores.mu_star", _set("grasps[0].scores.mu_star", -0.5)),
    ("margin-nan", "grasps[0].scores.margin", _set("grasps[0].scores.margin", "nan")),
    ("margin-bool", "grasps[0].scores.margin", _set("grasps[0].scores.margin", True)),
    ("angle-range", "grasps[1].scores.antipodal_angle", _set("grasps[1].scores.antipodal_angle", 4.0)),
    ("force-closure-int", "grasps[2].scores.force_closure", _set("grasps[2].scores.force_closure", 1)),
    ("score-list", "grasps[2].scores.custom", _set("grasps[2].scores.custom", [1])),
    # --- jaw fields
    ("pose-3x3", "grasps[0].pose", _pose_edit(0, lambda T: T[:3, :3])),
    ("pose-ragged", "grasps[0].pose", _set("grasps[0].pose[2]", [0.0, 0.0, 1.0])),
    ("pose-string", "grasps[0].pose", _set("grasps[0].pose", "identity")),
    ("pose-string-entry", "grasps[0].pose", _set("grasps[0].pose[1][1]", "1")),
    ("pose-inf-entry", "grasps[0].pose", _set("grasps[0].pose[1][1]", 1e400)),
    ("pose-last-row", "grasps[0].pose", _set("grasps[0].pose[3]", [0.0, 0.0, 1.0, 1.0])),
    ("pose-stretched", "grasps[1].pose", _pose_edit(1, _stretch)),
    ("pose-reflection", "grasps[1].pose", _pose_edit(1, _reflect)),
    ("pose-vs-center", "grasps[1].pose", _set("grasps[1].center", [0.0, 0.0, 0.5])),
    ("axis-not-unit", "grasps[0].axis", _set("grasps[0].axis", [2.0, 0.0, 0.0])),
    ("axis-vs-pose", "grasps[0].pose", _set("grasps[0].axis", [0.0, 1.0, 0.0])),
    ("approach-not-perpendicular", "grasps[1].approach", _set("grasps[1].approach", [0.0, 1.0, 0.0])),
    ("approach-bool", "grasps[1].approach", _set("grasps[1].approach", [False, False, True])),
    ("center-two", "grasps[0].center", _set("grasps[0].center", [0.0, 0.0])),
    ("width-word", "grasps[1].width", _set("grasps[1].width", "wide")),
    ("width-zero", "grasps[1].width", _set("grasps[1].width", 0)),
    ("width-negative", "grasps[1].width", _set("grasps[1].width", -0.06)),
    ("width-bool", "grasps[1].width", _set("grasps[1].width", True)),
    ("width-list", "grasps[1].width", _set("grasps[1].width", [0.06])),
]


@pytest.mark.parametrize("name, prefix, change", CORRUPT, ids=[c[0] for c in CORRUPT])
def test_corrupt_file(doc, tree, name, prefix, change):
    path = tree / "out" / f"{name}.json"
    if isinstance(change, bytes):
        path.write_bytes(change)
    else:
        bad = copy.deepcopy(doc)
        change(bad)
        path.write_text(json.dumps(bad))
    with pytest.raises(go.GraspInputError) as exc:
        load_grasps(path)
    msg = str(exc.value)
    assert msg.startswith(prefix + ":") or msg.startswith(prefix + "["), msg
    assert "\n" not in msg


@pytest.mark.parametrize("edit, message", [
    (_set("grasps[2].contacts[0].normal", [1, 0]), "grasps[2].contacts[0].normal: expected 3 numbers, got [1, 0]"),
    (_pose_edit(0, lambda T: T[:3, :3]), "grasps[0].pose: expected a 4x4 matrix, got shape (3, 3)"),
    (_set("grasps[1].width", "wide"), "grasps[1].width: must be a positive number, got 'wide'"),
    (_set("grasps[1].contacts[1].mu", "high"), "grasps[1].contacts[1].mu: must be a finite number >= 0, got 'high'"),
    (_set("schema", "other"), "schema: expected 'graspopt.grasps/1', got 'other'"),
])
def test_corrupt_file_exact_messages(doc, tree, edit, message):
    edit(doc)
    path = tree / "out" / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(go.GraspInputError) as exc:
        load_grasps(path)
    assert str(exc.value) == message


def _with_literal(doc, path: str, literal: str) -> str:
    """JSON text of ``doc`` with the value at ``path`` written as a bare literal (``Infinity``, ``NaN``)."""
    _set(path, "@@literal@@")(doc)
    return json.dumps(doc).replace('"@@literal@@"', literal)


@pytest.mark.parametrize("field, literal, ok", [
    ("grasps[1].contacts[0].torsion", "Infinity", False),
    ("grasps[1].contacts[0].position[1]", "NaN", False),
    ("grasps[1].width", "Infinity", False),
    ("grasps[0].reference[0]", "-Infinity", False),
    ("grasps[1].scores.margin", "NaN", False),
    ("grasps[1].scores.mu_star", "Infinity", True),
    ("grasps[1].scores.clearance", "Infinity", True),
])
def test_json_non_finite_literals(doc, tree, field, literal, ok):
    path = tree / "out" / "lit.json"
    path.write_text(_with_literal(doc, field, literal))
    if ok:
        assert load_grasps(path)[1].scores[field.rsplit(".", 1)[1]] == math.inf
        return
    with pytest.raises(go.GraspInputError) as exc:
        load_grasps(path)
    assert str(exc.value).startswith(re.sub(r"\[\d+\]$", "", field)), str(exc.value)


@pytest.mark.parametrize("make, message", [
    (lambda t: t / "out" / "missing.json", "path: no such grasp file"),
    (lambda t: t / "out", "is a directory"),
    (lambda t: "/dev/null" if os.path.exists("/dev/null") and sys.platform != "win32" else None, "not a regular file"),
])
def test_not_a_grasp_file(tree, make, message):
    path = make(tree)
    if path is None:
        pytest.skip("no /dev/null here")
    with pytest.raises(go.GraspInputError, match=r"^path: ") as exc:
        load_grasps(path)
    assert message in str(exc.value)


def test_permission_denied(doc, tree, monkeypatch):
    path = tree / "out" / "locked.json"
    path.write_text(json.dumps(doc))
    real_open = builtins.open

    def guarded(file, *args, **kwargs):
        if os.fspath(file) == os.fspath(path):
            raise PermissionError(13, "Permission denied", os.fspath(file))
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded)
    with pytest.raises(go.GraspInputError, match=r"^path: permission denied"):
        load_grasps(path)


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0, reason="root (or Windows) reads any file")
def test_permission_denied_real_file(doc, tree):
    path = tree / "out" / "locked.json"
    path.write_text(json.dumps(doc))
    path.chmod(0)
    try:
        with pytest.raises(go.GraspInputError, match=r"^path: permission denied"):
            load_grasps(path)
    finally:
        path.chmod(0o644)


def test_path_of_wrong_type():
    with pytest.raises(go.GraspInputError, match=r"^path: "):
        load_grasps(3.5)


# ====================================================================== saving
def test_save_refuses_what_load_rejects(result, tree):
    bad = copy.copy(result.grasps[0])
    object.__setattr__(bad, "pose", np.eye(3))
    res = SynthesisResult((result[1], bad), "", {}, {}, None, None, "antipodal")
    target = tree / "out" / "never.json"
    with pytest.raises(go.GraspInputError, match=r"^grasps\[1\]\.pose: expected a 4x4 matrix"):
        save_grasps(res, target)
    assert not target.exists() and not (tree / "out" / "never.json.tmp").exists()


def test_save_errors(result, tree):
    with pytest.raises(go.GraspInputError, match=r"^result: "):
        save_grasps([result[0]], tree / "out" / "x.json")
    with pytest.raises(go.GraspInputError, match=r"^path: folder .* does not exist"):
        save_grasps(result, tree / "nowhere" / "x.json")
    with pytest.raises(go.GraspInputError, match=r"^path: .* is a folder"):
        save_grasps(result, tree / "out")
    odd = SynthesisResult((), "", {}, {"callback": object()}, None, None, "antipodal")
    with pytest.raises(go.GraspInputError, match=r"^parameters: "):
        save_grasps(odd, tree / "out" / "x.json")
    assert not (tree / "out" / "x.json").exists()


# ====================================================================== mesh location
def test_mesh_path_relative_to_the_grasp_file(result, tree):
    path = save_grasps(result, tree / "out" / "g.json")
    mesh = json.loads((tree / "out" / "g.json").read_text())["mesh"]
    assert mesh["path"] == "../meshes/box.obj"
    assert mesh["absolute_path"] == str(tree / "meshes" / "box.obj")
    assert mesh["sha256"] == hashlib.sha256(MESH_BYTES).hexdigest()
    assert (mesh["scale"], mesh["notes"]) == (0.001, ["merged 3 duplicate vertices (UV seams)"])
    os.chdir(tree / "elsewhere")                       # the stored path no longer works from here
    back = load_grasps(os.path.relpath(path, tree / "elsewhere"))
    assert back.mesh_source == str(tree / "meshes" / "box.obj")
    assert back.mesh_path == "../meshes/box.obj" and back.grasp_file == str(tree / "out" / "g.json")
    assert resolve_mesh(back) == str(tree / "meshes" / "box.obj")
    assert resolve_mesh(path) == str(tree / "meshes" / "box.obj")


def test_moved_tree_uses_the_relative_path(result, tree):
    save_grasps(result, tree / "out" / "g.json")
    moved = tree / "elsewhere" / "copy"
    shutil.copytree(tree / "out", moved / "out")
    shutil.copytree(tree / "meshes", moved / "meshes")
    (moved / "meshes" / "box.obj").write_bytes(MESH_BYTES)
    back = load_grasps(moved / "out" / "g.json")
    assert back.mesh_source == str(moved / "meshes" / "box.obj")   # not the absolute path of the original


def test_mesh_found_by_absolute_path_when_only_the_grasp_file_moves(result, tree):
    save_grasps(result, tree / "out" / "g.json")
    shutil.move(str(tree / "out" / "g.json"), str(tree / "elsewhere" / "g.json"))
    (tree / "elsewhere" / "sub").mkdir()
    os.chdir(tree / "elsewhere" / "sub")
    back = load_grasps(tree / "elsewhere" / "g.json")
    assert back.mesh_source == str(tree / "meshes" / "box.obj")


def test_missing_mesh_keeps_the_stored_strings(result, tree):
    path = save_grasps(result, tree / "out" / "g.json")
    (tree / "meshes" / "box.obj").rename(tree / "meshes" / "box.bak")
    back = load_grasps(path)
    assert back.mesh_source is None
    assert back.mesh_path == "../meshes/box.obj" and back.mesh_absolute_path == str(tree / "meshes" / "box.obj")
    with pytest.raises(go.GraspInputError, match=r"^mesh\.path: the mesh file is not found") as exc:
        resolve_mesh(back)
    assert str(tree / "meshes" / "box.obj") in str(exc.value)
    # saved again as loaded: the stored strings are kept, nothing invented
    again = json.loads(open(save_grasps(back, tree / "out" / "again.json")).read())["mesh"]
    assert again["path"] == "../meshes/box.obj" and again["absolute_path"] == str(tree / "meshes" / "box.obj")
    # the mesh comes back: resolve_mesh finds it without reloading
    (tree / "meshes" / "box.bak").rename(tree / "meshes" / "box.obj")
    assert resolve_mesh(back) == str(tree / "meshes" / "box.obj")


def test_changed_mesh_is_detected(result, tree):
    path = save_grasps(result, tree / "out" / "g.json")
    (tree / "meshes" / "box.obj").write_bytes(MESH_BYTES + b"v 0 0 1\n")
    back = load_grasps(path)                            # loading does not read the mesh
    assert back.mesh_source == str(tree / "meshes" / "box.obj")
    with pytest.raises(go.GraspInputError, match=r"^mesh\.sha256: the mesh file at .* has changed"):
        resolve_mesh(back)
    assert resolve_mesh(back, check_sha256=False) == str(tree / "meshes" / "box.obj")


def test_old_file_with_only_a_path(doc, tree):
    """Files written before absolute_path: ``path`` relative to the folder they were saved from."""
    doc["mesh"] = {"path": "meshes/box.obj", "sha256": hashlib.sha256(MESH_BYTES).hexdigest()}
    path = tree / "out" / "old.json"
    path.write_text(json.dumps(doc))
    back = load_grasps(path)                            # working folder = tree, where it was saved
    assert back.mesh_source == str(tree / "meshes" / "box.obj")
    assert back.mesh_scale == 1.0 and back.mesh_notes == ()
    assert resolve_mesh(back) == str(tree / "meshes" / "box.obj")
    os.chdir(tree / "elsewhere")
    back = load_grasps(path)
    assert back.mesh_source is None and back.mesh_path == "meshes/box.obj"
    with pytest.raises(go.GraspInputError, match=r"^mesh\.path: "):
        resolve_mesh(back)


def test_source_that_is_not_a_file(tree):
    res = make_result("primitive:box")
    path = save_grasps(res, tree / "out" / "p.json")
    mesh = json.loads(open(path).read())["mesh"]
    assert mesh["path"] == "primitive:box" and mesh["absolute_path"] is None
    back = load_grasps(path)
    assert back.mesh_source is None and back.mesh_path == "primitive:box"
    with pytest.raises(go.GraspInputError, match=r"^mesh\.path: "):
        resolve_mesh(back)


def test_resolve_fresh_result_and_bad_input(result, tree):
    assert resolve_mesh(result) == str(tree / "meshes" / "box.obj")
    as_path = make_result(tree / "meshes" / "box.obj")          # a PathLike source is stored as a string
    mesh = json.loads(open(save_grasps(as_path, tree / "out" / "p.json")).read())["mesh"]
    assert mesh["path"] == "../meshes/box.obj"
    with pytest.raises(go.GraspInputError, match=r"^mesh\.path: this run records no mesh"):
        resolve_mesh(make_result(None))
    with pytest.raises(go.GraspInputError, match=r"^source: "):
        resolve_mesh(42)
