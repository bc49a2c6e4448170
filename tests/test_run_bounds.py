"""Runs that cannot be held or finished are refused, never cut short.

Defect 3: `sim --duration 1e9` grew past 4 GB, `demo --duration 1e9` ended in
a numpy traceback, `calibrate --step-time 1e6` ran until killed.  Defect 4:
every drive leg stopped at 60 s, so `square --side 20` printed a finished
square of shorter legs and `umbmark --side 15` wrote a wrong E_d.
"""

import json
import math
import re
from pathlib import Path

import pytest

from botlab.cli import main
from botlab.core.drive import DriveCommand
from botlab.robot.plan import run_plan_per_tick
from botlab.experiments.maneuvers import drive_distance, leg_time_limit_s, turn_angle
from botlab.experiments.maze.world import parse_maze
from botlab.robot.config import firmware_config
from botlab.robot.profile import load_profile
from botlab.robot.protocol import MAX_LOG_BYTES, ROW_BYTES, check_run_fits, longest_run_s
from botlab.sim import Simulator
from botlab.sim.log import LOG_COLUMNS
from botlab.sim.robot import SimRobot


def test_the_longest_run_fills_the_bound_and_no_more():
    # 1 GiB of 64-column float64 rows at 50 Hz: 2^30 / 512 = 2,097,152 rows = 41,943 s less two rows
    assert MAX_LOG_BYTES == 2**30 and ROW_BYTES == 512
    assert longest_run_s(50.0) == pytest.approx((2**21 - 2) / 50.0)
    check_run_fits(longest_run_s(50.0), 50.0, "a run")
    with pytest.raises(ValueError, match=r"a run: .* over the 1 GiB a run may hold in memory; the longest run is "
                                         r"41943 s \(11\.7 h\)"):
        check_run_fits(longest_run_s(50.0) * 1.001, 50.0, "a run")
    for bad in (math.nan, math.inf, -1.0):
        with pytest.raises(ValueError, match="finite number of seconds"):
            check_run_fits(bad, 50.0, "a run")


@pytest.mark.parametrize("argv", [
    ["sim", "--duration", "1e9", "--json"],
    ["demo", "--duration", "1e9"],
    ["calibrate", "--step-time", "1e6", "--out", "never-written.toml"],
    ["square", "--side", "1e6"],
    ["maze", "--timeout", "1e9"],
    ["umbmark", "--side", "1e9", "--out", "never-written.toml"],
    ["step", "--controller", "frame-advanced", "--vx", "0.5", "--duration", "1e9"],
])
def test_a_run_too_long_to_hold_is_refused_before_it_starts(argv, capsys, tmp_path, monkeypatch):
    # since issue 18 (defect 19) the flag's own bound (botlab.cli.bounds) refuses these first
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert re.search(r"error: --[a-z-]+ 1e\+0[69]: must be at most", err) and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [
    ["sim", "--duration", "3600", "--json"],
    ["calibrate", "--step-time", "10", "--duty-step", "0.01", "--out", "never-written.toml"],
])
def test_a_run_within_its_flags_bounds_but_too_long_to_hold_is_refused(argv, capsys, tmp_path, monkeypatch):
    # at the plausible maximum control rate, 1000 Hz, a log holds 2,097 s: the memory bound still refuses
    monkeypatch.chdir(tmp_path)
    text = Path(load_profile("mbot-105").path).read_text().replace("control_rate_hz = 50.0", "control_rate_hz = 1000.0")
    (tmp_path / "fast.toml").write_text(text)
    assert main([*argv, "--robot", str(tmp_path / "fast.toml")]) == 2
    err = capsys.readouterr().err
    assert "GiB, over the 1 GiB a run may hold in memory" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fast.toml"]


def test_the_simulator_refuses_an_advance_it_cannot_log():
    sim = Simulator(load_profile("mbot-105"))
    row_bytes = 8 * len(LOG_COLUMNS)  # the simulator's own row: 52 columns
    longest = longest_run_s(50.0, row_bytes)
    with pytest.raises(ValueError, match="the simulated run"):
        sim.advance(longest * 1.01)
    assert sim.time_s == 0.0  # nothing ran


