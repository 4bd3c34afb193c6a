"""Clarabel called directly (the default backend).

One solver object is kept per structure (:attr:`~graspopt.program.ConicProgram.structure_key`)
and settings, per thread; later programs with the same structure update ``A``, ``b``, ``q``
(and ``P``) in place, with presolve off as Clarabel requires for data updates, and
equilibration off so that an updated solver gives bit-for-bit the answer of a fresh one.
``A`` (and ``P``) are always passed; ``b`` and ``q`` only when their bytes differ from the
numbers the solver holds (comparing the bytes costs a small fraction of an update, and many
programs of one structure share ``b`` and ``q``), so the answer never depends on which
program the cached solver saw before.  At ``accuracy="default"`` (and ``"low"``) iterative refinement
is off and the static regularisation is 1e-7 (see :func:`_settings`); ``"high"``, used for
retries, keeps Clarabel's defaults with tolerances 1e-10.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._caches import BoundedCache
from ..program import ConicProgram, ConicSolution, Status
from .capabilities import declare

import clarabel  # noqa: E402  (the registry imports this module inside a try)

NAME = "clarabel"
INFO = declare(NAME)
STATUS_MAP: dict[str, Status] = {
    "Solved": Status.SOLVED,
    "AlmostSolved": Status.ALMOST_SOLVED,
    "PrimalInfeasible": Status.PRIMAL_INFEASIBLE,
    "AlmostPrimalInfeasible": Status.ALMOST_PRIMAL_INFEASIBLE,
    "DualInfeasible": Status.DUAL_INFEASIBLE,
    "AlmostDualInfeasible": Status.ALMOST_DUAL_INFEASIBLE,
    "MaxIterations": Status.MAX_ITERATIONS,
    "MaxTime": Status.TIME_LIMIT,
    "NumericalError": Status.NUMERICAL_ERROR,
    "InsufficientProgress": Status.INSUFFICIENT_PROGRESS,
    "CallbackTerminated": Status.INTERRUPTED,
    "Unsolved": Status.UNSOLVED,
}


@dataclass(slots=True)
class _Live:
    """A cached solver and the bytes of the ``b`` and ``q`` it holds (only its own thread touches it)."""

    solver: Any
    b: bytes
    q: bytes


# live solvers are updated in place before each solve: one map per thread
_CACHE: BoundedCache[_Live] = BoundedCache("clarabel solvers", 64, per_thread=True)


def _settings(accuracy: str, max_iter: int, time_limit: float) -> clarabel.DefaultSettings:
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.presolve_enable = False
    # An updated solver keeps the equilibration of the data it was built with, so the
    # answer would depend on which program the cache saw first; graspopt's programs are
    # scaled already (unit normal-force sum, torques divided by the grasp length).
    st.equilibrate_enable = False
    tol = INFO.tolerance(accuracy)
    st.tol_gap_abs = tol
    st.tol_gap_rel = tol
    st.tol_feas = tol
    st.tol_infeas_abs = tol
    st.tol_infeas_rel = tol
    st.tol_ktratio = min(1e-6, tol * 100)
    if accuracy != "high":
        # Iterative refinement costs about a third of a small solve; with it off, a static
        # regularisation of 1e-7 (default 1e-8) keeps the KKT factorisation stable.  On the
        # sampled suite this gives the same margins to 1e-7 as the default settings, and no
        # numerical errors.  The high-accuracy retry keeps Clarabel's defaults.
        st.iterative_refinement_enable = False
        st.static_regularization_constant = 1e-7
    st.max_iter = max_iter
    st.time_limit = time_limit
    return st


def _cones(cones: tuple[tuple[str, int], ...]) -> list[Any]:
    out = []
    for kind, dim in cones:
        if kind == "zero":
            out.append(clarabel.ZeroConeT(dim))
        elif kind == "nonneg":
            out.append(clarabel.NonnegativeConeT(dim))
        else:
            out.append(clarabel.SecondOrderConeT(dim))
    return out


def solve(program: ConicProgram, *, accuracy: str = "default", max_iter: int = 200,
          time_limit: float = 1.0) -> ConicSolution:
    """Solve ``program`` with Clarabel (see :mod:`graspopt.program` for the form).

    Parameters
    ----------
    program : ConicProgram
    accuracy : {"default", "high", "low"}
        Gap, feasibility and infeasibility tolerances 1e-8, 1e-10 or 1e-5.
    max_iter : int
    time_limit : float
        Seconds.

    Returns
    -------
    ConicSolution
    """
    if accuracy.__class__ is not str or accuracy not in INFO.tolerances:  # (the hot path: no call when valid)
        INFO.tolerance(accuracy)  # GraspInputError naming accuracy
    # the structure key, flat: pattern (hashes by value), cones, whether P is there; and the settings
    key = (program.A_pattern, program.cones, program.P_diag is not None, accuracy, max_iter, time_limit)
    t0 = time.perf_counter()
    live: _Live | None = _CACHE.get(key)
    if live is None:
        solver = clarabel.DefaultSolver(program.P(), program.q, program.A(), program.b,
                                        _cones(program.cones), _settings(accuracy, max_iter, time_limit))
        _CACHE.put(key, _Live(solver, program.b.tobytes(), program.q.tobytes()))
    else:
        solver = live.solver
        upd: dict[str, Any] = {"A": program.A_data}
        b, q = program.b.tobytes(), program.q.tobytes()
        if b != live.b:
            upd["b"], live.b = program.b, b
        if q != live.q:
            upd["q"], live.q = program.q, q
        if program.P_diag is not None:
            upd["P"] = program.P_diag
        solver.update(**upd)
    sol = solver.solve()
    elapsed = time.perf_counter() - t0
    raw = str(sol.status)
    return ConicSolution(status=STATUS_MAP.get(raw, Status.UNKNOWN), x=np.asarray(sol.x), z=np.asarray(sol.z),
                         s=np.asarray(sol.s), objective=float(sol.obj_val), iterations=int(sol.iterations),
                         solve_time=elapsed, backend=NAME, raw_status=raw)
