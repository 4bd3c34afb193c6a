"""Contact-force distribution for a given external wrench, and wrench resistance."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Optional, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._blas import pinned
from ..certificates import duality_gap, farkas_violation
from ..cones import ConeSpec, Layout, build_layout, cone_margins, dual_margins
from ..errors import GraspInputError, SolverError
from ..formulations import distribution_program, resistance_program
from ..formulations.distribution import OBJECTIVES, force_map
from ..grasp import Grasp
from ..program import SOLVED_LIKE, ConicProgram, ConicSolution
from .frame import normalise
from .common import Attempts, CheckFailed, project_kernel, rank_info, resolve, solve_checked
from .validate import as_float_array, positive_per_contact, wrench_vector

GAP_TOL = 1e-6
# a Farkas certificate without force limits may leave the dual cones by this much (relative, see
# wrench_certificate): it then rules out every balancing force with total normal force up to 1e7 |w|
CERT_RTOL = 1e-7
# rounding allowance, relative to the terms compared, for a certificate with force limits (exact otherwise)
CERT_ROUNDING = 1e-12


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
        certificate (SI, unit norm).  Without limits, ``c . (G f) >= 0`` for
        all admissible contact forces while ``c . w_ext > 0``, so no admissible
        forces balance ``w_ext``.  With normal-force limits,
        ``c . (G f) >= -sum_i f_max,i max(0, -dm_i)`` (``dm_i`` how far
        ``G_i' c`` lies inside contact ``i``'s dual cone) for admissible forces
        within the limits, and ``c . w_ext`` exceeds that sum.  The verdict
        does not depend on the objective.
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
    The program is built in the grasp's normalised frame
    (:func:`graspopt.analysis.frame.normalise`, the wrench mapped in), so the
    forces, objective and verdict do not depend on rigid motions or on the
    scale of the grasp, for the correspondingly moved and scaled wrench
    (``(f, t)`` at scale 1 is ``(f, s t)`` at scale ``s``).

    Parameters
    ----------
    grasp : Grasp
    wrench : array_like (6,) or (3,) planar
    objective : {"min_total_normal", "min_max_normal", "min_norm", "max_margin"}
        ``max_margin`` maximises the smallest distance ``f_n - ||f_t||/mu``
        to the cone boundary and needs ``max_normal_force``; a negative best
        margin means the wrench cannot be balanced (``feasible=False``, with
        the program's dual as the certificate).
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
    frame = normalise(grasp)
    layout = build_layout(frame.grasp, spec)
    w_s = layout.scale_wrench(frame.wrench_to_frame(wrench_vector(wrench, layout)))
    lim = _limits(layout, objective, max_normal_force, hand_jacobian, joint_torque_limits)
    stats = Attempts()
    x, resid, cert = _solve(layout, w_s, objective, lim, name, stats)
    if x is None:
        cert = None if cert is None else frame.dual_to_world(cert)
        return DistributionResult(False, None, None, None, float("nan"), float("nan"), None, cert, objective,
                                  stats.status, stats.backend, time.perf_counter() - t0, spec)
    forces = layout.world_forces(x)
    return DistributionResult(
        feasible=True, forces=forces, normal_forces=x[layout.normal_idx].copy(),
        torsion_moments=frame.torsion_to_world(layout.torsion_moments(x)) if layout.has_torsion else None,
        residual=resid,
        objective_value=_objective_value(layout, x, objective),
        joint_torques=None if lim.jacobian is None else lim.jacobian.T @ forces.ravel(), certificate=None,
        objective=objective, status=stats.status, backend=stats.backend, solve_time=time.perf_counter() - t0,
        cones=spec)


@dataclass(frozen=True)
class _Limits:
    """The optional limits of one call: normal forces (m,), and joint torques ``|J' R x| <= joint``."""

    normal: Optional[NDArray[np.float64]] = None
    jacobian: Optional[NDArray[np.float64]] = None    # J (d m, n_joints), world frame
    joint_map: Optional[NDArray[np.float64]] = None   # J' R (n_joints, n), local variables
    joint: Optional[NDArray[np.float64]] = None       # torque limits (n_joints,)


