"""The compiled stages of :mod:`graspopt.poses._boxhit` (used when numba is installed).

* :func:`near_parts`: the faces whose bounding boxes meet each part's, one pass over the faces;
* :func:`may_touch`: the scan that calls a box apart from its near faces or surely on one of them, with
  tolerances far above its own rounding (:func:`pair_state`), leaving the rest to the exact stage;
* :func:`box_axis_survivors`: the box-axis step of the exact stage, the same decisions as numpy's
  (comparisons of the same float64 box-frame coordinates, no arithmetic of its own), in one pass over
  the vertices and the triangles of each box instead of a dozen numpy passes.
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
def _axis(lo: float, hi: float, r: float, tol: float) -> int:   # pragma: no cover (compiled)
    """-1: the projection ``[lo, hi]`` of a triangle lies beyond ``[-r, r]`` (the box's) by more than ``tol``;
    1: the two overlap by more than ``tol``; 0: neither."""
    if lo > r + tol or hi < -r - tol:
        return -1
    if lo < r - tol and hi > -r + tol:
        return 1
    return 0


@njit(cache=True)
def pair_state(v: NDArray[np.float64], half: NDArray[np.float64], m: float, size: float, e: NDArray[np.float64],
               length: NDArray[np.float64]) -> int:   # pragma: no cover (compiled)
    """The 13 separating axes of triangle ``v`` (3 vertices, 3 coordinates: box frame) and the box of half
    sizes ``half`` centred at the origin: -1 when one axis separates them by more than its tolerance, 1
    when every axis overlaps them by more than its tolerance (so that no axis separates them to
    rounding), else 0.  The tolerances are the length ``m`` times the scale of each axis's projections:
    1 on the box's axes, ``(|e| + size)`` on an edge ``e``'s cross products, ``(|e_0| + size)(|e_1| + size)``
    on the normal (``size`` bounds the coordinates, ``|.|`` the 1-norm), above every rounding of the
    projections, which is a few units in the last place of those scales times ``size``.  ``e`` (3, 3) and
    ``length`` (3,) are scratch space."""
    state = 1
    for a in range(3):                                      # the box's own axes
        s = _axis(min(v[0, a], v[1, a], v[2, a]), max(v[0, a], v[1, a], v[2, a]), half[a], m)
        if s < 0:
            return -1
        state = min(state, s)
    for i in range(3):
        for a in range(3):
            e[i, a] = v[(i + 1) % 3, a] - v[i, a]
        length[i] = abs(e[i, 0]) + abs(e[i, 1]) + abs(e[i, 2]) + size
    n0 = e[0, 1] * e[1, 2] - e[0, 2] * e[1, 1]
    n1 = e[0, 2] * e[1, 0] - e[0, 0] * e[1, 2]
    n2 = e[0, 0] * e[1, 1] - e[0, 1] * e[1, 0]
    d = n0 * v[0, 0] + n1 * v[0, 1] + n2 * v[0, 2]
    s = _axis(d, d, half[0] * abs(n0) + half[1] * abs(n1) + half[2] * abs(n2), m * length[0] * length[1])
    if s < 0:
        return -1
    state = min(state, s)
    for c in range(3):                                      # axis (box axis c) x (edge i)
        a, b = (c + 1) % 3, (c + 2) % 3
        for i in range(3):
            p0 = e[i, a] * v[0, b] - e[i, b] * v[0, a]
            p1 = e[i, a] * v[1, b] - e[i, b] * v[1, a]
            p2 = e[i, a] * v[2, b] - e[i, b] * v[2, a]
            r = half[a] * abs(e[i, b]) + half[b] * abs(e[i, a])
            s = _axis(min(p0, p1, p2), max(p0, p1, p2), r, m * length[i])
            if s < 0:
                return -1
            state = min(state, s)
    return state


@njit(cache=True)
def may_touch(V: NDArray[np.float64], faces: NDArray[np.int64], starts: NDArray[np.int64],
              face_lo: NDArray[np.float64], face_hi: NDArray[np.float64], centre: NDArray[np.float64],
              half: NDArray[np.float64], R: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
              kinds: int, margin: float, size: float) -> NDArray[np.int8]:   # pragma: no cover (compiled)
    """(K,) what a scan of the faces ``starts[b]:starts[b + 1]`` (rows of ``faces``: vertex ids of ``V``; their
    bounding boxes ``face_lo``, ``face_hi``) of its part ``b = k % kinds`` settles for box ``k`` (centre, half
    sizes, axes the columns of ``R[k]``, object-frame bounding box ``[lo[k], hi[k]]``):

    * 0, apart: each face has a bounding box apart from the box's by more than ``margin`` on one axis, or
      one of the 13 separating axes separates it from the box by more than its tolerance
      (:func:`pair_state` with ``margin``);
    * 2, hit: every axis overlaps one of the faces and the box by more than its tolerance;
    * 1: neither (the exact stage decides).

    The box-frame coordinates are rounded here in their own way, far within the tolerances of numpy's
    (``size`` bounds the coordinates): a box the exact stage would find on a triangle is never called
    apart, and one called hit is found on that triangle by the exact stage too.
    """
    K = centre.shape[0]
    out = np.zeros(K, dtype=np.int8)
    loc = np.empty((V.shape[0], 3))
    stamp = np.full(V.shape[0], -1, dtype=np.int64)          # the box each vertex's coordinates were made for
    v, e, length = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    for k in range(K):
        b = k % kinds
        l0, l1, l2 = lo[k, 0] - margin, lo[k, 1] - margin, lo[k, 2] - margin
        h0, h1, h2 = hi[k, 0] + margin, hi[k, 1] + margin, hi[k, 2] + margin
        for j in range(starts[b], starts[b + 1]):
            if not ((face_lo[j, 0] <= h0) & (face_lo[j, 1] <= h1) & (face_lo[j, 2] <= h2)
                    & (face_hi[j, 0] >= l0) & (face_hi[j, 1] >= l1) & (face_hi[j, 2] >= l2)):
                continue
            for q in range(3):
                p = faces[j, q]
                if stamp[p] != k:
                    for a in range(3):
                        loc[p, a] = (R[k, 0, a] * (V[p, 0] - centre[k, 0]) + R[k, 1, a] * (V[p, 1] - centre[k, 1])
                                     + R[k, 2, a] * (V[p, 2] - centre[k, 2]))
                    stamp[p] = k
                v[q] = loc[p]
            s = pair_state(v, half[k], margin, size, e, length)
            if s > 0:
                out[k] = 2
                break
            if s == 0:
                out[k] = 1
    return out


@njit(cache=True)
def near_parts(face_lo: NDArray[np.float64], face_hi: NDArray[np.float64], lo: NDArray[np.float64],
               hi: NDArray[np.float64]) -> NDArray[np.int64]:   # pragma: no cover (compiled)
    """(F,) per face, bit ``b`` set when its bounding box ``[face_lo, face_hi]`` meets the box ``[lo[b], hi[b]]``
    (a triangle misses a box exactly when its three vertices lie beyond one face plane of it): the
    comparisons of :func:`graspopt.poses._boxhit._near_faces`, for all the boxes in one pass."""
    n_box = lo.shape[0]
    out = np.zeros(face_lo.shape[0], dtype=np.int64)
    for j in range(face_lo.shape[0]):
        bits = 0
        for b in range(n_box):
            meets = True
            for a in range(3):
                if face_lo[j, a] > hi[b, a] or face_hi[j, a] < lo[b, a]:
                    meets = False
                    break
            if meets:
                bits |= 1 << b
        out[j] = bits
    return out
