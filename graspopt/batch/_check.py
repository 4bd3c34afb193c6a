"""Independent numpy checks of the kernel's answers (:mod:`graspopt.batch`), vectorised over grasps.

A "yes" needs a witness: local forces ``x`` with ``W x = 0`` to rounding
(``EQ_RTOL`` of the forces' size, in the normalised frame), positive normal
force sum, and ``m * min_i margin_i / sum f_n > tol`` measured here from the
forces themselves (``f_n - ||f_t|| / mu``, or ``f_n - ||(f_t / mu, tau /
gamma)||`` for soft fingers).  A "no" needs a unit wrench ``c`` (normalised
frame) whose ``g_i = W_i' c`` lies in every dual cone up to ``10 tol``
(``g_n - ||(mu g_t, gamma g_tau)|| >= -10 tol``), the criterion of
:func:`graspopt.force_closure`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._frames import Batch

EQ_RTOL = 1e-9


def _split(v: NDArray[np.float64], m: int, d: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(N, m d) -> normal parts (N, m) and the other parts (N, m, d - 1)."""
    r = v.reshape(len(v), m, d)
    return r[:, :, 0], r[:, :, 1:]


def witness_margins(batch: Batch, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Per grasp: ``m * s`` measured from the local forces ``x`` (N, n) scaled to unit normal-force sum,
    and whether ``x`` balances (``||W x||_inf <= EQ_RTOL * ||x||_inf``) with positive normal sum."""
    N, m = batch.mu.shape
    d = batch.d
    fn, rest = _split(x, m, d)
    total = fn.sum(axis=1)
    mu = batch.mu
    with np.errstate(divide="ignore", invalid="ignore"):
        ft = np.sqrt((rest[:, :, :2] ** 2).sum(axis=2))
        over = np.where(mu > 0, ft / np.where(mu > 0, mu, 1.0), np.where(ft > 0, np.inf, 0.0))
        if d == 4:
            gamma = np.ldexp(batch.torsion, -batch.exponent[:, None])
            over = np.sqrt(over ** 2 + (rest[:, :, 2] / gamma) ** 2)
        s = (fn - over).min(axis=1) / total
    resid = np.abs(np.einsum("gdn,gn->gd", batch.basis, x)).max(axis=1)
    size = np.abs(x).max(axis=1)
    ok = (total > 0) & np.isfinite(s) & (resid <= EQ_RTOL * size)
    return np.where(ok, m * s, -np.inf), ok


def dual_margins(batch: Batch, c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per grasp, the smallest dual-cone margin of the unit wrench ``c / ||c||`` (-inf for a zero or
    non-finite ``c``)."""
    N, m = batch.mu.shape
    d = batch.d
    norm = np.sqrt((c * c).sum(axis=1))
    good = np.isfinite(norm) & (norm > 0)
    unit = np.where(good[:, None], c / np.where(good, norm, 1.0)[:, None], 0.0)
    g = np.einsum("gdn,gd->gn", batch.basis, unit)
    gn, rest = _split(g, m, d)
    parts = rest[:, :, :2] * batch.mu[:, :, None]
    if d == 4:
        gamma = np.ldexp(batch.torsion, -batch.exponent[:, None])
        parts = np.concatenate([parts, (rest[:, :, 2] * gamma)[:, :, None]], axis=2)
    dm = (gn - np.sqrt((parts ** 2).sum(axis=2))).min(axis=1)
    return np.where(good, dm, -np.inf)
