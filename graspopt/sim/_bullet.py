"""The PyBullet engine of a lift test: the scene of :mod:`graspopt.sim.scene`, built in Bullet.

The same world, gripper and schedule as the MuJoCo scene, in Bullet's terms:

* gravity is off in the world; the object's weight ``-m g up`` is applied as an
  external force at its centre of mass from the end of closing (so the gripper is
  gravity-compensated, and the object floats while the fingers close);
* the object is one body of mass ``m`` whose frame is its centre of mass, with the
  mesh's inertia tensor (as principal moments in a rotated inertial frame); it
  collides as a compound of the :class:`~graspopt.sim.SimGeometry` parts (convex
  hulls with zero collision margin: Bullet's default margin of 1 mm would grow each
  hull by 1 mm);
* the hand is a multibody (palm as its base) held by a fixed constraint whose target
  the schedule moves (as MuJoCo's weld to a mocap body); each finger is a prismatic
  link along ``x`` with its pad a fixed child link (so that pad contacts can be told
  from link contacts), limited to ``[0, travel]``;
* a gear constraint keeps both openings equal (the parallel linkage), and
  force-limited position motors (``max_force``) drive the fingers to a target
  :data:`~graspopt.sim.layout.OVERSHOOT` past full closure;
* Bullet multiplies the two bodies' friction coefficients, so the object has
  friction 1 and the pads, links and palm ``mu``; the pads' spinning friction
  ``(2/3) mu pad_radius`` (Bullet adds ``spin_a mu_b + spin_b mu_a``) is the
  soft-finger torsion;
* the gripper's contacts are compliant (a spring and damper, see
  :class:`~graspopt.sim.BulletSetting`): rigid ones let the fingers crush a light thin object;
* Bullet's default linear and angular damping (0.04) is set to zero on every body.

Quaternions are Bullet's ``(x, y, z, w)``.  One client (``p.DIRECT``) per process,
connected on first use and reset before each trial; threads take turns on it.
"""

from __future__ import annotations

import os
import tempfile
import threading
from contextlib import contextmanager
from typing import Any, Iterator, Optional

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from .._optional import require
from ._input import Checked
from .geometry import SimGeometry
from .layout import FINGER_MASS, GRAVITY, HAND_MASS, OVERSHOOT, layout, side_sign, world_pose
from .outcome import LiftResult, run
from .render import BulletFrames
from .settings import BulletSetting
from .trajectory import Targets, targets

__all__ = ["simulate"]

#: largest force (N) of the constraint that carries the hand along the schedule
HAND_FORCE = 1000.0
#: mass (kg) of each pad, part of its finger's FINGER_MASS
PAD_MASS = 0.01
#: position and velocity gains of Bullet's finger motors (a velocity constraint that
#: corrects this fraction of the position error per step, within the force limit)
MOTOR_POSITION_GAIN, MOTOR_VELOCITY_GAIN = 0.05, 1.0
#: error reduction of the finger coupling per step (Bullet's default lets the openings drift apart)
GEAR_ERP = 0.8
#: a pad-object contact point counts as touching up to this separation (m): Bullet keeps
#: manifold points up to its breaking threshold, some of them no longer touching
TOUCH_DISTANCE = 1e-4
#: the object moving faster than this (m/s) means the simulation diverged
MAX_SPEED = 50.0
#: link indices of the gripper multibody
FINGER1, PAD1, FINGER2, PAD2 = 0, 1, 2, 3


class _Client:
    """The process's PyBullet client: connected (``p.DIRECT``) on first use and again after a fork."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pid = -1
        self._id = -1

    @contextmanager
    def world(self) -> Iterator[tuple[Any, int]]:
        """``(pybullet, client id)``, the world emptied, held by this thread until the block ends."""
        p: Any = require("pybullet", "graspopt.sim with engine='pybullet'")
        with self._lock:
            if self._pid != os.getpid() or not p.isConnected(physicsClientId=self._id):
                self._id, self._pid = int(p.connect(p.DIRECT)), os.getpid()
            p.resetSimulation(physicsClientId=self._id)
            yield p, self._id


_CLIENT = _Client()


def simulate(geometry: SimGeometry, c: Checked, mass: float) -> LiftResult:
    """The PyBullet lift test of checked arguments ``c`` on an object's simulation geometry."""
    setting = c.setting
    assert isinstance(setting, BulletSetting)
    travel = layout(c.gripper).travel + OVERSHOOT
    plan = targets(world_pose(c.pose, geometry.center_mass), np.asarray(c.up), c.schedule, c.shake, c.seed, travel,
                   setting.timestep)
    with _CLIENT.world() as (p, cid):
        engine = _BulletEngine(p, cid, geometry, c, mass, plan)
        return run(engine, plan, c.gripper.pad_compliance, setting.name, mass)


def _xyzw(wxyz: NDArray[np.float64]) -> list[float]:
    return [float(wxyz[1]), float(wxyz[2]), float(wxyz[3]), float(wxyz[0])]


