"""The friction at which a separating wrench certifies "not force closure" (used by the friction search).

An interior-point dual leaves ``W_i' c`` at noise level (not zero) for
contacts that play no part in the separation, and the noise decides
:func:`~graspopt.cones.dual_roots`.  :func:`certificate_root` purifies the
certificate: it projects ``c`` onto the orthogonal complement of those
contacts' wrench columns, which zeroes them exactly; the result is judged by
:func:`~graspopt.cones.dual_roots` on its own, so nothing is assumed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgesdd as _dgesdd

from .duals import dual_roots, idle_contacts
from .layout import Layout


def certificate_root_estimate(layout: Layout, g: NDArray[np.float64], rtol: float = 1e-6, *,
                              general: bool = False) -> tuple[float, bool]:
    """:func:`certificate_root` judged from ``g = W' c`` alone (any positive scale of ``c``).

    Returns ``(root, exact)``.  ``exact`` is False when some contact is idle
    (see :func:`certificate_root`): the certificate then needs purifying, and
    ``root`` is only the estimate with the idle contacts counted as 0, for
    deciding whether purifying is worth it.  ``general=True`` skips the fast
    path (for tests: both must agree).
    """
    if layout.structure.point_exact and not general:   # the friction search's usual case, in a few numpy calls
        ge = g.reshape(layout.m, 3)
        per = np.maximum.reduce(np.abs(ge), axis=1)
        if np.minimum.reduce(per) > rtol * max(float(np.maximum.reduce(per)), 1e-300):   # no idle contact
            return _point_certificate_root(ge), True
    idle = idle_contacts(layout, g, rtol)
    exact = not idle.any()
    if not exact:
        g = np.where(idle[layout.contact_of], 0.0, g)
    return float(np.maximum.reduce(dual_roots(layout, None, g, clean=False, general=general))), exact


def _point_certificate_root(ge: NDArray[np.float64]) -> float:
    """``max`` of :func:`dual_roots`' point-contact root ``|g_t| / g0`` over the rows of ``ge`` (k, 3).

    For contacts that are not idle (no all-zero row): a row with ``g0 <= 0``
    is in no dual cone, whatever ``nu``, so the root is ``inf``.
    """
    g0 = ge[:, 0]
    if np.minimum.reduce(g0) > 0:
        return float(np.maximum.reduce(np.hypot(ge[:, 1], ge[:, 2]) / g0))
    return np.inf


def _project_off(layout: Layout, c: NDArray[np.float64], idle: NDArray[np.bool_]) -> NDArray[np.float64]:
    """``c`` minus its part in the span of the ``idle`` contacts' wrench columns (not normalised)."""
    cols = layout.basis[:, idle[layout.contact_of]]
    U, sv, _, info = _dgesdd(cols, full_matrices=0)
    if info != 0:
        U, sv, _ = np.linalg.svd(cols, full_matrices=False)
    U = U[:, sv > 1e-12 * max(float(sv[0]), 1e-300)]
    out: NDArray[np.float64] = c - U @ (c @ U)
    return out


def certificate_root(layout: Layout, c: NDArray[np.float64], rtol: float = 1e-6,
                     idle: NDArray[np.bool_] | None = None) -> tuple[float, NDArray[np.float64]]:
    """``(max(dual_roots(layout, c')), c')`` for the purified certificate ``c'`` (see the module docstring).

    Contacts whose part of ``W' c`` is below ``rtol`` of the largest are made
    exactly idle.  ``idle`` (m,) adds contacts to project off, whatever their
    part of ``W' c`` (the friction search passes those that complementary
    slackness makes idle).
    """
    g = c @ layout.basis
    if idle is None:
        idle = idle_contacts(layout, g, rtol)
    else:
        idle = idle | idle_contacts(layout, g, rtol)
    if idle.any() and not idle.all():
        out = _project_off(layout, c, idle)
        norm = float(np.sqrt(out @ out))
        if norm > 1e-12:
            c = out / norm
            g = c @ layout.basis
            if layout.structure.point_exact:   # the idle contacts (zero up to rounding now) have root 0
                return _point_certificate_root(g.reshape(layout.m, 3)[~idle]), c
            g[idle[layout.contact_of]] = 0.0   # zero up to rounding after the projection
            return float(dual_roots(layout, c, g, clean=False).max()), c
        return float(dual_roots(layout, c, g).max()), c
    # no contact is below rtol (> DUAL_ZERO_RTOL) of the largest: dual_roots' cleanup would be a no-op
    return float(np.maximum.reduce(dual_roots(layout, c, g, clean=False))), c
