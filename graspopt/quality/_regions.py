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
* **Local part j.**  The points added for cap ``j`` (tag ``j``), the support
  points of ``K`` at ``v_j``, and *far* points ``beta (-tan(r_j) v_j +- e_k)``
  (``e_k`` an orthonormal basis of ``v_j``'s complement).  Their support is
  ``<= 0`` on the cone ``{|u . e_k| <= tan(r_j) u . v_j}``, which contains
  ``C_j``, so on ``C_j`` the support of this hull ``H_j`` is that of its
  points of ``K`` (there the far points support nothing), and ``h_K >= h_{H_j}``.
  The bound on ``C_j`` is the smallest value of the *radial function* of
  ``H_j`` there (``h_{H_j}(u) >= rho(u)``, the distance along ``u`` to the
  boundary, since ``rho(u) u`` lies in ``H_j``): a facet ``(n, b)`` with
  ``b > 0`` limits ``rho(u) = min b / (n . u)`` at ``u`` in ``C_j`` only to
  ``b / max_{u in C_j} n . u = b / cos(max(0, theta - r_j))``, ``theta`` the
  angle of ``n`` from ``v_j`` (:meth:`Cap.bound_offsets`).  So facets whose
  normals lie outside the cap count with their offsets enlarged: only the
  cap itself must be resolved, not the whole cone the far points leave open
  (which reaches out to ``atan(sqrt(D - 1) tan r_j)``).

The parts cover the sphere, so ``epsilon >= min(rho_0, rho_1, ...)``.  For
validity only ``Q_j`` subset of ``K`` matters: which points go into which hull
decides how tight the bounds are, not whether they hold.  A part's bound,
once found, stays valid when points are added or the upper bound drops.
Each hull has only the points of its part, so its facets number about the
product of that part's samples per contact, not of all of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

CAP_RADIUS = 0.25      # rad: angular radius of the cap around a weak direction
FAR = 20.0             # far points at this multiple of the largest point norm


@dataclass(frozen=True)
class Cap:
    """A closed cap of unit directions around ``center`` with angular ``radius`` (see module docstring)."""

    center: NDArray[np.float64]
    radius: float
    frame: NDArray[np.float64]     # (D - 1, D): orthonormal basis of the complement of center

    @classmethod
    def around(cls, v: NDArray[np.float64], radius: float = CAP_RADIUS) -> "Cap":
        v = v / np.linalg.norm(v)
        # QR of [v, I]: the columns after the first are an orthonormal basis of the complement of v
        Q, _ = np.linalg.qr(np.column_stack([v, np.eye(len(v))]))
        return cls(center=v, radius=radius, frame=Q[:, 1:len(v)].T.copy())

    def bound_offsets(self, normals: NDArray[np.float64], offsets: NDArray[np.float64]) -> NDArray[np.float64]:
        """Per facet of a local hull (unit ``normals``, ``offsets``), a lower bound on the hull's radial
        function over the cap through that facet: ``b / cos(max(0, theta - r))`` with ``theta`` the angle of
        the normal from the center (``inf`` when the facet faces away from the whole cap; unchanged when
        ``b <= 0``).  Their minimum bounds ``h_K`` on the cap (module docstring)."""
        theta = np.arccos(np.clip(normals @ self.center, -1.0, 1.0))
        gap = np.maximum(theta - self.radius, 0.0)
        cosg = np.cos(np.minimum(gap, np.pi / 2))
        with np.errstate(divide="ignore"):
            out = np.where(gap >= np.pi / 2, np.inf, offsets / cosg)
        return np.where(offsets <= 0, offsets, out)

    def far_points(self, scale: float) -> NDArray[np.float64]:
        """Points whose support is ``<= 0`` on the cone around the cap: ``2 (D - 1)`` rows, ``scale`` the
        largest norm of the sample points (far points far out keep the cone's boundary band thin)."""
        E = np.vstack([self.frame, -self.frame])
        d = E - np.tan(self.radius) * self.center[None, :]
        out: NDArray[np.float64] = FAR * scale * d / np.linalg.norm(d, axis=1, keepdims=True)
        return out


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
