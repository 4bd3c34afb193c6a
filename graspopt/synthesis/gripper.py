"""Parallel-jaw gripper geometry (the collision checks are in ``graspopt.synthesis.collision``).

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

import numpy as np
from numpy.typing import NDArray

from ..errors import GraspInputError
from .._numbers import as_float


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
