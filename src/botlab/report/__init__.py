"""The lab's report: run data in, one offline HTML page (plus metrics.json) out.

Experiments build ``Section``s of paragraphs, ``Table``s and ``Figure``s (data
only; ``kind`` picks a generic plot), the lab collects them in a ``RunData``
and calls ``write_report``; a single command's ``--html FILE`` writes the same
page with ``write_page``.  ``botlab report --from DIR`` draws the page again
from the saved data; ``botlab report --from-lcmlog FILE`` draws one from an
lcm-logger file (``botlab.report.lcmlog``).  Formats and plot data layouts: docs/report.md.
"""

from botlab.report.model import STATUSES, Figure, RunData, Section, Table, new_meta
from botlab.report.plots import PLOTTERS, render_png
from botlab.report.render import render_html
from botlab.report.store import RunDataError, load_run, save_run
from botlab.report.write import metrics_document, rerender, write_page, write_report

__all__ = [
    "STATUSES", "Table", "Figure", "Section", "RunData", "new_meta",
    "PLOTTERS", "render_png", "render_html",
    "RunDataError", "save_run", "load_run",
    "metrics_document", "write_page", "write_report", "rerender",
]
