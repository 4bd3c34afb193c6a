"""graspopt.sim with engine="pybullet": the lift test's verdicts, its closed-form hold threshold and determinism."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import trimesh

pytest.importorskip("pybullet")

import graspopt as go                          # noqa: E402
from graspopt import sim                       # noqa: E402
from graspopt.sim import Schedule, lift_test, lift_tests  # noqa: E402

G, F = 9.81, sim.MAX_FORCE
#: a 5 x 6 x 4 cm box, grasped across its 5 cm faces at its centre, approached from above
BOX = go.ObjectMesh.from_trimesh(trimesh.creation.box((0.05, 0.06, 0.04)))
#: a cylinder of radius 2 cm, 8 cm long along z
CYLINDER = go.ObjectMesh.from_trimesh(trimesh.creation.cylinder(radius=0.02, height=0.08, sections=48))
TOP_DOWN = np.eye(4)
TOP_DOWN[:3, :3] = np.column_stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
#: short phases: the verdicts below do not need the default 2.1 s
QUICK = Schedule(close=0.3, settle=0.05, lift=0.2, lift_height=0.05, shake=0.4, hold=0.15)
#: no lift, no shake: the object only has to be held against gravity
STILL = Schedule(close=0.3, settle=0.05, lift_height=0.0, lift=0.05, hold=0.3)
SETTINGS = sorted(sim.BULLET_SETTINGS)


def _moved(T: np.ndarray, offset) -> np.ndarray:
    out = T.copy()
    out[:3, 3] += offset
    return out


@pytest.mark.parametrize("setting", SETTINGS)
def test_centred_pinch_of_a_box_is_held(setting):
    r = lift_test(BOX, TOP_DOWN, mu=1.0, setting=setting, engine="pybullet", schedule=QUICK)
    assert r.success and r.reason == "ok" and r.time_lost is None and r.setting == setting
    assert r.slip < 1e-3 and r.max_rotation < 0.01
    assert r.contacts_closed >= 2 and r.contacts_end >= 2
    sink = F / sim.BULLET_SETTINGS[setting].contact_stiffness   # each pad's compliant contact gives way
    assert r.width == pytest.approx(0.05 - 2 * sink, abs=5e-4)  # the pads close on the 5 cm faces
    assert r.mass == pytest.approx(sim.DENSITY * 0.05 * 0.06 * 0.04)


@pytest.mark.parametrize("setting", SETTINGS)
def test_hold_threshold_is_coulombs(setting):
    """Two pads squeezing with F hold at most 2 mu F: the heaviest mass held is 2 mu F / g."""
    mu = 0.1
    limit = 2 * mu * F / G
    held = lift_test(BOX, TOP_DOWN, mu=mu, mass=0.9 * limit, shake=False, setting=setting, schedule=STILL,
                     engine="pybullet")
    lost = lift_test(BOX, TOP_DOWN, mu=mu, mass=1.1 * limit, shake=False, setting=setting, schedule=STILL,
                     engine="pybullet")
    assert held.success and held.slip < 5e-3        # the compliant pads creep near the limit (3 mm at most)
    assert not lost.success and lost.reason.startswith("dropped-") and lost.displacement > 0.05


def test_nothing_between_the_pads_is_no_contact():
    r = lift_test(BOX, _moved(TOP_DOWN, [0.3, 0.0, 0.0]), mu=1.0, engine="pybullet", schedule=QUICK)
    assert not r.success and r.reason == "no-contact" and r.contacts_closed == 0
    assert r.width < 0.002                                      # the fingers closed fully, to their limit
    assert r.displacement is None and r.time_lost == pytest.approx(QUICK.close, abs=0.005)


#: a standing cylinder pinched from the side: gripper x along world x, approach along world -y
SIDE = np.eye(4)
SIDE[:3, :3] = np.column_stack([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])


def test_off_axis_pinch_of_a_cylinder_slips_out():
    """The pads' inner faces close on the cylinder's widest chord only when the closing axis is within
    pad_radius (1 cm) of the cylinder's axis; 1.6 cm off, the pads' edges press on the curved side at
    about 37 degrees from the closing axis, beyond the friction cone of mu = 0.3 (16.7 degrees), and the
    floating cylinder is squeezed out from between the pads."""
    centred = lift_test(CYLINDER, SIDE, mu=0.3, engine="pybullet", schedule=QUICK)
    off = lift_test(CYLINDER, _moved(SIDE, [0.0, 0.016, 0.0]), mu=0.3, engine="pybullet", schedule=QUICK)
    assert centred.success and centred.width == pytest.approx(0.04, abs=2e-3)
    assert not off.success and off.reason == "no-contact" and off.contacts_closed == 0


def test_same_seed_same_result_in_one_client_and_in_workers():
    pose = _moved(TOP_DOWN, [0.0, 0.01, 0.005])                 # off the centre: the shake matters
    a = lift_test(BOX, pose, mu=0.3, seed=3, engine="pybullet", schedule=QUICK)
    lift_test(CYLINDER, SIDE, mu=0.3, seed=4, engine="pybullet", schedule=QUICK)   # the client is reused
    b = lift_test(BOX, pose, mu=0.3, seed=3, engine="pybullet", schedule=QUICK)
    assert a == b and a.wall_time > 0
    other = lift_test(BOX, pose, mu=0.3, seed=4, engine="pybullet", schedule=QUICK)
    assert (other.displacement, other.rotation) != (a.displacement, a.rotation)    # the seed shakes another way
    poses = np.stack([pose, _moved(TOP_DOWN, [0.3, 0.0, 0.0])])
    spawned = lift_tests(BOX, poses, mu=0.3, seed=3, engine="pybullet", schedule=QUICK, workers=2)
    assert spawned[0] == a and spawned[1].reason == "no-contact"


#: clear cases: (object, pose, keyword arguments, verdict); no engine or setting should judge them otherwise
CLEAR = [
    (BOX, TOP_DOWN, dict(mu=1.0), "ok"),
    (BOX, _moved(TOP_DOWN, [0.3, 0.0, 0.0]), dict(mu=1.0), "no-contact"),
    (BOX, TOP_DOWN, dict(mu=0.05, mass=5.0), "dropped"),
    (CYLINDER, SIDE, dict(mu=0.5), "ok"),
    (CYLINDER, _moved(SIDE, [0.0, 0.016, 0.0]), dict(mu=0.3), "no-contact"),
]


@pytest.mark.parametrize("case", range(len(CLEAR)))
def test_mujoco_and_pybullet_agree_in_clear_cases(case):
    pytest.importorskip("mujoco")
    obj, pose, kwargs, verdict = CLEAR[case]
    for engine, settings in sim.ENGINES.items():
        for setting in settings:
            r = lift_test(obj, pose, engine=engine, setting=setting, schedule=QUICK, **kwargs)
            assert r.reason.split("-")[0] == verdict.split("-")[0], (engine, setting, r.reason)
            assert r.success == (verdict == "ok")


@pytest.mark.parametrize("kwargs, field", [
    (dict(engine="bullet"), "engine"), (dict(engine=None), "engine"),
    (dict(setting="elliptic"), "setting"), (dict(setting=sim.SETTINGS["elliptic"]), "setting"),
])
def test_bad_input_names_the_field(kwargs, field):
    args = dict(obj=BOX, pose=TOP_DOWN, mu=1.0, engine="pybullet") | kwargs
    with pytest.raises(go.GraspInputError, match=rf"^{field}\b"):
        lift_test(**args)


@pytest.mark.parametrize("kwargs, field", [
    (dict(cone_friction=1), "setting.cone_friction"), (dict(friction_anchor="yes"), "setting.friction_anchor"),
    (dict(solver_iterations=0), "setting.solver_iterations"), (dict(timestep=-0.002), "setting.timestep"),
])
def test_bad_setting_names_the_field(kwargs, field):
    args = dict(name="mine", cone_friction=True, friction_anchor=True) | kwargs
    with pytest.raises(go.GraspInputError, match=rf"^{field}\b"):
        sim.BulletSetting(**args)


def test_a_custom_setting_and_the_default():
    mine = sim.BulletSetting("mine", cone_friction=True, friction_anchor=True, solver_iterations=50)
    assert lift_test(BOX, TOP_DOWN, mu=1.0, engine="pybullet", setting=mine, schedule=QUICK).setting == "mine"
    assert lift_test(BOX, TOP_DOWN, mu=1.0, engine="pybullet", schedule=QUICK).setting == "bullet-cone"


def test_without_pybullet_one_line_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pybullet", None)
    with pytest.raises(go.MissingDependency) as err:
        lift_test(BOX, TOP_DOWN, mu=1.0, engine="pybullet")
    msg = str(err.value)
    assert msg.endswith('pip install "graspopt[sim]"') and "\n" not in msg and err.value.module == "pybullet"


def test_render_writes_a_png(tmp_path):
    path = tmp_path / "lift.png"
    r = lift_test(BOX, TOP_DOWN, mu=1.0, shake=False, render=path, engine="pybullet", schedule=QUICK)
    from PIL import Image

    image = np.asarray(Image.open(path))
    assert r.image == str(path) and image.shape == (360, 2 * 480, 3)
    drawn = (image != image[0, 0]).any(axis=2).mean()             # pixels unlike the background's corner
    assert 0.05 < drawn < 0.9


def test_threads_take_turns_on_the_client_and_give_the_serial_results():
    from concurrent.futures import ThreadPoolExecutor

    poses = [_moved(TOP_DOWN, [0.0, dy, 0.0]) for dy in (0.0, 0.008, 0.3)]
    run = lambda ip: lift_test(BOX, ip[1], mu=0.4, seed=ip[0], engine="pybullet", schedule=QUICK)  # noqa: E731
    serial = [run(ip) for ip in enumerate(poses)]
    with ThreadPoolExecutor(3) as pool:
        threaded = list(pool.map(run, enumerate(poses)))
    assert threaded == serial and serial[-1].reason == "no-contact"


def test_a_moved_and_turned_object_gives_the_same_verdict():
    """The object's mesh moved far from its origin and turned (its principal axes off the world's), the pose
    moved with it: the body's frame is its centre of mass and its reported inertial frame is turned back."""
    from scipy.spatial.transform import Rotation

    M = np.eye(4)
    M[:3, :3] = Rotation.from_rotvec([0.3, -0.5, 0.7]).as_matrix()
    M[:3, 3] = [0.4, -0.3, 0.25]
    moved = go.ObjectMesh.from_trimesh(trimesh.creation.box((0.05, 0.06, 0.04), transform=M))
    pose = _moved(TOP_DOWN, [0.0, 0.01, 0.004])
    a = lift_test(BOX, pose, mu=0.4, seed=1, engine="pybullet", schedule=QUICK)
    b = lift_test(moved, M @ pose, mu=0.4, seed=1, engine="pybullet", schedule=QUICK)
    assert (a.success, a.reason) == (b.success, b.reason) == (True, "ok")
    assert b.width == pytest.approx(a.width, abs=1e-3) and b.mass == pytest.approx(a.mass)
    assert b.slip < 1e-3 and b.max_rotation < 0.01
