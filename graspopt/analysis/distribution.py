"""Contact-force distribution for a given external wrench, and wrench resistance."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._blas import pinned
from ..certificates import duality_gap, farkas_violation
from ..cones import ConeSpec, build_layout, cone_margins
from ..errors import GraspInputError
from ..formulations import distribution_program, resistance_program
from ..formulations.distribution import OBJECTIVES, force_map
from ..grasp import Grasp
from ..program import ConicSolution
from .common import Attempts, CheckFailed, project_kernel, rank_info, resolve, solve_checked
from .validate import as_float_array, positive_per_contact, wrench_vector

GAP_TOL = 1e-6


@dataclass(frozen=True)
class DistributionResult:
    """Result of :func:`distribute_forces` (every field checked in numpy).

    Attributes
    ----------
    feasible : bool
    forces : ndarray (m, d) or None
        World-frame contact forces on the object, newtons.
    normal_forces : ndarray (m,) or None
        ``f_n,i = -n_i . f_i`` (newtons, >= 0).
    torsion_moments : ndarray (m,) or None
        Soft-finger torsional moments (N m), for grasps with soft contacts.
    residual : float
        ``||G f + w_ext|| / max(||w_ext||, sum f_n)`` with torques divided by
        the grasp's torque scale; <= 1e-8 for a returned solution.
    objective_value : float
        ``sum f_n`` (N), ``max f_n`` (N), ``||f||^2 + ||tau/torsion||^2`` (N^2)
        or the smallest margin ``f_n - ||f_t||/mu`` (N), per objective.
    joint_torques : ndarray (n_joints,) or None
        ``J' f`` when a hand Jacobian was given.
    certificate : ndarray (D,) or None
        When infeasible: the wrench part ``c`` of a checked Farkas
        certificate.  Without limits, ``c . (G f) >= 0`` for all admissible
        contact forces while ``c . w_ext > 0``, so no admissible forces balance
        ``w_ext``.
    """

    feasible: bool
    forces: Optional[NDArray[np.float64]]
    normal_forces: Optional[NDArray[np.float64]]
    torsion_moments: Optional[NDArray[np.float64]]
    residual: float
    objective_value: float
    joint_torques: Optional[NDArray[np.float64]]
    certificate: Optional[NDArray[np.float64]]
    objective: str
    status: str
    backend: str
    solve_time: float
    cones: tuple[str, int]


@pinned()
def distribute_forces(grasp: Grasp, wrench: ArrayLike, *, objective: str = "min_total_normal",
                      max_normal_force: ArrayLike | None = None, hand_jacobian: ArrayLike | None = None,
                      joint_torque_limits: ArrayLike | None = None, cones: ConeSpec = "exact",
                      backend: str | None = None) -> DistributionResult:
    """Contact forces that balance an external wrench.

    Solves ``G f = -w_ext`` with every contact force in its cone (see
    :mod:`graspopt.formulations.distribution`).  ``wrench`` is the external
    wrench applied to the object (e.g. gravity ``(0, 0, -m g, 0, 0, 0)``
    about a reference at the centre of mass), torques about
    ``grasp.reference``; the answer depends on that point.  SI units.

    Parameters
    ----------
    grasp : Grasp
    wrench : array_like (6,) or (3,) planar
    objective : {"min_total_normal", "min_max_normal", "min_norm", "max_margin"}
        ``max_margin`` maximises the smallest distance ``f_n - ||f_t||/mu``
        to the cone boundary and needs ``max_normal_force``.
    max_normal_force : float or array_like (m,), optional
        Upper limits on the normal forces (N).
    hand_jacobian : array_like (d*m, n_joints), optional
        Joint torques are ``tau = J' f`` for the stacked world-frame contact
        forces ``f``; requires ``joint_torque_limits`` (n_joints,) and adds
        ``|tau| <= joint_torque_limits``.
    cones, backend
        As in :func:`graspopt.force_closure`.

    Returns
    -------
    DistributionResult
    """
    t0 = time.perf_counter()
    name, spec, _ = resolve(grasp, backend, cones, None)
    if objective not in OBJECTIVES:
        raise GraspInputError(f"objective: unknown {objective!r}; use one of {OBJECTIVES}")
    layout = build_layout(grasp, spec)
    w = wrench_vector(wrench, layout)
    m, d = layout.m, layout.dim
    fmax = None if max_normal_force is None else positive_per_contact(max_normal_force, m, "max_normal_force")
    if objective == "max_margin" and fmax is None:
        raise GraspInputError("max_normal_force: required with objective='max_margin' (the margin is unbounded "
                              "without force limits)")
    jmap = jlim = J = None
    if (hand_jacobian is None) != (joint_torque_limits is None):
        raise GraspInputError("hand_jacobian: give hand_jacobian and joint_torque_limits together")
    if hand_jacobian is not None:
        J = as_float_array(hand_jacobian, "hand_jacobian")
        if J.ndim != 2 or J.shape[0] != m * d:
            raise GraspInputError(f"hand_jacobian: expected shape ({m * d}, n_joints), got {J.shape}")
        if not np.isfinite(J).all():
            raise GraspInputError("hand_jacobian: contains NaN or inf")
        # given together with hand_jacobian (checked above)
        jlim = positive_per_contact(cast("ArrayLike", joint_torque_limits), J.shape[1], "joint_torque_limits")
        jmap = J.T @ force_map(layout)
    w_s = layout.scale_wrench(w)
    program = distribution_program(layout, w_s, objective, max_normal=fmax, joint_map=jmap,
                                   joint_limits=jlim)
    n = layout.n
    stats = Attempts()
    scale = max(float(np.sqrt(w_s @ w_s)), 1e-300)

    def check(sol: ConicSolution) -> tuple[NDArray[np.float64] | None, float, NDArray[np.float64] | None]:
        if sol.status in ("solved", "almost_solved"):
            x = sol.x[:n]
            ri = rank_info(layout)
            resid0 = np.linalg.norm(layout.basis @ x + w_s)
            if ri.rank == layout.basis.shape[0] or resid0 > 1e-9 * max(scale, np.abs(x).sum()):
                x = project_kernel(ri, layout, x, -w_s)
            fn = x[layout.normal_idx]
            size = max(scale, float(np.abs(fn).sum()))
            resid = float(np.linalg.norm(layout.basis @ x + w_s)) / size
            if resid > 1e-8:
                raise CheckFailed(f"residual {resid:.1e}")
            if cone_margins(layout, x).min() < -1e-8 * size:
                raise CheckFailed("a force leaves its cone")
            if fmax is not None and np.any(fn > fmax * (1 + 1e-8)):
                raise CheckFailed("normal-force limit exceeded")
            if jmap is not None and np.any(np.abs(jmap @ x) > cast("NDArray[np.float64]", jlim) * (1 + 1e-8)):
                raise CheckFailed("joint-torque limit exceeded")
            gap = duality_gap(program, sol.x, sol.z)
            if gap["gap"] > GAP_TOL or gap["dual"] > GAP_TOL * (1 + abs(gap["objective"])):
                raise CheckFailed(f"optimality not certified (gap {gap['gap']:.1e}, dual {gap['dual']:.1e})")
            return x, resid, None
        if sol.status in ("primal_infeasible", "almost_primal_infeasible"):
            if farkas_violation(program, sol.z) > 1e-7:
                raise CheckFailed("Farkas certificate does not check")
            return None, np.nan, layout.unscale_wrench(sol.z[:layout.basis.shape[0]])
        raise CheckFailed("solver did not finish")

    x, resid, cert = solve_checked(program, name, check, stats)
    if x is None:
        return DistributionResult(False, None, None, None, float("nan"), float("nan"), None, cert, objective,
                                  stats.status, stats.backend, time.perf_counter() - t0, spec)
    fn = x[layout.normal_idx]
    forces = layout.world_forces(x)
    moments = layout.torsion_moments(x)
    if objective == "min_total_normal":
        value = float(fn.sum())
    elif objective == "min_max_normal":
        value = float(fn.max())
    elif objective == "min_norm":
        value = float((forces ** 2).sum() + ((moments / layout.gamma) ** 2).sum())
    else:
        value = float(cone_margins(layout, x).min())
    return DistributionResult(
        feasible=True, forces=forces, normal_forces=fn.copy(),
        torsion_moments=moments if layout.has_torsion else None, residual=resid,
        objective_value=value, joint_torques=None if J is None else J.T @ forces.ravel(), certificate=None,
        objective=objective, status=stats.status, backend=stats.backend, solve_time=time.perf_counter() - t0,
        cones=spec)


@dataclass(frozen=True)
class ResistanceResult:
    """Result of :func:`wrench_resistance`.

    Attributes
    ----------
    value : float
        Largest ``alpha`` such that the external wrench ``alpha * u`` (``u``
        the unit direction) is balanced with total normal force <= 1.
        Units: wrench magnitude per newton of total grip force.
    forces : ndarray (m, d)
        World-frame contact forces achieving it (total normal force <= 1).
    dual_bound : float
        Upper bound from the checked dual solution (``value`` to 1e-6).
    """

    value: float
    forces: NDArray[np.float64]
    torsion_moments: Optional[NDArray[np.float64]]
    dual_bound: float
    status: str
    backend: str
    solve_time: float
    cones: tuple[str, int]


@pinned()
def wrench_resistance(grasp: Grasp, direction: ArrayLike, *, cones: ConeSpec = "exact",
                      backend: str | None = None) -> ResistanceResult:
    """Largest external wrench along ``direction`` resisted with unit total normal force.

    ``max alpha s.t. G f + alpha u = 0, sum f_n <= 1, forces in cones`` with
    ``u = direction / ||direction||`` (an external wrench on the object,
    torques about ``grasp.reference``, SI).  Zero when the grasp cannot
    resist that wrench at all.  Depends on the reference point.
    """
    t0 = time.perf_counter()
    name, spec, _ = resolve(grasp, backend, cones, None)
    layout = build_layout(grasp, spec)
    u = wrench_vector(direction, layout, "direction")
    norm = float(np.linalg.norm(u))
    if norm == 0:
        raise GraspInputError("direction: zero wrench direction")
    u = u / norm
    u_s = layout.scale_wrench(u)
    program = resistance_program(layout, u_s)
    ri = rank_info(layout)
    n = layout.n
    stats = Attempts()

    def check(sol: ConicSolution) -> tuple[float, NDArray[np.float64], float]:
        if sol.status not in ("solved", "almost_solved"):
            raise CheckFailed("solver did not finish")
        alpha = max(float(sol.x[n]), 0.0)
        x = project_kernel(ri, layout, sol.x[:n], -alpha * u_s) if ri.rank == layout.basis.shape[0] else sol.x[:n]
        if np.linalg.norm(layout.basis @ x + alpha * u_s) > 1e-8 * max(1.0, alpha):
            raise CheckFailed("witness does not balance the wrench")
        if cone_margins(layout, x).min() < -1e-8 or x[layout.normal_idx].sum() > 1 + 1e-8:
            raise CheckFailed("witness violates cones or the force budget")
        gap = duality_gap(program, sol.x, sol.z)
        if gap["gap"] > GAP_TOL or gap["dual"] > GAP_TOL:
            raise CheckFailed(f"optimality not certified (gap {gap['gap']:.1e})")
        return alpha, x, float(program.b @ sol.z)  # min -alpha = max -b'z, so alpha* = b'z

    alpha, x, bound = solve_checked(program, name, check, stats)
    return ResistanceResult(value=alpha, forces=layout.world_forces(x),
                            torsion_moments=layout.torsion_moments(x) if layout.has_torsion else None,
                            dual_bound=bound, status=stats.status, backend=stats.backend,
                            solve_time=time.perf_counter() - t0, cones=spec)
