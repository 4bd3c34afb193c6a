"""The weight test of :func:`graspopt.quality.robust_quality`: can the contacts hold the object's weight?

Per sample: do contact forces exist, each in its friction cone (soft fingers: with the torsional
moment) with normal force ``f_n,i <= max_force``, that balance the gravity wrench ``M g u_g`` acting
at the sample's centre of mass?  Torques are taken about that centre of mass, where gravity has no
torque, so the external wrench is ``(M g u_g, 0)``.

Every verdict is certified, cheapest first:

1. *lift bound* (no): the force component of contact ``i`` against gravity (along ``u = -u_g``) is at
   most ``f_n,i (-n_i . u + mu_i sqrt(1 - (n_i . u)^2))`` (the normal part plus the largest
   tangential part in the cone), hence at most ``max_force`` times that where positive.  If even the
   sum over the contacts is below ``M g``, nothing holds the weight (an inequality, no solver).
2. *least total normal force* (``graspopt.batch.distribute_forces``, numba installed): a sample whose
   weight cannot be balanced by any cone forces at all (checked certificate) fails; one whose
   witness of least total normal force already keeps every normal force within ``max_force``
   (checked in numpy here) holds.
3. *lift-and-twist bound* (no), on the samples still open: the argument of 1 with a dual wrench that
   also twists about the grasp catches grasps beside the centre of mass
   (:mod:`graspopt.quality._robust_dual`).  1 and 3 are counted together as ``dual_bound``.
4. the rest through :func:`graspopt.distribute_forces` with ``max_normal_force=max_force``: checked
   forces, or a checked Farkas certificate with the force limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._robust_dual import cannot_hold, lift_bound
from ._robust_input import Samples

STANDARD_GRAVITY = 9.80665   # m / s^2
_ROUNDING = 1e-12            # relative allowance for rounding in the numpy comparisons


@dataclass(frozen=True)
class WeightDecisions:
    """How the weight test of :func:`graspopt.quality.robust_quality` settled each sample.

    Attributes
    ----------
    invalid : int
        Invalid (or degenerate) samples: failures without a test.
    dual_bound : int
        Failures certified by a dual wrench checked in numpy: the lift bound (the contacts cannot push
        up with ``M g`` in total), or a lift-and-twist wrench (they cannot also resist the weight's
        twist about the grasp).
    no_forces : int
        Failures certified by the batched solver: no cone forces balance the weight at all.
    least_total : int
        Held: the batched least-total-normal-force witness already respects ``max_force``.
    single_held, single_failed : int
        Settled by :func:`graspopt.distribute_forces` with the force limits (witness or certificate).
    """

    invalid: int = 0
    dual_bound: int = 0
    no_forces: int = 0
    least_total: int = 0
    single_held: int = 0
    single_failed: int = 0


def holds_weight(s: Samples, gravity: NDArray[np.float64], max_force: float, use_batch: bool
                 ) -> tuple[NDArray[np.bool_], WeightDecisions]:
    """(S,) verdicts of the weight test (module docstring) and how each was reached."""
    assert s.com is not None and s.mass is not None   # checked with the weight test asked for
    S = len(s.valid)
    weight = s.mass * STANDARD_GRAVITY
    holds = np.zeros(S, dtype=bool)
    rows = np.flatnonzero(s.valid)
    gamma = np.zeros_like(s.mu) if s.torsion is None else s.torsion
    todo = rows[~lift_bound(s.points[rows], s.normals[rows], s.mu[rows], gamma[rows], s.com[rows], gravity,
                            weight[rows], max_force)]
    counts = {"invalid": int(S - len(rows)), "dual_bound": len(rows) - len(todo)}
    if use_batch and s.model != "frictionless" and len(todo):
        todo = _least_total(s, todo, weight, gravity, max_force, holds, counts)
    if len(todo):   # the search for a lift-and-twist wrench, only on the samples still open
        twisted = cannot_hold(s.points[todo], s.normals[todo], s.mu[todo], gamma[todo], s.com[todo], gravity,
                              weight[todo], max_force)
        counts["dual_bound"] += int(twisted.sum())
        todo = todo[~twisted]
    held = _single(s, todo, weight, gravity, max_force)
    holds[todo] = held
    counts["single_held"] = int(held.sum())
    counts["single_failed"] = int(len(todo) - held.sum())
    return holds, WeightDecisions(**counts)


def _wrenches(rows: NDArray[np.intp], weight: NDArray[np.float64], gravity: NDArray[np.float64]
              ) -> NDArray[np.float64]:
    """Gravity wrenches (len(rows), 6) about each sample's centre of mass: ``(M g u_g, 0)``."""
    w = np.zeros((len(rows), 6))
    w[:, :3] = weight[rows, None] * gravity
    return w


def _least_total(s: Samples, rows: NDArray[np.intp], weight: NDArray[np.float64], gravity: NDArray[np.float64],
                 max_force: float, holds: NDArray[np.bool_], counts: dict[str, int]) -> NDArray[np.intp]:
    """Step 2 of the module docstring on ``rows``; returns the rows it leaves undecided."""
    from .. import batch

    assert s.com is not None
    tor = None if s.torsion is None else s.torsion[rows]
    r = batch.distribute_forces(s.points[rows], s.normals[rows], _wrenches(rows, weight, gravity), s.mu[rows],
                                model=s.model, torsion=tor, reference=s.com[rows])
    within = r.feasible & (np.nanmax(np.where(r.feasible[:, None], r.normal_forces, 0.0), axis=1)
                           <= max_force * (1 + _ROUNDING))
    holds[rows[within]] = True
    counts["least_total"] = int(within.sum())
    counts["no_forces"] = int((~r.feasible).sum())
    out: NDArray[np.intp] = rows[r.feasible & ~within]
    return out


def _single(s: Samples, rows: NDArray[np.intp], weight: NDArray[np.float64], gravity: NDArray[np.float64],
            max_force: float) -> NDArray[np.bool_]:
    """Step 3: :func:`graspopt.distribute_forces` with the force limits, one sample at a time."""
    from ..analysis.distribution import distribute_forces
    from ..grasp import Grasp

    assert s.com is not None
    out = np.zeros(len(rows), dtype=bool)
    wrenches = _wrenches(rows, weight, gravity)
    torsion = np.zeros_like(s.mu) if s.torsion is None else s.torsion
    for k, g in enumerate(rows):   # only the samples the screens above left open
        grasp = Grasp.from_arrays(s.points[g], s.normals[g], mu=s.mu[g], model=s.model, torsion=torsion[g],
                                  reference=s.com[g])
        out[k] = distribute_forces(grasp, wrenches[k], max_normal_force=max_force).feasible
    return out
