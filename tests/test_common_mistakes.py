"""One test per common mistake of textbook grasp-analysis code that graspopt could repeat.

Where useful, the mistaken version is re-implemented here (``textbook_*``) and shown
to give the wrong answer on the example, while graspopt gives the right one:
each test would fail if graspopt made the same mistake.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

import graspopt as go
from graspopt import backends
from needs import needs

CERT_TOL = 1e-7


# =========================================================================== helpers
def unit(v) -> np.ndarray:
    """Normalise the last axis of ``v``."""
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle(a, b) -> float:
    """Angle between two nonzero vectors in radians (``atan2`` form, exact near 0 and pi)."""
    a, b = unit(a), unit(b)
    cross = abs(a[0] * b[1] - a[1] * b[0]) if a.shape[0] == 2 else np.linalg.norm(np.cross(a, b))
    return float(np.arctan2(cross, a @ b))


def tangents(n: np.ndarray) -> np.ndarray:
    """Orthonormal tangent basis of the unit vector ``n``: shape (2, 3), or (1, 2) in the plane."""
    if n.shape[0] == 2:
        return np.array([[-n[1], n[0]]])
    e = np.zeros(3)
    e[np.argmin(np.abs(n))] = 1.0
    t1 = unit(e - (e @ n) * n)
    return np.stack([t1, np.cross(n, t1)])


def wrench(p, ref, f, normal=None, tau: float = 0.0) -> np.ndarray:
    """Wrench ``(f, (p - ref) x f + tau (-n))``; planar: ``(f_x, f_y, torque_z)``."""
    r = np.asarray(p, float) - ref
    if f.shape[0] == 2:
        return np.array([f[0], f[1], r[0] * f[1] - r[1] * f[0]])
    return np.concatenate([f, np.cross(r, f) - tau * (0 if normal is None else normal)])


def pyramid_wrenches(grasp: go.Grasp, k: int, mu_scale: float = 1.0) -> np.ndarray:
    """Primitive wrenches of k-edge friction pyramids (edges on the cone surface), as columns.

    Contact ``i`` gets the unit-normal-force edges
    ``-n_i + mu_i (cos th_j t1 + sin th_j t2)``, ``th_j = 2 pi j / k`` (planar:
    the two edges ``-n_i +- mu_i t``; frictionless: ``-n_i`` alone).  This is the
    textbook construction.
    """
    cols = []
    for p, n, mu, model in zip(grasp.points, grasp.normals, grasp.mu * mu_scale, grasp.models):
        T = tangents(n)
        if model == "frictionless" or mu == 0:
            edges = [-n]
        elif T.shape[0] == 1:
            edges = [-n + mu * T[0], -n - mu * T[0]]
        else:
            th = 2 * np.pi * np.arange(k) / k
            edges = [-n + mu * (np.cos(a) * T[0] + np.sin(a) * T[1]) for a in th]
        cols += [wrench(p, grasp.reference, e) for e in edges]
    return np.stack(cols, axis=1)


def interior_lp(W: np.ndarray) -> tuple[float, int]:
    """``max t s.t. W lam = 0, 1'lam = 1, lam >= t`` (linprog) and ``rank W``.

    The correct criterion: the origin is interior to conv(W),
    i.e. the columns positively span R^D, iff ``t* > 0`` and ``rank W = D``.
    """
    D, N = W.shape
    cost = np.r_[np.zeros(N), -1.0]
    A_eq = np.zeros((D + 1, N + 1))
    A_eq[:D, :N] = W
    A_eq[D, :N] = 1.0
    A_ub = np.hstack([-np.eye(N), np.ones((N, 1))])
    res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(N), A_eq=A_eq, b_eq=np.r_[np.zeros(D), 1.0],
                  bounds=[(0, None)] * N + [(None, None)], method="highs")
    return (float(res.x[-1]) if res.status == 0 else -np.inf), int(np.linalg.matrix_rank(W, tol=1e-9))


def textbook_lp_accepts(W: np.ndarray) -> bool:
    """The textbook test: is ``W lam = 0, 1'lam = 1, lam >= 0`` feasible?

    That is ``0 in conv(W)`` -- true on the boundary as well as in the interior.
    """
    D, N = W.shape
    A_eq = np.vstack([W, np.ones((1, N))])
    res = linprog(np.zeros(N), A_eq=A_eq, b_eq=np.r_[np.zeros(D), 1.0], bounds=[(0, None)] * N,
                  method="highs")
    return res.status == 0


def textbook_positive_weights_criterion(W: np.ndarray) -> bool:
    """The textbook criterion: weights >= 0 summing to one, combination zero,
    and at least 6 of them strictly positive.

    Checked here through its strongest case: a zero combination with *every*
    weight strictly positive (``t* > 0`` in :func:`interior_lp`) and at least 6
    columns.  No rank condition: that is the mistake.
    """
    t, _ = interior_lp(W)
    return bool(t > 1e-9 and W.shape[1] >= 6)


def check_certificate(grasp: go.Grasp, c: np.ndarray, mu_scale: float = 1.0, count: int = 64) -> float:
    """Smallest ``c . w`` over sampled unit-normal-force wrenches of every (point/frictionless) cone.

    Samples evenly spaced rays on the surface of the cone of friction
    ``mu * mu_scale`` plus the normal itself; ``>= -CERT_TOL`` means ``c`` is a
    valid "cannot be resisted" certificate for that cone.
    """
    worst = np.inf
    for p, n, mu, model in zip(grasp.points, grasp.normals, grasp.mu * mu_scale, grasp.models):
        forces = [-n]
        if model != "frictionless" and mu > 0:
            T = tangents(n)
            if T.shape[0] == 1:
                forces += [-n + mu * T[0], -n - mu * T[0]]
            else:
                forces += [-n + mu * (np.cos(a) * T[0] + np.sin(a) * T[1])
                           for a in 2 * np.pi * np.arange(count) / count]
        worst = min(worst, min(float(c @ wrench(p, grasp.reference, f)) for f in forces))
    return worst


def check_witness(grasp: go.Grasp, res) -> None:
    """Witness forces are internal and strictly inside their (exact) cones."""
    f = np.asarray(res.forces)
    w = grasp.grasp_map() @ f.ravel()
    if res.torsion_moments is not None:
        w[3:] -= (res.torsion_moments[:, None] * grasp.normals).sum(axis=0)
    np.testing.assert_allclose(w, 0.0, atol=1e-8)
    fn = -np.einsum("ij,ij->i", grasp.normals, f)
    ft = np.linalg.norm(f + fn[:, None] * grasp.normals, axis=1)
    assert (fn > 0).all()
    for i, model in enumerate(grasp.models):
        tang = ft[i] / grasp.mu[i] if grasp.mu[i] > 0 else 0.0
        if model == "soft":
            tang = np.hypot(tang, res.torsion_moments[i] / grasp.torsion[i])
        assert tang < fn[i]


# The textbook example box : contacts at +-0.05 m on the x axis.
# Its normals pointed *into* the box; outward normals are the convention.
P1, P2 = np.array([0.05, 0.0, 0.0]), np.array([-0.05, 0.0, 0.0])
N1_OUT, N2_OUT = np.array([1.0, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0])


def antipodal_pair(model: str, mu: float = 0.5, d: int = 3) -> go.Grasp:
    """The textbook example box pair with outward normals (planar: first two coordinates)."""
    pts = np.stack([P1, P2])[:, :d]
    nrm = np.stack([N1_OUT, N2_OUT])[:, :d]
    return go.Grasp.from_arrays(pts, nrm, mu=mu, model=model, torsion=0.01 if model == "soft" else 0.0)


# =========================================================================== fingers push
def textbook_pulling_cone_contains(force, normal, mu) -> bool:
    """The textbook version: ``f = f_n n + f_t``, ``f_n >= 0`` with the *outward* n -- a pulling force."""
    return angle(normal, force) <= np.arctan(mu)


def pushing_cone_contains(force, normal, mu) -> bool:
    """The right cone: ``f = f_n (-n) + f_t``, ``f_n >= 0``, ``||f_t|| <= mu f_n``."""
    return angle(-np.asarray(normal), force) <= np.arctan(mu)


@pytest.mark.parametrize("model", ["point", "soft"])
def test_fingers_push(model):
    """A squeeze is an internal force of pushing fingers, not of pulling ones."""
    d = 2 if model == "point" else 3
    g = antipodal_pair(model, d=d)
    res = go.force_closure(g)
    assert res.is_force_closure
    check_witness(g, res)
    # the witness squeezes: contact 1 pushes towards contact 2 and vice versa
    dirn = unit(g.points[1] - g.points[0])
    assert res.forces[0] @ dirn > 0 and res.forces[1] @ dirn < 0
    for f, n in zip(res.forces, g.normals):
        assert -n @ f > 0                                  # pushes: along -n
        assert pushing_cone_contains(f, n, 0.5)
        assert not textbook_pulling_cone_contains(f, n, 0.5)   # the textbook cone rejects the squeeze


def test_certificate_sign_table_top():
    """Three fingers pushing up on the bottom face of an object (outward normal -z).

    They can hold the object against gravity (external force -z), but cannot
    resist a pull upwards.  So every valid certificate c (c . w >= 0 for all
    contact wrenches) has ``c . gravity <= 0``: it names the upward pull.  A
    pulling convention negates every contact wrench, hence the certificate,
    and would "prove" that gravity cannot be resisted.
    """
    pts = np.array([[1.0, 0.0, 0.0], [-0.5, 0.8, 0.0], [-0.5, -0.8, 0.0]])
    nrm = np.tile([0.0, 0.0, -1.0], (3, 1))
    g = go.Grasp.from_arrays(pts, nrm, mu=0.5)
    res = go.force_closure(g)
    assert not res.is_force_closure
    c = res.certificate
    assert check_certificate(g, c) >= -CERT_TOL
    gravity = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])  # through the reference (the centroid)
    lift = -gravity
    assert c @ gravity < -1e-3 and c @ lift > 1e-3
    # gravity really is resisted: the three fingers can push up with zero net torque
    G = g.grasp_map()
    f = np.tile([0.0, 0.0, 1.0 / 3.0], 3)
    np.testing.assert_allclose(G @ f + gravity, 0.0, atol=1e-12)
    # the pulling convention (equivalently: the normals flipped) gives the opposite certificate
    flipped = go.force_closure(go.Grasp.from_arrays(pts, -nrm, mu=0.5))
    assert flipped.certificate @ gravity > 1e-3


# =========================================================================== textbook antipodal code rejects perfect pair
def textbook_is_antipodal(p1, n1, p2, n2, mu, tol=1e-3) -> bool:
    """The textbook antipodal test, as printed (re-implemented).

    It checks ``angle(-n1, d)``, then ``angle(n2, -d)`` -- the theorem says
    ``angle(n2, d)`` -- and an opposition filter ``angle(n1, -n2) >= pi - 0.3``.
    """
    d = unit(np.asarray(p2, float) - np.asarray(p1, float))
    phi = np.arctan(mu)
    return bool(angle(-np.asarray(n1, float), d) <= phi + tol
                and angle(n2, -d) <= phi + tol
                and angle(n1, -np.asarray(n2, float)) >= np.pi - 0.3)


def theorem_is_antipodal(p1, n1, p2, n2, mu) -> bool:
    """The textbook's own theorem: ``angle(-n1, d) <= phi`` and ``angle(n2, d) <= phi``."""
    d = unit(np.asarray(p2, float) - np.asarray(p1, float))
    phi = np.arctan(mu)
    return bool(angle(-np.asarray(n1, float), d) <= phi and angle(n2, d) <= phi)


