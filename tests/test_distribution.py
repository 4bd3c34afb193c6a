"""Force distribution and wrench resistance: residuals, cones, cvxpy reference, certificates."""

import numpy as np
import pytest

import graspopt as go
from random_contacts import box_or_sphere

GRAVITY = np.array([0, 0, -9.81 * 0.2, 0, 0, 0])


def _ring(m, tilt=0.0, mu=0.5, model="point"):
    ang = 2 * np.pi * np.arange(m) / m
    n = np.stack([np.cos(ang) * np.cos(tilt), np.sin(ang) * np.cos(tilt), np.full(m, np.sin(tilt))], axis=1)
    return go.Grasp.from_arrays(0.05 * n, n, mu=mu, model=model, torsion=0.005)


def _random_grasp(rng, m):
    p = rng.normal(size=(m, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    return go.Grasp.from_arrays(0.05 * p, p + 0.3 * rng.normal(size=(m, 3)), mu=0.6)


def _inside_cones(g, f, slack=1e-8):
    fn = -(f * g.normals).sum(axis=1)
    ft = np.linalg.norm(f + fn[:, None] * g.normals, axis=1)
    return bool(np.all(fn >= -slack) and np.all(ft <= g.mu * fn + slack * (1 + fn)))


def _cvxpy_reference(g, w, objective, fmax=None):
    import cvxpy as cp

    mdl = go.to_cvxpy(g, wrench=w)
    cons = list(mdl.constraints)
    if fmax is not None:
        cons.append(mdl.normal_forces <= fmax)
    obj = {"min_total_normal": cp.sum(mdl.normal_forces), "min_max_normal": cp.max(mdl.normal_forces),
           "min_norm": cp.sum_squares(mdl.forces)}[objective]
    prob = cp.Problem(cp.Minimize(obj), cons)
    prob.solve(solver="CLARABEL")
    return prob.value


def test_symmetric_ring_closed_form():
    """3 fingers tilted 0.3 rad below the equator holding weight W: by symmetry each normal force is
    f_n with vertical balance 3 (f_n sin(t) + f_t cos(t)) = W and friction at the limit:
    with mu = 0.5 the minimal total normal force is W / (sin t + mu cos t)."""
    t, mu = 0.3, 0.5
    g = _ring(3, tilt=-t, mu=mu)
    r = go.distribute_forces(g, GRAVITY, objective="min_total_normal")
    W = 9.81 * 0.2
    assert r.feasible
    assert r.objective_value == pytest.approx(W / (np.sin(t) + mu * np.cos(t)), rel=1e-6)
    assert np.allclose(r.normal_forces, r.normal_forces[0], rtol=1e-5)


@pytest.mark.parametrize("objective", ["min_total_normal", "min_max_normal", "min_norm"])
def test_against_cvxpy_reference(objective):
    pytest.importorskip("cvxpy", reason='the cvxpy reference needs pip install "graspopt[cvxpy]"')
    rng = np.random.default_rng(3)
    done = 0
    while done < 8:
        g = _random_grasp(rng, int(rng.integers(3, 6)))
        r = go.distribute_forces(g, GRAVITY, objective=objective, max_normal_force=30.0)
        if not r.feasible:
            continue
        done += 1
        assert r.residual <= 1e-8
        net = g.grasp_map() @ r.forces.ravel()
        assert np.allclose(net, -GRAVITY, atol=1e-8 * 10)
        assert _inside_cones(g, r.forces)
        assert np.all(r.normal_forces <= 30.0 * (1 + 1e-8))
        ref = _cvxpy_reference(g, GRAVITY, objective, 30.0)
        assert r.objective_value <= ref * (1 + 1e-6) + 1e-9


def test_max_margin_needs_limits_and_respects_them():
    g = _ring(3, mu=0.5)
    with pytest.raises(go.GraspInputError, match="max_normal_force"):
        go.distribute_forces(g, GRAVITY, objective="max_margin")
    r = go.distribute_forces(g, GRAVITY, objective="max_margin", max_normal_force=10.0)
    assert r.feasible and np.all(r.normal_forces <= 10.0 * (1 + 1e-8))
    fn = r.normal_forces
    ft = np.linalg.norm(r.forces + fn[:, None] * g.normals, axis=1)
    assert (fn - ft / 0.5).min() == pytest.approx(r.objective_value, rel=1e-6)


def test_infeasible_gives_checked_certificate():
    """Two hard fingers cannot resist a torque about their common axis."""
    g = go.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], [[1, 0, 0], [-1, 0, 0]], mu=0.5)
    w = np.array([0, 0, 0, 0.1, 0, 0])
    r = go.distribute_forces(g, w)
    assert not r.feasible and r.certificate is not None
    c = r.certificate
    assert c @ w > 0
    # c . (G f) >= 0 for random admissible forces
    rng = np.random.default_rng(0)
    G = g.grasp_map()
    for _ in range(200):
        fn = rng.uniform(0, 1, size=2)
        t = rng.normal(size=(2, 3))
        t -= (t * g.normals).sum(axis=1, keepdims=True) * g.normals
        t *= (0.5 * fn * rng.uniform(0, 1, size=2) / np.linalg.norm(t, axis=1))[:, None]
        f = -fn[:, None] * g.normals + t
        assert c @ (G @ f.ravel()) >= -1e-9


