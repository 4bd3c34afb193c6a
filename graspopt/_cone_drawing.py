"""Geometry of the drawn friction cones, shared by :mod:`graspopt.viz` and :mod:`graspopt.scene`.

Conventions of :mod:`graspopt.grasp`: a contact's frame is ``[-n, t1, t2]``
(columns; ``n`` the outward normal, ``t2 = (-n) x t1``), fingers push, so a
cone has its apex at the contact and opens along ``-n``.  At normal force
``f_n`` (the distance from the apex along ``-n``) the rim is the friction
ellipse ``(f_t1 / mu)^2 + (f_t2 / mu2)^2 = f_n^2``: semi-axes ``mu`` along
``t1`` and ``mu2`` along ``t2`` per unit normal force; a circle of radius
``mu`` (half-angle ``atan(mu)``) for isotropic contacts (``mu2 = mu``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._grasp_input import tangents
from .grasp import Grasp, tangent_basis

if TYPE_CHECKING:
    import trimesh

F = NDArray[np.float64]
CONE_SEGMENTS = 32    # rim vertices of a scene's cone


def drawn_frames(grasp: Grasp) -> F:
    """Contact frames ``[-n, t1, t2]`` in 3-D, shape (m, 3, 3) (a planar grasp lies in the plane z = 0)."""
    if grasp.dim == 3:
        return grasp.frames()
    n = np.column_stack([grasp.normals, np.zeros(grasp.m)])
    t1, t2 = tangent_basis(n)
    out: F = np.stack([-n, t1, t2], axis=2)
    return out


def drawn_coefficients(grasp: Grasp, mu: float | None = None) -> tuple[F, F]:
    """``(mu, mu2)`` per contact of the drawn cones: the grasp's own, or ``mu`` along ``t1`` with each
    contact's ratio ``mu2 / mu`` kept (as :meth:`Grasp.with_mu` does)."""
    if mu is None:
        return np.asarray(grasp.mu, dtype=float), np.asarray(grasp.mu2, dtype=float)
    mus = np.full(grasp.m, float(mu))
    ratio = grasp.tangent_ratio
    return mus, (mus if ratio is None else mus * ratio)


def cone_height(length: float, mu: F, mu2: F) -> F:
    """Height of each drawn cone: ``length``, shortened to ``length / max(mu, mu2)`` when that exceeds 1
    (so wide cones keep a bounded rim)."""
    out: F = length * np.minimum(1.0, 1.0 / np.maximum(np.maximum(mu, mu2), 1e-12))
    return out


def cone_rim(points: F, frames: F, mu: F, mu2: F, height: F, segments: int, *, closed: bool) -> tuple[F, F]:
    """Rim points of the friction cones, vectorised over contacts.

    Parameters
    ----------
    points : (m, 3)
        Apexes (the contact points).
    frames : (m, 3, 3)
        Contact frames, columns ``[-n, t1, t2]`` (:meth:`Grasp.frames`, :func:`drawn_frames`).
    mu, mu2 : (m,)
        Friction coefficients along ``t1`` and ``t2`` (equal for isotropic contacts).
    height : (m,)
        Normal force the rim is drawn at: its distance from the apex along ``-n``.
    segments : int
        Points around the rim.
    closed : bool
        Repeat the first rim point at the end (a closed polyline of ``segments + 1`` points).

    Returns
    -------
    rim : (m, segments (+ 1), 3)
        ``base + height (mu cos(phi) t1 + mu2 sin(phi) t2)``, on the ellipse
        ``(f_t1 / mu)^2 + (f_t2 / mu2)^2 = f_n^2`` with ``f_n = height``.
    base : (m, 3)
        Centre of the rim, ``points - height n``.
    """
    phi = (np.linspace(0.0, 2.0 * np.pi, segments + 1) if closed
           else 2.0 * np.pi * np.arange(segments) / segments)
    inward, t1, t2 = frames[:, :, 0], frames[:, :, 1], frames[:, :, 2]
    # isotropic contacts: ratio exactly 1, so the rim is bit for bit the circle radius * (cos t1 + sin t2)
    ratio = np.where(mu > 0, mu2 / np.where(mu > 0, mu, 1.0), 1.0)
    ring = (np.cos(phi)[None, :, None] * t1[:, None, :]
            + (np.sin(phi)[None, :] * ratio[:, None])[:, :, None] * t2[:, None, :])      # (m, s, 3)
    base: F = points + height[:, None] * inward
    rim: F = base[:, None, :] + (height * mu)[:, None, None] * ring
    return rim, base


def cone_mesh(apex: ArrayLike, normal: ArrayLike, mu: float, height: float,
              segments: int = CONE_SEGMENTS, *, mu2: float | None = None,
              tangent: ArrayLike | None = None) -> "trimesh.Trimesh":
    """An open friction cone: apex at ``apex``, axis along ``-normal``, half-angle ``atan(mu)``.

    Vertex 0 is the apex, vertices ``1..segments`` the rim (a circle of
    radius ``mu * height`` at distance ``height`` from the apex along
    ``-normal``; for an elliptic contact the ellipse of semi-axes
    ``mu * height`` along ``t1`` and ``mu2 * height`` along ``t2``); the faces
    are the fan between them, no base.

    Parameters
    ----------
    apex, normal : array_like (3,)
        Contact point and outward unit normal (normalised here).
    mu : float
        Friction coefficient (> 0), along ``t1`` for an elliptic cone.
    height : float
        Distance from the apex to the rim's plane.
    segments : int
        Rim vertices.
    mu2 : float, optional
        Friction coefficient along ``t2 = (-n) x t1`` (default ``mu``: a round cone).
    tangent : array_like (3,), optional
        First tangent axis ``t1`` (projected onto the tangent plane); default
        that of ``graspopt.grasp.tangent_basis``.
    """
    import trimesh

    n = np.asarray(normal, dtype=float).reshape(1, 3)
    n = n / np.linalg.norm(n)
    if tangent is None:
        t1, t2 = tangent_basis(n)
    else:
        t1 = tangents(np.asarray(tangent, dtype=float).reshape(1, 3), n)
        t2 = np.cross(-n, t1)
    mus = np.array([float(mu)])
    rim, _ = cone_rim(np.asarray(apex, dtype=float).reshape(1, 3), np.stack([-n, t1, t2], axis=2), mus,
                      mus if mu2 is None else np.array([float(mu2)]), np.array([float(height)]), segments,
                      closed=False)
    return trimesh.Trimesh(np.vstack([np.asarray(apex, dtype=float).reshape(1, 3), rim[0]]), fan_faces(segments),
                           process=False)


def fan_faces(segments: int) -> NDArray[np.int64]:
    """Faces of an open cone: vertex 0 the apex, ``1..segments`` the rim."""
    i = np.arange(segments)
    return np.stack([np.zeros(segments, dtype=np.int64), 1 + (i + 1) % segments, 1 + i], axis=1)
