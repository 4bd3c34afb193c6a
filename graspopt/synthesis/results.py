"""Result types shared by the synthesis pipelines, and non-maximum suppression."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from ..grasp import Grasp


@dataclass(frozen=True, eq=False)
class SynthesizedGrasp:
    """One verified grasp found on a mesh.

    Attributes
    ----------
    grasp : Grasp
        The contacts as a :class:`~graspopt.Grasp` (reference: the object's
        centre of mass), ready for any analysis.
    points, normals : ndarray (m, 3)
        Contact points on the surface and outward face normals (metres).
    scores : dict
        ``margin`` (force-closure margin, see :func:`graspopt.force_closure`),
        ``mu_star`` (minimum friction), and per pipeline ``clearance``
        (metres between gripper and object), ``antipodal_angle`` (radians).
    center, axis, approach : ndarray (3,) or None
        Parallel-jaw grasps: midpoint of the contacts, unit closing axis
        (contact 1 -> 2) and unit approach direction (palm -> object).
    width : float or None
        Jaw opening at the contacts (metres).
    pose : ndarray (4, 4) or None
        Gripper frame -> object frame (x = axis, z = approach, origin = center).
    """

    grasp: Grasp
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    scores: dict
    center: Optional[NDArray[np.float64]] = None
    axis: Optional[NDArray[np.float64]] = None
    approach: Optional[NDArray[np.float64]] = None
    width: Optional[float] = None
    pose: Optional[NDArray[np.float64]] = None


@dataclass(frozen=True, eq=False)
class SynthesisResult(Sequence):
    """The grasps found (best first), why the list may be empty, and per-stage statistics.

    Attributes
    ----------
    grasps : tuple of SynthesizedGrasp
    reason : str
        Why the list is empty, if it is.
    stats, parameters : dict
        Counts and timings per stage; every argument of the run.
    mesh_source : str or None
        The mesh file of the run.  Fresh from a pipeline: the path as given
        to :meth:`graspopt.ObjectMesh.load`.  From :func:`graspopt.load_grasps`:
        the absolute path of the mesh found next to the grasp file (or at its
        recorded absolute path), ``None`` when it is no longer found.
    mesh_sha256 : str or None
        SHA-256 of the mesh file's bytes (see :func:`graspopt.io.resolve_mesh`).
    pipeline : str
        ``"antipodal"`` or ``"multifinger"``.
    mesh_scale : float
    mesh_notes : tuple of str
        What loading the mesh repaired.
    grasp_file : str or None
        Absolute path of the grasp file this result was loaded from.
    mesh_path, mesh_absolute_path : str or None
        The mesh location exactly as that file stores it (``path`` relative to
        the file's folder, ``absolute_path`` at save time); kept when the mesh
        is not found so that :func:`graspopt.io.resolve_mesh` can try again.
    """

    grasps: tuple
    reason: str = ""
    stats: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    mesh_source: Optional[str] = None
    mesh_sha256: Optional[str] = None
    pipeline: str = ""
    mesh_scale: float = 1.0
    mesh_notes: tuple = ()
    grasp_file: Optional[str] = None
    mesh_path: Optional[str] = None
    mesh_absolute_path: Optional[str] = None

    def __len__(self) -> int:
        return len(self.grasps)

    def __getitem__(self, i):
        return self.grasps[i]

    def __iter__(self) -> Iterator[SynthesizedGrasp]:
        return iter(self.grasps)

    def __bool__(self) -> bool:
        return bool(self.grasps)


def nms_parallel(center: NDArray, axis: NDArray, order: NDArray, min_distance: float,
                 min_angle: float, limit: int) -> list[int]:
    """Greedy non-maximum suppression over jaw grasps (best first in ``order``).

    Two grasps are duplicates when their centres are closer than
    ``min_distance`` **and** their closing axes (sign-free) differ by less than
    ``min_angle``.  Returns up to ``limit`` indices.
    """
    keep: list[int] = []
    for i in order:  # at most a few hundred candidates; each test is vectorised over the kept set
        if keep:
            k = np.asarray(keep)
            close = np.linalg.norm(center[k] - center[i], axis=1) < min_distance
            ang = np.arccos(np.clip(np.abs(axis[k] @ axis[i]), 0.0, 1.0)) < min_angle
            if np.any(close & ang):
                continue
        keep.append(int(i))
        if len(keep) >= limit:
            break
    return keep


def nms_sets(points: NDArray, order: NDArray, min_distance: float, limit: int) -> list[int]:
    """Greedy suppression of fingertip sets (k, m, 3): duplicates when the best matching of
    their contacts (order-free, by sorted nearest distances) is closer than ``min_distance``."""
    keep: list[int] = []
    for i in order:
        if keep:
            k = points[np.asarray(keep)]                                 # (K, m, 3)
            d = np.linalg.norm(k[:, :, None, :] - points[i][None, None], axis=3)  # (K, m, m)
            dist = np.maximum(d.min(axis=2).max(axis=1), d.min(axis=1).max(axis=1))  # Hausdorff
            if np.any(dist < min_distance):
                continue
        keep.append(int(i))
        if len(keep) >= limit:
            break
    return keep
