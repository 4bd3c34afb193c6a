"""Certified lower bounds on epsilon by direction regions: one coarse global hull plus small local hulls.

A hull of sample points ``P`` of the grasp wrench space ``K`` gives the lower
bound ``min over unit u of h_P(u)`` (its inradius), but its facets number about
the product of the samples per contact, so resolving many weak directions at
once (symmetric grasps) in one hull is expensive.  Here the unit sphere is
split into closed caps ``C_j = {u : u . v_j >= cos r_j}`` around the weak
directions ``v_j`` and the rest ``R_0``, and each part gets its own hull:

* **Global part.**  ``Q_0`` (the coarse points, tag -1) plus one *virtual*
  point ``(s / cos r_j) v_j`` per cap.  The virtual points' support is below
  ``s`` on ``R_0`` (there ``u . v_j < cos r_j``), so if the hull's inradius
  ``rho_0`` is at least ``s``, then ``h_K(u) >= h_{Q_0}(u) >= rho_0`` on ``R_0``.
  The virtual points need not lie in ``K``.
* **Local part j.**  Points of ``P`` that can support directions near
  ``v_j`` plus *far* points ``beta (-tan(r_j) v_j +- e_k)`` (``e_k`` an
  orthonormal basis of ``v_j``'s complement, and the ``2^(D-1)`` diagonals
  ``(+-e_1 +- ... +- e_{D-1}) / sqrt(D-1)`` for ``e_k``).  Their support is
  ``<= 0`` on the cone ``{e . u <= tan(r_j) u . v_j for every such e}``, which
  contains ``C_j``, so a positive inradius ``rho_j`` gives ``h_K >= rho_j``
  on ``C_j``.

The parts cover the sphere, so ``epsilon >= min(rho_0, rho_1, ...)``.  Only
``Q_j`` subset of ``K`` matters for validity: which points go into which hull
decides only how tight the bounds are.  A cap's bound, once found, stays
valid when points are added or the upper bound drops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

CAP_RADIUS = 0.25      # rad: angular radius of the cap around a weak direction
BAND = 0.05            # rad: margin beyond the local cone for the choice of local points
FAR = 20.0             # far points at this multiple of the largest point norm
SELECT = 0.995         # local points: those whose support over the region reaches this fraction of s
DIAGONALS = False      # far points also along the diagonals (a rounder cone, more far points)


@dataclass(frozen=True)
class Cap:
    """A closed cap of unit directions around ``center`` with angular ``radius`` (see module docstring)."""

    center: NDArray[np.float64]
    radius: float
    frame: NDArray[np.float64]     # (D - 1, D): orthonormal basis of the complement of center

    @classmethod
    def around(cls, v: NDArray[np.float64], radius: float = CAP_RADIUS) -> "Cap":
        v = v / np.linalg.norm(v)
        # the complement: the last D - 1 left singular vectors of v (orthonormal)
        Q, _ = np.linalg.qr(np.column_stack([v, np.eye(len(v))]))
        return cls(center=v, radius=radius, frame=Q[:, 1:len(v)].T.copy())

    def far_points(self, scale: float) -> NDArray[np.float64]:
        """Points whose support is ``<= 0`` on the cone around the cap: ``2 (D - 1) + 2^(D - 1)`` rows."""
        t = np.tan(self.radius)
        n = len(self.frame)
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * n, indexing="ij")).reshape(n, -1).T   # (2^n, n)
        E = np.vstack([self.frame, -self.frame] + ([signs @ self.frame / np.sqrt(n)] if DIAGONALS else []))
        d = E - t * self.center[None, :]
        out: NDArray[np.float64] = FAR * scale * d / np.linalg.norm(d, axis=1, keepdims=True)
        return out

    def reach(self) -> float:
        """Angle (rad) of the region whose points are offered to the local hull: the cone's corners plus
        :data:`BAND`.

        The cone's section at ``u . v = 1`` is the cube ``|y_k| <= t`` cut by the cross-polytope
        ``sum |y_k| <= sqrt(n) t`` (``t = tan r``, ``n = D - 1``); its farthest points from the centre
        have ``floor(sqrt n)`` coordinates ``t`` and one the rest."""
        n = len(self.frame)
        full, rest = divmod(np.sqrt(n), 1.0)
        return float(np.arctan(np.sqrt(full + rest * rest) * np.tan(self.radius))) + BAND


def virtual_points(caps: list[Cap], s: float) -> NDArray[np.float64]:
    """One point ``(s / cos r_j) v_j`` per cap: support below ``s`` outside the caps, at least ``s`` inside."""
    if not caps:
        return np.zeros((0, 0))
    return np.array([c.center * (s / np.cos(c.radius)) for c in caps])


def cap_of(caps: list[Cap], U: NDArray[np.float64]) -> NDArray[np.int64]:
    """For unit rows of ``U``: the index of the first cap containing it, or -1."""
    out = np.full(len(U), -1, dtype=np.int64)
    if not caps or not len(U):
        return out
    C = np.array([c.center for c in caps])
    inside = U @ C.T >= np.cos(np.array([c.radius for c in caps]))[None, :]
    hit = inside.any(axis=1)
    out[hit] = inside[hit].argmax(axis=1)
    return out


def local_selection(P: NDArray[np.float64], cap: Cap, s: float) -> NDArray[np.intp]:
    """Indices of the points of ``P`` whose largest support over the directions within
    :meth:`Cap.reach` of the center is at least ``SELECT * s`` (the ones that can be on a low facet there)."""
    nrm = np.linalg.norm(P, axis=1)
    cos_a = np.clip(P @ cap.center / np.maximum(nrm, 1e-300), -1.0, 1.0)
    gap = np.maximum(np.arccos(cos_a) - cap.reach(), 0.0)
    best = nrm * np.cos(np.minimum(gap, np.pi))
    return np.flatnonzero(best >= SELECT * s)
