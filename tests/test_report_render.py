"""The page: numbering, escaping, notices, numbers, and nothing from the network."""

import base64
import re

import pytest

from botlab.report import Figure, RunData, Section, Table, render_html
from botlab.report.numfmt import format_cell
from botlab.report.plots import png_size
from botlab.report.sample import sample_run


@pytest.fixture(scope="module")
def sample():
    run = sample_run()
    return run, render_html(run)


def section_html(page: str, key: str) -> str:
    match = re.search(rf'<section id="sec-{key}"[^>]*>(.*?)</section>', page, re.S)
    assert match, key
    return match.group(1)


def test_figures_are_numbered_across_the_page_in_order(sample):
    run, page = sample
    captions = [f.caption for s in run.sections for f in s.figures]
    assert len(captions) == 5
    found = re.findall(r'<figcaption><span class="label">Fig\. (\d+)\.</span> (.*?)</figcaption>', page)
    assert found == [(str(n), c) for n, c in enumerate(captions, start=1)]
    assert page.count("<figure ") == page.count("<img ") == 5


def test_tables_are_numbered_in_order_with_captions(sample):
    run, page = sample
    captions = [t.caption for s in run.sections for t in s.tables]
    found = re.findall(r'<div class="table" id="table-(\d+)" role="figure" aria-labelledby="table-\d+-caption">\n'
                       r'<p class="caption" id="table-(\d+)-caption"><span class="label">Table (\d+)\.</span> '
                       r'(.*?)</p>', page)
    assert found == [(str(n), str(n), str(n), c) for n, c in enumerate(captions, start=1)]
    assert len(found) == 2
    # the caption is outside the box that scrolls; the box and the table name it
    for n in ("1", "2"):
        assert (f'</p>\n<div class="table-scroll" role="region" aria-labelledby="table-{n}-caption" '
                f'tabindex="0"><table aria-labelledby="table-{n}-caption">') in page


def test_images_are_inline_pngs_with_their_true_size(sample):
    _, page = sample
    images = re.findall(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)" width="(\d+)" height="(\d+)"', page)
    assert len(images) == 5
    for b64, width, height in images:
        assert png_size(base64.b64decode(b64)) == (int(width), int(height))


def test_sections_in_the_given_order_with_a_contents_list(sample):
    run, page = sample
    keys = re.findall(r'<section id="sec-([^"]+)"', page)
    assert keys == [s.key for s in run.sections]
    toc = re.findall(r'<li><a href="#sec-([^"]+)">([^<]+)</a>', page)
    assert toc == [(s.key, s.title) for s in run.sections]
    headings = re.findall(r"<h2>(\d+)\. ([^<]+)</h2>", page)
    assert headings == [(str(n), s.title) for n, s in enumerate(run.sections, start=1)]


def test_a_not_built_section_is_shown_with_a_notice(sample):
    _, page = sample
    maze = section_html(page, "maze")
    assert '<p class="notice"><strong>Not built yet.</strong></p>' in maze
    assert "This experiment is not built yet, so this run has no results for it." in maze
    assert re.search(r'href="#sec-maze">Maze drive</a> <span class="status">\(not built yet\)</span>', page)


def test_notices_without_paragraphs_carry_the_stock_text():
    run = RunData({}, [Section("a", "A", status="not_built"), Section("b", "B", status="failed")])
    page = render_html(run)
    assert "This experiment is not part of botlab yet" in section_html(page, "a")
    assert '<p class="notice failed"><strong>Failed.</strong> This experiment raised an error' in \
        section_html(page, "b")


def test_header_shows_the_meta(sample):
    run, page = sample
    header = page[page.index("<header>"):page.index("</header>")]
    for label, value in [("robot", "mbot-105"), ("botlab version", run.meta["botlab_version"]), ("seed", "1"),
                         ("date (UTC)", "2024-05-01T12:00:00+00:00"), ("run time", "17.46 s")]:
        assert f"<dt>{label}</dt><dd>{value}</dd>" in header  # 4.21 + 1.5 + 2.75 + 9 = 17.46
    assert "<h1>botlab report: mbot-105</h1>" in header
    toml = run.meta["profile_toml"]
    assert "<details" in header and 'name = "mbot-105"' in toml
    assert "<pre>" + toml.replace('"', "&quot;").replace("'", "&#x27;") + "</pre>" in header


def test_render_is_deterministic_and_the_date_comes_from_meta(sample):
    run, page = sample
    assert render_html(sample_run()) == page
    run.meta["date_utc"] = "1999-12-31T23:59:59+00:00"
    later = render_html(run)
    assert "1999-12-31T23:59:59+00:00" in later and "2024-05-01T12:00:00+00:00" not in later


