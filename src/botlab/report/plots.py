"""Generic plots: an experiment supplies data, a kind draws it as a PNG.

``PLOTTERS[kind](data) -> PNG bytes``; ``render_png(figure)`` looks the kind up
and names the figure in any error.  Data layouts are in docs/report.md.

Size: 7 x 3.5 in at 110 dpi, i.e. 770 x 385 px; a "timeseries" with n >= 2
stacked axes is 7 x 2.4n in (770 x 264n px).  matplotlib's object API with the
Agg canvas only: no pyplot, no global figure state, no display.

Speed (docs/report.md, "Speed"): a figure is laid out once from its axes'
tight boxes (``_fit_margins``: constrained layout's margins, without its
solver and the second draw ``savefig`` makes for it), drawn once, and its
opaque RGB pixels are encoded by Pillow.  The bytes depend on the figure's
data only, never on what was drawn before in the process.
"""

from __future__ import annotations

import io
import math
import pickle
import struct
from types import MappingProxyType
from typing import Any, Callable, Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.axes import Axes
from matplotlib.figure import Figure as MplFigure
from matplotlib.patches import Rectangle
from PIL import Image

from botlab.report.model import Figure

__all__ = ["DPI", "WIDTH_PX", "HEIGHT_PX", "STACKED_AXIS_PX", "PLOTTERS", "render_png", "png_size"]

DPI = 110
WIDTH_PX = 770          # 7 in
HEIGHT_PX = 385         # 3.5 in
STACKED_AXIS_PX = 264   # 2.4 in per axis of a stacked timeseries
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_LINESTYLES = {"solid": "-", "dashed": "--", "dotted": ":"}


def _inches(pixels: int) -> float:
    # Agg truncates size * dpi to whole pixels (2.4 * 3 * 110 gives 791.99...):
    # half a pixel more makes the truncation land on `pixels` exactly.
    return (pixels + 0.5) / DPI


# Constrained layout's default pad (3 pt) between the decorations and the
# canvas edge, and twice that between two stacked axes.
PAD_PX = 3 / 72 * DPI
# Where the axes start before _fit_margins measures them: typical final
# margins, so that the tick positions (which follow the axes' length in pixels)
# rarely change when the axes move to their measured place.
_START_PX = {"left": 62.0, "right": 5.0, "bottom": 52.0, "top": 5.0, "gap": 19.0}
_TEMPLATE_TICKS = 8  # ticks made ahead per axis (most use 6 to 9; more are made as needed): 12 cost 7 % more
_TEMPLATES: dict[int, tuple[MplFigure, bytes]] = {}  # n_axes -> a blank figure and its pickle, see _new_axes
PNG_COMPRESS_LEVEL = 4  # zlib: 6 (its default) costs 10 % more time for 0.5 % fewer bytes, 3 saves 1 ms for 8 % more


def _blank_figure(n_axes: int) -> MplFigure:
    height_px = HEIGHT_PX if n_axes == 1 else STACKED_AXIS_PX * n_axes
    # no layout engine: _fit_margins places the axes once they hold their data
    figure = MplFigure(figsize=(_inches(WIDTH_PX), _inches(height_px)), dpi=DPI)
    FigureCanvasAgg(figure)
    _set_margins(figure, n_axes, _START_PX["left"], _START_PX["right"], _START_PX["bottom"], _START_PX["top"],
                 _START_PX["gap"])
    for ax in figure.subplots(n_axes, 1, sharex=True, squeeze=False)[:, 0]:
        ax.xaxis.get_major_ticks(_TEMPLATE_TICKS)
        ax.yaxis.get_major_ticks(_TEMPLATE_TICKS)
    return figure


def _new_axes(n_axes: int = 1) -> tuple[MplFigure, list[Axes]]:
    """A blank figure of n_axes stacked axes (sharing x), from this process's template.

    Making the axes and their ticks is a fifth of a figure's time; a copy of a
    blank figure made once (pickled and unpickled) costs half of that.  Every
    figure starts from the same blank state, so its bytes never depend on what
    was drawn before (tests/test_report_plots.py checks them against a figure
    made from scratch)."""
    if n_axes not in _TEMPLATES:
        template = _blank_figure(n_axes)
        # The template stays alive: an unpickled transform keeps its parents
        # under the template's object ids, and were those ids reused by new
        # objects, a parent added later under the same id would replace one,
        # whose changes (the axes moved by _fit_margins) would then not reach
        # it: a label drawn where the axes were.
        _TEMPLATES[n_axes] = (template, pickle.dumps(template, pickle.HIGHEST_PROTOCOL))
    figure = pickle.loads(_TEMPLATES[n_axes][1])
    FigureCanvasAgg(figure)
    return figure, list(figure.axes)


