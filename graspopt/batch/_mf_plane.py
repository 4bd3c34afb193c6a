"""Closed-form brackets of the minimum friction of three point contacts held by the contacts' plane
(numba).

Every internal force of three non-collinear point contacts lies in their plane (the edge tensions
span the three-dimensional kernel of the wrench basis), so contact ``k`` can push inside its cone only
when ``mu`` exceeds the tangent of its normal's elevation off the plane, ``mu_k = |n_k . N| / |q_k|``
(``N`` the plane's unit normal, ``q_k`` the in-plane part of ``-n_k``).  With ``k`` the contact of the
largest ``mu_k``:

* **Certificate** (lower end ``mu_k``): the twist rotating about the line through the other two
  contacts, turning so that ``p_k`` moves along ``+-N`` into its contact: ``W_i' c`` is zero at the
  other two (idle) and on the boundary of the dual cone of ``k`` at ``mu_k``.
* **Witness** (upper end ``mu_k`` to rounding): at ``mu_k`` contact ``k`` takes only the force along
  ``q_k``; the edge tensions ``t_ki, t_kj`` giving it, plus a squeeze ``t`` of the other pair, load the
  other two contacts affinely in ``(eps, t)``, and each in-plane cone section (a sector of half-angle
  ``phi`` with ``cos phi = 1 / (|q| sqrt(1 + mu^2))``) is two half-planes in ``(eps, t)``.  The middle of
  their common arc (with ``eps > 0``), when it is not empty, gives every contact strictly inside its
  cone but ``k``, which lies on it.

Both ends are returned for the checks of the callers (nothing here is trusted).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._linalg import _FAST
from ._mf_pairs import _cross, _dot, _edge_coefficients, _lin, _local, _row

ARC_FLOOR = 1e-9       # the common arc's half-width (radians) below which no witness is taken
# the closed forms take a triangle only when |(p1 - p0) x (p2 - p0)| is at least this share of its longest
# edge squared (the sine of its smallest angle, about): then the wrench basis has full rank for certain,
# which a witness and a certificate alone do not show (thinner triangles go to the kernel's rank test)
SPREAD_FLOOR = 1e-6


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def spread(P):  # pragma: no cover - compiled
    """(unit normal of the plane of the three points P (3, 3), whether the triangle is spread enough for
    the closed forms: SPREAD_FLOOR)."""
    N = _cross(_lin(1.0, _row(P, 1), -1.0, _row(P, 0)), _lin(1.0, _row(P, 2), -1.0, _row(P, 0)))
    size = np.sqrt(_dot(N, N))
    edge = 0.0
    for i, j in ((0, 1), (0, 2), (1, 2)):
        e = _lin(1.0, _row(P, j), -1.0, _row(P, i))
        edge = max(edge, _dot(e, e))
    if not (size >= SPREAD_FLOOR * edge and size > 0.0 and np.isfinite(size)):
        return N, False
    return _lin(1.0 / size, N, 0.0, N), True


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _in_plane(F, i, N):  # pragma: no cover - compiled
    """(unit in-plane part of -n_i, its length, elevation tangent |n_i . N| / |q_i|) of contact i."""
    inward = _row(F[i], 0)
    z = _dot(inward, N)
    q = _lin(1.0, inward, -z, N)
    size = np.sqrt(_dot(q, q))
    if not size > 0.0:
        return q, 0.0, np.inf
    return _lin(1.0 / size, q, 0.0, q), size, abs(z) / size


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _clip(centre, half, alpha, beta):  # pragma: no cover - compiled
    """The arc (centre, half-width) of directions (cos psi, sin psi) cut by ``alpha cos + beta sin >= 0``
    (a half-circle about atan2(beta, alpha)); half < 0 when empty."""
    if not (alpha * alpha + beta * beta > 0.0):
        return centre, -1.0
    delta = np.arctan2(beta, alpha) - centre
    delta = (delta + np.pi) % (2.0 * np.pi) - np.pi
    lo = max(-half, delta - 0.5 * np.pi)
    hi = min(half, delta + 0.5 * np.pi)
    return centre + 0.5 * (lo + hi), 0.5 * (hi - lo)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _sector_cut(centre, half, A, B, qhat, N, size, mu):  # pragma: no cover - compiled
    """The arc cut by the cone section of a contact whose force is ``eps A + t B`` (in-plane part of -n
    along qhat with length size): its two edge half-planes at mu."""
    cos_phi = 1.0 / (size * np.sqrt(1.0 + mu * mu))
    if not cos_phi < 1.0:
        return centre, -1.0
    sin_phi = np.sqrt(1.0 - cos_phi * cos_phi)
    u = _cross(N, qhat)
    for sign in (1.0, -1.0):
        r = _lin(sin_phi, qhat, -sign * cos_phi, u)
        centre, half = _clip(centre, half, _dot(r, A), _dot(r, B))
        if half < 0.0:
            break
    return centre, half


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _certificate(P, F, i, j, k, N, cw):  # pragma: no cover - compiled
    """Fill cw (6,) with the twist about the line p_i p_j moving p_k into its contact along +-N."""
    pi = _row(P, i)
    e = _lin(1.0, _row(P, j), -1.0, pi)
    e = _lin(1.0 / np.sqrt(_dot(e, e)), e, 0.0, e)
    vel = _cross(e, _lin(1.0, _row(P, k), -1.0, pi))
    ct = _lin(1.0 if _dot(vel, _row(F[k], 0)) >= 0.0 else -1.0, e, 0.0, e)
    cf = _cross(pi, ct)          # velocity ct x (p - p_i)
    for r in range(3):
        cw[r] = cf[r]
        cw[3 + r] = ct[r]


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _witness(P, F, i, j, k, N, mu, x):  # pragma: no cover - compiled
    """Fill x (9,) with the witness of the module docstring at mu (k's force along its q); False when the
    common arc is empty or too thin."""
    pi, pj, pk = _row(P, i), _row(P, j), _row(P, k)
    qk = _in_plane(F, k, N)[0]
    ok, ti, tj, e1, e2 = _edge_coefficients(pi, pj, pk, qk)   # q_k = t_ki (p_i - p_k) + t_kj (p_j - p_k)
    if not ok:
        return False
    Ai, Aj = _lin(-ti, e1, 0.0, e1), _lin(-tj, e2, 0.0, e2)
    Bi = _lin(1.0, pj, -1.0, pi)
    Bj = _lin(-1.0, Bi, 0.0, Bi)
    centre, half = 0.0, 0.5 * np.pi        # eps = cos(psi) >= 0
    for c, A, B in ((i, Ai, Bi), (j, Aj, Bj)):
        qhat, size, _ = _in_plane(F, c, N)
        centre, half = _sector_cut(centre, half, A, B, qhat, N, size, mu)
        if not half > ARC_FLOOR:
            return False
    eps, t = np.cos(centre), np.sin(centre)
    for c, f in ((i, _lin(eps, Ai, t, Bi)), (j, _lin(eps, Aj, t, Bj)), (k, _lin(eps, qk, 0.0, qk))):
        loc = _local(F, c, f)
        x[3 * c], x[3 * c + 1], x[3 * c + 2] = loc[0], loc[1], loc[2]
    return True


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def plane_bracket(P, F, x_out, c_out):  # pragma: no cover - compiled
    """Three point contacts at P (3, 3) with frames F (3, 3, 3) (rows ``(-n, t1, t2)``): (mu_k, certificate
    found, witness found); c_out (6,) and x_out (9,) filled when found."""
    N, ok = spread(P)
    if not ok:
        return 0.0, False, False
    k, best = 0, -1.0
    for c in range(3):
        tk = _in_plane(F, c, N)[2]
        if tk > best:
            k, best = c, tk
    if not np.isfinite(best):
        return 0.0, False, False
    i, j = (k + 1) % 3, (k + 2) % 3
    _certificate(P, F, i, j, k, N, c_out)
    return best, True, _witness(P, F, i, j, k, N, best, x_out)
