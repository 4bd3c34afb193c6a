"""Separating wrenches tried before the margin program, in verdict-only mode (numba).

A torque about the line through two contacts ``i`` and ``j`` of a point-contact grasp pairs with the
force of each contact through the rigid velocity field ``v(p) = u x (p - p_i)`` (``u`` along the line):
zero at ``p_i`` and ``p_j``, so those two contacts' dual cones hold it trivially, and it separates (the
grasp is not force closure, its margin is at most 0) when every other contact's ``v_k`` lies in its dual
cone, ``-n_k . v_k >= mu_k ||v_k,t||``, for one of the two senses of the torque.  Where some pair of
contacts can squeeze along their line with both forces strictly inside the cones, this wrench is the only
separating one (both contacts' pairings must vanish), and the barrier path approaches it only in the
limit, so these grasps would otherwise take the longest paths.  The answer is checked like every other
certificate (:func:`graspopt.batch._certify.certificate_margin`).
"""

from __future__ import annotations

import math

from numba import njit

from ._linalg import _FAST


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _sense(n, mu, g, k, vx, vy, vz):  # pragma: no cover - compiled
    """+1 when v, -1 when -v lies strictly inside contact k's dual cone (``-n_k . v > mu_k ||v_t||``),
    else 0 (grasp g, unit outward normals n)."""
    nx, ny, nz = n[g, k, 0], n[g, k, 1], n[g, k, 2]
    vn = -(nx * vx + ny * vy + nz * vz)
    tx, ty, tz = vx + vn * nx, vy + vn * ny, vz + vn * nz
    if not abs(vn) > mu[g, k] * math.sqrt(tx * tx + ty * ty + tz * tz):
        return 0
    return 1 if vn > 0.0 else -1


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _pair_separates(P, n, mu, g, i, j):  # pragma: no cover - compiled
    """+1 or -1 when the torque along ``p_j - p_i`` (that sense, or the opposite) about the line through
    contacts i and j puts every other contact's pairing strictly inside its dual cone; else 0."""
    m = P.shape[1]
    ux, uy, uz = P[g, j, 0] - P[g, i, 0], P[g, j, 1] - P[g, i, 1], P[g, j, 2] - P[g, i, 2]
    sense = 0
    for k in range(m):
        if k == i or k == j:
            continue
        rx, ry, rz = P[g, k, 0] - P[g, i, 0], P[g, k, 1] - P[g, i, 1], P[g, k, 2] - P[g, i, 2]
        here = _sense(n, mu, g, k, uy * rz - uz * ry, uz * rx - ux * rz, ux * ry - uy * rx)
        if here == 0 or (sense != 0 and here != sense):
            return 0
        sense = here
    return sense


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def line_torque(P, n, mu, g, cx, cy, cz, e, c):  # pragma: no cover - compiled
    """The first separating torque about a line through two contacts of grasp g (module docstring), as
    the wrench c (6,) of the normalised frame (centre cx, cy, cz, ``L = 2**e``: torques about the centre in
    units of L, as :func:`graspopt.batch._fused._world_wrench` takes it); returns whether one was found."""
    m = P.shape[1]
    for i in range(m):
        for j in range(i + 1, m):
            sense = _pair_separates(P, n, mu, g, i, j)
            if sense == 0:
                continue
            ux = sense * math.ldexp(P[g, j, 0] - P[g, i, 0], -e)
            uy = sense * math.ldexp(P[g, j, 1] - P[g, i, 1], -e)
            uz = sense * math.ldexp(P[g, j, 2] - P[g, i, 2], -e)
            rx = math.ldexp(P[g, i, 0] - cx, -e)
            ry = math.ldexp(P[g, i, 1] - cy, -e)
            rz = math.ldexp(P[g, i, 2] - cz, -e)
            # zero velocity at p_i: force part r_i x u, torque part u
            c[0], c[1], c[2] = ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux
            c[3], c[4], c[5] = ux, uy, uz
            return True
    return False
