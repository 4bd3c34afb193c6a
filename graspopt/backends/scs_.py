"""SCS called directly.

SCS solves ``min 1/2 x'Px + c'x  s.t.  A x + s = b,  s in K`` with the
cones ``z`` (zero), ``l`` (nonnegative) and ``q`` (second-order) in this
order -- exactly the program's form -- and returns ``y`` with
``P x + c + A'y = 0``, ``y in K*`` (Clarabel's ``z``).  Infeasibility
certificates are Clarabel's too (``A'y = 0``, ``b'y = -1``; ``A x + s = 0``,
``c'x = -1``).

SCS is a first-order method: ``accuracy`` sets ``eps_abs = eps_rel =
eps_infeas`` to 1e-7 (default), 1e-9 (high) or 1e-4 (low); the iteration
cap is :func:`._common.first_order_iters` of ``max_iter`` and
``time_limit_secs`` is set.  SCS reports "solved (inaccurate)" whenever it
stops on a limit; that is mapped to ``"almost_solved"`` only if its
residuals are within 1000 times the tolerance (at most 1e-3), otherwise
to ``"max_iterations"`` / ``"time_limit"``.

A solver is kept per (structure, accuracy, limits) and reused through
``update(b=, c=)`` when ``A`` and ``P`` are unchanged (SCS cannot update
matrices); otherwise it is rebuilt.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._caches import BoundedCache
from ..program import ConicProgram, ConicSolution, Status
from . import _common as C
from ._certify import finish
from .capabilities import declare

import scs  # noqa: E402  (the registry imports this module inside a try)

NAME = "scs"
INFO = declare(NAME, first_order=True)
STATUS_MAP: dict[int, Status] = {
    1: Status.SOLVED,
    2: Status.ALMOST_SOLVED,
    -1: Status.DUAL_INFEASIBLE,
    -6: Status.ALMOST_DUAL_INFEASIBLE,
    -2: Status.PRIMAL_INFEASIBLE,
    -7: Status.ALMOST_PRIMAL_INFEASIBLE,
    -3: Status.INDETERMINATE,
    -4: Status.INTERRUPTED,
    -5: Status.FAILED,
}
# live solvers are updated in place before each solve: one map per thread
_CACHE: BoundedCache[dict[str, Any]] = BoundedCache("scs solvers", 32, per_thread=True)


def _settings(accuracy: str, max_iter: int, time_limit: float) -> dict[str, Any]:
    eps = INFO.tolerance(accuracy)
    return dict(verbose=False, eps_abs=eps, eps_rel=eps, eps_infeas=eps,
                max_iters=C.first_order_iters(max_iter), time_limit_secs=float(max(time_limit, 1e-3)))


def _same(a: NDArray[np.float64] | None, b: NDArray[np.float64] | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and np.array_equal(a, b)


def _scs_solver(program: ConicProgram, accuracy: str, max_iter: int, time_limit: float) -> scs.SCS:
    key = (program.structure_key, accuracy, max_iter, time_limit)
    entry = _CACHE.get(key)
    if entry is not None and _same(entry["A"], program.A_data) and _same(entry["P"], program.P_diag):
        entry["solver"].update(b=program.b, c=program.q)
        return entry["solver"]
    rs = C.row_split(program)
    data = {"A": program.A(), "b": np.asarray(program.b, dtype=float), "c": np.asarray(program.q, dtype=float)}
    if program.P_diag is not None:
        data["P"] = program.P()
    cone = {"z": rs.n_zero, "l": rs.n_nonneg, "q": [int(d) for d in rs.soc_dims]}
    solver = scs.SCS(data, cone, **_settings(accuracy, max_iter, time_limit))
    _CACHE.put(key, {"solver": solver, "A": np.array(program.A_data),
                     "P": None if program.P_diag is None else np.array(program.P_diag)})
    return solver


def _raw(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
         time_limit: float = 1.0) -> ConicSolution:
    """One solve, statuses mapped, no certificate search."""
    t0 = time.perf_counter()
    solver = _scs_solver(program, accuracy, max_iter, time_limit)
    res = solver.solve(warm_start=False)
    info = res["info"]
    val = int(info["status_val"])
    raw = str(info["status"])
    status = STATUS_MAP.get(val, Status.UNKNOWN)
    eps = INFO.tolerance(accuracy)
    if val == 2:
        inacc = min(1e3 * eps, 1e-3)
        scale = 1.0 + max(float(np.abs(program.b).max(initial=0.0)), float(np.abs(program.q).max(initial=0.0)))
        worst = max(float(info["res_pri"]), float(info["res_dual"]), float(info["gap"]))
        if not worst <= inacc * scale:
            status = Status.TIME_LIMIT if "time" in raw else Status.MAX_ITERATIONS
    x = np.asarray(res["x"], dtype=float)
    y = np.asarray(res["y"], dtype=float)
    return C.make_solution(program, status, x, y, t0=t0, backend=NAME, iterations=int(info["iter"]),
                           raw_status=raw, info={"res_pri": float(info["res_pri"]),
                                                 "res_dual": float(info["res_dual"]), "gap": float(info["gap"])})


def solve(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
          time_limit: float = 1.0) -> ConicSolution:
    """Solve ``program`` with SCS (see the module docstring).

    Parameters
    ----------
    program : ConicProgram
    accuracy : {"default", "high", "low"}
    max_iter : int
        Interior-point-style cap; SCS gets ``max(10000, 250 * max_iter)``.
    time_limit : float
        Seconds (``time_limit_secs``).

    Returns
    -------
    ConicSolution
    """
    INFO.tolerance(accuracy)  # GraspInputError naming accuracy for an unknown level
    t0 = time.perf_counter()
    sol = _raw(program, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit)
    return finish(program, sol, _raw, info=INFO, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit,
                  t0=t0, search="repair")
