"""The starting gains: Skogestad's SIMC rule for a first-order-plus-dead-time
model, with the derivative filter and the anti-windup tracking time by rule.

For y = K e^{-theta s} / (tau s + 1) u: Kc = tau / (K (tau_c + theta)),
Ti = min(tau, 4 (tau_c + theta)), tau_c = theta (at least one control period);
the improved SIMC's Td = theta / 3 (Grimholt and Skogestad, 2012); in the parallel
form of pid.h kp = Kc (1 + Td / Ti), ki = Kc / Ti, kd = Kc Td.  The derivative's
low-pass cutoff is N / (2 pi Td), N = 10, at most a quarter of the control rate;
the tracking time is sqrt(Ti Td) (Ti without D).  docs/tuning.md, "2. The start: SIMC"."""

from __future__ import annotations

import math
from dataclasses import dataclass

from botlab.tune.identify import Fopdt

DERIVATIVE_FILTER_N = 10.0
DEAD_TIME_DERIVATIVE_FRACTION = 1.0 / 3.0  # improved SIMC: Td = theta / 3


@dataclass(frozen=True)
class SimcGains:
    """A loop's gains by rule, with the choices that made them."""

    kp: float
    ki: float
    kd: float
    d_cutoff_hz: float
    tracking_time_s: float
    tau_c_s: float           # the closed-loop time constant chosen
    kc: float                # series-form gain and times
    ti_s: float
    td_s: float


def simc_pi(gain: float, tau_s: float, dead_time_s: float, tau_c_s: float) -> tuple[float, float]:
    """(Kc, Ti) of SIMC's PI for K e^{-theta s} / (tau s + 1)."""
    if not (gain > 0.0 and tau_s > 0.0 and dead_time_s >= 0.0 and tau_c_s > 0.0):
        raise ValueError(f"SIMC needs K > 0, tau > 0, theta >= 0, tau_c > 0; got K {gain}, tau {tau_s}, "
                         f"theta {dead_time_s}, tau_c {tau_c_s}")
    kc = tau_s / (gain * (tau_c_s + dead_time_s))
    ti = min(tau_s, 4.0 * (tau_c_s + dead_time_s))
    return kc, ti


def tau_c_rule(dead_time_s: float, dt_s: float) -> float:
    """Skogestad's tau_c = theta, at least one control period."""
    return max(dead_time_s, dt_s)


def derivative_cutoff_hz(td_s: float, dt_s: float) -> float:
    """N / (2 pi Td), at most a quarter of the control rate; 0 without D."""
    if td_s <= 0.0:
        return 0.0
    return min(DERIVATIVE_FILTER_N / (2.0 * math.pi * td_s), 0.25 / dt_s)


def tracking_time_s(kp: float, ki: float, kd: float, dt_s: float) -> float:
    """sqrt(Ti Td) of the parallel gains, Ti without D; at least dt; 0 without I."""
    if ki <= 0.0:
        return 0.0
    tt = math.sqrt(kd / ki) if kd > 0.0 and kp > 0.0 else kp / ki
    return max(tt, dt_s)


def simc_gains(model: Fopdt, dt_s: float, tau_c_s: float | None = None, derivative: bool = True) -> SimcGains:
    """The loop's gains by rule for the model (duty per m/s for a wheel)."""
    tau_c = tau_c_rule(model.dead_time_s, dt_s) if tau_c_s is None else float(tau_c_s)
    kc, ti = simc_pi(model.gain_m_s_per_duty, model.tau_s, model.dead_time_s, tau_c)
    td = DEAD_TIME_DERIVATIVE_FRACTION * model.dead_time_s if derivative else 0.0
    kp, ki, kd = kc * (1.0 + td / ti), kc / ti, kc * td
    return SimcGains(kp=kp, ki=ki, kd=kd, d_cutoff_hz=derivative_cutoff_hz(td, dt_s),
                     tracking_time_s=tracking_time_s(kp, ki, kd, dt_s), tau_c_s=tau_c, kc=kc, ti_s=ti, td_s=td)


__all__ = ["SimcGains", "derivative_cutoff_hz", "simc_gains", "simc_pi", "tau_c_rule", "tracking_time_s"]
