"""Multi-finger synthesis: fingertips stay off sharp edges, degenerate objects give a reason, not an error.

The sharp edges are found here independently of graspopt (trimesh's face adjacency, segment distances in
numpy); every returned grasp is re-checked with fresh programs.
"""

import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt.mesh import primitive

MESHES = Path(__file__).resolve().parents[1] / "problems" / "meshes"


def _edge_distance(mesh, points, angle=np.deg2rad(30.0)):
    """Distance of each point from the nearest edge whose faces' normals differ by more than ``angle``."""
    sharp = mesh.face_adjacency_angles > angle
    seg = mesh.vertices[mesh.face_adjacency_edges[sharp]]
    a, ab = seg[:, 0], seg[:, 1] - seg[:, 0]
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * ab[None]).sum(axis=2) / (ab * ab).sum(axis=1)[None], 0.0, 1.0)
    return np.linalg.norm(rel - t[..., None] * ab[None], axis=2).min(axis=1)


@pytest.mark.parametrize("name", ["box", "domino"])
@pytest.mark.parametrize("m", [3, 4])
def test_fingertips_stay_off_sharp_edges(name, m):
    """Box-like meshes: no fingertip within the default clearance (2% of the size) of an edge of 90 deg,
    every normal is the normal of the face under the fingertip, and the grasps are still force closure
    with a margin close to the best one found."""
    obj = primitive("box", extents=(0.06, 0.04, 0.03)) if name == "box" else go.ObjectMesh.load(
        MESHES / "pb_domino.obj")
    clearance = 0.02 * obj.size
    margins = []
    for seed in range(3):
        res = go.synthesize_multifinger(obj, m, mu=0.5, seed=seed)
        assert len(res) == 5
        for g in res:
            assert _edge_distance(obj.mesh, g.points).min() >= clearance * (1 - 1e-9)
            _, _, tri = trimesh.proximity.closest_point(obj.mesh, g.points)
            assert np.allclose(obj.mesh.face_normals[tri], g.normals, atol=1e-9)
            fresh = go.force_closure(g.grasp)
            assert fresh.is_force_closure and fresh.margin == pytest.approx(g.scores["margin"], abs=1e-6)
            margins.append(fresh.margin)
    assert min(margins) >= 0.7 * max(margins)
    assert res.parameters["edge_clearance"] == pytest.approx(clearance)


def test_edge_clearance_zero_allows_edges():
    """edge_clearance=0 turns the rule off: the pool keeps every surface sample."""
    obj = primitive("box", extents=(0.06, 0.04, 0.03))
    on = go.synthesize_multifinger(obj, 3, seed=0, n_starts=4, n_iters=2)
    off = go.synthesize_multifinger(obj, 3, seed=0, n_starts=4, n_iters=2, edge_clearance=0.0)
    assert on.stats["rejected"]["edge"] > 0 and off.stats["rejected"]["edge"] == 0


def test_bad_edge_arguments():
    obj = primitive("box")
    with pytest.raises(go.GraspInputError, match="edge_clearance"):
        go.synthesize_multifinger(obj, 3, edge_clearance=-1.0)
    with pytest.raises(go.GraspInputError, match="sharp_angle"):
        go.synthesize_multifinger(obj, 3, sharp_angle=0.0)


@pytest.mark.parametrize("seed", [1, 2])
def test_thin_tetrahedron_gives_a_result_not_a_solver_error(seed):
    """A tetrahedron 5 cm wide and 1e-8 m thin: its programs are too ill-conditioned to verify, which
    the search and the re-scoring report (dropped sets, a reason) instead of raising SolverError."""
    V = np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0.05 / 3, 0.05 / 3, 1e-8]])
    F = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        obj = go.ObjectMesh.from_trimesh(trimesh.Trimesh(V, F, process=False))
        res = go.synthesize_multifinger(obj, 3, mu=0.5, n_starts=4, n_iters=4, seed=seed)
    assert len(res) < 5 and res.reason
    for g in res:
        assert np.isfinite(g.scores["margin"]) and np.isfinite(g.scores["mu_star"])


