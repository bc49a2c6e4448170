"""The starting gains: Skogestad's SIMC rule for a first-order-plus-dead-time
model, and the derivative filter and anti-windup tracking time by rule.

For y = K e^{-theta s} / (tau s + 1) u (S. Skogestad, "Simple analytic rules
for model reduction and PID controller tuning", J. Process Control 13, 2003,
eq. 26-27), the PI controller in the series (cascade) form

    Kc   = tau / (K (tau_c + theta))
    Ti   = min(tau, 4 (tau_c + theta))

with the closed-loop time constant tau_c the only choice; botlab takes
Skogestad's recommendation for tight, still smooth control, tau_c = theta,
floored at one control period (a dead time below one tick is below what the
sampled loop can resolve, and tau_c -> 0 would ask for an infinite gain).

Derivative action: SIMC gives D only for a second-order lag; for a FOPDT
the improved SIMC (Grimholt and Skogestad, 2012) adds Td = theta / 3 to the
series PI.  In the parallel form of botlab's PID (pid.h):

    kp = Kc (1 + Td / Ti),   ki = Kc / Ti,   kd = Kc Td

The derivative's low-pass has time constant Td / N with N = 10 (the usual
choice, Astrom and Hagglund), i.e. a cutoff of N / (2 pi Td), but at most a
quarter of the control rate (half of Nyquist): the encoders' quantisation
puts its noise near Nyquist and the filter is there to remove it.

Anti-windup: back-calculation with the tracking time Tt = sqrt(Ti Td) of
the parallel gains (Ti = kp / ki, Td = kd / kp; Astrom and Hagglund's rule),
or Ti without D, and at least one control period.
"""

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
