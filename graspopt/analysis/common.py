"""Status handling, retries and numpy checks shared by all analyses.

This is the one place that decides what to do with a solver status:
every analysis passes a ``check`` that turns a :class:`ConicSolution` into
a verified result or raises :class:`CheckFailed`.  The attempts are: the
requested backend at default accuracy, the same at high accuracy, then a
different exact backend at high accuracy; after that :class:`SolverError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, TypeVar

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgesdd as _dgesdd

from .. import backends
from ..cones import ConeSpec, Layout, dual_margins, parse_cones
from ..errors import GraspInputError, SolverError
from .._numbers import as_float
from ..grasp import Grasp
from ..program import ConicProgram, ConicSolution

T = TypeVar("T")

SVD_RANK_RTOL = 1e-9


class CheckFailed(Exception):
    """A solution did not pass its numpy check (the caller retries)."""


def default_tol(backend: str) -> float:
    """Margin tolerance below which a grasp counts as on the boundary."""
    return 1e-4 if backends.info(backend).first_order else 1e-6


_BACKEND_NAMES: dict[str | None, str] = {}


def resolve(grasp: Grasp, backend: str | None, cones: ConeSpec,
            tol: float | None) -> tuple[str, tuple[str, int], float]:
    """Validate the common keyword arguments once."""
    if not isinstance(grasp, Grasp):
        raise GraspInputError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    spec = parse_cones(cones)
    name = _BACKEND_NAMES.get(backend)
    if name is None:
        name, _ = backends.get(backend)
        _BACKEND_NAMES[backend] = name
    if spec[0] == "exact" and not backends.supports_soc(name):
        raise GraspInputError(f"backend: {name!r} is an LP/QP solver and cannot take exact friction cones; "
                              "use cones=('inner', k) or ('outer', k), or a conic backend")
    if tol is None:
        tol = default_tol(name)
    else:
        tol = as_float(tol, "tol")
        if not (np.isfinite(tol) and tol > 0):
            raise GraspInputError(f"tol: must be a positive finite number, got {tol}")
    return name, spec, float(tol)


def _fallback(name: str, exact: bool) -> str | None:
    for alt in (("clarabel", "ecos", "qoco") if exact else ("clarabel", "highs")):
        if alt != name:
            try:
                backends.get(alt)
                return alt
            except GraspInputError:
                continue
    return None


@dataclass
class Attempts:
    """Counters for one analysis call."""

    solves: int = 0
    solve_time: float = 0.0
    iterations: int = 0
    backend: str = ""
    status: str = ""


def solve_checked(program: ConicProgram, backend: str, check: Callable[[ConicSolution], T],
                  stats: Attempts, *, exact: bool = True, max_iter: int = 200, time_limit: float = 1.0,
                  retry: Callable[[], tuple[ConicProgram, Callable[[ConicSolution], T]]] | None = None) -> T:
    """Solve with retries until ``check`` accepts the solution (see module docstring).

    ``retry``, when given, builds an equivalent but more robust program (and
    its check) used for the high-accuracy attempts after the first fails.
    """
    plan = [(backend, "default"), (backend, "high"), (backend, "high")]   # the third: a fallback, below
    reasons = []
    for i, (name, accuracy) in enumerate(plan):
        if i == 2:
            alt = _fallback(backend, exact)
            if alt is None:
                break
            name = alt
        if i == 1 and retry is not None:
            program, check = retry()
        sol = backends.solve(program, name, accuracy=accuracy, max_iter=max_iter if accuracy == "default"
                             else 2 * max_iter, time_limit=time_limit)
        stats.solves += 1
        stats.solve_time += sol.solve_time
        stats.iterations += sol.iterations
        stats.backend, stats.status = name, sol.status
        try:
            return check(sol)
        except CheckFailed as exc:
            reasons.append(f"{name}/{accuracy} ({program.name}): {sol.status}: {exc}")
    raise SolverError("no verified answer after retries: " + "; ".join(reasons), status=stats.status,
                      backend=stats.backend, problem=program.name)


class RankInfo:
    """Singular value decomposition and numerical rank of the wrench basis ``W`` (D, n).

    Attributes
    ----------
    rank : int
    S : ndarray (D,)
        Singular values, descending (zero-padded to D).
    U : ndarray (D, D)
    Vt : ndarray (n, n)
        Full singular vectors: ``W = U[:, :r] diag(S[:r]) Vt[:r]``.
    kernel : ndarray (n, n - rank)
        Orthonormal basis of ``ker W`` (the internal forces).
    null_vector : ndarray (D,) or None
        A unit left null vector when ``rank < D``.
    """

    __slots__ = ("basis", "rank", "S", "U", "Vt", "kernel")
    basis: NDArray[np.float64]
    rank: int
    S: NDArray[np.float64]
    U: NDArray[np.float64]
    Vt: NDArray[np.float64]
    kernel: NDArray[np.float64]

    def __init__(self, basis: NDArray[np.float64], rank: int | None = None) -> None:
        """SVD of ``basis``; ``rank`` imposes a rank known from an equivalent matrix (a column scaling)."""
        d, n = basis.shape
        U, sv, Vt, info = _dgesdd(basis)   # LAPACK directly: a third of np.linalg.svd's time here
        if info != 0:
            U, sv, Vt = np.linalg.svd(basis)
        S = np.zeros(d)
        S[:len(sv)] = sv
        self.basis, self.S, self.U, self.Vt = basis, S, U, Vt
        self.rank = int((S > SVD_RANK_RTOL * max(S[0], 1e-300)).sum()) if rank is None else rank
        self.kernel = Vt[self.rank:].T

    @property
    def null_vector(self) -> NDArray[np.float64] | None:
        return self.U[:, -1].copy() if self.rank < len(self.S) else None

    @property
    def row_basis(self) -> NDArray[np.float64]:
        """Orthonormal basis of the row space of ``W``, as rows (rank, n)."""
        return self.Vt[:self.rank]

    def row_coordinates(self, g: NDArray[np.float64]) -> NDArray[np.float64]:
        """Coordinates of ``g``'s row-space part (``row_basis @ g``); ``coords @ row_basis`` is that part."""
        return self.Vt[:self.rank] @ g

    def transpose_solve(self, g: NDArray[np.float64], coords: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Least-norm ``c`` minimising ``||W' c - g||`` (exact when ``g`` is orthogonal to ``ker W``).

        ``coords`` may pass ``row_coordinates(g)`` when already computed.
        """
        k = self.rank
        if coords is None:
            coords = self.Vt[:k] @ g
        return self.U[:, :k] @ (coords / self.S[:k])


def rank_info(layout: Layout) -> RankInfo:
    """Numerical rank of the wrench basis (see :class:`RankInfo`; cached on the layout)."""
    ri = layout.rank_info
    if ri is None:
        ri = layout.rank_info = RankInfo(layout.basis)
    return ri


def project_kernel(ri: RankInfo, layout: Layout, x: NDArray[np.float64],
                   target: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Least-norm correction of ``x`` so that ``W x = target`` (default 0) to machine precision.

    ``x`` may be one force vector (n,) or several as columns (n, q) with ``target`` (D, q).
    """
    r = layout.basis @ x - (0.0 if target is None else target)
    k = ri.rank
    S = ri.S[:k].reshape((k,) + (1,) * (r.ndim - 1))
    coef = (ri.U[:, :k].T @ r) / S
    out: NDArray[np.float64] = x - ri.Vt[:k].T @ coef
    return out


def dual_certificate(layout: Layout, z_w: NDArray[np.float64], tol: float,
                     nu: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Normalise a dual wrench and check ``W' c`` lies in every dual cone (else CheckFailed)."""
    big = float(np.maximum.reduce(np.abs(z_w))) if len(z_w) else 0.0
    if not np.isfinite(big) or big == 0.0:
        raise CheckFailed("zero or non-finite dual wrench")
    c = z_w / big  # rescale first: Farkas rays can be huge
    c /= np.sqrt(c @ c)
    dm = dual_margins(layout, c, nu)
    if not np.minimum.reduce(dm) >= -tol:
        raise CheckFailed(f"separating wrench leaves the dual cone of contact {int(np.argmin(dm))} "
                          f"by {-float(dm.min()):.2e}")
    return c
