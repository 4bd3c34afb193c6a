"""Wrench-space quality metrics: closed forms, certified bounds, invariances, input errors.

Conventions (graspopt.grasp): outward normals, a finger pushes along ``-n``,
unit normal force per contact, torques about ``grasp.reference``; every
wrench-space metric divides torques by ``torque_scale = L`` (default: the
largest contact distance from the reference).  The L1 grasp wrench space is
``conv({0} u S_1 u ... u S_m)`` (total normal force <= 1), the L-infinity one
is the Minkowski sum of the ``conv({0} u S_i)`` (each normal force <= 1).

Independent checks here do not use graspopt's internals: hulls are built
with scipy directly, witness forces are checked against the grasp map and
the friction cones in numpy.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull, QhullError

import graspopt as go
from graspopt.errors import GraspInputError, SolverError


# =========================================================================== helpers
def random_grasp(rng, m=3, mu=0.5, model="point", torsion=0.01, fc=True, radius=0.05):
    """A random grasp on a sphere (normals perturbed); force closure when ``fc``."""
    while True:
        p = rng.normal(size=(m, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        g = go.Grasp.from_arrays(radius * p, p + 0.25 * rng.normal(size=(m, 3)), mu=mu, model=model,
                                 torsion=torsion)
        if go.force_closure(g).is_force_closure == fc:
            return g


def rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def rotated(g, R, shift=np.zeros(3)):
    return go.Grasp.from_arrays(g.points @ R.T + shift, g.normals @ R.T, mu=g.mu, model=g.models,
                                torsion=g.torsion, reference=R @ g.reference + shift)


def planar_antipodal(mu, a=0.05):
    return go.planar.grasp([[a, 0.0], [-a, 0.0]], [[1.0, 0.0], [-1.0, 0.0]], mu=mu)


def pinwheel(b, size=1.0):
    """12 frictionless contacts, two per face of the cube [-1, 1]^3 (see TestClosedForms.test_pinwheel)."""
    P = [(1, b, 0), (1, -b, 0), (-1, 0, b), (-1, 0, -b), (0, 1, b), (0, 1, -b),
         (b, -1, 0), (-b, -1, 0), (b, 0, 1), (-b, 0, 1), (0, b, -1), (0, -b, -1)]
    N = [(1, 0, 0)] * 2 + [(-1, 0, 0)] * 2 + [(0, 1, 0)] * 2 + [(0, -1, 0)] * 2 + [(0, 0, 1)] * 2 + [(0, 0, -1)] * 2
    return go.Grasp.from_arrays(size * np.array(P, float), np.array(N, float), model="frictionless", mu=0.0)


def soft_antipodal(mu, torsion, a=0.05):
    p = np.array([[a, 0, 0], [-a, 0, 0]])
    return go.Grasp.from_arrays(p, p / a, mu=mu, model="soft", torsion=torsion)


def primitive_wrenches(g, k, L):
    """Scaled wrenches (force, torque / L) of unit normal force along the k edges of every inscribed
    pyramid (edges at angles 2 pi j / k from the first tangent of ``Grasp.frames``), by hand."""
    out = []
    th = 2 * np.pi * np.arange(k) / k
    for p, n, mu, R in zip(g.points - g.reference, g.normals, g.mu, g.frames()):
        t1, t2 = R[:, 1], R[:, 2]
        for c, s in zip(np.cos(th), np.sin(th)):
            f = -n + mu * (c * t1 + s * t2)
            out.append(np.concatenate([f, np.cross(p, f) / L]))
    return np.array(out)


def inradius(points):
    """Smallest facet offset of scipy's hull (origin inside), with a joggle if qhull needs it."""
    try:
        h = ConvexHull(points)
    except QhullError:
        h = ConvexHull(points, qhull_options="QJ")
    return float((-h.equations[:, -1]).min())


def check_witness(g, wrench_ext, F, tau=None, tol=1e-7):
    """``F`` (m, d) balances the external wrench, lies in the exact cones, total normal force <= 1."""
    G = g.grasp_map()
    w = G @ F.ravel()
    if tau is not None:
        w[3:] += -(g.normals * tau[:, None]).sum(axis=0)
    assert np.linalg.norm(w + wrench_ext) <= tol * max(1.0, np.linalg.norm(wrench_ext))
    fn = -(F * g.normals).sum(axis=1)
    ft = F + fn[:, None] * g.normals
    assert fn.min() >= -tol
    assert fn.sum() <= 1 + tol
    lim = np.where(np.array([m == "frictionless" for m in g.models]), 0.0, g.mu) * fn
    assert (np.linalg.norm(ft, axis=1) <= lim + tol).all()


