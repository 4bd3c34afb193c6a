"""Sensitivity of the force-closure margin to the contact positions (from the conic duals)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..cones import build_layout
from ..grasp import Grasp
from .common import Attempts, rank_info, resolve
from .force_closure import evaluate_margin
from .frame import normalise


@dataclass(frozen=True)
class MarginGradient:
    """Force-closure margin (as :func:`graspopt.force_closure` defines it) and its gradient.

    Attributes
    ----------
    margin : float
        ``m * s*`` (``-inf`` when no internal force exists; 0 when rank-deficient with ``s* > 0``).
    is_force_closure : bool
    gradient : ndarray (m, 3) or None
        ``d margin / d p_i`` with the normals held fixed (exact within a flat
        face), from the envelope theorem: ``d(-s*)/dA = y x'`` for the
        program's multipliers ``y`` and solution ``x``.  For the torque rows
        this gives ``d s*/d p_i = -(f_i x y_tau) / L``.
    """

    margin: float
    is_force_closure: bool
    gradient: Optional[NDArray[np.float64]]


def margin_gradient(grasp: Grasp, *, backend: str | None = None, tol: float | None = None) -> MarginGradient:
    """The force-closure margin of ``grasp`` and its gradient w.r.t. the contact points.

    Conventions as :func:`graspopt.force_closure` (outward normals, SI); the
    margin is scale-free, so the gradient has units 1/m.  Computed in the
    grasp's normalised frame (:func:`graspopt.analysis.frame.normalise`).
    """
    name, _, tol = resolve(grasp, backend or "clarabel", "exact", tol)
    frame = normalise(grasp)
    layout = build_layout(frame.grasp)
    ri = rank_info(layout)
    ev = evaluate_margin(layout, ri, None, name, tol, Attempts())
    m = layout.m
    full = ri.rank == layout.basis.shape[0]
    if ev.x is not None:
        margin = m * ev.s if full else 0.0
    else:
        margin = min(m * ev.s, 0.0) if not full else m * ev.s
    grad = None
    if ev.primal is not None and ev.dual is not None and np.isfinite(ev.s):
        f = layout.world_forces(ev.primal)           # raw solution (unit total normal force)
        if grasp.dim == 3:
            y_tau = ev.dual[3:]
            grad = -m * np.cross(f, y_tau) / layout.length
        else:
            y_tau = ev.dual[2]
            # d/dr (r x f) . y for planar r x f = r_x f_y - r_y f_x
            grad = -m * y_tau * np.stack([f[:, 1], -f[:, 0]], axis=1) / layout.length
    if grad is not None:
        grad = frame.gradient_to_world(grad)
    return MarginGradient(float(margin), bool(full and margin > tol), grad)
