"""What a board running botlab's own image says about itself: its BOTLAB_STATUS
(topic 240, core's mbot_board.h; a stock board never sends one), read into
the line botlab prints when it connects and the ``board`` object of a
command's --json.  docs/mbot.md, "botlab's board topics"."""

from __future__ import annotations

from typing import Any, Mapping

from botlab import _core
from botlab.names import spelling


def _name(enum: Any, value: Any) -> str:
    """The spelled name of a status code ("botlab-fram"), or the number as
    text when this host does not know it (a newer image)."""
    try:
        return spelling(enum(int(value)).name)
    except (ValueError, TypeError):
        return str(value)


def version_text(status: Mapping[str, Any]) -> str:
    """'0.1.0' of a status's (major, minor, patch)."""
    return ".".join(str(int(part)) for part in status["version"])


def version_line(status: Mapping[str, Any]) -> str:
    """The line botlab prints on stderr when a botlab board first reports."""
    commit = status.get("commit") or "unknown"
    return f"botlab: the board runs botlab-mbot {version_text(status)} (commit {commit})"


def refusal_name(code: Any) -> str:
    """The name of a last_refusal code ("calibration")."""
    return _name(_core.MbotRefusal, code)


def calibration_source_name(code: Any) -> str:
    """The name of a calibration_source code ("botlab-fram")."""
    return _name(_core.MbotCalibrationSource, code)


def board_summary(status: Mapping[str, Any]) -> dict[str, Any]:
    """The ``board`` object of a command's --json ``link``: the status's
    fields, the version as text and the codes with their names beside them."""
    summary = {key: value for key, value in status.items() if key != "version"}
    summary.update(
        version=version_text(status),
        calibration_source_name=calibration_source_name(status.get("calibration_source")),
        last_refusal_name=refusal_name(status.get("last_refusal")),
        stopped_by_name=_name(_core.MbotStop, status.get("stopped_by")),
    )
    return {"version": summary.pop("version"), "commit": summary.pop("commit", ""), **summary}