def _set_margins(figure: MplFigure, n_axes: int, left_px: float, right_px: float, bottom_px: float,
                 top_px: float, gap_px: float) -> None:
    width_px, height_px = figure.canvas.get_width_height()
    axis_height_px = (height_px - top_px - bottom_px - (n_axes - 1) * gap_px) / n_axes
    figure.subplots_adjust(left=left_px / width_px, right=1 - right_px / width_px, bottom=bottom_px / height_px,
                           top=1 - top_px / height_px, hspace=gap_px / axis_height_px)


def _overhang_px(ax: Axes, renderer: Any) -> tuple[float, float, float, float]:
    """(left, right, bottom, top) px that `ax`'s decorations reach beyond its frame.

    What ``Axes.get_tightbbox(for_layout_only=True)`` measures (the axes' own
    tick labels, axis labels, offset texts, and the tick marks out of the
    frame), without the spines and legend it also visits: the spines recompute
    every tick (a third of the cost), the legend and lines lie inside the frame.
    """
    ax.apply_aspect()  # the data limits an equal aspect sets decide the ticks
    frame = ax.get_window_extent(renderer)
    x0, y0, x1, y1 = frame.x0, frame.y0, frame.x1, frame.y1
    for axis in (ax.xaxis, ax.yaxis):
        box = axis.get_tightbbox(renderer, for_layout_only=True)
        if box is not None:
            x0, y0, x1, y1 = min(x0, box.x0), min(y0, box.y0), max(x1, box.x1), max(y1, box.y1)
    # ticks point out of the bottom and left spines (matplotlib's default)
    tick_x_px = ax.xaxis.get_tick_padding() * DPI / 72 if ax.xaxis.get_ticklocs().size else 0.0
    tick_y_px = ax.yaxis.get_tick_padding() * DPI / 72 if ax.yaxis.get_ticklocs().size else 0.0
    return (max(frame.x0 - x0, tick_y_px), x1 - frame.x1, max(frame.y0 - y0, tick_x_px), y1 - frame.y1)


def _fit_margins(figure: MplFigure, passes: int = 1) -> None:
    """Margins that just hold the labels, as constrained layout chooses them.

    What each axes' decorations reach beyond its frame gives the margins, plus
    PAD_PX; stacked axes (top to bottom, one column) share the left and right
    margins and are PAD_PX * 2 apart beyond what hangs out between them.  One
    measurement instead of constrained layout's solver and its extra draw: the
    same axes positions within 1.5 px on the lab's figures.  The ticks it makes
    are the ones the draw then uses.  A second pass (as constrained layout
    makes) where labels sit at fixed data places that move with the axes'
    width: the rotated categories of bars.
    """
    renderer = figure.canvas.get_renderer()
    for _ in range(passes):
        overhang = [_overhang_px(ax, renderer) for ax in figure.axes]
        between = [overhang[k][2] + overhang[k + 1][3] for k in range(len(overhang) - 1)]
        _set_margins(figure, len(overhang), max(o[0] for o in overhang) + PAD_PX,
                     max(o[1] for o in overhang) + PAD_PX, overhang[-1][2] + PAD_PX, overhang[0][3] + PAD_PX,
                     max(between, default=0.0) + 2 * PAD_PX)


