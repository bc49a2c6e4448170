"""The host against botlab's real board image, run by the rp2040js emulator
(firmware/emulator/run.mjs): opened as `--link serial:PTY` opens a board (the
version line, the status, the calibration exchange judged by the image's own
checks and kept in its FRAM across a reboot: docs/mbot.md, "botlab's board
topics"); `botlab step --link serial:PTY` run as a user runs it; and the
board as the stock bridge (lcm_serial_server) sees it, in board time.  The
emulator runs the image at 0.12-0.24 times real time on this 2-core machine
(load 3-4), so each test takes a few seconds of board time."""

from __future__ import annotations

import contextlib
import math
import os
import pty
import re
import shutil
import struct
import subprocess
import tty
from pathlib import Path

import pytest

from botlab.mbot.board_calibration import calibration_payload, write_to_board
from botlab.mbot.link import Link
from botlab.robot.profile import load_profile
from tests.board_runs import expected_commit

ROOT = Path(__file__).resolve().parents[1]
ELF = ROOT / "build" / "firmware" / "botlab-mbot.elf"
RUN = ROOT / "firmware" / "emulator" / "run.mjs"
PROFILE = load_profile("mbot-105")
#: Wall time the emulated board may take to answer: at 0.1 times real time a
#: status (every 22 passes, 0.1 s of its clock) takes 1 s of wall time.
ANSWER_TIMEOUT_S = 10.0

# skipped without node or the image, as the emulator's own tests are; a
# missing node_modules fails, naming make emulator
pytestmark = pytest.mark.skipif(shutil.which("node") is None or not ELF.exists(),
                                reason="the board emulator needs node and the image (make emulator, make firmware)")


@contextlib.contextmanager
def emulated_board(tmp_path: Path, fram: Path | None = None):
    """A Link to the image on a pseudo-terminal, opened as --link serial:PTY
    opens it.  This process keeps both ends open: the slave, for node (a
    master whose slave no one holds reads EIO), and the master, which makes
    this process the port's board to open_serial's holder scan, as `botlab
    serve` is; node's console goes to a log file beside the test's
    (botlab.board_emulator.serve_on_pty, which the CLI's test below uses,
    gives node both ends instead and its console to stderr).  fram: the
    FRAM's 512 bytes, loaded at boot (blank when the file does not exist)
    and saved back when the board stops."""
    if not (RUN.parent / "node_modules").is_dir():
        pytest.fail(f"no {RUN.parent / 'node_modules'}: make emulator")
    master, slave = pty.openpty()
    tty.setraw(slave)
    log = open(tmp_path / "emulator.log", "wb")
    fram_args = ["--fram", str(fram), "--fram-save"] if fram is not None else []
    proc = subprocess.Popen(["node", str(RUN), "--elf", str(ELF), "--pty-fd", str(master), "--battery-v", "12",
                             *fram_args],
                            pass_fds=(master,), stdout=subprocess.PIPE, stderr=log, cwd=ROOT)
    try:
        ready = proc.stdout.readline().decode()
        assert '"ready":true' in ready, f"the emulated board did not enumerate: {ready!r}"
        link = Link.open(f"serial:{os.ttyname(slave)}", connect_timeout_s=ANSWER_TIMEOUT_S)
        link.encoder_timeout_s = ANSWER_TIMEOUT_S
        try:
            yield link
        finally:
            link.close()
    finally:
        proc.terminate()  # the emulator saves the FRAM as it stops
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        finally:
            proc.stdout.close()
            os.close(slave)
            os.close(master)
            log.close()


def _first_status(link: Link) -> dict:
    import time

    deadline = time.monotonic() + ANSWER_TIMEOUT_S
    while link.board_status is None and time.monotonic() < deadline:
        link.receive(0.05)
    assert link.board_status is not None, "the image sent no BOTLAB_STATUS"
    return link.board_status


# The tests that time the emulator come before the module's board (the last
# section), which would otherwise run beside them on one of the two cores.

