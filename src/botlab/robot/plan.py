"""A host program as data: the plan a robot runs in one call.

A plan is a list of steps, each what an MBot host program does tick by tick (the rules: plan.h):

    Hold(command, duration_s)   the command, streamed for duration_s
    Wait(duration_s)            no new command: the last one stands (streamed)
    Drive(distance_m, ...)      straight ahead by distance_m on odometry, then stop and settle
    Turn(angle_rad, ...)        in place by angle_rad (CCW positive), then stop and settle
    Follow(follower, ...)       a path to its goal (botlab.core.path_follower), then stop and settle

``robot.run_plan(steps)`` runs it through the core's one sequencer: inside the
simulator's loop in C, or tick by tick on any other robot (``run_plan_per_tick``).
This module holds the steps, their conversion to and from the C steps (``c_steps``,
``plan_run``) and that loop; a drive or turn past its time limit stops the robot
and the rest is not run (``PlanRun.failed``).  docs/simulator.md, "Plans"."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from botlab import _core
from botlab.core._convert import from_c, to_c_cached
from botlab.core.drive import DriveCommand
from botlab.core.maneuver import ManeuverConfig
from botlab.core.path_follower import PathFollower
from botlab.robot.protocol import Telemetry, check_run_fits

DRIVE_MODE = "frame-advanced"
# How each step ended: the C outcome table's order (plan.h; a test compares them).
OUTCOMES = ("not_run", "completed", "timed_out", "gave_up", "aborted")
KINDS = ("hold", "maneuver", "follow", "wait")  # the C kind table's order

# A leg may take this many times what it needs at its speed limit (plus a
# fixed allowance for the start) before it is a fault: a blocked, stalled or
# slipping robot, never a result.
TIME_LIMIT_FACTOR = 3.0
TIME_ALLOWANCE_S = 5.0
MIN_SPEED_M_S = 0.03
MIN_RATE_RAD_S = 0.1
LEAD_TICKS = 2  # a leg starts from the pose two ticks in (the robot at rest)


def leg_time_limit_s(amount: float, top: float, gain_per_s: float, floor: float) -> float:
    """What a leg of `amount` (m or rad) may take: the proportional law
    cruises at `top` to within top/gain of the end, closes exponentially
    (rate `gain`) down to floor/gain, then creeps at `floor`."""
    cruise_s = max(amount - top / gain_per_s, 0.0) / top
    closing_s = math.log(max(top / floor, 1.0)) / gain_per_s + 1.0 / gain_per_s
    return TIME_LIMIT_FACTOR * (cruise_s + closing_s) + TIME_ALLOWANCE_S


def drive_time_limit_s(distance_m: float, speed_m_s: float, gain_per_s: float = 2.0) -> float:
    """leg_time_limit_s of a Drive."""
    return leg_time_limit_s(distance_m, speed_m_s, gain_per_s, min(MIN_SPEED_M_S, speed_m_s))


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value}")
    return value


def _not_negative(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{name} must be finite and >= 0, got {value}")
    return value


@dataclass(frozen=True)
class Hold:
    command: DriveCommand
    duration_s: float

    def __post_init__(self) -> None:
        if not isinstance(self.command, DriveCommand):
            raise TypeError(f"Hold needs a DriveCommand, got {type(self.command).__name__}")
        _not_negative("a hold's duration_s", self.duration_s)


@dataclass(frozen=True)
class Wait:
    """No new command for duration_s: the last one, if any, stands (the host
    keeps streaming it, as the robot's own advance() does)."""

    duration_s: float

    def __post_init__(self) -> None:
        _not_negative("a wait's duration_s", self.duration_s)


@dataclass(frozen=True)
class Drive:
    distance_m: float
    speed_m_s: float = 0.25
    gain_per_s: float = 2.0
    tolerance_m: float = 0.002
    settle_s: float = 0.5
    mode: str = DRIVE_MODE

    def __post_init__(self) -> None:
        if not (math.isfinite(self.distance_m) and self.distance_m > 0.0 and math.isfinite(self.speed_m_s)
                and self.speed_m_s > 0.0):
            raise ValueError(f"distance and speed must be finite and > 0, got {self.distance_m} m at "
                             f"{self.speed_m_s} m/s")
        _positive("a drive's gain_per_s", self.gain_per_s)
        _positive("a drive's tolerance_m", self.tolerance_m)
        _not_negative("a drive's settle_s", self.settle_s)

    @property
    def time_limit_s(self) -> float:
        return drive_time_limit_s(self.distance_m, self.speed_m_s, self.gain_per_s)

    def maneuver(self) -> ManeuverConfig:
        return ManeuverConfig(kind="drive", amount=self.distance_m, top=self.speed_m_s, floor=MIN_SPEED_M_S,
                              gain_per_s=self.gain_per_s, heading_hold_gain_per_s=2.0,
                              tolerance=self.tolerance_m, time_limit_s=self.time_limit_s, give_up=False)


@dataclass(frozen=True)
class Turn:
    """give_up_after_s: an experiment that expects an estimate may never
    arrive (a stuck gyro fusion) ends the turn then instead, as a result
    ("gave_up"), and checks how far it got."""

    angle_rad: float
    rate_rad_s: float = 1.0
    gain_per_s: float = 3.0
    tolerance_rad: float = 0.003
    settle_s: float = 0.5
    give_up_after_s: float | None = None
    mode: str = DRIVE_MODE

    def __post_init__(self) -> None:
        if self.angle_rad == 0.0 or not math.isfinite(self.angle_rad) or not (
                math.isfinite(self.rate_rad_s) and self.rate_rad_s > 0.0):
            raise ValueError(f"the angle must be finite and non-zero, the rate finite and > 0; got "
                             f"{self.angle_rad} rad at {self.rate_rad_s} rad/s")
        _positive("a turn's gain_per_s", self.gain_per_s)
        _positive("a turn's tolerance_rad", self.tolerance_rad)
        _not_negative("a turn's settle_s", self.settle_s)
        if self.give_up_after_s is not None:
            _positive("a turn's give_up_after_s", self.give_up_after_s)

    @property
    def time_limit_s(self) -> float:
        if self.give_up_after_s is not None:
            return float(self.give_up_after_s)
        return leg_time_limit_s(abs(self.angle_rad), self.rate_rad_s, self.gain_per_s,
                                min(MIN_RATE_RAD_S, self.rate_rad_s))

    def maneuver(self) -> ManeuverConfig:
        return ManeuverConfig(kind="turn", amount=self.angle_rad, top=self.rate_rad_s, floor=MIN_RATE_RAD_S,
                              gain_per_s=self.gain_per_s, heading_hold_gain_per_s=0.0,
                              tolerance=self.tolerance_rad, time_limit_s=self.time_limit_s,
                              give_up=self.give_up_after_s is not None)


@dataclass(frozen=True)
class Follow:
    """The follower starts afresh (reset) when the step begins; a path that
    times out or aborts is a result, not a fault."""

    follower: PathFollower
    timeout_s: float
    settle_s: float = 0.5
    mode: str = DRIVE_MODE
    lead_ticks: int = 1  # one tick at rest: the first pose

    def __post_init__(self) -> None:
        if not isinstance(self.follower, PathFollower):
            raise TypeError(f"Follow needs a PathFollower, got {type(self.follower).__name__}")
        _positive("a path's timeout_s", self.timeout_s)
        _not_negative("a path's settle_s", self.settle_s)


Step = Hold | Wait | Drive | Turn | Follow


@dataclass(frozen=True)
class StepResult:
    step: Step
    outcome: str              # OUTCOMES
    start_s: float            # first tick (nan: not run)
    end_s: float              # last tick
    leg_start_s: float        # Drive, Turn, Follow: the tick the leg started from
    reached_s: float | None   # Follow: when the goal was reached
    progress: float           # Drive: along (m); Turn: turned (rad), at the end
    rows: slice               # its rows in the run's telemetry


@dataclass
class PlanRun:
    telemetry: object                 # botlab.robot.protocol.Telemetry
    steps: list[StepResult]
    failed: bool                      # a leg timed out: the robot was stopped there
    # Follow ticks: time_s, v_m_s, w_rad_s, cross_track_m, status (a PathStatus value)
    follow_trace: dict[str, np.ndarray] = field(default_factory=dict)

    def failure(self) -> StepResult | None:
        return next((r for r in self.steps if r.outcome == "timed_out" and not isinstance(r.step, Follow)), None)


FOLLOW_TRACE_COLUMNS = ("time_s", "v_m_s", "w_rad_s", "cross_track_m", "status")


def check_plan(steps) -> list[Step]:
    steps = list(steps)
    for k, step in enumerate(steps):
        if not isinstance(step, (Hold, Wait, Drive, Turn, Follow)):
            raise TypeError(f"plan step {k}: expected Hold, Wait, Drive, Turn or Follow, got "
                            f"{type(step).__name__}")
    return steps


def plan_duration_bound_s(steps, dt_s: float) -> float:
    """At most how long the plan runs (plan.h's bound, for the log's size)."""
    total = 0.0
    for step in steps:
        if isinstance(step, (Hold, Wait)):
            total += step.duration_s
        else:
            limit = step.timeout_s if isinstance(step, Follow) else step.time_limit_s
            lead = step.lead_ticks if isinstance(step, Follow) else LEAD_TICKS
            total += (lead + 2) * dt_s + limit + step.settle_s
        total += dt_s
    return total


# --- the C steps, and the run back -----------------------------------------

_KIND = {Hold: KINDS.index("hold"), Follow: KINDS.index("follow"), Wait: KINDS.index("wait"),
         Drive: KINDS.index("maneuver"), Turn: KINDS.index("maneuver")}
_NO_COMMAND = DriveCommand.pwm(0.0, 0.0)  # a wait's: validated, never sent


def c_step(step: Step) -> tuple:
    """The bindings' tuple of a plan step (bind_plan.cpp's PlanStepTuple)."""
    if isinstance(step, (Hold, Wait)):
        command = step.command if isinstance(step, Hold) else _NO_COMMAND
        return (_KIND[type(step)], to_c_cached(command), float(step.duration_s), 0.0, 0, None, None)
    stop = to_c_cached(DriveCommand.body(step.mode, 0.0, 0.0))
    if isinstance(step, Follow):
        return (_KIND[Follow], stop, float(step.timeout_s), float(step.settle_s), int(step.lead_ticks), None,
                step.follower._c)
    return (_KIND[type(step)], stop, 0.0, float(step.settle_s), LEAD_TICKS, to_c_cached(step.maneuver()), None)


def c_steps(steps: list[Step]) -> list[tuple]:
    return [c_step(step) for step in steps]


def trace_capacity(steps: list[Step], dt_s: float) -> int:
    """Rows enough for every Follow tick of the plan."""
    return sum(int(math.ceil(s.timeout_s / dt_s)) + 2 for s in steps if isinstance(s, Follow))


def plan_run(steps: list[Step], telemetry, results, trace, failed: bool) -> PlanRun:
    """A PlanRun of the runner's results and trace (the bindings' tuples)."""
    out = []
    for step, (outcome, start_s, end_s, leg_start_s, reached_s, first_row, rows, progress) in zip(steps, results):
        run = outcome != OUTCOMES.index("not_run")
        out.append(StepResult(step, OUTCOMES[outcome], start_s if run else math.nan, end_s if run else math.nan,
                              leg_start_s if leg_start_s >= 0.0 else math.nan,
                              reached_s if reached_s >= 0.0 else None, float(progress),
                              slice(first_row, first_row + rows)))
    return PlanRun(telemetry, out, bool(failed), dict(zip(FOLLOW_TRACE_COLUMNS, np.asarray(trace).T)))


# --- the plan, tick by tick, on any robot ------------------------------------

_POSE = ("odo_x_m", "odo_y_m", "odo_heading_rad", "odo_heading_unwrapped_rad")


def _send(robot, output) -> None:
    """The runner's commands of a tick, in order; a wait's keep_last needs
    nothing: the robot's advance streams its last command."""
    for command in output[0]:
        robot.command(from_c(DriveCommand, command))


def run_plan_per_tick(robot, steps) -> PlanRun:
    """The plan on a robot that has only command() and advance() (the MBot
    link): the core's runner (plan.h), the simulator's, stepped on each
    logged tick's odometry, its commands sent at once.  Ends when the plan
    is done, or past its duration bound (the steps left are not_run)."""
    steps = check_plan(steps)
    dt_s = robot.profile.dt_s
    bound_s = plan_duration_bound_s(steps, dt_s)
    check_run_fits(bound_s, robot.profile.control_rate_hz, "the plan")
    plan = _core.PlanC(c_steps(steps), dt_s, trace_capacity(steps, dt_s))
    end_s = robot.time_s + bound_s
    _send(robot, plan.start(robot.time_s))
    parts = []
    while not plan.done and robot.time_s <= end_s:
        log = robot.advance(dt_s)
        parts.append(log)
        pose = [log.columns[name] for name in _POSE]
        for k in range(len(log)):
            _send(robot, plan.step(float(log.time_s[k]), *(float(column[k]) for column in pose)))
            if plan.done:
                break
    return plan_run(steps, Telemetry.concat(parts), plan.results(), plan.trace(), plan.failed)


__all__ = ["DRIVE_MODE", "Drive", "FOLLOW_TRACE_COLUMNS", "Follow", "Hold", "OUTCOMES", "PlanRun", "Step",
           "StepResult", "Turn", "Wait", "c_steps", "check_plan", "drive_time_limit_s", "leg_time_limit_s",
           "plan_duration_bound_s", "plan_run", "run_plan_per_tick", "trace_capacity"]
