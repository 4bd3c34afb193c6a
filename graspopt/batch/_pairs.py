"""Kernel coordinates of three or four point contacts from pair compressions, without a QR (numba).

For point contacts with friction (every ``mu > 0``) the internal forces are the world forces ``f_i`` at
the contacts with zero force and torque sums.  Each pair of contacts squeezing along its line
(``f_i = u``, ``f_j = -u``, ``u`` along ``p_j - p_i``) is one; when the wrench basis has full rank there
are ``3 m - 6`` independent ones, which for m = 3 (three pairs) and m = 4 (six pairs, the points not
coplanar) the pairs span.  So ``ker Wt`` (in the scaled local variables ``y = D^-1 F f`` of
:mod:`graspopt.batch._kernel`) has the basis of the pair compressions, orthonormalised by modified
Gram-Schmidt; a pair basis that is far from independent (coplanar points) is left to the QR route.

Full rank is certified from the Cholesky factor ``R`` of the 6 x 6 Gram matrix ``Wt Wt'``: with
``1 / (||R||_F ||R^-1||_F) >= PAIR_RANK_FLOOR`` (far above the rounding of the Gram matrix, ``~1e-16``
relative, squared), ``sigma_min / sigma_max`` of the basis exceeds :data:`graspopt.batch._coords.RANK_FLOOR`
for certain.  The same factor gives the separating wrenches: ``Wt Wt' c = Wt r``.  Grasps these tests
do not take go the QR route of :func:`graspopt.batch._coords._kernel_coordinates`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._coords import DECIDED, ILL, _from_kernel
from ._linalg import _FAST, _rank_ratio_into

PAIR_RANK_FLOOR = 1e-4   # certified sigma ratio (from the Gram factor) the pair route needs
PAIR_SPREAD = 1e-3       # a pair column must keep this share of its length after Gram-Schmidt


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _gram_factor(A, R):  # pragma: no cover - compiled
    """Upper R (6, 6) with ``R' R = A' A`` for A (n, 6); False if not positive definite."""
    n, p = A.shape
    for a in range(p):
        for b in range(a, p):
            acc = 0.0
            for i in range(n):
                acc += A[i, a] * A[i, b]
            R[a, b] = acc
    for j in range(p):
        acc = R[j, j]
        for k in range(j):
            acc -= R[k, j] * R[k, j]
        if not acc > 0.0:
            return False
        R[j, j] = math.sqrt(acc)
        for i in range(j + 1, p):
            acc = R[j, i]
            for k in range(j):
                acc -= R[k, j] * R[k, i]
            R[j, i] = acc / R[j, j]
    return True


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def gram_solve(A, R, r, t, c):  # pragma: no cover - compiled
    """c (6,) solving ``A' A c = A' r`` (least squares ``A c = r``) with the factor R of :func:`_gram_factor`;
    t (6,) is scratch."""
    n, p = A.shape
    for a in range(p):
        acc = 0.0
        for i in range(n):
            acc += A[i, a] * r[i]
        t[a] = acc
    for i in range(p):   # R' z = t
        acc = t[i]
        for k in range(i):
            acc -= R[k, i] * t[k]
        t[i] = acc / R[i, i]
    for i in range(p - 1, -1, -1):   # R c = z
        acc = t[i]
        for k in range(i + 1, p):
            acc -= R[i, k] * c[k]
        c[i] = acc / R[i, i]


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _pair_basis(P, g, mu, F, K):  # pragma: no cover - compiled
    """Columns of K (3 m, pairs): the compression of each pair of contacts of grasp g along their line, in
    the scaled local variables (frames F (m, 3, 3), rows -n, t1, t2)."""
    m = P.shape[1]
    K[:, :] = 0.0
    col = 0
    for i in range(m):
        for j in range(i + 1, m):
            ux, uy, uz = P[g, j, 0] - P[g, i, 0], P[g, j, 1] - P[g, i, 1], P[g, j, 2] - P[g, i, 2]
            for k, sign in ((i, 1.0), (j, -1.0)):
                for a in range(3):
                    y = sign * (F[k, a, 0] * ux + F[k, a, 1] * uy + F[k, a, 2] * uz)
                    K[3 * k + a, col] = y if a == 0 else y / mu[g, k]
            col += 1


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _orthonormalise(K):  # pragma: no cover - compiled
    """Modified Gram-Schmidt on the columns of K, in place; False if a column keeps less than PAIR_SPREAD
    of its length (the columns far from independent)."""
    n, k = K.shape
    for j in range(k):
        before = 0.0
        for i in range(n):
            before += K[i, j] * K[i, j]
        for l in range(j):
            dot = 0.0
            for i in range(n):
                dot += K[i, l] * K[i, j]
            for i in range(n):
                K[i, j] -= dot * K[i, l]
        after = 0.0
        for i in range(n):
            after += K[i, j] * K[i, j]
        if not after > PAIR_SPREAD * PAIR_SPREAD * before:
            return False
        inv = 1.0 / math.sqrt(after)
        for i in range(n):
            K[i, j] *= inv
    return True


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def pair_coordinates(A, P, g, mu, F, m, d, ws, R):  # pragma: no cover - compiled
    """x0, E (and K) of :func:`graspopt.batch._coords._kernel_coordinates` for grasp g of 3 or 4 point
    contacts with friction from its pair compressions (module docstring), A = Wt' (n, 6; kept) and its
    frames F; R (6, 6) receives the Gram factor.  Returns DECIDED, NO_INTERNAL (ws's ``qa`` holds the
    indicator a: solve with :func:`gram_solve`) or ILL (take the QR route)."""
    K, xr = ws[2], ws[4]
    n = A.shape[0]
    if d != 3 or not (m == 3 or m == 4):
        return ILL
    for i in range(m):
        if not mu[g, i] > 0.0:
            return ILL
    for i in range(n):
        for j in range(6):
            if not np.isfinite(A[i, j]):
                return ILL
    if not _gram_factor(A, R) or _rank_ratio_into(R, xr) < PAIR_RANK_FLOOR:
        return ILL
    _pair_basis(P, g, mu, F, K)
    if not _orthonormalise(K):
        return ILL
    return _from_kernel(m, d, ws)


__all__ = ["DECIDED", "ILL", "PAIR_RANK_FLOOR", "gram_solve", "pair_coordinates"]