@pytest.mark.parametrize("model", ["point", "soft"])
def test_batched_sampling_scores_like_one_program_per_set(monkeypatch, model):
    """The sampling phase through graspopt.batch gives the same fingertip sets, in the same order, with
    margins equal to 1e-6, as one margin program per set (numba hidden from the synthesis module)."""
    pytest.importorskip("numba")
    from graspopt.synthesis import multifinger

    obj = primitive("box", extents=(0.06, 0.04, 0.03))
    kw = dict(mu=0.5, model=model, top_k=5, seed=3, local_search=False, n_candidates=300)
    if model == "soft":
        kw["torsion"] = 0.005
    batched = go.synthesize_multifinger(obj, 3, **kw)
    monkeypatch.setattr(multifinger, "available", lambda name: False)
    looped = go.synthesize_multifinger(obj, 3, **kw)
    assert len(batched) == len(looped) > 0
    for a, b in zip(batched, looped):
        assert np.allclose(a.points, b.points) and a.scores["margin"] == pytest.approx(b.scores["margin"], abs=1e-6)
    assert batched.stats["evaluations"] == looped.stats["evaluations"]


def _settings(obj, model="point", torsion=None, mu=0.5):
    from graspopt.synthesis import multifinger

    return multifinger._settings(obj, 3, mu, model, torsion, "margin", 5, 24, 25, None, None, None, None, None,
                                 np.deg2rad(30.0), 0, True)


def _smooth(s, P, N, grad, rng):
    """Whether the margin of the set is differentiable there, as far as forward and backward differences
    along two random tangential directions agree (to 1% of the gradient's scale)."""
    from graspopt.synthesis import _batch_search

    h = _batch_search.FD_STEP * s.size
    for _ in range(2):
        d = rng.normal(size=P.shape)
        d -= (d * N).sum(axis=1, keepdims=True) * N
        d *= h / np.linalg.norm(d, axis=1).max()
        v = _batch_search.batch_margins(s, np.stack([P, P + d, P - d]), np.stack([N, N, N]))
        if abs((v[1] - v[0]) - (v[0] - v[2])) > 0.01 * np.abs(grad).max() * h:
            return False
    return True


@pytest.mark.parametrize("model", ["point", "soft"])
def test_batch_gradients_equal_the_dual_gradients(model):
    """The local search's batched gradients against margin_gradient (conic duals, one program per set)
    where the margin is differentiable: the three-shift gradient f_i x w of the force-closure sets equals
    the full gradient, the 2m tangential differences its tangent-plane projection, both to 2% of the
    largest component; the margins equal the single-grasp ones to 1e-6."""
    pytest.importorskip("numba")
    from graspopt.analysis.sensitivity import margin_gradient
    from graspopt.synthesis import _batch_search

    obj = go.ObjectMesh.load(MESHES / "pb_domino.obj")
    torsion = 0.005 if model == "soft" else None
    res = go.synthesize_multifinger(obj, 3, mu=0.4, model=model, torsion=torsion, top_k=8, seed=1,
                                    local_search=False, n_candidates=400)
    P, N = np.stack([g.points for g in res]), np.stack([g.normals for g in res])
    s = _settings(obj, model, torsion, mu=0.4)
    v, shifted, rows = _batch_search.margins_and_gradients(s, P, N, np.zeros(len(P), dtype=bool))
    tangential = _batch_search.tangent_gradients(s, P, N)
    assert rows == 4 * len(P)
    rng, checked = np.random.default_rng(0), 0
    for k, g in enumerate(res):
        exact = margin_gradient(g.grasp)
        assert exact.is_force_closure and v[k] == pytest.approx(exact.margin, abs=1e-6)
        if not _smooth(s, P[k], N[k], exact.gradient, rng):
            continue
        checked += 1
        scale = np.abs(exact.gradient).max()
        assert np.abs(shifted[k] - exact.gradient).max() <= 0.02 * scale
        tangent = exact.gradient - (exact.gradient * N[k]).sum(axis=1, keepdims=True) * N[k]
        assert np.abs(tangential[k] - tangent).max() <= 0.02 * scale
        assert np.abs((tangential[k] * N[k]).sum(axis=1)).max() <= 1e-9 * scale
    assert checked >= 4


