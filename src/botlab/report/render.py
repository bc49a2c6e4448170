"""The report page: one self-contained HTML file that reads offline.

Figures are PNGs inlined as data: URLs, the stylesheet is inline, there is no
script, and a Content-Security-Policy forbids the page to load anything else.
The output depends only on the RunData (the date comes from its meta), so the
same run renders to the same bytes.  The figures are drawn first, all at once
(``botlab.report.parallel``: on every core), then the page is assembled.
"""

from __future__ import annotations

import base64
import json
from html import escape
from typing import Any, Iterator

from botlab.report.model import RunData, Section, Table
from botlab.report.numfmt import MISSING, column_format, format_cell, is_number
from botlab.report.parallel import render_pngs
from botlab.report.plots import png_size
from botlab.report.style import CSS

__all__ = ["render_html", "CSP"]

# Inline styles and data: images only; nothing from the network, no script.
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"
_NUM = ' class="num"'
_WORD = ' class="word"'
_WORD_MAX = 24  # longer words may break rather than widen their column

_NOTICE = {
    "not_built": ("Not built yet.", "This experiment is not part of botlab yet; the section stays on "
                  "the page so it is clear what is missing."),
    "not_run": ("Not run.", "This run could not do this experiment on its robot; the reason follows."),
    "failed": ("Failed.", "This experiment raised an error in this run; its results are missing and "
               "the other sections are unaffected."),
}


def _e(value: Any) -> str:
    return escape(str(value), quote=True)


def _meta_text(meta: dict[str, Any], key: str) -> str:
    value = meta.get(key)
    return MISSING if value is None or value == "" else str(value)


def _header(meta: dict[str, Any], title: str) -> Iterator[str]:
    robot = _meta_text(meta, "robot")
    yield f"<header>\n<h1>{_e(title)}</h1>\n<dl class=\"meta\">"
    durations = meta.get("durations_s") or {}
    total = sum(v for v in durations.values() if isinstance(v, (int, float))) if durations else None
    rows = [("robot", robot), ("botlab version", _meta_text(meta, "botlab_version")),
            ("seed", _meta_text(meta, "seed")), ("date (UTC)", _meta_text(meta, "date_utc")),
            ("command", _meta_text(meta, "command_line")), ("profile", _meta_text(meta, "profile_path"))]
    if meta.get("source"):
        rows.append(("source", str(meta["source"])))  # what the page was drawn from, e.g. an LCM log
    if total is not None:
        rows.append(("run time", f"{format_cell(float(total))} s"))
    for label, value in rows:
        inner = f"<code>{_e(value)}</code>" if label == "command" and value != MISSING else _e(value)
        yield f"<dt>{_e(label)}</dt><dd>{inner}</dd>"
    yield "</dl>"
    toml = meta.get("profile_toml")
    if toml:
        yield (f"<details class=\"profile\"><summary>Robot profile (TOML) — {_e(_meta_text(meta, 'profile_path'))}"
               f"</summary>\n<pre>{_e(toml)}</pre></details>")
    yield "</header>"


def _toc(run: RunData) -> Iterator[str]:
    durations = run.meta.get("durations_s") or {}
    yield "<nav aria-label=\"Contents\">\n<h2>Contents</h2>\n<ol>"
    for s in run.sections:
        extra = ""
        if s.status != "done":
            extra += f" <span class=\"status\">({_e(_NOTICE[s.status][0].rstrip('.').lower())})</span>"
        seconds = durations.get(s.key)
        if isinstance(seconds, (int, float)) and s.status == "done":
            extra += f" <span class=\"duration\">{_e(format_cell(float(seconds)))} s</span>"
        yield f"<li><a href=\"#sec-{_e(s.key)}\">{_e(s.title)}</a>{extra}</li>"
    yield "</ol>\n</nav>"


def _cell(text: str, numeric: bool) -> str:
    if numeric:
        return f"<td{_NUM}>{_e(text)}</td>"
    # one word (a robot's name, frame-advanced) never breaks at its hyphen
    word = len(text) <= _WORD_MAX and " " not in text and ("-" in text or "/" in text)
    return f"<td{_WORD if word else ''}>{_e(text)}</td>"


def _table(table: Table, number: int) -> Iterator[str]:
    # The caption sits outside the box that scrolls, so a table wider than the
    # column scrolls inside its box and its caption stays readable in place.
    numeric = [all(is_number(row[j]) or row[j] is None for row in table.rows) and
               any(is_number(row[j]) for row in table.rows) for j in range(len(table.columns))]
    formats = [column_format(row[j] for row in table.rows) for j in range(len(table.columns))]
    ident = f"table-{number}"
    yield (f"<div class=\"table\" id=\"{ident}\" role=\"figure\" aria-labelledby=\"{ident}-caption\">\n"
           f"<p class=\"caption\" id=\"{ident}-caption\"><span class=\"label\">Table {number}.</span> "
           f"{_e(table.caption)}</p>\n"
           f"<div class=\"table-scroll\" role=\"region\" aria-labelledby=\"{ident}-caption\" tabindex=\"0\">"
           f"<table aria-labelledby=\"{ident}-caption\">")
    head = "".join(f"<th scope=\"col\"{_NUM if numeric[j] else ''}>{_e(c)}</th>"
                   for j, c in enumerate(table.columns))
    yield f"<thead><tr>{head}</tr></thead>\n<tbody>"
    for row in table.rows:
        cells = "".join(_cell(formats[j](v), numeric[j]) for j, v in enumerate(row))
        yield f"<tr>{cells}</tr>"
    yield "</tbody></table></div>"
    if table.notes:
        yield f"<p class=\"table-notes\">{_e(table.notes)}</p>"
    yield "</div>"


