"""Small dense linear algebra for the compiled kernel of :mod:`graspopt.batch` (numba, no allocation
beyond the outputs): Householder QR with the kernel basis, a certified rank bound, Cholesky solves."""

from __future__ import annotations

import numpy as np
from numba import njit

# LLVM fast-math without "nnan"/"ninf": non-finite values stay detectable
_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _qr_kernel(A, p):  # pragma: no cover - compiled
    """Householder QR of A (n, p), in place.  Returns (R (p, p), K (n, n - p), V, beta)."""
    n = A.shape[0]
    V = np.zeros((n, p))
    beta = np.zeros(p)
    K = np.zeros((n, n - p))
    _qr_into(A, p, V, beta, K, np.zeros(n))
    R = np.zeros((p, p))
    for i in range(p):
        for j in range(i, p):
            R[i, j] = A[i, j]
    return R, K, V, beta


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _qr_into(A, p, V, beta, K, e):  # pragma: no cover - compiled
    """Householder QR of A (n, p), n >= p, in place: R is the upper triangle of A's first p rows, the
    reflectors go to V (n, p) and beta (p,), an orthonormal basis of the kernel of A' (the last n - p
    columns of Q) to K (n, n - p); e (n,) is scratch.  Rows outer, columns inner: the products of one
    reflector with all columns are independent sums over contiguous rows."""
    n = A.shape[0]
    for j in range(p):
        beta[j] = 0.0
        for i in range(n):
            V[i, j] = 0.0
        norm = 0.0
        for i in range(j, n):
            norm += A[i, j] * A[i, j]
        norm = np.sqrt(norm)
        if norm == 0.0:
            continue
        alpha = -norm if A[j, j] >= 0.0 else norm
        vv = 0.0
        for i in range(j, n):
            V[i, j] = A[i, j]
        V[j, j] -= alpha
        for i in range(j, n):
            vv += V[i, j] * V[i, j]
        if vv == 0.0:
            continue
        beta[j] = 2.0 / vv
        _reflect(V, j, beta[j], A, j, e)
    k0 = n - p
    for i in range(n):
        for col in range(k0):
            K[i, col] = 1.0 if i == p + col else 0.0
    for j in range(p - 1, -1, -1):   # Q [0; I] = H_1 ... H_p [0; I]: H_p first
        if beta[j] != 0.0:
            _reflect(V, j, beta[j], K, 0, e)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _reflect(V, j, bj, X, first, e):  # pragma: no cover - compiled
    """Columns first.. of X (n, k) times the reflector I - bj v v' (v = V[:, j], zero above row j)."""
    n, k = X.shape
    for col in range(first, k):
        e[col] = 0.0
    for i in range(j, n):
        vi = V[i, j]
        for col in range(first, k):
            e[col] += vi * X[i, col]
    for i in range(j, n):
        vi = bj * V[i, j]
        for col in range(first, k):
            X[i, col] -= vi * e[col]


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _apply_q(V, beta, x):  # pragma: no cover - compiled
    """Q x for the reflectors of :func:`_qr_kernel` (``Q = H_1 ... H_p``: H_p first; x is overwritten)."""
    n, p = V.shape
    for j in range(p - 1, -1, -1):
        if beta[j] == 0.0:
            continue
        dot = 0.0
        for i in range(j, n):
            dot += V[i, j] * x[i]
        dot *= beta[j]
        for i in range(j, n):
            x[i] -= dot * V[i, j]
    return x


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _apply_qt(V, beta, x):  # pragma: no cover - compiled
    """Q' x for the reflectors of :func:`_qr_kernel` (x is overwritten)."""
    n, p = V.shape
    for j in range(p):
        if beta[j] == 0.0:
            continue
        dot = 0.0
        for i in range(j, n):
            dot += V[i, j] * x[i]
        dot *= beta[j]
        for i in range(j, n):
            x[i] -= dot * V[i, j]
    return x


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _solve_upper(R, y):  # pragma: no cover - compiled
    x = np.zeros(R.shape[0])
    _solve_upper_into(R, y, x)
    return x


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _solve_upper_into(R, y, x):  # pragma: no cover - compiled
    """x (p,) solving U x = y for U the upper triangle of R's first p = len(x) rows."""
    p = x.shape[0]
    for i in range(p - 1, -1, -1):
        acc = y[i]
        for j in range(i + 1, p):
            acc -= R[i, j] * x[j]
        x[i] = acc / R[i, i]


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _rank_ratio(R):  # pragma: no cover - compiled
    """1 / (||R||_F ||R^-1||_F): a lower bound on sigma_min / sigma_max (0 when R is singular)."""
    return _rank_ratio_into(R, np.zeros(R.shape[1]))


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _rank_ratio_into(R, x):  # pragma: no cover - compiled
    """:func:`_rank_ratio` of the upper triangle of R's first p = R.shape[1] rows; x (p,) is scratch."""
    p = R.shape[1]
    fro = 0.0
    for i in range(p):
        if R[i, i] == 0.0 or not np.isfinite(R[i, i]):
            return 0.0
        for j in range(i, p):
            fro += R[i, j] * R[i, j]
    # R^-1 is upper triangular: column by column by back substitution, in place
    inv = 0.0
    for col in range(p):
        for i in range(col, -1, -1):
            acc = 1.0 if i == col else 0.0
            for j in range(i + 1, col + 1):
                acc -= R[i, j] * x[j]
            x[i] = acc / R[i, i]
            inv += x[i] * x[i]
    return 1.0 / np.sqrt(fro * inv)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _factored_solve(L, g, z, x):  # pragma: no cover - compiled
    """Solve L L' x = g (x filled) with the factor of :func:`_cholesky_solve`."""
    k = L.shape[0]
    for i in range(k):
        acc = g[i]
        for q in range(i):
            acc -= L[i, q] * z[q]
        z[i] = acc / L[i, i]
    for i in range(k - 1, -1, -1):
        acc = z[i]
        for q in range(i + 1, k):
            acc -= L[q, i] * x[q]
        x[i] = acc / L[i, i]


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _cholesky_solve(H, g, L, z, x):  # pragma: no cover - compiled
    """Solve H x = g (x filled) for symmetric positive definite H, small and dense; False if not PD."""
    k = H.shape[0]
    for j in range(k):
        acc = H[j, j]
        for q in range(j):
            acc -= L[j, q] * L[j, q]
        if not acc > 0.0:
            return False
        L[j, j] = np.sqrt(acc)
        for i in range(j + 1, k):
            acc = H[i, j]
            for q in range(j):
                acc -= L[i, q] * L[j, q]
            L[i, j] = acc / L[j, j]
    _factored_solve(L, g, z, x)
    return True
