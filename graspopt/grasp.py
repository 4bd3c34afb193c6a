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
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._numbers import as_float, as_float_array
from .errors import GraspInputError

MODELS = ("frictionless", "point", "soft")
MU_ZERO = 1e-9  # friction coefficients below this are treated as exactly zero
_COINCIDENT_RTOL = 1e-9
_UNIT_RTOL = 1e-15      # normals all this close to unit length are kept as given (renormalising changes ulps)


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
        Coulomb friction coefficient, ``mu >= 0``.
    model : {"frictionless", "point", "soft"}
    torsion : float
        Soft-finger torsional length ``gamma`` in metres (``> 0`` for "soft").
    """

    position: tuple[float, ...]
    normal: tuple[float, ...]
    mu: float = 0.5
    model: str = "point"
    torsion: float = 0.0

    def __init__(self, position: ArrayLike, normal: ArrayLike, mu: float = 0.5,
                 model: str = "point", torsion: float = 0.0):
        pos = as_float_array(position, "position")
        nrm = as_float_array(normal, "normal")
        if pos.ndim != 1 or pos.shape[0] not in (2, 3):
            raise GraspInputError(f"position: expected shape (3,) or (2,), got {pos.shape}")
        if nrm.shape != pos.shape:
            raise GraspInputError(f"normal: expected shape {pos.shape} like position, got {nrm.shape}")
        if not isinstance(model, str):
            raise GraspInputError(f"model: expected a string, got {model!r}")
        g = Grasp.from_arrays(pos[None], nrm[None], mu=mu, model=model, torsion=torsion)
        object.__setattr__(self, "position", tuple(float(v) for v in g.points[0]))
        object.__setattr__(self, "normal", tuple(float(v) for v in g.normals[0]))
        object.__setattr__(self, "mu", float(g.mu[0]))
        object.__setattr__(self, "model", g.models[0])
        object.__setattr__(self, "torsion", float(g.torsion[0]))


def _first_bad(mask: NDArray[np.bool_] | np.bool_) -> int:
    return int(np.flatnonzero(mask)[0])


def _per_contact(value: ArrayLike, m: int, field: str) -> NDArray[np.float64]:
    arr = as_float_array(value, field)
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,):
        raise GraspInputError(f"{field}: expected a scalar or shape ({m},), got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        raise GraspInputError(f"{field}[{_first_bad(bad)}]: must be finite, got {arr[bad][0]}")
    return arr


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
        Friction coefficients.
    models : tuple of str
        Contact model per contact.
    torsion : ndarray, shape (m,)
        Soft-finger torsional lengths (metres); 0 for other models.
    reference : ndarray, shape (d,)
        Torque reference point (default: centroid of the contacts).
    """

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    mu: NDArray[np.float64]
    models: tuple[str, ...]
    torsion: NDArray[np.float64]
    reference: NDArray[np.float64]

    def __init__(self, contacts: Sequence[Contact], reference: ArrayLike | None = None):
        if isinstance(contacts, Contact) or not len(contacts):
            raise GraspInputError("contacts: need a non-empty sequence of Contact")
        for i, c in enumerate(contacts):
            if not isinstance(c, Contact):
                raise GraspInputError(f"contacts[{i}]: expected a Contact, got {type(c).__name__}")
        g = Grasp.from_arrays([c.position for c in contacts], [c.normal for c in contacts],
                              mu=[c.mu for c in contacts], model=[c.model for c in contacts],
                              torsion=[c.torsion for c in contacts], reference=reference)
        self._set(g.points, g.normals, g.mu, g.models, g.torsion, g.reference)
        for name in ("_extent", "_span", "_reach"):   # scales measured by the validation
            if name in g.__dict__:
                object.__setattr__(self, name, g.__dict__[name])

    def _set(self, points: NDArray[np.float64], normals: NDArray[np.float64], mu: NDArray[np.float64],
             models: tuple[str, ...], torsion: NDArray[np.float64], reference: NDArray[np.float64]) -> None:
        for name, val in (("points", points), ("normals", normals), ("mu", mu),
                          ("torsion", torsion), ("reference", reference)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "models", models)

    @classmethod
    def from_arrays(cls, points: ArrayLike, normals: ArrayLike, *, mu: ArrayLike = 0.5,
                    model: str | Sequence[str] = "point", torsion: ArrayLike = 0.0,
                    reference: ArrayLike | None = None) -> "Grasp":
        """Build a grasp from arrays (validated here, once).

        Parameters
        ----------
        points, normals : array_like, shape (m, 3) or (m, 2)
            Contact points and **outward** normals (normalised here).
        mu : float or array_like (m,)
            Friction coefficients, ``>= 0``.
        model : str or sequence of str
            ``"frictionless"``, ``"point"`` or ``"soft"`` (spatial only).
        torsion : float or array_like (m,)
            Soft-finger torsional length in metres (``> 0`` for soft contacts).
        reference : array_like (d,), optional
            Torque reference point; default the centroid of ``points``.
        """
        pts = as_float_array(points, "points")
        if pts is points or pts.base is not None:
            pts = pts.copy()  # the grasp freezes its arrays: never the caller's memory
        nrm = as_float_array(normals, "normals")
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise GraspInputError(f"points: expected shape (m, 3) or (m, 2), got {pts.shape}")
        m, d = pts.shape
        if m == 0:
            raise GraspInputError("points: no contacts given")
        if nrm.shape != pts.shape:
            raise GraspInputError(f"normals: expected shape {pts.shape} like points, got {nrm.shape}")
        for name, arr in (("points", pts), ("normals", nrm)):
            bad = ~np.isfinite(arr).all(axis=1)
            if bad.any():
                raise GraspInputError(f"{name}[{_first_bad(bad)}]: contains NaN or inf")
        length = np.sqrt(np.add.reduce(nrm * nrm, axis=1))   # np.linalg.norm(nrm, axis=1), bit for bit
        bad = length < 1e-12
        if bad.any():
            raise GraspInputError(f"normals[{_first_bad(bad)}]: zero-length normal")
        dev = length - 1.0
        if np.maximum.reduce(np.abs(dev, out=dev)) > _UNIT_RTOL:
            nrm = nrm / length[:, None]
        elif nrm is normals or nrm.base is not None:
            nrm = nrm.copy()    # already unit: kept bit for bit (renormalising moves a third of them by 1 ulp)

        if isinstance(model, str):
            models = (model,) * m
        else:
            try:
                models = tuple(model)
            except TypeError:
                raise GraspInputError(f"model: expected a string or a sequence of strings, got {model!r}") from None
            if len(models) != m:
                raise GraspInputError(f"model: expected {m} entries, got {len(models)}")
        for i, name in enumerate(models):
            if name not in MODELS:
                raise GraspInputError(f"model[{i}]: unknown contact model {name!r}; use one of {MODELS}")
            if name == "soft" and d == 2:
                raise GraspInputError(f"model[{i}]: 'soft' contacts are spatial only (planar grasp given)")

        mus = _per_contact(mu, m, "mu")
        bad = mus < 0
        if bad.any():
            raise GraspInputError(f"mu[{_first_bad(bad)}]: friction coefficient must be >= 0, got {mus[bad][0]}")
        mus = np.where(mus < MU_ZERO, 0.0, mus)  # 1/mu must stay representable in the cone rows
        tors = _per_contact(torsion, m, "torsion")
        soft = np.array([x == "soft" for x in models])
        bad = soft & (tors <= 0)
        if bad.any():
            raise GraspInputError(f"torsion[{_first_bad(bad)}]: soft contacts need torsion > 0 (metres), "
                                  f"got {tors[bad][0]}")
        bad = tors < 0
        if bad.any():
            raise GraspInputError(f"torsion[{_first_bad(bad)}]: must be >= 0, got {tors[bad][0]}")
        tors = np.where(soft, tors, 0.0)

        if reference is None:
            ref = pts.mean(axis=0)
            if not np.isfinite(ref).all():   # the sum overflowed (coordinates near the float limit)
                ref = (pts * 0.5).mean(axis=0) * 2.0
        else:
            ref = as_float_array(reference, "reference")
            if ref.shape != (d,):
                raise GraspInputError(f"reference: expected shape ({d},), got {ref.shape}")
            if not np.isfinite(ref).all():
                raise GraspInputError("reference: contains NaN or inf")

        if m > 1:
            # in units of the extent, so that neither squares (1e-300 m apart) nor differences (1e308) leave
            # the float range: points closer than 1e-9 of max(spread, extent) coincide
            extent = float(np.abs(pts).max())
            u = pts / extent if extent > 0 else pts
            diff = u[:, None, :] - u[None, :, :]
            dist = np.sqrt(np.add.reduce(diff * diff, axis=2))
            span = float(np.ptp(u, axis=0).max())
            close = dist <= _COINCIDENT_RTOL * max(span, 1.0)
            close[np.diag_indices(m)] = False
            if close.any():
                i, j = np.argwhere(close)[0]
                raise GraspInputError(f"points[{j}]: coincides with points[{i}]")

        g = object.__new__(cls)
        g._set(pts, nrm, mus, models, tors, ref.copy())
        if m > 1:
            object.__setattr__(g, "_extent", extent)   # computed for the coincidence check anyway
            # for the normalised frame (graspopt.analysis.frame): the largest coordinate range, and a bound
            # on max |p_ij - reference_j| (the range itself for the default reference, the centroid)
            object.__setattr__(g, "_span", span * extent)
            reach = span * extent if reference is None else float(np.abs(pts - ref).max())
            object.__setattr__(g, "_reach", reach)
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

    @property
    def extent(self) -> float:
        """``max |p_ij|`` over the contact coordinates (a length scale for tolerances; cached)."""
        e = self.__dict__.get("_extent")
        if e is None:
            e = float(np.abs(self.points).max())
            object.__setattr__(self, "_extent", e)
        return e

    @property
    def wrench_dim(self) -> int:
        """Dimension of the wrench space (6 spatial, 3 planar)."""
        return 6 if self.dim == 3 else 3

    @property
    def contacts(self) -> tuple[Contact, ...]:
        """The contacts as :class:`Contact` objects."""
        return tuple(Contact(p, n, float(u), md, float(t)) for p, n, u, md, t in
                     zip(self.points, self.normals, self.mu, self.models, self.torsion))

    def with_mu(self, mu: ArrayLike) -> "Grasp":
        """The same grasp with other friction coefficients."""
        return Grasp.from_arrays(self.points, self.normals, mu=mu, model=self.models,
                                 torsion=self.torsion, reference=self.reference)

    def frames(self) -> NDArray[np.float64]:
        """Contact frames ``R_i = [-n_i, t1_i, t2_i]`` as columns, shape (m, d, d) (cached)."""
        cached: NDArray[np.float64] | None = self.__dict__.get("_frames")
        if cached is not None:
            return cached
        m, d = self.normals.shape
        if d == 2:
            R = np.empty((m, d, d))
            R[:, :, 0] = -self.normals
            R[:, 0, 1] = self.normals[:, 1]
            R[:, 1, 1] = -self.normals[:, 0]
        else:
            R = np.stack((-self.normals, *tangent_basis(self.normals)), axis=2)
        R.setflags(write=False)
        object.__setattr__(self, "_frames", R)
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
