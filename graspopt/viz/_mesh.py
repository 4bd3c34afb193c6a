"""Pictures of grasps: synthesised grasps on a mesh, and typed-in grasps with their forces.

Two functions, both writing an image file (PNG by default) and returning its path:

* :func:`plot_grasps` -- an object mesh with the best grasps of a synthesis
  run: contact points, friction cones, and for parallel-jaw grasps the jaws
  and the palm of the gripper, seen from two directions.
* :func:`plot_grasp_analysis` -- a typed-in :class:`~graspopt.Grasp` (no
  mesh): contacts, normals, friction cones, and optionally the witness
  forces and the separating wrench returned by an analysis.  Planar grasps
  get a 2-D plot, spatial ones a 3-D plot.

Conventions are those of :mod:`graspopt.grasp`: outward normals, fingers
push, so a friction cone has its apex at the contact and opens *into* the
object along ``-normal`` with half-angle ``atan(mu)``.  Lengths are drawn in
millimetres (:func:`plot_grasps`) or in millimetres or metres, whichever
reads better (:func:`plot_grasp_analysis`).

matplotlib is imported inside the functions, with the non-interactive Agg
backend, so importing :mod:`graspopt` never touches matplotlib.  All
geometry is vectorised; Python loops run only over the few grasps and
contacts drawn.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from numbers import Integral, Real
from typing import Any, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import GraspInputError
from .grasp import Grasp, tangent_basis

__all__ = ["plot_grasps", "plot_grasp_analysis"]

#: Colour-blind-safe grasp colours (Okabe & Ito), in rank order.
GRASP_COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")
MESH_COLOR = (0.72, 0.72, 0.72)
MAX_FACES = 4000          # the mesh is decimated to at most this many faces
MIN_FACES = 800           # coarse meshes (primitive boxes) are subdivided for shading and depth sorting
CONE_FRACTION = 0.06      # friction-cone height as a fraction of the object size
CONE_SEGMENTS = 28        # triangles per drawn cone
_MM = 1000.0              # metres -> millimetres


# =========================================================================== validation
def _check_path(path: Any) -> str:
    """The output path as a string; its directory must exist and its suffix be a format matplotlib writes."""
    if not isinstance(path, (str, os.PathLike)):
        raise GraspInputError(f"path: expected a file path (str or PathLike), got {type(path).__name__}")
    p = os.fspath(path)
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    if not p or p.endswith(("/", os.sep)):
        raise GraspInputError(f"path: expected a file name, got {p!r}")
    folder = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(folder):
        raise GraspInputError(f"path: directory {folder!r} does not exist (create it first)")
    ext = os.path.splitext(p)[1].lower().lstrip(".")
    from matplotlib.backend_bases import FigureCanvasBase

    supported = sorted(FigureCanvasBase.get_supported_filetypes())
    if ext not in supported:
        shown = f"'.{ext}'" if ext else "none"
        raise GraspInputError(f"path: file type {shown} is not an image format matplotlib writes; "
                              f"use .png (or one of {', '.join('.' + s for s in supported)})")
    return p


def _check_int(value: Any, name: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or value < lo:
        raise GraspInputError(f"{name}: must be an integer >= {lo}, got {value!r}")
    return int(value)


def _check_positive(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not (np.isfinite(value) and value > 0):
        raise GraspInputError(f"{name}: must be a positive finite number, got {value!r}")
    return float(value)


def _check_mu(mu: Any) -> Optional[float]:
    if mu is None:
        return None
    if isinstance(mu, bool) or not isinstance(mu, Real) or not (np.isfinite(mu) and mu >= 0):
        raise GraspInputError(f"mu: must be None or a finite number >= 0, got {mu!r}")
    return float(mu)


def _check_view(view: Any, name: str) -> tuple[float, float]:
    try:
        arr = np.asarray(view, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (2,) or not np.isfinite(arr).all():
        raise GraspInputError(f"{name}: expected an (elevation, azimuth) pair of finite numbers in degrees, "
                              f"got {view!r}")
    return float(arr[0]), float(arr[1])


def _check_views(views: Any) -> list[tuple[float, float]]:
    if isinstance(views, (str, bytes)) or not isinstance(views, Sequence) or len(views) == 0:
        raise GraspInputError(f"views: expected a non-empty sequence of (elevation, azimuth) pairs, got {views!r}")
    if len(views) > 4:
        raise GraspInputError(f"views: at most 4 views fit side by side, got {len(views)}")
    return [_check_view(v, f"views[{i}]") for i, v in enumerate(views)]


def _check_title(title: Any) -> Optional[str]:
    if title is not None and not isinstance(title, str):
        raise GraspInputError(f"title: expected a string or None, got {type(title).__name__}")
    return title


# =========================================================================== geometry helpers
def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _cluster_vertices(v: NDArray, f: NDArray, cell: float) -> tuple[NDArray, NDArray]:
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
        nf = _fill_triangle_holes(nf)
    return nv, nf


def _fill_triangle_holes(f: NDArray) -> NDArray:
    """Close the three-edge holes of an oriented triangle mesh (left by :func:`_cluster_vertices`)."""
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

    def follow(v):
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


def _display_triangles(mesh, max_faces: int = MAX_FACES, min_faces: int = MIN_FACES) -> NDArray[np.float64]:
    """Triangles (k, 3, 3) in metres for drawing: a decimated (or, if coarse, subdivided) copy of the mesh.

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
            nv, nf = _cluster_vertices(v, f, cell)
            if 0 < len(nf) <= max_faces:
                best = (nv, nf)
                break
            cell *= 1.15
        if best is None:  # pathological mesh: fall back to a uniform sample of the faces
            rng = np.random.default_rng(0)
            return v[f[np.sort(rng.choice(len(f), max_faces, replace=False))]]
        v, f = best
    elif len(f) < min_faces:
        import trimesh

        for _ in range(6):
            if len(f) >= min_faces:
                break
            v, f = trimesh.remesh.subdivide(v, f)
    return v[f]


