"""The page reads well, measured in headless Chromium at a desktop's and a phone's width.

- the page never scrolls sideways: document.documentElement.scrollWidth <= the viewport;
- a table wider than the column scrolls inside its own box, and its caption stays whole
  and in view (outside that box);
- no number cell's text spans two lines (the text's client rects all share one line),
  nor a one-word cell's (mbot-105, frame-advanced: no break at the hyphen);
- numbers use one notation per column (checked on the HTML: fixed with the same
  decimals, or scientific with four significant digits).

The page is loaded as the srcdoc of an iframe of the width under test inside a wider
window (headless Chromium keeps a window at least 500 px wide, a phone is 390), with
every <details> opened so the metrics lists are measured too.  A checker script in
the page writes what it measured into the parent's <body data-result>, which
--dump-dom prints.  Two controls show the probes can fail: the same page with number
cells allowed to wrap, and with the table boxes not scrolling.

What the browser lays out is the browser's: every failure names the Chromium it
measured (`chromium --version`; the figures and the version they were measured in
are in docs/report.md).  The boxes that scroll must hold their tables whatever
their ancestors do, so the page is also measured inside layouts that size to their
content (a grid, a flex column, an inline-block, a float): what a browser whose
min-content rules differ, or a page that embeds the report, does to it.
"""

from __future__ import annotations

import html
import functools
import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from botlab.report import RunData, Section, Table, render_html
from botlab.report.render import CSP
from botlab.report.sample import sample_run

CHROMIUM = Path("/usr/bin/chromium")
DESKTOP_PX = 1400
PHONE_PX = 390

CHECKER = """<script>
window.addEventListener("load", () => {
  for (const d of document.querySelectorAll("details")) d.open = true;
  const viewport = window.innerWidth;
  const lines = element => {
    const range = document.createRange();
    range.selectNodeContents(element);
    const tops = Array.from(range.getClientRects()).filter(r => r.width > 0).map(r => Math.round(r.top));
    return new Set(tops).size;
  };
  const wrapped = Array.from(document.querySelectorAll("td.num, td.word")).filter(td => lines(td) > 1)
                       .map(td => td.textContent);
  const tables = Array.from(document.querySelectorAll("div.table")).map(figure => {
    const caption = figure.querySelector(":scope > p.caption").getBoundingClientRect();
    const box = figure.querySelector(":scope > .table-scroll");
    const table = box.querySelector("table").getBoundingClientRect();
    return {id: figure.id, captionLeft: caption.left, captionRight: caption.right,
            captionInBox: box.contains(figure.querySelector("p.caption")),
            boxLeft: box.getBoundingClientRect().left, boxRight: box.getBoundingClientRect().right,
            boxScrolls: box.scrollWidth > box.clientWidth, tableWidth: table.width};
  });
  parent.document.body.dataset.result = JSON.stringify({
    viewport, scrollWidth: document.documentElement.scrollWidth, wrapped, tables,
    numberCells: document.querySelectorAll("td.num").length,
  });
});
</script>"""


def wide_section() -> Section:
    """Tables as wide as the lab's widest: the calibration's 12 columns (its numbers
    are what broke over two lines) and UMBmark's 14, and long metrics keys."""
    calibration = Table(
        "Fitted calibration lines against the simulated robot's true lines (duty = slope * speed + intercept).",
        ["robot", "wheel", "direction", "slope (duty s/m)", "true slope (duty s/m)", "slope error (%)",
         "intercept (duty)", "true intercept (duty)", "intercept error (duty)", "R²", "points", "outliers dropped"],
        [["mbot-105", side, d, 1.4490 + k * 0.01, 1.4482 + k * 0.01, 0.05 - k * 0.02, 0.0922 - k * 0.184,
          0.0929 - k * 0.184, [-7.522e-04, -5.493e-04, -4.512e-04, 2.411e-04][k], "0.999931", 20, 0]
         for k, (side, d) in enumerate([("left", "forward"), ("left", "reverse"), ("right", "forward"),
                                        ("right", "reverse")])])
    umbmark = Table(
        "UMBmark: the corrections found, against the simulated plant's truth, and E_max,syst before and after.",
        ["robot", "E_d", "true E_d", "E_d error (%)", "E_b", "true E_b", "E_b error (%)", "Type A (deg per corner)",
         "Type B (deg per leg)", "E_max,syst before (m)", "E_max,syst after (m)", "improvement (x)",
         "distance scale", "true distance scale"],
        [[robot, 0.996123, 0.996201, -0.00783, 1.012345, 1.01229, 0.0054, -0.7123, 0.2011, 0.31234, 1.632e-04,
          1913.9, 0.99871, 0.99874] for robot in ("mbot-105", "mbot-26")])
    metrics = {f"frame-advanced:v={v}:truth": {"settling_time_s": 0.19 * v, "steady_state_error": -4.4e-05 * v}
               for v in (0.25, 0.5, 1.0)}
    metrics["a_very_long_metric_key_that_would_not_fit_a_phone_screen_at_all_when_left_unbroken"] = -7.522e-04
    return Section("wide", "Wide tables", paragraphs=["Tables as wide as the lab's."],
                   tables=[calibration, umbmark], metrics=metrics)


