"""plot_grasp_analysis: a typed-in grasp (no mesh) with its friction cones, forces and separating wrench."""

from __future__ import annotations

import os
from numbers import Real
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._cone_drawing import drawn_coefficients, drawn_frames
from ..errors import GraspInputError
from ..grasp import Grasp
from ..scene import check_mu
from ._common import (_MM, agg_figure, check_path, check_positive, check_title, check_view, fit_to_content,
                      fmt as _fmt, require_matplotlib, write_figure)
from ._mesh import Layer, cone_geometry, unit as _unit, view_direction

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..synthesis.results import SynthesizedGrasp

__all__ = ["plot_grasp_analysis"]


# =========================================================================== 3-D axes styling
def _style_axes_3d(ax: Any, lo: NDArray[np.float64], hi: NDArray[np.float64], unit: str,
                   labelsize: float = 7.0) -> None:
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


# =========================================================================== plot_grasp_analysis
def _analysis_inputs(grasp: Any, forces: ArrayLike | None, certificate: ArrayLike | None, result: Any,
                     mu: float | None) -> tuple[Grasp, NDArray[np.float64] | None, NDArray[np.float64] | None,
                                                tuple[NDArray[np.float64], NDArray[np.float64]], str]:
    """Validated ``(grasp, forces or None, certificate or None, cone (mu, mu2) per contact, note)``."""
    from ..synthesis.results import SynthesizedGrasp

    if isinstance(grasp, SynthesizedGrasp):
        grasp = grasp.grasp
    if not isinstance(grasp, Grasp):
        raise GraspInputError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    mu = check_mu(mu)
    cert_note = ""
    if result is not None:
        if forces is None:
            forces = getattr(result, "forces", None)
        if certificate is None:
            certificate = getattr(result, "certificate", None)
        # A MinFrictionResult's witness lives at its mu (draw the cones there), its certificate at `lower`.
        res_mu: Any = getattr(result, "mu", None)
        res_lower: Any = getattr(result, "lower", None)
        both_real = isinstance(res_lower, Real) and isinstance(res_mu, Real)   # (a separate test: both stay Any)
        if both_real:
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
    return grasp, forces, certificate, drawn_coefficients(grasp, mu), cert_note


def _length_unit(points: NDArray[np.float64], reference: NDArray[np.float64]) -> tuple[float, str, float]:
    """(factor from metres, unit name, drawing scale in those units) for a typed-in grasp."""
    pts = np.vstack([points, reference[None]])
    size = float(np.linalg.norm(np.ptp(pts, axis=0)))
    if size < 1e-12:
        size = max(float(np.abs(pts).max()), 1e-3)
    factor, unit = (_MM, "mm") if size < 0.5 else (1.0, "m")
    return factor, unit, size * factor


