"""The board in the loop (docs/firmware.md, "The board in the loop"): botlab's
board image in the RP2040 emulator driving the simulator's C plant, served by
`botlab serve --firmware` (botlab.mbot.serve_firmware).

The slow figures (every experiment against the loop) are `make bench`'s; these
are the short end-to-end checks and the coupling's own."""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from botlab.mbot.serve_firmware import REPLY, REQUEST, CouplingLost, PlantLoop, image_manifest, serve_firmware
from botlab.mbot.truth import TruthProbe, truth_path
from botlab.metrics import SETTLING_BAND
from botlab.robot.profile import load_profile
from tests.board_runs import expected_commit

ROOT = Path(__file__).resolve().parents[1]
ELF = ROOT / "build" / "firmware" / "botlab-mbot.elf"
BOTLAB = str(Path(sys.executable).parent / "botlab")
#: the report's frame-advanced step figures (docs/lab.md): the issue's targets
OVERSHOOT_MAX_PCT = 5.0
SETTLING_MAX_S = 0.3


def _need_image() -> None:
    if not ELF.is_file() or not (ROOT / "firmware" / "emulator" / "node_modules" / "rp2040js").is_dir():
        pytest.fail("no board image or emulator: make firmware emulator")


@contextlib.contextmanager
def plant_served_meanwhile(served):
    """The plant served from a thread while this one is a host on the port."""
    done = threading.Event()
    plant = threading.Thread(target=served.serve_until, args=(done.is_set,), daemon=True)
    plant.start()
    try:
        yield
    finally:
        done.set()
        plant.join(30)


# --- the coupling, without the emulator ---------------------------------------

def _request(board_ns: float, left: float = 0.0, right: float = 0.0) -> bytes:
    return REQUEST.pack(board_ns, left, right, 0, 0)


def test_the_plant_answers_each_step_at_the_next_millisecond_with_the_encoders_and_battery():
    plant = PlantLoop(load_profile("mbot-105"), seed=1)
    assert plant.step_s == pytest.approx(1e-3, abs=1e-15)  # the profiles' 1 kHz physics: one step per ms
    end_ns, left, right, battery_v = REPLY.unpack(plant.step(_request(0.0, 0.5, 0.5)))
    assert end_ns == pytest.approx(1e6, abs=1e-6)
    for k in range(1, 2000):  # 2 s at duty 0.5 (the H-bridge's: the right motor is mirrored)
        end_ns, left, right, battery_v = REPLY.unpack(plant.step(_request(end_ns, 0.5, 0.5)))
    # both clocks count the same steps: no drift after 2000 of them
    assert end_ns == pytest.approx(2e9, abs=1e-3)
    # both wheels turn at about the true line's speed (duty 0.5 on mbot-105's plant)
    counts_per_m = 1560 / (2 * math.pi * 0.042)
    speed_left = left / counts_per_m / 2.0
    assert 0.2 < speed_left < 0.35
    # the right encoder counts down going forward (mbot-105's polarity), and its
    # motor is mirrored: +0.5 H-bridge turns it backwards, so it counts up
    assert right > 0.0
    assert 11.0 < battery_v < 12.6


def test_the_simulator_refuses_a_board_duty_that_is_not_finite_and_keeps_its_state():
    from botlab.sim.simulator import Simulator

    sim = Simulator(load_profile("mbot-105"))
    with pytest.raises(ValueError, match="Sim.drive_board: non-finite"):
        sim.drive_board(float("nan"), 0.0, 1e-3)
    assert sim.time_s == 0.0  # refused before it ran
    left, right, _ = sim.drive_board(0.0, 0.0, 0.01)
    assert (left, right) == (0.0, 0.0) and sim.time_s == pytest.approx(0.01)


