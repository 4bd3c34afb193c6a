"""Drawing the panels of plot_grasps: 2-D projections, painter's order, layout, triads and scale bars.

A panel is drawn on an ordinary 2-D matplotlib axes: its geometry
(millimetres, object frame) is projected orthographically by its camera
frame, and triangles are sorted far to near (painter's algorithm) in one
collection, so that the object, the gripper boxes and the friction cones
are blended in depth order.  The axes keep equal scales and no ticks.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from ._mesh import MESH_COLOR, camera_frame, points_in_triangles, shade, triangle_normals, unit

if TYPE_CHECKING:
    from matplotlib.axes import Axes

F = NDArray[np.float64]   # float arrays (coordinates, colours)

MESH_ALPHA = 0.16          # the object is drawn lightly: the grasp is the subject
PANEL_INCHES = 3.0         # longer side of the largest panel (2.6 in beyond 6 panels)
MIN_PANEL_WIDTH = 2.1      # inches: a panel title fits
MIN_PANEL_HEIGHT = 1.8
CAPTION_SIZE = 8.5         # points
CAPTION_LINE = 0.2         # inches per caption line


# =========================================================================== one panel
class Panel:
    """Geometry of one panel, in millimetres in the object frame, and its camera."""

    def __init__(self, title: str, direction: F, up_hint: F | None = None):
        self.title = title
        self.frame = camera_frame(direction, up_hint)       # rows: right, up, towards the camera
        self.tri: list[tuple[F, F, float]] = []   # (triangles (k, 3, 3), rgb (k, 3), alpha)
        self.lines: list[tuple[F, Any, float, Any]] = []   # (segments (k, 2, 3), colour, width, style)
        self.dots: list[tuple[F, Any, float]] = []       # (points (k, 3), face colour, size)
        self.circles: list[tuple[F, float, Any, list[str]]] = []   # (centres (k, 3), radius, colour, labels)
        self.focus: list[F] = []                         # points the panel must show
        self.tips_from: F | None = None                  # the contacts of the fingertip discs
        self.arrows: list[tuple[F, F, Any]] = []   # (tail (3,), head (3,), colour)
        self.texts: list[tuple[F, str, Any]] = []        # (anchor (3,), text, colour)
        self.overview = False                                  # shows the whole object at its own scale

    def add_tri(self, tri: F, rgb: Any, alpha: float) -> None:
        tri = np.asarray(tri, dtype=float).reshape(-1, 3, 3)
        self.tri.append((tri, np.broadcast_to(np.asarray(rgb, dtype=float), (len(tri), 3)), alpha))

    def project(self, p: F) -> F:
        out: F = np.asarray(p, dtype=float) @ self.frame.T
        return out


# =========================================================================== drawing
def wrap(parts: list[str], width_in: float, fontsize: float) -> list[str]:
    """Join caption parts with ``;`` into lines that fit ``width_in`` inches (estimated glyph width)."""
    per_char = 0.52 * fontsize / 72.0
    lines: list[str] = []
    for part in parts:
        if lines and (len(lines[-1]) + 3 + len(part)) * per_char <= width_in:
            lines[-1] += ";  " + part
        else:
            lines.append(part)
    return lines


def layout(regions: list[F], own_scale: list[bool], has_title: bool, caption_parts: list[str]
           ) -> tuple[tuple[float, float], list[tuple[float, float, float, float]], list[tuple[F, F]], list[str]]:
    """Figure size (inches), axes rectangles (figure fractions), the panels' data limits and the caption lines.

    All panels have the same size; those not flagged in ``own_scale`` share
    one scale (the largest of their regions fills a panel), the others are
    shrunk to fit their region into the same panel size.
    """
    spans = np.array([r[1] - r[0] for r in regions])                            # (n, 2) mm
    shared = [k for k in range(len(regions)) if not own_scale[k]] or list(range(len(regions)))
    cell = spans[shared].max(axis=0) * 1.06
    n = len(regions)
    side = PANEL_INCHES if n <= 6 else 2.6
    scale = side / float(cell.max())                                            # inches per mm
    cell = np.maximum(cell, np.array([MIN_PANEL_WIDTH, MIN_PANEL_HEIGHT]) / scale)   # room for the titles
    cw, ch = cell * scale
    t_h, gap, margin = 0.36, 0.14, 0.08

    def size(ncols: int, caption_lines: int = 1) -> tuple[float, float, float]:
        nrows = -(-n // ncols)
        head = (0.32 if has_title else 0.0) + CAPTION_LINE * caption_lines + 0.08
        return (2 * margin + ncols * cw + (ncols - 1) * gap,
                head + margin + nrows * (ch + t_h) + (nrows - 1) * gap, head)

    def cost(c: int) -> float:
        w, h, _ = size(c)
        empty = -(-n // c) * c - n
        value: float = abs(np.log(w / h / 1.8)) + 0.3 * empty + (0.5 if w > 14.0 else 0.0)
        return value

    ncols = min(range(1, min(n, 6) + 1), key=cost)
    lines = wrap(caption_parts, size(ncols)[0] - 0.2, CAPTION_SIZE)
    W, H, head = size(ncols, len(lines))
    rects: list[tuple[float, float, float, float]] = []
    limits: list[tuple[F, F]] = []
    for k, r in enumerate(regions):
        row, c = divmod(k, ncols)
        x0 = margin + c * (cw + gap)
        y0 = H - head - (row + 1) * (ch + t_h) - row * gap
        rects.append((x0 / W, y0 / H, cw / W, ch / H))
        centre = 0.5 * (r[0] + r[1])
        shrink = max(1.0, float(np.max(1.06 * spans[k] / cell))) if own_scale[k] else 1.0
        limits.append((centre - 0.5 * shrink * cell, centre + 0.5 * shrink * cell))
    return (W, H), rects, limits, lines


def _nice_length(span: float) -> float:
    """A round scale-bar length (1, 2, 5 x 10^k mm) of about a fifth of ``span``."""
    target = span / 5.0
    k = np.floor(np.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10 ** k <= target:
            return float(m * 10 ** k)
    return float(10 ** k)


def _draw_surfaces(ax: Axes, panel: Panel, mesh_tri: F) -> F:
    """Draws the mesh and the panel's shaded triangles far first; returns all triangles in screen + depth."""
    from matplotlib.collections import PolyCollection

    R = panel.frame
    light = unit(R[2] + 0.6 * R[1] + 0.3 * R[0])
    tris = [mesh_tri] + [t for t, _, _ in panel.tri]
    rgbs = [np.broadcast_to(MESH_COLOR, (len(mesh_tri), 3))] + [c for _, c, _ in panel.tri]
    alphas = [np.full(len(mesh_tri), MESH_ALPHA)] + [np.full(len(t), a) for t, _, a in panel.tri]
    tri, rgb, alpha = np.concatenate(tris), np.concatenate(rgbs), np.concatenate(alphas)
    q = tri @ R.T                                                              # (k, 3, 3) screen + depth
    order = np.argsort(q[:, :, 2].mean(axis=1), kind="stable")               # far first (painter)
    face = np.concatenate([shade(rgb, triangle_normals(tri), light), alpha[:, None]], axis=1)
    ax.add_collection(PolyCollection(q[order, :, :2], facecolors=face[order], edgecolors="none",
                                     linewidths=0.0, antialiased=False, zorder=1))
    return cast(F, q)


