"""The compiled kernel of :func:`graspopt.batch.distribute_forces` (numba): least total normal force.

Per grasp, with ``Wt`` the (6, n) basis of the scaled local variables ``y``
(:mod:`graspopt.batch._frames`) and ``w`` the external wrench (normalised
frame, unit length):

1. ``y_p`` solves ``Wt y = -w`` in the least-squares sense (the QR of
   :mod:`graspopt.batch._linalg`) and ``K`` spans ``ker Wt``: ``y = y_p + K v``
   balances for every ``v``.
2. **Phase 1** is the margin path of :mod:`graspopt.batch._kernel` on
   ``y_p + K v`` with the total normal force bounded by ``TOTAL_BOUND`` (a
   pseudo-contact), stopped as soon as every contact is strictly inside its
   cone; when its dual shows the best margin is below 0
   the wrench cannot be balanced, and ``c`` with ``Wt' c = lam`` (``c . w > 0``,
   ``Wt' c`` in every cone) is the certificate.
3. **Phase 2** minimises ``a . y`` (the total normal force) from there: damped
   Newton steps on ``t a . y - sum_i log q_i`` with a tangent predictor, to a
   duality gap below ``gap_stop`` (relative to the wrench).

The numpy checks of :mod:`graspopt.batch._distribute` judge every answer.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._kernel import (CENTRED, ILL, MAX_NEWTON, RANK_FLOOR, STALLED, T_GROWTH, _barrier, _cone_values, _max_step,
                      _newton_step, _path)
from ._linalg import _FAST, _apply_q, _apply_qt, _factored_solve, _qr_kernel, _rank_ratio, _solve_upper

TOTAL_BOUND = 1e4  # phase 1 keeps the total normal force below this many times the (unit) wrench
FEASIBLE = 0       # y balances the wrench inside every cone, near the least total normal force
INFEASIBLE = 1     # c separates: the wrench cannot be balanced


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _newton_min(E, c, q, t, obj, m, d, H, g, u, L, z, dz):  # pragma: no cover - compiled
    """Newton direction of t obj . v - sum log q_i(v) at cone values c, q; returns (decrement, ok)."""
    k = E.shape[1]
    _barrier(E, c, q, m, d, k, H, g, u)
    for j in range(k):
        g[j] -= t * obj[j]
    return _newton_step(H, g, L, z, dz)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _path_min(x0, E, obj, w, m, d, gap_stop, y, c, q):  # pragma: no cover - compiled
    """Minimise obj . v over the cones from the strictly feasible v = w (in place): (t, ok, steps)."""
    k = E.shape[1]
    nu = 2.0 * m
    t = 1.0
    H = np.zeros((k, k))
    L = np.zeros((k, k))
    g = np.zeros(k)
    u = np.zeros(k)
    z = np.zeros(k)
    dz = np.zeros(k)
    dz1 = np.zeros(k + 1)
    w_new = np.zeros(k)
    dy = np.zeros(x0.shape[0])
    _cone_values(x0, E, w, 0.0, m, d, y, c, q)
    steps = 0
    while steps < MAX_NEWTON:
        dec, ok = _newton_min(E, c, q, t, obj, m, d, H, g, u, L, z, dz)
        steps += 1
        if not ok:
            return t, False, steps
        if dec < CENTRED:
            if nu / t <= gap_stop:
                return t, True, steps
            # predictor along the central path: dv/dt = -H^-1 obj
            for j in range(k):
                g[j] = -obj[j]
            _factored_solve(L, g, z, dz)
            for j in range(k):
                dz1[j] = dz[j]
            t_new = T_GROWTH * t
            alpha = min(t_new - t, 0.9 * _max_step(E, c, dz1, m, d, dy))
            for _ in range(8):
                for j in range(k):
                    w_new[j] = w[j] + alpha * dz[j]
                if _cone_values(x0, E, w_new, 0.0, m, d, y, c, q):
                    w[:] = w_new
                    break
                alpha *= 0.5
            _cone_values(x0, E, w, 0.0, m, d, y, c, q)
            t = t_new
            continue
        for j in range(k):
            dz1[j] = dz[j]
        alpha = 1.0 if dec < 0.25 else 1.0 / (1.0 + dec)
        alpha = min(alpha, 0.99 * _max_step(E, c, dz1, m, d, dy))
        inside = False
        for _ in range(30):
            for j in range(k):
                w_new[j] = w[j] + alpha * dz[j]
            if _cone_values(x0, E, w_new, 0.0, m, d, y, c, q):
                inside = True
                break
            alpha *= 0.5
        if not inside:
            _cone_values(x0, E, w, 0.0, m, d, y, c, q)
            return t, False, steps
        w[:] = w_new
    return t, False, steps


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _particular(R, V, beta, wr, n, p):  # pragma: no cover - compiled
    """A particular solution of the balance: y_p = Q [z; 0] with R' z = -wr."""
    zz = np.zeros(p)
    for i in range(p):
        acc = -wr[i]
        for j in range(i):
            acc -= R[j, i] * zz[j]
        zz[i] = acc / R[i, i]
    yp = np.zeros(n)
    yp[:p] = zz
    _apply_q(V, beta, yp)
    return yp


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _phase1(yp, K, m, d, c, q):  # pragma: no cover - compiled
    """The largest margin over yp + K v on the contacts plus one pseudo-contact (Y - sum y_n - s, 0, ...)
    in the cone, i.e. a bound on the total normal force: without it an internal force on a cone's
    boundary makes the barrier unbounded where no internal force is strictly inside.  Returns
    (v, s, t, ok, steps), the contacts' cone values copied into c, q."""
    n, k0 = K.shape
    x1 = np.zeros(n + d)
    E1 = np.zeros((n + d, k0))
    x1[:n] = yp
    E1[:n] = K
    x1[n] = TOTAL_BOUND
    for i in range(m):
        x1[n] -= yp[i * d]
        for j in range(k0):
            E1[n, j] -= K[i * d, j]
    y1 = np.zeros(n + d)
    c1 = np.zeros((m + 1, d))
    q1 = np.zeros(m + 1)
    v, s, t, ok, steps = _path(x1, E1, m + 1, d, 1e-12, T_GROWTH, 1e-9, y1, c1, q1)
    c[:, :] = c1[:m]
    q[:] = q1[:m]
    return v, s, t, ok, steps


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _centre_dual(R, V, beta, c, q, t, m, d, p):  # pragma: no cover - compiled
    """The separating wrench read off the barrier's centre (cone values c, q at parameter t)."""
    lam = np.zeros(m * d)
    for i in range(m):
        scale = 2.0 / (t * q[i])
        lam[i * d] = scale * c[i, 0]
        for j in range(1, d):
            lam[i * d + j] = -scale * c[i, j]
    qr = _apply_qt(V, beta, lam)
    return _solve_upper(R, qr[:p])


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _one(Wt, wr, m, d, gap_stop, y_out, c_out):  # pragma: no cover - compiled
    """One grasp and unit wrench wr: fills y_out (n,) or c_out (6,); returns (status, steps)."""
    n = Wt.shape[1]
    p = Wt.shape[0]
    A = Wt.T.copy()
    for i in range(n):
        for j in range(p):
            if not np.isfinite(A[i, j]):
                return ILL, 0
    R, K, V, beta = _qr_kernel(A, p)
    if _rank_ratio(R) < RANK_FLOOR:
        return ILL, 0
    yp = _particular(R, V, beta, wr, n, p)
    k0 = n - p
    if k0 == 0:
        return STALLED, 0
    c = np.zeros((m, d))
    q = np.zeros(m)
    v, s, t, ok, steps = _phase1(yp, K, m, d, c, q)
    if not ok:
        return STALLED, steps
    if s > 1e-9 or not np.isfinite(t):   # strictly feasible: phase 2 from here
        obj = np.zeros(k0)
        for j in range(k0):
            acc = 0.0
            for i in range(m):
                acc += K[i * d, j]
            obj[j] = acc
        y = np.zeros(n)
        t2, ok2, steps2 = _path_min(yp, K, obj, v, m, d, gap_stop, y, c, q)
        y_out[:] = y
        return (FEASIBLE if ok2 else STALLED), steps + steps2
    # the best margin is not positive: the dual at the centre separates
    c_out[:] = _centre_dual(R, V, beta, c, q, t, m, d, p)
    return INFEASIBLE, steps


@njit(cache=True, parallel=True, error_model="numpy", fastmath=_FAST)
def distribute(Wt, wr, m, d, gap_stop):  # pragma: no cover - compiled
    """Every grasp of Wt (N, 6, n) with unit wrenches wr (N, 6): status (N,), y (N, n), c (N, 6), steps."""
    N, p, n = Wt.shape
    status = np.zeros(N, dtype=np.int64)
    y = np.zeros((N, n))
    c = np.zeros((N, p))
    steps = np.zeros(N, dtype=np.int64)
    for g in prange(N):
        st, ns = _one(Wt[g], wr[g], m, d, gap_stop, y[g], c[g])
        status[g] = st
        steps[g] = ns
    return status, y, c, steps
