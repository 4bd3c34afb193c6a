"""The compiled kernel of :mod:`graspopt.batch`: one force-closure margin program per grasp, in numba.

Per grasp, with ``Wt`` the (6, n) wrench basis of the *scaled* local
variables ``y`` (normal force, tangential force over ``mu``, torsional
moment over the torsion length, per contact; so every cone is the standard
second-order cone ``y_0 >= ||y_1:||``):

1. **Kernel.**  A Householder QR of ``Wt'`` gives ``R`` (6 x 6) and an
   orthonormal basis ``K`` of ``ker Wt``.  ``1 / (||R||_F ||R^-1||_F)`` is a
   lower bound on ``sigma_min / sigma_max`` of the basis: the grasp has full
   rank for certain when it exceeds ``RANK_FLOOR`` (else the grasp is left
   to the single-grasp path).  Three or four point contacts with friction take
   ``K`` from the pair compressions and the rank bound from the Gram matrix
   instead (:mod:`graspopt.batch._pairs`), where those tests are certain.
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
5. **Verdict only** (``decide > 0``, ``quick``): the path stops at the first
   iterate with ``m s > tol`` (a witness; ``x0`` itself often is one), or at the
   first whose barrier dual, made orthogonal to ``ker Wt``, lies strictly in
   every cone (a separating wrench, often already at the start); it starts at
   ``t = T_START_QUICK nu``.

Nothing here is trusted: :mod:`graspopt.batch._certify` (force closure) and
:mod:`graspopt.batch._check` (the other analyses) measure every witness and
certificate again from the input arrays before a verdict is returned.

numba's disk cache (``cache=True``) does not notice edits to the functions
this module calls in :mod:`graspopt.batch._linalg` or ``_coords``: after changing those,
delete ``graspopt/batch/__pycache__`` (or set ``NUMBA_CACHE_DIR``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._coords import (DECIDED, ILL, NO_INTERNAL, RANK_FLOOR, STALLED, _dual_separates, _kernel_coordinates,
                      _single_point_kernel)
from ._linalg import _FAST, _apply_qt, _cholesky_solve, _factored_solve, _solve_upper_into
from ._pairs import gram_solve, pair_coordinates

__all__ = ["DECIDED", "ILL", "NO_INTERNAL", "RANK_FLOOR", "STALLED", "margins", "workspace"]

T_START = 10.0         # first barrier parameter, in units of nu (about 10% fewer Newton steps than 1)
T_START_QUICK = 1000.0  # ... in verdict-only mode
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


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _lowest_gap(c, q, m, s):  # pragma: no cover - compiled
    """The smallest cone margin ``c_i0 + s - sqrt(c_i0^2 - q_i)`` over the contacts (cone values c, q of
    the point at slack s)."""
    low = np.inf
    for i in range(m):
        low = min(low, c[i, 0] + s - np.sqrt(max(c[i, 0] * c[i, 0] - q[i], 0.0)))
    return low


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _step_inside(x0, E, w, s, dz, alpha, tries, m, d, y, c, q, w_new):  # pragma: no cover - compiled
    """Move (w, s) by alpha dz, the step halved up to ``tries`` times until strictly inside every cone:
    (s, moved) with w updated in place; y, c, q hold the cone values of the point returned."""
    k = w.shape[0]
    for _ in range(tries):
        for j in range(k):
            w_new[j] = w[j] + alpha * dz[j]
        s_new = s + alpha * dz[k]
        if _cone_values(x0, E, w_new, s_new, m, d, y, c, q):
            w[:] = w_new
            return s_new, True
        alpha *= 0.5
    _cone_values(x0, E, w, s, m, d, y, c, q)
    return s, False


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _predict(x0, E, w, s, t, t_new, L, m, d, y, c, q, g, z, dz, w_new, dy):  # pragma: no cover - compiled
    """Predictor: move (w, s) along the tangent of the central path, dz/dt = H^-1 e_s (H factored in L),
    towards t_new, the step halved until strictly inside; returns s (w, y, c, q of the new point)."""
    k = w.shape[0]
    g[:] = 0.0
    g[k] = 1.0
    _factored_solve(L, g, z, dz)
    alpha = min(t_new - t, 0.9 * _max_step(E, c, dz, m, d, dy))
    return _step_inside(x0, E, w, s, dz, alpha, 8, m, d, y, c, q, w_new)[0]


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _damped_step(x0, E, w, s, dz, dec, m, d, y, c, q, w_new, dy):  # pragma: no cover - compiled
    """A damped Newton step (``1 / (1 + dec)`` while dec is large, halved until strictly inside):
    (s, ok) with w updated in place; y, c, q hold the new point's cone values."""
    alpha = 1.0 if dec < 0.25 else 1.0 / (1.0 + dec)
    alpha = min(alpha, 0.99 * _max_step(E, c, dz, m, d, dy))
    return _step_inside(x0, E, w, s, dz, alpha, 30, m, d, y, c, q, w_new)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _path(x0, E, m, d, gap_stop, growth, decide, y, c, q):  # pragma: no cover - compiled
    """:func:`_path_into` with its own scratch: (w, s, t, ok, Newton steps)."""
    k = E.shape[1]
    w = np.zeros(k)
    n = x0.shape[0]
    s, t, ok, steps = _path_into(x0, E, m, d, gap_stop, growth, decide, y, c, q, w, np.zeros((k + 1, k + 1)),
                                 np.zeros((k + 1, k + 1)), np.zeros(k + 1), np.zeros(k + 1), np.zeros(k + 1),
                                 np.zeros(k + 1), np.zeros(k), np.zeros(n), False, np.zeros((n, 0)), np.zeros(n),
                                 np.zeros(n), np.zeros(n), np.zeros(0))
    return w, s, t, ok, steps


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _path_into(x0, E, m, d, gap_stop, growth, decide, y, c, q, w, H, L, g, u, z, dz, w_new, dy,
               quick, K, a, lam, r, kr):  # pragma: no cover - compiled
    """The barrier path from a strictly feasible start: (s, t, ok, Newton steps), w filled; y, c, q hold the
    cone values of the returned point.  ``decide > 0``: stop as soon as ``s > decide`` (a witness of
    ``m s > tol``, with ``t = inf``) or, at a centred point, ``s + 2 nu / t <= decide``; ``quick``: also
    as soon as :func:`_dual_separates` (with ``t = 0``; r holds the certificate's ``Wt' c``).  The other
    arguments are scratch of the sizes :func:`workspace` gives."""
    k = E.shape[1]
    w[:] = 0.0
    _cone_values(x0, E, w, 0.0, m, d, y, c, q)
    low = _lowest_gap(c, q, m, 0.0)
    if decide > 0.0 and low > decide:
        return low, np.inf, True, 0
    s = low - 1.0 / m
    nu = 2.0 * m
    t = nu * (T_START_QUICK if quick else T_START)
    steps = 0
    polish = 0
    _cone_values(x0, E, w, s, m, d, y, c, q)
    while steps < MAX_NEWTON:
        if quick and _dual_separates(x0, K, a, c, q, m, d, lam, r, kr):
            return s, 0.0, True, steps
        dec, ok = _newton(E, c, q, t, m, d, H, g, u, L, z, dz)
        steps += 1
        if not ok:
            return s, t, False, steps
        if dec < CENTRED:
            if nu / t <= gap_stop or (decide > 0.0 and s + 2.0 * nu / t <= decide):
                if dec < POLISHED or polish >= MAX_POLISH:
                    return s, t, True, steps   # the numpy checks judge the result
                polish += 1   # centre tightly before leaving: the dual (certificate) is read off the centre
            else:
                t_new = growth * t
                s = _predict(x0, E, w, s, t, t_new, L, m, d, y, c, q, g, z, dz, w_new, dy)
                t = t_new
                continue
        s, inside = _damped_step(x0, E, w, s, dz, dec, m, d, y, c, q, w_new, dy)
        if not inside:
            return s, t, False, steps
        if decide > 0.0 and s > decide:
            return s, np.inf, True, steps
        if quick:   # the iterate's own margin is at least s, often above it
            own = _lowest_gap(c, q, m, s)
            if own > decide:
                return own, np.inf, True, steps
    return s, t, False, steps


