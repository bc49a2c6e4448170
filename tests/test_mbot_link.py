"""The host end of the MBot link (botlab.mbot.link): refusals, safety, the
host loop's decimation, against a scripted board on a pseudo-terminal.

The scripted board is a SerialTransport on the pty's master: it sends the
frames a test chooses and records what the host wrote, so every figure here
is the test's own (no simulator in the loop; tests/test_mbot_serve*.py and
tests/test_mbot_end_to_end.py drive a served simulator)."""

from __future__ import annotations

import os
import threading
import time
from types import SimpleNamespace

import pytest

from botlab.core.drive import DriveCommand
from botlab.mbot.link import (CONNECT_TIMEOUT_S, DEFAULT_LCM_URL, ENCODER_TIMEOUT_S, Link, LinkError, LinkRobot,
                              close_open_links, parse_link)
from botlab.mbot.transport import LinkClosed, SerialTransport, configure_raw, open_serial
from botlab.robot.config import firmware_config
from botlab.robot.profile import load_profile


def _pty(tmp_path):
    """(board transport on a pty's master, the slave's fd, a symlink to the slave)."""
    master, slave = os.openpty()
    configure_raw(slave)
    path = tmp_path / "mbot_lcm"
    path.symlink_to(os.ttyname(slave))
    return SerialTransport(master, "board"), slave, str(path)


@pytest.fixture
def pty_board(tmp_path):
    """(board transport on the master, path of the slave as a symlink)."""
    board, slave, path = _pty(tmp_path)
    yield board, path
    board.close()
    os.close(slave)


def encoders(ticks=(0, 0), delta=(0, 0), dt_us=4545, utime=0):
    return {"utime": utime, "ticks": [ticks[0], ticks[1], 0], "delta_ticks": [delta[0], delta[1], 0],
            "delta_time": dt_us}


def test_parse_link_knows_the_three_kinds_and_refuses_others():
    assert parse_link("sim") == ("sim", None)
    assert parse_link("serial:/dev/mbot_lcm") == ("serial", "/dev/mbot_lcm")
    assert parse_link("lcm") == ("lcm", DEFAULT_LCM_URL)  # the MBot's bus: never opened by a test
    assert parse_link("lcm:memq://") == ("lcm", "memq://")
    for bad in ("serial", "serial:", "tcp:1.2.3.4", ""):
        with pytest.raises(ValueError, match="expected sim, serial:PATH"):
            parse_link(bad)


def test_a_missing_port_is_refused_naming_it(tmp_path):
    with pytest.raises(ConnectionError, match=r"serial:.*nothing: no such device"):
        Link.open(f"serial:{tmp_path}/nothing")


def test_a_file_that_is_not_a_terminal_is_refused(tmp_path):
    plain = tmp_path / "plain"
    plain.write_text("")
    with pytest.raises(ConnectionError, match="not a serial port"):
        Link.open(f"serial:{plain}")


def test_a_port_with_no_board_fails_within_three_seconds(pty_board):
    board, path = pty_board
    start = time.monotonic()
    with pytest.raises(LinkError, match=r"no MBot board answering on serial:.*no MBOT_ENCODERS frame in 3 s"):
        Link.open(f"serial:{path}")
    elapsed = time.monotonic() - start
    assert CONNECT_TIMEOUT_S <= elapsed < CONNECT_TIMEOUT_S + 0.5
    # it asked: TIMESYNC frames reached the board, and it left the motors at zero
    seen = [channel for channel, _ in board.receive(0.1)]
    assert "MBOT_TIMESYNC" in seen
    assert "MBOT_MOTOR_PWM_CMD" in seen


def test_an_lcm_bus_with_no_robot_fails_within_three_seconds():
    start = time.monotonic()
    with pytest.raises(LinkError, match=r"no MBot on the LCM bus memq:// .*lcm_serial_server"):
        Link.open("lcm:memq://")
    assert time.monotonic() - start < CONNECT_TIMEOUT_S + 0.5


