"""The compiled kernel of :mod:`graspopt.batch`: one force-closure margin program per grasp, in numba.

Per grasp, with ``Wt`` the (6, n) wrench basis of the *scaled* local
variables ``y`` (normal force, tangential force over ``mu``, torsional
moment over the torsion length, per contact; so every cone is the standard
second-order cone ``y_0 >= ||y_1:||``):

1. **Kernel.**  A Householder QR of ``Wt'`` gives ``R`` (6 x 6) and an
   orthonormal basis ``K`` of ``ker Wt``.  ``1 / (||R||_F ||R^-1||_F)`` is a
   lower bound on ``sigma_min / sigma_max`` of the basis: the grasp has full
   rank for certain when it exceeds ``RANK_FLOOR`` (else the grasp is left
   to the single-grasp path).
2. **Coordinates.**  ``x0`` is the projection of the normal indicator ``a``
   onto ``ker Wt``, scaled to unit normal-force sum, and ``E`` an orthonormal
   basis of the directions of ``ker Wt`` with zero normal-force sum, so that
   ``y = x0 + E w`` balances and is normalised for every ``w``.  ``x0 = 0``
   (``a`` in the row space) means no internal force with positive normal
   force exists: ``Wt' c = a`` is then solved for the certificate.
3. **Barrier path.**  ``max s`` subject to ``(y_i - s e_0) in SOC`` for every
   contact: damped Newton steps on ``-t s - sum_i log((c_i0)^2 - ||c_i1:||^2)``
   (step ``1 / (1 + lambda)`` while the Newton decrement ``lambda`` is large,
   which keeps the iterate strictly feasible by self-concordance), ``t``
   multiplied by ``T_GROWTH`` once centred.  The start ``w = 0`` with ``s`` one
   below the smallest cone margin of ``x0`` is strictly feasible.
4. **Dual.**  At the centre for ``t``, ``lam_i = 2 J c_i / (t q_i)`` lies in
   the second-order cones, ``tau = x0 . lam`` is the dual value (``tau - s =
   2 m / t`` there), and ``c`` solving ``Wt' c = lam - tau a`` in the least
   squares sense is the separating wrench: ``Wt' c`` in every (self-dual)
   cone when ``tau <= 0``.

Nothing here is trusted: :mod:`graspopt.batch._check` re-measures every
witness and certificate in numpy before a verdict is returned.

numba's disk cache (``cache=True``) does not notice edits to the functions
this module calls in :mod:`graspopt.batch._linalg`: after changing those,
delete ``graspopt/batch/__pycache__`` (or set ``NUMBA_CACHE_DIR``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._linalg import _FAST, _apply_qt, _cholesky_solve, _factored_solve, _qr_kernel, _rank_ratio, _solve_upper

DECIDED = 0        # the path converged: y, s, tau, c are set
NO_INTERNAL = 1    # no internal force with positive normal force: c solves Wt' c = a
ILL = 2            # rank not certain, or a non-finite basis: left to the single-grasp path
STALLED = 3        # Newton failed to stay feasible or to converge: left to the single-grasp path

RANK_FLOOR = 1e-7      # certified sigma_min / sigma_max above which the basis has full rank for certain
T_START = 10.0         # first barrier parameter, in units of nu (about 10% fewer Newton steps than 1)
T_GROWTH = 10.0        # barrier parameter growth per centring (a tangent predictor follows the path)
MAX_NEWTON = 200       # Newton steps per grasp, over the whole path
CENTRED = 0.2          # Newton decrement below which an iterate counts as centred
POLISHED = 1e-7        # ... and at the end, where the dual multipliers are read off the centre
MAX_POLISH = 8         # Newton steps allowed for that last centring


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
def _path(x0, E, m, d, gap_stop, growth, decide, y, c, q):  # pragma: no cover - compiled
    """The barrier path from a strictly feasible start: (w, s, t, ok, Newton steps); y, c, q hold the
    cone values of the returned point.  ``decide > 0``: stop as soon as ``s > decide`` (a witness of
    ``m s > tol``, with ``t = inf``) or, at a centred point, ``s + 2 nu / t <= decide``."""
    k = E.shape[1]
    w = np.zeros(k)
    _cone_values(x0, E, w, 0.0, m, d, y, c, q)
    low = np.inf
    for i in range(m):
        low = min(low, c[i, 0] - np.sqrt(max(c[i, 0] * c[i, 0] - q[i], 0.0)))
    if decide > 0.0 and low > decide:
        return w, low, np.inf, True, 0
    s = low - 1.0 / m
    nu = 2.0 * m
    t = nu * T_START
    H = np.zeros((k + 1, k + 1))
    L = np.zeros((k + 1, k + 1))
    g = np.zeros(k + 1)
    u = np.zeros(k + 1)
    z = np.zeros(k + 1)
    dz = np.zeros(k + 1)
    w_new = np.zeros(k)
    dy = np.zeros(x0.shape[0])
    steps = 0
    polish = 0
    _cone_values(x0, E, w, s, m, d, y, c, q)
    while steps < MAX_NEWTON:
        dec, ok = _newton(E, c, q, t, m, d, H, g, u, L, z, dz)
        steps += 1
        if not ok:
            return w, s, t, False, steps
        if dec < CENTRED:
            if nu / t <= gap_stop or (decide > 0.0 and s + 2.0 * nu / t <= decide):
                if dec < POLISHED or polish >= MAX_POLISH:
                    return w, s, t, True, steps   # the numpy checks judge the result
                polish += 1   # centre tightly before leaving: the dual (certificate) is read off the centre
            else:
                # predictor: the tangent of the central path, dz/dt = H^-1 e_s (H factored in L), to t growth
                g[:] = 0.0
                g[k] = 1.0
                _factored_solve(L, g, z, dz)
                t_new = growth * t
                alpha = min(t_new - t, 0.9 * _max_step(E, c, dz, m, d, dy))
                for _ in range(8):
                    for j in range(k):
                        w_new[j] = w[j] + alpha * dz[j]
                    s_new = s + alpha * dz[k]
                    if _cone_values(x0, E, w_new, s_new, m, d, y, c, q):
                        w[:] = w_new
                        s = s_new
                        break
                    alpha *= 0.5
                _cone_values(x0, E, w, s, m, d, y, c, q)
                t = t_new
                continue
        alpha = 1.0 if dec < 0.25 else 1.0 / (1.0 + dec)
        alpha = min(alpha, 0.99 * _max_step(E, c, dz, m, d, dy))
        inside = False
        for _ in range(30):
            for j in range(k):
                w_new[j] = w[j] + alpha * dz[j]
            s_new = s + alpha * dz[k]
            if _cone_values(x0, E, w_new, s_new, m, d, y, c, q):
                inside = True
                break
            alpha *= 0.5
        if not inside:
            _cone_values(x0, E, w, s, m, d, y, c, q)
            return w, s, t, False, steps
        w[:] = w_new
        s = s_new
        if decide > 0.0 and s > decide:
            return w, s, np.inf, True, steps
    return w, s, t, False, steps


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _one(Wt, m, d, gap_stop, growth, decide, y_out, c_out):  # pragma: no cover - compiled
    """One grasp: fills y_out (n,) and c_out (6,); returns (status, s, upper, Newton steps) with
    ``upper = s + 2 nu / t`` the bound on ``s*`` of an approximately centred point."""
    n = Wt.shape[1]
    p = Wt.shape[0]
    A = Wt.T.copy()
    for i in range(n):
        for j in range(p):
            if not np.isfinite(A[i, j]):
                return ILL, np.nan, np.nan, 0
    R, K, V, beta = _qr_kernel(A, p)
    if _rank_ratio(R) < RANK_FLOOR:
        return ILL, np.nan, np.nan, 0
    a = np.zeros(n)
    for i in range(m):
        a[i * d] = 1.0
    k0 = n - p
    b = np.zeros(k0)
    for j in range(k0):
        acc = 0.0
        for i in range(n):
            acc += K[i, j] * a[i]
        b[j] = acc
    nb2 = 0.0
    for j in range(k0):
        nb2 += b[j] * b[j]
    if nb2 <= 1e-24 * n:
        qa = _apply_qt(V, beta, a.copy())
        c = _solve_upper(R, qa[:p])
        c_out[:] = c
        return NO_INTERNAL, -np.inf, -np.inf, 0
    x0 = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for j in range(k0):
            acc += K[i, j] * b[j]
        x0[i] = acc / nb2
    # E = K H[:, 1:] with H the reflector taking b to -sign(b_0) ||b|| e_1
    nb = np.sqrt(nb2)
    v = b.copy()
    v[0] += nb if b[0] >= 0.0 else -nb
    vv = 0.0
    for j in range(k0):
        vv += v[j] * v[j]
    Kv = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for j in range(k0):
            acc += K[i, j] * v[j]
        Kv[i] = acc
    E = np.zeros((n, k0 - 1))
    for i in range(n):
        for j in range(1, k0):
            E[i, j - 1] = K[i, j] - 2.0 * Kv[i] * v[j] / vv
    y = np.zeros(n)
    c = np.zeros((m, d))
    q = np.zeros(m)
    lam = np.zeros(n)
    if k0 == 1:
        # the kernel is x0 alone: s* is its smallest cone margin, and the dual is the (unit axis) normal
        # of that contact's cone at x0
        y_out[:] = x0
        _cone_values(x0, E, np.zeros(0), 0.0, m, d, y, c, q)
        s, jmin = np.inf, 0
        for i in range(m):
            si = c[i, 0] - np.sqrt(max(c[i, 0] * c[i, 0] - q[i], 0.0))
            if si < s:
                s, jmin = si, i
        tn = np.sqrt(max(c[jmin, 0] * c[jmin, 0] - q[jmin], 0.0))
        lam[jmin * d] = 1.0
        for j in range(1, d):
            lam[jmin * d + j] = -c[jmin, j] / tn if tn > 0.0 else 0.0
        upper, steps = s, 0
    else:
        w, s, t, ok, steps = _path(x0, E, m, d, gap_stop, growth, decide, y, c, q)
        y_out[:] = y
        if not ok:
            return STALLED, s, np.nan, steps
        if not np.isfinite(t):   # stopped early at a witness: no dual
            return DECIDED, s, np.inf, steps
        for i in range(m):
            scale = 2.0 / (t * q[i])
            lam[i * d] = scale * c[i, 0]
            for j in range(1, d):
                lam[i * d + j] = -scale * c[i, j]
        upper = s + 2.0 * (2.0 * m) / t
    tau = 0.0
    for i in range(n):
        tau += x0[i] * lam[i]
    r = lam - tau * a
    qr = _apply_qt(V, beta, r)
    c_out[:] = _solve_upper(R, qr[:p])
    return DECIDED, s, upper, steps


@njit(cache=True, parallel=True, error_model="numpy", fastmath=_FAST)
def margins(Wt, m, d, gap_stop, growth=T_GROWTH, decide=0.0):  # pragma: no cover - compiled
    """Every grasp of Wt (N, 6, n): status (N,), s (N,), upper (N,), y (N, n), c (N, 6), Newton steps (N,)."""
    N, p, n = Wt.shape
    status = np.zeros(N, dtype=np.int64)
    s = np.zeros(N)
    tau = np.zeros(N)
    y = np.zeros((N, n))
    c = np.zeros((N, p))
    steps = np.zeros(N, dtype=np.int64)
    for g in prange(N):
        st, sg, tg, ns = _one(Wt[g], m, d, gap_stop, growth, decide, y[g], c[g])
        status[g] = st
        s[g] = sg
        tau[g] = tg
        steps[g] = ns
    return status, s, tau, y, c, steps
