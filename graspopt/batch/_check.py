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


def cone_margins(batch: Batch, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per contact (N, m): ``f_n - ||f_t|| / mu`` (soft: ``f_n - ||(f_t / mu, tau / gamma)||``) of the local
    forces ``x`` (N, n); a frictionless contact with any tangential force is ``-inf``."""
    N, m = batch.mu.shape
    fn, rest = _split(x, m, batch.d)
    mu = batch.mu
    with np.errstate(divide="ignore", invalid="ignore"):
        ft = np.sqrt((rest[:, :, :2] ** 2).sum(axis=2))
        over = np.where(mu > 0, ft / np.where(mu > 0, mu, 1.0), np.where(ft > 0, np.inf, 0.0))
        if batch.d == 4:
            gamma = np.ldexp(batch.torsion, -batch.exponent[:, None])
            over = np.sqrt(over ** 2 + (rest[:, :, 2] / gamma) ** 2)
    out: NDArray[np.float64] = fn - over
    return out


def wrench_residual(batch: Batch, x: NDArray[np.float64], target: NDArray[np.float64] | float = 0.0
                    ) -> NDArray[np.float64]:
    """Per grasp, ``||W x - target||_inf`` (normalised frame)."""
    out: NDArray[np.float64] = np.abs(np.einsum("gdn,gn->gd", batch.basis, x) - target).max(axis=1)
    return out


def witness_margins(batch: Batch, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Per grasp: ``m * s`` measured from the local forces ``x`` (N, n) scaled to unit normal-force sum,
    and whether ``x`` balances (``||W x||_inf <= EQ_RTOL * ||x||_inf``) with positive normal sum."""
    m = batch.mu.shape[1]
    total = _split(x, m, batch.d)[0].sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = cone_margins(batch, x).min(axis=1) / total
    ok = (total > 0) & np.isfinite(s) & (wrench_residual(batch, x) <= EQ_RTOL * np.abs(x).max(axis=1))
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
