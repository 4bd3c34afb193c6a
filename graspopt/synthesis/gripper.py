"""Parallel-jaw gripper geometry and vectorised collision / clearance checks.

Gripper frame (``pose`` maps it to the object frame):

* origin: the grasp centre (midpoint of the two contacts);
* ``x``: the closing axis, from contact 1 to contact 2 (jaw 1 at ``-x``, jaw 2 at ``+x``);
* ``z``: the approach direction, from the palm towards the object;
* ``y = z x x``.

Each jaw is a box of thickness ``finger_thickness`` (along x) whose inner face
sits ``pad_compliance`` outside its contact, ``2 * pad_radius`` wide (y), reaching
``pad_radius`` past the contact towards the fingertip and ``jaw_depth`` back
to the palm.  The palm is a box spanning the full ``max_width`` opening plus
both fingers, ``palm_depth`` deep, behind the jaws.  All lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from .._optional import require
from ..errors import GraspInputError
from .._numbers import as_float

if TYPE_CHECKING:
    from ..mesh import ObjectMesh


@dataclass(frozen=True)
class ParallelJawGripper:
    """A parallel-jaw gripper (lengths in metres).

    Parameters
    ----------
    max_width, min_width : float
        Opening range at the contacts.
    pad_radius : float
        Half-size of the square jaw pads; gives the soft-finger torsional
        length ``torsion = (2/3) mu pad_radius`` (uniform pressure on a disc).
    jaw_depth : float
        Finger length from the palm to the fingertip.
    finger_thickness : float
    palm_depth : float
    pad_compliance : float
        Depth (metres) by which the surface may press into a jaw pad in the
        collision check: the jaw boxes start this far outside the contacts.
        Real pads are compliant and scanned surfaces are bumpy.
    """

    max_width: float = 0.085
    min_width: float = 0.0
    pad_radius: float = 0.01
    jaw_depth: float = 0.045
    finger_thickness: float = 0.008
    palm_depth: float = 0.02
    pad_compliance: float = 0.002

    def __post_init__(self) -> None:
        for name in ("max_width", "min_width", "pad_radius", "jaw_depth", "finger_thickness", "palm_depth",
                     "pad_compliance"):
            object.__setattr__(self, name, as_float(getattr(self, name), name))  # real numbers only
        for name in ("max_width", "pad_radius", "jaw_depth", "finger_thickness", "palm_depth"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise GraspInputError(f"{name}: must be positive and finite, got {v}")
        if not (np.isfinite(self.min_width) and 0 <= self.min_width < self.max_width):
            raise GraspInputError(f"min_width: must be in [0, max_width), got {self.min_width}")
        if not (np.isfinite(self.pad_compliance) and self.pad_compliance >= 0):
            raise GraspInputError(f"pad_compliance: must be >= 0, got {self.pad_compliance}")
        if self.jaw_depth <= self.pad_radius:
            raise GraspInputError("jaw_depth: must exceed pad_radius")

    def torsion(self, mu: float) -> float:
        """Soft-finger torsional length (metres) for friction ``mu``."""
        return (2.0 / 3.0) * mu * self.pad_radius

    def boxes(self, width: NDArray[np.float64]) -> NDArray[np.float64]:
        """Axis-aligned boxes in the gripper frame, shape (P, 3, 2, 3): (pose, [jaw1, jaw2, palm], [lo, hi], xyz)."""
        w = np.asarray(width, dtype=float)
        P = len(w)
        t, r = self.finger_thickness, self.pad_radius
        z_tip, z_base = r, r - self.jaw_depth
        out = np.empty((P, 3, 2, 3))
        inner = w / 2 + self.pad_compliance
        out[:, 0, 0] = np.stack([-inner - t, np.full(P, -r), np.full(P, z_base)], axis=1)
        out[:, 0, 1] = np.stack([-inner, np.full(P, r), np.full(P, z_tip)], axis=1)
        out[:, 1, 0] = np.stack([inner, np.full(P, -r), np.full(P, z_base)], axis=1)
        out[:, 1, 1] = np.stack([inner + t, np.full(P, r), np.full(P, z_tip)], axis=1)
        half = self.max_width / 2 + self.pad_compliance + t
        out[:, 2, 0] = [-half, -r, z_base - self.palm_depth]
        out[:, 2, 1] = [half, r, z_base]
        return out

    @property
    def reach(self) -> float:
        """Radius of a ball about the grasp centre that contains the whole gripper."""
        half = self.max_width / 2 + self.pad_compliance + self.finger_thickness
        depth = self.jaw_depth + self.palm_depth
        return float(np.sqrt(half ** 2 + self.pad_radius ** 2 + depth ** 2))


def frames_from_axes(axis: NDArray[np.float64], approach: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices (P, 3, 3) with columns ``(x, y, z) = (axis, approach x axis, approach)``."""
    y = np.cross(approach, axis)
    return np.stack([axis, y, approach], axis=2)


