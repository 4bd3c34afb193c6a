"""The compiled search of :func:`graspopt.batch.min_friction`: one barrier path per grasp whose friction
coefficient follows Newton's estimate of ``mu*`` as the path is traced.

Per grasp, in the normalised frame with the *unscaled* local forces ``x = (f_n, f_t[, tau])``:

1. **Kernel, once.**  A Householder QR of the wrench basis ``W'`` gives ``x0`` (internal force with unit
   normal sum) and ``E`` (the kernel directions with zero normal sum), as in the force-closure kernel;
   they do not depend on the friction coefficient.
2. **Margin program at ``nu = 1 / mu``.**  With the scale ``D(nu) = diag(1, nu, nu[, 1 / gamma])`` the
   scaled forces ``y = D x`` have the standard second-order cones, and ``max s`` subject to ``y_i(w) - s e_0
   in SOC`` is the barrier problem of the force-closure kernel over ``x0s = D x0``, ``Es = D E``.
3. **Moving trial.**  At every centre of the barrier path (parameter ``t``) the dual ``lam_i = 2 J c_i /
   (t q_i)`` gives the dual wrench (``W' c = D (lam - tau a)`` in the least-squares sense, ``tau = x0s .
   lam``) and the envelope slope ``d s* / d nu = sum_i lam_i,t . x_i,t``; the primal point ``x0 + E w``
   and the dual wrench give the two bracket ends (their exact roots, as :mod:`graspopt.batch._min_friction`
   computes them again in numpy).  ``nu`` then moves to Newton's estimate ``nu - s / slope`` (kept inside
   the bracket), the margin ``s`` drops where the new cones cut the point off, and the path goes on
   with ``t`` multiplied by ``T_GROWTH``: one path replaces a full barrier solve per trial.

Before the path (and before the kernel's QR, which only the path needs), three point contacts try
the closed forms of :mod:`graspopt.batch._mf_plane` (the contacts' plane: the contact whose normal
leans furthest off it limits) and :mod:`graspopt.batch._mf_pairs` (the optimum squeezes one pair);
from the centres with a small duality gap, point contacts try Newton on the optimality conditions (:mod:`graspopt.batch._mf_polish`), which ends on both bracket ends to rounding.
The search stops when the bracket is below the target; its witness and certificate are returned for
the numpy checks, which decide everything (nothing here is trusted).

The bracket ends of a primal point and a dual wrench, and the polish tries, are in
:mod:`graspopt.batch._mf_ends`.

numba's disk cache (``cache=True``) does not notice edits to the functions this module calls in
other modules (``_kernel``, ``_mf_ends``, ``_mf_pairs``, ``_mf_plane``, ``_mf_polish``, ``_linalg``): after
changing those, delete ``graspopt/batch/__pycache__`` (or set ``NUMBA_CACHE_DIR``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._linalg import _FAST, _apply_qt, _qr_kernel, _rank_ratio, _solve_upper
from ._kernel import _cone_values, _damped_step, _newton, _predict
from ._mf_pairs import pair_bracket
from ._mf_plane import plane_bracket, spread
from ._mf_ends import _certificate_root, _settled, _take, _try_polish, _witness_root

SETTLED = 0        # the bracket is below the target: x (witness) and c (certificate) are set
UNSETTLED = 1      # not settled within the budget (x, c hold the best ends found, if any)
ILL = 2            # rank not certain, no internal force, or non-finite input: the caller's other paths

RANK_FLOOR = 1e-7      # as the force-closure kernel: certified sigma_min / sigma_max for full rank
T_START = 10.0         # first barrier parameter, in units of the barrier's complexity 2 m
T_GROWTH = 10.0        # barrier parameter growth per centre
T_LAST = 1e-13         # the path stops once 2 m / t is below this (the dual has lost its accuracy)
MAX_NEWTON = 160       # Newton steps per grasp
CENTRED = 0.2          # Newton decrement below which an iterate counts as centred
POLISHED = 1e-6        # decrement at which the bracket ends are read once t is large
GROWTH = 8.0           # largest factor of one trial move while one end of the bracket is unknown
PAD = 1e-3             # Newton trials stay this fraction of the bracket's log-width inside it
POLISH_GAP = 0.2       # point contacts: from centres with 2 m / t below this, Newton on the optimality conditions
FINAL_AFTER = 5        # trials after which the trial holds just below the upper end
FINAL_SHARE = 0.125    # ... by this share of the caller's relative gap
MAX_POLISHES = 4       # polishes per grasp


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _kernel_basis(W, m, d):  # pragma: no cover - compiled
    """(ok, R, V, beta, x0, E) of the unscaled basis W (6, n); ok False for an uncertain rank or no
    internal force with positive normal sum."""
    p, n = W.shape
    A = W.T.copy()
    R, K, V, beta = _qr_kernel(A, p)
    k0 = n - p
    x0 = np.zeros(n)
    E = np.zeros((n, max(k0 - 1, 0)))
    if _rank_ratio(R) < RANK_FLOOR or k0 < 2:
        return False, R, V, beta, x0, E
    b = np.zeros(k0)
    nb2 = 0.0
    for j in range(k0):
        for i in range(m):
            b[j] += K[i * d, j]
        nb2 += b[j] * b[j]
    if nb2 <= 1e-24 * n:
        return False, R, V, beta, x0, E
    for i in range(n):
        acc = 0.0
        for j in range(k0):
            acc += K[i, j] * b[j]
        x0[i] = acc / nb2
    # E = K H[:, 1:] with H the reflector taking b to -sign(b_0) ||b|| e_1 (orthonormal, zero normal sum)
    nb = np.sqrt(nb2)
    v = b.copy()
    v[0] += nb if b[0] >= 0.0 else -nb
    vv = 0.0
    for j in range(k0):
        vv += v[j] * v[j]
    for i in range(n):
        kv = 0.0
        for j in range(k0):
            kv += K[i, j] * v[j]
        for j in range(1, k0):
            E[i, j - 1] = K[i, j] - 2.0 * kv * v[j] / vv
    return True, R, V, beta, x0, E


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _scale(nu, gamma, m, d, x0, E, sc, x0s, Es):  # pragma: no cover - compiled
    """Fill sc = diag of D(nu), x0s = D x0, Es = D E."""
    for i in range(m):
        sc[i * d] = 1.0
        for j in range(1, min(d, 3)):
            sc[i * d + j] = nu
        if d == 4:
            sc[i * d + 3] = 1.0 / gamma[i]
    for i in range(x0.shape[0]):
        x0s[i] = sc[i] * x0[i]
        for j in range(E.shape[1]):
            Es[i, j] = sc[i] * E[i, j]


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _dual(x0s, sc, c, q, t, m, d, V, beta, R, x, lam, r):  # pragma: no cover - compiled
    """At a centre: (tau, slope, cw) with lam (n,) the dual, cw (6,) the dual wrench (unscaled basis)
    and slope the envelope derivative ``d s* / d nu`` against the unscaled forces x."""
    n = x0s.shape[0]
    for i in range(m):
        scale = 2.0 / (t * q[i])
        lam[i * d] = scale * c[i, 0]
        for j in range(1, d):
            lam[i * d + j] = -scale * c[i, j]
    tau = 0.0
    slope = 0.0
    for i in range(n):
        tau += x0s[i] * lam[i]
    for i in range(m):
        for j in range(1, min(d, 3)):
            slope += lam[i * d + j] * x[i * d + j]
    for i in range(n):
        r[i] = sc[i] * lam[i]
    for i in range(m):
        r[i * d] -= tau
    qr = _apply_qt(V, beta, r)
    cw = _solve_upper(R, qr[:R.shape[0]])
    return tau, slope, cw


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _next_mu(mu, est, lo, hi):  # pragma: no cover - compiled
    """Next trial coefficient from the current one, Newton's estimate (NaN without one) and the
    bracket [lo, hi]: the estimate when it stays inside (and within GROWTH of mu), else a safe step."""
    both = lo > 0.0 and hi < np.inf
    if both:
        ratio = hi / lo
        pad = ratio ** PAD
        if est > lo * pad and est < hi / pad and est < GROWTH * mu and est > mu / GROWTH:
            return est
        if est > lo and est < hi:
            return min(max(est, lo * pad), hi / pad)
        return np.sqrt(lo * hi)
    if hi == np.inf:
        if est > max(mu, lo) and est < GROWTH * mu:
            return est
        if est > lo and est < mu and est > mu / GROWTH:
            return est
        return GROWTH * max(mu, lo)
    if est < min(mu, hi) and est > mu / GROWTH:
        return est
    return min(mu, hi) / GROWTH


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _recut(x0s, Es, w, s, m, d, y, c, q):  # pragma: no cover - compiled
    """After a change of the scale: the margin s, lowered (by the smallest cone's old room) where the new
    cones cut the point (w, s) off; y, c, q hold the cone values of the returned point."""
    room = np.inf
    for i in range(m):
        room = min(room, c[i, 0] - np.sqrt(max(c[i, 0] * c[i, 0] - q[i], 0.0)))
    if _cone_values(x0s, Es, w, s, m, d, y, c, q):
        return s
    low = np.inf
    for i in range(m):
        low = min(low, c[i, 0] + s - np.sqrt(max(c[i, 0] * c[i, 0] - q[i], 0.0)))
    s = low - max(room, 1e-300)
    _cone_values(x0s, Es, w, s, m, d, y, c, q)
    return s


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _finite(W):  # pragma: no cover - compiled
    p, n = W.shape
    for i in range(p):
        for j in range(n):
            if not np.isfinite(W[i, j]):
                return False
    return True


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _closed_form(W, gamma, P, F, m, d, rel_gap, ends, x_out, c_out):  # pragma: no cover - compiled
    """Three point contacts spread enough for a certain full rank (:func:`._mf_plane.spread`): ends
    tightened by the closed forms of the contacts' plane (:mod:`._mf_plane`) and of a squeezed pair
    (:mod:`._mf_pairs`); whether that settles the bracket."""
    if not spread(P)[1]:
        return False
    p, n = W.shape
    xp, cp, g = np.zeros(n), np.zeros(p), np.zeros(n)
    # the plane's first: where both close, its witness loads the limiting contact well, while the
    # squeeze's loads it with a trace whose root carries the rounding of that tiny force
    if plane_bracket(P, F, xp, cp)[1]:   # xp stays zero (no witness, root inf) unless found
        _take(W, gamma, m, d, xp, cp, ends, x_out, c_out, g)
        if _settled(ends, rel_gap):
            return True
    if pair_bracket(P, F, xp, cp)[1]:
        _take(W, gamma, m, d, xp, cp, ends, x_out, c_out, g)
    return _settled(ends, rel_gap)


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _path_space(n, m, d, k):  # pragma: no cover - compiled
    """Work space of one barrier path: (sc, x0s, Es), (y, c, q), (x, lam, r, g_w), (H, L, g, u, z, dz),
    (w, w_new, dy)."""
    return ((np.zeros(n), np.zeros(n), np.zeros((n, k))), (np.zeros(n), np.zeros((m, d)), np.zeros(m)),
            (np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)),
            (np.zeros((k + 1, k + 1)), np.zeros((k + 1, k + 1)), np.zeros(k + 1), np.zeros(k + 1),
             np.zeros(k + 1), np.zeros(k + 1)), (np.zeros(k), np.zeros(k), np.zeros(n)))


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _first_margin(x0s, Es, w, m, d, y, c, q):  # pragma: no cover - compiled
    """The path's first margin: 1 / m below the smallest cone room of the internal force x0 (w = 0)."""
    _cone_values(x0s, Es, w, 0.0, m, d, y, c, q)
    low = np.inf
    for i in range(m):
        low = min(low, c[i, 0] - np.sqrt(max(c[i, 0] * c[i, 0] - q[i], 0.0)))
    s = low - 1.0 / m
    _cone_values(x0s, Es, w, s, m, d, y, c, q)
    return s


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _centre_ends(W, gamma, m, d, x0, E, w, scaled, cones, dual, t, V, beta, R, ends, x_out, c_out
                 ):  # pragma: no cover - compiled
    """At a centre of the path: ends = [hi, lo] tightened by its primal point x0 + E w and its dual wrench;
    returns (tau, slope, witness root of the primal point) with lam (in ``dual``) the dual."""
    x0s, sc = scaled[1], scaled[0]
    c, q = cones[1], cones[2]
    x, lam, r, g_w = dual
    n, k = E.shape
    for i in range(n):
        x[i] = x0[i]
        for j in range(k):
            x[i] += E[i, j] * w[j]
    up = _witness_root(x, gamma, m, d)
    if up < ends[0]:
        ends[0] = up
        x_out[:] = x
    tau, slope, cw = _dual(x0s, sc, c, q, t, m, d, V, beta, R, x, lam, r)
    down = _certificate_root(W, cw, gamma, m, d, g_w)
    if down > ends[1]:
        ends[1] = down
        c_out[:] = cw
    return tau, slope, up


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _trial_after(mu, s, tau, slope, ends, trials, final, rel_gap):  # pragma: no cover - compiled
    """(next trial coefficient, final) after a centre: Newton's estimate kept inside the bracket, or, once
    the upper end has settled while the lower one lags, held just below the upper end."""
    if final:
        return mu, True
    hi, lo = ends[0], ends[1]
    if hi < np.inf and trials >= FINAL_AFTER:
        # the margin is negative just below hi, where the path's dual wrench becomes a certificate
        return hi / (1.0 + FINAL_SHARE * rel_gap), True
    est = np.nan
    if slope < 0.0:
        nu_est = 1.0 / mu - 0.5 * (s + tau) / slope
        est = 1.0 / nu_est if nu_est > 0.0 else np.inf
    return _next_mu(mu, est, lo, hi), False


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _trace(W, gamma, m, d, rel_gap, max_trials, max_steps, R, V, beta, x0, E, ends, x_out, c_out
           ):  # pragma: no cover - compiled
    """The barrier path with its moving trial (module docstring, steps 2-3) from the bracket ends;
    returns (settled, trials, Newton steps)."""
    n, k = E.shape
    scaled, cones, dual, newton, moves = _path_space(n, m, d, k)
    sc, x0s, Es = scaled
    y, c, q = cones
    H, L, g, u, z, dz = newton
    w, w_new, dy = moves
    mu = min(1.0, ends[0])
    _scale(1.0 / mu, gamma, m, d, x0, E, sc, x0s, Es)
    s = _first_margin(x0s, Es, w, m, d, y, c, q)
    nb = 2.0 * m
    t = nb * T_START
    trials, steps, polishes, final = 1, 0, 0, False
    while steps < max_steps:
        dec, ok = _newton(Es, c, q, t, m, d, H, g, u, L, z, dz)
        steps += 1
        if not ok:
            break
        if dec >= CENTRED or (nb / t < 1e-6 and dec >= POLISHED):
            s, ok = _damped_step(x0s, Es, w, s, dz, dec, m, d, y, c, q, w_new, dy)
            if not ok:
                break
            continue
        tau, slope, up = _centre_ends(W, gamma, m, d, x0, E, w, scaled, cones, dual, t, V, beta, R, ends,
                                      x_out, c_out)
        if _settled(ends, rel_gap):
            return True, trials, steps
        if d == 3 and nb / t <= POLISH_GAP and polishes < MAX_POLISHES:
            polishes += 1
            _try_polish(W, gamma, m, d, x0, E, w, up if np.isfinite(up) else mu, dual[1], R, V, beta, dual[0],
                        dual[2], ends, x_out, c_out, rel_gap)
            if _settled(ends, rel_gap):
                return True, trials, steps
        t_new = T_GROWTH * t
        if nb / t_new < T_LAST:
            break
        mu_new, final = _trial_after(mu, s, tau, slope, ends, trials, final, rel_gap)
        if mu_new != mu:
            if trials >= max_trials or not np.isfinite(mu_new):
                break
            trials += 1
            mu = mu_new
            _scale(1.0 / mu, gamma, m, d, x0, E, sc, x0s, Es)
            s = _recut(x0s, Es, w, s, m, d, y, c, q)
        else:
            s = _predict(x0s, Es, w, s, t, t_new, L, m, d, y, c, q, g, z, dz, w_new, dy)
        t = t_new
    return False, trials, steps


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _search_one(W, gamma, P, F, m, d, rel_gap, max_trials, max_steps, x_out, c_out):  # pragma: no cover - compiled
    """One grasp (module docstring; P (m, 3) normalised positions, F (m, 3, 3) contact frames), at most
    max_steps Newton steps: fills x_out (n,) and c_out (6,); returns (status, upper, lower, trials,
    Newton steps)."""
    if not _finite(W):
        return ILL, np.inf, 0.0, 0, 0
    ends = np.zeros(2)
    ends[0] = np.inf
    # the closed forms need no kernel basis: its QR only for the grasps they leave open
    if m == 3 and d == 3 and _closed_form(W, gamma, P, F, m, d, rel_gap, ends, x_out, c_out):
        return SETTLED, ends[0], ends[1], 0, 0
    ok, R, V, beta, x0, E = _kernel_basis(W, m, d)
    if not ok:
        return ILL, np.inf, 0.0, 0, 0
    up = _witness_root(x0, gamma, m, d)
    if up < ends[0]:
        ends[0] = up
        x_out[:] = x0
    settled, trials, steps = _trace(W, gamma, m, d, rel_gap, max_trials, max_steps, R, V, beta, x0, E, ends,
                                    x_out, c_out)
    return (SETTLED if settled else UNSETTLED), ends[0], ends[1], trials, steps


@njit(cache=True, parallel=True, error_model="numpy", fastmath=_FAST)
def search(W, gamma, P, F, m, d, rel_gap, max_trials):  # pragma: no cover - compiled
    """Every grasp of W (N, 6, n) (unscaled bases; gamma (N, m) normalised torsion lengths, unused for
    point contacts; P (N, m, 3) normalised positions and F (N, m, 3, 3) contact frames): status (N,),
    upper (N,), lower (N,), trials (N,), Newton steps (N,), witnesses
    x (N, n) and certificates c (N, 6) of the two ends."""
    N, p, n = W.shape
    status = np.zeros(N, dtype=np.int64)
    upper, lower = np.zeros(N), np.zeros(N)
    trials, steps = np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.int64)
    x, c = np.zeros((N, n)), np.zeros((N, p))
    for g in prange(N):
        st, hi, lo, tr, ns = _search_one(W[g], gamma[g], P[g], F[g], m, d, rel_gap, max_trials, MAX_NEWTON,
                                          x[g], c[g])
        status[g], upper[g], lower[g], trials[g], steps[g] = st, hi, lo, tr, ns
    return status, upper, lower, trials, steps, x, c