def test_textbook_antipodal_code_rejects_perfect_pair():
    mu = 0.5
    # as printed (normals into the box) and with outward normals: False both times
    assert textbook_is_antipodal(P1, -N1_OUT, P2, -N2_OUT, mu) is False
    assert textbook_is_antipodal(P1, N1_OUT, P2, N2_OUT, mu) is False
    # the theorem itself accepts the perfect pair
    assert theorem_is_antipodal(P1, N1_OUT, P2, N2_OUT, mu)
    # graspopt: the same pair with soft fingers is force closure (and planar point fingers too)
    for g in (antipodal_pair("soft"), antipodal_pair("point", d=2)):
        res = go.force_closure(g)
        assert res.is_force_closure and res.margin == pytest.approx(1.0, abs=1e-6)
        check_witness(g, res)


# =========================================================================== no opposition filter
def test_no_opposition_filter():
    """A high-friction pair whose normals are 100 degrees apart is still force closure.

    ``-n1`` is 40 degrees off the contact line one way, ``-n2`` 40 degrees off
    the other way: the normals are far from opposite (a ``pi - 0.3`` filter
    rejects the pair) but with mu = 1.5 (friction angle 56 degrees) the
    squeeze along the contact line is strictly inside both cones.
    """
    a = np.deg2rad(40.0)
    d = np.array([1.0, 0.0])
    in1 = np.array([np.cos(a), np.sin(a)])      # -n1, 40 deg from d
    in2 = np.array([-np.cos(a), np.sin(a)])     # -n2, 40 deg from -d, mirrored
    n1, n2 = -in1, -in2
    assert angle(n1, n2) < np.pi - 0.3          # the textbook filter (intended form) rejects it
    assert angle(-n1, d) < np.arctan(1.5) and angle(-n2, -d) < np.arctan(1.5)
    pts = np.array([[0.0, 0.0], [1.0, 0.0]])
    g = go.Grasp.from_arrays(pts, np.stack([n1, n2]), mu=1.5)
    res = go.force_closure(g)
    assert res.is_force_closure
    check_witness(g, res)
    # the same in 3-D with soft fingers
    g3 = go.Grasp.from_arrays(np.c_[pts, [0.0, 0.0]], np.c_[np.stack([n1, n2]), [0.0, 0.0]], mu=1.5,
                              model="soft", torsion=0.01)
    assert go.force_closure(g3).is_force_closure


