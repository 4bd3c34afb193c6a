"""Grasp problems as files: the TOML format ``graspopt.problem/1`` and ``graspopt solve``.

A problem file holds one grasp (contacts, torque reference point), an
optional external wrench and force or joint limits, the analyses to run and,
optionally, the results they must reproduce, each with a tolerance and its
source (a closed form with its derivation, a cited paper, or a reference
solve).  The format is specified in ``graspopt/data/problem_format.md``
(installed with the package; the "Problem files" page of the
documentation); a minimal file::

    format = "graspopt.problem/1"
    name = "three fingers on a sphere"

    [[contacts]]
    position = [0.05, 0.0, 0.0]
    normal = [1.0, 0.0, 0.0]
    mu = 0.5
    # ... two more [[contacts]] tables

    [[analysis]]
    kind = "force_closure"

    [analysis.expect.is_force_closure]
    value = true
    source = "closed form"
    derivation = "the three normal forces alone balance; friction spans the rest"

:func:`load_problem` reads and validates a file (a malformed file raises
:class:`ProblemFileError` naming the file, the line and the field),
:func:`dump_problem` writes one, :func:`run_problem` runs the analyses and
checks the expectations, and :func:`add_solve_parser` adds the ``solve``
sub-command to the ``graspopt`` command line.

The sampled suites (``problems/sampled/<class>.jsonl``, one JSON object per
line) are read by :func:`load_sampled`.

Conventions are those of :mod:`graspopt.grasp`: outward normals, pushing
fingers, SI units, wrenches ``(force, torque)`` with torques about the
reference point; ``wrench`` is the external wrench on the object.
"""

from __future__ import annotations

import bisect
import difflib
import json
import math
import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, NoReturn, Sequence, TextIO, cast

import numpy as np
from numpy.typing import NDArray

from .errors import GraspInputError, SolverError
from ._numbers import as_float, as_float_array
from .grasp import MODELS, Grasp

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, as a package (a core dependency there)
    import tomli as tomllib

FORMAT = "graspopt.problem/1"
KINDS = ("force_closure", "min_friction", "distribute_forces", "wrench_resistance")
SOURCES = ("closed form", "literature", "reference solve")
OBJECTIVES = ("min_total_normal", "min_max_normal", "min_norm", "max_margin")
#: quantity -> type ("bool", "int" or "float") for each analysis kind
QUANTITIES: dict[str, dict[str, str]] = {
    "force_closure": {"is_force_closure": "bool", "on_boundary": "bool", "margin": "float", "rank": "int"},
    "min_friction": {"mu_star": "float"},
    "distribute_forces": {"feasible": "bool", "objective_value": "float", "total_normal": "float",
                          "max_normal": "float"},
    "wrench_resistance": {"resistance": "float"},
}
#: the quantity shown in the ``value`` column when an analysis has no expectations
PRIMARY = {"force_closure": "is_force_closure", "min_friction": "mu_star", "distribute_forces": "objective_value",
           "wrench_resistance": "resistance"}
DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-9

_TOP_KEYS = ("format", "name", "description", "reference", "wrench", "contact_defaults", "contacts", "limits",
             "analysis")
_CONTACT_KEYS = ("position", "normal", "mu", "model", "torsion")
_DEFAULT_KEYS = ("mu", "model", "torsion")
_LIMIT_KEYS = ("max_normal_force", "hand_jacobian", "joint_torque_limits")
_ANALYSIS_KEYS = {
    "force_closure": ("kind", "label", "cones", "tol", "expect"),
    "min_friction": ("kind", "label", "cones", "tol", "with_wrench", "expect"),
    "distribute_forces": ("kind", "label", "cones", "objective", "expect"),
    "wrench_resistance": ("kind", "label", "cones", "direction", "expect"),
}
_EXPECT_KEYS = ("value", "rtol", "atol", "source", "derivation", "citation", "solver", "note")

_FPath = tuple[str | int, ...]   # a field's path: keys and array indices, e.g. ("contacts", 2, "mu")


class ProblemFileError(GraspInputError):
    """A problem file (or a sampled-suite line) is malformed.

    The message reads ``<file>:<line>: <field>: <what is wrong>``.

    Attributes
    ----------
    path : str
        The file.
    line : int
        1-based line of the offending key (or of its table, for a missing key).
    field : str
        Dotted field name, e.g. ``contacts[2].model``.
    """

    def __init__(self, path: str, line: int, field: str, message: str):
        super().__init__(f"{path}:{line}: {field}: {message}")
        self.path = path
        self.line = line
        self.field = field
        self.reason = message


# ====================================================================== data classes
@dataclass(frozen=True)
class Expectation:
    """One expected result of an analysis.

    Attributes
    ----------
    quantity : str
        See :data:`QUANTITIES` (e.g. ``"mu_star"`` for ``min_friction``).
    value : bool, int or float
        Expected value (``inf`` allowed for floats).
    rtol, atol : float or None
        The check is ``|got - value| <= atol + rtol * |value|`` (``None`` for
        booleans and integers, which must match exactly).
    source : {"closed form", "literature", "reference solve"}
    derivation : str
        The closed-form derivation (required for ``"closed form"``).
    citation : str
        Authors, title, year, table/figure (required for ``"literature"``).
    solver : str
        How the reference value was computed (required for ``"reference solve"``).
    note : str
    """

    quantity: str
    value: Any
    rtol: float | None
    atol: float | None
    source: str
    derivation: str = ""
    citation: str = ""
    solver: str = ""
    note: str = ""

    def check(self, got: Any) -> bool:
        """Whether ``got`` meets this expectation."""
        if got is None:
            return False
        if isinstance(self.value, bool):
            return bool(got) == self.value
        if isinstance(self.value, int):
            return int(got) == self.value
        got = float(got)
        if math.isnan(got):
            return False
        met: bool
        if math.isinf(self.value) or math.isinf(got):
            met = got == self.value
        else:
            met = abs(got - self.value) <= self.atol + self.rtol * abs(self.value)
        return met


