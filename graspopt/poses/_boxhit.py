"""Exact tests of many boxes against a mesh at once, in numpy (the swept boxes of :mod:`graspopt.poses._sweep`).

A closed box meets the object when it meets a surface triangle or lies wholly inside the object.

* Triangles: the separating-axis theorem for a box and a triangle (Akenine-Moeller 2001): they are
  disjoint exactly when their projections on one of 13 axes are disjoint, the box's 3 axes, the
  triangle's normal and the 9 cross products of a box axis with a triangle edge.
* Which triangles to test: the boxes are split into groups of nearby boxes, each keeping the triangles
  whose bounding boxes meet the group's (object frame); a group with too many box-triangle pairs is
  halved along the widest spread of its box centres and cropped again.  In a group, every box tests
  its candidates on its own 3 axes first (the triangle's bounding box in the box frame), then the
  other 10 axes on the survivors.
* With numba installed (:mod:`graspopt.poses._boxhit_kernel`), three stages run compiled: the faces near
  each part in one pass over the faces' bounding boxes (kept with the mesh,
  :mod:`graspopt.poses._mesh_arrays`); a scan that settles most boxes, each against its part's near
  faces, with tolerances far above rounding (1e-10 of the coordinates, times the scale of each axis's
  projections: its own rounding of the box-frame coordinates stays far inside them): a box is apart
  when every such face has a bounding box apart from the box's or one of the 13 axes separating it
  by more than the tolerance, and hit when all 13 axes overlap one face and the box by more than it,
  so that the exact stage would give both verdicts too; and the box-axis stage of the groups, for
  the boxes the scan leaves (within a tolerance of touching).  Only comparisons are compiled in the
  exact stage: its coordinates and the other 10 axes are numpy's, so the verdicts are those of the
  numpy path.
* A box that meets no triangle lies wholly inside or wholly outside the object: with a point beyond a
  face plane of the object's convex hull it is outside, else the mesh's containment test of its centre
  decides.  Boxes the caller knows to hold a point outside the object skip this test.
"""

from __future__ import annotations

from typing import Iterator

import numpy as np
from numpy.typing import NDArray

from .._optional import available
from ..mesh import ObjectMesh
from ._mesh_arrays import MeshArrays

F = NDArray[np.float64]
I = NDArray[np.int64]

#: box-triangle pairs a group may hold before it is halved (bounds the (pairs, 3, 3) arrays of a group)
PAIR_BUDGET = 1 << 17
#: boxes times the faces near their parts above which the grouped numpy test is slower than one fcl query per
#: box (poses spread over the object): :func:`boxes_collide` declines them
SPREAD_PAIRS = 1 << 18
#: the numba cull's margin, relative to the size of the coordinates (its rounding differs from numpy's by
#: a few units in the last place, 1e-16 of them)
CULL_MARGIN = 1e-10
#: a box centre this far (relative to the object's size) beyond a hull face plane is outside the object
HULL_MARGIN = 1e-9

__all__ = ["boxes_collide"]


def _frames(boxes: F, poses: F) -> tuple[F, F, F, F, I]:
    """Per box (K = P * B rows): centre (object frame), half sizes, object-frame bounding box, pose index."""
    P, B = boxes.shape[:2]
    R = poses[:, :3, :3]
    half = (0.5 * (boxes[:, :, 1] - boxes[:, :, 0])).reshape(-1, 3)
    local = 0.5 * (boxes[:, :, 1] + boxes[:, :, 0])
    Rt = R.transpose(0, 2, 1)                  # (small batched matmuls beat einsum here)
    centre = (np.matmul(local, Rt) + poses[:, None, :3, 3]).reshape(-1, 3)
    reach = np.matmul(half.reshape(P, B, 3), np.abs(Rt)).reshape(-1, 3)
    return centre, half, centre - reach, centre + reach, np.repeat(np.arange(P), B)


