"""Plant identification: a first-order-plus-dead-time (FOPDT) model per wheel and
direction, from a duty step (docs/tuning.md, "1. The model and the fit").

From a duty step du at t_step the rim speed is y0 before t_step + theta and
y0 + K du (1 - exp(-(t - t_step - theta) / tau)) after: K the incremental gain
(m/s per duty), tau the time constant, theta the dead time the controller sees
(the counts' half period and the tick's delay included).  The fit is least
squares; its residual (RMS, m/s) sits beside R^2.  Identification drives the
robot through the Robot protocol only (the simulator or a real MBot); a wheel
whose encoders do not count raises NoResponse: reported, never tuned."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from botlab.calibration.lines import DIRECTIONS, WHEELS
from botlab.core.drive import DriveCommand
from botlab.robot.protocol import Robot, Telemetry, count_delta, no_response, wheel_silent


# The identification steps, in duty: from a level above every MBot's deadband
# (about 0.1) to one below saturation, so the step sees the motor's line and
# not its deadband; forward and reverse.
STEP_FROM_DUTY = 0.3
STEP_TO_DUTY = 0.7
SETTLE_S = 1.0       # at the first level before the step
STEP_S = 1.5         # after the step: about 10 time constants
REST_S = 0.5


class NoResponse(RuntimeError):
    """A wheel did not respond to its duty step (no encoder counts)."""


@dataclass(frozen=True)
class Fopdt:
    """One wheel and direction: y = y0 + K du (1 - exp(-(t - theta) / tau))."""

    gain_m_s_per_duty: float
    tau_s: float
    dead_time_s: float
    y0_m_s: float
    residual_rms_m_s: float = 0.0
    r2: float = 1.0
    n_points: int = 0

    def response(self, t_s: np.ndarray, du: float, t_step_s: float = 0.0) -> np.ndarray:
        """The model's speed at t_s for a duty step du at t_step_s."""
        return fopdt_response(np.asarray(t_s, dtype=float) - t_step_s, self.gain_m_s_per_duty * du,
                              self.tau_s, self.dead_time_s, self.y0_m_s)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def fopdt_response(t_s: np.ndarray, step_m_s: float, tau_s: float, dead_time_s: float,
                   y0_m_s: float = 0.0) -> np.ndarray:
    """y0 + step (1 - exp(-(t - theta) / tau)) for t >= theta, y0 before (t from the step)."""
    lag = np.maximum(np.asarray(t_s, dtype=float) - dead_time_s, 0.0)
    return y0_m_s + step_m_s * (1.0 - np.exp(-lag / tau_s))