def test_the_calibration_survives_a_reboot_in_the_boards_fram(tmp_path):
    """The exchange, then the board stopped (the emulator saves its FRAM) and
    booted again on it: its status says botlab's block (source 2), and the
    block holds the lines sent, to float32 (the image's FRAM driver, MB85RC04V
    on I2C0, against the emulator's FRAM model)."""
    import struct

    from botlab import _core
    from test_board_host import fitted_calibration

    fram = tmp_path / "fram.bin"
    payload = calibration_payload(fitted_calibration(), PROFILE)
    with emulated_board(tmp_path, fram) as link:
        _first_status(link)
        answer = write_to_board(link, payload, ANSWER_TIMEOUT_S)
    assert answer["outcome"] == "accepted", answer
    start = _core.MBOT_FRAM_BOTLAB_ADDRESS
    block = _core.mbot_fram_botlab_parse(fram.read_bytes()[start:start + 72])
    assert block is not None, "no valid botlab block in the saved FRAM"
    f32 = lambda x: struct.unpack("<f", struct.pack("<f", x))[0]  # noqa: E731
    for side in ("left", "right"):
        for direction in ("forward", "reverse"):
            for key in ("slope", "intercept"):
                assert block[side][direction][key] == f32(payload[side][direction][key])
    assert block["polarity"] == payload["polarity"]
    with emulated_board(tmp_path, fram) as link:
        status = _first_status(link)
    assert status["calibration_source"] == 2  # botlab's FRAM block (mbot_board.h)
    assert status["persist_failures"] == 0


# --- the stock host's view ----------------------------------------------------------
# What the stock bridge (lcm_serial_server) does with the board, written here
# from docs/mbot.md's frame rules alone, not botlab's codec: a TIMESYNC once a
# second of the host's clock, the frames read raw, a VEL_CMD forwarded as the
# MBot API's drive(0.2, 0, 0) sends it (10 Hz).  In board time (run_script), so
# the figures are the image's, not this machine's scheduling.

STOCK_TOPICS = {210: "MBOT_ODOMETRY", 220: "MBOT_IMU", 221: "MBOT_ENCODERS", 223: "MBOT_ANALOG_IN",
                232: "MBOT_MOTOR_VEL", 233: "MBOT_MOTOR_PWM", 234: "MBOT_VEL"}
TIMESYNC_TOPIC, VEL_CMD_TOPIC = 201, 214
PASS_HZ = 220.0
#: The host's clock at board time 0 (µs since the epoch, as the bridge's).
HOST_EPOCH_US = 1_798_000_000_000_000
COUNTS_PER_REV = PROFILE.geometry.encoder_resolution * PROFILE.geometry.gear_ratio
WHEEL_RADIUS_M = PROFILE.geometry.wheel_radius_m
#: One count in one pass, as a wheel speed: 2π/1560 · 0.042 · 220 = 0.0372 m/s.
COUNT_PER_PASS_M_S = 2 * math.pi / COUNTS_PER_REV * WHEEL_RADIUS_M * PASS_HZ
#: The harness's motors as the image's own lines (the profile's, duty = 1.5 v
#: + 0.1, calibration_source 0) believe them: still at |duty| 0.1, and 1/1.5 m/s
#: per unit of duty above it, i.e. 0.9/1.5 m/s at full duty, in counts/s.
MATCHED_MOTOR = {"free_speed": 0.9 / 1.5 / (2 * math.pi * WHEEL_RADIUS_M) * COUNTS_PER_REV,
                 "time_constant_s": 0.05, "deadband": 0.1}


def _stock_frame(topic_id: int, payload: bytes) -> bytes:
    """FF FE len_lo len_hi cs1 topic_lo topic_hi payload cs2 (docs/mbot.md)."""
    length = len(payload).to_bytes(2, "little")
    topic_bytes = topic_id.to_bytes(2, "little")
    cs1 = 255 - sum(length) % 256
    cs2 = 255 - (sum(topic_bytes) + sum(payload)) % 256
    return b"\xff\xfe" + length + bytes([cs1]) + topic_bytes + payload + bytes([cs2])


