"""The report's odometry validation: a 1 m straight and rotations of pi/2,
pi, 3pi/2 and 2pi, each driven on the robot's own odometry, then odometry's
displacement against the true one:

    error % = 100 * (odometry - truth) / truth

(The report moved the robot by hand and read the odometry: within 1 % on the
straight and 10 % on the rotations.)  The truth is the simulator's, or on a
real robot what ``measure`` returns after each trial (a tape measure, a
protractor); without either a trial reports the odometry only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from botlab.calibration.store import Calibration
from botlab.experiments.maneuvers import drive_distance, turn_angle
from botlab.robot.config import firmware_config
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import RobotFactory, Telemetry

REPORT_TESTS: tuple[tuple[str, float], ...] = (
    ("straight", 1.0), ("rotation", math.pi / 2), ("rotation", math.pi), ("rotation", 3 * math.pi / 2),
    ("rotation", 2 * math.pi),
)


@dataclass(frozen=True)
class OdometryTrial:
    kind: str           # "straight" (m) or "rotation" (rad)
    target: float
    odometry: float     # displacement odometry reports
    truth: float | None  # true displacement (None: not known on this robot)
    telemetry: Telemetry = field(repr=False)

    @property
    def error_pct(self) -> float | None:
        return None if self.truth is None else 100.0 * (self.odometry - self.truth) / self.truth


def _odometry(log: Telemetry, kind: str) -> float:
    if kind == "straight":
        return math.hypot(log.last("odo_x_m") - log.odo_x_m[0], log.last("odo_y_m") - log.odo_y_m[0])
    return log.last("odo_heading_unwrapped_rad") - log.odo_heading_unwrapped_rad[0]


def _truth(log: Telemetry, kind: str) -> float:
    if kind == "straight":
        return math.hypot(log.last("x_m") - log.x_m[0], log.last("y_m") - log.y_m[0])
    return log.last("heading_unwrapped_rad") - log.heading_unwrapped_rad[0]


# measure(kind, target, odometry) -> the true displacement (m or rad), measured by hand
Measure = Callable[[str, float, float], float]


def run_odometry_check(factory: RobotFactory, profile: RobotProfile, *, seed: int = 1, terrain: str = "mat",
                       calibration: Calibration | None = None,
                       tests: tuple[tuple[str, float], ...] = REPORT_TESTS,
                       measure: Measure | None = None) -> list[OdometryTrial]:
    trials = []
    for index, (kind, target) in enumerate(tests):
        robot = factory(firmware_config(profile, calibration, gains="frame-advanced"), terrain=terrain,
                        seed=seed + index)
        log = drive_distance(robot, target) if kind == "straight" else turn_angle(robot, target)
        odo = _odometry(log, kind)
        if robot.has_truth:
            true = _truth(log, kind)
        elif measure is not None:
            true = float(measure(kind, target, odo))
        else:
            true = None
        trials.append(OdometryTrial(kind, target, odo, true, log))
    return trials