# =========================================================================== closed forms
class TestClosedForms:
    def test_planar_antipodal_L1(self):
        """Two planar contacts at (+-a, 0), normals (+-1, 0), friction mu, torque scale L.

        Scaled wrench (f_x, f_y, tau/L) of contact 1 (pushes along -x) with unit normal force and
        tangential force t in [-mu, mu]: (-1, t, rho t) with rho = a / L (torque a t about the
        origin, the centroid); contact 2: (1, t, -rho t).  The L1 space is the hull of the four
        end points (-1, mu, rho mu), (-1, -mu, -rho mu), (1, mu, -rho mu), (1, -mu, rho mu): the
        alternating tetrahedron of the box [-1, 1] x [-mu, mu] x [-rho mu, rho mu].  In box-normalised
        coordinates (x, y / mu, z / (rho mu)) it is the regular tetrahedron with vertices of coordinate
        product -1, whose faces are -v . X = 1 for its vertices v; so in the original coordinates every
        face has the normal (v_x, v_y / mu, v_z / (rho mu)) (signs +-1) and distance
        1 / sqrt(1 + 1/mu^2 + 1/(rho mu)^2) from the origin.  All four faces are equidistant, so

            epsilon_L1 = 1 / sqrt(1 + 1/mu^2 + 1/(rho mu)^2)    (= mu / sqrt(mu^2 + 2) for L = a).

        Planar cones are exactly polyhedral, so the exact and pyramid values coincide.
        """
        for mu in (0.2, 0.5, 1.0):
            for L in (None, 0.05, 0.1, 0.02):
                g = planar_antipodal(mu)
                rho = 1.0 if L is None else 0.05 / L
                want = 1.0 / np.sqrt(1 + 1 / mu**2 + 1 / (rho * mu) ** 2)
                q = go.quality.epsilon(g, torque_scale=L)
                assert q.lower <= want * (1 + 1e-9) and want <= q.upper * (1 + 1e-9)
                assert q.upper - q.lower <= 1e-3 * q.upper
                assert q.value == pytest.approx(want, rel=1e-3)
                assert go.quality.epsilon(g, torque_scale=L, cones=("inner", 8)).value == pytest.approx(want, rel=1e-9)

    def test_planar_antipodal_Linf(self):
        """Same grasp, L-infinity space, L = a: h(u) = max(0, h_1) + max(0, h_2) with
        h_1 = -u_x + mu |u_y + u_z|, h_2 = u_x + mu |u_y - u_z|.  Take u_x >= 0 (symmetry).
        If h_1 <= 0 the value is u_x + mu |u_y - u_z| with u_x >= mu |u_y + u_z|; otherwise it is
        mu (|u_y + u_z| + |u_y - u_z|) = 2 mu max(|u_y|, |u_z|) with u_x <= mu |u_y + u_z|.  Both
        cases are minimised on the boundary u_x = mu |u_y + u_z|, u_y = u_z = s (the second case
        at u_y = u_z; the first at u_y - u_z = 0, since a linear function of (u_x, |u_y - u_z|)
        with positive coefficients on the ellipse arc is smallest at an end): u_x = 2 mu s,
        (4 mu^2 + 2) s^2 = 1 and the value 2 mu s, i.e.

            epsilon_Linf = mu / sqrt(mu^2 + 1/2).
        """
        for mu in (0.3, 0.5, 0.8):
            want = mu / np.sqrt(mu**2 + 0.5)
            q = go.quality.epsilon(planar_antipodal(mu), norm="Linf")
            assert q.lower <= want * (1 + 1e-9) <= q.upper * (1 + 2e-9)
            assert go.quality.epsilon(planar_antipodal(mu), norm="Linf", cones=("outer", 5)).value == \
                pytest.approx(want, rel=1e-9)

    def test_pinwheel(self):
        """12 frictionless contacts on the cube [-1, 1]^3: on face +x at (1, +-b, 0), on -x at (-1, 0, +-b),
        +y (0, 1, +-b), -y (+-b, -1, 0), +z (+-b, 0, 1), -z (0, +-b, -1).  With f = -n the torques
        p x f give the scaled wrenches (beta = b / L, L = sqrt(1 + b^2), all contacts at distance L)

            (-e_x, +-beta e_z), (e_x, +-beta e_y), (-e_y, +-beta e_x),
            (e_y, +-beta e_z), (-e_z, +-beta e_y), (e_z, +-beta e_x).

        For a unit u = (a, t) the support function is h = max(E_1..E_6) with E_1 = -a_1 + beta|t_3|,
        E_2 = a_1 + beta|t_2|, E_3 = -a_2 + beta|t_1|, E_4 = a_2 + beta|t_3|, E_5 = -a_3 + beta|t_2|,
        E_6 = a_3 + beta|t_1|.  Let M = h(u).  Pairs give |a_i| <= M, so ||a||^2 <= 3 M^2, and
        beta|t_3| <= s_1 = M - max(-a_1, a_2), beta|t_2| <= s_2 = M - max(a_1, -a_3),
        beta|t_1| <= s_3 = M - max(-a_2, a_3).  Since max(-a_1, a_2) + max(a_1, -a_3) >= 0 (take -a_1
        and a_1) and likewise for the other two pairs, s_i + s_j <= 2M with s >= 0, so
        s_1^2 + s_2^2 + s_3^2 <= 4 M^2 (the maximum of a convex function on that polytope is at a
        vertex: (2M, 0, 0) or (M, M, M)).  Hence 1 = ||a||^2 + ||t||^2 <= 3 M^2 + 4 M^2 / beta^2.
        Equality holds at u = (-e, -e, e, 0, 2e/beta, 0), where h = e; so

            epsilon_L1 = beta / sqrt(4 + 3 beta^2).
        """
        for b in (0.3, 0.5, 0.8):
            g = pinwheel(b)
            assert go.force_closure(g).is_force_closure
            beta = b / np.sqrt(1 + b * b)
            want = beta / np.sqrt(4 + 3 * beta**2)
            q = go.quality.epsilon(g)
            assert q.lower <= want * (1 + 1e-9) <= q.upper * (1 + 2e-9)
            # torque scale 1 m: beta = b; object 3 times larger with the default scale: unchanged
            assert go.quality.epsilon(g, torque_scale=1.0).value == pytest.approx(b / np.sqrt(4 + 3 * b * b), rel=1e-3)
            assert go.quality.epsilon(pinwheel(b, size=3.0)).value == pytest.approx(want, rel=1e-3)

    def test_soft_antipodal(self):
        """Two soft fingers at (+-a, 0, 0), normals +-e_x, friction mu, torsion gamma, L = a.

        Contact 1 (pushes along -x) with tangential force (t_y, t_z) and torsional moment tau about
        -e_x has the scaled wrench (-1, t_y, t_z, -tau/a, -t_z, t_y); contact 2: (1, t_y, t_z, tau/a,
        t_z, -t_y), with ||(t / mu, tau / gamma)|| <= 1.  Their support functions are
        h_1 = -u_1 + ||(mu (u_2 + u_6), mu (u_3 - u_5), c u_4)||, h_2 = u_1 + ||(mu (u_2 - u_6),
        mu (u_3 + u_5), c u_4)|| with c = gamma / a.  In the orthonormal coordinates
        p = (u_2 + u_6)/sqrt2, p' = (u_2 - u_6)/sqrt2, q = (u_3 - u_5)/sqrt2, q' = (u_3 + u_5)/sqrt2
        and with alpha = sqrt2 mu, R_1 = ||(alpha p, alpha q, c w)||, R_2 = ||(alpha p', alpha q', c w)||,
        w = u_4: h_1 = -u_1 + R_1, h_2 = u_1 + R_2.  At the minimum of max(h_1, h_2) both are equal,
        u_1 = (R_1 - R_2)/2 and the value is (R_1 + R_2)/2; the unit sphere reads
        F = (R_1 - R_2)^2/4 + (R_1^2 + R_2^2)/alpha^2 + (1 - c^2/mu^2) w^2 = 1.  For fixed R_1 + R_2 the
        smallest value needs the largest F; when gamma >= mu a the w^2 coefficient is <= 0, so w = 0
        and the problem is the planar one (epsilon = mu / sqrt(mu^2 + 2)); with less torsion w != 0
        helps and epsilon is smaller.
        """
        mu, a = 0.5, 0.05
        want = mu / np.sqrt(mu**2 + 2)
        # (rtol 1e-2: rotations about the x axis map the grasp to itself, so the weakest directions form
        # a continuum and a hull certificate at 1e-3 needs several hundred points)
        for gamma in (mu * a, 2 * mu * a):
            q = go.quality.epsilon(soft_antipodal(mu, gamma, a), rtol=1e-2)
            assert q.lower <= want * (1 + 1e-9) <= q.upper * (1 + 2e-9)
            assert q.upper == pytest.approx(want, rel=1e-6)   # the accelerator finds the minimum itself
        assert go.quality.epsilon(soft_antipodal(mu, 0.3 * mu * a, a), rtol=1e-2).upper < want * (1 - 1e-2)

    def test_ring_grasp_map(self):
        """Three point contacts at 120 deg on a circle of radius a in the xy-plane, normals radial, L = a.

        G G' = sum_i [I, [r_i]x / L; ...]: the force block is sum_i R_i R_i' = 3 I, the coupling block
        sum_i [n_i]x = [sum_i n_i]x = 0 and the torque block sum_i (I - n_i n_i') = diag(3/2, 3/2, 3).
        So the singular values are sqrt3 (four times) and sqrt(3/2) (twice): isotropy 1/sqrt2,
        smallest singular value sqrt(3/2), independent of a and mu > 0.
        """
        ang = 2 * np.pi * np.arange(3) / 3
        n = np.stack([np.cos(ang), np.sin(ang), np.zeros(3)], axis=1)
        for a, mu in ((0.05, 0.5), (2.0, 0.1)):
            g = go.Grasp.from_arrays(a * n, n, mu=mu)
            assert go.quality.isotropy(g).value == pytest.approx(1 / np.sqrt(2), rel=1e-12)
            r = go.quality.min_singular_value(g)
            assert r.value == pytest.approx(np.sqrt(1.5), rel=1e-12)
            assert np.allclose(r.singular_values, [np.sqrt(3)] * 4 + [np.sqrt(1.5)] * 2)

    def test_planar_volume_and_min_weight(self):
        """Planar antipodal grasp (see test_planar_antipodal_L1): the L1 space is the alternating
        tetrahedron of the box [-1,1] x [-mu,mu] x [-rho mu, rho mu], a third of the box:
        volume 8 rho mu^2 / 3.  Its radial function along +-e_x is 1, along +-e_y mu, along +-e_z
        rho mu (the faces -v.(x, y/mu, z/(rho mu)) = 1), so the min-weight radius is min(1, mu, rho mu)
        and the metric radius / sqrt3, below epsilon.
        """
        for mu, L in ((0.5, None), (0.8, 0.1)):
            g = planar_antipodal(mu)
            rho = 1.0 if L is None else 0.05 / L
            v = go.quality.volume(g, torque_scale=L)
            assert v.lower == pytest.approx(8 * rho * mu**2 / 3, rel=1e-9)
            assert v.upper == pytest.approx(8 * rho * mu**2 / 3, rel=1e-9)
            mw = go.quality.min_weight(g, torque_scale=L)
            assert mw.radius == pytest.approx(min(1.0, mu, rho * mu), rel=1e-6)
            assert mw.value <= go.quality.epsilon(g, torque_scale=L).lower * (1 + 1e-9)


