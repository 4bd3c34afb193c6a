"""Minimum friction coefficient for force closure, or for resisting one wrench."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._blas import pinned
from ..cones import ConeSpec, Layout, build_layout
from ..errors import SolverError
from ..program import Status
from ..grasp import Grasp
from .common import Attempts, rank_info, resolve
from .force_closure import evaluate_margin
from .frame import normalise
from .validate import wrench_vector
from ._friction_probes import Bracket, nu_vector
from ._mf_route import min_friction as kernel_bracket
from ._friction_search import NU_CAP, REL_GAP, certified_bisection, first_probe, search
from ._friction_wrench import wrench_search

__all__ = ["MinFrictionResult", "min_friction", "NU_CAP", "REL_GAP"]

# upper ends below this are reported as exactly 0: rounding (a pure squeeze), not friction
RESOLUTION = 1.0 / NU_CAP


@dataclass(frozen=True)
class MinFrictionResult:
    """Result of :func:`min_friction`.

    Attributes
    ----------
    mu : float
        Certified upper end of the bracket on ``mu*``: the returned witness
        shows force closure (or resistance of ``wrench``) for every friction
        coefficient ``> mu`` (``>= mu`` for a wrench).  ``inf`` when no
        friction suffices.  ``0.0`` when none is needed, and whenever the upper
        end is below 1e-6, the resolution of the search (then ``mu*`` < 1e-6
        and the witness holds from its own, smaller, value on: for example
        three fingers squeezing in a plane are force closure for every
        ``mu > 0``).
    lower : float
        Certified lower end: at ``lower`` a separating wrench (or Farkas
        certificate) shows the property fails (see ``gap``).
    forces : ndarray (m, d) or None
        World-frame witness forces at ``mu`` (unit total normal force for
        force closure; newtons for a wrench).
    torsion_moments : ndarray (m,) or None
    certificate : ndarray or None
        Unit wrench that cannot be resisted at ``lower`` (force closure), or
        the wrench part of the Farkas certificate (wrench case).
    solves : int
        Conic solves used.
    gap : float
        ``mu / lower - 1``: below 1e-6 normally; larger only when the optimum
        is so degenerate that no solver narrows it further (both ends stay
        certified; check ``gap`` before reading ``mu`` as ``mu*``: of the
        12 000 sampled problems two stay wider than 1e-4).  ``inf`` when
        ``lower = 0``, ``0`` when ``mu`` is 0 or inf.
    """

    mu: float
    lower: float
    forces: Optional[NDArray[np.float64]]
    torsion_moments: Optional[NDArray[np.float64]]
    certificate: Optional[NDArray[np.float64]]
    solves: int
    status: str
    backend: str
    solve_time: float
    cones: tuple[str, int]
    gap: float = 0.0


def _nu_vector(layout: Layout, nu: float) -> NDArray[np.float64]:
    """Per-contact ``nu`` (the common value on frictional contacts); kept for the benchmark's programs."""
    return nu_vector(layout, nu)


def _result(layout: Layout, grasp: Grasp, mu: float, lower: float, x: NDArray[np.float64] | None,
            cert: NDArray[np.float64] | None, stats: Attempts, t0: float, spec: tuple[str, int]) -> MinFrictionResult:
    """The result in world units from an answer on ``layout``, built for ``normalise(grasp).grasp``."""
    if mu < RESOLUTION:  # e.g. 3e-16 from a pure squeeze whose tangential forces are rounding noise
        mu = lower = 0.0
    forces = layout.world_forces(x) if x is not None else None
    moments = layout.torsion_moments(x) if (x is not None and layout.has_torsion) else None
    c = layout.unscale_wrench(cert) if cert is not None else None
    frame = normalise(grasp)   # cached on the grasp
    moments = None if moments is None else frame.torsion_to_world(moments)
    c = None if c is None else frame.dual_to_world(c)
    if mu == lower or mu == np.inf:
        gap = 0.0
    else:
        gap = mu / lower - 1.0 if lower > 0 else np.inf
    return MinFrictionResult(mu=float(mu), lower=float(lower), forces=forces, torsion_moments=moments,
                             certificate=c, solves=stats.solves, status=stats.status, backend=stats.backend,
                             solve_time=time.perf_counter() - t0, cones=spec, gap=float(gap))