def _scripted_board(board: SerialTransport, stop: threading.Event, *, n_encoders: int | None = None,
                    garbage_after: int | None = None, dt_us: int = 4545, counts_per_msg=(3, -3)):
    """A board that, once a TIMESYNC came, publishes ENCODERS every dt_us
    (none after n_encoders; only garbage bytes after garbage_after) and
    records every (channel, fields) the host sends, until stop is set or the
    port's end (no slave open, all its frames read: the thread then ends)."""
    got = _Recorded()

    def run():
        try:
            serve()
        except LinkClosed:  # the port's end: no fd on the slave open
            # a write may have seen it first (EIO): what the host wrote before
            # it went is still to be read; a read's EIO comes once all is read
            try:
                while True:
                    got.extend(board.receive(0.001))
                    got.bytes_read = board.bytes_read
            except LinkClosed:
                pass

    def serve():
        linked, sent, next_t, ticks = False, 0, time.monotonic(), [0, 0]
        while not stop.is_set():
            for message in board.receive(0.001):
                got.append(message)
                linked = linked or message[0] == "MBOT_TIMESYNC"
            got.bytes_read = board.bytes_read  # all the frames in these bytes are recorded
            if not linked or (n_encoders is not None and sent >= n_encoders) or time.monotonic() < next_t:
                continue
            if garbage_after is not None and sent >= garbage_after:
                board.write(bytes([0xFF, 0xFE, 0x30, 0x00, 0x00]) + os.urandom(40))
            else:
                ticks = [ticks[0] + counts_per_msg[0], ticks[1] + counts_per_msg[1]]
                board.send("MBOT_ENCODERS", encoders(tuple(ticks), counts_per_msg, dt_us))
            sent += 1
            next_t += dt_us * 1e-6
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return got, thread


class _Recorded(list):
    """The (channel, fields) the scripted board read, and how many bytes they came in."""

    bytes_read = 0


def _read_all(got: _Recorded, link: Link, timeout_s: float = 60.0) -> None:
    """Waits until the scripted board has recorded every byte the host's end
    wrote: the event itself, not a margin of time after the host's last write
    (0.05 s lost the last frames under load).  timeout_s is only a fail-safe."""
    deadline = time.monotonic() + timeout_s
    while got.bytes_read < link.transport.bytes_written:
        assert time.monotonic() < deadline, (got.bytes_read, link.transport.bytes_written)
        time.sleep(0.005)


def _sent(got: list, channel: str) -> list[dict]:
    return [fields for c, fields in got if c == channel]


def _host(path: str, **options) -> LinkRobot:
    """botlab's host end on the port, with mbot-105's profile and firmware."""
    profile = load_profile("mbot-105")
    return LinkRobot(Link.open(f"serial:{path}"), profile, firmware_config(profile), **options)


def test_the_host_loop_steps_once_per_control_period_and_commands_the_duties(pty_board):
    """220 ENCODERS a second (4545 µs), a 50 Hz profile: the host steps when
    the messages cover 20 ms, to within half a message: every 4 or 5
    messages, dt in [18.2, 22.7] ms, mean 20 ms within half a message."""
    board, path = pty_board
    stop = threading.Event()
    got, thread = _scripted_board(board, stop)
    try:
        robot = _host(path)
        link = robot.link
        robot.command(DriveCommand.pwm(0.3, 0.3))
        log = robot.advance(1.0)
        assert len(log) == 50
        dts = log.measured_dt_s
        assert ((dts > 0.018) & (dts < 0.0228)).all()
        assert abs(dts.mean() - 0.020) < 0.5 * 0.004545
        assert log.time_s[-1] == pytest.approx(dts.sum())
        # duties: PWM mode passes them through with the motor polarity (right -1)
        assert log.duty_left[-1] == pytest.approx(0.3) and log.duty_right[-1] == pytest.approx(-0.3)
        link.close()
        _read_all(got, link)
    finally:
        stop.set()
        thread.join(2)
    pwm = [fields["pwm"] for fields in _sent(got, "MBOT_MOTOR_PWM_CMD")]
    assert len(pwm) >= 50
    assert pwm[-1] == [0.0, 0.0, 0.0]  # closing stopped the motors
    assert any(p[0] == pytest.approx(0.3) and p[1] == pytest.approx(-0.3) for p in pwm)


