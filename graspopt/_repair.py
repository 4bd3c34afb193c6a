"""Mesh repair for :class:`~graspopt.ObjectMesh`: closed, consistently wound, outward, one body.

Real scans arrive open (a missing face, the unscanned bottom), with flipped faces, UV seams that
split vertices, duplicate and degenerate triangles and loose debris.  :func:`repair` turns such a
mesh into one watertight body with outward normals, or raises :class:`~graspopt.mesh.MeshError`
naming what could not be fixed, and returns what it changed as short notes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import GraspInputError


class MeshError(GraspInputError):
    """A mesh file is missing, unreadable, empty or unusable."""


def _boundary_loops(faces: NDArray[np.int64]) -> list[list[int]] | None:
    """Closed vertex loops along the open edges of a consistently wound mesh.

    Each loop lists the vertices in the order that a face filling the hole must use, i.e. along
    the reversed boundary edges.  ``None`` when the open edges do not form simple loops (a vertex
    on two holes, a non-manifold edge).
    """
    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    n = int(faces.max()) + 1
    code = e[:, 0] * n + e[:, 1]
    rev = e[:, 1] * n + e[:, 0]
    uniq, counts = np.unique(code, return_counts=True)
    if (counts > 1).any():
        return None                 # an edge used twice in one direction: not a consistent 2-manifold
    open_ = ~np.isin(code, rev)
    if not open_.any():
        return []
    b = e[open_]                    # boundary edge a -> b; the hole's faces need b -> a
    nxt: dict[int, int] = {}
    for a, c in zip(b[:, 1].tolist(), b[:, 0].tolist()):
        if a in nxt:
            return None
        nxt[a] = c
    loops, seen = [], set()
    for start in nxt:   # one pass over the (few) boundary vertices, not over the mesh
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt.get(v, -1)
            if v < 0:
                return None
        if v != start:
            return None
        loops.append(loop)
    return loops


def fill_holes(vertices: NDArray[np.float64], faces: NDArray[np.int64]
               ) -> tuple[NDArray[np.float64], NDArray[np.int64], list[int]] | None:
    """Close every boundary loop with a fan around its centroid (a triangle for three edges).

    Returns ``(vertices, faces, loop sizes)``, or ``None`` when the open edges are not simple loops.
    """
    loops = _boundary_loops(faces)
    if loops is None:
        return None
    if not loops:
        return vertices, faces, []
    new_v, new_f = [vertices], [faces]
    nv = len(vertices)
    for loop in loops:
        idx = np.asarray(loop, dtype=np.int64)
        if len(idx) == 3:
            new_f.append(idx[None, :])
            continue
        centre = vertices[idx].mean(axis=0)
        new_v.append(centre[None, :])
        new_f.append(np.stack([idx, np.roll(idx, -1), np.full(len(idx), nv)], axis=1))
        nv += 1
    return np.vstack(new_v), np.vstack(new_f), [len(loop) for loop in loops]


def _checked_copy(mesh: Any) -> Any:
    """Returns a copy of ``mesh`` after checking that it has faces and finite vertices."""
    m = mesh.copy()
    if len(m.faces) == 0 or len(m.vertices) == 0:
        raise MeshError("mesh: it has no faces")
    if not np.isfinite(m.vertices).all():
        raise MeshError("mesh: vertices contain NaN or inf")
    return m


def _merge_and_clean(m: Any) -> list[str]:
    """Merges split vertices and drops degenerate and duplicate faces of ``m`` in place; returns the notes."""
    notes: list[str] = []
    nv = len(m.vertices)
    m.merge_vertices(merge_tex=True, merge_norm=True)
    if len(m.vertices) < nv:
        notes.append(f"merged {nv - len(m.vertices)} duplicate vertices (UV seams)")
    nf = len(m.faces)
    m.update_faces(m.nondegenerate_faces())
    m.update_faces(m.unique_faces())
    m.remove_unreferenced_vertices()
    if len(m.faces) == 0:
        raise MeshError("mesh: every face is degenerate")
    if len(m.faces) < nf:
        notes.append(f"dropped {nf - len(m.faces)} degenerate or duplicate faces")
    return notes


def _largest_part(m: Any) -> tuple[Any, str | None]:
    """Returns the connected part of ``m`` with the largest area and a note when other parts were dropped."""
    parts = m.split(only_watertight=False)
    if len(parts) <= 1:
        return m, None
    areas = np.array([p.area for p in parts])
    best = int(np.argmax(areas))
    msg = (f"kept the largest of {len(parts)} separate parts ({100 * areas[best] / areas.sum():.1f}% of "
           f"the surface area, {len(parts[best].faces)} of {len(m.faces)} faces)")
    return parts[best], msg


def _wind_consistently(m: Any) -> int:
    """Makes the winding of ``m`` consistent in place; returns how many faces it flipped."""
    import trimesh

    before = m.faces.copy()
    trimesh.repair.fix_winding(m)
    flipped = int((m.faces != before).any(axis=1).sum())
    if not m.is_winding_consistent:
        raise MeshError("mesh: its faces cannot be wound consistently (a non-orientable or non-manifold surface)")
    return flipped


def _close_holes(m: Any) -> tuple[Any, str | None]:
    """Returns ``m`` closed (its holes filled) and a note when holes were filled."""
    import trimesh

    if m.is_watertight:
        return m, None
    filled = fill_holes(np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64))
    if filled is None:
        raise MeshError("mesh: it is open and its holes are not simple loops (non-manifold edges); "
                        "graspopt needs a closed surface")
    v, f, sizes = filled
    m = trimesh.Trimesh(vertices=v, faces=f, process=False)
    if not m.is_watertight:
        raise MeshError("mesh: still open after filling its holes; graspopt needs a closed surface")
    msg = (f"closed {len(sizes)} hole{'s' if len(sizes) > 1 else ''} "
           f"({', '.join(str(s) for s in sizes[:5])}{', ...' if len(sizes) > 5 else ''} boundary edges)")
    return m, msg


def _orient_outward(m: Any, flipped: int) -> tuple[float, int]:
    """Inverts ``m`` in place when it is wound inward; returns its volume and the faces flipped in all."""
    with np.errstate(divide="ignore", invalid="ignore"):
        volume = float(m.volume)
    if volume < 0:
        m.invert()
        volume = -volume
        flipped = len(m.faces) - flipped
    return volume, flipped


def repair(mesh: Any) -> tuple[Any, list[str], list[str]]:
    """Repair a copy of ``mesh`` (a ``trimesh.Trimesh`` in metres).

    Steps, each recorded: merge vertices split by UV seams or normals; drop degenerate and duplicate
    triangles; keep the largest connected part (by area); make the winding consistent; close holes;
    orient the surface outward.

    Returns
    -------
    mesh : trimesh.Trimesh
        Watertight, one body, outward normals, positive volume.
    notes : list of str
        Every change made.
    warn : list of str
        The subset a user should be warned about (dropped parts, filled holes, flipped faces).

    Raises
    ------
    MeshError
        No faces, non-finite vertices, or a surface that cannot be closed.
    """
    import trimesh

    m = _checked_copy(mesh)
    notes = _merge_and_clean(m)
    warn: list[str] = []
    m, msg = _largest_part(m)
    if msg:
        notes.append(msg)
        warn.append(msg)
    flipped = _wind_consistently(m)
    m, msg = _close_holes(m)
    if msg:
        notes.append(msg)
        warn.append(msg)
    volume, flipped = _orient_outward(m, flipped)
    if flipped:
        msg = f"flipped {flipped} of {len(m.faces)} faces to point outward"
        notes.append(msg)
        if flipped < len(m.faces):    # a whole mesh wound inward is common and harmless
            warn.append(msg)
    if not (np.isfinite(volume) and volume > 0):
        raise MeshError("mesh: encloses no volume")
    # a fresh mesh from the final arrays: trimesh can keep face normals cached from before invert()
    m = trimesh.Trimesh(vertices=np.array(m.vertices, dtype=float), faces=np.array(m.faces), process=False)
    return m, notes, warn
