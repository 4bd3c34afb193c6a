"""Compiled construction of the normalised frames and wrench bases of :mod:`graspopt.batch` (numba).

The same conventions as :mod:`graspopt.batch._frames` (which checks the
inputs first): centre the midpoint of the contacts' bounding box, ``L`` the
power of two with ``max |p - centre| / L`` in ``[1/2, 1)``, contact frames
``(-n, t1, t2)`` as :func:`graspopt.grasp.tangent_basis` builds them
(``t1 = n x e_z`` normalised, or ``n x e_x`` within about 26 degrees of
``e_z``; ``t2 = (-n) x t1``), torques about the centre in units of ``L``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _first_coincident(P, g, rtol):  # pragma: no cover - compiled
    """``i * m + j`` (i < j) of the first pair of contacts of grasp g closer than ``rtol`` of its size
    (the rule of :class:`graspopt.Grasp`, in units of the grasp's extent), else -1."""
    m = P.shape[1]
    extent = 0.0
    for i in range(m):
        for a in range(3):
            extent = max(extent, abs(P[g, i, a]))
    if extent == 0.0:
        extent = 1.0
    span = 0.0
    for a in range(3):
        lo = P[g, 0, a] / extent
        hi = lo
        for i in range(1, m):
            lo = min(lo, P[g, i, a] / extent)
            hi = max(hi, P[g, i, a] / extent)
        span = max(span, hi - lo)
    limit = rtol * max(span, 1.0)
    for i in range(m):
        for j in range(i + 1, m):
            acc = 0.0
            for a in range(3):
                dd = (P[g, i, a] - P[g, j, a]) / extent
                acc += dd * dd
            if math.sqrt(acc) <= limit:
                return i * m + j
    return -1


@njit(cache=True)
def frame_of(P, g):  # pragma: no cover - compiled
    """(centre x, y, z, exponent e) of grasp g: the bounding-box midpoint and ``L = 2**e``."""
    m = P.shape[1]
    cx = cy = cz = 0.0
    spread = 0.0
    for a in range(3):
        lo = P[g, 0, a]
        hi = P[g, 0, a]
        for i in range(1, m):
            lo = min(lo, P[g, i, a])
            hi = max(hi, P[g, i, a])
        mid = lo * 0.5 + hi * 0.5
        for i in range(m):
            spread = max(spread, abs(P[g, i, a] - mid))
        if a == 0:
            cx = mid
        elif a == 1:
            cy = mid
        else:
            cz = mid
    e = math.frexp(spread)[1] if spread > 0.0 else 0
    return cx, cy, cz, e


@njit(cache=True, inline="always")
def contact_frame(nx, ny, nz, F):  # pragma: no cover - compiled
    """Rows of F (3, 3): the inward normal -n, the first tangent t1 (perpendicular to n, from its two
    largest-magnitude axes) and t2 = n x t1 -- the frames of :mod:`graspopt.batch._frames`."""
    if abs(nz) > 0.9:
        t1x, t1y, t1z = 0.0, nz, -ny
    else:
        t1x, t1y, t1z = ny, -nx, 0.0
    tn = math.sqrt(t1x * t1x + t1y * t1y + t1z * t1z)
    t1x, t1y, t1z = t1x / tn, t1y / tn, t1z / tn
    F[0, 0], F[0, 1], F[0, 2] = -nx, -ny, -nz
    F[1, 0], F[1, 1], F[1, 2] = t1x, t1y, t1z
    F[2, 0] = nz * t1y - ny * t1z
    F[2, 1] = nx * t1z - nz * t1x
    F[2, 2] = ny * t1x - nx * t1y


@njit(cache=True, error_model="numpy")
def unit_normals(P, Nn, out):  # pragma: no cover - compiled
    """out = Nn / |Nn| per contact (the arithmetic of numpy's ``Nn / sqrt((Nn * Nn).sum(axis=2))``), in one
    pass; returns whether every point and normal is finite and every normal non-zero (else out is not used)."""
    N, m, _ = P.shape
    ok = True
    for g in range(N):
        for i in range(m):
            x, y, z = Nn[g, i, 0], Nn[g, i, 1], Nn[g, i, 2]
            length = math.sqrt(x * x + y * y + z * z)
            ok &= length > 0.0 and length < np.inf and abs(P[g, i, 0]) < np.inf and abs(P[g, i, 1]) < np.inf \
                and abs(P[g, i, 2]) < np.inf
            out[g, i, 0], out[g, i, 1], out[g, i, 2] = x / length, y / length, z / length
    return ok


@njit(cache=True, parallel=True)
def bases(P, n, mu, tor, d, rtol):  # pragma: no cover - compiled
    """(centre (N, 3), exponent (N,), frames (N, m, 3, 3), basis (N, 6, m d), scaled (N, 6, m d),
    gamma (N, m), coincident (N,)) for points P and unit outward normals n (N, m, 3);
    ``coincident`` as :func:`_first_coincident` with ``rtol``."""
    N, m, _ = P.shape
    nv = m * d
    centre = np.zeros((N, 3))
    exponent = np.zeros(N, dtype=np.int64)
    frames = np.zeros((N, m, 3, 3))
    basis = np.zeros((N, 6, nv))
    scaled = np.zeros((N, 6, nv))
    gamma = np.zeros((N, m))
    coincident = np.zeros(N, dtype=np.int64)
    for g in prange(N):
        coincident[g] = _first_coincident(P, g, rtol)
        centre[g, 0], centre[g, 1], centre[g, 2], e = frame_of(P, g)
        exponent[g] = e
        for i in range(m):
            nx, ny, nz = n[g, i, 0], n[g, i, 1], n[g, i, 2]
            F = frames[g, i]
            contact_frame(nx, ny, nz, F)
            rx = math.ldexp(P[g, i, 0] - centre[g, 0], -e)
            ry = math.ldexp(P[g, i, 1] - centre[g, 1], -e)
            rz = math.ldexp(P[g, i, 2] - centre[g, 2], -e)
            gamma[g, i] = math.ldexp(tor[g, i], -e)
            k = min(d, 3)
            for j in range(k):
                col = i * d + j
                fx, fy, fz = F[j, 0], F[j, 1], F[j, 2]
                basis[g, 0, col] = fx
                basis[g, 1, col] = fy
                basis[g, 2, col] = fz
                basis[g, 3, col] = ry * fz - rz * fy
                basis[g, 4, col] = rz * fx - rx * fz
                basis[g, 5, col] = rx * fy - ry * fx
                w = 1.0 if j == 0 else mu[g, i]
                for row in range(6):
                    scaled[g, row, col] = w * basis[g, row, col]
            if d == 4:
                col = i * d + 3
                basis[g, 3, col] = -nx
                basis[g, 4, col] = -ny
                basis[g, 5, col] = -nz
                for row in range(3, 6):
                    scaled[g, row, col] = gamma[g, i] * basis[g, row, col]
    return centre, exponent, frames, basis, scaled, gamma, coincident