def _draw_lines(ax: Axes, panel: Panel, mesh_sharp: F, silhouette: F) -> None:
    """Draws the object's outline and sharp edges, then the panel's line segments; returns nothing."""
    from matplotlib.collections import LineCollection

    R = panel.frame
    outline = [silhouette] + ([mesh_sharp] if len(mesh_sharp) else [])
    ax.add_collection(LineCollection(np.concatenate(outline)[..., :] @ R[:2].T, colors=[(0.45, 0.45, 0.45, 0.7)],
                                     linewidths=0.6, zorder=2))
    for seg, col, lw, ls in panel.lines:
        ax.add_collection(LineCollection(seg @ R[:2].T, colors=[col], linewidths=lw, linestyles=ls, zorder=3))


def _draw_circles(ax: Axes, panel: Panel) -> list[tuple[Any, Any] | F]:
    """Draws the fingertip discs and their numbers (set outward); returns where the numbers are."""
    from matplotlib.patches import Circle

    R = panel.frame
    label_pts: list[tuple[Any, Any] | F] = []
    tips_from = cast(F, panel.tips_from)   # set whenever there are circles
    for centres, r, col, labels in panel.circles:
        c2 = panel.project(centres)[:, :2]
        out2 = (centres - tips_from) @ R[:2].T                        # outward, in the image
        n2 = np.linalg.norm(out2, axis=1, keepdims=True)
        away = np.where(n2 > 0.3 * r, out2 / np.maximum(n2, 1e-300), np.array([0.7071, 0.7071]))
        for (x, y), a, lab in zip(c2, away, labels):
            ax.add_patch(Circle((x, y), r, facecolor=col, alpha=0.45, edgecolor=col, linewidth=1.0, zorder=4))
            ax.text(x + 1.9 * r * a[0], y + 1.9 * r * a[1], lab, fontsize=6.5, ha="center", va="center",
                    color="black", zorder=6)
            label_pts.append((x + 1.9 * r * a[0], y + 1.9 * r * a[1]))
    return label_pts