def _feature_edges(mesh, angle_deg: float = 40.0) -> NDArray[np.float64]:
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
    return np.asarray(mesh.vertices, dtype=float)[edges]


def _triangle_normals(tri: NDArray[np.float64]) -> NDArray[np.float64]:
    return _unit(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))


def _view_direction(elev: float, azim: float) -> NDArray[np.float64]:
    """Unit vector from the scene towards the camera for matplotlib's (elev, azim)."""
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _shade(rgb: NDArray, normals: NDArray, light: NDArray, ambient: float = 0.5) -> NDArray[np.float64]:
    """Lambert shading, two-sided (the surfaces are translucent, both sides are seen)."""
    lam = np.abs(normals @ light)
    return np.clip(rgb * (ambient + (1.0 - ambient) * lam)[:, None], 0.0, 1.0)


def _cone_geometry(points: NDArray, normals: NDArray, mu: NDArray, length: float,
                   segments: int = CONE_SEGMENTS) -> tuple[NDArray, NDArray, NDArray]:
    """Friction cones (apex at each contact, opening along ``-normal``), vectorised over contacts.

    Returns triangles (m, segments, 3, 3), rim polylines (m, segments + 1, 3)
    and axis end points (m, 3).  The height is ``length`` (``length / mu`` when
    ``mu > 1``, so wide cones keep a bounded radius).
    """
    t1, t2 = tangent_basis(normals)
    height = length * np.minimum(1.0, 1.0 / np.maximum(mu, 1e-12))
    radius = height * mu
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    base = points - height[:, None] * normals                                       # (m, 3)
    ring = (np.cos(phi)[None, :, None] * t1[:, None, :] + np.sin(phi)[None, :, None] * t2[:, None, :])
    rim = base[:, None, :] + radius[:, None, None] * ring                           # (m, s+1, 3)
    apex = np.broadcast_to(points[:, None, :], rim[:, :-1].shape)
    tris = np.stack([apex, rim[:, :-1], rim[:, 1:]], axis=2)                       # (m, s, 3, 3)
    return tris, rim, base


def _box_geometry(lo: NDArray, hi: NDArray, pose: NDArray) -> tuple[NDArray, NDArray]:
    """Triangles (12, 3, 3) and edges (12, 2, 3) of the box ``[lo, hi]`` (gripper frame) moved by ``pose``."""
    bits = (np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1                 # corner i: bit k -> axis k
    corners = np.where(bits == 1, hi, lo) @ pose[:3, :3].T + pose[:3, 3]
    quads = np.array([[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]])
    tris = corners[np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])]
    edges = np.array([[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7],
                      [0, 4], [1, 5], [2, 6], [3, 7]])
    return tris, corners[edges]


def _colors(n: int) -> list:
    if n <= len(GRASP_COLORS):
        return list(GRASP_COLORS[:n])
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    return list(GRASP_COLORS) + [cmap(i % 20) for i in range(n - len(GRASP_COLORS))]


def _fmt(x: Any) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not np.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    if abs(v) < 1e-9:  # solver round-off around an exact zero (e.g. mu* of a perfect antipodal pair)
        return "0"
    return f"{v:.3g}"


# =========================================================================== inputs of plot_grasps
class _Item:
    """What plot_grasps needs of one grasp."""

    def __init__(self, points, normals, mu, scores, pose=None, width=None):
        self.points = np.asarray(points, dtype=float).reshape(-1, 3)
        self.normals = _unit(np.asarray(normals, dtype=float).reshape(-1, 3))
        self.mu = np.asarray(mu, dtype=float).reshape(-1)
        self.scores = dict(scores or {})
        self.pose = None if pose is None else np.asarray(pose, dtype=float)
        self.width = None if width is None else float(width)


