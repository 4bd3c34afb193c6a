"""Batched contact-force distribution: the least total normal force that balances one wrench per grasp."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._optional import require
from ..errors import GraspInputError
from ._check import EQ_RTOL, cone_margins, dual_margins, wrench_residual
from ._force_closure import KERNEL, SINGLE, _reference
from ._launch import launch
from ._frames import Batch, prepare, world_forces, world_wrenches

CONE_RTOL = 1e-12     # a force may leave its cone by this share of the largest force (rounding)


@dataclass(frozen=True, eq=False)
class BatchDistribution:
    """Results of :func:`graspopt.batch.distribute_forces`, one row per grasp (each checked in numpy).

    Attributes
    ----------
    feasible : ndarray (N,) of bool
        The wrench can be balanced with every contact force in its cone.
    forces : ndarray (N, m, 3)
        World-frame contact forces (N) balancing the wrench, least total normal force; NaN if infeasible.
    normal_forces : ndarray (N, m)
    torsion_moments : ndarray (N, m) or None
        Soft fingers: torsional moments (N m).
    objective_value : ndarray (N,)
        Total normal force (N); NaN if infeasible.
    certificate : ndarray (N, 6)
        Infeasible rows: a unit wrench ``c`` (torque about the reference) with ``c . w_ext > 0`` and
        ``c . w >= 0`` (up to ``10 tol``) for every wrench the contacts can apply; else NaN.
    status : ndarray (N,) of str
        ``"kernel"`` or ``"single grasp"`` (:func:`graspopt.distribute_forces`).
    """

    feasible: NDArray[np.bool_]
    forces: NDArray[np.float64]
    normal_forces: NDArray[np.float64]
    torsion_moments: Optional[NDArray[np.float64]]
    objective_value: NDArray[np.float64]
    certificate: NDArray[np.float64]
    status: NDArray[np.str_]

    def __len__(self) -> int:
        return len(self.feasible)


def distribute_forces(points: ArrayLike, normals: ArrayLike, wrench: ArrayLike, mu: ArrayLike = 0.5, *,
                      model: str = "point", torsion: ArrayLike | None = None, reference: ArrayLike | None = None,
                      tol: float = 1e-6, rel_gap: float = 1e-9, fallback: bool = True) -> BatchDistribution:
    """Contact forces that balance an external wrench with the least total normal force, for N grasps.

    The ``"min_total_normal"`` program of :func:`graspopt.distribute_forces` (no force limits): find
    ``G f = -w_ext`` with every contact force in its cone, minimising ``sum f_n``.  Conventions:
    outward normals, forces pushing inward, SI units; ``wrench`` is the external wrench on the object
    with its torque about ``reference`` (default: each grasp's contact centroid), and the answer depends
    on that point.  Each grasp is solved in its normalised frame by a compiled two-phase barrier method;
    numpy checks every answer (balance to ``1e-9`` of the forces, cones to rounding; or a certificate
    ``c`` with ``c . w_ext > 10 tol`` and every ``W_i' c`` in its dual cone up to ``10 tol``), and the
    grasps the kernel cannot settle go to :func:`graspopt.distribute_forces`.

    Parameters
    ----------
    points, normals : array_like (N, m, 3)
    wrench : array_like (6,) or (N, 6)
        External wrench (force N, torque N m about ``reference``).
    mu, model, torsion, reference
        As in :func:`graspopt.batch.force_closure` (``model`` "point" or "soft").
    tol : float
        Tolerance of the certificates, as in :func:`graspopt.force_closure`.
    rel_gap : float
        Optimality gap of the total normal force, relative to the wrench's size.
    fallback : bool
        Send unsettled grasps to :func:`graspopt.distribute_forces` (default).

    Returns
    -------
    BatchDistribution
    """
    require("numba", "graspopt.batch")
    from . import _dist_kernel

    if model not in ("point", "soft"):
        raise GraspInputError(f"model: distribute_forces takes 'point' or 'soft', got {model!r}")
    if not (np.isfinite(tol) and tol > 0):
        raise GraspInputError(f"tol: must be a positive finite number, got {tol}")
    if not (np.isfinite(rel_gap) and rel_gap > 0):
        raise GraspInputError(f"rel_gap: must be a positive finite number, got {rel_gap}")
    batch = prepare(points, normals, mu, model, torsion)
    N, m = batch.mu.shape
    ref = _reference(reference, batch.points)
    w_ext = _wrenches(wrench, N)
    wn = _to_frame(batch, ref, w_ext)
    size = np.sqrt((wn * wn).sum(axis=1))
    unit = wn / np.where(size > 0, size, 1.0)[:, None]
    with launch(N):
        status, y, c, _ = _dist_kernel.distribute(batch.scaled, unit, m, batch.d, rel_gap)
    out = _Rows(batch, ref, size)
    out.take_kernel(status, y, c, unit, tol)
    todo = np.flatnonzero(~out.done)
    if fallback and len(todo):
        out.take_single(todo, w_ext, model)
    return out.result()


def _wrenches(wrench: ArrayLike, N: int) -> NDArray[np.float64]:
    w = np.asarray(wrench, dtype=float)
    try:
        w = np.broadcast_to(w, (N, 6))
    except ValueError:
        raise GraspInputError(f"wrench: expected shape (6,) or (N, 6) = ({N}, 6), got {w.shape}") from None
    if not np.isfinite(w).all():
        raise GraspInputError("wrench: must be finite")
    return w


def _to_frame(b: Batch, ref: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
    """World wrenches (torques about ref) in each grasp's normalised frame: (f, (t + (ref - c) x f) / L)."""
    f, t = w[:, :3], w[:, 3:]
    torque = np.ldexp(t + np.cross(ref - b.centre, f), -b.exponent[:, None])
    return np.concatenate([f, torque], axis=1)


class _Rows:
    """The result arrays while they are filled (local to one call)."""

    def __init__(self, batch: Batch, ref: NDArray[np.float64], size: NDArray[np.float64]) -> None:
        N, m = batch.mu.shape
        self.batch, self.ref, self.size = batch, ref, size
        self.done = np.zeros(N, dtype=bool)
        self.feasible = np.zeros(N, dtype=bool)
        self.forces = np.full((N, m, 3), np.nan)
        self.normal = np.full((N, m), np.nan)
        self.moments = np.full((N, m), np.nan) if batch.d == 4 else None
        self.value = np.full(N, np.nan)
        self.cert = np.full((N, 6), np.nan)
        self.status = np.full(N, SINGLE, dtype=object)

    def take_kernel(self, status: NDArray[np.int64], y: NDArray[np.float64], c: NDArray[np.float64],
                    unit: NDArray[np.float64], tol: float) -> None:
        from . import _dist_kernel

        b = self.batch
        N, m = b.mu.shape
        x = y * b.scale                                   # local forces for the unit wrench
        ok = (status == _dist_kernel.FEASIBLE) & _balances(b, x, unit)
        zero = self.size == 0
        x = np.where(zero[:, None], 0.0, x)
        ok |= zero
        dm = dual_margins(b, c)
        cnorm = np.sqrt((c * c).sum(axis=1))
        push = np.einsum("gd,gd->g", c, unit) / np.where(cnorm > 0, cnorm, 1.0)
        no = (status == _dist_kernel.INFEASIBLE) & ~zero & (dm >= -10 * tol) & (push > 10 * tol)
        rows = np.flatnonzero(ok)
        local = x[rows].reshape(len(rows), m, b.d) * self.size[rows, None, None]
        self.forces[rows], moments = world_forces(b, rows, local)
        self.normal[rows] = local[:, :, 0]
        self.value[rows] = local[:, :, 0].sum(axis=1)
        if self.moments is not None and moments is not None:
            self.moments[rows] = moments
        self.feasible[rows] = True
        bad = np.flatnonzero(no)
        if len(bad):
            self.cert[bad] = world_wrenches(b, bad, self.ref[bad], c[no])
        self.done[ok | no] = True
        self.status[ok | no] = KERNEL

    def take_single(self, rows: NDArray[np.intp], w_ext: NDArray[np.float64], model: str) -> None:
        from ..analysis.distribution import distribute_forces as single
        from ..grasp import Grasp

        b = self.batch
        for g in rows:
            grasp = Grasp.from_arrays(b.points[g], b.normals[g], mu=b.mu[g], model=model,
                                      torsion=b.torsion[g] if model == "soft" else 0.0, reference=self.ref[g])
            r = single(grasp, w_ext[g], objective="min_total_normal")
            self.done[g], self.feasible[g] = True, r.feasible
            if r.feasible and r.forces is not None:
                self.forces[g], self.normal[g], self.value[g] = r.forces, r.normal_forces, r.objective_value
                if self.moments is not None and r.torsion_moments is not None:
                    self.moments[g] = r.torsion_moments
            elif r.certificate is not None:
                self.cert[g] = r.certificate / np.linalg.norm(r.certificate)

    def result(self) -> BatchDistribution:
        return BatchDistribution(feasible=self.feasible & self.done, forces=self.forces, normal_forces=self.normal,
                                 torsion_moments=self.moments, objective_value=self.value, certificate=self.cert,
                                 status=self.status.astype(str))


def _balances(b: Batch, x: NDArray[np.float64], unit: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Per grasp: ``W x = -w`` to ``EQ_RTOL`` of the forces' size and every force in its cone up to
    ``CONE_RTOL`` of the largest (unit wrench, normalised frame)."""
    size = np.maximum(np.abs(x).max(axis=1), 1.0)
    inside = (cone_margins(b, x) >= -CONE_RTOL * size[:, None]).all(axis=1)
    out: NDArray[np.bool_] = (np.isfinite(x).all(axis=1) & (wrench_residual(b, x, -unit) <= EQ_RTOL * size)
                              & inside)
    return out
