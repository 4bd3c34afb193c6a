"""Grasp files: the JSON schema ``graspopt.grasps/1``.

A file holds one synthesis run::

    {
      "schema": "graspopt.grasps/1",
      "graspopt_version": "0.1.0",
      "created": "2026-12-13T06:20:00Z",
      "conventions": "...",                    # the text of CONVENTIONS below
      "pipeline": "antipodal" | "multifinger",
      "mesh": {"path": str | null, "absolute_path": str | null, "sha256": str | null,
               "scale": float, "notes": [str]},
      "parameters": {...},                      # every argument of the run, gripper included
      "stats": {...},                           # counts and timings per stage
      "reason": "",                             # why the list is empty, if it is
      "grasps": [                               # best first
        {"rank": 1,
         "contacts": [{"position": [x, y, z], "normal": [nx, ny, nz], "mu": f, "model": str, "torsion": f}],
         "reference": [x, y, z],                # torque reference (object centre of mass)
         "scores": {"margin": f, "mu_star": f, ...},
         # parallel-jaw grasps only (null otherwise):
         "center": [x, y, z], "axis": [x, y, z], "approach": [x, y, z], "width": f,
         "pose": [[4 x 4]]}
      ]
    }

``inf`` values (``mu_star`` of a grasp that is never force closure) are
written as the string ``"inf"``.  :func:`load_grasps` rebuilds the same
:class:`~graspopt.Grasp` objects, bit for bit.

Fields
------
Unknown keys are ignored (later versions of the schema only add fields).
``schema`` and ``grasps`` are required; ``graspopt_version``, ``created``,
``conventions``, ``pipeline`` and ``reason`` are strings (default ``""``);
``parameters`` and ``stats`` are objects (default ``{}``); ``mesh`` is an
object or null.

``mesh``
    ``path``: the mesh file relative to the grasp file's folder (forward
    slashes; absolute when the mesh is on another drive), or a source that
    is not a file (``"primitive:box"``) as given.  ``absolute_path``: the
    absolute path at save time (null for a source that is not a file).
    ``sha256``: 64 hexadecimal digits of the file's SHA-256, or null.
    ``scale``: positive factor applied to the file's coordinates (default 1).
    ``notes``: strings, what loading the mesh repaired (default ``[]``).
    Every field may be missing (files written before ``absolute_path``
    existed have ``path`` relative to the folder they were saved from).
``grasps[i]``
    ``contacts`` (required, at least one), each with ``position`` and
    ``normal`` (3 finite numbers; the normal nonzero, normalised on
    loading), ``mu`` (finite, >= 0), ``model`` (``"frictionless"``,
    ``"point"`` or ``"soft"``) and ``torsion`` (finite, >= 0; > 0 for soft
    contacts), all required.  ``reference``: 3 finite numbers, required.
    ``scores``: required object of named numbers or booleans; numbers may be
    ``"inf"``, ``"-inf"`` or ``"nan"``, except ``margin`` (not NaN),
    ``mu_star`` (>= 0 or ``"inf"``), ``clearance`` (not NaN),
    ``antipodal_angle`` (finite, in [0, pi]), ``epsilon`` (finite, >= 0)
    and ``force_closure`` (a boolean).  ``rank``: optional positive integer,
    informational (the list order is the rank).
    ``center`` (3 finite numbers), ``axis`` and ``approach`` (unit vectors
    within 1e-6, perpendicular within 1e-6; they are *not* renormalised, a
    vector of another length means the file was edited inconsistently),
    ``width`` (positive finite) and ``pose`` (a rigid transform: rotation
    block orthonormal with determinant +1 within 1e-6, last row exactly
    ``[0, 0, 0, 1]``, and columns 1, 3, 4 equal to ``axis``, ``approach``,
    ``center`` within 1e-6 where those are given): each null or missing for
    grasps that are not parallel-jaw grasps.

Every violation raises :class:`~graspopt.GraspInputError` whose message
starts with the field's path, e.g. ``grasps[2].contacts[0].normal: expected
3 numbers, got [1, 0]``.  Problems with the file itself (missing, a
directory, unreadable, not UTF-8, not JSON, not an object) start with
``path:``.  :func:`save_grasps` applies the same checks before writing, so
it never writes a file :func:`load_grasps` rejects.

Mesh location
-------------
:func:`load_grasps` looks for the mesh at ``path`` relative to the grasp
file's folder, then at ``absolute_path`` (for files without
``absolute_path``: at ``path`` relative to the current folder, what ``path``
meant when they were written).  ``SynthesisResult.mesh_source`` is the
absolute path found, or ``None``; the stored strings stay in
``mesh_path`` / ``mesh_absolute_path`` either way.  Loading never reads the
mesh; :func:`resolve_mesh` finds it again and checks its SHA-256.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import math
import os
import re
from pathlib import PurePath
from typing import Any, Callable, NoReturn, TypeVar

import numpy as np

from ._files import atomic_write, check_output_file
from .errors import GraspInputError
from ._numbers import as_float_array
from .grasp import MODELS, Grasp
from .synthesis.results import SynthesisResult, SynthesizedGrasp

SCHEMA = "graspopt.grasps/1"
CONVENTIONS = ("outward surface normals; fingers push along -normal; SI units (m, N, N m); torques about "
               "'reference'; pose maps the gripper frame (origin: grasp centre, x: closing axis from contact 1 "
               "to contact 2, z: approach from palm to object) to the object frame")
FRAME_TOL = 1e-6   # unit axes, perpendicularity, rotation orthonormality and pose/axis agreement

_T = TypeVar("_T")
_MARKERS = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}
_SHA256 = re.compile(r"[0-9a-fA-F]{64}")
_GRASP_ERROR = re.compile(r"^(points|normals|mu|torsion|model)\[(\d+)\]: (.*)$", re.S)
_CONTACT_FIELD = {"points": "position", "normals": "normal", "mu": "mu", "torsion": "torsion", "model": "model"}


# ---------------------------------------------------------------------- writing
def _clean(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else ("inf" if f > 0 else "-inf" if f < 0 else "nan")
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.bool_,)):
        return bool(v)
    return v


def _unclean(v: Any) -> Any:
    """``"inf"``/``"-inf"``/``"nan"`` back to floats (the free-form ``parameters`` and ``stats``)."""
    if isinstance(v, dict):
        return {k: _unclean(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_unclean(x) for x in v]
    if isinstance(v, str) and v in _MARKERS:
        return _MARKERS[v]
    return v


def _mesh_record(result: SynthesisResult, folder: str) -> dict[str, Any]:
    src = None if result.mesh_source is None else os.fspath(result.mesh_source)
    path: str | None
    absolute_path: str | None
    if src is not None and os.path.isfile(src):
        absolute = os.path.abspath(src)
        try:
            rel = os.path.relpath(absolute, folder)
        except ValueError:          # another drive (Windows): no relative path exists
            rel = absolute
        path, absolute_path = PurePath(rel).as_posix(), absolute
    elif src is not None:           # not a file (e.g. "primitive:box"): stored as given
        path, absolute_path = src, None
    else:                           # loaded from a file whose mesh was not found: kept as stored
        path, absolute_path = result.mesh_path, result.mesh_absolute_path
    return {"path": path, "absolute_path": absolute_path, "sha256": result.mesh_sha256,
            "scale": result.mesh_scale, "notes": list(result.mesh_notes)}


def grasps_to_dict(result: SynthesisResult, folder: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The JSON-ready dictionary of a synthesis run (see the module docstring).

    ``folder`` is where the grasp file goes (``mesh.path`` is relative to
    it); default the current folder.
    """
    from . import __version__

    if not isinstance(result, SynthesisResult):
        raise GraspInputError(f"result: expected a SynthesisResult, got {type(result).__name__}")
    where = os.path.abspath(os.fspath(folder) if folder is not None else os.curdir)
    out: dict[str, Any] = {
        "schema": SCHEMA,
        "graspopt_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "conventions": CONVENTIONS,
        "pipeline": result.pipeline,
        "mesh": _mesh_record(result, where),
        "parameters": result.parameters,
        "stats": result.stats,
        "reason": result.reason,
        "grasps": [],
    }
    for rank, s in enumerate(result.grasps, start=1):
        if not isinstance(s, SynthesizedGrasp) or not isinstance(s.grasp, Grasp):
            raise GraspInputError(f"grasps[{rank - 1}]: expected a SynthesizedGrasp, got {type(s).__name__}")
        g = s.grasp
        out["grasps"].append({
            "rank": rank,
            "contacts": [{"position": p, "normal": n, "mu": u, "model": md, "torsion": t}
                         for p, n, u, md, t in zip(g.points, g.normals, g.mu, g.models, g.torsion)],
            "reference": g.reference,
            "scores": s.scores,
            "center": s.center, "axis": s.axis, "approach": s.approach, "width": s.width, "pose": s.pose,
        })
    cleaned: dict[str, Any] = _clean(out)
    return cleaned


