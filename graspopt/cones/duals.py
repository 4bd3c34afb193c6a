"""Dual cones: whether a wrench direction ``c`` separates each contact's wrenches, and from which ``nu``.

``g = W' c`` restricted to contact ``i`` is in the contact's dual cone when
``c . w >= 0`` for every wrench ``w`` it can apply.  At unit normal force the
cone's cross-section in ``z = (f_t / mu, tau / torsion)`` is the unit ball
(exact) or the polytope :attr:`ConeKind.cross_section` (pyramids), so with
the weighted tangential part ``s g_t = (mu g_t, torsion g_tau)`` the check is
``g_n - ||s g_t|| >= 0`` (exact) or ``g_n + min_v (s g_t) . v >= 0``.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray

from .layout import Layout
from .models import KINDS, ConeKind, Kind, Role

_INF_FRICTION_TOL = 1e-9
DUAL_ZERO_RTOL = 1e-12


def _scaled_tangent(mu: NDArray[np.float64], gt: NDArray[np.float64]) -> NDArray[np.float64]:
    """``mu * g_t``; with ``mu = inf`` a tangential part below 1e-9 counts as zero."""
    finite = np.isfinite(mu)
    safe = np.where(finite, mu, 0.0)
    out = safe * gt
    return np.where(finite, out, np.where(np.abs(gt) <= _INF_FRICTION_TOL, 0.0, np.inf))


def _cross_section(ck: ConeKind, spec: tuple[str, int]) -> NDArray[np.float64] | None:
    """The pyramid's cross-section vertices, or None for the exact (round) cone."""
    if spec[0] == "exact" or ck.cross_section is None:
        return None
    return ck.cross_section(*spec)


