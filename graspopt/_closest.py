"""Exact closest points on a triangle mesh from k-d trees of covering samples (scipy), built once per mesh.

Every triangle ``T`` gets sample points with a covering radius ``rho_T``:
every point of ``T`` lies within ``rho_T`` of one of its samples (the
centroids of the ``s^2`` congruent sub-triangles of a regular subdivision,
``rho_T = r_T / s`` with ``r_T`` the largest distance of a vertex from the
centroid).  If ``q`` is the closest point of ``T`` to ``p``, some sample
``x`` of ``T`` has ``|p - x| <= |p - q| + rho_T``.  So once a candidate at
distance ``d`` is known, every triangle closer than ``d`` has a sample within
``d + rho_T`` of ``p``: querying every sample within ``d + R`` (``R`` the
largest covering radius of a class of triangles) finds all triangles that
can beat the candidate, and the answer is exact.  Triangles are grouped in
classes of similar covering radius, one tree each, so a fine region is not
searched with the radius of the coarsest triangle.

Ties: when the nearest point lies on several triangles (an edge or a vertex;
the same point up to ``1e-9`` of the mesh's diagonal) and ``p`` is off the
surface, the triangle whose normal points most towards ``p`` wins (trimesh's
rule, over all such triangles rather than the nearest two); other ties go
to the lower face index.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

MAX_SAMPLES = 200_000   # total samples over all triangles: bounds the index's memory (about 60 bytes each)
MIN_SAMPLES = 4096      # coarse meshes still get fine samples (a few large triangles)
SAMPLES_PER_FACE = 8    # average samples per triangle
MAX_CLASSES = 6         # covering-radius classes (one tree each): factors of 4 between neighbouring classes
FIRST_K = 8             # nearest samples per class asked first (settles most points near the surface)
SECOND_K = 64           # then up to this many within the bound; a ball query only beyond that
TIE = 1e-9              # closest points of two triangles within TIE * (mesh diagonal) are the same point


@dataclass(frozen=True)
class SurfaceIndex:
    """Sample trees of a triangle mesh for :func:`closest_points` (build with :func:`surface_index`).

    ``size`` is the diagonal of the bounding box (the scale of the tie tolerance), ``trees[c]`` holds the samples of class ``c``, ``owners[c]`` their triangles and ``radius[c]`` the
    largest covering radius in that class (metres).
    """

    triangles: NDArray[np.float64]
    normals: NDArray[np.float64]
    size: float
    trees: tuple[cKDTree, ...]
    owners: tuple[NDArray[np.int64], ...]
    radius: tuple[float, ...]


def _sub_centroids(s: int) -> NDArray[np.float64]:
    """Barycentric coordinates (s^2, 3) of the centroids of the regular s-subdivision's sub-triangles."""
    i, j = np.meshgrid(np.arange(s), np.arange(s), indexing="ij")
    up = (i + j <= s - 1)
    down = (i + j <= s - 2)
    x = np.concatenate([(3 * i[up] + 1), (3 * i[down] + 2)]) / (3.0 * s)
    y = np.concatenate([(3 * j[up] + 1), (3 * j[down] + 2)]) / (3.0 * s)
    return np.stack([1.0 - x - y, x, y], axis=1)


def _subdivisions(r: NDArray[np.float64]) -> NDArray[np.int64]:
    """Subdivisions per triangle: covering radii ``r / s`` down to a common length h, the smallest
    (halving from the largest radius) for which the samples stay within ``SAMPLES_PER_FACE`` per
    triangle, at least ``MIN_SAMPLES`` and at most ``MAX_SAMPLES`` in all.  Fine samples let the
    first k nearest settle a query (the k-th sample beyond ``d + R``) without a ball query."""
    budget = int(np.clip(SAMPLES_PER_FACE * r.size, MIN_SAMPLES, max(MAX_SAMPLES, r.size)))
    h = float(r.max()) if r.size and r.max() > 0 else 1.0
    s = np.ones(r.size, dtype=np.int64)
    for _ in range(60):
        finer = np.maximum(np.ceil(r / (0.5 * h)), 1).astype(np.int64)
        if int(np.sum(finer * finer)) > budget:
            break
        s, h = finer, 0.5 * h
    return s


def surface_index(triangles: NDArray[np.float64], normals: NDArray[np.float64]) -> SurfaceIndex:
    """The index of triangles (F, 3, 3) with unit face normals (F, 3)."""
    tri = np.ascontiguousarray(triangles, dtype=float)
    centre = tri.mean(axis=1)
    r = np.linalg.norm(tri - centre[:, None, :], axis=2).max(axis=1)
    s = _subdivisions(r)
    rho = r / s
    points, owners, rhos = [], [], []
    for k in np.unique(s):   # a few distinct subdivisions, not a loop over triangles
        ids = np.flatnonzero(s == k)
        bary = _sub_centroids(int(k))
        points.append(np.einsum("sv,tvd->tsd", bary, tri[ids]).reshape(-1, 3))
        owners.append(np.repeat(ids, bary.shape[0]))
        rhos.append(np.repeat(rho[ids], bary.shape[0]))
    pts, own, rh = np.concatenate(points), np.concatenate(owners), np.concatenate(rhos)
    low = max(float(rh.min()), 1e-300)
    cls = np.minimum(np.floor(np.log(np.maximum(rh, low) / low) / np.log(4.0)), MAX_CLASSES - 1).astype(int)
    trees, own_c, rad = [], [], []
    for c in np.unique(cls):
        sel = cls == c
        trees.append(cKDTree(pts[sel]))
        own_c.append(own[sel])
        rad.append(float(rh[sel].max()))
    size = float(np.linalg.norm(np.ptp(tri.reshape(-1, 3), axis=0))) or 1.0
    return SurfaceIndex(tri, np.asarray(normals, dtype=float), size, tuple(trees), tuple(own_c), tuple(rad))


