"""The tune's objective against numbers worked out by hand (issue 18: two
mutants of tune/objective.py survived the suite: the gain-margin check
ignored, and the overshoot penalty switched off)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from botlab.core.drive import LoopGains, preset_gains
from botlab.sim.log import LOG_COLUMNS, SimLog
from botlab.tune.identify import Fopdt, WheelModels
from botlab.tune.objective import (GAIN_MARGIN_MIN, OVERSHOOT_LIMIT_PCT, PHASE_MARGIN_MIN_DEG, W_OVERSHOOT,
                                   WHEEL_STEPS, EvalContext, loop_margins, margins_ok, score_log, step_schedule)
from botlab.tune.tuner import _margins_hold, wheel_margins

DT_S = 0.02


# ---------------------------------------------------------------- the gain margin

def lag_dominant_p_loop() -> tuple[LoopGains, Fopdt, float]:
    """P only, kp K = 0.9, on a plant whose dead time (0.1 s, plus T/2 for
    the hold) dwarfs its time constant (0.01 s).  |L| = kp K / |1 + j w tau|
    <= 0.9 never reaches 1: no gain crossover, phase margin infinite.  The
    phase reaches -180 degrees where atan(w tau) + w theta' = pi (brentq),
    and there GM = |1 + j w tau| / (kp K) = 1.15: below the bound of 2."""
    k, tau, theta = 0.5, 0.01, 0.1
    kp = 0.9 / k
    lag = theta + DT_S / 2
    w180 = brentq(lambda w: math.atan(w * tau) + w * lag - math.pi, 1.0, math.pi / DT_S)
    expected_gm = math.sqrt(1.0 + (w180 * tau) ** 2) / (kp * k)
    return LoopGains(kp=kp), Fopdt(k, tau, theta, 0.0), expected_gm


def test_a_loop_with_a_wide_phase_margin_and_a_narrow_gain_margin_is_refused():
    gains, model, expected_gm = lag_dominant_p_loop()
    assert 1.1 < expected_gm < GAIN_MARGIN_MIN
    gm, pm = loop_margins(gains, model, DT_S)
    assert gm == pytest.approx(expected_gm, rel=2e-3)
    assert pm == math.inf and pm >= PHASE_MARGIN_MIN_DEG  # the phase margin alone would pass it
    assert not margins_ok(gm, pm)
    # the same gains twice the margin away pass: kp halved doubles GM
    assert margins_ok(*loop_margins(LoopGains(kp=gains.kp / 2), model, DT_S))


def test_the_tuner_does_not_simulate_gains_outside_the_gain_margin():
    """wheel_margins over the four identified models, as the search checks
    every candidate before simulating it."""
    gains, model, _ = lag_dominant_p_loop()
    models = WheelModels({w: {d: model for d in ("forward", "reverse")} for w in ("left", "right")}, {})
    base = preset_gains("frame-advanced")
    candidate = dataclasses.replace(base, left_wheel=gains, right_wheel=gains)
    margins = wheel_margins(candidate, models, DT_S)
    assert all(m["phase_margin_deg"] == math.inf for w in margins.values() for m in w.values())
    assert not _margins_hold(margins)


# ---------------------------------------------------------------- the overshoot penalty

OVERSHOOT = 0.2           # every response rises at once to 1.2 r ...
HELD_FRACTION = 0.4       # ... for the first 40 % of its step, then holds r
RADIUS_M = 0.04


def synthetic_log(overshoot: float = OVERSHOOT) -> tuple[SimLog, EvalContext]:
    """A wheel-loop run of the step set whose both wheels do exactly that,
    with zero duty (no saturation, no duty noise)."""
    context = EvalContext("wheel", (), preset_gains("frame-advanced"), {}, WHEEL_STEPS)
    _, starts, duration = step_schedule("wheel", WHEEL_STEPS)
    t = np.arange(0.0, duration, DT_S)
    setpoint = np.zeros_like(t)
    y = np.zeros_like(t)
    for step, t0 in zip(WHEEL_STEPS, starts):
        inside = (t >= t0) & (t < t0 + step.duration_s)
        setpoint[inside] = step.vx_m_s
        early = inside & (t < t0 + HELD_FRACTION * step.duration_s)
        y[inside] = step.vx_m_s
        y[early] = (1.0 + overshoot) * step.vx_m_s
    angle = np.concatenate([[0.0], np.cumsum(y[1:] * DT_S / RADIUS_M)])  # rim speed = d(angle) r / dt = y
    data = np.zeros((t.size, len(LOG_COLUMNS)))
    column = {name: i for i, name in enumerate(LOG_COLUMNS)}
    data[:, column["time_s"]] = t
    for side in ("left", "right"):
        data[:, column[f"setpoint_{side}_m_s"]] = setpoint
        data[:, column[f"wheel_angle_{side}_rad"]] = angle
    return SimLog(data), context


def test_the_overshoot_penalty_by_hand():
    """Each of the 6 steps and 2 wheels overshoots 20 %: 15 points over the
    5 % limit, 12 times: 180 points at W_OVERSHOOT (0.05 s^2 per point) =
    9.0 s^2 on top of the ITAE; no saturation, no duty noise."""
    log, context = synthetic_log()
    score = score_log(log, context, wheel_base_m=0.15, radii_m=(RADIUS_M, RADIUS_M))
    assert score.stable and score.saturation_s == 0.0 and score.duty_noise == 0.0
    assert score.overshoot_pct == pytest.approx(100.0 * OVERSHOOT)
    excess_points = 2 * len(WHEEL_STEPS) * (100.0 * OVERSHOOT - OVERSHOOT_LIMIT_PCT)
    assert excess_points == pytest.approx(180.0)
    assert score.cost - score.itae == pytest.approx(W_OVERSHOOT * excess_points, rel=1e-9)
    assert W_OVERSHOOT * excess_points == pytest.approx(9.0)
    # ITAE by hand: |r - y| = 0.2 |r| for the first 40 % of each step: per
    # step and wheel 0.2 * sum of tau dt over those ticks (tau = 0, dt, ...)
    expected_itae = 0.0
    for step in WHEEL_STEPS:
        ticks = math.ceil(HELD_FRACTION * step.duration_s / DT_S - 1e-9)
        expected_itae += 2 * OVERSHOOT * DT_S * DT_S * ticks * (ticks - 1) / 2
    assert score.itae == pytest.approx(expected_itae, rel=0.02)


def test_overshoot_within_the_limit_costs_nothing_extra():
    log, context = synthetic_log(overshoot=0.04)  # 4 %, under the 5 % limit
    score = score_log(log, context, wheel_base_m=0.15, radii_m=(RADIUS_M, RADIUS_M))
    assert score.overshoot_pct == pytest.approx(4.0)
    assert score.cost == pytest.approx(score.itae, rel=1e-12)