def test_the_host_counts_speed_from_the_raw_ticks_with_the_profiles_polarity(pty_board):
    """3 counts per 4545 µs on the left, -3 on the right (the MBot's mirrored
    encoder): both wheels forward at 3 / 1560 rev * 2 pi * 0.042 m / 4.545 ms."""
    board, path = pty_board
    stop = threading.Event()
    got, thread = _scripted_board(board, stop)
    try:
        robot = _host(path)
        log = robot.advance(0.5)
        robot.link.close()
        _read_all(got, robot.link)
    finally:
        stop.set()
        thread.join(2)
    expected = 3 / 1560 * 2 * 3.141592653589793 * 0.042 / 0.004545
    assert log.measured_left_m_s[-1] == pytest.approx(expected, rel=0.01)
    assert log.measured_right_m_s[-1] == pytest.approx(expected, rel=0.01)
    assert log.odo_x_m[-1] > 0.0


def test_encoder_messages_that_stop_fail_the_run_with_the_motors_stopped(pty_board):
    board, path = pty_board
    stop = threading.Event()
    got, thread = _scripted_board(board, stop, n_encoders=120)  # about 0.55 s of messages
    try:
        robot = _host(path)
        robot.command(DriveCommand.pwm(0.4, 0.4))
        waits = _recorded_waits(robot.link)
        with pytest.raises(LinkError, match=r"MBOT_ENCODERS stopped for 0\.\d\d s .*the robot was stopped"):
            robot.advance(5.0)
        raised_s = time.monotonic()
        _read_all(got, robot.link)
    finally:
        stop.set()
        thread.join(2)
    pwm = [fields["pwm"] for fields in _sent(got, "MBOT_MOTOR_PWM_CMD")]
    assert pwm[-1] == [0.0, 0.0, 0.0]
    close_open_links()
    # raised once the last ENCODERS was ENCODER_TIMEOUT_S old, and never later
    # than the host asked: its last wait ended at the deadline (how late the
    # machine woke it is the machine's, not the host's; 0.15 s of slack failed
    # under load)
    deadline_s = robot._last_encoders_wall + ENCODER_TIMEOUT_S
    assert raised_s >= deadline_s
    (_, _, previous_returned_s), (_, wait_s, returned_s) = waits[-2:]
    assert previous_returned_s + wait_s <= deadline_s and returned_s >= deadline_s


def _recorded_waits(link: Link) -> list[tuple[float, float, float]]:
    """(called, wait asked, returned), monotonic seconds, of each of the link's receives from now on."""
    waits: list[tuple[float, float, float]] = []
    receive = link.receive

    def timed(timeout_s: float):
        called_s = time.monotonic()
        try:
            return receive(timeout_s)
        finally:
            waits.append((called_s, timeout_s, time.monotonic()))
    link.receive = timed
    return waits


def test_every_open_link_is_closed_with_the_motors_stopped(pty_board):
    board, path = pty_board
    stop = threading.Event()
    got, thread = _scripted_board(board, stop)
    try:
        link = Link.open(f"serial:{path}")
        link.send("MBOT_MOTOR_PWM_CMD", {"utime": 0, "pwm": [0.5, -0.5, 0.0]})
        close_open_links()  # what the CLI does however a command ends
        assert link.closed
        _read_all(got, link)
    finally:
        stop.set()
        thread.join(2)
    pwm = [fields["pwm"] for fields in _sent(got, "MBOT_MOTOR_PWM_CMD")]
    assert pwm[0] == [0.5, -0.5, 0.0] and pwm[-1] == [0.0, 0.0, 0.0]


def test_a_port_too_full_to_take_the_zero_duties_is_waited_for_not_dropped(pty_board):
    """A board that has not read its port for a while (a stalled USB stack, a
    loaded host's board thread): the host's frames fill the port and are
    dropped (send_buffer_full), as during a run they must be.  The stop frames
    must not be: the host may exit right after them, leaving the last duties
    it got through driving.  Here the board starts reading only once the host
    is in its stop path (its first zero frame dropped): an event, not a delay;
    the stop's own time-out is raised to a fail-safe."""
    board, path = pty_board
    got, stop = _Recorded(), threading.Event()
    link = Link(open_serial(path), send_timesync=False)
    link.stop_write_timeout_s = 60.0
    driving = {"utime": 0, "pwm": [0.5, 0.5, 0.0]}
    while link.transport.dropped["send_buffer_full"] == 0:  # the port is full
        link.send("MBOT_MOTOR_PWM_CMD", driving)
    full = link.transport.dropped["send_buffer_full"]

    def read():
        # until the host dropped a stop frame (or, had the kernel made room
        # meanwhile, closed the link: then nothing was in question)
        while link.transport.dropped["send_buffer_full"] == full and not link.closed and not stop.is_set():
            time.sleep(0.001)
        while not stop.is_set():
            got.extend(board.receive(0.001))
            got.bytes_read = board.bytes_read
    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    try:
        link.close()
        _read_all(got, link)
    finally:
        stop.set()
        thread.join(2)
    pwm = [fields["pwm"] for fields in _sent(got, "MBOT_MOTOR_PWM_CMD")]
    assert pwm[0] == [0.5, 0.5, 0.0] and pwm[-1] == [0.0, 0.0, 0.0]


