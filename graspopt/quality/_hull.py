"""Convex hulls through qhull (scipy), checked in numpy, with explicit failure handling.

The sample points of the wrench sets are highly degenerate for qhull: all
samples of one contact lie in a plane (point contacts) or a 3-flat (soft
fingers), so a hyperplane through three of them contains all of them.
Qhull then merges facets and can stop with a precision or topology error.

:func:`hull` tries, in order,

1. (only with ``shrink_first=False``) the points as given, default options;
2. the points moved *towards the origin* by independent random factors in
   ``[1 - 1e-9, 1]`` (fixed seed: reproducible), which puts them in general
   position, with option ``Q0`` (no merging, fast);
3. the same shrink with qhull's default merging (``Qx``);
4. factors in ``[1 - 1e-7, 1]`` and option ``Q12``;
5. factors in ``[1 - 1e-5, 1]`` and option ``Q12``.

Moving a point of a convex set that contains the origin towards the origin
keeps it in the set, so hulls of the moved points still lie inside the grasp
wrench space and their smallest facet offset is still a lower bound on
epsilon (smaller by at most the relative shrink).

Hulls for offsets only (:func:`hull_facets`) are read straight from qhull's
triangulated facet list (scipy's ``_Qhull``, the object behind
``ConvexHull``; plain ``ConvexHull`` when that is not available), without
the volume and area ``ConvexHull`` always computes: for the hulls of a few
dozen points in 6-D with a thousand facets that is about 40 % of the call.

Every hull is checked in numpy before it is used (:func:`check_hull`): the
facets form a closed surface (every facet has all its neighbours), every
point lies on the inner side of every facet, and every facet's vertices lie
on its plane.  A closed surface of supporting facets is the whole boundary
of the hull, so the facet list is complete and the smallest offset is the
inradius about the origin (up to rounding, ~1e-12 relative).  A hull that
fails the check counts as a failed attempt.  If every attempt fails,
:class:`graspopt.SolverError` is raised with qhull's messages -- a failure is
never turned into a quality of 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

try:   # qhull without ConvexHull's volume and area (module docstring); checked like any hull
    from scipy.spatial._qhull import _Qhull
except ImportError:  # pragma: no cover - a scipy without it: ConvexHull throughout
    _Qhull = None

from ..errors import SolverError

_ATTEMPTS = ((None, 0.0), ("Q0", 1e-9), (None, 1e-9), ("Qx Q12", 1e-7), ("Qx Q12", 1e-5))
CHECK_RTOL = 1e-10


class HullLike(Protocol):
    """What the checks and :class:`Facets` read of a hull (a ``ConvexHull`` or a :class:`RawHull`)."""

    @property
    def equations(self) -> NDArray[np.float64]: ...
    @property
    def neighbors(self) -> NDArray[np.intc]: ...
    @property
    def simplices(self) -> NDArray[np.intc]: ...


@dataclass(frozen=True)
class RawHull:
    """qhull's triangulated facets (rows of ``equations`` are ``(unit normal, -offset)``)."""

    simplices: NDArray[np.intc]
    neighbors: NDArray[np.intc]
    equations: NDArray[np.float64]


def raw_hull(P: NDArray[np.float64], qhull_options: str | None = None) -> HullLike:
    """The facets of qhull's hull of ``P`` without volume and area (``ConvexHull`` when scipy lacks
    ``_Qhull``); options as ``ConvexHull``'s (``Qt`` is always added)."""
    if _Qhull is None:  # pragma: no cover
        h: HullLike = ConvexHull(P, qhull_options=qhull_options)
        return h
    q = _Qhull(b"i", np.ascontiguousarray(P, dtype=np.float64), (qhull_options or "").encode(),
               required_options=b"Qt")
    try:
        q.triangulate()
        simplices, neighbors, equations = q.get_simplex_facet_array()[:3]
    finally:
        q.close()
    return RawHull(simplices=simplices, neighbors=neighbors, equations=equations)


