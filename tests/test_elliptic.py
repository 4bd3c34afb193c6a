"""Elliptic (anisotropic Coulomb) contacts: ||(f_t1 / mu, f_t2 / mu2)|| <= f_n.

Closed forms, the point model as the isotropic case, pyramid bounds,
cross-backend agreement, rigid-motion invariance, the cone and dual-cone
functions against brute force, input checks and the grasp file.
"""

from __future__ import annotations

import numpy as np
import pytest

import graspopt as go
from graspopt.cones import build_layout, cone_margins, dual_margins, dual_roots, margin_roots

DIRECT_CONIC = [b for b in go.available_backends(conic_only=True) if ":" not in b]
FIRST_ORDER = ("scs",)


def _random_grasp(rng, m, q, tangent=True):
    """``m`` contacts on a unit sphere pushing inwards (tilted), elliptic with ``mu2 = q mu``."""
    P = rng.normal(size=(m, 3))
    P /= np.linalg.norm(P, axis=1)[:, None]
    N = P + 0.3 * rng.normal(size=(m, 3))
    mu = rng.uniform(0.3, 0.8, size=m)
    T = rng.normal(size=(m, 3)) if tangent else None
    return go.Grasp.from_arrays(P, N, mu=mu, model="elliptic", mu2=q * mu, tangent=T)


def _frame_forces(g, forces):
    """``(f_n, f_t1, f_t2)`` per contact of world forces (m, 3) in the grasp's frames."""
    return np.einsum("mij,mi->mj", g.frames(), forces)