# =========================================================================== two hard fingers never fc
@pytest.mark.parametrize("mu", [0.5, 10.0, 1e3])
def test_two_hard_fingers_never_fc(mu):
    """Antipodal (by the theorem) yet not force closure with point contacts, at any mu.

    Forces at p1 and p2 have no moment about the line through them, so the
    torque about that line cannot be resisted: the wrenches have rank 5 and
    the certificate is that pure torque.  Soft fingers resist it by torsion.
    """
    assert theorem_is_antipodal(P1, N1_OUT, P2, N2_OUT, mu)
    g = antipodal_pair("point", mu=mu)
    res = go.force_closure(g)
    assert not res.is_force_closure
    assert res.rank == 5
    assert res.margin <= res.tol
    c = res.certificate
    line = unit(P2 - P1)
    np.testing.assert_allclose(c[:3], 0.0, atol=1e-9)
    assert abs(c[3:] @ line) == pytest.approx(1.0, abs=1e-9)
    assert check_certificate(g, c) >= -CERT_TOL
    assert go.force_closure(antipodal_pair("soft", mu=mu)).is_force_closure


# =========================================================================== positive weights on a 5d set
def test_positive_weights_on_a_5d_set():
    """Eight primitive wrenches (4-edge pyramids on the antipodal pair) span only 5-D.

    With equal weights they sum to zero (the edges of each pyramid sum to
    4(-n_i), the two normals cancel, and every force at p_i has zero moment
    about the centroid on the same line), so the textbook criterion -- at least
    6 strictly positive weights -- says "force closure".  The rank is 5: it is not.
    """
    g = antipodal_pair("point", mu=0.5)
    W = pyramid_wrenches(g, 4)
    assert W.shape == (6, 8)
    np.testing.assert_allclose(W @ np.full(8, 1 / 8), 0.0, atol=1e-15)
    assert textbook_positive_weights_criterion(W)                 # the textbook criterion says yes
    t, rank = interior_lp(W)
    assert t > 0 and rank == 5                        # positive kernel, but rank 5: no
    for cones in ("exact", ("inner", 4), ("outer", 4)):
        res = go.force_closure(g, cones=cones)
        assert not res.is_force_closure and res.rank == 5


