"""plot_grasps: synthesised grasps on their object mesh, one small panel per grasp."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Optional, Sequence, cast

import numpy as np
from numpy.typing import NDArray

from .._cone_drawing import drawn_coefficients, drawn_frames
from ..errors import GraspInputError
from ..grasp import Grasp
from .._numbers import as_int
from ._common import (_MM, agg_figure, check_path, check_positive, check_title, check_view, colors, fmt,
                      require_matplotlib, write_figure)
from ..scene import CONE_FRACTION, TIP_FRACTION, check_mu, symbol_size
from ._mesh import (box_geometry, cone_geometry, contacts_view, display_mesh, feature_edges, jaw_view,
                    outline_edges, unit, view_direction)
from ._panels import CAPTION_LINE, CAPTION_SIZE, Panel, draw_panel, layout

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..mesh import ObjectMesh
    from ..synthesis.gripper import ParallelJawGripper
    from ..synthesis.results import SynthesisResult, SynthesizedGrasp

__all__ = ["plot_grasps"]

BOX_ALPHA = 0.35
ZOOM_PAD = 0.25            # a zoomed panel shows its grasp plus this fraction of the grasp's extent around it
ZOOM_RATIO = 1.5           # zoom when the object is this much larger than that
CONE_ALPHA = 0.55


# =========================================================================== inputs
class _Item:
    """What plot_grasps needs of one grasp."""

    def __init__(self, points: NDArray[np.float64], normals: NDArray[np.float64], grasp: Grasp,
                 scores: dict[str, Any] | None, pose: NDArray[np.float64] | None = None,
                 width: float | None = None) -> None:
        self.points = np.asarray(points, dtype=float).reshape(-1, 3)
        self.normals = unit(np.asarray(normals, dtype=float).reshape(-1, 3))
        self.grasp = grasp
        self.scores = dict(scores or {})
        self.pose = None if pose is None else np.asarray(pose, dtype=float)
        self.width = None if width is None else float(width)

    @property
    def is_jaw(self) -> bool:
        return self.pose is not None and self.width is not None


def _items(result_or_grasps: Any) -> tuple[list[_Item], Optional[dict[str, Any]], str]:
    """Grasps to draw (best first), gripper parameters recorded by a synthesis run, and the run's reason."""
    from ..synthesis.results import SynthesisResult, SynthesizedGrasp

    gripper_params: Optional[dict[str, Any]] = None
    reason = ""
    seq: list[object]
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
    items: list[_Item] = []
    for i, g in enumerate(seq):
        if isinstance(g, SynthesizedGrasp):
            if g.points.shape[-1] != 3:
                raise GraspInputError(f"result_or_grasps[{i}]: plot_grasps draws spatial grasps only")
            items.append(_Item(g.points, g.normals, g.grasp, g.scores, g.pose, g.width))
        elif isinstance(g, Grasp):
            if g.dim != 3:
                raise GraspInputError(f"result_or_grasps[{i}]: planar grasp given; use plot_grasp_analysis")
            items.append(_Item(g.points, g.normals, g, {}))
        else:
            raise GraspInputError(f"result_or_grasps[{i}]: expected a SynthesizedGrasp or a Grasp, "
                                  f"got {type(g).__name__}")
    return items, gripper_params, reason


def _resolve_gripper(gripper: Optional[ParallelJawGripper],
                     gripper_params: Optional[dict[str, Any]]) -> ParallelJawGripper:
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


def caption(shown: int, total: int, mus: NDArray[np.float64], mus2: NDArray[np.float64] | None = None) -> list[str]:
    """The parts of the figure's caption: how many grasps are drawn, and the friction of the cones
    (``mus2``: the coefficients along ``t2``, when any differs from ``mus``)."""
    if total == 0:
        return []
    parts = [f"best {shown} of {total} grasps" if shown < total else
             (f"all {total} grasps" if total > 1 else "1 grasp")]
    if mus2 is not None and mus2.size and not np.array_equal(mus2, mus):
        parts.append(rf"elliptic friction cones $\mu$ = {mus.min():.3g} ... {mus.max():.3g} along $t_1$, "
                     rf"$\mu_2$ = {mus2.min():.3g} ... {mus2.max():.3g}")
    elif mus.size:
        lo, hi = float(mus.min()), float(mus.max())
        if hi - lo <= 1e-9 * max(1.0, hi):
            parts.append(rf"friction cones $\mu$ = {lo:.3g} (half-angle {np.degrees(np.arctan(lo)):.1f}$\degree$)")
        else:
            parts.append(rf"friction cones $\mu$ = {lo:.3g} ... {hi:.3g}")
    parts.append("grey: outward normals")
    return parts


