"""Force closure at the numeric edges: tiny and huge friction, extreme scales, far references.

The margin (``m * s*``, forces per unit total normal force) is dimensionless:
it does not change under rigid motions, under scaling of the positions (with
the torsion lengths, which are lengths), under a change of the torque
reference point or of the contact order.  It can only grow with ``mu``, and
as one ``mu -> 0`` it tends to the margin of the grasp with that contact
frictionless.  Every check here is done in numpy on the returned witness or
certificate, relative to the size of the wrenches involved so that it means
the same at 1e-12 m and at 1e150 m.
"""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go
from graspopt.analysis.sensitivity import margin_gradient

from test_force_closure import cone_samples, random_grasp, random_rotation, transformed, wrench
from needs import needs


# =========================================================================== scale-free checks
def check_witness_relative(g: go.Grasp, res) -> None:
    """Internal (relative to the wrenches' size), unit total normal force, inside every cone."""
    assert res.is_force_closure and res.certificate is None and res.rank == g.wrench_dim
    f = np.asarray(res.forces)
    tau = np.zeros(g.m) if res.torsion_moments is None else np.asarray(res.torsion_moments)
    r = g.points - g.reference
    if g.dim == 3:
        torques = np.cross(r, f) - tau[:, None] * g.normals
    else:
        torques = (r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0])[:, None]
    assert np.abs(f.sum(axis=0)).max() <= 1e-8 * np.abs(f).sum()
    assert np.abs(torques.sum(axis=0)).max() <= 1e-8 * np.abs(torques).sum()
    fn = -np.einsum("ij,ij->i", g.normals, f)
    assert fn.sum() == pytest.approx(1.0, abs=1e-9)
    ft = np.linalg.norm(f + fn[:, None] * g.normals, axis=1)
    per = fn - np.where(g.mu > 0, ft / np.where(g.mu > 0, g.mu, 1.0), 0.0)
    soft = np.array([md == "soft" for md in g.models])
    per = np.where(soft, fn - np.hypot(np.where(g.mu > 0, ft / np.where(g.mu > 0, g.mu, 1.0), 0.0),
                                       tau / np.where(soft, g.torsion, 1.0)), per)
    assert (per > 0).all()
    assert res.margin == pytest.approx(g.m * per.min(), abs=1e-7)


def check_certificate_relative(g: go.Grasp, res, rng: np.random.Generator) -> None:
    """``c . w >= -1e-7 (|c_f| |w_f| + |c_t| |w_t|)`` (max-abs norms) for sampled contact wrenches ``w``."""
    assert not res.is_force_closure and res.forces is None
    c = np.asarray(res.certificate)
    assert np.linalg.norm(c) == pytest.approx(1.0, abs=1e-9)
    d = g.dim
    for i in range(g.m):
        for f, tau in cone_samples(g, i, rng, 24):
            w = wrench(g.points[i], g.reference, f, g.normals[i], tau)
            # max-abs sizes: no squares, which overflow for torques about a point 1e300 m away
            size = np.abs(c[:d]).max() * np.abs(w[:d]).max() + np.abs(c[d:]).max() * np.abs(w[d:]).max()
            assert c @ w >= -1e-7 * size, (i, c @ w, size)


def check_relative(g: go.Grasp, res, rng: np.random.Generator) -> None:
    if res.is_force_closure:
        check_witness_relative(g, res)
    else:
        check_certificate_relative(g, res, rng)


# =========================================================================== tiny friction
def test_one_tiny_mu_tends_to_the_frictionless_contact():
    """One contact at mu = 1e-6: margin between the frictionless-contact margin and that plus 1e-5.

    Friction only enlarges the cone (margin >= the mu = 0 margin) and 1e-6 of
    it moves the margin by O(1e-6).  The unscaled program under-reported by
    up to 3.8e-4 here (its witnesses' tangential noise times 1/mu).
    """
    rng = np.random.default_rng(0)
    checked = 0
    for k in range(16):
        m = int(rng.integers(3, 7))
        g = random_grasp(rng, m, noise=0.4)
        i = int(rng.integers(m))
        for tiny in (1e-6, 1e-4):
            mu, mu0 = g.mu.copy(), g.mu.copy()
            mu[i], mu0[i] = tiny, 0.0
            res, zero = go.force_closure(g.with_mu(mu)), go.force_closure(g.with_mu(mu0))
            if not np.isfinite(zero.margin) or zero.margin < 1e-3:
                continue
            assert zero.margin - 1e-7 <= res.margin <= zero.margin + 100 * tiny, (k, tiny, zero.margin, res.margin)
            check_relative(g.with_mu(mu), res, rng)
            checked += 1
    assert checked >= 8


