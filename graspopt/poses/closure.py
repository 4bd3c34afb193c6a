"""Closing a parallel-jaw gripper on a mesh from a given pose: contacts, contact patches, outcome.

Conventions: SI units; poses map graspopt's gripper frame to the object frame (origin at the grasp centre
between the pads, ``x`` the closing axis with jaw 1 at ``-x`` and jaw 2 at ``+x``, ``z`` the approach from
the palm towards the object, ``y = z x x``; see :mod:`graspopt.synthesis.gripper`); normals are the outward
normals of the mesh faces touched (the pads push along ``-n``).

The motion: the gripper is placed at the pose fully open (pad surfaces at ``x = -+max_width / 2``) and
closes symmetrically along ``x``.  It is compliant along ``x`` (it floats, as an arm in impedance mode
holding a Franka hand does): when one pad touches first it stays there and the other keeps closing
until it touches too, so each jaw stops at its own first touch and the grasp centre need not lie halfway
between the contacts.  The first touch of a pad is the smallest distance travelled by any ray of its grid
(``graspopt.poses._rays``); every ray of that pad whose surface point lies within ``patch_depth``
(default ``pad_compliance``) of it also touches, since the pad material gives way by that much: those
points are the contact patch.

Outcomes (``status``), in this order of precedence:

* ``"collision"``: a pad starts inside the object, or a rigid part of the gripper (the jaws behind their
  compliant pad layer, the palm) intersects the object anywhere on its way from full opening to closure,
  the object lying in the palm region included.  Exact: the swept volumes are boxes tested against
  the mesh (``graspopt.poses._sweep``); poses that never close are tested at full opening;
* ``"no_contact"``: a pad never touches anything (nothing between the pads, or only on one side);
* ``"too_narrow"``: the pads would touch below ``min_width``;
* ``"ok"``: both pads touch, ``width`` is the distance between the two first touches along ``x``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import GraspInputError
from ..grasp import Grasp
from ..mesh import ObjectMesh, as_object_mesh
from .._numbers import as_float
from ..synthesis.collision import collider as mesh_collider
from ..synthesis.gripper import ParallelJawGripper
from .._optional import require
from ._boxhit import boxes_collide
from ._rays import RayHits, cast, hit_normals, hit_points, pad_grid, ray_frames
from ._sweep import TOUCH_GAP, swept_boxes
from ._validate import as_gripper, as_poses, as_resolution

F = NDArray[np.float64]

#: mean distance from its centre of a point spread evenly over a unit square: ``(sqrt 2 + asinh 1) / 6``
SQUARE_MEAN_RADIUS = (np.sqrt(2.0) + np.arcsinh(1.0)) / 6.0

#: what the exact collision check needs (python-fcl), as :func:`graspopt.synthesis.collision.collider` asks
FCL_NEED = ("fcl", "parallel-jaw synthesis (exact gripper collision checks)")

STATUSES = ("ok", "no_contact", "collision", "too_narrow")


@dataclass(frozen=True, eq=False)
class JawClosure:
    """One gripper pose closed on the object (see :mod:`graspopt.poses.closure` for the model).

    Attributes
    ----------
    status : str
        ``"ok"``, ``"no_contact"``, ``"collision"`` or ``"too_narrow"``.
    width : float
        Distance between the two pads' first touches along the closing axis (metres); NaN unless
        ``status`` is ``"ok"`` or ``"too_narrow"``.
    jaw_positions : ndarray (2,)
        ``x`` of each pad surface at its first touch, gripper frame (NaN: never touches).
    points, normals : ndarray (2, 3)
        One contact per pad (object frame): the surface point on the closing line through the patch
        centroid and the outward normal of the face there (NaN unless ``status == "ok"``).
    patch_radius : ndarray (2,)
        Per pad, the mean distance from the patch centroid of a pressure spread evenly over the touching
        cells (metres); the soft-finger torsion length is ``mu * patch_radius`` (:meth:`torsion`).
    patch_points, patch_normals : tuple of two ndarrays (k_i, 3)
        The touching ray hits of each pad and the outward normals there.
    cell : float
        Side of one ray cell of the pad grid (metres).
    pose : ndarray (4, 4)
    """

    status: str
    width: float
    jaw_positions: F
    points: F
    normals: F
    patch_radius: F
    patch_points: tuple[F, F]
    patch_normals: tuple[F, F]
    cell: float
    pose: F

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def torsion(self, mu: float) -> F:
        """Soft-finger torsion lengths (2,) for friction ``mu``: ``mu * patch_radius`` (uniform pressure)."""
        out: F = float(mu) * self.patch_radius
        return out

    def grasp(self, mu: float, *, contacts: str = "centroid", reference: Optional[ArrayLike] = None) -> Grasp:
        """The closed contacts as a soft-finger :class:`~graspopt.Grasp` (``status`` must be ``"ok"``).

        ``contacts="centroid"``: one contact per pad (:attr:`points`), torsion ``mu * patch_radius``;
        ``"patch"``: every patch point, each with the torsion of its own cell
        (``mu * 0.3826 cell``).  ``reference`` defaults to the contacts' centroid.
        """
        if not self.ok:
            raise GraspInputError(f"status: the pose did not close on the object ({self.status})")
        mu = as_float(mu, "mu")
        if contacts == "centroid":
            return Grasp.from_arrays(self.points, self.normals, mu=mu, model="soft", torsion=self.torsion(mu),
                                     reference=reference)
        if contacts == "patch":
            p, n = np.concatenate(self.patch_points), np.concatenate(self.patch_normals)
            return Grasp.from_arrays(p, n, mu=mu, model="soft", torsion=mu * SQUARE_MEAN_RADIUS * self.cell,
                                     reference=reference)
        raise GraspInputError(f"contacts: unknown {contacts!r}; use 'centroid' or 'patch'")


@dataclass(frozen=True, eq=False)
class JawClosureBatch:
    """``N`` poses closed on the object; the arrays of :class:`JawClosure`, one row per pose.

    Attributes
    ----------
    poses : ndarray (N, 4, 4)
    status : ndarray (N,) of str
    width : ndarray (N,)
    jaw_positions : ndarray (N, 2)
    points, normals : ndarray (N, 2, 3)
    patch_radius : ndarray (N, 2)
    patch_mask : ndarray (N, 2, K) of bool
        Which rays of each pad's grid (``K = rays_per_side ** 2``, cells in :attr:`grid`) touch.
    hit_travel : ndarray (N, 2, K)
        How far each pad travels from full opening to each ray's first hit (inf: none within reach).
    hit_faces : ndarray (N, 2, K) of int
        The mesh face of each ray's first hit (-1: none).
    ray_origins : ndarray (N, 2, K, 3)
        Where each ray starts: the pad surface at full opening, object frame.
    ray_directions : ndarray (N, 2, 3)
        The unit closing direction of each pad, object frame.
    face_normals : ndarray (F, 3)
        The mesh's outward face normals.
    grid : ndarray (K, 2)
        Pad coordinates ``(y, z)`` of the rays' cells (gripper frame).
    cell, patch_depth : float
    gripper : ParallelJawGripper
    timings : dict
        Seconds spent casting rays (``"rays"``) and in the exact collision check (``"collision"``).
    """

    poses: F
    status: NDArray[np.str_]
    width: F
    jaw_positions: F
    points: F
    normals: F
    patch_radius: F
    patch_mask: NDArray[np.bool_]
    hit_travel: F
    hit_faces: NDArray[np.int64]
    ray_origins: F = field(repr=False)
    ray_directions: F = field(repr=False)
    face_normals: F = field(repr=False)
    grid: F = field(repr=False)
    cell: float
    patch_depth: float
    gripper: ParallelJawGripper
    timings: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.status)

    @property
    def ok(self) -> NDArray[np.bool_]:
        """(N,) whether each pose closed with both pads touching."""
        out: NDArray[np.bool_] = self.status == "ok"
        return out

    def torsion(self, mu: float) -> F:
        """Soft-finger torsion lengths (N, 2) for friction ``mu``: ``mu * patch_radius``."""
        out: F = float(mu) * self.patch_radius
        return out

    @cached_property
    def hit_points(self) -> F:
        """(N, 2, K, 3) first hit of every ray within reach (NaN: none), object frame."""
        return hit_points(self.ray_origins, self.ray_directions, self.hit_travel)

    @cached_property
    def hit_normals(self) -> F:
        """(N, 2, K, 3) outward normal of the face of every ray's first hit (NaN: none)."""
        return hit_normals(self.face_normals, self.hit_faces)

    def patch(self, i: int) -> tuple[F, F]:
        """Pose ``i``'s patch points and outward normals, both pads in one array each ``(k1 + k2, 3)``
        (jaw 1's first)."""
        m = self.patch_mask[i]
        p = hit_points(self.ray_origins[i], self.ray_directions[i], self.hit_travel[i])[m]
        return p, hit_normals(self.face_normals, self.hit_faces[i])[m]

    def __getitem__(self, i: int) -> JawClosure:
        i = int(i)
        k = int(self.patch_mask[i, 0].sum())
        p, n = self.patch(i)
        return JawClosure(status=str(self.status[i]), width=float(self.width[i]),
                          jaw_positions=self.jaw_positions[i].copy(), points=self.points[i].copy(),
                          normals=self.normals[i].copy(), patch_radius=self.patch_radius[i].copy(),
                          patch_points=(p[:k], p[k:]), patch_normals=(n[:k], n[k:]), cell=self.cell,
                          pose=self.poses[i].copy())


