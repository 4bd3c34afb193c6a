"""Minimum friction coefficient for force closure, or for resisting one wrench."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional, Tuple, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._blas import pinned
from ..certificates import farkas_violation
from ..cones import (ConeSpec, Layout, build_layout, certificate_root, certificate_root_estimate, cone_margins,
                     dual_roots, margin_roots)
from ..errors import SolverError
from ..formulations import distribution_program
from ..formulations.force_closure import MarginProgram
from ..grasp import Grasp
from ..program import ConicSolution
from .common import Attempts, CheckFailed, RankInfo, project_kernel, rank_info, resolve, solve_checked
from .force_closure import evaluate_margin, solve_margin, witness_forces
from .validate import wrench_vector

REL_GAP = 9e-7       # final bracket width: upper/lower - 1 < 1e-6, so mu is within 1e-6 (relative) of mu*
SKIP_CERT_MARGIN = 1e-3   # trials this far inside (m s*) skip the certificate: it separates only far above nu*
FINAL_BIAS = 1e-7    # relative offset below the root estimate for the last trial
FINAL_STEP = 1e-3    # a Newton step shorter than this (relative) starts the final approach
STALL_GAP = 1e-4     # accepted width when the solvers stop narrowing it (reported in .gap)
MAX_STEPS = 80
NU_CAP = 1e6         # mu below 1e-6 is settled by a solve at mu = 0
STALL_NU = 1e3       # a wrench search stalled beyond this nu (mu < 1e-3) settles mu = 0 directly
RESOLUTION = 1.0 / NU_CAP   # upper ends below this are reported as exactly 0 (rounding, not friction)

_Bound = Tuple[float, NDArray[np.float64]]   # (root nu, witness forces or certificate)
_Model = Tuple[float, float, float]          # (nu, s*, d s*/d nu) of a solved trial
_Probe = Tuple[str, NDArray[np.float64], float]   # ("x" or "c", forces or certificate, root)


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
        is so degenerate that the solvers cannot narrow it further, at most 1e-4 (``inf``
        when ``lower = 0``, ``0`` when ``mu`` is 0 or inf).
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
    return np.where(layout.structure.frictional, nu, 0.0)


def _inv(nu: float) -> float:
    return np.inf if nu == 0 else (0.0 if nu == np.inf else 1.0 / nu)


def _result(layout: Layout, grasp: Grasp, mu: float, lower: float, x: NDArray[np.float64] | None,
            cert: NDArray[np.float64] | None, stats: Attempts, t0: float, spec: tuple[str, int]) -> MinFrictionResult:
    if mu < RESOLUTION:  # e.g. 3e-16 from a pure squeeze whose tangential forces are rounding noise
        mu = lower = 0.0
    forces = layout.world_forces(x) if x is not None else None
    moments = layout.torsion_moments(x) if (x is not None and layout.has_torsion) else None
    c = layout.unscale_wrench(cert) if cert is not None else None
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
    (``gap = inf``).  Degenerate optima (plateaus of ``s* = 0``, tangent
    optima) can stop at a gap up to 1e-4 (reported), and on rare plateaus
    where two contacts almost squeeze each other the search raises
    :class:`~graspopt.errors.SolverError` (4 of the 12 000 sampled problems).  ``rank G < D`` (e.g. two hard fingers
    in 3-D) gives ``inf`` with no solve.

    Wrench (``wrench=w``, the external wrench on the object, torques about
    ``grasp.reference``): bisection on ``log mu`` between witnesses
    (``G f = -w``, forces in their cones, checked in numpy) and Farkas
    certificates, to the same relative width.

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
    layout = build_layout(grasp, spec, common_friction=True)
    stats = Attempts()
    if wrench is not None:
        w = wrench_vector(wrench, layout)
        return _min_friction_wrench(grasp, layout, w, name, stats, t0, spec)
    ri = rank_info(layout)
    if ri.rank < layout.basis.shape[0]:
        return _result(layout, grasp, np.inf, np.inf, None, ri.null_vector, stats, t0, spec)
    x = cert = None
    lo, hi = 0.0, np.inf   # FC for nu < lo (witness x); not FC for nu >= hi (certificate cert)
    probe = _first_probe(grasp, layout)
    newton = None
    stalled = 0
    used_newton, newton_misses = False, 0
    models: list[_Model] = []   # (nu, s*, d s*/d nu) of the solved trials
    for _ in range(MAX_STEPS):
        if probe == 0.0:
            # no witness yet and no lower trial in sight: settle infinite friction (nu = 0) first
            ev = evaluate_margin(layout, ri, _nu_vector(layout, 0.0), name, tol, stats)
            if ev.x is None:
                return _result(layout, grasp, np.inf, np.inf, None, ev.c, stats, t0, spec)
            x, lo, newton = ev.x, max(lo, _witness_root(layout, ev.x)), None
        else:
            wx, wc, model = _bracket_step(layout, ri, probe, name, stats, hi, slack=stalled > 0)
            if model is not None:
                models.append(model)
            newton = _root_estimate(models) if model is not None else None
            before = (lo, hi)
            if wx is not None and wx[0] > lo:
                lo, x = wx
            if wc is not None and wc[0] < hi:
                hi, cert = wc
            if hi == 0.0:   # the certificate separates even with infinite friction
                return _result(layout, grasp, np.inf, np.inf, None, cert, stats, t0, spec)
            if _progress(before, (lo, hi)):
                stalled = 0
            else:
                stalled += 1
                # a Newton trial that did not help: the optimum is degenerate (s* flat or tangent
                # at nu*) and Newton's estimates are noise there; bisect from now on
                newton_misses += used_newton and np.isfinite(hi)
            if stalled > 12:
                break
            if stalled >= 3 and hi == np.inf and lo > 0:
                # no certificate anywhere and the witnesses stopped improving: s*(nu) decays to zero
                # (force closure for every mu > 0 but not at 0, or mu* below what the solvers resolve)
                return _frictionless_end(grasp, layout, x, lo, name, tol, stats, t0, spec)
            if x is None:
                # follow Newton down while it moves by 2% to a factor 4, else settle nu = 0: on a plateau
                # s* = 0 (a contact idles and the others sit on their cones) Newton does not move
                probe = newton if (newton is not None and 0.25 * probe < newton < 0.98 * probe) else 0.0
                continue
        if lo >= NU_CAP:
            return _frictionless_end(grasp, layout, x, lo, name, tol, stats, t0, spec)
        if hi <= lo * (1.0 + REL_GAP):
            # roots agree to rounding: hi < lo can only be solver noise in the idle-contact cleanup
            return _result(layout, grasp, 1.0 / lo, 1.0 / max(hi, lo), x, cert, stats, t0, spec)
        used_newton = newton is not None and not stalled and not (newton_misses >= 2 and np.isfinite(hi))
        probe = _next_probe(lo, hi, newton if used_newton else None, stalled, probe)
    if hi < np.inf and hi <= lo * (1.0 + STALL_GAP):
        # the solvers cannot resolve the bracket further (degenerate optimum); still certified both ways
        return _result(layout, grasp, 1.0 / lo, 1.0 / hi, x, cert, stats, t0, spec)
    raise SolverError(f"friction search stalled with bracket [{_inv(hi)}, {_inv(lo)}]",
                      status=stats.status, backend=stats.backend, problem="min friction")


def _progress(before: tuple[float, float], after: tuple[float, float]) -> bool:
    """Whether a solve narrowed the bracket ``(lo, hi)`` usefully.

    Yes when the gap ``hi/lo - 1`` at least halved or one end moved by 5% of the
    width; tiny moves of one end (a plateau of ``s* = 0``, where Newton's estimate
    is meaningless) count as a stall, so that the next trial moves through the bracket.
    """
    (l0, h0), (l1, h1) = before, after
    if not (l0 > 0 and np.isfinite(h0)):
        return after != before
    width = h0 - l0
    return h1 / l1 - 1.0 <= 0.5 * (h0 / l0 - 1.0) or max(l1 - l0, h0 - h1) >= 0.05 * width


def _first_probe(grasp: Grasp, layout: Layout) -> float:
    """First trial ``nu``: one over the grasp's mean friction coefficient (the user's scale), in [1e-2, 1e2]."""
    mu = grasp.mu[layout.structure.frictional]
    mean = float(mu.mean()) if mu.size else 0.0
    return min(max(1.0 / mean, 1e-2), 1e2) if mean > 0 else 2.0


def _root_estimate(models: list[_Model]) -> float:
    """Next estimate of the root of ``s*(nu)`` from the solved trials ``(nu, s, slope)``.

    Newton's step from the last trial, refined by the quadratic that also
    matches ``s*`` at the trial before (when that lies on the same side of the
    root -- ``s*`` has kinks at roots, where the active contacts change -- and
    the quadratic's root is near the Newton step): one derivative and two
    values, so the estimate improves faster than Newton's on the smooth pieces
    of ``s*``.  Measured with the final-approach bias on 1000 random grasps
    (mean solves, three / four / five point contacts): 5.40 / 5.97 / 6.22,
    against 5.70 / 6.34 / 7.11 with Newton alone.
    """
    n2, s2, d2 = models[-1]
    h = -s2 / d2
    if len(models) >= 2:
        n1, s1, _ = models[-2]
        dn = n1 - n2
        if dn != 0.0 and s1 * s2 > 0:   # same side of the root (s* has kinks at roots)
            c = (s1 - s2 - d2 * dn) / (dn * dn)
            disc = d2 * d2 - 4.0 * c * s2
            if disc >= 0.0:
                hq = -2.0 * s2 / (d2 - np.sqrt(disc))   # the root of s2 + d2 h + c h^2 next to h = 0
                if abs(hq) <= 2.0 * abs(h):
                    h = hq
    return n2 + h


def _next_probe(lo: float, hi: float, newton: float | None, stalled: int, last: float = np.nan) -> float:
    """Newton's estimate of the root of ``s*(nu)`` from the last solve, kept well inside the bracket.

    After a solve that narrowed neither end (the solver's answer near a
    degenerate optimum is too inaccurate to tighten a root), the next trial
    moves through the bracket instead.  A Newton step from ``last`` (the last
    trial) shorter than :data:`FINAL_STEP` means the estimate is already at
    the solvers' accuracy (measured on 600 random three-contact grasps: median
    error 2e-7 for steps of 3e-4..1e-3, 5e-8 below): the final approach.
    """
    if hi == np.inf and not (newton is not None and lo < newton < 8.0 * lo and not stalled):
        return 2.0 ** (1 + stalled) * lo
    if lo > 0 and not stalled and newton is not None and abs(newton - last) < FINAL_STEP * newton:
        # final approach: aim just below the estimate, so that the trial lands on the force-closure
        # side (a trial above nu* gives a tight certificate but a poor witness; one just below
        # gives both, closing the bracket in one solve)
        return float(min(max(newton * (1.0 - FINAL_BIAS), lo * (1.0 + 1e-12)), hi))
    if hi == np.inf:
        return cast(float, newton)   # not None: the first test returned otherwise
    wide = hi > 4.0 * lo   # move through wide brackets in log scale
    if stalled or newton is None:
        frac = (0.5, 0.25, 0.75, 0.1, 0.9, 0.02, 0.98)[stalled % 7]
        return float(lo * (hi / lo) ** frac if wide else lo + frac * (hi - lo))
    pad = 1e-3 * min(hi - lo, lo)
    return float(min(max(newton, lo + pad), hi - pad))


WITNESS_MIN_PUSH = 1e-9   # least normal force per contact (unit total) for a witness to count


def _witness_root(layout: Layout, x: NDArray[np.float64], fn: NDArray[np.float64] | None = None,
                  total: float = 1.0) -> float:
    """Largest ``nu`` below which the internal force ``x`` shows force closure.

    ``fn`` are its normal forces (default ``x[normal_idx]``) and ``total`` their sum (default 1).
    Every contact must push with at least :data:`WITNESS_MIN_PUSH` of the total: a contact
    whose force is at solver-noise level is on the boundary of its cone, not
    inside, and the witness would show nothing (seen on a grasp whose
    frictionless contact idles at 1e-16).  Then ``x`` is strictly inside every
    cone for each ``nu`` below its exact root (:func:`~graspopt.cones.margin_roots`).
    """
    if fn is None:
        fn = x[layout.normal_idx]
    if float(np.minimum.reduce(fn)) < WITNESS_MIN_PUSH * total:
        return -np.inf
    return float(np.minimum.reduce(margin_roots(layout, x)))


SLACK_MARGIN = 1e-6   # a contact this far (unit total normal force) above the least margin is slack


def _bracket_step(layout: Layout, ri: RankInfo, nu: float, backend: str, stats: Attempts, hi: float = np.inf,
                  slack: bool = False) -> tuple[_Bound | None, _Bound | None, _Model | None]:
    """One solve of the margin program at ``nu``; both sides give exact bounds.

    Whatever the sign of the optimal margin, the primal ``x`` (in ``ker W``)
    is a witness of force closure for every ``nu' <`` its root
    (:func:`_witness_root`), and the dual wrench ``c`` a
    certificate against it for every ``nu' >=`` its root
    (:func:`~graspopt.cones.dual_roots`); both roots are computed in numpy.
    Near a degenerate optimum the margin itself is too flat to be signed
    reliably, but these two roots still close in on ``nu*`` from both sides.

    ``slack=True`` (after solves that did not narrow the bracket) also tries
    the certificate that complementary slackness predicts: contacts whose
    margin in ``x`` is clearly above the least one have zero multipliers, so
    ``c`` is projected off their wrench columns.  On a plateau ``s* = 0``
    (one contact idles while the others hold the object strictly inside
    their cones) the interior-point dual mixes in those contacts and its
    root stays at the plateau's far end; the projected one is exact at
    ``nu*``.  Either way the root is computed from ``c`` in numpy.
    Returns ``((root, x) or None, (root, c) or None, Newton estimate or None)``.
    """
    nuv = float(nu)   # one common nu: cone_values takes it as a scalar (no per-contact vector needed)
    st = layout.structure

    def check(sol: ConicSolution, mp: MarginProgram) -> tuple[_Bound | None, _Bound | None, _Model | None]:
        wx: _Bound | None = None
        x: NDArray[np.float64] | None = None
        root: float | None   # a root nu (None: the certificate needs purifying first)
        total = 0.0
        solved = sol.status in ("solved", "almost_solved")
        if solved:
            x = witness_forces(mp, ri, sol)
            fn = x[st.normal_rows]
            total = float(np.add.reduce(fn))
            if total > 0:
                root = _witness_root(layout, x, fn, total)   # scale-free: x need not be normalised first
                wx = (root, x / total) if root > 0 else None
        elif sol.status not in ("primal_infeasible", "almost_primal_infeasible"):
            raise CheckFailed("solver did not finish")
        wc = None
        if solved and layout.m * mp.margin(sol.x) > SKIP_CERT_MARGIN:
            # clearly force closure at nu (< nu*): this dual separates only far above nu*, if at all
            # (skipping it changed no solve count on 2700 random and 2800 sampled grasps)
            return wx, None, _newton(sol, mp, x)
        gres = mp.wrench_residual(sol.z)   # = W' c for the multiplier c of W x = 0, up to the dual residual
        # judge W' c (the row-space part of gres) first; build c only if it can tighten hi
        coords = ri.row_coordinates(gres)
        root, exact = certificate_root_estimate(layout, coords @ ri.row_basis)
        idle = None
        if slack and x is not None and total > 0:
            margins = cone_margins(layout, x / total, nuv)
            idle = margins > float(np.minimum.reduce(margins)) + SLACK_MARGIN
            if not idle.any():
                idle = None
        if not root < hi * (1.0 if exact else 1.0 + 1e-4) and idle is None:
            return wx, None, _newton(sol, mp, x)
        if not exact:
            root = None   # worth purifying (below)
        zw = ri.transpose_solve(gres, coords)
        norm = float(np.sqrt(zw @ zw))
        if norm > 0 and np.isfinite(norm):
            c = zw / norm
            if root is None:
                root, c = certificate_root(layout, c)
            if idle is not None:
                root2, c2 = certificate_root(layout, zw / norm, idle=idle)
                if not root2 >= root:
                    root, c = root2, c2
            wc = (root, c) if np.isfinite(root) else None
        return wx, wc, _newton(sol, mp, x)

    def _newton(sol: ConicSolution, mp: MarginProgram, x: NDArray[np.float64] | None) -> _Model | None:
        if sol.status not in ("solved", "almost_solved"):
            return None
        slope = mp.nu_slope(sol.x, sol.z, x)   # common nu on every frictional contact
        s_opt = mp.margin(sol.x)
        return (nu, s_opt, slope) if slope < 0 and np.isfinite(s_opt) else None

    return solve_margin(layout, ri, nuv, backend, check, stats)


def _frictionless_end(grasp: Grasp, layout: Layout, x: NDArray[np.float64] | None, root: float, backend: str,
                      tol: float, stats: Attempts, t0: float, spec: tuple[str, int]) -> MinFrictionResult:
    """``mu*`` at or below the solvers' resolution: decide ``mu = 0`` exactly with the frictionless program.

    Reached when the witnesses show force closure down to ``mu < 1e-6``, or when
    no trial gives a certificate and the witnesses stop improving (``s*(nu)``
    decaying to zero as ``nu`` grows: the frictionless grasp is on the boundary).
    Force closure without friction gives ``mu = lower = 0``; otherwise the
    result is the certified bracket ``[0, 1/root]`` (``gap = inf``).
    """
    zero = build_layout(grasp.with_mu(0.0), spec)
    ri0 = rank_info(zero)
    if ri0.rank == zero.basis.shape[0]:
        ev = evaluate_margin(zero, ri0, None, backend, tol, stats)
        if ev.x is not None:
            res = _result(zero, grasp, 0.0, 0.0, ev.x, None, stats, t0, spec)
            return res
        cert = ev.c
    else:
        cert = ri0.null_vector
    upper = 0.0 if root == np.inf else 1.0 / root
    return _result(layout, grasp, upper, 0.0, x, cert, stats, t0, spec)


def _resist_probe(layout: Layout, w_s: NDArray[np.float64], nu: float | None, backend: str,
                  stats: Attempts) -> _Probe | None:
    """Whether ``layout`` resists the scaled wrench ``w_s`` at ``nu = 1/mu`` (``None``: the layout's own
    friction): ``("x", forces, root)``, ``("c", certificate, root)``, or ``None`` when no solver decides.

    Both answers are checked in numpy: the forces balance the wrench and lie in the cones; the Farkas
    certificate checks.  ``root`` is the ``nu`` up to which the forces stay admissible, or from which
    the certificate holds.
    """
    ri = rank_info(layout)
    d = layout.basis.shape[0]
    size = max(1.0, float(np.linalg.norm(w_s)))
    nuv = None if nu is None else _nu_vector(layout, nu)
    # Resisting w is invariant to scaling w (no force limits here), and the forces needed grow
    # like |w| nu: solve for w / k, k = max(1, nu), so that they stay of the order of |w|, and
    # scale the witness back.  Unscaled, friction below ~1e-4 needs forces the solvers cannot
    # resolve.
    k = 1.0 if nu is None else max(1.0, nu)
    w_k = w_s / k
    prog = distribution_program(layout, w_k, "min_total_normal", nu=nuv)

    def check(sol: ConicSolution) -> _Probe:
        if sol.status in ("solved", "almost_solved"):
            x = project_kernel(ri, layout, sol.x[:layout.n], -w_k)
            scale = max(size / k, float(np.abs(x).max()))
            if np.linalg.norm(layout.basis @ x + w_k) > 1e-9 * scale:
                raise CheckFailed("wrench not in the span of the contacts")
            if cone_margins(layout, x, nuv).min() < -1e-9 * scale:
                raise CheckFailed("witness outside the cones")
            return "x", k * x, float(margin_roots(layout, x).min()) if nu is not None else np.inf
        if sol.status in ("primal_infeasible", "almost_primal_infeasible"):
            if farkas_violation(prog, sol.z) > 1e-7:
                raise CheckFailed("Farkas certificate does not check")
            c = sol.z[:d] / np.linalg.norm(sol.z[:d])
            if nu is None:
                return "c", c, 0.0
            return "c", c, float(dual_roots(layout, c).max()) if c @ w_s > 0 else nu
        raise CheckFailed("solver did not finish")

    try:
        return solve_checked(prog, backend, check, stats)
    except SolverError:
        return None


def _min_friction_wrench(grasp: Grasp, layout: Layout, w: NDArray[np.float64], backend: str, stats: Attempts,
                         t0: float, spec: tuple[str, int]) -> MinFrictionResult:
    """Bisection on ``log nu`` for resisting ``w``; both ends tightened by exact roots.

    A feasible solve gives forces ``x`` with ``G f = -w`` (projected exactly)
    that stay admissible up to ``margin_roots(x)``; an infeasible one gives the
    wrench part ``c`` of a Farkas certificate (``W' c`` in the dual cones and
    ``c . w > 0``), valid from ``dual_roots(c)`` on.  Probes that the solvers
    cannot decide (the feasible set degenerates to a point at ``mu*``) are moved.
    """
    w_s = layout.scale_wrench(w)

    def feasible(nu: float) -> _Probe | None:
        return _resist_probe(layout, w_s, nu, backend, stats)

    first = feasible(0.0)
    if first is None:
        raise SolverError("no solver decides whether the wrench can be resisted at all", status=stats.status,
                          backend=stats.backend, problem="min friction (wrench)")
    if first[0] == "c":
        return _result(layout, grasp, np.inf, np.inf, None, first[1], stats, t0, spec)
    best_x, best_cert = first[1], None
    lo_nu, hi_nu = max(first[2], 0.0), np.inf   # resisted for nu <= lo_nu; not for nu >= hi_nu
    undecided = 0
    for _ in range(MAX_STEPS):
        if lo_nu == np.inf:
            return _result(layout, grasp, 0.0, 0.0, best_x, None, stats, t0, spec)
        if lo_nu >= NU_CAP:  # mu* < 1e-9: report the witness's value, lower end 0
            return _result(layout, grasp, 1.0 / lo_nu, 0.0, best_x, None, stats, t0, spec)
        if hi_nu <= lo_nu * (1 + REL_GAP):
            break
        if hi_nu == np.inf:
            probe = lo_nu * (1.0 + 7.0 / (1.0 + undecided)) if lo_nu >= 0.125 else 1.0 / (1.0 + undecided)
        else:
            frac = (0.5, 0.25, 0.75, 0.1, 0.9)[undecided % 5]
            floor = max(lo_nu, min(1e-6, 0.5 * hi_nu))   # mu* above 1e6 is not worth resolving in log scale
            probe = np.exp((1 - frac) * np.log(floor) + frac * np.log(hi_nu))
        res = feasible(probe)
        if res is None:
            undecided += 1
            if undecided > 12:
                break
            continue
        kind, v, root = res
        if kind == "x" and root > lo_nu:
            lo_nu, best_x = root, v
        elif kind == "c" and root < hi_nu:
            hi_nu, best_cert = max(root, lo_nu), v
    gap = hi_nu / lo_nu - 1 if lo_nu > 0 else np.inf
    if gap > STALL_GAP and hi_nu == np.inf and lo_nu >= STALL_NU:
        # the witnesses reach tiny friction and no probe separates: decide mu = 0 itself
        zero = build_layout(grasp.with_mu(0.0), spec)
        res = _resist_probe(zero, zero.scale_wrench(w), None, backend, stats)
        if res is not None and res[0] == "x":
            return _result(zero, grasp, 0.0, 0.0, res[1], None, stats, t0, spec)
        if res is not None:      # fails without friction: the certified bracket [0, 1/lo_nu]
            return _result(layout, grasp, _inv(lo_nu), 0.0, best_x, res[1], stats, t0, spec)
    if gap > STALL_GAP:
        raise SolverError(f"friction search for the wrench stalled with bracket [{_inv(hi_nu)}, {_inv(lo_nu)}]",
                          status=stats.status, backend=stats.backend, problem="min friction (wrench)")
    return _result(layout, grasp, _inv(lo_nu), _inv(hi_nu), best_x, best_cert, stats, t0, spec)