def test_force_limit_infeasible():
    g = _ring(3, mu=0.5)
    r = go.distribute_forces(g, GRAVITY, max_normal_force=0.1)
    assert not r.feasible


def test_hand_jacobian_limits():
    """Each finger a 3-joint Cartesian finger (J = I): joint torques are the force components."""
    g = _ring(3, tilt=-0.3, mu=0.5)
    J = np.eye(9)
    free = go.distribute_forces(g, GRAVITY, objective="min_norm")
    lim = 0.8 * np.abs(free.forces).max()
    r = go.distribute_forces(g, GRAVITY, objective="min_norm", hand_jacobian=J,
                             joint_torque_limits=np.full(9, max(lim, 0.75)))
    if r.feasible:
        assert np.all(np.abs(r.joint_torques) <= max(lim, 0.75) * (1 + 1e-8))
        assert np.allclose(r.joint_torques, r.forces.ravel())
    with pytest.raises(go.GraspInputError, match="hand_jacobian"):
        go.distribute_forces(g, GRAVITY, hand_jacobian=np.eye(4), joint_torque_limits=np.ones(4))
    with pytest.raises(go.GraspInputError, match="joint_torque_limits"):
        go.distribute_forces(g, GRAVITY, hand_jacobian=J, joint_torque_limits=-np.ones(9))


def test_reference_point_matters_for_distribution_only():
    g = _ring(3, tilt=-0.3)
    g_off = go.Grasp.from_arrays(g.points, g.normals, mu=0.5, reference=[0.0, 0.0, 0.03])
    assert go.force_closure(g).margin == pytest.approx(go.force_closure(g_off).margin, rel=1e-7)
    # a pure force at the centroid vs the same force applied 3 cm higher (a different wrench)
    a = go.distribute_forces(g, [1.0, 0, 0, 0, 0, 0])
    b = go.distribute_forces(g_off, [1.0, 0, 0, 0, 0, 0])
    assert a.feasible and b.feasible
    assert not np.allclose(a.forces, b.forces, atol=1e-6)


