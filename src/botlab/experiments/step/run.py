"""Step responses of the drive controllers (the report's Fig. 6, 8, 11-16).

The robot idles for `lead_s`, then the set-point (vx or wz) is commanded for
`duration_s`; the open-loop test then reverses for as long (the report drove
forward, then back).  Metrics (botlab.metrics) are computed on the robot's
own measured body velocity (encoders), from the command onwards; where the
robot has ground truth, the true velocity's metrics are given beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from botlab.calibration.store import Calibration
from botlab.core.drive import DriveCommand
from botlab.experiments.step.options import CONTROLLERS
from botlab.metrics import StepMetrics, step_metrics
from botlab.names import parse_choice
from botlab.robot.config import firmware_config
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import RobotFactory, Telemetry

# CLI name -> (drive mode, gain preset)
# Set-points beyond these are no step a small robot can answer (a typo such
# as --vx 1e30): refused rather than reported as a response that never rose.
MAX_STEP_V_M_S = 10.0
MAX_STEP_W_RAD_S = 100.0
# The report's set-points and durations.
REPORT_LINEAR_STEPS = ((0.25, 2.0), (0.5, 2.0), (1.0, 1.0))
REPORT_ANGULAR_STEPS = ((math.pi / 8, 2.0), (math.pi / 2, 2.0), (math.pi, 2.0))


def check_controller(name: str) -> tuple[str, str]:
    return CONTROLLERS[parse_choice(name, CONTROLLERS, "controller")]


@dataclass(frozen=True)
class StepResult:
    controller: str
    vx_m_s: float
    wz_rad_s: float
    duration_s: float
    terrain: str
    command_time_s: float
    metrics: StepMetrics                 # on the measured velocity
    true_metrics: StepMetrics | None     # on the true velocity, where known
    reverse_metrics: StepMetrics | None  # open loop's reverse leg
    telemetry: Telemetry = field(repr=False)

    @property
    def quantity(self) -> str:
        return "v" if self.vx_m_s != 0.0 else "w"

    @property
    def setpoint(self) -> float:
        return self.vx_m_s if self.vx_m_s != 0.0 else self.wz_rad_s


def body_velocity(log: Telemetry, quantity: str, truth: bool) -> np.ndarray:
    """Measured (or true) forward or turn rate of every row."""
    if not truth:
        return log.measured_v_m_s if quantity == "v" else log.measured_w_rad_s
    heading = log.heading_unwrapped_rad
    if quantity == "w":
        return np.gradient(heading, log.time_s)
    vx = np.gradient(log.x_m, log.time_s)
    vy = np.gradient(log.y_m, log.time_s)
    return vx * np.cos(log.heading_rad) + vy * np.sin(log.heading_rad)


def _metrics(log: Telemetry, t0: float, quantity: str, setpoint: float, truth: bool,
             initial: float = 0.0) -> StepMetrics:
    """Metrics of the step from `initial` to `setpoint` commanded at t0."""
    leg = log.window(t0, math.inf)
    y = body_velocity(leg, quantity, truth) - initial
    t = np.concatenate([[t0], leg.time_s])
    return step_metrics(t, np.concatenate([[0.0], y]), setpoint - initial)


def run_step(factory: RobotFactory, profile: RobotProfile, controller: str, *, vx_m_s: float = 0.0,
             wz_rad_s: float = 0.0, duration_s: float = 2.0, seed: int = 1, terrain: str = "mat",
             calibration: Calibration | None = None, lead_s: float = 0.2) -> StepResult:
    mode, preset = check_controller(controller)
    if (vx_m_s == 0.0) == (wz_rad_s == 0.0):
        raise ValueError("give exactly one non-zero set-point: vx_m_s or wz_rad_s")
    if not all(math.isfinite(x) for x in (vx_m_s, wz_rad_s)) or not duration_s > 0.0:
        raise ValueError("set-points must be finite and the duration > 0")
    if abs(vx_m_s) > MAX_STEP_V_M_S or abs(wz_rad_s) > MAX_STEP_W_RAD_S:
        raise ValueError(f"a step set-point must be within {MAX_STEP_V_M_S:g} m/s and {MAX_STEP_W_RAD_S:g} rad/s, "
                         f"got vx {vx_m_s:g} m/s, wz {wz_rad_s:g} rad/s")
    robot = factory(firmware_config(profile, calibration, gains=preset), terrain=terrain, seed=seed)
    parts = [robot.advance(lead_s)]
    t0 = robot.time_s
    robot.command(DriveCommand.body(mode, vx_m_s, wz_rad_s))
    parts.append(robot.advance(duration_s))
    reverse_t0 = None
    if controller == "open-loop":
        reverse_t0 = robot.time_s
        robot.command(DriveCommand.body(mode, -vx_m_s, -wz_rad_s))
        parts.append(robot.advance(duration_s))
    robot.command(DriveCommand.body(mode, 0.0, 0.0))
    parts.append(robot.advance(0.5))
    log = Telemetry.concat(parts)
    quantity = "v" if vx_m_s != 0.0 else "w"
    setpoint = vx_m_s if vx_m_s != 0.0 else wz_rad_s
    forward_leg = log.window(0.0, t0 + duration_s + 1e-9)
    measured = _metrics(forward_leg, t0, quantity, setpoint, truth=False)
    true = _metrics(forward_leg, t0, quantity, setpoint, truth=True) if robot.has_truth else None
    reverse = None
    if reverse_t0 is not None:
        reverse = _metrics(log.window(0.0, reverse_t0 + duration_s + 1e-9), reverse_t0, quantity, -setpoint,
                           truth=False, initial=setpoint)
    return StepResult(controller, vx_m_s, wz_rad_s, duration_s, terrain, t0, measured, true, reverse, log)
