"""ECOS called directly.

ECOS's form is ``min c'x  s.t.  A x = b,  G x + s = h,  s in C`` (``C`` =
``l`` nonnegative rows x second-order cones ``q``), with multipliers
``(y, z)``: ``c + A'y + G'z = 0``, ``z in C`` -- Clarabel's convention once
``z = (y, z)``.  The zero rows of the program are ``A x = b``, the others
``G x + s = h``.

ECOS has no quadratic objective.  A diagonal ``P`` is handled with one
extra variable ``t`` and one extra second-order cone::

    min  t/2 + q'x   s.t.  ||( (t - 1)/2, sqrt(P) x )|| <= (t + 1)/2

i.e. ``t >= x'Px``.  The multipliers of the original rows are those of the
reformulation (stationarity in ``x`` of the reformulation is
``q + A'z + P x = 0`` at the optimum), and infeasibility certificates
restrict to the original rows (the extra cone can always be satisfied).

Accuracy caveat for quadratic objectives: the epigraph makes ``x`` and the
multipliers accurate only to about the square root of the tolerance
(~1e-4 at the default 1e-8) although the objective is accurate to the
tolerance; use Clarabel, QOCO or SCS for QPs that need accurate duals.

ECOS formally wants equality rows of full row rank (its regularisation
copes with the rank-deficient wrench bases of degenerate grasps met in the
tests).  It has no time limit, so ``time_limit`` is not enforced
(``max_iter`` is).  Each call builds the matrices afresh: the Python
interface has no data updates.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..program import ConicProgram, ConicSolution, Status
from . import _common as C
from ._certify import finish
from .capabilities import declare

import ecos  # noqa: E402  (the registry imports this module inside a try)

NAME = "ecos"
# no quadratic objective: the epigraph cone gives x and the duals of QPs to ~sqrt(tolerance)
INFO = declare(NAME, qp_duals_accurate=False)
STATUS_MAP: dict[int, Status] = {
    0: Status.SOLVED,
    10: Status.ALMOST_SOLVED,
    1: Status.PRIMAL_INFEASIBLE,
    11: Status.ALMOST_PRIMAL_INFEASIBLE,
    2: Status.DUAL_INFEASIBLE,
    12: Status.ALMOST_DUAL_INFEASIBLE,
    -1: Status.MAX_ITERATIONS,
    -2: Status.NUMERICAL_ERROR,
    -3: Status.OUTSIDE_CONE,
    -4: Status.INTERRUPTED,
    -7: Status.SOLVER_ERROR,   # ECOS_FATAL
}


def _options(accuracy: str, max_iter: int) -> dict[str, Any]:
    tol = INFO.tolerance(accuracy)
    inacc = min(1e3 * tol, 1e-3)
    return dict(verbose=False, feastol=tol, abstol=tol, reltol=tol, feastol_inacc=inacc,
                abstol_inacc=inacc, reltol_inacc=inacc, max_iters=int(max_iter))


def _epigraph(program: ConicProgram, G: sp.csc_matrix | None,
              h: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], sp.csc_matrix, NDArray[np.float64], int]:
    """Append the cone ``t >= x'Px`` (see module docstring): returns ``c, G, h, extra soc dim``."""
    n = program.n
    d = np.asarray(program.P_diag, dtype=float)
    nzp = np.flatnonzero(d > 0)
    k = len(nzp)
    m_g = 0 if G is None else G.shape[0]
    # rows: (t+1)/2 - ..., (t-1)/2, sqrt(d) x  written as h - G x
    rows = np.concatenate(([0, 1], 2 + np.arange(k)))
    cols = np.concatenate(([n, n], nzp))
    vals = np.concatenate(([-0.5, -0.5], -np.sqrt(d[nzp])))
    cone = sp.csc_matrix((vals, (rows, cols)), shape=(2 + k, n + 1))
    top = sp.csc_matrix((m_g, n + 1)) if G is None else sp.hstack([G, sp.csc_matrix((m_g, 1))], format="csc")
    G_ext = sp.vstack([top, cone], format="csc")
    h_ext = np.concatenate((np.zeros(0) if h is None else h, [0.5, -0.5], np.zeros(k)))
    c_ext = np.concatenate((program.q, [0.5]))
    return c_ext, G_ext, h_ext, 2 + k


def _raw(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
         time_limit: float = 1.0) -> ConicSolution:
    """One solve, statuses mapped, no certificate search."""
    t0 = time.perf_counter()
    rs = C.row_split(program)
    nz, n = rs.n_zero, program.n
    G = rs.ineq(program.A_data)
    h = program.b[nz:] if rs.n_ineq else None
    soc = [int(d) for d in rs.soc_dims]
    n_lin = rs.n_nonneg
    if program.P_diag is not None:
        c, G, h, extra = _epigraph(program, G, h)
        soc.append(extra)
        A = rs.eq(program.A_data)
        if A is not None:
            A = sp.hstack([A, sp.csc_matrix((nz, 1))], format="csc")
    else:
        c, A = program.q, rs.eq(program.A_data)
        if G is None:  # ECOS wants some G: one trivially satisfied row 0 <= 1
            G, h, n_lin = sp.csc_matrix((1, n)), np.ones(1), 1
    dims = {"l": n_lin, "q": soc, "e": 0}
    try:
        if A is None:
            res = ecos.solve(c, G, h, dims, **_options(accuracy, max_iter))
        else:
            res = ecos.solve(c, G, h, dims, A, program.b[:nz], **_options(accuracy, max_iter))
    except Exception as exc:  # ECOS raises ValueError on rank-deficient or malformed data
        return C.make_solution(program, Status.SOLVER_ERROR, None, None, t0=t0, backend=NAME,
                               raw_status=f"{type(exc).__name__}: {exc}")
    info = res["info"]
    flag = int(info["exitFlag"])
    status = STATUS_MAP.get(flag, Status.UNKNOWN)
    x = np.asarray(res["x"], dtype=float)[:n]
    y = np.asarray(res["y"], dtype=float).reshape(-1)[:nz] if nz else np.zeros(0)
    zg = np.asarray(res["z"], dtype=float).reshape(-1)[:rs.n_ineq]
    z = np.concatenate((y, zg))
    return C.make_solution(program, status, x, z, t0=t0, backend=NAME, iterations=int(info["iter"]),
                           raw_status=f"{info.get('infostring', '')} (exit flag {flag})".lstrip(),
                           info={"pcost": float(info["pcost"]), "dcost": float(info["dcost"])})


def solve(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
          time_limit: float = 1.0) -> ConicSolution:
    """Solve ``program`` with ECOS (see the module docstring).

    Parameters
    ----------
    program : ConicProgram
    accuracy : {"default", "high", "low"}
        ``feastol``, ``abstol``, ``reltol`` = 1e-8, 1e-10 or 1e-5 (the
        "inaccurate" tolerances 1000 times larger, at most 1e-3).
    max_iter : int
    time_limit : float
        Not enforced: ECOS has no time limit.

    Returns
    -------
    ConicSolution
    """
    INFO.tolerance(accuracy)  # GraspInputError naming accuracy for an unknown level
    t0 = time.perf_counter()
    sol = _raw(program, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit)
    return finish(program, sol, _raw, info=INFO, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit,
                  t0=t0, search="repair")