# =========================================================================== panels
def _grasp_panel(rank: int, it: _Item, col: Any, cone: tuple[NDArray[np.float64], NDArray[np.float64]],
                 gripper: Optional[ParallelJawGripper],
                 cone_len: float, tip_r: float, view: NDArray[np.float64] | None) -> Panel:
    from matplotlib.colors import to_rgb

    rgb = np.array(to_rgb(col))
    pts = it.points * _MM
    pose = cast("NDArray[np.float64]", it.pose)   # read only when it.is_jaw
    if view is not None:
        direction = view
    elif it.is_jaw:
        direction = jaw_view(pose)
    else:
        direction = contacts_view(it.points, it.normals)
    up_hint = pose[:3, 2] if it.is_jaw else None
    panel = Panel(panel_title(rank, it), direction, up_hint)
    ctri, rim, base = cone_geometry(pts, drawn_frames(it.grasp), cone[0], cone[1], cone_len)
    panel.add_tri(ctri, rgb, CONE_ALPHA)
    panel.lines.append((np.stack([rim[:, :-1], rim[:, 1:]], axis=2).reshape(-1, 2, 3), col, 0.9, "solid"))
    panel.lines.append((np.stack([pts, pts + 0.6 * cone_len * it.normals], axis=1), (0.35, 0.35, 0.35), 1.0,
                        "solid"))
    panel.focus += [pts, rim.reshape(-1, 3)]
    if it.is_jaw:
        jaws = cast("ParallelJawGripper", gripper)                                # resolved when a grasp has jaws
        boxes = jaws.boxes(np.array([it.width]))[0] * _MM                        # (3, 2, 3)
        pose_mm = pose.copy()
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


def _overview_panel(items: list[_Item], cols: list[Any], reach: float, size: float,
                    direction: NDArray[np.float64] | None) -> Panel:
    """All drawn grasps in one world view: contacts, closing lines or finger spokes, approach arrows, ranks."""
    panel = Panel("overview: where the grasps are", direction if direction is not None
                  else view_direction(20.0, -60.0))
    panel.overview = True
    for rank, (it, col) in enumerate(zip(items, cols), start=1):
        pts = it.points * _MM
        if it.is_jaw:
            pose = cast("NDArray[np.float64]", it.pose)
            centre, approach = pose[:3, 3] * _MM, pose[:3, 2]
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

