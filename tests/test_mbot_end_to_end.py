"""botlab on a host, driving a served board over the board's serial link, against
the same experiment on the simulator directly (docs/mbot.md).

The served board runs its main loop at 220 Hz; the host runs botlab's core at
the profile's 50 Hz from the board's ENCODERS, so its samples fall between the
board's passes (every 4 or 5 of them) and its duties reach the motors one
pass (4.5 ms) later than in the direct run, where the core and the plant share
one clock.  Tolerances below are set by that, with the margin stated at each.

The experiments run host and board in lockstep in this process, over a real
pseudo-terminal with the serial framing (tests/lockstep.py): the board runs one
pass per read of the host, so nothing depends on the machine's load, and each
run is the same (the figures measured below were the same with the machine
loaded).  Paced by the wall clock (`botlab serve --rate 5` and a host in
another process), a host not scheduled for some 20 ms lost 0.1 s of the
board's clock, and the run was failed, rightly.  The CLI's own path keeps
subprocess tests (a step over a served pseudo-terminal at --rate 1, a port
with no board, UMBmark's refusal), none judging the timing of a run.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest
from lockstep import PASS_S, lockstep_link, memq_lockstep

from botlab.mbot.link import link_robot_factory
from botlab.robot.profile import load_profile
from botlab.sim.robot import sim_robot_factory


def _botlab(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    # no terminal to ask on: a command that would prompt is refused instead
    return subprocess.run([sys.executable, "-m", "botlab.cli", *args], capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=timeout)


@contextlib.contextmanager
def _serving(port, rate: str):
    """`botlab serve` of mbot-105 on a pseudo-terminal at port, at --rate rate."""
    board = subprocess.Popen([sys.executable, "-m", "botlab.cli", "serve", "--robot", "mbot-105", "--serial-link",
                              str(port), "--rate", rate, "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = board.stderr.readline()
    try:
        assert line.strip() == f"serving mbot-105 on {port}", line
        yield str(port)
    except BaseException:  # a failed test: the serve this test started goes too
        board.kill()
        board.communicate()
        raise
    board.send_signal(signal.SIGTERM)
    out, err = board.communicate(timeout=30)
    assert board.returncode == 143, err
    assert not os.path.lexists(port)  # the link's name is removed on exit
    summary = json.loads(out)
    assert summary["commands_refused"] == {}


def _json(result: subprocess.CompletedProcess) -> dict:
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


MBOT_105 = load_profile("mbot-105")


def test_calibrate_over_the_link_finds_the_lines_the_simulator_finds(tmp_path):
    """`botlab calibrate --link serial:P` (run_calibration on the link's
    robots, its --json's calibration_metrics) against `botlab calibrate`.
    Measured (lockstep): slopes within 0.08 %, intercepts within 0.0004 duty
    of the direct run: the sweep's 0.5 s plateaus average over the link's
    sampling.  Bounds: 1 % and 0.003 (about 10x)."""
    from botlab.experiments.calibrate.run import run_calibration
    from botlab.experiments.calibrate.section import calibration_metrics

    with lockstep_link(tmp_path / "mbot_lcm") as (_, host):
        link = calibration_metrics(run_calibration(link_robot_factory(host, MBOT_105), MBOT_105, seed=1))
    sim = calibration_metrics(run_calibration(sim_robot_factory(MBOT_105), MBOT_105, seed=1))
    for side in ("left", "right"):
        for direction in ("forward", "reverse"):
            a, b = link[side][direction], sim[side][direction]
            assert a["slope"] == pytest.approx(b["slope"], rel=0.01), (side, direction)
            assert abs(a["intercept"] - b["intercept"]) < 0.003, (side, direction)
            assert a["r2"] > 0.999


def test_a_frame_advanced_step_over_the_link_runs_and_leaves_the_robot_stopped(tmp_path):
    """The CLI's path over a served pseudo-terminal (`botlab serve` and
    `botlab step --link serial:P`, two processes): the host connects, the
    step exits 0 with the direct run's JSON keys (no truth on a link, the
    link's own object added), and the board reports zero duties after it.
    No figure of the step's response is judged here: the board runs on the
    wall clock, so the host's scheduling delay is inside the control loop
    (under load, average 5 and more, the overshoot took 10.5-36 %); the
    agreement is measured in lockstep, below.  The board serves at --rate 1,
    so the host survives a stall of about 0.36 s, some 10x the loaded
    machine's: the port holds 16.5 KB, 0.26 s of the board's 292 bytes a pass
    (measured), before frames are dropped, and a run fails for 0.1 s of them
    lost in a row; the board's watchdog allows 1 s without TIMESYNC (at
    --rate 5 all these are five times shorter: a loaded run exited 2)."""
    args = ("step", "--controller", "frame-advanced", "--vx", "0.3", "--json")
    with _serving(tmp_path / "mbot_lcm", "1") as served_port:
        link = _json(_botlab(*args, "--link", f"serial:{served_port}"))
        duties = _board_duties(served_port)
    sim = _json(_botlab(*args))
    assert "truth" not in link and "truth" in sim  # no truth on a link: truth-based metrics are left out
    assert set(link) - {"link"} == set(sim) - {"truth"}
    assert link["link"]["name"] == f"serial:{served_port}"
    assert all(math.isfinite(link[key]) for key in ("rise_time_s", "overshoot_pct", "steady_state_error", "iae"))
    assert duties == [0.0, 0.0]


def _board_duties(port: str) -> list[float]:
    """The duties the served board reports driving, read as a host reads them
    (its TIMESYNC wakes a board whose watchdog has stopped it; nothing else is sent)."""
    from botlab.mbot.transport import open_serial

    transport = open_serial(port)
    try:
        transport.send("MBOT_TIMESYNC", {"utime": 0})
        deadline = time.monotonic() + 10.0  # a fail-safe: the board publishes every pass
        while time.monotonic() < deadline:
            for channel, fields in transport.receive(0.1):
                if channel == "MBOT_MOTOR_PWM":
                    return [round(fields["pwm"][0], 9), round(fields["pwm"][1], 9)]
        raise AssertionError(f"no MBOT_MOTOR_PWM from the board on {port}")
    finally:
        transport.close()


# What the link adds to the direct run, in board time (docs/mbot.md, "botlab
# on a host"): the host's duties reach the motors at the board's next pass, one
# pass later than in the direct run, and its 50 Hz tick is stamped on the
# 220 Hz ENCODERS grid (windows of 4 or 5 passes), so its sample can be up to one
# pass older: at most two passes of delay.
LINK_DELAY_S = 2 * PASS_S


def _second_order_overshoot_bound(overshoot_pct: float, rise_s: float, delay_s: float) -> float:
    """The overshoot (%) of the second-order loop that has the direct run's
    overshoot and rise time, once a pure delay takes delay_s * w_c of its phase
    margin (w_c its crossover).  Standard relations: zeta from the overshoot,
    w_n from the 10-90 % rise time (1 - 0.4167 z + 2.917 z^2) / w_n, the open
    loop w_n^2 / s(s + 2 z w_n)'s crossover and phase margin."""
    log_os = math.log(overshoot_pct / 100.0)
    zeta = -log_os / math.sqrt(math.pi ** 2 + log_os ** 2)
    w_n = (1 - 0.4167 * zeta + 2.917 * zeta ** 2) / rise_s
    crossover = lambda z: math.sqrt(math.sqrt(1 + 4 * z ** 4) - 2 * z ** 2)  # w_c / w_n
    margin = lambda z: math.atan(2 * z / crossover(z))
    target = margin(zeta) - w_n * crossover(zeta) * delay_s
    low, high = 1e-6, zeta  # the margin grows with zeta: bisect for the delayed loop's
    for _ in range(60):
        mid = (low + high) / 2
        low, high = (mid, high) if margin(mid) < target else (low, mid)
    return 100.0 * math.exp(-math.pi * low / math.sqrt(1 - low ** 2))


