"""Step-response metrics (pure functions over arrays).

Definitions, for a step from 0 to the set-point r applied at t[0]:
- rise time: from the first crossing of 10 % of r to the first crossing of 90 %
  (linear interpolation between samples);
- overshoot: 100 * (peak - r) / r in the direction of r, at least 0;
- settling time: time after t[0] from which |y - r| stays within 2 % of |r|
  (the last exit from the band, interpolated; 0 when it never leaves it);
- steady-state error: r minus the mean of y over the last `tail_fraction` of
  the record, in r's unit;
- IAE  = integral of |r - y| dt;   ITAE = integral of (t - t0) |r - y| dt
  (trapezoidal rule).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

#: the settling band, a fraction of |r| ("settling (2 %)" in the report's figures)
SETTLING_BAND = 0.02


@dataclass(frozen=True)
class StepMetrics:
    rise_time_s: float
    overshoot_pct: float
    settling_time_s: float
    steady_state_error: float
    iae: float
    itae: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def derivative(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """dy/dt on samples at uneven times: np.gradient(y, t)'s values (second
    order inside, first order at the ends), without its generality's cost
    (a step's true-velocity metrics take this thousands of times)."""
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    if y.size < 2:
        return np.gradient(y, t) if y.size else y.copy()
    h = t[1:] - t[:-1]
    out = np.empty_like(y)
    out[0] = (y[1] - y[0]) / h[0]
    out[-1] = (y[-1] - y[-2]) / h[-1]
    if y.size > 2:
        h0, h1 = h[:-1], h[1:]  # the spacing before and after each inner sample
        h0_2, h1_2 = h0 * h0, h1 * h1
        out[1:-1] = (h0_2 * y[2:] - h1_2 * y[:-2] + (h1_2 - h0_2) * y[1:-1]) / (h0 * h1 * (h0 + h1))
    return out


def _first_crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """First time y reaches `level` (y normalised so the step is upwards)."""
    k = int((y >= level).argmax())
    if not y[k] >= level:  # argmax of all-False is 0
        return math.nan
    if k == 0:
        return float(t[0])
    y0, y1 = y[k - 1], y[k]
    return float(t[k - 1] + (level - y0) / (y1 - y0) * (t[k] - t[k - 1]))


def rise_time(t: np.ndarray, y_norm: np.ndarray, low: float = 0.1, high: float = 0.9) -> float:
    return _first_crossing(t, y_norm, high) - _first_crossing(t, y_norm, low)


def settling_time(t: np.ndarray, y_norm: np.ndarray, band: float = SETTLING_BAND) -> float:
    """Time from t[0] after which |y_norm - 1| <= band for good; nan if never settled."""
    outside = np.abs(y_norm - 1.0) > band
    k = outside.size - 1 - int(outside[::-1].argmax())  # the last sample outside the band
    if not outside[k]:
        return 0.0
    if k == len(t) - 1:
        return math.nan
    # interpolate where the error re-enters the band between samples k and k+1
    e0, e1 = abs(y_norm[k] - 1.0), abs(y_norm[k + 1] - 1.0)
    frac = (e0 - band) / (e0 - e1) if e0 != e1 else 1.0
    return float(t[k] + frac * (t[k + 1] - t[k]) - t[0])


def step_metrics(t: ArrayLike, y: ArrayLike, setpoint: float, tail_fraction: float = 0.2,
                 band: float = SETTLING_BAND) -> StepMetrics:
    """Metrics of the response y(t) to a step of size `setpoint` at t[0]."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or t.size < 2:
        raise ValueError("t and y must be 1-D arrays of the same length (at least 2 samples)")
    if setpoint == 0.0 or not math.isfinite(setpoint):
        raise ValueError(f"setpoint must be finite and non-zero, got {setpoint}")
    if not 0.0 < tail_fraction <= 1.0:
        raise ValueError(f"tail_fraction must be in (0, 1], got {tail_fraction}")
    y_norm = y / setpoint
    abs_error = np.abs(setpoint - y)
    tail = y[int(math.floor((1.0 - tail_fraction) * y.size)):]
    peak = float(y_norm.max())
    dt = t[1:] - t[:-1]
    return StepMetrics(
        rise_time_s=rise_time(t, y_norm),
        overshoot_pct=max(0.0, 100.0 * (peak - 1.0)),
        settling_time_s=settling_time(t, y_norm, band),
        steady_state_error=float(setpoint - tail.sum() / tail.size),
        iae=_trapezoid(abs_error, dt),
        itae=_trapezoid((t - t[0]) * abs_error, dt),
    )


def _trapezoid(f: np.ndarray, dt: np.ndarray) -> float:
    """np.trapezoid(f, t) with dt = diff(t), in one dot product."""
    return 0.5 * float(dt.dot(f[1:] + f[:-1]))


@dataclass(frozen=True)
class StraightDrift:
    """How far a straight run left its line, from its start pose to its end pose:
    the heading change (end minus start, rad, counter-clockwise positive) and the
    cross-track offset (the end point's distance left of the start pose's
    heading line, m; docs/lab.md, "Metric definitions")."""

    heading_change_rad: float
    cross_track_m: float


def straight_drift(x_m: ArrayLike, y_m: ArrayLike, heading_unwrapped_rad: ArrayLike) -> StraightDrift:
    """StraightDrift of the path from its first sample to its last."""
    x, y, h = (np.asarray(a, dtype=float) for a in (x_m, y_m, heading_unwrapped_rad))
    if x.ndim != 1 or x.size < 2 or x.shape != y.shape or x.shape != h.shape:
        raise ValueError("x_m, y_m and heading_unwrapped_rad must be 1-D arrays of one length (at least 2 samples)")
    dx, dy = x[-1] - x[0], y[-1] - y[0]
    return StraightDrift(heading_change_rad=float(h[-1] - h[0]),
                         cross_track_m=float(-math.sin(h[0]) * dx + math.cos(h[0]) * dy))
