"""Robust quality (graspopt.quality.robust): closed forms, invariances, determinism and input errors.

Conventions: outward normals, pushing forces, SI units; the gravity wrench acts at each sample's
centre of mass (torques about it), gravity -z unless moved with the object.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt._optional import available
from graspopt.errors import GraspInputError
from graspopt.mesh import ObjectMesh, primitive
from graspopt.quality import robust_contacts, robust_quality
from graspopt.quality.robust import STANDARD_GRAVITY, wilson_interval

from needs import needs

BATCH = needs("numba")
BOX = (0.06, 0.04, 0.1)                 # metres; volume 2.4e-4 m^3, 0.24 kg at 1000 kg/m^3
PINCH = (np.array([[-0.03, 0.0, 0.0], [0.03, 0.0, 0.0]]), np.array([[-1.0, 0, 0], [1.0, 0, 0]]))
EXACT = dict(sigma_position=0.0, sigma_mu=0.0, sigma_com=0.0)
TORSION = 0.003


@pytest.fixture(scope="module")
def box():
    return primitive("box", extents=BOX)


@pytest.fixture(scope="module")
def sphere():
    return primitive("sphere", radius=0.04)


def _samples(S, points, normals):
    return np.broadcast_to(points, (S,) + points.shape).copy(), np.broadcast_to(normals, (S,) + normals.shape).copy()


def _rotation(seed):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


# =========================================================================== zero sigmas: the deterministic verdict
@pytest.mark.parametrize("model,points,normals", [
    ("soft", *PINCH),                                                      # force closure (torsion)
    ("point", *PINCH),                                                     # two point contacts: never
    ("soft", np.array([[-0.03, 0.0, 0.01], [0.0, 0.02, 0.0]]), np.array([[-1.0, 0, 0], [0, 1.0, 0]])),
])
def test_zero_sigmas_give_the_deterministic_verdict_and_margin(box, model, points, normals):
    r = robust_contacts(box, points, normals, 0.5, model=model, torsion=TORSION, samples=7, **EXACT)
    g = go.Grasp.from_arrays(points, normals, mu=0.5, model=model, torsion=TORSION if model == "soft" else 0.0)
    ref = go.force_closure(g)
    assert r.p_force_closure == float(ref.is_force_closure)
    assert r.samples == r.valid == 7
    np.testing.assert_allclose(r.margins, ref.margin, rtol=0, atol=1e-6)
    assert r.mean_margin == pytest.approx(max(ref.margin, 0.0) if ref.is_force_closure else 0.0, abs=1e-6)
    assert all(v == pytest.approx(r.mean_margin, abs=1e-6) for _, v in r.margin_quantiles)


def test_the_single_grasp_path_gives_the_batched_numbers(sphere):
    kw = dict(torsion=TORSION, sigma_position=0.008, max_force=3.0, samples=40, seed=3)
    a = robust_contacts(sphere, *_sphere_pinch(), 0.3, use_batch=None, **kw)
    b = robust_contacts(sphere, *_sphere_pinch(), 0.3, use_batch=False, **kw)
    assert b.single_grasp == 40 and b.weight.least_total == 0
    np.testing.assert_array_equal(a.force_closure, b.force_closure)
    np.testing.assert_allclose(a.margins, b.margins, atol=1e-6)
    np.testing.assert_array_equal(a.holds, b.holds)


def _sphere_pinch(r=0.04):
    return np.array([[-r, 0.0, 0.0], [r, 0.0, 0.0]]), np.array([[-1.0, 0, 0], [1.0, 0, 0]])


# =========================================================================== closed-form weight cases
@pytest.mark.parametrize("model", ["point", "soft"])
@pytest.mark.parametrize("use_batch", [None, False])
def test_two_contacts_hold_a_box_by_friction_iff_2_mu_f_exceeds_its_weight(box, model, use_batch):
    mu, S = 0.4, 5
    weight = 1000.0 * 2.4e-4 * STANDARD_GRAVITY
    threshold = weight / (2 * mu)
    for factor, held in ((1.01, True), (0.99, False)):
        r = robust_contacts(box, *PINCH, mu, model=model, torsion=TORSION, max_force=factor * threshold, samples=S,
                            use_batch=use_batch, **EXACT)
        assert r.p_hold == float(held), factor
        assert r.p_hold_interval[0] <= r.p_hold <= r.p_hold_interval[1]
        w = r.weight
        if not held:
            assert w.dual_bound == S             # the lift bound certifies every failure
        elif use_batch is None and available("numba"):
            assert w.least_total == S            # the least-total witness respects the limit
        else:
            assert w.single_held == S


def test_an_offset_centre_of_mass_needs_torsion(box):
    """COM at y = d beside the contact line: the weight twists the object about the line; point contacts
    cannot resist that at all, soft ones with torsion gamma need f_n >= (M g / 2) sqrt(1/mu^2 + d^2/gamma^2)."""
    mu, d, S, M = 0.5, 0.004, 4, 0.3
    P, N = _samples(S, *PINCH)
    com = np.array([0.0, d, 0.0])
    need = 0.5 * M * STANDARD_GRAVITY * np.sqrt(1 / mu ** 2 + (d / TORSION) ** 2)
    for factor, held in ((1.01, True), (0.99, False)):
        for use_batch in (None, False):
            r = robust_quality(P, N, mu, com=com, mass=M, torsion=TORSION, max_force=factor * need,
                               use_batch=use_batch)
            assert r.p_hold == float(held), factor
            if not held:   # the lift-and-twist wrench certifies the failures without a solver
                assert r.weight.dual_bound == S
        point = robust_quality(P, N, mu, com=com, mass=M, model="point", max_force=100 * need)
        assert point.p_hold == 0.0 and point.weight.dual_bound + point.weight.no_forces == S   # no solver doubt
    # about the mesh origin instead of the centre of mass the same grasp would seem to hold with less
    centred = robust_quality(P, N, mu, com=np.zeros(3), mass=M, torsion=TORSION, max_force=0.99 * need)
    assert centred.p_hold == 1.0


# =========================================================================== statistics and invariances
def test_probability_is_monotone_in_mu_on_a_fixed_seed(sphere):
    p = [robust_contacts(sphere, *_sphere_pinch(), mu, torsion=TORSION, sigma_position=0.008, sigma_mu=0.05,
                         samples=64, seed=11).p_force_closure for mu in (0.05, 0.1, 0.15, 0.2, 0.3, 0.6)]
    assert all(a <= b for a, b in zip(p, p[1:])), p
    assert p[0] < 0.5 < p[-1], p


def test_same_seed_same_numbers_other_seed_other_numbers(sphere):
    kw = dict(torsion=TORSION, sigma_position=0.008, sigma_com=0.003, sigma_mass=0.2, max_force=2.0, samples=30)
    a = robust_contacts(sphere, *_sphere_pinch(), 0.2, seed=5, **kw)
    b = robust_contacts(sphere, *_sphere_pinch(), 0.2, seed=5, **kw)
    c = robust_contacts(sphere, *_sphere_pinch(), 0.2, seed=6, **kw)
    np.testing.assert_array_equal(a.margins, b.margins)
    np.testing.assert_array_equal(a.holds, b.holds)
    assert a.seed == 5 and a.p_force_closure == b.p_force_closure and a.p_hold == b.p_hold
    assert not np.array_equal(a.margins, c.margins)


def test_the_core_does_not_depend_on_contact_order(sphere):
    r0 = robust_contacts(sphere, *_sphere_pinch(), 0.2, torsion=TORSION, sigma_position=0.008, samples=30, seed=2)
    rng = np.random.default_rng(0)
    P = np.stack([np.array([[-0.04, 0, 0], [0.04, 0, 0]]) + 0.004 * rng.normal(size=(2, 3)) for _ in range(30)])
    N = P / np.linalg.norm(P, axis=2, keepdims=True)
    com = 0.003 * rng.normal(size=(30, 3))
    mu = 0.2 + 0.05 * rng.normal(size=30)
    kw = dict(com=com, mass=0.5, torsion=TORSION, max_force=8.0)
    a = robust_quality(P, N, mu, **kw)
    b = robust_quality(P[:, ::-1], N[:, ::-1], mu, **kw)
    assert 0 < a.p_force_closure < 1 and 0 < a.p_hold < 1 and 0 < r0.p_force_closure
    np.testing.assert_array_equal(a.force_closure, b.force_closure)
    np.testing.assert_allclose(a.margins, b.margins, atol=1e-6)
    np.testing.assert_array_equal(a.holds, b.holds)


def test_contact_order_gives_the_same_distribution(sphere):
    kw = dict(torsion=TORSION, sigma_position=0.008, samples=300, seed=4)
    P, N = _sphere_pinch()
    a = robust_contacts(sphere, P, N, 0.2, **kw)
    b = robust_contacts(sphere, P[::-1], N[::-1], 0.2, **kw)
    assert 0.1 < a.p_force_closure < 0.9
    assert abs(a.p_force_closure - b.p_force_closure) <= 4 * np.hypot(a.p_force_closure_se, b.p_force_closure_se)


def test_a_rigid_motion_of_mesh_contacts_and_gravity_gives_the_same_numbers():
    R, t = _rotation(7), np.array([0.3, -0.2, 0.5])
    base = trimesh.creation.box(extents=BOX)
    moved = base.copy()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    moved.apply_transform(T)
    P, N = np.array([[-0.03, 0.004, 0.01], [0.03, -0.003, 0.012]]), np.array([[-1.0, 0, 0], [1.0, 0, 0]])
    kw = dict(torsion=TORSION, sigma_position=0.004, sigma_com=0.01, sigma_mu=0.1, max_force=4.0, samples=40, seed=1)
    a = robust_contacts(ObjectMesh.from_trimesh(base), P, N, 0.3, **kw)
    b = robust_contacts(ObjectMesh.from_trimesh(moved), P @ R.T + t, N @ R.T, 0.3, gravity=R @ [0, 0, -1.0], **kw)
    assert 0 < a.p_hold < 1
    np.testing.assert_array_equal(a.force_closure, b.force_closure)
    np.testing.assert_allclose(a.margins, b.margins, atol=1e-6)
    np.testing.assert_array_equal(a.holds, b.holds)


def test_invalid_samples_are_failures_not_missing():
    S = 8
    P, N = _samples(S, *PINCH)
    valid = np.arange(S) % 4 != 0
    P[~valid] = np.nan                     # no contacts there (a gripper closing on air)
    r = robust_quality(P, N, 0.5, valid=valid, com=np.zeros(3), mass=0.1, torsion=TORSION, max_force=10.0)
    assert r.p_force_closure == 0.75 and r.p_hold == 0.75 and r.valid == 6
    assert np.all(np.isneginf(r.margins[~valid])) and not r.holds[~valid].any()
    assert r.weight.invalid == 2
    assert r.mean_margin == pytest.approx(0.75 * r.margins[valid].mean())


def test_coincident_contacts_make_a_sample_a_failure():
    P, N = _samples(3, *PINCH)
    P[1, 1] = P[1, 0]
    N[1, 1] = N[1, 0]
    r = robust_quality(P, N, 0.5, torsion=TORSION)
    assert r.degenerate == 1 and r.valid == 2 and r.p_force_closure == pytest.approx(2 / 3)


def test_wilson_interval_closed_form():
    lo, hi = wilson_interval(0, 100)
    assert lo == pytest.approx(0.0, abs=1e-15) and hi == pytest.approx(3.8415 / 103.8415, rel=1e-4)  # z^2/(n+z^2)
    lo, hi = wilson_interval(50, 100)
    z = 1.959963984540054
    assert (lo + hi) / 2 == pytest.approx(0.5) and hi - lo == pytest.approx(
        2 * z * np.sqrt(0.25 / 100 + z * z / 40000) / (1 + z * z / 100), rel=1e-12)


# =========================================================================== bad input
@pytest.mark.parametrize("kwargs,field", [
    (dict(sigma_position=-0.001), "sigma_position"), (dict(sigma_mu=float("nan")), "sigma_mu"),
    (dict(sigma_com=-1.0), "sigma_com"), (dict(sigma_mass=float("inf")), "sigma_mass"),
    (dict(samples=0), "samples"), (dict(samples=2.5), "samples"), (dict(seed=-1), "seed"),
    (dict(max_force=-3.0), "max_force"), (dict(max_force=0.0), "max_force"), (dict(density=-1.0), "density"),
    (dict(gravity=(0, 0, 0)), "gravity"), (dict(gravity=(0, 0)), "gravity"), (dict(quantiles=(0.05, 1.0)), "quantiles"),
    (dict(torsion=None), "torsion"), (dict(torsion=(0.01, 0.01, 0.01)), "torsion"),
    (dict(mass=-0.2, max_force=1.0), "mass"),
    (dict(mu=-0.1), "mu"), (dict(model="sticky"), "model"),
])
def test_bad_arguments_name_the_field(box, kwargs, field):
    args = dict(mu=0.5, torsion=TORSION, samples=4)
    args.update(kwargs)
    with pytest.raises(GraspInputError, match=field):
        robust_contacts(box, *PINCH, **args)


def test_bad_contacts_name_the_field(box):
    P, N = PINCH
    with pytest.raises(GraspInputError, match=r"points\[1\]"):
        robust_contacts(box, [[-0.03, 0, 0], [np.nan, 0, 0]], N, torsion=TORSION)
    with pytest.raises(GraspInputError, match="normals"):
        robust_contacts(box, P, N[:1], torsion=TORSION)
    with pytest.raises(GraspInputError, match=r"points\[1\]: .* from the object's surface"):
        robust_contacts(box, [[-0.03, 0, 0], [0.3, 0, 0]], N, torsion=TORSION)
    with pytest.raises(GraspInputError, match=r"normals\[0\]: points into the object"):
        robust_contacts(box, P, -N, torsion=TORSION)


@pytest.mark.parametrize("change,field", [
    (lambda a: a.update(points=a["points"][:, :, :2]), "points"),
    (lambda a: a.update(normals=a["normals"][:2]), "normals"),
    (lambda a: a["points"].__setitem__((1, 0, 0), np.nan), r"points\[1, 0\]"),
    (lambda a: a["normals"].__setitem__((2, 1), 0.0), r"normals\[2, 1\]"),
    (lambda a: a.update(valid=np.ones(3)), "valid"), (lambda a: a.update(valid=np.ones(2, bool)), "valid"),
    (lambda a: a.update(mu=np.array([0.5, -0.5, 0.5])), r"mu\[1, 0\]"), (lambda a: a.update(mu=np.ones(5)), "mu"),
    (lambda a: a.update(com=np.zeros(2)), "com"), (lambda a: a.update(com=None), "com"),
    (lambda a: a.update(mass=np.array([1.0, 0.0, 1.0])), r"mass\[1\]"), (lambda a: a.update(torsion=0.0), "torsion"),
    (lambda a: a.update(tol=0.0), "tol"), (lambda a: a.update(gravity=(0, 0, np.nan)), "gravity"),
])
def test_bad_samples_name_the_field(change, field):
    P, N = _samples(3, *PINCH)
    args = dict(points=P, normals=N, mu=0.5, com=np.zeros(3), mass=1.0, torsion=TORSION, max_force=5.0)
    change(args)
    with pytest.raises(GraspInputError, match=field):
        robust_quality(args.pop("points"), args.pop("normals"), args.pop("mu"), **args)


# =========================================================================== rank_by="robust"
def test_batched_candidates_get_the_numbers_of_robust_contacts(box):
    """Every candidate's samples come from the same draws: its score is that of robust_contacts alone,
    whatever else is in the batch; and a pinch 1 mm from an edge is less robust than a centred one
    although their nominal margins are equal."""
    from graspopt.quality._robust_candidates import robust_force_closure_many

    centre = PINCH[0]
    edge = centre + [0.0, 0.019, 0.0]           # 1 mm from the y = 0.02 edge of the x faces
    pts, nrm = np.stack([edge, centre]), np.stack([PINCH[1], PINCH[1]])
    kw = dict(torsion=TORSION, sigma_position=0.003, position_correlation=0.5, samples=40, seed=9)
    p, mean = robust_force_closure_many(box, pts, nrm, 0.4, **kw)
    for k in range(2):
        one = robust_contacts(box, pts[k], nrm[k], 0.4, **kw)
        assert p[k] == one.p_force_closure and mean[k] == pytest.approx(one.mean_margin, abs=1e-12)
    margins = [go.force_closure(go.Grasp.from_arrays(q, nrm[0], mu=0.4, model="soft", torsion=TORSION)).margin
               for q in pts]
    assert margins[0] == pytest.approx(margins[1], abs=1e-9)
    assert p[0] < p[1] == 1.0


def test_a_shared_offset_keeps_a_thin_plate_pinch_force_closure():
    """Pinching a 6 mm plate across its faces: contacts slid independently tilt the contact line (often
    outside the friction cones); slid by one common offset they stay opposite each other."""
    plate = primitive("box", extents=(0.05, 0.12, 0.006))
    P, N = np.array([[0.0, 0.0, -0.003], [0.0, 0.0, 0.003]]), np.array([[0, 0, -1.0], [0, 0, 1.0]])
    kw = dict(torsion=TORSION, sigma_position=0.002, sigma_mu=0.0, samples=60, seed=0)
    shared = robust_contacts(plate, P, N, 0.4, position_correlation=1.0, **kw)
    own = robust_contacts(plate, P, N, 0.4, position_correlation=0.0, **kw)
    assert shared.p_force_closure == 1.0 and own.p_force_closure < 0.8
    with pytest.raises(GraspInputError, match="position_correlation"):
        robust_contacts(plate, P, N, 0.4, position_correlation=1.5, **kw)


@needs("fcl")
def test_rank_by_robust_orders_by_the_probability_of_force_closure():
    obj = primitive("cylinder", radius=0.03, height=0.1)
    gripper = go.ParallelJawGripper()
    res = go.synthesize_antipodal(obj, gripper, mu=0.4, top_k=4, seed=2, n_samples=200, rank_by="robust",
                                  robust_samples=24)
    assert len(res) >= 2 and res.parameters["robust_samples"] == 24
    keys = [(g.scores["robust_force_closure"], g.scores["robust_margin"]) for g in res]
    assert keys == sorted(keys, reverse=True)
    for g in res:   # the score is robust_contacts' number for those contacts, seed and perturbations
        r = robust_contacts(obj, g.points, g.normals, 0.4, torsion=gripper.torsion(0.4), position_correlation=0.5,
                            samples=24, seed=2)
        assert g.scores["robust_force_closure"] == r.p_force_closure
        assert g.scores["robust_margin"] == pytest.approx(r.mean_margin, abs=1e-12)
    plain = go.synthesize_antipodal(obj, gripper, mu=0.4, top_k=2, seed=2, n_samples=200)
    assert "robust_force_closure" not in plain[0].scores and "robust_samples" not in plain.parameters
    with pytest.raises(GraspInputError, match="rank_by"):
        go.synthesize_antipodal(obj, gripper, rank_by="robustness")


@needs("fcl")
def test_cli_objective_robust_prints_the_probability(capsys, tmp_path):
    from graspopt.cli import main

    mesh = tmp_path / "cyl.stl"
    trimesh.creation.cylinder(radius=0.03, height=0.1, sections=48).export(mesh)
    assert main(["synthesize", str(mesh), "--objective", "robust", "--n-samples", "150", "--top-k", "2",
                 "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = next(k for k, line in enumerate(lines) if line.lstrip().startswith("rank"))
    assert lines[header].split()[5] == "P(fc)"     # rank, width [mm], margin, mu*, P(fc)
    p = [float(line.split()[4]) for line in lines[header + 1:] if line.split() and line.split()[0].isdigit()]
    assert len(p) >= 1 and all(0.0 <= v <= 1.0 for v in p) and p == sorted(p, reverse=True)
    assert go.LabelSettings(objective="robust").objective == "robust"


def test_the_local_surface_query_finds_the_closest_point():
    """Against brute force over every face of a scan: the same distances (trimesh's own query is
    sometimes farther), on the surface, with the face normal of a face at that distance."""
    from trimesh.triangles import closest_point

    from graspopt.quality._robust_sampling import near_surface, on_surface

    obj = go.ObjectMesh.load(Path(__file__).resolve().parents[1] / "graspopt" / "data" / "meshes" / "tm_fuze.obj")
    rng = np.random.default_rng(0)
    anchors, _, _ = obj.sample_surface(6, seed=1)
    moved = anchors[:, None] + 0.004 * rng.normal(size=(len(anchors), 15, 3))
    _, _, d0 = on_surface(obj, anchors)
    q, n = near_surface(obj, anchors, d0, moved)
    flat = moved.reshape(-1, 3)
    tri = obj.mesh.triangles
    F = len(tri)
    every = closest_point(np.tile(tri, (len(flat), 1, 1)), np.repeat(flat, F, axis=0)).reshape(len(flat), F, 3)
    d_all = np.sqrt(((every - flat[:, None]) ** 2).sum(axis=2))
    d_mine = np.sqrt(((q.reshape(-1, 3) - flat) ** 2).sum(axis=1))
    np.testing.assert_allclose(d_mine, d_all.min(axis=1), rtol=0, atol=1e-12)
    # the normal is that of a face at the closest distance
    near = d_all <= d_all.min(axis=1, keepdims=True) + 1e-12
    match = (np.abs(obj.face_normals[None] - n.reshape(-1, 1, 3)).max(axis=2) < 1e-12) & near
    assert match.any(axis=1).all()


def test_threads_get_the_numbers_of_one_thread(sphere):
    from concurrent.futures import ThreadPoolExecutor

    def run(seed):
        return robust_contacts(sphere, *_sphere_pinch(), 0.2, torsion=TORSION, sigma_position=0.008, max_force=2.0,
                               samples=30, seed=seed)

    ref = [run(s) for s in range(4)]
    with ThreadPoolExecutor(4) as ex:
        out = list(ex.map(run, [0, 1, 2, 3] * 10))   # rtree aborts the process on concurrent queries
    for k, r in enumerate(out):
        np.testing.assert_array_equal(r.margins, ref[k % 4].margins)
        np.testing.assert_array_equal(r.holds, ref[k % 4].holds)


def test_surface_queries_from_several_threads_do_not_crash_the_process():
    """rtree aborts (or segfaults) when two threads query one index at once; the robust metrics'
    surface queries are serialised.  Run in a child process, where a crash is a return code."""
    import subprocess
    import sys

    code = """
