"""Compiled checks of a minimum-friction bracket, recomputed from the inputs and the world answer (numba).

These functions know nothing of the search: they take the caller's points, unit outward normals,
torsion lengths and reference point, and the world-frame answer returned to the caller, and measure
both ends of the bracket again, with the rules of :mod:`graspopt.batch._min_friction`.

* **Upper end** from a witness (forces ``f_i``, for soft fingers torsional moments ``tau_i`` about the
  inward normal): it must balance as :func:`graspopt.batch._certify.witness_margin` requires (force and
  torque sums about the bounding-box centre, in units of ``L``, at most ``EQ_RTOL`` of the largest force
  component or moment over ``L``), with a positive normal-force sum and every contact pushing with at
  least ``MIN_PUSH`` of it; it lies in every cone of coefficient ``mu`` from ``max_i ||f_t,i|| /
  sqrt(f_n,i^2 - (tau_i / torsion_i)^2)`` on (``f_n = -n . f``, ``f_t = f + f_n n``).
* **Lower end** from a separating wrench ``c = (c_f, c_t)`` (torques about the reference): contact ``i``
  pairs with ``v_i = c_f + c_t x (p_i - ref)`` and, for soft fingers, the torsional part ``n . c_t``; the
  wrench lies in its dual cone for every ``mu <= sqrt(v_n^2 - (torsion_i n . c_t)^2) / ||v_t||`` when
  ``v_n >= 0``.  A contact whose pairing (torsion part in units of ``L``, the normalised frame's scale) is
  below ``IDLE_RTOL`` of the largest is idle and constrains nothing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._bases import frame_of as _frame_of
from ._certify import balanced
from ._linalg import _FAST

MIN_PUSH = 1e-9        # a witness counts only if every contact pushes with this share of the total or more
IDLE_RTOL = 1e-8       # a contact whose pairing is below this share of the largest is idle for the certificate


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def witness_root(P, n, tor, f, tau, soft):  # pragma: no cover - compiled
    """Smallest common mu at which the world witness f (m, 3), tau (m,) of grasp 0 (P, n (1, m, 3),
    tor (1, m)) lies in every cone (module docstring); inf when it does not count as a witness."""
    m = P.shape[1]
    if not balanced(P, n, 0, f, tau, soft):
        return np.inf
    total = 0.0
    for i in range(m):
        total -= n[0, i, 0] * f[i, 0] + n[0, i, 1] * f[i, 1] + n[0, i, 2] * f[i, 2]
    if not total > 0.0:
        return np.inf
    root = 0.0
    for i in range(m):
        nx, ny, nz = n[0, i, 0], n[0, i, 1], n[0, i, 2]
        fn = -(nx * f[i, 0] + ny * f[i, 1] + nz * f[i, 2])
        tx, ty, tz = f[i, 0] + fn * nx, f[i, 1] + fn * ny, f[i, 2] + fn * nz
        room = fn * fn
        if soft:
            room -= (tau[i] / tor[0, i]) ** 2
        if not (fn >= MIN_PUSH * total and room > 0.0):
            return np.inf
        root = max(root, math.sqrt((tx * tx + ty * ty + tz * tz) / room))
    return root if np.isfinite(root) else np.inf


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def certificate_root(P, n, tor, ref, c, soft):  # pragma: no cover - compiled
    """Largest common mu at which the world wrench c (6,) (torques about ref (3,)) of grasp 0 lies in every
    dual cone (module docstring); -inf when at none (a zero or non-finite c, a contact with ``v_n < 0``)."""
    m = P.shape[1]
    e = _frame_of(P, 0)[3]
    L = math.ldexp(1.0, e)
    vn, vt, tq, size = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
    big = 0.0
    for i in range(m):
        nx, ny, nz = n[0, i, 0], n[0, i, 1], n[0, i, 2]
        px, py, pz = P[0, i, 0] - ref[0], P[0, i, 1] - ref[1], P[0, i, 2] - ref[2]
        vx = c[0] + c[4] * pz - c[5] * py
        vy = c[1] + c[5] * px - c[3] * pz
        vz = c[2] + c[3] * py - c[4] * px
        vn[i] = -(nx * vx + ny * vy + nz * vz)
        tx, ty, tz = vx + vn[i] * nx, vy + vn[i] * ny, vz + vn[i] * nz
        vt[i] = math.sqrt(tx * tx + ty * ty + tz * tz)
        tq[i] = (nx * c[3] + ny * c[4] + nz * c[5]) if soft else 0.0
        size[i] = math.sqrt(vn[i] * vn[i] + vt[i] * vt[i] + (L * tq[i]) ** 2)
        big = max(big, size[i])
    if not (big > 0.0 and np.isfinite(big)):
        return -np.inf
    root = np.inf
    for i in range(m):
        if size[i] <= IDLE_RTOL * big:
            continue
        room = vn[i] * vn[i] - (tor[0, i] * tq[i]) ** 2
        if vn[i] < 0.0 or room < 0.0:
            return -np.inf
        if vt[i] > 0.0:
            root = min(root, math.sqrt(room) / vt[i])
    return root