@pytest.fixture(scope="module")
def mbot105():
    return load_profile("mbot-105")


def _robot(profile, maze=None) -> SimRobot:
    return SimRobot(profile, firmware_config(profile, gains="frame-advanced"), seed=1, maze=maze)


def test_a_leg_longer_than_a_minute_is_driven_to_its_end(mbot105):
    # 20 m at 0.25 m/s is 80 s: the old 60 s cap stopped it near 15 m, silently
    robot = _robot(mbot105)
    log = drive_distance(robot, 20.0, speed_m_s=0.25)
    along = log.last("odo_x_m") - log.odo_x_m[0]
    assert along == pytest.approx(20.0, abs=0.005)  # the leg's 2 mm tolerance plus the stop
    assert log.time_s[-1] - log.time_s[0] > 80.0


def test_the_limit_grows_with_the_leg():
    # cruise (d - v/k)/v, closing ln(v/v_min)/k + 1/k, three times, plus 5 s
    assert leg_time_limit_s(20.0, 0.25, 2.0, 0.03) == pytest.approx(
        3.0 * ((20.0 - 0.125) / 0.25 + math.log(0.25 / 0.03) / 2.0 + 0.5) + 5.0)
    assert leg_time_limit_s(40.0, 0.25, 2.0, 0.03) > 2 * leg_time_limit_s(20.0, 0.25, 2.0, 0.03) - 10.0


def test_a_blocked_leg_is_an_error_and_the_robot_is_stopped(mbot105):
    # a wall a quarter metre ahead of S: the leg of 1 m can never finish
    maze = parse_maze("#####\n#S#G#\n#   #\n#####\n", "blocked")
    robot = _robot(mbot105, maze)
    with pytest.raises(RuntimeError, match=r"the drive leg did not finish: .* of 1 m after .* the robot is stopped"):
        drive_distance(robot, 1.0)
    last = robot.advance(3 * robot.profile.dt_s)
    assert last.last("duty_left") == 0.0 and last.last("duty_right") == 0.0
    assert robot.time_s < leg_time_limit_s(1.0, 0.25, 2.0, 0.03) + 1.0


def test_a_turn_that_cannot_finish_is_an_error(mbot105):
    # wheels that never turn: the estimate never reaches the quarter turn
    profile = mbot105
    with pytest.raises(RuntimeError, match=r"the turn did not finish"):
        turn_angle(_Stuck(_robot(profile)), math.pi / 2)
    # an experiment that expects the estimate may never arrive gives up instead
    log = turn_angle(_Stuck(_robot(profile)), math.pi / 2, give_up_after_s=2.0)
    assert log.time_s[-1] - log.time_s[0] == pytest.approx(2.0 + 0.5 + 2 * profile.dt_s, abs=0.05)


class _Stuck:
    """A robot whose wheels never turn: every command is replaced by a stop."""

    def __init__(self, robot):
        self._robot = robot
        self.profile = robot.profile

    @property
    def time_s(self):
        return self._robot.time_s

    def command(self, command):
        self._robot.command(DriveCommand.pwm(0.0, 0.0))

    def advance(self, duration_s):
        return self._robot.advance(duration_s)

    def run_plan(self, steps):  # a robot with only command() and advance(): the plan tick by tick
        return run_plan_per_tick(self, steps)


def test_umbmark_on_a_15_m_square_measures_the_true_e_d(tmp_path, capsys):
    out = tmp_path / "u.toml"
    code = main(["umbmark", "--robot", "mbot-105", "--side", "15", "--runs", "1", "--out", str(out), "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0
    # truth from the plant's radii; with 60 s legs the 15 m legs were cut to ~15 m * 60 / 68 and E_d went wrong
    assert result["e_d"] == pytest.approx(result["true_e_d"], abs=2e-5)
    assert result["e_b"] == pytest.approx(result["true_e_b"], abs=2e-3)


@pytest.mark.parametrize("set_point", ["--vx=1e30", "--wz=-1e3"])
def test_an_absurd_step_set_point_is_refused(set_point, capsys):
    assert main(["step", "--controller", "wheel-pid", set_point]) == 2
    assert "a step set-point must be within 10 m/s and 100 rad/s" in capsys.readouterr().err
