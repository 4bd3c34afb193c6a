"""Bracket ends of the compiled minimum-friction search (:mod:`graspopt.batch._mf_kernel`), numba.

The exact roots of a witness (unscaled local forces ``x``: the smallest common ``mu`` at which every
contact's force is in its cone) and of a dual wrench (the largest ``mu`` at which ``W_i' c`` is in every
dual cone, contacts below ``IDLE_RTOL`` of the largest idle), the bracket ``ends = [hi, lo]`` they
tighten, and the polish tries of :mod:`graspopt.batch._mf_polish` from a centre of the barrier path.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._linalg import _FAST
from ._mf_polish import certificate, polish

MIN_PUSH = 1e-9        # a witness counts only if every contact pushes with this share of the total
IDLE_RTOL = 1e-8       # a contact with |W_i' c| below this share of the largest is idle for the certificate
TARGET_SHARE = 0.25    # the search stops at this share of the caller's relative gap (rounding room)
ACTIVE_SHARE = 1e-2    # polish: contacts whose dual normal part is at least this share of the largest are active


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _witness_root(x, gamma, m, d):  # pragma: no cover - compiled
    """Smallest common mu at which the unscaled forces x lie in every cone (inf if none)."""
    total = 0.0
    for i in range(m):
        total += x[i * d]
    root = 0.0
    for i in range(m):
        fn = x[i * d]
        room = fn * fn
        if d == 4:
            room -= (x[i * d + 3] / gamma[i]) ** 2
        if not (fn >= MIN_PUSH * total and room > 0.0 and total > 0.0):
            return np.inf
        ft2 = 0.0
        for j in range(1, min(d, 3)):
            ft2 += x[i * d + j] * x[i * d + j]
        root = max(root, np.sqrt(ft2 / room))
    return root


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _certificate_root(W, cw, gamma, m, d, g):  # pragma: no cover - compiled
    """Largest common mu at which ``g = W' cw`` lies in every dual cone (-inf if at none; g filled)."""
    p, n = W.shape
    big = 0.0
    for col in range(n):
        acc = 0.0
        for r in range(p):
            acc += W[r, col] * cw[r]
        g[col] = acc
    sizes = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for j in range(d):
            acc += g[i * d + j] * g[i * d + j]
        sizes[i] = np.sqrt(acc)
        big = max(big, sizes[i])
    if not (big > 0.0 and np.isfinite(big)):
        return -np.inf
    root = np.inf
    for i in range(m):
        if sizes[i] <= IDLE_RTOL * big:
            continue
        gn = g[i * d]
        room = gn * gn
        if d == 4:
            room -= (gamma[i] * g[i * d + 3]) ** 2
        if gn < 0.0 or room < 0.0:
            return -np.inf
        gt2 = 0.0
        for j in range(1, min(d, 3)):
            gt2 += g[i * d + j] * g[i * d + j]
        if gt2 > 0.0:
            root = min(root, np.sqrt(room / gt2))
    return root


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _take(W, gamma, m, d, x, cw, ends, x_out, c_out, g):  # pragma: no cover - compiled
    """ends = [hi, lo] tightened by the witness x and the certificate cw (x_out, c_out with them; g (n,)
    work space)."""
    up = _witness_root(x, gamma, m, d)
    if up < ends[0]:
        ends[0] = up
        x_out[:] = x
    down = _certificate_root(W, cw, gamma, m, d, g)
    if down > ends[1]:
        ends[1] = down
        c_out[:] = cw


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _active_sets(lam, m, d):  # pragma: no cover - compiled
    """Rows of guesses of the active contacts, most likely first: those whose dual normal part is at
    least ACTIVE_SHARE of the largest, then (three contacts) the other sets of two or three."""
    big = 0.0
    for i in range(m):
        big = max(big, lam[i * d])
    rows = 5 if m == 3 else 1
    sets = np.zeros((rows, m), dtype=np.bool_)
    for i in range(m):
        sets[0, i] = lam[i * d] >= ACTIVE_SHARE * big
    if m == 3:
        sets[1:, :] = True
        for r in range(3):
            sets[2 + r, 2 - r] = False
    return sets


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _try_polish(W, gamma, m, d, x0, E, w, mu, lam, R, V, beta, x, r, ends, x_out, c_out, rel_gap
                ):  # pragma: no cover - compiled
    """Polish from the centre (w, mu) with dual lam (:mod:`graspopt.batch._mf_polish`) for each guess of
    :func:`_active_sets`; stops once ``ends`` (tightened) is settled."""
    k = E.shape[1]
    size = k + 1 + m
    J, Fv, dz = np.zeros((size, size)), np.zeros(size), np.zeros(size)
    G, A, b = np.zeros((k + 1, m)), np.zeros((m, m)), np.zeros(m)
    wp, mult, g = np.zeros(k), np.zeros(m), np.zeros(x.shape[0])
    sets = _active_sets(lam, m, d)
    for row in range(sets.shape[0]):
        if row > 0 and (sets[row] == sets[0]).all():
            continue
        wp[:] = w
        mu_p, ok = polish(x0, E, m, wp, mu, mult, sets[row], x, J, Fv, dz, G, A, b)
        if not ok:
            continue
        cw = certificate(R, V, beta, x, mu_p, mult, m, r)
        _take(W, gamma, m, d, x, cw, ends, x_out, c_out, g)
        if ends[1] > 0.0 and ends[0] <= ends[1] * (1.0 + TARGET_SHARE * rel_gap):
            return


@njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _settled(ends, rel_gap):  # pragma: no cover - compiled
    """Whether the bracket ends = [hi, lo] is below TARGET_SHARE of the caller's relative gap."""
    return ends[1] > 0.0 and ends[0] <= ends[1] * (1.0 + TARGET_SHARE * rel_gap)