def check_hull(h: HullLike, P: NDArray[np.float64]) -> str:
    """Empty string if ``h`` passes the checks of the module docstring, else the reason."""
    eq = h.equations
    if not np.isfinite(eq).all():
        return "non-finite facet equation"
    if (h.neighbors < 0).any():
        return "facets do not close up"
    scale = max(1.0, float(np.abs(P).max()))
    N, b = eq[:, :-1], -eq[:, -1]
    if (np.abs(np.einsum("fd,fd->f", N, N) - 1.0) > 2e-9).any():
        return "facet normal not of unit length"
    N = np.ascontiguousarray(N)
    step = max(1, 2_000_000 // max(len(P), 1))   # bounded memory for large hulls
    out = on = 0.0
    for i in range(0, len(b), step):
        M = N[i:i + step] @ P.T                                 # (facets, points) heights
        bi = b[i:i + step]
        out = max(out, float((M.max(axis=1) - bi).max()))
        on = max(on, float(np.abs(np.take_along_axis(M, h.simplices[i:i + step], axis=1) - bi[:, None]).max()))
    if out > CHECK_RTOL * scale:
        return f"a point lies {out:.1e} outside a facet"
    if on > 1e3 * CHECK_RTOL * scale:
        return f"a facet vertex lies {on:.1e} off its plane"
    return ""


def hull(points: NDArray[np.float64], *, shrink_first: bool = True,
         what: str = "grasp wrench space") -> tuple[ConvexHull, float]:
    """``(ConvexHull, shrink)`` of ``points`` (see module docstring); ``shrink`` is the largest relative move.

    ``shrink_first`` skips attempt 1 (the sample sets of exact cones nearly always need the shrink).
    """
    h, shrink = _checked_hull(points, shrink_first, what, ConvexHull)
    assert isinstance(h, ConvexHull)
    return h, shrink


def _checked_hull(points: NDArray[np.float64], shrink_first: bool, what: str,
                  build: Callable[..., HullLike]) -> tuple[HullLike, float]:
    """The attempts of the module docstring with the hull builder ``build`` (``ConvexHull`` or
    :func:`raw_hull`); the first hull that passes :func:`check_hull`."""
    rng = np.random.default_rng(0)
    msgs = []
    for opts, shrink in (_ATTEMPTS[1:] if shrink_first else _ATTEMPTS):
        P = points if shrink == 0.0 else points * (1.0 - shrink * rng.random(len(points)))[:, None]
        try:
            h = build(P, qhull_options=opts)
        except (QhullError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            msgs.append(f"options={opts or 'default'}, shrink={shrink:g}: {first}")
            continue
        why = check_hull(h, P)
        if not why:
            return h, shrink
        msgs.append(f"options={opts or 'default'}, shrink={shrink:g}: check failed ({why})")
    raise SolverError(f"qhull could not build a checked convex hull of the {what} ({len(points)} points in "
                      f"{points.shape[1]}-D): " + "; ".join(msgs), status="qhull_error", backend="qhull",
                      problem=what)


@dataclass(frozen=True)
class Facets:
    """The facets of a checked hull (:func:`hull_facets`).

    Attributes
    ----------
    normals : ndarray (F, D)
        Unit outward normals.
    offsets : ndarray (F,)
        Distance of each facet plane from the origin (negative when the origin is outside).
    shrink : float
        The largest relative move of the points (see :func:`hull`).
    vertices : int
        Number of hull vertices.
    simplices : ndarray (F, D) of int or None
        The vertices of each facet (rows of the input points).
    """

    normals: NDArray[np.float64]
    offsets: NDArray[np.float64]
    shrink: float
    vertices: int
    simplices: NDArray[np.intc] | None = None


def hull_facets(points: NDArray[np.float64], *, shrink_first: bool = True,
                what: str = "grasp wrench space") -> Facets:
    """The facets of the checked hull of ``points`` (keywords as :func:`hull`; no volume or area)."""
    h, shrink = _checked_hull(points, shrink_first, what, raw_hull)
    eq = h.equations
    nvert = int(np.count_nonzero(np.bincount(h.simplices.ravel(), minlength=len(points))))
    return Facets(normals=eq[:, :-1], offsets=-eq[:, -1], shrink=shrink, vertices=nvert,
                  simplices=h.simplices)