def test_all_text_is_escaped():
    evil = "<script>alert(1)</script> & \"quoted\""
    figure = Figure("f", evil, "bars", {"categories": ["a"], "groups": [{"values": [1.0]}], "ylabel": "y (m)"})
    table = Table(evil, [evil], [[evil]], notes=evil)
    run = RunData({"robot": evil, "profile_toml": evil, "command_line": evil},
                  [Section("s", evil, paragraphs=[evil], tables=[table], figures=[figure],
                           metrics={"k": evil})])
    page = render_html(run)
    assert "<script" not in page.lower()
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; &quot;quoted&quot;" in page
    # where the text goes: <title>, <h1>, robot, command, profile <pre>, contents, <h2>,
    # paragraph, table caption, header cell, body cell, table notes, img alt, figcaption, metric
    escaped = "&lt;script&gt;alert(1)&lt;/script&gt; &amp; &quot;quoted&quot;"
    assert page.count(escaped) == 15
    for before in ["<title>botlab report: ", "<h1>botlab report: ", "<dt>robot</dt><dd>", "<code>", "<pre>",
                   '<a href="#sec-s">', "<h2>1. ", "<p>", '<span class="label">Table 1.</span> ',
                   '<th scope="col">', "<td>", '<p class="table-notes">', 'alt="',
                   '<span class="label">Fig. 1.</span> ', "<tr><td>k</td><td>"]:
        assert before + escaped in page, before


def test_number_cells_are_formatted_and_right_aligned():
    table = Table("t", ["name", "rise time (s)", "count", "flag", "gain"],
                  [["a", 0.123456, 3, True, 0.5], ["b", None, 12, False, 1.25], ["c", 12345.6, None, None, 2.0]])
    page = render_html(RunData({}, [Section("s", "S", tables=[table])]))
    head = re.findall(r"<th scope=\"col\"( class=\"num\")?>([^<]+)</th>", page)
    assert head == [("", "name"), (' class="num"', "rise time (s)"), (' class="num"', "count"), ("", "flag"),
                    (' class="num"', "gain")]
    rows = re.findall(r"<tr>(<td.*?)</tr>", page)
    # 0.1235 and 12346 in one column: fixed would need 7 digits, so both scientific;
    # 0.5 .. 2: fixed, 4 significant digits on the largest (3 decimals)
    assert rows[0] == ('<td>a</td><td class="num">1.235e-01</td><td class="num">3</td><td>yes</td>'
                       '<td class="num">0.500</td>')
    assert rows[1] == ('<td>b</td><td class="num">\u2014</td><td class="num">12</td><td>no</td>'
                       '<td class="num">1.250</td>')
    assert rows[2] == ('<td>c</td><td class="num">1.235e+04</td><td class="num">\u2014</td><td>\u2014</td>'
                       '<td class="num">2.000</td>')


@pytest.mark.parametrize("value, text", [
    (0.123456, "0.1235"), (1.5, "1.5"), (2.0, "2"), (-0.0924, "-0.0924"), (12345.6, "12346"),
    (99999.4, "99999"), (123456.0, "1.235e+05"), (0.001, "0.001"), (0.00012345, "1.234e-04"),
    (2.5e-05, "2.5e-05"), (0.0, "0"), (-0.0, "0"), (9.99996, "10"), (7, "7"), (-12, "-12"),
    (None, "\u2014"), (float("nan"), "\u2014"), (float("inf"), "\u2014"), (True, "yes"), ("text", "text"),
])
def test_format_cell(value, text):
    assert format_cell(value) == text


def test_no_network_anywhere(sample):
    _, page = sample
    attributes = re.findall(r'\b(?:src|href)\s*=\s*"([^"]*)"', page)
    assert len(attributes) >= 10
    assert all(not a.lower().startswith(("http:", "https:", "//")) for a in attributes)
    assert "http://" not in page and "https://" not in page
    assert "<script" not in page and "<link" not in page and "@import" not in page and "url(" not in page
    assert "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:;" in page


def test_footer_says_how_to_re_render(sample):
    _, page = sample
    footer = page[page.index("<footer>"):page.index("</footer>")]
    assert "<code>botlab report --from DIR</code>" in footer


def test_section_metrics_are_listed(sample):
    _, page = sample
    step = section_html(page, "step")
    assert '<tr><td>rise_time_s</td><td class="num">0.1758</td></tr>' in step
    assert '<tr><td>settling_time_s</td><td class="num">\u2014</td></tr>' in step
    calibrate = section_html(page, "calibrate")
    assert '<tr><td>left.forward.r2</td><td class="num">0.9993</td></tr>' in calibrate


def test_a_figure_that_cannot_be_drawn_fails_the_render_naming_it():
    run = RunData({}, [Section("s", "S", figures=[Figure("bad", "c", "pie", {})])])
    with pytest.raises(ValueError, match="figure 'bad': unknown kind 'pie'"):
        render_html(run)
