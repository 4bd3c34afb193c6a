"""Barrier primitives of :mod:`graspopt.batch._mf_kernel` (numba): the margin program's cone values,
Newton direction and step bound for one grasp, over a kernel parametrisation ``y = x0 + E w`` and the
margin ``s`` (``c_i = y_i - s e_0`` in the standard second-order cone).

The cone values, barrier and Newton steps are those of the force-closure kernel
(:mod:`graspopt.batch._kernel`); the damped step and the tangent predictor below are the search's own.
"""

from __future__ import annotations

from numba import njit

from ._kernel import _cone_values, _max_step
from ._linalg import _FAST, _factored_solve


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _damped_step(x0s, Es, w, s, dz, dec, m, d, y, c, q, w_new, dy):  # pragma: no cover - compiled
    """A damped Newton step (``1 / (1 + dec)`` while dec is large, halved until strictly feasible):
    (s, ok) with w updated in place; y, c, q hold the new point's cone values."""
    k = w.shape[0]
    alpha = 1.0 if dec < 0.25 else 1.0 / (1.0 + dec)
    alpha = min(alpha, 0.99 * _max_step(Es, c, dz, m, d, dy))
    for _ in range(30):
        for j in range(k):
            w_new[j] = w[j] + alpha * dz[j]
        s_new = s + alpha * dz[k]
        if _cone_values(x0s, Es, w_new, s_new, m, d, y, c, q):
            w[:] = w_new
            return s_new, True
        alpha *= 0.5
    _cone_values(x0s, Es, w, s, m, d, y, c, q)
    return s, False


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _predict(x0s, Es, w, s, t, t_new, L, m, d, y, c, q, g, z, dz, w_new, dy):  # pragma: no cover - compiled
    """The tangent of the central path (``dz/dt = H^-1 e_s``, H factored in L) towards t_new; returns s."""
    k = w.shape[0]
    g[:] = 0.0
    g[k] = 1.0
    _factored_solve(L, g, z, dz)
    alpha = min(t_new - t, 0.9 * _max_step(Es, c, dz, m, d, dy))
    for _ in range(8):
        for j in range(k):
            w_new[j] = w[j] + alpha * dz[j]
        s_new = s + alpha * dz[k]
        if _cone_values(x0s, Es, w_new, s_new, m, d, y, c, q):
            w[:] = w_new
            return s_new
        alpha *= 0.5
    _cone_values(x0s, Es, w, s, m, d, y, c, q)
    return s
