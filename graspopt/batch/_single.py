"""One grasp through the compiled kernel, start to finish (numba, no thread launch, no GIL).

:func:`decide` builds the grasp's normalised-frame basis (:func:`graspopt.batch._bases.grasp_basis`),
solves its margin program (:func:`graspopt.batch._kernel._one`) and then checks the answer from the
basis alone, in code that shares nothing with the solver but the basis:

* a "yes" is a witness: local forces ``x`` (the solver's ``y`` times ``mu`` / the torsion length)
  with ``||W x||_inf <= EQ_RTOL ||x||_inf``, positive normal-force sum, and ``m min_i margin_i /
  sum f_n > tol`` recomputed here from the forces;
* a "no" is a unit wrench whose every contact wrench lies in its dual cone up to ``10 tol``
  (``g_n - ||(mu g_t, gamma g_tau)|| >= -10 tol``), with the path's bound ``m s* <= tol``.

These are the tests of :mod:`graspopt.batch._check`, per grasp.  Anything else (rank not certain,
friction or torsion outside the kernel's range, a check that fails, a margin within ``tol`` of the
boundary that the path cannot settle) returns :data:`UNDECIDED`, and the caller solves the grasp
with its general path.

Used by :func:`graspopt.force_closure` (see :mod:`graspopt.analysis._kernel_route`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._bases import grasp_basis
from ._check import EQ_RTOL
from ._frames import MU_RANGE, TORSION_RANGE
from ._kernel import DECIDED, NO_INTERNAL, T_GROWTH, _one

YES, NO, NONE, UNDECIDED = 0, 1, 2, 3   # verdicts of :func:`decide`


@njit(cache=True, nogil=True)
def _in_range(mu, gamma, d):  # pragma: no cover - compiled
    """Every ``mu`` 0 or in MU_RANGE; soft fingers: every ``mu`` positive and every normalised torsion
    length in TORSION_RANGE (the ranges of :mod:`graspopt.batch._frames`)."""
    for i in range(mu.shape[0]):
        if mu[i] != 0.0 and not (MU_RANGE[0] <= mu[i] <= MU_RANGE[1]):
            return False
        if d == 4 and (mu[i] == 0.0 or not (TORSION_RANGE[0] <= gamma[i] <= TORSION_RANGE[1])):
            return False
    return True


@njit(cache=True, nogil=True)
def _witness(basis, x, mu, gamma, m, d):  # pragma: no cover - compiled
    """``(m * min_i margin_i / sum f_n, balanced)`` of the local forces ``x`` (m d,)."""
    n = m * d
    big = 0.0
    for k in range(n):
        big = max(big, abs(x[k]))
    res = 0.0
    for r in range(6):
        acc = 0.0
        for k in range(n):
            acc += basis[r, k] * x[k]
        res = max(res, abs(acc))
    total = 0.0
    low = np.inf
    for i in range(m):
        fn = x[i * d]
        total += fn
        over = 0.0
        if d > 1:
            ft = math.sqrt(x[i * d + 1] ** 2 + x[i * d + 2] ** 2)
            if mu[i] > 0.0:
                over = ft / mu[i]
            elif ft > 0.0:
                over = np.inf
            if d == 4:
                over = math.sqrt(over * over + (x[i * d + 3] / gamma[i]) ** 2)
        low = min(low, fn - over)
    ok = total > 0.0 and res <= EQ_RTOL * big and math.isfinite(low)
    return (m * low / total if ok else -np.inf), ok


@njit(cache=True, nogil=True)
def _dual(basis, c, mu, gamma, m, d):  # pragma: no cover - compiled
    """The smallest dual-cone margin of the unit wrench ``c / ||c||`` (-inf for a zero or non-finite c)."""
    norm = 0.0
    for r in range(6):
        norm += c[r] * c[r]
    norm = math.sqrt(norm)
    if not (math.isfinite(norm) and norm > 0.0):
        return -np.inf
    low = np.inf
    for i in range(m):
        g = np.zeros(4)
        for j in range(d):
            acc = 0.0
            for r in range(6):
                acc += basis[r, i * d + j] * c[r]
            g[j] = acc / norm
        rest = 0.0
        if d > 1:
            rest = (mu[i] * g[1]) ** 2 + (mu[i] * g[2]) ** 2
            if d == 4:
                rest += (gamma[i] * g[3]) ** 2
        low = min(low, g[0] - math.sqrt(rest))
    return low


@njit(cache=True, nogil=True)
def _world_wrench(c, ref, centre, e):  # pragma: no cover - compiled
    """The normalised-frame wrench ``c`` as a unit world wrench with torques about ``ref``."""
    ct = np.empty(3)
    for a in range(3):
        ct[a] = math.ldexp(c[3 + a], -e)
    r = ref - centre
    w = np.empty(6)
    w[0] = c[0] + ct[1] * r[2] - ct[2] * r[1]
    w[1] = c[1] + ct[2] * r[0] - ct[0] * r[2]
    w[2] = c[2] + ct[0] * r[1] - ct[1] * r[0]
    w[3:] = ct
    big = np.abs(w).max()
    if big > 0.0:
        w /= big
        w /= math.sqrt((w * w).sum())
    return w


@njit(cache=True, nogil=True)
def decide(P, n, mu, tor, d, ref, rtol, gap_stop, tol):  # pragma: no cover - compiled
    """Force closure of one grasp: points ``P`` and unit outward normals ``n`` (m, 3), ``mu`` and
    torsion lengths ``tor`` (m,) in metres, ``d`` variables per contact (3 or 4), the certificate's torque
    reference ``ref`` (3,).

    Returns ``(verdict, margin, forces (m, 3), moments (m,), certificate (6,))``: world-frame witness
    forces per unit total normal force and the soft fingers' torsional moments (N m) for :data:`YES`,
    a unit world wrench the grasp cannot resist for :data:`NO` / :data:`NONE` (no internal force at
    all), nothing usable for :data:`UNDECIDED`.
    """
    m = P.shape[0]
    nv = m * d
    P3 = P.reshape((1, m, 3))
    n3 = n.reshape((1, m, 3))
    centre = np.zeros((1, 3))
    exponent = np.zeros(1, dtype=np.int64)
    frames = np.zeros((1, m, 3, 3))
    basis = np.zeros((1, 6, nv))
    scaled = np.zeros((1, 6, nv))
    gamma = np.zeros((1, m))
    forces = np.full((m, 3), np.nan)
    moments = np.full(m, np.nan)
    cert = np.full(6, np.nan)
    coincident = grasp_basis(P3, n3, mu.reshape((1, m)), tor.reshape((1, m)), d, 0, rtol, centre, exponent,
                             frames, basis, scaled, gamma)
    if coincident >= 0 or not _in_range(mu, gamma[0], d):
        return UNDECIDED, np.nan, forces, moments, cert
    y = np.zeros(nv)
    c = np.zeros(6)
    status, s, upper, _ = _one(scaled[0], m, d, gap_stop, T_GROWTH, 0.0, y, c)
    B = basis[0]
    if status == DECIDED:
        x = y.copy()
        for i in range(m):
            for j in range(1, d):
                x[i * d + j] *= mu[i] if j < 3 else gamma[0, i]
        margin, balanced = _witness(B, x, mu, gamma[0], m, d)
        if balanced and margin > tol:
            total = 0.0
            for i in range(m):
                total += x[i * d]
            for i in range(m):
                for a in range(3):
                    acc = 0.0
                    for j in range(min(d, 3)):
                        acc += x[i * d + j] * frames[0, i, j, a]
                    forces[i, a] = acc / total
                if d == 4:
                    moments[i] = math.ldexp(x[i * d + 3] / total, exponent[0])
            return YES, margin, forces, moments, cert
        if m * upper <= tol and _dual(B, c, mu, gamma[0], m, d) >= -10.0 * tol:
            return NO, m * s, forces, moments, _world_wrench(c, ref, centre[0], exponent[0])
    elif status == NO_INTERNAL and _dual(B, c, mu, gamma[0], m, d) >= -10.0 * tol:
        return NONE, -np.inf, forces, moments, _world_wrench(c, ref, centre[0], exponent[0])
    return UNDECIDED, np.nan, forces, moments, cert
