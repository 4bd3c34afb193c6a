"""Running a problem: every analysis of a :class:`~graspopt.problemfile.Problem`, checked against its expectations."""

from __future__ import annotations

import math
import time
from typing import Any, Callable, cast

import numpy as np
from numpy.typing import NDArray

from ..errors import GraspInputError, SolverError
from .schema import AnalysisOutcome, AnalysisSpec, CheckResult, Expectation, Problem

#: what one analysis gives: every quantity it reports, and the backend that produced the answer
_Values = tuple[dict[str, Any], str]


def _cones(a: AnalysisSpec) -> Any:
    return "exact" if a.cones[0] == "exact" else a.cones


def _run_force_closure(problem: Problem, a: AnalysisSpec, backend: str | None) -> _Values:
    from ..analysis.force_closure import force_closure

    fc = force_closure(problem.grasp, cones=_cones(a), backend=backend, tol=a.tol)
    return ({"is_force_closure": fc.is_force_closure, "margin": fc.margin, "on_boundary": fc.on_boundary,
             "rank": fc.rank}, fc.backend)


def _run_min_friction(problem: Problem, a: AnalysisSpec, backend: str | None) -> _Values:
    from ..analysis.min_friction import min_friction

    mf = min_friction(problem.grasp, wrench=problem.wrench if a.with_wrench else None, cones=_cones(a),
                      backend=backend, tol=a.tol)
    return {"mu_star": mf.mu, "mu_lower": mf.lower}, mf.backend


def _run_distribute_forces(problem: Problem, a: AnalysisSpec, backend: str | None) -> _Values:
    from ..analysis.distribution import distribute_forces

    fmax = problem.max_normal_force
    wrench = cast("tuple[float, ...]", problem.wrench)      # loading checks that distribute_forces has one
    r = distribute_forces(problem.grasp, wrench, objective=a.objective or "min_total_normal",
                          max_normal_force=list(fmax) if isinstance(fmax, tuple) else fmax,
                          hand_jacobian=None if problem.hand_jacobian is None else np.array(problem.hand_jacobian),
                          joint_torque_limits=problem.joint_torque_limits, cones=_cones(a), backend=backend)
    normal = cast("NDArray[np.float64]", r.normal_forces)   # set when r.feasible
    vals = {"feasible": r.feasible, "objective_value": r.objective_value if r.feasible else None,
            "total_normal": float(normal.sum()) if r.feasible else None,
            "max_normal": float(normal.max()) if r.feasible else None}
    return vals, r.backend


def _run_wrench_resistance(problem: Problem, a: AnalysisSpec, backend: str | None) -> _Values:
    from ..analysis.distribution import wrench_resistance

    direction = cast("tuple[float, ...]", a.direction)        # required for wrench_resistance
    res = wrench_resistance(problem.grasp, direction, cones=_cones(a), backend=backend)
    return {"resistance": res.value, "dual_bound": res.dual_bound}, res.backend


_RUNNERS: dict[str, Callable[[Problem, AnalysisSpec, str | None], _Values]] = {
    "force_closure": _run_force_closure, "min_friction": _run_min_friction,
    "distribute_forces": _run_distribute_forces, "wrench_resistance": _run_wrench_resistance}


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
            values, used = _RUNNERS[a.kind](problem, a, backend)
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


def _meets(e: Expectation, values: dict[str, Any]) -> bool:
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
