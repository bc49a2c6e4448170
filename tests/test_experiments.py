"""The lab's experiments on the simulated robots, against the issue's targets
and the profiles' truth (the numbers the experiments must recover)."""

import json
import math
import subprocess
import sys

import pytest
from scopes import module_scope_unless_mutating

from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.odometry_check.run import run_odometry_check
from botlab.experiments.square.run import run_square
from botlab.experiments.step.run import run_step
from botlab.robot.profile import DIRECTIONS, WHEELS, load_profile
from botlab.sim.robot import sim_robot_factory


@pytest.fixture(scope="module")
def mbot105():
    return load_profile("mbot-105")


@pytest.fixture(scope=module_scope_unless_mutating)
def calibration105(mbot105):
    return run_calibration(sim_robot_factory(mbot105), mbot105, seed=3)


@pytest.mark.parametrize("name, slope_rel, intercept_abs", [("mbot-105", 0.02, 0.005), ("mbot-26", 0.05, 0.01)])
def test_calibration_recovers_the_plant_lines(name, slope_rel, intercept_abs, request):
    profile = load_profile(name)
    run = request.getfixturevalue("calibration105") if name == "mbot-105" else \
        run_calibration(sim_robot_factory(profile), profile, seed=3)
    for side in WHEELS:
        for d in DIRECTIONS:
            fit = run.calibration.lines[side][d]
            true = getattr(profile.plant_motors.wheel(side), d)
            assert fit.slope == pytest.approx(true.slope, rel=slope_rel), (side, d)
            assert fit.intercept == pytest.approx(true.intercept, abs=intercept_abs), (side, d)
            assert fit.r2 > 0.99


def test_calibration_finds_the_polarity_the_profile_believes(mbot105, calibration105):
    # the simulated robot is wired as the profile says (right motor and encoder reversed)
    p = calibration105.calibration.polarity
    g = mbot105.geometry
    assert (p.left_motor, p.right_motor) == (g.left_motor_polarity, g.right_motor_polarity)
    assert (p.left_encoder, p.right_encoder) == (g.left_encoder_polarity, g.right_encoder_polarity)


def test_frame_advanced_meets_the_step_targets(mbot105, calibration105):
    result = run_step(sim_robot_factory(mbot105), mbot105, "frame-advanced", vx_m_s=0.5, duration_s=2.0,
                      seed=1, calibration=calibration105.calibration)
    m = result.metrics
    assert m.settling_time_s <= 0.4
    assert m.overshoot_pct <= 5.0
    assert abs(m.steady_state_error) <= 0.01 * 0.5


def test_feedback_beats_open_loop_on_sand(mbot105, calibration105):
    factory = sim_robot_factory(mbot105)
    cal = calibration105.calibration
    open_loop = run_step(factory, mbot105, "open-loop", vx_m_s=0.5, duration_s=3.0, terrain="sand", calibration=cal)
    closed = run_step(factory, mbot105, "frame-advanced", vx_m_s=0.5, duration_s=3.0, terrain="sand", calibration=cal)
    # Sand's extra rolling resistance (c_rr 0.10 over the mat, docs/simulator.md) costs an
    # open-loop wheel F_rr tau / m_eq = 0.062 m/s, which no mat calibration knows about.
    assert open_loop.metrics.steady_state_error > 0.05
    # feedback wins most of it back within the 3 s, and is still converging
    assert 0.0 < closed.metrics.steady_state_error < 0.25 * open_loop.metrics.steady_state_error


def test_odometry_check_targets(mbot105, calibration105):
    trials = run_odometry_check(sim_robot_factory(mbot105), mbot105, calibration=calibration105.calibration)
    by = {(t.kind, round(t.target, 3)): t for t in trials}
    assert abs(by[("straight", 1.0)].error_pct) <= 0.5
    assert abs(by[("rotation", round(2 * math.pi, 3))].error_pct) <= 1.0
    # the straight leg is driven to 1 m by odometry: truth is within the odometry error of it
    assert by[("straight", 1.0)].odometry == pytest.approx(1.0, abs=0.01)


def test_square_closes(mbot105, calibration105):
    result = run_square(sim_robot_factory(mbot105), mbot105, side_m=1.0, calibration=calibration105.calibration)
    assert result.time_s > 4 * 1.0 / 0.25  # four legs at no more than 0.25 m/s
    assert result.true_end_position_error_m < 0.1
    assert abs(result.true_end_heading_error_rad) < math.radians(5)
    assert result.odometry_vs_truth_position_error_m < 0.1


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "botlab.cli", *args], capture_output=True, text=True)


def test_step_json_keys():
    done = run_cli("step", "--controller", "wheel-pid", "--vx", "0.25", "--duration", "1.5", "--json")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert {"rise_time_s", "overshoot_pct", "settling_time_s", "steady_state_error", "iae", "itae"} <= set(out)


def test_square_json_keys():
    done = run_cli("square", "--side", "0.5", "--json")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert {"true_end_position_error_m", "true_end_heading_error_rad", "odometry_vs_truth_position_error_m",
            "odometry_vs_truth_heading_error_rad"} <= set(out)


def test_calibrate_json_and_file(tmp_path):
    path = tmp_path / "calib.toml"
    done = run_cli("calibrate", "--robot", "mbot-105", "--out", str(path), "--json")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert set(out) >= {"left", "right"}
    assert set(out["left"]["forward"]) == {"slope", "intercept", "r2"}
    from botlab.calibration.store import load_calibration
    cal = load_calibration(path)
    assert cal.lines["left"]["forward"].slope == pytest.approx(out["left"]["forward"]["slope"])
    assert cal.meta["robot"] == "mbot-105"


def test_unknown_controller_lists_the_valid_ones():
    done = run_cli("step", "--controller", "bang-bang", "--vx", "0.5")
    assert done.returncode == 2
    assert "invalid choice: 'bang-bang'" in done.stderr and "frame-advanced" in done.stderr


def test_invalid_calibration_file_is_refused_naming_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[left.forward]\nslope = -1.0\nintercept = 0.1\n")
    done = run_cli("step", "--controller", "wheel-pid", "--vx", "0.5", "--calibration", str(bad))
    assert done.returncode == 2
    assert str(bad) in done.stderr and "left.forward.slope" in done.stderr


def test_failed_calibration_keeps_the_previous_file(tmp_path):
    path = tmp_path / "calib.toml"
    path.write_text("previous")
    done = run_cli("calibrate", "--out", str(path), "--duty-step", "0")  # refused before anything is written
    assert done.returncode == 2
    assert path.read_text() == "previous"
    assert list(tmp_path.iterdir()) == [path]


def test_uncalibrated_open_loop_veers_as_the_lines_imply(mbot105):
    from botlab.experiments.step.section import veer_rad_s

    result = run_step(sim_robot_factory(mbot105), mbot105, "open-loop", vx_m_s=0.5, duration_s=2.0)
    # The generic line (1.5, 0.1) asks duty 1.5 * 0.5 + 0.1 = 0.85 of both wheels.  The true lines give
    #   v_L = (0.85 - 0.0922) / 1.449 = 0.52298 m/s,  v_R = (0.85 - 0.1102) / 1.5339 = 0.48230 m/s;
    # the encoders read them with the nominal radius 0.042 (true left 0.04205, right 0.042):
    #   measured w = (0.48230 - 0.52298 * 0.042 / 0.04205) / 0.15 = -0.2671 rad/s (a right-hand curve).
    expected = (0.48230 - 0.52298 * 0.042 / 0.04205) / 0.15
    assert veer_rad_s(result) == pytest.approx(expected, rel=0.02)
