"""The MuJoCo scene of a lift test, written as MJCF and compiled once per object and setting.

World frame: the object's frame shifted to its centre of mass (the object body
starts at the origin, unrotated); gravity is ``-9.81 up``.

Gripper (lengths from :class:`graspopt.ParallelJawGripper`, gripper frame as there:
origin at the grasp centre, ``x`` the closing axis, ``z`` the approach):

* ``hand``: a free body holding the palm, welded to a mocap body that the schedule
  moves (a weld, not a kinematic body, so the hand has a velocity and friction
  drags the object along); gravity compensated;
* two fingers on slide joints along ``x`` (jaw 1 at ``-x``, jaw 2 at ``+x``), each a
  link box recessed behind a square pad of half-size ``pad_radius`` whose inner
  face is ``max_width / 2`` from the centre when open.  The pads carry the
  friction ``(mu, (2/3) mu pad_radius)`` and the setting's ``condim`` (geom
  priority makes them win over the object's values);
* the fingers are coupled (an equality keeps their openings equal, as the
  linkage of a real parallel gripper does): independent force-limited fingers
  would let the object and both fingers slide together along the closing axis;
* position actuators close the fingers, force-limited at ``max_force`` (the grip
  force, newtons); their target runs past the closed position so the force
  saturates on any object;
* finger armature (added inertia of the slide joint) keeps the light fingers'
  contact stable: without it they are pushed into thin walls.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._caches import BoundedCache
from ..synthesis.gripper import ParallelJawGripper
from .geometry import SimGeometry
from .layout import FINGER_MASS, GRAVITY, HAND_MASS, OVERSHOOT, PAD_THICKNESS, layout, side_sign
from .settings import SimSetting

__all__ = ["GRAVITY", "HAND_MASS", "FINGER_MASS", "PAD_THICKNESS", "OVERSHOOT", "FINGER_ARMATURE", "SceneSpec",
           "compiled_model", "mjcf", "servo_gains"]

#: slide-joint armature (kg) of each finger
FINGER_ARMATURE = 0.1
#: position gain = KP_FACTOR * max_force / OVERSHOOT: the force saturates even at full closure
KP_FACTOR = 2.0
#: damping ratio of the finger servo
SERVO_DAMPING = 0.7

_MODELS: BoundedCache[Any] = BoundedCache("sim.models", 16)


@dataclass(frozen=True)
class SceneSpec:
    """Everything a compiled scene depends on (hashable: the cache key)."""

    geometry_key: str
    gripper: ParallelJawGripper
    setting: SimSetting
    mu: float
    mass: float
    max_force: float
    up: tuple[float, float, float]


def compiled_model(spec: SceneSpec, geometry: SimGeometry) -> Any:
    """The compiled ``mujoco.MjModel`` of ``spec`` (cached; never modified after compilation)."""
    import mujoco

    return _MODELS.get_or_build(spec, lambda: mujoco.MjModel.from_xml_string(mjcf(spec, geometry)))


def _f(values: Any) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def _option(spec: SceneSpec) -> str:
    s = spec.setting
    g = -GRAVITY * np.asarray(spec.up)
    return (f'<option timestep="{s.timestep:.9g}" gravity="{_f(g)}" cone="{s.cone}" impratio="{s.impratio:.9g}" '
            f'integrator="implicitfast" solver="Newton" iterations="100" tolerance="1e-10"/>')


def _object(spec: SceneSpec, geometry: SimGeometry) -> tuple[str, str]:
    assets, geoms = [], []
    for i, (v, f) in enumerate(geometry.parts):
        assets.append(f'<mesh name="part{i}" vertex="{_f(v)}" face="{" ".join(map(str, np.ravel(f)))}"/>')
        geoms.append(f'<geom name="object{i}" type="mesh" mesh="part{i}" contype="2" conaffinity="1" '
                     f'group="1" rgba="0.85 0.65 0.3 1"/>')
    inertia = spec.mass * geometry.inertia_per_mass
    full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    body = (f'<body name="object"><freejoint name="object"/>'
            f'<inertial pos="0 0 0" mass="{spec.mass:.9g}" fullinertia="{_f(full)}"/>{"".join(geoms)}</body>')
    return "".join(assets), body


def _box(name: str, center: NDArray[np.float64], half: NDArray[np.float64], extra: str) -> str:
    return f'<geom name="{name}" type="box" pos="{_f(center)}" size="{_f(half)}" {extra}/>'


def _finger(spec: SceneSpec, side: int) -> str:
    """Finger ``side`` (1 at -x, 2 at +x): pad and link boxes at the open position, slide joint inward."""
    g, lay = spec.gripper, layout(spec.gripper)
    sign = side_sign(side)
    contact = f'contype="1" conaffinity="2" priority="1" friction="{spec.mu:.9g} {g.torsion(spec.mu):.9g} 0"'
    pad = _box(f"pad{side}", lay.center(f"pad{side}"), lay.half(f"pad{side}"),
               f'{contact} condim="{spec.setting.condim}" rgba="0.2 0.6 0.9 1"')
    link = _box(f"link{side}", lay.center(f"link{side}"), lay.half(f"link{side}"),
                f'{contact} condim="3" rgba="0.5 0.5 0.55 1"')
    joint = (f'<joint name="finger{side}" type="slide" axis="{-sign:g} 0 0" range="0 {lay.travel:.9g}" '
             f'armature="{FINGER_ARMATURE:.9g}" solreflimit="0.004 1"/>')
    return (f'<body name="finger{side}" gravcomp="1">{joint}'
            f'<inertial pos="{_f([sign * (g.max_width / 2 + PAD_THICKNESS), 0, 0])}" mass="{FINGER_MASS:.9g}" '
            f'diaginertia="1e-5 1e-5 1e-5"/>{pad}{link}</body>')


def _hand(spec: SceneSpec) -> str:
    g, lay = spec.gripper, layout(spec.gripper)
    palm = _box("palm", lay.center("palm"), lay.half("palm"),
                f'contype="1" conaffinity="2" priority="1" friction="{spec.mu:.9g} 0 0" condim="3" '
                f'rgba="0.5 0.5 0.55 1"')
    return (f'<body name="hand" gravcomp="1"><freejoint name="hand"/>'
            f'<inertial pos="{_f(lay.center("palm") * [0, 0, 1])}" mass="{HAND_MASS:.9g}" '
            f'diaginertia="1e-3 1e-3 1e-3"/>{palm}{_finger(spec, 1)}{_finger(spec, 2)}</body>')


def servo_gains(max_force: float) -> tuple[float, float]:
    """``(kp, kv)`` of the finger servos for grip force ``max_force`` (N)."""
    kp = KP_FACTOR * max_force / OVERSHOOT
    kv = 2.0 * SERVO_DAMPING * float(np.sqrt(kp * (FINGER_MASS + FINGER_ARMATURE)))
    return kp, kv


def mjcf(spec: SceneSpec, geometry: SimGeometry) -> str:
    """The MJCF text of the scene (see the module docstring)."""
    assets, body = _object(spec, geometry)
    kp, kv = servo_gains(spec.max_force)
    travel = layout(spec.gripper).travel
    actuators = "".join(
        f'<position name="finger{i}" joint="finger{i}" kp="{kp:.9g}" kv="{kv:.9g}" '
        f'ctrlrange="0 {travel + OVERSHOOT:.9g}" forcerange="{-spec.max_force:.9g} {spec.max_force:.9g}"/>'
        for i in (1, 2))
    s = spec.setting
    return (f'<mujoco model="graspopt-lift"><compiler angle="radian" autolimits="true"/>{_option(spec)}'
            f'<default><geom solref="{_f(s.solref)}" solimp="{_f(s.solimp)}"/></default>'
            f'<visual><global offwidth="640" offheight="480"/></visual>'
            f'<asset>{assets}</asset>'
            f'<worldbody><light pos="0 0 1" dir="0 0 -1" directional="true"/>{body}'
            f'<body name="target" mocap="true"/>{_hand(spec)}</worldbody>'
            f'<equality><weld body1="target" body2="hand" solref="0.01 1"/>'
            f'<joint joint1="finger1" joint2="finger2" solref="0.004 1"/></equality>'
            f'<actuator>{actuators}</actuator></mujoco>')
