"""Closed-loop maneuvers on the robot's own odometry: drive a distance, turn
an angle.  A proportional law on what remains, limited in speed, drives the
frame controller tick by tick, as a host program on the MBot would:

    v = clamp(k_v * remaining_m, v_min, v_max)    until remaining < tol_m
    w = clamp(k_w * remaining_rad, w_min, w_max)   until remaining < tol_rad

The robot then stops and is given `settle_s` to come to rest.  A leg that
has not finished in a few times what it needs (leg_time_limit_s) is a fault:
it raises, the robot stopped, rather than returning a shorter leg.
"""

from __future__ import annotations

import math

import numpy as np

from botlab.core.drive import DriveCommand
from botlab.robot.protocol import Robot, Telemetry, check_run_fits

DRIVE_MODE = "frame-advanced"


def _pose(parts: list[Telemetry]) -> tuple[float, float, float]:
    """The latest odometry pose (a short advance may hold no control tick)."""
    log = next(p for p in reversed(parts) if len(p))
    return log.last("odo_x_m"), log.last("odo_y_m"), log.last("odo_heading_unwrapped_rad")


# A leg may take this many times what it needs at its speed limit (plus a
# fixed allowance for the start) before it is a fault: a blocked, stalled or
# slipping robot, never a result.
TIME_LIMIT_FACTOR = 3.0
TIME_ALLOWANCE_S = 5.0
MIN_SPEED_M_S = 0.03
MIN_RATE_RAD_S = 0.1


def leg_time_limit_s(amount: float, top: float, gain_per_s: float, floor: float) -> float:
    """What a leg of `amount` (m or rad) may take: the proportional law
    cruises at `top` to within top/gain of the end, closes exponentially
    (rate `gain`) down to floor/gain, then creeps at `floor`."""
    cruise_s = max(amount - top / gain_per_s, 0.0) / top
    closing_s = math.log(max(top / floor, 1.0)) / gain_per_s + 1.0 / gain_per_s
    return TIME_LIMIT_FACTOR * (cruise_s + closing_s) + TIME_ALLOWANCE_S


def drive_time_limit_s(distance_m: float, speed_m_s: float, gain_per_s: float = 2.0) -> float:
    """leg_time_limit_s of a drive_distance leg."""
    return leg_time_limit_s(distance_m, speed_m_s, gain_per_s, min(MIN_SPEED_M_S, speed_m_s))


def check_leg_fits(control_rate_hz: float, distance_m: float, speed_m_s: float, what: str,
                   gain_per_s: float = 2.0, settle_s: float = 0.5) -> None:
    """Refuses, before anything is driven, a leg whose log would not fit in memory."""
    check_run_fits(drive_time_limit_s(distance_m, speed_m_s, gain_per_s) + settle_s, control_rate_hz, what)


def _unfinished(robot: Robot, what: str, done: float, total: float, unit: str, limit_s: float) -> RuntimeError:
    robot.command(DriveCommand.body(DRIVE_MODE, 0.0, 0.0))
    robot.advance(robot.profile.dt_s)
    return RuntimeError(f"the {what} did not finish: {done:.4g} of {total:.4g} {unit} after {limit_s:.1f} s "
                        f"({TIME_LIMIT_FACTOR:g}x the time it needs, plus {TIME_ALLOWANCE_S:g} s); the robot is "
                        "stopped.  Is it blocked, stalled or slipping?")


def drive_distance(robot: Robot, distance_m: float, speed_m_s: float = 0.25, gain_per_s: float = 2.0,
                   tolerance_m: float = 0.002, settle_s: float = 0.5) -> Telemetry:
    """Drives straight ahead by distance_m (odometry), then stops.  A leg
    that does not finish in leg_time_limit_s raises RuntimeError."""
    if not (math.isfinite(distance_m) and distance_m > 0.0 and math.isfinite(speed_m_s) and speed_m_s > 0.0):
        raise ValueError(f"distance and speed must be finite and > 0, got {distance_m} m at {speed_m_s} m/s")
    dt = robot.profile.dt_s
    limit_s = drive_time_limit_s(distance_m, speed_m_s, gain_per_s)
    check_leg_fits(robot.profile.control_rate_hz, distance_m, speed_m_s, f"a drive leg of {distance_m:g} m",
                   gain_per_s, settle_s)
    parts = [robot.advance(2 * dt)]
    x0, y0, heading0 = _pose(parts)
    deadline = robot.time_s + limit_s
    along = 0.0
    while True:
        x, y, heading = _pose(parts)
        # distance along the leg's initial direction: overshoot shows as negative remaining
        along = (x - x0) * math.cos(heading0) + (y - y0) * math.sin(heading0)
        remaining = distance_m - along
        if remaining < tolerance_m:
            break
        if robot.time_s >= deadline:
            raise _unfinished(robot, "drive leg", along, distance_m, "m", limit_s)
        v = float(np.clip(gain_per_s * remaining, min(MIN_SPEED_M_S, speed_m_s), speed_m_s))
        w = 2.0 * math.remainder(heading0 - heading, 2 * math.pi)  # hold the heading
        robot.command(DriveCommand.body(DRIVE_MODE, v, w))
        parts.append(robot.advance(dt))
    robot.command(DriveCommand.body(DRIVE_MODE, 0.0, 0.0))
    parts.append(robot.advance(settle_s))
    return Telemetry.concat(parts)


def turn_angle(robot: Robot, angle_rad: float, rate_rad_s: float = 1.0, gain_per_s: float = 3.0,
               tolerance_rad: float = 0.003, settle_s: float = 0.5, *, give_up_after_s: float | None = None
               ) -> Telemetry:
    """Turns in place by angle_rad (odometry; positive counter-clockwise), then
    stops.  A turn that does not finish in leg_time_limit_s raises
    RuntimeError.  give_up_after_s: an experiment that expects an estimate
    may never arrive (a stuck gyro fusion) stops the turn then instead, and
    returns; it must check how far the turn got."""
    if angle_rad == 0.0 or not math.isfinite(angle_rad) or not (math.isfinite(rate_rad_s) and rate_rad_s > 0.0):
        raise ValueError(f"the angle must be finite and non-zero, the rate finite and > 0; got {angle_rad} rad "
                         f"at {rate_rad_s} rad/s")
    dt = robot.profile.dt_s
    limit_s = give_up_after_s if give_up_after_s is not None else \
        leg_time_limit_s(abs(angle_rad), rate_rad_s, gain_per_s, min(MIN_RATE_RAD_S, rate_rad_s))
    check_run_fits(limit_s + settle_s, robot.profile.control_rate_hz, f"a turn of {angle_rad:g} rad")
    parts = [robot.advance(2 * dt)]
    heading0 = _pose(parts)[2]
    sign = math.copysign(1.0, angle_rad)
    deadline = robot.time_s + limit_s
    while True:
        turned = _pose(parts)[2] - heading0
        remaining = sign * (angle_rad - turned)
        if remaining < tolerance_rad:
            break
        if robot.time_s >= deadline:
            if give_up_after_s is not None:
                break
            raise _unfinished(robot, "turn", turned, angle_rad, "rad", limit_s)
        w = sign * float(np.clip(gain_per_s * remaining, min(MIN_RATE_RAD_S, rate_rad_s), rate_rad_s))
        robot.command(DriveCommand.body(DRIVE_MODE, 0.0, w))
        parts.append(robot.advance(dt))
    robot.command(DriveCommand.body(DRIVE_MODE, 0.0, 0.0))
    parts.append(robot.advance(settle_s))
    return Telemetry.concat(parts)
