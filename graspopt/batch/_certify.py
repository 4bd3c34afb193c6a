"""Compiled checks of the answers of :func:`graspopt.batch.force_closure`, recomputed from the inputs (numba).

These functions know nothing of the solver: they take the caller's points,
unit normals, friction coefficients and torsion lengths, and the world-frame
answer that is returned to the caller, and measure it again.

* A witness (forces ``f_i``, for soft fingers torsional moments ``tau_i``
  about the inward normal) must balance: the force sum and the torque sum
  about the midpoint of the contacts' bounding box, in units of the power of
  two ``L`` of :mod:`graspopt.batch._frames`, at most ``EQ_RTOL`` times the
  largest force component (or moment over ``L``).  Its margin is
  ``m min_i (f_n,i - ||(f_t,i / mu_i, tau_i / gamma_i)||) / sum_i f_n,i`` with
  ``f_n = -n . f`` and ``f_t = f + f_n n``; a frictionless contact
  (``mu = 0``) takes no tangential force beyond rounding (``TANGENT_RTOL``
  of its force).
* A certificate (a unit world wrench ``c = (c_f, c_t)``, torques about the
  reference point) gives each contact the force pairing ``v_i = c_f + c_t x
  (p_i - ref)``; its dual-cone margin is ``-n . v_i - ||(mu_i v_t,
  torsion_i (-n . c_t))||``, taken in the normalised frame (the same wrench
  with torques about the centre in units of ``L``, scaled to unit length),
  which is the scale :func:`graspopt.force_closure` judges ``-10 tol`` in.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._check import EQ_RTOL
from ._bases import frame_of as _frame_of
from ._linalg import _FAST

TANGENT_RTOL = 1e-14


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def balanced(P, n, g, f, tau, soft):  # pragma: no cover - compiled
    """Whether the world forces f (m, 3) (and, when ``soft``, the moments tau (m,) about the inward
    normals) of grasp g balance: force and torque residuals at most EQ_RTOL times the largest term,
    torques about the normalised frame's centre in units of its length."""
    m = P.shape[1]
    cx, cy, cz, e = _frame_of(P, g)
    fx_sum = fy_sum = fz_sum = tx_sum = ty_sum = tz_sum = 0.0   # scalars: no allocation per grasp
    size = 0.0
    for i in range(m):
        fx, fy, fz = f[i, 0], f[i, 1], f[i, 2]
        rx = math.ldexp(P[g, i, 0] - cx, -e)
        ry = math.ldexp(P[g, i, 1] - cy, -e)
        rz = math.ldexp(P[g, i, 2] - cz, -e)
        fx_sum += fx
        fy_sum += fy
        fz_sum += fz
        tx_sum += ry * fz - rz * fy
        ty_sum += rz * fx - rx * fz
        tz_sum += rx * fy - ry * fx
        size = max(size, abs(fx), abs(fy), abs(fz))
        if soft:
            t_n = math.ldexp(tau[i], -e)      # moment about the inward normal, in units of L
            tx_sum -= t_n * n[g, i, 0]
            ty_sum -= t_n * n[g, i, 1]
            tz_sum -= t_n * n[g, i, 2]
            size = max(size, abs(t_n))
    resid = max(abs(fx_sum), abs(fy_sum), abs(fz_sum), abs(tx_sum), abs(ty_sum), abs(tz_sum))
    return resid <= EQ_RTOL * size


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def witness_margin(P, n, mu, tor, g, f, tau, soft):  # pragma: no cover - compiled
    """``(m s, ok)`` of the world forces f (m, 3) and, when ``soft``, the moments tau (m,) of grasp g:
    ``ok`` when they balance with a positive normal-force sum and finite margin (module docstring)."""
    m = P.shape[1]
    total = 0.0
    low = np.inf
    for i in range(m):
        nx, ny, nz = n[g, i, 0], n[g, i, 1], n[g, i, 2]
        fx, fy, fz = f[i, 0], f[i, 1], f[i, 2]
        fn = -(nx * fx + ny * fy + nz * fz)
        tx, ty, tz = fx + fn * nx, fy + fn * ny, fz + fn * nz
        ft = math.sqrt(tx * tx + ty * ty + tz * tz)
        if mu[g, i] > 0.0:
            over = ft / mu[g, i]
        elif ft <= TANGENT_RTOL * math.sqrt(fx * fx + fy * fy + fz * fz):
            over = 0.0
        else:
            over = np.inf
        if soft:
            over = math.sqrt(over * over + (tau[i] / tor[g, i]) ** 2)
        total += fn
        low = min(low, fn - over)
    s = m * low / total if total > 0.0 else -np.inf
    ok = total > 0.0 and np.isfinite(s) and balanced(P, n, g, f, tau, soft)
    return (s if ok else -np.inf), ok


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def certificate_margin(P, n, mu, tor, ref, g, c, soft):  # pragma: no cover - compiled
    """Smallest dual-cone margin (normalised frame, module docstring) of the world wrench c (6,) of
    grasp g with torques about ref (3,); -inf for a zero or non-finite c."""
    m = P.shape[1]
    cx, cy, cz, e = _frame_of(P, g)
    # the same wrench with torques about the centre in units of L, for the normalised scale
    ox, oy, oz = ref[0] - cx, ref[1] - cy, ref[2] - cz
    fx = c[0] - (c[4] * oz - c[5] * oy)
    fy = c[1] - (c[5] * ox - c[3] * oz)
    fz = c[2] - (c[3] * oy - c[4] * ox)
    if e >= 0:
        a2 = math.ldexp(fx, -e) ** 2 + math.ldexp(fy, -e) ** 2 + math.ldexp(fz, -e) ** 2
        scale = math.ldexp(1.0, -e) / math.sqrt(a2 + c[3] ** 2 + c[4] ** 2 + c[5] ** 2)
    else:
        b2 = math.ldexp(c[3], e) ** 2 + math.ldexp(c[4], e) ** 2 + math.ldexp(c[5], e) ** 2
        scale = 1.0 / math.sqrt(fx * fx + fy * fy + fz * fz + b2)
    if not (np.isfinite(scale) and scale > 0.0):
        return -np.inf
    low = np.inf
    for i in range(m):
        nx, ny, nz = n[g, i, 0], n[g, i, 1], n[g, i, 2]
        px, py, pz = P[g, i, 0] - ref[0], P[g, i, 1] - ref[1], P[g, i, 2] - ref[2]
        vx = c[0] + c[4] * pz - c[5] * py
        vy = c[1] + c[5] * px - c[3] * pz
        vz = c[2] + c[3] * py - c[4] * px
        vn = -(nx * vx + ny * vy + nz * vz)
        tx, ty, tz = vx + vn * nx, vy + vn * ny, vz + vn * nz
        part = mu[g, i] * mu[g, i] * (tx * tx + ty * ty + tz * tz)
        if soft:
            part += (tor[g, i] * (nx * c[3] + ny * c[4] + nz * c[5])) ** 2
        low = min(low, (vn - math.sqrt(part)) * scale)
    return low
