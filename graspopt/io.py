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
         "contacts": [{"position": [x, y, z], "normal": [nx, ny, nz], "mu": f, "model": str, "torsion": f,
                       "mu2": f, "tangent": [x, y, z]}],   # mu2: elliptic contacts; tangent: when set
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
    ``"point"``, ``"soft"`` or ``"elliptic"``) and ``torsion`` (finite, >= 0;
    > 0 for soft contacts), all required; optional ``mu2`` (finite, >= 0, the
    elliptic coefficient along the second tangent; default ``mu``) and
    ``tangent`` (3 finite numbers, the first tangent axis; when one contact
    of a grasp has it, every one must).  ``reference``: 3 finite numbers, required.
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
from pathlib import PurePath
from typing import Any

import numpy as np

from ._files import atomic_write, check_output_file
from .cones.models import MODELS
from .errors import GraspInputError
from ._grasp_schema import SCHEMA, fail as _fail, parse as _parse, unclean as _unclean
from .grasp import Grasp
from .synthesis.results import SynthesisResult, SynthesizedGrasp

CONVENTIONS = ("outward surface normals; fingers push along -normal; SI units (m, N, N m); torques about "
               "'reference'; pose maps the gripper frame (origin: grasp centre, x: closing axis from contact 1 "
               "to contact 2, z: approach from palm to object) to the object frame")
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


def _contact_record(g: Grasp, j: int) -> dict[str, Any]:
    """Contact ``j`` of ``g`` as a file record (``mu2`` for elliptic contacts, ``tangent`` when the grasp has them)."""
    rec: dict[str, Any] = {"position": g.points[j], "normal": g.normals[j], "mu": g.mu[j], "model": g.models[j],
                           "torsion": g.torsion[j]}
    if MODELS[g.models[j]].anisotropic:
        rec["mu2"] = g.mu2[j]
    if g.tangent is not None:
        rec["tangent"] = g.tangent[j]
    return rec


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
            "contacts": [_contact_record(g, j) for j in range(g.m)],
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
