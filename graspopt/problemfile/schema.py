"""The ``graspopt.problem/1`` schema: names, allowed keys and the data classes a problem file maps to.

Conventions are those of :mod:`graspopt.grasp`: outward normals, pushing
fingers, SI units, wrenches ``(force, torque)`` with torques about the
reference point; ``wrench`` is the external wrench on the object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import GraspInputError
from ..grasp import Grasp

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

# the keys allowed in each table of a file
TOP_KEYS = ("format", "name", "description", "reference", "wrench", "contact_defaults", "contacts", "limits",
            "analysis")
CONTACT_KEYS = ("position", "normal", "mu", "model", "torsion", "mu2", "tangent")
DEFAULT_KEYS = ("mu", "model", "torsion", "mu2")
LIMIT_KEYS = ("max_normal_force", "hand_jacobian", "joint_torque_limits")
ANALYSIS_KEYS = {
    "force_closure": ("kind", "label", "cones", "tol", "expect"),
    "min_friction": ("kind", "label", "cones", "tol", "with_wrench", "expect"),
    "distribute_forces": ("kind", "label", "cones", "objective", "expect"),
    "wrench_resistance": ("kind", "label", "cones", "direction", "expect"),
}
EXPECT_KEYS = ("value", "rtol", "atol", "source", "derivation", "citation", "solver", "note")

#: a field's path: keys and array indices, e.g. ``("contacts", 2, "mu")`` for ``contacts[2].mu``
FieldPath = tuple[str | int, ...]


def field_name(path: FieldPath) -> str:
    """The dotted name of a field path, e.g. ``contacts[2].mu`` (``(file)`` for the empty path)."""
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out or "(file)"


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
            met = bool(got == self.value)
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

    Two problems are equal when every field is; unit normals and tangent axes
    are compared to 1e-15 (re-normalising a unit vector can move its last
    bit), everything else exactly.  ``path`` (where it was read from) is not compared.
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
                      and np.array_equal(a.torsion, b.torsion) and np.array_equal(a.reference, b.reference)
                      and np.array_equal(a.mu2, b.mu2) and _same_tangents(a.tangent, b.tangent))
        return same_grasp and all(getattr(self, k) == getattr(other, k) for k in
                                  ("analyses", "name", "description", "wrench", "max_normal_force",
                                   "hand_jacobian", "joint_torque_limits"))

    __hash__ = None  # type: ignore[assignment]


def _same_tangents(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """Both grasps on their default frames, or both with the same first tangent axes (to 1e-15)."""
    if a is None or b is None:
        return a is None and b is None
    return bool(np.allclose(a, b, rtol=0.0, atol=1e-15))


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


def format_text() -> str:
    """The problem-file format specification (Markdown), as installed with the package."""
    from importlib import resources

    return (resources.files("graspopt") / "data" / "problem_format.md").read_text(encoding="utf-8")
