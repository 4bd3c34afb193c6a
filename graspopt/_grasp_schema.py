"""Reading ``graspopt.grasps/1`` data: every field checked, errors named by their path in the file.

:func:`parse` turns the decoded JSON of a grasp file into a :class:`~graspopt.SynthesisResult`, or raises
:class:`~graspopt.GraspInputError` whose message starts with the field's path, e.g.
``grasps[2].contacts[0].normal: expected 3 numbers, got [1, 0]``.  :func:`graspopt.save_grasps` runs the
same checks before writing, so it never writes a file that :func:`graspopt.load_grasps` rejects.  The
schema itself is described in :mod:`graspopt.io`.
"""

from __future__ import annotations

import math
import re
from typing import Any, Callable, NoReturn, TypeVar

import numpy as np

from ._numbers import as_float_array
from .errors import GraspInputError
from .grasp import MODELS, Grasp
from .synthesis.results import SynthesisResult, SynthesizedGrasp

SCHEMA = "graspopt.grasps/1"
FRAME_TOL = 1e-6   # unit axes, perpendicularity, rotation orthonormality and pose/axis agreement

_T = TypeVar("_T")
_MARKERS = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}
_SHA256 = re.compile(r"[0-9a-fA-F]{64}")
_GRASP_ERROR = re.compile(r"^(points|normals|mu2|mu|torsion|model|tangent)\[(\d+)\]: (.*)$", re.S)
_CONTACT_FIELD = {"points": "position", "normals": "normal", "mu": "mu", "torsion": "torsion", "model": "model",
                  "mu2": "mu2", "tangent": "tangent"}


def unclean(v: Any) -> Any:
    """``"inf"``/``"-inf"``/``"nan"`` back to floats (the free-form ``parameters`` and ``stats``)."""
    if isinstance(v, dict):
        return {k: unclean(x) for k, x in v.items()}
    if isinstance(v, list):
        return [unclean(x) for x in v]
    if isinstance(v, str) and v in _MARKERS:
        return _MARKERS[v]
    return v


def _got(v: Any, limit: int = 60) -> str:
    r = repr(v)
    return r if len(r) <= limit else r[:limit - 3] + "..."


def fail(where: str, msg: str) -> NoReturn:
    raise GraspInputError(f"{where}: {msg}")


def _object(v: Any, where: str, what: str = "an object") -> dict[str, Any]:
    if not isinstance(v, dict):
        fail(where, f"expected {what}, got {_got(v)}")
    return v


def _required(d: dict[str, Any], key: str, where: str) -> Any:
    if key not in d:
        fail(f"{where}.{key}" if where else key, "missing required field")
    return d[key]


def _string(v: Any, where: str, *, nullable: bool = False) -> Any:
    if v is None and nullable:
        return None
    if not isinstance(v, str):
        fail(where, f"expected a string{' or null' if nullable else ''}, got {_got(v)}")
    return v


