"""Least common friction coefficient for resisting one external wrench: bisection on ``log nu``.

``nu = 1/mu`` on every frictional contact.  A probe at ``nu`` solves the
``min_total_normal`` distribution program; its answer is checked in numpy
either way: forces ``x`` with ``G f = -w`` (projected exactly) that stay
admissible up to ``margin_roots(x)``, or the wrench part ``c`` of a Farkas
certificate, valid from ``dual_roots(c)`` on.  Torques about
``grasp.reference``, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..certificates import farkas_violation
from ..cones import Layout, build_layout, cone_margins, dual_roots, margin_roots
from ..errors import SolverError
from ..formulations import distribution_program
from ..grasp import Grasp
from ..program import SOLVED_LIKE, ConicSolution
from .common import Attempts, CheckFailed, project_kernel, rank_info, solve_checked
from .distribution import wrench_certificate
from ._friction_probes import nu_vector
from ._friction_search import MAX_STEPS, NU_CAP, REL_GAP

# probes without a certificate yet step up by this factor over the witness root (fewer when undecided)
GROWTH = 8.0
# witness roots below this start the upward steps from nu = 1 instead (small roots grow too slowly)
SMALL_ROOT = 0.125
# where probes land in the bracket (log scale): the middle first, then nearer each end when undecided
FRACTIONS = (0.5, 0.25, 0.75, 0.1, 0.9)
# undecided probes (no solver decides) before the search stops with the bracket it has
MAX_UNDECIDED = 12
# mu* above 1e6 is not worth resolving in log scale: the bracket's lower end is floored here (nu)
NU_FLOOR = 1e-6

Probe = tuple[str, NDArray[np.float64], float]   # ("x" or "c", forces or certificate, root nu)


@dataclass(frozen=True)
class WrenchEnd:
    """The end of the wrench search: ``mu`` (witness), ``lower`` (certificate), on ``layout``."""

    layout: Layout
    mu: float
    lower: float
    forces: Optional[NDArray[np.float64]]
    certificate: Optional[NDArray[np.float64]]


def resist_probe(layout: Layout, w_s: NDArray[np.float64], nu: float | None, backend: str,
                 stats: Attempts) -> Probe | None:
    """Whether ``layout`` resists the scaled wrench ``w_s`` at ``nu`` (``None``: the layout's own friction).

    ``("x", forces, root)``, ``("c", certificate, root)``, or ``None`` when no
    solver decides.  ``root`` is the ``nu`` up to which the forces stay
    admissible, or from which the certificate holds.
    """
    ri = rank_info(layout)
    d = layout.basis.shape[0]
    size = max(1.0, float(np.linalg.norm(w_s)))
    nuv = None if nu is None else nu_vector(layout, nu)
    # Resisting w is invariant to scaling w (no force limits here), and the forces needed grow
    # like |w| nu: solve for w / k, k = max(1, nu), so that they stay of the order of |w|, and
    # scale the witness back.  Unscaled, friction below ~1e-4 needs forces the solvers cannot resolve.
    k = 1.0 if nu is None else max(1.0, nu)
    w_k = w_s / k
    prog = distribution_program(layout, w_k, "min_total_normal", nu=nuv)

    def check(sol: ConicSolution) -> Probe:
        if sol.status in SOLVED_LIKE:
            x = project_kernel(ri, layout, sol.x[:layout.n], -w_k)
            scale = max(size / k, float(np.abs(x).max()))
            if np.linalg.norm(layout.basis @ x + w_k) > 1e-9 * scale:
                raise CheckFailed("wrench not in the span of the contacts")
            if cone_margins(layout, x, nuv).min() < -1e-9 * scale:
                raise CheckFailed("witness outside the cones")
            return "x", k * x, float(margin_roots(layout, x).min()) if nu is not None else np.inf
        if sol.status in ("primal_infeasible", "almost_primal_infeasible"):
            c = sol.z[:d] / np.linalg.norm(sol.z[:d])
            if not (wrench_certificate(layout, c, w_k, None, nuv) or farkas_violation(prog, sol.z) <= 1e-7):
                raise CheckFailed("Farkas certificate does not check")
            if nu is None:
                return "c", c, 0.0
            return "c", c, float(dual_roots(layout, c).max()) if c @ w_s > 0 else nu
        raise CheckFailed("solver did not finish")

    try:
        return solve_checked(prog, backend, check, stats)
    except SolverError:
        return None


def _next_probe(lo_nu: float, hi_nu: float, undecided: int) -> float:
    """Upward steps while no certificate exists, else a log-scale split of ``[lo_nu, hi_nu]``."""
    if hi_nu == np.inf:
        return lo_nu * (1.0 + (GROWTH - 1.0) / (1.0 + undecided)) if lo_nu >= SMALL_ROOT else 1.0 / (1.0 + undecided)
    frac = FRACTIONS[undecided % len(FRACTIONS)]
    floor = max(lo_nu, min(NU_FLOOR, 0.5 * hi_nu))
    return float(np.exp((1 - frac) * np.log(floor) + frac * np.log(hi_nu)))


def wrench_search(grasp: Grasp, layout: Layout, w: NDArray[np.float64], backend: str, stats: Attempts,
                  spec: tuple[str, int]) -> WrenchEnd:
    """Bisection on ``log nu`` for resisting ``w``; both ends tightened by exact roots.

    Probes the solvers cannot decide (the feasible set degenerates to a point
    at ``mu*``) are moved.  When the probes stop deciding before the bracket
    is closed, the certified bracket is returned as it is (``mu = 0`` decided
    with the frictionless program when no probe separated).
    """
    w_s = layout.scale_wrench(w)
    first = resist_probe(layout, w_s, 0.0, backend, stats)
    if first is None:
        raise SolverError("no solver decides whether the wrench can be resisted at all", status=stats.status,
                          backend=stats.backend, problem="min friction (wrench)")
    if first[0] == "c":
        return WrenchEnd(layout, np.inf, np.inf, None, first[1])
    best_x, best_cert = first[1], None
    lo_nu, hi_nu = max(first[2], 0.0), np.inf   # resisted for nu <= lo_nu; not for nu >= hi_nu
    undecided = 0
    for _ in range(MAX_STEPS):
        if lo_nu == np.inf:
            return WrenchEnd(layout, 0.0, 0.0, best_x, None)
        if lo_nu >= NU_CAP:  # mu* < 1e-6: report the witness's value, lower end 0
            return WrenchEnd(layout, 1.0 / lo_nu, 0.0, best_x, None)
        if hi_nu <= lo_nu * (1 + REL_GAP) or undecided > MAX_UNDECIDED:
            break
        res = resist_probe(layout, w_s, _next_probe(lo_nu, hi_nu, undecided), backend, stats)
        if res is None:
            undecided += 1
            continue
        kind, v, root = res
        if kind == "x" and root > lo_nu:
            lo_nu, best_x = root, v
        elif kind == "c" and root < hi_nu:
            hi_nu, best_cert = max(root, lo_nu), v
    if hi_nu == np.inf:
        return _zero_friction_end(grasp, layout, w, lo_nu, best_x, backend, stats, spec)
    if not lo_nu > 0:
        raise SolverError(f"friction search for the wrench stalled with bracket [{1.0 / hi_nu}, inf]",
                          status=stats.status, backend=stats.backend, problem="min friction (wrench)")
    return WrenchEnd(layout, 1.0 / lo_nu, 1.0 / hi_nu, best_x, best_cert)


def _zero_friction_end(grasp: Grasp, layout: Layout, w: NDArray[np.float64], lo_nu: float,
                       best_x: NDArray[np.float64], backend: str, stats: Attempts,
                       spec: tuple[str, int]) -> WrenchEnd:
    """No probe separated: decide ``mu = 0`` with the frictionless program (else the bracket ``[0, 1/lo_nu]``)."""
    zero = build_layout(grasp.with_mu(0.0), spec)
    res = resist_probe(zero, zero.scale_wrench(w), None, backend, stats)
    if res is None:
        raise SolverError("no solver decides whether the wrench can be resisted without friction",
                          status=stats.status, backend=stats.backend, problem="min friction (wrench)")
    if res[0] == "x":
        return WrenchEnd(zero, 0.0, 0.0, res[1], None)
    return WrenchEnd(layout, 1.0 / lo_nu if lo_nu > 0 else np.inf, 0.0, best_x, res[1])
