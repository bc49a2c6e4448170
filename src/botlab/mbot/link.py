"""botlab on the host of a real MBot (or of ``botlab serve``): the ``Robot`` of the
experiments over the board's serial link or the LCM bus.

    --link serial:/dev/mbot_lcm   botlab speaks the frames itself, in place of the
                                  stock bridge (stop lcm_serial_server first), and
                                  sends TIMESYNC as the bridge does
    --link lcm[:URL]              through the stock bridge on the robot's LCM bus
                                  (default URL: the MBot's)

botlab's firmware core runs on the host: each control tick it takes the board's
raw encoder counts (MBOT_ENCODERS) and gyro (MBOT_IMU), and commands the duties
(MBOT_MOTOR_PWM_CMD) it computes.  With ``board_control`` the board's own
firmware controls instead (MBOT_VEL_CMD, MBOT_MOTOR_VEL_CMD) and the host core
only keeps odometry.  The host loop runs at the profile's control rate: the
board publishes about 220 times a second and the host steps once its encoder
messages have covered one control period, with the period they measured.

Safety: the motors are commanded to zero when a robot is closed, when the
command ends however it ends (the CLI closes every open link on exit, error,
Ctrl-C and SIGTERM; atexit does for other programs), and when MBOT_ENCODERS
stop for ``ENCODER_TIMEOUT_S``, which also fails the experiment.  A board that
does not answer within ``CONNECT_TIMEOUT_S`` fails naming what is missing.  If
the host dies outright, the stock board stops on its own 1 s after the last
TIMESYNC.

Conventions on the link: botlab.mbot.wheels.
"""

from __future__ import annotations

import atexit
import math
import time
import weakref
from collections import Counter
from typing import Any, Callable

import numpy as np

from botlab.core.drive import DriveCommand
from botlab.core.firmware import Firmware, FirmwareConfig
from botlab.mbot.transport import BOARD_CHANNELS, LcmTransport, LinkClosed, Transport, open_serial
from botlab.mbot.wheels import motor_polarity, to_link
from botlab.robot.plan import run_plan_stepwise
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import ROBOT_COLUMNS, Telemetry, check_run_fits

#: The MBot's LCM bus (multicast on the robot; tests never use it).
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
#: An experiment fails, robot stopped, when encoder messages stop this long.
ENCODER_TIMEOUT_S = 0.2
#: A board (or a bus with a robot) that says nothing this long is not there.
CONNECT_TIMEOUT_S = 3.0
#: TIMESYNC period: 4 per second of the board's clock, against its 1 s watchdog
#: (the stock bridge sends one a second, with no margin).
TIMESYNC_PERIOD_S = 0.25
#: After a TIMESYNC, this many ENCODERS messages may straddle the board's re-set
#: clock: their interval is taken from delta_time, not from the utimes.
RESYNC_MESSAGES = 3
#: The held command is re-issued to the host core this often (its own timeout).
RESEND_S = 0.1
COUNTER_MASK = 0xFFFFFFFF


class LinkError(RuntimeError):
    """The link failed (no board, encoder messages stopped): the robot was stopped."""


def parse_link(spec: str) -> tuple[str, str | None]:
    """'sim' -> ('sim', None); 'serial:PATH' -> ('serial', PATH); 'lcm' or 'lcm:URL'."""
    text = spec.strip()
    if text == "sim":
        return "sim", None
    kind, sep, target = text.partition(":")
    if kind == "serial" and sep and target:
        return "serial", target
    if kind == "lcm":
        return "lcm", target if sep and target else DEFAULT_LCM_URL
    raise ValueError(f"--link {spec!r}: expected sim, serial:PATH (the board's port, e.g. serial:/dev/mbot_lcm) "
                     f"or lcm[:URL]")


_OPEN_LINKS: "weakref.WeakSet[Link]" = weakref.WeakSet()


def close_open_links() -> None:
    """Stops the motors and closes every link still open (the CLI's exit path)."""
    for link in list(_OPEN_LINKS):
        link.close()


atexit.register(close_open_links)


