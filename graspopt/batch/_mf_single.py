"""The compiled search of :mod:`graspopt.batch._mf_kernel` on one grasp, from its inputs to a checked bracket.

For :func:`graspopt.min_friction` (through :mod:`graspopt.analysis._mf_route`): one call, on the calling
thread, with no numpy between the steps.

1. The normalised frame, contact frames and *unscaled* wrench basis of the grasp (the arithmetic of
   :func:`graspopt.batch._fused._basis_into` at ``mu = 1``, torsion columns ``-n``: the basis of
   :mod:`graspopt.batch._frames`), with its check of the torsion range.
2. :func:`graspopt.batch._mf_kernel._search_one`.
3. The witness balanced to rounding (least-squares correction onto ``W x = 0``, as
   :func:`graspopt.batch._min_friction.balanced`), scaled to unit normal-force sum and mapped to world
   forces (and moments, N m); the dual wrench projected off its idle contacts (:func:`_purified`) and
   mapped to a unit world wrench about ``ref``.
4. Both ends measured again from the caller's arrays and that world answer by
   :mod:`graspopt.batch._mf_verify`, and the certificate's dual-cone margin at the lower end by
   :func:`graspopt.batch._certify.certificate_margin` (at least ``-atol``).

Only the ends of step 4 are returned as the bracket, and only when they do not cross beyond rounding
(:data:`CROSSING_RTOL`).  numba's disk cache does not notice edits to the
functions called here from other modules: after changing them, delete ``graspopt/batch/__pycache__``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._certify import certificate_margin
from ._fused import _basis_into, _world_wrench
from ._linalg import _FAST
from ._mf_kernel import ILL, SETTLED, _search_one
from ._mf_verify import IDLE_RTOL, certificate_root, witness_root

CHECK_FAILED = 3       # the search settled but a check rejected its answer
CROSSING_RTOL = 1e-12  # a lower end above the upper one by more than this (relative) is not rounding


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _inputs(P, n, tor, d, ranges, W, F, Pl, gamma):  # pragma: no cover - compiled
    """Fill W (6, m d), F (m, 3, 3), Pl (m, 3) and gamma (m,) of grasp 0; (centre (3,), exponent, ok)."""
    m = P.shape[1]
    A = np.zeros((m * d, 6))
    cx, cy, cz, e, ok = _basis_into(P, n, np.ones((1, m)), tor, 0, d, ranges, A, F)
    for i in range(m):
        if d == 4:
            # the unscaled torsion column: a unit moment about the inward normal
            A[i * d + 3, 3], A[i * d + 3, 4], A[i * d + 3, 5] = -n[0, i, 0], -n[0, i, 1], -n[0, i, 2]
        Pl[i, 0] = math.ldexp(P[0, i, 0] - cx, -e)
        Pl[i, 1] = math.ldexp(P[0, i, 1] - cy, -e)
        Pl[i, 2] = math.ldexp(P[0, i, 2] - cz, -e)
        gamma[i] = math.ldexp(tor[0, i], -e)
    W[:, :] = A.T
    centre = np.array([cx, cy, cz])
    return centre, e, ok


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _balance(W, x):  # pragma: no cover - compiled
    """x minus its least-squares correction onto ``W x = 0`` (unchanged where the solve is not finite)."""
    r = W @ x
    y = np.linalg.solve(W @ W.T, r)
    out = x - W.T @ y
    return out if np.isfinite(out).all() else x


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _purified(W, c, m, d):  # pragma: no cover - compiled
    """c projected off the wrench columns of its idle contacts (pairing below IDLE_RTOL of the largest),
    unit length: their pairings become zero to rounding, as the general path's certificates are
    (:func:`graspopt.cones.certificate_root`); c itself when no contact, or every one, is idle."""
    p, n = W.shape
    g = W.T @ c
    size = np.zeros(m)
    for i in range(m):
        size[i] = np.sqrt(np.sum(g[i * d:(i + 1) * d] ** 2))
    idle = size <= IDLE_RTOL * size.max()
    if not idle.any() or idle.all():
        return c
    # modified Gram-Schmidt on the idle columns (at most 6 independent), then c minus its part in their span
    Q = np.zeros((p, p))
    rank = 0
    out = c.copy()
    for col in range(n):
        if not idle[col // d] or rank == p:
            continue
        v = W[:, col].copy()
        scale = np.sqrt(np.dot(v, v))
        for j in range(rank):
            v -= np.dot(Q[j], v) * Q[j]
        norm = np.sqrt(np.dot(v, v))
        if norm > 1e-12 * scale:
            Q[rank] = v / norm      # rows: contiguous for np.dot
            out -= np.dot(Q[rank], out) * Q[rank]
            rank += 1
    norm = np.sqrt(np.dot(out, out))
    return out / norm if norm > 1e-12 else c


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _world_witness(x, F, d, e, f, tau):  # pragma: no cover - compiled
    """World forces f (m, 3) and moments tau (m,; soft, N m) of the local forces x, unit normal-force sum."""
    m = F.shape[0]
    total = 0.0
    for i in range(m):
        total += x[i * d]
    for i in range(m):
        for a in range(3):
            acc = 0.0
            for j in range(3):
                acc += x[i * d + j] * F[i, j, a]
            f[i, a] = acc / total
        if d == 4:
            tau[i] = math.ldexp(x[i * d + 3] / total, e)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def checked_ends(P, n, tor, ref, d, opts, f, tau, cert):  # pragma: no cover - compiled
    """Steps 1-4 (module docstring) on grasp 0 of P, n (1, m, 3), tor (1, m) with the ``opts`` of
    :func:`bracket`: (search status, upper, lower, trials), both ends measured by the checks (``inf`` and
    0 where none holds; the lower end 0 also where its certificate's margin is below ``-atol``), with f
    (m, 3), tau (m,) and cert (6,) the world witness and certificate."""
    m = P.shape[1]
    rel_gap, max_trials, max_steps, atol = opts[0], int(opts[1]), int(opts[2]), opts[3]
    ranges = np.array([1.0, 1.0, opts[4], opts[5]])
    W, F, Pl, gamma = np.zeros((6, m * d)), np.zeros((m, 3, 3)), np.zeros((m, 3)), np.zeros(m)
    centre, e, ok = _inputs(P, n, tor, d, ranges, W, F, Pl, gamma)
    if not ok:
        return ILL, np.inf, 0.0, 0
    x, c = np.zeros(m * d), np.zeros(6)
    status, _, _, trials, _ = _search_one(W, gamma, Pl, F, m, d, rel_gap, max_trials, max_steps, x, c)
    if status == ILL:       # rank not certain: no ends (W W' may be singular)
        return ILL, np.inf, 0.0, trials
    soft = d == 4
    _world_witness(_balance(W, x), F, d, e, f, tau)
    _world_wrench(_purified(W, c, m, d), centre, e, ref, cert)
    upper = witness_root(P, n, tor, f, tau, soft)
    lower = max(certificate_root(P, n, tor, ref, cert, soft), 0.0)
    if lower > 0.0 and certificate_margin(P, n, np.full((1, m), lower), tor, ref, 0, cert, soft) < -atol:
        lower = 0.0
    return status, upper, lower, trials


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def bracket(P, n, tor, ref, d, opts, f, tau, cert):  # pragma: no cover - compiled
    """Grasp 0 of P, n (1, m, 3; unit outward normals), tor (1, m) (torsion lengths, soft), ref (3,), d
    variables per contact, ``opts`` = (relative gap, trial budget, Newton step budget, certificate atol, torsion
    low, torsion high):
    (code, upper, lower, trials) with f (m, 3), tau (m,) and cert (6,) the world witness and certificate.
    ``code`` is SETTLED when the search closed its bracket and both ends passed the checks (upper and lower
    are then the checked ends), else ILL, UNSETTLED or CHECK_FAILED (the general path decides)."""
    status, upper, lower, trials = checked_ends(P, n, tor, ref, d, opts, f, tau, cert)
    if status != SETTLED:
        return status, np.inf, 0.0, trials
    return (SETTLED if settled(upper, lower, opts[0]) else CHECK_FAILED), upper, lower, trials


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def settled(upper, lower, rel_gap):  # pragma: no cover - compiled
    """Whether checked ends close a bracket below rel_gap that does not cross beyond rounding."""
    # the ends must also not cross beyond rounding: a witness below a certificate's root shows that one of
    # them holds only to tolerance (a contact pushing with a share near MIN_PUSH against pairings near
    # IDLE_RTOL, seen on nearly squeezed pairs), where the general path's answer is the better one
    return 0.0 < lower <= upper * (1.0 + CROSSING_RTOL) and upper <= lower * (1.0 + rel_gap)
