"""Reading a problem file: TOML text to a validated :class:`~graspopt.problemfile.Problem`.

Every check names the file, the line and the field (:class:`ProblemFileError`);
the format is specified in ``graspopt/data/problem_format.md``.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path
from typing import Any, NamedTuple

from ..cones.models import MODELS as _REGISTRY
from ..errors import GraspInputError
from ..grasp import MODELS, MU_ZERO, Grasp, tangent_basis
from .fields import FieldReader, describe
from .schema import (ANALYSIS_KEYS, CONTACT_KEYS, DEFAULT_ATOL, DEFAULT_KEYS, DEFAULT_RTOL, EXPECT_KEYS, KINDS,
                     LIMIT_KEYS, OBJECTIVES, QUANTITIES, SOURCES, TOP_KEYS, FORMAT, AnalysisSpec, Expectation,
                     FieldPath, Problem, ProblemFileError)

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, as a package (a core dependency there)
    import tomli as tomllib

_GRASP_FIELD = re.compile(r"^(points|normals|mu|model|torsion|mu2|tangent)\[(\d+)\]: (.*)$", re.S)
_GRASP_TO_CONTACT = {"points": "position", "normals": "normal", "mu": "mu", "model": "model", "torsion": "torsion",
                     "mu2": "mu2", "tangent": "tangent"}
#: (max_normal_force, hand_jacobian, joint_torque_limits) of ``[limits]``
_Limits = tuple[float | tuple[float, ...] | None, tuple[tuple[float, ...], ...] | None, tuple[float, ...] | None]


class _Contact(NamedTuple):
    """One ``[[contacts]]`` table, defaults applied (``tangent`` None: the default frame)."""

    position: tuple[float, ...]
    normal: tuple[float, ...]
    mu: float
    model: str
    torsion: float
    mu2: float
    tangent: tuple[float, ...] | None


def load_problem(path: str | os.PathLike[str]) -> Problem:
    """Read and validate a problem file.

    Parameters
    ----------
    path : str or PathLike
        A ``graspopt.problem/1`` TOML file (see ``graspopt/data/problem_format.md``).

    Returns
    -------
    Problem

    Raises
    ------
    ProblemFileError
        The file is missing, not TOML, or a field is missing, unknown, of the
        wrong type or out of range.  The message names the file, the line
        (for TOML syntax errors, the line tomllib reports) and the field.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise ProblemFileError(path, 0, "path", "no such problem file") from None
    except OSError as exc:
        raise ProblemFileError(path, 0, "path", f"cannot read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise ProblemFileError(path, line, "(file)", "not UTF-8 text") from None
    return loads_problem(text, path)


def loads_problem(text: str, path: str = "<string>") -> Problem:
    """Like :func:`load_problem`, from the text of a file (``path`` is used in messages)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        line = int(m.group(1)) if m else 0
        if m is None and "end of document" in msg:
            line = text.count("\n") + 1
        reason = re.sub(r"\s*\(at (line \d+, column \d+|end of document)\)", "", msg)
        raise ProblemFileError(path, line, _syntax_field(text, line), f"TOML syntax error: {reason}"
                               + (f" (column {m.group(2)})" if m else "")) from None
    return _build_problem(FieldReader(path, text), doc)


def _syntax_field(text: str, line: int) -> str:
    """The key (or table header) written on ``line``, for syntax-error messages."""
    lines = text.splitlines()
    if not 1 <= line <= len(lines):
        return "(file)"
    s = lines[line - 1].strip()
    m = re.match(r"^\[\[?\s*([^\]]+?)\s*\]", s)
    if m:
        return m.group(1)
    m = re.match(r"""^((?:[A-Za-z0-9_-]+|"[^"]*"|'[^']*')(?:\s*\.\s*(?:[A-Za-z0-9_-]+|"[^"]*"|'[^']*'))*)\s*=""", s)
    if m:
        return re.sub(r"\s+", "", m.group(1))
    return "(syntax)"


def _build_problem(ctx: FieldReader, doc: dict[str, Any]) -> Problem:
    ctx.table(doc, (), TOP_KEYS, required=("contacts", "analysis"))
    if "format" in doc:
        ctx.string(doc["format"], ("format",), (FORMAT,))
    name = ctx.string(doc["name"], ("name",)) if "name" in doc else Path(ctx.path).stem
    description = ctx.string(doc["description"], ("description",)) if "description" in doc else ""
    contacts, dim = _read_contacts(ctx, doc["contacts"], _read_defaults(ctx, doc))
    D = 6 if dim == 3 else 3
    reference = ctx.vector(doc["reference"], ("reference",), dim, f" ({dim}-D grasp)") if "reference" in doc else None
    wrench = ctx.vector(doc["wrench"], ("wrench",), D, f" (force, torque) for a {dim}-D grasp") \
        if "wrench" in doc else None
    grasp = _make_grasp(ctx, contacts, reference)
    fmax, jac, jlim = _read_limits(ctx, doc, len(contacts), dim)
    analyses = doc["analysis"]
    if not isinstance(analyses, list):
        ctx.fail(("analysis",), f"expected [[analysis]] tables (an array of tables), got {describe(analyses)}")
    if not analyses:
        ctx.fail(("analysis",), "no analyses given")
    specs = tuple(_build_analysis(ctx, a, ("analysis", k), D, wrench, fmax) for k, a in enumerate(analyses))
    return Problem(grasp=grasp, analyses=specs, name=name, description=description, wrench=wrench,
                   max_normal_force=fmax, hand_jacobian=jac, joint_torque_limits=jlim, path=ctx.path)


def _read_defaults(ctx: FieldReader, doc: dict[str, Any]) -> dict[str, Any]:
    """The ``[contact_defaults]`` table, checked."""
    defaults = ctx.table(doc.get("contact_defaults", {}), ("contact_defaults",), DEFAULT_KEYS)
    if "mu" in defaults:
        ctx.number(defaults["mu"], ("contact_defaults", "mu"), minimum=0.0)
    if "model" in defaults:
        ctx.string(defaults["model"], ("contact_defaults", "model"), MODELS)
    if "torsion" in defaults:
        ctx.number(defaults["torsion"], ("contact_defaults", "torsion"), minimum=0.0)
    if "mu2" in defaults:
        ctx.number(defaults["mu2"], ("contact_defaults", "mu2"), minimum=0.0)
    return defaults


def _read_contacts(ctx: FieldReader, contacts: Any, defaults: dict[str, Any]) -> tuple[list[_Contact], int]:
    """The ``[[contacts]]`` tables, and the grasp's dimension (that of the first position)."""
    if not isinstance(contacts, list):
        ctx.fail(("contacts",), f"expected [[contacts]] tables (an array of tables), got {describe(contacts)}")
    if not contacts:
        ctx.fail(("contacts",), "no contacts given")
    ctx.table(contacts[0], ("contacts", 0), CONTACT_KEYS, required=("position", "normal"))
    first = contacts[0]["position"]
    if not isinstance(first, list) or len(first) not in (2, 3):
        ctx.fail(("contacts", 0, "position"), "expected 3 numbers (spatial) or 2 (planar), got " + describe(first))
    dim = len(first)
    return [_read_contact(ctx, c, i, dim, defaults) for i, c in enumerate(contacts)], dim


def _make_grasp(ctx: FieldReader, contacts: list[_Contact], reference: tuple[float, ...] | None) -> Grasp:
    """The :class:`Grasp`; its own checks (e.g. coinciding contacts) reported on the contact's field.

    Contacts without a ``tangent`` keep their default frame (``graspopt.grasp.tangent_basis``)
    when others give one, as in ``Grasp(contacts)``.
    """
    pts, nrm, mus, models, tors, mu2s = (list(column) for column in zip(*(c[:6] for c in contacts)))
    try:
        g = Grasp.from_arrays(pts, nrm, mu=mus, model=models, torsion=tors, reference=reference, mu2=mu2s)
        if all(c.tangent is None for c in contacts):
            return g
        tangent = tangent_basis(g.normals)[0]
        given = [i for i, c in enumerate(contacts) if c.tangent is not None]
        tangent[given] = [contacts[i].tangent for i in given]
        return Grasp.from_arrays(pts, nrm, mu=mus, model=models, torsion=tors, reference=reference, mu2=mu2s,
                                 tangent=tangent)
    except GraspInputError as exc:
        msg = str(exc)
        mm = _GRASP_FIELD.match(msg)
        if mm:
            detail = re.sub(r"\bpoints\[(\d+)\]", r"contacts[\1].position", mm.group(3))
            ctx.fail(("contacts", int(mm.group(2)), _GRASP_TO_CONTACT[mm.group(1)]), detail)
        head, _, rest = msg.partition(": ")
        ctx.fail((head,) if head in TOP_KEYS else ("contacts",), rest or msg)


def _read_contact(ctx: FieldReader, c: Any, i: int, dim: int, defaults: dict[str, Any]) -> _Contact:
    """One ``[[contacts]]`` table, defaults applied."""
    fp: FieldPath = ("contacts", i)
    ctx.table(c, fp, CONTACT_KEYS, required=("position", "normal"))
    what = " like contacts[0].position" if i else ""
    position = ctx.vector(c["position"], fp + ("position",), dim, what)
    normal = ctx.vector(c["normal"], fp + ("normal",), dim, " (like position)")
    model = c.get("model", defaults.get("model", "point"))
    mfield = fp + ("model",) if "model" in c else ("contact_defaults", "model")
    ctx.string(model, mfield, MODELS)
    if dim == 2 and _REGISTRY[model].planar is None:
        ctx.fail(mfield, f"{model!r} contacts are spatial only (this grasp is planar)")
    if "mu" in c:
        mu = ctx.number(c["mu"], fp + ("mu",), minimum=0.0)
    elif "mu" in defaults:
        mu = float(defaults["mu"])
    elif model == "frictionless":
        mu = 0.0
    else:
        ctx.fail(fp + ("mu",), f"missing required field for a {model!r} contact (or set contact_defaults.mu)")
    if "torsion" in c:
        tor = ctx.number(c["torsion"], fp + ("torsion",), minimum=0.0)
        tfield = fp + ("torsion",)
    else:
        tor = float(defaults.get("torsion", 0.0))
        tfield = ("contact_defaults", "torsion") if "torsion" in defaults else fp + ("torsion",)
    if model == "soft" and not tor > 0:
        ctx.fail(tfield, "soft contacts need torsion > 0 (a length in metres)"
                 + ("" if "torsion" in c or "torsion" in defaults else "; missing required field"))
    tangent = None
    if "tangent" in c:
        if dim == 2:
            ctx.fail(fp + ("tangent",), "only for spatial grasps (a planar contact has one tangent)")
        tangent = ctx.vector(c["tangent"], fp + ("tangent",), 3, " (like position)")
    return _Contact(position, normal, mu, model, tor, _read_mu2(ctx, c, fp, model, mu, defaults), tangent)


def _read_mu2(ctx: FieldReader, c: dict[str, Any], fp: FieldPath, model: str, mu: float,
              defaults: dict[str, Any]) -> float:
    """The contact's ``mu2``: its own, else ``contact_defaults.mu2``, else ``mu``.

    Only models with a second coefficient (``"elliptic"``) read it; for the others it is ignored,
    as :meth:`graspopt.Grasp.from_arrays` does (their friction is isotropic).
    """
    if "mu2" in c:
        mu2, field = ctx.number(c["mu2"], fp + ("mu2",), minimum=0.0), fp + ("mu2",)
    elif "mu2" in defaults:
        mu2, field = float(defaults["mu2"]), ("contact_defaults", "mu2")
    else:
        return mu
    if not _REGISTRY[model].anisotropic:
        return mu
    if (mu >= MU_ZERO) != (mu2 >= MU_ZERO):   # a flat cone (friction along one axis only) is no ellipse
        ctx.fail(field, f"an elliptic contact needs mu and mu2 both > 0 or both 0, got mu = {mu}, mu2 = {mu2}")
    return mu2


def _read_limits(ctx: FieldReader, doc: dict[str, Any], m: int, dim: int) -> _Limits:
    """``[limits]``: (max_normal_force, hand_jacobian, joint_torque_limits), each None when not given."""
    limits = ctx.table(doc.get("limits", {}), ("limits",), LIMIT_KEYS)
    fmax: float | tuple[float, ...] | None = None
    if "max_normal_force" in limits:
        v = limits["max_normal_force"]
        fp: FieldPath = ("limits", "max_normal_force")
        if isinstance(v, list):
            fmax = _positive_vector(ctx, v, fp, m, " (one per contact)")
        else:
            fmax = ctx.number(v, fp, positive=True)
    if ("hand_jacobian" in limits) != ("joint_torque_limits" in limits):
        missing = "joint_torque_limits" if "hand_jacobian" in limits else "hand_jacobian"
        ctx.fail(("limits", missing), "give hand_jacobian and joint_torque_limits together")
    if "hand_jacobian" not in limits:
        return fmax, None, None
    jac = _read_hand_jacobian(ctx, limits["hand_jacobian"], m, dim)
    jlim = _positive_vector(ctx, limits["joint_torque_limits"], ("limits", "joint_torque_limits"), len(jac[0]),
                            " (one per joint, like the Jacobian's columns)")
    return fmax, jac, jlim


def _read_hand_jacobian(ctx: FieldReader, J: Any, m: int, dim: int) -> tuple[tuple[float, ...], ...]:
    fp: FieldPath = ("limits", "hand_jacobian")
    if not isinstance(J, list) or not J:
        ctx.fail(fp, f"expected an array of {dim * m} rows (one per contact force component), got {describe(J)}")
    if len(J) != dim * m:
        ctx.fail(fp, f"expected {dim * m} rows ({dim} force components x {m} contacts), got {len(J)}")
    width = len(J[0]) if isinstance(J[0], list) else -1
    if width < 1:
        ctx.fail(fp + (0,), f"expected a row of numbers (one per joint), got {describe(J[0])}")
    return tuple(ctx.vector(row, fp + (r,), width, " (every row has one entry per joint)") for r, row in enumerate(J))


def _positive_vector(ctx: FieldReader, v: Any, fp: FieldPath, length: int, what: str) -> tuple[float, ...]:
    out = ctx.vector(v, fp, length, what)
    for k, x in enumerate(out):
        if not x > 0:
            ctx.fail(fp + (k,), f"must be > 0, got {x}")
    return out


def _build_analysis(ctx: FieldReader, a: Any, fp: FieldPath, D: int, wrench: tuple[float, ...] | None,
                    fmax: float | tuple[float, ...] | None) -> AnalysisSpec:
    if not isinstance(a, dict):
        ctx.fail(fp, f"expected a table, got {describe(a)}")
    if "kind" not in a:
        ctx.fail(fp + ("kind",), f"missing required field; use one of {', '.join(map(repr, KINDS))}")
    kind = ctx.string(a["kind"], fp + ("kind",), KINDS)
    ctx.table(a, fp, ANALYSIS_KEYS[kind], required=("direction",) if kind == "wrench_resistance" else ())
    label = ctx.string(a["label"], fp + ("label",)) if "label" in a else ""
    cones = _parse_cones(ctx, a.get("cones", "exact"), fp + ("cones",))
    tol = ctx.number(a["tol"], fp + ("tol",), positive=True) if "tol" in a else None
    with_wrench = ctx.boolean(a["with_wrench"], fp + ("with_wrench",)) if "with_wrench" in a else False
    objective = direction = None
    if kind == "min_friction" and with_wrench and wrench is None:
        ctx.fail(fp + ("with_wrench",), "needs the top-level 'wrench' (the external wrench to resist)")
    if kind == "distribute_forces":
        objective = ctx.string(a.get("objective", "min_total_normal"), fp + ("objective",), OBJECTIVES)
        if wrench is None:
            ctx.fail(fp + ("kind",), "distribute_forces needs the top-level 'wrench' (the external wrench)")
        if objective == "max_margin" and fmax is None:
            ctx.fail(fp + ("objective",), "'max_margin' needs limits.max_normal_force (the margin is unbounded "
                     "without force limits)")
    if kind == "wrench_resistance":
        direction = ctx.vector(a["direction"], fp + ("direction",), D, " (force, torque)")
        if not any(direction):
            ctx.fail(fp + ("direction",), "zero wrench direction")
    expect = ctx.table(a.get("expect", {}), fp + ("expect",), tuple(QUANTITIES[kind]))
    exps = tuple(_build_expectation(ctx, q, v, fp + ("expect", q), QUANTITIES[kind][q]) for q, v in expect.items())
    return AnalysisSpec(kind=kind, label=label, cones=cones, tol=tol, with_wrench=with_wrench, objective=objective,
                        direction=direction, expect=exps)


def _parse_cones(ctx: FieldReader, v: Any, fp: FieldPath) -> tuple[str, int]:
    if v == "exact":
        return ("exact", 0)
    if (isinstance(v, list) and len(v) == 2 and v[0] in ("inner", "outer") and isinstance(v[1], int)
            and not isinstance(v[1], bool) and v[1] >= 3):
        return (v[0], int(v[1]))
    ctx.fail(fp, f"expected \"exact\", [\"inner\", k] or [\"outer\", k] with integer k >= 3, got {describe(v)}")


def _build_expectation(ctx: FieldReader, quantity: str, e: Any, fp: FieldPath, qtype: str) -> Expectation:
    if not isinstance(e, dict):
        ctx.fail(fp, f"expected a table with value, source and a tolerance, got {describe(e)} "
                 f"(write e.g. {quantity} = {{ value = ..., source = \"closed form\", derivation = \"...\" }})")
    ctx.table(e, fp, EXPECT_KEYS, required=("value", "source"))
    v = e["value"]
    if qtype == "bool":
        value: Any = ctx.boolean(v, fp + ("value",))
    elif qtype == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            ctx.fail(fp + ("value",), f"expected an integer, got {describe(v)}")
        value = int(v)
    else:
        value = ctx.number(v, fp + ("value",), allow_inf=True)
    rtol = atol = None
    if qtype == "float":
        rtol = ctx.number(e["rtol"], fp + ("rtol",), minimum=0.0) if "rtol" in e else DEFAULT_RTOL
        atol = ctx.number(e["atol"], fp + ("atol",), minimum=0.0) if "atol" in e else DEFAULT_ATOL
    else:
        for k in ("rtol", "atol"):
            if k in e:
                ctx.fail(fp + (k,), f"a tolerance does not apply to {'a boolean' if qtype == 'bool' else 'an integer'}"
                         " (it must match exactly)")
    source = ctx.string(e["source"], fp + ("source",), SOURCES)
    texts = {k: ctx.string(e[k], fp + (k,)) if k in e else "" for k in ("derivation", "citation", "solver", "note")}
    need = {"closed form": "derivation", "literature": "citation", "reference solve": "solver"}[source]
    if not texts[need].strip():
        ctx.fail(fp + (need,), f"required (non-empty) when source = {source!r}")
    return Expectation(quantity=quantity, value=value, rtol=rtol, atol=atol, source=source, **texts)