# =========================================================================== bounds
class TestBounds:
    def test_bracket_high_resolution_pyramids(self):
        """inner k <= exact <= outer k (the pyramids lie inside / around the exact cones), a fine exact
        bracket lies between the k = 64 values, and the pyramid gap shrinks as k grows."""
        rng = np.random.default_rng(7)
        for m in (3, 4):
            g = random_grasp(rng, m)
            q = go.quality.epsilon(g)
            assert q.converged and q.upper - q.lower <= 1e-3 * q.upper
            gaps = []
            for k in (8, 16, 32, 64):
                qi = go.quality.epsilon(g, cones=("inner", k))
                qo = go.quality.epsilon(g, cones=("outer", k))
                assert qi.value <= q.upper * (1 + 1e-9)
                assert q.lower <= qo.value * (1 + 1e-9)
                gaps.append(qo.value - qi.value)
            # k = 64 pyramids are within ~1e-4 of the exact value: a bracket to 1e-5 lies between them
            fine = go.quality.epsilon(g, rtol=1e-5)
            assert qi.value <= fine.lower * (1 + 1e-9) and fine.upper <= qo.value * (1 + 1e-9)
            assert fine.lower <= q.upper and q.lower <= fine.upper
            assert all(b < a for a, b in zip(gaps, gaps[1:]))

    def test_pyramid_methods_agree_with_scipy(self):
        """The polyhedral value equals the smallest facet offset of scipy's hull of the primitive
        wrenches built by hand, with both methods (full hull, expanding polytope)."""
        rng = np.random.default_rng(11)
        g = random_grasp(rng, 3)
        L = go.quality.default_torque_scale(g)
        for k in (6, 12):
            want = inradius(primitive_wrenches(g, k, L))
            for method in ("hull", "epa"):
                assert go.quality.epsilon(g, cones=("inner", k), method=method).value == pytest.approx(want, rel=1e-7)

    def test_lower_bound_is_certified_by_an_independent_hull(self):
        """Every epsilon value is above the inradius of a fine inner polytope (points of the exact
        wrench sets) and the worst direction's support value equals the upper bound."""
        rng = np.random.default_rng(3)
        for model in ("point", "soft"):
            g = random_grasp(rng, 3, model=model)
            q = go.quality.epsilon(g)
            L = q.torque_scale
            # an independent upper bound: the support function in the reported direction, by hand
            u = q.direction
            h = []
            for p, n, mu, gam in zip(g.points - g.reference, g.normals, g.mu, g.torsion):
                a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
                t1 = np.cross(n, a) / np.linalg.norm(np.cross(n, a))
                t2 = np.cross(n, t1)
                col = lambda d: np.concatenate([d, np.cross(p, d) / L]) @ u
                gn, g1, g2 = col(-n), col(t1), col(t2)
                gt = np.concatenate([[mu * g1, mu * g2], [gam * (np.concatenate([np.zeros(3), -n / L]) @ u)]
                                                        if model == "soft" else []])
                h.append(gn + np.linalg.norm(gt))
            assert max(h) == pytest.approx(q.upper, rel=1e-9)
            if model == "point":
                assert inradius(primitive_wrenches(g, 24, L)) <= q.upper

    def test_linf_contains_l1(self):
        """Every point of the L1 space is in the L-infinity one: epsilon_L1 <= epsilon_Linf."""
        rng = np.random.default_rng(5)
        g = random_grasp(rng, 3)
        a, b = go.quality.epsilon(g), go.quality.epsilon(g, norm="Linf", rtol=1e-2)
        assert a.lower <= b.upper

    def test_rtol(self):
        rng = np.random.default_rng(8)
        g = random_grasp(rng, 4)
        for rtol in (1e-2, 1e-4):
            q = go.quality.epsilon(g, rtol=rtol)
            assert q.converged and q.upper - q.lower <= rtol * q.upper

    def test_max_iter_keeps_valid_bounds(self):
        rng = np.random.default_rng(9)
        g = random_grasp(rng, 4)
        full = go.quality.epsilon(g, rtol=1e-6)
        q = go.quality.epsilon(g, max_iter=1, rtol=1e-6)
        assert not q.converged and q.iterations == 1
        assert q.lower <= full.upper * (1 + 1e-9) and full.lower <= q.upper * (1 + 1e-9)


