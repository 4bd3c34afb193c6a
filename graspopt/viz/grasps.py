"""plot_grasps: synthesised grasps on their object mesh, one small panel per grasp."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import GraspInputError
from ..grasp import Grasp
from ._common import (_MM, agg_figure, check_int, check_mu, check_path, check_positive, check_title, check_view,
                      colors, fmt, require_matplotlib, write_figure)
from ._mesh import (CONE_FRACTION, MESH_COLOR, box_geometry, camera_frame, cone_geometry, contacts_view,
                    display_mesh, feature_edges, jaw_view, outline_edges, points_in_triangles, shade, triangle_normals, unit,
                    view_direction)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_grasps"]

MESH_ALPHA = 0.16          # the object is drawn lightly: the grasp is the subject
BOX_ALPHA = 0.35
CONE_ALPHA = 0.55
TIP_FRACTION = 0.022       # fingertip radius as a fraction of the object size
PANEL_INCHES = 3.0         # longer side of the largest panel (2.6 in beyond 6 panels)
MIN_PANEL_WIDTH = 2.1      # inches: a panel title fits
MIN_PANEL_HEIGHT = 1.8
CAPTION_SIZE = 8.5         # points
CAPTION_LINE = 0.2         # inches per caption line


# =========================================================================== inputs
class _Item:
    """What plot_grasps needs of one grasp."""

    def __init__(self, points, normals, mu, scores, pose=None, width=None):
        self.points = np.asarray(points, dtype=float).reshape(-1, 3)
        self.normals = unit(np.asarray(normals, dtype=float).reshape(-1, 3))
        self.mu = np.asarray(mu, dtype=float).reshape(-1)
        self.scores = dict(scores or {})
        self.pose = None if pose is None else np.asarray(pose, dtype=float)
        self.width = None if width is None else float(width)

    @property
    def is_jaw(self) -> bool:
        return self.pose is not None and self.width is not None


def _items(result_or_grasps: Any) -> tuple[list[_Item], Optional[dict], str]:
    """Grasps to draw (best first), gripper parameters recorded by a synthesis run, and the run's reason."""
    from ..synthesis.results import SynthesisResult, SynthesizedGrasp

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


def _resolve_gripper(gripper, gripper_params):
    from ..synthesis.gripper import ParallelJawGripper

    if gripper is not None:
        return gripper
    if gripper_params:
        try:
            return ParallelJawGripper(**gripper_params)
        except (TypeError, GraspInputError):
            pass
    return ParallelJawGripper()


def panel_title(rank: int, item: _Item) -> str:
    """Two lines: rank and scores, then the jaw opening (or the number of contacts)."""
    s = item.scores
    first = [f"#{rank}"]
    if "margin" in s:
        first.append(f"margin {fmt(s['margin'])}")
    if "mu_star" in s:
        first.append(rf"$\mu^*$ {fmt(s['mu_star'])}")
    if item.width is not None:
        second = [f"width {item.width * _MM:.0f} mm"]
        if "clearance" in s:
            second.append(f"clearance {float(s['clearance']) * _MM:.1f} mm")
    else:
        m = len(item.points)
        second = [f"{m} contact" + ("s" if m != 1 else "")]
    return "   ".join(first) + "\n" + "   ".join(second)


def caption(shown: int, total: int, mus: NDArray) -> list[str]:
    """The parts of the figure's caption: how many grasps are drawn, and the friction of the cones."""
    if total == 0:
        return []
    parts = [f"best {shown} of {total} grasps" if shown < total else
             (f"all {total} grasps" if total > 1 else "1 grasp")]
    if mus.size:
        lo, hi = float(mus.min()), float(mus.max())
        if hi - lo <= 1e-9 * max(1.0, hi):
            parts.append(rf"friction cones $\mu$ = {lo:.3g} (half-angle {np.degrees(np.arctan(lo)):.1f}$\degree$)")
        else:
            parts.append(rf"friction cones $\mu$ = {lo:.3g} ... {hi:.3g}")
    parts.append("grey: outward normals")
    return parts