def _rotation(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


# ------------------------------------------------------------------ closed forms

@pytest.mark.parametrize("seed", range(8))
def test_equal_coefficients_are_the_point_model(seed):
    """mu2 = mu is exactly the point model, whatever the tangent axes (exact cones are round)."""
    rng = np.random.default_rng(seed)
    m = 3 + seed % 3
    ge = _random_grasp(rng, m, 1.0)
    gp = go.Grasp.from_arrays(ge.points, ge.normals, mu=ge.mu, model="point")
    fe, fp = go.force_closure(ge), go.force_closure(gp)
    assert fe.is_force_closure == fp.is_force_closure
    assert fe.margin == pytest.approx(fp.margin, rel=1e-6, abs=1e-8)
    assert go.min_friction(ge).mu == pytest.approx(go.min_friction(gp).mu, rel=2e-6)
    w = rng.normal(size=6)
    de = go.distribute_forces(ge, w)
    dp = go.distribute_forces(gp, w)
    assert de.feasible == dp.feasible
    if dp.feasible:
        assert de.objective_value == pytest.approx(dp.objective_value, rel=1e-6)
    # without tangents the layouts coincide bit for bit
    g0 = go.Grasp.from_arrays(ge.points, ge.normals, mu=ge.mu, model="elliptic", mu2=ge.mu)
    assert np.array_equal(build_layout(g0).basis, build_layout(gp).basis)


@pytest.mark.parametrize("theta", [0.0, 0.3, 0.9, np.pi / 2])
@pytest.mark.parametrize("mu1, mu2", [(0.3, 0.9), (0.8, 0.2)])
def test_two_opposed_pads_holding_a_weight(theta, mu1, mu2):
    """A squeeze along x holds W along z: sum f_n = W sqrt(cos^2 a / mu1^2 + sin^2 a / mu2^2).

    ``a`` is the angle between the load and the first tangent axis ``t1 = (0, sin theta, cos theta)``;
    at theta = 0 only mu1 matters, at pi/2 only mu2.
    """
    W = 2.5
    P = np.array([[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]])
    t1 = np.array([0.0, np.sin(theta), np.cos(theta)])
    g = go.Grasp.from_arrays(P, P, mu=mu1, model="elliptic", mu2=mu2, tangent=[t1, t1])
    r = go.distribute_forces(g, [0.0, 0.0, -W, 0.0, 0.0, 0.0])
    assert r.feasible
    expect = W * np.hypot(np.cos(theta) / mu1, np.sin(theta) / mu2)
    assert r.objective_value == pytest.approx(expect, rel=1e-6)
    assert np.allclose(r.forces.sum(axis=0), [0.0, 0.0, W], atol=1e-6)
    local = _frame_forces(g, r.forces)   # on the elliptic boundary at the optimum
    assert np.allclose(np.hypot(local[:, 1] / mu1, local[:, 2] / mu2), local[:, 0], rtol=1e-5, atol=1e-7)
    # min_norm: the same normal forces (the tangential ones are fixed by equilibrium)
    rn = go.distribute_forces(g, [0.0, 0.0, -W, 0.0, 0.0, 0.0], objective="min_norm")
    fn = expect / 2
    assert rn.objective_value == pytest.approx(2 * (fn ** 2 + (W / 2) ** 2), rel=1e-5)


@pytest.mark.parametrize("q", [0.25, 1.0, 3.0])
@pytest.mark.parametrize("phi", [0.0, 0.5, np.pi / 2])
def test_inclined_plane_min_friction(q, phi):
    """One pad on a slope of angle alpha: mu1* = tan(alpha) sqrt(cos^2 phi + sin^2 phi / q^2).

    ``phi`` is the angle between the downhill direction and t1, ``q = mu2 / mu1`` is kept by the search;
    at phi = 0 only the first axis decides (mu1* = tan alpha whatever q).
    """
    alpha = 0.4
    n = np.array([np.sin(alpha), 0.0, -np.cos(alpha)])      # outward normal of the bottom face
    downhill = np.array([np.cos(alpha), 0.0, np.sin(alpha)])   # in the tangent plane
    side = np.array([0.0, 1.0, 0.0])
    t1 = np.cos(phi) * downhill + np.sin(phi) * side
    g = go.Grasp.from_arrays([[0.0, 0.0, 0.0]], [n], mu=1.0, model="elliptic", mu2=q, tangent=[t1],
                             reference=[0.0, 0.0, 0.0])
    r = go.min_friction(g, wrench=[0.0, 0.0, -9.81, 0.0, 0.0, 0.0])
    expect = np.tan(alpha) * np.hypot(np.cos(phi), np.sin(phi) / q)
    assert r.mu == pytest.approx(expect, rel=2e-6)
    assert r.lower <= r.mu
    assert np.allclose(r.forces.sum(axis=0), [0.0, 0.0, 9.81], atol=1e-6)


def test_min_friction_scales_both_coefficients():
    """The reported mu* is mu1; the grasp with (mu*, q mu*) is on the force-closure boundary."""
    rng = np.random.default_rng(5)
    g = _random_grasp(rng, 4, 2.5)
    r = go.min_friction(g)
    assert np.isfinite(r.mu) and r.mu > 0
    q = g.mu2 / g.mu
    above = go.Grasp.from_arrays(g.points, g.normals, mu=r.mu * 1.001, model="elliptic", mu2=q * r.mu * 1.001,
                                 tangent=g.tangent)
    below = go.Grasp.from_arrays(g.points, g.normals, mu=r.mu * 0.999, model="elliptic", mu2=q * r.mu * 0.999,
                                 tangent=g.tangent)
    assert go.force_closure(above).is_force_closure
    assert not go.force_closure(below).is_force_closure
    # with_mu keeps the ratio
    assert np.allclose(g.with_mu(r.mu).mu2, q * r.mu)


@pytest.mark.parametrize("seed", range(6))
def test_exact_between_inner_and_outer_pyramids(seed):
    rng = np.random.default_rng(100 + seed)
    g = _random_grasp(rng, 4, rng.choice([0.3, 2.0, 4.0]))
    exact = go.min_friction(g).mu
    prev_inner = np.inf
    for k in (4, 8, 32, 128):
        inner = go.min_friction(g, cones=("inner", k)).mu
        outer = go.min_friction(g, cones=("outer", k)).mu
        assert outer <= exact * (1 + 1e-5) and exact <= inner * (1 + 1e-5)
        if k >= 8:   # the inscribed polygons are nested (vertices at 2 pi j / k): monotone convergence
            assert inner <= prev_inner * (1 + 1e-5)
        prev_inner = inner
    assert inner / outer - 1 < 2e-3   # 1/cos(pi/128) - 1 = 3e-4 per contact
    fe = go.force_closure(g).margin
    assert go.force_closure(g, cones=("outer", 16)).margin >= fe - 1e-7
    assert go.force_closure(g, cones=("inner", 16)).margin <= fe + 1e-7


@pytest.mark.parametrize("name", DIRECT_CONIC)
def test_backends_agree(name):
    tol = 1e-3 if name in FIRST_ORDER else 1e-6
    rng = np.random.default_rng(7)
    for q in (0.4, 2.5):
        g = _random_grasp(rng, 4, q)
        ref = go.force_closure(g, backend="clarabel")
        res = go.force_closure(g, backend=name)
        assert res.is_force_closure == ref.is_force_closure
        assert res.margin == pytest.approx(ref.margin, rel=tol, abs=tol)
        assert go.min_friction(g, backend=name).mu == pytest.approx(go.min_friction(g, backend="clarabel").mu,
                                                                     rel=max(tol, 2e-6))
        w = 0.1 * rng.normal(size=6)
        d_ref = go.distribute_forces(g, w, backend="clarabel")
        d = go.distribute_forces(g, w, backend=name)
        assert d.feasible == d_ref.feasible
        if d.feasible:
            assert d.objective_value == pytest.approx(d_ref.objective_value, rel=10 * tol, abs=tol)


@pytest.mark.parametrize("seed", range(5))
def test_rigid_motion_invariance(seed):
    """Rotating the grasp and its tangent axes together changes no answer; forces rotate along."""
    rng = np.random.default_rng(200 + seed)
    g = _random_grasp(rng, 4, 0.35)
    R = _rotation(rng)
    shift = rng.normal(size=3)
    h = go.Grasp.from_arrays(g.points @ R.T + shift, g.normals @ R.T, mu=g.mu, model="elliptic", mu2=g.mu2,
                             tangent=g.tangent @ R.T)
    fg, fh = go.force_closure(g), go.force_closure(h)
    assert fg.margin == pytest.approx(fh.margin, rel=1e-6, abs=1e-8)
    assert go.min_friction(g).mu == pytest.approx(go.min_friction(h).mu, rel=2e-6)
    w = rng.normal(size=6) * 0.2
    dg = go.distribute_forces(g, w)
    dh = go.distribute_forces(h, np.concatenate([R @ w[:3], R @ w[3:]]))
    assert dg.feasible == dh.feasible
    if dg.feasible:
        assert dg.objective_value == pytest.approx(dh.objective_value, rel=1e-6)
        assert np.allclose(dg.forces @ R.T, dh.forces, atol=1e-5 * max(1.0, np.abs(dg.forces).max()))


def test_tangent_axis_matters():
    """Swapping mu and mu2 is the same as turning t1 by 90 degrees about the normal."""
    rng = np.random.default_rng(9)
    g = _random_grasp(rng, 4, 3.0)
    t2 = g.frames()[:, :, 2]
    swapped = go.Grasp.from_arrays(g.points, g.normals, mu=g.mu2, model="elliptic", mu2=g.mu, tangent=t2)
    assert go.force_closure(g).margin == pytest.approx(go.force_closure(swapped).margin, rel=1e-6, abs=1e-8)
    other = go.Grasp.from_arrays(g.points, g.normals, mu=g.mu2, model="elliptic", mu2=g.mu, tangent=g.tangent)
    assert abs(go.force_closure(g).margin - go.force_closure(other).margin) > 1e-3


# ------------------------------------------------------------------ cone functions against brute force

def _wrench_cols(g, lay, forces):
    """Scaled wrenches (..., 6) of world forces (..., m, 3) applied at each contact."""
    r = g.points - g.reference
    return np.concatenate([forces, np.cross(r, forces) / lay.length], axis=-1)


@pytest.mark.parametrize("cones", ["exact", ("inner", 6), ("outer", 6)])
def test_cone_and_dual_margins_brute_force(cones):
    rng = np.random.default_rng(11)
    g = _random_grasp(rng, 4, 2.2)
    lay = build_layout(g, cones)
    R = g.frames()
    mu1, mu2 = g.mu, g.mu2
    # unit-normal-force cross-section boundary in force coordinates (f_t1 / mu1, f_t2 / mu2)
    if cones == "exact":
        phi = np.linspace(0, 2 * np.pi, 20001)[:-1]
        z = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    else:
        name, k = cones
        th = 2 * np.pi * np.arange(k) / k
        z = (1.0 if name == "inner" else 1 / np.cos(np.pi / k)) * np.stack([np.cos(th), np.sin(th)], axis=1)
    for _ in range(20):
        x = rng.normal(size=lay.n)
        x[lay.normal_idx] = np.abs(x[lay.normal_idx]) + 0.5
        loc = _frame_forces(g, lay.world_forces(x))
        zx = np.stack([loc[:, 1] / mu1, loc[:, 2] / mu2], axis=1)
        if cones == "exact":
            want = loc[:, 0] - np.linalg.norm(zx, axis=1)
        else:   # facets of the polygon z: c - u_j . z >= 0 with u_j between the vertices
            name, k = cones
            th = 2 * np.pi * (np.arange(k) + 0.5) / k
            c = np.cos(np.pi / k) if name == "inner" else 1.0
            u = np.stack([np.cos(th), np.sin(th)], axis=1)
            want = ((c * loc[:, :1] - zx @ u.T) / c).min(axis=1)
        assert np.allclose(cone_margins(lay, x), want, atol=1e-12 * (1 + np.abs(x).max()))
        c_dir = rng.normal(size=6)
        # dual margin: min over the cross-section of c . w(f), f = -n + mu1 z1 t1 + mu2 z2 t2
        f = (R[:, None, :, 0] + (mu1[:, None, None] * z[None, :, :1]) * R[:, None, :, 1]
             + (mu2[:, None, None] * z[None, :, 1:]) * R[:, None, :, 2])        # (m, p, 3)
        w = _wrench_cols(g, lay, f.transpose(1, 0, 2))                           # (p, m, 6)
        brute = (w @ c_dir).min(axis=0)
        tol = 1e-6 * np.abs(c_dir).max() * 3 if cones == "exact" else 1e-12 * 10
        assert np.allclose(dual_margins(lay, c_dir), brute, atol=tol)


def test_roots_brute_force():
    """margin_roots and dual_roots: the cones at nu just below / above the root hold / fail."""
    rng = np.random.default_rng(12)
    g = _random_grasp(rng, 4, 0.5)
    lay = build_layout(g, common_friction=True)
    for _ in range(20):
        x = rng.normal(size=lay.n)
        x[lay.normal_idx] = np.abs(x[lay.normal_idx]) + 0.1
        root = margin_roots(lay, x)
        assert np.all(cone_margins(lay, x, 0.999 * root) >= -1e-12)
        assert np.all(cone_margins(lay, x, 1.001 * root) < 0)
        # the same in force coordinates: f_n >= nu ||(f_t1, f_t2 mu1 / mu2)|| at nu = 1 / mu1
        loc = _frame_forces(g, lay.world_forces(x))
        assert np.allclose(root, loc[:, 0] / np.hypot(loc[:, 1], loc[:, 2] * g.mu / g.mu2), rtol=1e-10)
        c = rng.normal(size=6)
        droot = dual_roots(lay, c)
        fin = np.isfinite(droot)
        assert np.all(dual_margins(lay, c, np.where(fin, 1.001 * droot, 1.0))[fin] >= -1e-12)
        assert np.all(dual_margins(lay, c, np.where(fin, 0.999 * droot, 1.0))[fin & (droot > 0)] < 0)


# ------------------------------------------------------------------ input checks and files

P3 = np.array([[1.0, 0, 0], [-0.5, 0.8, 0], [-0.5, -0.8, 0]])


@pytest.mark.parametrize("kwargs, field", [
    (dict(mu2=-0.1), r"mu2\[0\]"),
    (dict(mu2=[0.5, 0.0, 0.5]), r"mu2\[1\]"),
    (dict(mu=[0.5, 0.0, 0.5], mu2=0.5), r"mu2\[1\]"),
    (dict(mu2=[0.5, np.nan, 0.5]), r"mu2\[1\]"),
    (dict(mu2=[0.5, 0.5]), r"mu2"),
    (dict(mu2="0.5"), r"mu2"),
    (dict(tangent=P3), r"tangent\[0\]"),
    (dict(tangent=[[0, 0, 1.0]] * 2), r"tangent"),
    (dict(tangent=[[0, 0, 1.0], [0, 0, np.inf], [0, 0, 1.0]]), r"tangent\[1\]"),
    (dict(tangent=[[0, 0, 1.0], [0, 0, 0], [0, 0, 1.0]]), r"tangent\[1\]"),
])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(go.GraspInputError, match=rf"^{field}"):
        go.Grasp.from_arrays(P3, -P3, model="elliptic", **kwargs)


def test_planar_rejected():
    with pytest.raises(go.GraspInputError, match=r"^model\[0\]"):
        go.Grasp.from_arrays(P3[:, :2], -P3[:, :2], model="elliptic")
    with pytest.raises(go.GraspInputError, match=r"^tangent"):
        go.Grasp.from_arrays(P3[:, :2], -P3[:, :2], tangent=[[0, 1.0]] * 3)


def test_defaults_and_other_models():
    g = go.Grasp.from_arrays(P3, -P3, mu=0.4, model=["elliptic", "point", "soft"], torsion=0.01, mu2=0.9)
    assert np.allclose(g.mu2, [0.9, 0.4, 0.4])   # mu2 is for elliptic contacts only
    assert np.allclose(g.torsion, [0.0, 0.0, 0.01])
    assert g.tangent is None
    d = go.Grasp.from_arrays(P3, -P3, mu=0.4, model="elliptic")
    assert d.mu2 is d.mu and d.tangent_ratio is None
    # the given tangent, projected and normalised, is the frame's first tangent axis
    v = np.array([1.0, 0, 2.0])
    t = go.Grasp.from_arrays(P3, -P3, model="elliptic", tangent=[v] * 3).frames()
    assert np.allclose(t[0, :, 1], [0, 0, 1.0])   # n = (-1, 0, 0): v minus its normal part
    for R, p in zip(t, P3):
        n = -p / np.linalg.norm(p)
        proj = v - (v @ n) * n
        assert np.allclose(R[:, 0], -n) and np.allclose(R[:, 1], proj / np.linalg.norm(proj), atol=1e-15)
        assert np.allclose(R[:, 2], np.cross(-n, R[:, 1]), atol=1e-15)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)


