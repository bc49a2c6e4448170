"""The generic plots: real PNGs of the documented size that show the data."""

import io

import matplotlib.image
import numpy as np
import pytest

from botlab.report import PLOTTERS, Figure, render_png
from botlab.report.plots import png_size
from botlab.report.sample import sample_run

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# 7 in x 3.5 in at 110 dpi
WIDTH_PX, HEIGHT_PX = 770, 385
# matplotlib's first colour, C0 = #1f77b4
C0 = np.array([0x1F, 0x77, 0xB4]) / 255.0


def sample_figures():
    return {f.kind + ":" + f.name: f for s in sample_run().sections for f in s.figures}


def decoded(png: bytes) -> np.ndarray:
    return matplotlib.image.imread(io.BytesIO(png), format="png")


def c0_pixels(png: bytes) -> int:
    rgb = decoded(png)[..., :3]
    return int(np.sum(np.all(np.abs(rgb - C0) < 0.02, axis=-1)))


def test_every_kind_is_in_the_sample():
    assert {f.kind for f in sample_figures().values()} == set(PLOTTERS) == \
        {"timeseries", "xy", "scatter", "calibration", "bars"}


@pytest.mark.parametrize("key", sorted(sample_figures()))
def test_each_kind_is_a_png_of_the_documented_size_showing_its_data(key):
    figure = sample_figures()[key]
    png = render_png(figure)
    assert png[:8] == PNG_SIGNATURE
    # IHDR: bytes 16..24 are big-endian width and height
    width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    stacked_axes = len(figure.data.get("ylabels", [])) if figure.kind == "timeseries" else 1
    expected_height = HEIGHT_PX if stacked_axes == 1 else round(2.4 * stacked_axes * 110)
    assert (width, height) == (WIDTH_PX, expected_height)
    assert decoded(png).shape[:2] == (height, width)  # the file decodes to that size
    assert c0_pixels(png) > 40  # the first series was drawn in its colour


def test_stacked_timeseries_is_taller_per_axis():
    t = np.linspace(0, 1, 11)
    for n_axes, height in [(1, 385), (2, 528), (3, 792)]:  # 3.5 in; then 2.4 in per axis * 110 dpi
        data = {"t": t, "ylabels": [f"y{k} (m)" for k in range(n_axes)],
                "series": [{"label": f"s{k}", "y": t * k, "axis": k} for k in range(n_axes)]}
        assert png_size(render_png(Figure("f", "c", "timeseries", data))) == (770, height)


def test_same_data_same_bytes_and_other_data_other_bytes():
    t = np.linspace(0, 1, 50)
    one = {"t": t, "ylabels": ["speed (m/s)"], "series": [{"label": "v", "y": t}]}
    other = {"t": t, "ylabels": ["speed (m/s)"], "series": [{"label": "v", "y": t ** 2}]}
    a = render_png(Figure("f", "c", "timeseries", one))
    assert render_png(Figure("f", "c", "timeseries", one)) == a
    assert render_png(Figure("f", "c", "timeseries", other)) != a


def test_a_series_with_nothing_to_draw_leaves_no_c0_pixels():
    # the pixel probe is real: an all-NaN first series draws nothing in C0
    t = np.linspace(0, 1, 20)
    data = {"t": t, "ylabels": ["y (m)"], "series": [{"y": np.full(20, np.nan)}, {"y": t}]}  # no legend
    assert c0_pixels(render_png(Figure("f", "c", "timeseries", data))) == 0


def test_bars_skip_missing_values():
    one_bar = {"categories": ["a", "b"], "groups": [{"label": "g", "values": [1.0, None]}], "ylabel": "e (m)"}
    two_bars = {"categories": ["a", "b"], "groups": [{"label": "g", "values": [1.0, 1.0]}], "ylabel": "e (m)"}
    # same height, so the second bar doubles the C0 area
    n1 = c0_pixels(render_png(Figure("b", "c", "bars", one_bar)))
    n2 = c0_pixels(render_png(Figure("b", "c", "bars", two_bars)))
    assert n1 > 1000 and n2 == pytest.approx(2 * n1, rel=0.05)