# =========================================================================== one panel's geometry
class _Panel:
    """Geometry of one panel, in millimetres in the object frame, and its camera."""

    def __init__(self, title: str, direction: NDArray, up_hint: NDArray | None = None):
        self.title = title
        self.frame = camera_frame(direction, up_hint)       # rows: right, up, towards the camera
        self.tri: list[tuple[NDArray, NDArray, float]] = []   # (triangles (k, 3, 3), rgb (k, 3), alpha)
        self.lines: list[tuple[NDArray, Any, float, Any]] = []   # (segments (k, 2, 3), colour, width, style)
        self.dots: list[tuple[NDArray, Any, float]] = []       # (points (k, 3), face colour, size)
        self.circles: list[tuple[NDArray, float, Any, list]] = []   # (centres (k, 3), radius, colour, labels)
        self.focus: list[NDArray] = []                         # points the panel must show
        self.tips_from: NDArray | None = None                  # the contacts of the fingertip discs
        self.arrows: list[tuple[NDArray, NDArray, Any]] = []   # (tail (3,), head (3,), colour)
        self.texts: list[tuple[NDArray, str, Any]] = []        # (anchor (3,), text, colour)

    def add_tri(self, tri: NDArray, rgb: Any, alpha: float) -> None:
        tri = np.asarray(tri, dtype=float).reshape(-1, 3, 3)
        self.tri.append((tri, np.broadcast_to(np.asarray(rgb, dtype=float), (len(tri), 3)), alpha))

    def project(self, p: NDArray) -> NDArray[np.float64]:
        return np.asarray(p, dtype=float) @ self.frame.T


def _grasp_panel(rank: int, it: _Item, col: Any, cmu: NDArray, gripper, cone_len: float, tip_r: float,
                 view: NDArray | None) -> _Panel:
    from matplotlib.colors import to_rgb

    rgb = np.array(to_rgb(col))
    pts = it.points * _MM
    if view is not None:
        direction = view
    elif it.is_jaw:
        direction = jaw_view(it.pose)
    else:
        direction = contacts_view(it.points, it.normals)
    up_hint = it.pose[:3, 2] if it.is_jaw else None
    panel = _Panel(panel_title(rank, it), direction, up_hint)
    ctri, rim, base = cone_geometry(pts, it.normals, cmu, cone_len)
    panel.add_tri(ctri, rgb, CONE_ALPHA)
    panel.lines.append((np.stack([rim[:, :-1], rim[:, 1:]], axis=2).reshape(-1, 2, 3), col, 0.9, "solid"))
    panel.lines.append((np.stack([pts, pts + 0.6 * cone_len * it.normals], axis=1), (0.35, 0.35, 0.35), 1.0,
                        "solid"))
    panel.focus += [pts, rim.reshape(-1, 3)]
    if it.is_jaw:
        boxes = gripper.boxes(np.array([it.width]))[0] * _MM                     # (3, 2, 3)
        pose_mm = it.pose.copy()
        pose_mm[:3, 3] *= _MM
        for b in range(3):
            btri, bedge = box_geometry(boxes[b, 0], boxes[b, 1], pose_mm)
            panel.add_tri(btri, 0.55 * rgb + 0.45, BOX_ALPHA)
            panel.lines.append((bedge, col, 0.9, "solid"))
            panel.focus.append(bedge.reshape(-1, 3))
        panel.lines.append((pts[None, :2], col, 0.9, (0, (3, 2))))                # the closing line
    else:
        centres = pts + tip_r * it.normals                                          # tips touch the surface
        panel.circles.append((centres, tip_r, col, [str(i) for i in range(len(pts))]))
        panel.tips_from = pts
        panel.focus.append(np.concatenate([centres - 2.6 * tip_r, centres + 2.6 * tip_r]))   # discs and labels
    panel.dots.append((pts, "white", 14))
    return panel


