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
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

from ..errors import SolverError

_ATTEMPTS = ((None, 0.0), ("Q0", 1e-9), (None, 1e-9), ("Qx Q12", 1e-7), ("Qx Q12", 1e-5))
CHECK_RTOL = 1e-10


def check_hull(h: ConvexHull, P: NDArray[np.float64]) -> str:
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
    rng = np.random.default_rng(0)
    msgs = []
    for opts, shrink in (_ATTEMPTS[1:] if shrink_first else _ATTEMPTS):
        P = points if shrink == 0.0 else points * (1.0 - shrink * rng.random(len(points)))[:, None]
        try:
            h = ConvexHull(P, qhull_options=opts)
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
    simplices: NDArray[np.intp] | None = None


def hull_facets(points: NDArray[np.float64], **kw: Any) -> Facets:
    """The facets of the checked hull of ``points`` (keywords as :func:`hull`)."""
    h, shrink = hull(points, **kw)
    eq = h.equations
    return Facets(normals=eq[:, :-1], offsets=-eq[:, -1], shrink=shrink, vertices=len(h.vertices),
                  simplices=h.simplices)