def test_unknown_kind_names_the_figure_and_the_known_kinds():
    with pytest.raises(ValueError, match="figure 'fig7': unknown kind 'pie' "
                                         r"\(known: timeseries, xy, scatter, calibration, bars\)"):
        render_png(Figure("fig7", "c", "pie", {}))


@pytest.mark.parametrize("kind, data, message", [
    ("timeseries", {"series": []}, "data has no key 't'"),
    ("timeseries", {"t": [0, 1], "ylabels": ["y (m)"], "series": [{"y": [1, 2, 3]}]},
     "series[0]: y has 3 samples, t has 2"),
    ("timeseries", {"t": [0, 1], "ylabels": ["y (m)"], "series": [{"y": [1, 2], "axis": 1}]},
     "'ylabels' needs 2 labels, it has 1"),
    ("timeseries", {"t": [0, 1], "ylabels": ["y (m)"], "series": [{"y": [1, 2], "style": "wavy"}]},
     "series[0].style must be one of"),
    ("xy", {"paths": [{"x": [0, 1], "y": [0]}]}, "paths[0]: x has 2 samples, y has 1"),
    ("xy", {"paths": [], "walls": [[0, 0, 1]]}, "walls[0] must be [x0, y0, x1, y1]"),
    ("scatter", {"groups": [{"x": [0], "y": [0]}], "xlabel": "x (m)"}, "data has no key 'ylabel'"),
    ("calibration", {"points": [], "lines": [{"slope": 1, "intercept": 0, "speed_min": 0}]},
     "lines[0] has no key 'speed_max'"),
    ("bars", {"categories": ["a"], "groups": [{"values": [1, 2]}], "ylabel": "e (m)"},
     "groups[0] has 2 values for 1 categories"),
])
def test_bad_data_names_the_figure_and_the_fault(kind, data, message):
    with pytest.raises(ValueError) as info:
        render_png(Figure("broken", "c", kind, data))
    text = str(info.value)
    assert text.startswith(f"figure 'broken' (kind '{kind}'): ")
    assert message in text


# --- layout and speed (docs/report.md, "Speed") ---

def _drawn(figure):
    """render_png's matplotlib figure, kept: every plot ends in plots._png."""
    from botlab.report import plots

    kept = []
    original = plots._png

    def keep(mpl_figure, **options):
        kept.append(mpl_figure)
        return original(mpl_figure, **options)

    plots._png = keep
    try:
        png = render_png(figure)
    finally:
        plots._png = original
    return kept[0], png


def _awkward_figures():
    """Figures whose labels reach far: long negative tick labels, an offset
    text (1e-6 and +1e4 scales), rotated bar categories, a stacked trio."""
    t = np.linspace(0, 1, 60)
    tiny = [{"label": "a", "y": 1e-6 * t}, {"label": "b", "y": -2e-6 * t}]
    yield Figure("offset", "c", "timeseries", {"t": t, "ylabels": ["tiny (m)"], "series": tiny})
    yield Figure("shifted", "c", "timeseries", {"t": 1e4 + t, "ylabels": ["big (m)"], "xlabel": "clock (s)",
                                                "series": [{"y": -123456.7 + t}]})
    yield Figure("trio", "c", "timeseries", {"t": t, "ylabels": ["a (m)", "b (rad)", "c (V)"],
                                             "series": [{"y": -1000 * t, "axis": 0}, {"y": t, "axis": 1},
                                                        {"y": 12 - t, "axis": 2}]})
    yield Figure("rotated", "c", "bars", {"categories": [f"category number {k} with a long name" for k in range(4)],
                                          "groups": [{"values": [1.0, -2.0, 3.0, None]}], "ylabel": "e (m)"})
    yield Figure("maze", "c", "xy", {"paths": [{"x": [-3.0, 8.0], "y": [-0.2, 4.6]}], "walls": [[0, 0, 5.5, 0.1]]})
    yield from sample_figures().values()


