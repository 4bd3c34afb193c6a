"""Geometry for the pictures: display meshes, silhouettes, friction cones, boxes, shading, projection.

Pure numpy (trimesh for subdividing coarse meshes); nothing here imports
matplotlib.  Everything is vectorised over triangles, edges and contacts.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._cone_drawing import cone_height, cone_rim

if TYPE_CHECKING:
    import trimesh

F = NDArray[np.float64]   # float arrays (coordinates, colours)
I = NDArray[np.int64]     # index arrays (faces, edges)

MESH_COLOR = (0.72, 0.72, 0.72)
MAX_FACES = 4000          # the mesh is decimated to at most this many faces
MIN_FACES = 800           # coarse meshes (primitive boxes) are subdivided for shading and depth sorting
CONE_SEGMENTS = 28        # triangles per drawn cone


def unit(v: F) -> F:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def cluster_vertices(v: F, f: I, cell: float) -> tuple[F, I]:
    """Vertex-clustering decimation: snap vertices to a grid of ``cell`` and merge them.

    Faces that collapse, repeat another face, flip over (their normal turns
    against the original face's) or fold over a neighbour (share a directed
    edge with a larger face) are dropped, and the small holes this leaves are
    closed.  Double-covered patches would show dark on a translucent surface.
    All steps are vectorised over the faces.
    """
    key = np.floor((v - v.min(axis=0)) / cell).astype(np.int64)
    _, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    count = np.bincount(inv).astype(float)
    nv = np.stack([np.bincount(inv, weights=v[:, k]) for k in range(3)], axis=1) / count[:, None]
    nf = inv[f]
    keep = (nf[:, 0] != nf[:, 1]) & (nf[:, 1] != nf[:, 2]) & (nf[:, 0] != nf[:, 2])
    old_n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    new_n = np.cross(nv[nf[:, 1]] - nv[nf[:, 0]], nv[nf[:, 2]] - nv[nf[:, 0]])
    keep &= (old_n * new_n).sum(axis=1) > 0
    nf = nf[keep]
    if len(nf):
        _, first = np.unique(np.sort(nf, axis=1), axis=0, return_index=True)
        nf = nf[np.sort(first)]
        # Merging can also fold triangles over their neighbours: two faces then use the same
        # directed edge (a manifold, consistently oriented surface uses each once).  Of each
        # such group keep the largest face; the others double-cover it (dark patches when translucent).
        for _ in range(3):
            directed = nf[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
            _, inv_e, cnt = np.unique(directed, axis=0, return_inverse=True, return_counts=True)
            inv_e = inv_e.ravel()
            if cnt.max() <= 1:
                break
            area = np.linalg.norm(np.cross(nv[nf[:, 1]] - nv[nf[:, 0]], nv[nf[:, 2]] - nv[nf[:, 0]]), axis=1)
            face_of = np.repeat(np.arange(len(nf)), 3)
            best = np.full(len(cnt), -1.0)
            np.maximum.at(best, inv_e, area[face_of])
            loser = (cnt[inv_e] > 1) & (area[face_of] < best[inv_e])
            tie = (cnt[inv_e] > 1) & ~loser
            # among equal-area duplicates keep the first occurrence only
            first = np.full(len(cnt), len(face_of))
            np.minimum.at(first, inv_e[tie], np.flatnonzero(tie))
            loser |= tie & (np.arange(len(face_of)) != first[inv_e])
            drop = np.zeros(len(nf), dtype=bool)
            drop[face_of[loser]] = True
            nf = nf[~drop]
        nf = fill_triangle_holes(nf)
    return nv, nf


def fill_triangle_holes(f: I) -> I:
    """Close the three-edge holes of an oriented triangle mesh (left by :func:`cluster_vertices`)."""
    directed = f[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
    n = int(f.max()) + 1
    code = directed[:, 0] * n + directed[:, 1]
    rev = directed[:, 1] * n + directed[:, 0]
    border = directed[~np.isin(rev, code)]                         # edges whose twin face is missing
    if len(border) < 3:
        return f
    order = np.argsort(border[:, 0], kind="stable")
    starts = border[order, 0]
    uniq, cnt = np.unique(starts, return_counts=True)
    simple = np.isin(border[:, 1], uniq[cnt == 1])                 # exactly one border edge leaves b

    def follow(v: I) -> I:
        i = np.clip(np.searchsorted(starts, v), 0, len(starts) - 1)
        ok = starts[i] == v
        return np.where(ok, border[order[i], 1], -1)

    b = border[:, 1]
    c = np.where(simple, follow(b), -1)
    closes = (c >= 0) & (follow(np.where(c >= 0, c, b)) == border[:, 0]) & (c != border[:, 0])
    tri = np.stack([border[closes, 0], c[closes], border[closes, 1]], axis=1)  # reversed orientation
    if not len(tri):
        return f
    _, first = np.unique(np.sort(tri, axis=1), axis=0, return_index=True)
    return np.concatenate([f, tri[np.sort(first)]])


def display_triangles(mesh: trimesh.Trimesh, max_faces: int = MAX_FACES, min_faces: int = MIN_FACES) -> F:
    """Triangles (k, 3, 3) in metres for drawing: :func:`display_mesh` as a triangle soup."""
    v, f = display_mesh(mesh, max_faces, min_faces)
    return v[f]


def display_mesh(mesh: trimesh.Trimesh, max_faces: int = MAX_FACES,
                 min_faces: int = MIN_FACES) -> tuple[F, I]:
    """Vertices (metres) and faces for drawing: a decimated (or, if coarse, subdivided) copy of the mesh.

    Dense meshes are decimated by vertex clustering on a grid whose cell is
    grown until at most ``max_faces`` faces remain; this keeps a closed
    surface (dropping a uniform sample of faces instead leaves holes all
    over a translucent surface).  Meshes with fewer than ``min_faces`` faces
    are subdivided so that shading and per-face depth sorting work.
    """
    v = np.asarray(mesh.vertices, dtype=float)
    f = np.asarray(mesh.faces, dtype=np.int64)
    if len(f) > max_faces:
        area = float(np.asarray(mesh.area))
        cell = np.sqrt(2.0 * area / max_faces)
        best = None
        for _ in range(12):  # a few vectorised passes over the mesh, growing the cell by 15 %
            nv, nf = cluster_vertices(v, f, cell)
            if 0 < len(nf) <= max_faces:
                best = (nv, nf)
                break
            cell *= 1.15
        if best is None:  # pathological mesh: fall back to a uniform sample of the faces
            rng = np.random.default_rng(0)
            return v, f[np.sort(rng.choice(len(f), max_faces, replace=False))]
        v, f = best
    elif len(f) < min_faces:
        import trimesh

        for _ in range(6):
            if len(f) >= min_faces:
                break
            v, f = trimesh.remesh.subdivide(v, f)
    return v, f


def feature_edges(mesh: trimesh.Trimesh, angle_deg: float = 40.0) -> F:
    """Segments (k, 2, 3) along the creases of a piecewise-flat mesh (dihedral angle above ``angle_deg``).

    Scanned meshes have no clean creases, only noise: when moderately bent
    edges (15 deg to ``angle_deg``) outnumber a quarter of the sharp ones,
    none are returned.
    """
    angles = np.degrees(np.asarray(mesh.face_adjacency_angles))
    sharp = angles > angle_deg
    if not sharp.any() or np.count_nonzero((angles > 15.0) & ~sharp) > 0.25 * np.count_nonzero(sharp):
        return np.zeros((0, 2, 3))
    edges = np.asarray(mesh.face_adjacency_edges)[sharp]
    seg: F = np.asarray(mesh.vertices, dtype=float)[edges]
    return seg


def triangle_normals(tri: F) -> F:
    return unit(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))


def view_direction(elev: float, azim: float) -> F:
    """Unit vector from the scene towards the camera for matplotlib's (elev, azim)."""
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def shade(rgb: F, normals: F, light: F, ambient: float = 0.5) -> F:
    """Lambert shading, two-sided (the surfaces are translucent, both sides are seen)."""
    lam = np.abs(normals @ light)
    return np.clip(rgb * (ambient + (1.0 - ambient) * lam)[:, None], 0.0, 1.0)