def _draw_marks(ax: Axes, panel: Panel) -> None:
    """Draws the panel's dots and arrows; returns nothing."""
    for p, col, s in panel.dots:
        p2 = panel.project(p)
        ax.scatter(p2[:, 0], p2[:, 1], s=s, c=[col], edgecolors="black", linewidths=0.7, zorder=5)
    for tail, head, col in panel.arrows:
        t2, h2 = panel.project(tail)[:2], panel.project(head)[:2]
        # matplotlib's stubs want tuples for xy/xytext; any pair of numbers works
        ax.annotate("", xy=h2, xytext=t2, zorder=5,  # type: ignore[arg-type]
                    arrowprops=dict(arrowstyle="-|>", color=col, lw=1.4, mutation_scale=9, shrinkA=0, shrinkB=0))


def _draw_texts(ax: Axes, panel: Panel, lo: F, hi: F) -> list[F]:
    """Draws the panel's texts (ranks), moving overlapping ones apart; returns where they are."""
    placed: list[F] = []
    step = 0.075 * float((hi - lo).max())
    for anchor, text, col in panel.texts:   # ranks of grasps at the same place are set side by side
        a2 = panel.project(anchor)[:2]
        while any(np.linalg.norm(a2 - b) < step for b in placed):
            a2 = a2 + np.array([step, 0.0])
        placed.append(a2)
        ax.text(a2[0], a2[1], text, fontsize=7.5, color=col, ha="center", va="center", fontweight="bold",
                zorder=6)
    return placed


def _frame_axes(ax: Axes, panel: Panel, lo: F, hi: F) -> None:
    """Sets equal-scale limits, light spines without ticks and the panel's title; returns nothing."""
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


def draw_panel(ax: Axes, panel: Panel, mesh_tri: F, mesh_sharp: F, silhouette: F,
               lo: F, hi: F, content: F) -> None:
    """Draw one panel on ``ax``: surfaces, lines, discs, marks, texts, then the triad and scale bar."""
    q = _draw_surfaces(ax, panel, mesh_tri)
    _draw_lines(ax, panel, mesh_sharp, silhouette)
    label_pts = _draw_circles(ax, panel)
    _draw_marks(ax, panel)
    label_pts += _draw_texts(ax, panel, lo, hi)
    _frame_axes(ax, panel, lo, hi)
    content = np.concatenate([content.reshape(-1, 2), np.reshape(label_pts, (-1, 2))])
    _decorations(ax, panel.frame, lo, hi, q[:, :, :2], content)


def _corners_by_emptiness(tri2: F, points: F, lo: F, hi: F,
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


def _decorations(ax: Axes, R: F, lo: F, hi: F, tri2: F, points: F) -> None:
    """A world-axes triad and a scale bar, in the two emptiest corners of the panel."""
    span = hi - lo
    s = float(span.max())
    first, second = _corners_by_emptiness(tri2, points, lo, hi)[:2]
    L = 0.065 * s

    def corner(k: int, inset: F) -> F:
        x = lo[0] + inset[0] if k in (0, 2) else hi[0] - inset[0]
        y = lo[1] + inset[1] if k in (0, 1) else hi[1] - inset[1]
        return np.array([x, y])

    anchor = corner(first, np.array([0.09, 0.12]) * s)
    vecs = R[:2, :3].T * L                                                     # world x, y, z in the image
    for k, name in enumerate("xyz"):
        v = vecs[k]
        ax.annotate("", xy=anchor + v, xytext=anchor, zorder=7,  # type: ignore[arg-type]  # (stubs want a tuple)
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