def test_lp_accepts_boundary():
    """``lam >= 0`` accepts a grasp with 0 on the boundary of conv(W).

    Planar pair, mu = 1: ``-n1`` is exactly 45 degrees off the contact line, so
    the squeeze runs along an edge of cone 1 (the planar cone is exactly its
    two edges).  0 is a convex combination of primitive wrenches, but only with
    zero weight on the other edges: on the boundary, not force closure.
    """
    g = go.Grasp.from_arrays([[0.0, 0.0], [1.0, 0.0]], [[-1.0, -1.0], [1.0, 0.0]], mu=1.0)
    W = pyramid_wrenches(g, 2)
    assert textbook_lp_accepts(W)                # the textbook LP: yes
    t, rank = interior_lp(W)
    assert rank == 3 and abs(t) <= 1e-9               # 0 on the boundary: t* = 0
    res = go.force_closure(g)
    assert res.on_boundary is True
    assert res.is_force_closure is False
    assert abs(res.margin) <= res.tol


# =========================================================================== three frictionless planar contacts never fc
def test_three_frictionless_planar_contacts_never_fc():
    """Three vectors cannot positively span R^3 (the planar wrench space); four can.

    Includes the textbook "well-placed" triangle: fingers pushing on the
    mid-edges of an equilateral triangle, offset along the edges as a
    pinwheel so that their wrenches are linearly independent.
    """
    rng = np.random.default_rng(6)
    cases = []
    # the pinwheel triangle: edge midpoints shifted along the edge, inward normals -n
    ang = np.pi / 2 + 2 * np.pi * np.arange(3) / 3
    out = np.stack([np.cos(ang), np.sin(ang)], axis=1)            # outward edge normals
    along = np.stack([-out[:, 1], out[:, 0]], axis=1)
    cases.append((0.5 * out + 0.2 * along, out))
    for _ in range(60):
        cases.append((rng.normal(size=(3, 2)), rng.normal(size=(3, 2))))
    for pts, nrm in cases:
        g = go.Grasp.from_arrays(pts, nrm, model="frictionless")
        res = go.force_closure(g)
        assert not res.is_force_closure
        assert check_certificate(g, res.certificate) >= -CERT_TOL
    W = pyramid_wrenches(go.Grasp.from_arrays(*cases[0], model="frictionless"), 1)
    assert np.linalg.matrix_rank(W) == 3                          # independent, yet not spanning
    # four frictionless contacts do suffice (pinwheel on a square)
    sq = go.Grasp.from_arrays([[1.0, 0.5], [-1.0, -0.5], [0.5, 1.0], [-0.5, -1.0]],
                              [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]], model="frictionless")
    res = go.force_closure(sq)
    assert res.is_force_closure
    check_witness(sq, res)