def cone_geometry(points: F, frames: F, mu: F, mu2: F, length: float,
                  segments: int = CONE_SEGMENTS) -> tuple[F, F, F]:
    """Friction cones (apex at each contact, opening along ``-normal``), vectorised over contacts.

    ``frames`` are the contact frames ``[-n, t1, t2]`` (columns, (m, 3, 3));
    the rims are the friction ellipses of semi-axes ``mu`` along ``t1`` and
    ``mu2`` along ``t2`` per unit normal force (circles when ``mu2 = mu``), see
    :func:`graspopt._cone_drawing.cone_rim`.  Returns triangles
    (m, segments, 3, 3), rim polylines (m, segments + 1, 3) and axis end
    points (m, 3).  The height is ``length`` (``length / max(mu, mu2)`` when
    that exceeds 1, so wide cones keep a bounded radius).
    """
    rim, base = cone_rim(points, frames, mu, mu2, cone_height(length, mu, mu2), segments, closed=True)
    apex = np.broadcast_to(points[:, None, :], rim[:, :-1].shape)
    tris = np.stack([apex, rim[:, :-1], rim[:, 1:]], axis=2)                       # (m, s, 3, 3)
    return tris, rim, base


def box_geometry(lo: F, hi: F, pose: F) -> tuple[F, F]:
    """Triangles (12, 3, 3) and edges (12, 2, 3) of the box ``[lo, hi]`` (gripper frame) moved by ``pose``."""
    bits = (np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1                 # corner i: bit k -> axis k
    corners = np.where(bits == 1, hi, lo) @ pose[:3, :3].T + pose[:3, 3]
    quads = np.array([[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]])
    tris = corners[np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])]
    edges = np.array([[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7],
                      [0, 4], [1, 5], [2, 6], [3, 7]])
    return tris, corners[edges]


