"""Contacts, grasps and the grasp map.

Conventions (used by every analysis in graspopt)
------------------------------------------------
* ``normal`` is the **outward** unit surface normal of the object at the
  contact (what trimesh's ``face_normals`` give).  It is normalised on input
  (normals that all have unit length within 1e-15 are kept bit for bit, so
  rebuilding a grasp from its own arrays reproduces it exactly).
* A finger **pushes**: the normal force acts along ``-normal``.  A contact
  force in world coordinates is ``f = f_n (-n) + f_t1 t1 + f_t2 t2`` with
  ``f_n >= 0``; ``(t1, t2)`` is a tangent basis built from ``n``.
* ``mu`` below 1e-9 is treated as 0 (frictionless behaviour for that contact);
  :func:`~graspopt.force_closure` treats ``mu`` above 1e9 as infinite friction
  (see :mod:`graspopt.analysis.scaling`).
* Units are SI: positions in metres, forces in newtons, torques in N m.
  ``torsion`` (soft fingers) is a length in metres.
* Numbers are real numbers: Python ints and floats, numpy numeric scalars and
  arrays, or lists of them.  Strings (even ``"0.5"``), booleans and complex
  values raise :class:`~graspopt.GraspInputError` (see :func:`as_float_array`).
* Wrenches are ``(force, torque)`` with torques taken about
  ``Grasp.reference`` (default: the centroid of the contact points).
  Force closure and the minimum friction coefficient do not depend on the
  reference point; force distribution for a given wrench and wrench-space
  metrics do.
* Planar grasps (points and normals of shape ``(m, 2)``) live in the plane;
  their wrenches are ``(f_x, f_y, tau_z)``.

Contact models
--------------
``"frictionless"``
    ``f = f_n (-n)``, ``f_n >= 0``.
``"point"`` (hard finger, Coulomb friction)
    ``||f_t|| <= mu f_n``.
``"soft"`` (elliptic soft finger, Howe-Cutkosky), spatial only
    adds a torsional moment ``tau_n`` about the normal with
    ``||(f_t / mu, tau_n / torsion)|| <= f_n``.
``"elliptic"`` (anisotropic Coulomb friction: directional pads, treads), spatial only
    ``||(f_t1 / mu, f_t2 / mu2)|| <= f_n`` with ``t1`` the contact's first
    tangent axis (``tangent``, projected onto the tangent plane) and ``mu2``
    the coefficient along ``t2 = (-n) x t1``.  ``mu`` and ``mu2`` are both
    ``> 0`` or both 0.  ``mu2 = mu`` is exactly the point model.

The models are data: :data:`graspopt.cones.models.MODELS` holds each one's
parameters, their checks and its cone.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Hashable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._grasp_fast import fast_fields
from ._grasp_input import MU_ZERO, checked_fields, per_contact
from ._numbers import as_float, as_float_array
from .cones.models import MODEL_NAMES as MODELS
from .errors import GraspInputError

__all__ = ["Contact", "Grasp", "MODELS", "MU_ZERO", "as_float", "as_float_array", "tangent_basis"]


@dataclass(frozen=True)
class Contact:
    """One contact on the object (see the module docstring for conventions).

    Parameters
    ----------
    position : array_like, shape (3,) or (2,)
        Contact point, metres.
    normal : array_like, same shape
        Outward surface normal; normalised on input.
    mu : float
        Coulomb friction coefficient, ``mu >= 0`` (along ``t1`` for "elliptic").
    model : {"frictionless", "point", "soft", "elliptic"}
    torsion : float
        Soft-finger torsional length ``gamma`` in metres (``> 0`` for "soft").
    mu2 : float, optional
        "elliptic": friction coefficient along ``t2`` (default ``mu``).
    tangent : array_like (3,), optional
        First tangent axis ``t1`` (projected onto the tangent plane); default
        the frame's own (:func:`tangent_basis`).
    """

    position: tuple[float, ...]
    normal: tuple[float, ...]
    mu: float = 0.5
    model: str = "point"
    torsion: float = 0.0
    mu2: float = 0.5
    tangent: tuple[float, ...] | None = None

    def __init__(self, position: ArrayLike, normal: ArrayLike, mu: float = 0.5,
                 model: str = "point", torsion: float = 0.0, mu2: float | None = None,
                 tangent: ArrayLike | None = None):
        pos = as_float_array(position, "position")
        nrm = as_float_array(normal, "normal")
        if pos.ndim != 1 or pos.shape[0] not in (2, 3):
            raise GraspInputError(f"position: expected shape (3,) or (2,), got {pos.shape}")
        if nrm.shape != pos.shape:
            raise GraspInputError(f"normal: expected shape {pos.shape} like position, got {nrm.shape}")
        if not isinstance(model, str):
            raise GraspInputError(f"model: expected a string, got {model!r}")
        tan = None if tangent is None else as_float_array(tangent, "tangent")[None]
        g = Grasp.from_arrays(pos[None], nrm[None], mu=mu, model=model, torsion=torsion, mu2=mu2, tangent=tan)
        object.__setattr__(self, "position", tuple(float(v) for v in g.points[0]))
        object.__setattr__(self, "normal", tuple(float(v) for v in g.normals[0]))
        object.__setattr__(self, "mu", float(g.mu[0]))
        object.__setattr__(self, "model", g.models[0])
        object.__setattr__(self, "torsion", float(g.torsion[0]))
        object.__setattr__(self, "mu2", float(g.mu2[0]))
        object.__setattr__(self, "tangent", None if g.tangent is None else tuple(float(v) for v in g.tangent[0]))


def tangent_basis(normals: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tangent vectors ``(t1, t2)`` for unit normals, shape (m, 3) each.

    ``(-n, t1, t2)`` is a right-handed orthonormal frame for every row;
    ``t1 = n x e_z`` normalised, or ``n x e_x`` when ``n`` is within ~26 deg
    of ``e_z``.  Vectorised, no Python loop.
    """
    n = normals
    nx, ny, nz = n[:, 0], n[:, 1], n[:, 2]
    near = np.abs(nz) > 0.9       # n x e_x for normals close to e_z, else n x e_z
    t1 = np.empty_like(n)
    t1[:, 0] = np.where(near, 0.0, ny)
    t1[:, 1] = np.where(near, nz, -nx)
    t1[:, 2] = np.where(near, -ny, 0.0)
    t1 /= np.sqrt((t1 * t1).sum(axis=1))[:, None]
    t2 = np.empty_like(n)          # t2 = (-n) x t1
    t2[:, 0] = nz * t1[:, 1] - ny * t1[:, 2]
    t2[:, 1] = nx * t1[:, 2] - nz * t1[:, 0]
    t2[:, 2] = ny * t1[:, 0] - nx * t1[:, 1]
    return t1, t2


