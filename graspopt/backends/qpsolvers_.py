"""LP/QP solvers through ``qpsolvers`` for polyhedral programs (``"qpsolvers:<name>"``).

The program becomes ``qpsolvers.Problem(P, q, G, h, A, b)`` with ``A, b``
the zero rows and ``G, h`` the nonnegative rows.  qpsolvers' multipliers
follow the Lagrangian ``1/2 x'Px + q'x + z'(G x - h) + y'(A x - b)``, so
Clarabel's ``z`` is ``(y, z)``.  Programs with second-order cones return
``"unsupported"``.

LPs are passed with ``P = 0`` except to solvers that need a positive
definite ``P`` (ECOS through qpsolvers factors it): those get
``P + 1e-11 I`` on the zero diagonal entries, and the answer is only
accepted as solved when the regularisation changes the objective by less
than the tolerance (else ``"regularisation_too_large"``, e.g. an
unbounded LP).

Infeasibility: qpsolvers only reports "not found", so certificates are
read from ``Solution.extras`` where the solver puts them (Clarabel, ECOS,
OSQP, SCS) and checked in numpy.  For solvers that expose none (DAQP,
HiGHS) or when the reported one fails the check, the auxiliary Farkas and
ray LPs of :mod:`._certify` are solved with the same solver, so
``"primal_infeasible"`` always comes with a verified certificate; without
one the status is ``"failed"``.

Every reported solution passes the numpy guard :func:`._common.guard`.
OSQP runs with polishing and a fixed ``rho`` (adaptive ``rho`` stalls on
degenerate force-closure LPs).  What graspopt knows of each solver (its
settings, whether it is a first-order method, whether its extras carry
certificates, whether it needs a positive definite ``P``) is in
:data:`_SOLVERS`; solvers without an entry are called with their defaults
(no iteration cap or time limit enforced by graspopt).  qpsolvers' warnings
are silenced.
"""

from __future__ import annotations

import functools
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable, overload

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from .._caches import lru
from ..program import ConicProgram, ConicSolution, Status
from . import _common as C
from ._certify import finish
from .capabilities import POLYHEDRAL, BackendInfo, declare

import qpsolvers  # noqa: E402  (the registry imports this module inside a try)

_REG = 1e-11