def test_a_board_out_of_step_with_the_plant_is_refused():
    """The monitor: a request at another instant than the plant's is a broken
    coupling; within an instruction's lateness it is not."""
    plant = PlantLoop(load_profile("mbot-105"), seed=1)
    plant.step(_request(0.0))
    plant.step(_request(1e6 + 40.0))  # 40 ns late: an instruction at 125 MHz
    with pytest.raises(CouplingLost, match="no longer share one clock"):
        plant.step(_request(2e6 + 5_000.0))
    with pytest.raises(CouplingLost):
        plant.step(_request(float("nan")))


def test_the_image_manifest_names_what_it_was_built_for(tmp_path):
    _need_image()
    manifest = image_manifest(ELF)
    assert manifest["robot"] == "mbot-105" and manifest["commit"] == expected_commit()
    copy = tmp_path / "image.elf"
    shutil.copy(ELF, copy)
    with pytest.raises(ValueError, match=r"no build manifest .*image\.json"):
        image_manifest(copy)
    (tmp_path / "image.json").write_text('{"version": "0.1.0", "robot": "mbot-105"}')
    with pytest.raises(ValueError, match=r"image\.json: key 'commit'"):
        image_manifest(copy)


# --- the CLI's refusals (before any emulator starts) ----------------------------

@pytest.mark.parametrize(("extra", "message"), [
    (["--lcm", "memq://"], "--firmware serves the board image on its USB serial port"),
    (["--serial-link", "{link}", "--rate", "0"], "--rate must be a number > 0"),
    (["--serial-link", "{link}", "--rate", "fast"], "must be a number or max"),
    (["--serial-link", "{link}", "--mcap", "{tmp}/x.mcap"], "--mcap and --live are not recorded"),
])
def test_serve_firmware_refuses_what_it_cannot_serve(tmp_path, extra, message):
    args = [a.format(link=tmp_path / "mbot", tmp=tmp_path) for a in extra]
    run = subprocess.run([BOTLAB, "serve", "--firmware", *args], capture_output=True, text=True, timeout=60)
    assert run.returncode != 0
    assert message in run.stderr, run.stderr
    assert not (tmp_path / "mbot").exists()


def test_serve_firmware_refuses_an_image_built_for_another_robot(tmp_path):
    _need_image()
    copy = tmp_path / "other.elf"
    shutil.copy(ELF, copy)
    (tmp_path / "other.json").write_text(json.dumps({"version": "0.1.0", "commit": "x", "robot": "mbot-26"}))
    run = subprocess.run([BOTLAB, "serve", "--robot", "mbot-105", "--serial-link", str(tmp_path / "mbot"),
                          "--firmware", str(copy)], capture_output=True, text=True, timeout=60)
    assert run.returncode != 0
    assert "was built for mbot-26, not mbot-105" in run.stderr and "ROBOT=mbot-105" in run.stderr, run.stderr
    assert not (tmp_path / "mbot").exists()


# --- end to end ----------------------------------------------------------------

def _wait_line(proc: subprocess.Popen, pattern: str, timeout_s: float) -> str:
    """Reads proc's stderr until a line matches; returns it."""
    deadline = time.monotonic() + timeout_s
    assert proc.stderr is not None
    seen = []
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        seen.append(line)
        if re.search(pattern, line):
            return line
    raise AssertionError(f"no line matching {pattern!r} within {timeout_s} s: {''.join(seen)}")