# =========================================================================== agreement with force closure
class TestForceClosureAgreement:
    def test_zero_iff_not_force_closure(self):
        rng = np.random.default_rng(0)
        seen = set()
        for i in range(24):
            m = 3 + i % 2
            p = rng.normal(size=(m, 3))
            p /= np.linalg.norm(p, axis=1, keepdims=True)
            g = go.Grasp.from_arrays(0.05 * p, p + 0.25 * rng.normal(size=(m, 3)), mu=0.5)
            for cones in ("exact", ("inner", 8), ("outer", 8)):
                fc = go.force_closure(g, cones=cones)
                q = go.quality.epsilon(g, cones=cones, rtol=1e-2)
                assert (q.value > 0) == fc.is_force_closure == q.is_force_closure
                seen.add(fc.is_force_closure)
                if not fc.is_force_closure:
                    assert q.value == q.lower == q.upper == 0.0
                    assert np.allclose(q.worst_wrench, fc.certificate)
                else:
                    assert q.lower > 0
        assert seen == {True, False}

    def test_two_point_fingers_are_never_force_closure(self):
        g = go.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], [[1, 0, 0], [-1, 0, 0]], mu=1.0)
        q = go.quality.epsilon(g)
        assert q.value == 0 and not q.is_force_closure
        assert go.quality.volume(g).value == 0.0
        assert go.quality.isotropy(g).value == 0.0 and go.quality.isotropy(g).rank == 5