def _stock_frames(data: bytes) -> tuple[list[tuple[int, bytes]], int, int]:
    """(topic id, payload) of every frame whose checksums hold, the candidates
    that failed (the search resumes at the byte after their FF), and where the
    unread rest (a frame not yet whole) starts."""
    frames, bad, i = [], 0, 0
    while True:
        i = data.find(b"\xff\xfe", i)
        if i < 0:
            return frames, bad, max(len(data) - 1, 0) if data.endswith(b"\xff") else len(data)
        if i + 7 > len(data):
            return frames, bad, i
        length = data[i + 2] | data[i + 3] << 8
        end = i + 7 + length + 1
        if 255 - (data[i + 2] + data[i + 3]) % 256 != data[i + 4]:
            bad, i = bad + 1, i + 1
            continue
        if end > len(data):
            return frames, bad, i
        topic_id = data[i + 5] | data[i + 6] << 8
        payload = data[i + 7:end - 1]
        if 255 - (data[i + 5] + data[i + 6] + sum(payload)) % 256 != data[end - 1]:
            bad, i = bad + 1, i + 1
            continue
        frames.append((topic_id, payload))
        i = end


def _host_write(t_s: float, frame: bytes) -> dict:
    return {"t_us": round(t_s * 1e6), "action": "write", "cdc": 1, "hex": frame.hex()}


def test_the_stock_frame_rules_as_written_here_agree_with_the_docs_and_drop_bad_bytes():
    # docs/mbot.md's (and botlab.mbot.frame.encode's doctest) TIMESYNC of utime 1
    timesync = _stock_frame(TIMESYNC_TOPIC, struct.pack("<q", 1))
    assert timesync.hex(" ") == "ff fe 08 00 f7 c9 00 01 00 00 00 00 00 00 00 35"
    bad_cs2 = timesync[:-1] + bytes([timesync[-1] ^ 0x01])
    bad_cs1 = timesync[:4] + bytes([timesync[4] ^ 0x80]) + timesync[5:]
    stream = b"\x00\xff\x17" + bad_cs2 + bad_cs1 + timesync + timesync[:9]
    frames, bad, rest = _stock_frames(stream)
    assert frames == [(TIMESYNC_TOPIC, struct.pack("<q", 1))]
    assert bad == 2  # each failed candidate counted once, the search resuming after its FF
    assert stream[rest:] == timesync[:9]  # a frame not yet whole waits
    assert _stock_frames(b"\x01\xff")[2] == 1  # a trailing FF may start the next frame


@pytest.fixture(scope="module")
def stock_host_run() -> dict:
    """TIMESYNC at 0.05 s and 1.05 s (then the bridge is gone), VEL_CMD vx 0.2
    m/s from 0.1 s to 1.0 s at 10 Hz; 2.2 s of board time: the watchdog's
    silence from 2.05 s on is in it."""
    from botlab.board_emulator import run_script

    actions = [_host_write(t_s, _stock_frame(TIMESYNC_TOPIC, struct.pack("<q", HOST_EPOCH_US + round(t_s * 1e6))))
               for t_s in (0.05, 1.05)]
    actions += [_host_write(t_s, _stock_frame(VEL_CMD_TOPIC, struct.pack("<qfff", HOST_EPOCH_US + round(t_s * 1e6),
                                                                          0.2, 0.0, 0.0)))
                for t_s in (0.1 + 0.1 * k for k in range(10))]
    result = run_script(actions, int(2.2e6), elf=ELF, battery_code=3300, motor=MATCHED_MOTOR)
    arrivals = []  # (board time the packet completing the frame arrived, topic id, payload)
    pending = b""
    for chunk in result["frames"]:
        pending += bytes.fromhex(chunk["hex"])
        frames, bad, rest = _stock_frames(pending)
        assert bad == 0, "a frame failed the stock checksums"
        for topic_id, payload in frames:
            arrivals.append((chunk["t_us"], topic_id, payload))
        pending = pending[rest:]  # a frame split across packets waits for its end
    return {"arrivals": arrivals, "left_over": pending}


def test_the_stock_host_reads_seven_topics_at_220_hz(stock_host_run):
    arrivals = stock_host_run["arrivals"]
    assert not stock_host_run["left_over"]
    window_s = (0.2, 2.0)  # inside the link's life (0.05 s .. 2.05 s), a pass from each end
    counts = {name: 0 for name in STOCK_TOPICS.values()}
    for t_us, topic_id, _ in arrivals:
        if window_s[0] * 1e6 <= t_us < window_s[1] * 1e6 and topic_id in STOCK_TOPICS:
            counts[STOCK_TOPICS[topic_id]] += 1
    expected = (window_s[1] - window_s[0]) * PASS_HZ  # 396 passes
    for name, count in counts.items():
        assert abs(count - expected) <= 1, (name, count)  # one pass more or less at the window's edges


