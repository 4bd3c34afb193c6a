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



@njit(cache=True)
def may_touch(V: NDArray[np.float64], faces: NDArray[np.int64], starts: NDArray[np.int64],
              centre: NDArray[np.float64], half: NDArray[np.float64], R: NDArray[np.float64], kinds: int,
              margin: float) -> NDArray[np.bool_]:   # pragma: no cover (compiled)
    """(K,) whether box ``k`` (centre, half sizes, axes the columns of ``R[k]``) may meet one of the faces
    ``faces[starts[b]:starts[b + 1]]`` (vertex ids of ``V``) of its part ``b = k % kinds``: False only when
    each of those faces has its three vertices beyond one face plane of the box grown by ``margin``.

    The box-frame coordinates are rounded here in their own way, far within ``margin`` of numpy's: a face
    the exact stage would find in the box, or not separated by the box's own axes, is never ruled out.
    """
    K = centre.shape[0]
    out = np.zeros(K, dtype=np.bool_)
    code = np.zeros(V.shape[0], dtype=np.uint8)
    stamp = np.full(V.shape[0], -1, dtype=np.int64)          # the box each vertex's code was made for
    for k in range(K):
        b = k % kinds
        for j in range(starts[b], starts[b + 1]):
            c_and = 0xFF
            for q in range(3):
                p = faces[j, q]
                if stamp[p] != k:
                    c = 0
                    for a in range(3):
                        x = (R[k, 0, a] * (V[p, 0] - centre[k, 0]) + R[k, 1, a] * (V[p, 1] - centre[k, 1])
                             + R[k, 2, a] * (V[p, 2] - centre[k, 2]))
                        h = half[k, a] + margin
                        if x > h:
                            c |= 1 << (2 * a)
                        if x < -h:
                            c |= 1 << (2 * a + 1)
                    code[p] = c
                    stamp[p] = k
                c_and &= code[p]
            if c_and == 0:
                out[k] = True
                break
    return out


@njit(cache=True)
def near_parts(V: NDArray[np.float64], faces: NDArray[np.int64], lo: NDArray[np.float64],
               hi: NDArray[np.float64]) -> NDArray[np.int64]:   # pragma: no cover (compiled)
    """(F,) per face, bit ``b`` set when its bounding box meets the box ``[lo[b], hi[b]]`` (a triangle misses
    a box exactly when its three vertices lie beyond one face plane of it): the comparisons of
    :func:`graspopt.poses._boxhit._near_faces`, for all the boxes in one pass."""
    n_box = lo.shape[0]
    code = np.zeros((V.shape[0], n_box), dtype=np.int64)
    for p in range(V.shape[0]):
        for b in range(n_box):
            c = 0
            for a in range(3):
                if V[p, a] > hi[b, a]:
                    c |= 1 << (2 * a)
                if V[p, a] < lo[b, a]:
                    c |= 1 << (2 * a + 1)
            code[p, b] = c
    out = np.zeros(faces.shape[0], dtype=np.int64)
    for j in range(faces.shape[0]):
        bits = 0
        for b in range(n_box):
            if (code[faces[j, 0], b] & code[faces[j, 1], b] & code[faces[j, 2], b]) == 0:
                bits |= 1 << b
        out[j] = bits
    return out
