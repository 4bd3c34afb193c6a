"""Sharp edges of a mesh and the distance of surface points from them.

An edge is sharp when the normals of its two faces differ by more than an
angle (default ``SHARP_ANGLE``).  A fingertip on such an edge has no single
surface normal -- the face normal a closest-point query returns is that of
one arbitrary side, up to the whole dihedral angle away from the other -- so
the friction cone, and every verdict built on it, would depend on that
choice.  Multi-finger synthesis keeps its fingertips a clearance away from
sharp edges instead (:func:`graspopt.synthesize_multifinger`).

The edges of a mesh are found once and kept in the bounded cache
``"mesh sharp edges"`` (:mod:`graspopt._caches`), keyed by the hash of the
mesh's arrays and the angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._caches import BoundedCache
from ..mesh import ObjectMesh
from .collision import mesh_key

SHARP_ANGLE = float(np.deg2rad(30.0))   # radians between adjacent face normals
_BLOCK = 2_000_000                       # point-edge pairs per block (bounded memory)


@dataclass(frozen=True)
class SharpEdges:
    """Segments ``start[i] -> end[i]`` (metres, object frame) of the sharp edges of a mesh."""

    start: NDArray[np.float64]
    end: NDArray[np.float64]

    def distance(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n,) distance of each point from the nearest sharp edge (inf when there is none)."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.full(len(P), np.inf)
        if len(self.start) == 0 or len(P) == 0:
            return out
        c = self.start.mean(axis=0)            # centred: small coordinates, little cancellation
        a, ab = self.start - c, self.end - self.start
        len2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
        a_ab, a2 = (a * ab).sum(axis=1), (a * a).sum(axis=1)
        step = max(1, _BLOCK // len(a))
        for s in range(0, len(P), step):       # blocks of points, all edges at once, as matrix products
            q = P[s:s + step] - c
            q_ab = q @ ab.T - a_ab[None]                                       # (p, e): (q - a) . ab
            qa2 = (q * q).sum(axis=1)[:, None] - 2.0 * (q @ a.T) + a2[None]    # (p, e): |q - a|^2
            t = np.clip(q_ab / len2[None], 0.0, 1.0)
            d2 = qa2 - 2.0 * t * q_ab + t * t * len2[None]
            out[s:s + step] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
        return out


_EDGES: BoundedCache[SharpEdges] = BoundedCache("mesh sharp edges", 16)


def sharp_edges(obj: ObjectMesh, angle: float = SHARP_ANGLE) -> SharpEdges:
    """The edges of ``obj`` whose two faces' normals differ by more than ``angle`` radians."""
    def build() -> SharpEdges:
        m = obj.mesh
        sharp = np.asarray(m.face_adjacency_angles) > angle
        seg = np.asarray(m.vertices, dtype=float)[np.asarray(m.face_adjacency_edges)[sharp]]   # (e, 2, 3)
        return SharpEdges(start=seg[:, 0].copy(), end=seg[:, 1].copy())

    return _EDGES.get_or_build((mesh_key(obj), float(angle)), build)
