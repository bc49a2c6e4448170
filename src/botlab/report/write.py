"""Writing a report directory: run data, the page and metrics.json, all or nothing.

A report directory holds run.json + arrays.npz (the saved run, see
``botlab.report.store``), index.html (the page) and metrics.json
(``{"meta": meta without the profile text, "<section key>": metrics, ...}``).
The page is always drawn from the saved data read back, so a later
``botlab report --from DIR`` gives the same bytes.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from botlab.atomic import atomic_directory, atomic_write_bytes, atomic_write_text
from botlab.report.model import RunData, Section
from botlab.report.render import render_html
from botlab.report.store import RUN_JSON, jsonable, load_run, save_run

__all__ = ["INDEX_HTML", "METRICS_JSON", "metrics_document", "write_page", "write_report", "rerender"]

INDEX_HTML = "index.html"
METRICS_JSON = "metrics.json"
# Files that belong to the run itself; extra files may not take these names.
_OWN_FILES = frozenset({RUN_JSON, "arrays.npz", INDEX_HTML, METRICS_JSON})


def metrics_document(run: RunData) -> dict[str, Any]:
    """metrics.json: the run's meta (profile text left out; each section's status
    added as meta.section_status) and each section's metrics under its key."""
    meta = {k: v for k, v in run.meta.items() if k != "profile_toml"}
    meta["section_status"] = {s.key: s.status for s in run.sections}
    doc: dict[str, Any] = {"meta": meta}
    for s in run.sections:
        doc[s.key] = s.metrics
    return jsonable(doc, "metrics")


def _metrics_text(run: RunData) -> str:
    return json.dumps(metrics_document(run), indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def check_replaceable(out_dir: Path) -> None:
    """Never swap away a directory that is not a report (think `--out ~`)."""
    if out_dir.is_dir() and any(out_dir.iterdir()) and not (out_dir / RUN_JSON).is_file():
        raise ValueError(f"{out_dir}: not empty and holds no {RUN_JSON}, so it is not a botlab report "
                         f"directory; refusing to replace it (choose another --out)")


def write_page(path: str | os.PathLike[str], sections: Sequence[Section], meta: Mapping[str, Any], *,
               standalone: bool = False, workers: int | None = None) -> Path:
    """Render the page of `sections` under `meta` and write it to `path` atomically.

    The one way a page is written: the lab's report directory (index.html,
    through ``write_report``), ``botlab report`` and a command's ``--html
    FILE`` (standalone=True: a page on its own, without run data beside it).
    Everything is rendered before the file is touched; on any error the old
    file stays as it was.  `workers`: processes drawing the figures (see
    ``render_html``); the bytes are the same for any.
    """
    html = render_html(RunData(dict(meta), list(sections)), standalone=standalone, workers=workers)
    return atomic_write_text(path, html)


def write_report(run: RunData, out_dir: str | os.PathLike[str],
                 extra_files: Mapping[str, bytes | str] | None = None, *, workers: int | None = None) -> Path:
    """Write the report directory `out_dir` atomically; returns the index.html path.

    `extra_files` (name -> content) are written alongside, e.g. a calibration
    file the run produced.  An existing `out_dir` is replaced as a whole, and
    only if it is empty or a previous report; on any error it is left as it was.
    """
    final = Path(out_dir)
    check_replaceable(final)
    extra = dict(extra_files or {})
    for name in extra:
        if name in _OWN_FILES or Path(name).name != name or name.startswith("."):
            raise ValueError(f"extra file name {name!r} must be a plain file name other than "
                             f"{sorted(_OWN_FILES)}")
    with atomic_directory(final) as tmp:
        save_run(run, tmp)
        saved = load_run(tmp)
        for name, content in extra.items():
            data = content.encode("utf-8") if isinstance(content, str) else content
            atomic_write_bytes(tmp / name, data)
        atomic_write_text(tmp / METRICS_JSON, _metrics_text(saved))
        write_page(tmp / INDEX_HTML, saved.sections, saved.meta, workers=workers)
    return final / INDEX_HTML


def rerender(source_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str] | None = None
             ) -> tuple[RunData, Path]:
    """Draw index.html and metrics.json again from `source_dir`'s saved run.

    In place (out_dir None or the same directory) only those two files are
    replaced, each atomically, so everything else in the directory stays.
    Elsewhere, a complete report directory is written: the run data, the other
    plain files of `source_dir` (not its subdirectories), the page and metrics.
    """
    source = Path(source_dir)
    run = load_run(source)
    target = source if out_dir is None else Path(out_dir)
    same = target.exists() and os.path.samefile(source, target)
    if not same:
        extra = {p.name: p.read_bytes() for p in sorted(source.iterdir())
                 if p.is_file() and p.name not in _OWN_FILES and not p.name.startswith(".")}
        return run, write_report(run, target, extra)
    metrics = _metrics_text(run)  # everything that can fail before anything is replaced
    index = write_page(source / INDEX_HTML, run.sections, run.meta)
    atomic_write_text(source / METRICS_JSON, metrics)
    return run, index
