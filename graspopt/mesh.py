"""Object meshes: loading, repair, sampling, ray casting and projection (trimesh underneath).

Conventions: face normals point **outward** (faces are re-oriented on load);
positions are in metres after ``units``/``scale`` are applied.  Every query
is vectorised over ``(n, 3)`` arrays and safe to call from several threads
(see :class:`ObjectMesh`).
"""

from __future__ import annotations

import hashlib
import os
import threading
import warnings
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._closest import SurfaceIndex, closest_points, surface_index
from ._repair import MeshError as MeshError, repair  # MeshError is public here (graspopt.mesh.MeshError)
from .errors import GraspInputError

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "inch": 0.0254, "ft": 0.3048}


#: plausible object sizes (bounding-box diagonal, metres); outside, the file's units are likely not metres
PLAUSIBLE_SIZE = (0.005, 3.0)


class MeshRepairWarning(UserWarning):
    """Loading changed the mesh's surface (dropped parts, closed holes, flipped faces)."""


class MeshUnitsWarning(UserWarning):
    """The object's size suggests its file is not in metres."""


@dataclass(frozen=True, eq=False)
class ObjectMesh:
    """A watertight, outward-oriented triangle mesh of a rigid object.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        The repaired mesh (metres).
    source : str or None
        File it was loaded from.
    sha256 : str or None
        Hash of that file's bytes.
    scale : float
        Factor applied to the file's coordinates.
    notes : tuple of str
        What loading changed (merged UV seams, dropped components, flipped faces).
    lock : threading.RLock
        This object's lock (re-entrant): held by the queries around whatever in trimesh must not
        run in two threads at once.  Hold it to use :attr:`mesh`'s own queries from several threads.

    Notes
    -----
    Every method and property may be called from several threads at once on one object and gives
    the answers of serial calls.  :meth:`project` queries k-d trees (scipy, built on first use and
    kept with the object), which answer several threads at once.  The rtree index behind trimesh's
    box queries (and behind its ray tracer when Embree is not installed) must not be queried by two
    threads at once, so :meth:`box_faces` and, without Embree, the ray queries hold :attr:`lock`.
    Embree answers several threads at once once its scene is built and committed: that happens
    once, under the lock, and the ray queries (:meth:`first_hits`, :meth:`first_faces`,
    :meth:`contains`) then run without it.  trimesh's cheap cached arrays (face normals, triangles,
    areas, bounds, mass properties) are built when the object is made, so threads only read them.
    Queries made on :attr:`mesh` directly, or through another ``ObjectMesh`` wrapping the same
    trimesh object, are not covered by this lock; the mesh must not be modified once wrapped.
    """

    mesh: Any
    source: Optional[str] = None
    sha256: Optional[str] = None
    scale: float = 1.0
    notes: tuple[str, ...] = field(default_factory=tuple)
    lock: "threading.RLock" = field(default_factory=threading.RLock, init=False, repr=False, compare=False)
    _built: set[str] = field(default_factory=set, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        import trimesh

        m = self.mesh
        if not isinstance(m, trimesh.Trimesh):
            raise MeshError(f"mesh: expected a trimesh.Trimesh, got {type(m).__name__}")
        if not (m.is_watertight and m.is_winding_consistent) or not (m.volume > 0):
            raise MeshError("mesh: not a closed, outward-oriented surface; build the ObjectMesh with "
                            "ObjectMesh.from_trimesh(mesh) (or ObjectMesh.load(path)), which repairs it")
        # trimesh builds its cached arrays on first use: build those the queries read now, in one thread
        for name in ("face_normals", "triangles", "area_faces", "area", "bounds", "extents", "scale",
                     "center_mass", "is_volume"):
            getattr(m, name)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        del state["lock"], state["_built"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state, lock=threading.RLock(), _built=set())

    # ------------------------------------------------------------ construction
    @classmethod
    def load(cls, path: str | os.PathLike[str], *, units: str | None = None, scale: float | None = None) -> "ObjectMesh":
        """Load any format trimesh reads, repair it and orient it outward.

        The repair is that of :meth:`from_trimesh`: open scans are closed, flipped faces turned,
        loose parts dropped, each with a :class:`MeshRepairWarning` and a line in :attr:`notes`.

        Parameters
        ----------
        path : str or PathLike
        units : {"m", "cm", "mm", "in", "ft"}, optional
            Units of the file's coordinates (default metres).
        scale : float, optional
            Extra factor applied after ``units``.

        Raises
        ------
        MeshError
            Missing or unreadable file, no triangles, or a surface that cannot be closed.
        """
        import trimesh

        if not isinstance(path, (str, os.PathLike)):
            raise MeshError(f"path: expected a file name, got {type(path).__name__}")
        path = os.fspath(path)
        if os.path.isdir(path):
            raise MeshError(f"path: {path!r} is a folder, not a mesh file")
        if not os.path.isfile(path):
            raise MeshError(f"path: no such mesh file: {path!r}")
        factor = _scale_factor(units, scale)
        try:
            with open(path, "rb") as fh:
                digest = hashlib.sha256(fh.read()).hexdigest()
        except OSError as exc:
            raise MeshError(f"path: cannot read {path!r} ({exc.strerror or exc})") from None
        try:
            loaded = trimesh.load(path, force="mesh", skip_materials=True)
        except Exception as exc:  # trimesh raises many types for bad files
            raise MeshError(f"path: cannot read {path!r} as a mesh ({type(exc).__name__}: {exc})") from None
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            raise MeshError(f"path: {path!r} holds no triangle mesh")
        try:
            return cls.from_trimesh(loaded, scale=factor, source=path, sha256=digest)
        except MeshError as exc:
            raise MeshError(f"{exc} (file {path!r})") from None

    @classmethod
    def from_trimesh(cls, mesh: Any, *, scale: float = 1.0, source: str | None = None,
                     sha256: str | None = None) -> "ObjectMesh":
        """Wrap a repaired copy of a ``trimesh.Trimesh`` (the same repair as :meth:`load`).

        Repairs, each listed in :attr:`notes`: vertices merged regardless of UV seams and normals,
        degenerate and duplicate faces dropped, only the largest separate part kept (by area),
        winding made consistent, holes closed (a fan of triangles around each hole's centroid),
        faces oriented outward.  Those that change the surface (a part dropped, a hole closed, some
        faces flipped) also warn with :class:`MeshRepairWarning`; merged seams, dropped degenerate
        faces and a mesh wound inward as a whole are routine and only noted.  A size outside 5 mm .. 3 m warns with :class:`MeshUnitsWarning` (pass ``units=``
        or ``scale=``).

        Raises
        ------
        MeshError
            Not a triangle mesh, no faces, NaN vertices, or a surface that cannot be closed.
        """
        import trimesh

        if not isinstance(mesh, trimesh.Trimesh):
            raise MeshError(f"mesh: expected a trimesh.Trimesh, got {type(mesh).__name__}")
        if isinstance(scale, bool) or not isinstance(scale, (int, float, np.integer, np.floating)) \
                or not (np.isfinite(scale) and scale > 0):
            raise GraspInputError(f"scale: must be positive and finite, got {scale!r}")
        m = mesh.copy()
        if scale != 1.0:
            m.apply_scale(float(scale))
        m, notes, warn = repair(m)
        where = f"{source}: " if source else ""
        if warn:
            warnings.warn(f"{where}mesh repaired: " + "; ".join(warn), MeshRepairWarning, stacklevel=3)
        size = float(np.linalg.norm(m.extents))
        lo, hi = PLAUSIBLE_SIZE
        if not lo <= size <= hi:
            msg = f"object is {size:.4g} m across, outside {lo * 1000:g} mm .. {hi:g} m: {_units_hint(size)}"
            warnings.warn(f"{where}{msg}", MeshUnitsWarning, stacklevel=3)
            notes.append(msg)
        return cls(mesh=m, source=source, sha256=sha256, scale=float(scale), notes=tuple(notes))

    # ------------------------------------------------------------ properties
    @property
    def size(self) -> float:
        """Characteristic size: the bounding-box diagonal (metres)."""
        return float(np.linalg.norm(self.mesh.extents))

    @property
    def face_normals(self) -> NDArray[np.float64]:
        return np.asarray(self.mesh.face_normals)

    @property
    def center_mass(self) -> NDArray[np.float64]:
        """Centre of mass for uniform density (the default torque reference in synthesis)."""
        return np.asarray(self.mesh.center_mass, dtype=float)

    # ------------------------------------------------------------ queries
    def sample_surface(self, count: int, seed: int | None = 0
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """About ``count`` points spread evenly by area: ``(points, outward normals, face ids)``."""
        import trimesh

        if int(count) < 1:
            raise GraspInputError(f"count: must be >= 1, got {count}")
        from trimesh.points import remove_close

        # trimesh's sample_surface_even, without its log line when it returns fewer points:
        # 3 count random samples, thinned to a spacing of sqrt(area / (3 count))
        count = int(count)
        pts, fid = trimesh.sample.sample_surface(self.mesh, 3 * count, seed=seed)
        pts, keep = remove_close(pts, float(np.sqrt(self.mesh.area / (3 * count))))
        pts, fid = pts[:count], np.asarray(fid)[keep][:count]
        if len(pts) < max(1, count // 4):  # even sampling can reject too much on thin meshes
            pts, fid = trimesh.sample.sample_surface(self.mesh, count, seed=seed)
        fid = np.asarray(fid)
        return np.asarray(pts), self.face_normals[fid], fid

    def first_hits(self, origins: ArrayLike, directions: ArrayLike,
                   max_distance: float = np.inf
                   ) -> tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.int64]]:
        """First intersection of each ray with the surface.

        Returns ``(hit (n,), points (n, 3), face ids (n,))``; rows without a
        hit within ``max_distance`` have ``hit = False`` (points NaN, face -1).
        """
        o = np.asarray(origins, dtype=float)
        d = np.asarray(directions, dtype=float)
        n = len(o)
        out_p = np.full((n, 3), np.nan)
        out_f = np.full(n, -1)
        if n == 0:
            return np.zeros(0, bool), out_p, out_f
        tracer, guard = self._ray_tracer()
        with guard:
            locs, ray_idx, tri_idx = tracer.intersects_location(o, d, multiple_hits=True)
        if len(ray_idx):
            dist = ((locs - o[ray_idx]) * d[ray_idx]).sum(axis=1)
            ok = (dist > 0) & (dist <= max_distance)
            locs, ray_idx, tri_idx, dist = locs[ok], ray_idx[ok], tri_idx[ok], dist[ok]
            order = np.lexsort((dist, ray_idx))
            ray_sorted = ray_idx[order]
            first = order[np.concatenate([[True], ray_sorted[1:] != ray_sorted[:-1]])] if len(order) else order
            out_p[ray_idx[first]] = locs[first]
            out_f[ray_idx[first]] = tri_idx[first]
        return out_f >= 0, out_p, out_f

    def first_faces(self, origins: ArrayLike, directions: ArrayLike) -> NDArray[np.int64]:
        """Index of the first face each ray hits (-1: none), from the ray tracer alone.

        ``directions`` must be unit vectors already; with Embree, float32 ones go to its scene as
        they are (no copies, no re-normalisation).  Faces only: no hit points, no distance limit.
        """
        o = np.asarray(origins)
        if len(o) == 0:
            return np.zeros(0, dtype=np.int64)
        tracer, guard = self._ray_tracer()
        with guard:
            if guard is _UNGUARDED:    # Embree: skip trimesh's copies and re-normalisation
                out = tracer._scene.run(o, np.asarray(directions))
            else:
                out = tracer.intersects_first(o, np.asarray(directions))
        return np.asarray(out, dtype=np.int64)

    def project(self, points: ArrayLike
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """Closest surface points: ``(points, outward normals, distances, face ids)``.

        Exact: scipy k-d trees of sample points that cover every triangle within a known radius
        find every triangle that can be nearer than a first candidate, and the nearest of those is
        computed in closed form.  The trees are built on the first call and kept with this object;
        queries then run in several threads at once.  When the nearest point lies on an edge or a
        vertex, the face whose normal points most towards the query point is returned.
        """
        q, dist, fid = closest_points(self._surface_index, np.asarray(points, dtype=float).reshape(-1, 3))
        return q, self.face_normals[fid], dist, fid

    @cached_property
    def _surface_index(self) -> SurfaceIndex:
        # a pure function of the mesh: two threads asking first at most build it twice
        return surface_index(np.asarray(self.mesh.triangles, dtype=float), self.face_normals)

    @cached_property
    def _pose_arrays(self) -> Any:
        # the jaw closure's per-mesh arrays (graspopt.poses._mesh_arrays); at most built twice, as above
        from .poses._mesh_arrays import mesh_arrays

        return mesh_arrays(self)

    def box_faces(self, lower: ArrayLike, upper: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Faces whose bounding boxes meet each box ``[lower[i], upper[i]]`` (n, 3), from the rtree index.

        Returns ``(ids, counts)``: the faces of every box in turn, ``counts[i]`` of them for box ``i``.
        """
        with self.lock:   # the rtree index answers one thread at a time
            ids, counts = self.mesh.triangles_tree.intersection_v(np.asarray(lower, dtype=float),
                                                                  np.asarray(upper, dtype=float))
        return np.asarray(ids, dtype=np.int64), np.asarray(counts, dtype=np.int64)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point is inside the object."""
        tracer, guard = self._ray_tracer()
        with guard:
            return np.asarray(tracer.contains_points(np.asarray(points, dtype=float).reshape(-1, 3)))

    @property
    def convex_hull(self) -> Any:
        """The convex hull (``trimesh.Trimesh``), built under :attr:`lock` on first use."""
        with self.lock:
            return self.mesh.convex_hull

    def _ray_tracer(self) -> tuple[Any, AbstractContextManager[Any]]:
        """trimesh's ray tracer of the mesh and the guard to query it under.

        Embree (``_scene`` on trimesh's intersector) answers several threads at once once its scene is
        built and committed, which both happen on first use: they are done here once, under the lock,
        and the guard is then a no-op.  trimesh's own tracer queries the rtree index: the guard is the lock.
        """
        tracer = self.mesh.ray
        if getattr(type(tracer), "_scene", None) is None:
            return tracer, self.lock
        if "embree" not in self._built:
            with self.lock:
                if "embree" not in self._built:
                    # one ray through the box commits the scene (embreex commits on the first run)
                    tracer._scene.run(np.asarray(self.mesh.bounds[:1], dtype=float), np.ones((1, 3)) / np.sqrt(3))
                    self._built.add("embree")
        return tracer, _UNGUARDED


_UNGUARDED: AbstractContextManager[Any] = nullcontext()


def as_object_mesh(obj: Any, field: str = "obj") -> "ObjectMesh":
    """An :class:`ObjectMesh` from an ObjectMesh, a ``trimesh.Trimesh`` (repaired) or a mesh file path."""
    if isinstance(obj, ObjectMesh):
        return obj
    if isinstance(obj, (str, os.PathLike)):
        return ObjectMesh.load(obj)
    import trimesh

    if isinstance(obj, trimesh.Trimesh):
        return ObjectMesh.from_trimesh(obj)
    raise GraspInputError(f"{field}: expected an ObjectMesh, a trimesh.Trimesh or a mesh file path, "
                          f"got {type(obj).__name__}")


def _units_hint(size: float) -> str:
    """Which file unit would make an object of ``size`` (read as metres) about 20 cm across."""
    names = {"mm": "millimetres", "cm": "centimetres", "in": "inches"}
    if size > PLAUSIBLE_SIZE[1]:
        u = min(names, key=lambda k: abs(np.log(size * UNITS[k] / 0.2)))
        return f"if the file is in {names[u]}, pass units={u!r} (or scale=)"
    return "if the file is not in metres, pass scale= (metres per file unit)"


def _scale_factor(units: str | None, scale: float | None) -> float:
    factor = 1.0
    if units is not None:
        if units not in UNITS:
            raise GraspInputError(f"units: unknown {units!r}; use one of {sorted(UNITS)}")
        factor *= UNITS[units]
    if scale is not None:
        if not (np.isfinite(scale) and scale > 0):
            raise GraspInputError(f"scale: must be positive and finite, got {scale}")
        factor *= float(scale)
    return factor


def primitive(kind: str, **kwargs: Any) -> ObjectMesh:
    """Generated test shapes (metres): ``box`` (extents), ``cylinder`` (radius, height),
    ``sphere`` (radius), ``torus`` (major_radius, minor_radius)."""
    import trimesh

    if kind == "box":
        m = trimesh.creation.box(extents=kwargs.get("extents", (0.06, 0.04, 0.1)))
    elif kind == "cylinder":
        m = trimesh.creation.cylinder(radius=kwargs.get("radius", 0.03), height=kwargs.get("height", 0.1),
                                      sections=kwargs.get("sections", 64))
    elif kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=kwargs.get("subdivisions", 4), radius=kwargs.get("radius", 0.04))
    elif kind == "torus":
        m = trimesh.creation.torus(major_radius=kwargs.get("major_radius", 0.05),
                                   minor_radius=kwargs.get("minor_radius", 0.015))
    else:
        raise GraspInputError(f"kind: unknown primitive {kind!r}; use box, cylinder, sphere or torus")
    return ObjectMesh.from_trimesh(m, source=f"primitive:{kind}")
