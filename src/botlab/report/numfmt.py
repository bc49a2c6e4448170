"""How numbers read on the page: four significant digits, no noise.

    format_cell(0.123456) == "0.1235"     format_cell(1.5) == "1.5"
    format_cell(12345.6)  == "12346"      format_cell(2.5e-05) == "2.5e-05"
    format_cell(None) == format_cell(float("nan")) == "—"   (undefined)
"""

from __future__ import annotations

import math
from numbers import Integral, Real

import numpy as np

__all__ = ["finite_or_none", "format_cell", "is_number", "MISSING"]

MISSING = "\u2014"  # em dash: undefined, not measured, or non-finite
SIGNIFICANT = 4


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


def finite_or_none(value: float | None) -> float | None:
    """A table cell or metric: the float, or None when undefined or not finite."""
    return None if value is None or not math.isfinite(value) else float(value)
