"""The simulator as an MBot control board: commands in, the board's messages out.

``Board`` wraps a ``Simulator`` of the profile at the stock board's main-loop rate
(220 Hz): one control tick is one pass of the board's main loop.  Where a program
on the link can see it, it does what the stock firmware does: nothing published
before a TIMESYNC, the motors stopped 1 s of sim time after the last one, the last
command selecting the mode; bad commands refused and counted.  Each command and
message, field by field: docs/mbot.md, "The board in detail".

    >>> board = Board("mbot-105", seed=1)
    >>> board.run_for(0.1)               # no TIMESYNC yet: nothing to publish
    []
    >>> board.handle("MBOT_TIMESYNC", {"utime": 1_000_000})
    True
"""

from __future__ import annotations

import math
from collections import Counter, deque
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from botlab.core.drive import Drive, DriveCommand
from botlab.mbot.wheels import LEFT, RIGHT, motor_polarity, to_link
from botlab.robot.profile import BOARD_RATE_HZ, RobotProfile, board_profile  # re-exported
from botlab.sim.log import LOG_COLUMNS, SimLog
from botlab.sim.simulator import Simulator

if TYPE_CHECKING:
    from botlab.calibration.store import Calibration

Message = tuple[str, dict[str, Any]]

#: No TIMESYNC for longer than this (sim time) stops the motors and publishing.
TIMEOUT_S = 1.0
#: A speed command this many times what the wheels can reach is refused as absurd
#: (a merely unreachable one is accepted and saturated by the drive).
ABSURD_FACTOR = 10.0
#: The largest |x|, |y| (m) and |theta| (rad) an ODOMETRY_RESET may set (the
#: firmware's float pose has millimetres left there).
MAX_POSE = 1.0e4
#: The largest |ticks| an ENCODERS_RESET may write (room to count on in int64).
MAX_TICKS = 2**62
#: The IMU's constants (level and at rest: only the z gyro is simulated).
GRAVITY_M_S2 = 9.81
IMU_TEMP_C = 25.0
#: The battery's analog input: a 5:1 divider into a 12-bit ADC at 3.3 V.
BATTERY_CHANNEL = 3
BATTERY_DIVIDER = 5.0
ADC_REF_V = 3.3
ADC_MAX_CODE = 4095
INT32_MAX = 2**31 - 1

_COL = {name: i for i, name in enumerate(LOG_COLUMNS)}
#: What ``Board.truth`` holds of the last pass (the simulator's ground truth).
TRUTH_COLUMNS: tuple[str, ...] = (
    "time_s", "x_m", "y_m", "heading_rad", "heading_unwrapped_rad", "rim_left_m_s", "rim_right_m_s",
    "ground_left_m_s", "ground_right_m_s", "wheel_angle_left_rad", "wheel_angle_right_rad",
    "duty_left", "duty_right", "battery_v",
)


