"""How far local forces lie inside their cones, and up to which ``nu = 1/mu`` they stay inside."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .layout import Layout


def cone_margins(layout: Layout, x: NDArray[np.float64],
                 nu: NDArray[np.float64] | float | None = None, *, general: bool = False) -> NDArray[np.float64]:
    """Per-contact margin of local forces ``x`` inside the cones, shape (m,).

    For an exact point contact this is ``f_n - ||f_t|| / mu``; in general the
    largest ``s`` with ``M (x_i - s e_n) in K_i``.  Positive means strictly
    inside, in units of force.  Computed in numpy, independent of any solver.
    ``general=True`` skips the fast path (for tests: both must agree).
    """
    mvals = layout.cone_values(nu)
    st = layout.structure
    if st.diagonal and len(st.blocks) == 1 and not general:   # one kind of exact point / soft cone: y = M x
        yb = (mvals * x).reshape(layout.m, -1)
        margins: NDArray[np.float64] = yb[:, 0] - np.sqrt((yb[:, 1:] ** 2).sum(axis=1))
        return margins
    y = np.zeros(layout.n_rows)
    np.add.at(y, layout.m_rows, mvals * x[layout.m_cols])
    out = np.empty(layout.m)
    for _, idx, row0, nr, cone_kind in layout.blocks:
        yb = y[row0:row0 + len(idx) * nr].reshape(len(idx), nr)
        if cone_kind == "soc":
            out[idx] = yb[:, 0] - np.linalg.norm(yb[:, 1:], axis=1)
        else:
            hb = layout.h[row0:row0 + len(idx) * nr].reshape(len(idx), nr)
            out[idx] = (yb / hb).min(axis=1)
    return out


def margin_roots(layout: Layout, x: NDArray[np.float64], *, general: bool = False) -> NDArray[np.float64]:
    """Per contact, the largest ``nu`` at which ``x`` stays in the cone.

    ``inf`` when ``x`` is inside for every ``nu >= 0``; ``-inf`` when it is
    outside even at ``nu = 0`` (infinite friction).

    ``M(nu) x`` is affine in ``nu`` row by row (``y = y0 + nu y1``); for a
    second-order block the head has no ``nu`` part.  Used by the friction
    search: a witness ``x`` with all normal forces positive shows force
    closure (given full rank) for every ``nu`` below this root.
    ``general=True`` skips the fast paths (for tests: all must agree).
    """
    st = layout.structure
    if st.point_exact and not general:   # f_n >= nu ||f_t||
        f = x.reshape(layout.m, 3)
        fn, ft = f[:, 0], np.hypot(f[:, 1], f[:, 2])
        if np.minimum.reduce(fn) >= 0 and np.minimum.reduce(ft) > 0:   # the usual case: every root finite
            return fn / ft
        pos = ft > 0
        return np.where(fn >= 0, np.where(pos, fn / np.where(pos, ft, 1.0), np.inf), -np.inf)
    if st.diagonal and not general:   # exact point / soft cones: row i of M is variable i
        y0, y1 = layout.m_const * x, st.m_nu * x
    else:
        y0 = np.zeros(layout.n_rows)
        y1 = np.zeros(layout.n_rows)
        np.add.at(y0, layout.m_rows, layout.m_const * x[layout.m_cols])
        np.add.at(y1, layout.m_rows, layout.m_nu * x[layout.m_cols])
    out = np.full(layout.m, np.inf)
    for _, idx, row0, nr, cone_kind in layout.blocks:
        sl = slice(row0, row0 + len(idx) * nr)
        a0 = y0[sl].reshape(len(idx), nr)
        a1 = y1[sl].reshape(len(idx), nr)
        out[idx] = _soc_roots(a0, a1) if cone_kind == "soc" else _halfspace_roots(a0, a1)
    return out


def _soc_roots(a0: NDArray[np.float64], a1: NDArray[np.float64]) -> NDArray[np.float64]:
    """Largest ``nu`` with ``a0 + nu a1`` in the second-order cone (the head ``a0[:, 0]`` has no ``nu`` part)."""
    head = a0[:, 0]
    b, a = a0[:, 1:], a1[:, 1:]
    aa = (a * a).sum(axis=1)
    ab = (a * b).sum(axis=1)
    bb = (b * b).sum(axis=1)
    disc = ab * ab - aa * (bb - head * head)
    with np.errstate(divide="ignore", invalid="ignore"):
        root = (-ab + np.sqrt(np.maximum(disc, 0.0))) / aa
    ok = (head >= 0) & (head * head >= bb)   # inside at nu = 0
    out: NDArray[np.float64] = np.where(ok, np.where(aa > 0, root, np.inf), -np.inf)
    return out


def _halfspace_roots(a0: NDArray[np.float64], a1: NDArray[np.float64]) -> NDArray[np.float64]:
    """Largest ``nu`` with every row of ``a0 + nu a1`` non-negative."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(a1 < 0, -a0 / a1, np.inf)
    r = np.where(a0 < 0, -np.inf, r)
    out: NDArray[np.float64] = r.min(axis=1)
    return out
