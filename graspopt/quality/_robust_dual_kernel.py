"""The golden-section search of :func:`graspopt.quality._robust_dual.cannot_hold` compiled with numba.

Sample by sample, the same float64 operations in the same order as the vectorised numpy search (two
contacts per sample, whose sum has one order), so the wrench it finds is the same bit for bit; the
bound of that wrench is then recomputed and checked in numpy either way.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

F = NDArray[np.float64]


@njit(cache=True)
def _need(s: int, beta: float, g_n: F, w_n: F, g_w: F, w_w: F, a_n: F, g2: float, mu2: F,
          gam2: F) -> float:   # pragma: no cover (compiled)
    out = 0.0
    for i in range(g_n.shape[1]):
        vn = g_n[s, i] + beta * w_n[s, i]
        vt2 = g2 + beta * (2.0 * g_w[s, i] + beta * w_w[s, i]) - vn * vn
        if vt2 < 0.0:          # np.maximum(vt2, 0.0), NaN kept
            vt2 = 0.0
        tn = beta * a_n[s, i]
        y = vn + math.sqrt(mu2[s, i] * vt2 + gam2[s, i] * tn * tn)
        if y < 0.0:            # np.maximum(0.0, y), NaN kept
            y = 0.0
        out += y
    return out


@njit(cache=True)
def golden_betas(g_n: F, w_n: F, g_w: F, w_w: F, a_n: F, g2: float, mu2: F, gam2: F, lo: F, hi: F,
                 steps: int, inv_phi: float) -> F:   # pragma: no cover (compiled)
    """Per sample, the midpoint of the final bracket of ``steps`` golden-section steps on ``[lo, hi]``."""
    S = g_n.shape[0]
    out = np.empty(S)
    for s in range(S):
        low, high = lo[s], hi[s]
        a = low + (1 - inv_phi) * (high - low)
        b = low + inv_phi * (high - low)
        fa = _need(s, a, g_n, w_n, g_w, w_w, a_n, g2, mu2, gam2)
        fb = _need(s, b, g_n, w_n, g_w, w_w, a_n, g2, mu2, gam2)
        for _ in range(steps):
            if fa < fb:
                high = b
                new = low + (1 - inv_phi) * (high - low)
                f_new = _need(s, new, g_n, w_n, g_w, w_w, a_n, g2, mu2, gam2)
                a, b, fa, fb = new, a, f_new, fa
            else:
                low = a
                new = low + inv_phi * (high - low)
                f_new = _need(s, new, g_n, w_n, g_w, w_w, a_n, g2, mu2, gam2)
                a, b, fa, fb = b, new, fb, f_new
        out[s] = 0.5 * (low + high)
    return out
