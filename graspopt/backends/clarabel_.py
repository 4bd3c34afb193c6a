"""Clarabel called directly (the default backend).

One solver object is kept per sparsity pattern and accuracy; later programs
with the same pattern only update ``A``, ``b``, ``q`` (and ``P``) in place,
with presolve off as Clarabel requires for data updates, and equilibration
off so that an updated solver gives bit-for-bit the answer of a fresh one.
At ``accuracy="default"`` (and ``"low"``) iterative refinement is off and the
static regularisation is 1e-7 (see :func:`_settings`); ``"high"``, used for
retries, keeps Clarabel's defaults with tolerances 1e-10.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from .._caches import BoundedCache
from ..program import ConicProgram, ConicSolution

import clarabel  # noqa: E402  (the registry imports this module inside a try)

NAME = "clarabel"
_STATUS = {
    "Solved": "solved",
    "AlmostSolved": "almost_solved",
    "PrimalInfeasible": "primal_infeasible",
    "AlmostPrimalInfeasible": "almost_primal_infeasible",
    "DualInfeasible": "dual_infeasible",
    "AlmostDualInfeasible": "almost_dual_infeasible",
}
_TOL = {"default": 1e-8, "high": 1e-10, "low": 1e-5}
# live solvers are updated in place before each solve: one map per thread
_CACHE: BoundedCache[list[Any]] = BoundedCache("clarabel solvers", 64, per_thread=True)


def _settings(accuracy: str, max_iter: int, time_limit: float) -> clarabel.DefaultSettings:
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.presolve_enable = False
    # An updated solver keeps the equilibration of the data it was built with, so the
    # answer would depend on which program the cache saw first; graspopt's programs are
    # scaled already (unit normal-force sum, torques divided by the grasp length).
    st.equilibrate_enable = False
    tol = _TOL[accuracy]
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
    """Solve ``program`` with Clarabel (see :mod:`graspopt.program` for the form)."""
    pat, cones = program.A_pattern, program.cones
    # keyed by the identity of the (cached) pattern, which the entry keeps alive so that its id cannot
    # be reused while the entry exists, and by the cones' value
    key = (id(pat), cones, program.P_diag is not None, accuracy, max_iter, time_limit)
    t0 = time.perf_counter()
    entry = _CACHE.get(key)
    if entry is None:
        solver = clarabel.DefaultSolver(program.P(), program.q, program.A(), program.b,
                                        _cones(program.cones), _settings(accuracy, max_iter, time_limit))
        _CACHE.put(key, [solver, program.b, program.q, pat, cones])
    else:
        solver, last_b, last_q = entry[0], entry[1], entry[2]
        if program.b is last_b and program.q is last_q and program.P_diag is None:
            solver.update(A=program.A_data)   # the cached programs share b and q: skip identical updates
        else:
            upd = {"A": program.A_data}
            if program.b is not last_b:
                upd["b"] = entry[1] = program.b
            if program.q is not last_q:
                upd["q"] = entry[2] = program.q
            if program.P_diag is not None:
                upd["P"] = program.P_diag
            solver.update(**upd)
    sol = solver.solve()
    elapsed = time.perf_counter() - t0
    raw = str(sol.status)
    return ConicSolution(status=_STATUS.get(raw, raw.lower()), x=np.asarray(sol.x), z=np.asarray(sol.z),
                         s=np.asarray(sol.s), objective=float(sol.obj_val), iterations=int(sol.iterations),
                         solve_time=elapsed, backend=NAME, raw_status=raw)
