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


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _cross(a, b):  # pragma: no cover - compiled
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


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
    g = G0 + beta * G1
    return beta, g[0] - mu * np.sqrt(g[1] ** 2 + g[2] ** 2)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _squeeze(P, F, i, j):  # pragma: no cover - compiled
    """(sigma, tan theta_i, tan theta_j) of the squeeze of the pair (i, j); sigma 0 when it cannot push."""
    u = P[j] - P[i]
    u = u / np.sqrt((u * u).sum())
    ci, cj = (u * F[i, 0]).sum(), -(u * F[j, 0]).sum()   # F[i, 0] = -n_i
    sigma = 1.0 if ci > 0.0 else -1.0
    ci, cj = sigma * ci, sigma * cj
    if not (ci > 0.0 and cj > 0.0):
        return 0.0, np.inf, np.inf
    return sigma, np.sqrt(max(1.0 - ci * ci, 0.0)) / ci, np.sqrt(max(1.0 - cj * cj, 0.0)) / cj


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _witness(P, F, i, j, k, sigma, x):  # pragma: no cover - compiled
    """Fill x (9,) with the squeeze of (i, j) plus a trace of the edge squeezes loading k; False when
    no edge squeeze pushes at k."""
    u = P[j] - P[i]
    u = sigma * u / np.sqrt((u * u).sum())
    N = _cross(P[j] - P[i], P[k] - P[i])
    N = N / np.sqrt((N * N).sum())
    inward = F[k, 0]
    q = inward - (inward * N).sum() * N
    q2 = (q * q).sum()
    if not q2 > 0.0:
        return False
    # q = b_i (p_i - p_k) + b_j (p_j - p_k): the edge tensions, from the 2 x 2 normal equations
    e1, e2 = P[i] - P[k], P[j] - P[k]
    a11, a12, a22 = (e1 * e1).sum(), (e1 * e2).sum(), (e2 * e2).sum()
    r1, r2 = (e1 * q).sum(), (e2 * q).sum()
    det = a11 * a22 - a12 * a12
    if not det > 0.0:
        return False
    bi, bj = (a22 * r1 - a12 * r2) / det, (a11 * r2 - a12 * r1) / det
    eps = EPS_SHARE * 2.0 / q2
    forces = np.zeros((3, 3))
    forces[i] = u - eps * bi * e1
    forces[j] = -u - eps * bj * e2
    forces[k] = eps * (bi * e1 + bj * e2)
    for c in range(3):
        for r in range(3):
            x[3 * c + r] = (F[c, r] * forces[c]).sum()
    return True


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _certificate(P, F, a, b, k, sigma_a, mu, cw):  # pragma: no cover - compiled
    """Fill cw (6,) with the twist of the module docstring for the limiting contact a; returns the
    margin ``h`` of its velocity at k in the dual cone (>= 0: a certificate at mu)."""
    u = P[b] - P[a]
    f = sigma_a * u / np.sqrt((u * u).sum())      # the squeeze's force at a
    inward = F[a, 0]
    tang = f - (f * inward).sum() * inward
    tn = np.sqrt((tang * tang).sum())
    if not tn > 0.0:
        return -np.inf
    V = mu * inward - tang / tn
    d = P[a] - P[b]
    dd = (d * d).sum()
    ct0 = _cross(d, V) / dd
    axis = d / np.sqrt(dd)
    rel = P[k] - P[b]
    A, B = _cross(ct0, rel), _cross(axis, rel)
    G0, G1 = np.zeros(3), np.zeros(3)
    for r in range(3):
        G0[r] = (F[k, r] * A).sum()
        G1[r] = (F[k, r] * B).sum()
    beta, h = _deepest(G0, G1, mu)
    ct = ct0 + beta * axis
    cf = -_cross(ct, P[b])
    cw[:3] = cf
    cw[3:] = ct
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
