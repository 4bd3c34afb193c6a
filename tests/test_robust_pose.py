"""graspopt.quality.robust_pose: gripper pose perturbed, jaws closed again, exact verdicts per sample."""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go
from graspopt.errors import GraspInputError
from graspopt.mesh import primitive
from graspopt.quality import robust_pose
from needs import FCL

pytestmark = FCL
TOP_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]).T   # x = world x, z = world -z
ZERO = dict(sigma_translation=0.0, sigma_rotation=0.0, sigma_mu=0.0, sigma_com=0.0)


def _pose(R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


@pytest.fixture(scope="module")
def box():
    return primitive("box", extents=(0.05, 0.04, 0.1))      # 5 x 4 x 10 cm, centred, 0.2 kg at 1000 kg/m^3


def test_zero_sigmas_give_the_closed_grasp_verdict(box):
    """Without perturbations every sample is the nominal closure: the force-closure margin of its two
    pad contacts (graspopt.force_closure, soft fingers, torsion mu times the patch radius)."""
    T = _pose(TOP_DOWN, [0.0, 0.0, 0.03])
    r = robust_pose(box, T, mu=0.5, samples=4, **ZERO)
    c = go.close_jaws(box, T)
    fc = go.force_closure(c.grasp(0.5, reference=box.center_mass))
    assert c.status == "ok" and fc.is_force_closure
    assert r.p_force_closure == 1.0 and r.valid == 4
    np.testing.assert_allclose(r.margins, fc.margin, rtol=1e-6)


def test_weight_threshold_two_mu_f_against_m_g(box):
    """Centred grasp of a 0.2 kg box: the pads hold iff 2 mu F >= m g (1.961 N at mu = 0.5)."""
    T = _pose(TOP_DOWN, [0.0, 0.0, 0.03])
    weight = 0.2 * 9.80665
    held = robust_pose(box, T, mu=0.5, samples=3, max_force=1.02 * weight, **ZERO)
    dropped = robust_pose(box, T, mu=0.5, samples=3, max_force=0.98 * weight, **ZERO)
    assert held.p_hold == 1.0 and dropped.p_hold == 0.0
    assert held.p_force_closure == dropped.p_force_closure == 1.0


def test_nothing_between_the_pads_fails_every_sample(box):
    T = _pose(TOP_DOWN, [0.3, 0.0, 0.03])
    r = robust_pose(box, T, mu=0.5, samples=20)
    assert r.valid == 0 and r.p_force_closure == 0.0 and r.p_force_closure_interval[1] < 0.2


def test_pose_error_lowers_the_probability_near_an_edge(box):
    """A pose whose pads sit at the box's end loses contact under a centimetre of pose error far more often
    than one 1.5 cm further in: the probabilities order the poses, and a fixed seed repeats its numbers."""
    centred = robust_pose(box, _pose(TOP_DOWN, [0.0, 0.0, 0.043]), mu=0.5, samples=60, sigma_translation=0.01)
    edge = robust_pose(box, _pose(TOP_DOWN, [0.0, 0.0, 0.058]), mu=0.5, samples=60, sigma_translation=0.01)
    again = robust_pose(box, _pose(TOP_DOWN, [0.0, 0.0, 0.058]), mu=0.5, samples=60, sigma_translation=0.01)
    assert centred.p_force_closure >= edge.p_force_closure + 0.2
    assert centred.valid > edge.valid
    np.testing.assert_array_equal(edge.margins, again.margins)


def test_rigid_motion_of_object_pose_and_gravity(box):
    """Moving the object, the pose and gravity together gives the same numbers."""
    rng = np.random.default_rng(2)
    R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R *= np.sign(np.linalg.det(R))
    M = _pose(R, [0.2, -0.1, 0.4])
    moved = box.mesh.copy()
    moved.apply_transform(M)
    T = _pose(TOP_DOWN, [0.004, 0.002, 0.03])
    kw = dict(mu=0.4, samples=40, seed=3, max_force=3.0)
    a = robust_pose(box, T, **kw)
    b = robust_pose(go.ObjectMesh.from_trimesh(moved), M @ T, gravity=R @ [0.0, 0.0, -1.0], **kw)
    assert a.valid == b.valid and a.p_force_closure == b.p_force_closure and a.p_hold == b.p_hold
    np.testing.assert_allclose(a.margins, b.margins, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("kwargs, field", [({"sigma_translation": -1.0}, "sigma_translation"),
                                           ({"sigma_rotation": np.nan}, "sigma_rotation"),
                                           ({"samples": 0}, "samples"), ({"mu": -0.1}, "mu"),
                                           ({"seed": -1}, "seed")])
def test_bad_arguments(box, kwargs, field):
    args = {"mu": 0.5, **kwargs}
    with pytest.raises(GraspInputError, match=field):
        robust_pose(box, _pose(TOP_DOWN, [0.0, 0.0, 0.03]), **args)


def test_bad_pose(box):
    with pytest.raises(GraspInputError, match="pose"):
        robust_pose(box, np.stack([np.eye(4)] * 2))
    with pytest.raises(GraspInputError, match="pose"):
        robust_pose(box, np.diag([1.0, 1.0, 2.0, 1.0]))


# ------------------------------------------------------------------ the fast closing against the fcl path

@pytest.mark.parametrize("name, valid, p_fc, p_hold", [("tm_fuze", 99, 0.99, 0.99),
                                                       ("ycb_003_cracker_box", 82, 0.82, 0.0)])
def test_grouped_collision_test_gives_the_fcl_path_numbers(name, valid, p_fc, p_hold, monkeypatch):
    """The benchmark's poses (best antipodal pose, 100 samples, seed 0): the grouped numpy collision test of
    the sampled closures gives every sample's verdicts of the per-box fcl queries, and the numbers the
    fcl-only closing gave."""
    from pathlib import Path

    from graspopt.poses import _boxhit

    obj = go.ObjectMesh.load(Path(__file__).resolve().parents[1] / "problems" / "meshes" / f"{name}.obj")
    pose = go.synthesize_antipodal(obj, mu=0.5, top_k=1, seed=0)[0].pose
    fast = robust_pose(obj, pose, None, 0.5, max_force=20.0, samples=100, seed=0)
    monkeypatch.setattr(_boxhit, "SPREAD_PAIRS", 0)        # every collision test declined: fcl decides
    slow = robust_pose(obj, pose, None, 0.5, max_force=20.0, samples=100, seed=0)
    assert (fast.valid, fast.p_force_closure, fast.p_hold) == (valid, p_fc, p_hold)
    assert (slow.valid, slow.p_force_closure, slow.p_hold) == (valid, p_fc, p_hold)
    np.testing.assert_array_equal(fast.force_closure, slow.force_closure)
    np.testing.assert_array_equal(fast.holds, slow.holds)
    np.testing.assert_array_equal(fast.margins, slow.margins)


# ------------------------------------------------------------------ evaluate_poses(scores=("robust_pose",))

def test_evaluate_poses_robust_pose_columns(box):
    """A centred pinch of the 5 cm faces always closes in force closure and holds the 0.2 kg box (2 mu F =
    20 N against 1.96 N); pads overlapping the box's 4 cm side by only 3 mm lose it under the pose error
    about half the time (nearly always by closing on air); a pose that does not close gets no values.  Each column is robust_pose's own on the same seed."""
    poses = np.stack([_pose(TOP_DOWN, [0.0, 0.0, 0.03]), _pose(TOP_DOWN, [0.0, 0.027, 0.03]),
                      _pose(TOP_DOWN, [0.0, 0.0, 0.3])])
    res = go.evaluate_poses(box, poses, scores=("robust_pose",), robust_samples=100, seed=0, max_force=20.0)
    assert list(res.status) == ["ok", "ok", "no_contact"]
    assert res.robust_pose_force_closure[0] == 1.0 and res.robust_pose_hold[0] == 1.0
    assert 0.2 < res.robust_pose_force_closure[1] < 0.7
    for i in (0, 1):
        q = robust_pose(box, poses[i], None, 0.5, samples=100, seed=0, max_force=20.0)
        got = [res.robust_pose_force_closure[i], res.robust_pose_hold[i], res.robust_pose_margin_q05[i],
               res.robust_pose_margin_q25[i]]
        assert got == [q.p_force_closure, q.p_hold, q.margin_quantiles[0][1], q.margin_quantiles[1][1]]
    assert q.valid - 5 <= 100 * q.p_force_closure <= q.valid          # the failures: mostly closing on air
    assert res.robust_pose_margin_q05[0] > 0.5 and res.robust_pose_margin_q05[1] == 0.0   # q05: a failed sample
    assert np.isnan([res.robust_pose_force_closure[2], res.robust_pose_hold[2], res.robust_pose_margin_q25[2]]).all()
    plain = go.evaluate_poses(box, poses, scores=("force_closure",))
    assert np.isnan(plain.robust_pose_force_closure).all()
    no_weight = go.evaluate_poses(box, poses[:1], scores=("robust_pose",), robust_samples=10)
    assert no_weight.robust_pose_force_closure[0] == 1.0 and np.isnan(no_weight.robust_pose_hold[0])
    row = res.to_rows()[0]
    assert row["robust_pose_force_closure"] == 1.0 and row["robust_pose_margin_q25"] > 0.5
    with pytest.raises(GraspInputError, match="max_force"):
        go.evaluate_poses(box, poses, scores=("robust_pose",), max_force=-1.0)
    with pytest.raises(GraspInputError, match="sigma_rotation"):
        go.evaluate_poses(box, poses, scores=("robust_pose",), sigma_rotation=-1.0)


def test_evaluate_poses_cli_robust_pose(box, tmp_path, capsys):
    import csv

    from graspopt.cli import main

    mesh = tmp_path / "box.stl"
    box.mesh.export(mesh)
    poses = np.stack([_pose(TOP_DOWN, [0.0, 0.0, 0.03]), _pose(TOP_DOWN, [0.0, 0.0, 0.3])])
    np.save(tmp_path / "p.npy", poses)
    out = tmp_path / "o.csv"
    assert main(["evaluate-poses", str(mesh), str(tmp_path / "p.npy"), "--scores", "robust_pose",
                 "--robust-samples", "20", "--seed", "2", "--max-force", "20", "--out", str(out)]) == 0
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    q = robust_pose(go.ObjectMesh.load(mesh), poses[0], None, 0.5, samples=20, seed=2, max_force=20.0)
    assert float(rows[0]["robust_pose_force_closure"]) == q.p_force_closure == 1.0
    assert float(rows[0]["robust_pose_hold"]) == q.p_hold == 1.0
    assert float(rows[0]["robust_pose_margin_q05"]) == q.margin_quantiles[0][1]
    assert rows[1]["robust_pose_force_closure"] == "" and rows[1]["status"] == "no_contact"
    assert "mean pose-level robust force closure 1.000" in capsys.readouterr().out