def _flatten(value: Any, prefix: str) -> Iterator[tuple[str, Any]]:
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _flatten(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        yield prefix, value


def _metric_text(value: Any) -> str:
    if isinstance(value, list):
        if all(not isinstance(v, (list, dict)) for v in value):
            return ", ".join(format_cell(v) for v in value)
        return json.dumps(value)
    return format_cell(value)


def _metrics(section: Section) -> Iterator[str]:
    if not section.metrics:
        return
    yield (f"<details class=\"metrics\"><summary>Metrics of this section (metrics.json, "
           f"key \"{_e(section.key)}\")</summary>\n<div class=\"table-scroll\"><table class=\"metrics\"><tbody>")
    for key, value in _flatten(section.metrics, ""):
        cls = _NUM if is_number(value) or value is None else ""
        yield f"<tr><td>{_e(key)}</td><td{cls}>{_e(_metric_text(value))}</td></tr>"
    yield "</tbody></table></div></details>"


class _Counter:
    def __init__(self) -> None:
        self.figures = 0
        self.tables = 0


def _section(section: Section, number: int, count: _Counter, pngs: Iterator[bytes]) -> Iterator[str]:
    yield f"<section id=\"sec-{_e(section.key)}\" class=\"status-{_e(section.status)}\">"
    yield f"<h2>{number}. {_e(section.title)}</h2>"
    if section.status in _NOTICE:
        label, text = _NOTICE[section.status]
        cls = "notice failed" if section.status == "failed" else "notice"
        # the section's own paragraphs say what is missing; the stock text only when it has none
        text = "" if section.paragraphs else " " + _e(text)
        yield f"<p class=\"{cls}\"><strong>{_e(label)}</strong>{text}</p>"
    for paragraph in section.paragraphs:
        yield f"<p>{_e(paragraph)}</p>"
    for table in section.tables:
        count.tables += 1
        yield from _table(table, count.tables)
    for figure in section.figures:
        count.figures += 1
        png = next(pngs)  # drawn beforehand, in this order
        width, height = png_size(png)
        src = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
        yield (f"<figure id=\"fig-{count.figures}\"><img src=\"{src}\" width=\"{width}\" height=\"{height}\" "
               f"alt=\"{_e(figure.caption)}\">\n<figcaption><span class=\"label\">Fig. {count.figures}.</span> "
               f"{_e(figure.caption)}</figcaption></figure>")
    yield from _metrics(section)
    yield "</section>"


_NUMBERS_NOTE = (f"<p>In a table, each column's numbers share one notation: the same decimals, or scientific "
                 f"with four significant digits; elsewhere numbers show four significant digits. {MISSING} "
                 "marks a value that is undefined (for example a response that never settled).</p>")


def _footer(meta: dict[str, Any], standalone: bool) -> Iterator[str]:
    version = _e(_meta_text(meta, "botlab_version"))
    if standalone:
        # --html FILE of a command: the page is all that was written
        yield ("<footer>\n<p>Written by botlab " + version + " for this one run (command above); no run data "
               "was saved with it, so running the command again, with the same seed, draws it again. "
               "<code>--json</code> prints its numbers.</p>\n" + _NUMBERS_NOTE + "\n</footer>")
        return
    yield ("<footer>\n<p>Written by botlab " + version + " from the run's saved "
           "data (<code>run.json</code>, <code>arrays.npz</code>; the numbers are also in "
           "<code>metrics.json</code>). To re-render this page without re-running anything: "
           "<code>botlab report --from DIR</code>, where DIR is the directory that holds it.</p>\n"
           + _NUMBERS_NOTE + "\n</footer>")


def render_html(run: RunData, *, standalone: bool = False, workers: int | None = None) -> str:
    """The whole page as a string; deterministic in `run`.

    standalone: the page is written on its own (a command's ``--html FILE``),
    not in a report directory with the run data; only the footer differs.
    workers: processes drawing the figures (``render_pngs``; None: one per
    core when there are enough figures); the page is the same for any."""
    pngs = iter(render_pngs([f for s in run.sections for f in s.figures], workers))
    count = _Counter()
    robot = _meta_text(run.meta, "robot")
    title = str(run.meta.get("title") or f"botlab report: {robot}")
    parts = [
        "<!DOCTYPE html>",
        "<html lang=\"en\">",
        "<head>",
        "<meta charset=\"utf-8\">",
        f"<meta http-equiv=\"Content-Security-Policy\" content=\"{CSP}\">",
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">",
        f"<meta name=\"generator\" content=\"botlab {_e(_meta_text(run.meta, 'botlab_version'))}\">",
        f"<title>{_e(title)}</title>",
        f"<style>\n{CSS}\n</style>",
        "</head>",
        "<body>",
        *_header(run.meta, title),
        *_toc(run),
        "<main>",
    ]
    for number, section in enumerate(run.sections, start=1):
        parts.extend(_section(section, number, count, pngs))
    parts += ["</main>", *_footer(run.meta, standalone), "</body>", "</html>", ""]
    return "\n".join(parts)
