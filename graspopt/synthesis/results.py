"""Result types shared by the synthesis pipelines, and non-maximum suppression."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterator, Optional, Sequence, SupportsIndex, overload

import numpy as np
from numpy.typing import NDArray

from ..grasp import Grasp

if TYPE_CHECKING:
    import trimesh

    from ..mesh import ObjectMesh
    from .gripper import ParallelJawGripper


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
    scores: dict[str, Any]
    center: Optional[NDArray[np.float64]] = None
    axis: Optional[NDArray[np.float64]] = None
    approach: Optional[NDArray[np.float64]] = None
    width: Optional[float] = None
    pose: Optional[NDArray[np.float64]] = None

    def scene(self, obj: Optional[ObjectMesh] = None, *, gripper: Optional[ParallelJawGripper] = None,
              mu: Optional[float] = None) -> trimesh.Scene:
        """A 3-D :class:`trimesh.Scene` of this grasp; see :func:`graspopt.scene.synthesized_grasp_scene`.

        Parameters
        ----------
        obj : ObjectMesh, optional
            The object, drawn semi-transparent (omitted if not given).
        gripper : ParallelJawGripper, optional
            For a parallel-jaw grasp, the gripper whose jaw and palm boxes
            are drawn at ``pose`` (default ``ParallelJawGripper()``; a
            :meth:`SynthesisResult.scene` uses the run's own gripper).
        mu : float, optional
            Friction of the drawn cones; default each contact's.
        """
        from ..scene import synthesized_grasp_scene

        return synthesized_grasp_scene(self, obj=obj, gripper=gripper, mu=mu)


@dataclass(frozen=True, eq=False)
class SynthesisResult(Sequence[SynthesizedGrasp]):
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
    object_mesh : ObjectMesh or None
        The mesh the grasps were computed on, when known (not written by
        :func:`~graspopt.save_grasps`; a loaded result has ``None`` and knows
        the mesh file by ``mesh_source``).
    """

    grasps: tuple[SynthesizedGrasp, ...]
    reason: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    parameters: dict[str, Any] = field(default_factory=dict)
    mesh_source: Optional[str] = None
    mesh_sha256: Optional[str] = None
    pipeline: str = ""
    mesh_scale: float = 1.0
    mesh_notes: tuple[str, ...] = ()
    object_mesh: Optional[ObjectMesh] = field(default=None, repr=False)
    grasp_file: Optional[str] = None
    mesh_path: Optional[str] = None
    mesh_absolute_path: Optional[str] = None

    def __len__(self) -> int:
        return len(self.grasps)

    @overload
    def __getitem__(self, i: SupportsIndex) -> SynthesizedGrasp: ...

    @overload
    def __getitem__(self, i: slice) -> tuple[SynthesizedGrasp, ...]: ...

    def __getitem__(self, i: SupportsIndex | slice) -> SynthesizedGrasp | tuple[SynthesizedGrasp, ...]:
        return self.grasps[i]

    def __iter__(self) -> Iterator[SynthesizedGrasp]:
        return iter(self.grasps)

    def __bool__(self) -> bool:
        return bool(self.grasps)

    def scene(self, obj: Optional[ObjectMesh] = None, top: Optional[int] = None) -> trimesh.Scene:
        """A 3-D :class:`trimesh.Scene` of the best ``top`` grasps (all by default) on the object.

        The mesh is ``obj`` if given, else ``object_mesh``, else the file
        ``mesh_source`` loaded again.  Show it in a notebook with
        ``result.scene().show()`` or write it with
        ``result.scene().export("grasps.glb")``; see
        :func:`graspopt.scene.result_scene`.
        """
        from ..scene import result_scene

        return result_scene(self, obj=obj, top=top)


def _greedy(dup_rows: Any, order: NDArray[np.int64], limit: int, budget: int = 500_000) -> list[int]:
    """Greedy suppression: walk ``order``, keep an item unless a kept one marked it a duplicate.

    ``dup_rows(idx)`` returns the boolean duplicate matrix (len(idx), N) of items ``idx``
    against all; it is evaluated in chunks so that memory stays bounded.
    """
    order = np.asarray(order, dtype=np.int64)
    n = len(order)
    if n == 0 or limit <= 0:
        return []
    N = int(order.max()) + 1
    suppressed = np.zeros(N, dtype=bool)
    keep: list[int] = []
    chunk = max(1, min(n, budget // max(N, 1)))
    for s0 in range(0, n, chunk):
        idx = order[s0:s0 + chunk]
        dup = dup_rows(idx)
        for j, i in enumerate(idx.tolist()):   # cheap per item: one boolean OR over N
            if suppressed[i]:
                continue
            keep.append(i)
            if len(keep) >= limit:
                return keep
            suppressed |= dup[j]
    return keep


def nms_parallel(center: NDArray[np.float64], axis: NDArray[np.float64], order: NDArray[np.int64], min_distance: float,
                 min_angle: float, limit: int) -> list[int]:
    """Greedy non-maximum suppression over jaw grasps (best first in ``order``).

    Two grasps are duplicates when their centres are closer than
    ``min_distance`` **and** their closing axes (sign-free) differ by less than
    ``min_angle``.  Returns up to ``limit`` indices.
    """
    order = np.asarray(order, dtype=np.int64)
    if len(order) == 0:
        return []
    N = int(order.max()) + 1
    c, a = center[:N], axis[:N]
    cos_min = np.cos(min_angle)

    cc = np.einsum("ij,ij->i", c, c)

    def dup_rows(idx: NDArray[np.int64]) -> NDArray[np.bool_]:
        d2 = cc[idx][:, None] + cc[None, :] - 2.0 * (c[idx] @ c.T)   # |c_i - c_j|^2 as two matmuls
        dup: NDArray[np.bool_] = (d2 < min_distance ** 2) & (np.abs(a[idx] @ a.T) > cos_min)
        return dup
    return _greedy(dup_rows, order, limit)


def nms_sets(points: NDArray[np.float64], order: NDArray[np.int64], min_distance: float,
             limit: int) -> list[int]:
    """Greedy suppression of fingertip sets (k, m, 3): duplicates when the Hausdorff distance
    between their contact sets (order-free) is below ``min_distance``.  Returns up to ``limit``
    indices, best first as in ``order``."""
    keep: list[int] = []
    for i in order:   # stops at ``limit``: each test is vectorised over the (few) kept sets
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


def examined(order: NDArray[np.int64], keep: list[int], limit: int) -> int:
    """How many items of ``order`` a greedy suppression that returned ``keep`` looked at
    (all of them unless it stopped at ``limit``)."""
    if len(keep) < limit or not keep:
        return len(order)
    return int(np.flatnonzero(np.asarray(order) == keep[-1])[0]) + 1
