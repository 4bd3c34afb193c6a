"""Certified failures of the weight test from dual wrenches, checked in numpy (no solver).

For any wrench ``c = (c_f, c_t)`` (torque part about the sample's centre of mass) and contact forces
in their cones with normal forces ``f_n,i <= F``, the work of the contacts along ``c`` is at least
``sum_i dm_i f_n,i >= -F sum_i max(0, -dm_i)``, where ``dm_i`` is the least value of ``c . w`` over
the unit-normal-force wrenches ``w`` of contact ``i`` (how far ``c`` lies inside its dual cone):

    v_i = c_f + c_t x r_i,   dm_i = -v_i . n_i - sqrt(mu_i^2 |v_i - (v_i . n_i) n_i|^2 + gamma_i^2 (c_t . n_i)^2)

(``r_i`` the contact's offset from the centre of mass, ``gamma_i`` the torsion length of a soft
finger, 0 otherwise).  Balancing the weight needs that work to equal ``-c . (M g u_g, 0)``; with
``c_f = u_g`` that is ``-M g``, so ``M g > F sum_i max(0, -dm_i)`` proves the weight cannot be held
(the Farkas argument of :func:`graspopt.analysis.distribution.wrench_certificate`).  ``c_t = 0``
gives the lift bound; ``c_t = beta t`` with ``t`` the axis about which the weight twists the
grasp (``(com - centroid) x u_g``) also catches grasps beside the centre of mass, ``beta`` chosen by
a golden-section search (the bound is convex in ``beta``).  Only the final ``c`` matters: its bound is
recomputed and compared here, so the search needs no accuracy to be sound.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from .._optional import available

F = NDArray[np.float64]
GOLDEN_STEPS = 24         # the bracket shrinks to 1e-5 of its width: a near-best wrench suffices
BETA_SPAN = 64.0          # |beta| up to this over the grasp's size
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


def dual_need(r: F, normals: F, mu: F, gamma: F, gravity: F, torque: F) -> F:
    """(S,) ``sum_i max(0, -dm_i)`` of ``c = (gravity, torque)`` per sample (module docstring); ``r`` (S, m, 3)
    contact offsets from the centres of mass, ``torque`` (S, 3)."""
    t = torque[:, None, :]
    v = np.empty_like(r)   # gravity + torque x r, without np.cross's overhead
    v[..., 0] = gravity[0] + t[..., 1] * r[..., 2] - t[..., 2] * r[..., 1]
    v[..., 1] = gravity[1] + t[..., 2] * r[..., 0] - t[..., 0] * r[..., 2]
    v[..., 2] = gravity[2] + t[..., 0] * r[..., 1] - t[..., 1] * r[..., 0]
    vn = (v * normals).sum(axis=2)
    vt2 = np.maximum((v * v).sum(axis=2) - vn * vn, 0.0)
    tn = (torque[:, None, :] * normals).sum(axis=2)
    dm = -vn - np.sqrt(mu * mu * vt2 + gamma * gamma * tn * tn)
    out: F = np.maximum(0.0, -dm).sum(axis=1)
    return out


def lift_bound(points: F, normals: F, mu: F, gamma: F, com: F, gravity: F, weight: F, max_force: float
               ) -> NDArray[np.bool_]:
    """(S,) samples proven unable to hold ``weight`` by the lift bound alone (``c = (gravity, 0)``)."""
    need = dual_need(points - com[:, None, :], normals, mu, gamma, gravity, np.zeros_like(com))
    out: NDArray[np.bool_] = weight > max_force * need * (1 + 1e-9)
    return out


def _along(r: F, normals: F, axis: F, gravity: F) -> tuple[F, F, F, F, F]:
    """The parts of ``v = gravity + beta (axis x r)`` the search needs: ``v . n`` is ``g_n + beta w_n`` and
    ``|v|^2`` is ``g2 + beta (2 g_w + beta w_w)``; ``a_n`` the axis along each normal (all (S, m))."""
    w = np.cross(axis[:, None, :], r)                                       # (S, m, 3)
    g_n = normals @ gravity
    w_n = (w * normals).sum(axis=2)
    g_w = w @ gravity
    w_w = (w * w).sum(axis=2)
    a_n = (axis[:, None, :] * normals).sum(axis=2)
    return g_n, w_n, g_w, w_w, a_n


def _need_along(r: F, normals: F, mu: F, gamma: F, gravity: F, axis: F) -> Callable[[F], F]:
    """``beta -> dual_need(..., beta * axis)`` for the search (:func:`_need_of` of :func:`_along`)."""
    return _need_of(_along(r, normals, axis, gravity), mu, gamma, gravity)


def _need_of(parts: tuple[F, F, F, F, F], mu: F, gamma: F, gravity: F) -> Callable[[F], F]:
    """``beta -> dual_need(..., beta * axis)``: ``v . n`` linear and ``|v|^2`` quadratic in ``beta``
    (:func:`_along`), so each step costs a few (S, m) operations instead of (S, m, 3) ones.  Rounding
    differs from :func:`dual_need`, which checks the final wrench."""
    g_n, w_n, g_w, w_w, a_n = parts
    g2 = float(gravity @ gravity)
    mu2, gam2 = mu * mu, gamma * gamma

    def need(beta: F) -> F:
        b = beta[:, None]
        vn = g_n + b * w_n
        vt2 = np.maximum(g2 + b * (2.0 * g_w + b * w_w) - vn * vn, 0.0)
        tn = b * a_n
        out: F = np.maximum(0.0, vn + np.sqrt(mu2 * vt2 + gam2 * tn * tn)).sum(axis=1)
        return out

    return need


def _golden(parts: tuple[F, F, F, F, F], mu: F, gamma: F, gravity: F, lo: F, hi: F) -> F:
    """Per sample, the midpoint of the bracket after :data:`GOLDEN_STEPS` golden-section steps of the twist
    ``beta`` on ``[lo, hi]``; numba's sample-by-sample loop for two contacts (the same operations: a sum of
    two terms has one order), else the numpy loop vectorised over the samples."""
    if mu.shape[1] == 2 and available("numba"):
        from ._robust_dual_kernel import golden_betas

        out: F = golden_betas(*parts, float(gravity @ gravity), mu * mu, gamma * gamma, lo, hi, GOLDEN_STEPS,
                              _INV_PHI)
        return out
    need = _need_of(parts, mu, gamma, gravity)
    a, b = lo + (1 - _INV_PHI) * (hi - lo), lo + _INV_PHI * (hi - lo)
    fa, fb = need(a), need(b)
    for _ in range(GOLDEN_STEPS):   # a fixed number of golden-section steps, vectorised over the samples
        left = fa < fb
        hi, lo = np.where(left, b, hi), np.where(left, lo, a)
        new = np.where(left, lo + (1 - _INV_PHI) * (hi - lo), lo + _INV_PHI * (hi - lo))
        f_new = need(new)
        a, b, fa, fb = (np.where(left, new, b), np.where(left, a, new), np.where(left, f_new, fb),
                        np.where(left, fa, f_new))
    mid: F = 0.5 * (lo + hi)
    return mid


def cannot_hold(points: F, normals: F, mu: F, gamma: F, com: F, gravity: F, weight: F, max_force: float
                ) -> NDArray[np.bool_]:
    """(S,) samples proven unable to hold ``weight`` (N) with normal forces ``<= max_force`` (module docstring):
    the lift bound and the best lift-and-twist wrench found."""
    r = points - com[:, None, :]
    centroid = points.mean(axis=1)
    axis = np.cross(com - centroid, gravity)
    norm = np.sqrt((axis * axis).sum(axis=1))
    size = np.maximum(np.abs(r).max(axis=(1, 2)), 1e-300)
    axis = np.where((norm > 1e-9 * size)[:, None], axis / np.where(norm > 0, norm, 1.0)[:, None], 0.0)
    beta = _golden(_along(r, normals, axis, gravity), mu, gamma, gravity, -BETA_SPAN / size, BETA_SPAN / size)
    # the bound of the final wrench, recomputed as dual_need states it, and the lift bound (beta = 0) too
    best = np.minimum(dual_need(r, normals, mu, gamma, gravity, beta[:, None] * axis),
                      dual_need(r, normals, mu, gamma, gravity, np.zeros_like(axis)))
    out: NDArray[np.bool_] = weight > max_force * best * (1 + 1e-9)
    return out