def _overview_panel(items: list[_Item], cols: list, reach: float, size: float,
                    direction: NDArray | None) -> _Panel:
    """All drawn grasps in one world view: contacts, closing lines or finger spokes, approach arrows, ranks."""
    panel = _Panel("overview: where the grasps are", direction if direction is not None
                   else view_direction(20.0, -60.0))
    for rank, (it, col) in enumerate(zip(items, cols), start=1):
        pts = it.points * _MM
        if it.is_jaw:
            centre, approach = it.pose[:3, 3] * _MM, it.pose[:3, 2]
            tail = centre - reach * approach
            panel.lines.append((pts[None, :2], col, 1.6, "solid"))
            panel.arrows.append((tail, centre - 0.15 * reach * approach, col))
            panel.texts.append((tail - 0.12 * reach * approach, f"#{rank}", col))
            panel.focus.append(np.stack([tail - 0.3 * reach * approach, tail]))
        else:
            centre = pts.mean(axis=0)
            panel.lines.append((np.stack([pts, np.broadcast_to(centre, pts.shape)], axis=1), col, 1.2, "solid"))
            panel.dots.append((centre[None], col, 10))
            panel.texts.append((centre + 0.04 * size * np.array([0.0, 0.0, 1.0]), f"#{rank}", col))
        panel.dots.append((pts, col, 16))
        panel.focus.append(pts)
    return panel


# =========================================================================== drawing
def _wrap(parts: list[str], width_in: float, fontsize: float) -> list[str]:
    """Join caption parts with ``;`` into lines that fit ``width_in`` inches (estimated glyph width)."""
    per_char = 0.52 * fontsize / 72.0
    lines: list[str] = []
    for part in parts:
        if lines and (len(lines[-1]) + 3 + len(part)) * per_char <= width_in:
            lines[-1] += ";  " + part
        else:
            lines.append(part)
    return lines