def test_the_stock_host_sees_the_watchdog_stop_publishing_a_second_after_its_last_timesync(stock_host_run):
    stock = [t_us for t_us, topic_id, _ in stock_host_run["arrivals"] if topic_id in STOCK_TOPICS]
    last_timesync_s = 1.05
    # the last pass within 1 s of it, and its frames a USB poll later (< 1 ms)
    assert last_timesync_s + 1.0 - 1 / PASS_HZ <= max(stock) * 1e-6 <= last_timesync_s + 1.0 + 1 / PASS_HZ + 1e-3
    # and its clock is the host's: utime = the TIMESYNC's plus the board time since
    encoders = [(t, struct.unpack_from("<q", p)[0]) for t, topic_id, p in stock_host_run["arrivals"]
                if topic_id == 221]
    for t_us, utime in encoders:
        assert 0 <= t_us - (utime - HOST_EPOCH_US) <= 1e6 / PASS_HZ + 1000, (t_us, utime)


def test_a_forwarded_vel_cmd_drives_the_body_at_its_speed(stock_host_run):
    """MBOT_VEL's vx (a pass's counts over its time, so it steps by half a
    count per pass, 0.0186 m/s) over 0.5..1.0 s, settled (the harness motor's
    0.05 s time constant), against the 0.2 m/s sent.  Its mean over N passes is
    the counts over the window's time: off by at most one count per wheel at
    each end, 2 · 0.0372 / N m/s, once the wheel loop's integral has taken up
    any error (the harness motor is the image's lines, so there is none to
    take up)."""
    window_s = (0.5, 1.0)
    vx = [struct.unpack_from("<qfff", p)[1] for t_us, topic_id, p in stock_host_run["arrivals"]
          if topic_id == 234 and window_s[0] * 1e6 <= t_us < window_s[1] * 1e6]
    passes = len(vx)
    assert abs(passes - (window_s[1] - window_s[0]) * PASS_HZ) <= 1
    tolerance_m_s = 2 * COUNT_PER_PASS_M_S / passes
    mean_m_s = sum(vx) / passes
    assert abs(mean_m_s - 0.2) <= tolerance_m_s, (mean_m_s, tolerance_m_s)
    # each pass's vx is within a count per pass of it (the quantisation, no more)
    assert all(abs(v - 0.2) <= COUNT_PER_PASS_M_S for v in vx), sorted(set(vx))


# --- botlab step --link serial:PTY, the real CLI ------------------------------------
# The command a user runs against a board (docs/mbot.md, "botlab on a real
# MBot"), in its own process, on the emulated board served on a pty
# (botlab.board_emulator.serve_on_pty), the link's own timeouts unchanged.

STEP_VX_M_S = 0.2
STEP_DURATION_S = 1.0
#: One count in one control tick (50 Hz) as a wheel speed, 2π/1560 · 0.042 · 50
#: = 0.0085 m/s: the host measures a tick's speed from its counts, so each
#: tick's speed is within it of the wheel's mean over the tick, and so is the
#: mean over the step's tail that the steady-state error is taken on (a tenth
#: of the 4.4 counts a tick that 0.2 m/s makes; one count per pass, 0.0372
#: m/s, is the board's own per-pass figure, which the host never sees alone).
COUNT_PER_TICK_M_S = 2 * math.pi / COUNTS_PER_REV * WHEEL_RADIUS_M * PROFILE.control_rate_hz


