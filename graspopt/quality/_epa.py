"""The expanding polytope of :func:`graspopt.quality.epsilon` (as in EPA, with a local accelerator).

Keep a finite set ``P`` of points of the grasp wrench space ``K`` -- sample
points of the contact wrench sets ``S_i`` (L1) or sums of one point of each
``conv({0} u S_i)`` (L-infinity).

* **Lower bound.**  ``conv(P)`` lies inside ``K``, so the smallest facet
  offset of ``conv(P)`` (qhull) is at most epsilon (0 while the origin is
  not inside ``conv(P)``).  With exact cones and the L1 norm, beyond
  ``REGIONAL_POINTS`` points the sphere of directions is split into caps
  around the weak directions the accelerator found and the rest, and each
  part gets its own (small) hull (:mod:`graspopt.quality._regions`): one hull
  of all points has about the product of the samples per contact as facets,
  which is what made grasps with many equally weak directions slow.
* **Upper bound.**  ``h(u) >= epsilon`` for every unit ``u``, so the smallest
  support value found is an upper bound; ``h`` is evaluated in closed form,
  for many directions at once.
* **Refinement.**  Query ``h`` at the normals of the facets whose offset is
  below ``(1 - rtol) * upper`` (all at once, vectorised) and add the support
  points there -- the maximisers, on the boundary of ``K`` -- of every
  contact that lies beyond the facet plane.  A new point is skipped when a
  point of the same contact lies within an angle whose arc sagitta is the
  remaining gap (coarse far from the minimum, fine near it).
  Stop when ``lower >= (1 - rtol) * upper``.
* **Start.**  L1: 3 points on each contact's circle (the 6 octahedron
  vertices of a soft finger's ellipsoid, both ends of a planar or
  torsion-only contact, the normal wrench of a frictionless one);
  L-infinity: support points in the ``2 D`` axis directions and ``2 D``
  fixed random ones.
* **Accelerator** (:mod:`graspopt.quality._accelerator`).  A local
  minimiser of ``h`` on the sphere by a few radial programs (SOCPs whose
  output is only a search direction: bounds come from numpy and qhull
  alone).  If the local minimum is not the global one, the hull shows it (a
  low facet elsewhere) and the refinement continues there.  It is started
  from every facet within 5% of ``upper`` that is more than 0.2 rad from the
  minima already known and outside the caps (at most 12 per round); around
  each minimum found, the touching points of the active contacts and their
  neighbours at the angle ``3 sqrt(rtol)`` are added.
* **Symmetry** (:mod:`graspopt.quality._symmetry`).  From the second weak
  direction on, the checked symmetries of the contact wrench sets give
  every cap its images, which take its bound (less a rounding margin)
  without a hull of their own; the regional rounds then begin at once.

Both bounds hold after any number of rounds; every hull is checked in numpy
before its offsets are used (:mod:`graspopt.quality._hull`).  Each point
belongs to one part (its ``tag``): support points go to the cap containing
their facet normal (global hull) or to the cap whose hull asked for them,
the accelerator's points to the cap of its minimum.  When the regional
rounds stop unconverged, the lower bound is the regional one if the global
part was certified, else the inradius of the hull of all points (0 beyond
``FALLBACK_POINTS`` points).  A global hull short of the level only near a
few directions is certified outside their spoiled caps, which become caps of
their own (:mod:`graspopt.quality._subcaps`, with their images), instead of
being rebuilt.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverError
from ._accelerator import accelerate, fold
from ._hull import Facets, hull_facets
from ._model import WrenchModel, initial_z
from ._points import Points
from ._regions import CAP_RADIUS, Cap, cap_of, virtual_points
from ._subcaps import facet_vertices, symmetric_covering
from ._symmetry import ANGLE_PAD, MARGIN, set_size, wrench_symmetries

MAX_POINTS = 800          # refinement stops (converged=False) beyond this many hull points
MAX_QUERY = 400           # support queries per round (lowest facets first)
COARSE = 0.3              # first round: angle tolerance (rad) for the far facets' support points
TAU_FAR = 0.05            # first round: "far" facets have h above (1 + TAU_FAR) * upper
REGIONAL_POINTS = 60      # exact cones, L1: beyond this many points, regional hulls (graspopt.quality._regions)
REGIONAL_TOTAL = 8000    # regional rounds: at most this many points in all the hulls together
FALLBACK_POINTS = 400     # unconverged regional run: full-hull lower bound up to this many points
SAG = 2.0                 # dedup angle of a support point: arc sagitta up to the whole remaining gap
TAG_CAPS = 4              # this many caps (weak directions): each cap's points deduplicated within the cap
SPLIT_CAPS = 8            # a global hull short of its level is split into at most this many caps ...
SPLIT_RADIUS = 0.8 * CAP_RADIUS   # ... each at most this wide (graspopt.quality._subcaps) ...
SPLIT_COST = 2.0          # ... when their seed points' squares sum to at most this times the hull's points squared


@dataclass(frozen=True)
class EpaOutcome:
    """Bounds and counters of one run (see :func:`expanding_polytope`)."""

    lower: float
    upper: float
    direction: NDArray[np.float64]
    rounds: int
    points: int
    socp_solves: int
    converged: bool
    hull_builds: int
    facets: int


@dataclass(eq=False)
class _Search:
    """The state of one run (local to the call)."""

    model: WrenchModel
    norm: str
    rtol: float
    backend: str
    spread: float
    upper: float = np.inf
    u_best: NDArray[np.float64] | None = None
    known: list[NDArray[np.float64]] = field(default_factory=list)
    nsoc: int = 0
    builds: int = 0
    facets: int = 0
    caps: list[Cap] = field(default_factory=list)
    global_lower: float | None = None                          # certified bound outside the caps
    cap_lower: dict[int, float] = field(default_factory=dict)  # certified bounds on the caps
    cap_rho: dict[int, float] = field(default_factory=dict)    # latest local inradius per cap
    images: dict[int, tuple[int, NDArray[np.float64]]] = field(default_factory=dict)  # image cap: (source, T)
    sym: NDArray[np.float64] | None = None                     # the symmetries, once a cap needs them
    regional: bool = False                                     # the regional rounds have begun

    @property
    def target(self) -> float:
        return (1.0 - self.rtol) * self.upper

    @property
    def regional_ok(self) -> bool:
        """Whether the regional bound applies (exact cones, L1, ``REGIONAL_POINTS`` below ``MAX_POINTS``);
        else every point stays global (one hull of all points, throughout)."""
        return self.model.V is None and self.norm == "L1" and REGIONAL_POINTS < MAX_POINTS

    @property
    def level(self) -> float:
        """What the regional parts must certify (the target, short of hull rounding)."""
        return (1.0 - max(self.rtol, 2e-8)) * self.upper

    def regional_lower(self) -> float:
        """``min(rho_0, rho_j)`` when the global part is certified (every local inradius bounds its cap),
        else 0; at least 0."""
        if self.global_lower is None:
            return 0.0
        rhos = [self.global_lower] + [self.cap_rho.get(j, 0.0) for j in range(len(self.caps))]
        return max(min(rhos), 0.0)

    def symmetries(self) -> NDArray[np.float64]:
        """The checked symmetries of the contact wrench sets (:mod:`graspopt.quality._symmetry`), found once."""
        if self.sym is None:
            self.sym = wrench_symmetries(self.model)
        return self.sym

    def margin(self) -> float:
        """What a bound loses on its way to an image cap (rounding of the symmetry)."""
        return MARGIN * set_size(self.model)

    def offer(self, val: NDArray[np.float64], U: NDArray[np.float64]) -> None:
        """Support values ``val`` at unit directions ``U``: keep the smallest as the upper bound."""
        if len(val):
            j = int(np.argmin(val))
            if val[j] < self.upper:
                self.upper, self.u_best = float(val[j]), U[j].copy()


def expanding_polytope(model: WrenchModel, norm: str, rtol: float, max_iter: int, backend: str) -> EpaOutcome:
    """Certified bounds on epsilon by the method of the module docstring (at most ``max_iter`` rounds)."""
    spread = float(np.clip(3.0 * np.sqrt(rtol), 0.05, 0.3))
    s = _Search(model, norm, rtol, backend, spread)
    pts = _initial_points(model, norm)
    lower, converged, regional = 0.0, False, False
    for it in range(max_iter):
        if not regional and s.regional_ok and (len(pts.P) > REGIONAL_POINTS or bool(s.images)):
            regional = pts.by_tag = s.regional = True
            for j, cap in enumerate(s.caps):   # points a cap lost to duplicates of other caps' ones
                if j not in s.images:
                    pts.add_local(cap.center, s.spread, tag=j)
        if regional:   # many points: a coarse global hull and small local ones (graspopt.quality._regions)
            converged = _regional_round(s, pts)
            lower = s.regional_lower()
        else:
            f = _counted_hull(s, pts.P)
            lower = max(float(f.offsets.min()), 0.0)
            # a hull of shrunk points cannot certify better than the shrink
            converged = bool(np.isfinite(s.upper) and lower >= (1.0 - max(rtol, 20.0 * f.shrink)) * s.upper)
        if converged or _too_many(pts, regional):
            break
        if not regional:
            _refine(s, pts, f, first=it == 0)
    if regional and not converged:
        lower = _fallback_lower(s, pts)
    if s.u_best is None:  # only when no round produced a query (cannot happen for max_iter >= 1)
        raise SolverError("epsilon: no support direction was evaluated", status="internal", backend="qhull")
    return EpaOutcome(lower=lower, upper=s.upper, direction=s.u_best, rounds=s.builds, points=len(pts.P),
                      socp_solves=s.nsoc, converged=converged, hull_builds=s.builds, facets=s.facets)


def _too_many(pts: Points, regional: bool) -> bool:
    """The point limit: ``MAX_POINTS`` per hull (each tag is one regional hull), ``REGIONAL_TOTAL`` in all."""
    if not regional:
        return len(pts.P) > MAX_POINTS
    _, per = np.unique(pts.tag, return_counts=True)
    return bool(per.max() > MAX_POINTS or len(pts.P) > REGIONAL_TOTAL)


def _counted_hull(s: _Search, P: NDArray[np.float64]) -> Facets:
    f = hull_facets(P)
    s.builds += 1
    s.facets += len(f.offsets)
    return f


def _regional_round(s: _Search, pts: Points) -> bool:
    """One round of the regional bound (:mod:`graspopt.quality._regions`): the global hull (until it is
    certified) and the hull of every cap not yet certified, each refined at its low facets.  True when
    every part is certified at the level ``s.level``."""
    level = s.level
    if s.global_lower is None:
        P = np.vstack([pts.P[pts.tag < 0], virtual_points(s.caps, level).reshape(-1, s.model.D)])
        f = _counted_hull(s, P)
        rho = float(f.offsets.min())
        if rho >= level:
            s.global_lower = rho
        else:
            s.global_lower = _split_global(s, pts, f)
            if s.global_lower is None:
                _refine(s, pts, f, first=False)
    scale = float(np.linalg.norm(pts.P, axis=1).max())
    margin = s.margin() if s.images else 0.0
    sources = {j for j, _ in s.images.values()}
    for j, cap in enumerate(s.caps):
        if j in s.cap_lower or j in s.images:
            continue
        idx = np.flatnonzero(pts.tag == j)
        f = _counted_hull(s, np.vstack([pts.P[idx], _center_points(s, cap), cap.far_points(scale)]))
        f = Facets(normals=f.normals, offsets=cap.bound_offsets(f.normals, f.offsets), shrink=f.shrink,
                   vertices=f.vertices)
        rho = float(f.offsets.min())
        s.cap_rho[j] = rho
        if rho >= level + (margin if j in sources else 0.0):   # its images must reach the level too
            s.cap_lower[j] = rho
        else:
            _refine(s, pts, f, first=False, tag=j)
    for k, (j, _) in s.images.items():   # an image cap: its source's bound, less the rounding margin
        if j in s.cap_rho:
            s.cap_rho[k] = s.cap_rho[j] - margin
        if j in s.cap_lower:
            s.cap_lower[k] = s.cap_lower[j] - margin
    return s.global_lower is not None and len(s.cap_lower) == len(s.caps)


def _split_global(s: _Search, pts: Points, f: Facets) -> float | None:
    """Certify the global part outside the spoiled caps of its low facets (:mod:`graspopt.quality._subcaps`).

    The level is ``split``, half way between the target and the upper bound (so the bracket stays within
    ``rtol``).  When at most ``SPLIT_CAPS`` caps of at most ``SPLIT_RADIUS`` cover the spoiled caps, and
    their seeds -- the global points that are vertices of the facets inside them -- are small enough
    (``SPLIT_COST``: facets grow faster than the square of the points), each becomes a cap of its own
    (the seeds and the support points of its low facets) and ``split`` is returned; else None (rebuild).
    The global hull is not built again, so the virtual points of later caps are not needed."""
    split = (1.0 - 0.5 * max(s.rtol, 2e-8)) * s.upper
    low = f.offsets < split
    N, b = f.normals[low], f.offsets[low]
    found = symmetric_covering(N, b, split, SPLIT_CAPS, SPLIT_RADIUS, s.symmetries() if s.sym is not None
                               else np.zeros((0, s.model.D, s.model.D)), ANGLE_PAD)
    if found is None or f.simplices is None:
        return None
    covers, images = found
    idx = np.flatnonzero(pts.tag < 0)   # the first rows of the global hull's points
    seeds = [idx[facet_vertices(f.normals, f.simplices, len(idx), c, r)] for c, r in covers]
    if sum((len(r) + 2 * s.model.D) ** 2 for r in seeds) > SPLIT_COST * len(idx) ** 2:
        return None
    first = len(s.caps)
    for (center, radius), rows in zip(covers, seeds):
        pts.add_z(pts.c[rows], pts.Z[rows], 1e-9, len(s.caps))
        s.caps.append(Cap.around(center, radius))
    for j, T, center, radius in images:   # they take their cap's bound (graspopt.quality._accelerator)
        s.images[len(s.caps)] = (first + j, T)
        s.caps.append(Cap.around(center, radius))
    tags = cap_of(s.caps[first:], N)
    mine = tags >= 0
    U, tags = fold(s, N[mine], tags[mine] + first)
    val, hc, Z = s.model.support(U, s.norm)
    s.offer(val, U)
    _add_support_points(s, pts, U, hc, Z, val, b[mine], tags)
    return split


def _center_points(s: _Search, cap: Cap) -> NDArray[np.float64]:
    """The L1 support point of ``K`` at the cap's center (a point of ``K``: it keeps the local hull full
    dimensional whatever the cap's own points are)."""
    _, hc, Z = s.model.support(cap.center[None], s.norm)
    i = int(hc[0].argmax())
    return s.model.contact_points(np.array([i]), Z[0, i][None])