def test_a_link_no_one_holds_any_more_is_still_stopped_at_the_end(pty_board):
    """A signal between two ticks of a run (outside LinkRobot.advance, whose
    handler stops the motors) unwinds the command; the CLI's except clause
    frees the traceback, and with it the last reference to the robot and its
    link, before the finally's close_open_links.  The link must still be
    stopped then: a weak set of open links lost it (the robot drove on, 1 run
    in 25 of the SIGTERM test under load)."""
    import gc

    board, path = pty_board
    stop = threading.Event()
    got, thread = _scripted_board(board, stop)
    try:
        link = Link.open(f"serial:{path}")
        link.send("MBOT_MOTOR_PWM_CMD", {"utime": 0, "pwm": [0.5, -0.5, 0.0]})
        transport = link.transport
        del link
        gc.collect()
        close_open_links()  # what the CLI does however a command ends
        assert transport.closed
        _read_all(got, SimpleNamespace(transport=transport))
    finally:
        stop.set()
        thread.join(2)
    pwm = [fields["pwm"] for fields in _sent(got, "MBOT_MOTOR_PWM_CMD")]
    assert pwm[0] == [0.5, -0.5, 0.0] and pwm[-1] == [0.0, 0.0, 0.0]


def test_board_control_sends_velocity_commands_not_duties(pty_board):
    board, path = pty_board
    stop = threading.Event()
    got, thread = _scripted_board(board, stop)
    try:
        robot = _host(path, board_control=True)
        link = robot.link
        robot.command(DriveCommand.body("frame-advanced", 0.25, 0.5))
        robot.advance(0.3)
        robot.command(DriveCommand.wheels("wheel-pid", 0.2, 0.1))
        robot.advance(0.3)
        link.close()
        _read_all(got, link)
    finally:
        stop.set()
        thread.join(2)
    channels = [channel for channel, _ in got]
    vel = _sent(got, "MBOT_VEL_CMD")
    motor_vel = _sent(got, "MBOT_MOTOR_VEL_CMD")
    assert vel[0]["vx"] == pytest.approx(0.25) and vel[0]["wz"] == pytest.approx(0.5)
    # rad/s in each wheel's own sense: the right wheel mirrored
    assert motor_vel[0]["velocity"][0] == pytest.approx(0.2 / 0.042, rel=1e-6)
    assert motor_vel[0]["velocity"][1] == pytest.approx(-0.1 / 0.042, rel=1e-6)
    # no duty commands while the board controls, until the closing zeros
    pwm_before_close = [c for c in channels[:channels.index("MBOT_MOTOR_VEL_CMD")] if c == "MBOT_MOTOR_PWM_CMD"]
    assert pwm_before_close == []
    assert vel[-1] == {"utime": vel[-1]["utime"], "vx": 0.0, "vy": 0.0, "wz": 0.0}