# =========================================================================== invariance and scaling
class TestInvariance:
    def test_rotation(self):
        rng = np.random.default_rng(21)
        for model in ("point", "soft"):
            g = random_grasp(rng, 3, model=model)
            q = go.quality.epsilon(g)
            for _ in range(2):
                R = rotation(rng)
                r = go.quality.epsilon(rotated(g, R, shift=rng.normal(size=3)))
                assert r.lower <= q.upper * (1 + 1e-9) and q.lower <= r.upper * (1 + 1e-9)
                assert r.torque_scale == pytest.approx(q.torque_scale)
                assert go.quality.isotropy(rotated(g, R)).value == pytest.approx(go.quality.isotropy(g).value)
                assert go.quality.min_weight(rotated(g, R)).value <= r.upper * (1 + 1e-7)

    def test_scaling(self):
        """Scaling the grasp by s: invariant with the default torque scale; with a fixed L the torques
        grow by s, which is the same as the original grasp with torque scale L / s."""
        rng = np.random.default_rng(22)
        g = random_grasp(rng, 3)
        s = 4.0
        big = go.Grasp.from_arrays(s * g.points, g.normals, mu=g.mu)
        q, qb = go.quality.epsilon(g), go.quality.epsilon(big)
        assert qb.lower <= q.upper * (1 + 1e-9) and q.lower <= qb.upper * (1 + 1e-9)
        L = 0.03
        a, b = go.quality.epsilon(big, torque_scale=L), go.quality.epsilon(g, torque_scale=L / s)
        assert a.lower <= b.upper * (1 + 1e-9) and b.lower <= a.upper * (1 + 1e-9)
        assert go.quality.volume(big).lower == pytest.approx(go.quality.volume(g).lower, rel=1e-6)

    def test_worst_wrench_is_weak(self):
        """The grasp resists the worst wrench at most ``upper`` (scaled norm) with unit force."""
        rng = np.random.default_rng(23)
        g = random_grasp(rng, 3)
        q = go.quality.epsilon(g)
        w = q.worst_wrench
        L = q.torque_scale
        scaled_norm = np.linalg.norm(np.concatenate([w[:3], w[3:] / L]))
        r = go.wrench_resistance(g, w)   # largest |alpha| with alpha * w / ||w|| resisted at unit force
        assert r.value * scaled_norm <= q.upper * (1 + 1e-6)
        assert r.value * scaled_norm >= q.lower * (1 - 1e-6)