def patch_depth_of(value: Any, gripper: ParallelJawGripper) -> float:
    if value is None:
        value = gripper.pad_compliance
    d = as_float(value, "patch_depth")
    if not (np.isfinite(d) and d >= 0):
        raise GraspInputError(f"patch_depth: must be >= 0 and finite, got {d}")
    return max(d, 1e-9 * gripper.max_width)   # rays on one flat face tie only to rounding


def _starts_inside(obj: ObjectMesh, hits: RayHits) -> NDArray[np.bool_]:
    """(N,) whether a pad ray starts inside the object: a first hit on a face seen from inside, confirmed by
    a containment test of that ray's origin (a ray slipping between two triangles is not taken for it)."""
    first_back: NDArray[np.bool_] = np.any(hits.back, axis=(1, 2))
    out: NDArray[np.bool_] = np.zeros(len(first_back), dtype=np.bool_)
    rows = np.flatnonzero(first_back)
    if len(rows):
        o = hits.origins[rows][hits.back[rows]]
        owner = np.nonzero(hits.back[rows])[0]
        inside = obj.contains(o)
        out[rows[np.unique(owner[inside])]] = True
    return out


def _patch_shape(mask: NDArray[np.bool_], grid: F, cell: float) -> tuple[F, F]:
    """Per pad (N, 2): the patch centroid (N, 2, 2) in pad coordinates and the mean pressure radius (N, 2)."""
    count = mask.sum(axis=2)
    w = mask / np.maximum(count, 1)[..., None]
    centroid = np.einsum("nsk,kc->nsc", w, grid)
    d2 = ((grid[None, None] - centroid[:, :, None, :]) ** 2).sum(axis=3)
    radius = (w * np.sqrt(d2 + (SQUARE_MEAN_RADIUS * cell) ** 2)).sum(axis=2)
    return centroid, np.where(count > 0, radius, np.nan)


