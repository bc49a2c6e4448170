"""The report's 1 m square: four legs of `side_m`, each followed by a left
turn of pi/2, driven on the robot's own odometry, timed.  Reports the true
end pose against the start (what a tape measure shows) and odometry against
truth at the end (what dead reckoning believes).  Fig. 17-18 of the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from botlab.calibration.store import Calibration
from botlab.experiments.maneuvers import run_legs, square_legs
from botlab.robot.config import firmware_config
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import RobotFactory, Telemetry


@dataclass(frozen=True)
class SquareResult:
    side_m: float
    time_s: float
    true_end_position_error_m: float | None
    true_end_heading_error_rad: float | None
    odometry_vs_truth_position_error_m: float | None
    odometry_vs_truth_heading_error_rad: float | None
    odometry_end_position_error_m: float  # odometry's own end pose against the start
    telemetry: Telemetry = field(repr=False)

    def as_dict(self) -> dict[str, float | None]:
        return {k: getattr(self, k) for k in (
            "side_m", "time_s", "true_end_position_error_m", "true_end_heading_error_rad",
            "odometry_vs_truth_position_error_m", "odometry_vs_truth_heading_error_rad",
            "odometry_end_position_error_m")}


def drive_square(robot, side_m: float, speed_m_s: float, turn_rate_rad_s: float,
                 clockwise: bool = False) -> Telemetry:
    """Four legs and four turns in place (counter-clockwise unless clockwise),
    one plan; a leg that does not finish raises RuntimeError (the robot stopped)."""
    return run_legs(robot, square_legs(side_m, speed_m_s, turn_rate_rad_s, clockwise)).telemetry


def run_square(factory: RobotFactory, profile: RobotProfile, *, side_m: float = 1.0, seed: int = 1,
               terrain: str = "mat", calibration: Calibration | None = None, speed_m_s: float = 0.25,
               turn_rate_rad_s: float = 1.0, heading_source: str | None = None) -> SquareResult:
    if not side_m > 0.0 or not math.isfinite(side_m):
        raise ValueError(f"side_m must be a positive number of metres, got {side_m}")
    robot = factory(firmware_config(profile, calibration, gains="frame-advanced", heading_source=heading_source),
                    terrain=terrain, seed=seed)
    start_t = robot.time_s
    log = drive_square(robot, side_m, speed_m_s, turn_rate_rad_s)
    odo_end = math.hypot(log.last("odo_x_m") - log.odo_x_m[0], log.last("odo_y_m") - log.odo_y_m[0])
    truth = dict.fromkeys(("true_pos", "true_heading", "odo_pos", "odo_heading"))
    if robot.has_truth:
        x0, y0, h0 = log.x_m[0], log.y_m[0], log.heading_unwrapped_rad[0]
        truth["true_pos"] = math.hypot(log.last("x_m") - x0, log.last("y_m") - y0)
        # a full square turns 2 pi: the heading error is what is left of it
        truth["true_heading"] = math.remainder(log.last("heading_unwrapped_rad") - h0 - 2 * math.pi, 2 * math.pi)
        truth["odo_pos"] = math.hypot(log.last("odo_x_m") - log.last("x_m"), log.last("odo_y_m") - log.last("y_m"))
        truth["odo_heading"] = math.remainder(log.last("odo_heading_unwrapped_rad") - log.last("heading_unwrapped_rad"),
                                              2 * math.pi)
    return SquareResult(side_m, robot.time_s - start_t, truth["true_pos"], truth["true_heading"], truth["odo_pos"],
                        truth["odo_heading"], odo_end, log)