def _limits(layout: Layout, objective: str, max_normal_force: ArrayLike | None, hand_jacobian: ArrayLike | None,
            joint_torque_limits: ArrayLike | None) -> _Limits:
    """Validate the optional limits (GraspInputError naming the field)."""
    m, d = layout.m, layout.dim
    fmax = None if max_normal_force is None else positive_per_contact(max_normal_force, m, "max_normal_force")
    if objective == "max_margin" and fmax is None:
        raise GraspInputError("max_normal_force: required with objective='max_margin' (the margin is unbounded "
                              "without force limits)")
    if (hand_jacobian is None) != (joint_torque_limits is None):
        raise GraspInputError("hand_jacobian: give hand_jacobian and joint_torque_limits together")
    if hand_jacobian is None:
        return _Limits(fmax)
    J = as_float_array(hand_jacobian, "hand_jacobian")
    if J.ndim != 2 or J.shape[0] != m * d:
        raise GraspInputError(f"hand_jacobian: expected shape ({m * d}, n_joints), got {J.shape}")
    if not np.isfinite(J).all():
        raise GraspInputError("hand_jacobian: contains NaN or inf")
    # given together with hand_jacobian (checked above)
    jlim = positive_per_contact(cast("ArrayLike", joint_torque_limits), J.shape[1], "joint_torque_limits")
    return _Limits(fmax, J, J.T @ force_map(layout), jlim)


_Answer = tuple[Optional[NDArray[np.float64]], float, Optional[NDArray[np.float64]]]   # (x, residual, certificate)


def _solve(layout: Layout, w_s: NDArray[np.float64], objective: str, lim: _Limits, backend: str,
           stats: Attempts) -> _Answer:
    """Solve the distribution program: checked forces ``(x, residual, None)`` or ``(None, nan, c)``.

    ``c`` is the (SI, unit) wrench part of a Farkas certificate checked in numpy.  Whether ``w`` can be
    balanced does not depend on the objective, so when no solver certifies an answer for another
    objective, an infeasibility certificate from the ``min_total_normal`` program still decides it.
    """
    program = distribution_program(layout, w_s, objective, max_normal=lim.normal, joint_map=lim.joint_map,
                                   joint_limits=lim.joint)
    n = layout.n

    def check(sol: ConicSolution) -> _Answer:
        if sol.status in SOLVED_LIKE:
            if objective == "max_margin" and sol.x[n] < 0:
                # no forces inside the cones: the dual (objective s* < 0) is a Farkas certificate,
                # unless s* is zero up to the solver's accuracy (then the forces are checked)
                cert = _certificate(program, layout, sol.z, w_s, lim)
                if cert is not None:
                    return None, np.nan, cert
            return _checked_forces(program, layout, sol, w_s, lim)
        if sol.status in ("primal_infeasible", "almost_primal_infeasible"):
            cert = _certificate(program, layout, sol.z, w_s, lim)
            if cert is None:
                raise CheckFailed("Farkas certificate does not check")
            return None, np.nan, cert
        raise CheckFailed("solver did not finish")

    try:
        return solve_checked(program, backend, check, stats)
    except SolverError:
        if objective == "min_total_normal":
            raise
        x, _, cert = _solve(layout, w_s, "min_total_normal", lim, backend, stats)
        if x is not None:   # feasible, but the requested objective could not be certified: a solver failure
            raise
        return None, np.nan, cert


def _checked_forces(program: ConicProgram, layout: Layout, sol: ConicSolution, w_s: NDArray[np.float64],
                    lim: _Limits) -> _Answer:
    """The solver's forces, balanced to machine precision and checked in numpy (else CheckFailed)."""
    x = sol.x[:layout.n]
    ri = rank_info(layout)
    scale = max(float(np.sqrt(w_s @ w_s)), 1e-300)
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
    if lim.normal is not None and np.any(fn > lim.normal * (1 + 1e-8)):
        raise CheckFailed("normal-force limit exceeded")
    if lim.joint_map is not None and np.any(np.abs(lim.joint_map @ x) > cast("NDArray[np.float64]", lim.joint)
                                            * (1 + 1e-8)):
        raise CheckFailed("joint-torque limit exceeded")
    gap = duality_gap(program, sol.x, sol.z)
    if gap["gap"] > GAP_TOL or gap["dual"] > GAP_TOL * (1 + abs(gap["objective"])):
        raise CheckFailed(f"optimality not certified (gap {gap['gap']:.1e}, dual {gap['dual']:.1e})")
    return x, resid, None


