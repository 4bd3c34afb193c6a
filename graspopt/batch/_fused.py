"""One compiled pass per grasp for :func:`graspopt.batch.force_closure`: inputs to checked verdict (numba).

Per grasp, in a thread's own scratch (no allocation per grasp): the
normalised frame and wrench basis (the conventions of
:mod:`graspopt.batch._frames`, the arithmetic of
:func:`graspopt.batch._bases.bases`); in verdict-only mode, for point
contacts, first the torques about the lines through two contacts
(:mod:`graspopt.batch._early`), which settle most grasps that are not force
closure without the margin program; then the margin program of
:mod:`graspopt.batch._kernel`, the world-frame witness or certificate, and
then the checks of :mod:`graspopt.batch._certify`, which measure that
returned answer again from the input arrays.  A grasp whose answer fails
them, or which the kernel does not take (rank not certain, friction or
torsion outside its range), is marked for the single-grasp path.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._bases import _first_coincident, contact_frame, frame_of
from ._certify import certificate_margin, witness_margin
from ._early import line_torque
from ._kernel import DECIDED, NO_INTERNAL, _solve_pairs_into, workspace
from ._linalg import _FAST

KERNEL, NO_INTERNAL_FORCE, SINGLE = 0, 1, 2   # the codes of the status strings of _force_closure


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _basis_into(P, n, mu, tor, g, d, ranges, A, F):  # pragma: no cover - compiled
    """A = Wt' (m d, 6) of grasp g (scaled variables) and its frames F (m, 3, 3); returns (centre x, y, z,
    exponent, kernel takes it): ``ranges`` = (mu low, mu high, torsion low, torsion high)."""
    cx, cy, cz, e = frame_of(P, g)
    _basis_at(P, n, mu, tor, g, d, cx, cy, cz, e, A, F)
    return cx, cy, cz, e, _in_range(mu, tor, g, d, e, ranges)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _in_range(mu, tor, g, d, e, ranges):  # pragma: no cover - compiled
    """Whether the kernel takes grasp g's friction coefficients (and normalised torsion lengths, ``L = 2**e``)."""
    for i in range(mu.shape[1]):
        mi = mu[g, i]
        if d > 1 and mi != 0.0 and not (ranges[0] <= mi <= ranges[1]):
            return False
        if d == 4 and not (mi > 0.0 and ranges[2] <= math.ldexp(tor[g, i], -e) <= ranges[3]):
            return False
    return True


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _basis_at(P, n, mu, tor, g, d, cx, cy, cz, e, A, F):  # pragma: no cover - compiled
    """:func:`_basis_into` in the normalised frame (centre cx, cy, cz, ``L = 2**e``) already found."""
    m = P.shape[1]
    for i in range(m):
        nx, ny, nz = n[g, i, 0], n[g, i, 1], n[g, i, 2]
        contact_frame(nx, ny, nz, F[i])
        rx = math.ldexp(P[g, i, 0] - cx, -e)
        ry = math.ldexp(P[g, i, 1] - cy, -e)
        rz = math.ldexp(P[g, i, 2] - cz, -e)
        mi = mu[g, i]
        for j in range(min(d, 3)):
            fx, fy, fz = F[i, j, 0], F[i, j, 1], F[i, j, 2]
            w = 1.0 if j == 0 else mi
            row = A[i * d + j]
            row[0], row[1], row[2] = w * fx, w * fy, w * fz
            row[3] = w * (ry * fz - rz * fy)
            row[4] = w * (rz * fx - rx * fz)
            row[5] = w * (rx * fy - ry * fx)
        if d == 4:
            gamma = math.ldexp(tor[g, i], -e)
            row = A[i * d + 3]
            row[0], row[1], row[2] = 0.0, 0.0, 0.0
            row[3], row[4], row[5] = gamma * -nx, gamma * -ny, gamma * -nz


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _world_forces(y, mu, tor, g, d, e, F, f, tau):  # pragma: no cover - compiled
    """World forces f (m, 3) and moments tau (m,; soft) of the scaled local variables y, unit normal sum."""
    m = F.shape[0]
    total = 0.0
    for i in range(m):
        total += y[i * d]
    for i in range(m):
        f[i, 0] = f[i, 1] = f[i, 2] = 0.0
        for j in range(min(d, 3)):
            x = (y[i * d + j] * (1.0 if j == 0 else mu[g, i])) / total
            for a in range(3):
                f[i, a] += x * F[i, j, a]
        if d == 4:
            tau[i] = math.ldexp((y[i * d + 3] * math.ldexp(tor[g, i], -e)) / total, e)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _world_wrench(c, centre, e, ref, out):  # pragma: no cover - compiled
    """The normalised-frame wrench c (6,) as a unit world wrench with torques about ref: out (6,)."""
    for a in range(3):
        out[3 + a] = math.ldexp(c[3 + a], -e)
    o0, o1, o2 = ref[0] - centre[0], ref[1] - centre[1], ref[2] - centre[2]
    out[0] = c[0] + (out[4] * o2 - out[5] * o1)
    out[1] = c[1] + (out[5] * o0 - out[3] * o2)
    out[2] = c[2] + (out[3] * o1 - out[4] * o0)
    big = 0.0
    for a in range(6):
        big = max(big, abs(out[a]))
    norm = 0.0
    for a in range(6):
        out[a] /= big
        norm += out[a] * out[a]
    norm = math.sqrt(norm)
    for a in range(6):
        out[a] /= norm


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _start_row(P, ref, g, r, out):  # pragma: no cover - compiled
    """r = grasp g's torque reference (its row of ref, or the centroid); its row of ``out`` undecided."""
    fc, margin, code, forces, moments, cert, _ = out
    m = P.shape[1]
    for a in range(3):
        if ref.shape[0]:
            r[a] = ref[g, a]
        else:
            acc = 0.0
            for i in range(m):
                acc += P[g, i, a]
            r[a] = acc / m
    fc[g] = False
    margin[g] = np.nan
    code[g] = SINGLE
    forces[g] = np.nan
    cert[g] = np.nan
    if moments.shape[0]:
        moments[g] = np.nan


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _separated_early(P, n, mu, tor, g, e, atol, c, centre, r, cert):  # pragma: no cover - compiled
    """Whether a torque about the line through two contacts (:func:`graspopt.batch._early.line_torque`)
    separates grasp g, checked as every certificate is: then cert (6,) holds it as a unit world wrench
    with torques about r, else NaN."""
    if not line_torque(P, n, mu, g, centre[0], centre[1], centre[2], e, c):
        return False
    _world_wrench(c, centre, e, r, cert)
    if certificate_margin(P, n, mu, tor, r, g, cert, False) >= -atol:
        return True
    cert[:] = np.nan
    return False


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _grasp(P, n, mu, tor, ref, g, d, opts, scratch, out):  # pragma: no cover - compiled
    """Grasp g from its inputs to a checked row of ``out`` (see :func:`decide_range`)."""
    gap_stop, growth, decide, tol, rtol = opts[0], opts[1], opts[2], opts[3], opts[4]
    ws, A, F, y, c, centre, r = scratch
    fc, margin, code, forces, moments, cert, coincident = out
    m = P.shape[1]
    soft = d == 4
    _start_row(P, ref, g, r, out)
    coincident[g] = _first_coincident(P, g, rtol)
    centre[0], centre[1], centre[2], e = frame_of(P, g)
    if coincident[g] >= 0 or not _in_range(mu, tor, g, d, e, opts[5:9]):
        return
    if decide > 0.0 and d == 3 and _separated_early(P, n, mu, tor, g, e, opts[9], c, centre, r, cert[g]):
        margin[g], code[g] = 0.0, KERNEL   # a torque about a line through two contacts separates: s* <= 0
        return
    _basis_at(P, n, mu, tor, g, d, centre[0], centre[1], centre[2], e, A, F)
    status, s, upper, _ = _solve_pairs_into(A, P, g, mu, F, m, d, gap_stop, growth, decide, decide > 0.0, ws, y, c)
    if status == DECIDED:
        _world_forces(y, mu, tor, g, d, e, F, forces[g], moments[g] if soft else y)
        wm, wok = witness_margin(P, n, mu, tor, g, forces[g], moments[g] if soft else y, soft)
        if wok and wm > tol:
            fc[g], margin[g], code[g] = True, wm, KERNEL
            return
        forces[g] = np.nan
        if soft:
            moments[g] = np.nan
        if not m * upper <= tol:
            return
    elif status != NO_INTERNAL:
        return
    _world_wrench(c, centre, e, r, cert[g])
    if certificate_margin(P, n, mu, tor, r, g, cert[g], soft) >= -opts[9]:
        margin[g] = m * s if status == DECIDED else -np.inf
        code[g] = KERNEL if status == DECIDED else NO_INTERNAL_FORCE
    else:
        cert[g] = np.nan


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def decide_range(P, n, mu, tor, ref, d, opts, lo, hi, out):  # pragma: no cover - compiled
    """Grasps lo..hi-1 of P, n (N, m, 3; unit normals), mu, tor (N, m), ref (N, 3) or (0, 3) (the centroids),
    d variables per contact, ``opts`` = (gap_stop, growth, decide, tol, coincidence rtol, mu low, mu high,
    torsion low, torsion high, certificate atol: how far outside a dual cone the wrench of a "no" may be): rows of ``out`` = (is force closure (N,), margin (N,), status code (N,),
    forces (N, m, 3), moments (N, m) for soft fingers, certificate (N, 6), first coincident pair (N,)),
    NaN where there is no answer, code SINGLE where the single-grasp path must decide."""
    m = P.shape[1]
    scratch = (workspace(m, d), np.zeros((m * d, 6)), np.zeros((m, 3, 3)), np.zeros(m * d), np.zeros(6),
               np.zeros(3), np.zeros(3))
    for g in range(lo, hi):
        _grasp(P, n, mu, tor, ref, g, d, opts, scratch, out)


@njit(cache=True, parallel=True, error_model="numpy", fastmath=_FAST)
def decide_parallel(P, n, mu, tor, ref, d, opts, chunks, out):  # pragma: no cover - compiled
    """:func:`decide_range` over all grasps in ``chunks`` contiguous blocks, shared among numba's threads."""
    N = P.shape[0]
    for k in prange(chunks):
        decide_range(P, n, mu, tor, ref, d, opts, k * N // chunks, (k + 1) * N // chunks, out)
