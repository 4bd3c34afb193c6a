"""Closing a parallel-jaw gripper on meshes (graspopt.close_jaws), pose conventions, evaluate_poses, the CLI."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt.errors import GraspInputError
from graspopt.mesh import primitive
from graspopt.poses import conventions as cv
from graspopt.poses.closure import SQUARE_MEAN_RADIUS
from needs import FCL, needs

pytestmark = FCL
ROOT = Path(__file__).resolve().parents[1]
CRACKER = ROOT / "problems" / "meshes" / "ycb_003_cracker_box.obj"
TOP_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]).T   # x = world x, z = world -z


def _pose(R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


@pytest.fixture(scope="module")
def box():
    return primitive("box", extents=(0.05, 0.04, 0.1))      # top face at z = 0.05


@pytest.fixture(scope="module")
def cracker():
    return go.ObjectMesh.load(CRACKER)


@pytest.fixture(scope="module")
def planner_poses(cracker):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_poses import planner_poses

    return planner_poses(cracker, 60, seed=3)


# ------------------------------------------------------------------------------------------ closed forms

def test_closing_on_a_box_gives_its_width_and_the_face_contacts(box):
    c = go.close_jaws(box, _pose(TOP_DOWN, [0.0, 0.0, 0.04]))
    assert c.status == "ok"
    assert c.width == pytest.approx(0.05, abs=1e-12)
    np.testing.assert_allclose(c.jaw_positions, [-0.025, 0.025], atol=1e-12)
    np.testing.assert_allclose(c.points, [[-0.025, 0, 0.04], [0.025, 0, 0.04]], atol=1e-12)
    np.testing.assert_allclose(c.normals, [[-1, 0, 0], [1, 0, 0]], atol=1e-12)
    # the whole 2 cm pad lies on the face: all 25 rays touch, on the face planes
    for side, pts in zip((-1, 1), c.patch_points):
        assert len(pts) == 25
        np.testing.assert_allclose(pts[:, 0], side * 0.025, atol=1e-12)
    g = np.linspace(-0.008, 0.008, 5)
    d = np.hypot(*np.meshgrid(g, g))
    expected = np.mean(np.sqrt(d ** 2 + (SQUARE_MEAN_RADIUS * 0.004) ** 2))
    np.testing.assert_allclose(c.patch_radius, expected, rtol=1e-12)
    assert expected == pytest.approx(0.7652 * 0.01, rel=0.02)     # the continuous square's mean radius


def test_the_patch_is_the_overlap_of_pad_and_face(box):
    # pad centre 2 mm below the top edge: the face covers the pad cells z_g >= -0.002, 3 rows of 5 cells
    c = go.close_jaws(box, _pose(TOP_DOWN, [0.0, 0.0, 0.048]))
    assert c.status == "ok" and c.width == pytest.approx(0.05, abs=1e-12)
    for pts in c.patch_points:
        assert len(pts) == 15
        assert (pts[:, 2] <= 0.05).all()
        assert 15 * 0.004 ** 2 == pytest.approx(0.012 * 0.02)   # the touching cells' area is the overlap's
    np.testing.assert_allclose(c.points[:, 2], 0.044, atol=1e-12)   # the overlap's centroid height


def test_a_floating_gripper_stops_each_jaw_at_its_own_touch(box):
    c = go.close_jaws(box, _pose(TOP_DOWN, [0.006, 0.0, 0.04]))
    assert c.status == "ok" and c.width == pytest.approx(0.05, abs=1e-12)
    np.testing.assert_allclose(c.jaw_positions, [-0.031, 0.019], atol=1e-12)


def test_closing_across_a_cylinder():
    R = 0.03
    cyl = primitive("cylinder", radius=R, height=0.1, sections=64)    # a vertex at angle 0
    side = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]).T      # approach along -y, closing along x
    # the 64-gon's depth below its vertex line at pad offset y: its edges are x cos(phi) + y sin(phi) = R cos(pi/64)
    phi = (np.arange(-16, 16) + 0.5) * np.pi / 32

    def depth(y):
        return R - np.min((R * np.cos(np.pi / 64) - y * np.sin(phi)) / np.cos(phi))

    assert depth(0.004) < 5e-4 < depth(0.008)                       # 0.30 mm and 1.11 mm
    c = go.close_jaws(cyl, _pose(side, [0.0, 0.0, 0.0]), patch_depth=5e-4)
    assert c.status == "ok"
    assert c.width == pytest.approx(2 * R, abs=1e-12)                # first touch on the vertex line
    assert [len(p) for p in c.patch_points] == [15, 15]              # the rays at |y| <= 4 mm
    np.testing.assert_allclose(np.sort(np.unique(np.round(c.patch_points[1][:, 0], 12))),
                               [R - depth(0.004), R], atol=1e-12)
    assert (np.abs(c.normals[:, 0]) >= np.cos(np.pi / 64) - 1e-12).all()


# ------------------------------------------------------------------------------------------ outcomes

def test_nothing_between_the_pads_is_no_contact(box):
    assert go.close_jaws(box, _pose(TOP_DOWN, [0.0, 0.0, 0.1])).status == "no_contact"
    # only one side touches: the box lies beside the closing line
    c = go.close_jaws(box, _pose(TOP_DOWN, [0.0, 0.035, 0.04]))
    assert c.status == "no_contact" and np.isnan(c.width)


def test_collisions_of_palm_fingers_and_pads(box):
    assert go.close_jaws(box, _pose(TOP_DOWN, [0.0, 0.0, 0.0])).status == "collision"       # palm in the box
    wide = primitive("box", extents=(0.1, 0.04, 0.1))
    assert go.close_jaws(wide, _pose(TOP_DOWN, [0.0, 0.0, 0.04])).status == "collision"     # pads start inside
    # a small object in the palm region, nothing between the pads: a collision, not "no contact"
    cube = primitive("box", extents=(0.02, 0.02, 0.02))
    assert go.close_jaws(cube, _pose(TOP_DOWN, [0.0, 0.0, -0.03])).status == "collision"
    # an object wider behind the pads than at them: the rigid fingers hit it before the pads touch
    pts = [[sx * w, sy * 0.02, z] for z, w in ((0.0, 0.025), (0.05, 0.04)) for sx in (-1, 1) for sy in (-1, 1)]
    frustum = go.ObjectMesh.from_trimesh(trimesh.Trimesh(pts).convex_hull)
    c = go.close_jaws(frustum, _pose(TOP_DOWN, [0.0, 0.0, 0.01]))
    assert c.status == "collision"
    assert go.close_jaws(frustum, _pose(TOP_DOWN, [0.0, 0.0, 0.045])).status == "ok"   # pads at the wide end


def test_too_narrow(box):
    g = go.ParallelJawGripper(min_width=0.06)
    c = go.close_jaws(box, _pose(TOP_DOWN, [0.0, 0.0, 0.04]), g)
    assert c.status == "too_narrow" and c.width == pytest.approx(0.05, abs=1e-12)
    assert np.isnan(go.close_jaws(box, _pose(TOP_DOWN, [0.0, 0.0, 0.0])).width)      # a collision: no closure


# ------------------------------------------------------------------------------------------ invariance

def test_rigid_motion_moves_the_contacts_with_the_object(cracker, planner_poses):
    rng = np.random.default_rng(5)
    from scipy.spatial.transform import Rotation

    M = _pose(Rotation.random(random_state=7).as_matrix(), rng.normal(size=3) * 0.3)
    moved = go.ObjectMesh.from_trimesh(cracker.mesh.copy().apply_transform(M))
    a = go.close_jaws_batch(cracker, planner_poses)
    b = go.close_jaws_batch(moved, M @ planner_poses)
    assert (a.status == b.status).all() and a.ok.sum() >= 30
    np.testing.assert_allclose(a.width, b.width, atol=1e-7)
    ok = a.ok
    np.testing.assert_allclose(a.points[ok] @ M[:3, :3].T + M[:3, 3], b.points[ok], atol=1e-7)
    np.testing.assert_allclose(a.normals[ok] @ M[:3, :3].T, b.normals[ok], atol=1e-6)
    np.testing.assert_array_equal(a.patch_mask.sum(axis=2), b.patch_mask.sum(axis=2))


def test_batch_and_single_agree(cracker, planner_poses):
    b = go.close_jaws_batch(cracker, planner_poses[:12])
    for i in range(12):
        s = go.close_jaws(cracker, planner_poses[i])
        assert s.status == b.status[i]
        np.testing.assert_array_equal(s.points, b[i].points)
        np.testing.assert_array_equal(s.patch_radius, b[i].patch_radius)
        assert [len(p) for p in s.patch_points] == [len(p) for p in b[i].patch_points]


# ------------------------------------------------------------------------------------------ conventions

def _random_poses(n, seed=0):
    from scipy.spatial.transform import Rotation

    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    T[:, :3, 3] = np.random.default_rng(seed).normal(size=(n, 3))
    return T


def test_converters_round_trip():
    T = _random_poses(6)
    np.testing.assert_allclose(cv.to_franka(cv.from_franka(T)), T, atol=1e-15)
    np.testing.assert_allclose(cv.from_franka(cv.to_franka(T)), T, atol=1e-15)
    np.testing.assert_allclose(cv.to_contact_graspnet(cv.from_contact_graspnet(T)), T, atol=1e-15)
    R, t = cv.to_graspnet(T, [0.01, 0.02, 0.03, 0.04, 0.02, 0.02])
    np.testing.assert_allclose(cv.from_graspnet(R, t, [0.01, 0.02, 0.03, 0.04, 0.02, 0.02]), T, atol=1e-15)
    for conv in (cv.from_franka(T), cv.from_contact_graspnet(T), cv.from_graspnet(T[:, :3, :3], T[:, :3, 3], 0.02)):
        R = conv[:, :3, :3]
        np.testing.assert_allclose(np.cross(R[:, :, 2], R[:, :, 0]), R[:, :, 1], atol=1e-15)   # y = z x x


def test_franka_worked_example(box):
    # hand pointing down, fingers moving along world x, TCP 0.1034 m below the hand at the box's mid-height
    hand = _pose(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]).T, [0.0, 0.0, 0.04 + 0.1034])
    T = cv.from_franka(hand)[0]
    np.testing.assert_allclose(T[:3, :3], np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]).T, atol=1e-15)
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.0, 0.04], atol=1e-15)
    c = go.close_jaws(box, T)
    assert c.status == "ok" and c.width == pytest.approx(0.05, abs=1e-12)


def test_contact_graspnet_worked_example(box):
    # Contact-GraspNet builds R = [b, a x b, a], t = contact + width / 2 b - 0.1034 a
    contact, b, a, width = np.array([-0.025, 0.0, 0.04]), np.array([1.0, 0, 0]), np.array([0, 0, -1.0]), 0.05
    cgn = _pose(np.stack([b, np.cross(a, b), a], axis=1), contact + width / 2 * b - 0.1034 * a)
    T = cv.from_contact_graspnet(cgn)[0]
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.0, 0.04], atol=1e-15)
    c = go.close_jaws(box, T)
    assert c.status == "ok" and c.width == pytest.approx(width, abs=1e-12)
    np.testing.assert_allclose(c.points[0], contact, atol=1e-12)


def test_graspnet_worked_example(box):
    # graspnetAPI: R's columns (approach, closing axis, height); fingertips reach depth beyond t
    R = np.stack([[0, 0, -1.0], [1.0, 0, 0], [0, -1.0, 0]], axis=1)
    t, depth = np.array([0.0, 0.0, 0.06]), 0.03
    row = np.concatenate([[0.9, 0.06, 0.02, depth], R.ravel(), t, [7]])      # a GraspGroup row
    T = cv.from_graspnet_array(row[None])[0]
    np.testing.assert_allclose(T[:3, :3], TOP_DOWN, atol=1e-15)
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.0, 0.04], atol=1e-15)      # fingertips at z = 0.03 both ways
    assert go.close_jaws(box, T).width == pytest.approx(0.05, abs=1e-12)


# ------------------------------------------------------------------------------------------ bad input

@pytest.mark.parametrize("poses, needle", [
    (np.eye(4)[:3], "poses: expected shape"),
    (np.stack([np.eye(4), np.diag([1, 1, 2.0, 1])]), "poses[1]: not a rigid"),
    (np.stack([np.eye(4), np.diag([1, -1, 1.0, 1])]), "poses[1]: not a rigid"),
    (np.stack([np.eye(4), np.full((4, 4), np.nan)]), "poses[1]: has NaN"),
    (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]), "poses[0]: last row"),
    ("eye", "poses: must be"),
])
def test_bad_poses_name_the_field(box, poses, needle):
    with pytest.raises(GraspInputError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        go.close_jaws_batch(box, poses)


def test_no_poses_give_empty_results(box):
    res = go.evaluate_poses(box, np.zeros((0, 4, 4)), scores=("force_closure", "min_friction"))
    assert len(res) == 0 and res.to_rows() == [] and res.to_csv().count("\n") == 1


def test_bad_arguments_name_the_field(box):
    T = _pose(TOP_DOWN, [0.0, 0.0, 0.04])
    for kw, needle in (({"rays_per_side": 0}, "rays_per_side"), ({"patch_depth": -1.0}, "patch_depth"),
                       ({"gripper": "franka"}, "gripper")):
        with pytest.raises(GraspInputError, match=needle):
            go.close_jaws(box, T, **kw)
    with pytest.raises(GraspInputError, match="pose: expected one"):
        go.close_jaws(box, np.stack([T, T]))
    for kw, needle in (({"scores": ["margin"]}, "scores"), ({"mu": -0.1}, "mu"), ({"contacts": "all"}, "contacts")):
        with pytest.raises(GraspInputError, match=needle):
            go.evaluate_poses(box, T, **kw)
    with pytest.raises(GraspInputError, match="status"):
        go.close_jaws(box, _pose(TOP_DOWN, [0, 0, 0.1])).grasp(0.5)
    with pytest.raises(GraspInputError, match="depth"):
        cv.from_graspnet(np.eye(3)[None], np.zeros((1, 3)), [0.1, 0.2])


# ------------------------------------------------------------------------------------------ evaluate_poses

def test_evaluate_poses_agrees_with_force_closure_on_the_closed_contacts(cracker, planner_poses):
    res = go.evaluate_poses(cracker, planner_poses, mu=0.3)
    rows = np.flatnonzero(res.status == "ok")
    assert len(rows) >= 30 and 0 < res.force_closure[rows].sum() < len(rows)   # both verdicts occur
    for i in rows[:15]:
        g = res.closure[i].grasp(0.3, reference=cracker.center_mass)
        fc = go.force_closure(g)
        assert fc.is_force_closure == res.force_closure[i]
        assert res.margin[i] == pytest.approx(fc.margin, abs=1e-5)
    assert np.isnan(res.margin[res.status != "ok"]).all() and not res.force_closure[res.status != "ok"].any()
    assert np.isnan(res.mu_star).all() and np.isnan(res.epsilon).all()          # not asked for


def test_evaluate_poses_min_friction_of_centroid_contacts(cracker, planner_poses):
    """mu* of the two pad contacts (batched when numba is installed) equals graspopt.min_friction's to 1e-6."""
    res = go.evaluate_poses(cracker, planner_poses[:40], mu=0.4, scores=("min_friction",))
    rows = np.flatnonzero(res.status == "ok")
    assert len(rows) >= 10
    finite = 0
    for i in rows:
        s = go.min_friction(res.closure[i].grasp(0.4, reference=cracker.center_mass))
        if np.isinf(s.mu):
            assert np.isinf(res.mu_star[i])
            continue
        finite += 1
        assert s.lower * (1 - 1e-6) <= res.mu_star[i] <= s.mu * (1 + 1e-6), (i, res.mu_star[i], s.lower, s.mu)
    assert finite >= 10