def _parts(layout: Layout, g: NDArray[np.float64], ck: ConeKind, idx: NDArray[np.int64]) -> tuple[
        NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``g_n`` (p,), the tangential ``g_t`` (p, t) and the weighted torsional ``torsion g_tau`` (p,) of contacts ``idx``."""
    off = layout.offset[idx]
    nt = ck.n_tangent
    gt = g[off[:, None] + 1 + np.arange(nt)[None, :]]
    gtau = g[off + nt + 1] * layout.gamma[idx] if ck.has_torsion else np.zeros(len(idx))
    return g[off], gt, gtau


def dual_margins(layout: Layout, c: NDArray[np.float64], nu: NDArray[np.float64] | None = None, *,
                 general: bool = False) -> NDArray[np.float64]:
    """How far ``g_i = W_i' c`` lies inside each contact's dual cone, shape (m,).

    ``g_i`` in the dual cone means ``c . w >= 0`` for every wrench ``w`` contact
    ``i`` can apply.  Returned per contact: the minimum of ``g_i . e`` over
    the cone's unit-normal-force extreme rays ``e`` (>= 0 means inside).
    For exact cones this is ``g_n - ||(mu g_t, torsion g_tau)||``; with
    ``mu = inf`` any tangential component counts as outside.
    ``general=True`` skips the fast paths (for tests: all must agree).
    """
    st = layout.structure
    name = layout.cone_spec[0]
    if nu is None and name == "exact" and st.plain and st.all_frictional and layout.dim == 3 and not general:
        # point contacts with their own finite mu (the common case): g_n - mu ||g_t||
        gp = (c @ layout.basis).reshape(layout.m, 3)
        return gp[:, 0] - layout.mu * np.hypot(gp[:, 1], gp[:, 2])
    nu = layout.nu if nu is None else nu
    g = layout.basis.T @ c
    if name == "exact" and np.all(nu[st.frictional] > 0) and not general:  # finite friction everywhere
        # one formula for every exact model: g_n - ||(mu g_t1, mu g_t2, torsion g_tau)||
        ge = np.append(g, 0.0)[st.gather]            # (m, 4)
        fr = st.frictional
        mu = np.where(fr, layout.mu, 0.0) if nu is layout.nu else np.where(fr, 1.0 / np.where(fr, nu, 1.0), 0.0)
        ge[:, 1:3] *= mu[:, None]
        ge[:, 3] *= layout.gamma
        margins: NDArray[np.float64] = ge[:, 0] - np.sqrt((ge[:, 1:] ** 2).sum(axis=1))
        return margins
    out = np.empty(layout.m)
    with np.errstate(divide="ignore"):
        mu = np.where(nu > 0, 1.0 / np.where(nu > 0, nu, 1.0), np.inf)
    for kind, idx, *_ in layout.blocks:
        ck = KINDS[Kind(kind)]
        g0, gt, gtau = _parts(layout, g, ck, idx)
        sgt = _scaled_tangent(mu[idx][:, None], gt)
        if ck.has_torsion:
            sgt = np.column_stack([sgt, gtau])
        V = _cross_section(ck, layout.cone_spec)
        out[idx] = g0 - np.linalg.norm(sgt, axis=1) if V is None else g0 + (sgt @ V.T).min(axis=1)
    return out


def dual_roots(layout: Layout, c: NDArray[np.float64] | None, g: NDArray[np.float64] | None = None, *,
               clean: bool = True, general: bool = False) -> NDArray[np.float64]:
    """Per contact, the smallest ``nu`` from which ``W_i' c`` lies in the dual cone.

    The dual cone grows with ``nu = 1/mu`` (less friction, fewer wrenches), so a
    separating wrench ``c`` valid at ``nu`` stays valid for every larger
    ``nu``.  ``max`` over contacts of this root is the exact smallest ``nu``
    at which ``c`` certifies "not force closure".  ``inf`` when ``c`` is not
    a certificate for any ``nu``.  ``g = W' c`` may be passed when known, and
    ``clean=False`` when its idle contacts are exactly zero already.
    ``general=True`` skips the fast path (for tests: both must agree).
    """
    if g is None:
        g = cast("NDArray[np.float64]", c) @ layout.basis
    if clean:
        # a contact the certificate does not involve has g_i = 0; clear solver noise there
        idle = idle_contacts(layout, g, DUAL_ZERO_RTOL)
        if idle.any():
            g = np.where(idle[layout.contact_of], 0.0, g)
    st = layout.structure
    if layout.cone_spec[0] == "exact" and st.diagonal and len(st.blocks) == 1 and st.blocks[0][4] == "soc" \
            and not general:
        return _single_soc_roots(layout, g)
    out = np.zeros(layout.m)
    for kind, idx, *_ in layout.blocks:
        ck = KINDS[Kind(kind)]
        g0, gt, gtau = _parts(layout, g, ck, idx)
        V = _cross_section(ck, layout.cone_spec)
        out[idx] = _exact_roots(g0, gt, gtau) if V is None else _pyramid_roots(g0, gt, gtau, V, ck)
    return out


def _single_soc_roots(layout: Layout, g: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`dual_roots` for one kind of exact point / soft contact: ``nu >= |g_t| / sqrt(g0^2 - gtau^2)``."""
    ge = g.reshape(layout.m, -1)
    g0, tn = ge[:, 0], np.hypot(ge[:, 1], ge[:, 2])
    if ge.shape[1] == 3 and np.minimum.reduce(g0) > 0:   # point contacts, the usual case
        return tn / g0
    head2 = g0 * g0 - (ge[:, Role.TORSION] * layout.gamma) ** 2 if ge.shape[1] == 4 else g0 * g0
    inside = (g0 > 0) & (head2 > 0)
    return np.where(inside, tn / np.sqrt(np.where(inside, head2, 1.0)),
                    np.where((tn == 0) & (g0 >= 0) & (head2 >= 0), 0.0, np.inf))


def _exact_roots(g0: NDArray[np.float64], gt: NDArray[np.float64], gtau: NDArray[np.float64]) -> NDArray[np.float64]:
    """``g0 >= ||(g_t / nu, gtau)||``  <=>  ``nu >= ||g_t|| / sqrt(g0^2 - gtau^2)``."""
    head2 = g0 * g0 - gtau * gtau
    tn = np.linalg.norm(gt, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = tn / np.sqrt(head2)
    r = np.where(tn == 0, 0.0, r)
    out: NDArray[np.float64] = np.where((g0 >= 0) & (head2 >= 0),
                                        np.where(head2 > 0, r, np.where(tn == 0, 0.0, np.inf)), np.inf)
    return out


def _pyramid_roots(g0: NDArray[np.float64], gt: NDArray[np.float64], gtau: NDArray[np.float64],
                   V: NDArray[np.float64], ck: ConeKind) -> NDArray[np.float64]:
    """``g0 + gtau v3_j + (1/nu) g_t . v12_j >= 0`` for every extreme point ``v_j``."""
    nt = ck.n_tangent
    v3 = V[:, nt] if ck.has_torsion else np.zeros(len(V))
    const = g0[:, None] + gtau[:, None] * v3[None, :]
    lin = gt @ V[:, :nt].T
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(lin >= 0, np.where(const >= 0, 0.0, np.inf), np.where(const > 0, -lin / const, np.inf))
    out: NDArray[np.float64] = r.max(axis=1)
    return out


def contact_abs_max(layout: Layout, g: NDArray[np.float64]) -> NDArray[np.float64]:
    """``max_j |g_j|`` over each contact's variables, shape (m,)."""
    st = layout.structure
    if isinstance(st.normal_rows, slice):   # every contact has the same number of variables
        amax: NDArray[np.float64] = np.maximum.reduce(np.abs(g).reshape(layout.m, -1), axis=1)
        return amax
    per = np.zeros(layout.m)
    np.maximum.at(per, layout.contact_of, np.abs(g))
    return per


def idle_contacts(layout: Layout, g: NDArray[np.float64], rtol: float) -> NDArray[np.bool_]:
    """Contacts whose part of ``g = W' c`` is below ``rtol`` of the largest (max-abs per contact)."""
    per = contact_abs_max(layout, g)
    return per <= rtol * max(float(np.maximum.reduce(per)), 1e-300)