# =========================================================================== torques about the reference point
def textbook_grasp_map(points: np.ndarray) -> np.ndarray:
    """The textbook grasp map: blocks ``[I; [p_i]x]`` with the *absolute* positions."""
    cols = []
    for p in points:
        S = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
        cols.append(np.vstack([np.eye(3), S]))
    return np.hstack(cols)


def test_torques_about_the_reference_point():
    """The grasp map takes positions relative to one torque reference, in the force frame.

    Force closure does not depend on that point (nor on where the object frame
    is), but the wrench ``G f`` does: its torque is about ``grasp.reference``.
    """
    rng = np.random.default_rng(7)
    pts = rng.normal(size=(4, 3)) + [100.0, -50.0, 30.0]    # object far from the world origin
    nrm = (pts - pts.mean(axis=0)) + 0.3 * rng.normal(size=(4, 3))
    ref = np.array([99.0, -49.0, 31.0])
    g = go.Grasp.from_arrays(pts, nrm, mu=0.8, reference=ref)
    f = rng.normal(size=(4, 3))
    w = g.grasp_map() @ f.ravel()
    np.testing.assert_allclose(w[3:], np.cross(pts - ref, f).sum(axis=0), atol=1e-10)
    assert np.abs(textbook_grasp_map(pts) @ f.ravel() - w).max() > 1.0   # the textbook map: about the origin
    # the verdict and margin do not depend on the reference or on translating the object
    base = go.force_closure(g)
    for h in (go.Grasp.from_arrays(pts, nrm, mu=0.8),
              go.Grasp.from_arrays(pts - [100.0, -50.0, 30.0], nrm, mu=0.8, reference=[0.0, 0.0, 0.0])):
        res = go.force_closure(h)
        assert res.is_force_closure == base.is_force_closure
        assert res.margin == pytest.approx(base.margin, abs=1e-6)


# =========================================================================== min friction for pairs
def textbook_problem5_mu(theta1, theta2):
    """The textbook Problem 5: mu_min = tan(theta) (symmetric case), extended as max(tan)."""
    return max(np.tan(theta1), np.tan(theta2))


