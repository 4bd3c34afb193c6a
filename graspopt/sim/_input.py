"""Checked arguments of a lift test: every bad value raises GraspInputError naming its field."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from ..errors import GraspInputError
from .._numbers import as_float, as_float_array, as_int
from ..synthesis.gripper import ParallelJawGripper
from .settings import BulletSetting, Schedule, SimSetting, as_engine, as_setting

#: tolerance on ``R^T R = I`` and ``det R = 1`` for a pose's rotation
ROTATION_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class Checked:
    pose: NDArray[np.float64]
    gripper: ParallelJawGripper
    mu: float
    mass: Optional[float]
    shake: bool
    seed: int
    setting: SimSetting | BulletSetting
    render: Optional[str]
    max_force: float
    density: float
    up: tuple[float, float, float]
    schedule: Schedule
    engine: str = "mujoco"


def positive(value: Any, field: str) -> float:
    v = as_float(value, field)
    if not (np.isfinite(v) and v > 0):
        raise GraspInputError(f"{field}: must be positive and finite, got {value!r}")
    return v


def as_pose(value: Any, field: str = "pose") -> NDArray[np.float64]:
    """A 4x4 rigid transform (finite, orthonormal rotation with det +1, last row ``0 0 0 1``)."""
    T = as_float_array(value, field)
    if T.shape != (4, 4):
        raise GraspInputError(f"{field}: must be a 4x4 matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise GraspInputError(f"{field}: must be finite")
    R = T[:3, :3]
    if not (np.allclose(R.T @ R, np.eye(3), atol=ROTATION_TOLERANCE)
            and abs(np.linalg.det(R) - 1.0) < ROTATION_TOLERANCE):
        raise GraspInputError(f"{field}: the upper-left 3x3 block must be a rotation (orthonormal, det +1)")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise GraspInputError(f"{field}: the last row must be 0 0 0 1, got {T[3].tolist()}")
    return T


def as_gripper(gripper: Any) -> ParallelJawGripper:
    gripper = ParallelJawGripper() if gripper is None else gripper
    if not isinstance(gripper, ParallelJawGripper):
        raise GraspInputError(f"gripper: expected a ParallelJawGripper, got {type(gripper).__name__}")
    return gripper


def as_up(value: Any) -> tuple[float, float, float]:
    u = as_float_array(value, "up")
    if u.shape != (3,) or not np.all(np.isfinite(u)) or not np.linalg.norm(u) > 0:
        raise GraspInputError(f"up: must be a finite non-zero 3-vector, got {value!r}")
    u = u / np.linalg.norm(u)
    return float(u[0]), float(u[1]), float(u[2])


def checked(pose: Any, gripper: Any, mu: Any, mass: Any, shake: Any, seed: Any, setting: Any,
            render: Any, max_force: Any, density: Any, up: Any, schedule: Any, engine: Any = "mujoco") -> Checked:
    """The arguments of :func:`graspopt.sim.lift_test`, checked (see there)."""
    engine = as_engine(engine)
    if not isinstance(shake, (bool, np.bool_)):
        raise GraspInputError(f"shake: must be True or False, got {shake!r}")
    if render is not None and not isinstance(render, (str, os.PathLike)):
        raise GraspInputError(f"render: expected a file path or None, got {type(render).__name__}")
    schedule = Schedule() if schedule is None else schedule
    if not isinstance(schedule, Schedule):
        raise GraspInputError(f"schedule: expected a Schedule, got {type(schedule).__name__}")
    return Checked(pose=as_pose(pose), gripper=as_gripper(gripper), mu=positive(mu, "mu"),
                   mass=None if mass is None else positive(mass, "mass"), shake=bool(shake),
                   seed=as_int(seed, "seed", 0), setting=as_setting(setting, engine),
                   render=None if render is None else os.fspath(render), max_force=positive(max_force, "max_force"),
                   density=positive(density, "density"), up=as_up(up), schedule=schedule,
                   engine=engine)