def _centroid_contacts(obj: ObjectMesh, poses: F, gripper: ParallelJawGripper, hits: RayHits,
                       mask: NDArray[np.bool_], centroid: F, first: F, depth: float) -> tuple[F, F]:
    """One contact per pad (N, 2, 3): the hit of a ray through the patch centroid when it touches (no more
    than ``depth`` behind the first touch), else the touching hit nearest the centroid."""
    N = len(poses)
    points, normals = np.full((N, 2, 3), np.nan), np.full((N, 2, 3), np.nan)
    rows = np.flatnonzero(np.all(np.any(mask, axis=2), axis=1))
    if len(rows) == 0:
        return points, normals
    o, d = ray_frames(poses[rows], gripper, centroid[rows][:, :, None, :])
    c = cast(obj, o, d, gripper.max_width - gripper.min_width)
    good = (c.travel[:, :, 0] <= first[rows] + depth)                                  # (M, 2)
    fn = obj.face_normals
    points[rows] = hit_points(o, d, c.travel)[:, :, 0]
    normals[rows] = hit_normals(fn, c.faces)[:, :, 0]
    bad = np.flatnonzero(~good.all(axis=1))
    if len(bad):   # the ray through the centroid misses the patch: the touching hit nearest the centroid
        r = rows[bad]
        sub = np.where(mask[r], ((hits.origins[r] - o[bad]) ** 2).sum(axis=3), np.inf)
        near = np.argmin(sub, axis=2)[:, :, None]                                         # (b, 2, 1)
        t = np.take_along_axis(hits.travel[r], near, axis=2)
        pick = hit_points(np.take_along_axis(hits.origins[r], near[..., None], axis=2), hits.directions[r], t)
        pick_n = hit_normals(fn, np.take_along_axis(hits.faces[r], near, axis=2))
        keep = good[bad][..., None]
        points[r] = np.where(keep, points[r], pick[:, :, 0])
        normals[r] = np.where(keep, normals[r], pick_n[:, :, 0])
    return points, normals