@pytest.mark.parametrize("figure", list(_awkward_figures()), ids=lambda f: f.name)
def test_every_label_is_inside_the_canvas_with_constrained_layouts_margins(figure):
    mpl_figure, png = _drawn(figure)
    renderer = mpl_figure.canvas.get_renderer()
    width, height = png_size(png)
    # everything drawn, legends and labels included, measured by matplotlib after the draw
    ink = mpl_figure.get_tightbbox(renderer).transformed(mpl_figure.dpi_scale_trans)
    assert ink.x0 >= 0 and ink.y0 >= 0 and ink.x1 <= width and ink.y1 <= height
    # and the margins are tight: the labels come to within a pad or two of each edge,
    # as constrained layout (3 pt pad) puts them
    pad_px = 3 / 72 * 110
    assert ink.x0 <= 2.5 * pad_px and ink.y0 <= 2.5 * pad_px
    assert width - ink.x1 <= 2.5 * pad_px and height - ink.y1 <= 2.5 * pad_px


def test_stacked_axes_share_their_frame_edges_and_do_not_overlap():
    figure = next(f for f in _awkward_figures() if f.name == "trio")
    mpl_figure, _ = _drawn(figure)
    renderer = mpl_figure.canvas.get_renderer()
    frames = [ax.get_window_extent(renderer) for ax in mpl_figure.axes]
    assert len({round(b.x0, 6) for b in frames}) == 1 and len({round(b.x1, 6) for b in frames}) == 1
    assert len({round(b.height, 6) for b in frames}) == 1  # equal heights
    for upper, lower in zip(mpl_figure.axes, mpl_figure.axes[1:]):
        # the upper axes' decorations (tick marks) end above the lower one's (tick labels, offset text)
        assert upper.get_tightbbox(renderer).y0 > lower.get_tightbbox(renderer).y1


def test_a_figure_from_the_template_is_byte_identical_to_one_made_from_scratch(monkeypatch):
    from botlab.report import plots

    figures = list(_awkward_figures())
    templated = [render_png(f) for f in figures]
    templated_reversed = [render_png(f) for f in reversed(figures)][::-1]

    def from_scratch(n_axes=1):
        mpl_figure = plots._blank_figure(n_axes)
        return mpl_figure, list(mpl_figure.axes)
    monkeypatch.setattr(plots, "_new_axes", from_scratch)
    assert [render_png(f) for f in figures] == templated  # the template changes nothing
    assert templated_reversed == templated                # nor does what was drawn before


def test_the_png_is_opaque_rgb_with_no_text_chunks():
    png = render_png(next(iter(sample_figures().values())))
    assert png[25] == 2  # IHDR colour type 2: RGB (the canvas is opaque), 8 bits
    assert png[24] == 8
    for chunk in (b"tEXt", b"zTXt", b"iTXt", b"tIME"):
        assert chunk not in png  # no date, no software name: the bytes are the pixels'


def test_a_figure_copied_from_the_template_names_its_transforms_parents_by_live_ids():
    # An unpickled transform keeps its parents under the ids they had when the
    # template was pickled.  Were the template freed, a new object could take
    # one of those ids and, made a parent under it, replace the old parent,
    # which would stop hearing of changes (the axes moved by the layout): a
    # label drawn at the old place, once in a few thousand figures.
    import gc

    from matplotlib.transforms import TransformNode

    from botlab.report import plots

    plots._TEMPLATES.clear()
    copies = [plots._new_axes(n_axes) for n_axes in (1, 2)]
    gc.collect()
    nodes = [o for o in gc.get_objects() if isinstance(o, TransformNode)]
    live = {id(o) for o in nodes}
    stale = [k for node in nodes for k in node._parents if k not in live]
    assert stale == [] and len(copies) == 2