def fit_fopdt(t_s: np.ndarray, y_m_s: np.ndarray, du: float, t_step_s: float = 0.0) -> Fopdt:
    """Least-squares FOPDT of the response y(t) to a duty step du at t_step_s.

    Uses every sample given: those before t_step_s pin y0 (the speed held
    before the step), so give a few.  Refuses a flat response (a wheel that
    did not move)."""
    from scipy.optimize import least_squares

    t = np.asarray(t_s, dtype=float)
    y = np.asarray(y_m_s, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError("t and y must be 1-D arrays of the same length")
    if not (math.isfinite(du) and du != 0.0):
        raise ValueError(f"the duty step must be finite and non-zero, got {du}")
    t = t - t_step_s
    if np.count_nonzero(t >= 0.0) < 8 or not np.all(np.isfinite(y)):
        raise ValueError("a step fit needs at least 8 finite samples after the step")
    before = y[t < 0.0]
    y0 = float(np.mean(before)) if before.size else float(y[0])
    tail = y[int(0.7 * y.size):]
    change = float(np.mean(tail)) - y0
    if abs(change) < 1e-9:
        raise NoResponse("the speed did not change after the duty step")
    # initial guess: tau from the 63 % crossing, no delay
    crossed = np.nonzero((t >= 0.0) & ((y - y0) / change >= 0.632))[0]
    tau0 = max(float(t[crossed[0]]) if crossed.size else float(t[-1]) / 5.0, 1e-3)
    span = float(t[-1])

    def residual(p: np.ndarray) -> np.ndarray:
        k, tau, theta, offset = p
        return fopdt_response(t, k * du, tau, theta, offset) - y

    p0 = np.array([change / du, tau0, 0.0, y0])
    lower = np.array([-np.inf, 1e-4, 0.0, -np.inf])
    upper = np.array([np.inf, span, span / 2.0, np.inf])
    fit = least_squares(residual, p0, bounds=(lower, upper), x_scale=np.array([1.0, 0.1, 0.02, 0.1]))
    k, tau, theta, offset = (float(v) for v in fit.x)
    r = residual(fit.x)
    total = float(np.sum((y - np.mean(y)) ** 2))
    return Fopdt(k, tau, theta, offset, float(np.sqrt(np.mean(r ** 2))),
                 1.0 - float(np.sum(r ** 2)) / total if total > 0 else 1.0, int(t.size))


@dataclass(frozen=True)
class WheelModels:
    """The identified plant: a Fopdt per wheel and direction, and the steps' data."""

    models: dict[str, dict[str, Fopdt]]            # wheel -> direction -> model
    steps: dict[str, dict[str, tuple[np.ndarray, np.ndarray, float, float]]]  # t, y, du, t_step
    source: str = "simulator"

    def model(self, wheel: str, direction: str) -> Fopdt:
        return self.models[wheel][direction]

    def all(self) -> list[Fopdt]:
        return [self.models[w][d] for w in WHEELS for d in DIRECTIONS]

    def as_dict(self) -> dict:
        return {w: {d: self.models[w][d].as_dict() for d in DIRECTIONS} for w in WHEELS}


def identification_duration_s() -> float:
    return 2 * (SETTLE_S + STEP_S + REST_S)


def identify(robot: Robot, source: str = "simulator") -> WheelModels:
    """Drives the identification steps on the robot (PWM, both wheels at once,
    forward then reverse) and fits a Fopdt per wheel and direction.  Raises
    NoResponse naming the wheel when one makes no encoder counts."""
    return fit_steps(drive_steps(robot), source)


def drive_steps(robot: Robot) -> list:
    """The identification steps driven, not yet fitted: drive every step
    first and fit afterwards (fit_steps), since a real robot's link must be
    read without a pause (its encoder watchdog) and a fit takes time."""
    runs = []
    for direction, sign in (("forward", 1.0), ("reverse", -1.0)):
        u0, u1 = sign * STEP_FROM_DUTY, sign * STEP_TO_DUTY
        robot.command(DriveCommand.pwm(u0, u0))
        parts = [robot.advance(SETTLE_S)]
        t_step = robot.time_s
        robot.command(DriveCommand.pwm(u1, u1))
        parts.append(robot.advance(STEP_S))
        # Over the MBot link the duties reach the motors the link's latency
        # after the host sent them (board time: LinkRobot.duty_latency_s),
        # and that latency grows with the machines' load; the step is timed
        # from there, so the dead time is the robot's, as in the simulator
        # (duties one control tick after the command), not the scheduling's.
        t_step += getattr(robot, "duty_latency_s", None) or 0.0
        robot.command(DriveCommand.pwm(0.0, 0.0))
        robot.advance(REST_S)
        runs.append((direction, u0, u1, t_step, Telemetry.concat(parts)))
    return runs


def fit_steps(runs: list, source: str = "simulator") -> WheelModels:
    """A Fopdt per wheel and direction of drive_steps' runs (NoResponse for
    a wheel that made no counts)."""
    models: dict[str, dict[str, Fopdt]] = {w: {} for w in WHEELS}
    steps: dict[str, dict[str, tuple]] = {w: {} for w in WHEELS}
    for direction, u0, u1, t_step, log in runs:
        for wheel in WHEELS:
            _check_moved(log, wheel, direction, t_step)
            # the last half second before the step: the speed held at u0
            window = log.window(t_step - 0.5, math.inf)
            t = window.time_s
            y = window.columns[f"measured_{wheel}_m_s"]
            models[wheel][direction] = fit_fopdt(t, y, u1 - u0, t_step)
            steps[wheel][direction] = (np.asarray(t), np.asarray(y), u1 - u0, t_step)
    return WheelModels(models, steps, source)


def _check_moved(log: Telemetry, wheel: str, direction: str, t_step: float) -> None:
    counts = log.columns[f"count_{wheel}"]
    after = log.window(t_step, math.inf).columns[f"count_{wheel}"]
    moved = abs(count_delta(after[0], after[-1])) if len(after) >= 2 else 0
    total = abs(count_delta(counts[0], counts[-1])) if len(counts) >= 2 else 0
    if wheel_silent(moved):
        raise NoResponse(no_response(wheel, total, f"the {direction} identification steps (duty {STEP_FROM_DUTY:g} "
                                                   f"then {STEP_TO_DUTY:g})") + " Not tuned")


def mean_model(models: WheelModels, wheel: str) -> Fopdt:
    """The wheel's two directions averaged: one PID serves both."""
    f, r = models.model(wheel, "forward"), models.model(wheel, "reverse")
    return Fopdt(0.5 * (f.gain_m_s_per_duty + r.gain_m_s_per_duty), 0.5 * (f.tau_s + r.tau_s),
                 0.5 * (f.dead_time_s + r.dead_time_s), 0.0,
                 max(f.residual_rms_m_s, r.residual_rms_m_s), min(f.r2, r.r2), f.n_points + r.n_points)


__all__ = ["Fopdt", "NoResponse", "WheelModels", "drive_steps", "fit_fopdt", "fit_steps", "fopdt_response", "identify",
           "mean_model"]
