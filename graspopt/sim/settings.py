"""Named contact settings of each engine and the lift-test schedule (times in seconds, lengths in metres).

A simulator's verdict depends on its contact model, so each engine names two
settings and a lift test can be reported under both.  MuJoCo
(:class:`SimSetting`): the friction cone's shape (``cone``), the contact's
dimension (``condim``: 3 = point contact with friction, 4 = soft finger with
torsional friction, 6 = with rolling friction too), and how hard friction is
enforced relative to the normal force (``impratio``).  PyBullet
(:class:`BulletSetting`): implicit cone friction or two independent friction
directions (a pyramid), persistent friction anchors, and the solver's
iterations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import GraspInputError
from .._numbers import as_float


@dataclass(frozen=True)
class SimSetting:
    """MuJoCo contact and solver options for a lift test.

    Attributes
    ----------
    name : str
    cone : {"elliptic", "pyramidal"}
        Friction cone: exact (second-order) or its pyramid approximation.
    condim : {3, 4, 6}
        Contact dimension for the pad-object contacts; at 4 and 6 the
        torsional friction length is ``(2/3) mu pad_radius``
        (:meth:`graspopt.ParallelJawGripper.torsion`, the soft-finger model graspopt uses).
    impratio : float
        Ratio of frictional to normal constraint impedance; above 1 friction is
        enforced more stiffly (less creep), which MuJoCo advises with elliptic cones.
    solref : (float, float)
        Contact time constant (s) and damping ratio.
    solimp : (float, float, float, float, float)
        Contact impedance (min, max, width in metres, midpoint, power).
    timestep : float
        Integration step (s).
    """

    name: str
    cone: str
    condim: int
    impratio: float
    solref: tuple[float, float] = (0.004, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
    timestep: float = 0.002

    def __post_init__(self) -> None:
        if self.cone not in ("elliptic", "pyramidal"):
            raise GraspInputError(f"setting.cone: must be 'elliptic' or 'pyramidal', got {self.cone!r}")
        if self.condim not in (3, 4, 6):
            raise GraspInputError(f"setting.condim: must be 3, 4 or 6, got {self.condim!r}")
        for name in ("impratio", "timestep"):
            v = as_float(getattr(self, name), f"setting.{name}")
            if not (np.isfinite(v) and v > 0):
                raise GraspInputError(f"setting.{name}: must be positive and finite, got {v}")
            object.__setattr__(self, name, v)


#: the named settings: ``"elliptic"`` (exact cone, soft finger, stiff friction) and
#: ``"pyramidal"`` (MuJoCo's default cone and impratio, soft finger)
SETTINGS: dict[str, SimSetting] = {
    "elliptic": SimSetting("elliptic", cone="elliptic", condim=4, impratio=10.0),
    "pyramidal": SimSetting("pyramidal", cone="pyramidal", condim=4, impratio=1.0),
}


@dataclass(frozen=True)
class BulletSetting:
    """PyBullet contact and solver options for a lift test.

    Attributes
    ----------
    name : str
    cone_friction : bool
        Bullet's implicit friction cone (the tangential impulse clamped to a
        disc of radius ``mu`` times the normal impulse); ``False``: two
        independent friction directions, each clamped to ``mu`` times the normal
        impulse (a pyramid, up to ``sqrt(2) mu`` along its diagonals).
    friction_anchor : bool
        Keep each contact's friction anchor while the contact persists, so the
        friction constraint pulls back towards where the contact began;
        ``False``: the anchor moves with the contact.
    solver_iterations : int
        Iterations of Bullet's sequential-impulse solver per step.
    contact_stiffness, contact_damping : float
        The gripper's contacts as a spring (N/m) and damper (N s/m): 20 N sinks
        the pad 0.7 mm, as MuJoCo's soft contacts do.  Bullet's rigid contacts let
        20 N fingers crush a light thin object (a 3 g domino) within 100
        iterations: the pads sink through it and push it out.
    timestep : float
        Integration step (s).
    """

    name: str
    cone_friction: bool
    friction_anchor: bool
    solver_iterations: int = 100
    contact_stiffness: float = 3e4
    contact_damping: float = 50.0
    timestep: float = 0.002

    def __post_init__(self) -> None:
        for name in ("cone_friction", "friction_anchor"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise GraspInputError(f"setting.{name}: must be True or False, got {getattr(self, name)!r}")
        it = self.solver_iterations
        if isinstance(it, bool) or not isinstance(it, (int, np.integer)) or it < 1:
            raise GraspInputError(f"setting.solver_iterations: must be an integer >= 1, got {it!r}")
        for name in ("contact_stiffness", "contact_damping", "timestep"):
            v = as_float(getattr(self, name), f"setting.{name}")
            if not (np.isfinite(v) and v > 0):
                raise GraspInputError(f"setting.{name}: must be positive and finite, got {v}")
            object.__setattr__(self, name, v)


#: PyBullet's named settings: ``"bullet-cone"`` (implicit friction cone, persistent
#: friction anchors) and ``"bullet-pyramid"`` (two independent friction directions,
#: anchors that move with the contact)
BULLET_SETTINGS: dict[str, BulletSetting] = {
    "bullet-cone": BulletSetting("bullet-cone", cone_friction=True, friction_anchor=True),
    "bullet-pyramid": BulletSetting("bullet-pyramid", cone_friction=False, friction_anchor=False),
}

#: engine name -> its named settings (the first one is the engine's default)
ENGINES: dict[str, dict[str, SimSetting] | dict[str, BulletSetting]] = {"mujoco": SETTINGS,
                                                                       "pybullet": BULLET_SETTINGS}
#: engine name -> the setting type it takes
_SETTING_TYPES: dict[str, type] = {"mujoco": SimSetting, "pybullet": BulletSetting}


def as_engine(engine: Any) -> str:
    """``engine`` checked: ``"mujoco"`` or ``"pybullet"``."""
    if not isinstance(engine, str) or engine not in ENGINES:
        raise GraspInputError(f"engine: expected one of {sorted(ENGINES)}, got {engine!r}")
    return engine


def as_setting(setting: Any, engine: str = "mujoco") -> SimSetting | BulletSetting:
    """The setting of ``engine``: one, a name in its registry (:data:`ENGINES`), or ``None`` for its default."""
    named: dict[str, SimSetting | BulletSetting] = dict(ENGINES[engine])
    kind = _SETTING_TYPES[engine]
    if setting is None:
        return next(iter(named.values()))
    if isinstance(setting, (SimSetting, BulletSetting)) and isinstance(setting, kind):
        return setting
    if isinstance(setting, str) and setting in named:
        return named[setting]
    raise GraspInputError(f"setting: expected one of {sorted(named)} or a {kind.__name__} for engine {engine!r}, "
                          f"got {setting!r}")


@dataclass(frozen=True)
class Schedule:
    """Phases of a lift test, in order (durations in seconds, lengths in metres).

    1. ``close``: gravity off on the object (it floats), the fingers close from
       ``max_width`` at a steady speed until the grip force saturates;
    2. ``settle``: gravity on, the gripper still;
    3. ``lift``: the gripper rises ``lift_height`` along ``up`` (smooth start and stop);
    4. ``shake``: ``shake_cycles`` oscillations, in translation (amplitude
       ``shake_translation``) along a seeded direction and in rotation
       (amplitude ``shake_rotation`` radians) about a seeded axis through the grasp centre;
    5. ``hold``: the gripper still.
    """

    close: float = 0.5
    settle: float = 0.1
    lift: float = 0.4
    lift_height: float = 0.10
    shake: float = 0.8
    shake_cycles: int = 2
    shake_translation: float = 0.02
    shake_rotation: float = 0.3
    hold: float = 0.3

    def __post_init__(self) -> None:
        for name in ("close", "settle", "lift", "lift_height", "shake", "shake_translation", "shake_rotation",
                     "hold"):
            v = as_float(getattr(self, name), f"schedule.{name}")
            if not (np.isfinite(v) and v >= 0):
                raise GraspInputError(f"schedule.{name}: must be >= 0 and finite, got {v}")
            object.__setattr__(self, name, v)
        if self.close <= 0:
            raise GraspInputError("schedule.close: must be positive")
        if isinstance(self.shake_cycles, bool) or not isinstance(self.shake_cycles, (int, np.integer)) \
                or self.shake_cycles < 0:
            raise GraspInputError(f"schedule.shake_cycles: must be an integer >= 0, got {self.shake_cycles!r}")

    def phases(self, shake: bool) -> list[tuple[str, float]]:
        """``[(phase, duration)]`` in order; without ``shake`` the shake phase is left out."""
        out = [("close", self.close), ("settle", self.settle), ("lift", self.lift)]
        if shake:
            out.append(("shake", self.shake))
        out.append(("hold", self.hold))
        return out
