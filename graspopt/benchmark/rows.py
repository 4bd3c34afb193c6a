"""One row of the benchmark: a program solve checked in numpy, or a public analysis compared with the reference."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Optional

import numpy as np

from ..program import SOLVED_LIKE, Status
from .constants import ANSWER_RTOL, API, CHECK_TOL, MARGIN_ATOL, MU_FLOOR, RESIST_ZERO, Row
from .suite import Problem, Variant

if TYPE_CHECKING:
    from ..program import ConicProgram, ConicSolution


def class_program(problem: Problem, cones: tuple[str, int]) -> ConicProgram:
    """The conic program of ``problem``'s class under a cone model (see :mod:`graspopt.benchmark`)."""
    from ..analysis.common import rank_info
    from ..analysis.min_friction import NU_CAP, _nu_vector
    from ..cones import build_layout
    from ..formulations import distribution_program, force_closure_program, resistance_program

    g = problem.grasp
    if problem.cls == "force_closure":
        lay = build_layout(g, cones)
        return force_closure_program(lay, rank_info(lay).kernel).program
    if problem.cls == "min_friction":
        lay = build_layout(g, cones, common_friction=True)
        mu = problem.ref.get("mu_star", np.nan)
        if not (np.isfinite(mu) and mu > 0):
            fr = g.mu[np.array([md != "frictionless" for md in g.models])]
            mu = float(fr.mean()) if fr.size and fr.mean() > 0 else 0.5
        nu = min(1.0 / mu, NU_CAP)   # the friction search never probes mu below 1/NU_CAP
        return force_closure_program(lay, rank_info(lay).kernel, _nu_vector(lay, nu)).program
    lay = build_layout(g, cones)
    if problem.cls == "force_distribution":
        return distribution_program(lay, lay.scale_wrench(problem.wrench), "min_total_normal")
    u = problem.wrench / np.linalg.norm(problem.wrench)
    return resistance_program(lay, lay.scale_wrench(u))


def program_checks(program: ConicProgram, sol: ConicSolution) -> dict[str, float]:
    """Numpy residuals of a solver's answer (relative, see :data:`~graspopt.benchmark.CHECK_TOL`).

    From :meth:`~graspopt.program.ConicProgram.residuals`: equality residual and cone violation of
    ``s = b - A x`` over ``1 + ||b||``, dual residual (stationarity and dual cone) over ``1 + ||q||``,
    relative duality gap; for a primal infeasible answer the Farkas violation of ``z``.
    """
    from ..certificates import farkas_violation

    if sol.status == Status.PRIMAL_INFEASIBLE:
        return {"farkas": farkas_violation(program, sol.z) if np.isfinite(sol.z).all() else np.inf}
    if sol.status not in SOLVED_LIKE or not (np.isfinite(sol.x).all() and np.isfinite(sol.z).all()):
        return {}
    r = program.residuals(sol.x, sol.z)
    bscale = 1.0 + r.b_norm
    return {"primal_residual": r.equality / bscale, "cone_violation": r.cone / bscale,
            "dual_residual": r.dual / (1.0 + r.q_norm), "gap": r.gap, "objective": r.primal_objective}


def _base_row(problem: Problem, variant: Variant, setting: str) -> Row:
    return {"problem": problem.id, "group": problem.group, "m": problem.grasp.m, "models": problem.models,
            "backend": variant.label, "setting": setting, "analysis": problem.cls}


def program_row(problem: Problem, variant: Variant, setting: str, program: ConicProgram | None,
                ref: tuple[str | None, float], *, time_limit: float, max_iter: int) -> Row:
    """Solve ``program`` once with ``variant.solver`` at ``setting`` and check it in numpy.

    ``ref`` is ``(status, objective)`` of Clarabel at high accuracy on the same program.
    """
    from .. import backends

    row = _base_row(problem, variant, setting)
    if program is None:
        return {**row, "status": "unsupported", "error": "cone model not available for these contacts"}
    t0 = time.perf_counter()
    try:
        sol = backends.solve(program, variant.solver, accuracy=setting, max_iter=max_iter, time_limit=time_limit)
    except Exception as exc:  # a crashing backend is a failed solve, not a crashed benchmark
        return {**row, "status": "error", "success": False, "time_s": time.perf_counter() - t0,
                "error": f"{type(exc).__name__}: {exc}"[:200]}
    dt = time.perf_counter() - t0
    chk = program_checks(program, sol)
    tol = CHECK_TOL[setting]
    if sol.status == Status.PRIMAL_INFEASIBLE:  # a checked certificate is a proof, whatever the reference says
        ok = chk["farkas"] <= tol
        extra = {"farkas_violation": chk["farkas"]}
    else:
        ok = sol.status == Status.SOLVED and bool(chk) and max(chk["primal_residual"], chk["cone_violation"],
                                                               chk["dual_residual"], chk["gap"]) <= tol
        extra = {k: chk.get(k, np.nan) for k in ("primal_residual", "cone_violation", "dual_residual", "gap")}
    obj = chk.get("objective", np.nan)
    err = abs(obj - ref[1]) / (1.0 + abs(ref[1])) if np.isfinite(ref[1]) and np.isfinite(obj) else np.nan
    return {**row, **extra, "status": sol.status, "success": bool(ok), "time_s": dt,
            "solver_time_s": sol.solve_time, "iterations": sol.iterations, "objective": obj,
            "ref_objective": ref[1], "obj_error": err, "ref_verdict": ref[0],
            "verdict_error": None if ref[0] is None else sol.status != ref[0], "used_backend": variant.solver,
            "solves": 1}


