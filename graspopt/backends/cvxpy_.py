"""The modelling path: the program rebuilt in cvxpy and solved by a named solver (``"cvxpy:<SOLVER>"``).

The same arrays become::

    minimize    1/2 sum(P_diag * x**2) + q'x
    subject to  A_zero x == b_zero
                A_nonneg x <= b_nonneg
                SOC(t_j, u_j)  with (t_j, u_j) = b_j - A_j x  for every soc block j

(soc blocks of equal dimension form one vectorised ``cp.SOC`` constraint).
cvxpy's duals then follow Clarabel's convention directly: the Lagrangian
is ``f + y'(A_zero x - b_zero) + l'(A_nonneg x - b_nonneg) - sum mu_j'(b_j - A_j x)``
with ``l >= 0`` and ``mu_j`` in the (self-dual) cone, so
``z = (y, l, mu)`` satisfies ``P x + q + A'z = 0``, ``z in K*`` (checked
numerically in ``tests/test_backends.py``).

For an infeasible program cvxpy passes on the solver's certificate as the
dual values when the solver provides one (Clarabel, SCS); it is checked in
numpy.  When it is missing or invalid (ECOS through cvxpy, QOCO which has
no infeasibility detection), and whenever cvxpy ends in ``SolverError``
(which carries no information: cvxpy raises it e.g. for Clarabel's
"insufficient progress" on infeasible programs), the auxiliary Farkas /
ray programs of :mod:`._certify` are solved through cvxpy with the same
solver.  The
problem is rebuilt on every call (no parameter caching): this path is for
cross-checking, not speed.

QOCO's first solve of a fresh solver object can end in a numerical error
that a second ``solve()`` of the same object does not repeat (see
:mod:`.qoco_`); through cvxpy that shows as ``SolverError`` and the solve
is retried once (cvxpy then reuses its cached QOCO object).

Every reported solution passes the numpy guard :func:`._common.guard`
(QOCO through cvxpy reports divergent iterates of unbounded programs as
optimal).

Only solvers known to take second-order cones and for which tolerances,
an iteration cap and (where the solver has one) a time limit can be set are
offered (:data:`_OPTIONS`).
"""

from __future__ import annotations

import time
import warnings
from typing import Any, Callable, cast

import numpy as np
from numpy.typing import NDArray

from ..program import ConicProgram, ConicSolution, Status
from . import _common as C
from ._certify import finish
from .capabilities import BackendInfo, declare

import cvxpy as cp  # noqa: E402  (the registry imports this module inside a try)


