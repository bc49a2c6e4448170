"""botlab on the host of a real MBot (or of ``botlab serve``): the experiments'
``Robot`` over the board's serial link (``--link serial:PATH``, in place of the
stock bridge) or the LCM bus (``--link lcm[:URL]``, through the stock bridge).
botlab's firmware core runs on the host, stepped once the board's encoder
messages have covered one control period: raw counts and gyro in, duties out;
with ``board_control`` the board's firmware drives and the host keeps odometry.
The motors are commanded to zero however a command ends, and when the encoders
fall silent (``ENCODER_TIMEOUT_S``).  docs/mbot.md, "botlab on a real MBot" and
"Safety"; conventions on the link: botlab.mbot.wheels."""

from __future__ import annotations

import atexit
import math
import select
import time
from collections import Counter, deque
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from botlab.core.drive import DriveCommand
from botlab.core.firmware import Firmware, FirmwareConfig
from botlab.mbot.transport import BOARD_CHANNELS, LcmTransport, LinkClosed, Transport, open_serial
from botlab.mbot.wheels import motor_polarity, to_link
from botlab.robot.plan import run_plan_per_tick
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import ROBOT_COLUMNS, Telemetry, check_run_fits

#: The MBot's LCM bus (multicast on the robot; tests never use it).
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
#: An experiment fails, robot stopped, when encoder messages stop this long.
ENCODER_TIMEOUT_S = 0.2
#: A board (or a bus with a robot) that says nothing this long is not there.
CONNECT_TIMEOUT_S = 3.0
#: The board stops its motors and its publishing this long (its clock) after
#: the last TIMESYNC (the stock firmware's MBOT_TIMEOUT_US).
BOARD_WATCHDOG_S = 1.0
#: TIMESYNC period: 4 per second of the board's clock, against its 1 s watchdog
#: (the stock bridge sends one a second, with no margin).
TIMESYNC_PERIOD_S = 0.25
#: A lost ENCODERS message shows as a utime step longer than the delta_time of
#: the next one received: between two TIMESYNCs the two agree to the
#: microsecond, and a lost message took a whole pass of the board's loop with
#: it, at least half a period (the loop's jitter is at most a quarter period
#: either way).  So an excess above this fraction of the period is messages
#: lost; a smaller one is the clock re-set by a bridge's TIMESYNC (the host's
#: own only ever set it back: Link.utime).
LOSS_MIN_PERIODS = 0.25
#: An excess longer than this is the board's clock re-set (a bridge's first
#: TIMESYNC), not a loss: on the serial link the board stops publishing 1 s of
#: its clock after the last TIMESYNC, and the host sends one every
#: TIMESYNC_PERIOD_S of what it receives, so no run of lost messages is longer.
MAX_LOSS_S = BOARD_WATCHDOG_S
#: Losses a run is warned about, and failed for (docs/mbot.md, "Lost frames"):
#: a fraction of the board's ENCODERS messages, or one stretch of lost ones
#: (the host's controller ran blind through it, its duties held).
LOSS_WARN_FRACTION = 0.01
LOSS_FAIL_FRACTION = 0.25
LOSS_FAIL_GAP_S = 0.1
#: The fraction is judged once this many messages were sent (half a second at 220 Hz).
LOSS_MIN_SAMPLE = 110
#: A delta_time longer than this many periods: the board published nothing
#: meanwhile (its loop's jitter is at most a quarter period either way).
BOARD_SILENT_PERIODS = 3.0
#: ENCODERS intervals kept for the board's nominal period (their median).
PERIOD_WINDOW = 15
#: Counts a wheel must make in two messages for its rate to time a loss (a
#: count's quantisation is then at most a twentieth of their interval).
MIN_COUNTS_FOR_RATE = 20
#: A duty the board reports is the one sent when within this (the frames
#: carry float32: 6e-8 at 1).
DUTY_MATCH = 1e-6
#: How long stopping waits, at most, for a full port to take the zero duties
#: (a board that has not read its port meanwhile has stalled; its own watchdog
#: stops it BOARD_WATCHDOG_S after the last TIMESYNC).  Within the CLI's 5 s
#: clean-up after a signal (botlab.cli.app.STOP_DEADLINE_S).
STOP_WRITE_TIMEOUT_S = 0.5
#: The held command is re-issued to the host core this often (its own timeout).
RESEND_S = 0.1
COUNTER_MASK = 0xFFFFFFFF


