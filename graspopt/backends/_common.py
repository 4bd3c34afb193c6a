"""Helpers shared by the non-Clarabel backends.

* iteration caps for first-order and active-set methods (the tolerance tables
  are in :mod:`.capabilities`);
* :class:`RowSplit`: the zero rows of ``A`` (equalities) apart from the rest
  (``G x <=_K h``), as CSC matrices whose data are fixed slices of
  ``program.A_data`` so that solvers with in-place updates can be fed the
  new numbers without rebuilding;
* certificate checks in numpy (:func:`farkas_violation`, :func:`ray_violation`)
  (the certificate search with auxiliary programs is in :mod:`._certify`);
* :func:`make_solution`, which fills ``s``, ``objective`` and the timing the
  same way for every backend, and :func:`guard`, a coarse numpy KKT check
  (:meth:`~graspopt.program.ConicProgram.residuals`) for solvers that are
  known to report bogus "solved" answers;
* :func:`matvec` / :func:`rmatvec`: ``A x`` and ``A'z`` from the cached
  row/column indices (cheaper than building a scipy matrix per call).

Certificates follow Clarabel's conventions (see :mod:`graspopt.program`):
a primal infeasibility certificate ``z`` has ``A'z = 0``, ``b'z < 0``,
``z in K*``; a dual infeasibility certificate (an improving ray) ``x`` has
``P x = 0``, ``-A x in K``, ``q'x < 0``.
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass
from typing import Any, Iterator, Optional

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from .. import certificates as _certs
from .._caches import BoundedCache
from ..program import DUAL_INFEASIBLE_LIKE, PRIMAL_INFEASIBLE_LIKE, ConicProgram, ConicSolution, Status
from ..program import SOLVED_LIKE as SOLVED_LIKE

#: relative KKT violation (:func:`kkt_violation`) above which a reported solution is rejected as
#: bogus (stale, or a divergent iterate on an unbounded program reported as optimal)
GUARD_TOL = {"default": 1e-3, "high": 1e-5, "low": 1e-2}

PRIMAL_INF = PRIMAL_INFEASIBLE_LIKE
DUAL_INF = DUAL_INFEASIBLE_LIKE


def first_order_iters(max_iter: int) -> int:
    """Iteration cap for first-order methods (SCS, OSQP) given the interior-point cap."""
    return int(max(10_000, 250 * max_iter))


def active_set_iters(max_iter: int) -> int:
    """Iteration cap for simplex / active-set methods given the interior-point cap."""
    return int(max(1_000, 50 * max_iter))


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Redirect file descriptor 1 to ``/dev/null`` (for banners printed from C code)."""
    try:
        fd = os.dup(1)
    except OSError:  # no usable stdout
        yield
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(fd, 1)
        os.close(fd)


# ---------------------------------------------------------------- row split

@dataclass(frozen=True, eq=False)
class RowSplit:
    """Zero rows of ``A`` versus the others, as fixed slices of ``A_data``.

    Attributes
    ----------
    n_zero, n_nonneg : int
        Number of zero and nonnegative rows.
    soc_dims : tuple of int
    rows, cols : ndarray
        Row and column of every entry of ``A_data`` (for :func:`matvec`).
    soc_groups : tuple of (int, ndarray)
        Soc blocks grouped by dimension ``d``: the row indices, shape (blocks, d).
    eq_sel : ndarray of bool
        Which entries of ``A_data`` (CSC order) lie in zero rows.  The CSC
        order of the row subsets is the order of the entries in ``A_data``,
        so ``A_data[eq_sel]`` and ``A_data[~eq_sel]`` are the data arrays of
        :meth:`eq` and :meth:`ineq`.
    """

    n: int
    n_rows: int
    n_zero: int
    n_nonneg: int
    soc_dims: tuple[int, ...]
    eq_sel: NDArray[np.bool_]
    eq_indptr: NDArray[np.int64]
    eq_indices: NDArray[np.int64]
    in_indptr: NDArray[np.int64]
    in_indices: NDArray[np.int64]
    rows: NDArray[np.int64]
    cols: NDArray[np.int64]
    soc_groups: tuple[tuple[int, NDArray[np.int64]], ...]

    @property
    def n_ineq(self) -> int:
        return self.n_rows - self.n_zero

    def eq(self, data: NDArray[np.float64]) -> Optional[sp.csc_matrix]:
        """``A`` restricted to the zero rows (``None`` when there are none)."""
        if self.n_zero == 0:
            return None
        return sp.csc_matrix((data[self.eq_sel], self.eq_indices, self.eq_indptr), shape=(self.n_zero, self.n))

    def ineq(self, data: NDArray[np.float64]) -> Optional[sp.csc_matrix]:
        """``A`` restricted to the nonneg and soc rows (row indices shifted to start at 0)."""
        if self.n_ineq == 0:
            return None
        return sp.csc_matrix((data[~self.eq_sel], self.in_indices, self.in_indptr), shape=(self.n_ineq, self.n))