def _matrix(p: Any, xyzw: Any) -> NDArray[np.float64]:
    return np.asarray(p.getMatrixFromQuaternion(xyzw), dtype=float).reshape(3, 3)


def _principal(inertia: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Principal moments and axes (columns, a rotation) of a symmetric inertia tensor."""
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return np.maximum(moments, 0.0), axes


def _obj_file(geometry: SimGeometry) -> str:
    """The parts as one OBJ file, one object per part: Bullet loads it as a compound of convex hulls.

    The file is named by the geometry's key and written once: PyBullet keeps every mesh file it has
    loaded, by name, for the life of the process (a new name per trial grows it by about 50 kB a trial).
    """
    folder = os.path.join(tempfile.gettempdir(), "graspopt-sim")
    path = os.path.join(folder, f"parts-{geometry.key}.obj")
    if os.path.isfile(path):
        return path
    os.makedirs(folder, exist_ok=True)
    tmp = f"{path}.{os.getpid()}-{threading.get_ident()}.tmp"        # written whole, then renamed
    offset = 1
    with open(tmp, "w") as fh:
        for k, (v, f) in enumerate(geometry.parts):
            fh.write(f"o part{k}\n")
            np.savetxt(fh, v, fmt="v %.17g %.17g %.17g")
            np.savetxt(fh, f + offset, fmt="f %d %d %d")
            offset += len(v)
    os.replace(tmp, path)
    return path


def _object(p: Any, cid: int, geometry: SimGeometry, mass: float, path: str) -> tuple[int, NDArray[np.float64]]:
    """The object's body at the origin, unrotated, and its principal axes (the inertial frame in the body's)."""
    shape = p.createCollisionShape(p.GEOM_MESH, fileName=path, physicsClientId=cid)
    moments, axes = _principal(mass * geometry.inertia_per_mass)
    body = p.createMultiBody(baseMass=mass, baseCollisionShapeIndex=shape, basePosition=[0, 0, 0],
                             baseInertialFramePosition=[0, 0, 0],
                             baseInertialFrameOrientation=Rotation.from_matrix(axes).as_quat().tolist(),
                             physicsClientId=cid)
    p.changeDynamics(body, -1, localInertiaDiagonal=moments.tolist(), lateralFriction=1.0, spinningFriction=0.0,
                     rollingFriction=0.0, restitution=0.0, linearDamping=0.0, angularDamping=0.0, collisionMargin=0.0,
                     physicsClientId=cid)
    return int(body), axes


def _hand(p: Any, cid: int, c: Checked, plan: Targets, setting: BulletSetting) -> int:
    """The gripper at the start pose, fingers open: palm base, finger links, their pads, the coupling gear."""
    lay = layout(c.gripper)

    def box(name: str) -> int:
        return int(p.createCollisionShape(p.GEOM_BOX, halfExtents=lay.half(name).tolist(),
                                          collisionFramePosition=lay.center(name).tolist(),
                                          physicsClientId=cid))

    origin, identity = [[0.0, 0.0, 0.0]] * 4, [[0.0, 0.0, 0.0, 1.0]] * 4
    hand = int(p.createMultiBody(
        baseMass=HAND_MASS, baseCollisionShapeIndex=box("palm"), basePosition=plan.pos[0].tolist(),
        baseOrientation=_xyzw(plan.quat[0]), baseInertialFramePosition=[0, 0, 0],
        linkMasses=[FINGER_MASS - PAD_MASS, PAD_MASS] * 2,
        linkCollisionShapeIndices=[box("link1"), box("pad1"), box("link2"), box("pad2")],
        linkVisualShapeIndices=[-1] * 4, linkPositions=origin, linkOrientations=identity,
        linkInertialFramePositions=origin, linkInertialFrameOrientations=identity, linkParentIndices=[0, 1, 0, 3],
        linkJointTypes=[p.JOINT_PRISMATIC, p.JOINT_FIXED] * 2,
        linkJointAxis=[[-side_sign(1), 0, 0], [0, 0, 0], [-side_sign(2), 0, 0], [0, 0, 0]], physicsClientId=cid))
    for link in (-1, FINGER1, PAD1, FINGER2, PAD2):
        spin = c.gripper.torsion(c.mu) if link in (PAD1, PAD2) else 0.0
        p.changeDynamics(hand, link, lateralFriction=c.mu, spinningFriction=spin,
                         rollingFriction=0.0, restitution=0.0, linearDamping=0.0, angularDamping=0.0,
                         frictionAnchor=int(setting.friction_anchor), contactStiffness=setting.contact_stiffness,
                         contactDamping=setting.contact_damping, physicsClientId=cid)
    for finger in (FINGER1, FINGER2):
        p.changeDynamics(hand, finger, jointLowerLimit=0.0, jointUpperLimit=lay.travel,
                         localInertiaDiagonal=[1e-5] * 3, physicsClientId=cid)
    gear = p.createConstraint(hand, FINGER1, hand, FINGER2, p.JOINT_GEAR, [1, 0, 0], [0, 0, 0], [0, 0, 0],
                              physicsClientId=cid)
    p.changeConstraint(gear, gearRatio=-1.0, maxForce=HAND_FORCE, erp=GEAR_ERP, physicsClientId=cid)
    return hand


class _BulletEngine:
    """A trial's scene in the process's client (see :class:`~graspopt.sim.outcome.Engine`)."""

    def __init__(self, p: Any, cid: int, geometry: SimGeometry, c: Checked, mass: float, plan: Targets) -> None:
        self._p, self._cid, self._plan, self._gripper, self._force = p, cid, plan, c.gripper, c.max_force
        setting = c.setting
        assert isinstance(setting, BulletSetting)
        p.setPhysicsEngineParameter(fixedTimeStep=setting.timestep, numSubSteps=0,
                                    numSolverIterations=setting.solver_iterations,
                                    enableConeFriction=int(setting.cone_friction), deterministicOverlappingPairs=1,
                                    physicsClientId=cid)
        p.setGravity(0.0, 0.0, 0.0, physicsClientId=cid)
        self._weight = [float(v) for v in -mass * GRAVITY * np.asarray(c.up)]
        self._obj, self._inertial = _object(p, cid, geometry, mass, _obj_file(geometry))
        self._hand = _hand(p, cid, c, plan, setting)
        self._carrier = p.createConstraint(self._hand, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                           plan.pos[0].tolist(), childFrameOrientation=_xyzw(plan.quat[0]),
                                           physicsClientId=cid)
        p.changeConstraint(self._carrier, maxForce=HAND_FORCE, physicsClientId=cid)
        self._frames = None if c.render is None else BulletFrames(p, cid, self._hand, c.gripper, c.render,
                                                                  geometry.radius)
        p.performCollisionDetection(physicsClientId=cid)

    def start_depth(self) -> float:
        points = self._p.getContactPoints(self._obj, self._hand, physicsClientId=self._cid)
        return max([0.0] + [-float(cp[8]) for cp in points])

    def step(self, i: int) -> None:
        p, cid, plan = self._p, self._cid, self._plan
        p.changeConstraint(self._carrier, jointChildPivot=plan.pos[i].tolist(),
                           jointChildFrameOrientation=_xyzw(plan.quat[i]), maxForce=HAND_FORCE, physicsClientId=cid)
        target = float(plan.ctrl[i])
        p.setJointMotorControlArray(self._hand, [FINGER1, FINGER2], p.POSITION_CONTROL, targetPositions=[target] * 2,
                                    forces=[self._force] * 2, positionGains=[MOTOR_POSITION_GAIN] * 2,
                                    velocityGains=[MOTOR_VELOCITY_GAIN] * 2, physicsClientId=cid)
        if plan.gravity[i]:
            com = p.getBasePositionAndOrientation(self._obj, physicsClientId=cid)[0]
            p.applyExternalForce(self._obj, -1, self._weight, com, p.WORLD_FRAME, physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)

    def pads(self) -> tuple[bool, bool, int]:
        counts = [sum(cp[8] <= TOUCH_DISTANCE for cp in self._p.getContactPoints(
            self._obj, self._hand, -1, pad, physicsClientId=self._cid)) for pad in (PAD1, PAD2)]
        return counts[0] > 0, counts[1] > 0, counts[0] + counts[1]

    def relative(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        p, cid = self._p, self._cid
        hand_pos, hand_q = p.getBasePositionAndOrientation(self._hand, physicsClientId=cid)
        obj_pos, obj_q = p.getBasePositionAndOrientation(self._obj, physicsClientId=cid)   # the inertial frame
        rh = _matrix(p, hand_q)
        ro = _matrix(p, obj_q) @ self._inertial.T
        return rh.T @ (np.asarray(obj_pos) - np.asarray(hand_pos)), rh.T @ ro

    def width(self) -> float:
        """Each finger's joint is its inward travel from ``max_width / 2``."""
        states = self._p.getJointStates(self._hand, [FINGER1, FINGER2], physicsClientId=self._cid)
        return float(self._gripper.max_width - states[0][0] - states[1][0])

    def unstable(self) -> bool:
        p, cid = self._p, self._cid
        pos, _ = p.getBasePositionAndOrientation(self._obj, physicsClientId=cid)
        v, w = p.getBaseVelocity(self._obj, physicsClientId=cid)
        state = np.array([*pos, *v, *w])
        return not np.all(np.isfinite(state)) or float(np.linalg.norm(v)) > MAX_SPEED

    def capture(self) -> None:
        if self._frames is not None:
            self._frames.capture()

    def image(self) -> Optional[str]:
        return None if self._frames is None else self._frames.save()

