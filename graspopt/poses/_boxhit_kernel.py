"""The box-axis stage of :mod:`graspopt.poses._boxhit` compiled with numba (used when numba is installed).

The same decisions as the numpy stage (comparisons of the same float64 box-frame coordinates, no
arithmetic of its own), in one pass over the vertices and the triangles of each box instead of a dozen
numpy passes over (boxes, vertices) and (boxes, triangles) arrays.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def box_axis_survivors(loc: NDArray[np.float64], half: NDArray[np.float64], tri: NDArray[np.int64]
                       ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:   # pragma: no cover (compiled)
    """``(hit (k,), survive (k, n))``: box ``i`` holds a vertex of ``loc`` (k, 3, v: box-frame coordinates,
    half sizes ``half`` (k, 3)), else triangle ``j`` of ``tri`` (n, 3) survives when no face plane of the box
    has all three of its vertices strictly beyond it (the box's own 3 separating axes)."""
    k, _, v = loc.shape
    n = tri.shape[0]
    hit = np.zeros(k, dtype=np.bool_)
    survive = np.zeros((k, n), dtype=np.bool_)
    code = np.empty(v, dtype=np.uint8)
    for i in range(k):
        inside = False
        for p in range(v):
            c = 0
            for axis in range(3):
                x, h = loc[i, axis, p], half[i, axis]
                if x > h:
                    c |= 1 << (2 * axis)
                if x < -h:
                    c |= 1 << (2 * axis + 1)
            code[p] = c
            if c == 0:
                inside = True
        if inside:
            hit[i] = True
            continue
        for j in range(n):
            if (code[tri[j, 0]] & code[tri[j, 1]] & code[tri[j, 2]]) == 0:
                survive[i, j] = True
    return hit, survive