def test_a_frame_advanced_step_over_the_link_agrees_with_the_direct_run():
    """Host and board in lockstep in one process on memq://: the board runs one
    pass (4.5 ms of its clock) for each read of the host (the link's pump), so
    the link adds its own latency in board time and nothing of the machine's
    load.  Measured (seed 1): overshoot 7.88 % against 2.48 %, rise 0.0603 s
    against 0.0621 s, steady state within 0.2 mm/s, IAE 0.0194 against 0.0169.

    Bounds, from what the link adds (LINK_DELAY_S, two passes, 9.1 ms):
    overshoot at most that of the direct run's equivalent second-order loop
    with the delay's phase lag (12.3 %: margin 68 -> 56 degrees; one pass
    gives 7.0 %, near the 7.88 % measured); IAE at most the direct run's plus
    the delayed step's own area (vx * delay) plus the larger overshoot's
    lobes (2 * peak / w_d each, shrinking by the overshoot); rise time within
    two passes of the direct run's either way (the delay does not shift the
    10-90 % interval; a lower damping shortens it, the ENCODERS grid moves
    each crossing by up to a pass); steady state within 3 mm/s (the integral
    holds the mean whatever the delay; a count in a 20 ms window is 8.5 mm/s,
    a 2 s tail averages it down)."""

    from botlab.experiments.step.run import run_step
    from botlab.mbot.link import link_robot_factory
    from botlab.robot.profile import load_profile
    from botlab.sim.robot import sim_robot_factory

    profile, vx_m_s = load_profile("mbot-105"), 0.3
    step = dict(vx_m_s=vx_m_s, wz_rad_s=0.0, duration_s=2.0, seed=1, terrain="mat", calibration=None)
    with memq_lockstep("mbot-105", seed=1) as (_, host):  # the pump paces the board
        link = run_step(link_robot_factory(host, profile), profile, "frame-advanced", **step).metrics
    sim = run_step(sim_robot_factory(profile), profile, "frame-advanced", **step).metrics
    bound_pct = _second_order_overshoot_bound(sim.overshoot_pct, sim.rise_time_s, LINK_DELAY_S)
    assert sim.overshoot_pct <= link.overshoot_pct <= bound_pct
    zeta = -math.log(bound_pct / 100) / math.sqrt(math.pi ** 2 + math.log(bound_pct / 100) ** 2)
    w_d = (1 - 0.4167 * zeta + 2.917 * zeta ** 2) / sim.rise_time_s * math.sqrt(1 - zeta ** 2)
    lobes_m = 2 * bound_pct / 100 * vx_m_s / w_d / (1 - bound_pct / 100)
    assert sim.iae < link.iae <= sim.iae + vx_m_s * LINK_DELAY_S + lobes_m
    assert abs(link.rise_time_s - sim.rise_time_s) <= 2 * PASS_S
    assert abs(link.steady_state_error - sim.steady_state_error) < 0.003