@pytest.mark.parametrize(("signum", "status"), [(2, 130), (15, 143)])
def test_ctrl_c_and_sigterm_leave_the_robot_stopped(tmp_path, signum, status):
    """A host command interrupted mid-run exits 130 (SIGINT) or 143 (SIGTERM)
    and its last frame to the board commands zero duties.

    The board reads until the port's end, not for a fixed time after the
    host's exit: once the host is driving, the test closes its own slave fd,
    so the host's is the last, and the board's read fails (EIO) only after
    every byte the host wrote was read.  (A 0.1 s margin after the host's exit
    missed the zero duties 5 times in 16 at load 10: the board's thread was
    not scheduled in it.)"""
    import subprocess
    import sys

    board, slave, path = _pty(tmp_path)
    stop = threading.Event()
    got, thread = _scripted_board(board, stop)
    try:
        host = subprocess.Popen([sys.executable, "-m", "botlab.cli", "step", "--controller", "open-loop",
                                 "--vx", "0.3", "--duration", "30", "--link", f"serial:{path}"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60  # fail-safe time-outs only, from here on
        while not any(c == "MBOT_MOTOR_PWM_CMD" and f["pwm"][0] > 0.1 for c, f in list(got)):
            assert time.monotonic() < deadline and host.poll() is None, host.stderr.read() if host.poll() else ""
            time.sleep(0.02)
        os.close(slave)  # the host holds the port now: its exit is the port's end
        slave = None
        host.send_signal(signum)
        _, err = host.communicate(timeout=60)
        thread.join(60)
        assert not thread.is_alive(), "the board never saw the port's end"
    finally:
        if host.poll() is None:  # a failed wait: the host this test started goes too
            host.kill()
            host.communicate()
        stop.set()
        thread.join(2)
        if slave is not None:
            os.close(slave)
        board.close()
    assert host.returncode == status, err
    pwm = [fields["pwm"] for fields in _sent(got, "MBOT_MOTOR_PWM_CMD")]
    assert max(p[0] for p in pwm) > 0.1   # it was driving
    assert pwm[-1] == [0.0, 0.0, 0.0], (pwm[-4:], [c for c, _ in got[-8:]], err)     # and stopped


def test_a_board_that_turns_to_garbage_stops_the_run_with_the_motors_stopped(pty_board):
    board, path = pty_board
    stop = threading.Event()
    got, thread = _scripted_board(board, stop, garbage_after=150)
    try:
        robot = _host(path)
        link = robot.link
        robot.command(DriveCommand.pwm(0.4, 0.4))
        with pytest.raises(LinkError, match="MBOT_ENCODERS stopped"):
            robot.advance(5.0)
        dropped = link.transport.counters
        _read_all(got, link)
    finally:
        stop.set()
        thread.join(2)
        close_open_links()
    assert dropped["dropped_bad_header"] + dropped["dropped_bad_checksum"] + dropped["bytes_skipped"] > 0
    pwm = [fields["pwm"] for fields in _sent(got, "MBOT_MOTOR_PWM_CMD")]
    assert pwm[-1] == [0.0, 0.0, 0.0]


def test_a_board_that_disconnects_mid_run_stops_the_run_with_a_message(tmp_path):
    board, slave, port = _pty(tmp_path)
    stop = threading.Event()
    got, thread = _scripted_board(board, stop)
    try:
        robot = _host(port)
        # only now: with no slave open, the board's master reads fail with EIO,
        # and a board thread reading before the host opened the port would die
        os.close(slave)
        robot.advance(0.2)
        stop.set()
        thread.join(2)
        board.close()  # the board goes away: the host's port hangs up
        with pytest.raises(LinkError, match=r"serial:.*(closed|stopped)"):
            robot.advance(2.0)
    finally:
        stop.set()
        close_open_links()


def test_encoder_messages_lost_on_the_way_lose_no_time(pty_board):
    """The board drops what its port will not take; a lost ENCODERS message's
    interval must not vanish from the host's clock, or every speed after it
    is too high.  Here every 4th message is skipped while utime runs on: the
    host's time follows utime, and the speed stays 3 counts per 4545 µs."""
    board, path = pty_board
    stop = threading.Event()
    got: list = []

    def run():
        linked, n, next_t, ticks, utime = False, 0, time.monotonic(), 0, 1_000_000
        while not stop.is_set():
            for message in board.receive(0.001):
                got.append(message)
                linked = linked or message[0] == "MBOT_TIMESYNC"
            if linked and time.monotonic() >= next_t:
                n, ticks, utime = n + 1, ticks + 3, utime + 4545
                # every 4th is lost on the way: the board sent it, so the next
                # one's delta_time counts from it, one pass
                if n % 4 != 0:
                    board.send("MBOT_ENCODERS", encoders((ticks, -ticks), (3, -3), 4545, utime))
                next_t += 0.004545
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        robot = _host(path)
        robot.link.send_timesync = False  # no re-set of the board's clock during the run: utime is continuous
        log = robot.advance(1.0)
        robot.link.close()
    finally:
        stop.set()
        thread.join(2)
    expected = 3 / 1560 * 2 * 3.141592653589793 * 0.042 / 0.004545
    assert abs(log.measured_dt_s.mean() - 0.020) < 0.5 * 0.004545
    assert log.measured_left_m_s[5:] == pytest.approx(expected, rel=0.01)
