"""What a lab run hands the report: sections of paragraphs, tables and figures.

Experiments build these plain dataclasses; nothing here draws or writes.  A
figure carries only data (JSON values and numpy arrays) and a `kind` that
names one of the generic plots in ``botlab.report.plots``.
"""

from __future__ import annotations

import math
import re
import shlex
from dataclasses import dataclass, field
from datetime import datetime, timezone
from os import PathLike
from pathlib import Path
from typing import Any, Literal, Sequence

import numpy as np

__all__ = ["STATUSES", "Table", "Figure", "Section", "RunData", "new_meta", "check_id"]

STATUSES = ("done", "not_built", "not_run", "failed")
Status = Literal["done", "not_built", "not_run", "failed"]
Cell = str | float | int | None

# Section keys and figure names become array keys, file names and HTML ids.
_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
# metrics.json puts the run's meta next to the sections' metrics.
RESERVED_SECTION_KEYS = ("meta",)


def check_id(value: object, what: str) -> str:
    if not isinstance(value, str) or not _ID.match(value):
        raise ValueError(f"{what} must be a file-safe id (letters, digits, '_', '-', '.'; "
                         f"starting with a letter or digit), got {value!r}")
    return value


def _is_cell(value: object) -> bool:
    if value is None or isinstance(value, (str, int, float)):
        return True
    return isinstance(value, np.generic) and value.dtype.kind in "biuf"


@dataclass
class Table:
    """A table; each column header carries its unit, e.g. "rise time (s)"."""

    caption: str
    columns: list[str]
    rows: list[list[Cell]]
    notes: str = ""

    def __post_init__(self) -> None:
        if not self.columns or not all(isinstance(c, str) for c in self.columns):
            raise ValueError(f"table {self.caption!r}: columns must be a non-empty list of strings")
        for i, row in enumerate(self.rows):
            if len(row) != len(self.columns):
                raise ValueError(f"table {self.caption!r}: row {i} has {len(row)} cells, "
                                 f"the header has {len(self.columns)}")
            for j, cell in enumerate(row):
                if not _is_cell(cell):
                    raise ValueError(f"table {self.caption!r}: row {i} column {j} is a "
                                     f"{type(cell).__name__}; cells are str, int, float or None")


@dataclass
class Figure:
    """Data for one plot; `kind` picks the plot ("timeseries", "xy", ...)."""

    name: str
    caption: str
    kind: str
    data: dict[str, Any]

    def __post_init__(self) -> None:
        check_id(self.name, "figure name")
        if not isinstance(self.data, dict):
            raise ValueError(f"figure {self.name!r}: data must be a dict")


@dataclass
class Section:
    """One part of the page, in the order the run lists them."""

    key: str
    title: str
    status: Status = "done"
    paragraphs: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_id(self.key, "section key")
        if self.key in RESERVED_SECTION_KEYS:
            raise ValueError(f"section key {self.key!r} is reserved (metrics.json uses it)")
        if self.status not in STATUSES:
            raise ValueError(f"section {self.key!r}: status must be one of {STATUSES}, got {self.status!r}")
        names = [f.name for f in self.figures]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"section {self.key!r}: figure names repeat: {duplicates}")

    @classmethod
    def not_built(cls, key: str, title: str, what: str = "") -> Section:
        """A placeholder the page shows (never drops) until the experiment exists."""
        text = "This experiment is not built yet, so this run has no results for it."
        return cls(key, title, "not_built", [text + (f" {what}" if what else "")])

    @classmethod
    def not_run(cls, key: str, title: str, why: str) -> Section:
        """An experiment this run could not do (a link's robot, not the simulator): why."""
        return cls(key, title, "not_run", [why])

    @classmethod
    def failed(cls, key: str, title: str, error: BaseException | str) -> Section:
        """The experiment raised: the page says so and keeps the other sections."""
        message = error if isinstance(error, str) else f"{type(error).__name__}: {error}"
        return cls(key, title, "failed", [f"This experiment failed in this run: {message}"])


@dataclass
class RunData:
    """Everything the page is drawn from; `meta` is described in docs/report.md."""

    meta: dict[str, Any]
    sections: list[Section]

    def __post_init__(self) -> None:
        if not isinstance(self.meta, dict):
            raise ValueError("run meta must be a dict")
        keys = [s.key for s in self.sections]
        duplicates = sorted({k for k in keys if keys.count(k) > 1})
        if duplicates:
            raise ValueError(f"section keys repeat: {duplicates}")

    def section(self, key: str) -> Section:
        for s in self.sections:
            if s.key == key:
                return s
        raise KeyError(key)


def new_meta(robot: str, profile_path: str | PathLike[str], seed: int,
             command_line: str | Sequence[str], durations_s: dict[str, float] | None = None,
             now: datetime | None = None) -> dict[str, Any]:
    """The meta of a run started now (or at `now`), with the profile's text copied in.

    The date is taken once here and stored, so re-rendering never changes it.
    """
    from botlab import __version__

    path = Path(profile_path)
    when = (now or datetime.now(timezone.utc)).astimezone(timezone.utc)
    if not isinstance(command_line, str):
        command_line = shlex.join(command_line)
    durations = {str(k): float(v) for k, v in (durations_s or {}).items()}
    for key, seconds in durations.items():
        if not math.isfinite(seconds) or seconds < 0:
            raise ValueError(f"duration of {key!r} must be finite and >= 0, got {seconds}")
    return {
        "robot": robot,
        "profile_path": str(path),
        "profile_toml": path.read_text(encoding="utf-8"),
        "botlab_version": __version__,
        "seed": int(seed),
        "date_utc": when.isoformat(timespec="seconds"),
        "command_line": command_line,
        "durations_s": durations,
    }
