"""Minimum friction coefficient: closed forms, invariances, cone ordering, certificates."""

import numpy as np
import pytest

import graspopt as go
from graspopt.cones import build_layout
from random_contacts import box_or_sphere

REL = 1e-6


def _angle(a, b):
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    return float(np.arccos(np.clip(a @ b, -1, 1)))


def _check_bracket(r):
    assert r.lower <= r.mu
    assert r.mu - r.lower <= REL * r.mu + 1e-12


def test_planar_pair_closed_form():
    """Two planar point fingers: mu* = max(tan theta1, tan theta2).

    theta_i is the angle between the pushing direction -n_i and the segment
    towards the other contact (Nguyen's condition: force closure iff the
    segment lies strictly inside both friction cones).
    """
    rng = np.random.default_rng(0)
    for _ in range(40):
        p1 = rng.normal(size=2)
        p2 = p1 + rng.normal(size=2)
        d = (p2 - p1) / np.linalg.norm(p2 - p1)
        a1, a2 = rng.uniform(-1.2, 1.2, size=2)
        rot = lambda v, a: np.array([np.cos(a) * v[0] - np.sin(a) * v[1], np.sin(a) * v[0] + np.cos(a) * v[1]])
        n1 = rot(-d, a1)            # outward normal at 1 (pushing direction is -n1 ~ d)
        n2 = rot(d, a2)
        g = go.Grasp.from_arrays([p1, p2], [n1, n2], mu=0.5)
        r = go.min_friction(g)
        expect = max(np.tan(_angle(-n1, d)), np.tan(_angle(-n2, -d)))
        _check_bracket(r)
        assert r.mu == pytest.approx(expect, rel=2e-6)


def test_inclined_plane_wrench():
    """One contact on a slope of angle alpha holding a weight: mu* = tan(alpha)."""
    for alpha in (0.1, 0.4, 0.9):
        n = np.array([np.sin(alpha), -np.cos(alpha)])   # outward normal of the object's bottom face
        g = go.Grasp.from_arrays([[0.0, 0.0]], [n], mu=1.0, reference=[0.0, 0.0])
        r = go.min_friction(g, wrench=[0.0, -9.81, 0.0])
        _check_bracket(r)
        assert r.mu == pytest.approx(np.tan(alpha), rel=2e-6)
        # the witness balances the weight
        assert np.allclose(r.forces.sum(axis=0), [0.0, 9.81], atol=1e-7)


def _soft_pair(t1, t2, skew=0.0):
    """Soft fingers at (+-5 cm, 0, 0); normals tilted by t1, t2 in the xy-plane, n2 rotated by skew about x."""
    n1 = np.array([np.cos(t1), np.sin(t1), 0.0])
    n2 = np.array([-np.cos(t2), np.sin(t2) * np.cos(skew), np.sin(t2) * np.sin(skew)])
    return go.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], [n1, n2], mu=0.5, model="soft", torsion=0.01)


def test_soft_pair_coplanar_closed_form():
    rng = np.random.default_rng(1)
    for _ in range(15):
        t1, t2 = rng.uniform(-0.8, 0.8, size=2)
        r = go.min_friction(_soft_pair(t1, t2))
        _check_bracket(r)
        assert r.mu == pytest.approx(max(np.tan(abs(t1)), np.tan(abs(t2))), rel=2e-6)


def test_soft_pair_skew_below_antipodal_value():
    """For a skew soft pair torsion lets the squeeze tilt: mu* < max(tan)."""
    t1, t2, skew = 0.4, 0.4, 1.2
    g = _soft_pair(t1, t2, skew)
    r = go.min_friction(g)
    _check_bracket(r)
    bound = max(np.tan(t1), np.tan(t2))
    assert r.mu < bound * (1 - 1e-3)
    # reference: force closure just above, not just below (independent force-closure solves)
    assert go.force_closure(g.with_mu(r.mu * (1 + 1e-4)), tol=1e-9).is_force_closure
    assert not go.force_closure(g.with_mu(r.lower * (1 - 1e-4)), tol=1e-9).is_force_closure


def test_two_hard_fingers_need_infinite_friction():
    rng = np.random.default_rng(2)
    for _ in range(10):
        p = rng.normal(size=(2, 3))
        g = go.Grasp.from_arrays(p, [p[0] - p[1], p[1] - p[0]], mu=0.5)
        r = go.min_friction(g)
        assert r.mu == np.inf and r.certificate is not None


