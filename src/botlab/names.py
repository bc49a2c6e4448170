"""One spelling for every named value botlab takes or prints.

Values are lower-case words joined by '-': drive modes (frame-advanced),
controllers (turn-drive), integrators (exact-arc), IMU faults
(never-starts).  The same spelling is used by the CLI, the profile, the
calibration file and the JSON output.  '_' is read as '-' everywhere, so a
profile written as ``gains_preset = "frame_advanced"`` still loads; what
botlab writes and lists is always the '-' spelling.
"""

from __future__ import annotations

import argparse
from typing import Callable, Iterable


def spelling(value: str) -> str:
    """The one spelling of a name: 'Frame_Advanced' -> 'frame-advanced'."""
    return str(value).strip().lower().replace("_", "-")


def spelled(names: Iterable[str]) -> tuple[str, ...]:
    return tuple(spelling(n) for n in names)


def parse_choice(value: str, choices: Iterable[str], what: str) -> str:
    """`value` in the spelling of `choices`, or a ValueError listing them."""
    choices = tuple(choices)
    key = spelling(value)
    for choice in choices:
        if spelling(choice) == key:
            return choice
    raise ValueError(f"unknown {what} {value!r}; valid: {', '.join(choices)}")


def cli_choice(choices: Iterable[str]) -> Callable[[str], str]:
    """An argparse `type` that accepts either spelling and returns the one
    of `choices`; with choices=... argparse then lists the valid values."""
    choices = tuple(choices)

    def parse(value: str) -> str:
        try:
            return parse_choice(value, choices, "value")
        except ValueError:
            return value  # argparse's own choices check reports it, listing them
    parse.__name__ = "choice"
    return parse


def add_choice_argument(parser: argparse.ArgumentParser, flag: str, choices: Iterable[str], **kwargs) -> None:
    """An option whose value is one of `choices`, either spelling accepted,
    the valid values shown in --help."""
    choices = tuple(choices)
    parser.add_argument(flag, type=cli_choice(choices), choices=choices, **kwargs)