def _triangle_points(tri: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Closest points of triangles tri (n, 3, 3) to points p (n, 3) (Ericson's regions, vectorised)."""
    from trimesh.triangles import closest_point

    return np.asarray(closest_point(tri, p))


def _best(index: SurfaceIndex, p: NDArray[np.float64], rows: NDArray[np.int64], faces: NDArray[np.int64],
          n: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The nearest of the candidate faces of every point (rows[i] is the point of candidate faces[i])."""
    F = index.triangles.shape[0]
    pair = np.unique(rows * F + faces)   # sorted by point, then face
    rows, faces = pair // F, pair % F
    q = _triangle_points(index.triangles[faces], p[rows])
    v = p[rows] - q
    d2 = np.einsum("ij,ij->i", v, v)
    order = np.lexsort((faces, d2, rows))   # per point: nearest first, lower face index on exact ties
    rows, faces, q, v, d2 = rows[order], faces[order], q[order], v[order], d2[order]
    first = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    lead = np.repeat(first, np.diff(np.r_[first, rows.size]))      # each candidate's point's nearest
    tie = (TIE * index.size) ** 2   # the same closest point, up to rounding
    sq = q - q[lead]
    band = (np.einsum("ij,ij->i", sq, sq) <= tie) & (d2[lead] > tie)
    pick = first.copy()
    if np.count_nonzero(band) > first.size:   # ties: the face whose normal points most towards the point
        facing = np.where(band, np.einsum("ij,ij->i", index.normals[faces], v) / np.sqrt(np.maximum(d2, tie)),
                          -np.inf)
        best = np.lexsort((-facing, rows))   # per point, most facing first (stable: nearest among equals)
        pick = best[np.flatnonzero(np.r_[True, rows[best][1:] != rows[best][:-1]])]
    out_q = np.empty((n, 3))
    out_d = np.full(n, np.inf)
    out_f = np.full(n, -1, dtype=np.int64)
    who = rows[pick]
    out_q[who], out_d[who], out_f[who] = q[pick], np.sqrt(d2[pick]), faces[pick]
    return out_q, out_d, out_f


def closest_points(index: SurfaceIndex, points: NDArray[np.float64]
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Exact closest surface points of points (n, 3): ``(points on the surface, distances, face ids)``."""
    p = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
    n = p.shape[0]
    if n == 0:
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=np.int64)
    near = []
    for tree, own in zip(index.trees, index.owners):
        k = min(FIRST_K, tree.n)
        dk, ik = tree.query(p, k=k)
        near.append((dk.reshape(n, k), own[ik.reshape(n, k)]))
    rows = np.concatenate([np.repeat(np.arange(n), f.shape[1]) for _, f in near])
    faces = np.concatenate([f.ravel() for _, f in near])
    q, d, f = _best(index, p, rows, faces, n)
    extra_rows, extra_faces = [rows], [faces]
    for (dk, _), tree, own, rad in zip(near, index.trees, index.owners, index.radius):
        # settled: the k-th sample is beyond d + R, so every sample within d + R was among the k
        open_ = np.flatnonzero((dk[:, -1] <= d + rad) & (dk.shape[1] < tree.n))
        if open_.size == 0:
            continue
        bound = d[open_] + rad
        k = min(SECOND_K, tree.n)
        dk2, ik2 = tree.query(p[open_], k=k, distance_upper_bound=float(bound.max()))
        dk2, ik2 = dk2.reshape(open_.size, k), ik2.reshape(open_.size, k)
        found = dk2 <= bound[:, None]
        extra_rows.append(np.repeat(open_, found.sum(axis=1)))
        extra_faces.append(own[ik2[found]])
        rest = np.flatnonzero(found[:, -1] & (k < tree.n))   # more than k samples within the bound
        if rest.size:
            hits = tree.query_ball_point(p[open_[rest]], r=bound[rest])
            counts = np.fromiter((len(h) for h in hits), dtype=np.int64, count=rest.size)
            extra_rows.append(np.repeat(open_[rest], counts))
            extra_faces.append(own[np.concatenate([np.asarray(h, dtype=np.int64) for h in hits])])
    if len(extra_rows) > 1:   # again for the points not settled, over all their candidates
        redo = np.zeros(n, dtype=bool)
        redo[np.concatenate(extra_rows[1:])] = True
        rows, faces = np.concatenate(extra_rows), np.concatenate(extra_faces)
        keep = redo[rows]
        q2, d2, f2 = _best(index, p, rows[keep], faces[keep], n)
        q[redo], d[redo], f[redo] = q2[redo], d2[redo], f2[redo]
    return q, d, f
