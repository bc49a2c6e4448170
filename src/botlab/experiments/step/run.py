"""Step responses of the drive controllers (the report's Fig. 6, 8, 11-16).

The robot idles for `lead_s`, then the set-point (vx or wz) is commanded for
`duration_s`; the open-loop test then reverses for as long (the report drove
forward, then back).  Metrics (botlab.metrics) are computed on the robot's
own measured body velocity (encoders), from the command onwards; where the
robot has ground truth, the true velocity's metrics are given beside them, and
a straight step's drift (heading change and cross-track offset of its forward
leg, botlab.metrics.straight_drift) on the true pose (docs/lab.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from botlab.calibration.store import Calibration
from botlab.core.drive import DriveCommand, DriveGains
from botlab.experiments.step.options import CONTROLLERS
from botlab.metrics import StepMetrics, StraightDrift, derivative, step_metrics, straight_drift
from botlab.names import parse_choice
from botlab.robot.config import firmware_config
from botlab.robot.plan import Hold, Wait
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import RobotFactory, Telemetry, check_run_ticks
from botlab.robot.steps import REPORT_ANGULAR_STEPS, REPORT_LINEAR_STEPS  # re-exported

# CLI name -> (drive mode, gain preset)
# Set-points beyond these are no step a small robot can answer (a typo such
# as --vx 1e30): refused rather than reported as a response that never rose.
MAX_STEP_V_M_S = 10.0
MAX_STEP_W_RAD_S = 100.0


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
    drift: StraightDrift | None = None   # a straight (vx) step's forward leg on the true pose, where known

    @property
    def quantity(self) -> str:
        return "v" if self.vx_m_s != 0.0 else "w"

    @property
    def setpoint(self) -> float:
        return self.vx_m_s if self.vx_m_s != 0.0 else self.wz_rad_s


def body_velocity(log: Telemetry, quantity: str, truth: bool) -> np.ndarray:
    """Measured (or true) forward or turn rate of every row."""
    return _velocity(log.columns, slice(None), quantity, truth)


def _velocity(columns, rows: slice, quantity: str, truth: bool) -> np.ndarray:
    """body_velocity of the rows: the measured one as logged, the true one
    differentiated from the true pose (botlab.metrics.derivative)."""
    if not truth:
        return columns["measured_v_m_s" if quantity == "v" else "measured_w_rad_s"][rows]
    t = columns["time_s"][rows]
    if quantity == "w":
        return derivative(columns["heading_unwrapped_rad"][rows], t)
    heading = columns["heading_rad"][rows]
    return (derivative(columns["x_m"][rows], t) * np.cos(heading) +
            derivative(columns["y_m"][rows], t) * np.sin(heading))


def _metrics(log: Telemetry, rows: slice, t0: float, quantity: str, setpoint: float, truth: bool,
             initial: float = 0.0) -> StepMetrics:
    """Metrics of the step from `initial` to `setpoint` commanded at t0, on the leg's rows."""
    y = _velocity(log.columns, rows, quantity, truth)
    t = np.concatenate(((t0,), log.columns["time_s"][rows]))
    return step_metrics(t, np.concatenate(((0.0,), y - initial)), setpoint - initial)


def _drift(log: Telemetry, rows: slice) -> StraightDrift:
    """The forward leg's drift on the true pose, from the pose the command found
    (the row before the leg's first) to the leg's last row."""
    start = max(rows.start - 1, 0) if rows.start is not None else 0
    leg = slice(start, rows.stop)
    c = log.columns
    return straight_drift(c["x_m"][leg], c["y_m"][leg], c["heading_unwrapped_rad"][leg])


def run_step(factory: RobotFactory, profile: RobotProfile, controller: str, *, vx_m_s: float = 0.0,
             wz_rad_s: float = 0.0, duration_s: float = 2.0, seed: int = 1, terrain: str = "mat",
             calibration: Calibration | None = None, lead_s: float = 0.2,
             gains: DriveGains | None = None) -> StepResult:
    """gains: the controller's own preset when None (a sweep passes others)."""
    mode, preset = check_controller(controller)
    if (vx_m_s == 0.0) == (wz_rad_s == 0.0):
        raise ValueError("give exactly one non-zero set-point: vx_m_s or wz_rad_s")
    if not all(math.isfinite(x) for x in (vx_m_s, wz_rad_s)) or not duration_s > 0.0:
        raise ValueError("set-points must be finite and the duration > 0")
    check_run_ticks(duration_s, profile.control_rate_hz, "the step's duration_s")  # its metrics need rows
    if abs(vx_m_s) > MAX_STEP_V_M_S or abs(wz_rad_s) > MAX_STEP_W_RAD_S:
        raise ValueError(f"a step set-point must be within {MAX_STEP_V_M_S:g} m/s and {MAX_STEP_W_RAD_S:g} rad/s, "
                         f"got vx {vx_m_s:g} m/s, wz {wz_rad_s:g} rad/s")
    robot = factory(firmware_config(profile, calibration, gains=preset if gains is None else gains), terrain=terrain, seed=seed)
    steps = [Wait(lead_s), Hold(DriveCommand.body(mode, vx_m_s, wz_rad_s), duration_s)]
    if controller == "open-loop":
        steps.append(Hold(DriveCommand.body(mode, -vx_m_s, -wz_rad_s), duration_s))
    steps.append(Hold(DriveCommand.body(mode, 0.0, 0.0), 0.5))
    run = robot.run_plan(steps)  # the simulator: one call
    log = run.telemetry
    # the first tick the command acts on
    t0 = run.steps[1].start_s
    reverse_t0 = run.steps[2].start_s if controller == "open-loop" else None
    quantity = "v" if vx_m_s != 0.0 else "w"
    setpoint = vx_m_s if vx_m_s != 0.0 else wz_rad_s
    forward = run.steps[1].rows
    measured = _metrics(log, forward, t0, quantity, setpoint, truth=False)
    true = _metrics(log, forward, t0, quantity, setpoint, truth=True) if robot.has_truth else None
    drift = _drift(log, forward) if robot.has_truth and quantity == "v" else None
    reverse = None
    if reverse_t0 is not None:
        reverse = _metrics(log, run.steps[2].rows, reverse_t0, quantity, -setpoint, truth=False, initial=setpoint)
    return StepResult(controller, vx_m_s, wz_rad_s, duration_s, terrain, t0, measured, true, reverse, log,
                      drift)