def test_bad_input():
    g = _ring(3)
    with pytest.raises(go.GraspInputError, match="wrench"):
        go.distribute_forces(g, [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(go.GraspInputError, match="wrench"):
        go.distribute_forces(g, [0, 0, 1])
    with pytest.raises(go.GraspInputError, match="objective"):
        go.distribute_forces(g, GRAVITY, objective="fastest")
    with pytest.raises(go.GraspInputError, match=r"max_normal_force\[1\]"):
        go.distribute_forces(g, GRAVITY, max_normal_force=[1.0, -1.0, 1.0])
    with pytest.raises(go.GraspInputError, match="direction"):
        go.wrench_resistance(g, np.zeros(6))


def test_wrench_resistance():
    """3 fingers on the equator, mu = 0.5: pushing down is resisted by friction only:
    alpha = mu * (total normal force 1) = 0.5 for a unit downward force."""
    g = _ring(3, mu=0.5)
    r = go.wrench_resistance(g, [0, 0, -1, 0, 0, 0])
    assert r.value == pytest.approx(0.5, rel=1e-6)
    assert r.dual_bound == pytest.approx(r.value, rel=1e-6)
    # inner pyramid resists less, outer more
    assert go.wrench_resistance(g, [0, 0, -1, 0, 0, 0], cones=("inner", 8)).value <= r.value + 1e-8
    assert go.wrench_resistance(g, [0, 0, -1, 0, 0, 0], cones=("outer", 8)).value >= r.value - 1e-8


def test_cached_structure_takes_each_grasps_own_numbers():
    """Programs are cached per structure (kinds, objective, options); the numbers (torsion in the
    min_norm weights and the cone rows, friction, geometry) must come from each grasp: two soft grasps of
    one structure, solved alternately, each match a cvxpy reference with their own torsion."""
    cp = pytest.importorskip("cvxpy", reason='the cvxpy reference needs pip install "graspopt[cvxpy]"')
    rng = np.random.default_rng(11)
    grasps = []
    for tors in (0.02, 0.002, 0.01):
        p = rng.normal(size=(3, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        grasps.append(go.Grasp.from_arrays(0.05 * p, p + 0.2 * rng.normal(size=(3, 3)), mu=rng.uniform(0.3, 0.9),
                                           model="soft", torsion=tors))
    for g in grasps + grasps[::-1]:
        r = go.distribute_forces(g, GRAVITY, objective="min_norm", max_normal_force=50.0)
        if not r.feasible:
            continue
        mdl = go.to_cvxpy(g, wrench=GRAVITY)
        tau = mdl.x[3::4]
        prob = cp.Problem(cp.Minimize(cp.sum_squares(mdl.forces) + cp.sum_squares(tau / g.torsion)),
                          list(mdl.constraints) + [mdl.normal_forces <= 50.0])
        prob.solve(solver="CLARABEL")
        assert r.objective_value == pytest.approx(prob.value, rel=1e-5, abs=1e-9)


# --- every call returns a certified answer (regressions from a seeded random sweep) ---------------------------

OBJECTIVES = ("min_total_normal", "min_max_normal", "min_norm", "max_margin")


def _sweep_case(rng):
    """2-6 contacts on a sphere (radial normals) or a box (face normals), point / soft / mixed models."""
    points, normals, model = box_or_sphere(rng, int(rng.integers(2, 7)))
    g = go.Grasp.from_arrays(points, normals, mu=float(rng.uniform(0.1, 1.0)), model=model, torsion=0.005)
    w = rng.normal(size=6) * np.array([1, 1, 1, 0.05, 0.05, 0.05]) * rng.uniform(0.1, 10)
    fmax = float(rng.uniform(1, 50)) if rng.random() < 0.5 else None
    return g, w, fmax


def _admissible_samples(rng, g, fmax, k=400):
    """Random admissible contact forces (m, 3) and soft torsional moments (m,), normal forces <= fmax,
    many on the cone boundary (where a wrong certificate shows first)."""
    models = np.broadcast_to(np.asarray(g.models), (g.m,))
    fn = rng.uniform(0, 1, size=(k, g.m)) * (fmax if fmax is not None else 100.0)
    t = rng.normal(size=(k, g.m, 3))
    t -= (t * g.normals).sum(axis=2, keepdims=True) * g.normals
    t /= np.linalg.norm(t, axis=2, keepdims=True)
    edge = rng.uniform(0, 1, size=(k, g.m)) ** 0.2                      # how far out to the boundary
    split = rng.uniform(0, 1, size=(k, g.m))                          # soft: friction vs torsion share
    split = np.where(models == "soft", split, 1.0)
    fric = np.where(models == "frictionless", 0.0, g.mu * fn * edge * np.sqrt(split))
    tau = np.where(models == "soft", g.torsion * fn * edge * np.sqrt(1 - split), 0.0)
    tau *= rng.choice([-1.0, 1.0], size=tau.shape)
    f = -fn[..., None] * g.normals + fric[..., None] * t
    return f, tau


def _net_wrench(g, f, tau):
    """Net wrench of contact forces and soft torsional moments (about grasp.reference)."""
    r = g.points - g.reference
    force = f.sum(axis=-2)
    torque = np.cross(r, f).sum(axis=-2) - (tau[..., None] * g.normals).sum(axis=-2)
    return np.concatenate([force, torque], axis=-1)


def _assert_certified(rng, g, w, fmax, r):
    """A feasible answer balances w with forces in their cones (and limits); an infeasible one has a
    certificate c with c . (G f + w) > 0 for sampled admissible forces (so G f = -w is impossible)."""
    if r.feasible:
        fn = r.normal_forces
        assert np.allclose(_net_wrench(g, r.forces, r.torsion_moments if r.torsion_moments is not None
                                       else np.zeros(g.m)), -w, atol=1e-7 * max(1.0, fn.sum()))
        models = np.broadcast_to(np.asarray(g.models), (g.m,))
        ft = np.linalg.norm(r.forces + fn[:, None] * g.normals, axis=1)
        tau = r.torsion_moments if r.torsion_moments is not None else np.zeros(g.m)
        reach = np.where(models == "frictionless", 0.0, ft / g.mu)
        reach = np.where(models == "soft", np.hypot(reach, tau / np.where(g.torsion > 0, g.torsion, 1.0)), reach)
        assert np.all(fn >= -1e-8 * (1 + fn.sum())) and np.all(reach <= fn + 1e-7 * (1 + fn.sum()))
        if fmax is not None:
            assert np.all(fn <= fmax * (1 + 1e-8))
        return
    c = r.certificate
    assert c is not None and np.isfinite(c).all()
    f, tau = _admissible_samples(rng, g, fmax)
    assert np.all(_net_wrench(g, f, tau) @ c + c @ w > 0)


def test_random_sweep_every_call_certified():
    """200 seeded random grasps x 4 objectives: every call returns a certified answer, and the verdict
    does not depend on the objective.  max_margin used to raise SolverError ("a force leaves its cone")
    whenever the wrench could not be balanced (the program is then feasible with a negative margin),
    and min_norm on some infeasible two-contact grasps ("Farkas certificate does not check")."""
    rng = np.random.default_rng(20261221)
    infeasible = 0
    for _ in range(200):
        g, w, fmax = _sweep_case(rng)
        limit = fmax if fmax is not None else float(rng.uniform(1, 50))
        verdicts = set()
        for objective in OBJECTIVES:
            fm = limit if objective == "max_margin" else fmax
            r = go.distribute_forces(g, w, objective=objective, max_normal_force=fm)
            _assert_certified(rng, g, w, fm, r)
            if fm == fmax:
                verdicts.add(r.feasible)
        assert len(verdicts) == 1
        infeasible += not verdicts.pop()
    assert 50 < infeasible < 150   # both verdicts well represented


def test_max_margin_ring_closed_form_both_sides():
    """Three point fingers on the equator hold a weight W by friction alone: sum of vertical friction
    <= mu sum f_n <= 3 mu f_max.  So the weight is held iff f_max > W / (3 mu), and then the best margin
    is f_max - W / (3 mu) (every finger at its limit).  Below, max_margin used to raise SolverError."""
    g = _ring(3, mu=0.5)
    W = 9.81 * 0.2
    for fmax in (1.4, 2.0):
        r = go.distribute_forces(g, GRAVITY, objective="max_margin", max_normal_force=fmax)
        assert r.feasible and r.objective_value == pytest.approx(fmax - W / 1.5, rel=1e-6)
    rng = np.random.default_rng(1)
    for fmax in (0.1, 1.3):
        for objective in OBJECTIVES:
            r = go.distribute_forces(g, GRAVITY, objective=objective, max_normal_force=fmax)
            assert not r.feasible
            _assert_certified(rng, g, GRAVITY, fmax, r)


def test_max_margin_infeasible_without_reach():
    """Two hard fingers cannot resist a torque about their common axis, whatever the force limits."""
    g = go.Grasp.from_arrays([[0.05, 0, 0], [-0.05, 0, 0]], [[1, 0, 0], [-1, 0, 0]], mu=0.5)
    w = np.array([0, 0, 0, 0.1, 0, 0])
    r = go.distribute_forces(g, w, objective="max_margin", max_normal_force=10.0)
    assert not r.feasible
    _assert_certified(np.random.default_rng(2), g, w, 10.0, r)


def test_min_norm_infeasible_frictionless_and_soft_pair():
    """A frictionless and a soft contact on a box (rank 5 wrench basis): the wrench is out of reach.
    The QP solvers' Farkas rays for min_norm left A'z at 1e-6; the certificate is now judged from its
    wrench part c alone (W'c in the dual cones, c . w > 0), in numpy."""
    points = np.array([[0.03862136619205765, 0.004108163505065134, 0.02],
                       [-0.04, -0.01952854452922623, 0.016739474744636045]])
    normals = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
    g = go.Grasp.from_arrays(points, normals, mu=0.794003625504293, model=["frictionless", "soft"],
                             torsion=0.005, reference=[-0.0006893169039711745, -0.0077101905120805485,
                                                       0.01836973737231802])
    w = np.array([1.5718593181064553, -8.08154041896905, -3.0288323415753258, 0.2653364184791353,
                  -0.4491929741062567, 0.06781014610175687])
    rng = np.random.default_rng(3)
    for objective in ("min_norm", "min_total_normal", "min_max_normal"):
        r = go.distribute_forces(g, w, objective=objective)
        assert not r.feasible
        _assert_certified(rng, g, w, None, r)


def test_wrench_certificate_rejects_what_does_not_prove():
    """The numpy judge of Farkas certificates: the ring's certificate against a weight it cannot hold
    (f_max = 1.3 < W / (3 mu)) passes; the same wrench negated, tilted or judged against a limit that
    does hold the weight (f_max = 1.4) does not."""
    from graspopt.analysis.distribution import wrench_certificate
    from graspopt.cones import build_layout

    g = _ring(3, mu=0.5)
    lay = build_layout(g, "exact")
    w_s = lay.scale_wrench(GRAVITY)
    r = go.distribute_forces(g, GRAVITY, max_normal_force=1.3)
    c = r.certificate.copy()
    c[3:] *= lay.length   # back to the scaled basis (dual to torques divided by the torque scale)
    assert wrench_certificate(lay, c, w_s, np.full(3, 1.3))
    assert not wrench_certificate(lay, -c, w_s, np.full(3, 1.3))
    assert not wrench_certificate(lay, c, w_s, np.full(3, 1.4))
    tilt = c + 0.3 * np.array([1.0, 0, 0, 0, 0, 0])
    assert not wrench_certificate(lay, tilt, w_s, np.full(3, 1.3))
    # without limits the weight is held (friction alone, any f_n): nothing certifies infeasibility
    assert not wrench_certificate(lay, c, w_s, None)