def test_a_square_over_the_link_takes_the_time_and_ends_where_the_direct_run_does():
    """Host and board in lockstep on memq:// (as the step above): over a
    pseudo-terminal at --rate 5 a host the loaded machine did not schedule for
    20 ms lost 0.1 s of the board's clock and the run was failed, rightly.
    Measured (lockstep is deterministic): 33.46 s against 33.28 s, the
    odometry's end error 8.3 mm against 12.5 mm.  Bounds: time within 1 %
    (0.5 % measured), end error within 5 mm of the direct run's (4.2 mm
    measured: the link's two passes of delay move each of the eight stops of
    the legs and turns by up to 0.25 m/s * 9.1 ms = 2.3 mm, and they partly
    cancel round the square)."""

    from botlab.experiments.square.run import run_square
    from botlab.mbot.link import link_robot_factory
    from botlab.robot.profile import load_profile
    from botlab.sim.robot import sim_robot_factory

    profile = load_profile("mbot-105")
    with memq_lockstep("mbot-105", seed=1) as (_, host):  # the pump paces the board
        link = run_square(link_robot_factory(host, profile), profile).as_dict()
    sim = run_square(sim_robot_factory(profile), profile).as_dict()
    assert link["time_s"] == pytest.approx(sim["time_s"], rel=0.01)
    assert abs(link["odometry_end_position_error_m"] - sim["odometry_end_position_error_m"]) < 0.005
    assert link["true_end_position_error_m"] is None and sim["true_end_position_error_m"] is not None


def test_the_odometry_check_over_the_link_reports_odometry_without_a_truth(tmp_path):
    """`botlab odometry-check --link serial:P` (no terminal: nothing asked)
    against the direct run: no truth on a link, and the odometry of each
    trial within 2 % of the direct run's (measured in lockstep: within
    0.05 %; paced at --rate 5 the host's scheduling was in the loop)."""
    from botlab.experiments.odometry_check.run import run_odometry_check

    with lockstep_link(tmp_path / "mbot_lcm") as (_, host):
        link = run_odometry_check(link_robot_factory(host, MBOT_105), MBOT_105, seed=1)
    sim = run_odometry_check(sim_robot_factory(MBOT_105), MBOT_105, seed=1)
    assert len(link) == len(sim) == 5
    for a, b in zip(link, sim):
        assert a.truth is None and a.error_pct is None
        assert a.odometry == pytest.approx(b.odometry, rel=0.02), a.kind


