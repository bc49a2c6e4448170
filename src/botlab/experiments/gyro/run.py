"""Gyrodometry on the simulated robot: the report's 1 m square with a disturbance
or an IMU fault (``SCENARIOS``: slip, lift, the IMU's faults), driven three times
on the firmware's own pose estimate, once per heading estimator: ``odometry``
(the wheels only), ``gyrodometry`` (Algorithm 1 with the IMU health monitor) and
``unmonitored`` (Algorithm 1 without it).  Each run is a fresh robot with the same
seed; an estimator's heading error is its estimate minus the true heading.  A turn
whose estimate never arrives gives up after ``turn_timeout_s``.  The scenarios,
the method and the measured figures: docs/gyrodometry.md."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from botlab.calibration.store import Calibration
from botlab.core.drive import DriveCommand
from botlab.core.firmware import FirmwareConfig
from botlab.experiments.maneuvers import DRIVE_MODE, drive_distance, turn_angle
from botlab.robot.config import firmware_config
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import Robot, RobotFactory, Telemetry, require_faults
from botlab.sim import TERRAINS, Region, read_plant
from botlab.sim.plant import TerrainConfig

ESTIMATORS: tuple[str, ...] = ("odometry", "gyrodometry", "unmonitored")
ESTIMATOR_LABELS: dict[str, str] = {
    "odometry": "odometry only",
    "gyrodometry": "gyrodometry with the IMU monitor",
    "unmonitored": "the report's gyrodometry, no monitor",
}
IMU_STATE_NAMES: tuple[str, ...] = ("OK", "STARTING", "NOT_STARTED", "STALE", "FROZEN", "OUT_OF_RANGE",
                                    "NONFINITE", "RECOVERING")  # botlab_imu_state_t
# BOTLAB_GYRODOMETRY_SOURCE_GYRO and _PENDING in the heading_source_used column: a
# pending tick's gyro increment is held aside and committed once the next good
# sample proves the gyro alive, dropped when a fault is declared (imu_health.h).
GYRO_SOURCE, PENDING_SOURCE = 1, 3


def gyro_ticks(source: np.ndarray, trusted: np.ndarray) -> int:
    """Ticks whose gyro increment reached the heading: the gyro's own, and the
    pending ones that the next non-pending tick committed (a trusted one)."""
    count, pending = 0, 0
    for s, t in zip(source.astype(int), trusted.astype(bool)):
        if s == PENDING_SOURCE:
            pending += 1
            continue
        if t:
            count += pending
        pending = 0
        count += s == GYRO_SOURCE
    return int(count)

# The slip scenario's floor: a wet, smooth tile.  Traction mu = 0.1 (the
# mat's is 1.0) and no extra rolling resistance, so a wheel grips at constant
# speed and spins only when it must accelerate the robot: it can push at most
# mu N = 0.1 * 5.9 N, 0.78 m/s^2 on its half of the mass, against the ~2.5
# m/s^2 the wheel loop asks for when a leg starts.  The simulator has three
# terrain slots; in this scenario the "sand" slot carries this floor.
SLICK_FLOOR = TerrainConfig(rolling_resistance=0.0, traction=0.1, slip_stiffness=8.0)
SLICK_SLOT = "sand"
# The report's "picked up and spun around": ~0.01 rad per 20 ms step.
LIFT_RATE_RAD_S = 0.5
LIFT_ANGLE_RAD = math.pi / 2
# When a mid-run fault strikes: seconds into leg 2 (a straight leg, the gyro
# reads its bias) or into turn 2 (the gyro reads the turn rate).
FAULT_INTO_LEG_S = 2.0
FAULT_INTO_TURN_S = 0.6
# A turn whose estimate ends this far short of pi/2 gave up (turn_angle stops within 0.003 rad).
TURN_SHORT_RAD = 0.05


@dataclass(frozen=True)
class Scenario:
    key: str
    title: str
    what: str                         # one sentence for the report
    slip_patch: bool = False
    lift: bool = False
    imu_fault: str | None = None      # a botlab.sim.IMU_FAULTS name
    fault_at: str | None = None       # None: from power-up; "leg2" or "turn2"


SCENARIOS: tuple[Scenario, ...] = (
    Scenario("nominal", "Nominal square", "The 1 m square on the mat, nothing disturbs it."),
    Scenario("slip", "Wheel slip on a slick patch",
             "A slick patch (traction 0.1) lies under the right wheel at the first corner: the wheel spins "
             "as the robot turns and pulls away into leg 2, and the encoders count distance the ground never "
             "saw.", slip_patch=True),
    Scenario("lift", "Lifted and turned",
             f"After leg 1 the robot is lifted and turned a quarter turn by hand at {LIFT_RATE_RAD_S:g} rad/s "
             "with its wheels still, then put down and the square goes on.", lift=True),
    Scenario("imu-freeze", "IMU freezes mid-run",
             f"The gyro freezes {FAULT_INTO_LEG_S:g} s into leg 2: it goes on delivering its last value, bit for "
             "bit.", imu_fault="freeze", fault_at="leg2"),
    Scenario("imu-never-starts", "IMU never starts",
             "The IMU never delivers a sample (the report's IMU that did not turn on); the gyro reads 0.",
             imu_fault="never-starts"),
    Scenario("imu-stop", "IMU stops delivering",
             f"The IMU stops delivering {FAULT_INTO_LEG_S:g} s into leg 2; the firmware keeps the last value.",
             imu_fault="stop", fault_at="leg2"),
    Scenario("imu-zero", "Gyro reads zero mid-turn",
             f"From {FAULT_INTO_TURN_S:g} s into turn 2 the gyro reads exactly 0: a freeze to a new value, whose "
             "first sample the monitor cannot tell from a live one.", imu_fault="zero", fault_at="turn2"),
)
SCENARIO_KEYS: tuple[str, ...] = tuple(s.key for s in SCENARIOS)
FAULT_SCENARIOS: tuple[str, ...] = tuple(s.key for s in SCENARIOS if s.imu_fault)


def scenario(key: str) -> Scenario:
    for s in SCENARIOS:
        if s.key == key:
            return s
    raise ValueError(f"unknown gyrodometry scenario {key!r}; valid: {', '.join(SCENARIO_KEYS)}")


@dataclass(frozen=True)
class EstimatorRun:
    """One estimator through one scenario.  Angles in radians."""

    estimator: str
    heading_error_rad: float          # estimate - truth at the end of the square
    max_abs_heading_error_rad: float  # over the run
    true_end_heading_error_rad: float # true heading change - 2 pi (wrapped): where the robot really points
    true_end_position_error_m: float  # true end against the start
    gyro_steps: int                   # ticks whose heading increment came from the gyro
    final_imu_state: str
    turns_timed_out: int              # turns whose estimate never arrived
    time_s: np.ndarray = field(repr=False)             # from the start of the run
    heading_error_series_rad: np.ndarray = field(repr=False)
    telemetry: Telemetry = field(repr=False)

    def as_dict(self) -> dict[str, float | int | str]:
        return {
            "heading_error_deg": math.degrees(self.heading_error_rad),
            "max_abs_heading_error_deg": math.degrees(self.max_abs_heading_error_rad),
            "true_end_heading_error_deg": math.degrees(self.true_end_heading_error_rad),
            "true_end_position_error_m": self.true_end_position_error_m,
            "gyro_steps": self.gyro_steps,
            "final_imu_state": self.final_imu_state,
            "turns_timed_out": self.turns_timed_out,
        }


@dataclass(frozen=True)
class ScenarioResult:
    scenario: Scenario
    side_m: float
    runs: dict[str, EstimatorRun]     # by estimator
    disturbance_time_s: float | None  # when the disturbance or fault began (odometry run's clock)

    def heading_error_deg(self, estimator: str) -> float:
        return math.degrees(self.runs[estimator].heading_error_rad)

    def as_dict(self) -> dict:
        return {"side_m": self.side_m, "disturbance_time_s": self.disturbance_time_s,
                **{name: run.as_dict() for name, run in self.runs.items()}}


def estimator_config(profile: RobotProfile, calibration: Calibration | None, estimator: str) -> FirmwareConfig:
    if estimator not in ESTIMATORS:
        raise ValueError(f"unknown heading estimator {estimator!r}; valid: {', '.join(ESTIMATORS)}")
    source = "odometry" if estimator == "odometry" else "gyrodometry"
    return firmware_config(profile, calibration, gains="frame-advanced", heading_source=source,
                           gyro_use_health=estimator != "unmonitored")


def slip_patch(side_m: float) -> Region:
    """Under the right wheel at the first corner (side_m, 0) and the first 0.3 m
    of leg 2: after the left turn the right wheel stands at x = side + b/2."""
    return Region(side_m + 0.03, -0.1, side_m + 0.3, 0.3, SLICK_SLOT)


def _lift_and_turn(robot: Robot, rate_rad_s: float, angle_rad: float) -> Telemetry:
    """Lifted with the wheels still, turned by angle_rad, put down, let settle."""
    faults = require_faults(robot, "the lift scenario")
    robot.command(DriveCommand.body(DRIVE_MODE, 0.0, 0.0))
    faults.hand_turn(rate_rad_s)
    held = robot.advance(abs(angle_rad / rate_rad_s))
    faults.hand_turn(0.0)
    return Telemetry.concat([held, robot.advance(0.5)])


def _drive(robot: Robot, s: Scenario, side_m: float, speed_m_s: float, turn_rate_rad_s: float,
           turn_timeout_s: float) -> tuple[Telemetry, float | None, int]:
    """The square (left turns) with the scenario's disturbance; returns the log,
    when the disturbance began and how many turns timed out."""
    parts: list[Telemetry] = []
    began: float | None = None
    timed_out = 0
    if s.imu_fault is not None and s.fault_at is None:
        began = robot.faults.imu_fault(s.imu_fault)  # before the first tick: from power-up
    for leg in range(1, 5):
        if s.imu_fault is not None and s.fault_at == f"leg{leg}":
            began = robot.faults.imu_fault(s.imu_fault, FAULT_INTO_LEG_S)
        parts.append(drive_distance(robot, side_m, speed_m_s=speed_m_s))
        if s.lift and leg == 1:
            began = robot.time_s
            parts.append(_lift_and_turn(robot, LIFT_RATE_RAD_S, LIFT_ANGLE_RAD))
        if s.imu_fault is not None and s.fault_at == f"turn{leg}":
            began = robot.faults.imu_fault(s.imu_fault, FAULT_INTO_TURN_S)
        turn = turn_angle(robot, math.pi / 2, rate_rad_s=turn_rate_rad_s, give_up_after_s=turn_timeout_s)
        parts.append(turn)
        # the estimate never arrived at the quarter turn: turn_angle gave up
        turned = turn.last("odo_heading_unwrapped_rad") - turn.odo_heading_unwrapped_rad[0]
        if turned < math.pi / 2 - TURN_SHORT_RAD:
            timed_out += 1
    return Telemetry.concat(parts), began, timed_out


def _estimator_run(estimator: str, log: Telemetry, timed_out: int) -> EstimatorRun:
    t = log.time_s - log.time_s[0]
    # The odometry starts at the start pose (reset there), so the error starts at 0.
    error = log.odo_heading_unwrapped_rad - log.heading_unwrapped_rad
    turned = log.last("heading_unwrapped_rad") - log.heading_unwrapped_rad[0]
    x0, y0 = log.x_m[0], log.y_m[0]
    state = int(log.last("imu_state"))
    return EstimatorRun(
        estimator=estimator,
        heading_error_rad=float(error[-1]),
        max_abs_heading_error_rad=float(np.max(np.abs(error))),
        true_end_heading_error_rad=math.remainder(turned - 2 * math.pi, 2 * math.pi),
        true_end_position_error_m=math.hypot(log.last("x_m") - x0, log.last("y_m") - y0),
        gyro_steps=gyro_ticks(log.heading_source_used, log.imu_trusted) if estimator != "odometry" else 0,
        final_imu_state=IMU_STATE_NAMES[state] if 0 <= state < len(IMU_STATE_NAMES) else str(state),
        turns_timed_out=timed_out,
        time_s=t,
        heading_error_series_rad=error,
        telemetry=log,
    )


def _first_on_patch_s(log: Telemetry) -> float | None:
    """When a wheel first stood on the patch (the terrain columns hold slot indices)."""
    on = (log.terrain_left == TERRAINS.index(SLICK_SLOT)) | (log.terrain_right == TERRAINS.index(SLICK_SLOT))
    return float(log.time_s[np.argmax(on)]) if np.any(on) else None


def run_scenario(factory: RobotFactory, profile: RobotProfile, key: str, *, seed: int = 1,
                 calibration: Calibration | None = None, side_m: float = 1.0, speed_m_s: float = 0.25,
                 turn_rate_rad_s: float = 1.0, turn_timeout_s: float = 6.0,
                 estimators: tuple[str, ...] = ESTIMATORS) -> ScenarioResult:
    """One scenario, once per estimator, each a fresh simulated robot with the same seed.

    factory must build robots with ground truth, and for the IMU-fault and
    lift scenarios fault injection (``Robot.faults``): the simulator's,
    ``botlab.sim.sim_robot_factory``.  The slip scenario's floor goes to the
    factory as the options ``plant`` and ``regions``.
    """
    s = scenario(key)
    if not (math.isfinite(side_m) and side_m > 0.0):
        raise ValueError(f"side must be a positive number of metres, got {side_m}")
    options: dict = {}
    if s.slip_patch:
        plant = read_plant(profile)
        options["plant"] = replace(plant, terrains={**plant.terrains, SLICK_SLOT: SLICK_FLOOR})
        options["regions"] = (slip_patch(side_m),)
    runs: dict[str, EstimatorRun] = {}
    began_first: float | None = None
    for estimator in estimators:
        robot = factory(estimator_config(profile, calibration, estimator), seed=seed, **options)
        if not robot.has_truth:
            raise ValueError("the gyrodometry scenarios need a robot with ground truth (the simulator)")
        if s.imu_fault is not None or s.lift:
            require_faults(robot, f"the gyrodometry scenario {s.key!r}")
        log, began, timed_out = _drive(robot, s, side_m, speed_m_s, turn_rate_rad_s, turn_timeout_s)
        if s.slip_patch:
            began = _first_on_patch_s(log)
        if began_first is None and began is not None:
            began_first = began - log.time_s[0]
        runs[estimator] = _estimator_run(estimator, log, timed_out)
    return ScenarioResult(s, side_m, runs, began_first)


def run_scenarios(factory: RobotFactory, profile: RobotProfile, keys: tuple[str, ...] = SCENARIO_KEYS,
                  **options) -> dict[str, ScenarioResult]:
    return {key: run_scenario(factory, profile, key, **options) for key in keys}


__all__ = [
    "ESTIMATORS", "ESTIMATOR_LABELS", "FAULT_SCENARIOS", "LIFT_ANGLE_RAD", "LIFT_RATE_RAD_S", "SCENARIOS",
    "SCENARIO_KEYS", "SLICK_FLOOR", "EstimatorRun", "Scenario", "ScenarioResult", "estimator_config",
    "run_scenario", "run_scenarios", "scenario", "slip_patch",
]