class Link:
    """One open link to a board, shared by the robots one command makes.

    transport: where the messages go.  send_timesync: botlab is the bridge
    (serial) and keeps the board's watchdog fed.  pump: called while waiting
    for the board, for a board served in the same thread (tests)."""

    def __init__(self, transport: Transport, *, send_timesync: bool,
                 pump: Callable[[], None] | None = None,
                 encoder_timeout_s: float = ENCODER_TIMEOUT_S) -> None:
        self.transport = transport
        self.name = transport.name
        self.send_timesync = send_timesync
        self.pump = pump
        self.encoder_timeout_s = encoder_timeout_s
        self.closed = False
        self.board_time_s = 0.0            # the board's clock, from the ENCODERS' times
        self._timesync_at_s: float | None = None
        self._last_utime: int | None = None
        self._last_dt_us = 0
        self._messages_since_sync = 0
        self._utime_origin = int(time.time() * 1e6)
        self.last_command: dict[str, dict] = {}
        self.received: Counter = Counter()   # messages by channel
        self.read_at_s = 0.0                 # monotonic time the last batch was read
        _OPEN_LINKS.add(self)

    # --- opening -------------------------------------------------------------
    @classmethod
    def open(cls, spec: str, *, connect_timeout_s: float = CONNECT_TIMEOUT_S) -> "Link":
        """Opens serial:PATH or lcm[:URL] and waits for the board's first
        MBOT_ENCODERS; fails within connect_timeout_s naming what is missing."""
        kind, target = parse_link(spec)
        if kind == "serial":
            link = cls(open_serial(target), send_timesync=True)
            missing = (f"no MBot board answering on serial:{target} (no MBOT_ENCODERS frame in "
                       f"{connect_timeout_s:g} s after TIMESYNC)")
        elif kind == "lcm":
            import lcm

            try:
                bus = lcm.LCM(target)
            except (RuntimeError, OSError) as error:
                raise LinkError(f"lcm:{target}: cannot open the LCM bus: {error}") from None
            link = cls(LcmTransport(bus, BOARD_CHANNELS, name=f"lcm:{target}"), send_timesync=False)
            missing = (f"no MBot on the LCM bus {target} (no MBOT_ENCODERS message in {connect_timeout_s:g} s; "
                       f"is lcm_serial_server, or `botlab serve --lcm`, running?)")
        else:
            raise ValueError("--link sim is the simulator, not a link")
        try:
            link.wait_for_board(connect_timeout_s, missing)
        except BaseException:
            link.close()
            raise
        return link

    def wait_for_board(self, timeout_s: float, missing: str) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._sync(force=True)
            for channel, _ in self.receive(min(0.05, max(0.0, deadline - time.monotonic()))):
                if channel == "MBOT_ENCODERS":
                    return
        raise LinkError(missing)

    # --- traffic -------------------------------------------------------------
    def receive(self, timeout_s: float) -> list[tuple[str, dict]]:
        if self.pump is not None:
            self.pump()
            timeout_s = 0.0
        try:
            messages = self.transport.receive(timeout_s)
        except LinkClosed as error:
            raise LinkError(f"{error}; the robot may still be moving until its own timeout") from None
        self.read_at_s = getattr(self.transport, "last_read_s", 0.0) or time.monotonic()
        for channel, fields in messages:
            self.received[channel] += 1
            if channel == "MBOT_ENCODERS":
                fields["board_dt_us"] = self._board_dt_us(fields)
                if fields["board_dt_us"] > 0:
                    self.board_time_s += fields["board_dt_us"] * 1e-6
                self._sync()
        return messages

    def _board_dt_us(self, fields: dict) -> int:
        """The board time (µs) since the previous ENCODERS message received.

        delta_time says how long since the board's previous ENCODERS message, so
        a message lost on the way (a host too slow to read: the board drops
        what its port will not take) would lose that much time; the utimes of
        two messages differ by the true interval, lost ones included, as long
        as no TIMESYNC re-set the board's clock in between, which the host
        knows, since it sends them: for the few messages that may have been
        sent on either side of the board taking a TIMESYNC, delta_time is used."""
        utime, delta = fields.get("utime"), fields.get("delta_time", 0)
        previous, self._last_utime = self._last_utime, utime if isinstance(utime, int) else None
        self._messages_since_sync += 1
        settled = self._messages_since_sync > RESYNC_MESSAGES
        if settled and isinstance(utime, int) and previous is not None and 0 < utime - previous < 1_000_000:
            dt_us = utime - previous
        else:
            dt_us = delta if isinstance(delta, int) and 0 < delta < 10_000_000 else 0
        self._last_dt_us = dt_us
        return dt_us

    def send(self, channel: str, fields: dict[str, Any]) -> None:
        if self.closed:
            raise LinkError(f"{self.name}: the link is closed")
        try:
            self.transport.send(channel, fields)
        except LinkClosed as error:
            raise LinkError(str(error)) from None
        if channel.endswith("_CMD"):
            self.last_command[channel] = dict(fields)

    def utime(self) -> int:
        """The board's clock now, as well as the host knows it (µs): the last
        ENCODERS' utime plus one pass (what a TIMESYNC arriving now should
        say, so that it re-sets the board's clock by no more than the jitter);
        before any, the wall clock when the link opened plus the board time."""
        if self._last_utime is not None:
            return self._last_utime + self._last_dt_us
        return self._utime_origin + int(self.board_time_s * 1e6)

    def _sync(self, force: bool = False) -> None:
        if not self.send_timesync or self.closed:
            return
        if force or self._timesync_at_s is None or self.board_time_s - self._timesync_at_s >= TIMESYNC_PERIOD_S:
            self._timesync_at_s = self.board_time_s
            self._messages_since_sync = 0
            try:
                self.transport.send("MBOT_TIMESYNC", {"utime": self.utime()})
            except LinkClosed:
                pass

    # --- stopping ------------------------------------------------------------
    def stop_motors(self) -> None:
        """Zero duties (and zero velocity, for a board that was controlling),
        sent three times: a dropped frame must not leave the robot driving."""
        if self.closed:
            return
        for _ in range(3):
            try:
                self.transport.send("MBOT_MOTOR_PWM_CMD", {"utime": self.utime(), "pwm": [0.0, 0.0, 0.0]})
                if "MBOT_VEL_CMD" in self.last_command or "MBOT_MOTOR_VEL_CMD" in self.last_command:
                    self.transport.send("MBOT_VEL_CMD", {"utime": self.utime(), "vx": 0.0, "vy": 0.0, "wz": 0.0})
            except (LinkClosed, OSError):
                return

    def close(self) -> None:
        if self.closed:
            return
        try:
            self.stop_motors()
        finally:
            self.closed = True
            self.transport.close()
            _OPEN_LINKS.discard(self)