def test_board_control_drives_the_served_board_with_its_own_controller(tmp_path):
    """--board-control: VEL_CMD to the board, whose frame-advanced loop
    reaches the set-point: steady state within 3 % of 0.3 m/s (measured in
    lockstep: 0.05 mm/s off; 0.4 mm/s with the board uncalibrated).  The board
    carries the calibration `botlab serve` gives it by default (its own, made
    at start)."""
    import argparse

    from botlab.cli.commands.serve import board_calibration
    from botlab.experiments.step.run import run_step

    calibration, _ = board_calibration(argparse.Namespace(uncalibrated=False, calibration=None, seed=1), MBOT_105)
    with lockstep_link(tmp_path / "mbot_lcm", calibration=calibration) as (_, host):
        link = run_step(link_robot_factory(host, MBOT_105, board_control=True), MBOT_105, "frame-advanced",
                        vx_m_s=0.3, wz_rad_s=0.0, duration_s=2.0, seed=1, terrain="mat", calibration=None).metrics
    assert abs(link.steady_state_error) < 0.03 * 0.3


def test_no_board_on_the_port_fails_naming_it_within_three_seconds(tmp_path):
    """A port no board answers on: the host gives up after CONNECT_TIMEOUT_S
    (3 s, timed by the host from its `connecting` line, so the interpreter's
    start is not in it), exit 2, naming the port.  At least the 3 s (the
    wait is the rule's, not cut short); at most 3 s plus 2 s for the exit
    (its clean-up takes some 0.1 s unloaded: a margin of 20x for a loaded
    machine)."""
    master, slave = os.openpty()
    port = tmp_path / "silent"
    port.symlink_to(os.ttyname(slave))
    try:
        host = subprocess.Popen([sys.executable, "-m", "botlab.cli", "step", "--controller", "wheel-pid", "--vx",
                                 "0.2", "--link", f"serial:{port}"], stdin=subprocess.DEVNULL,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        first = host.stderr.readline()
        connecting = time.monotonic()
        _, err = host.communicate(timeout=60)
        elapsed = time.monotonic() - connecting
    finally:
        os.close(master)
        os.close(slave)
    assert first.strip() == f"botlab: connecting to serial:{port} ...", first + err
    assert host.returncode == 2
    assert f"no MBot board answering on serial:{port}" in err
    assert 3.0 <= elapsed < 3.0 + 2.0


def test_the_lcm_link_drives_a_board_served_on_the_same_bus():
    """In one process on memq://: the host's Link pumps the served board one
    pass at a time (a board in another process would run on its own)."""

    from botlab.core.drive import DriveCommand
    from botlab.mbot.link import LinkRobot
    from botlab.robot.config import firmware_config
    from botlab.robot.profile import load_profile

    with memq_lockstep("mbot-105", seed=1) as (served, host):  # the pump, not a clock, paces this board
        profile = load_profile("mbot-105")
        robot = LinkRobot(host, profile, firmware_config(profile))
        robot.command(DriveCommand.body("frame-advanced", 0.3, 0.0))
        log = robot.advance(2.0)
        host.close()
        truth = served.board.truth
    assert len(log) == 100
    assert log.measured_v_m_s[-10:].mean() == pytest.approx(0.3, rel=0.03)
    # the board drove forward as far as the host's odometry says, within 2 %
    assert truth["x_m"] == pytest.approx(log.odo_x_m[-1], rel=0.02)


def test_umbmark_over_the_link_takes_the_tape_measured_ends(tmp_path):
    """No truth on a link: the end positions come from --measured (here a
    made-up tape reading of one run per direction) and the analysis uses
    them (run_umbmark on the link's robots, as `botlab umbmark --link
    serial:P --measured F --measured-distance 1`); without them and without a
    terminal to ask on, `botlab umbmark` is refused before the robot moves."""
    from botlab.calibration.store import load_calibration, write_calibration
    from botlab.experiments.calibrate.run import run_calibration
    from botlab.experiments.umbmark.analysis import read_measured_positions
    from botlab.experiments.umbmark.run import has_odometry_factors, run_umbmark

    calibration_path = tmp_path / "calibration.toml"
    calibration = run_calibration(sim_robot_factory(MBOT_105), MBOT_105, seed=1).calibration
    write_calibration(calibration_path, calibration)  # `botlab calibrate --out`
    measured = tmp_path / "ends.csv"
    measured.write_text("direction,run,x_m,y_m\ncw,1,0.004,0.010\nccw,1,0.003,-0.008\n")
    out = tmp_path / "umbmark.toml"
    with lockstep_link(tmp_path / "mbot_lcm") as (_, host):
        run = run_umbmark(link_robot_factory(host, MBOT_105), MBOT_105, calibration, side_m=1.0, runs=1, seed=1,
                          measured=read_measured_positions(measured, runs=1), measured_distance_m=1.0,
                          measured_source=f"measured: {measured}")
        write_calibration(out, run.calibration)
        refused = _botlab("umbmark", "--link", f"serial:{tmp_path / 'mbot_lcm'}", "--calibration",
                          str(calibration_path), "--out", str(tmp_path / "x.toml"), "--side", "1", "--runs", "1")
    result = run.as_dict()
    assert result["source"] == "measured" and result["emax_syst_after_m"] is None
    # the centroids are the tape's ends less the odometry's, and the odometry of
    # a 1 m square ends within 2 cm of its start (13.7 mm in the square test,
    # each coordinate within 3.1 mm here)
    assert result["centroid_cw_before_m"] == pytest.approx([0.004, 0.010], abs=0.02)
    assert result["centroid_ccw_before_m"] == pytest.approx([0.003, -0.008], abs=0.02)
    assert has_odometry_factors(load_calibration(out))  # the corrections written, as the CLI writes them
    assert refused.returncode == 2
    assert "needs the tape-measured end positions" in refused.stderr
    assert "connecting" not in refused.stderr  # refused before the link opened


def test_the_maze_path_follower_drives_the_served_robot_to_the_goal(tmp_path):
    """The follower steers by the host's odometry (run_maze on the link's
    robot, as `botlab maze --link serial:P`); the served board has no walls
    (a real robot has its own), so only the robot's own metrics exist."""
    from botlab.experiments.maze.options import DEFAULT_TIMEOUT_S
    from botlab.experiments.maze.run import run_maze
    from botlab.experiments.maze.world import load_maze

    with lockstep_link(tmp_path / "mbot_lcm") as (_, host):
        result = run_maze(link_robot_factory(host, MBOT_105), MBOT_105, load_maze("botlab"), "pursuit", "slow",
                          seed=1, timeout_s=DEFAULT_TIMEOUT_S)
    data = result.as_dict()
    assert data["completed"] is True
    assert data["collisions"] is None and data["final_position_error_m"] is None
    assert 50.0 < data["time_s"] < 100.0  # about 71 s at the slow limits (71.1 s measured)


def test_the_lockstep_link_waits_for_the_bytes_a_pty_hands_over_late(tmp_path):
    """A pseudo-terminal hands bytes over asynchronously: with the machine
    loaded, 0.75 % of the reads right after a write found the bytes not all
    there (measured: 375 of 50,000).  In lockstep the board handles every
    byte the host wrote before its pass, and the host reads every byte of
    the pass, however late they come (here 0.2 s): else the pass runs without
    the host's frames, and the host steps without the board's, by as much as
    the machine's load delays them."""
    import threading
    from types import SimpleNamespace

    from lockstep import WholePasses, pump_one_pass

    from botlab.mbot import frame
    from botlab.mbot.serve import serve_serial
    from botlab.mbot.transport import open_serial

    served = serve_serial(tmp_path / "mbot_lcm", "mbot-105", 1)
    port = open_serial(str(tmp_path / "mbot_lcm"))
    try:
        sync = frame.encode("MBOT_TIMESYNC", {"utime": 1_000_000})
        late = threading.Timer(0.2, os.write, (port.fd, sync))  # the host's TIMESYNC, delivered late
        late.start()
        pump_one_pass(served, SimpleNamespace(bytes_written=len(sync)))
        late.join()
        assert served.board.received["MBOT_TIMESYNC"] == 1
        assert served.board.published["MBOT_ENCODERS"] >= 1  # the pass saw it: the board is up
        extra = frame.encode("MBOT_TIMESYNC", {"utime": 2_000_000})  # any frame: the board's end writes it late
        board_end = SimpleNamespace(bytes_written=served.transport.bytes_written + len(extra))
        late = threading.Timer(0.2, os.write, (served.transport.fd, extra))
        late.start()
        messages = WholePasses(port, board_end).receive(0.0)
        late.join()
        channels = [channel for channel, _ in messages]
        assert channels[-1] == "MBOT_TIMESYNC"  # the late frame, and every one the board published before it
        assert len(channels) == 1 + served.board.published.total()
    finally:
        port.close()
        served.close()
