"""Least-squares fit of the calibration line duty = slope * speed + intercept.

Only the points where the wheel moved enter the fit, and the sums are divided
by the number of those points.  (The MBot firmware's fit skips the still points
but divides by the full count, which biases the intercept; see the facts file.)

Rubbing wheels (MBot #26) slow a step now and then: such a point sits off the
line.  With `reject_outliers`, points whose residual exceeds 3 robust standard
deviations (1.4826 * median absolute deviation, at least `min_sigma_duty`) are
dropped and the line refitted, until none is dropped.

With n moving points (v_i, d_i):
    slope     = (n S_vd - S_v S_d) / (n S_vv - S_v^2)
    intercept = (S_d - slope S_v) / n
    r2        = 1 - sum (d_i - slope v_i - intercept)^2 / sum (d_i - mean d)^2
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


#: The least r2 a calibration line is kept with (docs/calibration.md, "Fit
#: quality").  A sweep's points lie on the motor's line: on the simulator the
#: worst of 80 lines (mbot-105 and mbot-26, whose wheels rub, seeds 1-10) has
#: r2 0.99997, a residual RMS of about 0.0005 duty.  Over a sweep of duty
#: 0.1-1 (variance 0.075) r2 = 0.99 is a residual RMS of sqrt(0.01 * 0.075) =
#: 0.027 duty, 50 times that: room for a real robot's noisier encoders, and far
#: above a line the measurement broke (a link that lost its frames fitted r2
#: 0.728, slope 0.86 for 1.52).
MIN_R2 = 0.99


@dataclass(frozen=True)
class LineFit:
    slope: float          # duty per m/s
    intercept: float      # duty
    r2: float
    n_points: int         # points where the wheel moved (and that the fit kept)
    deadband_duty: float  # smallest |duty| at which the wheel moved (signed like the direction)
    n_rejected: int = 0   # outliers dropped

    @property
    def poor(self) -> bool:
        """A line below the quality a sweep gives (MIN_R2): not to be used."""
        return not self.r2 >= MIN_R2


def fit_line(speed_m_s: ArrayLike, duty: ArrayLike, min_speed_m_s: float = 1e-3,
             reject_outliers: bool = False, min_sigma_duty: float = 0.002) -> LineFit:
    """Fits duty = slope * speed + intercept on the points with |speed| > min_speed_m_s."""
    speed = np.asarray(speed_m_s, dtype=float)
    duty = np.asarray(duty, dtype=float)
    if speed.shape != duty.shape or speed.ndim != 1:
        raise ValueError("speed and duty must be 1-D arrays of the same length")
    moved = np.abs(speed) > min_speed_m_s
    v, d = speed[moved], duty[moved]
    deadband = float(d[np.argmin(np.abs(d))]) if d.size else 0.0
    fit = _least_squares(v, d, speed.size, deadband)
    rejected = 0
    while reject_outliers and fit.n_points > 3:
        residual = d - (fit.slope * v + fit.intercept)
        sigma = max(1.4826 * float(np.median(np.abs(residual - np.median(residual)))), min_sigma_duty)
        keep = np.abs(residual) <= 3.0 * sigma
        if keep.all() or keep.sum() < 3:
            break
        rejected += int((~keep).sum())
        v, d = v[keep], d[keep]
        fit = _least_squares(v, d, speed.size, deadband)
    return LineFit(fit.slope, fit.intercept, fit.r2, fit.n_points, deadband, rejected)


def _least_squares(v: np.ndarray, d: np.ndarray, n_all: int, deadband: float) -> LineFit:
    n = int(v.size)
    if n < 2:
        raise ValueError(f"only {n} of {n_all} points moved the wheel: cannot fit a line")
    s_v, s_d = v.sum(), d.sum()
    denominator = n * np.dot(v, v) - s_v**2
    # Equal speeds give a denominator of rounding noise, not always <= 0 (0.01 m/s
    # three times: +1e-19, and a slope of 32): compare the speeds themselves.
    if not np.ptp(v) > 0.0 or denominator <= 0.0:
        raise ValueError("all moving points have the same speed: cannot fit a line")
    slope = (n * np.dot(v, d) - s_v * s_d) / denominator
    intercept = (s_d - slope * s_v) / n
    residual = d - (slope * v + intercept)
    total = np.sum((d - d.mean()) ** 2)
    r2 = 1.0 - float(np.dot(residual, residual) / total) if total > 0 else 1.0
    return LineFit(float(slope), float(intercept), r2, n, deadband)


def firmware_fit(speed_m_s: ArrayLike, duty: ArrayLike) -> tuple[float, float]:
    """The MBot firmware's fit, kept to show its bias: still points are skipped
    in the sums, but every sum is divided by the full count N."""
    speed = np.asarray(speed_m_s, dtype=float)
    duty = np.asarray(duty, dtype=float)
    moved = speed != 0.0
    n_all = speed.size
    v, d = speed[moved], duty[moved]
    mean_v, mean_d = v.sum() / n_all, d.sum() / n_all
    mean_vv, mean_vd = np.dot(v, v) / n_all, np.dot(v, d) / n_all
    slope = (mean_vd - mean_v * mean_d) / (mean_vv - mean_v**2)
    return float(slope), float(mean_d - slope * mean_v)