def test_contacts_round_trip():
    rng = np.random.default_rng(3)
    g = _random_grasp(rng, 3, 2.0)
    h = go.Grasp(g.contacts, reference=g.reference)
    for name in ("points", "normals", "mu", "mu2", "torsion", "tangent"):
        assert np.array_equal(getattr(g, name), getattr(h, name)), name
    c = go.Contact([0, 0, 1.0], [0, 0, 1.0], mu=0.3, model="elliptic", mu2=0.6, tangent=[1.0, 0, 0])
    assert c.mu2 == 0.6 and c.tangent == (1.0, 0.0, 0.0)


def test_grasp_file_round_trip(tmp_path):
    from graspopt.synthesis.results import SynthesisResult, SynthesizedGrasp

    rng = np.random.default_rng(4)
    g = _random_grasp(rng, 3, 0.5)
    s = SynthesizedGrasp(grasp=g, points=g.points.copy(), normals=g.normals.copy(), scores={"margin": 0.1},
                         center=None, axis=None, approach=None, width=None, pose=None)
    path = go.save_grasps(SynthesisResult((s,), "", {}, {}, None, None, "multifinger", 1.0, ()),
                          str(tmp_path / "g.json"))
    h = go.load_grasps(path).grasps[0].grasp
    assert h.models == g.models
    for name in ("points", "normals", "mu", "mu2", "tangent"):
        assert np.array_equal(getattr(g, name), getattr(h, name)), name
    assert go.force_closure(h).margin == go.force_closure(g).margin