def _layout(regions: list[NDArray], has_title: bool, caption_parts: list[str]):
    """Figure size (inches), axes rectangles (figure fractions), the panels' data limits and the caption lines."""
    spans = np.array([r[1] - r[0] for r in regions])                            # (n, 2) mm
    cell = spans.max(axis=0) * 1.06
    n = len(regions)
    side = PANEL_INCHES if n <= 6 else 2.6
    scale = side / float(cell.max())                                            # inches per mm
    cell = np.maximum(cell, np.array([MIN_PANEL_WIDTH, MIN_PANEL_HEIGHT]) / scale)   # room for the titles
    cw, ch = cell * scale
    t_h, gap, margin = 0.36, 0.14, 0.08

    def size(ncols, caption_lines=1):
        nrows = -(-n // ncols)
        head = (0.32 if has_title else 0.0) + CAPTION_LINE * caption_lines + 0.08
        return (2 * margin + ncols * cw + (ncols - 1) * gap,
                head + margin + nrows * (ch + t_h) + (nrows - 1) * gap, head)

    def cost(c):
        w, h, _ = size(c)
        empty = -(-n // c) * c - n
        return abs(np.log(w / h / 1.8)) + 0.3 * empty + (0.5 if w > 14.0 else 0.0)

    ncols = min(range(1, min(n, 6) + 1), key=cost)
    lines = _wrap(caption_parts, size(ncols)[0] - 0.2, CAPTION_SIZE)
    W, H, head = size(ncols, len(lines))
    rects, limits = [], []
    for k, r in enumerate(regions):
        row, c = divmod(k, ncols)
        x0 = margin + c * (cw + gap)
        y0 = H - head - (row + 1) * (ch + t_h) - row * gap
        rects.append([x0 / W, y0 / H, cw / W, ch / H])
        centre = 0.5 * (r[0] + r[1])
        limits.append((centre - 0.5 * cell, centre + 0.5 * cell))
    return (W, H), rects, limits, lines


def _nice_length(span: float) -> float:
    """A round scale-bar length (1, 2, 5 x 10^k mm) of about a fifth of ``span``."""
    target = span / 5.0
    k = np.floor(np.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10 ** k <= target:
            return float(m * 10 ** k)
    return float(10 ** k)


def _draw_panel(ax, panel: _Panel, mesh_tri: NDArray, mesh_sharp: NDArray, silhouette: NDArray,
                lo: NDArray, hi: NDArray, content: NDArray) -> None:
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.patches import Circle

    R = panel.frame
    light = unit(R[2] + 0.6 * R[1] + 0.3 * R[0])
    tri = [mesh_tri] + [t for t, _, _ in panel.tri]
    rgb = [np.broadcast_to(MESH_COLOR, (len(mesh_tri), 3))] + [c for _, c, _ in panel.tri]
    alpha = [np.full(len(mesh_tri), MESH_ALPHA)] + [np.full(len(t), a) for t, _, a in panel.tri]
    tri, rgb, alpha = np.concatenate(tri), np.concatenate(rgb), np.concatenate(alpha)
    q = tri @ R.T                                                              # (k, 3, 3) screen + depth
    order = np.argsort(q[:, :, 2].mean(axis=1), kind="stable")               # far first (painter)
    face = np.concatenate([shade(rgb, triangle_normals(tri), light), alpha[:, None]], axis=1)
    ax.add_collection(PolyCollection(q[order, :, :2], facecolors=face[order], edgecolors="none",
                                     linewidths=0.0, antialiased=False, zorder=1))
    label_pts = []
    outline = [silhouette] + ([mesh_sharp] if len(mesh_sharp) else [])
    ax.add_collection(LineCollection(np.concatenate(outline)[..., :] @ R[:2].T, colors=[(0.45, 0.45, 0.45, 0.7)],
                                     linewidths=0.6, zorder=2))
    for seg, col, lw, ls in panel.lines:
        ax.add_collection(LineCollection(seg @ R[:2].T, colors=[col], linewidths=lw, linestyles=ls, zorder=3))
    for centres, r, col, labels in panel.circles:
        c2 = panel.project(centres)[:, :2]
        out2 = (centres - panel.tips_from) @ R[:2].T                        # outward, in the image
        n2 = np.linalg.norm(out2, axis=1, keepdims=True)
        away = np.where(n2 > 0.3 * r, out2 / np.maximum(n2, 1e-300), np.array([0.7071, 0.7071]))
        for (x, y), a, lab in zip(c2, away, labels):
            ax.add_patch(Circle((x, y), r, facecolor=col, alpha=0.45, edgecolor=col, linewidth=1.0, zorder=4))
            ax.text(x + 1.9 * r * a[0], y + 1.9 * r * a[1], lab, fontsize=6.5, ha="center", va="center",
                    color="black", zorder=6)
            label_pts.append((x + 1.9 * r * a[0], y + 1.9 * r * a[1]))
    for p, col, s in panel.dots:
        p2 = panel.project(p)
        ax.scatter(p2[:, 0], p2[:, 1], s=s, c=[col], edgecolors="black", linewidths=0.7, zorder=5)
    for tail, head, col in panel.arrows:
        t2, h2 = panel.project(tail)[:2], panel.project(head)[:2]
        ax.annotate("", xy=h2, xytext=t2, zorder=5, arrowprops=dict(arrowstyle="-|>", color=col, lw=1.4,
                                                                     mutation_scale=9, shrinkA=0, shrinkB=0))
    placed: list[NDArray] = []
    step = 0.075 * float((hi - lo).max())
    for anchor, text, col in panel.texts:   # ranks of grasps at the same place are set side by side
        a2 = panel.project(anchor)[:2]
        while any(np.linalg.norm(a2 - b) < step for b in placed):
            a2 = a2 + np.array([step, 0.0])
        placed.append(a2)
        ax.text(a2[0], a2[1], text, fontsize=7.5, color=col, ha="center", va="center", fontweight="bold",
                zorder=6)
        label_pts.append(a2)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])
    ax.set_yticks([])
    for sp in ax.spines.values():
        sp.set_color("#cccccc")
        sp.set_linewidth(0.6)
    if panel.title:
        ax.set_title(panel.title, fontsize=7.5, pad=3, linespacing=1.3)
    content = np.concatenate([content.reshape(-1, 2), np.reshape(label_pts, (-1, 2))])
    _decorations(ax, R, lo, hi, q[:, :, :2], content)


def _corners_by_emptiness(tri2: NDArray, points: NDArray, lo: NDArray, hi: NDArray,
                           frac: float = 0.24) -> list[int]:
    """Corners (0 lower left, 1 lower right, 2 upper left, 3 upper right), emptiest first.

    A corner's fill is the share of a 7 x 7 grid of probes in its square
    covered by drawn triangles, plus the drawn points (contacts, labels,
    box corners) inside the square.
    """
    span = hi - lo
    side = float(span.max()) * frac
    g = (np.arange(7) + 0.5) / 7 * side
    gx, gy = np.meshgrid(g, g)
    offsets = np.stack([gx.ravel(), gy.ravel()], axis=1)
    fill = []
    for k in range(4):
        origin = np.array([lo[0] if k in (0, 2) else hi[0] - side, lo[1] if k in (0, 1) else hi[1] - side])
        covered = points_in_triangles(origin + offsets, tri2).mean()
        rel = points - origin
        inside = np.count_nonzero(((rel >= 0) & (rel <= side)).all(axis=1))
        fill.append(covered + 0.2 * inside)
    return sorted(range(4), key=lambda k: (fill[k], k))


def _decorations(ax, R: NDArray, lo: NDArray, hi: NDArray, tri2: NDArray, points: NDArray) -> None:
    """A world-axes triad and a scale bar, in the two emptiest corners of the panel."""
    span = hi - lo
    s = float(span.max())
    first, second = _corners_by_emptiness(tri2, points, lo, hi)[:2]
    L = 0.065 * s

    def corner(k, inset):
        x = lo[0] + inset[0] if k in (0, 2) else hi[0] - inset[0]
        y = lo[1] + inset[1] if k in (0, 1) else hi[1] - inset[1]
        return np.array([x, y])

    anchor = corner(first, np.array([0.09, 0.12]) * s)
    vecs = R[:2, :3].T * L                                                     # world x, y, z in the image
    for k, name in enumerate("xyz"):
        v = vecs[k]
        ax.annotate("", xy=anchor + v, xytext=anchor, zorder=7,
                    arrowprops=dict(arrowstyle="-|>", color="#555555", lw=0.8, mutation_scale=6,
                                    shrinkA=0, shrinkB=0))
        nv = float(np.linalg.norm(v))
        if nv > 0.25 * L:
            tip = anchor + v + 0.4 * L * v / nv
        else:   # an axis along the view: label it on the side away from the other two
            others = -(vecs.sum(axis=0) - v)
            tip = anchor + 0.45 * L * others / max(float(np.linalg.norm(others)), 1e-300)
        ax.text(tip[0], tip[1], name, fontsize=6, color="#555555", ha="center", va="center", zorder=7)
    bar = _nice_length(float(span[0]))
    x_end = corner(second, np.array([0.05 * s, 0.05 * s]))
    x0 = x_end[0] if second in (0, 2) else x_end[0] - bar
    y = x_end[1] if second in (0, 1) else x_end[1] - 0.03 * s
    ax.plot([x0, x0 + bar], [y, y], color="#333333", lw=1.6, solid_capstyle="butt", zorder=7)
    ax.text(x0 + 0.5 * bar, y + 0.012 * s, f"{bar:g} mm", fontsize=6, color="#333333", ha="center",
            va="bottom", zorder=7)


# =========================================================================== plot_grasps
def plot_grasps(obj, result_or_grasps, path=None, *, gripper=None, top: int = 4, mu: float | None = None,
                view: tuple[float, float] | None = None, dpi: float = 200, title: str | None = None) -> "Figure":
    """Draw the best grasps on their object mesh, one panel per grasp.

    Each panel shows the whole object, drawn lightly (translucent, shaded,
    with its outline), and one grasp in its own colour, seen from a
    direction chosen for that grasp:

    * parallel-jaw grasps (``pose`` and ``width`` set): the two jaws and the
      palm of ``gripper`` placed by ``pose``, seen perpendicular to the
      approach and 20-55 deg off the jaws' plane, so that both jaws, the
      contacts between them and the palm behind are apart;
    * other grasps: a fingertip disc at each contact (numbered from 0),
      seen within 40 deg of the normal of the contacts' plane.

    Every contact has a friction cone (apex at the contact, opening into the
    object along ``-normal``, half-angle ``atan(mu)``, height ~8 % of the
    object size) and its outward normal (grey).  A panel's title gives the
    rank and the scores; its corners a world-axes triad and a scale bar.
    The caption says how many of the grasps are drawn ("best 4 of 10
    grasps") and the friction of the cones.  All panels share one scale.

    Parameters
    ----------
    obj : ObjectMesh
        The object (metres, outward normals).
    result_or_grasps : SynthesisResult, SynthesizedGrasp, Grasp or sequence of them
        Grasps in rank order (best first).  An empty result draws the mesh
        alone, with the result's ``reason``.
    path : str or PathLike, optional
        Image file to write; its directory must exist.  The suffix picks the
        format (``.png``; ``.pdf``/``.svg`` also work).  Written atomically
        (a temporary file moved into place).  Default: write nothing, only
        return the figure.
    gripper : ParallelJawGripper, optional
        Gripper whose boxes are drawn for parallel-jaw grasps.  Default: the
        gripper recorded in a :class:`SynthesisResult`'s parameters, else
        ``ParallelJawGripper()``.
    top : int
        How many grasps to draw (>= 1), one panel each.
    mu : float, optional
        Friction coefficient for the drawn cones; default each contact's
        ``grasp.mu``.
    view : (elevation, azimuth), optional
        One camera direction in degrees (matplotlib's convention) for every
        panel, instead of a direction chosen per grasp.
    dpi : float
        Resolution of the written raster file.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        The picture, on matplotlib's Agg canvas (the session's pyplot
        backend is left alone); ``fig.savefig(...)`` writes it again.

    Raises
    ------
    GraspInputError
        For an unusable argument (the message names it).
    graspopt.errors.MissingDependency
        If matplotlib is not installed (an ImportError).
    """
    require_matplotlib()
    from ..mesh import ObjectMesh
    from ..synthesis.gripper import ParallelJawGripper

    if not isinstance(obj, ObjectMesh):
        raise GraspInputError(f"obj: expected an ObjectMesh, got {type(obj).__name__}")
    path = check_path(path)
    top = check_int(top, "top", 1)
    mu = check_mu(mu)
    direction = None if view is None else view_direction(*check_view(view, "view"))
    dpi = check_positive(dpi, "dpi")
    title = check_title(title)
    if gripper is not None and not isinstance(gripper, ParallelJawGripper):
        raise GraspInputError(f"gripper: expected a ParallelJawGripper or None, got {type(gripper).__name__}")
    items, gripper_params, reason = _items(result_or_grasps)
    total = len(items)
    items = items[:top]
    if any(it.is_jaw for it in items):
        gripper = _resolve_gripper(gripper, gripper_params)

    size_mm = obj.size * _MM
    cone_len = CONE_FRACTION * size_mm
    mesh_v, mesh_f = display_mesh(obj.mesh)
    mesh_v = mesh_v * _MM
    mesh_tri = mesh_v[mesh_f]
    sharp = feature_edges(obj.mesh) * _MM
    cols = colors(len(items))
    mus = []
    panels = []
    for rank, (it, col) in enumerate(zip(items, cols), start=1):
        cmu = np.full(len(it.points), mu) if mu is not None else it.mu
        mus.append(cmu)
        panels.append(_grasp_panel(rank, it, col, cmu, gripper, cone_len, TIP_FRACTION * size_mm, direction))
    if len(panels) > 1:
        reach = (gripper.jaw_depth + gripper.palm_depth) * _MM if gripper is not None else 0.0
        panels.insert(0, _overview_panel(items, cols, reach, size_mm, direction))
    if not panels:
        panels.append(_Panel("no grasps" + (f": {reason}" if reason else ""),
                             direction if direction is not None else view_direction(20.0, -60.0)))

    # each panel shows the whole object; all panels share the largest panel's extent (one scale)
    verts = mesh_v
    regions, outlines, contents = [], [], []
    for p in panels:
        pts = p.project(np.concatenate([verts] + p.focus))[:, :2]
        contents.append(pts[len(verts):])
        regions.append(np.stack([pts.min(axis=0), pts.max(axis=0)]))
        outlines.append(outline_edges(mesh_v, mesh_f, p.frame, 0.01 * size_mm))
    parts = caption(len(items), total, np.concatenate(mus) if mus else np.zeros(0))
    (W, H), rects, limits, lines = _layout(regions, bool(title), parts)
    with agg_figure(figsize=(W, H)) as fig:
        for p, rect, (lo, hi), sil, pts in zip(panels, rects, limits, outlines, contents):
            ax = fig.add_axes(rect)
            _draw_panel(ax, p, mesh_tri, sharp, sil, lo, hi, pts)
        y = 1.0 - 0.06 / H
        if title:
            fig.text(0.5, y, title, fontsize=11, ha="center", va="top")
            y -= 0.32 / H
        for line in lines:
            fig.text(0.5, y, line, fontsize=CAPTION_SIZE, ha="center", va="top")
            y -= CAPTION_LINE / H
    if path is not None:
        write_figure(fig, path, dpi)
    return fig