# =========================================================================== plot_grasps
def _panels(items: list[_Item], cols: list[Any], gripper: Optional[ParallelJawGripper], mu: float | None,
            size_mm: float, direction: NDArray[np.float64] | None
            ) -> tuple[list[Panel], list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """Returns the panels (an overview first when there are several grasps) and each grasp's drawn coefficients."""
    cone_len = CONE_FRACTION * size_mm
    mus: list[NDArray[np.float64]] = []
    mus2: list[NDArray[np.float64]] = []
    panels: list[Panel] = []
    for rank, (it, col) in enumerate(zip(items, cols), start=1):
        cone = drawn_coefficients(it.grasp, mu)
        mus.append(cone[0])
        mus2.append(cone[1])
        panels.append(_grasp_panel(rank, it, col, cone, gripper, cone_len, TIP_FRACTION * size_mm, direction))
    if len(panels) > 1:
        reach = (gripper.jaw_depth + gripper.palm_depth) * _MM if gripper is not None else 0.0
        panels.insert(0, _overview_panel(items, cols, reach, size_mm, direction))
    return panels, mus, mus2


def _panel_regions(panels: list[Panel], mesh_v: NDArray[np.float64]
                   ) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """Returns each panel's drawn region (lower and upper corner in its view) and its projected focus points."""
    # With an overview, grasp panels zoom in on their grasp (gripper, cones, fingertips) when the
    # object is much larger; they share one scale, the overview has its own.
    zoom = any(p.overview for p in panels)
    regions: list[NDArray[np.float64]] = []
    contents: list[NDArray[np.float64]] = []
    for p in panels:
        body = p.project(mesh_v)[:, :2]
        focus = p.project(np.concatenate(p.focus))[:, :2] if p.focus else np.zeros((0, 2))
        contents.append(focus)
        both = np.concatenate([body, focus])
        region = np.stack([both.min(axis=0), both.max(axis=0)])
        if zoom and not p.overview and len(focus):
            pad = ZOOM_PAD * float(np.ptp(focus, axis=0).max())
            near = np.stack([focus.min(axis=0) - pad, focus.max(axis=0) + pad])
            if float(np.ptp(body, axis=0).max()) > ZOOM_RATIO * float((near[1] - near[0]).max()):
                region = near
        regions.append(region)
    return regions, contents


def _figure_text(fig: Figure, H: float, title: str | None, lines: list[str]) -> None:
    """Writes the title and the caption lines at the top of a figure ``H`` inches tall; returns nothing."""
    y = 1.0 - 0.06 / H
    if title:
        fig.text(0.5, y, title, fontsize=11, ha="center", va="top")
        y -= 0.32 / H
    for line in lines:
        fig.text(0.5, y, line, fontsize=CAPTION_SIZE, ha="center", va="top")
        y -= CAPTION_LINE / H


def plot_grasps(obj: ObjectMesh,
                result_or_grasps: SynthesisResult | SynthesizedGrasp | Grasp | Sequence[SynthesizedGrasp | Grasp],
                path: str | os.PathLike[str] | None = None, *, gripper: Optional[ParallelJawGripper] = None,
                top: int = 4, mu: float | None = None,
                view: tuple[float, float] | None = None, dpi: float = 200, title: str | None = None) -> "Figure":
    """Draw the best grasps on their object mesh, one panel per grasp.

    Each grasp gets a panel of its own: the object drawn lightly
    (translucent, shaded, with its outline) and the grasp in its own
    colour, seen from a direction chosen for that grasp:

    * parallel-jaw grasps (``pose`` and ``width`` set): the two jaws and the
      palm of ``gripper`` placed by ``pose``, seen across the jaws
      (perpendicular to the approach up to 25 deg, 20-45 deg off the jaws'
      plane), so that both jaws, the contacts between them and the palm
      behind are apart;
    * other grasps: a fingertip disc at each contact (numbered from 0),
      seen within 40 deg of the normal of the contacts' plane.

    Every contact has a friction cone (apex at the contact, opening into the
    object along ``-normal``, half-angle ``atan(mu)``, height 8 % of the
    object size, or of four times the grasps' spread when that is smaller)
    and its outward normal (grey).  A panel's title gives the
    rank and the scores; two of its corners a world-axes triad and a scale
    bar.  With more than one grasp, a first panel shows them all on the
    whole object (contacts, closing lines or finger spokes, approach arrows,
    ranks), and the grasp panels zoom in on their grasp when the object is
    much larger; the grasp panels share one scale.  The caption says how
    many of the grasps are drawn ("best 4 of 10 grasps") and the friction
    of the cones.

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
        The picture, on matplotlib's Agg canvas (your pyplot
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
    top = as_int(top, "top", 1)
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

    size_mm = symbol_size(obj.size, [it.points for it in items]) * _MM
    mesh_v, mesh_f = display_mesh(obj.mesh)
    mesh_v = mesh_v * _MM
    mesh_tri = mesh_v[mesh_f]
    sharp = feature_edges(obj.mesh) * _MM
    cols = colors(len(items))
    panels, mus, mus2 = _panels(items, cols, gripper, mu, size_mm, direction)
    if not panels:
        panels.append(Panel("no grasps" + (f": {reason}" if reason else ""),
                             direction if direction is not None else view_direction(20.0, -60.0)))
    regions, contents = _panel_regions(panels, mesh_v)
    outlines = [outline_edges(mesh_v, mesh_f, p.frame, 0.01 * obj.size * _MM) for p in panels]
    parts = caption(len(items), total, np.concatenate(mus) if mus else np.zeros(0),
                    np.concatenate(mus2) if mus2 else None)
    (W, H), rects, limits, lines = layout(regions, [p.overview for p in panels], bool(title), parts)
    with agg_figure(figsize=(W, H)) as fig:
        for p, rect, (lo, hi), sil, pts in zip(panels, rects, limits, outlines, contents):
            ax = fig.add_axes(rect)
            draw_panel(ax, p, mesh_tri, sharp, sil, lo, hi, pts)
        _figure_text(fig, H, title, lines)
    if path is not None:
        write_figure(fig, path, dpi)
    return fig
