"""botlab on a host, driving `botlab serve` over the board's serial link, against
the same experiment on the simulator directly (docs/mbot.md).

The served board runs its main loop at 220 Hz; the host runs botlab's core at
the profile's 50 Hz from the board's ENCODERS, so its samples fall between the
board's passes (every 4 or 5 of them) and its duties reach the motors one
pass (4.5 ms) later than in the direct run, where the core and the plant share
one clock.  Tolerances below are set by that, with the margin stated at each.
`--rate 5` runs the board's clock five times faster than the wall clock.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

RATE = "5"


def _botlab(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "botlab.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def served_port(tmp_path_factory):
    """A served mbot-105 on a pseudo-terminal at tmp/mbot_lcm for the module."""
    port = tmp_path_factory.mktemp("link") / "mbot_lcm"
    board = subprocess.Popen([sys.executable, "-m", "botlab.cli", "serve", "--robot", "mbot-105", "--serial-link",
                              str(port), "--rate", RATE, "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = board.stderr.readline()
    assert line.strip() == f"serving mbot-105 on {port}", line
    yield str(port)
    board.send_signal(signal.SIGTERM)
    out, err = board.communicate(timeout=30)
    assert board.returncode == 143, err
    assert not os.path.lexists(port)  # the link's name is removed on exit
    summary = json.loads(out)
    assert summary["commands_refused"] == {}


def _json(result: subprocess.CompletedProcess) -> dict:
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_calibrate_over_the_link_finds_the_lines_the_simulator_finds(served_port, tmp_path):
    """Measured: slopes within 0.05 %, intercepts within 0.0003 duty of the
    direct run: the sweep's 0.5 s plateaus average over the link's sampling.
    Bounds: 1 % and 0.003 (about 10x)."""
    link = _json(_botlab("calibrate", "--link", f"serial:{served_port}", "--out", str(tmp_path / "l.toml"),
                         "--json"))
    sim = _json(_botlab("calibrate", "--out", str(tmp_path / "s.toml"), "--json"))
    for side in ("left", "right"):
        for direction in ("forward", "reverse"):
            a, b = link[side][direction], sim[side][direction]
            assert a["slope"] == pytest.approx(b["slope"], rel=0.01), (side, direction)
            assert abs(a["intercept"] - b["intercept"]) < 0.003, (side, direction)
            assert a["r2"] > 0.999


def test_a_frame_advanced_step_over_the_link_agrees_with_the_direct_run(served_port):
    """Measured (rates 1 to 10): rise 0.058-0.061 s against 0.062 s, steady
    state within 0.5 mm/s of it, overshoot 4-9 % against 2.5 % and IAE
    0.023-0.027 against 0.017: the pass of delay adds phase lag.  Bounds:
    rise within 25 %, steady state within 3 mm/s, overshoot within 8 points,
    IAE within 1.8x."""
    args = ("step", "--controller", "frame-advanced", "--vx", "0.3", "--json")
    link = _json(_botlab(*args, "--link", f"serial:{served_port}"))
    sim = _json(_botlab(*args))
    assert "truth" not in link  # no truth on a link: truth-based metrics are left out
    assert link["rise_time_s"] == pytest.approx(sim["rise_time_s"], rel=0.25)
    assert abs(link["steady_state_error"] - sim["steady_state_error"]) < 0.003
    assert abs(link["overshoot_pct"] - sim["overshoot_pct"]) < 8.0
    assert sim["iae"] / 1.8 < link["iae"] < sim["iae"] * 1.8


def test_a_square_over_the_link_takes_the_time_and_ends_where_the_direct_run_does(served_port):
    """Measured: 33.35 s against 33.28 s, odometry end error 13.7 mm against
    13.5 mm.  Bounds: time within 1 %, end error within 5 mm."""
    link = _json(_botlab("square", "--link", f"serial:{served_port}", "--json"))
    sim = _json(_botlab("square", "--json"))
    assert link["time_s"] == pytest.approx(sim["time_s"], rel=0.01)
    assert abs(link["odometry_end_position_error_m"] - sim["odometry_end_position_error_m"]) < 0.005
    assert link["true_end_position_error_m"] is None and sim["true_end_position_error_m"] is not None


def test_the_odometry_check_over_the_link_reports_odometry_without_a_truth(served_port):
    link = _json(_botlab("odometry-check", "--link", f"serial:{served_port}", "--json"))
    sim = _json(_botlab("odometry-check", "--json"))
    for a, b in zip(link["trials"], sim["trials"]):
        assert a["truth"] is None and a["error_pct"] is None
        assert a["odometry"] == pytest.approx(b["odometry"], rel=0.02)


def test_board_control_drives_the_served_board_with_its_own_controller(served_port):
    """--board-control: VEL_CMD to the board, whose frame-advanced loop
    reaches the set-point: steady state within 3 % of 0.3 m/s."""
    link = _json(_botlab("step", "--controller", "frame-advanced", "--vx", "0.3", "--json", "--board-control",
                         "--link", f"serial:{served_port}"))
    assert abs(link["steady_state_error"]) < 0.03 * 0.3


def test_no_board_on_the_port_fails_naming_it_within_three_seconds(tmp_path):
    master, slave = os.openpty()
    port = tmp_path / "silent"
    port.symlink_to(os.ttyname(slave))
    try:
        start = time.monotonic()
        result = _botlab("step", "--controller", "wheel-pid", "--vx", "0.2", "--link", f"serial:{port}")
        elapsed = time.monotonic() - start
    finally:
        os.close(master)
        os.close(slave)
    assert result.returncode == 2
    assert f"no MBot board answering on serial:{port}" in result.stderr
    assert elapsed < 3.0 + 2.0  # the 3 s wait plus the interpreter's start


def test_the_lcm_link_drives_a_board_served_on_the_same_bus():
    """In one process on memq://: the host's Link pumps the served board one
    pass at a time (a board in another process would run on its own)."""
    import lcm

    from botlab.core.drive import DriveCommand
    from botlab.mbot import serve
    from botlab.mbot.link import Link, LinkRobot
    from botlab.mbot.transport import BOARD_CHANNELS, LcmTransport
    from botlab.robot.config import firmware_config
    from botlab.robot.profile import load_profile

    lc = lcm.LCM("memq://")
    served = serve(lc, robot="mbot-105", seed=1)
    host = Link(LcmTransport(lc, BOARD_CHANNELS, name="lcm:memq://"), send_timesync=True,
                pump=lambda: served.advance(1.0 / 220.0))
    host.encoder_timeout_s = 5.0  # the pump, not a clock, paces this board
    host.wait_for_board(3.0, "no board")
    profile = load_profile("mbot-105")
    robot = LinkRobot(host, profile, firmware_config(profile))
    robot.command(DriveCommand.body("frame-advanced", 0.3, 0.0))
    log = robot.advance(2.0)
    host.close()
    truth = served.board.truth
    served.close()
    assert len(log) == 100
    assert log.measured_v_m_s[-10:].mean() == pytest.approx(0.3, rel=0.03)
    # the board drove forward as far as the host's odometry says, within 2 %
    assert truth["x_m"] == pytest.approx(log.odo_x_m[-1], rel=0.02)


def test_umbmark_over_the_link_takes_the_tape_measured_ends(served_port, tmp_path):
    """No truth on a link: the end positions come from --measured (here a
    made-up tape reading of one run per direction) and the analysis uses
    them; without them and without a terminal to ask on, it is refused
    before the robot moves."""
    calibration = tmp_path / "calibration.toml"
    _json(_botlab("calibrate", "--out", str(calibration), "--json"))
    measured = tmp_path / "ends.csv"
    measured.write_text("direction,run,x_m,y_m\ncw,1,0.004,0.010\nccw,1,0.003,-0.008\n")
    out = tmp_path / "umbmark.toml"
    result = _json(_botlab("umbmark", "--link", f"serial:{served_port}", "--calibration", str(calibration),
                           "--out", str(out), "--side", "1", "--runs", "1", "--measured", str(measured),
                           "--measured-distance", "1.0", "--json"))
    assert result["source"] == "measured" and result["emax_syst_after_m"] is None
    # the centroids are the tape's ends less the odometry's, and the odometry of
    # a 1 m square ends within 2 cm of its start (13.7 mm in the square test)
    assert result["centroid_cw_before_m"] == pytest.approx([0.004, 0.010], abs=0.02)
    assert result["centroid_ccw_before_m"] == pytest.approx([0.003, -0.008], abs=0.02)
    assert out.is_file()
    refused = _botlab("umbmark", "--link", f"serial:{served_port}", "--calibration", str(calibration),
                      "--out", str(tmp_path / "x.toml"), "--side", "1", "--runs", "1")
    assert refused.returncode == 2
    assert "needs the tape-measured end positions" in refused.stderr
    assert "connecting" not in refused.stderr  # refused before the link opened


def test_the_maze_path_follower_drives_the_served_robot_to_the_goal(served_port):
    """The follower steers by the host's odometry; the served board has no
    walls (a real robot has its own), so only the robot's own metrics exist."""
    result = _botlab("maze", "--link", f"serial:{served_port}", "--json")
    data = json.loads(result.stdout)
    assert data["completed"] is True and result.returncode == 0
    assert data["collisions"] is None and data["final_position_error_m"] is None
    assert 50.0 < data["time_s"] < 100.0  # about 71 s at the slow limits