def _wrap(angle_rad: float) -> float:
    """The angle in (-pi, pi]."""
    wrapped = math.remainder(angle_rad, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def _board_us(t_s: float) -> int:
    """The board's microsecond timer at sim time t_s (it starts at boot)."""
    return int(round(t_s * 1e6))


def _signed32(raw: float) -> int:
    """A raw 32-bit counter value read as the signed count it holds."""
    value = int(raw) & 0xFFFFFFFF
    return value - (1 << 32) if value >= 1 << 31 else value


class Refused(ValueError):
    """A command the board will not act on (NaN, infinite, out of range)."""


def _finite(channel: str, name: str, value: float, limit: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise Refused(f"{channel}: {name} is {value}, not finite")
    if abs(value) > limit:
        raise Refused(f"{channel}: {name} is {value}, out of range (|{name}| <= {limit:g})")
    return value


class Board:
    """One simulated MBot board.

    robot: a profile or its name/path; seed: the simulator's; rate_hz: the main
    loop's rate (the firmware's control rate); record: keep every pass's sim
    log row (``log``) for tests and scripts; calibration: what the board's FRAM
    holds (None: the profile's nominal lines, a board never calibrated).

    Messages go in through ``handle(channel, fields)`` (any time between
    passes); ``step()`` runs one physics step and returns the messages of the
    pass it held, if any; ``run_for(seconds)`` runs that long.  Counters:
    ``received`` (commands acted on), ``refused``, ``ignored`` (a board's
    channel sent to the board), ``published``, ``passes``, ``timeouts``.
    """

    CHANNELS_PUBLISHED: tuple[str, ...] = ("MBOT_ENCODERS", "MBOT_ODOMETRY", "MBOT_IMU", "MBOT_VEL",
                                           "MBOT_MOTOR_VEL", "MBOT_ANALOG_IN", "MBOT_MOTOR_PWM")
    # channel -> the method acting on it (by name: no bound-method cycle keeps a board alive)
    _HANDLERS: dict[str, str] = {
        "MBOT_TIMESYNC": "_timesync", "MBOT_MOTOR_PWM_CMD": "_motor_pwm", "MBOT_MOTOR_VEL_CMD": "_motor_vel",
        "MBOT_VEL_CMD": "_vel", "MBOT_ENCODERS_RESET": "_encoders_reset", "MBOT_ODOMETRY_RESET": "_odometry_reset",
    }
    CHANNELS_HANDLED: tuple[str, ...] = tuple(_HANDLERS)

    def __init__(self, robot: RobotProfile | str = "mbot-105", seed: int = 1, *, rate_hz: float = BOARD_RATE_HZ,
                 timeout_s: float = TIMEOUT_S, record: bool = False, calibration: Calibration | None = None) -> None:
        self.profile = board_profile(robot, rate_hz)
        self.calibration = calibration  # the board's FRAM: its VEL_CMD and MOTOR_VEL_CMD loops' motor lines
        try:
            self.sim = Simulator(self.profile, seed=seed, calibration=calibration)
        except ValueError as error:  # the firmware's checks at this rate (its filters below Nyquist, ...)
            raise ValueError(f"{self.profile.name} cannot run at a {self.profile.control_rate_hz:g} Hz "
                             f"main loop: {error}") from None
        if not (math.isfinite(timeout_s) and timeout_s > 0.0):
            raise ValueError(f"timeout_s must be > 0, got {timeout_s}")
        self.timeout_s = float(timeout_s)
        self.period_s = self.profile.dt_s
        self.physics_step_s = 1.0 / self.sim.plant.physics_rate_hz
        self.polarity = motor_polarity(self.profile)  # what the firmware believes
        self.plant_polarity = (int(self.sim.plant.left_motor.polarity), int(self.sim.plant.right_motor.polarity))
        self.wheel_radius_m = float(self.profile.geometry.wheel_radius_m)
        self.max_wheel_speed_m_s = float(Drive(self.sim.firmware.drive).max_wheel_speed_m_s)
        self.limits = {
            "pwm": 1.0,
            "velocity": ABSURD_FACTOR * self.max_wheel_speed_m_s / self.wheel_radius_m,
            "vx": ABSURD_FACTOR * self.max_wheel_speed_m_s,
            "vy": ABSURD_FACTOR * self.max_wheel_speed_m_s,
            "wz": ABSURD_FACTOR * 2.0 * self.max_wheel_speed_m_s / float(self.profile.geometry.wheel_base_m),
            "pose": MAX_POSE,
        }
        self.record = record
        self.received: Counter = Counter()
        self.refused: Counter = Counter()
        self.refusals: deque[str] = deque(maxlen=20)  # the latest reasons, for messages
        self.ignored: Counter = Counter()
        self.published: Counter = Counter()
        self.passes = 0
        self.timeouts = 0
        #: called when the watchdog takes the link down (the serial end flushes its port)
        self.on_link_down: Callable[[], None] | None = None
        self.link_up = False
        self._sync_time_s = 0.0
        self._sync_utime = 0
        self._held: DriveCommand | None = None   # the last drive command (None: motors at 0)
        self._reissue = True                     # the held command is re-sent once per pass
        self._raw: list[int] | None = None        # last raw counters, signed
        self._unwrapped = [0, 0]
        self._offset = [0, 0]
        self._since_message_ticks = [0, 0]
        self._last_message_us = 0                 # the board's µs timer at the last ENCODERS (boot: 0)
        self._imu_yaw_rad = 0.0
        self._rows: list[np.ndarray] = []
        self._last_row: np.ndarray | None = None

    # --- time ------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        """Sim time since the board booted."""
        return self.sim.time_s

    @property
    def next_pass_s(self) -> float:
        """The nominal sim time of the next main-loop pass (the ticks sit on the
        grid k T, each late or early by the loop's jitter, at most T/4)."""
        return self.passes * self.period_s

    @property
    def utime(self) -> int:
        """The board's clock now, µs (0 before the first TIMESYNC)."""
        return self._utime_at(self.time_s)

    def _utime_at(self, t_s: float) -> int:
        return self._sync_utime + _board_us(t_s) - _board_us(self._sync_time_s)

    # --- commands --------------------------------------------------------------
    def handle(self, channel: str, fields: Mapping[str, Any]) -> bool:
        """Acts on one message from the host; False when it was refused (counted
        in ``refused``, the reason in ``refusals``) or is not a command."""
        handler = self._HANDLERS.get(channel)
        if handler is None:
            self.ignored[channel] += 1
            return False
        try:
            getattr(self, handler)(channel, fields)
        except Refused as refusal:
            self.refused[channel] += 1
            self.refusals.append(str(refusal))
            return False
        except (KeyError, TypeError, ValueError, IndexError) as error:  # a malformed fields dict
            self.refused[channel] += 1
            self.refusals.append(f"{channel}: malformed message ({error!r})")
            return False
        self.received[channel] += 1
        return True

    def _timesync(self, channel: str, fields: Mapping[str, Any]) -> None:
        utime = int(fields["utime"])
        if utime < 0:
            raise Refused(f"{channel}: utime is {utime}, a negative clock")
        self._sync_utime = utime
        self._sync_time_s = self.time_s
        if not self.link_up:
            self.link_up = True
            self._reissue = True  # the held command (if any) drives from this pass on

    def _motor_pwm(self, channel: str, fields: Mapping[str, Any]) -> None:
        pwm = [_finite(channel, f"pwm[{i}]", fields["pwm"][i], self.limits["pwm"]) for i in range(3)]
        self._drive(channel, DriveCommand.pwm(pwm[LEFT] * self.polarity[LEFT], pwm[RIGHT] * self.polarity[RIGHT]))

    def _motor_vel(self, channel: str, fields: Mapping[str, Any]) -> None:
        w = [_finite(channel, f"velocity[{i}]", fields["velocity"][i], self.limits["velocity"]) for i in range(3)]
        r = self.wheel_radius_m
        self._drive(channel, DriveCommand.wheels("wheel-pid", w[LEFT] * self.polarity[LEFT] * r,
                                                 w[RIGHT] * self.polarity[RIGHT] * r))

    def _vel(self, channel: str, fields: Mapping[str, Any]) -> None:
        vx, _vy, wz = (_finite(channel, name, fields[name], self.limits[name]) for name in ("vx", "vy", "wz"))
        self._drive(channel, DriveCommand.body("frame-advanced", vx, wz))

    def _drive(self, channel: str, command: DriveCommand) -> None:
        if self.link_up:
            status = self.sim.command(command)
            if status.name != "OK":
                self._apply()  # the firmware refused it and stopped: back to the held command
                raise Refused(f"{channel}: the firmware refused {command}: {status.name.lower()}")
        self._held = command

    def _encoders_reset(self, channel: str, fields: Mapping[str, Any]) -> None:
        ticks = [int(fields["ticks"][i]) for i in range(3)]
        for i, value in enumerate(ticks):
            if abs(value) > MAX_TICKS:
                raise Refused(f"{channel}: ticks[{i}] is {value}, out of range (|ticks| <= 2^62)")
        for wheel in (LEFT, RIGHT):
            self._offset[wheel] = ticks[wheel] - self._unwrapped[wheel]

    def _odometry_reset(self, channel: str, fields: Mapping[str, Any]) -> None:
        x, y, theta = (_finite(channel, name, fields[name], self.limits["pose"]) for name in ("x", "y", "theta"))
        self.sim.reset_odometry(x, y, theta)

    def _apply(self) -> None:
        """What the motors get: the held command while the link is up, else PWM 0."""
        if self.link_up and self._held is not None:
            self.sim.command(self._held)
        else:
            self.sim.command(DriveCommand.pwm(0.0, 0.0))

    # --- the main loop ---------------------------------------------------------
    def step(self) -> list[Message]:
        """One physics step; the messages of the main-loop pass in it (none
        while the link is down, or when no pass fell in this step)."""
        h = self.physics_step_s
        if self.link_up and self.time_s + h > self._sync_time_s + self.timeout_s + 1e-9:
            self._link_down()
        if self._reissue:
            self._apply()
            self._reissue = False
        log = self.sim.advance(h)
        out: list[Message] = []
        for row in log.data:
            out += self._pass(row)
        return out

    def run_for(self, duration_s: float) -> list[Message]:
        """Runs duration_s (whole physics steps) without new messages; what it published."""
        out: list[Message] = []
        for _ in range(self.steps_in(duration_s)):
            out += self.step()
        return out

    def steps_in(self, duration_s: float) -> int:
        """Physics steps in duration_s (rounded to the nearest, as the simulator does)."""
        duration_s = float(duration_s)
        if not (math.isfinite(duration_s) and duration_s >= 0.0):
            raise ValueError(f"a duration must be a finite number of seconds >= 0, got {duration_s}")
        return int(round(duration_s / self.physics_step_s))

    def _link_down(self) -> None:
        self.link_up = False
        self.timeouts += 1
        self._held = None  # an old command never restarts when the link comes back
        self._reissue = True
        if self.on_link_down is not None:
            self.on_link_down()

    def _pass(self, row: np.ndarray) -> list[Message]:
        """One main-loop pass: the board's bookkeeping, then its messages."""
        self.passes += 1
        self._reissue = True
        self._last_row = row
        if self.record:
            self._rows.append(row)
        self._count(row)
        dt_s = float(row[_COL["measured_dt_s"]])
        self._imu_yaw_rad = _wrap(self._imu_yaw_rad + float(row[_COL["gyro_z_rad_s"]]) * dt_s)
        if not self.link_up:
            return []
        messages = self._messages(row, float(row[_COL["time_s"]]))
        self.published.update(channel for channel, _ in messages)
        return messages

    def _count(self, row: np.ndarray) -> None:
        raw = [_signed32(row[_COL["count_left"]]), _signed32(row[_COL["count_right"]])]
        if self._raw is None:
            self._unwrapped = list(raw)
        else:
            for wheel in (LEFT, RIGHT):
                delta = ((raw[wheel] - self._raw[wheel] + (1 << 31)) & 0xFFFFFFFF) - (1 << 31)
                self._unwrapped[wheel] += delta
                self._since_message_ticks[wheel] += delta
        self._raw = raw

    def _messages(self, row: np.ndarray, t_s: float) -> list[Message]:
        c = _COL
        utime, now_us = self._utime_at(t_s), _board_us(t_s)
        ticks = [self._unwrapped[w] + self._offset[w] for w in (LEFT, RIGHT)]
        delta = [max(-INT32_MAX, min(INT32_MAX, d)) for d in self._since_message_ticks]
        encoders = {"utime": utime, "ticks": [ticks[LEFT], ticks[RIGHT], 0],
                    "delta_ticks": [delta[LEFT], delta[RIGHT], 0],
                    "delta_time": min(INT32_MAX, now_us - self._last_message_us)}
        self._since_message_ticks = [0, 0]
        self._last_message_us = now_us
        odometry = {"utime": utime, "x": float(row[c["odo_x_m"]]), "y": float(row[c["odo_y_m"]]),
                    "theta": float(row[c["odo_heading_rad"]])}
        yaw = self._imu_yaw_rad
        imu = {"utime": utime, "gyro": [0.0, 0.0, float(row[c["gyro_z_rad_s"]])],
               "accel": [0.0, 0.0, GRAVITY_M_S2], "mag": [0.0, 0.0, 0.0], "angles_rpy": [0.0, 0.0, yaw],
               "angles_quat": [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)], "temp": IMU_TEMP_C}
        vel = {"utime": utime, "vx": float(row[c["measured_v_m_s"]]), "vy": 0.0,
               "wz": float(row[c["measured_w_rad_s"]])}
        r = self.wheel_radius_m
        motor_vel = {"utime": utime, "velocity": to_link(float(row[c["measured_left_m_s"]]) / r,
                                                         float(row[c["measured_right_m_s"]]) / r, self.polarity)}
        battery_v = float(row[c["battery_v"]])
        code = int(round(battery_v / BATTERY_DIVIDER / ADC_REF_V * ADC_MAX_CODE))
        raw = [0, 0, 0, 0]
        volts = [0.0, 0.0, 0.0, 0.0]
        raw[BATTERY_CHANNEL] = max(0, min(ADC_MAX_CODE, code))
        volts[BATTERY_CHANNEL] = battery_v
        analog = {"utime": utime, "raw": raw, "volts": volts}
        # the log's duties are in the wheel's forward sense: back through the
        # plant's wiring to the H-bridge duty the firmware wrote
        motor_pwm = {"utime": utime, "pwm": [float(row[c["duty_left"]]) * self.plant_polarity[LEFT],
                                             float(row[c["duty_right"]]) * self.plant_polarity[RIGHT], 0.0]}
        return [("MBOT_ENCODERS", encoders), ("MBOT_ODOMETRY", odometry), ("MBOT_IMU", imu), ("MBOT_VEL", vel),
                ("MBOT_MOTOR_VEL", motor_vel), ("MBOT_ANALOG_IN", analog), ("MBOT_MOTOR_PWM", motor_pwm)]

    # --- what a test or a script may look at -----------------------------------
    @property
    def truth(self) -> dict[str, float]:
        """The simulator's ground truth at the last pass (``TRUTH_COLUMNS``)."""
        row = self._last_row if self._last_row is not None else np.zeros(len(LOG_COLUMNS))
        return {name: float(row[_COL[name]]) for name in TRUTH_COLUMNS}

    @property
    def log(self) -> SimLog:
        """Every pass's sim log row so far (``record=True``; empty otherwise)."""
        if not self._rows:
            return SimLog.empty()
        return SimLog(np.vstack(self._rows))

    @property
    def held_command(self) -> DriveCommand | None:
        """The drive command the board holds (None: motors at 0)."""
        return self._held

    def counters(self) -> dict[str, Any]:
        return {"passes": self.passes, "timeouts": self.timeouts, "published": dict(self.published),
                "received": dict(self.received), "refused": dict(self.refused), "ignored": dict(self.ignored)}


__all__ = ["BOARD_RATE_HZ", "Board", "Message", "Refused", "TIMEOUT_S", "TRUTH_COLUMNS", "board_profile"]