def _items(result_or_grasps: Any) -> tuple[list[_Item], Optional[dict], str]:
    """Grasps to draw (best first), gripper parameters recorded by a synthesis run, and the run's reason."""
    from .synthesis.results import SynthesisResult, SynthesizedGrasp

    gripper_params, reason = None, ""
    if isinstance(result_or_grasps, SynthesisResult):
        params = result_or_grasps.parameters or {}
        gripper_params = params.get("gripper") if isinstance(params.get("gripper"), dict) else None
        reason = result_or_grasps.reason or ""
        seq = list(result_or_grasps.grasps)
    elif isinstance(result_or_grasps, (SynthesizedGrasp, Grasp)):
        seq = [result_or_grasps]
    elif isinstance(result_or_grasps, Sequence) and not isinstance(result_or_grasps, (str, bytes)):
        seq = list(result_or_grasps)
    else:
        raise GraspInputError("result_or_grasps: expected a SynthesisResult, a SynthesizedGrasp, a Grasp or a "
                              f"sequence of them, got {type(result_or_grasps).__name__}")
    items = []
    for i, g in enumerate(seq):
        if isinstance(g, SynthesizedGrasp):
            if g.points.shape[-1] != 3:
                raise GraspInputError(f"result_or_grasps[{i}]: plot_grasps draws spatial grasps only")
            items.append(_Item(g.points, g.normals, g.grasp.mu, g.scores, g.pose, g.width))
        elif isinstance(g, Grasp):
            if g.dim != 3:
                raise GraspInputError(f"result_or_grasps[{i}]: planar grasp given; use plot_grasp_analysis")
            items.append(_Item(g.points, g.normals, g.mu, {}))
        else:
            raise GraspInputError(f"result_or_grasps[{i}]: expected a SynthesizedGrasp or a Grasp, "
                                  f"got {type(g).__name__}")
    return items, gripper_params, reason


def _legend_label(rank: int, item: _Item) -> str:
    parts = [f"#{rank}"]
    s = item.scores
    if "margin" in s:
        parts.append(f"margin {_fmt(s['margin'])}")
    if "mu_star" in s:
        parts.append(rf"$\mu^*$ {_fmt(s['mu_star'])}")
    if item.width is not None:
        parts.append(f"width {item.width * _MM:.0f} mm")
    elif len(parts) == 1:
        m = len(item.points)
        parts.append(f"{m} contact" + ("s" if m != 1 else ""))
    return "  ".join(parts)


def _mu_caption(mus: NDArray) -> str:
    if mus.size == 0:
        return ""
    lo, hi = float(mus.min()), float(mus.max())
    if hi - lo <= 1e-9 * max(1.0, hi):
        return rf"friction cones $\mu$ = {lo:.3g} (half-angle {np.degrees(np.arctan(lo)):.1f}$\degree$)"
    return rf"friction cones $\mu$ = {lo:.3g} ... {hi:.3g}"


class _Layer:
    """Translucent triangles of one drawing layer, with base colours and opacities per triangle."""

    def __init__(self) -> None:
        self._tri: list = []
        self._rgb: list = []
        self._alpha: list = []

    def add(self, tri: NDArray, rgb: Any, alpha: float) -> None:
        self._tri.append(np.asarray(tri, dtype=float).reshape(-1, 3, 3))
        self._rgb.append(np.broadcast_to(np.asarray(rgb, dtype=float), (len(self._tri[-1]), 3)))
        self._alpha.append(np.full(len(self._tri[-1]), float(alpha)))

    def __len__(self) -> int:
        return sum(len(t) for t in self._tri)

    def triangles(self) -> NDArray[np.float64]:
        return np.concatenate(self._tri) if self._tri else np.zeros((0, 3, 3))

    def points(self) -> NDArray[np.float64]:
        return self.triangles().reshape(-1, 3)

    def colors(self, light: NDArray) -> NDArray[np.float64]:
        """RGBA per triangle, Lambert-shaded for a light from direction ``light``."""
        tri = self.triangles()
        rgb = _shade(np.concatenate(self._rgb), _triangle_normals(tri), light)
        return np.concatenate([rgb, np.concatenate(self._alpha)[:, None]], axis=1)


# =========================================================================== 3-D axes styling
def _style_axes_3d(ax, lo: NDArray, hi: NDArray, unit: str, labelsize: float = 7.0) -> None:
    """Equal-scale limits, sparse ticks, light panes; lengths already in ``unit``."""
    from matplotlib.ticker import MaxNLocator

    span = hi - lo
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(np.maximum(span, 1e-3 * span.max())))
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=3, steps=[1, 2, 2.5, 5, 10]))
        axis.set_pane_color((0.97, 0.97, 0.97, 1.0))
    ax.set_xlabel(f"x [{unit}]", fontsize=labelsize, labelpad=-4)
    ax.set_ylabel(f"y [{unit}]", fontsize=labelsize, labelpad=-4)
    ax.zaxis.set_rotate_label(False)
    ax.set_zlabel(f"z [{unit}]", fontsize=labelsize, labelpad=-4, rotation=90)
    ax.tick_params(axis="both", which="major", labelsize=labelsize - 1, pad=-2)


_RC = {"grid.color": "#d9d9d9", "grid.linewidth": 0.5, "axes.edgecolor": "#444444", "font.size": 8}


