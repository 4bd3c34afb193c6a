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
from graspopt.poses import _boxhit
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
    np.testing.assert_array_equal(r.margins, reference[key + "/margins"])
    np.testing.assert_array_equal(r.holds, reference[key + "/holds"])
    np.testing.assert_array_equal([r.p_force_closure, r.p_hold, r.mean_margin, r.valid, r.degenerate],
                                  reference[key + "/summary"])
    w = r.weight
    np.testing.assert_array_equal([w.invalid, w.dual_bound, w.no_forces, w.least_total, w.single_held,
                                   w.single_failed], reference[key + "/weight"])


@pytest.mark.parametrize("name", MESHES)
@pytest.mark.parametrize("compiled", [True, False])
def test_closing_matches_the_stored_outputs(reference, meshes, name, compiled, monkeypatch):
    """Both box-axis stages of the collision test (numba's pass, numpy's) give the stored closures."""
    if compiled:
        pytest.importorskip("numba")
    else:
        monkeypatch.setattr(_boxhit, "available", lambda module: False)
    T = pose_samples(reference[f"{name}/0/0/1/pose"], 0.006, 0.1, 200, np.random.default_rng(3))
    b = go.close_jaws_batch(meshes[name], T)
    for field in CLOSING_FIELDS:
        np.testing.assert_array_equal(np.asarray(getattr(b, field)), reference[f"closing/{name}/{field}"],
                                      err_msg=field)
    assert 0 < (b.status == "collision").sum() < len(T)
