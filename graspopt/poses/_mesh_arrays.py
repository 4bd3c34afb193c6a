"""The arrays of a mesh that the jaw closure reads on every call, built once per mesh.

:attr:`graspopt.mesh.ObjectMesh._pose_arrays` holds them (a ``functools.cached_property`` of the mesh
object, so they live as long as the mesh): float64 vertices, int64 faces, the outward face normals,
each face's plane offset and bounding box.  Every value is
computed with the same numpy operations the per-call code used, so the numbers are the same bits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]
I = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class MeshArrays:
    """Read-only arrays of one mesh (``F`` faces, ``V`` vertices).

    Attributes
    ----------
    vertices : ndarray (V, 3)
    faces : ndarray (F, 3) of int64
    face_normals : ndarray (F, 3)
        Outward unit normals.
    plane_offsets : ndarray (F,)
        ``n . v0`` per face (``v0`` its first vertex), summed as ``n_x v_x + n_y v_y + n_z v_z``.
    face_lo, face_hi : ndarray (F, 3)
        Each face's bounding box (the least and greatest vertex coordinates).
    size : float
        Largest extent of the mesh's bounding box.
    scale : float
        Largest absolute coordinate of the mesh's bounding box.
    """

    vertices: F
    faces: I
    face_normals: F
    plane_offsets: F
    face_lo: F
    face_hi: F
    size: float
    scale: float


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def mesh_arrays(obj: Any) -> MeshArrays:
    """The :class:`MeshArrays` of an :class:`~graspopt.mesh.ObjectMesh` (read its ``_pose_arrays``)."""
    m = obj.mesh
    V = np.array(m.vertices, dtype=float)
    faces = np.array(m.faces, dtype=np.int64)
    n = np.array(obj.face_normals, dtype=float)
    p = V[faces[:, 0]]
    offsets = n[:, 0] * p[:, 0] + n[:, 1] * p[:, 1] + n[:, 2] * p[:, 2]
    tri = V[faces]
    bounds = np.asarray(m.bounds)
    return MeshArrays(vertices=_frozen(V), faces=_frozen(faces), face_normals=_frozen(n),
                      plane_offsets=_frozen(offsets), face_lo=_frozen(tri.min(axis=1)),
                      face_hi=_frozen(tri.max(axis=1)), size=float(np.ptp(bounds, axis=0).max()),
                      scale=float(np.abs(bounds).max()))

