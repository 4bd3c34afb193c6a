"""robust_pose and close_jaws_batch give bit for bit the outputs stored in tests/data/robust_pose_reference.npz.

The file holds the per-sample verdicts, margins and weight decisions of ``robust_pose`` (``max_force=20``,
100 samples) on the three best antipodal poses of two meshes, two seeds and two pose spreads (the default
sigmas and three times them: a third to a half of the samples collide), and ``close_jaws_batch`` on 200
widely perturbed poses of each mesh, all computed by the implementation before its collision test and
sample handling were reorganised for speed.  Every number must stay exactly the same.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspopt as go
from graspopt.poses import _boxhit, _rays
from graspopt.quality.robust_pose import pose_samples
from needs import FCL, needs

pytestmark = FCL
ROOT = Path(__file__).resolve().parents[1]
NUMBA = needs("numba")   # the stored verdicts and margins are the batched ones
MESHES = ("tm_fuze", "ycb_003_cracker_box")
CLOSING_FIELDS = ("status", "width", "jaw_positions", "points", "normals", "patch_radius", "patch_mask")


@pytest.fixture(scope="module")
def reference():
    with np.load(ROOT / "tests" / "data" / "robust_pose_reference.npz") as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def meshes():
    return {name: go.ObjectMesh.load(ROOT / "problems" / "meshes" / f"{name}.obj") for name in MESHES}


def _cases():
    return [(name, c, seed, spread) for name in MESHES for c in range(3) for seed in (0, 7) for spread in (1, 3)]


@NUMBA
@pytest.mark.parametrize("name, cand, seed, spread", _cases())
def test_robust_pose_matches_the_stored_outputs(reference, meshes, name, cand, seed, spread):
    key = f"{name}/{cand}/{seed}/{spread}"
    r = go.quality.robust_pose(meshes[name], reference[key + "/pose"], None, 0.5, max_force=20.0, samples=100,
                               seed=seed, sigma_translation=0.002 * spread, sigma_rotation=0.035 * spread)
    np.testing.assert_array_equal(r.force_closure, reference[key + "/force_closure"])
    # margins to rounding: the compiled kernels' last bit may differ between a fresh compile and numba's
    # on-disk cache (fastmath), which is not a difference of the method
    np.testing.assert_allclose(r.margins, reference[key + "/margins"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r.holds, reference[key + "/holds"])
    summary = reference[key + "/summary"]
    np.testing.assert_array_equal([r.p_force_closure, r.p_hold, r.valid, r.degenerate], summary[[0, 1, 3, 4]])
    np.testing.assert_allclose(r.mean_margin, summary[2], rtol=0, atol=1e-12)
    w = r.weight
    np.testing.assert_array_equal([w.invalid, w.dual_bound, w.no_forces, w.least_total, w.single_held,
                                   w.single_failed], reference[key + "/weight"])


@pytest.mark.parametrize("name", MESHES)
@pytest.mark.parametrize("compiled", [True, False])
def test_closing_matches_the_stored_outputs(reference, meshes, name, compiled, monkeypatch):
    """Both paths of the ray distances and of the collision test (numba's passes, numpy's) give the stored
    closures."""
    if compiled:
        pytest.importorskip("numba")
    else:
        monkeypatch.setattr(_boxhit, "available", lambda module: False)
        monkeypatch.setattr(_rays, "available", lambda module: False)
    T = pose_samples(reference[f"{name}/0/0/1/pose"], 0.006, 0.1, 200, np.random.default_rng(3))
    b = go.close_jaws_batch(meshes[name], T)
    for field in CLOSING_FIELDS:
        np.testing.assert_array_equal(np.asarray(getattr(b, field)), reference[f"closing/{name}/{field}"],
                                      err_msg=field)
    assert 0 < (b.status == "collision").sum() < len(T)


@NUMBA
def test_golden_search_of_numba_and_numpy_agree_bit_for_bit(monkeypatch):
    """The lift-and-twist search (_robust_dual) gives the same twists both ways, on two-contact samples
    spread over a grasp's scales (some beside the centre of mass, some not)."""
    from graspopt.quality import _robust_dual

    rng = np.random.default_rng(11)
    S = 400
    points = rng.normal(scale=0.03, size=(S, 2, 3))
    normals = rng.normal(size=(S, 2, 3))
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    mu, gamma = rng.uniform(0, 1, (S, 2)), rng.uniform(0, 0.005, (S, 2))
    com, gravity = rng.normal(scale=0.01, size=(S, 3)), np.array([0.0, 0.0, -1.0])
    r = points - com[:, None, :]
    axis = np.cross(com - points.mean(axis=1), gravity)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    size = np.abs(r).max(axis=(1, 2))
    parts = _robust_dual._along(r, normals, axis, gravity)
    lo, hi = -_robust_dual.BETA_SPAN / size, _robust_dual.BETA_SPAN / size
    compiled = _robust_dual._golden(parts, mu, gamma, gravity, lo, hi)
    monkeypatch.setattr(_robust_dual, "available", lambda module: False)
    vectorised = _robust_dual._golden(parts, mu, gamma, gravity, lo, hi)
    np.testing.assert_array_equal(compiled, vectorised)
    assert np.ptp(compiled / hi) > 0.1        # the twists found differ from sample to sample
    weight = rng.uniform(1, 20, S)
    held = _robust_dual.cannot_hold(points, normals, mu, gamma, com, gravity, weight, 10.0)
    assert 0 < held.sum() < S
