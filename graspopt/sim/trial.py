"""One lift test: close the gripper on a floating object, lift, shake, hold, and say whether it stayed.

Conventions: metres, seconds, kilograms, newtons.  ``pose`` maps the gripper
frame (origin at the grasp centre, ``x`` the closing axis, jaw 1 at ``-x``,
``z`` the approach from the palm) to the object's frame, as the poses of
:func:`graspopt.synthesize_antipodal`.  ``up`` is the upward direction in the
object's frame (gravity is ``-9.81 up``).
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from typing import Any

from numpy.typing import ArrayLike

from .._optional import require
from ..mesh import ObjectMesh, as_object_mesh
from ..synthesis.gripper import ParallelJawGripper
from ._input import Checked, checked
from .geometry import SimGeometry, sim_geometry
from .outcome import DROP_WINDOW, HELD_WINDOW, REASONS, START_TOLERANCE, LiftResult
from .settings import BulletSetting, Schedule, SimSetting

__all__ = ["lift_test", "simulate", "LiftResult", "REASONS", "DENSITY", "MAX_FORCE", "HELD_WINDOW", "DROP_WINDOW",
           "START_TOLERANCE"]

#: default density (kg/m^3) when no mass is given: packaged food and light plastic parts
DENSITY = 400.0
#: default grip force (N) per finger
MAX_FORCE = 20.0


def lift_test(obj: ObjectMesh | Any, pose: ArrayLike, gripper: ParallelJawGripper | None = None, mu: float = 0.5,
              mass: float | None = None, shake: bool = True, seed: int = 0,
              setting: str | SimSetting | BulletSetting | None = None, render: str | os.PathLike[str] | None = None,
              *, max_force: float = MAX_FORCE, density: float = DENSITY, up: ArrayLike = (0.0, 0.0, 1.0),
              schedule: Schedule | None = None, cache_dir: str | os.PathLike[str] | None = None,
              engine: str = "mujoco") -> LiftResult:
    """Simulate closing a parallel-jaw gripper at ``pose`` on ``obj``, lifting and shaking it (MuJoCo or PyBullet).

    The scene and schedule are described in the documentation page *Physics check* and
    :class:`~graspopt.sim.Schedule`: the object floats (gravity off) while the
    fingers close from ``max_width`` with grip force ``max_force``, then gravity
    comes on and the gripper lifts, shakes (seeded) and holds.  Same inputs and
    seed, same result.

    Parameters
    ----------
    obj : ObjectMesh, trimesh.Trimesh or str
    pose : array (4, 4)
        Gripper frame -> object frame (rotation orthonormal, last row ``0 0 0 1``).
    gripper : ParallelJawGripper, optional
    mu : float
        Friction coefficient between pads and object (torsion ``gripper.torsion(mu)``).
    mass : float, optional
        Object mass (kg); default ``density`` times the mesh's volume.
    shake : bool
        Include the shake phase.
    seed : int
        Seeds the shake's direction, axis and phase.
    setting : str, SimSetting or BulletSetting, optional
        A contact setting of ``engine``: for MuJoCo ``"elliptic"`` (the default) or
        ``"pyramidal"`` (:data:`graspopt.sim.SETTINGS`) or a :class:`SimSetting`; for
        PyBullet ``"bullet-cone"`` (the default) or ``"bullet-pyramid"``
        (:data:`graspopt.sim.BULLET_SETTINGS`) or a :class:`BulletSetting`.
    render : str or PathLike, optional
        Write a PNG of the gripper after closing and at the end (MuJoCo: needs an
        OpenGL context, set ``MUJOCO_GL=egl`` or ``osmesa`` on a machine without
        display; PyBullet: its software renderer).
    max_force : float
        Force limit (N) of each finger's actuator: the grip force.
    density : float
        kg/m^3, used when ``mass`` is not given.
    up : array (3,)
        Upward direction in the object's frame.
    schedule : Schedule, optional
        Phase durations and amplitudes.
    cache_dir : str or PathLike, optional
        Folder for the convex decompositions of concave meshes (kept across runs).
    engine : {"mujoco", "pybullet"}
        The simulator: the same scene, schedule and verdict in either.

    Returns
    -------
    LiftResult

    Raises
    ------
    GraspInputError
        A bad argument (named in the message).
    MissingDependency
        The engine's package (mujoco or pybullet), or coacd for a concave mesh, is not
        installed: ``pip install "graspopt[sim]"``.
    """
    t0 = time.perf_counter()
    c = checked(pose, gripper, mu, mass, shake, seed, setting, render, max_force, density, up, schedule, engine)
    require(c.engine, "graspopt.sim")
    geometry = sim_geometry(as_object_mesh(obj), cache_dir)
    return replace(simulate(geometry, c), wall_time=time.perf_counter() - t0)


def simulate(geometry: SimGeometry, c: Checked) -> LiftResult:
    """The lift test of checked arguments ``c`` on an object's simulation geometry, in ``c.engine``."""
    t0 = time.perf_counter()
    mass = float(c.density * geometry.volume) if c.mass is None else c.mass
    if c.engine == "pybullet":
        from ._bullet import simulate as engine_simulate
    else:
        from ._mujoco import simulate as engine_simulate
    return replace(engine_simulate(geometry, c, mass), wall_time=time.perf_counter() - t0)