@contextmanager
def _agg_figure(figsize: tuple[float, float]):
    """A figure on matplotlib's Agg canvas, with graspopt's style.

    The canvas is attached directly instead of calling ``matplotlib.use("Agg")``
    through pyplot: that would switch the backend of the whole session (a
    notebook's inline plots, a GUI's windows) as a side effect.  The figure
    is not registered with pyplot, so nothing needs closing.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the "3d" projection)

    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=figsize)
        FigureCanvasAgg(fig)
        yield fig


def _content_bbox(ax, renderer):
    """Display-space box of what an axes really shows (a 3-D axes' own box is mostly empty)."""
    from matplotlib.transforms import Bbox
    from mpl_toolkits.mplot3d import proj3d

    if getattr(ax, "name", "") != "3d":
        return ax.get_tightbbox(renderer)
    boxes = [a.get_tightbbox(renderer) for a in (ax.xaxis, ax.yaxis, ax.zaxis)]
    lims = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])        # (3, 2)
    bits = (np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1
    corners = lims[np.arange(3)[None, :], bits]                                  # (8, 3)
    x2, y2, _ = proj3d.proj_transform(corners[:, 0], corners[:, 1], corners[:, 2], ax.get_proj())
    disp = ax.transData.transform(np.column_stack([x2, y2]))
    boxes.append(Bbox([disp.min(axis=0), disp.max(axis=0)]))
    # (3-D texts are left out: outside a draw their window extent is not projected; callers keep
    # them inside the limits)
    if ax.get_title():
        boxes.append(ax.title.get_window_extent(renderer))
    return Bbox.union([b for b in boxes if b is not None and (b.width > 0 or b.height > 0)])


def _save(fig, path: str, dpi: float, *, title: str | None = None, title_size: float = 11,
          legend: dict | None = None) -> None:
    """Place the title above and the legend below the drawn content, crop to it, and write the file.

    ``bbox_inches="tight"`` would keep the empty parts of 3-D axes boxes;
    here the crop box is the union of the axes' real content (tick labels
    and the projected limit box), the title and the legend.
    """
    from matplotlib.transforms import Bbox

    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    content = Bbox.union([_content_bbox(ax, r) for ax in fig.axes])
    W, H = fig.bbox.width, fig.bbox.height
    gap = 6.0 * fig.dpi / 72.0                                                   # 6 points
    cx = 0.5 * (content.x0 + content.x1) / W
    parts = [content]
    if title:
        t = fig.suptitle(title, fontsize=title_size, x=cx, y=(content.y1 + gap) / H, va="bottom", ha="center")
        parts.append(t.get_window_extent(r))
    if legend:
        leg = fig.legend(loc="upper center", bbox_to_anchor=(cx, (content.y0 - gap) / H),
                         bbox_transform=fig.transFigure, frameon=False, **legend)
        parts.append(leg.get_window_extent(r))
    box = Bbox.union(parts).transformed(fig.dpi_scale_trans.inverted()).padded(0.08)
    fig.savefig(path, dpi=dpi, bbox_inches=box)


# =========================================================================== plot_grasps
def plot_grasps(obj, result_or_grasps, path, *, gripper=None, top: int = 4, mu: float | None = None,
                views: Sequence[tuple[float, float]] = ((25, -60), (25, 30)), dpi: float = 200,
                title: str | None = None) -> str:
    """Draw an object mesh with its best grasps, from several directions, into an image file.

    The mesh is drawn light grey, shaded and translucent (decimated to at
    most ~4000 faces).  Each of the ``top`` best grasps has its own colour:
    its contact points, a friction cone of half-angle ``atan(mu)`` at each
    contact (apex at the contact, opening into the object along ``-normal``,
    height ~6 % of the object size) and, for parallel-jaw grasps (``pose``
    and ``width`` set), the two jaws and the palm of ``gripper`` placed by
    ``pose``; for multi-finger grasps, lines from each contact to the
    contacts' centroid.  A legend gives each grasp's rank and scores.  Lengths
    on the axes are in millimetres; all views share equal axis scales.

    Parameters
    ----------
    obj : ObjectMesh
        The object (metres, outward normals).
    result_or_grasps : SynthesisResult, SynthesizedGrasp, Grasp or sequence of them
        Grasps in rank order (best first).  An empty result draws the mesh
        alone, with the result's ``reason``.
    path : str or PathLike
        Output file; its directory must exist.  The suffix picks the format
        (``.png``; ``.pdf``/``.svg`` also work).
    gripper : ParallelJawGripper, optional
        Gripper whose boxes are drawn for parallel-jaw grasps.  Default: the
        gripper recorded in a :class:`SynthesisResult`'s parameters, else
        ``ParallelJawGripper()``.
    top : int
        How many grasps to draw (>= 1).
    mu : float, optional
        Friction coefficient for the drawn cones; default each contact's
        ``grasp.mu``.
    views : sequence of (elevation, azimuth)
        Camera directions in degrees, one subplot each (1 to 4).
    dpi : float
        Resolution of raster output.
    title : str, optional
        Figure title.

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    GraspInputError
        For an unusable argument (the message names it).
    """
    from .mesh import ObjectMesh
    from .synthesis.gripper import ParallelJawGripper

    if not isinstance(obj, ObjectMesh):
        raise GraspInputError(f"obj: expected an ObjectMesh, got {type(obj).__name__}")
    path = _check_path(path)
    top = _check_int(top, "top", 1)
    mu = _check_mu(mu)
    views = _check_views(views)
    dpi = _check_positive(dpi, "dpi")
    title = _check_title(title)
    if gripper is not None and not isinstance(gripper, ParallelJawGripper):
        raise GraspInputError(f"gripper: expected a ParallelJawGripper or None, got {type(gripper).__name__}")
    items, gripper_params, reason = _items(result_or_grasps)
    items = items[:top]
    if gripper is None and any(it.pose is not None for it in items):
        gripper = ParallelJawGripper()
        if gripper_params:
            try:
                gripper = ParallelJawGripper(**gripper_params)
            except (TypeError, GraspInputError):
                pass

    from matplotlib.colors import to_rgb
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    size = obj.size
    cone_len = CONE_FRACTION * size
    colors = _colors(len(items))

    # ------------------------------------------------ geometry in mm, built once for all views
    # Two translucent triangle layers: the mesh with the gripper boxes (one collection, so that
    # matplotlib depth-sorts them face by face), and the friction cones drawn over it (they lie
    # inside the object and would otherwise be washed out by its front faces).
    mesh_tri = _display_triangles(obj.mesh) * _MM
    solid = _Layer()
    solid.add(mesh_tri, MESH_COLOR, 0.28)
    cones = _Layer()
    lines: list[tuple[NDArray, Any, float, str]] = []    # (segments (k, 2, 3), colour, width, style)
    dots: list[tuple[NDArray, Any, float]] = []          # (points (k, 3), colour, marker size)
    sharp = _feature_edges(obj.mesh)
    if len(sharp):  # crisp outlines of boxes, prisms and cylinder rims
        lines.append((sharp * _MM, (0.35, 0.35, 0.35, 0.8), 0.7, "solid"))
    handles, labels, all_mu = [], [], []
    for rank, (it, col) in enumerate(zip(items, colors), start=1):
        rgb = np.array(to_rgb(col))
        cmu = np.full(len(it.points), mu) if mu is not None else it.mu
        all_mu.append(cmu)
        ctri, rim, base = _cone_geometry(it.points * _MM, it.normals, cmu, cone_len * _MM)
        cones.add(ctri.reshape(-1, 3, 3), rgb, 0.5)
        lines.append((np.stack([rim[:, :-1], rim[:, 1:]], axis=2).reshape(-1, 2, 3), col, 0.9, "solid"))
        lines.append((np.stack([it.points * _MM, base], axis=1), col, 0.8, (0, (2, 1.5))))
        if it.pose is not None and it.width is not None:
            boxes = gripper.boxes(np.array([it.width]))[0] * _MM                 # (3, 2, 3)
            pose_mm = it.pose.copy()
            pose_mm[:3, 3] *= _MM
            for b in range(3):
                btri, bedge = _box_geometry(boxes[b, 0], boxes[b, 1], pose_mm)
                solid.add(btri, 0.5 * rgb + 0.5, 0.32)
                lines.append((bedge, col, 0.9, "solid"))
        else:
            c = it.points.mean(axis=0) * _MM
            lines.append((np.stack([it.points * _MM, np.broadcast_to(c, it.points.shape)], axis=1), col, 1.3,
                          "solid"))
            dots.append((c[None], col, 14))
        dots.append((it.points * _MM, col, 30))
        handles.append(Line2D([], [], color=col, marker="o", markeredgecolor="black", markersize=6, linewidth=2))
        labels.append(_legend_label(rank, it))

    pts = np.concatenate([solid.points(), cones.points()])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * 1.02 + 1e-3 * size * _MM
    lo, hi = centre - half, centre + half

    # ------------------------------------------------ figure
    nv = len(views)
    with _agg_figure(figsize=(4.2 * nv, 4.4)) as fig:
        for k, (elev, azim) in enumerate(views):
            ax = fig.add_subplot(1, nv, k + 1, projection="3d", computed_zorder=False)
            cam = _view_direction(elev, azim)
            light = _unit(cam + np.array([0.0, 0.0, 0.8]) + 0.5 * np.cross([0.0, 0.0, 1.0], cam))
            for z, layer in enumerate((solid, cones)):
                if len(layer):
                    ax.add_collection3d(Poly3DCollection(layer.triangles(), facecolors=layer.colors(light),
                                                         edgecolors="none", linewidths=0.0, zorder=1 + z))
            for seg, col, lw, ls in lines:
                ax.add_collection3d(Line3DCollection(seg, colors=[col], linewidths=lw, linestyles=ls, zorder=3))
            for p, col, ms in dots:
                ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=ms, c=[col], edgecolors="black", linewidths=0.6,
                           depthshade=False, zorder=4)
            ax.view_init(elev=elev, azim=azim)
            _style_axes_3d(ax, lo, hi, "mm")
        fig.subplots_adjust(left=0.02, right=0.98, top=0.98, bottom=0.02, wspace=0.02)
        if handles:
            legend = dict(handles=handles, labels=labels, ncol=1 if nv == 1 else 2, fontsize=8.5,
                          title=_mu_caption(np.concatenate(all_mu)), title_fontsize=8.5, columnspacing=2.0,
                          handlelength=2.2)
        else:
            legend = dict(handles=[Line2D([], [], linestyle="none")],
                          labels=["no grasps" + (f": {reason}" if reason else "")], fontsize=9)
        _save(fig, path, dpi, title=title, legend=legend)
    return path


