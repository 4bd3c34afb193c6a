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