def test_a_frame_advanced_step_through_the_emulated_firmware_meets_the_report(tmp_path):
    """`botlab serve --firmware` serves the image at its path; `botlab step
    --board-control` (VEL_CMD, the image's own frame-advanced loop) at 0.5 m/s
    settles within the report's figures; the plant moved as the board drove
    it, and board and plant time stayed one clock."""
    _need_image()
    link = tmp_path / "mbot"
    serve = subprocess.Popen([BOTLAB, "serve", "--robot", "mbot-105", "--serial-link", str(link), "--firmware",
                              "--json", "--duration", "60"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    try:
        ready = _wait_line(serve, r"^serving ", 120)
        assert ready.strip() == f"serving mbot-105 (firmware 0.1.0, commit {expected_commit()}) on {link}"
        step = subprocess.run([BOTLAB, "step", "--robot", "mbot-105", "--link", f"serial:{link}",
                               "--controller", "frame-advanced", "--board-control", "--vx", "0.5",
                               "--duration", "1", "--json"], capture_output=True, text=True, timeout=300)
        assert step.returncode == 0, step.stderr
        result = json.loads(step.stdout)
        assert result["overshoot_pct"] <= OVERSHOOT_MAX_PCT, result
        assert result["settling_time_s"] <= SETTLING_MAX_S, result
        assert result["link"]["frames_lost"] == 0, result["link"]
        assert result["link"]["board"]["drive_mode"] == 4  # the board's frame-advanced loop ran
        time.sleep(1.0)  # the robot at rest: the pose the serve reports at its end
        with TruthProbe(truth_path(link)) as probe:
            at_rest = probe.read()
    finally:
        serve.send_signal(signal.SIGTERM)
        out, err = serve.communicate(timeout=60)
    summary = json.loads(out)
    # the coupling: 1 ms steps, every step's end reached within an instruction
    assert summary["coupling_step_s"] == pytest.approx(1e-3)
    assert summary["coupling_steps"] == round(summary["board_time_s"] / 1e-3)
    assert summary["coupling_max_skew_ns"] <= 1_000.0
    assert summary["watchdog_resets"] == 0
    # the simulated robot went forward along x, about the step's distance
    assert 0.3 < summary["truth"]["x_m"] < 0.8, summary["truth"]
    assert abs(summary["truth"]["y_m"]) < 0.02
    # the plant's truth socket read the same plant (the robot at rest since)
    assert summary["truth_socket"] == str(truth_path(link))
    for key in ("x_m", "y_m", "heading_rad"):
        assert at_rest[key] == pytest.approx(summary["truth"][key], abs=1e-6), key
    assert at_rest["time_s"] <= summary["truth"]["time_s"]  # the same tick, or an earlier one
    assert not link.exists() and not truth_path(link).exists()  # the link and its truth go with the serve


def test_serve_firmware_from_python_reports_the_pace_and_stops_cleanly(tmp_path):
    _need_image()
    link = tmp_path / "mbot"
    with serve_firmware(link, "mbot-105", 1) as served:
        assert os.readlink(link).startswith("/dev/pts/")
        start = served.plant.time_s
        served.run(0.5)
        assert served.plant.time_s == pytest.approx(start + 0.5, abs=1e-9)
        assert served.achieved_rate() > 0.0
        summary = served.summary()
    assert summary["firmware"]["robot"] == "mbot-105"
    assert not link.exists()


def test_the_plants_counter_becomes_edges_where_its_linear_run_crosses_each_count():
    """plant-wheel.mjs: over a step the counter runs linearly from where it is
    to the plant's value, and an edge falls where floor(counter) changes:
    forward at q = n, back where q falls below n; at the step's end the count
    is exactly floor(q1)."""
    _need_image()
    script = """
import { PlantWheel } from './lib/plant-wheel.mjs';
const w = new PlantWheel();
const edges = [];
function run(t1, q1) {
  w.setSegment(w.t1, t1, q1);
  let t = w.t0;
  for (let e = w.nextEdge(t, t1); e; e = w.nextEdge(t, t1)) { w.takeEdge(e.dir); edges.push([e.tNs, e.dir]); t = e.tNs; }
}
run(1e6, 5.5);     // forward: edges at q = 1..5
run(2e6, 2.2);     // back: below 5, 4, 3
run(3e6, 2.7);     // no edge
run(4e6, -1.0);    // back through 2, 1, 0 and below -0: to floor(-1.0) = -1
console.log(JSON.stringify({ edges, count: w.trueCount }));
"""
    out = subprocess.run(["node", "--input-type=module", "-e", script], capture_output=True, text=True, timeout=60,
                         cwd=ROOT / "firmware" / "emulator", check=True)
    got = json.loads(out.stdout)
    expected = [(k / 5.5 * 1e6, 1) for k in range(1, 6)]
    expected += [(1e6 + (5.5 - level) / 3.3 * 1e6, -1) for level in (5, 4, 3)]
    expected += [(3e6 + (2.7 - level) / 3.7 * 1e6, -1) for level in (2, 1, 0)]
    assert len(got["edges"]) == len(expected)
    for (t, d), (te, de) in zip(got["edges"], expected):
        assert d == de and t == pytest.approx(te, abs=1e-6)
    assert got["count"] == -1


def test_a_program_on_the_port_reads_nothing_the_one_before_it_left(tmp_path):
    """A first host reads the board for a while and closes; the board publishes
    on until its watchdog (1 s without TIMESYNC), into a port nobody reads.
    The bridge drops that once the host is gone (as botlab serve does at its
    watchdog, and as a real board's host stops reading a closed port), so the
    next program's run sees no stale frames: none lost, none of the old clock."""
    from botlab.mbot.link import Link

    _need_image()
    link = tmp_path / "mbot"
    with serve_firmware(link, "mbot-105", 1) as served:
        with plant_served_meanwhile(served):  # this thread is the first host
            first = Link.open(f"serial:{link}", connect_timeout_s=10.0)
            try:
                while first.board_time_s < 0.3:
                    first.receive(0.05)
            finally:
                first.close()
        gone_s = served.plant.time_s
        served.serve_until(lambda: served.plant.time_s > gone_s + 1.5)
        step = subprocess.Popen([BOTLAB, "step", "--robot", "mbot-105", "--link", f"serial:{link}", "--controller",
                                 "wheel-pid", "--vx", "0.2", "--duration", "1", "--json"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        served.serve_until(lambda: step.poll() is not None, timeout_s=300)
        out, err = step.communicate(timeout=60)
    assert step.returncode == 0, err
    result = json.loads(out)
    assert result["link"]["frames_lost"] == 0, result["link"]


# --- the stock host's view, with the plant in the loop ---------------------------
# The stock bridge's side written out (tests/test_board_host_emulated.py's frame
# rules, checked there against docs/mbot.md): TIMESYNC, then VEL_CMD at 10 Hz,
# on the served port as a raw terminal.  Frames are placed in board time by
# their utime (the last TIMESYNC's plus the board time since it arrived).

def run_stock_loop(link: Path, first_command_after_s: float = 0.0) -> dict:
    """The stock host's run on the image served at `link` with the default
    calibration in its FRAM: TIMESYNC, then VEL_CMD 0.2 m/s at 10 Hz for 1.5 s,
    a TIMESYNC every 0.5 s, then 2 s of reading.  `first_command_after_s` of
    wall time pass between the plant's start and the first TIMESYNC (the test
    waits none; tools/firmware_start_sweep.py varies it).  Its frames and the
    TIMESYNCs' utimes."""
    import termios
    import tty

    from botlab.mbot.board_calibration import self_calibration
    from tests.test_board_host_emulated import (HOST_EPOCH_US, STOCK_TOPICS, TIMESYNC_TOPIC, VEL_CMD_TOPIC,
                                                _stock_frame, _stock_frames)

    # the calibration `botlab serve --firmware` puts in the board's FRAM by default
    with serve_firmware(link, "mbot-105", 1, calibration=self_calibration(load_profile("mbot-105"))) as served:
        fd = os.open(link, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(fd, termios.TCSANOW)
        data, syncs = bytearray(), []
        with plant_served_meanwhile(served):
            try:
                time.sleep(first_command_after_s)
                start = time.monotonic()

                def read_for(seconds: float) -> None:
                    end = time.monotonic() + seconds
                    while time.monotonic() < end:
                        try:
                            data.extend(os.read(fd, 65536))
                        except BlockingIOError:
                            time.sleep(0.002)

                def sync() -> None:
                    utime = HOST_EPOCH_US + round((time.monotonic() - start) * 1e6)
                    syncs.append(utime)
                    os.write(fd, _stock_frame(TIMESYNC_TOPIC, struct.pack("<q", utime)))

                sync()
                for k in range(15):  # VEL_CMD 0.2 m/s at 10 Hz for 1.5 s, a TIMESYNC every 0.5 s
                    if k in (5, 10):
                        sync()
                    os.write(fd, _stock_frame(VEL_CMD_TOPIC, struct.pack("<qfff", syncs[-1], 0.2, 0.0, 0.0)))
                    read_for(0.1)
                read_for(2.0)  # the watchdog's second after the last TIMESYNC, and silence after it
            finally:
                os.close(fd)
    frames, bad, rest = _stock_frames(bytes(data))
    assert bad == 0
    return {"frames": [(t, p) for t, p in frames if t in STOCK_TOPICS], "syncs": syncs}


def vel_window_m_s(run: dict) -> list[float]:
    """MBOT_VEL's vx over 0.7-1.2 s of board time after the robot starts,
    counted in passes (one MBOT_VEL each)."""
    from tests.test_board_host_emulated import PASS_HZ

    vx = [struct.unpack_from("<qfff", p)[1] for t, p in run["frames"] if t == 234]
    start = next(i for i, v in enumerate(vx) if v > 0.0)
    return vx[start + round(0.7 * PASS_HZ):start + round(1.2 * PASS_HZ)]


@pytest.fixture(scope="module")
def stock_loop_run(tmp_path_factory) -> dict:
    _need_image()
    return run_stock_loop(tmp_path_factory.mktemp("stock") / "mbot")


def test_the_stock_host_reads_seven_topics_a_pass_at_220_hz_with_the_plant_in_the_loop(stock_loop_run):
    from tests.test_board_host_emulated import PASS_HZ, STOCK_TOPICS

    frames = stock_loop_run["frames"]
    order = [t for t, _ in frames]
    first = order.index(221)  # passes start with ENCODERS... then the stock order, whole passes
    passes = [order[i:i + 7] for i in range(first, len(order) - 6, 7)]
    assert len(passes) >= 200 and all(sorted(p) == sorted(STOCK_TOPICS) for p in passes)
    assert all(p == passes[0] for p in passes)
    # the board's clock: consecutive ENCODERS step by 1/220 s of board time
    # delta_time (int64 utime, int64 ticks[3], int32 delta_ticks[3], int32 delta_time): the
    # board's µs since its last pass
    deltas = [struct.unpack_from("<i", p, 44)[0] for t, p in frames if t == 221][1:]
    assert all(abs(d - 1e6 / PASS_HZ) <= 3.0 for d in deltas), sorted(set(deltas))


def test_the_watchdog_stops_publishing_a_second_of_board_time_after_the_last_timesync(stock_loop_run):
    from tests.test_board_host_emulated import PASS_HZ

    encoders = [struct.unpack_from("<q", p)[0] for t, p in stock_loop_run["frames"] if t == 221]
    last_sync = stock_loop_run["syncs"][-1]
    since = max(encoders) - last_sync  # board time from that TIMESYNC's arrival to the last pass
    assert 1e6 - 1e6 / PASS_HZ <= since <= 1e6 + 1e6 / PASS_HZ, since


def test_vel_cmd_drives_the_simulated_robot_at_the_commanded_speed(stock_loop_run):
    """MBOT_VEL's vx from 0.7 s to 1.2 s of board time after the robot starts
    (settled: the frame loop's rise is 0.15 s; the commands go on for 1.5 s of
    wall time, at least as much board time), against the 0.2 m/s sent.  Board
    time is counted in passes, one MBOT_VEL each (utime jumps at each TIMESYNC
    by what the board's clock lags the host's).

    The bound is the report's settling band, 2 % of the set-point (settled,
    the speed stays inside it, so its mean does), plus how well N passes'
    counts measure the mean: one count per wheel at each end, 2 · 0.0372 / N
    m/s.  Not tighter: the window is not steady state.  The wheel integrals
    (band 0.05 m/s) wind up during the rise by an amount that depends on the
    pass at which the command lands, and decay with a 7 s time constant
    (core/include/botlab/drive.h), so over 0.7-1.2 s the mean reads 0.1999-0.2038
    m/s from start to start (docs/firmware.md; measured by
    tools/firmware_start_sweep.py)."""
    from tests.test_board_host_emulated import COUNT_PER_PASS_M_S, PASS_HZ

    window = vel_window_m_s(stock_loop_run)
    assert len(window) == round(0.5 * PASS_HZ)
    mean = sum(window) / len(window)
    assert abs(mean - 0.2) <= SETTLING_BAND * 0.2 + 2 * COUNT_PER_PASS_M_S / len(window), mean


def test_the_measured_pass_and_stack_agree_with_the_boards_own_figures(tmp_path):
    """measure.mjs counts each botlab_shim_pass call in cycles; the image times
    its whole pass itself (max_pass_us in its status: the C pass and the Rust
    around it), so the worst C pass is within it.  One call a pass, at 220 Hz
    of board time.  The stack's high-water mark is a painted RAM's, below the
    256 KB of SRAM and above what the loop's own buffers take (5 KB)."""
    from botlab.mbot.link import Link

    _need_image()
    link = tmp_path / "mbot"
    with serve_firmware(link, "mbot-105", 1, measure=True, rate=math.inf) as served:
        with plant_served_meanwhile(served):
            host = Link.open(f"serial:{link}", connect_timeout_s=10.0)
            try:
                while host.board_time_s < 1.0 or host.board_status is None:
                    host.receive(0.05)
                status = dict(host.board_status)
            finally:
                host.close()
        board_s = served.plant.time_s
    measured = served.measurements["measurements"]
    passes = measured["pass"]
    # the grid starts after the boot's own work (clocks, the FRAM read, USB: under 20 ms)
    assert (board_s - 0.02) * 220 <= passes["passes"] <= board_s * 220, (passes, board_s)
    assert passes["worst_cycles"] / 125 <= status["max_pass_us"] + 1
    assert 0 < passes["mean_cycles"] <= passes["worst_cycles"]
    assert 5_000 < measured["stack_high_water_bytes"] < 256 * 1024


def test_board_time_never_runs_ahead_of_the_rate_asked_and_a_rate_not_kept_is_said(tmp_path, capsys):
    """--rate X: the board never ahead of X times the wall clock (a slower
    machine only runs it slower, so the bound holds anywhere); a rate no
    machine here emulates (100x: the emulator runs about 1.5x) is said on
    stderr, with what it sustains, once RATE_NOTE_AFTER_S have passed."""
    from botlab.mbot import serve_firmware as module

    _need_image()
    with serve_firmware(tmp_path / "slow", "mbot-105", 1, rate=0.5) as served:
        served.serve_until(lambda: False, timeout_s=1.5)
        # the pace counts from node's start (a board behind it, as while node
        # loads, catches up), which is after this process's spawn time
        board_s, wall_s = served.plant.time_s, time.monotonic() - served._wall_start
    # one coupling step and node's 1 ms sleep granularity past the pace, at most
    assert board_s <= 0.5 * wall_s + 0.002, (board_s, wall_s)
    with serve_firmware(tmp_path / "fast", "mbot-105", 1, rate=100.0) as served:
        served.serve_until(lambda: False, timeout_s=module.RATE_NOTE_AFTER_S + 1.0)
        rate = served.achieved_rate()
    assert rate < 95.0
    err = capsys.readouterr().err
    assert re.search(r"botlab serve: note: --rate 100 is more than this machine emulates: board time runs at "
                     r"\d+\.\d\dx the wall clock", err), err