@pinned()
def min_friction(grasp: Grasp, *, wrench: ArrayLike | None = None, cones: ConeSpec = "exact",
                 backend: str | None = None, tol: float | None = None) -> MinFrictionResult:
    """Smallest common friction coefficient giving force closure (or resisting ``wrench``).

    All point and soft contacts get the same ``mu``; their own ``mu`` is
    ignored, frictionless contacts stay frictionless, soft contacts keep their
    torsion.  Elliptic contacts keep their own ratio ``mu2 / mu``: the search
    scales both coefficients together and ``mu`` is the one along the first
    tangent axis (``mu2 = mu * grasp.mu2 / grasp.mu`` at the optimum).  Feasibility is monotone in ``mu`` (the cones are nested), so
    ``mu*`` is an infimum over an interval.

    Force closure (``wrench=None``): with ``nu = 1/mu``, the margin
    ``s*(nu)`` of :func:`graspopt.force_closure` is non-increasing.  Every
    solve of the margin program at a trial ``nu`` yields, whatever the sign
    of ``s*``, a primal ``x`` (projected on ``ker G``) that stays inside
    every cone up to its root ``nu(x)`` (closed form per contact) -- force
    closure for all ``mu > 1/nu(x)`` -- and a dual wrench ``c`` that
    separates for every ``nu >=`` its own root: two exact, numpy-checked
    ends of a bracket (a witness counts only if every contact pushes with at
    least 1e-9 of the total).  The first trial is ``nu = 1/mean(mu)`` of the
    grasp; the next ones are Newton's steps on ``s*(nu)``, with ``d s*/d nu``
    from the duals (envelope theorem), kept inside the bracket; bisection
    (in log scale for wide brackets) when Newton stops helping (plateaus of
    ``s* = 0``, tangent optima).  ``nu = 0`` (infinite friction) is solved
    only when no trial gives a witness.  It stops when the bracket is below
    1e-6 wide; typically 3-5 solves.  Where ``mu*`` is at or below what the
    solvers resolve (witnesses down to ``mu < 1e-6``, or ``s*(nu)`` decaying
    to zero with no certificate anywhere), ``mu = 0`` is decided with the
    frictionless program: ``mu = lower = 0``, or the bracket ``[0, mu]``
    (``gap = inf``).  When the trials stop narrowing the bracket (degenerate
    optima: plateaus of ``s* = 0`` where a contact idles, tangent optima, two
    contacts squeezing each other almost exactly), a bisection with certified
    probes takes over: each probe is retried at high accuracy and with
    another backend until a witness shows force closure at it or a
    certificate separates from it; where no solver decides, the certified
    bracket is returned as it stands, with its ``gap``.
    :class:`~graspopt.errors.SolverError` means a solver failure only.
    ``rank G < D`` (e.g. two hard fingers in 3-D) gives ``inf`` with no solve.

    ``mu``, its bracket and the forces do not depend on rigid motions, on
    the torque reference point (for force closure) or on the scale of the
    grasp (torsion lengths scaling with it): the programs are built in the
    grasp's normalised frame (:func:`graspopt.analysis.frame.normalise`);
    the certificate's torque part is about ``grasp.reference``.

    With the ``batch`` extra (numba) installed, the default backend and
    exact cones, force closure on two to four point contacts or two soft
    fingers is first given to the compiled search of :mod:`graspopt.batch`
    on the calling thread (for three point contacts usually a closed form;
    ``backend == "kernel"`` in the result, ``solves`` its trial
    coefficients): its witness and separating wrench are measured again from
    the grasp's arrays, and the bracket counts only when those ends are
    within 1e-6 of each other; anything else goes to the search above.
    ``GRASPOPT_KERNEL=off`` turns that off, as for
    :func:`graspopt.force_closure`.

    Wrench (``wrench=w``, the external wrench on the object, torques about
    ``grasp.reference``): bisection on ``log mu`` between witnesses
    (``G f = -w``, forces in their cones, checked in numpy) and Farkas
    certificates, to the same relative width (or as far as the solvers
    decide; ``mu = 0`` is then decided with the frictionless program).

    For two contacts, ``max(tan theta1, tan theta2)`` (``theta_i`` the angle
    between the inward normal at contact ``i`` and the line to the other
    contact) is the friction that makes the pair antipodal; it is not
    ``mu*`` in general: two hard fingers in 3-D are never force closure
    (``mu* = inf``), and a skew pair of soft fingers can need less, since
    the torsional moments help.

    Parameters
    ----------
    grasp : Grasp
    wrench : array_like (D,), optional
    cones, backend, tol
        As in :func:`graspopt.force_closure`.

    Returns
    -------
    MinFrictionResult
    """
    t0 = time.perf_counter()
    name, spec, tol = resolve(grasp, backend, cones, tol)
    if backend is None and spec[0] == "exact" and wrench is None:
        k = kernel_bracket(grasp, tol)
        if k is not None:
            return MinFrictionResult(mu=k.mu, lower=k.lower, forces=k.forces, torsion_moments=k.torsion_moments,
                                     certificate=k.certificate, solves=k.solves, status=Status.SOLVED,
                                     backend="kernel", solve_time=k.seconds, cones=spec,
                                     gap=k.mu / k.lower - 1.0)
    frame = normalise(grasp)
    layout = build_layout(frame.grasp, spec, common_friction=True)
    stats = Attempts()
    if wrench is not None:
        w = frame.wrench_to_frame(wrench_vector(wrench, layout))
        end = wrench_search(frame.grasp, layout, w, name, stats, spec)
        return _result(end.layout, grasp, end.mu, end.lower, end.forces, end.certificate, stats, t0, spec)
    ri = rank_info(layout)
    if ri.rank < layout.basis.shape[0]:
        return _result(layout, grasp, np.inf, np.inf, None, ri.null_vector, stats, t0, spec)
    how, br = search(layout, ri, first_probe(grasp.mu[layout.structure.frictional]), name, tol, stats)
    if how == "infinite":
        return _result(layout, grasp, np.inf, np.inf, None, br.certificate, stats, t0, spec)
    if how == "frictionless":
        return _frictionless_end(grasp, layout, br, name, tol, stats, t0, spec)
    if how == "stalled":
        # the Newton search stopped narrowing (a degenerate optimum): bisect with certified probes
        br = certified_bisection(layout, ri, br, name, stats)
        if not (br.lo > 0 and np.isfinite(br.hi)):
            raise SolverError(f"friction search stalled with bracket [{_inv(br.hi)}, {_inv(br.lo)}]",
                              status=stats.status, backend=stats.backend, problem="min friction")
    # roots agree to rounding: hi < lo can only be solver noise in the idle-contact cleanup
    return _result(layout, grasp, 1.0 / br.lo, 1.0 / max(br.hi, br.lo), br.witness, br.certificate, stats, t0,
                   spec)


