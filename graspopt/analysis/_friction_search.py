"""The force-closure friction search: Newton's steps on ``s*(nu)`` inside a certified bracket.

``nu = 1/mu`` (common to every frictional contact); ``s*(nu)`` is the optimal
margin, non-increasing, with root ``nu*``.  Every trial tightens a
:class:`~graspopt.analysis._friction_probes.Bracket` whose ends are exact
roots of a witness and of a separating wrench.  The trials are Newton's steps
(``d s*/d nu`` from the duals), bisection when Newton stops helping, and, when
the solvers stop narrowing the bracket (degenerate optima), a bisection with
certified probes (:func:`certified_bisection`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast

import numpy as np
from numpy.typing import NDArray

from ..cones import Layout
from .common import Attempts, RankInfo
from .force_closure import evaluate_margin
from ._friction_probes import Bracket, Model, bracket_step, certified_probe, nu_vector, witness_root

REL_GAP = 9e-7       # final bracket width: upper/lower - 1 < 1e-6, so mu is within 1e-6 (relative) of mu*
FINAL_BIAS = 1e-7    # relative offset below the root estimate for the last trial
FINAL_STEP = 1e-3    # a Newton step shorter than this (relative) starts the final approach
MAX_STEPS = 80       # trials of the Newton search (typically 3-5 are used)
NU_CAP = 1e6         # mu below 1e-6 is settled by a solve at mu = 0
# solves in a row that narrow nothing before the certified bisection takes over (a degenerate optimum)
MAX_STALLS = 12
# stalls with no certificate at all before s*(nu) counts as decaying to zero (mu* = 0 or unresolvable)
DECAY_STALLS = 3
# without a witness, follow Newton down only while it moves by at least 2% ...
NEWTON_DOWN_MIN = 0.98
# ... and at most a factor 4 (on a plateau s* = 0 Newton does not move; far jumps are noise)
NEWTON_DOWN_MAX = 0.25
# with no certificate yet, trust Newton only within this factor above the witness root
NEWTON_REACH = 8.0
# a solve narrowed the bracket if the gap at least halved ...
GAP_SHRINK = 0.5
# ... or one end moved by this fraction of the width
END_MOVE = 0.05
# brackets wider than this ratio are bisected in log scale
LOG_RATIO = 4.0
# Newton trials keep this fraction of the width (of lo, if smaller) away from the ends
NEWTON_PAD = 1e-3
# where stalled trials land in the bracket: the middle first, then nearer and nearer each end
STALL_FRACTIONS = (0.5, 0.25, 0.75, 0.1, 0.9, 0.02, 0.98)
# first trial: 1 / mean(mu) of the grasp, clipped to this range of nu
FIRST_NU = (1e-2, 1e2)
# certified bisection: probes in total, and undecided probes in a row before it stops
BISECT_PROBES = 40
BISECT_UNDECIDED = 4

End = Literal["closed", "stalled", "infinite", "frictionless"]


@dataclass(slots=True)
class _Search:
    """The state of the Newton search between trials."""

    probe: float                      # the next trial nu
    bracket: Bracket
    models: list[Model]               # (nu, s*, d s*/d nu) of the solved trials
    newton: float | None = None       # the root estimate from the solved trials
    stalled: int = 0                  # trials in a row that did not narrow the bracket
    used_newton: bool = False         # whether the last trial was Newton's estimate
    newton_misses: int = 0            # Newton trials that narrowed nothing (with a finite hi)


def search(layout: Layout, ri: RankInfo, first: float, backend: str, tol: float,
           stats: Attempts) -> tuple[End, Bracket]:
    """Run the search from the trial ``nu = first``; return how it ended and the bracket.

    ``"closed"``: ``hi <= lo (1 + REL_GAP)``; ``"infinite"``: a certificate
    separates even at ``nu = 0`` (no friction suffices); ``"frictionless"``:
    the witnesses reach ``nu >= NU_CAP`` or ``s*`` decays to zero with no
    certificate (``mu = 0`` is decided separately); ``"stalled"``: the trials
    stopped narrowing the bracket (see :func:`certified_bisection`).
    """
    br = Bracket()
    st = _Search(first, br, [])
    for _ in range(MAX_STEPS):
        if st.probe == 0.0:
            # no witness yet and no lower trial in sight: settle infinite friction (nu = 0) first
            ev = evaluate_margin(layout, ri, nu_vector(layout, 0.0), backend, tol, stats)
            if ev.x is None:
                br.hi, br.certificate = 0.0, ev.c
                return "infinite", br
            br.lo, br.witness = max(br.lo, witness_root(layout, ev.x)), ev.x
            st.newton = None
        else:
            end = _trial(layout, ri, backend, stats, st)
            if end is not None:
                return end, br
            if br.witness is None:
                st.probe = _downhill(st)
                continue
        if br.lo >= NU_CAP:
            return "frictionless", br
        if br.closed(REL_GAP):
            return "closed", br
        finite_hi = br.hi < np.inf
        st.used_newton = st.newton is not None and not st.stalled and not (st.newton_misses >= 2 and finite_hi)
        st.probe = next_probe(br.lo, br.hi, st.newton if st.used_newton else None, st.stalled, st.probe)
    return "stalled", br


def _trial(layout: Layout, ri: RankInfo, backend: str, stats: Attempts, st: _Search) -> End | None:
    """Solve at ``st.probe`` and update the state; an end of the search, or None to go on."""
    br = st.bracket
    before = (br.lo, br.hi)
    wx, wc, model = bracket_step(layout, ri, st.probe, backend, stats, br.hi, slack=st.stalled > 0)
    if model is not None:
        st.models.append(model)
    st.newton = root_estimate(st.models) if model is not None else None
    br.tighten(wx, wc)
    if br.hi == 0.0:   # the certificate separates even with infinite friction
        return "infinite"
    if progress(before, (br.lo, br.hi)):
        st.stalled = 0
    else:
        st.stalled += 1
        # a Newton trial that did not help: the optimum is degenerate (s* flat or tangent
        # at nu*) and Newton's estimates are noise there; bisect from now on
        st.newton_misses += st.used_newton and br.hi < np.inf
    if st.stalled > MAX_STALLS:
        return "stalled"
    if st.stalled >= DECAY_STALLS and br.hi == np.inf and br.lo > 0:
        # no certificate anywhere and the witnesses stopped improving: s*(nu) decays to zero
        # (force closure for every mu > 0 but not at 0, or mu* below what the solvers resolve)
        return "frictionless"
    return None


def _downhill(st: _Search) -> float:
    """Next trial while no witness exists: Newton's estimate if it moves down moderately, else ``nu = 0``."""
    nwt = st.newton
    return nwt if (nwt is not None and NEWTON_DOWN_MAX * st.probe < nwt < NEWTON_DOWN_MIN * st.probe) else 0.0