def _certificate(program: ConicProgram, layout: Layout, z: NDArray[np.float64], w_s: NDArray[np.float64],
                 lim: _Limits) -> NDArray[np.float64] | None:
    """The SI unit wrench of a Farkas certificate from the dual ``z``, checked in numpy; None if it fails.

    Without joint limits the certificate is judged from its wrench part alone
    (:func:`wrench_certificate`: the other multipliers follow from it); with
    them, the whole ``z`` must pass :func:`~graspopt.certificates.farkas_violation`.
    """
    c = z[:layout.basis.shape[0]]
    if lim.joint_map is None:
        ok = wrench_certificate(layout, c, w_s, lim.normal)
    else:
        ok = farkas_violation(program, z) <= 1e-7
    return layout.unscale_wrench(c) if ok else None


def wrench_certificate(layout: Layout, c: NDArray[np.float64], w_s: NDArray[np.float64],
                       max_normal: NDArray[np.float64] | None = None,
                       nu: NDArray[np.float64] | None = None) -> bool:
    """Whether the wrench ``c`` (scaled basis) proves that no admissible forces balance ``w_s``.

    For admissible local forces ``x`` (in the cones at ``nu``, default the
    grasp's own friction), ``c . (W x) = sum_i g_i . x_i >= sum_i dm_i f_n,i``
    with ``g_i = W_i' c`` and ``dm_i`` its :func:`~graspopt.cones.dual_margins`.
    Balance needs ``c . (W x) = -c . w``.  With normal-force limits ``f_max``
    the multipliers ``lam_i = max(0, -dm_i)`` of the limits close the Farkas
    system exactly, and the proof is ``c . w > sum_i lam_i f_max,i``.
    Without limits every ``dm_i`` must be ``>= 0`` up to :data:`CERT_RTOL`
    (relative to ``c . w / |w|``).  Decided in numpy; nothing from the solver
    is trusted but ``c`` itself.
    """
    norm = float(np.sqrt(c @ c))
    if not (np.isfinite(norm) and norm > 0):
        return False
    c = c / norm
    dm = dual_margins(layout, c, nu)
    push = float(c @ w_s)
    if not np.isfinite(dm).all() or not push > 0:
        return False
    if max_normal is None:
        return bool(max(0.0, -float(dm.min())) * float(np.sqrt(w_s @ w_s)) <= CERT_RTOL * push)
    need = float(max_normal @ np.maximum(0.0, -dm))
    return bool(push - need > CERT_ROUNDING * (abs(push) + float(max_normal @ np.abs(dm))))


def _objective_value(layout: Layout, x: NDArray[np.float64], objective: str) -> float:
    """The objective of checked forces, recomputed from them."""
    fn = x[layout.normal_idx]
    if objective == "min_total_normal":
        return float(fn.sum())
    if objective == "min_max_normal":
        return float(fn.max())
    if objective == "min_norm":
        return float((layout.world_forces(x) ** 2).sum() + ((layout.torsion_moments(x) / layout.gamma) ** 2).sum())
    return float(cone_margins(layout, x).min())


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
    resist that wrench at all.  Depends on the reference point.  Built in
    the grasp's normalised frame (:func:`graspopt.analysis.frame.normalise`)
    like :func:`distribute_forces`.
    """
    t0 = time.perf_counter()
    name, spec, _ = resolve(grasp, backend, cones, None)
    frame = normalise(grasp)
    layout = build_layout(frame.grasp, spec)
    u = wrench_vector(direction, layout, "direction")
    norm = math.hypot(*u.tolist())   # its squares neither underflow nor overflow
    if norm == 0:
        raise GraspInputError("direction: zero wrench direction")
    if norm == np.inf:
        u = u / float(np.abs(u).max())
        norm = math.hypot(*u.tolist())
    u_s = layout.scale_wrench(frame.wrench_to_frame(u / norm))
    k = 1.0
    if not frame.grasp_is_world:   # mapped, the unit world direction is k u_s with u_s a unit vector
        k = float(np.linalg.norm(u_s))
        u_s /= k
    program = resistance_program(layout, u_s)
    ri = rank_info(layout)
    n = layout.n
    stats = Attempts()

    def check(sol: ConicSolution) -> tuple[float, NDArray[np.float64], float]:
        if sol.status not in SOLVED_LIKE:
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
    moments = frame.torsion_to_world(layout.torsion_moments(x)) if layout.has_torsion else None
    return ResistanceResult(value=alpha / k, forces=layout.world_forces(x), torsion_moments=moments,
                            dual_bound=bound / k, status=stats.status, backend=stats.backend,
                            solve_time=time.perf_counter() - t0, cones=spec)