class Layer:
    """Translucent triangles of one drawing layer, with base colours and opacities per triangle."""

    def __init__(self) -> None:
        self._tri: list[F] = []
        self._rgb: list[F] = []
        self._alpha: list[F] = []

    def add(self, tri: F, rgb: Any, alpha: float) -> None:
        self._tri.append(np.asarray(tri, dtype=float).reshape(-1, 3, 3))
        self._rgb.append(np.broadcast_to(np.asarray(rgb, dtype=float), (len(self._tri[-1]), 3)))
        self._alpha.append(np.full(len(self._tri[-1]), float(alpha)))

    def __len__(self) -> int:
        return sum(len(t) for t in self._tri)

    def triangles(self) -> F:
        return np.concatenate(self._tri) if self._tri else np.zeros((0, 3, 3))

    def points(self) -> F:
        return self.triangles().reshape(-1, 3)

    def colors(self, light: F) -> F:
        """RGBA per triangle, Lambert-shaded for a light from direction ``light``."""
        tri = self.triangles()
        rgb = shade(np.concatenate(self._rgb), triangle_normals(tri), light)
        return np.concatenate([rgb, np.concatenate(self._alpha)[:, None]], axis=1)


# =========================================================================== views and projection
_EZ = np.array([0.0, 0.0, 1.0])
PREFERRED_ELEVATION = np.radians(20.0)   # cameras look slightly down on the world z = up


def outline_edges(v: F, f: I, frame: F, eps: float) -> F:
    """Segments (k, 2, 3) of the outer outline of the mesh ``(v, f)`` seen by the camera ``frame``.

    Silhouette edges (one adjacent face towards the camera, the other away)
    are kept when a probe ``eps`` beside the edge's midpoint, in the image,
    lies outside every projected triangle: noisy scans also have short
    silhouette folds inside the outline, which would read as scratches.
    Vectorised over the faces, in chunks of probes.
    """
    import trimesh

    m = trimesh.Trimesh(v, f, process=False, validate=False)
    adj = np.asarray(m.face_adjacency)
    if not len(adj):
        return np.zeros((0, 2, 3))
    front = np.asarray(m.face_normals) @ frame[2] > 0
    on = front[adj[:, 0]] != front[adj[:, 1]]
    seg: F = v[np.asarray(m.face_adjacency_edges)[on]]                          # (k, 2, 3)
    if not len(seg):
        return seg
    s2 = seg @ frame[:2].T                                                      # (k, 2, 2)
    t = s2[:, 1] - s2[:, 0]
    side = unit(np.stack([-t[:, 1], t[:, 0]], axis=1)) * eps
    mid = s2.mean(axis=1)
    probes = np.concatenate([mid + side, mid - side])
    tri = v[f] @ frame[:2].T                                                    # (F, 3, 2)
    inside = points_in_triangles(probes, tri)
    k = len(seg)
    return seg[~inside[:k] | ~inside[k:]]