@pytest.fixture(scope="module")
def page() -> str:
    run = sample_run()
    run.sections.append(wide_section())
    return render_html(run)


@pytest.fixture(scope="module")
def lab_sections_page() -> str:
    """The lab's two widest sections drawn from real (short) runs: the
    calibration's table and UMBmark's, by the experiments' own section.py."""
    from botlab.experiments.calibrate.run import run_calibration
    from botlab.experiments.calibrate.section import calibration_section
    from botlab.experiments.registry import CALIBRATE, UMBMARK
    from botlab.experiments.umbmark.run import run_umbmark, true_corrections
    from botlab.experiments.umbmark.section import umbmark_section
    from botlab.robot.profile import load_profile
    from botlab.sim.robot import sim_robot_factory

    profile = load_profile("mbot-105")
    factory = sim_robot_factory(profile)
    calibration = run_calibration(factory, profile, seed=1)
    umbmark = run_umbmark(factory, profile, calibration.calibration, side_m=1.0, runs=1, seed=1)
    sections = [calibration_section(CALIBRATE, {profile.name: calibration}, {profile.name: profile.plant_motors}),
                umbmark_section(UMBMARK, [umbmark], {profile.name: true_corrections(profile, umbmark.factors_before)})]
    return render_html(RunData({"robot": profile.name}, sections))


@functools.cache
def chromium_version() -> str:
    """`Chromium 156.0.8078.159 built on Debian ...` as the browser says it (its
    wrapper script's shell noise goes to stderr)."""
    done = subprocess.run([str(CHROMIUM), "--version"], capture_output=True, text=True, timeout=60)
    return done.stdout.strip() or f"{CHROMIUM} (no version: {done.stderr.strip()[-200:]})"


