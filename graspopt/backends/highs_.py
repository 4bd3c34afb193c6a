"""HiGHS called directly (through ``highspy``) for polyhedral programs.

Zero rows become ``b_i <= a_i x <= b_i``, nonnegative rows ``a_i x <= b_i``,
all columns are free.  A diagonal ``P`` is passed as the Hessian (HiGHS's QP
solver).  Programs with second-order cones return ``"unsupported"``.

Signs: HiGHS's row duals ``y`` satisfy ``q + P x - A'y = 0`` (reduced costs
of free columns vanish), so Clarabel's ``z = -y``.  For an infeasible LP the
dual ray is requested (rerunning once without presolve when presolve hid
it), its sign normalised so that ``b'z < 0`` and checked in numpy; when no
usable ray is available (e.g. after the QP solver) the auxiliary Farkas LP
of :mod:`._certify` is solved with HiGHS instead.  Unbounded LPs likewise
return a primal ray.

Limits: ``time_limit``; ``ipm_iteration_limit = max_iter`` and simplex /
QP iteration limits of :func:`._common.active_set_iters` of ``max_iter``.
``accuracy`` sets the primal and dual feasibility tolerances (1e-8,
1e-10, 1e-5).  HiGHS prints a banner when the first ``Highs`` object of the
process is created; that happens here, once, with stdout silenced.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from .._caches import BoundedCache
from ..program import ConicProgram, ConicSolution, Status
from . import _common as C
from ._certify import finish
from .capabilities import POLYHEDRAL, declare

import highspy  # noqa: E402  (the registry imports this module inside a try)

NAME = "highs"
INFO = declare(NAME, cones=POLYHEDRAL)
_MS = highspy.HighsModelStatus
STATUS_MAP: dict[highspy.HighsModelStatus, Status] = {
    _MS.kOptimal: Status.SOLVED,
    _MS.kInfeasible: Status.PRIMAL_INFEASIBLE,
    _MS.kUnbounded: Status.DUAL_INFEASIBLE,
    _MS.kUnboundedOrInfeasible: Status.INFEASIBLE_OR_UNBOUNDED,
    _MS.kTimeLimit: Status.TIME_LIMIT,
    _MS.kIterationLimit: Status.MAX_ITERATIONS,
    _MS.kObjectiveBound: Status.OBJECTIVE_BOUND,
    _MS.kObjectiveTarget: Status.OBJECTIVE_TARGET,
    _MS.kSolveError: Status.SOLVER_ERROR,
    _MS.kModelError: Status.MODEL_ERROR,
    _MS.kUnknown: Status.UNKNOWN,
}

with C.quiet_stdout():  # HiGHS prints a banner once, at its first construction
    highspy.Highs()  # type: ignore[no-untyped-call]  # highspy leaves Highs.__init__ unannotated
# a Highs object holds the model it solves: one per thread
_SOLVERS: BoundedCache[highspy.Highs] = BoundedCache("highs solvers", 1, per_thread=True)


def _new_highs() -> "highspy.Highs":
    h = highspy.Highs()  # type: ignore[no-untyped-call]  # highspy leaves Highs.__init__ unannotated
    h.setOptionValue("output_flag", False)
    return h


def _model(program: ConicProgram) -> "highspy.HighsModel":
    rs = C.row_split(program)
    inf = highspy.kHighsInf
    n, m = program.n, program.n_rows
    lp = highspy.HighsLp()
    lp.num_col_ = n
    lp.num_row_ = m
    lp.col_cost_ = np.asarray(program.q, dtype=float)
    lp.col_lower_ = np.full(n, -inf)
    lp.col_upper_ = np.full(n, inf)
    lower = np.full(m, -inf)
    lower[:rs.n_zero] = program.b[:rs.n_zero]
    lp.row_lower_ = lower
    lp.row_upper_ = np.asarray(program.b, dtype=float)
    pat = program.A_pattern
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.num_col_ = n
    lp.a_matrix_.num_row_ = m
    lp.a_matrix_.start_ = pat.indptr.astype(np.int32)
    lp.a_matrix_.index_ = pat.indices.astype(np.int32)
    lp.a_matrix_.value_ = np.asarray(program.A_data, dtype=float)
    model = highspy.HighsModel()
    model.lp_ = lp
    if program.P_diag is not None:
        hess = highspy.HighsHessian()
        hess.dim_ = n
        hess.format_ = highspy.HessianFormat.kTriangular
        hess.start_ = np.arange(n + 1, dtype=np.int32)
        hess.index_ = np.arange(n, dtype=np.int32)
        hess.value_ = np.asarray(program.P_diag, dtype=float)
        model.hessian_ = hess
    return model


def _set_options(h: highspy.Highs, accuracy: str, max_iter: int, time_limit: float) -> None:
    tol = INFO.tolerance(accuracy)
    h.setOptionValue("output_flag", False)
    h.setOptionValue("primal_feasibility_tolerance", tol)
    h.setOptionValue("dual_feasibility_tolerance", tol)
    # HiGHS measures time_limit against the object's total run time, and the object is reused
    h.setOptionValue("time_limit", h.getRunTime() + float(max(time_limit, 1e-3)))
    h.setOptionValue("ipm_iteration_limit", int(max_iter))
    h.setOptionValue("simplex_iteration_limit", C.active_set_iters(max_iter))
    h.setOptionValue("qp_iteration_limit", C.active_set_iters(max_iter))
    h.setOptionValue("presolve", "choose")


def _ray(h: highspy.Highs, primal: bool) -> NDArray[np.float64] | None:
    try:
        # highspy's stubs omit getPrimalRay / getDualRay (present at run time)
        _, has, ray = h.getPrimalRay() if primal else h.getDualRay()  # type: ignore[attr-defined]
    except Exception:  # older highspy signatures
        return None
    return np.asarray(ray, dtype=float) if has else None


def _raw(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
         time_limit: float = 1.0) -> ConicSolution:
    """One HiGHS solve (plus one rerun without presolve to obtain a ray)."""
    t0 = time.perf_counter()
    if C.has_soc(program):
        return C.unsupported(program, NAME, "HiGHS takes no second-order cones", t0)
    h = _SOLVERS.get_or_build("highs", _new_highs)
    h.clearModel()
    _set_options(h, accuracy, max_iter, time_limit)
    h.passModel(_model(program))
    h.run()
    ms = h.getModelStatus()
    if ms in (_MS.kInfeasible, _MS.kUnbounded, _MS.kUnboundedOrInfeasible) and program.P_diag is None \
            and _ray(h, primal=False) is None and _ray(h, primal=True) is None:
        h.setOptionValue("presolve", "off")
        h.clearSolver()
        h.run()
        ms = h.getModelStatus()
    info = h.getInfo()
    iters = int(info.simplex_iteration_count) + int(info.ipm_iteration_count) + int(info.qp_iteration_count)
    raw = h.modelStatusToString(ms)
    status = STATUS_MAP.get(ms, Status.UNKNOWN)
    x = z = None
    if status == Status.SOLVED:
        sol = h.getSolution()
        x = np.asarray(sol.col_value, dtype=float)
        z = -np.asarray(sol.row_dual, dtype=float)
    elif status in (Status.PRIMAL_INFEASIBLE, Status.INFEASIBLE_OR_UNBOUNDED):
        ray = _ray(h, primal=False)
        if ray is not None and C.farkas_violation(program, C.normalise_farkas(program, ray)) < np.inf:
            status, z = Status.PRIMAL_INFEASIBLE, C.normalise_farkas(program, ray)
        elif status == Status.INFEASIBLE_OR_UNBOUNDED:
            ray = _ray(h, primal=True)
            if ray is not None:
                status, x = Status.DUAL_INFEASIBLE, ray if float(program.q @ ray) < 0 else -ray
    elif status == Status.DUAL_INFEASIBLE:
        ray = _ray(h, primal=True)
        if ray is not None:
            x = ray if float(program.q @ ray) < 0 else -ray
    return C.make_solution(program, status, x, z, t0=t0, backend=NAME, iterations=iters, raw_status=raw)


def solve(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
          time_limit: float = 1.0) -> ConicSolution:
    """Solve a polyhedral ``program`` with HiGHS (see the module docstring).

    Parameters
    ----------
    program : ConicProgram
        Zero and nonnegative cones only; otherwise ``status="unsupported"``.
    accuracy : {"default", "high", "low"}
    max_iter : int
    time_limit : float

    Returns
    -------
    ConicSolution
    """
    INFO.tolerance(accuracy)  # GraspInputError naming accuracy for an unknown level
    t0 = time.perf_counter()
    sol = _raw(program, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit)
    # HiGHS's QP solver and presolve can end without a ray: look for a certificate whenever it fails
    return finish(program, sol, _raw, info=INFO, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit,
                  t0=t0, search="always")