@dataclass(frozen=True, eq=False)
class Grasp:
    """A set of contacts on one rigid object.

    Use :meth:`from_arrays` or ``Grasp(contacts, reference=...)``; both
    validate once and raise :class:`~graspopt.GraspInputError` naming the
    field and contact index.

    Attributes
    ----------
    points : ndarray, shape (m, d)
        Contact positions (d = 3 spatial, d = 2 planar), metres.
    normals : ndarray, shape (m, d)
        Unit outward surface normals.
    mu : ndarray, shape (m,)
        Friction coefficients (along the first tangent axis for elliptic contacts).
    models : tuple of str
        Contact model per contact.
    torsion : ndarray, shape (m,)
        Soft-finger torsional lengths (metres); 0 for other models.
    reference : ndarray, shape (d,)
        Torque reference point (default: centroid of the contacts).
    mu2 : ndarray, shape (m,)
        Elliptic contacts: friction coefficient along the second tangent
        axis; equal to ``mu`` for the other models.
    tangent : ndarray, shape (m, 3) or None
        Unit first tangent axis ``t1`` of every contact's frame, or None for
        the default frames (:func:`tangent_basis`).
    """

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    mu: NDArray[np.float64]
    models: tuple[str, ...]
    torsion: NDArray[np.float64]
    reference: NDArray[np.float64]
    mu2: NDArray[np.float64]
    tangent: NDArray[np.float64] | None

    def __init__(self, contacts: Sequence[Contact], reference: ArrayLike | None = None):
        if isinstance(contacts, Contact) or not len(contacts):
            raise GraspInputError("contacts: need a non-empty sequence of Contact")
        for i, c in enumerate(contacts):
            if not isinstance(c, Contact):
                raise GraspInputError(f"contacts[{i}]: expected a Contact, got {type(c).__name__}")
        tangent = None
        if any(c.tangent is not None for c in contacts):   # contacts without one keep their default frame
            nrm = np.array([c.normal for c in contacts], dtype=float)
            tangent = tangent_basis(nrm)[0] if nrm.shape[1] == 3 else None
            for i, c in enumerate(contacts):
                if c.tangent is not None and tangent is not None:
                    tangent[i] = c.tangent
        g = Grasp.from_arrays([c.position for c in contacts], [c.normal for c in contacts],
                              mu=[c.mu for c in contacts], model=[c.model for c in contacts],
                              torsion=[c.torsion for c in contacts], reference=reference,
                              mu2=[c.mu2 for c in contacts], tangent=tangent)
        self._set(g.points, g.normals, g.mu, g.models, g.torsion, g.reference, g.mu2, g.tangent)
        for name in ("extent", "_span", "_reach"):   # scales measured by the validation
            if name in g.__dict__:
                self.__dict__[name] = g.__dict__[name]

    def _set(self, points: NDArray[np.float64], normals: NDArray[np.float64], mu: NDArray[np.float64],
             models: tuple[str, ...], torsion: NDArray[np.float64], reference: NDArray[np.float64],
             mu2: NDArray[np.float64], tangent: NDArray[np.float64] | None) -> None:
        for val in (points, normals, mu, torsion, reference):
            val.setflags(write=False)
        for opt in (mu2, tangent):   # mu2 is often mu itself
            if opt is not None and opt is not mu:
                opt.setflags(write=False)
        # the frozen dataclass's fields live in the instance dict: one update instead of eight object.__setattr__
        self.__dict__.update(points=points, normals=normals, mu=mu, models=models, torsion=torsion,
                             reference=reference, mu2=mu2, tangent=tangent)

    @classmethod
    def from_arrays(cls, points: ArrayLike, normals: ArrayLike, *, mu: ArrayLike = 0.5,
                    model: str | Sequence[str] = "point", torsion: ArrayLike = 0.0,
                    reference: ArrayLike | None = None, mu2: ArrayLike | None = None,
                    tangent: ArrayLike | None = None) -> "Grasp":
        """Build a grasp from arrays (validated here, once).

        Parameters
        ----------
        points, normals : array_like, shape (m, 3) or (m, 2)
            Contact points and **outward** normals (normalised here).
        mu : float or array_like (m,)
            Friction coefficients, ``>= 0`` (elliptic contacts: along ``t1``).
        model : str or sequence of str
            ``"frictionless"``, ``"point"``, ``"soft"`` (spatial only) or
            ``"elliptic"`` (spatial only).
        torsion : float or array_like (m,)
            Soft-finger torsional length in metres (``> 0`` for soft contacts).
        reference : array_like (d,), optional
            Torque reference point; default the centroid of ``points``.
        mu2 : float or array_like (m,), optional
            Elliptic contacts: friction coefficient along ``t2 = (-n) x t1``
            (default ``mu``; both ``> 0`` or both 0).  Ignored (set to ``mu``)
            for the other models.
        tangent : array_like (m, 3), optional
            First tangent axis ``t1`` per contact, projected onto its tangent
            plane (spatial grasps only; must not be parallel to the normal).
            It orients every contact's frame (:meth:`frames`): the direction of
            ``mu`` for elliptic contacts, and the pyramid edges of the others.
            Default: the frame of :func:`tangent_basis`.
        """
        f = fast_fields(points, normals, mu, model, torsion, reference, mu2, tangent)
        if f is None:   # not the common case, or something is wrong: every field checked in turn
            f = checked_fields(points, normals, mu, model, torsion, reference, mu2, tangent)
        pts, nrm, mus, models, tors, ref, mu2s, tan, extent, span, reach = f
        g = object.__new__(cls)
        g._set(pts, nrm, mus, models, tors, ref, mu2s, tan)
        # seed the cached scales (measured by the coincidence check anyway): the extent, and for the
        # normalised frame (graspopt.analysis.frame) the largest coordinate range and a bound on
        # max |p_ij - reference_j| (the range itself for the default reference, the centroid)
        scales = g.__dict__
        scales["extent"] = extent
        if span is not None:
            scales["_span"] = span
            scales["_reach"] = reach
        return g

    # ------------------------------------------------------------------ views
    @property
    def m(self) -> int:
        """Number of contacts."""
        return int(self.points.shape[0])

    @property
    def dim(self) -> int:
        """Spatial dimension ``d`` (3 or 2)."""
        return int(self.points.shape[1])

    @property
    def uniform_model(self) -> str | None:
        """The contact model when every contact has the same one, else ``None``."""
        models = self.models
        first = models[0]
        return first if models.count(first) == len(models) else None

    @cached_property
    def extent(self) -> float:
        """``max |p_ij|`` over the contact coordinates (a length scale for tolerances; cached)."""
        return float(np.abs(self.points).max())

    @property
    def wrench_dim(self) -> int:
        """Dimension of the wrench space (6 spatial, 3 planar)."""
        return 6 if self.dim == 3 else 3

    @property
    def contacts(self) -> tuple[Contact, ...]:
        """The contacts as :class:`Contact` objects."""
        tangents = [None] * self.m if self.tangent is None else list(self.tangent)
        return tuple(Contact(p, n, float(u), md, float(t), float(u2), tg) for p, n, u, md, t, u2, tg in
                     zip(self.points, self.normals, self.mu, self.models, self.torsion, self.mu2, tangents))

    @cached_property
    def tangent_ratio(self) -> NDArray[np.float64] | None:
        """``mu2 / mu`` per contact (1 where ``mu = 0``), or None when every contact is isotropic (cached)."""
        if self.mu2 is self.mu or np.array_equal(self.mu2, self.mu):
            return None
        out: NDArray[np.float64] = np.where(self.mu > 0, self.mu2 / np.where(self.mu > 0, self.mu, 1.0), 1.0)
        out.setflags(write=False)
        return out

    @cached_property
    def layout_cache(self) -> dict[Hashable, Any]:
        """Per-grasp cache of what the analyses derive from it (the grasp is immutable).

        Holds the :class:`graspopt.cones.Layout` objects built for it and its
        normalised frame (:func:`graspopt.analysis.frame.normalise`).
        """
        return {}

    def with_mu(self, mu: ArrayLike, mu2: ArrayLike | None = None) -> "Grasp":
        """The same grasp with other friction coefficients.

        ``mu2`` (elliptic contacts) defaults to ``mu`` times the grasp's own
        ``mu2 / mu``: scaling ``mu`` scales both coefficients together.
        """
        if mu2 is None and self.tangent_ratio is not None:
            mu2 = per_contact(mu, self.m, "mu") * self.tangent_ratio
        return Grasp.from_arrays(self.points, self.normals, mu=mu, model=self.models, torsion=self.torsion,
                                 reference=self.reference, mu2=mu2, tangent=self.tangent)

    def frames(self) -> NDArray[np.float64]:
        """Contact frames ``R_i = [-n_i, t1_i, t2_i]`` as columns, shape (m, d, d) (cached, read-only).

        ``t1`` is :attr:`tangent` when given, else from :func:`tangent_basis`;
        ``t2 = (-n) x t1``.  Planar: ``[-n_i, t_i]`` with ``t_i = (n_y, -n_x)``.
        """
        return self._frames

    @cached_property
    def _frames(self) -> NDArray[np.float64]:
        m, d = self.normals.shape
        if d == 2:
            R = np.empty((m, d, d))
            R[:, :, 0] = -self.normals
            R[:, 0, 1] = self.normals[:, 1]
            R[:, 1, 1] = -self.normals[:, 0]
        else:   # filled column by column (np.stack costs more than the frames on small grasps)
            R = np.empty((m, 3, 3))
            np.negative(self.normals, out=R[:, :, 0])
            if self.tangent is None:
                R[:, :, 1], R[:, :, 2] = tangent_basis(self.normals)
            else:
                R[:, :, 1] = self.tangent
                R[:, :, 2] = np.cross(R[:, :, 0], self.tangent)
        R.setflags(write=False)
        return R

    def grasp_map(self) -> NDArray[np.float64]:
        """Grasp map ``G`` of shape (6, 3m) (planar: (3, 2m)).

        ``G @ f`` is the wrench ``(sum f_i, sum (p_i - reference) x f_i)`` of the
        stacked world-frame contact forces ``f = (f_1, ..., f_m)``.
        """
        r = self.points - self.reference
        m, d = r.shape
        if d == 3:
            skew = np.zeros((m, 3, 3))
            skew[:, 0, 1], skew[:, 0, 2] = -r[:, 2], r[:, 1]
            skew[:, 1, 0], skew[:, 1, 2] = r[:, 2], -r[:, 0]
            skew[:, 2, 0], skew[:, 2, 1] = -r[:, 1], r[:, 0]
            blocks = np.concatenate([np.broadcast_to(np.eye(3), (m, 3, 3)), skew], axis=1)
        else:
            cross = np.stack([-r[:, 1], r[:, 0]], axis=1)[:, None, :]
            blocks = np.concatenate([np.broadcast_to(np.eye(2), (m, 2, 2)), cross], axis=1)
        return np.ascontiguousarray(blocks.transpose(1, 0, 2).reshape(blocks.shape[1], -1))

    def __repr__(self) -> str:
        kinds = sorted(set(self.models))
        return f"Grasp(m={self.m}, dim={self.dim}, models={kinds}, mu={np.round(self.mu, 4).tolist()})"
