"""The float64 distances of the pad rays' first hits, compiled with numba (used when numba is installed).

The arithmetic of :func:`graspopt.poses._rays.cast`'s numpy path, in the same order (no fastmath, so no
fused multiply-adds): the same bits in one pass over the rays instead of a dozen array passes.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def plane_hits(tri: NDArray[np.int64], o: NDArray[np.float64], d: NDArray[np.float64], K: int,
               normals: NDArray[np.float64], offsets: NDArray[np.float64], reach: float, grazing: float
               ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_],
                          NDArray[np.int64]]:   # pragma: no cover (compiled)
    """``(travel, front, back, faces)`` (M,) of rays ``o`` (M, 3) along ``d[i // K]`` (unit) whose first face is
    ``tri`` (M,) (-1: none): the distance to the plane ``n . x = offset`` of that face, clipped at 0, for a
    face seen from outside (``n . d < -grazing``) within ``reach``; ``back`` marks faces seen from inside."""
    M = tri.shape[0]
    travel = np.full(M, np.inf)
    front = np.zeros(M, dtype=np.bool_)
    back = np.zeros(M, dtype=np.bool_)
    faces = np.full(M, -1, dtype=np.int64)
    for i in range(M):
        f = tri[i]
        if f < 0:
            continue
        j = i // K
        n0, n1, n2 = normals[f, 0], normals[f, 1], normals[f, 2]
        nd = n0 * d[j, 0] + n1 * d[j, 1] + n2 * d[j, 2]
        if nd > grazing:
            back[i] = True
        elif nd < -grazing:
            t = (offsets[f] - (o[i, 0] * n0 + o[i, 1] * n1 + o[i, 2] * n2)) / nd
            if t <= 0.0:     # numpy's maximum(t, 0.0): -0.0 becomes 0.0 too
                t = 0.0
            if t <= reach:
                front[i] = True
                travel[i] = t
                faces[i] = f
    return travel, front, back, faces


@njit(cache=True)
def ray_origins(poses: NDArray[np.float64], half: float, yz: NDArray[np.float64]
                ) -> NDArray[np.float64]:   # pragma: no cover (compiled)
    """(N, 2, K, 3) ``t + (-+half) x + y R_y + z R_z`` for pad points ``yz`` (N, 2, K, 2) of poses (N, 4, 4),
    summed left to right as :func:`graspopt.poses._rays.ray_frames`'s numpy expression."""
    N, K = poses.shape[0], yz.shape[2]
    out = np.empty((N, 2, K, 3))
    for n in range(N):
        for s in range(2):
            side = -half if s == 0 else half
            for k in range(K):
                y, z = yz[n, s, k, 0], yz[n, s, k, 1]
                for c in range(3):
                    out[n, s, k, c] = ((poses[n, c, 3] + side * poses[n, c, 0]) + y * poses[n, c, 1]) + z * poses[n, c, 2]
    return out