def _number(v: Any, where: str, what: str, *, minimum: float | None = None, positive: bool = False) -> float:
    """A finite JSON number (booleans and strings rejected)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        fail(where, f"must be {what}, got {_got(v)}")
    try:
        x = float(v)
    except OverflowError:
        fail(where, f"must be {what}, got a number too large for a float")
    if not math.isfinite(x) or (positive and not x > 0) or (minimum is not None and x < minimum):
        fail(where, f"must be {what}, got {_got(v)}")
    return x


def _vector(v: Any, where: str, n: int = 3) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n:
        fail(where, f"expected {n} numbers, got {_got(v)}")
    a = as_float_array(v, where)
    if a.shape != (n,):
        fail(where, f"expected {n} numbers, got {_got(v)}")
    bad = ~np.isfinite(a)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        fail(f"{where}[{k}]", f"must be finite, got {_got(v[k])}")
    return a


def _unit(v: Any, where: str) -> np.ndarray:
    a = _vector(v, where)
    length = float(np.sqrt(a @ a))
    if abs(length - 1.0) > FRAME_TOL:
        fail(where, f"must be a unit vector (length 1 within {FRAME_TOL:g}), got length {length:.9g}")
    return a


def _pose(v: Any, where: str) -> np.ndarray:
    if not isinstance(v, list) or not all(isinstance(r, list) for r in v):
        fail(where, f"expected a 4x4 matrix (4 rows of 4 numbers), got {_got(v)}")
    if len(v) != 4 or any(len(r) != 4 for r in v):
        lengths = sorted({len(r) for r in v})
        got = (f"shape ({len(v)}, {lengths[0]})" if len(lengths) == 1 else
               f"shape ({len(v)},)" if not v else f"rows of lengths {[len(r) for r in v]}")
        fail(where, f"expected a 4x4 matrix, got {got}")
    T = as_float_array(v, where)
    bad = ~np.isfinite(T)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        fail(f"{where}[{i}][{j}]", f"must be finite, got {_got(v[i][j])}")
    if not np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0]):
        fail(where, f"not a rigid transform: the last row must be [0, 0, 0, 1], got {_got(v[3])}")
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > FRAME_TOL:
        fail(where, f"not a rigid transform: the rotation block is not orthonormal (max |R'R - I| = {err:.2e})")
    det = float(np.linalg.det(R))
    if abs(det - 1.0) > FRAME_TOL:
        fail(where, f"not a rigid transform: the rotation block has determinant {det:.6g}, not +1")
    return T


def _score(k: str, v: Any, where: str) -> Any:
    if k == "force_closure" or (isinstance(v, bool) and k not in _NUMERIC_SCORES):
        if not isinstance(v, bool):
            fail(where, f"must be true or false, got {_got(v)}")
        return v
    if isinstance(v, str) and v in _MARKERS:
        x = _MARKERS[v]
    elif isinstance(v, bool) or not isinstance(v, (int, float)):
        fail(where, f"must be a number (or \"inf\", \"-inf\", \"nan\"), got {_got(v)}")
    else:
        try:
            x = float(v)
        except OverflowError:
            fail(where, "must be a number, got a number too large for a float")
    rule = _NUMERIC_SCORES.get(k)
    if rule is not None and not rule[0](x):
        fail(where, f"must be {rule[1]}, got {_got(v)}")
    return x


_NUMERIC_SCORES: dict[str, tuple[Callable[[float], bool], str]] = {
    "margin": (lambda x: not math.isnan(x), 'a number (or "inf"/"-inf")'),
    "mu_star": (lambda x: x >= 0, 'a number >= 0 or "inf"'),
    "clearance": (lambda x: not math.isnan(x), 'a number (or "inf")'),
    "antipodal_angle": (lambda x: 0.0 <= x <= math.pi, "an angle in [0, pi] (radians)"),
    "epsilon": (lambda x: math.isfinite(x) and x >= 0, "a finite number >= 0"),
}


def _parse_contact(c: Any, cw: str) -> tuple[np.ndarray, np.ndarray, float, str, float, float, np.ndarray | None]:
    """``(position, normal, mu, model, torsion, mu2, tangent)`` of one contact object."""
    _object(c, cw, "a contact object")
    p = _vector(_required(c, "position", cw), f"{cw}.position")
    n = _vector(_required(c, "normal", cw), f"{cw}.normal")
    if not float(np.abs(n).max()) > 0:
        fail(f"{cw}.normal", "zero-length normal")
    mu = _number(_required(c, "mu", cw), f"{cw}.mu", "a finite number >= 0", minimum=0.0)
    model = _required(c, "model", cw)
    if not isinstance(model, str) or model not in MODELS:
        fail(f"{cw}.model", f"unknown contact model {_got(model)}; use one of {', '.join(map(repr, MODELS))}")
    t = _number(_required(c, "torsion", cw), f"{cw}.torsion", "a finite number >= 0 (metres)", minimum=0.0)
    if model == "soft" and not t > 0:
        fail(f"{cw}.torsion", f"soft contacts need torsion > 0 (metres), got {_got(c['torsion'])}")
    mu2 = mu if c.get("mu2") is None else _number(c["mu2"], f"{cw}.mu2", "a finite number >= 0", minimum=0.0)
    tangent = None if c.get("tangent") is None else _vector(c["tangent"], f"{cw}.tangent")
    return p, n, mu, model, t, mu2, tangent


def _parse_contacts(cs: list[Any], where: str) -> tuple[Any, ...]:
    """Per-field arrays of a grasp's contacts (``tangent`` None when no contact has one)."""
    parsed = [_parse_contact(c, f"{where}.contacts[{j}]") for j, c in enumerate(cs)]
    pts, nrm, mus, models, tors, mu2s, tangents = zip(*parsed)
    has = [t is not None for t in tangents]
    if any(has) and not all(has):
        j = has.index(False)
        fail(f"{where}.contacts[{j}].tangent", "missing: when one contact of a grasp has a tangent, every one has")
    tangent = np.array(tangents) if all(has) else None
    return (np.array(pts), np.array(nrm), np.array(mus), list(models), np.array(tors), np.array(mu2s), tangent)


