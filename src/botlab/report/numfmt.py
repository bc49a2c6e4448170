"""How numbers read on the page (docs/report.md, "What the page contains").

A value on its own reads with four significant digits and no noise
(``format_cell(0.123456) == "0.1235"``, None and NaN as "—"); a table column
reads in one notation chosen from all of its numbers (``column_format``), so the
numbers line up: whole numbers as they are, else fixed-point with the same
decimals in every cell, or scientific with four significant digits when fixed
would take more than six digits or the values are outside 0.001..99999."""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Iterable

import numpy as np

__all__ = ["ColumnFormat", "column_format", "finite_or_none", "format_cell", "is_number", "MISSING"]

MISSING = "\u2014"  # em dash: undefined, not measured, or non-finite
SIGNIFICANT = 4
# A fixed-point column shows at least this many significant digits of its
# smallest value and at most MAX_FIXED_DIGITS digits of its largest one.
MIN_SIGNIFICANT_OF_SMALLEST = 2
MAX_FIXED_DIGITS = 6
# Magnitudes (floor(log10|x|)) fixed-point may show: 0.001 .. 99999.
FIXED_MAGNITUDES = range(-3, 5)


def is_number(value: object) -> bool:
    """Numbers are right-aligned; bools read as words, not numbers."""
    return isinstance(value, Real) and not isinstance(value, (bool, np.bool_))


def _strip(digits: str) -> str:
    return digits.rstrip("0").rstrip(".") if "." in digits else digits


def format_cell(value: object) -> str:
    if value is None:
        return MISSING
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, Integral):
        return str(int(value))
    if isinstance(value, Real):
        x = float(value)
        if not math.isfinite(x):
            return MISSING
        if x == 0.0:
            return "0"
        magnitude = math.floor(math.log10(abs(x)))
        if -3 <= magnitude < 5:
            return _strip(f"{x:.{max(0, SIGNIFICANT - 1 - magnitude)}f}")
        mantissa, exponent = f"{x:.{SIGNIFICANT - 1}e}".split("e")
        return f"{_strip(mantissa)}e{exponent}"
    return str(value)


def _magnitude(x: float) -> int:
    return math.floor(math.log10(abs(x)))


class ColumnFormat:
    """One notation for every number of a table column (module docstring).

    ``notation`` is "integer", "fixed" or "scientific"; ``decimals`` the digits
    after the point (of the mantissa, for scientific).  Calling it formats a
    cell: a number in the column's notation, anything else as ``format_cell``.
    """

    __slots__ = ("notation", "decimals")

    def __init__(self, notation: str, decimals: int = 0) -> None:
        if notation not in ("integer", "fixed", "scientific"):
            raise ValueError(f"unknown notation {notation!r}")
        self.notation = notation
        self.decimals = int(decimals)

    def __call__(self, value: object) -> str:
        if not is_number(value) or self.notation == "integer":
            return format_cell(value)
        x = float(value)
        if not math.isfinite(x):
            return MISSING
        if self.notation == "fixed":
            text = f"{x:.{self.decimals}f}"
        else:
            text = f"{x:.{self.decimals}e}"
        # -0.000 is 0: a sign on a zero would claim a direction nobody measured
        return text[1:] if text.startswith("-") and float(text) == 0.0 else text

    def __repr__(self) -> str:
        return f"ColumnFormat({self.notation!r}, {self.decimals})"


def column_format(values: Iterable[object]) -> ColumnFormat:
    """The notation of a column holding `values` (non-numbers are ignored)."""
    numbers = [v for v in values if is_number(v)]
    if all(isinstance(v, Integral) for v in numbers):
        return ColumnFormat("integer")
    floats = [float(v) for v in numbers]
    finite = [x for x in floats if math.isfinite(x)]
    nonzero = [x for x in finite if x != 0.0]
    if not nonzero:
        return ColumnFormat("fixed", 0)
    if all(x.is_integer() for x in finite) and max(abs(x) for x in finite) < 10.0 ** FIXED_MAGNITUDES.stop:
        return ColumnFormat("fixed", 0)  # whole numbers stored as floats: counts, round set-points
    low = min(_magnitude(x) for x in nonzero)
    high = max(_magnitude(x) for x in nonzero)
    decimals = max(0, SIGNIFICANT - 1 - high, MIN_SIGNIFICANT_OF_SMALLEST - 1 - low)
    if low in FIXED_MAGNITUDES and high in FIXED_MAGNITUDES and high + 1 + decimals <= MAX_FIXED_DIGITS:
        return ColumnFormat("fixed", decimals)
    return ColumnFormat("scientific", SIGNIFICANT - 1)


def finite_or_none(value: float | None) -> float | None:
    """A table cell or metric: the float, or None when undefined or not finite."""
    return None if value is None or not math.isfinite(value) else float(value)