_SPLITS: BoundedCache[RowSplit] = BoundedCache("row splits", 1024)


def row_split(program: ConicProgram) -> RowSplit:
    """The cached :class:`RowSplit` of ``program``'s structure."""
    key = (program.A_pattern.key, program.cones)
    rs: RowSplit | None = _SPLITS.get(key)
    if rs is not None:
        return rs
    parts = program.split()
    nz = parts["zero"].stop
    pat = program.A_pattern
    n = program.n
    cols = np.repeat(np.arange(n), np.diff(pat.indptr))
    sel = pat.indices < nz

    def indptr(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
        counts = np.bincount(cols[mask], minlength=n)
        return np.concatenate(([0], np.cumsum(counts))).astype(np.int64)

    dims = np.asarray(parts["soc_dims"], dtype=np.int64)
    starts = parts["soc"].start + np.concatenate(([0], np.cumsum(dims)[:-1])) if dims.size else dims
    groups = tuple((int(d), starts[dims == d][:, None] + np.arange(d)) for d in np.unique(dims))
    rs = RowSplit(n=n, n_rows=program.n_rows, n_zero=nz, n_nonneg=parts["nonneg"].stop - nz,
                  soc_dims=tuple(int(d) for d in dims), eq_sel=sel,
                  eq_indptr=indptr(sel), eq_indices=pat.indices[sel].astype(np.int64),
                  in_indptr=indptr(~sel), in_indices=(pat.indices[~sel] - nz).astype(np.int64),
                  rows=pat.indices.astype(np.int64), cols=cols.astype(np.int64), soc_groups=groups)
    return _SPLITS.put(key, rs)


def has_soc(program: ConicProgram) -> bool:
    """Whether ``program`` has second-order cone rows."""
    return any(kind == "soc" for kind, _ in program.cones)


def matvec(program: ConicProgram, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``A @ x`` (see :meth:`ConicProgram.matvec`)."""
    return program.matvec(x)


def rmatvec(program: ConicProgram, z: NDArray[np.float64]) -> NDArray[np.float64]:
    """``A' @ z`` (see :meth:`ConicProgram.rmatvec`)."""
    return program.rmatvec(z)


# ---------------------------------------------------------------- solutions

def objective(program: ConicProgram, x: NDArray[np.float64]) -> float:
    """``1/2 x'Px + q'x``."""
    val = float(program.q @ x)
    if program.P_diag is not None:
        val += 0.5 * float(program.P_diag @ (x * x))
    return val


def make_solution(program: ConicProgram, status: Status, x: ArrayLike | None, z: ArrayLike | None, *, t0: float,
                  backend: str, iterations: int = 0, raw_status: str = "",
                  info: Optional[dict[str, Any]] = None) -> ConicSolution:
    """A :class:`ConicSolution` with ``s``, ``objective`` and ``solve_time`` filled in uniformly.

    ``x`` and ``z`` may be ``None`` (filled with NaN).  ``s = b - A x`` except
    for a dual infeasibility ray (``s = -A x``) and a primal infeasibility
    certificate (``s`` NaN).  ``objective`` is ``1/2 x'Px + q'x`` for solved
    statuses, else NaN (as Clarabel reports it).
    """
    n, m = program.n, program.n_rows
    x = np.full(n, np.nan) if x is None else np.asarray(x, dtype=float).reshape(n)
    z = np.full(m, np.nan) if z is None else np.asarray(z, dtype=float).reshape(m)
    if status in PRIMAL_INF:
        s = np.full(m, np.nan)
        obj = np.nan
    elif status in DUAL_INF:
        s = -matvec(program, x)
        obj = np.nan
    else:
        s = program.b - matvec(program, x) if np.isfinite(x).all() else np.full(m, np.nan)
        obj = objective(program, x) if status in SOLVED_LIKE else np.nan
    return ConicSolution(status=status, x=x, z=z, s=s, objective=float(obj), iterations=int(iterations),
                         solve_time=time.perf_counter() - t0, backend=backend, raw_status=raw_status,
                         info=dict(info or {}))


def unsupported(program: ConicProgram, backend: str, reason: str, t0: float) -> ConicSolution:
    """The ``"unsupported"`` answer of an LP/QP backend given a program it cannot take."""
    return make_solution(program, Status.UNSUPPORTED, None, None, t0=t0, backend=backend, raw_status=reason)


# ---------------------------------------------------------------- cones

def cone_violation(program: ConicProgram, v: NDArray[np.float64], *, dual: bool) -> float:
    """How far ``v`` is outside ``K*`` (``dual=True``) or ``K`` (see :func:`graspopt.certificates.cone_violation`)."""
    return _certs.cone_violation(v, program.cones, dual=dual)


def farkas_violation(program: ConicProgram, z: NDArray[np.float64]) -> float:
    """Scale-free violation of ``z`` as a primal infeasibility certificate
    (:func:`graspopt.certificates.farkas_violation` with ``scale_free=True``)."""
    return _certs.farkas_violation(program, z, scale_free=True)


def ray_violation(program: ConicProgram, x: NDArray[np.float64]) -> float:
    """Scale-free violation of ``x`` as a dual infeasibility certificate (inf if ``q'x >= 0``).

    With ``x`` scaled so that ``q'x = -1``: ``max(||P x||_inf, dist_inf(-A x, K))``
    relative to ``max(1, ||A||_max, ||P||_max)``.
    """
    x = np.asarray(x, dtype=float)
    if x.shape != (program.n,) or not np.isfinite(x).all():
        return np.inf
    qx = float(program.q @ x)
    if not qx < 0:
        return np.inf
    x = x / -qx
    scale = max(1.0, float(np.abs(program.A_data).max(initial=0.0)))
    res = 0.0
    if program.P_diag is not None:
        scale = max(scale, float(np.abs(program.P_diag).max(initial=0.0)))
        res = float(np.abs(program.P_diag * x).max(initial=0.0))
    return max(res, cone_violation(program, -matvec(program, x), dual=False)) / scale


def kkt_violation(program: ConicProgram, x: NDArray[np.float64], z: NDArray[np.float64]) -> tuple[float, float]:
    """Relative primal and dual violations of a claimed solution ``(x, z)``.

    :attr:`~graspopt.program.Residuals.relative_primal` (``dist_inf(b - A x, K) / (1 + ||b||_inf)``) and
    :attr:`~graspopt.program.Residuals.relative_dual` (``max(||P x + q + A'z||_inf / (1 + ||q||_inf),
    dist_inf(z, K*) / (1 + ||z||_inf))``).  Both are ``inf`` for non-finite input.
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    if not (np.isfinite(x).all() and np.isfinite(z).all()):
        return np.inf, np.inf
    r = program.residuals(x, z)
    return r.relative_primal, r.relative_dual


def guard(program: ConicProgram, status: Status, x: NDArray[np.float64], z: NDArray[np.float64], accuracy: str,
          info: dict[str, Any]) -> tuple[Status, str]:
    """Reject a solved-like answer whose :func:`kkt_violation` exceeds :data:`GUARD_TOL`.

    Returns ``(status, note)``: ``("numerical_error", " (rejected: ...)")``
    for a rejected answer, else ``(status, "")``.  Records the violations
    in ``info``.
    """
    if status not in SOLVED_LIKE:
        return status, ""
    pv, dv = kkt_violation(program, x, z)
    info.update(primal_violation=pv, dual_violation=dv)
    if max(pv, dv) > GUARD_TOL[accuracy]:
        return Status.NUMERICAL_ERROR, f" (rejected: KKT violation {max(pv, dv):.1e} in the numpy check)"
    return status, ""


def normalise_farkas(program: ConicProgram, z: NDArray[np.float64]) -> NDArray[np.float64]:
    """Flip the sign of a candidate certificate whose sign convention is unknown so that ``b'z <= 0``."""
    z = np.asarray(z, dtype=float)
    return -z if float(program.b @ z) > 0 else z