@pytest.mark.parametrize(("controller", "board_control"), [("wheel-pid", False), ("frame-advanced", True)])
def test_botlab_step_drives_the_emulated_board_over_its_port(tmp_path, controller, board_control):
    """`botlab step --link serial:PTY --json`: exit 0, the board's version line
    on stderr, no link losses past docs/mbot.md's warning bound, and the step's
    measured speed (the set-point less its steady-state error, the mean of the
    last fifth) within one count per tick of the command.  The harness motor
    is the profile's lines (MATCHED_MOTOR: it reaches 0.6 m/s at full duty),
    with the host's wheel loop (wheel-pid) or the board's frame controller
    (VEL_CMD, --board-control)."""
    import json
    import sys

    from botlab.board_emulator import serve_on_pty
    from botlab.mbot.link import LOSS_FAIL_GAP_S, LOSS_WARN_FRACTION

    if not (RUN.parent / "node_modules").is_dir():
        pytest.fail(f"no {RUN.parent / 'node_modules'}: make emulator")
    argv = [str(Path(sys.executable).parent / "botlab"), "step", "--robot", "mbot-105", "--controller", controller,
            "--vx", str(STEP_VX_M_S), "--duration", str(STEP_DURATION_S), "--json"]
    with serve_on_pty(ELF, battery_code=3300, motor=MATCHED_MOTOR) as port:
        run = subprocess.run([*argv, "--link", f"serial:{port}", *(["--board-control"] if board_control else [])],
                             capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    version = rf"^botlab: the board runs botlab-mbot 0\.1\.0 \(commit {re.escape(expected_commit())}\)$"
    assert re.search(version, run.stderr, re.M), run.stderr
    result = json.loads(run.stdout)
    link = result["link"]
    sent = link["frames_received"] + link["frames_lost"]
    # about 1 s of passes at 220 Hz went by while the step ran, all of them heard
    assert sent >= STEP_DURATION_S * PASS_HZ
    assert link["loss_fraction"] <= LOSS_WARN_FRACTION and link["longest_gap_s"] <= LOSS_FAIL_GAP_S, link
    # the board ran its frame controller, or passed the host's duties (drive.h: FRAME_ADVANCED 4, PWM 0)
    assert link["board"]["drive_mode"] == (4 if board_control else 0)
    measured_m_s = STEP_VX_M_S - result["steady_state_error"]
    assert abs(measured_m_s - STEP_VX_M_S) <= COUNT_PER_TICK_M_S, (measured_m_s, COUNT_PER_TICK_M_S)


# --- one boot for the rest ---------------------------------------------------------

@pytest.fixture(scope="module")
def board(tmp_path_factory):
    """One boot for the module (a boot and a status take 3 s of wall time):
    (link, its first status, what the link printed on stderr meanwhile)."""
    import io

    with emulated_board(tmp_path_factory.mktemp("emulated")) as link:
        printed = io.StringIO()
        with contextlib.redirect_stderr(printed):
            first = dict(_first_status(link))
        yield link, first, printed.getvalue()


def test_the_host_names_the_image_and_reads_its_status(board):
    _, status, printed = board
    assert re.fullmatch(rf"botlab: the board runs botlab-mbot 0\.1\.0 \(commit {re.escape(expected_commit())}\)\n",
                        printed), printed
    assert status["version"] == (0, 1, 0) and status["link_up"] is True
    assert status["calibration_source"] == 0  # a blank FRAM: the image's own config
    assert status["calibrations_accepted"] == status["calibrations_refused"] == 0
    assert math.isfinite(status["battery_v"])


def test_the_image_refuses_a_calibration_its_firmware_cannot_use(board):
    from test_board_host import fitted_calibration

    link, _, _ = board
    before = dict(link.board_status)
    payload = calibration_payload(fitted_calibration(), PROFILE)
    payload["left"]["forward"]["slope"] = math.nan
    answer = write_to_board(link, payload, ANSWER_TIMEOUT_S)
    assert answer["outcome"] == "refused" and answer["last_refusal"] == "calibration", answer
    assert answer["calibrations_refused"] == before["calibrations_refused"] + 1
    assert answer["calibrations_accepted"] == before["calibrations_accepted"]  # nothing changed
    assert link.board_status["calibration_source"] == before["calibration_source"]


def test_the_image_takes_the_calibrations_payload(board):
    from test_board_host import fitted_calibration

    link, _, _ = board
    before = dict(link.board_status)
    answer = write_to_board(link, calibration_payload(fitted_calibration(), PROFILE), ANSWER_TIMEOUT_S)
    # its own checks passed it, its firmware runs on it, its FRAM holds it
    assert answer["calibrations_accepted"] == before["calibrations_accepted"] + 1, answer
    assert answer["calibrations_refused"] == before["calibrations_refused"]
    assert answer["calibration_source"] == "botlab-fram"
    assert answer["outcome"] == "accepted"  # and written to its FRAM (the next status shows no persist_failures)