class LinkRobot:
    """A real MBot (or a served one) behind the ``Robot`` protocol.

    firmware: the host core's configuration, as the experiment chose it (gains,
    heading source, the calibration's lines).  The robot has no truth and no
    fault injection."""

    has_truth = False
    faults = None

    def __init__(self, link: Link, profile: RobotProfile, firmware: FirmwareConfig, *,
                 board_control: bool = False) -> None:
        self.link = link
        self.profile = profile
        self.firmware_config = firmware
        self.board_control = board_control
        self.polarity = motor_polarity(profile)
        self._fw = Firmware(firmware)
        self._dt_s = float(firmware.dt_s)
        self._time_s = 0.0
        self._command: DriveCommand | None = None
        self._since_resend_s = 0.0
        self._pending_dt_s = 0.0
        self._counts: tuple[int, int] | None = None
        self._gyro_z = 0.0
        self._gyro_new = False
        self._board_duty = (0.0, 0.0)
        self._last_encoders_wall = time.monotonic()
        # seconds from reading the ENCODERS frame that completed a control
        # period to writing the duties it gave (make bench's latency), when a list
        self.latencies_s: list[float] | None = None
        self._backlog: list[tuple[str, dict]] = []  # read, not yet stepped on (an advance ended mid-batch)

    @property
    def time_s(self) -> float:
        return self._time_s

    def command(self, command: DriveCommand) -> None:
        status = self._fw.command(command)
        if status.name != "OK":
            raise ValueError(f"the firmware refused the command {command}: {status.name.lower()}")
        self._command = command
        self._since_resend_s = 0.0
        if self.board_control:
            self._send_board_command(command)

    def _send_board_command(self, command: DriveCommand) -> None:
        utime = self.link.utime()
        radius = float(self.profile.geometry.wheel_radius_m)
        if command.mode == "pwm":
            self.link.send("MBOT_MOTOR_PWM_CMD", {"utime": utime, "pwm": to_link(command.duty_left,
                                                                             command.duty_right, self.polarity)})
        elif command.kind == "wheels":
            self.link.send("MBOT_MOTOR_VEL_CMD", {"utime": utime, "velocity": to_link(
                command.left_m_s / radius, command.right_m_s / radius, self.polarity)})
        else:
            self.link.send("MBOT_VEL_CMD", {"utime": utime, "vx": command.vx_m_s, "vy": 0.0,
                                            "wz": command.wz_rad_s})

    def advance(self, duration_s: float) -> Telemetry:
        """Runs the host loop for duration_s of the board's time: one row per
        control tick, as a simulated robot's."""
        check_run_fits(duration_s, self.profile.control_rate_hz, "the robot's advance")
        ticks = int(round(duration_s / self._dt_s))
        rows: list[dict[str, float]] = []
        self._last_encoders_wall = time.monotonic()
        try:
            while len(rows) < ticks:
                waited = time.monotonic() - self._last_encoders_wall
                if waited > self.link.encoder_timeout_s:
                    raise LinkError(f"{self.link.name}: MBOT_ENCODERS stopped for {waited:.2f} s (more than "
                                    f"{self.link.encoder_timeout_s:g} s); the robot was stopped")
                batch = self._backlog or self.link.receive(self.link.encoder_timeout_s - waited)
                self._backlog = []
                for k, (channel, fields) in enumerate(batch):
                    row = self._on_message(channel, fields)
                    if row is not None:
                        rows.append(row)
                        if len(rows) == ticks:
                            self._backlog = batch[k + 1:]
                            break
        except BaseException:
            self.link.stop_motors()
            raise
        return Telemetry({name: np.array([r[name] for r in rows], dtype=float) for name in ROBOT_COLUMNS})

    def run_plan(self, steps):
        """The plan tick by tick over the link (botlab.robot.plan)."""
        return run_plan_stepwise(self, steps)

    def _on_message(self, channel: str, fields: dict) -> dict[str, float] | None:
        if channel == "MBOT_IMU":
            gyro = fields.get("gyro", [0.0, 0.0, 0.0])
            if len(gyro) == 3 and math.isfinite(gyro[2]):
                self._gyro_z, self._gyro_new = float(gyro[2]), True
        elif channel == "MBOT_MOTOR_PWM":
            pwm = fields.get("pwm", [0.0, 0.0, 0.0])
            self._board_duty = (float(pwm[0]), float(pwm[1]))
        elif channel == "MBOT_ENCODERS":
            self._last_encoders_wall = time.monotonic()
            return self._on_encoders(fields)
        return None

    def _on_encoders(self, fields: dict) -> dict[str, float] | None:
        delta_s = fields.get("board_dt_us", fields["delta_time"]) * 1e-6
        if not (0.0 < delta_s < 1.0):  # the first message after a reset, or nonsense
            self._counts = (fields["ticks"][0], fields["ticks"][1])
            return None
        self._counts = (fields["ticks"][0], fields["ticks"][1])
        self._pending_dt_s += delta_s
        # step when the messages cover the control period, to within half of one of them
        if self._pending_dt_s + 0.5 * delta_s < self._dt_s:
            return None
        return self._step()

    def _step(self) -> dict[str, float]:
        dt_s, self._pending_dt_s = self._pending_dt_s, 0.0
        self._since_resend_s += dt_s
        if self._command is not None and self._since_resend_s >= RESEND_S:
            self._fw.command(self._command)
            self._since_resend_s = 0.0
            if self.board_control:
                self._send_board_command(self._command)
        left, right = self._counts
        out = self._fw.step(int(left) & COUNTER_MASK, int(right) & COUNTER_MASK, dt_s, self._gyro_new,
                            self._gyro_z)
        gyro_new, self._gyro_new = self._gyro_new, False
        if self.board_control:
            duty_left, duty_right = self._board_duty
        else:
            duty_left, duty_right = float(out.duty_left), float(out.duty_right)
            self.link.send("MBOT_MOTOR_PWM_CMD", {"utime": self.link.utime(), "pwm": [duty_left, duty_right, 0.0]})
            if self.latencies_s is not None:
                self.latencies_s.append(time.monotonic() - self.link.read_at_s)
        self._time_s += dt_s
        pose = Firmware.pose_of(out)
        drive = out.drive
        return {
            "time_s": self._time_s, "odo_x_m": pose.x_m, "odo_y_m": pose.y_m, "odo_heading_rad": pose.heading_rad,
            "odo_heading_unwrapped_rad": pose.heading_unwrapped_rad,
            "measured_left_m_s": out.left.speed_m_s, "measured_right_m_s": out.right.speed_m_s,
            "duty_left": duty_left, "duty_right": duty_right,
            "count_left": float(int(left) & COUNTER_MASK), "count_right": float(int(right) & COUNTER_MASK),
            "gyro_z_rad_s": self._gyro_z, "gyro_new": float(gyro_new),
            "mode": float(_mode_index(self._command)),
            "setpoint_left_m_s": drive.setpoint_left_m_s, "setpoint_right_m_s": drive.setpoint_right_m_s,
            "v_target_m_s": drive.v_target_m_s, "w_target_rad_s": drive.w_target_rad_s,
            "measured_v_m_s": drive.v_m_s, "measured_w_rad_s": drive.w_rad_s, "measured_dt_s": dt_s,
        }

    def reset_odometry(self) -> None:
        """The host core's odometry back to the origin (and the board's, so
        MBOT_ODOMETRY agrees)."""
        self._fw.reset_odometry(0.0, 0.0, 0.0)
        self.link.send("MBOT_ODOMETRY_RESET", {"utime": self.link.utime(), "x": 0.0, "y": 0.0, "theta": 0.0})

    def stop(self) -> None:
        self.link.stop_motors()


def _mode_index(command: DriveCommand | None) -> int:
    if command is None:
        return -1
    from botlab.core.drive import DRIVE_MODES

    return DRIVE_MODES.index(command.mode)


def link_robot_factory(link: Link, profile: RobotProfile, *, board_control: bool = False):
    """A factory of robots on one link: factory(firmware_config, **options);
    simulator options (seed, terrain) mean nothing to a real robot and are ignored."""
    def make(firmware: FirmwareConfig, **_options) -> LinkRobot:
        return LinkRobot(link, profile, firmware, board_control=board_control)
    return make