def poses(center: NDArray[np.float64], axis: NDArray[np.float64], approach: NDArray[np.float64]) -> NDArray[np.float64]:
    """4x4 gripper poses (P, 4, 4) mapping the gripper frame to the object frame."""
    P = len(center)
    T = np.zeros((P, 4, 4))
    T[:, :3, :3] = frames_from_axes(axis, approach)
    T[:, :3, 3] = center
    T[:, 3, 3] = 1.0
    return T


def approach_directions(axis: NDArray[np.float64], count: int, offset: float = 0.0) -> NDArray[np.float64]:
    """``count`` unit approach directions perpendicular to each axis, shape (n, count, 3)."""
    helper = np.where(np.abs(axis[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(axis, u)
    phi = offset + 2 * np.pi * np.arange(count) / count
    out: NDArray[np.float64] = np.cos(phi)[None, :, None] * u[:, None, :] + np.sin(phi)[None, :, None] * v[:, None, :]
    return out


class Collider:
    """Exact box-versus-mesh tests for gripper poses (python-fcl BVH over the mesh).

    A box collides when it intersects a surface triangle or lies wholly
    inside the object (its centre is inside).  Built once per mesh.
    """

    def __init__(self, obj: ObjectMesh) -> None:
        fcl = require("fcl", "parallel-jaw synthesis (exact gripper collision checks)", verb="needs")

        m = obj.mesh
        bvh = fcl.BVHModel()
        bvh.beginModel(len(m.vertices), len(m.faces))
        bvh.addSubModel(np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int32))
        bvh.endModel()
        self._fcl = fcl
        self._obj = fcl.CollisionObject(bvh, fcl.Transform())
        self._mesh = obj

    def _centres(self, boxes: NDArray[np.float64], pose: NDArray[np.float64]) -> NDArray[np.float64]:
        """Box centres in the object frame, (P, B, 3)."""
        local = 0.5 * (boxes[:, :, 0] + boxes[:, :, 1])                       # (P, B, 3)
        out: NDArray[np.float64] = np.einsum("pij,pbj->pbi", pose[:, :3, :3], local) + pose[:, None, :3, 3]
        return out

    def _objects(self, boxes: NDArray[np.float64]) -> list[Any]:
        """One fcl box object per box of the first pose (every pose has the same box sizes)."""
        fcl = self._fcl
        ext = boxes[0, :, 1] - boxes[0, :, 0]
        return [fcl.CollisionObject(fcl.Box(*e), fcl.Transform()) for e in ext]

    def collides(self, gripper: ParallelJawGripper, pose: NDArray[np.float64],
                 width: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether the jaws or the palm intersect the object, per pose (P,)."""
        fcl = self._fcl
        P = len(pose)
        if P == 0:
            return np.zeros(0, dtype=bool)
        boxes = gripper.boxes(width)
        centres = self._centres(boxes, pose)
        # a box wholly inside the object touches no triangle: its centre is inside
        hit = cast(NDArray[np.bool_], self._mesh.contains(centres.reshape(-1, 3)).reshape(P, -1).any(axis=1))
        objs = self._objects(boxes)
        req = fcl.CollisionRequest()
        for p in np.flatnonzero(~hit).tolist():  # one native BVH query per box; the mesh is never looped over
            R = pose[p, :3, :3]
            for b, o in enumerate(objs):
                o.setTransform(fcl.Transform(R, centres[p, b]))
                if fcl.collide(self._obj, o, req, fcl.CollisionResult()):
                    hit[p] = True
                    break
        return hit

    def palm_clearance(self, gripper: ParallelJawGripper, pose: NDArray[np.float64],
                       width: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance (metres) between the palm box and the object, per pose (0 if touching)."""
        fcl = self._fcl
        out = np.empty(len(pose))
        if len(pose) == 0:
            return out
        boxes = gripper.boxes(width)
        centres = self._centres(boxes, pose)
        palm = self._objects(boxes)[2]
        req = fcl.DistanceRequest()
        for p in range(len(pose)):
            palm.setTransform(fcl.Transform(pose[p, :3, :3], centres[p, 2]))
            out[p] = max(0.0, float(fcl.distance(self._obj, palm, req, fcl.DistanceResult())))
        return out
