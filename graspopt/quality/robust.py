"""Robust grasp quality: force closure and weight holding under uncertainty, by sampling.

A grasp planned on a model meets the real object with its contacts somewhere else, its friction
other than assumed and its centre of mass off the mesh's.  Weisz and Allen (ICRA 2012, "Pose error
robust grasping from contact wrench space metrics") showed that the share of perturbed object poses
under which a planned grasp stays force closure predicts its success better than its nominal
quality, and re-ranked grasp databases by it.  The Dex-Net work of Mahler et al. made the
probability itself the quality: Dex-Net 1.0 (ICRA 2016) the probability of force closure with the
object pose and the friction coefficient drawn from Gaussian distributions, Dex-Net 2.0 (RSS 2017)
the probability of resisting the gravity wrench (robust wrench resistance) under gripper pose,
object pose, friction and centre-of-mass perturbations, both estimated by Monte Carlo sampling; an
expected ("robust") epsilon counts a sample that is not force closure as quality 0.  graspopt
computes these probabilities with exact cones and a checked certificate for every sample's verdict.

Two layers:

* :func:`robust_quality` (the core) takes the samples already drawn: contact sets ``(S, m, 3)``
  with a validity mask, and each sample's friction, centre of mass and mass.  A sample is *invalid*
  when its contacts do not exist (a perturbed gripper that closes on air, a projection that failed);
  it stays in the denominator as a failure.  A pose-level quality (perturb the gripper pose, close
  the jaws again, call the core) needs nothing else.
* :func:`robust_contacts` draws contact-level samples on a mesh (contacts slid along the surface,
  friction, centre of mass, mass) and calls the core.

Conventions: outward normals, pushing forces, SI units (metres, newtons, kilograms); gravity is a
direction in the object frame (default ``-z``) with magnitude ``g = 9.80665 m/s^2``; the gravity
wrench of a sample acts at *that sample's* centre of mass, and the weight test takes torques about
it (gravity there has no torque).  :func:`robust_quality` describes the weight test.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._optional import available
from ..errors import GraspInputError
from ._robust_input import (Samples, check_contacts, check_gravity, check_max_force, check_perturbation,
                            check_quantiles, check_samples, checked_mass, torsion_rows)
from ._robust_weight import STANDARD_GRAVITY, WeightDecisions, holds_weight

__all__ = ["RobustQuality", "WeightDecisions", "robust_quality", "robust_contacts", "STANDARD_GRAVITY"]

WILSON_Z = 1.959963984540054   # two-sided 95 %
#: the margin a failed sample (invalid, or not force closure) counts with in ``mean_margin`` and the quantiles
FAILED_MARGIN = 0.0


@dataclass(frozen=True, eq=False)
class RobustQuality:
    """Robust quality of one grasp from ``samples`` sampled contact sets (:func:`robust_quality`).

    Attributes
    ----------
    p_force_closure : float
        Share of the samples that are force closure (invalid samples count as failures).
    p_force_closure_se : float
        Its binomial standard error ``sqrt(p (1 - p) / S)``.
    p_force_closure_interval : (float, float)
        Wilson 95 % interval of the probability (sensible at ``p`` = 0 or 1 too).
    mean_margin : float
        Mean over the samples of the force-closure margin with every failed sample (invalid, or not
        force closure) counted as ``FAILED_MARGIN`` (0, the margin on the boundary), like the
        expected (robust) epsilon: in ``[0, 1]``.
    margin_quantiles : tuple of (q, value)
        Low quantiles of those margins (``inverted_cdf``: a sample's own value): a fraction ``q`` of
        the samples has a margin at most ``value``; 0 once more than ``q`` of them fail.
    p_hold, p_hold_se, p_hold_interval
        Probability that the grasp holds the object's weight with every normal force at most
        ``max_force`` (the weight test of :func:`robust_quality`), its standard error
        and Wilson interval; NaN without ``max_force``.
    samples, valid, degenerate : int
        Samples drawn, valid ones used, and valid ones with two coincident contacts (failures).
    seed : int or None
        The seed the samples were drawn with (as given to the core).
    max_force : float or None
        Largest normal force per contact (N) of the weight test.
    weight : WeightDecisions or None
        How the weight test settled the samples.
    force_closure : ndarray (S,) of bool
        Per-sample verdicts (False for invalid samples).
    margins : ndarray (S,)
        Per-sample margins as :attr:`graspopt.ForceClosureResult.margin` (``-inf`` for invalid samples).
    holds : ndarray (S,) of bool or None
        Per-sample weight verdicts.
    single_grasp : int
        Samples whose force closure was settled one at a time (:func:`graspopt.force_closure`).
    timings : dict
        Seconds spent in ``sampling``, ``projection``, ``force_closure`` and ``weight``.
    """

    p_force_closure: float
    p_force_closure_se: float
    p_force_closure_interval: tuple[float, float]
    mean_margin: float
    margin_quantiles: tuple[tuple[float, float], ...]
    p_hold: float
    p_hold_se: float
    p_hold_interval: tuple[float, float]
    samples: int
    valid: int
    degenerate: int
    seed: Optional[int]
    max_force: Optional[float]
    weight: Optional[WeightDecisions]
    force_closure: NDArray[np.bool_]
    margins: NDArray[np.float64]
    holds: Optional[NDArray[np.bool_]]
    single_grasp: int
    timings: dict[str, float] = field(default_factory=dict)


def wilson_interval(successes: int, n: int, z: float = WILSON_Z) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (``z = 1.96``: 95 %)."""
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _proportion(flags: NDArray[np.bool_]) -> tuple[float, float, tuple[float, float]]:
    n, k = len(flags), int(flags.sum())
    p = k / n
    return p, math.sqrt(p * (1 - p) / n), wilson_interval(k, n)


def _force_closure(s: Samples, tol: float, use_batch: bool) -> tuple[NDArray[np.bool_], NDArray[np.float64], int]:
    """Per-sample verdicts and margins: every valid sample in one batched call, or one at a time."""
    S = len(s.valid)
    rows = np.flatnonzero(s.valid)
    fc, margins = np.zeros(S, dtype=bool), np.full(S, -np.inf)
    if not len(rows):
        return fc, margins, 0
    if use_batch:
        from .. import batch

        tor = None if s.torsion is None else s.torsion[rows]
        r = batch.force_closure(s.points[rows], s.normals[rows], s.mu[rows], model=s.model, torsion=tor, tol=tol)
        fc[rows], margins[rows] = r.is_force_closure, r.margin
        return fc, margins, int((r.status == "single grasp").sum())
    from ..analysis.force_closure import force_closure
    from ..grasp import Grasp

    torsion = np.zeros_like(s.mu) if s.torsion is None else s.torsion
    for g in rows:   # the path without numba
        res = force_closure(Grasp.from_arrays(s.points[g], s.normals[g], mu=s.mu[g], model=s.model,
                                              torsion=torsion[g]), tol=tol)
        fc[g], margins[g] = res.is_force_closure, res.margin
    return fc, margins, len(rows)


def _resolve_batch(use_batch: Optional[bool]) -> bool:
    if use_batch is None:
        return available("numba")
    if use_batch:
        from .._optional import require

        require("numba", "use_batch=True")
    return bool(use_batch)


def robust_quality(points: ArrayLike, normals: ArrayLike, mu: ArrayLike, *, valid: ArrayLike | None = None,
                   com: ArrayLike | None = None, mass: ArrayLike | None = None, model: str = "soft",
                   torsion: ArrayLike | None = None, max_force: float | None = None,
                   gravity: ArrayLike = (0.0, 0.0, -1.0), quantiles: Sequence[float] = (0.05, 0.25),
                   seed: int | None = None, tol: float = 1e-6, use_batch: bool | None = None,
                   timings: dict[str, float] | None = None) -> RobustQuality:
    """Robust quality of one grasp from sampled contact sets (the core of the robust metrics).

    Parameters
    ----------
    points, normals : array_like (S, m, 3)
        Contact points (metres) and outward surface normals of ``S`` samples of ``m >= 2`` contacts,
        object frame.  Rows of invalid samples are not read (they may be NaN).
    mu : float or array_like (S,) or (S, m)
        Friction coefficients per sample (or per sample and contact), ``>= 0``.
    valid : array_like (S,) of bool, optional
        Which samples have contacts at all (default: all).  Invalid samples are failures: not force
        closure, margin ``-inf``, weight not held.  Dropping them instead would overstate the
        probabilities.
    com : array_like (3,) or (S, 3), optional
        Centre of mass per sample (object frame, metres); needed with ``max_force``.
    mass : float or array_like (S,), optional
        Object mass per sample (kg); needed with ``max_force``.
    model : {"soft", "point", "frictionless"}
        Contact model of every contact.
    torsion : float or array_like (S,) or (S, m), optional
        Soft fingers: torsional lengths (metres, required for ``"soft"``).
    max_force : float, optional
        Largest normal force (N) each contact may apply in the weight test; without it the test is
        skipped (``p_hold`` NaN).
    gravity : array_like (3,)
        Direction of gravity in the object frame (normalised here).
    quantiles : sequence of float
        Levels of :attr:`RobustQuality.margin_quantiles`, each in (0, 1).
    seed : int, optional
        Recorded in the result (the seed the caller drew the samples with).
    tol : float
        Margin tolerance of the force-closure verdicts, as in :func:`graspopt.force_closure`.
    use_batch : bool, optional
        Decide the samples with :mod:`graspopt.batch` (default: when numba is installed) or one at a
        time with :func:`graspopt.force_closure` and :func:`graspopt.distribute_forces`.
    timings : dict, optional
        Seconds the caller spent drawing the samples (e.g. ``sampling``, ``projection``), recorded in
        :attr:`RobustQuality.timings` with this call's own.

    Returns
    -------
    RobustQuality

    Raises
    ------
    GraspInputError
        A bad field, named in the message.

    Notes
    -----
    Force closure: every valid sample's verdict and margin as :func:`graspopt.force_closure` gives
    them (checked witness or certificate), in one batched call.

    The weight test asks whether contact forces exist, each in its friction cone (soft fingers: with
    the torsional moment) with normal force at most ``max_force``, that balance the gravity wrench
    ``(M g u_g, 0)`` about the sample's centre of mass.  Each verdict is certified, cheapest first:

    1. lift bound (fails): contact ``i`` pushes against gravity (along ``u = -u_g``) with at most
       ``max_force * max(0, -n_i . u + mu_i sqrt(1 - (n_i . u)^2))``; if the sum is below ``M g``,
       nothing holds the weight;
    2. :func:`graspopt.batch.distribute_forces` (numba installed): no cone forces at all balance the
       weight (checked certificate: fails), or the witness of least total normal force already keeps
       every normal force within ``max_force`` (checked here: holds);
    3. lift-and-twist bound (fails), on the samples still open: the Farkas argument of 1 with a dual
       wrench that also twists about the axis ``(com - centroid) x u_g`` proves that a grasp beside
       the centre of mass cannot resist the weight's twist (the twist chosen by a golden-section
       search; the bound of the final wrench is what is checked);
    4. the rest: :func:`graspopt.distribute_forces` with ``max_normal_force=max_force`` (checked forces,
       or a checked Farkas certificate with the force limits).

    :attr:`RobustQuality.weight` counts the samples each step settled.
    """
    t0 = time.perf_counter()
    fmax = check_max_force(max_force)
    if not (isinstance(tol, (int, float, np.floating)) and math.isfinite(tol) and tol > 0):
        raise GraspInputError(f"tol: must be a positive finite number, got {tol!r}")
    g = check_gravity(gravity)
    qs = check_quantiles(quantiles)
    s = check_samples(points, normals, valid, mu, com, mass, model, torsion, weight=fmax is not None)
    return decide_samples(s, g, fmax, qs, seed, tol, _resolve_batch(use_batch), timings, t0)


def decide_samples(s: Samples, g: NDArray[np.float64], fmax: float | None, qs: tuple[float, ...], seed: int | None,
                   tol: float, batched: bool, timings: dict[str, float] | None, t0: float) -> RobustQuality:
    """:func:`robust_quality` on samples and arguments already checked (``t0``: when the checks began)."""
    t_in = time.perf_counter()
    fc, margins, single = _force_closure(s, tol, batched)
    t_fc = time.perf_counter()
    holds, decisions = (None, None) if fmax is None else holds_weight(s, g, fmax, batched)
    t_w = time.perf_counter()
    times = dict(timings or {})
    times["checks"] = times.get("checks", 0.0) + t_in - t0
    times["force_closure"], times["weight"] = t_fc - t_in, t_w - t_fc
    return _summary(s, fc, margins, holds, decisions, qs, seed, fmax, single, times)


def _summary(s: Samples, fc: NDArray[np.bool_], margins: NDArray[np.float64], holds: NDArray[np.bool_] | None,
             decisions: WeightDecisions | None, qs: tuple[float, ...], seed: int | None, fmax: float | None,
             single: int, times: dict[str, float]) -> RobustQuality:
    """The statistics of the per-sample verdicts."""
    scored = np.where(fc, margins, FAILED_MARGIN)
    levels = np.quantile(scored, qs, method="inverted_cdf")   # one sort for all the levels (never empty)
    quant = tuple((q, float(v)) for q, v in zip(qs, levels))
    p, se, ci = _proportion(fc)
    nan = float("nan")
    ph, ph_se, ph_ci = (nan, nan, (nan, nan)) if holds is None else _proportion(holds)
    for arr in (fc, margins, holds):
        if arr is not None:
            arr.setflags(write=False)
    return RobustQuality(p_force_closure=p, p_force_closure_se=se, p_force_closure_interval=ci,
                         mean_margin=float(scored.mean()), margin_quantiles=quant, p_hold=ph, p_hold_se=ph_se,
                         p_hold_interval=ph_ci, samples=len(fc), valid=int(s.valid.sum()), degenerate=s.degenerate,
                         seed=seed, max_force=fmax, weight=decisions, force_closure=fc, margins=margins, holds=holds,
                         single_grasp=single, timings=times)


def robust_contacts(obj: object, points: ArrayLike, normals: ArrayLike, mu: ArrayLike = 0.5, *,
                    model: str = "soft", torsion: ArrayLike | None = None, sigma_position: float = 0.002,
                    position_correlation: float = 0.0, sigma_mu: float = 0.1, sigma_com: float = 0.0025,
                    sigma_mass: float = 0.0, mass: float | None = None, density: float = 1000.0,
                    max_force: float | None = None,
                    gravity: ArrayLike = (0.0, 0.0, -1.0), samples: int = 100, seed: int = 0,
                    quantiles: Sequence[float] = (0.05, 0.25), use_batch: bool | None = None) -> RobustQuality:
    """Contact-level robust quality of a grasp on a mesh: contacts, friction and mass properties perturbed.

    Each of the ``samples`` samples, decided by :func:`robust_quality`:

    * every contact slides along the surface: a Gaussian offset of standard deviation
      ``sigma_position`` (metres) per axis in its tangent plane, then the closest surface point of
      the mesh, with the mesh's outward face normal *there* (normals follow the surface; they are
      never perturbed on their own).  A share ``position_correlation`` of the offset's variance is
      common to all the contacts (one world vector per sample, as a gripper pose error moves both
      jaws together), the rest each contact's own.  ``sigma_position = 0`` keeps the given contacts
      and normals;
    * friction ``mu_i + sigma_mu z`` with one standard normal ``z`` per sample (the same pads on the
      same object), clipped at 0;
    * centre of mass: the mesh's (uniform density) plus an isotropic Gaussian of ``sigma_com``
      (metres) per axis;
    * mass: ``mass``, or ``density`` times the mesh's volume (1000 kg/m^3, water, by default: a solid
      object; hollow ones are lighter), times a lognormal factor ``exp(sigma_mass z - sigma_mass^2/2)``
      (mean 1).

    The draws are standard normals in one fixed order from ``numpy.random.default_rng(seed)``, made in
    a frame of gravity and the contacts: the same seed gives the same numbers, a rigid motion of
    object, contacts and gravity together gives the same numbers, and a larger ``mu`` never lowers
    ``p_force_closure`` on a fixed seed.  The contacts' order decides which draws each contact gets
    (another order: another sample of the same distribution).

    Parameters
    ----------
    obj : ObjectMesh, trimesh.Trimesh or str
        The object (a mesh is repaired, a path loaded, as :func:`graspopt.synthesize_antipodal` does).
    points, normals : array_like (m, 3)
        The planned contacts on the surface and their outward normals (object frame, metres).
    mu : float or array_like (m,)
        Nominal friction coefficients.
    model, torsion
        Contact model and (soft fingers) torsional length in metres, fixed over the samples, as in
        :func:`robust_quality`; for a parallel-jaw gripper ``gripper.torsion(mu)``.
    sigma_position, sigma_mu, sigma_com, sigma_mass : float
        Standard deviations (metres, friction coefficient, metres, log of the mass), ``>= 0``.
    position_correlation : float
        In ``[0, 1]``: 0 moves the contacts independently, 1 by one common offset.
    mass : float, optional
        Object mass in kg (default ``density`` times the mesh volume).
    density : float
        kg/m^3, for the default mass.
    max_force, gravity, quantiles, use_batch
        As in :func:`robust_quality` (``max_force`` newtons per contact: the grip force of a jaw).
    samples : int
        Number of samples, ``>= 1``.
    seed : int
        Seed of the draws, ``>= 0``.

    Returns
    -------
    RobustQuality
        With ``timings`` of the sampling, the surface projection, the force-closure verdicts and the
        weight test.

    Raises
    ------
    GraspInputError
        A bad argument (named), contacts off the surface or normals pointing into the object.
    """
    from .._numbers import as_int
    from ..mesh import as_object_mesh
    from ._robust_sampling import contact_samples

    t0 = time.perf_counter()
    mesh = as_object_mesh(obj)
    P0, N0, mus = check_contacts(points, normals, mu)
    sig = check_perturbation(sigma_position, position_correlation, sigma_mu, sigma_com, sigma_mass)
    S, seed = as_int(samples, "samples", 1), as_int(seed, "seed", 0)
    g = check_gravity(gravity)
    tor = torsion_rows(torsion, S, len(P0))
    com0, M = checked_mass(mesh, mass, density)
    drawn, times = contact_samples(mesh, P0, N0, mus, sig, g, com0, M, S, seed)
    times["sampling"] += time.perf_counter() - t0 - times["sampling"] - times["projection"]
    return robust_quality(drawn.points, drawn.normals, drawn.mu, com=drawn.com, mass=drawn.mass, model=model,
                          torsion=tor, max_force=max_force, gravity=g, quantiles=quantiles, seed=seed,
                          use_batch=use_batch, timings=times)