# =========================================================================== plot_grasp_analysis
def _analysis_inputs(grasp, forces, certificate, result, mu):
    """Validated ``(grasp, forces or None, certificate or None, cone mu per contact)``."""
    from .synthesis.results import SynthesizedGrasp

    if isinstance(grasp, SynthesizedGrasp):
        grasp = grasp.grasp
    if not isinstance(grasp, Grasp):
        raise GraspInputError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    mu = _check_mu(mu)
    cert_note = ""
    if result is not None:
        if forces is None:
            forces = getattr(result, "forces", None)
        if certificate is None:
            certificate = getattr(result, "certificate", None)
        # A MinFrictionResult's witness lives at its mu (draw the cones there), its certificate at `lower`.
        res_mu, res_lower = getattr(result, "mu", None), getattr(result, "lower", None)
        if isinstance(res_lower, Real) and isinstance(res_mu, Real):
            if mu is None and np.isfinite(res_mu):
                mu = float(res_mu)
            if certificate is not None and getattr(result, "certificate", None) is certificate:
                cert_note = f" at \u03bc = {_fmt(res_lower)}"
    m, d = grasp.points.shape
    if forces is not None:
        try:
            forces = np.asarray(forces, dtype=float)
        except (TypeError, ValueError):
            raise GraspInputError("forces: cannot be read as numbers") from None
        if forces.shape != (m, d):
            raise GraspInputError(f"forces: expected shape ({m}, {d}) (one world-frame force per contact), "
                                  f"got {forces.shape}")
        if not np.isfinite(forces).all():
            raise GraspInputError("forces: contains NaN or inf")
    if certificate is not None:
        try:
            certificate = np.asarray(certificate, dtype=float)
        except (TypeError, ValueError):
            raise GraspInputError("certificate: cannot be read as numbers") from None
        D = grasp.wrench_dim
        if certificate.shape != (D,):
            raise GraspInputError(f"certificate: expected a wrench of shape ({D},), got {certificate.shape}")
        if not np.isfinite(certificate).all():
            raise GraspInputError("certificate: contains NaN or inf")
    cone_mu = np.full(m, mu) if mu is not None else np.asarray(grasp.mu, dtype=float)
    return grasp, forces, certificate, cone_mu, cert_note