def _clarabel(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    return dict(tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol, tol_infeas_abs=tol, tol_infeas_rel=tol,
                tol_ktratio=min(1e-6, 100 * tol), max_iter=int(max_iter), time_limit=float(time_limit))


def _ecos(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    inacc = min(1e3 * tol, 1e-3)
    return dict(abstol=tol, reltol=tol, feastol=tol, abstol_inacc=inacc, reltol_inacc=inacc,
                feastol_inacc=inacc, max_iters=int(max_iter))


def _scs(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    return dict(eps_abs=tol, eps_rel=tol, eps_infeas=tol, max_iters=C.first_order_iters(max_iter),
                time_limit_secs=float(max(time_limit, 1e-3)))


def _qoco(tol: float, max_iter: int, time_limit: float) -> dict[str, Any]:
    inacc = min(1e3 * tol, 1e-3)
    return dict(abstol=tol, reltol=tol, abstol_inacc=inacc, reltol_inacc=inacc, max_iters=int(max_iter))


#: SOC-capable solvers with known settings: name -> options(tolerance, max_iter, time_limit)
_OPTIONS: dict[str, Callable[[float, int, float], dict[str, Any]]] = {
    "CLARABEL": _clarabel, "ECOS": _ecos, "SCS": _scs, "QOCO": _qoco,
}
#: what each solver is through cvxpy (certificates are searched for whatever the solver says:
#: cvxpy passes some solvers' certificates on incompletely)
_INFO: dict[str, BackendInfo] = {
    "CLARABEL": declare("cvxpy:CLARABEL"),
    "ECOS": declare("cvxpy:ECOS", qp_duals_accurate=False),
    "SCS": declare("cvxpy:SCS", first_order=True),
    "QOCO": declare("cvxpy:QOCO", detects_infeasibility=False),
}

STATUS_MAP: dict[str, Status] = {
    cp.OPTIMAL: Status.SOLVED,
    cp.OPTIMAL_INACCURATE: Status.ALMOST_SOLVED,
    cp.INFEASIBLE: Status.PRIMAL_INFEASIBLE,
    cp.INFEASIBLE_INACCURATE: Status.ALMOST_PRIMAL_INFEASIBLE,
    cp.UNBOUNDED: Status.DUAL_INFEASIBLE,
    cp.UNBOUNDED_INACCURATE: Status.ALMOST_DUAL_INFEASIBLE,
    cp.USER_LIMIT: Status.LIMIT_REACHED,
    cp.SOLVER_ERROR: Status.SOLVER_ERROR,
}


def installed_conic_solvers() -> list[str]:
    """Solvers cvxpy has installed that take second-order cones and are configurable here."""
    have = set(cp.installed_solvers())  # type: ignore[no-untyped-call]  # unannotated in cvxpy
    return [s for s in _OPTIONS if s in have]


# per constraint: ("vec", rows of z) or ("soc", head rows, tail rows (blocks, d - 1))
_Rows = list[tuple[Any, ...]]


def _model(program: ConicProgram) -> tuple[cp.Problem, cp.Variable, list[Any], _Rows]:
    """The cvxpy problem and, per constraint, the rows of ``z`` its dual fills."""
    rs = C.row_split(program)
    A, b = program.A(), program.b
    nz, nl = rs.n_zero, rs.n_nonneg
    x = cp.Variable(program.n)
    cons: list[Any] = []
    rows: _Rows = []
    if nz:
        cons.append(A[:nz] @ x == b[:nz])
        rows.append(("vec", np.arange(nz)))
    if nl:
        cons.append(A[nz:nz + nl] @ x <= b[nz:nz + nl])
        rows.append(("vec", np.arange(nz, nz + nl)))
    for d, idx in rs.soc_groups:
        starts = idx[:, 0]
        u_rows = idx[:, 1:].ravel()                                   # block j's u at j*(d-1) + i
        t = b[starts] - A[starts] @ x
        # cvxpy's type information misses the atoms it re-exports (reshape, sum_squares, multiply)
        u = cp.reshape(b[u_rows] - A[u_rows] @ x, (d - 1, len(starts)), order="F")  # type: ignore[attr-defined]
        cons.append(cp.SOC(t, u, axis=0))
        rows.append(("soc", starts, u_rows.reshape(len(starts), d - 1)))
    obj = program.q @ x
    if program.P_diag is not None:
        obj = obj + 0.5 * cp.sum_squares(  # type: ignore[attr-defined]  # (see above)
            cp.multiply(np.sqrt(np.asarray(program.P_diag, dtype=float)), x))  # type: ignore[attr-defined]
    return cp.Problem(cp.Minimize(obj), cons), x, cons, rows


def _duals(program: ConicProgram, cons: list[Any], rows: _Rows) -> NDArray[np.float64] | None:
    """Clarabel-convention ``z`` from the constraint duals (``None`` if any is missing)."""
    z = np.zeros(program.n_rows)
    for con, r in zip(cons, rows):
        dv = con.dual_value
        if dv is None:
            return None
        if r[0] == "vec":
            z[r[1]] = np.asarray(dv, dtype=float).reshape(-1)
        else:
            if not isinstance(dv, (list, tuple)) or len(dv) != 2 or dv[0] is None or dv[1] is None:
                return None
            z[r[1]] = np.asarray(dv[0], dtype=float).reshape(-1)
            z[r[2]] = np.asarray(dv[1], dtype=float).reshape(r[2].shape[1], -1).T
    return z


def info_for(name: str) -> BackendInfo:
    """The :class:`BackendInfo` of backend ``"cvxpy:<name>"`` (``name`` one of :func:`installed_conic_solvers`)."""
    return _INFO[name]


def solver_for(name: str) -> Callable[..., ConicSolution]:
    """The ``solve`` function of backend ``"cvxpy:<name>"``.

    Raises
    ------
    ValueError
        If ``name`` is not one of :func:`installed_conic_solvers`.
    """
    if name not in installed_conic_solvers():
        raise ValueError(f"cvxpy solver {name!r} is not an installed conic solver "
                         f"(available: {installed_conic_solvers()})")
    backend = f"cvxpy:{name}"
    options = _OPTIONS[name]
    info = _INFO[name]

    def raw(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
            time_limit: float = 1.0) -> ConicSolution:
        t0 = time.perf_counter()
        prob, x, cons, rows = _model(program)
        raw_status = ""
        for attempt in range(2 if name == "QOCO" else 1):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    # warm_start=True: a retry reuses cvxpy's cached solver object (Problem.solve is unannotated)
                    prob.solve(solver=name, verbose=False, warm_start=True,  # type: ignore[no-untyped-call]
                               **options(info.tolerance(accuracy), max_iter, time_limit))
                raw_status = str(prob.status)
                break
            except cp.error.SolverError as exc:
                raw_status = f"SolverError: {exc}"
        status = STATUS_MAP.get(prob.status, Status.SOLVER_ERROR) if not raw_status.startswith("SolverError") \
            else Status.SOLVER_ERROR
        stats = prob.solver_stats
        iters = int(stats.num_iters) if stats is not None and stats.num_iters is not None else 0
        xv = None if x.value is None else np.array(x.value, dtype=float)
        z = _duals(program, cons, rows) if status not in C.DUAL_INF else None
        notes: dict[str, Any] = {}
        if status in C.SOLVED_LIKE and (xv is None or z is None):
            status = Status.SOLVER_ERROR
        # e.g. QOCO reports a divergent iterate of an unbounded program as optimal
        # (xv or z is None only with a status that is not solved-like, which guard passes through)
        status, note = C.guard(program, status, cast("NDArray[np.float64]", xv), cast("NDArray[np.float64]", z),
                               accuracy, notes)
        return C.make_solution(program, status, xv if status not in C.PRIMAL_INF else None, z, t0=t0,
                               backend=backend, iterations=iters, raw_status=raw_status + note, info=notes)

    def solve(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
              time_limit: float = 1.0) -> ConicSolution:
        """Solve ``program`` through cvxpy (see :mod:`graspopt.backends.cvxpy_`)."""
        info.tolerance(accuracy)  # GraspInputError naming accuracy for an unknown level
        t0 = time.perf_counter()
        sol = raw(program, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit)
        return finish(program, sol, raw, info=info, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit,
                      t0=t0, search="always")

    solve.__name__ = solve.__qualname__ = f"solve_cvxpy_{name}"
    return solve
