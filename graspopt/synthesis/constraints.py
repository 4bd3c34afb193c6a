"""Where a parallel-jaw gripper may come from: an approach cone and a support plane (the table).

Both are checked on gripper poses (4x4, gripper frame to object frame; see
:mod:`graspopt.synthesis.gripper`), vectorised over poses, before the exact collision test.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._numbers import as_float_array
from ..errors import GraspInputError


def _vector(value: Any, field: str) -> NDArray[np.float64]:
    """Three finite real numbers (through the package's numeric-input rule)."""
    v = as_float_array(value, field)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise GraspInputError(f"{field}: expected 3 finite numbers, got {value!r}")
    return v


def _unit_vector(value: Any, field: str) -> NDArray[np.float64]:
    v = _vector(value, field)
    n = float(np.linalg.norm(v))
    if n == 0:
        raise GraspInputError(f"{field}: must not be the zero vector")
    return v / n


@dataclass(frozen=True)
class ApproachCone:
    """Allowed approach directions: within ``angle`` (radians) of ``axis``.

    The approach direction is the gripper's ``z`` axis, from the palm towards the object; a
    top-down grasp of an object on a table has ``axis = (0, 0, -1)``.
    """

    axis: tuple[float, float, float]
    angle: float

    def __post_init__(self) -> None:
        a = _unit_vector(self.axis, "approach_cone[0]")   # normalised, whatever the caller gave
        object.__setattr__(self, "axis", (float(a[0]), float(a[1]), float(a[2])))
        ang = self.angle
        if isinstance(ang, bool) or not isinstance(ang, (int, float, np.integer, np.floating)) \
                or not (0 < float(ang) <= np.pi):
            raise GraspInputError(f"approach_cone[1]: the angle must be a number in (0, pi] radians, got {ang!r}")
        object.__setattr__(self, "angle", float(ang))

    @classmethod
    def parse(cls, value: Any) -> "ApproachCone":
        """From an ApproachCone or a pair ``(axis, angle)``."""
        if isinstance(value, ApproachCone):
            return value
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
            raise GraspInputError(f"approach_cone: expected (axis, angle in radians), got {value!r}")
        return cls(axis=value[0], angle=value[1])

    def allows(self, approach: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each unit approach direction (..., 3) lies in the cone."""
        out: NDArray[np.bool_] = approach @ np.asarray(self.axis) >= np.cos(self.angle) - 1e-12
        return out

    def nearest(self, axis: NDArray[np.float64]) -> NDArray[np.float64]:
        """Per closing axis (n, 3), the approach perpendicular to it closest to the cone axis (n, 3).

        Rows where the closing axis is parallel to the cone axis get NaN.
        """
        a = np.asarray(self.axis)
        p = a[None, :] - (axis @ a)[:, None] * axis
        n = np.linalg.norm(p, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n > 1e-9, p / n, np.nan)


@dataclass(frozen=True)
class SupportPlane:
    """A plane the gripper must stay above: ``normal . (x - point) >= 0`` for all of it.

    ``normal`` points away from the support (up, out of the table).  The jaws' and palm's boxes
    (with their pad compliance) must lie on that side.
    """

    point: tuple[float, float, float]
    normal: tuple[float, float, float]

    def __post_init__(self) -> None:
        pt = _vector(self.point, "support_plane[0]")
        n = _unit_vector(self.normal, "support_plane[1]")      # normalised, whatever the caller gave
        object.__setattr__(self, "point", (float(pt[0]), float(pt[1]), float(pt[2])))
        object.__setattr__(self, "normal", (float(n[0]), float(n[1]), float(n[2])))

    @classmethod
    def parse(cls, value: Any, obj: Any = None) -> "SupportPlane":
        """From a SupportPlane, a pair ``(point, normal)``, or ``"below"``: a horizontal table
        (normal ``+z``) touching the object's lowest point."""
        if isinstance(value, SupportPlane):
            return value
        if isinstance(value, str):
            if value != "below":
                raise GraspInputError(f"support_plane: expected (point, normal) or 'below', got {value!r}")
            if obj is None:
                raise GraspInputError("support_plane: 'below' needs the object")
            v = np.asarray(obj.mesh.vertices)
            return cls(point=(0.0, 0.0, float(v[:, 2].min())), normal=(0.0, 0.0, 1.0))
        if isinstance(value, bytes) or not hasattr(value, "__len__") or len(value) != 2:
            raise GraspInputError(f"support_plane: expected (point, normal) or 'below', got {value!r}")
        return cls(point=value[0], normal=value[1])

    def clear(self, boxes: NDArray[np.float64], pose: NDArray[np.float64], margin: float = 0.0
              ) -> NDArray[np.bool_]:
        """Whether every box of each pose is above the plane.

        Parameters
        ----------
        boxes : ndarray (P, B, 2, 3)
            ``[lo, hi]`` corners in the gripper frame (:meth:`ParallelJawGripper.boxes`).
        pose : ndarray (P, 4, 4)
        margin : float
            Extra height (metres) the boxes must keep.
        """
        n = np.asarray(self.normal)
        # the lowest corner of an axis-aligned box along direction u (gripper frame) is
        # centre . u - half . |u|, with u = R' n per pose
        u = np.einsum("pji,j->pi", pose[:, :3, :3], n)              # (P, 3)
        centre = 0.5 * (boxes[:, :, 0] + boxes[:, :, 1])            # (P, B, 3)
        half = 0.5 * (boxes[:, :, 1] - boxes[:, :, 0])
        low = (centre * u[:, None]).sum(axis=2) - (half * np.abs(u)[:, None]).sum(axis=2)
        offset = pose[:, :3, 3] @ n - float(np.dot(n, self.point))   # height of the gripper origin
        out: NDArray[np.bool_] = (low + offset[:, None] >= margin).all(axis=1)
        return out


def plane_height(plane: SupportPlane, points: ArrayLike) -> NDArray[np.float64]:
    """Signed heights of points above the plane (metres)."""
    out: NDArray[np.float64] = (np.asarray(points, dtype=float) - np.asarray(plane.point)) @ np.asarray(plane.normal)
    return out