def _rel(v: float | None, r: float | None, floor: float = 1e-9) -> float:
    """``|v - r| / max(|r|, floor)``; 0 for equal infinities, ``inf`` for one infinity."""
    if r is None or v is None or np.isnan(r) or np.isnan(v):
        return np.nan
    if np.isinf(r) or np.isinf(v):
        return 0.0 if v == r else np.inf
    return abs(v - r) / max(abs(r), floor)


@dataclass(frozen=True)
class _Answer:
    """A public analysis's answer next to the reference."""

    result: Any                  # the analysis's result object (backend, status, solve_time, solves)
    value: float
    verdict: bool
    ref_value: float
    ref_verdict: Optional[bool]
    error: float


def _force_closure(problem: Problem, variant: Variant) -> _Answer:
    from .. import force_closure

    r = force_closure(problem.grasp, cones=variant.cones, backend=variant.solver)
    value, rv = r.margin, problem.ref["margin"]
    err = abs(value - rv) if np.isfinite(value) and np.isfinite(rv) else (0.0 if value == rv else np.inf)
    return _Answer(r, value, r.is_force_closure, rv, problem.ref["is_force_closure"], err)


def _min_friction(problem: Problem, variant: Variant) -> _Answer:
    from .. import min_friction

    r = min_friction(problem.grasp, cones=variant.cones, backend=variant.solver)
    value, rv = r.mu, problem.ref["mu_star"]
    return _Answer(r, value, bool(np.isfinite(value)), rv, bool(np.isfinite(rv)), _rel(value, rv, MU_FLOOR))


def _force_distribution(problem: Problem, variant: Variant) -> _Answer:
    from .. import distribute_forces

    r = distribute_forces(problem.grasp, problem.wrench, objective="min_total_normal", cones=variant.cones,
                          backend=variant.solver)
    ref = problem.ref["min_total_normal"]
    rv = np.nan if ref is None else ref
    value = r.objective_value if r.feasible else np.nan
    err = _rel(value, rv) if r.feasible and ref is not None else np.nan
    return _Answer(r, value, r.feasible, rv, ref is not None, err)


def _wrench_resistance(problem: Problem, variant: Variant) -> _Answer:
    from .. import wrench_resistance

    r = wrench_resistance(problem.grasp, problem.wrench, cones=variant.cones, backend=variant.solver)
    value, rv = r.value, problem.ref.get("resistance", np.nan)
    rverdict = bool(rv > RESIST_ZERO) if np.isfinite(rv) else None
    err = _rel(value, rv) if rv > RESIST_ZERO else abs(value - rv)
    return _Answer(r, value, bool(value > RESIST_ZERO), rv, rverdict, err)


_ANALYSES: dict[str, Callable[[Problem, Variant], _Answer]] = {
    "force_closure": _force_closure, "min_friction": _min_friction,
    "force_distribution": _force_distribution, "wrench_resistance": _wrench_resistance,
}


def analysis_row(problem: Problem, variant: Variant) -> Row:
    """Call the class's public analysis with ``backend=variant.solver`` and compare with the reference."""
    from ..errors import GraspInputError, SolverError

    row = _base_row(problem, variant, API)
    t0 = time.perf_counter()
    try:
        a = _ANALYSES[problem.cls](problem, variant)
    except GraspInputError as exc:
        return {**row, "status": "unsupported", "error": str(exc)[:200]}
    except SolverError as exc:
        return {**row, "status": "solver_error", "success": False, "time_s": time.perf_counter() - t0,
                "error": str(exc)[:200]}
    except Exception as exc:
        return {**row, "status": "error", "success": False, "time_s": time.perf_counter() - t0,
                "error": f"{type(exc).__name__}: {exc}"[:200]}
    dt = time.perf_counter() - t0
    r = a.result
    fallback = r.backend not in ("", variant.solver)  # "" : answered without a solve (rank test)
    wrong = None if a.ref_verdict is None else bool(a.verdict) != bool(a.ref_verdict)
    tol = MARGIN_ATOL if problem.cls == "force_closure" else ANSWER_RTOL
    ok = not fallback and (not variant.exact or (not wrong and not (a.error > tol)))
    return {**row, "status": "fallback" if fallback else r.status, "success": bool(ok), "time_s": dt,
            "solver_time_s": getattr(r, "solve_time", np.nan), "objective": a.value, "ref_objective": a.ref_value,
            "obj_error": a.error, "verdict": str(bool(a.verdict)), "ref_verdict": None if a.ref_verdict is None else
            str(bool(a.ref_verdict)), "verdict_error": wrong,
            "used_backend": r.backend, "solves": getattr(r, "solves", np.nan)}