class LinkError(RuntimeError):
    """The link failed (no board, encoder messages stopped, too many of them
    lost): the robot was stopped."""


@dataclass
class LinkLosses:
    """The board's ENCODERS messages the host received, and those lost on the
    way (seen as gaps in the board's clock: Link._interval_us)."""

    received: int = 0
    lost: int = 0
    gaps: int = 0                 # stretches of consecutive lost messages
    lost_s: float = 0.0           # board time they covered
    longest_gap_s: float = 0.0

    def add_gap(self, messages: int, span_s: float) -> None:
        self.lost += messages
        self.gaps += 1
        self.lost_s += span_s
        self.longest_gap_s = max(self.longest_gap_s, span_s)

    @property
    def fraction(self) -> float:
        """Lost over sent (0 when nothing was sent)."""
        sent = self.received + self.lost
        return self.lost / sent if sent else 0.0

    def meaningless(self) -> str | None:
        """Why a run with these losses in its control loop measured nothing
        worth keeping, or None."""
        if self.received + self.lost >= LOSS_MIN_SAMPLE and self.fraction > LOSS_FAIL_FRACTION:
            return (f"{self.lost} of {self.received + self.lost} MBOT_ENCODERS messages were lost on the way "
                    f"({100 * self.fraction:.1f} %, more than {100 * LOSS_FAIL_FRACTION:g} %)")
        if self.longest_gap_s > LOSS_FAIL_GAP_S:
            return (f"MBOT_ENCODERS messages covering {self.longest_gap_s:.3f} s of the board's clock were lost "
                    f"in a row (more than {LOSS_FAIL_GAP_S:g} s: the controller ran blind)")
        return None

    def as_dict(self) -> dict[str, Any]:
        """The ``link`` object of a command's --json."""
        return {"frames_received": self.received, "frames_lost": self.lost, "loss_fraction": self.fraction,
                "gaps": self.gaps, "lost_s": self.lost_s, "longest_gap_s": self.longest_gap_s,
                "warn_fraction": LOSS_WARN_FRACTION, "fail_fraction": LOSS_FAIL_FRACTION,
                "fail_gap_s": LOSS_FAIL_GAP_S}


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


#: Every link open, held until it is closed: a weak reference let a link whose
#: last holder went (a signal's traceback freed before the CLI's clean-up) be
#: collected unstopped, the robot driving on its last duties.
_OPEN_LINKS: "set[Link]" = set()
#: The losses of each link Link.open opened, until report_losses takes them.
_OPENED_LOSSES: list[tuple[str, "LinkLosses"]] = []
#: The links Link.open opened, beside their losses: a botlab board's last
#: status goes into the --json ``link`` object with them (report_losses).
_OPENED_LINKS: list["Link"] = []


def report_losses(result: Any) -> Any:
    """What the links this command opened lost: a warning on stderr past
    LOSS_WARN_FRACTION, and the ``link`` object added to a dict result (its
    --json).  The CLI calls it when a command ends (botlab.cli.app)."""
    import sys

    taken = list(_OPENED_LOSSES)
    links = list(_OPENED_LINKS)
    _OPENED_LOSSES.clear()
    _OPENED_LINKS.clear()
    if not taken:
        return result
    for name, losses in taken:
        if losses.fraction > LOSS_WARN_FRACTION:
            print(f"botlab: warning: {name} lost {losses.lost} of {losses.received + losses.lost} MBOT_ENCODERS "
                  f"messages on the way ({100 * losses.fraction:.1f} %, more than {100 * LOSS_WARN_FRACTION:g} %; "
                  f"longest gap {1000 * losses.longest_gap_s:.1f} ms): the speeds count the time they covered, "
                  f"but the controller saw fewer samples (docs/mbot.md, \"Lost frames\")",
                  file=sys.stderr, flush=True)
    if isinstance(result, dict):
        name, losses = taken[-1]
        entry = {"name": name, **losses.as_dict()}
        status = next((link.board_status for link in links if link.losses is losses), None)
        if status is not None:  # a botlab board (a stock one never reports: no key, as before)
            from botlab.mbot.board_status import board_summary

            entry["board"] = board_summary(status)
        result = {**result, "link": entry}
    return result


