"""A physics check of parallel-jaw grasps: close, lift, shake and hold in MuJoCo or PyBullet (extra ``[sim]``).

:func:`lift_test` simulates one grasp pose, :func:`lift_tests` many (a process
pool, results written as they come).  A simulator is one more opinion on a
grasp, not ground truth: its verdict depends on its engine and contact model, so
``engine=`` chooses MuJoCo (the default) or PyBullet, and each names two contact
settings (:data:`SETTINGS`: ``"elliptic"``, ``"pyramidal"``;
:data:`BULLET_SETTINGS`: ``"bullet-cone"``, ``"bullet-pyramid"``) to report both.
See the documentation page *Physics check (MuJoCo and PyBullet)*.
"""

from .batch import lift_tests
from .geometry import CONVEX_TOLERANCE, SimGeometry, sim_geometry
from .settings import BULLET_SETTINGS, ENGINES, SETTINGS, BulletSetting, Schedule, SimSetting
from .trial import DENSITY, MAX_FORCE, REASONS, LiftResult, lift_test

__all__ = ["lift_test", "lift_tests", "LiftResult", "SETTINGS", "BULLET_SETTINGS", "ENGINES", "SimSetting",
           "BulletSetting", "Schedule", "REASONS", "DENSITY", "MAX_FORCE", "CONVEX_TOLERANCE", "SimGeometry",
           "sim_geometry"]
