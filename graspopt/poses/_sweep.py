"""The exact collision check of a closing motion: the volumes swept by the rigid jaws and the palm are boxes.

Both jaws move only inwards along ``x`` and the palm only along ``x`` (the gripper floats along its
closing axis), so the region each rigid part passes through between full opening and closure is one
box in the gripper frame of the given pose.  The boxes are tested exactly against the mesh: in numpy by
:func:`graspopt.poses._boxhit.boxes_collide` when the poses lie close together, else by
:meth:`graspopt.synthesis.collision.Collider.boxes_collide` (numpy shortcuts, then python-fcl).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..synthesis.gripper import ParallelJawGripper

F = NDArray[np.float64]

#: the rigid jaw stops this fraction of ``max_width`` (plus ``pad_compliance``) short of the first touch, so
#: that the surface point touching the pad is never itself a collision (1e-7 of 85 mm is 8.5 nm)
TOUCH_GAP = 1e-7


def swept_boxes(gripper: ParallelJawGripper, jaw_x: F) -> F:
    """Boxes (P, 3, 2, 3) swept by [jaw 1, jaw 2, palm] when the pad surfaces close from ``-+max_width / 2``
    to ``jaw_x`` (P, 2) (the gripper floating along ``x``, the palm centred between the jaws).

    Shapes of :meth:`ParallelJawGripper.boxes`: each jaw is ``finger_thickness`` thick, its rigid inner
    face ``pad_compliance`` behind its pad surface; the palm spans the full opening plus both fingers.
    """
    g = gripper
    P = len(jaw_x)
    r, t, comp = g.pad_radius, g.finger_thickness, g.pad_compliance
    half = 0.5 * g.max_width
    gap = comp + TOUCH_GAP * g.max_width
    z_tip, z_base = r, r - g.jaw_depth
    shift = 0.5 * (jaw_x[:, 0] + jaw_x[:, 1])
    out = np.empty((P, 3, 2, 3))
    out[:, :2, 0, 1], out[:, :2, 1, 1] = -r, r
    out[:, :2, 0, 2], out[:, :2, 1, 2] = z_base, z_tip
    out[:, 0, 0, 0] = -half - comp - t
    out[:, 0, 1, 0] = np.maximum(jaw_x[:, 0] - gap, out[:, 0, 0, 0] + t)
    out[:, 1, 0, 0] = np.minimum(jaw_x[:, 1] + gap, half + comp)
    out[:, 1, 1, 0] = half + comp + t
    outer = half + comp + t
    out[:, 2, 0] = np.stack([-outer + np.minimum(shift, 0.0), np.full(P, -r), np.full(P, z_base - g.palm_depth)],
                            axis=1)
    out[:, 2, 1] = np.stack([outer + np.maximum(shift, 0.0), np.full(P, r), np.full(P, z_base)], axis=1)
    return out