def _groups(lo: F, hi: F, kinds: int, tri_lo: F, tri_hi: F, start: list[I]) -> Iterator[tuple[I, I]]:
    """Groups of boxes ``(box ids, candidate faces)``: every face whose bounding box meets a box's is a
    candidate of that box's group, and each group holds at most :data:`PAIR_BUDGET` pairs (or one box).

    The boxes ``start[b]`` of each of the ``kinds`` parts (box ``k`` is part ``k % kinds``: the same part
    of nearby poses overlaps most) start one group each."""
    stack = [(ids, np.arange(len(tri_lo))) for ids in start]
    while stack:
        ids, faces = stack.pop()
        if len(ids) == 0:
            continue
        glo, ghi = lo[ids].min(axis=0), hi[ids].max(axis=0)
        faces = faces[np.all((tri_lo[faces] <= ghi) & (tri_hi[faces] >= glo), axis=1)]
        if len(faces) == 0:
            continue
        if len(ids) * len(faces) <= PAIR_BUDGET or len(ids) == 1:
            yield ids, faces
            continue
        mid = 0.5 * (lo[ids] + hi[ids])
        order = np.argsort(mid[:, int(np.argmax(np.ptp(mid, axis=0)))], kind="stable")
        h = len(ids) // 2
        stack += [(ids[order[:h]], faces), (ids[order[h:]], faces)]


def _near_faces(face_lo: F, face_hi: F, lo: F, hi: F) -> I:
    """Faces (rows of their bounding boxes ``face_lo``, ``face_hi``) whose bounding boxes meet the box
    ``[lo, hi]`` (a triangle misses it exactly when its three vertices lie beyond one face plane of it)."""
    out: I = np.flatnonzero(np.all((face_lo <= hi) & (face_hi >= lo), axis=1))
    return out


def _separated_off_box_axes(v: F, half: F) -> NDArray[np.bool_]:
    """(M,) whether the triangle normal or one of the 9 edge cross products separates triangle ``v`` (M, 3, 3)
    (box frame: box centred at the origin) from the box of half sizes ``half`` (M, 3)."""
    e = np.roll(v, -1, axis=1) - v                                          # edges (M, 3 edges, 3)
    n = np.cross(e[:, 0], e[:, 1])
    r = (half * np.abs(n)).sum(axis=1)
    out: NDArray[np.bool_] = np.abs((n * v[:, 0]).sum(axis=1)) > r
    for a, b in ((1, 2), (2, 0), (0, 1)):   # axis e_i x f (i the third index): p = f_a v_b - f_b v_a
        p = e[:, :, None, a] * v[:, None, :, b] - e[:, :, None, b] * v[:, None, :, a]   # (M, edge, vertex)
        r = half[:, None, a] * np.abs(e[:, :, b]) + half[:, None, b] * np.abs(e[:, :, a])
        out |= np.any((p.min(axis=2) > r) | (p.max(axis=2) < -r), axis=1)
    return out


def _outcodes(loc: F, half: F) -> NDArray[np.uint8]:
    """Per point (k, n) of ``loc`` (k, 3, n: coordinates first) in the frame of box ``k`` (half sizes ``half``
    (k, 3)): one bit per face plane of the box the point lies strictly beyond (0: inside or on the box)."""
    code = np.zeros((loc.shape[0], loc.shape[2]), dtype=np.uint8)
    for axis in range(3):
        h = half[:, axis, None]
        code |= (loc[:, axis] > h).view(np.uint8) << np.uint8(2 * axis)
        code |= (loc[:, axis] < -h).view(np.uint8) << np.uint8(2 * axis + 1)
    return code


def _box_frame_vertices(V: F, faces: I, centre: F, R: F) -> tuple[F, I]:
    """The vertices of ``faces`` (n, 3) in the frame of each box (centre (k, 3), axes ``R`` (k, 3, 3)), as
    (k, 3, v) (coordinates first), and the faces renumbered into them (n, 3)."""
    used = np.zeros(len(V), dtype=bool)
    used[faces] = True
    ids = np.flatnonzero(used)
    index = np.empty(len(V), dtype=np.int64)
    index[ids] = np.arange(len(ids))
    k = len(centre)
    # one matrix product for all the boxes: rows (box, axis) of the stacked R^T
    loc = (R.transpose(0, 2, 1).reshape(3 * k, 3) @ V[ids].T).reshape(k, 3, len(ids))
    loc -= np.matmul(centre[:, None, :], R)[:, 0, :, None]
    return loc, index[faces]