def _length_unit(points: NDArray, reference: NDArray) -> tuple[float, str, float]:
    """(factor from metres, unit name, drawing scale in those units) for a typed-in grasp."""
    pts = np.vstack([points, reference[None]])
    size = float(np.linalg.norm(np.ptp(pts, axis=0)))
    if size < 1e-12:
        size = max(float(np.abs(pts).max()), 1e-3)
    factor, unit = (_MM, "mm") if size < 0.5 else (1.0, "m")
    return factor, unit, size * factor


def plot_grasp_analysis(grasp, path, *, forces: ArrayLike | None = None, certificate: ArrayLike | None = None,
                        result: Any = None, mu: float | None = None, view: tuple[float, float] = (25, -60),
                        dpi: float = 150, title: str | None = None) -> str:
    """Draw a typed-in grasp (no mesh) with its friction cones and, optionally, analysis output.

    Shows the contact points (numbered as in graspopt's messages, from 0),
    the outward normals, the friction cones (apex at the contact, opening
    along ``-normal``, half-angle ``atan(mu)``), the torque reference point,
    and optionally the witness forces (arrows from the contacts, to scale,
    the largest as long as a cone) and a separating wrench: its force part
    as an arrow at the reference point and its torque part as an arrow
    (spatial) or a curved arrow (planar).  Planar grasps get a 2-D plot.

    Parameters
    ----------
    grasp : Grasp or SynthesizedGrasp
    path : str or PathLike
        Output image file (``.png``); its directory must exist.
    forces : array_like (m, d), optional
        World-frame contact forces on the object, e.g.
        ``ForceClosureResult.forces``.
    certificate : array_like (D,), optional
        A separating (unresisted) wrench ``(force, torque about
        grasp.reference)``, e.g. ``ForceClosureResult.certificate``.
    result : optional
        An analysis result (:class:`~graspopt.ForceClosureResult`,
        :class:`~graspopt.MinFrictionResult`, ...) whose ``forces`` and
        ``certificate`` fill in those not given; for a
        :class:`~graspopt.MinFrictionResult` the cones are drawn at its
        ``mu`` (where its witness lives) unless ``mu`` is given.
    mu : float, optional
        Friction coefficient of the drawn cones; default each contact's.
    view : (elevation, azimuth)
        Camera direction in degrees (spatial grasps).
    dpi : float
    title : str, optional

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    GraspInputError
        For an unusable argument (the message names it).
    """
    grasp, forces, certificate, cone_mu, note = _analysis_inputs(grasp, forces, certificate, result, mu)
    path = _check_path(path)
    view = _check_view(view, "view")
    dpi = _check_positive(dpi, "dpi")
    title = _check_title(title)

    factor, unit, size = _length_unit(grasp.points, grasp.reference)
    pts = grasp.points * factor
    ref = grasp.reference * factor
    L = 0.25 * size                                  # cone height (arrows scale with it)
    with _agg_figure(figsize=(4.8, 4.6) if grasp.dim == 2 else (5.4, 5.2)) as fig:
        if grasp.dim == 2:
            handles = _analysis_planar(fig, grasp, pts, ref, cone_mu, L, forces, certificate, unit, note)
        else:
            handles = _analysis_spatial(fig, grasp, pts, ref, cone_mu, L, forces, certificate, unit, view, note)
        legend = dict(handles=handles, fontsize=7.5, ncol=1)
        _save(fig, path, dpi, title=title, title_size=10, legend=legend)
    return path