def _fallback_lower(s: _Search, pts: Points) -> float:
    """A valid lower bound when the regional rounds did not converge: the regional one when the global
    part is certified, else the inradius of the hull of all points (up to ``FALLBACK_POINTS`` points)."""
    if s.global_lower is not None:
        return s.regional_lower()
    if len(pts.P) > FALLBACK_POINTS:
        return 0.0
    return max(float(_counted_hull(s, pts.P).offsets.min()), 0.0)


def _initial_points(model: WrenchModel, norm: str) -> Points:
    """L1: 3 points on each contact's circle (see :func:`initial_z`); L-infinity: the support points in
    the ``2 D`` axis directions and ``2 D`` fixed random ones."""
    pts = Points(model, norm)
    if norm == "L1":
        c, Z = initial_z(model, 3)
        pts.add_z(c, Z, 1e-9)
        return pts
    D = model.D
    U0 = np.random.default_rng(1).normal(size=(2 * D, D))
    U0 = np.vstack([np.eye(D), -np.eye(D), U0 / np.linalg.norm(U0, axis=1, keepdims=True)])
    _, hc, Z = model.support(U0, norm)
    pts.add_support(U0, hc, Z, 0.0)
    return pts


def _refine(s: _Search, pts: Points, f: Facets, first: bool, tag: int | None = None) -> None:
    """Query ``h`` at the low facets, run the accelerator, add the support points.

    ``tag``: the cap whose local hull ``f`` is (its points get that tag; no accelerator there), or None
    for the global hull (a point's tag is the cap containing its facet normal, -1 outside the caps; once
    points are compared by tag, a normal in an image cap is folded into its source cap,
    :func:`graspopt.quality._accelerator.fold`)."""
    sel = np.argsort(f.offsets)[:MAX_QUERY]
    if np.isfinite(s.upper):
        sel = sel[f.offsets[sel] < s.target]
    N, off = f.normals[sel], f.offsets[sel]
    val, hc, Z = s.model.support(N, s.norm)
    s.offer(val, N)
    tags = np.full(len(N), -1 if tag is None else tag, dtype=np.int64)
    if tag is None:
        accelerate(s, pts, N, val)
        # many weak directions (symmetric grasps): the run is about to go regional, so from now on a cap keeps the
        # points it needs even when another cap or the global hull has a close one (its hull lacks them)
        pts.by_tag = pts.by_tag or len(s.caps) >= TAG_CAPS
        tags = cap_of(s.caps, N)
        moved = np.isin(tags, list(s.images))
        # the same support values (permuted contacts) at the folded directions; one hull of all points
        # (before the regional rounds) needs its points where its facets are
        if s.regional and moved.any():
            N, tags = fold(s, N, tags)
            val, hc, Z = s.model.support(N, s.norm)
    keep = off < s.target
    if first:  # the coarse hull's far facets get their support point, coarsely
        far = keep & (val > (1.0 + TAU_FAR) * s.upper)
        pts.add_support(N[far], hc[far], Z[far], COARSE, dist=0.5 * (val[far] - off[far]), tag=tags[far])
    elif keep.any():
        _add_support_points(s, pts, N[keep], hc[keep], Z[keep], val[keep], off[keep], tags[keep])


