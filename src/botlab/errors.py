"""Errors that commands and experiments share."""

from __future__ import annotations

from typing import Any


class ExperimentFailed(Exception):
    """The experiment ran to its end but did not reach its goal (a maze not
    completed, a lab section failed).  `result` is still the whole result:
    the CLI prints it (--json) and exits 1."""

    def __init__(self, message: str, result: Any) -> None:
        super().__init__(message)
        self.result = result


class RobotCapabilityError(ValueError):
    """The robot lacks an optional capability the experiment needs (fault
    injection on a real robot): refused before anything is driven."""