def _clarabel(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    return dict(tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol, tol_infeas_abs=tol, tol_infeas_rel=tol,
                tol_ktratio=min(1e-6, 100 * tol), max_iter=int(max_iter), time_limit=float(time_limit))


def _ecos(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    inacc = min(1e3 * tol, 1e-3)
    return dict(feastol=tol, abstol=tol, reltol=tol, feastol_inacc=inacc, abstol_inacc=inacc,
                reltol_inacc=inacc, max_iters=int(max_iter))


def _osqp(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    # adaptive rho stalls on the degenerate force-closure LPs (50000 iterations without
    # converging where a fixed rho needs a few thousand)
    return dict(eps_abs=tol, eps_rel=tol, eps_prim_inf=tol, eps_dual_inf=tol, polishing=True, adaptive_rho=False,
                max_iter=C.first_order_iters(max_iter), time_limit=float(time_limit))


def _scs(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    return dict(eps_abs=tol, eps_rel=tol, eps_infeas=tol, max_iters=C.first_order_iters(max_iter),
                time_limit_secs=float(time_limit))


def _highs(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    return dict(output_flag=False, primal_feasibility_tolerance=tol, dual_feasibility_tolerance=tol,
                time_limit=float(time_limit), ipm_iteration_limit=int(max_iter),
                simplex_iteration_limit=C.active_set_iters(max_iter), qp_iteration_limit=C.active_set_iters(max_iter))


def _daqp(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    # DAQP's primal_tol decides which constraints count as violated in the active-set
    # iterations; below its default 1e-6 it starts to cycle on degenerate LPs
    return dict(primal_tol=1e-6 if tol > 1e-9 else 1e-8, iter_limit=C.active_set_iters(max_iter),
                time_limit=float(time_limit))


def _defaults(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    return {}


@dataclass(frozen=True)
class _Solver:
    """What graspopt knows of one qpsolvers solver."""

    #: (tol, max_iter, time_limit) -> keyword arguments
    options: Callable[[float, int, float], dict[str, Any]] = _defaults
    first_order: bool = False
    #: its extras carry infeasibility certificates (see _certificates)
    certifying: bool = False
    #: it factors P, so LPs get P + _REG I
    needs_pd: bool = False


_SOLVERS: dict[str, _Solver] = {
    "clarabel": _Solver(_clarabel, certifying=True),
    "ecos": _Solver(_ecos, certifying=True, needs_pd=True),
    "osqp": _Solver(_osqp, first_order=True, certifying=True),
    "scs": _Solver(_scs, first_order=True, certifying=True),
    "highs": _Solver(_highs),
    "daqp": _Solver(_daqp),
    "quadprog": _Solver(needs_pd=True),
    "qpswift": _Solver(needs_pd=True),
}


def installed_solvers() -> list[str]:
    """qpsolvers' available solvers (``qpsolvers.available_solvers``)."""
    return list(qpsolvers.available_solvers)


#: raw statuses (from ``Solution.extras``) of the solvers whose extras report one, for solutions not found
STATUS_MAPS: dict[str, dict[Any, Status]] = {
    "clarabel": {"PrimalInfeasible": Status.PRIMAL_INFEASIBLE,
                 "AlmostPrimalInfeasible": Status.ALMOST_PRIMAL_INFEASIBLE,
                 "DualInfeasible": Status.DUAL_INFEASIBLE, "AlmostDualInfeasible": Status.ALMOST_DUAL_INFEASIBLE,
                 "AlmostSolved": Status.ALMOST_SOLVED},
    "ecos": {1: Status.PRIMAL_INFEASIBLE, 11: Status.ALMOST_PRIMAL_INFEASIBLE, 2: Status.DUAL_INFEASIBLE,
             12: Status.ALMOST_DUAL_INFEASIBLE, 10: Status.ALMOST_SOLVED},
    "scs": {-2: Status.PRIMAL_INFEASIBLE, -7: Status.ALMOST_PRIMAL_INFEASIBLE, -1: Status.DUAL_INFEASIBLE,
            -6: Status.ALMOST_DUAL_INFEASIBLE},
}


@lru("osqp status map", 1)
def _osqp_status_map() -> dict[Any, Status]:
    """OSQP's raw statuses (osqp is imported only once qpsolvers runs it)."""
    try:
        from osqp import SolverStatus as S
    except Exception:  # older osqp without the enum
        return {}
    return {S.OSQP_PRIMAL_INFEASIBLE: Status.PRIMAL_INFEASIBLE,
            S.OSQP_PRIMAL_INFEASIBLE_INACCURATE: Status.ALMOST_PRIMAL_INFEASIBLE,
            S.OSQP_DUAL_INFEASIBLE: Status.DUAL_INFEASIBLE,
            S.OSQP_DUAL_INFEASIBLE_INACCURATE: Status.ALMOST_DUAL_INFEASIBLE,
            S.OSQP_SOLVED_INACCURATE: Status.ALMOST_SOLVED, S.OSQP_MAX_ITER_REACHED: Status.MAX_ITERATIONS,
            S.OSQP_TIME_LIMIT_REACHED: Status.TIME_LIMIT}


def _status_from_extras(name: str, sol: qpsolvers.Solution) -> tuple[Status, str]:
    """(status, raw status) from a qpsolvers Solution that was not found (``"failed"`` when unknown)."""
    ex = sol.extras or {}
    if name == "clarabel":
        raw = str(ex.get("status", "not found"))
        return STATUS_MAPS[name].get(raw, Status.FAILED), raw
    if name == "ecos":
        flag = int(ex.get("exitFlag", -99))
        return STATUS_MAPS[name].get(flag, Status.FAILED), str(ex.get("infostring", flag))
    if name == "osqp":
        info = ex.get("info")
        return _osqp_status_map().get(getattr(info, "status_val", None), Status.FAILED), \
            str(getattr(info, "status", "not found"))
    if name == "scs":
        val = int(ex.get("status_val", 0))
        return STATUS_MAPS[name].get(val, Status.FAILED), str(ex.get("status", val))
    return Status.FAILED, "not found"


@overload
def _copy(v: None) -> None: ...
@overload
def _copy(v: ArrayLike) -> NDArray[np.float64]: ...
def _copy(v: ArrayLike | None) -> NDArray[np.float64] | None:
    """A private float copy (some wrappers return views of memory the solver frees)."""
    return None if v is None else np.array(v, dtype=float).reshape(-1)


def _certificates(name: str, sol: qpsolvers.Solution, n_eq: int,
                  n_in: int) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """Candidate ``(z, x)`` copied out of a qpsolvers Solution (either may be None).

    ``x`` is the solution or, for a dual infeasible problem, the ray.
    """
    if name == "osqp":
        ex = sol.extras or {}
        pc, dc = ex.get("prim_inf_cert"), ex.get("dual_inf_cert")
        z = None
        if sol.found or pc is None or np.size(pc) != n_eq + n_in:
            y = np.zeros(0) if sol.y is None or n_eq == 0 else _copy(sol.y)
            zi = np.zeros(0) if sol.z is None or n_in == 0 else _copy(sol.z)
        else:
            pc = _copy(pc)
            y, zi = pc[n_in:], pc[:n_in]  # qpsolvers stacks [G; A] for OSQP
        z = np.concatenate((y, zi)) if y.size == n_eq and zi.size == n_in else None
        x = _copy(sol.x) if sol.found or dc is None else _copy(dc)
        return z, x
    y = np.zeros(0) if sol.y is None or n_eq == 0 else _copy(sol.y)
    zi = np.zeros(0) if sol.z is None or n_in == 0 else _copy(sol.z)
    z = np.concatenate((y, zi)) if y.size == n_eq and zi.size == n_in else None
    return z, _copy(sol.x)


def _iterations(sol: qpsolvers.Solution) -> int:
    """Iteration count where the solver's extras report one (else 0)."""
    ex = sol.extras or {}
    for key in ("iter", "iters", "iterations"):
        if key in ex:
            return int(ex[key])
    info = ex.get("info")
    return int(getattr(info, "iter", 0) or 0)


def info_for(name: str) -> BackendInfo:
    """The :class:`BackendInfo` of backend ``"qpsolvers:<name>"``."""
    s = _SOLVERS.get(name, _Solver())
    # ECOS through qpsolvers sees LPs with P + 1e-11 I and QPs through an epigraph
    return declare(f"qpsolvers:{name}", cones=POLYHEDRAL, first_order=s.first_order,
                   qp_duals_accurate=name != "ecos", detects_infeasibility=s.certifying)


def _problem(program: ConicProgram, rs: C.RowSplit, reg: NDArray[np.float64]) -> qpsolvers.Problem:
    """``qpsolvers.Problem(P + diag(reg), q, G, h, A, b)``: ``A, b`` the zero rows, ``G, h`` the nonnegative ones."""
    nz, nl = rs.n_zero, rs.n_nonneg
    pdiag = np.zeros(program.n) if program.P_diag is None else np.asarray(program.P_diag, dtype=float)
    return qpsolvers.Problem(sp.diags(pdiag + reg, format="csc"), np.asarray(program.q, dtype=float),
                             rs.ineq(program.A_data) if nl else None, program.b[nz:] if nl else None,
                             rs.eq(program.A_data) if nz else None, program.b[:nz] if nz else None)


def _regularisation(program: ConicProgram, spec: _Solver) -> NDArray[np.float64]:
    """``_REG`` on the zero diagonal entries of ``P`` for solvers that need it positive definite, else 0."""
    if not spec.needs_pd:
        return np.zeros(program.n)
    pdiag = np.zeros(program.n) if program.P_diag is None else np.asarray(program.P_diag, dtype=float)
    return np.where(pdiag > 0, 0.0, _REG)


def _judge(program: ConicProgram, status: Status, x: NDArray[np.float64] | None, z: NDArray[np.float64] | None,
           reg: NDArray[np.float64], tol: float, accuracy: str, notes: dict[str, Any]) -> tuple[Status, str]:
    """A solved-like status, checked: both vectors present, regularisation small, numpy guard passed."""
    if x is None or z is None:
        return Status.FAILED, ""
    if reg.any():
        pert = 0.5 * float(reg @ (x * x))
        notes["regularisation"] = pert
        if pert > tol * (1.0 + abs(C.objective(program, x))):
            return Status.REGULARISATION_TOO_LARGE, ""
    return C.guard(program, status, x, z, accuracy, notes)


def _raw(name: str, spec: _Solver, info: BackendInfo, program: ConicProgram, *, accuracy: str = "default",
         max_iter: int = 200, time_limit: float = 1.0) -> ConicSolution:
    """One qpsolvers solve, statuses mapped and solutions guarded, no certificate search."""
    t0 = time.perf_counter()
    if C.has_soc(program):
        return C.unsupported(program, info.name, "an LP/QP solver takes no second-order cones", t0)
    rs = C.row_split(program)
    reg = _regularisation(program, spec)
    tol = info.tolerance(accuracy)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(_problem(program, rs, reg), solver=name, verbose=False,
                                          **spec.options(tol, max_iter, time_limit))
    except Exception as exc:  # solver-specific errors (bad data, not PD, ...)
        return C.make_solution(program, Status.SOLVER_ERROR, None, None, t0=t0, backend=info.name,
                               raw_status=f"{type(exc).__name__}: {exc}")
    z, x = _certificates(name, sol, rs.n_zero, rs.n_nonneg)
    status, raw_status = (Status.SOLVED, "found") if sol.found else _status_from_extras(name, sol)
    notes: dict[str, Any] = {}
    if status in C.SOLVED_LIKE:
        status, note = _judge(program, status, x, z, reg, tol, accuracy, notes)
        raw_status += note
    if status in C.PRIMAL_INF:
        x = None
    elif status in C.DUAL_INF:
        z = None
    elif status not in C.SOLVED_LIKE:
        x = z = None
    return C.make_solution(program, status, x, z, t0=t0, backend=info.name, iterations=_iterations(sol),
                           raw_status=raw_status, info=notes)


def solver_for(name: str) -> Callable[..., ConicSolution]:
    """The ``solve`` function of backend ``"qpsolvers:<name>"``.

    Raises
    ------
    ValueError
        If qpsolvers does not have ``name`` installed.
    """
    if name not in qpsolvers.available_solvers:
        raise ValueError(f"qpsolvers has no solver {name!r} installed (available: {qpsolvers.available_solvers})")
    if name == "highs":
        with C.quiet_stdout():  # HiGHS's one-time banner
            import highspy
            highspy.Highs()  # type: ignore[no-untyped-call]  # highspy leaves Highs.__init__ unannotated
    spec = _SOLVERS.get(name, _Solver())
    info = info_for(name)
    raw = functools.partial(_raw, name, spec, info)
    # regularised LPs can come back "solved" far away (unbounded LPs): let the ray search run
    search = "repair" if spec.certifying and not spec.needs_pd else "always"

    def solve(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
              time_limit: float = 1.0) -> ConicSolution:
        """Solve a polyhedral ``program`` with qpsolvers' solver (see :mod:`graspopt.backends.qpsolvers_`)."""
        info.tolerance(accuracy)  # GraspInputError naming accuracy for an unknown level
        t0 = time.perf_counter()
        sol = raw(program, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit)
        return finish(program, sol, raw, info=info, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit,
                      t0=t0, search=search)

    solve.__name__ = solve.__qualname__ = f"solve_qpsolvers_{name}"
    return solve