@njit(cache=True)
def workspace(m, d):  # pragma: no cover - compiled
    """Scratch arrays of :func:`_solve_into` for grasps of m contacts with d variables each."""
    n, p = m * d, 6
    k0 = max(n - p, 0)
    k = max(k0 - 1, 0)
    return (np.zeros((n, p)), np.zeros(p), np.zeros((n, k0)), np.zeros(n), np.zeros(p), np.zeros(n),
            np.zeros(k0), np.zeros(n), np.zeros(k0), np.zeros(n), np.zeros((n, k)), np.zeros(n), np.zeros((m, d)),
            np.zeros(m), np.zeros(n), np.zeros(n), np.zeros(k), np.zeros((k + 1, k + 1)), np.zeros((k + 1, k + 1)),
            np.zeros(k + 1), np.zeros(k + 1), np.zeros(k + 1), np.zeros(k + 1), np.zeros(k), np.zeros(n),
            np.zeros((p, p)))


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _one(Wt, m, d, gap_stop, growth, decide, y_out, c_out):  # pragma: no cover - compiled
    """:func:`_solve_into` of the basis Wt (6, n) with its own scratch."""
    return _solve_into(Wt.T.copy(), m, d, gap_stop, growth, decide, False, workspace(m, d), y_out, c_out)


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _solve_into(A, m, d, gap_stop, growth, decide, quick, ws, y_out, c_out):  # pragma: no cover - compiled
    """One grasp from A = Wt' (n, 6; overwritten) with the scratch ws of :func:`workspace`: fills y_out (n,)
    and c_out (6,); returns (status, s, upper, Newton steps) with ``upper = s + 2 nu / t`` the bound on
    ``s*`` of an approximately centred point (0 where ``quick`` found a separating wrench on the way,
    see :func:`_path_into`)."""
    status = _kernel_coordinates(A, m, d, ws)
    return _solve_from(status, False, A, m, d, gap_stop, growth, decide, quick, ws, y_out, c_out)


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _solve_pairs_into(A, P, g, mu, F, m, d, gap_stop, growth, decide, quick, ws, y_out, c_out
                      ):  # pragma: no cover - compiled
    """:func:`_solve_into` for grasp g of P with its frames F, the kernel from pair compressions
    (:mod:`graspopt.batch._pairs`) where that route takes the grasp, else the QR."""
    status = pair_coordinates(A, P, g, mu, F, m, d, ws, ws[25])
    gram = status != ILL
    if not gram:
        status = _kernel_coordinates(A, m, d, ws)
    return _solve_from(status, gram, A, m, d, gap_stop, growth, decide, quick, ws, y_out, c_out)


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _certificate(gram, A, ws, r, c_out):  # pragma: no cover - compiled
    """c_out (6,) solving ``Wt' c = r`` (r (n,) in the row space, overwritten): with the Gram factor of
    the pair route, or the QR of A (R in its upper triangle, reflectors in ws)."""
    if gram:
        gram_solve(A, ws[25], r, ws[4], c_out)
    else:
        _apply_qt(ws[0], ws[1], r)
        _solve_upper_into(A, r, c_out)


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _solve_from(status, gram, A, m, d, gap_stop, growth, decide, quick, ws, y_out, c_out
                ):  # pragma: no cover - compiled
    """:func:`_solve_into` once the kernel coordinates are in ws (``status``; ``gram``: the pair route's)."""
    V, beta, K, e, xr, a, b, x0, v, _, E, y, c, q, lam, qa, w, H, L, g, u, z, dz, w_new, dy, _R = ws
    n = A.shape[0]
    if status == ILL:
        return ILL, np.nan, np.nan, 0
    s, upper, steps = -np.inf, -np.inf, 0
    if status == DECIDED and n - A.shape[1] == 1:
        y_out[:] = x0
        s = _single_point_kernel(x0, m, d, c, q, lam)
        upper = s
        _dual_residual(x0, lam, a, qa)
    elif status == DECIDED:
        s, t, ok, steps = _path_into(x0, E, m, d, gap_stop, growth, decide, y, c, q, w, H, L, g, u, z, dz,
                                     w_new, dy, quick, K, a, lam, qa, b)
        y_out[:] = y
        if not ok:
            return STALLED, s, np.nan, steps
        if not np.isfinite(t):   # stopped early at a witness: no dual
            return DECIDED, s, np.inf, steps
        upper = 0.0              # t == 0: stopped early at a separating wrench, qa holds Wt' c
        if t > 0.0:
            for i in range(m):
                scale = 2.0 / (t * q[i])
                lam[i * d] = scale * c[i, 0]
                for j in range(1, d):
                    lam[i * d + j] = -scale * c[i, j]
            upper = s + 2.0 * (2.0 * m) / t
            _dual_residual(x0, lam, a, qa)
    _certificate(gram, A, ws, qa, c_out)   # NO_INTERNAL: qa holds a
    return status, s, upper, steps


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _dual_residual(x0, lam, a, r):  # pragma: no cover - compiled
    """r = lam - (x0 . lam) a: the dual multipliers less their value, ``Wt' c`` of the separating wrench."""
    tau = 0.0
    for i in range(x0.shape[0]):
        tau += x0[i] * lam[i]
    for i in range(x0.shape[0]):
        r[i] = lam[i] - tau * a[i]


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