def test_evaluate_poses_patch_contacts_and_extra_scores(cracker, planner_poses):
    T = planner_poses[:6]
    res = go.evaluate_poses(cracker, T, mu=0.4, scores=("force_closure", "min_friction"), contacts="patch",
                            rays_per_side=3)
    rows = np.flatnonzero(res.status == "ok")
    assert len(rows) >= 3 and (res.closure.patch_mask[rows].sum(axis=2) > 1).any()
    for i in rows[:3]:
        g = res.closure[i].grasp(0.4, contacts="patch", reference=cracker.center_mass)
        assert go.force_closure(g).is_force_closure == res.force_closure[i]
        assert res.mu_star[i] == pytest.approx(go.min_friction(g).mu, rel=1e-6)
    assert np.isnan(res.epsilon).all() and np.isfinite(res.mu_star[rows]).all()
    rows_out = res.to_rows()
    assert rows_out[rows[0]]["status"] == "ok" and rows_out[rows[0]]["epsilon"] is None
    text = res.to_csv()
    assert text.splitlines()[0] == ("index,status,width,antipodal_angle,force_closure,margin,mu_star,epsilon,"
                                    "robust_force_closure,robust_pose_force_closure,robust_pose_hold,"
                                    "robust_pose_margin_q05,robust_pose_margin_q25")


