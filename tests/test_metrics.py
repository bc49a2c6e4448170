"""Step metrics against closed-form responses."""

import math

import numpy as np
import pytest

from botlab.metrics import derivative, step_metrics

TAU = 0.1
T_END = 2.0


def first_order(dt=1e-4):
    t = np.arange(0.0, T_END + dt / 2, dt)
    return t, 1.0 - np.exp(-t / TAU)


def test_first_order_rise_settling_and_integrals():
    t, y = first_order()
    m = step_metrics(t, 0.5 * y, setpoint=0.5)
    # y = 1 - exp(-t/tau) reaches the fraction p at t = -tau ln(1 - p):
    # rise = tau (ln 0.9^-1 ... ) = tau (ln 10 - ln(10/9)) = tau ln 9
    assert m.rise_time_s == pytest.approx(TAU * math.log(9.0), rel=1e-4)
    # |y - 1| = exp(-t/tau) = 0.02 at t = tau ln 50
    assert m.settling_time_s == pytest.approx(TAU * math.log(50.0), rel=1e-4)
    assert m.overshoot_pct == 0.0
    # IAE = 0.5 * int exp(-t/tau) dt = 0.5 tau (1 - exp(-T/tau))
    assert m.iae == pytest.approx(0.5 * TAU * (1.0 - math.exp(-T_END / TAU)), rel=1e-6)
    # ITAE = 0.5 * int t exp(-t/tau) dt = 0.5 tau^2 (1 - exp(-T/tau) (1 + T/tau))
    expected_itae = 0.5 * TAU**2 * (1.0 - math.exp(-T_END / TAU) * (1.0 + T_END / TAU))
    assert m.itae == pytest.approx(expected_itae, rel=1e-5)
    # the last 20 % (t >= 1.6 s) sits at 0.5 (1 - e^-16): error ~ 0.5 e^-16
    assert abs(m.steady_state_error) < 1e-6


def test_second_order_overshoot():
    zeta, wn = 0.3, 20.0
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.arange(0.0, 3.0, 1e-5)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    m = step_metrics(t, y, setpoint=1.0)
    # peak overshoot of a second-order system: exp(-zeta pi / sqrt(1 - zeta^2))
    assert m.overshoot_pct == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-4)


def test_negative_setpoint_is_symmetric():
    t, y = first_order()
    up = step_metrics(t, 0.3 * y, 0.3)
    down = step_metrics(t, -0.3 * y, -0.3)
    assert down.rise_time_s == pytest.approx(up.rise_time_s)
    assert down.settling_time_s == pytest.approx(up.settling_time_s)
    assert down.iae == pytest.approx(up.iae)


def test_steady_state_error_of_an_offset():
    t = np.linspace(0, 1, 1001)
    y = np.where(t > 0.1, 0.45, 0.0)  # settles 10 % low
    m = step_metrics(t, y, setpoint=0.5)
    assert m.steady_state_error == pytest.approx(0.05)
    assert math.isnan(m.settling_time_s)  # never inside the 2 % band


def test_never_rising_gives_nan_rise():
    t = np.linspace(0, 1, 11)
    m = step_metrics(t, np.zeros(11), 1.0)
    assert math.isnan(m.rise_time_s)
    assert m.iae == pytest.approx(1.0)


@pytest.mark.parametrize("setpoint", [0.0, math.nan, math.inf])
def test_bad_setpoint_refused(setpoint):
    with pytest.raises(ValueError, match="setpoint"):
        step_metrics([0, 1], [0, 1], setpoint)


def test_mismatched_arrays_refused():
    with pytest.raises(ValueError, match="same length"):
        step_metrics([0, 1, 2], [0, 1], 1.0)


@pytest.mark.parametrize("n", [2, 3, 4, 101])
def test_derivative_is_numpys_gradient_on_uneven_samples(n):
    # a second method: numpy's own (general, slower) gradient
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.015, 0.025, n))  # jittered 20 ms ticks
    y = np.sin(3.0 * t) + rng.normal(0.0, 0.01, n)
    np.testing.assert_allclose(derivative(y, t), np.gradient(y, t), rtol=1e-12, atol=1e-12)


def test_derivative_of_a_quadratic_is_exact_inside():
    # second order inside: exact for a parabola, whatever the spacing
    t = np.array([0.0, 0.02, 0.045, 0.06, 0.1])
    np.testing.assert_allclose(derivative(3.0 * t ** 2, t)[1:-1], 6.0 * t[1:-1], rtol=1e-12)