def test_grasp_file_errors(tmp_path):
    import json

    from graspopt._grasp_schema import parse

    contact = {"position": [1.0, 0, 0], "normal": [-1.0, 0, 0], "mu": 0.5, "model": "elliptic", "torsion": 0.0}
    doc = {"schema": "graspopt.grasps/1", "grasps": [{"contacts": [dict(contact, mu2=-1)], "reference": [0, 0, 0],
                                                       "scores": {}}]}
    with pytest.raises(go.GraspInputError, match=r"^grasps\[0\]\.contacts\[0\]\.mu2"):
        parse(json.loads(json.dumps(doc)))
    doc["grasps"][0]["contacts"] = [dict(contact, mu2=0.0)]
    with pytest.raises(go.GraspInputError, match=r"^grasps\[0\]\.contacts\[0\]\.mu2"):
        parse(doc)
    doc["grasps"][0]["contacts"] = [dict(contact, tangent=[1.0, 0, 0])]
    with pytest.raises(go.GraspInputError, match=r"^grasps\[0\]\.contacts\[0\]\.tangent"):
        parse(doc)
    other = dict(contact, position=[-1.0, 0, 0], normal=[1.0, 0, 0])
    doc["grasps"][0]["contacts"] = [dict(contact, tangent=[0, 1.0, 0]), other]
    with pytest.raises(go.GraspInputError, match=r"^grasps\[0\]\.contacts\[1\]\.tangent"):
        parse(doc)


