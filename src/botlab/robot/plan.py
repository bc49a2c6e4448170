"""A host program as data: the plan a robot runs in one call.

A plan is a list of steps, each what a host program on the MBot does tick by
tick (sim/include/botlab/sim_plan.h has the exact rules):

    Hold(command, duration_s)   the command, streamed for duration_s
    Wait(duration_s)            no new command: the last one stands (streamed)
    Drive(distance_m, ...)      straight ahead by distance_m on odometry, then stop and settle
    Turn(angle_rad, ...)        in place by angle_rad (CCW positive), then stop and settle
    Follow(follower, ...)       a path to its goal (botlab.core.path_follower), then stop and settle

``robot.run_plan(steps)`` runs it.  The simulator runs the whole plan inside
its own loop in C (one call, at simulator speed); any other robot (the MBot
link) runs it here, in ``run_plan_stepwise``, one control tick at a time
with the same laws from the core (botlab.core.maneuver, the path follower),
so both ends of the ``Robot`` protocol drive a plan the same way.  A drive
or turn that does not finish in its time limit is a fault: the robot is
stopped and the steps after it are not run (``PlanRun.failed``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from botlab.core.drive import DriveCommand
from botlab.core.maneuver import Maneuver, ManeuverConfig
from botlab.core.path_follower import PathFollower
from botlab.robot.protocol import Telemetry, check_run_fits

DRIVE_MODE = "frame-advanced"
# How each step ended: the C outcome table's order (sim_plan.h; a test compares them).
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
    """At most how long the plan runs (sim_plan.h's bound, for the log's size)."""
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


# --- the plan, tick by tick, on any robot ------------------------------------

def _last(parts: list, name: str, default: float) -> float:
    log = next((p for p in reversed(parts) if len(p)), None)
    return log.last(name) if log is not None else default


class _Stepwise:
    """A plan on a robot that has only command() and advance(): the host loop
    of sim_plan.h in Python, one control tick per advance."""

    def __init__(self, robot) -> None:
        self.robot = robot
        self.dt_s = robot.profile.dt_s
        self.parts: list = []
        self.rows = 0
        self.trace: list[tuple[float, float, float, float, int]] = []

    def advance(self, duration_s: float) -> None:
        log = self.robot.advance(duration_s)
        self.parts.append(log)
        self.rows += len(log)

    def pose(self, heading: str = "odo_heading_unwrapped_rad") -> tuple[float, float, float]:
        return (_last(self.parts, "odo_x_m", 0.0), _last(self.parts, "odo_y_m", 0.0), _last(self.parts, heading, 0.0))

    def now_s(self) -> float:
        return _last(self.parts, "time_s", self.robot.time_s)

    def time_of_row(self, index: int, default: float) -> float:
        """The tick time of the index-th row logged so far (default: none yet)."""
        for part in self.parts:
            if index < len(part):
                return float(part.time_s[index])
            index -= len(part)
        return default

    def stop(self, mode: str) -> None:
        self.robot.command(DriveCommand.body(mode, 0.0, 0.0))

    def hold(self, step: Hold) -> tuple[str, float, float | None, float]:
        self.robot.command(step.command)
        self.advance(step.duration_s)
        return "completed", math.nan, None, 0.0

    def wait(self, step: Wait) -> tuple[str, float, float | None, float]:
        self.advance(step.duration_s)
        return "completed", math.nan, None, 0.0

    def maneuver(self, step: Drive | Turn) -> tuple[str, float, float | None, float]:
        maneuver = Maneuver(step.maneuver())
        self.advance(LEAD_TICKS * self.dt_s)
        maneuver.start(*self.pose())
        leg_start = self.now_s()
        while True:
            _, out = maneuver.step(*self.pose(), self.now_s() - leg_start)
            if out.status.name != "RUNNING":
                break
            self.robot.command(DriveCommand.body(step.mode, out.vx_m_s, out.wz_rad_s))
            self.advance(self.dt_s)
        self.stop(step.mode)
        outcome = {"DONE": "completed", "GAVE_UP": "gave_up"}.get(out.status.name, "timed_out")
        self.advance(self.dt_s if outcome == "timed_out" else step.settle_s)
        return outcome, leg_start, None, float(out.progress)

    def follow(self, step: Follow) -> tuple[str, float, float | None, float]:
        follower = step.follower
        follower.reset()
        self.advance(step.lead_ticks * self.dt_s)
        leg_start = self.now_s()
        reached = None
        outcome = "timed_out"
        while self.now_s() - leg_start < step.timeout_s - 1e-9:
            x, y, heading = self.pose("odo_heading_rad")
            _, out = follower.step(x, y, heading, self.dt_s)
            t = self.now_s()
            self.trace.append((t, out.v_m_s, out.w_rad_s, out.cross_track_m, int(out.status.value)))
            if out.status.name == "ABORTED":
                outcome = "aborted"
                break
            if out.status.name == "REACHED" and reached is None:
                reached = t
            if reached is not None and out.v_m_s == 0.0 and out.w_rad_s == 0.0:
                outcome = "completed"
                break
            self.robot.command(DriveCommand.body(step.mode, out.v_m_s, out.w_rad_s))
            self.advance(self.dt_s)
        self.stop(step.mode)
        self.advance(step.settle_s)
        return outcome, leg_start, reached, 0.0


def run_plan_stepwise(robot, steps) -> PlanRun:
    """The plan on any Robot, one control tick at a time (sim_plan.h's rules)."""
    steps = check_plan(steps)
    check_run_fits(plan_duration_bound_s(steps, robot.profile.dt_s), robot.profile.control_rate_hz, "the plan")
    loop = _Stepwise(robot)
    results: list[StepResult] = []
    failed = False
    for step in steps:
        if failed:
            results.append(StepResult(step, "not_run", math.nan, math.nan, math.nan, None, 0.0, slice(0, 0)))
            continue
        first_row, before_s = loop.rows, robot.time_s
        run = {Hold: loop.hold, Wait: loop.wait, Follow: loop.follow}.get(type(step), loop.maneuver)
        outcome, leg_start, reached, progress = run(step)
        failed = outcome == "timed_out" and not isinstance(step, Follow)
        # as in C: a step starts at its first tick (a step's command acts there)
        results.append(StepResult(step, outcome, loop.time_of_row(first_row, before_s), loop.now_s(), leg_start,
                                  reached, progress, slice(first_row, loop.rows)))
    trace = np.array(loop.trace, dtype=float).reshape(-1, len(FOLLOW_TRACE_COLUMNS))
    return PlanRun(Telemetry.concat(loop.parts), results, failed,
                   {name: trace[:, i] for i, name in enumerate(FOLLOW_TRACE_COLUMNS)})


__all__ = ["DRIVE_MODE", "Drive", "FOLLOW_TRACE_COLUMNS", "Follow", "Hold", "OUTCOMES", "PlanRun", "Step",
           "StepResult", "Turn", "Wait", "check_plan", "drive_time_limit_s", "leg_time_limit_s", "plan_duration_bound_s",
           "run_plan_stepwise"]