def _png(figure: MplFigure, layout_passes: int = 1) -> bytes:
    _fit_margins(figure, layout_passes)
    figure.canvas.draw()
    # The canvas is opaque (a white figure patch), so RGB loses nothing and is
    # 9 % smaller than RGBA.  Pillow writes no text chunks: no date, no
    # software name; the bytes depend on the pixels only.
    size = figure.canvas.get_width_height()
    rgba = Image.frombuffer("RGBA", size, figure.canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    buffer = io.BytesIO()
    rgba.convert("RGB").save(buffer, format="png", compress_level=PNG_COMPRESS_LEVEL, dpi=(DPI, DPI))
    return buffer.getvalue()


def png_size(png: bytes) -> tuple[int, int]:
    """(width, height) in pixels from a PNG's IHDR chunk."""
    if png[:8] != PNG_SIGNATURE or png[12:16] != b"IHDR":
        raise ValueError("not a PNG")
    return struct.unpack(">II", png[16:24])


def _req(data: Mapping[str, Any], key: str, where: str = "data") -> Any:
    if not isinstance(data, Mapping):
        raise ValueError(f"{where} must be an object, got {type(data).__name__}")
    if key not in data:
        raise ValueError(f"{where} has no key {key!r}")
    return data[key]


def _entries(data: Mapping[str, Any], key: str, required: bool = True) -> list[Mapping[str, Any]]:
    value = _req(data, key) if required else (data.get(key) or [])
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{key!r} must be a list, got {type(value).__name__}")
    return list(value)


def _vector(value: Any, where: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{where} must be a non-empty 1-D array, got shape {array.shape}")
    return array


def _pair(entry: Mapping[str, Any], xkey: str, ykey: str, where: str) -> tuple[np.ndarray, np.ndarray]:
    x = _vector(_req(entry, xkey, where), f"{where}.{xkey}")
    y = _vector(_req(entry, ykey, where), f"{where}.{ykey}")
    if x.shape != y.shape:
        raise ValueError(f"{where}: {xkey} has {x.size} samples, {ykey} has {y.size}")
    return x, y


def _linestyle(entry: Mapping[str, Any], where: str) -> str:
    style = entry.get("style", "solid")
    if style not in _LINESTYLES:
        raise ValueError(f"{where}.style must be one of {sorted(_LINESTYLES)}, got {style!r}")
    return _LINESTYLES[style]


def _finish(ax: Axes, xlabel: str | None, ylabel: str) -> None:
    if xlabel is not None:
        ax.set_xlabel(str(xlabel))
    ax.set_ylabel(str(ylabel))
    ax.grid(True, color="0.85", linewidth=0.6)
    ax.set_axisbelow(True)
    _, labels = ax.get_legend_handles_labels()
    if len(labels) >= 2:
        # an explicit loc: matplotlib warns when the default "best" is slow
        ax.legend(loc="best", fontsize="small", framealpha=0.85)


def _markers(ax: Axes, data: Mapping[str, Any]) -> None:
    for i, m in enumerate(_entries(data, "markers", required=False)):
        where = f"markers[{i}]"
        x = np.atleast_1d(np.asarray(_req(m, "x", where), dtype=float))
        y = np.atleast_1d(np.asarray(_req(m, "y", where), dtype=float))
        ax.plot(x, y, linestyle="none", marker=m.get("marker", "o"), markersize=7,
                color=m.get("color", "0.15"), label=m.get("label"), zorder=4)


def timeseries(data: Mapping[str, Any]) -> bytes:
    """Series against time; `axis` n stacks subplots sharing the time axis."""
    t = _vector(_req(data, "t"), "t")
    series = _entries(data, "series")
    if not series:
        raise ValueError("'series' is empty")
    ylabels = data.get("ylabels") or ([data["ylabel"]] if "ylabel" in data else None)
    if not ylabels:
        raise ValueError("data has no key 'ylabels' (one y-axis label with its unit per axis)")
    axis_of = [int(s.get("axis", 0)) for s in series]
    n_axes = max(axis_of) + 1
    if min(axis_of) < 0 or len(ylabels) != n_axes:
        raise ValueError(f"series use axes {sorted(set(axis_of))}, so 'ylabels' needs {n_axes} labels, "
                         f"it has {len(ylabels)}")
    figure, axes = _new_axes(n_axes)
    for i, (s, axis) in enumerate(zip(series, axis_of)):
        where = f"series[{i}]"
        ts = _vector(s["t"], f"{where}.t") if "t" in s else t
        y = _vector(_req(s, "y", where), f"{where}.y")
        if y.shape != ts.shape:
            raise ValueError(f"{where}: y has {y.size} samples, t has {ts.size}")
        axes[axis].plot(ts, y, linestyle=_linestyle(s, where), linewidth=1.3, label=s.get("label"))
    for ax, ylabel in zip(axes, ylabels):
        _finish(ax, None, ylabel)
    axes[-1].set_xlabel(str(data.get("xlabel", "time (s)")))
    return _png(figure)


def xy(data: Mapping[str, Any]) -> bytes:
    """Paths in the plane, over filled grey wall rectangles [x0, y0, x1, y1]."""
    figure, (ax,) = _new_axes()
    for k, wall in enumerate(_entries(data, "walls", required=False)):
        if len(wall) != 4:
            raise ValueError(f"walls[{k}] must be [x0, y0, x1, y1], got {wall!r}")
        x0, y0, x1, y1 = (float(v) for v in wall)
        ax.add_patch(Rectangle((min(x0, x1), min(y0, y1)), abs(x1 - x0), abs(y1 - y0),
                               facecolor="0.65", edgecolor="none", zorder=1,
                               label="walls" if k == 0 else None))
    for i, p in enumerate(_entries(data, "paths")):
        x, y = _pair(p, "x", "y", f"paths[{i}]")
        ax.plot(x, y, linestyle=_linestyle(p, f"paths[{i}]"), linewidth=1.4, label=p.get("label"), zorder=3)
    _markers(ax, data)
    if data.get("equal", True):
        ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, data.get("xlabel", "x (m)"), data.get("ylabel", "y (m)"))
    return _png(figure)


def scatter(data: Mapping[str, Any]) -> bytes:
    """Point clouds, e.g. UMBmark's clockwise and counter-clockwise end positions."""
    figure, (ax,) = _new_axes()
    for i, g in enumerate(_entries(data, "groups")):
        x, y = _pair(g, "x", "y", f"groups[{i}]")
        ax.scatter(x, y, marker=g.get("marker", "o"), s=22, label=g.get("label"), zorder=3)
    _markers(ax, data)
    if data.get("equal", False):
        ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, _req(data, "xlabel"), _req(data, "ylabel"))
    return _png(figure)


