"""The ray grid of the jaw pads and the first surface hit of each ray (Embree through trimesh when installed).

Each pad is the square ``|y| <= pad_radius``, ``|z| <= pad_radius`` of its jaw's inner face (gripper
frame).  It is sampled by ``n x n`` rays through the centres of equal square cells of side
``h = 2 pad_radius / n``, cast along the closing axis towards the grasp centre from where the pad surface
is at full opening (``x = -max_width / 2`` for jaw 1, ``+max_width / 2`` for jaw 2).  The ray tracer only
names the first triangle hit; the distance is recomputed in float64 from that triangle's plane, so that a
face at a known distance gives that distance to rounding.  With numba installed the ray origins and those
distances are computed in compiled passes (:mod:`graspopt.poses._rays_kernel`) with numpy's arithmetic in
numpy's order: the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np
from numpy.typing import NDArray

from .._caches import lru
from .._optional import available
from ..mesh import ObjectMesh
from ._mesh_arrays import MeshArrays
from ..synthesis.gripper import ParallelJawGripper

F = NDArray[np.float64]

#: ``|n . d|`` below this is a ray grazing a face: no hit
GRAZING = 1e-12


def pad_grid(gripper: ParallelJawGripper, n: int) -> tuple[F, float]:
    """Cell centres ``(K, 2)`` (pad coordinates ``(y, z)``, row-major, ``K = n * n``; read-only, shared) and
    the cell side ``h``."""
    return _pad_grid(float(gripper.pad_radius), int(n))


@lru("pad ray grids", 64)
def _pad_grid(r: float, n: int) -> tuple[F, float]:
    h = 2.0 * r / n
    c = -r + h * (np.arange(n) + 0.5)
    yy, zz = np.meshgrid(c, c, indexing="ij")
    grid = np.stack([yy.ravel(), zz.ravel()], axis=1)
    grid.setflags(write=False)
    return grid, h


@dataclass(frozen=True, eq=False)
class RayHits:
    """First hits of the pad rays, shape (N, 2, K) per ray (jaw 1, jaw 2).

    ``travel`` is the distance the pad moves from full opening to the hit (inf: no hit within reach) and
    ``faces`` the face hit (-1: none); ``front`` marks hits on faces seen from outside (the outward normal
    against the ray), ``back`` first hits on faces seen from inside (the ray starts inside the object).
    """

    travel: F
    front: NDArray[np.bool_]
    back: NDArray[np.bool_]
    faces: NDArray[np.int64]
    origins: F
    directions: F


def hit_points(origins: F, directions: F, travel: F) -> F:
    """Hit points (..., K, 3) of rays ``origins`` (..., K, 3) along ``directions`` (..., 3) (NaN: no hit)."""
    free = ~np.isfinite(travel)
    out: F = origins + np.where(free, 0.0, travel)[..., None] * directions[..., None, :]
    out[free] = np.nan
    return out


def hit_normals(face_normals: F, faces: NDArray[np.int64]) -> F:
    """Outward normals (..., 3) of the faces hit (NaN: no hit)."""
    out: F = face_normals[np.maximum(faces, 0)]
    out[faces < 0] = np.nan
    return out


def ray_frames(poses: F, gripper: ParallelJawGripper, yz: F) -> tuple[F, F]:
    """Ray origins (N, 2, K, 3) and unit directions (N, 2, 3) in the object frame for pad points ``yz`` (K, 2)
    (or (N, 2, K, 2), one set per pose and jaw)."""
    half = 0.5 * gripper.max_width
    N = len(poses)
    yz = np.broadcast_to(yz, (N, 2) + yz.shape[-2:])
    if available("numba"):
        from ._rays_kernel import ray_origins

        origins: F = ray_origins(poses, half, yz)
    else:
        R, t = poses[:, None, None, :3, :3], poses[:, None, None, :3, 3]
        x = R[..., 0]                                                             # (N, 1, 1, 3)
        side = np.array([-half, half])[None, :, None, None]
        # t + x_local x + y_local y + z_local z, broadcast (small batched matmuls are slow in numpy)
        origins = (t + side * x + yz[..., 0:1] * R[..., 1] + yz[..., 1:2] * R[..., 2])
    xa = poses[:, :3, 0]
    directions: F = np.stack([xa, -xa], axis=1)
    return origins, directions


def _dot(a: F, b: F) -> F:
    """Row-wise dot products of (M, 3) arrays, summed in ``sum(axis=1)``'s order (3 columns: faster)."""
    out: F = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]
    return out


def cast(obj: ObjectMesh, origins: F, directions: F, reach: float) -> RayHits:
    """First hits of rays ``origins`` (N, 2, K, 3) along ``directions`` (N, 2, 3) up to ``reach`` metres."""
    shape = origins.shape[:-1]
    K = shape[-1]
    o = np.ascontiguousarray(origins.reshape(-1, 3))
    dirs = np.ascontiguousarray(directions.reshape(-1, 3))
    tri = obj.first_faces(o, np.repeat(dirs.astype(np.float32), K, axis=0))
    arrays = obj._pose_arrays
    if available("numba"):
        from ._rays_kernel import plane_hits

        travel, front, back, faces = plane_hits(tri, o, dirs, K, arrays.face_normals, arrays.plane_offsets,
                                                float(reach), GRAZING)
    else:
        travel, front, back, faces = _plane_hits(tri, o, dirs, K, arrays, reach)
    return RayHits(travel=travel.reshape(shape), front=front.reshape(shape), back=back.reshape(shape),
                   faces=faces.reshape(shape), origins=origins, directions=directions)


def _plane_hits(tri: NDArray[np.int64], o: F, dirs: F, K: int, arrays: MeshArrays, reach: float
                ) -> tuple[F, NDArray[np.bool_], NDArray[np.bool_], NDArray[np.int64]]:
    """Per ray (M,): travel, front, back and face of its first hit (``tri``: the tracer's first faces)."""
    h = np.flatnonzero(tri >= 0)                       # the rest stays "no hit"
    face = tri[h]
    n = arrays.face_normals[face]
    d, oh = dirs[h // K], o[h]
    nd = _dot(n, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.maximum((arrays.plane_offsets[face] - _dot(oh, n)) / nd, 0.0)   # the face's plane, float64
    fr = (nd < -GRAZING) & (t <= reach)
    front, back = np.zeros(len(o), dtype=bool), np.zeros(len(o), dtype=bool)
    hf = h[fr]
    front[hf] = True
    back[h[nd > GRAZING]] = True
    travel = np.full(len(o), np.inf)
    travel[hf] = t[fr]
    faces = np.full(len(o), -1, dtype=np.int64)
    faces[hf] = face[fr]
    return travel, front, back, faces