def plot_grasp_analysis(grasp: Grasp | SynthesizedGrasp, path: str | os.PathLike[str] | None = None, *,
                        forces: ArrayLike | None = None, certificate: ArrayLike | None = None, result: Any = None,
                        mu: float | None = None, view: tuple[float, float] = (25, -60), dpi: float = 150,
                        title: str | None = None) -> "Figure":
    """Draw a typed-in grasp (no mesh) with its friction cones and, optionally, analysis output.

    Shows the contact points (numbered as in graspopt's messages, from 0),
    the outward normals, the friction cones (apex at the contact, opening
    along ``-normal``, half-angle ``atan(mu)``; for elliptic contacts the
    elliptic cone, semi-axes ``mu`` along ``t1`` and ``mu2`` along ``t2`` per
    unit normal force), the torque reference point,
    and optionally the witness forces (arrows from the contacts, to scale,
    the largest as long as a cone) and a separating wrench: its force part
    as an arrow at the reference point and its torque part as an arrow
    (spatial) or a curved arrow (planar).  Planar grasps get a 2-D plot.

    Parameters
    ----------
    grasp : Grasp or SynthesizedGrasp
    path : str or PathLike, optional
        Image file to write (``.png``; ``.pdf``/``.svg`` also work); its
        directory must exist.  Written atomically (a temporary file moved
        into place).  Default: write nothing, only return the figure.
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
        Friction coefficient of the drawn cones (along ``t1`` for elliptic
        contacts, which keep their ratio ``mu2 / mu``); default each contact's.
    view : (elevation, azimuth)
        Camera direction in degrees (spatial grasps).
    dpi : float
        Resolution of the written raster file.
    title : str, optional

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
    grasp, forces, certificate, (cone_mu, cone_mu2), note = _analysis_inputs(grasp, forces, certificate, result, mu)
    path = check_path(path)
    view = check_view(view, "view")
    dpi = check_positive(dpi, "dpi")
    title = check_title(title)

    factor, unit, size = _length_unit(grasp.points, grasp.reference)
    pts = grasp.points * factor
    ref = grasp.reference * factor
    L = 0.25 * size                                  # cone height (arrows scale with it)
    with agg_figure(figsize=(4.8, 4.6) if grasp.dim == 2 else (5.4, 5.2)) as fig:
        if grasp.dim == 2:
            handles = _analysis_planar(fig, grasp, pts, ref, cone_mu, L, forces, certificate, unit, note)
        else:
            handles = _analysis_spatial(fig, grasp, pts, ref, (cone_mu, cone_mu2), L, forces, certificate, unit,
                                        view, note)
        fit_to_content(fig, title=title, title_size=10, legend=dict(handles=handles, fontsize=7.5, ncol=1))
    if path is not None:
        write_figure(fig, path, dpi)
    return fig


_CONE_RGB = "#0072B2"
_FORCE_RGB = "#000000"
_NORMAL_RGB = "#777777"
_WRENCH_RGB = "#D55E00"
_TORQUE_RGB = "#CC79A7"


def _caption_mu(cone_mu: NDArray[np.float64], cone_mu2: NDArray[np.float64] | None = None) -> str:
    lo, hi = float(cone_mu.min()), float(cone_mu.max())
    text = rf"friction cones, $\mu$ = {lo:.3g}" + ("" if hi - lo <= 1e-9 * max(1.0, hi) else f" ... {hi:.3g}")
    if cone_mu2 is not None and not np.array_equal(cone_mu2, cone_mu):
        lo2, hi2 = float(cone_mu2.min()), float(cone_mu2.max())
        text += rf" along $t_1$, $\mu_2$ = {lo2:.3g}" + ("" if hi2 - lo2 <= 1e-9 * max(1.0, hi2) else f" ... {hi2:.3g}")
    return text


def _wrench_label(c: NDArray[np.float64]) -> str:
    return "unresisted wrench c = (" + ", ".join(_fmt(v) for v in c) + ")"


def _planar_cones(ax: Axes, grasp: Grasp, pts: NDArray[np.float64], cone_mu: NDArray[np.float64],
                  L: float) -> tuple[list[Artist], list[NDArray[np.float64]]]:
    """Draws the friction wedges, outward normals and contact numbers; returns legend handles and extent points."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch, Patch, Polygon

    n = grasp.normals
    t = np.stack([n[:, 1], -n[:, 0]], axis=1)
    height = L * np.minimum(1.0, 1.0 / np.maximum(cone_mu, 1e-12))
    base = pts - height[:, None] * n
    side = (height * cone_mu)[:, None] * t
    wedges = np.stack([pts, base + side, base - side], axis=1)        # (m, 3, 2)
    handles: list[Artist] = [Patch(facecolor=_CONE_RGB, alpha=0.35, edgecolor=_CONE_RGB, label=_caption_mu(cone_mu)),
                             Line2D([], [], color=_NORMAL_RGB, lw=1.0, label="outward normal")]
    for i in range(grasp.m):
        ax.add_patch(Polygon(wedges[i], closed=True, facecolor=_CONE_RGB, alpha=0.3, edgecolor="none", zorder=1))
        ax.plot(wedges[i, [1, 0, 2], 0], wedges[i, [1, 0, 2], 1], color=_CONE_RGB, lw=1.0, zorder=2)
        ax.add_patch(FancyArrowPatch(pts[i], pts[i] + 0.5 * L * n[i], arrowstyle="-|>", mutation_scale=9,
                                     color=_NORMAL_RGB, lw=1.0, zorder=2))
        off = -0.12 * L * n[i] + 0.12 * L * t[i]
        ax.annotate(str(i), pts[i], xytext=pts[i] - off, fontsize=8, ha="center", va="center", zorder=5)
    return handles, [wedges.reshape(-1, 2), pts + 0.5 * L * n]