def test_quality_metrics():
    """The grasp map does not depend on friction; epsilon of mu2 = mu is the point model's and orders the pyramids."""
    rng = np.random.default_rng(13)
    g0 = _random_grasp(rng, 4, 2.0)
    g = go.Grasp.from_arrays(g0.points, g0.normals, mu=1.0, model="elliptic", mu2=2.0, tangent=g0.tangent)
    gp = go.Grasp.from_arrays(g.points, g.normals, mu=g.mu, model="point")
    assert go.force_closure(gp).is_force_closure
    assert go.quality.isotropy(g).value == pytest.approx(go.quality.isotropy(gp).value, rel=1e-12)
    iso = go.Grasp.from_arrays(g.points, g.normals, mu=g.mu, model="elliptic", mu2=g.mu, tangent=g.tangent)
    assert go.quality.epsilon(iso).value == pytest.approx(go.quality.epsilon(gp).value, rel=1e-6)
    e = go.quality.epsilon(g).value
    assert go.quality.epsilon(g, cones=("inner", 16)).value <= e + 1e-9
    assert go.quality.epsilon(g, cones=("outer", 16)).value >= e - 1e-9
    assert e > go.quality.epsilon(gp).value   # more friction along t2 (mu2 = 2 mu)


@pytest.mark.parametrize("objective", ["min_total_normal", "min_max_normal", "min_norm"])
def test_distribution_against_an_independent_formulation(objective):
    """distribute_forces against cvxpy on world forces with the elliptic cones written out directly."""
    cp = pytest.importorskip("cvxpy")
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(6):
        g = _random_grasp(rng, 4, 1.0)
        g = go.Grasp.from_arrays(g.points, g.normals, mu=0.6, model="elliptic", mu2=rng.uniform(0.2, 2.0, 4),
                                 tangent=g.tangent)
        w = 0.3 * rng.normal(size=6)
        r = go.distribute_forces(g, w, objective=objective)
        R, G = g.frames(), g.grasp_map()
        F = cp.Variable((4, 3))
        local = [R[i].T @ F[i] for i in range(4)]
        cons = [G @ cp.reshape(F, (12,), order="C") == -w]
        cons += [cp.norm(cp.hstack([loc[1] / g.mu[i], loc[2] / g.mu2[i]])) <= loc[0] for i, loc in enumerate(local)]
        fn = cp.hstack([loc[0] for loc in local])
        goal = {"min_total_normal": cp.sum(fn), "min_max_normal": cp.max(fn), "min_norm": cp.sum_squares(F)}
        prob = cp.Problem(cp.Minimize(goal[objective]), cons)
        prob.solve(solver="CLARABEL")
        assert r.feasible == (prob.status == "optimal")
        if r.feasible:
            assert r.objective_value == pytest.approx(prob.value, rel=1e-6, abs=1e-8)
            checked += 1
    assert checked >= 3
