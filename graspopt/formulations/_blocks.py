"""COO pieces shared by the formulations (equilibrium rows, cone rows)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..cones import Layout

# COO triplet: rows, columns, values
COO = tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]


def equilibrium_rows(layout: Layout, row0: int = 0) -> COO:
    """COO of the wrench basis ``W`` (all entries structural) at rows ``row0..row0+D``."""
    d, n = layout.basis.shape
    rows = np.repeat(np.arange(d), n) + row0
    cols = np.tile(np.arange(n), d)
    return rows, cols, layout.basis.ravel()


def cone_rows(layout: Layout, row0: int, nu: NDArray[np.float64] | float | None = None,
              margin_col: int | None = None) -> COO:
    """COO of ``-M(nu)`` at rows ``row0..``; with ``margin_col``, ``+h`` in that column.

    In the standard form ``A z + s = b`` with ``b = 0`` these rows say
    ``M (x - margin * a) in K``.
    """
    rows = [layout.m_rows + row0]
    cols = [layout.m_cols]
    vals = [-layout.cone_values(nu)]
    if margin_col is not None:
        nz = np.flatnonzero(layout.h)
        rows.append(nz + row0)
        cols.append(np.full(len(nz), margin_col))
        vals.append(layout.h[nz])
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def stack(*parts: COO) -> COO:
    """Concatenate COO triplets."""
    r, c, v = zip(*parts)
    return np.concatenate(r), np.concatenate(c), np.concatenate(v)