def test_min_friction_for_pairs():
    """max(tan theta1, tan theta2) is only the antipodal (squeeze) value.

    - Planar pairs, asymmetric angles: mu* = max(tan) exactly, not tan of one angle.
    - Two hard fingers in 3-D: the pair becomes antipodal at that value, but force
      closure never comes (rank 5): mu* = inf.
    - Two soft fingers with normals skew to the contact line: torsion lets the internal
      force tilt, so strictly less friction suffices than the textbook value.
    """
    t1, t2 = 0.5, 0.2
    d = np.array([1.0, 0.0])
    n1 = np.array([-np.cos(t1), np.sin(t1)])          # outward normal at the left contact
    n2 = np.array([np.cos(t2), np.sin(t2)])           # outward normal at the right contact
    g = go.Grasp.from_arrays([[-0.05, 0], [0.05, 0]], [n1, n2], mu=1.0)
    r = go.min_friction(g)
    assert r.mu == pytest.approx(textbook_problem5_mu(t1, t2), rel=2e-6)
    assert r.mu > np.tan(t2) * 1.5                    # the textbook single-contact value is not enough

    hard = go.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], [[1, 0, 0], [-1, 0, 0]], mu=1.0)
    assert go.min_friction(hard).mu == np.inf

    skew = 1.0
    n1 = np.array([np.cos(0.4), np.sin(0.4), 0.0])
    n2 = np.array([-np.cos(0.4), np.sin(0.4) * np.cos(skew), np.sin(0.4) * np.sin(skew)])
    soft = go.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], [n1, n2], mu=1.0, model="soft", torsion=0.01)
    rs = go.min_friction(soft)
    assert rs.mu < textbook_problem5_mu(0.4, 0.4) * (1 - 1e-3)
    assert go.force_closure(soft.with_mu(rs.mu * (1 + 1e-4)), tol=1e-9).is_force_closure


# =========================================================================== lp qp backends refuse exact cones
LP_ONLY = ["highs", "qpsolvers:osqp", "qpsolvers:daqp", "qpsolvers:highs"]


@pytest.mark.parametrize("name", LP_ONLY)
def test_lp_qp_backends_refuse_exact_cones(name):
    """A QP/LP solver cannot take second-order cones: exact cones with it are an input error."""
    if name not in go.available_backends():
        pytest.skip(f"{name} not installed")
    assert not backends.supports_soc(name)   # the backend's declaration (BackendInfo.cones)
    g = go.Grasp.from_arrays([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]],
                             [[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]], mu=0.5)
    with pytest.raises(go.GraspInputError, match="backend"):
        go.force_closure(g, backend=name)
    # the polyhedral approximation is fine, and agrees with the conic solver
    ref = go.force_closure(g, cones=("inner", 8))
    res = go.force_closure(g, backend=name, cones=("inner", 8))
    assert res.is_force_closure == ref.is_force_closure
    assert res.margin == pytest.approx(ref.margin, abs=1e-5)


@needs("highspy")
def test_exact_cones_never_reach_an_lp_solver(monkeypatch):
    """Registered LP-only backends are refused before any solve (a fake 'highs' that must not run)."""
    def fake_solve(program, **kwargs):
        raise AssertionError("an LP-only backend was handed a second-order-cone program")

    load = backends._load
    fake = backends.Backend(load("highs").info, fake_solve)
    monkeypatch.setattr(backends, "_load", lambda name: fake if name == "highs" else load(name))
    g = antipodal_pair("soft")
    with pytest.raises(go.GraspInputError, match="exact"):
        go.force_closure(g, backend="highs")
    assert backends.supports_soc("clarabel")


# =========================================================================== inner pyramid misses force closure
def test_inner_pyramid_misses_force_closure():
    """Generators on the cone surface give a pyramid *inside* the cone: it misses some FC grasps.

    Searching seeded random 3-finger grasps, we need one that is exact-cone
    force closure (checked through its witness) but not with 4-edge inner
    pyramids.  The inner-pyramid certificate is checked against the circular
    cone of friction ``mu cos(pi/4)`` -- inscribed in every inner 4-gon,
    whatever its orientation -- and must fail against the exact cone, which
    is exactly the part the pyramid leaves out.  Over the same sample, the
    outer pyramid never rejects an exact FC grasp.
    """
    rng = np.random.default_rng(10)
    found = 0
    fc = 0
    for _ in range(400):
        pts = unit(rng.normal(size=(3, 3)))
        nrm = pts + 0.8 * rng.normal(size=(3, 3))
        g = go.Grasp.from_arrays(pts, nrm, mu=rng.uniform(0.2, 1.0, size=3))
        exact = go.force_closure(g)
        if not exact.is_force_closure:
            continue
        fc += 1
        assert go.force_closure(g, cones=("outer", 4)).is_force_closure
        inner = go.force_closure(g, cones=("inner", 4))
        if inner.is_force_closure or exact.margin < 1e-3:
            continue
        found += 1
        check_witness(g, exact)
        c = inner.certificate
        assert check_certificate(g, c, mu_scale=np.cos(np.pi / 4)) >= -CERT_TOL
        assert check_certificate(g, c) < -1e-6
        if found >= 3:
            break
    assert found >= 3, (found, fc)
