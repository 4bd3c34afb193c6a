"""Volume of the grasp wrench space, grasp-map singular values and the min-weight lower bound on epsilon.

Conventions as :mod:`graspopt.quality`: outward normals, SI, torques about
``grasp.reference`` divided by ``torque_scale`` (default: the largest contact
distance from the reference), unit normal force budget.  All three are
invariant under rotations of the grasp except the min-weight metric (it uses
the coordinate axes), and scale-invariant with the default torque scale.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._blas import pinned
from ..analysis.common import Attempts, resolve
from ..cones import ConeSpec
from ..errors import GraspInputError
from ..grasp import Grasp
from ._hull import hull
from ._model import WrenchModel, metric_layout, parse_torque_scale
from .task import solve_polytope


@dataclass(frozen=True)
class VolumeResult:
    """Volume of the L1 grasp wrench space ``conv({0} u S_1 u ... u S_m)`` (:func:`volume`).

    Conventions: outward normals, SI, torques about ``grasp.reference``
    divided by ``torque_scale``; wrenches of unit total normal force, so the
    volume (in units of (N/N)^D) is dimensionless.

    Attributes
    ----------
    value : float
        Exact cones: the midpoint of ``[lower, upper]``; pyramids: the exact polytope volume.
    lower, upper : float
        Certified bounds: the volumes of the hulls with ``("inner", k)`` and
        ``("outer", k)`` pyramids, which lie inside / contain the exact
        space (the gap shrinks like ``1/k^2``).
    k : int
    torque_scale : float
    cones : tuple
    """

    value: float
    lower: float
    upper: float
    k: int
    torque_scale: float
    cones: tuple[str, int]


@dataclass(frozen=True)
class GraspMapResult:
    """A singular-value metric of the scaled grasp map (:func:`isotropy`, :func:`min_singular_value`).

    Conventions: outward normals (a unit normal force acts along ``-n``), SI,
    torques about ``grasp.reference`` divided by ``torque_scale``.

    The grasp map ``G`` here has one column per transmitted contact
    component: the wrench (torque divided by ``torque_scale``) of a unit
    normal force, of unit tangential forces (point and soft contacts with
    friction) and, for soft fingers, of a unit torsional moment of
    ``torque_scale`` newton-metres (the column ``(0, -n)``).  Frictionless
    contacts contribute their normal column only.

    Attributes
    ----------
    value : float
    singular_values : ndarray (D,)
        Descending, zero-padded to the wrench dimension ``D``.
    rank : int
    torque_scale : float
    """

    value: float
    singular_values: NDArray[np.float64]
    rank: int
    torque_scale: float


@dataclass(frozen=True)
class MinWeightResult:
    """The min-weight metric (:func:`min_weight`), a certified lower bound on epsilon (L1).

    Conventions: outward normals, SI, torques about ``grasp.reference``
    divided by ``torque_scale``, coordinate axes of the world frame.

    Attributes
    ----------
    value : float
        ``radius / sqrt(D)``: ``value <= epsilon`` (L1, same cones and torque scale).
    radius : float
        The largest ``r`` such that each of the ``2 D`` scaled wrenches
        ``+- r e_k`` is produced by contact forces with total normal force
        <= 1; ``epsilon <= radius``.
    dual_bound : float
        The SOCP's dual bound on ``radius``.
    torque_scale : float
    cones : tuple
    status, backend : str
    solve_time : float
    """

    value: float
    radius: float
    dual_bound: float
    torque_scale: float
    cones: tuple[str, int]
    status: str
    backend: str
    solve_time: float


def _check_k(k: object) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 3:
        raise GraspInputError(f"k: expected an integer >= 3 (pyramid edges), got {k!r}")
    return int(k)


def _poly_volume(model: WrenchModel) -> tuple[float, float]:
    """(volume, shrink) of the hull of the origin and every primitive wrench; 0 when it is flat."""
    c, Z = model.primitives()
    P = np.vstack([np.zeros((1, model.D)), model.contact_points(c, Z)])
    sv = np.linalg.svd(P, compute_uv=False)
    if (sv > 1e-9 * sv[0]).sum() < model.D:
        return 0.0, 0.0
    h, shrink = hull(P, shrink_first=False, what="polyhedral grasp wrench space (volume)")
    return float(h.volume), shrink


@pinned(0)
def volume(grasp: Grasp, *, cones: ConeSpec = "exact", torque_scale: float | None = None, k: int = 16) -> VolumeResult:
    """Volume of the L1 grasp wrench space (total normal force <= 1).

    Exact cones: certified sandwich ``[vol(inner k-pyramid space), vol(outer
    k-pyramid space)]`` (qhull of ``m k + 1`` points each; ``k`` default 16,
    relative gap typically a few per cent at k = 16, shrinking like
    ``1/k^2``).  Pyramid cones: the exact polytope volume.  Zero when the
    space is flat (rank-deficient grasp).  Rotation-invariant for exact
    cones; scale-invariant with the default ``torque_scale``.

    Raises SolverError if qhull fails on every attempt.
    """
    _, spec, _ = resolve(grasp, None, cones, None)
    L = parse_torque_scale(torque_scale, grasp)
    if spec[0] != "exact":
        v, _ = _poly_volume(WrenchModel.build(grasp, spec, L))
        return VolumeResult(value=v, lower=v, upper=v, k=spec[1], torque_scale=L, cones=spec)
    k = _check_k(k)
    lo, _ = _poly_volume(WrenchModel.build(grasp, ("inner", k), L))
    hi, shrink = _poly_volume(WrenchModel.build(grasp, ("outer", k), L))
    hi /= (1.0 - shrink) ** grasp.wrench_dim  # the shrunk outer hull is at most this much smaller
    return VolumeResult(value=0.5 * (lo + hi), lower=lo, upper=hi, k=k, torque_scale=L, cones=spec)


def _singular_values(grasp: Grasp, torque_scale: float | None) -> tuple[NDArray[np.float64], int, float]:
    if not isinstance(grasp, Grasp):
        raise GraspInputError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    L = parse_torque_scale(torque_scale, grasp)
    lay = metric_layout(grasp, ("exact", 0), L)
    G = lay.basis.copy()
    G[:, lay.structure.torsion_var] *= L   # torsion measured in units of L newton-metres: column (0, -n)
    if lay.axis_scale is not None:     # unit forces along the frame axes (elliptic contacts scale t2)
        G /= lay.axis_scale
    D = G.shape[0]
    sv = np.zeros(D)
    s = np.linalg.svd(G, compute_uv=False)
    sv[:len(s)] = s[:D]
    rank = int((sv > 1e-9 * max(sv[0], 1e-300)).sum())
    return sv, rank, L


@pinned()
def isotropy(grasp: Grasp, *, torque_scale: float | None = None) -> GraspMapResult:
    """``sigma_min / sigma_max`` of the scaled grasp map (see :class:`GraspMapResult`); 0 if rank-deficient.

    Rotation-invariant; scale-invariant with the default ``torque_scale``.
    """
    sv, rank, L = _singular_values(grasp, torque_scale)
    val = float(sv[-1] / sv[0]) if rank == len(sv) else 0.0
    return GraspMapResult(value=val, singular_values=sv, rank=rank, torque_scale=L)


@pinned()
def min_singular_value(grasp: Grasp, *, torque_scale: float | None = None) -> GraspMapResult:
    """Smallest singular value of the scaled grasp map (see :class:`GraspMapResult`); 0 if rank-deficient."""
    sv, rank, L = _singular_values(grasp, torque_scale)
    return GraspMapResult(value=float(sv[-1]) if rank == len(sv) else 0.0, singular_values=sv, rank=rank,
                          torque_scale=L)


@pinned(0)
def min_weight(grasp: Grasp, *, cones: ConeSpec = "exact", torque_scale: float | None = None,
               backend: str | None = None) -> MinWeightResult:
    """Min-weight metric: a certified lower bound on the L1 epsilon from one SOCP.

    Definition.  Work in the scaled wrench space ``w = (f, tau / L)`` and let
    ``K`` be the L1 grasp wrench space (wrenches of contact forces with
    total normal force <= 1).  ``radius`` is the largest ``r`` such that the
    ``2 D`` wrenches ``+- r e_k`` (``e_k`` the coordinate axes) all lie in
    ``K``; it is one SOCP with one set of contact forces per axis
    direction (:func:`graspopt.formulations.task.task_polytope_program`).
    The metric is ``radius / sqrt(D)``.

    Claim: ``radius / sqrt(D) <= epsilon <= radius``.

    Proof.  ``K`` is convex and contains ``+- r e_k``, hence the
    cross-polytope ``C = conv{+- r e_k} = {w : ||w||_1 <= r}``.  For a unit
    ``u``, the support value of ``C`` is ``r ||u||_inf >= r / sqrt(D)``
    (as ``||u||_2 <= sqrt(D) ||u||_inf``), so the support function of ``K``
    is at least ``r / sqrt(D)`` in every direction: the ball of that radius
    lies in ``K`` and ``epsilon >= r / sqrt(D)``.  Conversely the ball of
    radius ``epsilon`` lies in ``K``, so ``epsilon e_k`` is in ``K`` for every
    ``k`` and sign, i.e. ``radius >= epsilon``.  QED.

    Unlike epsilon it depends on the orientation of the coordinate axes (it
    is not rotation-invariant), not only on the grasp.
    """
    t0 = time.perf_counter()
    name, spec, _ = resolve(grasp, backend, cones, None)
    L = parse_torque_scale(torque_scale, grasp)
    lay = metric_layout(grasp, spec, L)
    D = lay.basis.shape[0]
    stats = Attempts()
    r, _, bound = solve_polytope(lay, np.vstack([np.eye(D), -np.eye(D)]), name, stats)
    return MinWeightResult(value=float(r / np.sqrt(D)), radius=float(r), dual_bound=max(bound, r), torque_scale=L, cones=spec,
                           status=stats.status, backend=stats.backend, solve_time=time.perf_counter() - t0)