# =========================================================================== other metrics
class TestOtherMetrics:
    def test_volume_sandwich(self):
        rng = np.random.default_rng(31)
        g = random_grasp(rng, 3)
        v16, v32 = go.quality.volume(g, k=16), go.quality.volume(g, k=32)
        assert 0 < v16.lower <= v32.lower <= v32.upper
        assert v32.lower <= v16.upper and v16.lower <= v32.upper
        assert v32.upper - v32.lower < v16.upper - v16.lower
        pi = go.quality.volume(g, cones=("inner", 16))
        assert pi.value == pytest.approx(v16.lower, rel=1e-9) and pi.lower == pi.upper

    def test_min_weight_brackets_epsilon(self):
        rng = np.random.default_rng(32)
        for model in ("point", "soft"):
            g = random_grasp(rng, 3, model=model)
            q = go.quality.epsilon(g)
            mw = go.quality.min_weight(g)
            assert mw.value <= q.upper * (1 + 1e-7)
            assert mw.radius >= q.lower * (1 - 1e-7)
            assert mw.value == pytest.approx(mw.radius / np.sqrt(6))


# =========================================================================== task wrench spaces
class TestTask:
    def test_single_vertex_is_wrench_resistance(self):
        rng = np.random.default_rng(41)
        g = random_grasp(rng, 3)
        w = np.array([0.0, 0.0, -2.0, 0.01, 0.0, 0.005])
        t = go.quality.task_resistance(g, w[None])
        assert t.value == pytest.approx(go.wrench_resistance(g, w).value / np.linalg.norm(w), rel=1e-6)
        assert t.upper >= t.value * (1 - 1e-6)
        check_witness(g, t.value * w, t.forces[0])

    def test_polytope_is_min_over_vertices(self):
        rng = np.random.default_rng(42)
        g = random_grasp(rng, 4)
        V = rng.normal(size=(5, 6)) * np.array([1, 1, 1, 0.05, 0.05, 0.05])
        t = go.quality.task_resistance(g, V)
        single = [go.quality.task_resistance(g, v[None]).value for v in V]
        assert t.value == pytest.approx(min(single), rel=1e-6)
        assert t.forces.shape == (5, 4, 3)
        for v, F in zip(V, t.forces):
            check_witness(g, t.value * v, F)

    def test_planar_polytope(self):
        """Planar antipodal grasp (contacts at (+-a, 0)).  External (t, 0, 0): contact 1 pushes with
        f_n = t, so t <= 1.  External (0, t, 0): the x forces cancel (f_1 = f_2 = f), the torques
        a (s_1 - s_2) cancel (s_1 = s_2 = -t/2), friction needs t/2 <= mu f and the budget 2 f <= 1,
        so t <= mu.  Together: min(1, mu) = 0.5 for mu = 0.5."""
        g = planar_antipodal(0.5)
        assert go.quality.task_resistance(g, [[1.0, 0, 0]]).value == pytest.approx(1.0, rel=1e-7)
        assert go.quality.task_resistance(g, [[1.0, 0, 0], [0, 1.0, 0]]).value == pytest.approx(0.5, rel=1e-6)

    def test_ellipsoid_brackets(self):
        """The affine-policy SOCP is a lower bound; the 2r points c +- A e_k lie in the ellipsoid,
        so the polytope value there is an upper bound.  With c = 0 and A = diag(1, 1, 1, L, L, L) the
        ellipsoid is the unit ball of the scaled metric and its exact value is epsilon."""
        rng = np.random.default_rng(43)
        g = random_grasp(rng, 3)
        q = go.quality.epsilon(g)
        L = q.torque_scale
        E = go.quality.TaskEllipsoid(np.zeros(6), np.diag([1, 1, 1, L, L, L]))
        t = go.quality.task_resistance(g, E)
        assert t.kind == "ellipsoid"
        assert t.value <= q.upper * (1 + 1e-7) and t.upper >= q.lower * (1 - 1e-7)
        assert t.upper == pytest.approx(go.quality.min_weight(g).radius, rel=1e-6)
        # the policy, checked in numpy at random points of the ellipsoid (and on its surface)
        for _ in range(20):
            v = rng.normal(size=6)
            v /= np.linalg.norm(v) * (1 if rng.random() < 0.5 else 2)
            F = t.forces + t.force_gain @ v
            check_witness(g, t.value * (E.center + E.matrix @ v), F)

    def test_thin_ellipsoid_is_its_center(self):
        rng = np.random.default_rng(44)
        g = random_grasp(rng, 3)
        c = np.array([0.0, 0.0, -1.0, 0.0, 0.01, 0.0])
        t = go.quality.task_resistance(g, go.quality.TaskEllipsoid(c, 1e-9 * np.eye(6)[:, :2]))
        assert t.value == pytest.approx(go.quality.task_resistance(g, c[None]).value, rel=1e-5)