def last_opened_link() -> "Link | None":
    """The link Link.open opened last in this command (None: none), for a
    command that talks to the board beyond its robots (calibrate --to-board)."""
    return _OPENED_LINKS[-1] if _OPENED_LINKS else None


def forget_opened_losses() -> None:
    """Drops the losses of links opened so far without reporting them: the CLI
    calls it as a command starts, so that a command run in-process (main()
    from a script or a test that opened links of its own) reports its own
    links' losses only."""
    _OPENED_LOSSES.clear()
    _OPENED_LINKS.clear()


def close_open_links() -> None:
    """Stops the motors and closes every link still open (the CLI's exit path)."""
    for link in list(_OPEN_LINKS):
        link.close()


atexit.register(close_open_links)


def _lost_by_counts(before: dict | None, after: dict) -> float:
    """The board time (µs) of the ENCODERS messages lost between two received
    ones, from the counts they carried away: the absolute ticks moved by more
    than the later message's delta_ticks, at the two messages' rate, averaged
    over the wheels that moved at least MIN_COUNTS_FOR_RATE counts in them
    (0 when none did: a still wheel tells no time)."""
    if before is None:
        return 0.0
    try:
        estimates = []
        for wheel in (0, 1):
            counts = after["delta_ticks"][wheel] + before["delta_ticks"][wheel]
            if abs(counts) < MIN_COUNTS_FOR_RATE:
                continue
            missing = after["ticks"][wheel] - before["ticks"][wheel] - after["delta_ticks"][wheel]
            estimates.append(missing / counts * (after["delta_time"] + before["delta_time"]))
    except (KeyError, IndexError, TypeError):
        return 0.0
    return max(0.0, sum(estimates) / len(estimates)) if estimates else 0.0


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
        self.stop_write_timeout_s = STOP_WRITE_TIMEOUT_S
        self.closed = False
        self.board_time_s = 0.0            # the board's clock, from the ENCODERS' times
        self._timesync_at_s: float | None = None
        self._timesync_wall_s: float | None = None  # monotonic time of the last TIMESYNC sent
        self._first_encoders_wall_s: float | None = None
        self._last_utime: int | None = None
        self._last_encoders: dict | None = None    # the previous ENCODERS received
        self._sync_sent_utime: int | None = None   # a TIMESYNC's value not yet seen taking effect
        self._recent_deltas_us: deque[int] = deque(maxlen=PERIOD_WINDOW)
        self.losses = LinkLosses()           # ENCODERS messages received and lost on the way
        self._utime_origin = int(time.time() * 1e6)
        self.last_command: dict[str, dict] = {}
        self.received: Counter = Counter()   # messages by channel
        self.read_at_s = 0.0                 # monotonic time the last batch was read
        #: the last BOTLAB_STATUS of a board running botlab's image (None: a
        #: stock board, or none yet); the first is announced on stderr
        self.board_status: dict[str, Any] | None = None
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
        _OPENED_LOSSES.append((link.name, link.losses))
        _OPENED_LINKS.append(link)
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
                if self._first_encoders_wall_s is None:
                    self._first_encoders_wall_s = self.read_at_s
                interval_us = self._interval_us(fields)
                fields["interval_us"] = interval_us
                if interval_us is not None:
                    self.board_time_s += interval_us * 1e-6
                self._sync()
            elif channel == "BOTLAB_STATUS":
                self._on_board_status(fields)
        return messages

    def _on_board_status(self, fields: dict[str, Any]) -> None:
        """Keeps a botlab board's status; its first says which image the
        board runs (docs/mbot.md: "botlab prints the board's version when it
        connects")."""
        first = self.board_status is None
        self.board_status = fields
        if first:
            import sys

            from botlab.mbot.board_status import version_line

            print(version_line(fields), file=sys.stderr, flush=True)

    def _interval_us(self, fields: dict) -> int | None:
        """The board time (µs) this ENCODERS message covers since the previous
        one received, lost ones included; None for the first, or after the
        board's timer restarted (no interval known).  Losses are counted in
        ``losses``.

        delta_time is the board's µs timer since the previous message it sent,
        which TIMESYNC never moves, so it is the interval when nothing was lost.
        A message lost on the way (a host too slow to read: the board drops what
        its port will not take) makes the utime step exceed delta_time by the
        lost messages' time, exactly, between two TIMESYNCs.  Across one the
        board's clock was set back by an unknown amount (the time the host took
        to answer: utime), so there the lost time comes from the counts the
        lost messages carried away (_lost_by_counts)."""
        utime, delta = fields.get("utime"), fields.get("delta_time")
        previous, before = self._last_utime, self._last_encoders
        self._last_utime = utime if isinstance(utime, int) else None
        self._last_encoders = fields
        if not isinstance(delta, int) or not 0 < delta <= MAX_LOSS_S * 1e6:
            return None  # the first since boot, or since the watchdog stopped the board
        self.losses.received += 1
        if previous is None or self._last_utime is None:
            self._recent_deltas_us.append(delta)
            return None
        period_us = float(np.median(self._recent_deltas_us)) if self._recent_deltas_us else float(delta)
        if delta > BOARD_SILENT_PERIODS * period_us:
            # the board itself published nothing for that long: its watchdog had
            # stopped it (or its loop stalled); the robot stood still meanwhile
            fields["board_silent_s"] = delta * 1e-6
        excess_us = self._last_utime - previous - delta
        # a TIMESYNC sent may have set the board's clock back (by the host's
        # answer time) between the two: then excess_us is the lost time less
        # that, a lower bound; the counts the lost messages carried give it
        sync_pending = self._sync_sent_utime is not None
        first_on_new_clock = sync_pending and 0 <= self._last_utime - self._sync_sent_utime < delta
        if first_on_new_clock or (sync_pending and excess_us < 0):
            # the first message on the board's new clock (an older one is at
            # least delta_time past the value sent), or one after it, the first lost
            self._sync_sent_utime = None
            lost_us = max(float(excess_us), _lost_by_counts(before, fields))
            if not first_on_new_clock:
                lost_us = max(lost_us, 2 * LOSS_MIN_PERIODS * period_us)
        elif LOSS_MIN_PERIODS * period_us < excess_us <= MAX_LOSS_S * 1e6:
            lost_us = float(excess_us)
            if sync_pending:  # lost across the new clock, perhaps
                lost_us = max(lost_us, _lost_by_counts(before, fields))
        else:
            lost_us = 0.0
        if lost_us > LOSS_MIN_PERIODS * period_us:
            # the received messages sit on the loop's grid, each within a
            # quarter period of it: the span counts whole periods
            lost = max(1, round((delta + lost_us) / period_us) - 1)
            self.losses.add_gap(lost, lost_us * 1e-6)
            fields["lost"] = (lost, lost_us * 1e-6)
            return delta + int(round(lost_us))
        self._recent_deltas_us.append(delta)
        return delta

    def board_rate(self) -> float | None:
        """How fast the board's clock has run against the wall clock (1 for a
        real board, `serve --rate X`'s X when the host keeps up), or None."""
        if self._first_encoders_wall_s is None:
            return None
        wall_s = time.monotonic() - self._first_encoders_wall_s
        return self.board_time_s / wall_s if wall_s > 1.0 else None

    def silence_cause(self) -> str:
        """Why the board may have fallen silent, as far as the host can tell:
        its watchdog, when the host's last TIMESYNC is more than the board's
        1 s old on the board's clock (a host that was not scheduled, against a
        board whose clock runs fast)."""
        rate = self.board_rate()
        if not self.send_timesync or self._timesync_wall_s is None or rate is None:
            return ""
        since_s = (time.monotonic() - self._timesync_wall_s) * rate
        if since_s <= BOARD_WATCHDOG_S:
            return ""
        return (f": the board's watchdog stopped it (the last TIMESYNC is {since_s:.1f} s old on the board's clock, "
                f"which runs {rate:.1f} times the wall clock, more than its {BOARD_WATCHDOG_S:g} s); this host "
                f"could not keep up: serve at a lower --rate")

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
        """The board's clock as the host last saw it (µs): the last ENCODERS'
        utime; before any, the wall clock when the link opened plus the board
        time.  A TIMESYNC carries it, so it sets the board's clock back by the
        time the message took to come and the TIMESYNC to go, never forward: a
        forward step would look like lost messages (_interval_us)."""
        if self._last_utime is not None:
            return self._last_utime
        return self._utime_origin + int(self.board_time_s * 1e6)

    def _sync(self, force: bool = False) -> None:
        if not self.send_timesync or self.closed:
            return
        if force or self._timesync_at_s is None or self.board_time_s - self._timesync_at_s >= TIMESYNC_PERIOD_S:
            self._timesync_at_s = self.board_time_s
            self._timesync_wall_s = time.monotonic()
            utime = self.utime()
            if self._last_utime is not None:
                self._sync_sent_utime = utime
            try:
                self.transport.send("MBOT_TIMESYNC", {"utime": utime})
            except LinkClosed:
                pass

    # --- stopping ------------------------------------------------------------
    def stop_motors(self) -> None:
        """Zero duties (and zero velocity, for a board that was controlling),
        sent three times: a dropped frame must not leave the robot driving.
        A port too full to take them is waited for (stop_write_timeout_s in
        all), not dropped as the run's frames are: the host may exit next."""
        if self.closed:
            return
        deadline_s = time.monotonic() + self.stop_write_timeout_s
        for _ in range(3):
            try:
                self._send_stop("MBOT_MOTOR_PWM_CMD", {"utime": self.utime(), "pwm": [0.0, 0.0, 0.0]}, deadline_s)
                if "MBOT_VEL_CMD" in self.last_command or "MBOT_MOTOR_VEL_CMD" in self.last_command:
                    self._send_stop("MBOT_VEL_CMD", {"utime": self.utime(), "vx": 0.0, "vy": 0.0, "wz": 0.0},
                                    deadline_s)
            except (LinkClosed, OSError):
                return

    def _send_stop(self, channel: str, fields: dict[str, Any], deadline_s: float) -> None:
        """One stop frame, whole on the wire: re-sent once the port can take it
        while the transport drops it for a full buffer, and its end written
        where the port took it in part (a serial port: ``dropped``, ``pending_bytes``)."""
        dropped = getattr(self.transport, "dropped", None)
        while True:
            before = dropped["send_buffer_full"] if dropped is not None else 0
            self.transport.send(channel, fields)
            while getattr(self.transport, "pending_bytes", 0) and self._wait_writable(deadline_s):
                self.transport.flush_pending()
            if dropped is None or dropped["send_buffer_full"] == before or not self._wait_writable(deadline_s):
                return

    def _wait_writable(self, deadline_s: float) -> bool:
        left_s = deadline_s - time.monotonic()
        if left_s <= 0.0:
            return False
        select.select([], [self.transport.fd], [], left_s)
        return True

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

    @property
    def has_gyro(self) -> bool:
        """False on a board running botlab's image, which has no IMU driver
        (docs/firmware.md, "The IMU"): its MBOT_IMU is all zeros."""
        return self.link.board_status is None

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
        # the last change of the duties sent: (duties, host time sent), until
        # the board reports driving them (MBOT_MOTOR_PWM)
        # what the link lost while the host's controller was in the loop
        # (_host_closes_the_loop): the losses a run fails for
        self._loop_losses = LinkLosses()
        self._duties_sent: tuple[float, float] | None = None
        self._duty_change: tuple[tuple[float, float], float] | None = None
        #: board time (s) from sending the last new duties to the board's
        #: reporting them applied: the link's latency, which grows with the
        #: host's and the board's scheduling (botlab.tune.identify removes it)
        self.duty_latency_s: float | None = None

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
                # what arrived is read before the silence is judged: a host
                # that was not scheduled for a while finds the messages waiting
                waited = time.monotonic() - self._last_encoders_wall
                batch = self._backlog or self.link.receive(max(0.0, self.link.encoder_timeout_s - waited))
                self._backlog = []
                for k, (channel, fields) in enumerate(batch):
                    row = self._on_message(channel, fields)
                    if row is not None:
                        rows.append(row)
                        if len(rows) == ticks:
                            self._backlog = batch[k + 1:]
                            break
                waited = time.monotonic() - self._last_encoders_wall
                heard = any(channel == "MBOT_ENCODERS" for channel, _ in batch)
                if len(rows) < ticks and not heard and waited > self.link.encoder_timeout_s:
                    raise LinkError(f"{self.link.name}: MBOT_ENCODERS stopped for {waited:.2f} s (more than "
                                    f"{self.link.encoder_timeout_s:g} s){self.link.silence_cause()}; "
                                    f"the robot was stopped")
            why = self._loop_losses.meaningless()
            if why is not None:
                raise LinkError(f"{self.link.name}: {why}; the run's measurements are not the robot's; "
                                f"the robot was stopped")
        except BaseException:
            self.link.stop_motors()
            raise
        return Telemetry({name: np.array([r[name] for r in rows], dtype=float) for name in ROBOT_COLUMNS})

    def run_plan(self, steps):
        """The plan tick by tick over the link: the core's runner (plan.h)
        stepped on each tick's odometry (botlab.robot.plan.run_plan_per_tick)."""
        return run_plan_per_tick(self, steps)

    def _on_message(self, channel: str, fields: dict) -> dict[str, float] | None:
        if channel == "MBOT_IMU":
            gyro = fields.get("gyro", [0.0, 0.0, 0.0])
            if len(gyro) == 3 and math.isfinite(gyro[2]):
                self._gyro_z, self._gyro_new = float(gyro[2]), True
        elif channel == "MBOT_MOTOR_PWM":
            pwm = fields.get("pwm", [0.0, 0.0, 0.0])
            self._board_duty = (float(pwm[0]), float(pwm[1]))
            self._check_board_drives()
            if self._duty_change is not None and all(abs(a - b) <= DUTY_MATCH for a, b in
                                                     zip(self._board_duty, self._duty_change[0])):
                # this pass drove the new duties: its time is its ENCODERS', received just before
                self.duty_latency_s = self._time_s + self._pending_dt_s - self._duty_change[1]
                self._duty_change = None
        elif channel == "MBOT_ENCODERS":
            self._last_encoders_wall = time.monotonic()
            return self._on_encoders(fields)
        return None

    def _on_encoders(self, fields: dict) -> dict[str, float] | None:
        # the board time since the previous message received, lost ones
        # included: the counts are absolute, so the speed over a control period
        # is its counts over the whole time they took (Link._interval_us)
        interval_us = fields.get("interval_us")
        if "board_silent_s" in fields and self._counts is not None:
            raise LinkError(f"{self.link.name}: the board published nothing for {fields['board_silent_s']:.2f} s of "
                            f"its clock: its watchdog stopped the motors ({BOARD_WATCHDOG_S:g} s of its clock after "
                            f"the last TIMESYNC){self.link.silence_cause()}; the run's measurements are not the "
                            f"robot's; the robot was stopped")
        self._counts = (fields["ticks"][0], fields["ticks"][1])
        if self._host_closes_the_loop():
            self._loop_losses.received += 1
            if "lost" in fields:
                self._loop_losses.add_gap(*fields["lost"])
        if interval_us is None:  # the first message, or after the board's clock was re-set
            return None
        delta_s = interval_us * 1e-6
        self._pending_dt_s += delta_s
        # step when the messages cover the control period, to within half of one of them
        if self._pending_dt_s + 0.5 * delta_s < self._dt_s:
            return None
        return self._step()

    def _check_board_drives(self) -> None:
        """Fails the run when the board reports zero duties although the host's
        last duties, which it had reported driving, were not zero: the board
        stopped the motors on its own (its watchdog: no TIMESYNC for 1 s of its
        clock), so the run's measurements are not of the commanded robot."""
        if self.board_control or self._duty_change is not None or self._duties_sent is None:
            return
        if all(abs(d) <= DUTY_MATCH for d in self._board_duty) and any(abs(d) > DUTY_MATCH
                                                                        for d in self._duties_sent):
            raise LinkError(f"{self.link.name}: the board stopped the motors on its own (its watchdog stops them "
                            f"{BOARD_WATCHDOG_S:g} s of its clock after the last TIMESYNC){self.link.silence_cause()}; "
                            f"the run's measurements are not the robot's; the robot was stopped")

    def _host_closes_the_loop(self) -> bool:
        """The host's controller is in the loop: a lost message is a sample it
        went without (with duties given, or the board controlling, the
        counts and their time stay exact, and nothing waited on them)."""
        return not self.board_control and self._command is not None and self._command.mode != "pwm"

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
            if (duty_left, duty_right) != self._duties_sent:
                self._duties_sent = (duty_left, duty_right)
                self._duty_change = ((duty_left, duty_right), self._time_s + dt_s)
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
