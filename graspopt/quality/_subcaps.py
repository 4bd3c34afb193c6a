"""Where a hull falls short: the spoiled caps of its low facets (for :mod:`graspopt.quality._regions`).

Let ``H`` be a hull whose support bounds ``h_K`` from below on a set of
directions ``R`` wherever it is positive -- the global hull of
:mod:`graspopt.quality._regions` (its points of ``K`` and the virtual points,
whose support is below the level outside the caps) -- with every facet
``(n, b)`` at ``b > 0``, so the origin is inside.  Then ``h_H(u)`` is at least
the radial function ``rho(u) = min over facets with n . u > 0 of b / (n . u)``,
and a facet with ``n . u <= b / s`` contributes at least ``s`` to it.  So at a
level ``s``:

    ``rho(u) < s`` only where ``n_f . u > b_f / s`` for a facet ``f`` with
    ``b_f < s``, i.e. inside its *spoiled cap* ``angle(u, n_f) < arccos(b_f / s)``.

Once a hull is nearly good, the spoiled caps are small (a facet 0.5 % below
``s`` spoils 0.1 rad around its normal).  Then ``R`` is certified at ``s``
outside them, and a few caps that cover them -- each with its own local hull
(:mod:`graspopt.quality._regions`), seeded with the vertices of the facets
whose normals lie in it -- replace the next rebuild of the whole hull, whose
facets grow with the product of the samples per contact.  Validity needs only
the covering: every spoiled cap lies inside one of the new caps.  With
symmetries (:mod:`graspopt.quality._symmetry`) a new cap's images cover
spoiled caps too (:func:`symmetric_covering`); they take its bound, so only
the caps themselves need hulls.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

GROW = 1.2            # a covering cap's radius: this multiple of its widest spoiled cap's radius
ANGLE_PAD = 1e-7      # rad: rounding allowance of the angles (the covering must hold with room)

Covering = tuple[list[tuple[NDArray[np.float64], float]],
                 list[tuple[int, NDArray[np.float64], NDArray[np.float64], float]]]


def angles(U: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles between the unit rows of ``U`` and the unit ``v``, accurate near 0 (chord form)."""
    out: NDArray[np.float64] = 2.0 * np.arcsin(np.clip(np.linalg.norm(U - v, axis=1) / 2.0, 0.0, 1.0))
    return out


def spoiled_radii(offsets: NDArray[np.float64], level: float) -> NDArray[np.float64]:
    """``arccos(b / s)`` per facet offset ``b`` in ``(0, s)``: the radius of its spoiled cap, padded."""
    return np.arccos(np.clip(offsets / level, -1.0, 1.0)) + ANGLE_PAD


def covering_caps(normals: NDArray[np.float64], offsets: NDArray[np.float64], level: float, max_caps: int,
                  max_radius: float) -> list[tuple[NDArray[np.float64], float]] | None:
    """Caps ``(center, radius)`` that together contain the spoiled caps of the facets (unit ``normals``,
    ``offsets``, all below ``level``), or None when a facet has ``b <= 0`` (the origin is not inside), a
    cap would be wider than ``max_radius`` or more than ``max_caps`` are needed.

    Greedy: the widest spoiled cap left gets a cap ``GROW`` times its radius around its normal, which
    takes every spoiled cap inside it; at most ``max_caps + 1`` iterations (not one per facet)."""
    out = symmetric_covering(normals, offsets, level, max_caps, max_radius, np.zeros((0, 0, 0)), 0.0)
    return None if out is None else out[0]


def symmetric_covering(normals: NDArray[np.float64], offsets: NDArray[np.float64], level: float, max_caps: int,
                       max_radius: float, maps: NDArray[np.float64], pad: float) -> Covering | None:
    """:func:`covering_caps` where each cap ``(c, r)`` also brings its images ``(T c, r - pad)`` under the
    orthogonal ``maps`` (n, D, D) (:mod:`graspopt.quality._symmetry`): ``(caps, images)`` with the images
    that contain a spoiled cap as ``(index of their cap, T, center, radius)``; ``max_caps`` counts the caps."""
    if len(offsets) == 0 or (offsets <= 0).any():
        return None
    alpha = spoiled_radii(offsets, level)
    left = np.ones(len(offsets), dtype=bool)
    caps: list[tuple[NDArray[np.float64], float]] = []
    images: list[tuple[int, NDArray[np.float64], NDArray[np.float64], float]] = []
    while left.any():
        if len(caps) == max_caps:
            return None
        k = int(np.flatnonzero(left)[np.argmax(alpha[left])])
        radius = max(GROW * float(alpha[k]), float(alpha[k]) + 2 * ANGLE_PAD)
        if radius > max_radius:
            return None
        inside = left & (angles(normals, normals[k]) + alpha <= radius - ANGLE_PAD)
        inside[k] = True    # its own spoiled cap: radius >= alpha_k + 2 pad
        caps.append((normals[k].copy(), radius))
        W = maps @ normals[k] if len(maps) else np.zeros((0, len(normals[k])))
        W /= np.maximum(np.linalg.norm(W, axis=1, keepdims=True), 1e-300)
        for w, T in zip(W, maps):   # one per symmetry, not per facet
            mine = left & ~inside & (angles(normals, w) + alpha <= radius - pad - ANGLE_PAD)
            if mine.any():
                images.append((len(caps) - 1, T, w, radius - pad))
                inside |= mine
        left &= ~inside
    return caps, images


def facet_vertices(normals: NDArray[np.float64], simplices: NDArray[np.intc], own: int,
                   center: NDArray[np.float64], radius: float) -> NDArray[np.intp]:
    """The hull's own points (rows below ``own``) that are vertices of a facet whose normal lies in the cap
    ``(center, radius)``: the points that shape the hull's boundary there."""
    near = angles(normals, center) <= radius
    v = np.unique(simplices[near]).astype(np.intp)
    out: NDArray[np.intp] = v[v < own]
    return out