def box_grasp(rng: np.random.Generator, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``m`` contacts on the faces of the cube [-1, 1]^3 with the face normals."""
    face = rng.integers(0, 6, size=m)
    axis, sign = face // 2, np.where(face % 2, 1.0, -1.0)
    pts = rng.uniform(-1, 1, size=(m, 3))
    nrm = np.zeros((m, 3))
    pts[np.arange(m), axis] = sign
    nrm[np.arange(m), axis] = sign
    return pts, nrm


@needs("ecos", "qoco")
def test_small_common_mu_on_box_grasps_agrees_across_backends():
    """A small common mu on box grasps: Clarabel, ECOS and QOCO margins within 1e-6, monotone in mu.

    Face normals alone leave directions only friction can resist, so the
    margin is of order mu; every backend's witness is verified, so the
    largest is a true lower bound (the unscaled program was 7e-5 below it).
    """
    rng = np.random.default_rng(5)
    grasps = [box_grasp(rng, int(rng.integers(4, 11))) for _ in range(44)]
    for k in (4, 43):
        pts, nrm = grasps[k]
        prev = -np.inf
        for mu in (1e-6, 1e-5, 1e-4):
            g = go.Grasp.from_arrays(pts, nrm, mu=mu)
            res = go.force_closure(g)
            others = [go.force_closure(g, backend=b).margin for b in ("ecos", "qoco")]
            assert res.margin >= max(others) - 1e-6, (k, mu, res.margin, others)
            assert res.margin >= prev - 1e-7
            prev = res.margin
            check_relative(g, res, rng)


def near_collinear(rng: np.random.Generator) -> go.Grasp:
    """3-4 contacts within ``eps`` (1e-7..1e-1) of a line, normals roughly along it, some mu tiny."""
    m = int(rng.integers(3, 5))
    t = rng.uniform(-1, 1, m)
    eps = 10 ** rng.uniform(-7, -1)
    pts = np.stack([t, eps * rng.normal(size=m), eps * rng.normal(size=m)], 1)
    nrm = np.stack([np.sign(t), 0.5 * rng.normal(size=m), 0.5 * rng.normal(size=m)], 1)
    mu = rng.uniform(0.3, 1.0, m)
    if rng.uniform() < 0.5:
        mu[rng.integers(m)] = 10 ** rng.uniform(-6, -2)
    return go.Grasp.from_arrays(pts, nrm, mu=mu)


@needs("ecos", "qoco")
def test_near_collinear_grasps_agree_across_backends():
    """Torque about the contact line is resisted through lever arms of 1e-7..1e-4: the basis is
    ill-conditioned and the full form's projected witnesses lost up to 0.06 of margin."""
    rng = np.random.default_rng(11)
    grasps = [near_collinear(rng) for _ in range(95)]
    for k in (27, 67, 76, 94):
        g = grasps[k]
        res = go.force_closure(g)
        others = [go.force_closure(g, backend=b).margin for b in ("ecos", "qoco")]
        assert res.is_force_closure
        assert res.margin >= max(others) - 1e-6, (k, res.margin, others)
        check_relative(g, res, rng)


# =========================================================================== huge friction
@pytest.mark.parametrize("d, model", [(3, "point"), (3, "soft"), (2, "point")])
def test_one_contact_with_huge_mu_is_not_force_closure(d, model):
    """One contact can never be force closure, however large mu (1e20 escaped as an internal error)."""
    rng = np.random.default_rng(3)
    p, n = rng.normal(size=(1, d)), rng.normal(size=(1, d))
    for mu in (1e6, 1e12, 1e19, 1e20, 1e50, 1e300):
        g = go.Grasp.from_arrays(p, n, mu=mu, model=model, torsion=0.1)
        res = go.force_closure(g)
        assert not res.is_force_closure and res.margin == -np.inf
        check_relative(g, res, rng)
    with pytest.raises(go.GraspInputError, match="mu"):
        go.Grasp.from_arrays(p, n, mu=np.inf, model=model, torsion=0.1)


def test_huge_mu_sweep_is_monotone_and_verified():
    """Raising one or every mu up to 1e300: margins never drop and every answer is checked."""
    rng = np.random.default_rng(1)
    for k in range(3):
        g = random_grasp(rng, 4, noise=0.3)
        for every in (False, True):
            prev = go.force_closure(g).margin
            for mu in (1e3, 1e6, 1e10, 1e15, 1e20, 1e50, 1e300):
                mus = np.full(g.m, mu) if every else np.concatenate([[mu], g.mu[1:]])
                h = g.with_mu(mus)
                res = go.force_closure(h)
                assert res.margin >= prev - 1e-7, (k, every, mu, prev, res.margin)
                prev = res.margin
                check_relative(h, res, rng)


# =========================================================================== scale, motion, reference
def fc_grasps(rng: np.random.Generator, count: int, soft: float) -> list[go.Grasp]:
    out: list[go.Grasp] = []
    while len(out) < count:
        g = random_grasp(rng, int(rng.integers(3, 6)), noise=0.3, soft=soft)
        if go.force_closure(g).margin > 1e-3:
            out.append(g)
    return out


@pytest.mark.parametrize("scale", [1e-300, 5e-13, 1e-12, 1e-6, 1e6, 1e150, 1e158, 1e300])
def test_force_closure_is_scale_invariant(scale):
    """Scaling a force-closure grasp (torsion lengths with it) keeps the verdict and the margin.

    At 5e-13 m the basis fell to rank 5 (torques below an absolute floor), at
    1e158 m the squared lever arms overflowed, at 1e-300 m the points were
    taken to coincide.
    """
    rng = np.random.default_rng(int(np.log10(scale)) + 400)
    for g in fc_grasps(rng, 3, soft=0.4):
        base = go.force_closure(g)
        h = transformed(g, scale=scale)
        res = go.force_closure(h)
        assert res.is_force_closure, (scale, base.margin, res.margin)
        assert res.margin == pytest.approx(base.margin, abs=1e-6)
        np.testing.assert_allclose(res.forces, base.forces, atol=1e-6)
        if base.torsion_moments is not None:
            np.testing.assert_allclose(res.torsion_moments / scale, base.torsion_moments, atol=1e-6)
        check_witness_relative(h, res)


def test_verdict_and_margin_invariant_under_motion_reference_and_order():
    """Rotation, translation, a reference 1e9 m away, and contact order: same verdict and margin."""
    rng = np.random.default_rng(77)
    seen = set()
    for k in range(10):
        g = random_grasp(rng, int(rng.integers(3, 6)), noise=0.5, soft=0.3)
        base = go.force_closure(g)
        if abs(base.margin) < 1e-5:
            continue
        seen.add(base.is_force_closure)
        far = rng.normal(size=3)
        variants = {
            "rotation+translation": transformed(g, R=random_rotation(rng, 3), t=rng.normal(scale=100.0, size=3)),
            "reference 1e9 away": transformed(g, reference=1e9 * far / np.linalg.norm(far)),
            "reference 1e300 away": transformed(g, reference=1e300 * far / np.linalg.norm(far)),
            "tiny, reference far": transformed(g, scale=1e-9, reference=np.array([1.0, 2.0, 3.0])),
            "order": transformed(g, perm=rng.permutation(g.m)),
        }
        for name, h in variants.items():
            res = go.force_closure(h)
            assert res.is_force_closure == base.is_force_closure, (name, base.margin, res.margin)
            if base.is_force_closure:
                assert res.margin == pytest.approx(base.margin, abs=1e-6), name
            check_relative(h, res, rng)
    assert seen == {True, False}


def test_normalise_maps_are_consistent():
    """``c' . w' == c . w`` for the frame's maps, at a far reference and an extreme scale."""
    from graspopt.analysis.frame import normalise

    rng = np.random.default_rng(4)
    g = transformed(random_grasp(rng, 4, soft=0.5), scale=1e-200, reference=np.array([3e-190, 0, -1e-190]))
    frame = normalise(g)
    assert not frame.grasp_is_world
    assert np.abs(frame.grasp.points).max() < 1.0
    np.testing.assert_array_equal(frame.grasp.normals, g.normals)
    w = np.concatenate([rng.normal(size=3), 1e-200 * rng.normal(size=3)])
    c_frame = rng.normal(size=6)
    c_frame /= np.linalg.norm(c_frame)
    c = frame.dual_to_world(c_frame)
    w_frame = frame.wrench_to_frame(w)
    ratio = (c @ w) / (c_frame @ w_frame)
    other = np.concatenate([rng.normal(size=3), 1e-200 * rng.normal(size=3)])
    assert (c @ other) / (c_frame @ frame.wrench_to_frame(other)) == pytest.approx(ratio, rel=1e-9)
    assert ratio > 0


def test_torsion_too_small_for_the_grasp_is_refused():
    g = go.Grasp.from_arrays([[0, 0, 1e200], [0, 0, -1e200]], [[0, 0, 1], [0, 0, -1]], mu=0.5, model="soft",
                             torsion=[1e-150, 1.0])
    with pytest.raises(go.GraspInputError, match=r"torsion\[0\]"):
        go.force_closure(g)


# =========================================================================== the margin gradient
def gradient_grasps(rng: np.random.Generator, soft: float) -> list[go.Grasp]:
    out: list[go.Grasp] = []
    while len(out) < 4:
        g = random_grasp(rng, int(rng.integers(3, 5)), noise=0.3, soft=soft)
        if go.force_closure(g).margin > 0.05:
            out.append(g)
    return out


@pytest.mark.parametrize("soft", [0.0, 1.0])
def test_margin_gradient_matches_central_differences(soft):
    """``d margin / d p_i`` (normals fixed) against central differences, step 1e-5 m."""
    rng = np.random.default_rng(31 + int(soft))
    h = 1e-5
    for g in gradient_grasps(rng, soft):
        mg = margin_gradient(g)
        assert mg.is_force_closure and mg.gradient is not None
        assert mg.margin == pytest.approx(go.force_closure(g).margin, abs=1e-7)
        fd = np.zeros_like(g.points)
        for i in range(g.m):
            for j in range(3):
                step = np.zeros_like(g.points)
                step[i, j] = h
                up = go.Grasp.from_arrays(g.points + step, g.normals, mu=g.mu, model=g.models, torsion=g.torsion)
                dn = go.Grasp.from_arrays(g.points - step, g.normals, mu=g.mu, model=g.models, torsion=g.torsion)
                fd[i, j] = (go.force_closure(up).margin - go.force_closure(dn).margin) / (2 * h)
        np.testing.assert_allclose(mg.gradient, fd, atol=2e-3 + 1e-2 * np.abs(fd).max())


def test_margin_gradient_rigid_motion_consistency():
    """Translating, rotating or scaling the grasp moves the gradient as a covector.

    Invariance of the margin under ``p -> p + t`` (normals fixed) gives ``sum_i g_i = 0``;
    under ``p -> s p`` (point contacts: no torsion length to scale along) gives
    ``sum_i p_i . g_i = 0``; rotating points and normals by ``R`` rotates the
    gradient, and scaling by ``s`` (torsion lengths too) divides it by ``s``.
    """
    rng = np.random.default_rng(9)
    for g in gradient_grasps(rng, 0.0) + gradient_grasps(rng, 1.0):
        base = margin_gradient(g).gradient
        scale = np.abs(base).max()
        np.testing.assert_allclose(base.sum(axis=0), 0.0, atol=1e-5 * scale)
        if "soft" not in g.models:
            assert abs(np.einsum("ij,ij->", g.points, base)) <= 1e-5 * scale
        R = random_rotation(rng, 3)
        moved = margin_gradient(transformed(g, R=R, t=rng.normal(size=3))).gradient
        np.testing.assert_allclose(moved, base @ R.T, atol=1e-5 * scale)
        for s in (1e-9, 1e12):
            np.testing.assert_allclose(margin_gradient(transformed(g, scale=s)).gradient * s, base,
                                       atol=1e-5 * scale)


# =========================================================================== caches
def test_kernel_form_rows_live_in_a_named_bounded_cache():
    """The friction search's affine rows are a listed, clearable cache, not a module global."""
    import graspopt.formulations.force_closure as fcp

    assert not hasattr(fcp, "_LAST_KERNEL")
    g = random_grasp(np.random.default_rng(2), 3, noise=0.2)
    go.min_friction(g)
    assert go.cache_info()["kernel-form affine rows"][0] >= 1
    go.clear_caches()
    assert go.cache_info()["kernel-form affine rows"][0] == 0