def test_batch_gradients_of_sets_that_are_not_force_closure():
    """Without witness forces (no force closure) the turns give no gradient; the tangential
    differences still give margin_gradient's, here for a set of negative margin."""
    pytest.importorskip("numba")
    from graspopt.analysis.sensitivity import margin_gradient
    from graspopt.synthesis import _batch_search

    obj = primitive("box", extents=(0.06, 0.04, 0.03))
    P = np.array([[[0.03, 0.0, 0.0], [-0.03, 0.012, 0.0], [0.0, 0.02, 0.005]]])
    N = np.array([[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    s = _settings(obj, mu=0.1)
    exact = margin_gradient(go.Grasp.from_arrays(P[0], N[0], mu=0.1))
    assert not exact.is_force_closure and exact.margin < -1e-3
    v, turned, _ = _batch_search.margins_and_gradients(s, P, N, np.zeros(1, dtype=bool))
    assert v[0] == pytest.approx(exact.margin, abs=1e-6) and turned[0] is None
    tangential = _batch_search.tangent_gradients(s, P, N)[0]
    tangent = exact.gradient - (exact.gradient * N[0]).sum(axis=1, keepdims=True) * N[0]
    assert np.abs(tangential - tangent).max() <= 0.02 * np.abs(exact.gradient).max()


def test_batched_local_search_gives_certified_grasps_as_good_as_the_loop(monkeypatch):
    """The local search through graspopt.batch (every iteration one call): its grasps re-scored by the
    single-grasp path, better than the sampled starts, and on average as good as the local search with
    one program per move (numba hidden) to 0.02 in margin."""
    pytest.importorskip("numba")
    from graspopt.synthesis import multifinger

    obj = go.ObjectMesh.load(MESHES / "pb_domino.obj")
    kw = dict(mu=0.5, top_k=3, n_starts=12, n_iters=15)
    batched, looped, sampled = [], [], []
    for seed in range(3):
        r = go.synthesize_multifinger(obj, 3, seed=seed, **kw)
        assert r.stats["batch_rows"] > 4 * kw["n_starts"] * kw["n_iters"] // 2
        for g in r:
            fresh = go.force_closure(g.grasp)
            assert fresh.is_force_closure and fresh.margin == pytest.approx(g.scores["margin"], abs=1e-9)
        batched.append(r[0].scores["margin"])
        sampled.append(go.synthesize_multifinger(obj, 3, seed=seed, local_search=False, **kw)[0].scores["margin"])
    with monkeypatch.context() as mp:
        mp.setattr(multifinger, "available", lambda name: False)
        for seed in range(3):
            r = go.synthesize_multifinger(obj, 3, seed=seed, **kw)
            assert r.stats["batch_rows"] == 0
            looped.append(r[0].scores["margin"])
    assert np.mean(batched) > np.mean(sampled)
    assert np.mean(batched) >= np.mean(looped) - 0.02


def test_local_search_falls_back_to_one_program_per_move(monkeypatch):
    """A batch that refuses the local search's sets (as it would a whole batch of bad input) leaves
    each move to one exact program: the same sampled starts, a full search, certified grasps."""
    pytest.importorskip("numba")
    from graspopt.synthesis import multifinger

    obj = primitive("box", extents=(0.06, 0.04, 0.03))
    kw = dict(mu=0.5, top_k=3, n_starts=6, n_iters=6, seed=0)
    monkeypatch.setattr(multifinger, "margins_and_gradients", lambda *args: None)
    r = go.synthesize_multifinger(obj, 3, **kw)
    assert r.stats["batch_rows"] == r.stats["sampled"]        # only the sampling went through the batch
    assert r.stats["evaluations"] > r.stats["sampled"] + kw["n_starts"]
    assert len(r) == 3 and all(go.force_closure(g.grasp).margin == pytest.approx(g.scores["margin"], abs=1e-9)
                               for g in r)