_CONE_RGB = "#0072B2"
_FORCE_RGB = "#000000"
_NORMAL_RGB = "#777777"
_WRENCH_RGB = "#D55E00"
_TORQUE_RGB = "#CC79A7"


def _caption_mu(cone_mu: NDArray) -> str:
    lo, hi = float(cone_mu.min()), float(cone_mu.max())
    if hi - lo <= 1e-9 * max(1.0, hi):
        return rf"friction cones, $\mu$ = {lo:.3g}"
    return rf"friction cones, $\mu$ = {lo:.3g} ... {hi:.3g}"


def _wrench_label(c: NDArray) -> str:
    return "unresisted wrench c = (" + ", ".join(_fmt(v) for v in c) + ")"


def _analysis_planar(fig, grasp, pts, ref, cone_mu, L, forces, certificate, unit, note) -> list:
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch, Patch, Polygon

    ax = fig.add_subplot(1, 1, 1)
    n = grasp.normals
    t = np.stack([n[:, 1], -n[:, 0]], axis=1)
    height = L * np.minimum(1.0, 1.0 / np.maximum(cone_mu, 1e-12))
    base = pts - height[:, None] * n
    side = (height * cone_mu)[:, None] * t
    wedges = np.stack([pts, base + side, base - side], axis=1)        # (m, 3, 2)
    handles = [Patch(facecolor=_CONE_RGB, alpha=0.35, edgecolor=_CONE_RGB, label=_caption_mu(cone_mu)),
               Line2D([], [], color=_NORMAL_RGB, lw=1.0, label="outward normal")]
    extent = [pts, ref[None], wedges.reshape(-1, 2), pts + 0.5 * L * n]
    for i in range(grasp.m):
        ax.add_patch(Polygon(wedges[i], closed=True, facecolor=_CONE_RGB, alpha=0.3, edgecolor="none", zorder=1))
        ax.plot(wedges[i, [1, 0, 2], 0], wedges[i, [1, 0, 2], 1], color=_CONE_RGB, lw=1.0, zorder=2)
        ax.add_patch(FancyArrowPatch(pts[i], pts[i] + 0.5 * L * n[i], arrowstyle="-|>", mutation_scale=9,
                                     color=_NORMAL_RGB, lw=1.0, zorder=2))
        off = -0.12 * L * n[i] + 0.12 * L * t[i]
        ax.annotate(str(i), pts[i], xytext=pts[i] - off, fontsize=8, ha="center", va="center", zorder=5)
    if forces is not None:
        f = forces * (L / max(float(np.linalg.norm(forces, axis=1).max()), 1e-300))
        for i in range(grasp.m):
            if np.linalg.norm(f[i]) > 1e-9 * L:
                ax.add_patch(FancyArrowPatch(pts[i], pts[i] + f[i], arrowstyle="-|>", mutation_scale=11,
                                             color=_FORCE_RGB, lw=1.6, zorder=4))
        extent.append(pts + f)
        handles.append(Line2D([], [], color=_FORCE_RGB, lw=1.6, marker=">", markersize=5,
                              label="contact forces (to scale)"))
    if certificate is not None:
        c = certificate
        tiny = 1e-6 * max(float(np.linalg.norm(c)), 1e-300)   # parts below this are solver round-off
        fpart = c[:2]
        if np.linalg.norm(fpart) > tiny:
            tip = ref + 1.2 * L * fpart / np.linalg.norm(fpart)
            ax.add_patch(FancyArrowPatch(ref, tip, arrowstyle="-|>", mutation_scale=12, color=_WRENCH_RGB,
                                         lw=2.0, zorder=4))
            extent.append(tip[None])
            handles.append(Line2D([], [], color=_WRENCH_RGB, lw=2.0, marker=">", markersize=5,
                                  label=f"force part of c (direction), |f| = {_fmt(np.linalg.norm(fpart))} N"))
        if abs(c[2]) > tiny:
            r = 0.4 * L
            ccw = c[2] > 0
            phi = np.radians(np.linspace(-60.0, 210.0, 60))
            if not ccw:
                phi = phi[::-1]
            arc = ref + r * np.stack([np.cos(phi), np.sin(phi)], axis=1)
            ax.plot(arc[:-3, 0], arc[:-3, 1], color=_TORQUE_RGB, lw=1.8, zorder=4)
            ax.add_patch(FancyArrowPatch(arc[-5], arc[-1], arrowstyle="-|>", mutation_scale=12, color=_TORQUE_RGB,
                                         lw=1.8, zorder=4))
            extent.append(arc)
            handles.append(Line2D([], [], color=_TORQUE_RGB, lw=1.8,
                                  label=f"torque part of c, \u03c4 = {_fmt(c[2])} N m "
                                        + ("(counter-clockwise)" if ccw else "(clockwise)")))
        handles.append(Line2D([], [], linestyle="none", label=_wrench_label(c) + note))
    ax.plot(*ref, marker="+", color="black", markersize=9, mew=1.4, zorder=5, linestyle="none")
    handles.append(Line2D([], [], color="black", marker="+", markersize=8, mew=1.4, linestyle="none",
                          label="torque reference"))
    ax.scatter(pts[:, 0], pts[:, 1], s=30, c="white", edgecolors="black", linewidths=1.0, zorder=6)
    allp = np.concatenate(extent)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.08 * max(float((hi - lo).max()), 1e-12)
    lo, hi = lo - pad, hi + pad
    # Equal scales: widen the short side to an aspect ratio within [1/2.5, 2.5] and size the axes to match.
    span = hi - lo
    target = np.clip(span[1] / span[0], 0.4, 2.5)
    want = np.array([max(span[0], span[1] / target), max(span[1], span[0] * target)])
    lo, hi = 0.5 * (lo + hi) - 0.5 * want, 0.5 * (lo + hi) + 0.5 * want
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    width = 3.6 if target <= 1 else 3.6 / target
    fig.set_size_inches(width + 1.2, width * target + 1.0)
    ax.set_position([0.8 / (width + 1.2), 0.6 / (width * target + 1.0), width / (width + 1.2),
                     width * target / (width * target + 1.0)])
    ax.set_xlabel(f"x [{unit}]", fontsize=8)
    ax.set_ylabel(f"y [{unit}]", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, color=(0.9, 0.9, 0.9), lw=0.5)
    ax.set_axisbelow(True)
    return handles