def points_in_triangles(p: F, tri: F, chunk_elements: int = 2_000_000) -> NDArray[np.bool_]:
    """Whether each 2-D point (n, 2) lies in at least one of the 2-D triangles (F, 3, 2)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    out = np.zeros(len(p), dtype=bool)
    step = max(1, chunk_elements // max(len(tri), 1))

    def cross(o: F, e: F, q: F) -> F:   # z of (e - o) x (q - o), broadcast (c, F)
        return (e[None, :, 0] - o[None, :, 0]) * (q[:, None, 1] - o[None, :, 1]) - \
               (e[None, :, 1] - o[None, :, 1]) * (q[:, None, 0] - o[None, :, 0])

    for i in range(0, len(p), step):  # bounded memory; each chunk is one vectorised test against all faces
        q = p[i:i + step]
        s0, s1, s2 = cross(a, b, q), cross(b, c, q), cross(c, a, q)
        pos = (s0 >= 0) & (s1 >= 0) & (s2 >= 0)
        neg = (s0 <= 0) & (s1 <= 0) & (s2 <= 0)
        out[i:i + step] = (pos | neg).any(axis=1)
    return out


def camera_frame(direction: F, up_hint: F | None = None) -> F:
    """Rows ``(right, up, towards the camera)`` of an orthographic camera looking from ``direction``.

    ``up`` is the world z axis projected onto the image plane, or
    ``up_hint`` (then world y, world x) when z is nearly along the view.
    """
    d = unit(np.asarray(direction, dtype=float))
    for cand in (_EZ, up_hint, np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])):
        if cand is None:
            continue
        up = cand - (cand @ d) * d
        if np.linalg.norm(up) > 0.35:
            break
    up = unit(up)
    return np.stack([np.cross(up, d), up, d])


def _best_elevation(dirs: F, penalty: F, weight: float = 1.0) -> F:
    """The row of ``dirs`` minimising ``weight * |elevation - 20 deg| + penalty`` (radians)."""
    elev = np.arcsin(np.clip(dirs @ _EZ, -1.0, 1.0))
    best: F = dirs[int(np.argmin(weight * np.abs(elev - PREFERRED_ELEVATION) + penalty))]
    return best


def jaw_view(pose: F) -> F:
    """Camera direction for a parallel-jaw grasp: across the jaws, 20-55 deg off their plane.

    The gripper's closing axis (x) and approach (z) then both lie nearly in
    the image plane: the two jaws show side by side with the contacts
    between them and the palm behind, the friction cones in profile.  The
    direction is perpendicular to the approach, tilted by at most 25 deg
    towards or away from it; among these, small angles and a look about
    20 deg down on the world (z up) are preferred, the angles first.
    """
    x, y, z = pose[:3, 0], pose[:3, 1], pose[:3, 2]
    phi = np.radians(np.arange(20.0, 46.0, 5.0))                               # off the jaw plane
    theta = np.radians(np.array([0.0, 10.0, -10.0, 20.0, -20.0, 25.0, -25.0]))   # towards the approach
    sx: F
    sy: F
    sx, sy = np.meshgrid([1.0, -1.0], [1.0, -1.0])
    sx, sy = sx.ravel(), sy.ravel()
    inplane = (sy[:, None, None] * np.cos(phi)[None, :, None] * y
               + sx[:, None, None] * np.sin(phi)[None, :, None] * x)                 # (4, P, 3)
    dirs = (np.cos(theta)[:, None, None, None] * inplane[None]
            + np.sin(theta)[:, None, None, None] * z)                                 # (T, 4, P, 3)
    penalty = (0.5 * (phi - phi[0])[None, None, :] + 0.2 * np.abs(theta)[:, None, None]) * np.ones((1, 4, 1))
    return _best_elevation(dirs.reshape(-1, 3), penalty.reshape(-1), weight=0.3)


def contacts_view(points: F, normals: F) -> F:
    """Camera direction for contacts without a gripper: at most 40 deg off the contacts' best-fit plane normal.

    Three or more contacts then spread out in the image and their friction
    cones show in profile; two contacts are seen from a direction
    perpendicular to the line through them; one contact from the side of
    its normal.  Among the candidates the one nearest a 20 deg downward look
    is chosen (small tilts preferred).
    """
    m = len(points)
    if m >= 3:
        _, sv, vt = np.linalg.svd(points - points.mean(axis=0))
        axis = vt[2] if sv[1] > 1e-9 * max(sv[0], 1e-300) else None
        if axis is None:                                  # collinear: look perpendicular to the line
            line = vt[0]
    else:
        axis = None
        line = points[1] - points[0] if m == 2 else normals[0]
    if axis is not None:
        u = unit(np.cross(axis, np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])))
        v = np.cross(axis, u)
        tilt = np.radians(np.arange(0.0, 41.0, 5.0))
        az = np.radians(np.arange(0.0, 360.0, 15.0))
        side = np.cos(az)[:, None] * u + np.sin(az)[:, None] * v                          # (A, 3)
        dirs = np.concatenate([np.cos(tilt)[:, None, None] * s * axis + np.sin(tilt)[:, None, None] * side
                               for s in (1.0, -1.0)])                                     # (2T, A, 3)
        penalty = np.tile(0.3 * tilt, 2)[:, None] * np.ones(len(az))
        return _best_elevation(dirs.reshape(-1, 3), penalty.reshape(-1))
    line = unit(line)
    u = unit(np.cross(line, np.array([1.0, 0.0, 0.0]) if abs(line[0]) < 0.9 else np.array([0.0, 1.0, 0.0])))
    v = np.cross(line, u)
    az = np.radians(np.arange(0.0, 360.0, 5.0))
    dirs = np.cos(az)[:, None] * u + np.sin(az)[:, None] * v
    if m == 1:   # see the normal and the cone from the side, a little from outside the surface
        dirs = unit(dirs + 0.3 * line)
    return _best_elevation(dirs, np.zeros(len(dirs)))
