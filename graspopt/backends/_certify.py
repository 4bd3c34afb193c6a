"""Certificates for solvers that do not give verified ones: the auxiliary programs and :func:`finish`.

For a program ``min 1/2 x'Px + q'x, A x + s = b, s in K``, :func:`farkas_program` has optimum
-1 iff the program is primal infeasible (its solution a Farkas certificate) and
:func:`ray_program` optimum -1 iff it is dual infeasible (its solution an improving ray); both
use only the cones of the program (an LP stays an LP), so the backend's own solver solves them.
:func:`finish` checks a reported certificate in numpy and runs these searches where needed.
Conventions as in :mod:`._common`.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, Callable

import numpy as np

from ..program import ConicProgram, ConicSolution, Status, build_program
from ._common import (DUAL_INF, PRIMAL_INF, SOLVED_LIKE, farkas_violation, make_solution, normalise_farkas,
                      ray_violation, row_split)
from .capabilities import BackendInfo


def farkas_program(program: ConicProgram) -> ConicProgram:
    """``min b'z  s.t.  A'z = 0,  b'z >= -1,  z in K*``: optimum -1 iff ``program`` is primal infeasible.

    Variables are ``z`` (one per row of ``program``); zero-cone rows give free
    components.  Uses only the cones of ``program`` (an LP stays an LP).
    """
    rs = row_split(program)
    pat = program.A_pattern
    n, m, nz = program.n, program.n_rows, rs.n_zero
    a_cols = np.repeat(np.arange(n), np.diff(pat.indptr))
    k = m - nz
    rows = np.concatenate((a_cols, np.full(m, n), n + 1 + np.arange(k)))
    cols = np.concatenate((pat.indices, np.arange(m), nz + np.arange(k)))
    vals = np.concatenate((program.A_data, -program.b, -np.ones(k)))
    b = np.zeros(n + 1 + k)
    b[n] = 1.0
    cones = (("zero", n), ("nonneg", 1 + rs.n_nonneg)) + tuple(("soc", d) for d in rs.soc_dims)
    return build_program(("farkas", pat.key, program.cones), rows.astype(np.int64), cols.astype(np.int64), vals,
                         (n + 1 + k, m), b, program.b.astype(float), cones, name=f"Farkas program of {program.name}")


def ray_program(program: ConicProgram) -> ConicProgram:
    """``min q'x  s.t.  A x + s = 0, s in K,  P x = 0,  q'x >= -1``: optimum -1 iff dual infeasible."""
    rs = row_split(program)
    pat = program.A_pattern
    n, nz = program.n, rs.n_zero
    pmask = np.zeros(n, dtype=bool) if program.P_diag is None else np.asarray(program.P_diag) != 0
    pidx = np.flatnonzero(pmask)
    npz = len(pidx)
    a_cols = np.repeat(np.arange(n), np.diff(pat.indptr))
    a_rows = np.where(pat.indices < nz, pat.indices, pat.indices + npz + 1)
    q_row = nz + npz
    rows = np.concatenate((a_rows, nz + np.arange(npz), np.full(n, q_row)))
    cols = np.concatenate((a_cols, pidx, np.arange(n)))
    vals = np.concatenate((program.A_data, np.ones(npz), -program.q))
    n_rows = program.n_rows + npz + 1
    b = np.zeros(n_rows)
    b[q_row] = 1.0
    cones = ((("zero", nz + npz),) if nz + npz else ()) + (("nonneg", 1 + rs.n_nonneg),) \
        + tuple(("soc", d) for d in rs.soc_dims)
    return build_program(("ray", pat.key, program.cones, pmask.tobytes()), rows.astype(np.int64),
                         cols.astype(np.int64), vals, (n_rows, n), b, program.q.astype(float), cones,
                         name=f"ray program of {program.name}")


RawSolve = Callable[..., ConicSolution]


def _remaining(t0: float, time_limit: float) -> float:
    return time_limit - (time.perf_counter() - t0)


def finish(program: ConicProgram, sol: ConicSolution, raw: RawSolve, *, info: BackendInfo, accuracy: str,
           max_iter: int, time_limit: float, t0: float, search: str) -> ConicSolution:
    """Check the certificate in ``sol`` and, depending on ``search``, look for one.

    Parameters
    ----------
    info : BackendInfo
        The backend's declaration: ``certificate_tolerances[accuracy]`` is the accepted violation.
    search : {"never", "repair", "always"}
        ``"repair"``: a reported infeasibility whose certificate fails
        :func:`farkas_violation` / :func:`ray_violation` (or came without
        one) is re-examined by solving :func:`farkas_program` and
        :func:`ray_program` with ``raw``; if neither yields a verified
        certificate the status becomes ``"unverified_<status>"``.
        ``"always"`` (solvers without infeasibility detection): also any
        status other than solved triggers both auxiliary solves.  All within
        what is left of ``time_limit``.

    Returns
    -------
    ConicSolution
        ``sol`` or a certified replacement (iterations summed,
        ``info["certificate"]`` saying where the certificate came from).
    """
    tol = info.certificate_tolerances[accuracy]
    if sol.status in SOLVED_LIKE or sol.status == Status.UNSUPPORTED:
        return sol
    notes = dict(sol.info)
    if sol.status in PRIMAL_INF or sol.status in DUAL_INF:
        primal = sol.status in PRIMAL_INF
        z = normalise_farkas(program, sol.z) if primal and np.isfinite(sol.z).all() else sol.z
        v = farkas_violation(program, z) if primal else ray_violation(program, sol.x)
        notes["certificate_violation"] = v
        if v <= tol or search == "never":
            notes["certificate"] = "solver" if v <= tol else "unchecked"
            return replace(sol, z=z, info=notes)
    elif search != "always":
        return sol
    found = _auxiliary_certificate(program, sol, raw, accuracy=accuracy, max_iter=max_iter, time_limit=time_limit,
                                   t0=t0, tol=tol, notes=notes)
    if isinstance(found, ConicSolution):
        return found
    if sol.status in PRIMAL_INF + DUAL_INF:
        # the solver claimed infeasibility but no certificate could be verified
        notes["certificate"] = "unverified"
        unverified = Status.UNVERIFIED_PRIMAL_INFEASIBLE if sol.status in PRIMAL_INF \
            else Status.UNVERIFIED_DUAL_INFEASIBLE
        return replace(sol, status=unverified, iterations=found, info=notes, solve_time=time.perf_counter() - t0)
    return replace(sol, iterations=found, solve_time=time.perf_counter() - t0, info=notes)


def _auxiliary_certificate(program: ConicProgram, sol: ConicSolution, raw: RawSolve, *, accuracy: str,
                           max_iter: int, time_limit: float, t0: float, tol: float,
                           notes: dict[str, Any]) -> ConicSolution | int:
    """Solve :func:`farkas_program`, then :func:`ray_program`, with ``raw`` until one gives a verified certificate.

    Returns the certified solution (``notes`` updated and attached), or the iterations summed so far.
    """
    iters = sol.iterations
    for kind in ("farkas", "ray"):
        left = _remaining(t0, time_limit)
        if left <= 0:
            break
        aux = farkas_program(program) if kind == "farkas" else ray_program(program)
        a = raw(aux, accuracy=accuracy, max_iter=max_iter, time_limit=left)
        iters += a.iterations
        if a.status not in SOLVED_LIKE or not a.objective < -0.5:
            continue
        if kind == "farkas":
            v = farkas_violation(program, a.x)
            if v <= tol:
                notes.update(certificate="auxiliary Farkas program", certificate_violation=v)
                z = a.x / -float(program.b @ a.x)
                return make_solution(program, Status.PRIMAL_INFEASIBLE, None, z, t0=t0, backend=sol.backend,
                                     iterations=iters, raw_status=sol.raw_status, info=notes)
        else:
            v = ray_violation(program, a.x)
            if v <= tol:
                notes.update(certificate="auxiliary ray program", certificate_violation=v)
                x = a.x / -float(program.q @ a.x)
                return make_solution(program, Status.DUAL_INFEASIBLE, x, None, t0=t0, backend=sol.backend,
                                     iterations=iters, raw_status=sol.raw_status, info=notes)
    return iters