def _box_axis_stage(loc: F, half: F, tri: I) -> tuple[NDArray[np.bool_], I, I]:
    """Boxes holding a vertex (k,) and the (box, triangle) pairs the boxes' own 3 axes leave open (rows of
    the other boxes, triangles): numba's single pass when installed, else numpy's (the same comparisons)."""
    if available("numba"):
        from ._boxhit_kernel import box_axis_survivors

        hit, survive = box_axis_survivors(loc, half, tri)
        bi, fi = np.nonzero(survive)
        return hit, bi, fi
    code = _outcodes(loc, half)
    hit = np.any(code == 0, axis=1)                                           # a vertex in the box
    c = code[~hit]
    # the 3 box axes separate a triangle exactly when all its vertices lie beyond one face plane
    bi, fi = np.nonzero((c[:, tri[:, 0]] & c[:, tri[:, 1]] & c[:, tri[:, 2]]) == 0)
    return hit, np.flatnonzero(~hit)[bi], fi


def _group_hits(V: F, faces: I, ids: I, cand: I, centre: F, half: F, R: F) -> tuple[NDArray[np.bool_], I, F]:
    """Per box ``ids`` of a group: whether it holds a vertex of its candidate faces ``cand`` (k,), and the
    pairs its own 3 axes leave open: their boxes (of ``ids``) and triangles in the box frame (M, 3, 3)."""
    loc, tri = _box_frame_vertices(V, faces[cand], centre[ids], R)
    hit, rows, fi = _box_axis_stage(loc, half[ids], tri)
    v: F = loc[rows[:, None], :, tri[fi]]                                    # (M, 3 vertices, 3)
    return hit, ids[rows], v


def _part_faces(arrays: MeshArrays, lo: F, hi: F, kinds: int) -> tuple[I, list[I]]:
    """The faces whose bounding boxes meet the bounding box of some part's boxes, and per part the indices
    (into those) of the faces meeting its own (part ``b``: the boxes ``b::kinds``): numba's single pass
    when installed, else one numpy pass over the whole mesh and one per part over what it kept (the
    same comparisons of the faces' bounding boxes)."""
    part_lo = np.stack([lo[b::kinds].min(axis=0) for b in range(kinds)])
    part_hi = np.stack([hi[b::kinds].max(axis=0) for b in range(kinds)])
    if available("numba"):
        from ._boxhit_kernel import near_parts

        bits = near_parts(arrays.face_lo, arrays.face_hi, part_lo, part_hi)
        kept = np.flatnonzero(bits)
        return kept, [np.flatnonzero(bits[kept] & (1 << b)) for b in range(kinds)]
    kept = _near_faces(arrays.face_lo, arrays.face_hi, lo.min(axis=0), hi.max(axis=0))   # the whole mesh
    f_lo, f_hi = arrays.face_lo[kept], arrays.face_hi[kept]
    return kept, [_near_faces(f_lo, f_hi, part_lo[b], part_hi[b]) for b in range(kinds)]


def _may_touch(arrays: MeshArrays, fids: list[I], centre: F, half: F, R: F, lo: F, hi: F,
               kinds: int) -> tuple[list[I], I]:
    """Per part, the boxes the exact stage must test, and the boxes surely on a triangle: with numba, a
    single pass over each part's near faces ``fids[b]`` (face ids) rules out a box whose near faces all
    have a bounding box apart from the box's own (object frame), or their three vertices beyond one of
    its face planes, and settles as hit one with a vertex inside it, each by a margin far above rounding
    (its own rounding of the box-frame coordinates); without numba, every box goes to the exact stage."""
    K = len(centre)
    every = [np.arange(b, K, kinds) for b in range(kinds)]
    if not available("numba"):
        return every, np.zeros(0, dtype=np.int64)
    from ._boxhit_kernel import may_touch

    starts = np.cumsum([0] + [len(f) for f in fids])
    scale = float(arrays.scale + np.abs(centre).max() + half.max())
    f = np.concatenate(fids)          # each part's faces in one block, their rows gathered (contiguous scans)
    verdict = may_touch(arrays.vertices, arrays.faces[f], starts, arrays.face_lo[f], arrays.face_hi[f], centre,
                        half, R, lo, hi, kinds, CULL_MARGIN * scale, scale)
    return [ids[verdict[ids] == 1] for ids in every], np.flatnonzero(verdict == 2)