import numpy as np
from concurrent.futures import ThreadPoolExecutor
from graspopt.mesh import primitive
from graspopt.quality._robust_sampling import near_surface, on_surface
obj = primitive("sphere", radius=0.04)
anchors, _, _ = obj.sample_surface(4, seed=1)
moved = anchors[:, None] + 0.002 * np.random.default_rng(0).normal(size=(len(anchors), 10, 3))
_, _, d0 = on_surface(obj, anchors)
ref = near_surface(obj, anchors, d0, moved)[0]
def run(k):
    for _ in range(20):
        assert np.array_equal(near_surface(obj, anchors, d0, moved)[0], ref)
        on_surface(obj, moved[:2])
with ThreadPoolExecutor(4) as ex:
    list(ex.map(run, range(8)))
"""
    root = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, PYTHONPATH=str(root)))
    assert r.returncode == 0, r.stderr[-2000:]


@pytest.mark.parametrize("model", ["point", "soft"])
def test_the_dual_bound_only_rejects_what_distribute_forces_rejects(model):
    """Random three-contact grasps on a sphere with random centres of mass: every sample the dual bound
    proves unable to hold is infeasible for distribute_forces with the force limits too, and the bound
    settles a good share of the infeasible ones."""
    from graspopt.quality._robust_dual import cannot_hold

    rng = np.random.default_rng(1)
    S, F, M = 60, 4.0, 0.5
    n = rng.normal(size=(S, 3, 3))
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    P, mu = 0.04 * n, rng.uniform(0.2, 0.8, size=(S, 3))
    gamma = np.full((S, 3), TORSION if model == "soft" else 0.0)
    com = 0.01 * rng.normal(size=(S, 3))
    g = np.array([0.0, 0.0, -1.0])
    proven = cannot_hold(P, n, mu, gamma, com, g, np.full(S, M * STANDARD_GRAVITY), F)
    feasible = np.array([go.distribute_forces(
        go.Grasp.from_arrays(P[k], n[k], mu=mu[k], model=model, torsion=gamma[k], reference=com[k]),
        [0, 0, -M * STANDARD_GRAVITY, 0, 0, 0], max_normal_force=F).feasible for k in range(S)])
    assert not (proven & feasible).any()
    assert proven.sum() >= 0.5 * (~feasible).sum() > 0


def test_twist_search_bound_is_dual_need_along_the_axis():
    """The lift-and-twist search evaluates the dual bound through its expansion in beta (v . n linear, |v|^2
    quadratic): the same function as dual_need on the wrench (gravity, beta * axis), to rounding."""
    from graspopt.quality._robust_dual import _need_along, dual_need

    rng = np.random.default_rng(7)
    S, m = 50, 3
    r = 0.03 * rng.normal(size=(S, m, 3))
    n = rng.normal(size=(S, m, 3))
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    mu, gamma = rng.random((S, m)), 0.005 * rng.random((S, m))
    g = np.array([0.0, 0.6, -0.8])
    axis = rng.normal(size=(S, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    need = _need_along(r, n, mu, gamma, g, axis)
    for scale in (0.0, 1.0, 30.0, 2000.0):
        beta = scale * rng.normal(size=S)
        np.testing.assert_allclose(need(beta), dual_need(r, n, mu, gamma, g, beta[:, None] * axis),
                                   rtol=1e-9, atol=1e-12)