# =========================================================================== failures and input errors
class TestErrors:
    @pytest.fixture(scope="class")
    @classmethod
    def g(cls):
        return random_grasp(np.random.default_rng(50), 3)

    @pytest.mark.parametrize("kw, field", [
        (dict(norm="L3"), "norm"), (dict(norm=2), "norm"),
        (dict(torque_scale=-0.1), "torque_scale"), (dict(torque_scale=0.0), "torque_scale"),
        (dict(torque_scale=float("nan")), "torque_scale"), (dict(torque_scale="1"), "torque_scale"),
        (dict(torque_scale=True), "torque_scale"), (dict(rtol=0.0), "rtol"), (dict(rtol=1.5), "rtol"),
        (dict(max_iter=0), "max_iter"), (dict(method="fast"), "method"), (dict(method="hull"), "method"),
        (dict(cones=("inner", 2)), "cones"), (dict(backend="nope"), "backend"),
    ])
    def test_epsilon_arguments(self, g, kw, field):
        with pytest.raises(GraspInputError, match=field):
            go.quality.epsilon(g, **kw)

    def test_not_a_grasp(self):
        for fn in (go.quality.epsilon, go.quality.volume, go.quality.isotropy, go.quality.min_singular_value,
                   go.quality.min_weight):
            with pytest.raises(GraspInputError, match="grasp"):
                fn("grasp")

    @pytest.mark.parametrize("task, msg", [
        (np.zeros(6), "shape"), (np.ones((2, 5)), "shape"), (np.ones((0, 6)), "shape"),
        ([[1, 0, 0, 0, 0, float("nan")]], "NaN"), (np.zeros((3, 6)), "zero"), ("abc", "task"),
    ])
    def test_task_arrays(self, g, task, msg):
        with pytest.raises(GraspInputError, match=msg):
            go.quality.task_resistance(g, task)

    def test_task_ellipsoid(self, g):
        with pytest.raises(GraspInputError, match="matrix"):
            go.quality.TaskEllipsoid(np.zeros(6), np.eye(5))
        with pytest.raises(GraspInputError, match="center"):
            go.quality.TaskEllipsoid(np.zeros(4), np.eye(4))
        with pytest.raises(GraspInputError, match="finite"):
            go.quality.TaskEllipsoid(np.zeros(6), np.full((6, 1), np.inf))
        with pytest.raises(GraspInputError, match="dimension"):
            go.quality.task_resistance(planar_antipodal(0.5), go.quality.TaskEllipsoid(np.zeros(6), np.eye(6)))

    def test_other_arguments(self, g):
        with pytest.raises(GraspInputError, match="k"):
            go.quality.volume(g, k=2)
        with pytest.raises(GraspInputError, match="torque_scale"):
            go.quality.isotropy(g, torque_scale=-1)
        with pytest.raises(GraspInputError, match="torque_scale"):
            go.quality.min_weight(g, torque_scale=0)

    def test_qhull_failure_is_an_error_not_zero(self, g, monkeypatch):
        import graspopt.quality._hull as hull_mod

        def broken(*a, **k):
            raise QhullError("QH6154 simulated failure")

        monkeypatch.setattr(hull_mod, "ConvexHull", broken)   # the volume's hulls
        monkeypatch.setattr(hull_mod, "raw_hull", broken)     # epsilon's (facets only)
        with pytest.raises(SolverError, match="qhull"):
            go.quality.epsilon(g)
        with pytest.raises(SolverError, match="qhull"):
            go.quality.epsilon(g, cones=("inner", 8))
        with pytest.raises(SolverError, match="qhull"):
            go.quality.volume(g)

    def test_qhull_fallback_keeps_the_bounds(self, g, monkeypatch):
        """The first attempt fails: the retries (points shrunk towards the origin) still bracket epsilon."""
        import graspopt.quality._hull as hull_mod

        want = go.quality.epsilon(g)
        real = hull_mod.raw_hull

        def flaky(P, qhull_options=None):
            if qhull_options == "Q0":
                raise QhullError("QH6271 simulated topology error")
            return real(P, qhull_options=qhull_options)

        monkeypatch.setattr(hull_mod, "raw_hull", flaky)
        q = go.quality.epsilon(g)
        assert q.lower <= want.upper * (1 + 1e-9) and want.lower <= q.upper * (1 + 1e-9)

    def test_unchecked_hull_is_rejected(self, g, monkeypatch):
        """A hull whose facets do not close up fails the numpy check and is not used."""
        import graspopt.quality._hull as hull_mod

        monkeypatch.setattr(hull_mod, "check_hull", lambda h, P: "facets do not close up")
        with pytest.raises(SolverError, match="check failed"):
            go.quality.epsilon(g)


