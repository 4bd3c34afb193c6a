"""Kernel coordinates of one grasp's margin program (numba), for :mod:`graspopt.batch._kernel`.

From ``A = Wt'`` (the scaled wrench basis, transposed): its QR, the rank
bound, the least-norm internal force ``x0`` with unit normal-force sum and
the basis ``E`` of the other internal forces with zero normal-force sum
(step 1 and 2 of :mod:`graspopt.batch._kernel`); the special case of a
one-dimensional kernel; and the early separating-wrench test of the
verdict-only mode.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._linalg import _FAST, _qr_into, _rank_ratio_into

DECIDED = 0        # the path converged: y, s, tau, c are set
NO_INTERNAL = 1    # no internal force with positive normal force: c solves Wt' c = a
ILL = 2            # rank not certain, or a non-finite basis: left to the single-grasp path
STALLED = 3        # Newton failed to stay feasible or to converge: left to the single-grasp path

RANK_FLOOR = 1e-7      # certified sigma_min / sigma_max above which the basis has full rank for certain
DUAL_SLACK = 1e-9      # relative cone margin an early separating wrench must have in the kernel's own test


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _kernel_coordinates(A, m, d, ws):  # pragma: no cover - compiled
    """QR of A = Wt' (n, 6) in place, the rank bound, and x0, E of the module docstring (step 2) in ws.
    Returns ILL, NO_INTERNAL (ws's ``qa`` holds the indicator a: the certificate solves Wt' c = a) or
    DECIDED (x0, E set)."""
    V, beta, K, e, xr = ws[:5]
    n, p = A.shape
    if n < p:
        return ILL
    for i in range(n):
        for j in range(p):
            if not np.isfinite(A[i, j]):
                return ILL
    _qr_into(A, p, V, beta, K, e)
    if _rank_ratio_into(A, xr) < RANK_FLOOR:
        return ILL
    return _from_kernel(m, d, ws)


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _from_kernel(m, d, ws):  # pragma: no cover - compiled
    """x0 and E (module docstring, step 2) from the orthonormal basis K of ``ker Wt`` in ws: DECIDED, or
    NO_INTERNAL with ws's ``qa`` = a (the normal indicator lies in the row space)."""
    K, a, b, x0, v, E = ws[2], ws[5], ws[6], ws[7], ws[8], ws[10]
    qa = ws[15]
    n, k0 = K.shape
    a[:] = 0.0
    for i in range(m):
        a[i * d] = 1.0
    b[:] = 0.0
    for i in range(m):   # b = K' a: the normal-force rows of K
        for j in range(k0):
            b[j] += K[i * d, j]
    nb2 = 0.0
    for j in range(k0):
        nb2 += b[j] * b[j]
    if nb2 <= 1e-24 * n:
        qa[:] = a
        return NO_INTERNAL
    # x0 = K b / |b|^2; E = K H[:, 1:] with H the reflector taking b to -sign(b_0) ||b|| e_1
    nb = np.sqrt(nb2)
    v[:] = b
    v[0] += nb if b[0] >= 0.0 else -nb
    vv = 0.0
    for j in range(k0):
        vv += v[j] * v[j]
    for i in range(n):
        acc = 0.0
        kv = 0.0
        for j in range(k0):
            acc += K[i, j] * b[j]
            kv += K[i, j] * v[j]
        x0[i] = acc / nb2
        kv *= 2.0 / vv
        for j in range(1, k0):
            E[i, j - 1] = K[i, j] - kv * v[j]
    return DECIDED


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _single_point_kernel(x0, m, d, c, q, lam):  # pragma: no cover - compiled
    """``ker Wt`` is x0 alone: s* is its smallest cone margin, and the dual (lam) the unit-axis normal of
    that contact's cone at x0."""
    n = x0.shape[0]
    s, jmin = np.inf, 0
    for i in range(m):
        c[i, 0] = x0[i * d]
        acc = c[i, 0] * c[i, 0]
        for j in range(1, d):
            c[i, j] = x0[i * d + j]
            acc -= c[i, j] * c[i, j]
        q[i] = acc
        si = c[i, 0] - np.sqrt(max(c[i, 0] * c[i, 0] - q[i], 0.0))
        if si < s:
            s, jmin = si, i
    tn = np.sqrt(max(c[jmin, 0] * c[jmin, 0] - q[jmin], 0.0))
    for i in range(n):
        lam[i] = 0.0
    lam[jmin * d] = 1.0
    for j in range(1, d):
        lam[jmin * d + j] = -c[jmin, j] / tn if tn > 0.0 else 0.0
    return s


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _dual_separates(x0, K, a, c, q, m, d, lam, r, kr):  # pragma: no cover - compiled
    """Whether the barrier's dual at the current point (cone values c, q), made orthogonal to ``ker Wt``,
    lies strictly inside every cone: then ``r`` (n,) is ``Wt' c`` of a separating wrench c, a "no"
    (``0 = c' Wt y = sum_i r_i . y_i >= s sum_i r_i0`` for every balanced y with margin s, so s* <= 0)."""
    n, k0 = K.shape
    tau = 0.0
    for i in range(m):
        inv = 1.0 / q[i]
        lam[i * d] = c[i, 0] * inv
        tau += x0[i * d] * lam[i * d]
        for j in range(1, d):
            lam[i * d + j] = -c[i, j] * inv
            tau += x0[i * d + j] * lam[i * d + j]
    for i in range(n):
        r[i] = lam[i] - tau * a[i]
    for j in range(k0):
        acc = 0.0
        for i in range(n):
            acc += K[i, j] * r[i]
        kr[j] = acc
    size = 0.0
    for i in range(n):
        acc = r[i]
        for j in range(k0):
            acc -= K[i, j] * kr[j]
        r[i] = acc
        size = max(size, abs(acc))
    for i in range(m):
        tn = 0.0
        for j in range(1, d):
            tn += r[i * d + j] * r[i * d + j]
        if not r[i * d] - np.sqrt(tn) > DUAL_SLACK * size:
            return False
    return True