def _surface_hits(obj: ObjectMesh, centre: F, half: F, lo: F, hi: F, pose_of: I, poses: F,
                  kinds: int) -> NDArray[np.bool_] | None:
    """(K,) whether each box meets a surface triangle (None: the boxes are too spread out)."""
    arrays: MeshArrays = obj._pose_arrays
    kept, near = _part_faces(arrays, lo, hi, kinds)
    if len(poses) * sum(len(f) for f in near) > SPREAD_PAIRS:
        return None
    start, sure = _may_touch(arrays, [kept[f] for f in near], centre, half, poses[pose_of, :3, :3], lo, hi, kinds)
    fid = kept[np.unique(np.concatenate(near))]
    V, faces = arrays.vertices, arrays.faces[fid]
    hit = np.zeros(len(centre), dtype=bool)
    hit[sure] = True
    owners, pairs = [], []
    for ids, cand in _groups(lo, hi, kinds, arrays.face_lo[fid], arrays.face_hi[fid], start):
        hit[ids], owner, v = _group_hits(V, faces, ids, cand, centre, half, poses[pose_of[ids], :3, :3])
        owners.append(owner)
        pairs.append(v)
    if owners:   # the other 10 axes, on the open pairs of every group at once (each pair on its own)
        owner = np.concatenate(owners)
        meets = ~_separated_off_box_axes(np.concatenate(pairs), half[owner])
        hit[owner[meets]] = True
    return hit


def _inside(obj: ObjectMesh, centre: F, half: F, R: F) -> NDArray[np.bool_]:
    """(k,) whether each box (centre (k, 3), half sizes (k, 3), axes ``R`` (k, 3, 3)) that meets no triangle
    lies inside the object: one with a point beyond a face plane of the convex hull is outside, the rest
    inside exactly when the mesh's containment test says its centre is."""
    out = np.zeros(len(centre), dtype=bool)
    if len(centre) == 0:
        return out
    hull = obj.convex_hull
    normals = np.asarray(hull.face_normals)
    offsets = (normals * np.asarray(hull.vertices)[np.asarray(hull.faces)[:, 0]]).sum(axis=1)
    tol = HULL_MARGIN * obj._pose_arrays.size
    ask = np.flatnonzero(~np.any(centre @ normals.T - offsets > tol, axis=1))     # centre beyond a plane: out
    if len(ask):   # the box's farthest point along each hull normal: centre + sum_i half_i |n . axis_i|
        k = len(ask)
        along = np.abs(normals @ R[ask].transpose(1, 0, 2).reshape(3, 3 * k)).reshape(len(normals), k, 3)
        reach = (along * half[ask][None]).sum(axis=2).T                                  # (k, H)
        ask = ask[~np.any(centre[ask] @ normals.T + reach - offsets > tol, axis=1)]
    if len(ask):
        out[ask] = obj.contains(centre[ask])
    return out


def boxes_collide(obj: ObjectMesh, boxes: F, poses: F,
                  outside: NDArray[np.bool_] | None = None) -> NDArray[np.bool_] | None:
    """Whether any box of ``boxes`` (P, B, 2, 3: ``[lo, hi]`` corners in the gripper frame of each pose
    ``poses`` (P, 4, 4)) meets the object (closed sets: touching counts), per pose (P,).

    ``outside`` (P, B) marks boxes known to hold a point outside the object: they cannot lie wholly
    inside it, so only their triangle tests run.  Returns None, having decided nothing, when the boxes
    are spread out: the poses times the faces near each part's boxes (summed over the parts) exceed
    :data:`SPREAD_PAIRS`.
    """
    P, B = boxes.shape[:2]
    if P == 0:
        return np.zeros(0, dtype=bool)
    centre, half, lo, hi, pose_of = _frames(boxes, poses)
    hit = _surface_hits(obj, centre, half, lo, hi, pose_of, poses, B)
    if hit is None:
        return None
    ask = ~hit
    if outside is not None:
        ask &= ~outside.reshape(-1)
    rows = np.flatnonzero(ask)
    hit[rows] = _inside(obj, centre[rows], half[rows], poses[pose_of[rows], :3, :3])
    out: NDArray[np.bool_] = np.any(hit.reshape(P, B), axis=1)
    return out
