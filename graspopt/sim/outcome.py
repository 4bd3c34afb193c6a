"""The verdict of a lift test, shared by every engine: the step loop, the per-step record and the result.

An engine (:class:`Engine`) builds its scene, applies step ``i`` of the schedule's
:class:`~graspopt.sim.trajectory.Targets` and reports the pad contacts and the
object's pose in the hand's frame; :func:`run` steps it through the schedule,
ends the trial early when the object is lost or the simulation diverges, and
says whether the object stayed between the pads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional, Protocol

import numpy as np
from numpy.typing import NDArray

from .trajectory import Targets

#: the object must touch both pads during this final stretch of the hold (s) for success
HELD_WINDOW = 0.05
#: touching neither pad this long (s) after closing ends the trial early: the object is falling
DROP_WINDOW = 0.1
#: a start-pose contact deeper than this (m) beyond the gripper's pad compliance is a collision
START_TOLERANCE = 1e-4
_UNMEASURED: dict[str, Any] = dict(displacement=None, rotation=None, slip=None, max_rotation=None)

REASONS = ("ok", "start-in-collision", "no-contact", "dropped-settle", "dropped-lift", "dropped-shake",
           "dropped-hold", "unstable")


@dataclass(frozen=True)
class LiftResult:
    """Outcome of one lift test.

    Attributes
    ----------
    success : bool
        Both pads touch the object throughout the last ``HELD_WINDOW`` seconds.
    reason : str
        ``"ok"``; ``"start-in-collision"`` (the open gripper already penetrates the
        object); ``"no-contact"`` (after closing, not both pads touch it);
        ``"dropped-<phase>"`` (lost in that phase for good); ``"unstable"``
        (the simulation diverged).
    setting : str
        Name of the contact setting.
    displacement : float or None
        Distance (m) the centre of mass moved in the gripper's frame from the end
        of closing to the end of the trial (None when never gripped).
    rotation : float or None
        Angle (rad) the object turned in the gripper's frame over the same span.
    slip, max_rotation : float or None
        Largest such distance (m) and angle (rad) at any step after closing.
    time_lost : float or None
        Time (s from the start) from which the object never touched both pads again.
    contacts_closed, contacts_end : int
        Pad-object contact points at the end of closing and at the end.
    width : float or None
        Pad opening (m) at the end of closing (None when the gripper starts in collision).
    mass : float
        The object's simulated mass (kg).
    image : str or None
        Path of the PNG written (``render=``).
    wall_time : float
        Seconds this trial took (not compared).
    """

    success: bool
    reason: str
    setting: str
    displacement: Optional[float]
    rotation: Optional[float]
    slip: Optional[float]
    max_rotation: Optional[float]
    time_lost: Optional[float]
    contacts_closed: int
    contacts_end: int
    width: Optional[float]
    mass: float
    image: Optional[str] = None
    wall_time: float = field(default=0.0, compare=False)


class Engine(Protocol):
    """One trial's scene in an engine, the gripper at its start pose with the fingers open."""

    def start_depth(self) -> float:
        """Deepest penetration (m, 0 when apart) of the open gripper into the object at the start."""

    def step(self, i: int) -> None:
        """Apply step ``i`` of the targets (hand pose, finger command, the object's weight) and advance."""

    def pads(self) -> tuple[bool, bool, int]:
        """Whether pad 1 and pad 2 touch the object, and the number of pad-object contact points."""

    def relative(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The object's centre of mass (m) and rotation in the hand's frame."""

    def width(self) -> float:
        """Pad opening (m)."""

    def unstable(self) -> bool:
        """Whether the simulation diverged (an engine warning or a non-finite state)."""

    def capture(self) -> None:
        """Take a picture (``render=``); nothing without one."""

    def image(self) -> Optional[str]:
        """Take the final picture and write them all; the path, or None without ``render=``."""


def run(engine: Engine, plan: Targets, compliance: float, setting: str, mass: float) -> LiftResult:
    """The lift test of ``engine``'s scene stepped through ``plan`` (``compliance``: the pads' allowance, m)."""
    base: dict[str, Any] = dict(setting=setting, mass=mass, contacts_closed=0, width=None)
    if engine.start_depth() > compliance + START_TOLERANCE:
        return LiftResult(False, "start-in-collision", time_lost=0.0, contacts_end=0, **_UNMEASURED, **base)
    rec = _Record(len(plan.phase))
    close_end = int(np.flatnonzero(plan.phase == 0)[-1])
    drop_steps = int(round(DROP_WINDOW / plan.dt))
    forced, n = None, len(plan.phase)
    for i in range(len(plan.phase)):
        engine.step(i)
        rec.step(i, engine)
        if i == close_end:
            base.update(contacts_closed=int(rec.npad[i]), width=engine.width())
            engine.capture()
            if not rec.both[i]:
                forced, n = "no-contact", i + 1
                break
        if engine.unstable():
            forced, n = "unstable", i + 1
            break
        if i > close_end and rec.gone(i, drop_steps):
            n = i + 1
            break    # touching neither pad for DROP_WINDOW: falling, with nothing below to catch it
    base["image"] = engine.image()
    if forced is not None and n <= close_end + 1:      # never gripped
        return LiftResult(False, forced, time_lost=n * plan.dt, contacts_end=int(rec.npad[n - 1]), **_UNMEASURED,
                          **base)
    return rec.summary(plan, close_end, n, base, forced)


def _lost(both: NDArray[np.bool_]) -> int:
    """Index of the step from which the pads stopped holding the object (the last gap, if still touching)."""
    held = np.flatnonzero(both)
    if not len(held):
        return 0
    if held[-1] < len(both) - 1:
        return int(held[-1]) + 1
    return int(np.flatnonzero(~both)[-1])


class _Record:
    """Per-step pad contacts and the object's pose in the hand's frame."""

    def __init__(self, n: int) -> None:
        self.both = np.zeros(n, dtype=bool)
        self.touch = np.zeros(n, dtype=bool)
        self.npad = np.zeros(n, dtype=np.int64)
        self.pos = np.zeros((n, 3))
        self.rot = np.zeros((n, 3, 3))

    def step(self, i: int, engine: Engine) -> None:
        on1, on2, self.npad[i] = engine.pads()
        self.both[i], self.touch[i] = on1 and on2, on1 or on2
        self.pos[i], self.rot[i] = engine.relative()

    def gone(self, i: int, window: int) -> bool:
        return i >= window and not self.touch[i - window + 1:i + 1].any()

    def summary(self, plan: Targets, close_end: int, n: int, base: dict[str, Any], forced: str | None
                ) -> LiftResult:
        """The result from the first ``n`` steps (``forced``: a reason that overrides the verdict)."""
        after = slice(close_end, n)
        shift = np.linalg.norm(self.pos[after] - self.pos[close_end], axis=1)
        turn = np.einsum("ji,njk->nik", self.rot[close_end], self.rot[after])
        angles = np.arccos(np.clip((np.trace(turn, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
        window = max(1, int(round(HELD_WINDOW / plan.dt)))
        complete = n == len(plan.phase)
        success = forced is None and complete and bool(self.both[n - window:n].all())
        lost = None if success else _lost(self.both[:n])
        if forced is not None:
            reason = forced
        elif success:
            reason = "ok"
        else:
            reason = "dropped-" + plan.phase_names[int(plan.phase[min(int(lost or 0), n - 1)])]
        return LiftResult(success, reason, displacement=float(shift[-1]), rotation=float(angles[-1]),
                          slip=float(shift.max()), max_rotation=float(angles.max()),
                          time_lost=None if lost is None else (lost + 1) * plan.dt,
                          contacts_end=int(self.npad[n - 1]), **base)