def test_antipodal_angle_of_a_box_grasp_is_zero(box):
    res = go.evaluate_poses(box, _pose(TOP_DOWN, [0.0, 0.0, 0.04]), mu=0.5, scores=("force_closure", "epsilon"))
    assert res.status[0] == "ok" and res.antipodal_angle[0] == pytest.approx(0.0, abs=1e-7)
    assert res.force_closure[0] and res.epsilon[0] > 0


def test_robust_contacts_without_perturbation_is_the_force_closure_verdict(cracker, planner_poses):
    res = go.evaluate_poses(cracker, planner_poses[:40], mu=0.3, scores=("force_closure", "robust_contacts"),
                            sigma_position=0, sigma_mu=0, position_correlation=0, robust_samples=4)
    ok = res.status == "ok"
    assert ok.sum() >= 20 and 0 < res.force_closure[ok].sum() < ok.sum()      # both verdicts occur
    np.testing.assert_array_equal(res.robust_force_closure[ok], res.force_closure[ok].astype(float))
    assert np.isnan(res.robust_force_closure[~ok]).all()


def test_robust_contacts_equals_quality_robust_contacts_per_pose(cracker, planner_poses, monkeypatch):
    T = planner_poses[:40]
    res = go.evaluate_poses(cracker, T, mu=0.3, scores=("robust_contacts",), robust_samples=16, seed=5)
    ok = np.flatnonzero(res.status == "ok")
    p = res.robust_force_closure[ok]
    assert ((0 <= p) & (p <= 1)).all() and np.all(p * 16 == np.round(p * 16))
    assert len(np.unique(p)) >= 4                                               # uncertain grasps occur
    c = res.closure
    for i in ok[:6]:   # the batched samples are robust_contacts' own (same draws, same projection, same verdicts)
        q = go.quality.robust_contacts(cracker, c.points[i], c.normals[i], 0.3, torsion=c.torsion(0.3)[i],
                                       position_correlation=0.5, samples=16, seed=5)
        assert res.robust_force_closure[i] == q.p_force_closure
    again = go.evaluate_poses(cracker, T, mu=0.3, scores=("robust_contacts",), robust_samples=16, seed=5)
    np.testing.assert_array_equal(again.robust_force_closure, res.robust_force_closure)   # a seed reproduces
    part = go.evaluate_poses(cracker, T[::3], mu=0.3, scores=("robust_contacts",), robust_samples=16, seed=5)
    np.testing.assert_array_equal(part.robust_force_closure, res.robust_force_closure[::3])   # poses independent
    other = go.evaluate_poses(cracker, T, mu=0.3, scores=("robust_contacts",), robust_samples=16, seed=6)
    assert not np.array_equal(other.robust_force_closure[ok], p)
    import graspopt.quality._robust_candidates as rc
    monkeypatch.setattr(rc, "FACES_PER_ANCHOR", rc.MAX_PAIRS // 16 // 3)        # chunks of 3 anchors
    chunked = go.evaluate_poses(cracker, T, mu=0.3, scores=("robust_contacts",), robust_samples=16, seed=5)
    np.testing.assert_array_equal(chunked.robust_force_closure, res.robust_force_closure)
    rows = res.to_rows()
    assert rows[ok[0]]["robust_force_closure"] == p[0] and rows[ok[0]]["margin"] is None


@pytest.mark.parametrize("kw, needle", [
    ({"robust_samples": 0}, "robust_samples"), ({"robust_samples": 2.5}, "robust_samples"),
    ({"robust_samples": "8"}, "robust_samples"), ({"seed": -1}, "seed"), ({"sigma_position": -0.001}, "sigma_position"),
    ({"sigma_mu": float("nan")}, "sigma_mu"), ({"position_correlation": 1.5}, "position_correlation"),
])
def test_bad_robust_arguments_name_the_field(box, kw, needle):
    with pytest.raises(GraspInputError, match=f"^{needle}: "):
        go.evaluate_poses(box, _pose(TOP_DOWN, [0.0, 0.0, 0.04]), scores=("robust_contacts",), **kw)


# ------------------------------------------------------------------------------------------ CLI

def test_evaluate_poses_command(tmp_path, box, capsys):
    from graspopt.cli import main

    mesh = tmp_path / "box.obj"
    box.mesh.export(mesh)
    T = np.stack([_pose(TOP_DOWN, [0.0, 0.0, 0.04]), _pose(TOP_DOWN, [0.0, 0.0, 0.1]),
                  _pose(TOP_DOWN, [0.0, 0.0, 0.0])])
    np.save(tmp_path / "p.npy", T)
    (tmp_path / "p.json").write_text(json.dumps({"poses": T.tolist()}))
    (tmp_path / "p.csv").write_text("\n".join(",".join(str(float(v)) for v in t.ravel()) for t in T))
    hand = cv.to_franka(T)
    np.save(tmp_path / "hand.npy", hand.reshape(-1, 16))
    R, t = cv.to_graspnet(T, 0.02)
    gg = np.concatenate([np.tile([1.0, 0.08, 0.02, 0.02], (3, 1)), R.reshape(3, 9), t, np.zeros((3, 1))], axis=1)
    np.save(tmp_path / "gg.npy", gg)
    for name, conv in (("p.npy", "graspopt"), ("p.json", "graspopt"), ("p.csv", "graspopt"),
                       ("hand.npy", "franka"), ("gg.npy", "graspnet")):
        out = tmp_path / f"{name}.csv"
        assert main(["evaluate-poses", str(mesh), str(tmp_path / name), "--convention", conv, "--mu", "0.5",
                     "--out", str(out)]) == 0
        with open(out, newline="") as fh:
            rows = list(csv.DictReader(fh))
        assert [r["status"] for r in rows] == ["ok", "no_contact", "collision"], name
        assert float(rows[0]["width"]) == pytest.approx(0.05, abs=1e-9) and rows[0]["force_closure"] == "True"
    assert "3 poses" in capsys.readouterr().out
    out = tmp_path / "robust.csv"
    assert main(["evaluate-poses", str(mesh), str(tmp_path / "p.npy"), "--scores", "force_closure,robust_contacts",
                 "--robust-samples", "8", "--seed", "3", "--out", str(out)]) == 0
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    api = go.evaluate_poses(box, T, scores=("robust_contacts",), robust_samples=8, seed=3)
    assert float(rows[0]["robust_force_closure"]) == api.robust_force_closure[0] and rows[1]["robust_force_closure"] == ""
    assert "mean robust force closure" in capsys.readouterr().out
    assert main(["evaluate-poses", str(mesh), str(tmp_path / "p.npy"), "--scores", "robust_contacts",
                 "--robust-samples", "0", "--out", str(out)]) == 2
    assert "robust_samples" in capsys.readouterr().err
    assert main(["evaluate-poses", str(mesh), str(tmp_path / "p.txt"), "--out", str(tmp_path / "o.csv")]) == 2
    assert "POSES" in capsys.readouterr().err


@needs("numba")
def test_batch_path_is_used_with_numba(cracker, planner_poses, monkeypatch):
    import graspopt.poses.evaluate as ev

    a = go.evaluate_poses(cracker, planner_poses[:20], mu=0.3)
    monkeypatch.setattr(ev, "available", lambda m: False)            # the single-grasp path
    b = go.evaluate_poses(cracker, planner_poses[:20], mu=0.3)
    np.testing.assert_array_equal(a.force_closure, b.force_closure)
    ok = a.status == "ok"
    np.testing.assert_allclose(a.margin[ok], b.margin[ok], atol=1e-5)


def test_batch_arrays_of_every_ray(box):
    b = go.close_jaws_batch(box, np.stack([_pose(TOP_DOWN, [0.0, 0.0, 0.048]), _pose(TOP_DOWN, [0.0, 0.0, 0.1])]))
    assert b.hit_points.shape == (2, 2, 25, 3) and b.hit_normals.shape == (2, 2, 25, 3)
    hit = np.isfinite(b.hit_travel)
    assert hit[0].sum() == 30 and not hit[1].any() and (b.hit_faces[~hit] == -1).all()
    np.testing.assert_allclose(np.abs(b.hit_points[0][hit[0]][:, 0]), 0.025, atol=1e-12)
    np.testing.assert_allclose(b.hit_travel[0][hit[0]], 0.0425 - 0.025, atol=1e-12)
    np.testing.assert_allclose(np.abs(b.hit_normals[0][hit[0]][:, 0]), 1.0, atol=1e-12)
    np.testing.assert_array_equal(b.patch_mask[0], hit[0])


def test_closing_from_four_threads_matches_serial(cracker, planner_poses):
    from concurrent.futures import ThreadPoolExecutor

    chunks = [planner_poses[i::4] for i in range(4)]
    serial = [go.evaluate_poses(cracker, c, mu=0.4) for c in chunks]
    with ThreadPoolExecutor(4) as ex:
        threaded = list(ex.map(lambda c: go.evaluate_poses(cracker, c, mu=0.4), chunks * 2))
    for s, t in zip(serial * 2, threaded):
        np.testing.assert_array_equal(s.status, t.status)
        np.testing.assert_array_equal(s.closure.points, t.closure.points)
        np.testing.assert_array_equal(s.force_closure, t.force_closure)


def test_float32_poses_are_accepted_as_their_nearest_rotation(box):
    T = _pose(TOP_DOWN, [0.0, 0.0, 0.04])
    from scipy.spatial.transform import Rotation

    T[:3, :3] = Rotation.from_rotvec([0.0, 0.0, 0.3]).as_matrix() @ TOP_DOWN
    c64 = go.close_jaws(box, T)
    c32 = go.close_jaws(box, T.astype(np.float32))
    assert c32.status == c64.status == "ok"
    np.testing.assert_allclose(c32.width, c64.width, atol=1e-6)
    R = c32.pose[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
