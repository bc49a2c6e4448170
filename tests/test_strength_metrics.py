"""botlab.metrics on piecewise-linear responses, sampled on uneven time grids
that do not start at 0 (issue 9, from the mutation run: the interpolations and
the t[0] offsets were not pinned down).

Linear interpolation is exact on a piecewise-linear signal whose corners are
samples, so every expected value below is exact arithmetic, worked out in the
comments; the grid is uneven so that taking a neighbouring sample or interval
changes the answer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.metrics import rise_time, settling_time, step_metrics

# t0 = 2: every time is measured from it.  Uneven steps.
T = np.array([2.0, 2.1, 2.3, 2.4, 2.7, 2.8, 3.2, 3.5, 4.0, 4.2, 5.0])


def ramp_then_flat(t, t_end, peak=1.0):
    """0 at T[0] rising linearly to `peak` at t_end, then flat (corners on samples)."""
    return np.where(t < t_end, peak * (t - t[0]) / (t_end - t[0]), peak)


def test_first_crossings_interpolate_within_the_right_interval():
    # y rises from 0 at t = 2 to 1 at t = 3.2: y = (t - 2) / 1.2.  10 % at t = 2.12
    # (between samples 2.1 and 2.3), 90 % at t = 3.08 (between 2.8 and 3.2): rise 0.96 s.
    y = ramp_then_flat(T, 3.2)
    assert rise_time(T, y) == pytest.approx(3.08 - 2.12, abs=1e-12)
    assert rise_time(T, y, low=0.5, high=0.75) == pytest.approx(0.3, abs=1e-12)   # 2.6 .. 2.9


def test_a_response_already_above_the_level_crosses_at_the_first_sample():
    # y(T[0]) = 0.95 >= 0.9: the 90 % crossing is at T[0] = 2, the 10 % one too: rise 0.
    y = np.full(T.size, 0.95)
    assert rise_time(T, y) == 0.0
    # and a crossing exactly on a sample is that sample: y = 0.1 at 2.1, 0.9 at 2.4
    y = np.interp(T, [2.0, 2.1, 2.4, 5.0], [0.0, 0.1, 0.9, 1.0])
    assert rise_time(T, y) == pytest.approx(0.3, abs=1e-12)


def test_settling_is_the_interpolated_last_exit_measured_from_t0():
    # 1.2 at t = 2.8 falling linearly to 1.0 at t = 3.5, then exact: |y - 1| = 0.02
    # at 2.8 + 0.7 * (0.18 / 0.2) = 3.43, between the samples 3.2 and 3.5: 1.43 s after t0.
    y = np.interp(T, [2.0, 2.8, 3.5, 5.0], [0.0, 1.2, 1.0, 1.0])
    assert settling_time(T, y) == pytest.approx(1.43, abs=1e-12)
    # A wider band: |y - 1| = 0.1 at 2.8 + 0.7 * 0.5 = 3.15, between 2.8 and 3.2.
    assert settling_time(T, y, band=0.1) == pytest.approx(1.15, abs=1e-12)
    # Approaching from below (0 -> 1 at 3.2): 0.98 at 2 + 1.2 * 0.98 = 3.176.
    assert settling_time(T, ramp_then_flat(T, 3.2)) == pytest.approx(1.176, abs=1e-12)


def test_settling_of_a_response_that_never_leaves_the_band_is_zero():
    assert settling_time(T, np.full(T.size, 1.01)) == 0.0
    # and one still outside at the last sample has not settled
    assert math.isnan(settling_time(T, np.interp(T, [2.0, 5.0], [0.0, 0.9])))


def test_step_metrics_on_a_ramp_with_an_offset_start():
    # setpoint 0.5; y rises linearly to 0.5 at t = 3.2 and stays there.
    #   error e = 0.5 (1 - (t - 2) / 1.2) on [2, 3.2], 0 after;
    #   IAE  = 0.5 * 1.2 / 2 = 0.3;
    #   ITAE = int_0^1.2 s * 0.5 (1 - s / 1.2) ds = 0.5 (1.2^2 / 2 - 1.2^2 / 3) = 0.12,
    #   exact for the trapezoidal rule only at the samples' corners: computed here on
    #   the samples, the trapezoids of s * e(s) (a parabola) overestimate; so the
    #   expected value is the trapezoid sum written out.
    y = 0.5 * ramp_then_flat(T, 3.2)
    m = step_metrics(T, y, 0.5, band=0.05)
    s = T - T[0]
    e = 0.5 - y
    itae = sum((s[i] * e[i] + s[i + 1] * e[i + 1]) / 2 * (s[i + 1] - s[i]) for i in range(T.size - 1))
    assert m.iae == pytest.approx(0.3, abs=1e-12)
    assert m.itae == pytest.approx(itae, abs=1e-12)
    assert m.itae == pytest.approx(0.12, abs=0.01)  # and near the exact integral
    assert m.rise_time_s == pytest.approx(0.96, abs=1e-12)
    # band 5 %: 0.95 of the way up at 2 + 1.2 * 0.95 = 3.14: the band argument is used
    assert m.settling_time_s == pytest.approx(1.14, abs=1e-12)
    assert m.overshoot_pct == 0.0
    assert m.steady_state_error == pytest.approx(0.0, abs=1e-15)


def test_steady_state_error_uses_the_requested_tail():
    # 11 samples; the last 20 % is floor(0.8 * 11) = 8 onwards: samples 8, 9, 10.
    y = np.array([0.0, 0.2, 0.5, 0.8, 0.9, 1.0, 1.0, 1.0, 0.97, 0.98, 0.99])
    assert step_metrics(T, y, 1.0).steady_state_error == pytest.approx(1.0 - 0.98, abs=1e-12)
    # the whole record (tail_fraction 1): 1 - mean(y)
    assert step_metrics(T, y, 1.0, tail_fraction=1.0).steady_state_error == pytest.approx(1.0 - y.mean())


@pytest.mark.parametrize("tail_fraction", [0.0, -0.1, 1.5, math.nan])
def test_bad_tail_fraction_refused(tail_fraction):
    with pytest.raises(ValueError, match="tail_fraction"):
        step_metrics(T, ramp_then_flat(T, 3.2), 1.0, tail_fraction=tail_fraction)


def test_integer_samples_are_read_as_floats():
    # integer arrays (a log's tick counts): the same metrics as their float copies
    t = np.arange(0, 11)
    y = np.array([0, 0, 1, 2, 2, 2, 2, 2, 2, 2, 2])
    a, b = step_metrics(t, y, 2.0), step_metrics(t.astype(float), y.astype(float), 2.0)
    assert a == b
    # y / 2 = 0, 0, 0.5, 1, ...: 10 % at 1 + 0.1 / 0.5 = 1.2, 90 % at 2 + 0.4 / 0.5 = 2.8
    assert a.rise_time_s == pytest.approx(1.6, abs=1e-12)


def test_a_response_starting_above_the_low_level_crosses_it_at_t0():
    # y starts at 0.5 (above 10 %) at T[0] = 2 and ramps to 1 at 3.2: 10 % at t0 = 2,
    # 90 % at 2 + 1.2 * (0.9 - 0.5) / 0.5 = 2.96: rise 0.96 s.
    y = np.interp(T, [2.0, 3.2, 5.0], [0.5, 1.0, 1.0])
    assert rise_time(T, y) == pytest.approx(0.96, abs=1e-12)
