"""Force distribution and wrench resistance: residuals, cones, cvxpy reference, certificates."""

import numpy as np
import pytest

import graspopt as go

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