def _analysis_spatial(fig, grasp, pts, ref, cone_mu, L, forces, certificate, unit, view, note) -> list:
    from matplotlib.colors import to_rgb
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    ax = fig.add_subplot(1, 1, 1, projection="3d", computed_zorder=False)
    elev, azim = view
    cam = _view_direction(elev, azim)
    light = _unit(cam + np.array([0.0, 0.0, 0.8]) + 0.5 * np.cross([0.0, 0.0, 1.0], cam))
    n = grasp.normals
    tri, rim, base = _cone_geometry(pts, n, cone_mu, L)
    layer = _Layer()
    layer.add(tri.reshape(-1, 3, 3), to_rgb(_CONE_RGB), 0.35)
    ax.add_collection3d(Poly3DCollection(layer.triangles(), facecolors=layer.colors(light), edgecolors="none",
                                         linewidths=0.0, zorder=1))
    ax.add_collection3d(Line3DCollection(np.stack([rim[:, :-1], rim[:, 1:]], axis=2).reshape(-1, 2, 3),
                                         colors=[_CONE_RGB], linewidths=0.9, zorder=2))
    ax.add_collection3d(Line3DCollection(np.stack([pts, pts + 0.5 * L * n], axis=1), colors=[_NORMAL_RGB],
                                         linewidths=1.0, zorder=2))
    handles = [Patch(facecolor=_CONE_RGB, alpha=0.35, edgecolor=_CONE_RGB, label=_caption_mu(cone_mu)),
               Line2D([], [], color=_NORMAL_RGB, lw=1.0, label="outward normal")]
    extent = [pts, ref[None], rim.reshape(-1, 3), pts + 0.8 * L * n]      # 0.8: room for the index labels
    if forces is not None:
        f = forces * (L / max(float(np.linalg.norm(forces, axis=1).max()), 1e-300))
        ax.quiver(pts[:, 0], pts[:, 1], pts[:, 2], f[:, 0], f[:, 1], f[:, 2], color=_FORCE_RGB,
                  arrow_length_ratio=0.2, linewidths=1.6, zorder=4)
        extent.append(pts + f)
        handles.append(Line2D([], [], color=_FORCE_RGB, lw=1.6, marker=">", markersize=5,
                              label="contact forces (to scale)"))
    if certificate is not None:
        c = certificate
        tiny = 1e-6 * max(float(np.linalg.norm(c)), 1e-300)   # parts below this are solver round-off
        for part, col, name in ((c[:3], _WRENCH_RGB, "force part of c (direction), |f| = {} N"),
                                (c[3:], _TORQUE_RGB, "torque axis of c (direction), |\u03c4| = {} N m")):
            nrm = float(np.linalg.norm(part))
            if nrm > tiny:
                v = 1.2 * L * part / nrm
                ax.quiver(*ref, *v, color=col, arrow_length_ratio=0.18, linewidths=2.0, zorder=4)
                extent.append((ref + v)[None])
                handles.append(Line2D([], [], color=col, lw=2.0, marker=">", markersize=5,
                                      label=name.format(_fmt(nrm))))
        handles.append(Line2D([], [], linestyle="none", label=_wrench_label(c) + note))
    ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=30, c="white", edgecolors="black", linewidths=1.0,
               depthshade=False, zorder=6)
    ax.scatter(*ref, marker="+", s=70, c="black", linewidths=1.4, depthshade=False, zorder=6)
    handles.append(Line2D([], [], color="black", marker="+", markersize=8, mew=1.4, linestyle="none",
                          label="torque reference"))
    for i in range(grasp.m):  # the index sits past the tip of the outward normal
        p = pts[i] + 0.68 * L * n[i]
        ax.text(p[0], p[1], p[2], str(i), fontsize=8, ha="center", va="center", zorder=7)
    allp = np.concatenate(extent)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo) * 1.05 + 0.02 * max(float((hi - lo).max()), 1e-12)
    ax.view_init(elev=elev, azim=azim)
    _style_axes_3d(ax, centre - half, centre + half, unit)
    return handles
