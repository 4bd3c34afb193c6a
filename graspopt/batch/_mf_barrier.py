"""Barrier primitives of :mod:`graspopt.batch._mf_kernel` (numba): the margin program's cone values,
Newton direction and step bound for one grasp, over a kernel parametrisation ``y = x0 + E w`` and the
margin ``s`` (``c_i = y_i - s e_0`` in the standard second-order cone).

The same steps as the force-closure kernel's barrier path, kept here so that the minimum-friction
search depends only on this module and :mod:`graspopt.batch._linalg`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._linalg import _FAST, _cholesky_solve, _factored_solve


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _max_step(E, c, dz, m, d, dy):  # pragma: no cover - compiled
    """Largest alpha (inf if none) with every ``c_i + alpha dc_i`` still in its second-order cone, for
    the direction dz = (dw, ds) (``dc_i = (dy_i0 - ds, dy_i1:)``, dy = E dw)."""
    n, k = E.shape
    for i in range(n):
        acc = 0.0
        for j in range(k):
            acc += E[i, j] * dz[j]
        dy[i] = acc
    best = np.inf
    for i in range(m):
        d0 = dy[i * d] - dz[k]
        c0 = c[i, 0]
        a = d0 * d0
        b = c0 * d0
        q0 = c0 * c0
        for j in range(1, d):
            dj = dy[i * d + j]
            a -= dj * dj
            b -= c[i, j] * dj
            q0 -= c[i, j] * c[i, j]
        b *= 2.0
        # first positive root of a x^2 + b x + q0 (q0 > 0), and of c0 + x d0 (the axis stays positive)
        if d0 < 0.0:
            best = min(best, -c0 / d0)
        if a == 0.0:
            if b < 0.0:
                best = min(best, -q0 / b)
            continue
        disc = b * b - 4.0 * a * q0
        if disc < 0.0:
            continue
        sq = np.sqrt(disc)
        # numerically stable roots
        r1 = (-b - sq) / (2.0 * a) if b >= 0.0 else 2.0 * q0 / (-b + sq)
        r2 = q0 / (a * r1) if r1 != 0.0 else np.inf
        for r in (r1, r2):
            if r > 0.0:
                best = min(best, r)
    return best


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _cone_values(x0, E, w, s, m, d, y, c, q):  # pragma: no cover - compiled
    """Fills y = x0 + E w, c (m, d) = y per contact with s taken off the axis, q = c_0^2 - ||c_1:||^2.
    Returns whether every c_i is strictly inside its cone."""
    n, k = E.shape
    for i in range(n):
        acc = x0[i]
        for j in range(k):
            acc += E[i, j] * w[j]
        y[i] = acc
    inside = True
    for i in range(m):
        c[i, 0] = y[i * d] - s
        acc = c[i, 0] * c[i, 0]
        for j in range(1, d):
            c[i, j] = y[i * d + j]
            acc -= c[i, j] * c[i, j]
        q[i] = acc
        if not (acc > 0.0 and c[i, 0] > 0.0):
            inside = False
    return inside


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _barrier(E, c, q, m, d, k1, H, g, u):  # pragma: no cover - compiled
    """``H`` = Hessian and ``g`` = minus the gradient of ``-sum_i log q_i`` over the variables
    ``z = (w, [s])`` (``k1 = k + 1`` with the margin ``s``, which enters every axis value as ``-s``;
    ``k1 = k`` without), at the point whose cone values are c, q (``c_i = A_i z + b_i``)."""
    k = E.shape[1]
    for j in range(k1):
        g[j] = 0.0
        for l in range(k1):
            H[j, l] = 0.0
    for i in range(m):
        r0 = i * d
        # u = A_i' J c_i with A_i = [E rows of contact i, (-e_0)]
        for j in range(k):
            acc = E[r0, j] * c[i, 0]
            for a in range(1, d):
                acc -= E[r0 + a, j] * c[i, a]
            u[j] = acc
        if k1 > k:
            u[k] = -c[i, 0]
        inv = 1.0 / q[i]
        # H += (-2/q) A' J A + (4/q^2) u u'
        for j in range(k1):
            g[j] += 2.0 * inv * u[j]
            aj0 = E[r0, j] if j < k else -1.0
            for l in range(j, k1):
                al0 = E[r0, l] if l < k else -1.0
                ajl = aj0 * al0
                if j < k and l < k:
                    for a in range(1, d):
                        ajl -= E[r0 + a, j] * E[r0 + a, l]
                H[j, l] += -2.0 * inv * ajl + 4.0 * inv * inv * u[j] * u[l]
    for j in range(k1):
        for l in range(j):
            H[j, l] = H[l, j]


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _newton_step(H, g, L, z, dz):  # pragma: no cover - compiled
    """Solve H dz = g (g minus the gradient); returns (Newton decrement, H positive definite)."""
    ok = _cholesky_solve(H, g, L, z, dz)
    dec = 0.0
    for j in range(g.shape[0]):
        dec += g[j] * dz[j]
    return np.sqrt(max(dec, 0.0)), ok


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _newton(E, c, q, t, m, d, H, g, u, L, z, dz):  # pragma: no cover - compiled
    """The Newton direction dz of ``-t s - sum log q_i`` at the point whose cone values are c, q;
    returns (decrement, ok)."""
    k = E.shape[1]
    _barrier(E, c, q, m, d, k + 1, H, g, u)
    g[k] += t
    return _newton_step(H, g, L, z, dz)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _damped_step(x0s, Es, w, s, dz, dec, m, d, y, c, q, w_new, dy):  # pragma: no cover - compiled
    """A damped Newton step (``1 / (1 + dec)`` while dec is large, halved until strictly feasible):
    (s, ok) with w updated in place; y, c, q hold the new point's cone values."""
    k = w.shape[0]
    alpha = 1.0 if dec < 0.25 else 1.0 / (1.0 + dec)
    alpha = min(alpha, 0.99 * _max_step(Es, c, dz, m, d, dy))
    for _ in range(30):
        for j in range(k):
            w_new[j] = w[j] + alpha * dz[j]
        s_new = s + alpha * dz[k]
        if _cone_values(x0s, Es, w_new, s_new, m, d, y, c, q):
            w[:] = w_new
            return s_new, True
        alpha *= 0.5
    _cone_values(x0s, Es, w, s, m, d, y, c, q)
    return s, False


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _predict(x0s, Es, w, s, t, t_new, L, m, d, y, c, q, g, z, dz, w_new, dy):  # pragma: no cover - compiled
    """The tangent of the central path (``dz/dt = H^-1 e_s``, H factored in L) towards t_new; returns s."""
    k = w.shape[0]
    g[:] = 0.0
    g[k] = 1.0
    _factored_solve(L, g, z, dz)
    alpha = min(t_new - t, 0.9 * _max_step(Es, c, dz, m, d, dy))
    for _ in range(8):
        for j in range(k):
            w_new[j] = w[j] + alpha * dz[j]
        s_new = s + alpha * dz[k]
        if _cone_values(x0s, Es, w_new, s_new, m, d, y, c, q):
            w[:] = w_new
            return s_new
        alpha *= 0.5
    _cone_values(x0s, Es, w, s, m, d, y, c, q)
    return s