def _add_support_points(s: _Search, pts: Points, N: NDArray[np.float64], hc: NDArray[np.float64],
                        Z: NDArray[np.float64], val: NDArray[np.float64], off: NDArray[np.float64],
                        tags: NDArray[np.int64]) -> None:
    """The support points of the low facets ``N`` (offsets ``off``, values ``val``), lowest facets first.

    L1: every contact whose support point lies beyond the facet plane, unless a point of the same
    contact lies within ``sqrt(SAG max(rtol U, h_c - U) / R)`` (``U`` the upper bound, ``R`` the
    contact's tangential support ``||s g_t||``): the sagitta ``R angle^2 / 2`` of an arc of that angle,
    the allowed gap, is what the hull may lose there (the gap is measured at the facet, so this only
    decides how many points a round adds; bounds hold whatever is skipped).  At most ``max(8 m, points / 2)``
    new points.  L-infinity: sums closer than half their facet's gap to an earlier one are dropped.
    """
    before = len(pts.P)
    max_new = max(8 * s.model.m, before // 2)   # grow geometrically when many facets are low
    upper = s.upper
    if s.norm != "L1":
        P_new = s.model.sum_points(Z[:max_new], (hc[:max_new] > 0).astype(float))
        pts.add_points(P_new, 0.5 * (val[:max_new] - off[:max_new]), tags[:max_new])
        if len(pts.P) == before:
            pts.add_points(P_new[:4], tag=tags[:4])
        return
    fi, c = np.nonzero(hc > off[:, None] + 1e-12 * upper)
    order = np.lexsort((-hc[fi, c], off[fi]))[:max_new * 4]
    fi, c = fi[order], c[order]
    R = hc[fi, c] - np.einsum("qd,qd->q", N[fi], s.model.Bn[c])
    R = np.maximum(R, 1e-12 * max(upper, 1e-300))
    tol = np.clip(np.sqrt(SAG * np.maximum(s.rtol * upper, hc[fi, c] - upper) / R), 1e-3, COARSE)
    pts.add_z(c, Z[fi, c], tol, tags[fi])
    if len(pts.P) - before > max_new:   # keep the lowest facets' points only
        pts.truncate(before + max_new)
    if len(pts.P) == before:  # never stall: the lowest facets' support points, undeduplicated
        pts.add_z(c[:4], Z[fi[:4], c[:4]], 1e-9, tags[fi[:4]])
