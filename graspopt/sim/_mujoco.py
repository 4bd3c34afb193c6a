"""The MuJoCo engine of a lift test: the compiled scene (:mod:`graspopt.sim.scene`) stepped by :func:`~.outcome.run`.

Quaternions are MuJoCo's ``(w, x, y, z)``, as in :class:`~graspopt.sim.trajectory.Targets`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from ._input import Checked
from .geometry import SimGeometry
from .layout import world_pose
from .outcome import LiftResult, run
from .render import Frames
from .scene import GRAVITY, OVERSHOOT, SceneSpec, compiled_model
from .settings import SimSetting
from .trajectory import Targets, targets


def simulate(geometry: SimGeometry, c: Checked, mass: float) -> LiftResult:
    """The MuJoCo lift test of checked arguments ``c`` on an object's simulation geometry."""
    import mujoco

    assert isinstance(c.setting, SimSetting)
    spec = SceneSpec(geometry_key=geometry.key, gripper=c.gripper, setting=c.setting, mu=c.mu, mass=mass,
                     max_force=c.max_force, up=c.up)
    model = compiled_model(spec, geometry)
    travel = (c.gripper.max_width - c.gripper.min_width) / 2 + OVERSHOOT
    plan = targets(world_pose(c.pose, geometry.center_mass), np.asarray(c.up), c.schedule, c.shake, c.seed, travel,
                   model.opt.timestep)
    frames = None if c.render is None else Frames(model, c.gripper, c.render, geometry.radius)
    engine = _MujocoEngine(mujoco, model, plan, spec, frames)
    return run(engine, plan, c.gripper.pad_compliance, spec.setting.name, mass)


@dataclass
class _Ids:
    pad1: int
    pad2: int
    obj_body: int
    hand_body: int
    hand_qpos: int
    finger_qpos: tuple[int, int]


def _ids(mujoco: Any, model: Any) -> _Ids:
    def gid(name: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name))

    def bid(name: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))

    def qpos(name: str) -> int:
        return int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)])

    return _Ids(gid("pad1"), gid("pad2"), bid("object"), bid("hand"), qpos("hand"),
                (qpos("finger1"), qpos("finger2")))


class _MujocoEngine:
    """A trial's ``MjData`` on a compiled model (see :class:`~graspopt.sim.outcome.Engine`)."""

    def __init__(self, mujoco: Any, model: Any, plan: Targets, spec: SceneSpec, frames: Frames | None) -> None:
        self._mujoco, self._model, self._plan, self._frames = mujoco, model, plan, frames
        self._data = data = mujoco.MjData(model)
        self._ids = ids = _ids(mujoco, model)
        self._gripper = spec.gripper
        self._lift_force = spec.mass * GRAVITY * np.asarray(spec.up)
        # the hand and its mocap target at the start pose, fingers open
        data.qpos[ids.hand_qpos:ids.hand_qpos + 3] = plan.pos[0]
        data.qpos[ids.hand_qpos + 3:ids.hand_qpos + 7] = plan.quat[0]
        data.mocap_pos[0] = plan.pos[0]
        data.mocap_quat[0] = plan.quat[0]
        mujoco.mj_forward(model, data)

    def start_depth(self) -> float:
        d = self._data
        return max(0.0, -float(np.min(d.contact.dist[:d.ncon]))) if d.ncon else 0.0

    def step(self, i: int) -> None:
        d, plan = self._data, self._plan
        d.mocap_pos[0] = plan.pos[i]
        d.mocap_quat[0] = plan.quat[i]
        d.ctrl[:] = plan.ctrl[i]
        d.xfrc_applied[self._ids.obj_body, :3] = 0.0 if plan.gravity[i] else self._lift_force   # floats while closing
        self._mujoco.mj_step(self._model, d)

    def pads(self) -> tuple[bool, bool, int]:
        g = self._data.contact.geom[:self._data.ncon]
        on1, on2 = (g == self._ids.pad1).any(axis=1), (g == self._ids.pad2).any(axis=1)
        return bool(on1.any()), bool(on2.any()), int(on1.sum() + on2.sum())

    def relative(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        d, ids = self._data, self._ids
        rh = d.xmat[ids.hand_body].reshape(3, 3)
        ro = d.xmat[ids.obj_body].reshape(3, 3)
        return rh.T @ (d.xpos[ids.obj_body] - d.xpos[ids.hand_body]), rh.T @ ro

    def width(self) -> float:
        """Each finger's joint is its inward travel from ``max_width / 2``."""
        q = self._data.qpos
        return float(self._gripper.max_width - q[self._ids.finger_qpos[0]] - q[self._ids.finger_qpos[1]])

    def unstable(self) -> bool:
        return bool(int(np.sum(self._data.warning.number)) or not np.all(np.isfinite(self._data.qpos)))

    def capture(self) -> None:
        if self._frames is not None:
            self._frames.capture(self._data, self._ids)

    def image(self) -> Optional[str]:
        return None if self._frames is None else self._frames.save(self._data, self._ids)
