"""The FOPDT fit (botlab.tune.identify): it recovers K, tau and theta from a
response made in closed form, and the simulator's motor lines and time
constant from duty steps; a wheel that does not move is reported, not fitted."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from botlab.robot.config import firmware_config
from botlab.robot.profile import load_profile
from botlab.sim.plant import read_plant
from botlab.sim.robot import SimRobot
from botlab.sim.schedule import Schedule
from botlab.tune.identify import NoResponse, fit_fopdt, identify

DT = 0.02


def closed_form(t: np.ndarray, k: float, tau: float, theta: float, y0: float, du: float) -> np.ndarray:
    """y0 + K du (1 - e^{-(t - theta) / tau}) after the delay, y0 before: written out here."""
    out = np.full_like(t, y0)
    after = t >= theta
    out[after] = y0 + k * du * (1.0 - np.exp(-(t[after] - theta) / tau))
    return out


@pytest.mark.parametrize("k, tau, theta", [(0.69, 0.10, 0.03), (1.5, 0.25, 0.0), (0.4, 0.05, 0.07)])
def test_the_fit_recovers_a_closed_form_response(k, tau, theta):
    t = np.arange(-0.5, 1.5, DT)
    y = closed_form(t, k, tau, theta, 0.12, 0.4)
    fit = fit_fopdt(t, y, 0.4)
    assert fit.gain_m_s_per_duty == pytest.approx(k, rel=1e-4)
    assert fit.tau_s == pytest.approx(tau, rel=1e-3)
    assert fit.dead_time_s == pytest.approx(theta, abs=1e-4)
    assert fit.y0_m_s == pytest.approx(0.12, abs=1e-6)
    assert fit.residual_rms_m_s < 1e-6 and fit.r2 > 0.999999


def test_the_fit_through_encoder_quantisation_and_its_residual():
    """Rounded to one count per tick (8.5 mm/s): the speeds before and after
    the step are each off by up to half a count, so K du is within one
    count (K within 8.5 / 276 = 3.1 %); tau within 10 %, theta within half a
    tick; the residual is below half a count (the rounding's, not a model
    error)."""
    quantum = 2 * math.pi * 0.042 / 1560 / DT
    t = np.arange(-0.5, 1.5, DT)
    y = np.round(closed_form(t, 0.69, 0.10, 0.03, 0.14, 0.4) / quantum) * quantum
    fit = fit_fopdt(t, y, 0.4)
    assert abs(fit.gain_m_s_per_duty * 0.4 - 0.69 * 0.4) <= quantum
    assert fit.tau_s == pytest.approx(0.10, rel=0.10)
    assert fit.dead_time_s == pytest.approx(0.03, abs=DT / 2)
    assert fit.residual_rms_m_s < quantum / 2


def test_a_negative_step_gives_a_positive_gain():
    t = np.arange(-0.5, 1.5, DT)
    fit = fit_fopdt(t, closed_form(t, 0.66, 0.1, 0.02, -0.14, -0.4), -0.4)
    assert fit.gain_m_s_per_duty == pytest.approx(0.66, rel=1e-4)


def test_degenerate_inputs_are_refused():
    t = np.arange(-0.5, 1.5, DT)
    with pytest.raises(NoResponse):
        fit_fopdt(t, np.zeros_like(t), 0.4)                       # a wheel that did not move
    with pytest.raises(ValueError, match="non-zero"):
        fit_fopdt(t, closed_form(t, 0.7, 0.1, 0.0, 0.0, 0.4), 0.0)
    with pytest.raises(ValueError, match="non-zero"):
        fit_fopdt(t, closed_form(t, 0.7, 0.1, 0.0, 0.0, 0.4), math.nan)
    with pytest.raises(ValueError, match="8 finite"):
        fit_fopdt(t[:27], closed_form(t[:27], 0.7, 0.1, 0.0, 0.0, 0.4), 0.4)
    y = closed_form(t, 0.7, 0.1, 0.0, 0.0, 0.4)
    y[40] = math.nan
    with pytest.raises(ValueError, match="8 finite"):
        fit_fopdt(t, y, 0.4)
    with pytest.raises(ValueError, match="same length"):
        fit_fopdt(t, y[:-1], 0.4)


@pytest.mark.parametrize("name", ["mbot-105", "mbot-26"])
def test_the_simulator_plant_is_recovered(name):
    """From the simulator's duty steps: K is the inverse of the true motor
    line's slope within 7 % (mbot-26's rubbing wheels slow a step now and
    then), tau the motor's time constant (0.1 s) within 15 % (the rim's and
    the body's inertia add a little), the dead time within two ticks."""
    profile = load_profile(name)
    models = identify(SimRobot(profile, firmware_config(profile), seed=1))
    plant = read_plant(profile)
    for wheel, motor in (("left", plant.left_motor), ("right", plant.right_motor)):
        for direction in ("forward", "reverse"):
            m = models.model(wheel, direction)
            line = getattr(motor, direction)
            assert m.gain_m_s_per_duty == pytest.approx(1.0 / line.slope, rel=0.07), (wheel, direction)
            assert m.tau_s == pytest.approx(motor.tau_s, rel=0.15), (wheel, direction)
            assert 0.0 <= m.dead_time_s <= 2 * profile.dt_s
            assert m.r2 > 0.98 and m.residual_rms_m_s < 0.012


def test_mbot_105_gain_within_one_percent():
    """No rubbing on #105: the gain is the line's to 1 %."""
    profile = load_profile("mbot-105")
    models = identify(SimRobot(profile, firmware_config(profile), seed=2))
    plant = read_plant(profile)
    for wheel, motor in (("left", plant.left_motor), ("right", plant.right_motor)):
        for direction in ("forward", "reverse"):
            assert models.model(wheel, direction).gain_m_s_per_duty == pytest.approx(
                1.0 / getattr(motor, direction).slope, rel=0.01)


def test_a_stalled_wheel_is_reported_not_fitted():
    profile = load_profile("mbot-105")
    robot = SimRobot(profile, firmware_config(profile), seed=1)
    robot.sim.schedule(Schedule().stall(0.0, "right", 100.0))
    with pytest.raises(NoResponse, match="right wheel does not respond.*encoder counts"):
        identify(robot)


def test_an_unplugged_motor_is_reported_not_fitted():
    """A motor that never turns at the steps' duties (its deadband the whole
    range: no encoder counts) is named."""
    profile = load_profile("mbot-105")
    plant = read_plant(profile)
    dead = dataclasses.replace(plant.left_motor,
                               forward=dataclasses.replace(plant.left_motor.forward, intercept=0.99),
                               reverse=dataclasses.replace(plant.left_motor.reverse, intercept=-0.99))
    robot = SimRobot(profile, firmware_config(profile), seed=1, plant=dataclasses.replace(plant, left_motor=dead))
    with pytest.raises(NoResponse, match="left wheel does not respond: 0 encoder counts"):
        identify(robot)
