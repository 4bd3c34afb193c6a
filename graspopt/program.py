"""The conic program every backend solves, and the solution it returns.

Standard form (Clarabel's)::

    minimize    1/2 x'Px + q'x
    subject to  A x + s = b,   s in K = K_1 x ... x K_p

with each ``K_j`` one of ``("zero", d)``, ``("nonneg", d)`` or
``("soc", d)`` (``{(t, u) : ||u|| <= t}``).  Blocks come in that order:
all zero rows, then nonnegative rows, then second-order cones, so that
ECOS and QOCO (equalities apart, LP rows before cones) read it directly.

The sparsity pattern of ``A`` depends only on the structure of the grasp
(number and kinds of contacts, cone model, formulation options), never on
the numbers; :class:`Pattern` is cached per structure so that a backend can
keep one solver per pattern and only update the numbers.  This module is
the only place where cones meet matrices.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Hashable, Optional, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

SOLVED = "solved"
PRIMAL_INFEASIBLE = "primal_infeasible"
DUAL_INFEASIBLE = "dual_infeasible"


@dataclass(frozen=True, eq=False)
class Pattern:
    """A CSC sparsity pattern and the permutation from COO order into it."""

    key: Hashable
    shape: tuple[int, int]
    indptr: NDArray[np.int64]
    indices: NDArray[np.int64]
    perm: NDArray[np.int64]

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


_PATTERNS: dict[Hashable, Pattern] = {}


def pattern(key: Hashable, rows: NDArray[np.int64], cols: NDArray[np.int64], shape: tuple[int, int]) -> Pattern:
    """The cached :class:`Pattern` for ``key`` (built from COO indices on first use).

    Duplicate (row, col) pairs are not allowed: formulations emit each
    structural entry once.
    """
    pat = _PATTERNS.get(key)
    if pat is not None:
        return pat
    order = np.lexsort((rows, cols))
    r, c = rows[order], cols[order]
    if len(r) > 1 and np.any((np.diff(r) == 0) & (np.diff(c) == 0)):
        raise AssertionError("duplicate structural entries in a formulation")
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.add.at(indptr, c + 1, 1)
    indptr = np.cumsum(indptr)
    pat = Pattern(key=key, shape=shape, indptr=indptr, indices=r.astype(np.int64), perm=order)
    if len(_PATTERNS) > 4096:
        _PATTERNS.clear()
    _PATTERNS[key] = pat
    return pat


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
    cones: tuple[tuple[str, int], ...]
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
        return (self.A_pattern.key, self.P_diag is not None, self.cones)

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


@dataclass(eq=False, slots=True)
class ConicSolution:
    """What a backend returns.

    ``status`` is one of ``"solved"``, ``"primal_infeasible"`` (then ``z`` is a
    Farkas certificate: ``A'z = 0``, ``b'z < 0``, ``z in K*``),
    ``"dual_infeasible"`` or a backend-specific failure string.  ``z`` follows
    Clarabel's sign convention: ``P x + q + A'z = 0``, ``z in K*``.
    """

    status: str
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
                  cones: tuple[tuple[str, int], ...],
                  P_diag: NDArray[np.float64] | None = None, name: str = "") -> ConicProgram:
    """Assemble a :class:`ConicProgram` from COO entries of ``A``."""
    pat = pattern(key, rows, cols, shape)
    return ConicProgram(A_pattern=pat, A_data=vals[pat.perm], b=b, q=q, cones=cones, P_diag=P_diag, name=name)