def measure(page: str, width: int, tmp_path: Path, extra_css: str = "") -> dict:
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is not installed; `make chromium` installs Debian's chromium package")
    csp_tag = f'<meta http-equiv="Content-Security-Policy" content="{CSP}">\n'
    assert csp_tag in page
    inner = page.replace(csp_tag, "").replace("</style>", extra_css + "\n</style>").replace("</body>",
                                                                                          CHECKER + "</body>")
    outer = ('<!DOCTYPE html><html><head><meta charset="utf-8"></head><body style="margin:0">'
             f'<iframe style="border:0;width:{width}px;height:900px" srcdoc="{html.escape(inner, quote=True)}">'
             '</iframe></body></html>')
    probe = tmp_path / f"layout-{width}.html"
    probe.write_text(outer, encoding="utf-8")
    done = subprocess.run(
        [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars",
         f"--window-size={max(width, DESKTOP_PX) + 100},1000", f"--user-data-dir={tmp_path / 'profile'}",
         "--virtual-time-budget=5000", "--dump-dom", probe.as_uri()],
        capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    match = re.search(r'<body[^>]*\bdata-result="([^"]*)"', done.stdout)
    assert match, "the checker did not run: " + done.stdout[:500]
    result = json.loads(html.unescape(match.group(1)))
    result["chromium"] = chromium_version()
    assert result["viewport"] == width, result["chromium"]
    return result


def check_layout(result: dict, width: int) -> None:
    measured = f"at {width} px in {result['chromium']}"
    assert result["scrollWidth"] <= width, (f"the page scrolls sideways: scrollWidth {result['scrollWidth']} > "
                                            f"{width} {measured}; tables: {result['tables']}")
    assert result["numberCells"] > 50, measured
    assert result["wrapped"] == [], f"numbers (or one-word cells such as mbot-105) broken over two lines {measured}"
    for t in result["tables"]:
        assert not t["captionInBox"], (measured, t)
        # the caption whole, in view; the box fits the column
        assert t["captionLeft"] >= 0 and t["captionRight"] <= width + 0.5, (measured, t)
        assert t["boxLeft"] >= 0 and t["boxRight"] <= width + 0.5, (measured, t)


@pytest.mark.parametrize("width", [DESKTOP_PX, PHONE_PX])
def test_the_page_fits_its_width_and_numbers_stay_whole(page, tmp_path, width):
    result = measure(page, width, tmp_path)
    check_layout(result, width)
    scrolling = [t["id"] for t in result["tables"] if t["boxScrolls"]]
    if width == PHONE_PX:
        # the wide tables are wider than a phone: they scroll inside their own box
        assert {"table-3", "table-4"} <= set(scrolling), result["chromium"]
    else:
        assert "table-3" not in scrolling, result["chromium"]  # the calibration table fits a desktop's column


# Ancestors that size to their content: without containment the box's min-content
# width is its table's (949 px for the calibration's), and each of these grew the
# page to the widest table's 1,155 px at 390 (Chromium 156.0.8078.159).
CONTENT_SIZED = {
    "grid body": "body { display: grid; }",
    "grid main": "main { display: grid; }",
    "flex column, items at their width": "main { display: flex; flex-direction: column; align-items: flex-start; }",
    "inline-block sections": "section { display: inline-block; }",
    "floated tables": "div.table { float: left; }",
}


@pytest.mark.parametrize("embedding", CONTENT_SIZED.values(), ids=CONTENT_SIZED.keys())
def test_the_boxes_hold_their_tables_whatever_their_ancestors_do(page, tmp_path, embedding):
    result = measure(page, PHONE_PX, tmp_path, embedding)
    check_layout(result, PHONE_PX)
    boxes = {t["id"]: t for t in result["tables"]}
    assert boxes["table-3"]["boxScrolls"] and boxes["table-4"]["boxScrolls"], (result["chromium"], boxes)


@pytest.mark.parametrize("width", [DESKTOP_PX, PHONE_PX])
def test_the_labs_widest_tables_read_well(lab_sections_page, tmp_path, width):
    result = measure(lab_sections_page, width, tmp_path)
    check_layout(result, width)
    assert len(result["tables"]) == 3
    for columns in notations(lab_sections_page).values():
        assert all(len(column) == 1 for column in columns.values())


def test_the_probes_can_fail(page, tmp_path):
    """The same page with number cells allowed to wrap and boxes that do not scroll:
    the checks above must see it."""
    broken = measure(page, PHONE_PX, tmp_path, "td.num { white-space: normal; } .table-scroll { overflow: visible; }"
                                              " th, td { overflow-wrap: anywhere; }")
    assert broken["wrapped"], "a number that wraps was not seen"
    assert broken["scrollWidth"] > PHONE_PX or any(t["tableWidth"] > PHONE_PX for t in broken["tables"])


FIXED = re.compile(r"^-?\d+(?:\.(\d+))?$")
SCIENTIFIC = re.compile(r"^-?\d\.(\d{3})e[+-]\d{2}$")


def notations(page: str) -> dict[str, dict[int, set]]:
    """Per table id, per column index: the set of (notation, digits) of its number cells."""
    out = {}
    for ident, body in re.findall(r'<div class="table" id="(table-\d+)"(.*?)</table>', page, re.S):
        columns: dict[int, set] = {}
        for row in re.findall(r"<tr>(<td.*?)</tr>", body):
            for j, (cls, text) in enumerate(re.findall(r"<td(?: class=\"(num|word)\")?>([^<]*)</td>", row)):
                if cls != "num" or text == "\u2014":
                    continue
                if (m := SCIENTIFIC.match(text)):
                    columns.setdefault(j, set()).add(("scientific", len(m.group(1))))
                elif (m := FIXED.match(text)):
                    columns.setdefault(j, set()).add(("fixed", len(m.group(1) or "")))
                else:
                    columns.setdefault(j, set()).add(("other", text))
        out[ident] = columns
    return out


def test_numbers_use_one_notation_per_column(page):
    found = notations(page)
    assert len(found) == 2 + 2
    for ident, columns in found.items():
        for column in columns.values():
            assert len(column) == 1, (ident, column)
            assert next(iter(column))[0] != "other", (ident, column)
    # the wide tables: the intercept errors (1e-4 .. 1e-3) read scientific, the slopes fixed
    calibration = found["table-3"]
    assert calibration[3] == {("fixed", 3)}            # slope 1.449 .. 1.479: 4 significant digits
    assert calibration[8] == {("scientific", 3)}       # -7.522e-04 ...
    assert calibration[10] == {("fixed", 0)}           # points: whole numbers
    umbmark = found["table-4"]
    assert umbmark[1] == {("fixed", 4)}                # E_d 0.9961: 4 significant digits


def test_a_column_mixing_magnitudes_switches_to_scientific():
    # 0.0012 and 123.4 in fixed would need 0.0012 / 123.4000: 7 digits, so scientific
    table = Table("t", ["x"], [[0.0012], [123.4], [None], [0.0]])
    page = render_html(RunData({}, [Section("s", "S", tables=[table])]))
    cells = re.findall(r'<td class="num">([^<]*)</td>', page)
    assert cells == ["1.200e-03", "1.234e+02", "\u2014", "0.000e+00"]
    assert float(cells[1]) == pytest.approx(123.4) and float(cells[0]) == pytest.approx(0.0012)


def test_fixed_columns_share_their_decimals():
    values = [0.1236, 1.5, -0.0924, 0.0]
    page = render_html(RunData({}, [Section("s", "S", tables=[Table("t", ["x"], [[v] for v in values])])]))
    cells = re.findall(r'<td class="num">([^<]*)</td>', page)
    assert cells == ["0.124", "1.500", "-0.092", "0.000"]
    assert all(abs(float(c) - v) <= 0.0005 for c, v in zip(cells, values))


def test_a_negative_zero_reads_as_zero():
    page = render_html(RunData({}, [Section("s", "S", tables=[Table("t", ["x"], [[-0.0], [2.5]])])]))
    assert re.findall(r'<td class="num">([^<]*)</td>', page) == ["0.000", "2.500"]


def test_integer_columns_stay_integers():
    table = Table("t", ["n", "big"], [[3, 123456789], [np.int64(12), 7]])
    page = render_html(RunData({}, [Section("s", "S", tables=[table])]))
    assert re.findall(r'<td class="num">([^<]*)</td>', page) == ["3", "123456789", "12", "7"]
