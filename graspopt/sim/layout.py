"""The simulated gripper's shape and masses, shared by every engine's scene (metres, kilograms).

Gripper frame as :class:`graspopt.ParallelJawGripper`: origin at the grasp centre,
``x`` the closing axis (jaw 1 at ``-x``, jaw 2 at ``+x``), ``z`` the approach from
the palm.  Every box is given at the open position (pads ``max_width`` apart):

* ``pad1``, ``pad2``: square pads of half-size ``pad_radius``, :data:`PAD_THICKNESS`
  thick, inner faces ``max_width / 2`` from the centre;
* ``link1``, ``link2``: the finger links behind the pads, ``finger_thickness`` thick,
  reaching ``jaw_depth`` from the fingertip back towards the palm;
* ``palm``: spanning both fingers, ``palm_depth`` deep, behind the links.

Each finger slides inward along ``x``, from 0 (open) to ``travel``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..synthesis.gripper import ParallelJawGripper

GRAVITY = 9.81
#: masses (kg) of the hand (palm) and each finger; both gravity-compensated
HAND_MASS, FINGER_MASS = 0.5, 0.05
#: pad thickness (m) in front of the finger link
PAD_THICKNESS = 0.002
#: how far (m) the finger servo's final target runs past the fully closed fingers
OVERSHOOT = 0.01

Box = tuple[NDArray[np.float64], NDArray[np.float64]]


@dataclass(frozen=True, eq=False)
class Layout:
    """Boxes ``name -> (lo, hi)`` of the open gripper in its frame, and each finger's inward travel (m)."""

    boxes: dict[str, Box]
    travel: float

    def center(self, name: str) -> NDArray[np.float64]:
        lo, hi = self.boxes[name]
        out: NDArray[np.float64] = (lo + hi) / 2
        return out

    def half(self, name: str) -> NDArray[np.float64]:
        lo, hi = self.boxes[name]
        out: NDArray[np.float64] = (hi - lo) / 2
        return out


def side_sign(side: int) -> float:
    """``-1`` for finger 1 (at ``-x``), ``+1`` for finger 2."""
    return -1.0 if side == 1 else 1.0


def layout(g: ParallelJawGripper) -> Layout:
    """The boxes of gripper ``g`` at its open position (see the module docstring)."""
    r, t, w = g.pad_radius, g.finger_thickness, g.max_width / 2
    boxes: dict[str, Box] = {}
    for side in (1, 2):
        sign = side_sign(side)
        pad_x = sorted((sign * w, sign * (w + PAD_THICKNESS)))
        link_x = sorted((sign * (w + PAD_THICKNESS), sign * (w + PAD_THICKNESS + t)))
        boxes[f"pad{side}"] = (np.array([pad_x[0], -r, -r]), np.array([pad_x[1], r, r]))
        boxes[f"link{side}"] = (np.array([link_x[0], -r, r - g.jaw_depth]), np.array([link_x[1], r, r]))
    half, z_base = w + PAD_THICKNESS + t, r - g.jaw_depth
    boxes["palm"] = (np.array([-half, -r, z_base - g.palm_depth]), np.array([half, r, z_base]))
    return Layout(boxes=boxes, travel=(g.max_width - g.min_width) / 2)


def world_pose(pose: NDArray[np.float64], center_mass: NDArray[np.float64]) -> NDArray[np.float64]:
    """The gripper's start pose in the simulation world (the object's frame shifted to its centre of mass)."""
    out: NDArray[np.float64] = pose.copy()
    out[:3, 3] -= center_mass
    return out