def save_grasps(result: SynthesisResult, path: str | os.PathLike[str]) -> str:
    """Write ``result`` as a ``graspopt.grasps/1`` JSON file; returns the path.

    The mesh is recorded relative to the file's folder and as an absolute
    path (see the module docstring).  The data are checked as
    :func:`load_grasps` checks them before anything is written, and the file
    is replaced atomically.
    """
    path = check_output_file(_fspath(path), "path")
    folder = os.path.dirname(os.path.abspath(path))
    data = grasps_to_dict(result, folder)
    _parse(data)                       # never write a file that load_grasps rejects
    try:
        text = json.dumps(data, indent=1, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise GraspInputError(f"parameters: cannot be written as JSON ({exc})") from None
    try:
        atomic_write(path, lambda fh: fh.write(text))   # never leaves a half-written or temporary file
    except OSError as exc:
        raise GraspInputError(f"path: cannot write {path!r} ({exc.strerror or exc})") from None
    return path


# ---------------------------------------------------------------------- reading
def _fspath(path: Any) -> str:
    try:
        p: str = os.fspath(path)
    except TypeError:
        raise GraspInputError(f"path: expected a file path, got {type(path).__name__}") from None
    return p


def _got(v: Any, limit: int = 60) -> str:
    r = repr(v)
    return r if len(r) <= limit else r[:limit - 3] + "..."


def _fail(where: str, msg: str) -> NoReturn:
    raise GraspInputError(f"{where}: {msg}")


def _object(v: Any, where: str, what: str = "an object") -> dict[str, Any]:
    if not isinstance(v, dict):
        _fail(where, f"expected {what}, got {_got(v)}")
    return v


def _required(d: dict[str, Any], key: str, where: str) -> Any:
    if key not in d:
        _fail(f"{where}.{key}" if where else key, "missing required field")
    return d[key]


def _string(v: Any, where: str, *, nullable: bool = False) -> Any:
    if v is None and nullable:
        return None
    if not isinstance(v, str):
        _fail(where, f"expected a string{' or null' if nullable else ''}, got {_got(v)}")
    return v


def _number(v: Any, where: str, what: str, *, minimum: float | None = None, positive: bool = False) -> float:
    """A finite JSON number (booleans and strings rejected)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(where, f"must be {what}, got {_got(v)}")
    try:
        x = float(v)
    except OverflowError:
        _fail(where, f"must be {what}, got a number too large for a float")
    if not math.isfinite(x) or (positive and not x > 0) or (minimum is not None and x < minimum):
        _fail(where, f"must be {what}, got {_got(v)}")
    return x


def _vector(v: Any, where: str, n: int = 3) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n:
        _fail(where, f"expected {n} numbers, got {_got(v)}")
    a = as_float_array(v, where)
    if a.shape != (n,):
        _fail(where, f"expected {n} numbers, got {_got(v)}")
    bad = ~np.isfinite(a)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        _fail(f"{where}[{k}]", f"must be finite, got {_got(v[k])}")
    return a


def _unit(v: Any, where: str) -> np.ndarray:
    a = _vector(v, where)
    length = float(np.sqrt(a @ a))
    if abs(length - 1.0) > FRAME_TOL:
        _fail(where, f"must be a unit vector (length 1 within {FRAME_TOL:g}), got length {length:.9g}")
    return a


def _pose(v: Any, where: str) -> np.ndarray:
    if not isinstance(v, list) or not all(isinstance(r, list) for r in v):
        _fail(where, f"expected a 4x4 matrix (4 rows of 4 numbers), got {_got(v)}")
    if len(v) != 4 or any(len(r) != 4 for r in v):
        lengths = sorted({len(r) for r in v})
        got = (f"shape ({len(v)}, {lengths[0]})" if len(lengths) == 1 else
               f"shape ({len(v)},)" if not v else f"rows of lengths {[len(r) for r in v]}")
        _fail(where, f"expected a 4x4 matrix, got {got}")
    T = as_float_array(v, where)
    bad = ~np.isfinite(T)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        _fail(f"{where}[{i}][{j}]", f"must be finite, got {_got(v[i][j])}")
    if not np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0]):
        _fail(where, f"not a rigid transform: the last row must be [0, 0, 0, 1], got {_got(v[3])}")
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > FRAME_TOL:
        _fail(where, f"not a rigid transform: the rotation block is not orthonormal (max |R'R - I| = {err:.2e})")
    det = float(np.linalg.det(R))
    if abs(det - 1.0) > FRAME_TOL:
        _fail(where, f"not a rigid transform: the rotation block has determinant {det:.6g}, not +1")
    return T


def _score(k: str, v: Any, where: str) -> Any:
    if k == "force_closure" or (isinstance(v, bool) and k not in _NUMERIC_SCORES):
        if not isinstance(v, bool):
            _fail(where, f"must be true or false, got {_got(v)}")
        return v
    if isinstance(v, str) and v in _MARKERS:
        x = _MARKERS[v]
    elif isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(where, f"must be a number (or \"inf\", \"-inf\", \"nan\"), got {_got(v)}")
    else:
        try:
            x = float(v)
        except OverflowError:
            _fail(where, "must be a number, got a number too large for a float")
    rule = _NUMERIC_SCORES.get(k)
    if rule is not None and not rule[0](x):
        _fail(where, f"must be {rule[1]}, got {_got(v)}")
    return x


_NUMERIC_SCORES: dict[str, tuple[Callable[[float], bool], str]] = {
    "margin": (lambda x: not math.isnan(x), 'a number (or "inf"/"-inf")'),
    "mu_star": (lambda x: x >= 0, 'a number >= 0 or "inf"'),
    "clearance": (lambda x: not math.isnan(x), 'a number (or "inf")'),
    "antipodal_angle": (lambda x: 0.0 <= x <= math.pi, "an angle in [0, pi] (radians)"),
    "epsilon": (lambda x: math.isfinite(x) and x >= 0, "a finite number >= 0"),
}


def _parse_grasp(e: Any, where: str) -> SynthesizedGrasp:
    _object(e, where, "a grasp object")
    if "rank" in e and (isinstance(e["rank"], bool) or not isinstance(e["rank"], int) or e["rank"] < 1):
        _fail(f"{where}.rank", f"must be a positive integer, got {_got(e['rank'])}")
    cs = _required(e, "contacts", where)
    if not isinstance(cs, list):
        _fail(f"{where}.contacts", f"expected a list of contacts, got {_got(cs)}")
    if not cs:
        _fail(f"{where}.contacts", "empty: a grasp needs at least one contact")
    pts, nrm, mus, models, tors = [], [], [], [], []
    for j, c in enumerate(cs):
        cw = f"{where}.contacts[{j}]"
        _object(c, cw, "a contact object")
        pts.append(_vector(_required(c, "position", cw), f"{cw}.position"))
        n = _vector(_required(c, "normal", cw), f"{cw}.normal")
        if not float(np.abs(n).max()) > 0:
            _fail(f"{cw}.normal", "zero-length normal")
        nrm.append(n)
        mus.append(_number(_required(c, "mu", cw), f"{cw}.mu", "a finite number >= 0", minimum=0.0))
        model = _required(c, "model", cw)
        if not isinstance(model, str) or model not in MODELS:
            _fail(f"{cw}.model", f"unknown contact model {_got(model)}; use one of {', '.join(map(repr, MODELS))}")
        models.append(model)
        t = _number(_required(c, "torsion", cw), f"{cw}.torsion", "a finite number >= 0 (metres)", minimum=0.0)
        if model == "soft" and not t > 0:
            _fail(f"{cw}.torsion", f"soft contacts need torsion > 0 (metres), got {_got(c['torsion'])}")
        tors.append(t)
    ref = _vector(_required(e, "reference", where), f"{where}.reference")
    try:
        g = Grasp.from_arrays(np.array(pts), np.array(nrm), mu=np.array(mus), model=models, torsion=np.array(tors),
                              reference=ref)
    except GraspInputError as exc:   # what only the whole grasp can tell, e.g. coincident contacts
        mm = _GRASP_ERROR.match(str(exc))
        if mm is None:
            raise GraspInputError(f"{where}.contacts: {exc}") from None
        detail = re.sub(r"\bpoints\[(\d+)\]", r"contacts[\1].position", mm.group(3))
        raise GraspInputError(f"{where}.contacts[{mm.group(2)}].{_CONTACT_FIELD[mm.group(1)]}: {detail}") from None

    sw = f"{where}.scores"
    scores = {k: _score(k, v, f"{sw}.{k}") for k, v in _object(_required(e, "scores", where), sw).items()}

    def opt(key: str, parse: Callable[[Any, str], _T]) -> _T | None:
        v = e.get(key)
        return None if v is None else parse(v, f"{where}.{key}")

    center = opt("center", _vector)
    axis = opt("axis", _unit)
    approach = opt("approach", _unit)
    width = opt("width", lambda v, w: _number(v, w, "a positive number", positive=True))
    pose = opt("pose", _pose)
    if axis is not None and approach is not None and abs(float(axis @ approach)) > FRAME_TOL:
        _fail(f"{where}.approach", f"must be perpendicular to axis (|axis . approach| = {abs(axis @ approach):.2e})")
    if pose is not None:
        for col, name, vec in ((0, "axis", axis), (2, "approach", approach), (3, "center", center)):
            if vec is not None and float(np.abs(pose[:3, col] - vec).max()) > FRAME_TOL:
                _fail(f"{where}.pose", f"column {col + 1} must equal {name} (within {FRAME_TOL:g}), got "
                      f"{_got(pose[:3, col].tolist())} against {_got(vec.tolist())}")
    return SynthesizedGrasp(grasp=g, points=g.points.copy(), normals=g.normals.copy(), scores=scores,
                            center=center, axis=axis, approach=approach, width=width, pose=pose)


def _parse(data: Any) -> tuple[SynthesisResult, dict[str, Any]]:
    """Validate a ``graspopt.grasps/1`` document; the result and its mesh record (unresolved)."""
    if not isinstance(data, dict):
        _fail("path", f"the top level of a grasp file must be a JSON object, got {type(data).__name__}")
    if "schema" not in data:
        _fail("schema", f"missing required field (expected {SCHEMA!r}); is this a graspopt grasp file?")
    if data["schema"] != SCHEMA:
        hint = " (written by a newer graspopt?)" if str(data["schema"]).startswith("graspopt.grasps/") else ""
        _fail("schema", f"expected {SCHEMA!r}, got {_got(data['schema'])}{hint}")
    for key in ("graspopt_version", "created", "conventions", "pipeline", "reason"):
        if key in data:
            _string(data[key], key)
    for key in ("parameters", "stats"):
        if key in data:
            _object(data[key], key)

    mesh = data.get("mesh")
    rec: dict[str, Any] = {"path": None, "absolute_path": None, "sha256": None, "scale": 1.0, "notes": ()}
    if mesh is not None:
        _object(mesh, "mesh", "an object or null")
        for key in ("path", "absolute_path"):
            v = _string(mesh.get(key), f"mesh.{key}", nullable=True)
            if v == "":
                _fail(f"mesh.{key}", "empty string (use null for no mesh)")
            rec[key] = v
        sha = _string(mesh.get("sha256"), "mesh.sha256", nullable=True)
        if sha is not None and not _SHA256.fullmatch(sha):
            _fail("mesh.sha256", f"expected 64 hexadecimal digits, got {_got(sha)}")
        rec["sha256"] = sha
        if mesh.get("scale") is not None:
            rec["scale"] = _number(mesh["scale"], "mesh.scale", "a positive number", positive=True)
        notes = mesh.get("notes", [])
        if not isinstance(notes, list):
            _fail("mesh.notes", f"expected a list of strings, got {_got(notes)}")
        rec["notes"] = tuple(_string(x, f"mesh.notes[{k}]") for k, x in enumerate(notes))

    grasps = _required(data, "grasps", "")
    if not isinstance(grasps, list):
        _fail("grasps", f"expected a list of grasps, got {_got(grasps)}")
    out = tuple(_parse_grasp(e, f"grasps[{i}]") for i, e in enumerate(grasps))
    result = SynthesisResult(out, data.get("reason", ""), _unclean(data.get("stats", {})),
                             _unclean(data.get("parameters", {})), None, rec["sha256"], data.get("pipeline", ""),
                             rec["scale"], rec["notes"], mesh_path=rec["path"],
                             mesh_absolute_path=rec["absolute_path"])
    return result, rec


def _read_json(path: str) -> Any:
    if os.path.isdir(path):
        _fail("path", f"{path!r} is a directory, not a grasp file")
    if os.path.exists(path) and not os.path.isfile(path):
        _fail("path", f"{path!r} is not a regular file")
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        _fail("path", f"no such grasp file: {path!r}")
    except PermissionError:
        _fail("path", f"permission denied reading {path!r}")
    except OSError as exc:
        _fail("path", f"cannot read {path!r} ({exc.strerror or exc})")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        _fail("path", f"{path!r} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                      "a grasp file is JSON")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        _fail("path", f"{path!r} is not JSON (line {exc.lineno} column {exc.colno}: {exc.msg})")
    except (ValueError, RecursionError) as exc:
        _fail("path", f"{path!r} is not JSON ({type(exc).__name__}: {exc})")


def _mesh_candidates(stored: str | None, absolute: str | None, folder: str) -> list[str]:
    out = []
    if stored:
        out.append(stored if os.path.isabs(stored) else os.path.join(folder, stored))
    if absolute:
        out.append(absolute)
    elif stored and not os.path.isabs(stored):
        out.append(os.path.abspath(stored))   # no absolute_path: an older file, path relative to the working folder
    return out


def _find_mesh(stored: str | None, absolute: str | None, folder: str) -> str | None:
    for cand in _mesh_candidates(stored, absolute, folder):
        if os.path.isfile(cand):
            return os.path.normpath(os.path.abspath(cand))
    return None


def load_grasps(path: str | os.PathLike[str]) -> SynthesisResult:
    """Read a ``graspopt.grasps/1`` file back into a :class:`SynthesisResult` of the same grasps.

    Every field is checked (see the module docstring); any problem raises
    :class:`~graspopt.GraspInputError` starting with the field's path.
    ``mesh_source`` of the result is the absolute path of the mesh file
    (found from the grasp file's folder first, then at the recorded
    absolute path), or ``None`` when it is not found; the mesh is not read
    (:func:`resolve_mesh` checks its SHA-256).
    """
    path = _fspath(path)
    result, rec = _parse(_read_json(path))
    grasp_file = os.path.abspath(path)
    found = _find_mesh(rec["path"], rec["absolute_path"], os.path.dirname(grasp_file))
    return dataclasses.replace(result, mesh_source=found, grasp_file=grasp_file)


def _sha256(path: str) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as exc:
        _fail("mesh.path", f"cannot read the mesh file {path!r} ({exc.strerror or exc})")
    return h.hexdigest()


def resolve_mesh(source: SynthesisResult | str | os.PathLike[str], *, check_sha256: bool = True) -> str:
    """The absolute path of a synthesis run's mesh file, checked against its recorded SHA-256.

    Parameters
    ----------
    source : SynthesisResult or path
        A result (from a pipeline or :func:`load_grasps`) or a grasp file.
    check_sha256 : bool
        Hash the file and compare (skipped when the run recorded no hash).

    Returns
    -------
    str
        Absolute path of the mesh file.

    Raises
    ------
    GraspInputError
        ``mesh.path: ...`` when the run records no mesh file or it is not
        found (the message lists the places tried); ``mesh.sha256: the mesh
        file at ... has changed`` when its bytes differ from the recorded hash.
    """
    if isinstance(source, SynthesisResult):
        result = source
    elif isinstance(source, (str, os.PathLike)):
        result = load_grasps(source)
    else:
        raise GraspInputError(f"source: expected a SynthesisResult or a grasp file path, got {type(source).__name__}")
    src = result.mesh_source
    if src is not None and os.path.isfile(src):
        found: str | None = os.path.normpath(os.path.abspath(src))
        tried = [src]
    elif result.grasp_file is not None:
        folder = os.path.dirname(result.grasp_file)
        found = _find_mesh(result.mesh_path, result.mesh_absolute_path, folder)
        tried = _mesh_candidates(result.mesh_path, result.mesh_absolute_path, folder)
    else:
        found, tried = None, [src] if src else []
    if found is None:
        if not tried:
            _fail("mesh.path", "this run records no mesh file")
        _fail("mesh.path", f"the mesh file is not found (tried {', '.join(map(repr, tried))})")
    if check_sha256 and result.mesh_sha256 is not None:
        digest = _sha256(found)
        if digest != result.mesh_sha256.lower():
            _fail("mesh.sha256", f"the mesh file at {found!r} has changed since the grasps were computed "
                                 f"(its SHA-256 is {digest}, the run recorded {result.mesh_sha256})")
    return found


__all__ = ["CONVENTIONS", "SCHEMA", "grasps_to_dict", "load_grasps", "resolve_mesh", "save_grasps"]