def _inv(nu: float) -> float:
    return np.inf if nu == 0 else (0.0 if nu == np.inf else 1.0 / nu)


def _frictionless_end(grasp: Grasp, layout: Layout, br: Bracket, backend: str, tol: float, stats: Attempts,
                      t0: float, spec: tuple[str, int]) -> MinFrictionResult:
    """``mu*`` at or below the solvers' resolution: decide ``mu = 0`` exactly with the frictionless program.

    Reached when the witnesses show force closure down to ``mu < 1e-6``, or when
    no trial gives a certificate and the witnesses stop improving (``s*(nu)``
    decaying to zero as ``nu`` grows: the frictionless grasp is on the boundary).
    Force closure without friction gives ``mu = lower = 0``; otherwise the
    result is the certified bracket ``[0, 1/root]`` (``gap = inf``).
    """
    zero = build_layout(normalise(grasp).grasp.with_mu(0.0), spec)
    ri0 = rank_info(zero)
    if ri0.rank == zero.basis.shape[0]:
        ev = evaluate_margin(zero, ri0, None, backend, tol, stats)
        if ev.x is not None:
            res = _result(zero, grasp, 0.0, 0.0, ev.x, None, stats, t0, spec)
            return res
        cert = ev.c
    else:
        cert = ri0.null_vector
    upper = 0.0 if br.lo == np.inf else 1.0 / br.lo
    return _result(layout, grasp, upper, 0.0, br.witness, cert, stats, t0, spec)
