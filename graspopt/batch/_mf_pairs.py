"""Closed-form brackets of the minimum friction of three point contacts whose optimum squeezes one pair
and leaves the third contact unloaded (numba).

For the pair ``(i, j)`` with ``u`` the unit vector from ``p_i`` to ``p_j``, the squeeze ``f_i = sigma u``,
``f_j = -sigma u`` balances for either sign ``sigma``; it pushes at both contacts when ``sigma u . (-n_i)
> 0`` and ``-sigma u . (-n_j) > 0``, and needs ``mu_pair = max(tan theta_i, tan theta_j)`` (``theta`` the
angles between the squeeze and the inward normals).  Call ``a`` the contact of the larger angle, ``b``
the other and ``k`` the third contact.

* **Witness** (upper end ``mu_pair (1 + O(eps))``): the squeeze plus ``eps`` times the internal force
  of the two edge squeezes at ``k`` whose force at ``k`` is the in-plane direction closest to ``-n_k``
  (tangent ratio ``|n_k . N| / |q|``, ``N`` the triangle's normal, ``q`` the in-plane part of ``-n_k``);
  every contact then pushes, and the ratio at ``k`` stays below ``mu_pair`` when that tangent does.
* **Certificate** (lower end ``mu_pair``): the twist ``c`` (``W_i' c`` is the local velocity ``c_f + c_t x
  p_i``) rotating about an axis through ``p_b``, ``c_t = (d x V_a) / |d|^2 + beta d / |d|`` (``d = p_a -
  p_b``), moves ``p_a`` along ``V_a = mu_pair (-n_a) - t_a`` (``t_a`` the unit tangential part of the
  squeeze at ``a``), on the boundary of the dual cone of ``a``, and ``p_b`` not at all; ``beta`` (rotation
  about the pair's line) is chosen to put the velocity of ``p_k`` as deep inside its dual cone as it
  goes, in closed form.  When that velocity is in the dual cone, no internal force is strictly inside
  every cone of coefficient ``mu_pair``.

Both ends are returned for the numpy checks of :mod:`graspopt.batch._min_friction` (nothing here is trusted).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._linalg import _FAST

EPS_SHARE = 4e-9   # the third contact's share of the witness's normal force (MIN_PUSH is 1e-9)


# 3-vectors as tuples: numba keeps them in registers (no array temporaries on this per-grasp path)
@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _row(A, i):  # pragma: no cover - compiled
    return (A[i, 0], A[i, 1], A[i, 2])


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _dot(a, b):  # pragma: no cover - compiled
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _lin(alpha, a, beta, b):  # pragma: no cover - compiled
    """alpha a + beta b."""
    return (alpha * a[0] + beta * b[0], alpha * a[1] + beta * b[1], alpha * a[2] + beta * b[2])


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _cross(a, b):  # pragma: no cover - compiled
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _edge_coefficients(pi, pj, pk, q):  # pragma: no cover - compiled
    """``(ok, b_i, b_j, e1, e2)`` with ``q = b_i e1 + b_j e2`` (least squares: the 2 x 2 normal equations) for
    the edges ``e1 = p_i - p_k``, ``e2 = p_j - p_k`` of a triangle; ok is False when they are parallel."""
    e1, e2 = _lin(1.0, pi, -1.0, pk), _lin(1.0, pj, -1.0, pk)
    a11, a12, a22 = _dot(e1, e1), _dot(e1, e2), _dot(e2, e2)
    r1, r2 = _dot(e1, q), _dot(e2, q)
    det = a11 * a22 - a12 * a12
    if not det > 0.0:
        return False, 0.0, 0.0, e1, e2
    return True, (a22 * r1 - a12 * r2) / det, (a11 * r2 - a12 * r1) / det, e1, e2


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _local(F, i, v):  # pragma: no cover - compiled
    """The components of v in the frame of contact i (rows of F[i])."""
    return (F[i, 0, 0] * v[0] + F[i, 0, 1] * v[1] + F[i, 0, 2] * v[2],
            F[i, 1, 0] * v[0] + F[i, 1, 1] * v[1] + F[i, 1, 2] * v[2],
            F[i, 2, 0] * v[0] + F[i, 2, 1] * v[1] + F[i, 2, 2] * v[2])


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _deepest(G0, G1, mu):  # pragma: no cover - compiled
    """beta maximising ``h = g_n - mu ||g_t||`` of the local velocity ``g = G0 + beta G1``; (beta, h)."""
    g1t = np.sqrt(G1[1] ** 2 + G1[2] ** 2)
    h0 = G0[0] - mu * np.sqrt(G0[1] ** 2 + G0[2] ** 2)
    if mu * g1t < abs(G1[0]):
        # h grows without bound along sign(G1_n): any beta with h >= 0 will do, take twice the one needed
        slope = abs(G1[0]) - mu * g1t
        beta = np.sign(G1[0]) * 2.0 * max(-h0, 0.0) / slope
    else:
        kappa = G1[0] / (mu * g1t)
        if not kappa * kappa < 1.0:
            return 0.0, h0
        e1, e2 = G1[1] / g1t, G1[2] / g1t
        a0 = G0[1] * e1 + G0[2] * e2
        delta = np.sqrt(max(G0[1] ** 2 + G0[2] ** 2 - a0 * a0, 0.0))
        sigma = kappa * delta / np.sqrt(1.0 - kappa * kappa)
        beta = (sigma - a0) / g1t
    g = _lin(1.0, G0, beta, G1)
    return beta, g[0] - mu * np.sqrt(g[1] ** 2 + g[2] ** 2)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _squeeze(P, F, i, j):  # pragma: no cover - compiled
    """(sigma, tan theta_i, tan theta_j) of the squeeze of the pair (i, j); sigma 0 when it cannot push."""
    u = _lin(1.0, _row(P, j), -1.0, _row(P, i))
    ci, cj = _dot(u, _row(F[i], 0)), -_dot(u, _row(F[j], 0))   # F[i, 0] = -n_i
    size = np.sqrt(_dot(u, u))
    ci, cj = ci / size, cj / size
    sigma = 1.0 if ci > 0.0 else -1.0
    ci, cj = sigma * ci, sigma * cj
    if not (ci > 0.0 and cj > 0.0):
        return 0.0, np.inf, np.inf
    return sigma, np.sqrt(max(1.0 - ci * ci, 0.0)) / ci, np.sqrt(max(1.0 - cj * cj, 0.0)) / cj


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _witness(P, F, i, j, k, sigma, x):  # pragma: no cover - compiled
    """Fill x (9,) with the squeeze of (i, j) plus a trace of the edge squeezes loading k; False when
    no edge squeeze pushes at k."""
    pi, pj, pk = _row(P, i), _row(P, j), _row(P, k)
    u = _lin(1.0, pj, -1.0, pi)
    u = _lin(sigma / np.sqrt(_dot(u, u)), u, 0.0, u)
    N = _cross(_lin(1.0, pj, -1.0, pi), _lin(1.0, pk, -1.0, pi))
    inward = _row(F[k], 0)
    q = _lin(1.0, inward, -_dot(inward, N) / _dot(N, N), N)
    q2 = _dot(q, q)
    if not q2 > 0.0:
        return False
    ok, bi, bj, e1, e2 = _edge_coefficients(pi, pj, pk, q)   # the edge tensions
    if not ok:
        return False
    eps = EPS_SHARE * 2.0 / q2
    fi = _lin(1.0, u, -eps * bi, e1)
    fj = _lin(-1.0, u, -eps * bj, e2)
    fk = _lin(eps * bi, e1, eps * bj, e2)
    for c, f in ((i, fi), (j, fj), (k, fk)):
        loc = _local(F, c, f)
        x[3 * c], x[3 * c + 1], x[3 * c + 2] = loc[0], loc[1], loc[2]
    return True


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _certificate(P, F, a, b, k, sigma_a, mu, cw):  # pragma: no cover - compiled
    """Fill cw (6,) with the twist of the module docstring for the limiting contact a; returns the
    margin ``h`` of its velocity at k in the dual cone (>= 0: a certificate at mu)."""
    pa, pb = _row(P, a), _row(P, b)
    u = _lin(1.0, pb, -1.0, pa)
    f = _lin(sigma_a / np.sqrt(_dot(u, u)), u, 0.0, u)      # the squeeze's force at a
    inward = _row(F[a], 0)
    tang = _lin(1.0, f, -_dot(f, inward), inward)
    tn = np.sqrt(_dot(tang, tang))
    if not tn > 0.0:
        return -np.inf
    V = _lin(mu, inward, -1.0 / tn, tang)
    d = _lin(1.0, pa, -1.0, pb)
    dd = _dot(d, d)
    ct0 = _lin(1.0 / dd, _cross(d, V), 0.0, d)
    axis = _lin(1.0 / np.sqrt(dd), d, 0.0, d)
    rel = _lin(1.0, _row(P, k), -1.0, pb)
    G0, G1 = _local(F, k, _cross(ct0, rel)), _local(F, k, _cross(axis, rel))
    beta, h = _deepest(G0, G1, mu)
    ct = _lin(1.0, ct0, beta, axis)
    cf = _cross(pb, ct)          # -ct x p_b
    for r in range(3):
        cw[r] = cf[r]
        cw[3 + r] = ct[r]
    return h


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def pair_bracket(P, F, x_out, c_out):  # pragma: no cover - compiled
    """The best pair (module docstring) of three point contacts at P (3, 3) with frames F (3, 3, 3)
    (rows ``(-n, t1, t2)``): (mu_pair, found); x_out (9,) and c_out (6,) filled when found."""
    best = np.inf
    x = np.zeros(9)
    cw = np.zeros(6)
    for i, j, k in ((0, 1, 2), (0, 2, 1), (1, 2, 0)):
        sigma, ti, tj = _squeeze(P, F, i, j)
        if sigma == 0.0:
            continue
        mu = max(ti, tj)
        if not mu < best:
            continue
        a, b = (i, j) if ti >= tj else (j, i)
        if _certificate(P, F, a, b, k, sigma, mu, cw) < 0.0 or not _witness(P, F, i, j, k, sigma, x):
            continue
        best = mu
        x_out[:] = x
        c_out[:] = cw
    return best, best < np.inf
