"""SIMC (Skogestad 2003) and the rules around it, against hand computation;
the stability margins of the discrete loop against a second method."""

from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq

from botlab.core.drive import LoopGains
from botlab.tune.identify import Fopdt
from botlab.tune.objective import loop_margins, pid_frequency_response
from botlab.tune.simc import derivative_cutoff_hz, simc_gains, simc_pi, tau_c_rule, tracking_time_s


def test_simc_pi_by_hand():
    # K 0.5, tau 0.2, theta 0.05, tau_c 0.05: Kc = 0.2 / (0.5 * 0.1) = 4; Ti = min(0.2, 4 * 0.1) = 0.2
    assert simc_pi(0.5, 0.2, 0.05, 0.05) == pytest.approx((4.0, 0.2))
    # a slow plant: Ti = 4 (tau_c + theta) = 0.4 < tau = 1; Kc = 1 / (0.5 * 0.1) = 20
    assert simc_pi(0.5, 1.0, 0.05, 0.05) == pytest.approx((20.0, 0.4))


def test_simc_gains_in_the_parallel_form_by_hand():
    """tau_c = theta = 0.05 (above one 20 ms tick): Kc 4, Ti 0.2, Td = 0.05 / 3;
    kp = 4 (1 + Td / Ti) = 4.3333, ki = 4 / 0.2 = 20, kd = 4 Td = 0.066667;
    filter N / (2 pi Td) = 95.5 Hz, capped at 0.25 / 0.02 = 12.5 Hz;
    Tt = sqrt(kd / ki) = sqrt(0.0033333) = 0.057735 s."""
    g = simc_gains(Fopdt(0.5, 0.2, 0.05, 0.0), 0.02)
    assert g.tau_c_s == pytest.approx(0.05)
    assert (g.kc, g.ti_s, g.td_s) == pytest.approx((4.0, 0.2, 0.05 / 3))
    assert (g.kp, g.ki, g.kd) == pytest.approx((4.0 * (1 + (0.05 / 3) / 0.2), 20.0, 4.0 * 0.05 / 3))
    assert g.d_cutoff_hz == pytest.approx(12.5)
    assert g.tracking_time_s == pytest.approx(math.sqrt((4.0 * 0.05 / 3) / 20.0))
    # at 1 kHz the cap is 250 Hz: the rule's own N / (2 pi Td)
    assert simc_gains(Fopdt(0.5, 0.2, 0.05, 0.0), 0.001).d_cutoff_hz == pytest.approx(10.0 / (2 * math.pi * 0.05 / 3))


def test_without_derivative_the_rule_is_pi_with_tracking_time_ti():
    g = simc_gains(Fopdt(0.5, 0.2, 0.05, 0.0), 0.02, derivative=False)
    assert (g.kp, g.ki, g.kd, g.d_cutoff_hz) == pytest.approx((4.0, 20.0, 0.0, 0.0))
    assert g.tracking_time_s == pytest.approx(0.2)  # Ti = kp / ki


def test_tau_c_is_theta_floored_at_one_period():
    assert tau_c_rule(0.05, 0.02) == 0.05
    assert tau_c_rule(0.0, 0.02) == 0.02
    # theta 0: Kc = tau / (K dt) = 0.2 / (0.5 * 0.02) = 20, Ti = min(0.2, 0.08) = 0.08
    g = simc_gains(Fopdt(0.5, 0.2, 0.0, 0.0), 0.02)
    assert (g.kc, g.ti_s, g.kd) == pytest.approx((20.0, 0.08, 0.0))
    assert simc_gains(Fopdt(0.5, 0.2, 0.05, 0.0), 0.02, tau_c_s=0.15).kc == pytest.approx(0.2 / (0.5 * 0.2))


def test_rules_at_their_edges():
    assert derivative_cutoff_hz(0.0, 0.02) == 0.0
    assert tracking_time_s(1.0, 0.0, 0.0, 0.02) == 0.0           # no integral: nothing to track
    assert tracking_time_s(1.0, 1000.0, 0.0, 0.02) == 0.02       # Ti = 1 ms, floored at one period
    assert tracking_time_s(2.0, 4.0, 0.0, 0.02) == pytest.approx(0.5)


@pytest.mark.parametrize("args", [(0.0, 0.2, 0.05, 0.05), (-1.0, 0.2, 0.05, 0.05), (0.5, 0.0, 0.05, 0.05),
                                  (0.5, 0.2, -0.01, 0.05), (0.5, 0.2, 0.05, 0.0), (math.nan, 0.2, 0.05, 0.05)])
def test_degenerate_models_are_refused(args):
    with pytest.raises(ValueError, match="SIMC needs"):
        simc_pi(*args)


def test_the_pid_frequency_response_by_hand():
    """At w = pi / (2 T) (z^-1 = -j): kp + ki T / (1 + j) + kd (1 + j) / T (no filter)."""
    dt = 0.02
    g = LoopGains(kp=2.0, ki=5.0, kd=0.01, d_cutoff_hz=0.0)
    w = math.pi / (2 * dt)
    expected = 2.0 + 5.0 * dt / (1 + 1j) + 0.01 * (1 + 1j) / dt
    import numpy as np

    assert complex(pid_frequency_response(g, dt, np.array([w]))[0]) == pytest.approx(expected)


def test_gain_margin_of_a_p_loop_by_a_second_method():
    """P only: L = kp K e^{-j w theta'} / (1 + j w tau), theta' = theta + T/2.
    The -180 degree frequency solves atan(w tau) + w theta' = pi (brentq);
    GM = sqrt(1 + (w tau)^2) / (kp K)."""
    dt, k, tau, theta, kp = 0.02, 0.69, 0.1, 0.02, 3.0
    model = Fopdt(k, tau, theta, 0.0)
    lag = theta + dt / 2
    w180 = brentq(lambda w: math.atan(w * tau) + w * lag - math.pi, 1.0, math.pi / dt)
    expected_gm = math.sqrt(1 + (w180 * tau) ** 2) / (kp * k)
    # phase margin: |L| = 1 at w_c = sqrt((kp K)^2 - 1) / tau; PM = 180 - atan(w_c tau) - w_c theta'
    wc = math.sqrt((kp * k) ** 2 - 1) / tau
    expected_pm = 180.0 - math.degrees(math.atan(wc * tau) + wc * lag)
    gm, pm = loop_margins(LoopGains(kp=kp), model, dt)
    assert gm == pytest.approx(expected_gm, rel=2e-3)
    assert pm == pytest.approx(expected_pm, abs=0.2)


def test_a_loop_that_never_crosses_has_infinite_margins():
    gm, pm = loop_margins(LoopGains(kp=0.5), Fopdt(0.5, 0.1, 0.0, 0.0), 0.02)  # |L| <= 0.25
    assert pm == math.inf
    assert gm > 4.0  # the phase reaches -180 degrees only near Nyquist, where |L| is tiny