def _outcome(first: F, inside: NDArray[np.bool_], gripper: ParallelJawGripper) -> tuple[NDArray[np.str_], F, F]:
    """Status before the sweep check, closed width and pad positions ``x`` (N, 2) (NaN: no touch)."""
    half = 0.5 * gripper.max_width
    jaw_x = np.stack([-half + first[:, 0], half - first[:, 1]], axis=1)
    jaw_x[~np.isfinite(first)] = np.nan
    width = jaw_x[:, 1] - jaw_x[:, 0]
    status = np.full(len(first), "ok", dtype="<U10")
    status[width < gripper.min_width] = "too_narrow"
    status[~np.isfinite(first).all(axis=1)] = "no_contact"
    status[inside] = "collision"
    return status, width, jaw_x


def _collisions(obj: ObjectMesh, boxes: F, poses: F, outside: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """(P,) whether a swept box meets the object: the grouped numpy test when the poses are close together
    (a perturbed pose's samples), else one fcl query per box; both exact."""
    hit = boxes_collide(obj, boxes, poses, outside)
    if hit is None:
        hit = mesh_collider(obj).boxes_collide(boxes, poses, outside)
    return hit


def close_jaws_batch(obj: ObjectMesh | Any, poses: ArrayLike, gripper: ParallelJawGripper | None = None, *,
                     rays_per_side: int = 5, patch_depth: float | None = None) -> JawClosureBatch:
    """Close a parallel-jaw gripper on ``obj`` from each of ``N`` poses (see :mod:`graspopt.poses.closure`).

    Parameters
    ----------
    obj : ObjectMesh, trimesh.Trimesh or str
    poses : array_like (N, 4, 4) or (4, 4)
        Rigid transforms from graspopt's gripper frame (origin at the grasp centre between the pads,
        ``x`` closing axis with jaw 1 at ``-x``, ``z`` approach from palm to object) to the object frame,
        metres.  Other conventions: :mod:`graspopt.poses.conventions`.
    gripper : ParallelJawGripper, optional
        Pads are squares of half-size ``pad_radius``; the jaws start at ``max_width``.
    rays_per_side : int
        The pad grid has ``rays_per_side ** 2`` rays.
    patch_depth : float, optional
        Surface points within this distance (metres) of a pad's first touch belong to its contact patch
        (default ``gripper.pad_compliance``; at least 1e-9 ``max_width``, so that one flat face ties).

    Returns
    -------
    JawClosureBatch

    Raises
    ------
    GraspInputError
        A pose that is not a finite rigid transform, a bad shape or value (named in the message).
    MissingDependency
        python-fcl is not installed (``pip install "graspopt[synthesis]"``).
    """
    obj = as_object_mesh(obj)
    gripper = as_gripper(gripper)
    T = as_poses(poses)
    n = as_resolution(rays_per_side)
    depth = patch_depth_of(patch_depth, gripper)
    require(*FCL_NEED, verb="needs")              # python-fcl: fail before any work
    return close_checked_poses(obj, T, gripper, n, depth)


def close_checked_poses(obj: ObjectMesh, T: F, gripper: ParallelJawGripper, n: int, depth: float) -> JawClosureBatch:
    """:func:`close_jaws_batch` on arguments already checked: rigid poses ``T`` (N, 4, 4) with orthonormal
    rotations (as :func:`graspopt.poses._validate.as_poses` returns them), ``n`` rays per side, ``depth`` the
    patch depth (at least 1e-9 ``max_width``)."""
    t0 = time.perf_counter()
    grid, cell = pad_grid(gripper, n)
    origins, directions = ray_frames(T, gripper, grid)
    hits = cast(obj, origins, directions, gripper.max_width - gripper.min_width)
    first = hits.travel.min(axis=2) if len(T) else np.zeros((0, 2))
    mask = hits.front & (hits.travel <= first[..., None] + depth)
    status, width, jaw_x = _outcome(first, _starts_inside(obj, hits), gripper)
    centroid, radius = _patch_shape(mask, grid, cell)
    points, normals = _centroid_contacts(obj, T, gripper, hits, mask, centroid, first, depth)
    t1 = time.perf_counter()
    ok = status == "ok"
    stops = np.where(ok[:, None], jaw_x, [-0.5 * gripper.max_width, 0.5 * gripper.max_width])
    ask = np.flatnonzero(status != "collision")
    boxes = swept_boxes(gripper, stops[ask])[:, [2, 0, 1]]     # the palm first: it is hit most often
    # a jaw that travelled beyond its gap before the first touch sweeps the free stretch of that ray:
    # its box holds a point outside the object
    outside = np.zeros((len(ask), 3), dtype=bool)
    outside[:, 1:] = ok[ask, None] & (first[ask] > gripper.pad_compliance + TOUCH_GAP * gripper.max_width)
    status[ask[_collisions(obj, boxes, T[ask], outside)]] = "collision"
    t2 = time.perf_counter()
    bad = status != "ok"
    points[bad], normals[bad] = np.nan, np.nan
    width[(status == "collision") | (status == "no_contact")] = np.nan    # no closure reached
    return JawClosureBatch(poses=T, status=status, width=width, jaw_positions=jaw_x, points=points,
                           normals=normals, patch_radius=radius, patch_mask=mask, hit_travel=hits.travel,
                           hit_faces=hits.faces, ray_origins=hits.origins, ray_directions=hits.directions,
                           face_normals=obj.face_normals, grid=grid, cell=cell, patch_depth=depth, gripper=gripper,
                           timings={"rays": t1 - t0, "collision": t2 - t1})


def close_jaws(obj: ObjectMesh | Any, pose: ArrayLike, gripper: ParallelJawGripper | None = None, *,
               rays_per_side: int = 5, patch_depth: float | None = None) -> JawClosure:
    """Close a parallel-jaw gripper on ``obj`` from one pose: :func:`close_jaws_batch` on a batch of one.

    ``pose`` (4, 4) maps graspopt's gripper frame (origin at the grasp centre between the pads, ``x`` the
    closing axis with jaw 1 at ``-x`` and jaw 2 at ``+x``, ``z`` the approach from palm to object) to the
    object frame, metres.  Returns a :class:`JawClosure`; parameters and errors as :func:`close_jaws_batch`.
    """
    T = as_float_pose(pose)
    return close_jaws_batch(obj, T, gripper, rays_per_side=rays_per_side, patch_depth=patch_depth)[0]


def as_float_pose(pose: ArrayLike) -> F:
    """One pose (4, 4) as a batch of one, checked (``GraspInputError`` names ``pose``)."""
    T = as_poses(pose, "pose")
    if len(T) != 1:
        raise GraspInputError(f"pose: expected one (4, 4) pose, got {len(T)}; use close_jaws_batch for many")
    return T
