"""The one small robot interface every experiment drives.

A ``Robot`` takes drive commands, advances in time and returns ``Telemetry``: one
row per control tick of what the robot itself knows (encoders, the core's
odometry, duties, gyro, set-points); ``run_plan(steps)`` runs a whole host program
(botlab.robot.plan).  The simulator implements it (``botlab.sim.SimRobot``) and so
does a real MBot over its link (``botlab.mbot.LinkRobot``).  Ground truth is there
only where ``robot.has_truth``; fault injection only where ``robot.faults`` is not
None (``require_faults`` refuses the rest).  docs/architecture.md, "The Python package"."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable, Iterable, Mapping, Protocol

import numpy as np

from botlab.core.drive import DriveCommand
from botlab.core.firmware import FirmwareConfig
from botlab.errors import RobotCapabilityError
from botlab.robot.description import RobotProfile

if TYPE_CHECKING:
    from botlab.robot.plan import PlanRun

# Columns every robot provides (the robot's own view).
ROBOT_COLUMNS: tuple[str, ...] = (
    "time_s", "odo_x_m", "odo_y_m", "odo_heading_rad", "odo_heading_unwrapped_rad",
    "measured_left_m_s", "measured_right_m_s", "duty_left", "duty_right", "count_left", "count_right",
    "gyro_z_rad_s", "gyro_new", "mode", "setpoint_left_m_s", "setpoint_right_m_s",
    "v_target_m_s", "w_target_rad_s", "measured_v_m_s", "measured_w_rad_s", "measured_dt_s",
)
# Ground truth, present only on a simulated robot (or a motion-capture rig).
TRUTH_COLUMNS: tuple[str, ...] = (
    "x_m", "y_m", "heading_rad", "heading_unwrapped_rad", "rim_left_m_s", "rim_right_m_s",
    "ground_left_m_s", "ground_right_m_s", "collisions", "in_contact",
)


# A run's log lives in memory, one row per control tick.  A run whose log
# would pass MAX_LOG_BYTES is refused before it starts, rather than left to
# exhaust the machine (a typo such as --duration 1e9).
MAX_LOG_BYTES = 1 << 30          # 1 GiB
ROW_BYTES = 64 * 8               # at most 64 float64 columns a row (the simulator logs 52)


def longest_run_s(control_rate_hz: float, row_bytes: int = ROW_BYTES) -> float:
    """The longest run whose log fits in MAX_LOG_BYTES (at 50 Hz: 11.6 h)."""
    return (MAX_LOG_BYTES / row_bytes - 2) / control_rate_hz


def check_run_fits(duration_s: float, control_rate_hz: float, what: str, row_bytes: int = ROW_BYTES) -> None:
    """Refuses a run of duration_s whose log would not fit in MAX_LOG_BYTES."""
    if not (math.isfinite(duration_s) and duration_s >= 0.0):
        raise ValueError(f"{what}: the duration must be a finite number of seconds >= 0, got {duration_s}")
    longest_s = longest_run_s(control_rate_hz, row_bytes)
    if duration_s > longest_s:
        need_gib = (duration_s * control_rate_hz + 2) * row_bytes / 2**30
        raise ValueError(f"{what}: {duration_s:.6g} s at {control_rate_hz:g} Hz would log {need_gib:.3g} GiB, over "
                         f"the {MAX_LOG_BYTES / 2**30:g} GiB a run may hold in memory; the longest run is "
                         f"{longest_s:.0f} s ({longest_s / 3600:.1f} h)")


# The fewest control ticks a timed argument may span (a step's --duration,
# a calibration's --step-time, a simulated run): below it a step response
# has nothing to measure (its metrics need at least two rows) and a sweep
# step no steady window.  5 ticks is 0.1 s at the MBot's 50 Hz.
MIN_RUN_TICKS = 5


def check_run_ticks(duration_s: float, control_rate_hz: float, what: str, ticks: int = MIN_RUN_TICKS) -> None:
    """Refuses a duration that is not finite or spans fewer than `ticks`
    control ticks; what names it (a flag: "--duration")."""
    shortest_s = ticks / control_rate_hz
    if not (math.isfinite(duration_s) and duration_s >= shortest_s - 1e-12):
        raise ValueError(f"{what} must be a finite number of seconds, at least {ticks} control ticks "
                         f"({shortest_s:g} s at {control_rate_hz:g} Hz), got {duration_s:g}")


#: A wheel whose encoder moves fewer counts than this while its motor is
#: driven does not respond (tune's identification steps, calibrate's polarity
#: check): the counts of a few millimetres of rim, far above an encoder's
#: jitter of a count or two, far below what a working wheel makes in 0.4 s.
MIN_RESPONSE_COUNTS = 10


def wheel_silent(counts: int) -> bool:
    """A wheel that made these counts while driven did not respond."""
    return abs(counts) < MIN_RESPONSE_COUNTS


def no_response(wheel: str, counts: int, during: str, cause: str | None = None) -> str:
    """The one sentence botlab says of a wheel that does not respond (tune,
    calibrate): its encoder's counts while it was driven, and what can cause
    it (cause: what the data showed, when it tells; otherwise the candidates)."""
    cause = cause or "is its motor unplugged, its encoder disconnected or the wheel stalled?"
    return f"the {wheel} wheel does not respond: {counts} encoder counts over {during}; {cause}"


class Telemetry:
    """Columns of equal length, one row per control tick; attribute access by name."""

    def __init__(self, columns: Mapping[str, np.ndarray]) -> None:
        lengths = {len(v) for v in columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"telemetry columns differ in length: {sorted(lengths)}")
        self.columns: dict[str, np.ndarray] = {k: np.asarray(v) for k, v in columns.items()}

    @classmethod
    def of_rows(cls, names: Iterable[str], rows: np.ndarray) -> "Telemetry":
        """The columns of a (rows x names) array, as views: equal lengths by construction."""
        telemetry = cls.__new__(cls)
        telemetry.columns = dict(zip(names, rows.T))
        return telemetry

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getattr__(self, name: str) -> np.ndarray:
        columns = self.__dict__.get("columns", {})
        if name in columns:
            return columns[name]
        raise AttributeError(f"telemetry has no column {name!r}")

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def last(self, name: str) -> float:
        return float(self.columns[name][-1])

    def window(self, start_s: float, end_s: float) -> "Telemetry":
        """Rows with start_s <= time_s < end_s."""
        t = self.columns["time_s"]
        keep = (t >= start_s) & (t < end_s)
        return Telemetry({k: v[keep] for k, v in self.columns.items()})

    @staticmethod
    def concat(parts: Iterable["Telemetry"]) -> "Telemetry":
        parts = [p for p in parts if len(p)]
        if not parts:
            return Telemetry({})
        names = parts[0].columns.keys()
        return Telemetry({n: np.concatenate([p.columns[n] for p in parts]) for n in names})


class FaultInjection(Protocol):
    """Disturbances a test rig applies to a robot, to see how its estimators cope."""

    def imu_fault(self, fault: str, after_s: float = 0.0) -> float:
        """The IMU fails as ``fault`` (a ``botlab.sim.IMU_FAULTS`` name) at once
        (after_s 0: before the next tick) or after_s seconds from now,
        replacing any fault still pending.  Returns the robot time it strikes."""
        ...

    def hand_turn(self, rate_rad_s: float) -> None:
        """The robot lifted and turned about its centre at rate_rad_s (CCW
        positive) from now on; 0 puts it down.  The encoders see nothing, the
        gyro sees the turn."""
        ...


class Robot(Protocol):
    profile: RobotProfile
    firmware_config: FirmwareConfig  # what its firmware was configured with
    faults: FaultInjection | None    # None: the robot cannot inject faults

    @property
    def time_s(self) -> float: ...

    @property
    def has_truth(self) -> bool: ...

    @property
    def has_gyro(self) -> bool: ...  # whether its IMU's z gyro reads anything

    def command(self, command: DriveCommand) -> None: ...

    def advance(self, duration_s: float) -> Telemetry: ...

    def run_plan(self, steps) -> "PlanRun": ...

    def reset_odometry(self) -> None: ...


class TruthProbe(Protocol):
    """Where a robot without truth of its own is measured from outside: the
    tape measure's place, read by a program (a served simulator's plant,
    botlab.mbot.truth.TruthProbe).  Read while the robot stands still."""

    def pose(self) -> tuple[float, float, float]: ...  # (x_m, y_m, heading_rad), the world's frame


def require_faults(robot: Robot, needed_by: str) -> FaultInjection:
    """The robot's fault injection, or a RobotCapabilityError naming who needed it."""
    faults = robot.faults
    if faults is None:
        raise RobotCapabilityError(f"{needed_by} needs a robot that can inject faults (the simulator); "
                                   f"this {robot.profile.name} cannot")
    return faults


# Builds a robot whose firmware is configured with the given FirmwareConfig.
# Keyword options (terrain="mat", ...) are honoured where the robot has them.
RobotFactory = Callable[..., Robot]


def count_delta(before: float, after: float) -> int:
    """Difference of two raw 32-bit counter readings, across a wrap."""
    diff = (int(after) - int(before)) % 2**32
    return diff - 2**32 if diff >= 2**31 else diff
