"""QOCO called directly.

QOCO's form is ``min 1/2 x'Px + c'x  s.t.  A x = b,  G x <=_C h`` with
``C`` = (``l`` nonnegative rows) x (``nsoc`` second-order cones of dims
``q``): the zero rows of the program are ``A x = b`` and the other rows,
in order, ``G x <=_C h``.  Its multipliers ``(y, z)`` satisfy
``P x + c + A'y + G'z = 0``, ``z in C``, so ``z = (y, z)`` is already in
Clarabel's convention.

One solver is kept per (structure, accuracy) and reused through
``update_vector_data`` only while the matrices are unchanged: QOCO keeps the
Ruiz equilibration of its first data (it cannot be switched off), so a
matrix update would make the answer depend on the cache's history.

Two QOCO quirks are worked around (observed with qoco 0.3): after
``update_*_data`` a solve that breaks down can report
``QOCO_SOLVED_INACCURATE`` with the *previous* program's solution, so every
reported solution is checked in numpy (:func:`._common.guard`) and
rejected when it fails; and the first solve of a freshly set-up solver can
end in ``QOCO_NUMERICAL_ERROR`` where a second ``solve()`` of the same
object succeeds, so a numerical error is retried once.

QOCO has no infeasibility detection and no time limit: on anything but
success the auxiliary Farkas / ray programs of :mod:`._certify` are solved
with QOCO itself (within what is left of ``time_limit``), so infeasible
programs still come back as ``"primal_infeasible"`` with a verified
certificate.  ``time_limit`` is otherwise only enforced through
``max_iter``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from .._caches import BoundedCache
from ..program import ConicProgram, ConicSolution, Status
from . import _common as C
from ._certify import finish
from .capabilities import declare

import qoco  # noqa: E402  (the registry imports this module inside a try)

NAME = "qoco"
INFO = declare(NAME, detects_infeasibility=False)
STATUS_MAP: dict[str, Status] = {
    "QOCO_SOLVED": Status.SOLVED,
    "QOCO_SOLVED_INACCURATE": Status.ALMOST_SOLVED,
    "QOCO_MAX_ITER": Status.MAX_ITERATIONS,
    "QOCO_NUMERICAL_ERROR": Status.NUMERICAL_ERROR,
    "QOCO_UNSOLVED": Status.UNSOLVED,
}
# live solvers are updated in place before each solve: one map per thread
_CACHE: BoundedCache[dict[str, Any]] = BoundedCache("qoco solvers", 64, per_thread=True)


def _settings(accuracy: str, max_iter: int) -> dict[str, Any]:
    tol = INFO.tolerance(accuracy)
    inacc = min(1e3 * tol, 1e-3)
    return dict(verbose=0, abstol=tol, reltol=tol, abstol_inacc=inacc, reltol_inacc=inacc,
                max_iters=int(max_iter))


def _setup(program: ConicProgram, rs: C.RowSplit, accuracy: str, max_iter: int) -> qoco.QOCO:
    solver = qoco.QOCO()
    nz = rs.n_zero
    soc = np.asarray(rs.soc_dims, dtype=np.int32)
    solver.setup(program.n, rs.n_ineq, nz, program.P() if program.P_diag is not None else None,
                 program.q, rs.eq(program.A_data), program.b[:nz] if nz else None,
                 rs.ineq(program.A_data), program.b[nz:] if rs.n_ineq else None,
                 rs.n_nonneg, len(soc), soc if len(soc) else None, **_settings(accuracy, max_iter))
    return solver


def _raw(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
         time_limit: float = 1.0) -> ConicSolution:
    """One QOCO solve, statuses mapped but no certificate search."""
    t0 = time.perf_counter()
    rs = C.row_split(program)
    key = (program.structure_key, accuracy)
    entry = _CACHE.get(key)
    if entry is not None and not np.array_equal(entry["A"], program.A_data):
        # QOCO keeps the Ruiz equilibration of the data it was set up with (and cannot turn it
        # off), so an updated solver would answer differently from a fresh one: rebuild instead
        # whenever the matrix changes, keep the solver for vector-only updates.
        entry = None
    if entry is not None:
        solver = entry["solver"]
        nz = rs.n_zero
        try:
            solver.update_vector_data(c=program.q, b=program.b[:nz] if nz else None,
                                      h=program.b[nz:] if rs.n_ineq else None)
            solver.update_matrix_data(P=program.P_diag, A=program.A_data[rs.eq_sel] if nz else None,
                                      G=program.A_data[~rs.eq_sel] if rs.n_ineq else None)
            if entry["max_iter"] != max_iter:
                solver.update_settings(max_iters=int(max_iter))
                entry["max_iter"] = max_iter
        except ValueError:  # a size mismatch (e.g. structural zeros dropped at setup): rebuild
            entry = None
    if entry is None:
        entry = {"solver": _setup(program, rs, accuracy, max_iter), "max_iter": max_iter,
                 "A": program.A_data.copy()}
        _CACHE.put(key, entry)
    solver = entry["solver"]
    iters = 0
    for attempt in range(2):
        res = solver.solve()
        iters += int(res.iters)
        raw = str(res.status)
        status = STATUS_MAP.get(raw, Status.UNKNOWN)
        x = np.array(res.x, dtype=float)
        z = np.concatenate((np.array(res.y, dtype=float).reshape(-1)[:rs.n_zero],
                            np.array(res.z, dtype=float).reshape(-1)[:rs.n_ineq]))
        info = {"pres": float(res.pres), "dres": float(res.dres), "gap": float(res.gap), "attempts": attempt + 1}
        # After update_*_data, a solve that breaks down can come back as
        # QOCO_SOLVED_INACCURATE with the previous program's solution: check it.
        status, note = C.guard(program, status, x, z, accuracy, info)
        raw += note
        # The first solve of a QOCO object can end in QOCO_NUMERICAL_ERROR on a
        # program that a second solve of the same object solves: retry once.
        if status != Status.NUMERICAL_ERROR:
            break
    if status == Status.NUMERICAL_ERROR:
        _CACHE.pop(key)
    return C.make_solution(program, status, x, z, t0=t0, backend=NAME, iterations=iters,
                           raw_status=raw, info=info)


def solve(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
          time_limit: float = 1.0) -> ConicSolution:
    """Solve ``program`` with QOCO (see the module docstring).

    Parameters
    ----------
    program : ConicProgram
    accuracy : {"default", "high", "low"}
        Absolute and relative tolerances 1e-8, 1e-10 or 1e-5.
    max_iter : int
        Iteration cap of every QOCO call.
    time_limit : float
        Seconds; QOCO itself has no time limit, so this only bounds the
        auxiliary certificate searches.

    Returns
    -------
    ConicSolution
    """
    INFO.tolerance(accuracy)  # GraspInputError naming accuracy for an unknown level
    t0 = time.perf_counter()
    sol = _raw(program, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit)
    return finish(program, sol, _raw, info=INFO, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit,
                  t0=t0, search="always")