def _random_grasp(rng, m, model="point"):
    p = rng.normal(size=(m, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    n = p + 0.3 * rng.normal(size=(m, 3))
    return go.Grasp.from_arrays(0.05 * p, n, mu=0.5, model=model, torsion=0.005)


def _rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


@pytest.mark.parametrize("m", [3, 4])
def test_invariance_and_certificates(m):
    rng = np.random.default_rng(10 + m)
    done = 0
    while done < 6:
        g = _random_grasp(rng, m)
        r = go.min_friction(g)
        if not np.isfinite(r.mu):
            continue
        done += 1
        _check_bracket(r)
        # witness: internal forces inside every cone at mu (checked here, independently)
        f = r.forces
        fn = -(f * g.normals).sum(axis=1)
        ft = np.linalg.norm(f + fn[:, None] * g.normals, axis=1)
        assert np.all(fn > 0) and np.all(ft <= r.mu * fn * (1 + 1e-9))
        assert np.allclose(g.grasp_map() @ f.ravel(), 0, atol=1e-9)
        # rigid motion + scale + permutation
        R, t, s = _rotation(rng), rng.normal(size=3), rng.uniform(0.1, 10)
        perm = rng.permutation(m)
        g2 = go.Grasp.from_arrays(s * (g.points @ R.T + t)[perm], (g.normals @ R.T)[perm], mu=0.5)
        r2 = go.min_friction(g2)
        assert r2.mu == pytest.approx(r.mu, rel=5e-6)


def test_polyhedral_bounds_and_convergence():
    rng = np.random.default_rng(5)
    checked = 0
    while checked < 4:
        g = _random_grasp(rng, 3)
        exact = go.min_friction(g).mu
        if not np.isfinite(exact):
            continue
        checked += 1
        gaps = []
        for k in (4, 8, 16, 32):
            inner = go.min_friction(g, cones=("inner", k)).mu
            outer = go.min_friction(g, cones=("outer", k)).mu
            assert outer <= exact * (1 + 2e-6) and exact <= inner * (1 + 2e-6)
            gaps.append(inner - outer)
        assert all(b <= a * 1.0001 for a, b in zip(gaps, gaps[1:]))
        assert gaps[-1] < 0.01 * exact


def test_monotone_in_mu():
    rng = np.random.default_rng(6)
    for _ in range(5):
        g = _random_grasp(rng, 4)
        mu_star = go.min_friction(g).mu
        for mu in np.linspace(0.05, 2.0, 12):
            fc = go.force_closure(g.with_mu(mu)).is_force_closure
            if mu > mu_star * (1 + 1e-3):
                assert fc
            if mu < mu_star * (1 - 1e-3):
                assert not fc


def test_plateau_where_one_contact_idles():
    """s*(nu) = 0 on a whole interval: contacts 0 and 2 hold the object strictly inside their cones
    while contact 1 idles.  The interior-point duals there only certify the far end of the plateau
    (the pair's own limit, mu = 1.9495); the search used to stall with a 4.7e-4 gap and raise.
    Closed form: the certificate orthogonal to the pair's wrench columns, whose dual root at contact 1
    is 1/mu*."""
    points = np.array([[-0.03841820476597923, -0.003091956481018698, 0.0318509238120149],
                       [0.020520928193294666, 0.04556255786026375, 0.0017160499164541338],
                       [-0.03857760283813968, 0.00011406648392521383, -0.03180810506930589]])
    normals = np.array([[-0.7812642042973398, 0.40011500251631976, 0.4790973051948947],
                        [-0.2513094673314332, 0.9239997842289925, 0.28821511128732746],
                        [-0.6945233110499256, 0.27504067433662105, -0.6648232831878746]])
    g = go.Grasp.from_arrays(points, normals, mu=0.5)
    r = go.min_friction(g)
    lay = build_layout(g, "exact", common_friction=True)
    U = np.linalg.svd(lay.basis[:, [0, 1, 2, 6, 7, 8]])[0]
    c = U[:, -1]
    gc = c @ lay.basis[:, 3:6]
    gc = gc if gc[0] > 0 else -gc
    mu_closed = gc[0] / np.hypot(gc[1], gc[2])   # contact 1's dual cone holds W_1'c for mu <= this
    assert abs(r.mu / mu_closed - 1) < 1e-6 and r.lower <= mu_closed * (1 + 1e-12)
    assert r.gap < 1e-6
    # the pair alone holds from its antipodal value on (max tan of the angles to the pair's line), so
    # between that and mu* the margin is zero: a plateau, not force closure
    line = points[2] - points[0]
    mu_pair = max(np.tan(_angle(-normals[0], line)), np.tan(_angle(-normals[2], -line)))
    assert 1.9494 < mu_pair < mu_closed * (1 - 4e-4)
    assert not go.force_closure(g.with_mu(0.5 * (mu_pair + mu_closed))).is_force_closure
    assert go.force_closure(g.with_mu(r.mu * (1 + 1e-3)), tol=1e-9).is_force_closure


@pytest.mark.parametrize("index, upper", [(106, 2e-6), (703, 1e-3)])
def test_force_closure_for_every_positive_mu(index, upper):
    """Five hard fingers on a prism, force closure for every mu > 0 (or nearly) but not without friction:
    s*(nu) decays to zero as nu grows and no trial yields a certificate.  The search used to repeat
    one probe until it raised SolverError; now it settles mu = 0 with the frictionless program and
    returns the certified bracket [0, upper]."""
    from graspopt.problemfile import load_sampled

    p = load_sampled("point5")[index]
    g = p.grasp()
    r = go.min_friction(g)
    assert r.lower == 0.0 and 0.0 < r.mu < upper and r.gap == np.inf
    assert r.mu >= p.reference_values["mu_star"]
    assert r.certificate is not None   # not force closure at mu = 0 (five frictionless contacts)
    assert not go.force_closure(g.with_mu(0.0)).is_force_closure


@pytest.mark.parametrize("tilt, mu_star", [(0.0, 0.0), (-0.3, 0.0)])
def test_wrench_search_settles_zero_friction_with_clarabel_alone(monkeypatch, tilt, mu_star):
    """Holding a weight with a ring on (or below) the equator needs no friction (mu* = 0; on the
    equator only in the limit of infinite squeeze).  Without another backend to fall back on, the
    search used to stall at mu ~ 1e-5 and raise SolverError."""
    import graspopt.analysis.common as common

    monkeypatch.setattr(common, "_fallback", lambda name, exact: None)
    ang = 2 * np.pi * np.arange(3) / 3
    n = np.stack([np.cos(ang) * np.cos(tilt), np.sin(ang) * np.cos(tilt), np.full(3, np.sin(tilt))], axis=1)
    g = go.Grasp.from_arrays(0.05 * n, n, mu=0.5, reference=[0, 0, 0])
    w = np.array([0, 0, -1.962, 0, 0, 0])
    r = go.min_friction(g, wrench=w)
    assert r.mu == mu_star and r.lower == 0.0
    if r.forces is not None:   # the witness balances the weight (SI forces at the contacts)
        assert np.allclose(r.forces.sum(axis=0), -w[:3], atol=1e-6)


# --- a certified bracket every time (regressions: the search used to raise SolverError) ----------------------

def _assert_bracket_certified(g, r):
    """Both ends checked here, independently of graspopt's own checks.

    Witness at ``r.mu``: internal forces (zero net wrench) strictly inside every cone of friction
    ``r.mu``.  Certificate at ``r.lower``: a wrench ``c`` with ``c . w >= 0`` for every wrench ``w`` the
    contacts can apply with friction ``r.lower`` (per contact: ``g = c_f + c_t x r`` and the torsion
    part ``-c_t . n`` lie in the dual cone), so the external wrench ``c`` cannot be resisted there."""
    assert 0 < r.lower <= r.mu < np.inf
    models = np.broadcast_to(np.asarray(g.models), (g.m,))
    soft = models == "soft"
    f = r.forces
    tau = r.torsion_moments if r.torsion_moments is not None else np.zeros(g.m)
    torque = np.cross(g.points - g.reference, f).sum(axis=0) - (tau[:, None] * g.normals).sum(axis=0)
    assert np.allclose(f.sum(axis=0), 0, atol=1e-9) and np.allclose(torque, 0, atol=1e-10)
    fn = -(f * g.normals).sum(axis=1)
    ft = np.linalg.norm(f + fn[:, None] * g.normals, axis=1)
    twist = np.where(soft, tau / np.where(soft, g.torsion, 1.0), 0.0)

    def used(mu):   # how much of each cone the witness takes at friction mu (<= f_n: inside)
        return np.hypot(np.where(models == "frictionless", 0.0, ft / mu), twist)

    # on the boundary at mu itself (mu is the witness's own root), strictly inside above it
    assert np.all(fn > 0) and np.all(used(r.mu) <= fn * (1 + 1e-12)) and np.all(used(r.mu * (1 + 1e-6)) < fn)
    assert np.all(ft[models == "frictionless"] <= 1e-12)
    c = r.certificate
    gf = c[:3] + np.cross(c[3:], g.points - g.reference)
    gn = -(gf @ g.normals.T).diagonal()
    gt = np.linalg.norm(gf + gn[:, None] * g.normals, axis=1)
    gtau = -(g.normals @ c[3:])
    reach = np.hypot(np.where(models == "frictionless", 0.0, r.lower * gt), np.where(soft, g.torsion * gtau, 0.0))
    assert np.all(gn - reach >= -1e-9 * np.abs(c).max())


@pytest.mark.parametrize("cls, index, max_gap", [("mixed", 112, 2.1), ("mixed", 716, 1e-6), ("mixed", 718, 2e-4),
                                                 ("point8", 399, 1e-5)])
def test_sampled_plateaus_return_certified_brackets(cls, index, max_gap):
    """The four sampled problems where the search stopped narrowing and raised SolverError: plateaus of
    s*(1/mu) = 0 where a contact idles, and (mixed-0112) a point and a frictionless contact squeezing each
    other almost exactly, where the separating wrenches form a family that no solver resolves.  A certified
    bracket comes back (bisected with certified probes where Newton's search stalled) and holds the stored
    reference value."""
    from graspopt.problemfile import load_sampled

    p = load_sampled(cls)[index]
    g = p.grasp()
    r = go.min_friction(g)
    _assert_bracket_certified(g, r)
    assert r.gap == pytest.approx(r.mu / r.lower - 1) and r.gap <= max_gap
    ref = p.reference_values["mu_star"]
    assert r.lower * (1 - 1e-6) <= ref <= r.mu * (1 + 1e-6)


_BOX_GRASPS = {
    # random contacts on the faces of a 8 x 6 x 4 cm box (seeded sweep of 3000 grasps, 3 raised before)
    "mixed5": (["point", "point", "point", "soft", "frictionless"],
               [[0.012755025406941912, 0.00020383031412542606, 0.02],
                [-0.011544886376991395, -0.010456700250198667, 0.02],
                [-0.010210705477196314, -0.012740214780924655, -0.02],
                [0.04, 0.023285644896282383, 0.005417277906552873],
                [0.019831482912618492, -0.03, 0.002383133078306163]],
               [[0, 0, 1], [0, 0, 1], [0, 0, -1], [1, 0, 0], [0, -1, 0]]),
    "soft6": (["soft"] * 6,
              [[0.028892837122726, -0.03, -0.002721077911114067],
               [0.032120446395968866, -0.028945541583852933, 0.02],
               [-0.034099228010295635, -0.021941397670403755, 0.02],
               [-0.02090819513264016, -0.03, 0.00541683676591647],
               [0.004967472142920775, -0.03, 0.013979275050585134],
               [0.0012584835499921622, 0.03, 0.013011828650204315]],
              [[0, -1, 0], [0, 0, 1], [0, 0, 1], [0, -1, 0], [0, -1, 0], [0, 1, 0]]),
}
_SPHERE_POINT5 = (
    [[0.04348202523746765, 0.000692096327957984, -0.024674571605623752],
     [-0.04264142634622536, -0.0007356279584362457, 0.026099187931163795],
     [-0.01816357045480235, -0.019383900456568348, -0.04235975816058539],
     [0.012836142138435862, -0.02139186003224393, -0.04333153331423614],
     [0.026078038076481288, -0.03947103937507841, -0.01618557940676212]],
    [[0.869640504749353, 0.01384192655915968, -0.493491432112475],
     [-0.8528285269245071, -0.014712559168724914, 0.5219837586232758],
     [-0.36327140909604694, -0.38767800913136696, -0.8471951632117077],
     [0.2567228427687172, -0.4278372006448785, -0.8666306662847227],
     [0.5215607615296257, -0.7894207875015682, -0.32371158813524237]])


@pytest.mark.parametrize("name", ["mixed5", "soft6", "point5-sphere"])
def test_random_stalls_return_certified_brackets(name):
    """Three of 3000 random grasps (contacts on a box or a sphere, exact surface normals) where Newton's
    search stalled (mu* 0.066, 0.0041, 0.0068: nearly antipodal pairs) and raised SolverError.  Now the
    certified bisection closes the bracket to the solvers' resolution (gap below 1e-5), and independent
    force-closure verdicts agree just outside it."""
    if name == "point5-sphere":
        points, normals = _SPHERE_POINT5
        g = go.Grasp.from_arrays(points, normals, mu=0.5)
    else:
        models, points, normals = _BOX_GRASPS[name]
        g = go.Grasp.from_arrays(points, normals, mu=0.5, model=models, torsion=0.005)
    r = go.min_friction(g)
    _assert_bracket_certified(g, r)
    assert r.gap < 1e-5
    assert go.force_closure(g.with_mu(r.mu * (1 + 1e-3)), tol=1e-9).is_force_closure
    assert not go.force_closure(g.with_mu(r.lower * (1 - 1e-3)), tol=1e-9).is_force_closure


def test_random_box_and_sphere_grasps_always_certified():
    """Seeded sweep: 3-6 contacts on a box or a sphere (exact surface normals), point / soft / mixed
    models.  Every call returns (no SolverError), and every finite bracket passes the independent checks."""
    rng = np.random.default_rng(3)
    finite = 0
    for _ in range(60):
        points, normals, model = box_or_sphere(rng, int(rng.integers(3, 7)))
        g = go.Grasp.from_arrays(points, normals, mu=0.5, model=model, torsion=0.005)
        r = go.min_friction(g)
        if 0 < r.lower and np.isfinite(r.mu):
            finite += 1
            _assert_bracket_certified(g, r)
            assert r.gap < 1e-4
    assert finite >= 20