def _parse_grasp(e: Any, where: str) -> SynthesizedGrasp:
    _object(e, where, "a grasp object")
    if "rank" in e and (isinstance(e["rank"], bool) or not isinstance(e["rank"], int) or e["rank"] < 1):
        fail(f"{where}.rank", f"must be a positive integer, got {_got(e['rank'])}")
    cs = _required(e, "contacts", where)
    if not isinstance(cs, list):
        fail(f"{where}.contacts", f"expected a list of contacts, got {_got(cs)}")
    if not cs:
        fail(f"{where}.contacts", "empty: a grasp needs at least one contact")
    fields = _parse_contacts(cs, where)
    ref = _vector(_required(e, "reference", where), f"{where}.reference")
    try:
        g = Grasp.from_arrays(*fields[:2], mu=fields[2], model=fields[3], torsion=fields[4], mu2=fields[5],
                              tangent=fields[6], reference=ref)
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
        fail(f"{where}.approach", f"must be perpendicular to axis (|axis . approach| = {abs(axis @ approach):.2e})")
    if pose is not None:
        for col, name, vec in ((0, "axis", axis), (2, "approach", approach), (3, "center", center)):
            if vec is not None and float(np.abs(pose[:3, col] - vec).max()) > FRAME_TOL:
                fail(f"{where}.pose", f"column {col + 1} must equal {name} (within {FRAME_TOL:g}), got "
                      f"{_got(pose[:3, col].tolist())} against {_got(vec.tolist())}")
    return SynthesizedGrasp(grasp=g, points=g.points.copy(), normals=g.normals.copy(), scores=scores,
                            center=center, axis=axis, approach=approach, width=width, pose=pose)


def parse(data: Any) -> tuple[SynthesisResult, dict[str, Any]]:
    """Validate a ``graspopt.grasps/1`` document; the result and its mesh record (unresolved)."""
    if not isinstance(data, dict):
        fail("path", f"the top level of a grasp file must be a JSON object, got {type(data).__name__}")
    if "schema" not in data:
        fail("schema", f"missing required field (expected {SCHEMA!r}); is this a graspopt grasp file?")
    if data["schema"] != SCHEMA:
        hint = " (written by a newer graspopt?)" if str(data["schema"]).startswith("graspopt.grasps/") else ""
        fail("schema", f"expected {SCHEMA!r}, got {_got(data['schema'])}{hint}")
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
                fail(f"mesh.{key}", "empty string (use null for no mesh)")
            rec[key] = v
        sha = _string(mesh.get("sha256"), "mesh.sha256", nullable=True)
        if sha is not None and not _SHA256.fullmatch(sha):
            fail("mesh.sha256", f"expected 64 hexadecimal digits, got {_got(sha)}")
        rec["sha256"] = sha
        if mesh.get("scale") is not None:
            rec["scale"] = _number(mesh["scale"], "mesh.scale", "a positive number", positive=True)
        notes = mesh.get("notes", [])
        if not isinstance(notes, list):
            fail("mesh.notes", f"expected a list of strings, got {_got(notes)}")
        rec["notes"] = tuple(_string(x, f"mesh.notes[{k}]") for k, x in enumerate(notes))

    grasps = _required(data, "grasps", "")
    if not isinstance(grasps, list):
        fail("grasps", f"expected a list of grasps, got {_got(grasps)}")
    out = tuple(_parse_grasp(e, f"grasps[{i}]") for i, e in enumerate(grasps))
    result = SynthesisResult(out, data.get("reason", ""), unclean(data.get("stats", {})),
                             unclean(data.get("parameters", {})), None, rec["sha256"], data.get("pipeline", ""),
                             rec["scale"], rec["notes"], mesh_path=rec["path"],
                             mesh_absolute_path=rec["absolute_path"])
    return result, rec
