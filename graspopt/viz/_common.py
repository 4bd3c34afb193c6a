"""What every picture shares: argument checks, the Agg figure, fitting it to its content, atomic writes."""

from __future__ import annotations

import os
from contextlib import contextmanager
from numbers import Real
from types import ModuleType
from typing import TYPE_CHECKING, Any, Iterator, Optional

import numpy as np

from .._files import atomic_write, check_output_file
from .._optional import require
from ..errors import GraspInputError
from .._numbers import as_float
from ..scene import GRASP_COLORS

if TYPE_CHECKING:
    from matplotlib.backend_bases import RendererBase
    from matplotlib.figure import Figure
    from matplotlib.transforms import Bbox

_MM = 1000.0              # metres -> millimetres


def require_matplotlib() -> ModuleType:
    """matplotlib, or :class:`~graspopt.errors.MissingDependency` with the one-line install command."""
    return require("matplotlib", "pictures", verb="need")


# =========================================================================== validation
def check_path(path: Any) -> Optional[str]:
    """The output path as a string (None stays None).

    Its folder must exist and be writable, it must not be a folder itself,
    and its suffix must be a format matplotlib writes.  Checked before any
    drawing, so that a bad path fails fast.
    """
    if path is None:
        return None
    p = check_output_file(path, "path")
    ext = os.path.splitext(p)[1].lower().lstrip(".")
    from matplotlib.backend_bases import FigureCanvasBase

    supported = sorted(FigureCanvasBase.get_supported_filetypes())
    if ext not in supported:
        shown = f"'.{ext}'" if ext else "none"
        raise GraspInputError(f"path: file type {shown} is not an image format matplotlib writes; "
                              f"use .png (or one of {', '.join('.' + s for s in supported)})")
    return p


def check_positive(value: Any, name: str) -> float:
    real = not isinstance(value, bool) and isinstance(value, Real)   # a separate test, so that mypy keeps value as Any
    v = as_float(value, name) if real else np.nan                  # as_float refuses ints too large for a float
    if not real or not (np.isfinite(v) and v > 0):
        raise GraspInputError(f"{name}: must be a positive finite number, got {value!r}")
    return v


def check_view(view: Any, name: str) -> tuple[float, float]:
    try:
        arr = np.asarray(view, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (2,) or not np.isfinite(arr).all():
        raise GraspInputError(f"{name}: expected an (elevation, azimuth) pair of finite numbers in degrees, "
                              f"got {view!r}")
    return float(arr[0]), float(arr[1])


def check_title(title: Any) -> Optional[str]:
    if title is not None and not isinstance(title, str):
        raise GraspInputError(f"title: expected a string or None, got {type(title).__name__}")
    return title


# =========================================================================== small helpers
def colors(n: int) -> list[Any]:
    """``n`` grasp colours: the palette, then tab20."""
    if n <= len(GRASP_COLORS):
        return list(GRASP_COLORS[:n])
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    return list(GRASP_COLORS) + [cmap(i % 20) for i in range(n - len(GRASP_COLORS))]


def fmt(x: Any) -> str:
    """A score for a label: 3 significant digits, round-off around zero shown as 0."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not np.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    if abs(v) < 1e-9:  # solver round-off around an exact zero (e.g. mu* of a perfect antipodal pair)
        return "0"
    return f"{v:.3g}"


# =========================================================================== figures
_RC: dict[Any, Any] = {"grid.color": "#d9d9d9", "grid.linewidth": 0.5, "axes.edgecolor": "#444444", "font.size": 8}


@contextmanager
def agg_figure(figsize: tuple[float, float]) -> Iterator[Figure]:
    """A figure on matplotlib's Agg canvas, with graspopt's style.

    The canvas is attached directly instead of calling ``matplotlib.use("Agg")``
    through pyplot: that would switch the backend of the whole program (a
    notebook's inline plots, a GUI's windows) as a side effect.  The figure
    is not registered with pyplot, so nothing needs closing; a notebook
    still shows it when it is returned (its inline display renders any
    figure).
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    # mpl_toolkits ships no type information (mypy reports it once per module, here)
    import mpl_toolkits.mplot3d  # type: ignore[import-untyped]  # noqa: F401  (registers the "3d" projection)

    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=figsize)
        FigureCanvasAgg(fig)
        yield fig


def content_bbox(ax: Any, renderer: RendererBase) -> Bbox:
    """Display-space box of what an axes really shows (a 3-D axes' own box is mostly empty)."""
    from matplotlib.transforms import Bbox
    from mpl_toolkits.mplot3d import proj3d

    if getattr(ax, "name", "") != "3d":
        own: Bbox = ax.get_tightbbox(renderer)
        return own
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


def fit_to_content(fig: Figure, *, title: str | None = None, title_size: float = 11,
                   legend: dict[str, Any] | None = None) -> None:
    """Place the title above and the legend below the drawn content, then shrink the figure to it.

    ``bbox_inches="tight"`` would keep the empty parts of 3-D axes boxes.
    Here the kept box is the union of the axes' real content (tick labels
    and the projected limit box), the title and the legend; the figure is
    resized to that box and everything in it moved accordingly, so that the
    returned figure, its notebook display and the written file all agree.
    """
    from matplotlib.transforms import Bbox

    fig.canvas.draw()
    canvas: Any = fig.canvas               # agg_figure's FigureCanvasAgg (backend_agg has no type information)
    r: RendererBase = canvas.get_renderer()
    content = Bbox.union([content_bbox(ax, r) for ax in fig.axes])
    W, H = fig.bbox.width, fig.bbox.height
    gap = 6.0 * fig.dpi / 72.0                                                   # 6 points
    cx = 0.5 * (content.x0 + content.x1) / W
    parts = [content]
    sup = leg = None
    if title:
        sup = fig.suptitle(title, fontsize=title_size, x=cx, y=(content.y1 + gap) / H, va="bottom", ha="center")
        parts.append(sup.get_window_extent(r))
    if legend:
        leg = fig.legend(loc="upper center", bbox_to_anchor=(cx, (content.y0 - gap) / H),
                         bbox_transform=fig.transFigure, frameon=False, **legend)
        parts.append(leg.get_window_extent(r))
    box = Bbox.union(parts).transformed(fig.dpi_scale_trans.inverted()).padded(0.08)   # inches
    w_in, h_in = fig.get_size_inches()

    def move(x: float, y: float) -> tuple[float, float]:     # old figure fraction -> new figure fraction
        return (x * w_in - box.x0) / box.width, (y * h_in - box.y0) / box.height

    for ax in fig.axes:
        p = ax.get_position()
        x0, y0 = move(p.x0, p.y0)
        ax.set_position((x0, y0, p.width * w_in / box.width, p.height * h_in / box.height))
    if sup is not None:
        sup.set_position(move(*sup.get_position()))
    if leg is not None:
        leg.set_bbox_to_anchor(move(cx, (content.y0 - gap) / H), transform=fig.transFigure)
    fig.set_size_inches(box.width, box.height)


def write_figure(fig: Figure, path: str, dpi: float) -> None:
    """Write ``fig`` to ``path`` atomically (:func:`graspopt._files.atomic_write`): a killed or failed
    run never leaves an empty or truncated image, and an earlier picture stays until the new one is
    complete."""
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    atomic_write(path, lambda fh: fig.savefig(fh, format=ext, dpi=dpi), binary=True)