def test_synthesis_epsilon_objective():
    """objective='epsilon' scores candidates with the exact L1 epsilon and reports it."""
    from pathlib import Path

    mesh = Path(__file__).resolve().parents[1] / "problems" / "meshes" / "tm_fuze.obj"
    obj = go.ObjectMesh.load(mesh)
    r = go.synthesize_multifinger(obj, 3, mu=0.5, objective="epsilon", n_starts=4, n_iters=3, top_k=2, seed=2)
    assert r.grasps
    for s in r.grasps:
        eps = go.quality.epsilon(s.grasp, rtol=1e-2, torque_scale=0.5 * obj.size)
        assert s.scores["epsilon"] == pytest.approx(eps.value, rel=1e-9)
        assert (s.scores["epsilon"] > 0) == s.scores["force_closure"]
    vals = [s.scores["epsilon"] for s in r.grasps]
    assert vals[0] >= vals[-1] * (1 - 2e-2)


# =========================================================================== property test (planar, exact = polytope)
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), m=st.integers(2, 4), mu=st.floats(0.1, 1.0))
def test_planar_matches_hand_built_hull(seed, m, mu):
    """Planar friction cones are exactly two edges, so the L1 space is the hull of the 2m edge wrenches
    (f, tau / L) with unit normal force; epsilon must equal its inradius (or 0 without force closure)."""
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0, 2 * np.pi, m))
    p = np.stack([np.cos(ang), np.sin(ang)], axis=1) * 0.05
    n = p / 0.05 + 0.3 * rng.normal(size=(m, 2))
    g = go.planar.grasp(p, n, mu=mu)
    q = go.quality.epsilon(g)
    fc = go.force_closure(g)
    assert (q.value > 0) == fc.is_force_closure
    if not fc.is_force_closure:
        return
    L = q.torque_scale
    W = []
    for pi, ni, R in zip(g.points - g.reference, g.normals, g.frames()):
        for s in (1.0, -1.0):
            f = R[:, 0] + s * mu * R[:, 1]
            W.append([f[0], f[1], (pi[0] * f[1] - pi[1] * f[0]) / L])
    want = inradius(np.array(W))
    assert q.lower <= want * (1 + 1e-9) and want <= q.upper * (1 + 1e-9)


def test_metric_layout_does_not_reuse_the_cached_svd():
    """Layouts are cached on the grasp with their SVD; the metric layout has another basis, so its SVD
    must be its own (a stale one would mis-project forces in task_resistance)."""
    from graspopt.analysis.common import rank_info
    from graspopt.cones import build_layout
    from graspopt.quality._model import metric_layout

    ang = np.deg2rad([0.0, 120.0, 240.0])
    n = np.stack([np.cos(ang), np.sin(ang), np.full(3, 0.3)], axis=1)
    g = go.Grasp.from_arrays(0.05 * n, n, mu=0.6)
    lay = build_layout(g)
    rank_info(lay)                      # cached on the plain layout
    met = metric_layout(g, lay.cone_spec, 1.0)
    assert met.length == 1.0 and not np.allclose(met.basis, lay.basis)
    ri = rank_info(met)
    U, S, Vt = ri.U[:, :ri.rank], ri.S[:ri.rank], ri.Vt[:ri.rank]
    assert np.allclose(U * S @ Vt, met.basis, atol=1e-12)


def test_epsilon_counts_its_hull_work():
    """The planar antipodal L1 space is a tetrahedron (see TestClosedForms.test_planar_antipodal_L1): the
    full-hull method builds one hull of 4 facets and 4 vertices; the expanding polytope reports one hull
    build per round and at least 4 facets per build."""
    g = planar_antipodal(0.5)
    q = go.quality.epsilon(g, cones=("inner", 8), method="hull")
    assert (q.hull_builds, q.facets, q.points) == (1, 4, 4)
    e = go.quality.epsilon(g)
    assert e.hull_builds == e.iterations >= 1 and e.facets >= 4 * e.hull_builds


def test_raw_hull_has_convexhull_facets():
    """hull_facets reads qhull's facets without ConvexHull's volume and area: the same planes (as sets) and
    the same simplices, and the hull passes the numpy checks."""
    from scipy.spatial import ConvexHull

    from graspopt.quality._hull import check_hull, raw_hull

    P = np.random.default_rng(4).normal(size=(40, 6))
    a, b = raw_hull(P, "Q0"), ConvexHull(P, qhull_options="Q0")
    assert len(a.equations) == len(b.equations) > 100
    key = lambda h: sorted(map(tuple, np.round(h.equations, 9)))   # noqa: E731
    assert key(a) == key(b)
    assert sorted(map(tuple, np.sort(a.simplices, axis=1))) == sorted(map(tuple, np.sort(b.simplices, axis=1)))
    assert check_hull(a, P) == ""