def calibration(data: Mapping[str, Any]) -> bytes:
    """Measured (speed, duty) points and fitted lines duty = slope * speed + intercept.

    The i-th line takes the colour of the i-th point group.
    """
    figure, (ax,) = _new_axes()
    for i, p in enumerate(_entries(data, "points")):
        speed, duty = _pair(p, "speed", "duty", f"points[{i}]")
        ax.plot(speed, duty, linestyle="none", marker="o", markersize=3.5, color=f"C{i}",
                label=p.get("label"), zorder=3)
    for i, line in enumerate(_entries(data, "lines", required=False)):
        where = f"lines[{i}]"
        slope, intercept, lo, hi = (float(_req(line, k, where))
                                    for k in ("slope", "intercept", "speed_min", "speed_max"))
        if not all(math.isfinite(v) for v in (slope, intercept, lo, hi)):
            raise ValueError(f"{where}: slope, intercept, speed_min and speed_max must be finite")
        speed = np.array([lo, hi])
        ax.plot(speed, slope * speed + intercept, linestyle=_linestyle(line, where), linewidth=1.4,
                color=f"C{i}", label=line.get("label"), zorder=2)
    _finish(ax, data.get("xlabel", "wheel speed (m/s)"), data.get("ylabel", "duty"))
    return _png(figure)


def bars(data: Mapping[str, Any]) -> bytes:
    """Grouped bars: one group per series, one slot per category; None is no bar."""
    categories = [str(c) for c in _req(data, "categories")]
    groups = _entries(data, "groups")
    if not categories or not groups:
        raise ValueError("'categories' and 'groups' must be non-empty")
    figure, (ax,) = _new_axes()
    slot = np.arange(len(categories), dtype=float)
    width = 0.8 / len(groups)
    for i, g in enumerate(groups):
        values = [math.nan if v is None else float(v) for v in _req(g, "values", f"groups[{i}]")]
        if len(values) != len(categories):
            raise ValueError(f"groups[{i}] has {len(values)} values for {len(categories)} categories")
        ax.bar(slot + (i - (len(groups) - 1) / 2) * width, values, width, label=g.get("label"), zorder=3)
    ax.axhline(0.0, color="0.3", linewidth=0.8, zorder=2)
    ax.set_xticks(slot, categories)
    ax.set_xlim(-0.5, len(categories) - 0.5)  # every slot keeps its place, drawn or not
    if sum(len(c) for c in categories) > 70:
        ax.tick_params(axis="x", labelrotation=25)
    _finish(ax, data.get("xlabel"), _req(data, "ylabel"))
    ax.grid(False, axis="x")
    return _png(figure, layout_passes=2)


PLOTTERS: Mapping[str, Callable[[Mapping[str, Any]], bytes]] = MappingProxyType({
    "timeseries": timeseries,
    "xy": xy,
    "scatter": scatter,
    "calibration": calibration,
    "bars": bars,
})


def render_png(figure: Figure) -> bytes:
    """The PNG of `figure`; a bad kind or bad data is a ValueError naming the figure."""
    plot = PLOTTERS.get(figure.kind)
    if plot is None:
        raise ValueError(f"figure {figure.name!r}: unknown kind {figure.kind!r} "
                         f"(known: {', '.join(PLOTTERS)})")
    try:
        return plot(figure.data)
    except (AttributeError, KeyError, TypeError, ValueError, IndexError) as error:
        raise ValueError(f"figure {figure.name!r} (kind {figure.kind!r}): {error}") from error
