"""One trial of the friction search: a margin solve at ``nu = 1/mu`` read as two exact bounds on ``nu*``.

Conventions as in :func:`graspopt.min_friction`: ``nu = 1/mu`` is the common
inverse friction coefficient of every frictional contact, ``s*(nu)`` the
optimal margin of :func:`graspopt.force_closure` (non-increasing in ``nu``),
``nu*`` its root.  A solve at ``nu`` yields, whatever the sign of ``s*``, a
witness ``x`` (internal forces in ``ker W``, force closure for every
``nu' <`` its root) and a separating wrench ``c`` (not force closure for every
``nu' >=`` its root).  Both roots are computed in numpy from ``x`` and ``c``;
nothing from the solver is trusted but those two vectors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..cones import Layout, certificate_root, certificate_root_estimate, cone_margins, margin_roots
from ..errors import SolverError
from ..formulations.force_closure import MarginProgram
from ..program import SOLVED_LIKE, ConicSolution
from .common import Attempts, CheckFailed, RankInfo
from .force_closure import solve_margin, witness_forces

# least normal force per contact (unit total) for a witness to count: a contact at solver-noise
# level is on the boundary of its cone, not inside (seen on a frictionless contact idling at 1e-16)
WITNESS_MIN_PUSH = 1e-9
# a solve this far inside (m s*) skips the certificate: its dual separates only far above nu*, if at all
# (skipping it changed no solve count on 2700 random and 2800 sampled grasps)
SKIP_CERT_MARGIN = 1e-3
# a contact this far (unit total normal force) above the least margin is slack (zero multiplier)
SLACK_MARGIN = 1e-6
# an inexact root estimate this close above hi may still tighten it once the certificate is purified
ESTIMATE_SLACK = 1e-4
# a certified probe's certificate may separate from this far (relative) above the probe: rounding of
# roots on the boundary of the dual cones, well below the final bracket width
PROBE_SLACK = 1e-7

Bound = tuple[float, NDArray[np.float64]]   # (root nu, unit-total witness forces or unit certificate)
Model = tuple[float, float, float]          # (nu, s*, d s*/d nu) of a solved trial


@dataclass(slots=True)
class Bracket:
    """``nu*`` in ``[lo, hi]``: force closure for every ``nu < lo``, not for any ``nu >= hi``.

    Updated in place by the search (one per call, never shared).

    Attributes
    ----------
    lo, hi : float
        Exact roots (``nu = 1/mu``) of ``witness`` and ``certificate``.
    witness : ndarray (n,) or None
        Local internal forces, unit total normal force, strictly inside every cone below ``lo``.
    certificate : ndarray (D,) or None
        Unit wrench (scaled basis) separating from ``hi`` on.
    """

    lo: float = 0.0
    hi: float = np.inf
    witness: Optional[NDArray[np.float64]] = None
    certificate: Optional[NDArray[np.float64]] = None

    def tighten(self, wx: Bound | None, wc: Bound | None) -> bool:
        """Move each end in where the new bound is tighter; whether either moved."""
        moved = False
        if wx is not None and wx[0] > self.lo:
            self.lo, self.witness = wx
            moved = True
        if wc is not None and wc[0] < self.hi:
            self.hi, self.certificate = wc
            moved = True
        return moved

    def closed(self, rel: float) -> bool:
        """Whether ``hi <= lo (1 + rel)``."""
        return bool(self.hi <= self.lo * (1.0 + rel))


def nu_vector(layout: Layout, nu: float) -> NDArray[np.float64]:
    """Per-contact ``nu``: the common value on frictional contacts, 0 on frictionless ones."""
    return np.where(layout.structure.frictional, nu, 0.0)


def witness_root(layout: Layout, x: NDArray[np.float64], fn: NDArray[np.float64] | None = None,
                 total: float = 1.0) -> float:
    """Largest ``nu`` below which the internal force ``x`` shows force closure.

    ``fn`` are its normal forces (default ``x[normal_idx]``) and ``total`` their sum (default 1).
    Every contact must push with at least :data:`WITNESS_MIN_PUSH` of the total; then ``x`` is
    strictly inside every cone for each ``nu`` below its exact root (:func:`~graspopt.cones.margin_roots`).
    """
    if fn is None:
        fn = x[layout.normal_idx]
    if float(np.minimum.reduce(fn)) < WITNESS_MIN_PUSH * total:
        return -np.inf
    return float(np.minimum.reduce(margin_roots(layout, x)))


def bracket_step(layout: Layout, ri: RankInfo, nu: float, backend: str, stats: Attempts, hi: float = np.inf,
                 slack: bool = False) -> tuple[Bound | None, Bound | None, Model | None]:
    """One solve of the margin program at ``nu`` (first accepted answer); both sides give exact bounds.

    ``slack=True`` (after solves that did not narrow the bracket) also tries
    the certificate that complementary slackness predicts: contacts whose
    margin in ``x`` is clearly above the least one have zero multipliers, so
    ``c`` is projected off their wrench columns.  On a plateau ``s* = 0``
    (one contact idles while the others hold the object strictly inside
    their cones) the interior-point dual mixes in those contacts and its
    root stays at the plateau's far end; the projected one is exact at
    ``nu*``.  Returns ``((root, x) or None, (root, c) or None, (nu, s*, slope) or None)``.
    """
    def check(sol: ConicSolution, mp: MarginProgram) -> tuple[Bound | None, Bound | None, Model | None]:
        return read_bounds(layout, ri, nu, sol, mp, hi, slack)

    nu = float(nu)
    return solve_margin(layout, ri, nu, backend, check, stats)


def certified_probe(layout: Layout, ri: RankInfo, nu: float, backend: str,
                    stats: Attempts) -> tuple[Bound | None, Bound | None] | None:
    """A decided verdict at ``nu``: a witness with root ``>= nu`` or a certificate with root near ``nu``.

    The solve is retried (high accuracy, another backend) until one of the
    two bounds reaches ``nu``, so every decided probe moves an end of the
    bracket to it; ``None`` when no solver decides (a degenerate optimum the solvers cannot
    resolve at ``nu``).
    """
    def check(sol: ConicSolution, mp: MarginProgram) -> tuple[Bound | None, Bound | None]:
        wx, wc, _ = read_bounds(layout, ri, nu, sol, mp, np.inf, True, force=True)
        if (wx is not None and wx[0] >= nu) or (wc is not None and wc[0] <= nu * (1.0 + PROBE_SLACK)):
            return wx, wc
        raise CheckFailed(f"neither bound decides nu = {nu:.9g}")

    try:
        return solve_margin(layout, ri, float(nu), backend, check, stats)
    except SolverError:
        return None


def read_bounds(layout: Layout, ri: RankInfo, nu: float, sol: ConicSolution, mp: MarginProgram, hi: float,
                slack: bool, force: bool = False) -> tuple[Bound | None, Bound | None, Model | None]:
    """The witness bound, the certificate bound and the Newton model of one solver answer at ``nu``.

    The certificate is built only when it can tighten ``hi`` (judged from
    ``W' c`` first, cheaply) or ``force=True``.
    """
    x: NDArray[np.float64] | None = None
    wx: Bound | None = None
    total = 0.0
    solved = sol.status in SOLVED_LIKE
    if solved:
        x = witness_forces(mp, ri, sol)
        fn = x[layout.structure.normal_rows]
        total = float(np.add.reduce(fn))
        if total > 0:
            root = witness_root(layout, x, fn, total)   # scale-free: x need not be normalised first
            wx = (root, x / total) if root > 0 else None
    elif sol.status not in ("primal_infeasible", "almost_primal_infeasible"):
        raise CheckFailed("solver did not finish")
    model = newton_model(nu, sol, mp, x) if solved else None
    if solved and layout.m * mp.margin(sol.x) > SKIP_CERT_MARGIN:
        return wx, None, model
    idle = slack_contacts(layout, x, total, nu) if slack else None
    return wx, certificate_bound(layout, ri, mp.wrench_residual(sol.z), hi, idle, force), model


def slack_contacts(layout: Layout, x: NDArray[np.float64] | None, total: float,
                   nu: float) -> NDArray[np.bool_] | None:
    """Contacts whose margin in ``x`` is clearly above the least (zero multipliers), or None."""
    if x is None or not total > 0:
        return None
    margins = cone_margins(layout, x / total, nu)
    idle = margins > float(np.minimum.reduce(margins)) + SLACK_MARGIN
    return idle if idle.any() else None


def certificate_bound(layout: Layout, ri: RankInfo, gres: NDArray[np.float64], hi: float,
                      idle: NDArray[np.bool_] | None, force: bool) -> Bound | None:
    """The separating wrench ``c`` with ``W' c`` the row-space part of ``gres``, and its exact root.

    Tries ``c`` purified (:func:`~graspopt.cones.certificate_root`) and projected
    off the ``idle`` contacts; the smallest root wins.  ``force=True`` builds it
    even when the cheap estimate says it cannot tighten ``hi``.  None when it
    separates for no ``nu``.
    """
    coords = ri.row_coordinates(gres)
    root, exact = certificate_root_estimate(layout, coords @ ri.row_basis)
    if not root < hi * (1.0 if exact else 1.0 + ESTIMATE_SLACK) and idle is None and not force:
        return None
    zw = ri.transpose_solve(gres, coords)
    norm = float(np.sqrt(zw @ zw))
    if not (norm > 0 and np.isfinite(norm)):
        return None
    c = zw / norm
    best = (root, c) if exact else certificate_root(layout, c)
    if idle is not None:
        best = min(best, certificate_root(layout, c, idle=idle), key=lambda b: b[0])
    return best if np.isfinite(best[0]) else None


def newton_model(nu: float, sol: ConicSolution, mp: MarginProgram, x: NDArray[np.float64] | None) -> Model | None:
    """``(nu, s*, d s*/d nu)`` of a solved trial (``d s*/d nu`` from the duals), or None when unusable."""
    slope = mp.nu_slope(sol.x, sol.z, x)   # common nu on every frictional contact
    s_opt = mp.margin(sol.x)
    return (nu, s_opt, slope) if slope < 0 and np.isfinite(s_opt) else None