@dataclass(frozen=True)
class AnalysisSpec:
    """One analysis to run on the problem's grasp.

    Attributes
    ----------
    kind : {"force_closure", "min_friction", "distribute_forces", "wrench_resistance"}
    label : str
        Free text shown in the results table ("" for none).
    cones : tuple
        ``("exact", 0)``, ``("inner", k)`` or ``("outer", k)``.
    tol : float or None
        Margin tolerance (force_closure, min_friction); ``None`` = backend default.
    with_wrench : bool
        min_friction: the least friction that resists the problem's wrench
        (instead of force closure).
    objective : str or None
        distribute_forces objective.
    direction : tuple of float or None
        wrench_resistance direction (an external wrench, torques about the reference).
    expect : tuple of Expectation
    """

    kind: str
    label: str = ""
    cones: tuple[str, int] = ("exact", 0)
    tol: float | None = None
    with_wrench: bool = False
    objective: str | None = None
    direction: tuple[float, ...] | None = None
    expect: tuple[Expectation, ...] = ()


@dataclass(frozen=True, eq=False)
class Problem:
    """A grasp problem: the grasp, its loads and limits, the analyses and their expected results.

    Two problems are equal when every field is; unit normals are compared to
    1e-15 (re-normalising a unit vector can move its last bit), everything
    else exactly.  ``path`` (where it was read from) is not compared.
    """

    grasp: Grasp
    analyses: tuple[AnalysisSpec, ...]
    name: str = ""
    description: str = ""
    wrench: tuple[float, ...] | None = None
    max_normal_force: float | tuple[float, ...] | None = None
    hand_jacobian: tuple[tuple[float, ...], ...] | None = None
    joint_torque_limits: tuple[float, ...] | None = None
    path: str | None = field(default=None, compare=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Problem):
            return NotImplemented
        a, b = self.grasp, other.grasp
        same_grasp = (a.points.shape == b.points.shape and np.array_equal(a.points, b.points)
                      and np.allclose(a.normals, b.normals, rtol=0.0, atol=1e-15)
                      and np.array_equal(a.mu, b.mu) and a.models == b.models
                      and np.array_equal(a.torsion, b.torsion) and np.array_equal(a.reference, b.reference))
        return same_grasp and all(getattr(self, k) == getattr(other, k) for k in
                                  ("analyses", "name", "description", "wrench", "max_normal_force",
                                   "hand_jacobian", "joint_torque_limits"))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one :class:`Expectation`."""

    quantity: str
    expected: Any
    got: Any
    rtol: float | None
    atol: float | None
    passed: bool
    source: str


@dataclass(frozen=True)
class AnalysisOutcome:
    """What one analysis of a problem gave (see :func:`run_problem`).

    Attributes
    ----------
    problem, path : str
        Problem name and file.
    index : int
        Position of the analysis in the file.
    kind, label : str
    values : dict
        Every quantity the analysis reports (see :data:`QUANTITIES`).
    checks : tuple of CheckResult
        One per expectation.
    error : str or None
        Set when the analysis raised (``SolverError`` or bad input); then
        ``passed`` is False.
    backend : str
        The backend that produced the final answer.
    solve_time : float
        Wall time of the analysis call, seconds.
    """

    problem: str
    path: str | None
    index: int
    kind: str
    label: str
    values: dict[str, Any]
    checks: tuple[CheckResult, ...]
    error: str | None
    backend: str
    solve_time: float

    @property
    def passed(self) -> bool:
        """No error and every expectation met (True when there are none)."""
        return self.error is None and all(c.passed for c in self.checks)


# ====================================================================== key positions in TOML text
class _KeyLines:
    """Line numbers of the keys and tables of a (syntactically valid) TOML text.

    Paths are tuples of keys and array indices, e.g. ``("contacts", 2, "mu")``
    for the ``mu`` key of the third ``[[contacts]]`` table (or the third
    inline table of a ``contacts = [...]`` array).
    """

    def __init__(self, text: str):
        self.s = text
        self.starts = [0] + [m.end() for m in re.finditer(r"\n", text)]
        self.lines: dict[_FPath, int] = {}
        self.aot: dict[_FPath, int] = {}
        try:
            self._scan()
        except (IndexError, ValueError, tomllib.TOMLDecodeError):  # only used for messages: keep what we have
            pass

    def line_of(self, path: Sequence[str | int]) -> int:
        """Line of the longest recorded prefix of ``path`` (1 if none)."""
        path = tuple(path)
        for k in range(len(path), 0, -1):
            if path[:k] in self.lines:
                return self.lines[path[:k]]
        return 1

    # --------------------------------------------------------- scanner
    def _line(self, i: int) -> int:
        return bisect.bisect_right(self.starts, i)

    def _record(self, path: _FPath, i: int) -> None:
        self.lines.setdefault(path, self._line(i))

    def _skip_blank(self, i: int, newlines: bool) -> int:
        s = self.s
        while i < len(s):
            c = s[i]
            if c in " \t" or (newlines and c in "\r\n"):
                i += 1
            elif c == "#":
                while i < len(s) and s[i] != "\n":
                    i += 1
            else:
                break
        return i

    def _string(self, i: int) -> tuple[str, int]:
        """A quoted string token starting at ``i``: (decoded, end)."""
        s = self.s
        q = s[i]
        if s.startswith(q * 3, i):
            j = s.index(q * 3, i + 3)
            while s.startswith(q, j + 3):  # up to two quotes may precede the closing delimiter
                j += 1
            return s[i + 3:j], j + 3
        j = i + 1
        while s[j] != q:
            j += 2 if (q == '"' and s[j] == "\\") else 1
        raw = s[i:j + 1]
        return (tomllib.loads(f"k = {raw}")["k"] if q == '"' else raw[1:-1]), j + 1

    def _key(self, i: int) -> tuple[tuple[str, ...], int]:
        s = self.s
        parts = []
        while True:
            i = self._skip_blank(i, False)
            if s[i] in "\"'":
                k, i = self._string(i)
            else:
                j = i
                while j < len(s) and (s[j].isalnum() or s[j] in "_-"):
                    j += 1
                if j == i:
                    raise ValueError("no key")
                k, i = s[i:j], j
            parts.append(k)
            i = self._skip_blank(i, False)
            if i < len(s) and s[i] == ".":
                i += 1
                continue
            return tuple(parts), i

    def _value(self, i: int, path: _FPath) -> int:
        s = self.s
        c = s[i]
        if c in "\"'":
            return self._string(i)[1]
        if c == "[":
            i += 1
            idx = 0
            while True:
                i = self._skip_blank(i, True)
                if s[i] == "]":
                    return i + 1
                self._record(path + (idx,), i)
                i = self._value(i, path + (idx,))
                i = self._skip_blank(i, True)
                if s[i] == ",":
                    i += 1
                    idx += 1
                elif s[i] == "]":
                    return i + 1
                else:
                    raise ValueError("bad array")
        if c == "{":
            i += 1
            while True:
                i = self._skip_blank(i, False)
                if s[i] == "}":
                    return i + 1
                keys, j = self._key(i)
                self._record(path + keys, i)
                j = self._skip_blank(j, False)
                if s[j] != "=":
                    raise ValueError("bad inline table")
                i = self._value(self._skip_blank(j + 1, False), path + keys)
                i = self._skip_blank(i, False)
                if s[i] == ",":
                    i += 1
        j = i
        while j < len(s) and s[j] not in ",]}\r\n#":
            j += 1
        return j

    def _resolve(self, keys: tuple[str, ...], array: bool) -> _FPath:
        path: list[str | int] = []
        for n, k in enumerate(keys):
            path.append(k)
            t = tuple(path)
            if array and n == len(keys) - 1:
                count = self.aot.get(t, 0)
                self.aot[t] = count + 1
                path.append(count)
            elif t in self.aot:
                path.append(self.aot[t] - 1)
        return tuple(path)

    def _scan(self) -> None:
        s = self.s
        i = 0
        current: _FPath = ()
        while True:
            i = self._skip_blank(i, True)
            if i >= len(s):
                return
            start = i
            if s[i] == "[":
                array = s.startswith("[[", i)
                keys, i = self._key(i + (2 if array else 1))
                i += 2 if array else 1
                current = self._resolve(keys, array)
                self._record(current, start)
            else:
                keys, i = self._key(i)
                self._record(current + keys, start)
                i = self._skip_blank(i, False)
                if s[i] != "=":
                    raise ValueError("expected '='")
                i = self._value(self._skip_blank(i + 1, False), current + keys)


def _field_name(path: Sequence[str | int]) -> str:
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out or "(file)"


class _Ctx:
    """The file being validated: raises :class:`ProblemFileError` with file, line and field."""

    def __init__(self, path: str, text: str):
        self.path = path
        self.text = text
        self._lines: _KeyLines | None = None

    def fail(self, fpath: Sequence[str | int], message: str) -> NoReturn:
        if self._lines is None:
            self._lines = _KeyLines(self.text)
        raise ProblemFileError(self.path, self._lines.line_of(fpath), _field_name(fpath), message)

    # ---------------------------------------------------------- typed readers
    def table(self, value: Any, fpath: _FPath, allowed: Sequence[str],
              required: Sequence[str] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(fpath, f"expected a table, got {_describe(value)}")
        for key in value:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.fail(fpath + (key,), f"unknown field {key!r}{hint}; allowed here: {', '.join(allowed)}")
        for key in required:
            if key not in value:
                self.fail(fpath + (key,), "missing required field")
        return value

    def string(self, value: Any, fpath: _FPath, choices: Sequence[str] | None = None) -> str:
        if not isinstance(value, str):
            self.fail(fpath, f"expected a string, got {_describe(value)}")
        if choices is not None and value not in choices:
            close = difflib.get_close_matches(value, choices, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            self.fail(fpath, f"unknown value {value!r}{hint}; use one of {', '.join(map(repr, choices))}")
        return value

    def boolean(self, value: Any, fpath: _FPath) -> bool:
        if not isinstance(value, bool):
            self.fail(fpath, f"expected true or false, got {_describe(value)}")
        return value

    def number(self, value: Any, fpath: _FPath, *, minimum: float | None = None, positive: bool = False,
               allow_inf: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(fpath, f"expected a number, got {_describe(value)}")
        x = float(value)
        if math.isnan(x) or (math.isinf(x) and not allow_inf):
            self.fail(fpath, f"must be finite, got {x}")
        if positive and not x > 0:
            self.fail(fpath, f"must be > 0, got {x}")
        if minimum is not None and x < minimum:
            self.fail(fpath, f"must be >= {minimum}, got {x}")
        return x

    def vector(self, value: Any, fpath: _FPath, length: int | None = None, what: str = "") -> tuple[float, ...]:
        if not isinstance(value, list):
            self.fail(fpath, f"expected an array of numbers, got {_describe(value)}")
        if length is not None and len(value) != length:
            self.fail(fpath, f"expected {length} numbers{what}, got {len(value)}")
        return tuple(self.number(v, fpath + (k,)) for k, v in enumerate(value))


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"number {value!r}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


_GRASP_FIELD = re.compile(r"^(points|normals|mu|model|torsion)\[(\d+)\]: (.*)$", re.S)
_GRASP_TO_CONTACT = {"points": "position", "normals": "normal", "mu": "mu", "model": "model", "torsion": "torsion"}


# ====================================================================== loading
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
    ctx = _Ctx(path, text)
    return _build_problem(ctx, doc)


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


def _build_problem(ctx: _Ctx, doc: dict[str, Any]) -> Problem:
    ctx.table(doc, (), _TOP_KEYS, required=("contacts", "analysis"))
    if "format" in doc:
        ctx.string(doc["format"], ("format",), (FORMAT,))
    name = ctx.string(doc["name"], ("name",)) if "name" in doc else Path(ctx.path).stem
    description = ctx.string(doc["description"], ("description",)) if "description" in doc else ""

    defaults = ctx.table(doc.get("contact_defaults", {}), ("contact_defaults",), _DEFAULT_KEYS)
    if "mu" in defaults:
        ctx.number(defaults["mu"], ("contact_defaults", "mu"), minimum=0.0)
    if "model" in defaults:
        ctx.string(defaults["model"], ("contact_defaults", "model"), MODELS)
    if "torsion" in defaults:
        ctx.number(defaults["torsion"], ("contact_defaults", "torsion"), minimum=0.0)

    contacts = doc["contacts"]
    if not isinstance(contacts, list):
        ctx.fail(("contacts",), f"expected [[contacts]] tables (an array of tables), got {_describe(contacts)}")
    if not contacts:
        ctx.fail(("contacts",), "no contacts given")
    pts, nrm, mus, models, tors = [], [], [], [], []
    dim: int | None = None
    for i, c in enumerate(contacts):
        fp: _FPath = ("contacts", i)
        ctx.table(c, fp, _CONTACT_KEYS, required=("position", "normal"))
        if dim is None:
            if not isinstance(c["position"], list) or len(c["position"]) not in (2, 3):
                ctx.fail(fp + ("position",), "expected 3 numbers (spatial) or 2 (planar), got "
                         + _describe(c["position"]))
            dim = len(c["position"])
        what = " like contacts[0].position" if i else ""
        pts.append(ctx.vector(c["position"], fp + ("position",), dim, what))
        nrm.append(ctx.vector(c["normal"], fp + ("normal",), dim, " (like position)"))
        model = c.get("model", defaults.get("model", "point"))
        mfield = fp + ("model",) if "model" in c else ("contact_defaults", "model")
        ctx.string(model, mfield, MODELS)
        if model == "soft" and dim == 2:
            ctx.fail(mfield, "'soft' contacts are spatial only (this grasp is planar)")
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
        mus.append(mu)
        models.append(model)
        tors.append(tor)
    m = len(pts)
    assert dim is not None   # contacts is not empty
    D = 6 if dim == 3 else 3

    reference = ctx.vector(doc["reference"], ("reference",), dim, f" ({dim}-D grasp)") if "reference" in doc else None
    wrench = ctx.vector(doc["wrench"], ("wrench",), D, f" (force, torque) for a {dim}-D grasp") \
        if "wrench" in doc else None
    try:
        grasp = Grasp.from_arrays(pts, nrm, mu=mus, model=models, torsion=tors, reference=reference)
    except GraspInputError as exc:
        msg = str(exc)
        mm = _GRASP_FIELD.match(msg)
        if mm:
            detail = re.sub(r"\bpoints\[(\d+)\]", r"contacts[\1].position", mm.group(3))
            ctx.fail(("contacts", int(mm.group(2)), _GRASP_TO_CONTACT[mm.group(1)]), detail)
        head, _, rest = msg.partition(": ")
        ctx.fail((head,) if head in _TOP_KEYS else ("contacts",), rest or msg)

    limits = ctx.table(doc.get("limits", {}), ("limits",), _LIMIT_KEYS)
    fmax: float | tuple[float, ...] | None = None
    if "max_normal_force" in limits:
        v = limits["max_normal_force"]
        fp = ("limits", "max_normal_force")
        if isinstance(v, list):
            fmax = ctx.vector(v, fp, m, " (one per contact)")
            for k, x in enumerate(fmax):
                if not x > 0:
                    ctx.fail(fp + (k,), f"must be > 0, got {x}")
        else:
            fmax = ctx.number(v, fp, positive=True)
    jac = jlim = None
    if ("hand_jacobian" in limits) != ("joint_torque_limits" in limits):
        missing = "joint_torque_limits" if "hand_jacobian" in limits else "hand_jacobian"
        ctx.fail(("limits", missing), "give hand_jacobian and joint_torque_limits together")
    if "hand_jacobian" in limits:
        fp = ("limits", "hand_jacobian")
        J = limits["hand_jacobian"]
        if not isinstance(J, list) or not J:
            ctx.fail(fp, f"expected an array of {dim * m} rows (one per contact force component), "
                     f"got {_describe(J)}")
        if len(J) != dim * m:
            ctx.fail(fp, f"expected {dim * m} rows ({dim} force components x {m} contacts), got {len(J)}")
        width = len(J[0]) if isinstance(J[0], list) else -1
        if width < 1:
            ctx.fail(fp + (0,), f"expected a row of numbers (one per joint), got {_describe(J[0])}")
        jac = tuple(ctx.vector(row, fp + (r,), width, " (every row has one entry per joint)")
                    for r, row in enumerate(J))
        fp = ("limits", "joint_torque_limits")
        jlim = ctx.vector(limits["joint_torque_limits"], fp, width, " (one per joint, like the Jacobian's columns)")
        for k, x in enumerate(jlim):
            if not x > 0:
                ctx.fail(fp + (k,), f"must be > 0, got {x}")

    analyses = doc["analysis"]
    if not isinstance(analyses, list):
        ctx.fail(("analysis",), f"expected [[analysis]] tables (an array of tables), got {_describe(analyses)}")
    if not analyses:
        ctx.fail(("analysis",), "no analyses given")
    specs = tuple(_build_analysis(ctx, a, ("analysis", k), D, wrench, fmax) for k, a in enumerate(analyses))
    return Problem(grasp=grasp, analyses=specs, name=name, description=description, wrench=wrench,
                   max_normal_force=fmax, hand_jacobian=jac, joint_torque_limits=jlim, path=ctx.path)


def _build_analysis(ctx: _Ctx, a: Any, fp: _FPath, D: int, wrench: tuple[float, ...] | None,
                    fmax: float | tuple[float, ...] | None) -> AnalysisSpec:
    if not isinstance(a, dict):
        ctx.fail(fp, f"expected a table, got {_describe(a)}")
    if "kind" not in a:
        ctx.fail(fp + ("kind",), f"missing required field; use one of {', '.join(map(repr, KINDS))}")
    kind = ctx.string(a["kind"], fp + ("kind",), KINDS)
    ctx.table(a, fp, _ANALYSIS_KEYS[kind], required=("direction",) if kind == "wrench_resistance" else ())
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


def _parse_cones(ctx: _Ctx, v: Any, fp: _FPath) -> tuple[str, int]:
    if v == "exact":
        return ("exact", 0)
    if (isinstance(v, list) and len(v) == 2 and v[0] in ("inner", "outer") and isinstance(v[1], int)
            and not isinstance(v[1], bool) and v[1] >= 3):
        return (v[0], int(v[1]))
    ctx.fail(fp, f"expected \"exact\", [\"inner\", k] or [\"outer\", k] with integer k >= 3, got {_describe(v)}")


def _build_expectation(ctx: _Ctx, quantity: str, e: Any, fp: _FPath, qtype: str) -> Expectation:
    if not isinstance(e, dict):
        ctx.fail(fp, f"expected a table with value, source and a tolerance, got {_describe(e)} "
                 f"(write e.g. {quantity} = {{ value = ..., source = \"closed form\", derivation = \"...\" }})")
    ctx.table(e, fp, _EXPECT_KEYS, required=("value", "source"))
    v = e["value"]
    if qtype == "bool":
        value: Any = ctx.boolean(v, fp + ("value",))
    elif qtype == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            ctx.fail(fp + ("value",), f"expected an integer, got {_describe(v)}")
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


# ====================================================================== writing
def _toml_str(s: str) -> str:
    if "\n" in s and "'''" not in s and not s.endswith("'") and not re.search(r"[\x00-\x08\x0b-\x1f\x7f]", s):
        return "'''\n" + s + "'''"
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_float(x: float | np.floating[Any]) -> str:
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return _toml_float(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _comment_lines(text: str) -> list[str]:
    return [("# " + ln).rstrip() for ln in text.splitlines()]


def dumps_problem(problem: Problem, header: str | None = None) -> str:
    """The text of a problem file for ``problem`` (see :func:`dump_problem`)."""
    g = problem.grasp
    out: list[str] = []
    if header:
        out += _comment_lines(header) + [""]
    out.append(f"format = {_toml_str(FORMAT)}")
    out.append(f"name = {_toml_str(problem.name)}")
    if problem.description:
        out.append(f"description = {_toml_str(problem.description)}")
    out.append(f"reference = {_toml_value(g.reference.tolist())}")
    if problem.wrench is not None:
        out.append(f"wrench = {_toml_value(problem.wrench)}")
    if problem.max_normal_force is not None or problem.hand_jacobian is not None:
        out += ["", "[limits]"]
        if problem.max_normal_force is not None:
            out.append(f"max_normal_force = {_toml_value(problem.max_normal_force)}")
        if problem.hand_jacobian is not None:
            out.append("hand_jacobian = [")
            out += [f"    {_toml_value(row)}," for row in problem.hand_jacobian]
            out.append("]")
            out.append(f"joint_torque_limits = {_toml_value(problem.joint_torque_limits)}")
    for p, n, u, md, t in zip(g.points, g.normals, g.mu, g.models, g.torsion):
        out += ["", "[[contacts]]", f"position = {_toml_value(p.tolist())}", f"normal = {_toml_value(n.tolist())}",
                f"mu = {_toml_float(u)}", f"model = {_toml_str(md)}"]
        if md == "soft":
            out.append(f"torsion = {_toml_float(t)}")
    for a in problem.analyses:
        out += ["", "[[analysis]]", f"kind = {_toml_str(a.kind)}"]
        if a.label:
            out.append(f"label = {_toml_str(a.label)}")
        out.append("cones = " + ('"exact"' if a.cones[0] == "exact" else _toml_value(list(a.cones))))
        if a.tol is not None:
            out.append(f"tol = {_toml_float(a.tol)}")
        if a.kind == "min_friction":
            out.append(f"with_wrench = {_toml_value(a.with_wrench)}")
        if a.objective is not None:
            out.append(f"objective = {_toml_str(a.objective)}")
        if a.direction is not None:
            out.append(f"direction = {_toml_value(a.direction)}")
        for e in a.expect:
            out += ["", f"[analysis.expect.{e.quantity}]", f"value = {_toml_value(e.value)}"]
            if e.rtol is not None:
                out.append(f"rtol = {_toml_float(e.rtol)}")
                out.append(f"atol = {_toml_float(cast(float, e.atol))}")   # set together with rtol
            out.append(f"source = {_toml_str(e.source)}")
            for k in ("derivation", "citation", "solver", "note"):
                if getattr(e, k):
                    out.append(f"{k} = {_toml_str(getattr(e, k))}")
    return "\n".join(out) + "\n"


def dump_problem(problem: Problem, path: str | os.PathLike[str], header: str | None = None) -> str:
    """Write ``problem`` as a ``graspopt.problem/1`` TOML file; returns the path.

    Every field is written explicitly (defaults expanded), so
    ``load_problem(dump_problem(p, f)) == p``.  ``header`` (optional) is
    written first as ``#`` comment lines, e.g. a derivation.  The file is
    written to a temporary name and renamed, so it is never half-written.
    """
    from ._files import atomic_write, check_output_file

    path = check_output_file(path, "path")
    text = dumps_problem(problem, header)
    atomic_write(path, lambda fh: fh.write(text))
    return path


# ====================================================================== running
def _run_one(problem: Problem, a: AnalysisSpec, backend: str | None) -> tuple[dict[str, Any], str]:
    from .analysis.distribution import distribute_forces, wrench_resistance
    from .analysis.force_closure import force_closure
    from .analysis.min_friction import min_friction

    g = problem.grasp
    cones = "exact" if a.cones[0] == "exact" else a.cones
    if a.kind == "force_closure":
        fc = force_closure(g, cones=cones, backend=backend, tol=a.tol)
        return ({"is_force_closure": fc.is_force_closure, "margin": fc.margin, "on_boundary": fc.on_boundary,
                 "rank": fc.rank}, fc.backend)
    if a.kind == "min_friction":
        mf = min_friction(g, wrench=problem.wrench if a.with_wrench else None, cones=cones, backend=backend,
                          tol=a.tol)
        return {"mu_star": mf.mu, "mu_lower": mf.lower}, mf.backend
    if a.kind == "distribute_forces":
        fmax = problem.max_normal_force
        wrench = cast("tuple[float, ...]", problem.wrench)      # loading checks that distribute_forces has one
        r = distribute_forces(g, wrench, objective=a.objective or "min_total_normal",
                              max_normal_force=list(fmax) if isinstance(fmax, tuple) else fmax,
                              hand_jacobian=None if problem.hand_jacobian is None else np.array(problem.hand_jacobian),
                              joint_torque_limits=problem.joint_torque_limits, cones=cones, backend=backend)
        normal = cast("NDArray[np.float64]", r.normal_forces)   # set when r.feasible
        vals = {"feasible": r.feasible, "objective_value": r.objective_value if r.feasible else None,
                "total_normal": float(normal.sum()) if r.feasible else None,
                "max_normal": float(normal.max()) if r.feasible else None}
        return vals, r.backend
    direction = cast("tuple[float, ...]", a.direction)        # required for wrench_resistance
    res = wrench_resistance(g, direction, cones=cones, backend=backend)
    return {"resistance": res.value, "dual_bound": res.dual_bound}, res.backend


def run_problem(problem: Problem, backend: str | None = None) -> list[AnalysisOutcome]:
    """Run every analysis of ``problem`` and check its expectations.

    Parameters
    ----------
    problem : Problem
    backend : str, optional
        Solver backend for every analysis (default Clarabel); see
        :func:`graspopt.available_backends`.

    Returns
    -------
    list of AnalysisOutcome
        One per analysis, in file order.  An analysis that raises
        :class:`~graspopt.SolverError` (or rejects its input) gives an
        outcome with ``error`` set and ``passed`` False; nothing is raised.
    """
    out = []
    for k, a in enumerate(problem.analyses):
        t0 = time.perf_counter()
        try:
            values, used = _run_one(problem, a, backend)
            error = None
        except (SolverError, GraspInputError) as exc:
            values, used = {}, getattr(exc, "backend", "") or (backend or "")
            error = f"{type(exc).__name__}: {exc}"
        elapsed = time.perf_counter() - t0
        checks = tuple(CheckResult(e.quantity, e.value, values.get(e.quantity), e.rtol, e.atol,
                                   error is None and _meets(e, values), e.source) for e in a.expect)
        out.append(AnalysisOutcome(problem=problem.name, path=problem.path, index=k, kind=a.kind, label=a.label,
                                   values=values, checks=checks, error=error, backend=used, solve_time=elapsed))
    return out


def _meets(e: "Expectation", values: dict[str, Any]) -> bool:
    """``e.check`` on the value, or for ``mu_star`` on the certified bracket ``[mu_lower, mu_star]``.

    ``min_friction`` returns both ends of a numpy-certified bracket; the true
    ``mu*`` lies inside it, so an expected value within tolerance of the
    bracket is met even when the bracket is wider than the tolerance.
    """
    got = values.get(e.quantity)
    if e.check(got):
        return True
    lower = values.get("mu_lower")
    if e.quantity != "mu_star" or lower is None or got is None or isinstance(e.value, bool):
        return False
    if math.isinf(e.value) or math.isinf(got):
        return False
    tol = e.atol + e.rtol * abs(e.value)
    inside: bool = lower - tol <= e.value <= got + tol
    return inside


# ====================================================================== graspopt solve
def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower()
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    x = float(v)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.10g}"


def _fmt_expected(c: CheckResult) -> str:
    s = _fmt(c.expected)
    if c.rtol is None:
        return s
    tol = []
    if c.rtol:
        tol.append(f"rtol {c.rtol:.0e}")
    if c.atol:
        tol.append(f"atol {c.atol:.0e}")
    return s + (f" ({', '.join(tol)})" if tol else "")


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return x if math.isfinite(x) else ("inf" if x > 0 else "-inf" if x < 0 else "nan")
    return v


def expand_paths(items: Iterable[str]) -> list[str]:
    """Files named on the command line; a directory stands for its ``*.toml`` files (sorted)."""
    out: list[str] = []
    for it in items:
        if os.path.isdir(it):
            found = sorted(str(p) for p in Path(it).glob("*.toml"))
            if not found:
                raise ProblemFileError(it, 0, "path", "directory holds no *.toml problem files")
            out += found
        else:
            out.append(it)
    return out


def solve_files(paths: Sequence[str], backend: str | None = None, out: str | None = None,
                stream: TextIO | None = None) -> int:
    """Load every file (all must be valid), run them, print a table, optionally write JSON.

    Returns the exit status: 0 when every expectation is met and no analysis
    failed, 1 otherwise.  Malformed files raise :class:`ProblemFileError`
    before anything runs.
    """
    from . import __version__
    from . import backends as _backends

    stream = sys.stdout if stream is None else stream
    _backends.get(backend)  # unknown or missing backend: BackendUnavailable (an input error) up front
    files = expand_paths(paths)
    problems = [load_problem(p) for p in files]
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for prob in problems:
        for o in run_problem(prob, backend):
            analysis = o.kind + (f" [{o.label}]" if o.label else "") + (f" #{o.index}" if len(prob.analyses) > 1
                                                                          else "")
            base = {"file": prob.path, "problem": prob.name, "analysis": analysis, "kind": o.kind, "index": o.index,
                    "backend": o.backend, "solve_time": o.solve_time, "error": o.error, "values": o.values}
            if o.error is not None and not o.checks:
                rows.append({**base, "quantity": None, "value": None, "expected": None, "rtol": None, "atol": None,
                             "source": None, "pass": False})
            elif not o.checks:
                q = PRIMARY[o.kind]
                rows.append({**base, "quantity": q, "value": o.values.get(q), "expected": None, "rtol": None,
                             "atol": None, "source": None, "pass": None})
            for c in o.checks:
                rows.append({**base, "quantity": c.quantity, "value": c.got, "expected": c.expected, "rtol": c.rtol,
                             "atol": c.atol, "source": c.source, "pass": c.passed, "_check": c})
    elapsed = time.perf_counter() - t0

    table = []
    for r in rows:
        if r["error"] is not None:
            value = "error: " + r["error"].split("\n")[0][:60]
            expected = _fmt_expected(r["_check"]) if "_check" in r else "-"
        else:
            value = _fmt(r["value"])
            expected = _fmt_expected(r["_check"]) if "_check" in r else "-"
        verdict = "-" if r["pass"] is None else ("pass" if r["pass"] else "FAIL")
        table.append((r["file"] or "-", r["analysis"], r["quantity"] or "-", value,
                      expected, verdict))
    head = ("file", "analysis", "quantity", "value", "expected", "pass")
    widths = [max([len(h)] + [len(t[k]) for t in table]) for k, h in enumerate(head)]
    widths = [min(w, 60) for w in widths]

    def line(cols: Sequence[object]) -> str:
        return "  ".join(str(c)[:w].ljust(w) for c, w in zip(cols, widths)).rstrip()

    print(line(head), file=stream)
    print(line(["-" * w for w in widths]), file=stream)
    for t in table:
        print(line(t), file=stream)
    checks = [r for r in rows if "_check" in r]
    failed = [r for r in checks if not r["pass"]]
    errors = {(r["file"], r["index"]) for r in rows if r["error"] is not None}
    print(f"\n{len(problems)} file(s), {len(checks)} expectation(s): {len(checks) - len(failed)} met, "
          f"{len(failed)} not met; {len(errors)} analysis error(s); {elapsed:.2f} s "
          f"(backend {backend or _backends.DEFAULT})", file=stream)
    if out:
        data = {"schema": "graspopt.solve-results/1", "graspopt_version": __version__,
                "backend": backend or _backends.DEFAULT, "files": files,
                "summary": {"files": len(problems), "expectations": len(checks), "met": len(checks) - len(failed),
                            "not_met": len(failed), "errors": len(errors), "seconds": elapsed},
                "results": [{k: v for k, v in r.items() if k != "_check"} for r in rows]}
        from ._files import atomic_write, check_output_file

        atomic_write(check_output_file(out, "out"), lambda fh: json.dump(_jsonable(data), fh, indent=1))
        print(f"wrote {out}", file=stream)
    return 1 if (failed or errors) else 0


def format_text() -> str:
    """The problem-file format specification (Markdown), as installed with the package."""
    from importlib import resources

    return (resources.files("graspopt") / "data" / "problem_format.md").read_text(encoding="utf-8")


def solve_command(args: Any) -> int:
    """Handler of ``graspopt solve FILE... [--backend NAME] [--out results.json]`` (and ``--format``)."""
    if args.format:
        print(format_text())
        return 0
    if not args.files:
        raise GraspInputError("FILE: give one or more problem files or folders (or --format for the format)")
    if args.out:
        from ._files import check_output_file

        check_output_file(args.out, "--out")
    return solve_files(args.files, backend=args.backend, out=args.out)


def add_solve_parser(subparsers: Any) -> Any:
    """Add the ``solve`` sub-command to an ``argparse`` sub-parsers object; returns its parser."""
    p = subparsers.add_parser(
        "solve", help="run problem files (TOML; 'graspopt solve --format' prints the format) and check their "
                      "expected results",
        description="Run the analyses of graspopt problem files, print a table (file, analysis, value, expected, "
                    "pass) and exit 1 when any expected result is not met or an analysis fails (2 for a "
                    "malformed file). 'graspopt solve --format' prints the file format.")
    p.add_argument("files", nargs="*", metavar="FILE", help="problem files, or directories of *.toml files")
    p.add_argument("--format", action="store_true", help="print the problem-file format and exit")
    p.add_argument("--backend", default=None, help="solver backend (default: clarabel)")
    p.add_argument("--out", default=None, help="also write the results to this JSON file (default: no file)")
    p.set_defaults(func=solve_command)
    return p


# ====================================================================== sampled suites
SAMPLED_SCHEMA_KEYS = ("id", "points", "normals", "mu", "model", "torsion", "reference", "wrench", "reference_values")
REFERENCE_KEYS = ("is_force_closure", "margin", "mu_star", "min_total_normal")


@dataclass(frozen=True, eq=False)
class SampledProblem:
    """One line of a sampled suite (``problems/sampled/<class>.jsonl``).

    Attributes
    ----------
    id : str
    cls : str
        The class (file stem), e.g. ``"point4"``.
    points, normals : ndarray (m, 3)
        Contact points (metres) and outward normals on a mesh.
    mu : float or ndarray (m,)
        Friction coefficient(s).
    model : str or tuple of str
        Contact model (one for all contacts, or one per contact).
    torsion : float or ndarray (m,)
        Soft-finger torsional length(s), metres.
    reference : ndarray (3,)
        Torque reference point (the object's centre of mass).
    wrench : ndarray (6,) or None
        External wrench for the distribution reference value.
    reference_values : dict
        ``is_force_closure`` (bool), ``margin`` (float), ``mu_star`` (float,
        ``inf`` when no friction suffices) and ``min_total_normal`` (float, or
        ``None`` when the wrench cannot be balanced).
    """

    id: str
    cls: str
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    mu: Any
    model: Any
    torsion: Any
    reference: NDArray[np.float64]
    wrench: NDArray[np.float64] | None
    reference_values: dict[str, Any]

    def grasp(self) -> Grasp:
        """The :class:`~graspopt.Grasp` of this problem."""
        return Grasp.from_arrays(self.points, self.normals, mu=self.mu, model=self.model, torsion=self.torsion,
                                 reference=self.reference)


def sampled_dir() -> Path:
    """The ``problems/sampled`` folder of this checkout (or of the working directory)."""
    for cand in (Path(__file__).resolve().parents[1] / "problems" / "sampled", Path.cwd() / "problems" / "sampled"):
        if cand.is_dir():
            return cand
    raise ProblemFileError("problems/sampled", 0, "path", "no problems/sampled folder next to graspopt or in the "
                           "working directory")


def sampled_classes() -> list[str]:
    """Names of the sampled classes present (file stems of ``problems/sampled/*.jsonl``)."""
    return sorted(p.stem for p in sampled_dir().glob("*.jsonl"))


def _sampled_path(path_or_class: str | os.PathLike[str]) -> Path:
    p = Path(path_or_class)
    if p.is_file():
        return p
    if p.suffix == "" and p.parent == Path("."):
        cand = sampled_dir() / f"{p.name}.jsonl"
        if cand.is_file():
            return cand
        raise ProblemFileError(str(cand), 0, "path", f"no sampled class {p.name!r}; have {sampled_classes()}")
    raise ProblemFileError(str(p), 0, "path", "no such sampled-suite file")


def load_sampled(path_or_class: str | os.PathLike[str]) -> list[SampledProblem]:
    """Read a sampled suite: a ``.jsonl`` path, or a class name such as ``"point4"``.

    Each line is one JSON object with the keys of
    :data:`SAMPLED_SCHEMA_KEYS` (see ``problems/sampled/README.md``);
    ``"inf"`` stands for an infinite ``mu_star``.

    Raises
    ------
    ProblemFileError
        Missing file, or a line that is not JSON or lacks a field
        (``<file>:<line>: <field>: ...``).
    """
    path = _sampled_path(path_or_class)
    cls = path.stem
    out = []
    with open(path, encoding="utf-8") as fh:
        for lineno, text in enumerate(fh, 1):
            if not text.strip():
                continue
            try:
                d = json.loads(text)
            except json.JSONDecodeError as exc:
                raise ProblemFileError(str(path), lineno, "(line)", f"not JSON ({exc.msg})") from None
            if not isinstance(d, dict):
                raise ProblemFileError(str(path), lineno, "(line)", "expected a JSON object")
            for k in SAMPLED_SCHEMA_KEYS:
                if k not in d:
                    raise ProblemFileError(str(path), lineno, k, "missing field")
            rv = d["reference_values"]
            for k in REFERENCE_KEYS:
                if k not in rv:
                    raise ProblemFileError(str(path), lineno, f"reference_values.{k}", "missing field")
            try:
                num: Callable[[Any, str], float] = (  # noqa: E731
                    lambda v, f: float(v) if v in ("inf", "-inf") else as_float(v, f))
                ref = {"is_force_closure": bool(rv["is_force_closure"]),
                       "margin": num(rv["margin"], "reference_values.margin"),
                       "mu_star": num(rv["mu_star"], "reference_values.mu_star"),
                       "min_total_normal": None if rv["min_total_normal"] is None
                       else num(rv["min_total_normal"], "reference_values.min_total_normal")}
                out.append(SampledProblem(
                    id=str(d["id"]), cls=cls, points=as_float_array(d["points"], "points"),
                    normals=as_float_array(d["normals"], "normals"),
                    mu=d["mu"] if type(d["mu"]) in (int, float) else as_float_array(d["mu"], "mu"),
                    model=d["model"] if isinstance(d["model"], str) else tuple(d["model"]),
                    torsion=d["torsion"] if type(d["torsion"]) in (int, float) else as_float_array(d["torsion"],
                                                                                                 "torsion"),
                    reference=as_float_array(d["reference"], "reference"),
                    wrench=None if d["wrench"] is None else as_float_array(d["wrench"], "wrench"),
                    reference_values=ref))
            except GraspInputError as exc:
                field, _, what = str(exc).partition(": ")
                raise ProblemFileError(str(path), lineno, field, what) from None
            except (TypeError, ValueError) as exc:
                raise ProblemFileError(str(path), lineno, "(line)", f"bad value ({exc})") from None
    return out


__all__ = ["FORMAT", "KINDS", "QUANTITIES", "SOURCES", "AnalysisOutcome", "AnalysisSpec", "CheckResult",
           "Expectation", "Problem", "ProblemFileError", "SampledProblem", "add_solve_parser", "dump_problem",
           "dumps_problem", "load_problem", "load_sampled", "loads_problem", "run_problem", "sampled_classes",
           "sampled_dir", "solve_command", "solve_files"]