def _planar_forces(ax: Axes, pts: NDArray[np.float64], forces: NDArray[np.float64],
                   L: float) -> tuple[Artist, NDArray[np.float64]]:
    """Draws the contact forces to scale; returns their legend handle and the arrow tips."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch

    f = forces * (L / max(float(np.linalg.norm(forces, axis=1).max()), 1e-300))
    for i in range(len(pts)):
        if np.linalg.norm(f[i]) > 1e-9 * L:
            ax.add_patch(FancyArrowPatch(pts[i], pts[i] + f[i], arrowstyle="-|>", mutation_scale=11,
                                         color=_FORCE_RGB, lw=1.6, zorder=4))
    return Line2D([], [], color=_FORCE_RGB, lw=1.6, marker=">", markersize=5, label="contact forces (to scale)"), pts + f


def _planar_certificate(ax: Axes, ref: NDArray[np.float64], c: NDArray[np.float64], L: float,
                        note: str) -> tuple[list[Artist], list[NDArray[np.float64]]]:
    """Draws the unresisted wrench's force direction and torque arc; returns legend handles and extent points."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch

    handles: list[Artist] = []
    extent: list[NDArray[np.float64]] = []
    tiny = 1e-6 * max(float(np.linalg.norm(c)), 1e-300)   # parts below this are solver round-off
    fpart = c[:2]
    if np.linalg.norm(fpart) > tiny:
        tip = ref + 1.2 * L * fpart / np.linalg.norm(fpart)
        ax.add_patch(FancyArrowPatch(ref, tip,  # type: ignore[arg-type]  # (stubs want tuples; any pair works)
                                     arrowstyle="-|>", mutation_scale=12, color=_WRENCH_RGB,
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
    return handles, extent


def _fit_planar_axes(fig: Figure, ax: Axes, allp: NDArray[np.float64], unit: str) -> None:
    """Sets equal-scale limits around ``allp``, sizes the figure to match and labels the axes; returns nothing."""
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
    ax.set_position((0.8 / (width + 1.2), 0.6 / (width * target + 1.0), width / (width + 1.2),
                     width * target / (width * target + 1.0)))
    ax.set_xlabel(f"x [{unit}]", fontsize=8)
    ax.set_ylabel(f"y [{unit}]", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, color=(0.9, 0.9, 0.9), lw=0.5)
    ax.set_axisbelow(True)


def _analysis_planar(fig: Figure, grasp: Grasp, pts: NDArray[np.float64], ref: NDArray[np.float64],
                     cone_mu: NDArray[np.float64], L: float, forces: NDArray[np.float64] | None,
                     certificate: NDArray[np.float64] | None, unit: str, note: str) -> list[Artist]:
    from matplotlib.lines import Line2D

    ax = fig.add_subplot(1, 1, 1)
    handles, cone_extent = _planar_cones(ax, grasp, pts, cone_mu, L)
    extent = [pts, ref[None]] + cone_extent
    if forces is not None:
        force_handle, tips = _planar_forces(ax, pts, forces, L)
        extent.append(tips)
        handles.append(force_handle)
    if certificate is not None:
        cert_handles, cert_extent = _planar_certificate(ax, ref, certificate, L, note)
        extent += cert_extent
        handles += cert_handles
    ax.plot(*ref, marker="+", color="black", markersize=9, mew=1.4, zorder=5, linestyle="none")
    handles.append(Line2D([], [], color="black", marker="+", markersize=8, mew=1.4, linestyle="none",
                          label="torque reference"))
    ax.scatter(pts[:, 0], pts[:, 1], s=30, c="white", edgecolors="black", linewidths=1.0, zorder=6)
    _fit_planar_axes(fig, ax, np.concatenate(extent), unit)
    return handles


def _analysis_spatial(fig: Figure, grasp: Grasp, pts: NDArray[np.float64], ref: NDArray[np.float64],
                      cone: tuple[NDArray[np.float64], NDArray[np.float64]], L: float,
                      forces: NDArray[np.float64] | None,
                      certificate: NDArray[np.float64] | None, unit: str, view: tuple[float, float],
                      note: str) -> list[Artist]:
    from matplotlib.colors import to_rgb
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    # mpl_toolkits ships no type information: its 3-D axes and collections are Any here
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection  # type: ignore[import-untyped]

    ax: Any = fig.add_subplot(1, 1, 1, projection="3d", computed_zorder=False)
    elev, azim = view
    cam = view_direction(elev, azim)
    light = _unit(cam + np.array([0.0, 0.0, 0.8]) + 0.5 * np.cross([0.0, 0.0, 1.0], cam))
    n = grasp.normals
    cone_mu, cone_mu2 = cone
    tri, rim, base = cone_geometry(pts, drawn_frames(grasp), cone_mu, cone_mu2, L)
    layer = Layer()
    layer.add(tri.reshape(-1, 3, 3), to_rgb(_CONE_RGB), 0.35)
    ax.add_collection3d(Poly3DCollection(layer.triangles(), facecolors=layer.colors(light), edgecolors="none",
                                         linewidths=0.0, zorder=1))
    ax.add_collection3d(Line3DCollection(np.stack([rim[:, :-1], rim[:, 1:]], axis=2).reshape(-1, 2, 3),
                                         colors=[_CONE_RGB], linewidths=0.9, zorder=2))
    ax.add_collection3d(Line3DCollection(np.stack([pts, pts + 0.5 * L * n], axis=1), colors=[_NORMAL_RGB],
                                         linewidths=1.0, zorder=2))
    handles: list[Artist] = [Patch(facecolor=_CONE_RGB, alpha=0.35, edgecolor=_CONE_RGB,
                                   label=_caption_mu(cone_mu, cone_mu2)),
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
