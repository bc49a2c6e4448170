"""Closed-loop maneuvers on the robot's own odometry: drive a distance, turn
an angle, as a host program on the MBot would.  Each is a plan
(botlab.robot.plan: the core's maneuver law, core/include/botlab/maneuver.h)
run by the robot in one call:

    v = clamp(k_v * remaining_m, v_min, v_max)    until remaining < tol_m
    w = clamp(k_w * remaining_rad, w_min, w_max)   until remaining < tol_rad

The robot then stops and is given `settle_s` to come to rest.  A leg that
has not finished in a few times what it needs (leg_time_limit_s) is a fault:
it raises, the robot stopped, rather than returning a shorter leg.
"""

from __future__ import annotations

import math

from botlab.robot.plan import (DRIVE_MODE, MIN_RATE_RAD_S, MIN_SPEED_M_S, TIME_ALLOWANCE_S, TIME_LIMIT_FACTOR,
                               Drive, PlanRun, Turn, drive_time_limit_s, leg_time_limit_s)
from botlab.robot.protocol import Robot, Telemetry, check_run_fits

__all__ = ["DRIVE_MODE", "MIN_RATE_RAD_S", "MIN_SPEED_M_S", "check_leg_fits", "drive_distance",
           "drive_time_limit_s", "leg_time_limit_s", "run_legs", "square_legs", "turn_angle"]


def check_leg_fits(control_rate_hz: float, distance_m: float, speed_m_s: float, what: str,
                   gain_per_s: float = 2.0, settle_s: float = 0.5) -> None:
    """Refuses, before anything is driven, a leg whose log would not fit in memory."""
    check_run_fits(drive_time_limit_s(distance_m, speed_m_s, gain_per_s) + settle_s, control_rate_hz, what)


def _fault(run: PlanRun) -> RuntimeError:
    failed = run.failure()
    step = failed.step
    what, total, unit = ("drive leg", step.distance_m, "m") if isinstance(step, Drive) else \
        ("turn", step.angle_rad, "rad")
    return RuntimeError(f"the {what} did not finish: {failed.progress:.4g} of {total:.4g} {unit} after "
                        f"{step.time_limit_s:.1f} s ({TIME_LIMIT_FACTOR:g}x the time it needs, plus "
                        f"{TIME_ALLOWANCE_S:g} s); the robot is stopped.  Is it blocked, stalled or slipping?")


def run_legs(robot: Robot, legs: list[Drive | Turn]) -> PlanRun:
    """The legs as one plan; a leg that timed out raises RuntimeError (the robot stopped)."""
    run = robot.run_plan(legs)
    if run.failed:
        raise _fault(run)
    return run


def drive_distance(robot: Robot, distance_m: float, speed_m_s: float = 0.25, gain_per_s: float = 2.0,
                   tolerance_m: float = 0.002, settle_s: float = 0.5) -> Telemetry:
    """Drives straight ahead by distance_m (odometry), then stops.  A leg
    that does not finish in leg_time_limit_s raises RuntimeError."""
    leg = Drive(distance_m, speed_m_s, gain_per_s, tolerance_m, settle_s)
    check_leg_fits(robot.profile.control_rate_hz, distance_m, speed_m_s, f"a drive leg of {distance_m:g} m",
                   gain_per_s, settle_s)
    return run_legs(robot, [leg]).telemetry


def turn_angle(robot: Robot, angle_rad: float, rate_rad_s: float = 1.0, gain_per_s: float = 3.0,
               tolerance_rad: float = 0.003, settle_s: float = 0.5, *, give_up_after_s: float | None = None
               ) -> Telemetry:
    """Turns in place by angle_rad (odometry; positive counter-clockwise), then
    stops.  A turn that does not finish in leg_time_limit_s raises
    RuntimeError.  give_up_after_s: an experiment that expects an estimate
    may never arrive (a stuck gyro fusion) stops the turn then instead, and
    returns; it must check how far the turn got."""
    leg = Turn(angle_rad, rate_rad_s, gain_per_s, tolerance_rad, settle_s, give_up_after_s)
    check_run_fits(leg.time_limit_s + settle_s, robot.profile.control_rate_hz,
                   f"a turn of {angle_rad:g} rad")
    return run_legs(robot, [leg]).telemetry


def square_legs(side_m: float, speed_m_s: float, turn_rate_rad_s: float, clockwise: bool = False
                ) -> list[Drive | Turn]:
    """Four legs and four turns in place (counter-clockwise unless clockwise)."""
    turn = -math.pi / 2 if clockwise else math.pi / 2
    return [leg for _ in range(4) for leg in (Drive(side_m, speed_m_s), Turn(turn, turn_rate_rad_s))]
