"""The conic program every backend solves, the solution it returns, and its residuals.

Standard form (Clarabel's)::

    minimize    1/2 x'Px + q'x
    subject to  A x + s = b,   s in K = K_1 x ... x K_p

with each ``K_j`` one of ``("zero", d)``, ``("nonneg", d)`` or
``("soc", d)`` (``{(t, u) : ||u|| <= t}``).  Blocks come in that order:
all zero rows, then nonnegative rows, then second-order cones, so that
ECOS and QOCO (equalities apart, LP rows before cones) read it directly.

The sparsity pattern of ``A`` depends only on the structure of the grasp
(number and kinds of contacts, cone model, formulation options), never on
the numbers; :class:`Pattern` is cached per structure key so that a backend
can keep one solver per structure and only update the numbers.  The
formulations (:mod:`graspopt.formulations`, with the cone matrices of
:mod:`graspopt.cones`) fill the programs; the backends translate them to
each solver's form; :meth:`ConicProgram.residuals` is the one numpy check of
a claimed optimal pair that every caller (the backends' guard, the
analyses' certificates, the benchmark) uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Hashable, Optional, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ._caches import BoundedCache, lru

Cones = tuple[tuple[str, int], ...]


class Status(str, Enum):
    """What a solve ended in (str-valued: ``Status.SOLVED == "solved"``).

    Every backend maps its solver's raw statuses onto these (its ``STATUS_MAP``);
    the raw status stays in :attr:`ConicSolution.raw_status`.
    """

    SOLVED = "solved"
    ALMOST_SOLVED = "almost_solved"
    PRIMAL_INFEASIBLE = "primal_infeasible"
    ALMOST_PRIMAL_INFEASIBLE = "almost_primal_infeasible"
    DUAL_INFEASIBLE = "dual_infeasible"
    ALMOST_DUAL_INFEASIBLE = "almost_dual_infeasible"
    #: the solver claimed infeasibility but no certificate passed the numpy check
    UNVERIFIED_PRIMAL_INFEASIBLE = "unverified_primal_infeasible"
    UNVERIFIED_DUAL_INFEASIBLE = "unverified_dual_infeasible"
    INFEASIBLE_OR_UNBOUNDED = "infeasible_or_unbounded"
    MAX_ITERATIONS = "max_iterations"
    TIME_LIMIT = "time_limit"
    #: cvxpy's USER_LIMIT (an iteration or time limit, cvxpy does not say which)
    LIMIT_REACHED = "limit_reached"
    NUMERICAL_ERROR = "numerical_error"
    INSUFFICIENT_PROGRESS = "insufficient_progress"
    OUTSIDE_CONE = "outside_cone"
    INTERRUPTED = "interrupted"
    INDETERMINATE = "indeterminate"
    OBJECTIVE_BOUND = "objective_bound"
    OBJECTIVE_TARGET = "objective_target"
    MODEL_ERROR = "model_error"
    SOLVER_ERROR = "solver_error"
    #: an LP regularisation (``P + eps I`` for solvers that need it) changed the objective too much
    REGULARISATION_TOO_LARGE = "regularisation_too_large"
    UNSOLVED = "unsolved"
    FAILED = "failed"
    UNKNOWN = "unknown"
    #: an LP/QP backend given second-order cones
    UNSUPPORTED = "unsupported"

    # the value, as a plain str would print (Enum's default is "Status.SOLVED")
    __str__ = str.__str__
    __format__ = str.__format__  # type: ignore[assignment]


SOLVED_LIKE = (Status.SOLVED, Status.ALMOST_SOLVED)
PRIMAL_INFEASIBLE_LIKE = (Status.PRIMAL_INFEASIBLE, Status.ALMOST_PRIMAL_INFEASIBLE)
DUAL_INFEASIBLE_LIKE = (Status.DUAL_INFEASIBLE, Status.ALMOST_DUAL_INFEASIBLE)


@dataclass(frozen=True, eq=False)
class Pattern:
    """A CSC sparsity pattern and the permutation from COO order into it.

    Patterns compare and hash by ``(key, shape)``, so that a cache keyed by a pattern is
    keyed by the structure it describes (the hash is computed once).
    """

    key: Hashable
    shape: tuple[int, int]
    indptr: NDArray[np.int64]
    indices: NDArray[np.int64]
    perm: NDArray[np.int64]
    _hash: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_hash", hash((self.key, self.shape)))

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if not isinstance(other, Pattern):
            return NotImplemented
        return self._hash == other._hash and self.key == other.key and self.shape == other.shape

    @property
    def columns(self) -> NDArray[np.int64]:
        """Column index of every stored entry (CSC order)."""
        cols = self.__dict__.get("_columns")
        if cols is None:
            cols = np.repeat(np.arange(self.shape[1]), np.diff(self.indptr))
            object.__setattr__(self, "_columns", cols)
        return cols

    def csc(self, data: NDArray[np.float64]) -> sp.csc_matrix:
        """A scipy CSC matrix with this pattern (explicit zeros kept)."""
        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape)


_PATTERNS: BoundedCache[Pattern] = BoundedCache("program patterns", 4096)


def pattern(key: Hashable, rows: NDArray[np.int64], cols: NDArray[np.int64], shape: tuple[int, int]) -> Pattern:
    """The cached :class:`Pattern` for ``(key, shape)`` (built from COO indices on first use).

    Duplicate (row, col) pairs are not allowed: formulations emit each
    structural entry once.
    """
    ckey = (key, shape)
    pat: Pattern | None = _PATTERNS.get(ckey)
    if pat is not None:
        return pat
    order = np.lexsort((rows, cols))
    r, c = rows[order], cols[order]
    if len(r) > 1 and np.any((np.diff(r) == 0) & (np.diff(c) == 0)):
        raise AssertionError("duplicate structural entries in a formulation")
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.add.at(indptr, c + 1, 1)
    indptr = np.cumsum(indptr)
    return _PATTERNS.put(ckey, Pattern(key=key, shape=shape, indptr=indptr, indices=r.astype(np.int64), perm=order))


# ---------------------------------------------------------------- cones

# zero rows, nonneg rows, [(soc dim, row indices (k, dim))]
_Layout = tuple[NDArray[np.intp], NDArray[np.intp], list[tuple[int, NDArray[np.intp]]]]


@lru("cone layouts", 4096)
def _cone_layout(cones: Cones) -> _Layout:
    """(zero rows, nonneg rows, [(soc dim, row indices (k, dim))]) of a cone tuple."""
    zero: list[int] = []
    nonneg: list[int] = []
    soc: dict[int, list[list[int]]] = {}
    i = 0
    for kind, dim in cones:
        rows = list(range(i, i + dim))
        if kind == "zero":
            zero += rows
        elif kind == "nonneg":
            nonneg += rows
        elif dim:
            soc.setdefault(dim, []).append(rows)
        i += dim
    return (np.array(zero, dtype=np.intp), np.array(nonneg, dtype=np.intp),
            [(dim, np.array(r, dtype=np.intp)) for dim, r in soc.items()])


def _violations(v: NDArray[np.float64], cones: Cones) -> tuple[float, float]:
    """``(max |v| on the zero rows, largest violation of the nonneg and soc blocks)``, each >= 0."""
    zero, nonneg, soc = _cone_layout(cones)
    eq = float(np.abs(v[zero]).max()) if zero.size else 0.0
    worst = 0.0
    if nonneg.size:
        worst = max(worst, float(-v[nonneg].min()))
    for _, rows in soc:
        blk = v[rows]
        worst = max(worst, float((np.sqrt((blk[:, 1:] ** 2).sum(axis=1)) - blk[:, 0]).max()))
    return eq, worst


def cone_violation(v: NDArray[np.float64], cones: Cones, *, dual: bool = False) -> float:
    """Largest violation of ``v in K`` (``K*`` with ``dual=True``); 0 when inside.

    Zero cones need ``v = 0`` (their dual is free), nonnegative cones
    ``v >= 0``, second-order cones ``v_0 >= ||v_1:||`` (self-dual).
    Vectorised over the cones (grouped by kind and dimension).
    """
    eq, rest = _violations(v, cones)
    return rest if dual else max(eq, rest)


@dataclass(frozen=True, slots=True)
class Residuals:
    """Absolute residuals of a claimed optimal pair ``(x, z)`` (:meth:`ConicProgram.residuals`).

    Attributes
    ----------
    equality : float
        ``max |b - A x|`` over the zero rows.
    cone : float
        Violation of ``b - A x in K`` on the other rows (0 when inside).
    stationarity : float
        ``||P x + q + A'z||_inf``.
    dual_cone : float
        Violation of ``z in K*``.
    primal_objective, dual_objective : float
        ``1/2 x'Px + q'x`` and ``-1/2 x'Px - b'z``.
    b_norm, q_norm, z_norm : float
        ``||b||_inf``, ``||q||_inf``, ``||z||_inf`` (the scales of the relative forms).
    """

    equality: float
    cone: float
    stationarity: float
    dual_cone: float
    primal_objective: float
    dual_objective: float
    b_norm: float
    q_norm: float
    z_norm: float

    @property
    def primal(self) -> float:
        """Violation of ``b - A x in K`` (zero rows included)."""
        return max(self.equality, self.cone)

    @property
    def dual(self) -> float:
        """``max(stationarity, dual_cone)``."""
        return max(self.stationarity, self.dual_cone)

    @property
    def gap(self) -> float:
        """``|primal objective - dual objective| / (1 + |primal objective|)``."""
        return abs(self.primal_objective - self.dual_objective) / (1.0 + abs(self.primal_objective))

    @property
    def relative_primal(self) -> float:
        """``primal / (1 + ||b||_inf)``."""
        return self.primal / (1.0 + self.b_norm)

    @property
    def relative_dual(self) -> float:
        """``max(stationarity / (1 + ||q||_inf), dual_cone / (1 + ||z||_inf))``."""
        return max(self.stationarity / (1.0 + self.q_norm), self.dual_cone / (1.0 + self.z_norm))


@dataclass(eq=False, slots=True)
class ConicProgram:
    """``min 1/2 x'Px + q'x  s.t.  A x + s = b, s in K`` (see module docstring).

    Attributes
    ----------
    A_pattern, A_data : Pattern, ndarray
        ``A`` in CSC form.
    b, q : ndarray
    cones : tuple of (str, int)
    P_diag : ndarray or None
        Diagonal of ``P`` (all quadratic objectives here are diagonal).
    name : str
        Short description used in error messages.
    """

    A_pattern: Pattern
    A_data: NDArray[np.float64]
    b: NDArray[np.float64]
    q: NDArray[np.float64]
    cones: Cones
    P_diag: Optional[NDArray[np.float64]] = None
    name: str = ""

    @property
    def n(self) -> int:
        return self.A_pattern.shape[1]

    @property
    def n_rows(self) -> int:
        return self.A_pattern.shape[0]

    @property
    def structure_key(self) -> Hashable:
        """What a backend may keep a solver for: the pattern, whether ``P`` is there, the cones."""
        return (self.A_pattern, self.P_diag is not None, self.cones)

    def A(self) -> sp.csc_matrix:
        return self.A_pattern.csc(self.A_data)

    def matvec(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``A @ x`` straight from the CSC arrays (no scipy matrix is built)."""
        cols = self.A_pattern.columns
        # with weights, bincount returns float64 (the stubs say intp)
        return cast("NDArray[np.float64]",
                    np.bincount(self.A_pattern.indices, weights=self.A_data * x[cols], minlength=self.n_rows))

    def rmatvec(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """``A' @ z`` straight from the CSC arrays."""
        return cast("NDArray[np.float64]", np.bincount(self.A_pattern.columns,
                                                       weights=self.A_data * z[self.A_pattern.indices],
                                                       minlength=self.n))

    def P(self) -> sp.csc_matrix:
        n = self.n
        if self.P_diag is None:
            return sp.csc_matrix((n, n))
        return sp.csc_matrix((self.P_diag, np.arange(n), np.arange(n + 1)), shape=(n, n))

    def dense_A(self) -> NDArray[np.float64]:
        dense: NDArray[np.float64] = self.A().toarray()
        return dense

    def split(self) -> dict[str, Any]:
        """Rows by cone kind: slices for the zero, nonneg and soc parts and the soc dims."""
        z = sum(d for k, d in self.cones if k == "zero")
        l = sum(d for k, d in self.cones if k == "nonneg")
        q = [d for k, d in self.cones if k == "soc"]
        return {"zero": slice(0, z), "nonneg": slice(z, z + l), "soc": slice(z + l, self.n_rows), "soc_dims": q}

    def residuals(self, x: NDArray[np.float64], z: NDArray[np.float64]) -> Residuals:
        """Primal and dual residuals and objectives of a claimed optimal pair ``(x, z)``, in numpy.

        ``x`` and ``z`` must be finite vectors of sizes ``n`` and ``n_rows`` (Clarabel's sign
        convention: ``P x + q + A'z = 0``, ``z in K*`` at the optimum).
        """
        Px = self.P_diag * x if self.P_diag is not None else np.zeros_like(x)
        xPx = float(x @ Px)
        eq, cone = _violations(self.b - self.matvec(x), self.cones)
        return Residuals(equality=eq, cone=cone,
                         stationarity=float(np.abs(Px + self.q + self.rmatvec(z)).max(initial=0.0)),
                         dual_cone=cone_violation(z, self.cones, dual=True),
                         primal_objective=0.5 * xPx + float(self.q @ x), dual_objective=-0.5 * xPx - float(self.b @ z),
                         b_norm=float(np.abs(self.b).max(initial=0.0)), q_norm=float(np.abs(self.q).max(initial=0.0)),
                         z_norm=float(np.abs(z).max(initial=0.0)))


@dataclass(eq=False, slots=True)
class ConicSolution:
    """What a backend returns.

    ``status`` is a :class:`Status`: ``"solved"``, ``"primal_infeasible"`` (then ``z`` is a
    Farkas certificate: ``A'z = 0``, ``b'z < 0``, ``z in K*``), ``"dual_infeasible"`` (then
    ``x`` is an improving ray) or a failure.  ``z`` follows Clarabel's sign convention:
    ``P x + q + A'z = 0``, ``z in K*``.  ``raw_status`` is the solver's own word.
    """

    status: Status
    x: NDArray[np.float64]
    z: NDArray[np.float64]
    s: NDArray[np.float64]
    objective: float
    iterations: int
    solve_time: float
    backend: str
    raw_status: str = ""
    info: dict[str, Any] = field(default_factory=dict)


def build_program(key: Hashable, rows: NDArray[np.int64], cols: NDArray[np.int64], vals: NDArray[np.float64],
                  shape: tuple[int, int], b: NDArray[np.float64], q: NDArray[np.float64],
                  cones: Cones, P_diag: NDArray[np.float64] | None = None, name: str = "") -> ConicProgram:
    """Assemble a :class:`ConicProgram` from COO entries of ``A``."""
    pat = pattern(key, rows, cols, shape)
    return ConicProgram(A_pattern=pat, A_data=vals[pat.perm], b=b, q=q, cones=cones, P_diag=P_diag, name=name)