def progress(before: tuple[float, float], after: tuple[float, float]) -> bool:
    """Whether a solve narrowed the bracket ``(lo, hi)`` usefully.

    Yes when the gap ``hi/lo - 1`` at least halved or one end moved by 5% of the
    width; tiny moves of one end (a plateau of ``s* = 0``, where Newton's estimate
    is meaningless) count as a stall, so that the next trial moves through the bracket.
    """
    (l0, h0), (l1, h1) = before, after
    if not (l0 > 0 and np.isfinite(h0)):
        return after != before
    width = h0 - l0
    return h1 / l1 - 1.0 <= GAP_SHRINK * (h0 / l0 - 1.0) or max(l1 - l0, h0 - h1) >= END_MOVE * width


def first_probe(mu: NDArray[np.float64]) -> float:
    """First trial ``nu``: one over the mean friction coefficient ``mu`` of the frictional contacts."""
    mean = float(mu.mean()) if mu.size else 0.0
    return min(max(1.0 / mean, FIRST_NU[0]), FIRST_NU[1]) if mean > 0 else 2.0


def root_estimate(models: list[Model]) -> float:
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


def next_probe(lo: float, hi: float, newton: float | None, stalled: int, last: float = np.nan) -> float:
    """Newton's estimate of the root of ``s*(nu)`` from the last solve, kept well inside the bracket.

    After a solve that narrowed neither end (the solver's answer near a
    degenerate optimum is too inaccurate to tighten a root), the next trial
    moves through the bracket instead (:data:`STALL_FRACTIONS`).  A Newton
    step from ``last`` (the last trial) shorter than :data:`FINAL_STEP` means
    the estimate is already at the solvers' accuracy (a Newton step that
    short lands within a few 1e-7 of the root): the final approach.
    """
    if hi == np.inf and not (newton is not None and lo < newton < NEWTON_REACH * lo and not stalled):
        return 2.0 ** (1 + stalled) * lo
    if lo > 0 and not stalled and newton is not None and abs(newton - last) < FINAL_STEP * newton:
        # final approach: aim just below the estimate, so that the trial lands on the force-closure
        # side (a trial above nu* gives a tight certificate but a poor witness; one just below
        # gives both, closing the bracket in one solve)
        return float(min(max(newton * (1.0 - FINAL_BIAS), lo * (1.0 + 1e-12)), hi))
    if hi == np.inf:
        return cast(float, newton)   # not None: the first test returned otherwise
    if stalled or newton is None:
        return split(lo, hi, STALL_FRACTIONS[stalled % len(STALL_FRACTIONS)])
    pad = NEWTON_PAD * min(hi - lo, lo)
    return float(min(max(newton, lo + pad), hi - pad))


def split(lo: float, hi: float, frac: float) -> float:
    """The point ``frac`` of the way from ``lo`` to ``hi`` (in log scale for wide brackets)."""
    return float(lo * (hi / lo) ** frac if hi > LOG_RATIO * lo else lo + frac * (hi - lo))


def certified_bisection(layout: Layout, ri: RankInfo, br: Bracket, backend: str, stats: Attempts) -> Bracket:
    """Narrow a stalled bracket (in place) with certified probes (:func:`~._friction_probes.certified_probe`).

    Each probe is retried until a witness shows force closure at it or a
    certificate separates from (just above) it, so every decided probe cuts
    the bracket there.  Undecided probes (no solver resolves the optimum at
    that ``nu``) move through the bracket by :data:`STALL_FRACTIONS`; the
    bisection stops at ``REL_GAP``, after :data:`BISECT_UNDECIDED` undecided
    probes in a row, or after :data:`BISECT_PROBES` probes.  The ends stay exact roots.
    """
    undecided = 0
    for _ in range(BISECT_PROBES):
        if br.closed(REL_GAP) or undecided >= BISECT_UNDECIDED or not (br.lo > 0 and np.isfinite(br.hi)):
            break
        nu = split(br.lo, br.hi, STALL_FRACTIONS[undecided % len(STALL_FRACTIONS)])
        bounds = certified_probe(layout, ri, nu, backend, stats)
        undecided = 0 if bounds is not None and br.tighten(*bounds) else undecided + 1
    return br
