"""botlab tune: the issue's targets, and bad input (docs/tuning.md).

Targets (bounds near the measured figures, margins stated):
- mbot-105 on the mat, the profile's lines: the tuned wheel loop's ITAE is
  >= 30 % below the report's gains' (measured 60 % on the tuner's truth
  ITAE, 44 % on botlab.metrics' ITAE of the encoder speed: the second
  method), with overshoot <= 5 % (measured 3.9 %);
- robust gains: stable and overshoot <= 10 % on every plant of the default
  200-plant Monte Carlo set (mbot-26, sand, low battery included; measured
  worst 4.3 %).
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from botlab.calibration.store import load_calibration, write_calibration
from botlab.core.drive import DriveCommand, preset_gains
from botlab.experiments.calibrate.run import run_calibration
from botlab.metrics import step_metrics
from botlab.robot.config import firmware_config
from botlab.robot.profile import load_profile, resolve_profile_path
from botlab.sim.robot import sim_robot_factory
from botlab.sim.schedule import Schedule
from botlab.sim.simulator import Simulator
from botlab.tune import Evaluator, EvalContext, TuneFailed, monte_carlo_plants, profile_ref, tune
from botlab.tune.objective import INFEASIBLE, WHEEL_STEPS
from botlab.tune.plants import LOW_BATTERY
from botlab.tune.tuner import validate_gains

REPORT = preset_gains("frame-advanced")  # the profiles' gains_preset: the report's table 4


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "botlab.cli", "tune", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def mbot105():
    return load_profile("mbot-105")


@pytest.fixture(scope="module")
def tuned(mbot105):
    # from the report's gains (the profiles' default is heading-hold since issue 20)
    import dataclasses

    report = dataclasses.replace(mbot105, control=dataclasses.replace(mbot105.control, gains_preset="frame-advanced"))
    return tune(report, "wheel", max_evaluations=40)


@pytest.fixture(scope="module")
def calibration_file(tmp_path_factory, mbot105):
    path = tmp_path_factory.mktemp("cal") / "calib.toml"
    write_calibration(path, run_calibration(sim_robot_factory(mbot105), mbot105, seed=1).calibration)
    return path


# ------------------------------------------------------------------ targets

def test_tuned_wheel_loop_beats_the_reports_gains_on_mbot_105(tuned):
    assert tuned.improved
    assert tuned.itae_after <= 0.70 * tuned.itae_before
    assert tuned.overshoot_after_pct <= 5.0
    assert all(m["gain_margin"] >= 2.0 and m["phase_margin_deg"] >= 35.0
               for wheel in tuned.margins.values() for m in wheel.values())


def _encoder_itae(profile, gains) -> float:
    """A second method: botlab.metrics' ITAE of the encoders' measured speed
    (what `botlab step` reports), each wheel, steps of +-0.25 and +-0.5 m/s."""
    total = 0.0
    for v in (0.25, 0.5, -0.25, -0.5):
        sim = Simulator(profile, 1, firmware=firmware_config(profile, gains=gains))
        log = sim.run(2.5, Schedule().hold(0.3, 2.3, DriveCommand.wheels("wheel-pid", v, v), every_s=0.5))
        rows = log.time_s >= 0.3
        t = np.concatenate([[0.3], log.time_s[rows]])
        for column in ("measured_left_m_s", "measured_right_m_s"):
            total += step_metrics(t, np.concatenate([[0.0], log[column][rows]]), v).itae
    return total


def test_the_improvement_holds_on_the_encoders_itae(tuned, mbot105):
    assert _encoder_itae(mbot105, tuned.gains) <= 0.70 * _encoder_itae(mbot105, REPORT)


ROBUST = ["mbot-105", "mbot-26"]


@pytest.fixture(scope="module")
def robust_tuned():
    return tune("mbot-105", "wheel", robust=ROBUST, mc_size=24, max_evaluations=12)


def _worst_itae(gains, plants) -> float:
    scores = Evaluator(EvalContext("wheel", tuple(plants), gains, {}, WHEEL_STEPS)).evaluate(gains)
    return max(s.itae for s in scores)


def test_the_robust_tune_lowers_the_worst_case_the_nominal_one_leaves(robust_tuned):
    """--robust is what makes the worst plant better: on the default 200-plant
    set the robust gains' worst ITAE is 0.67-0.72 of the nominal tune's (MC
    seeds 1-3, the same budget); bound 0.8.  Without the worst-case objective
    the two would be the same tune (ratio 1)."""
    nominal = tune("mbot-105", "wheel", max_evaluations=12)
    plants = monte_carlo_plants([profile_ref(p) for p in ROBUST], 200, seed=2)  # not the set it was tuned on
    assert _worst_itae(robust_tuned.gains, plants) <= 0.8 * _worst_itae(nominal.gains, plants)


def test_robust_gains_are_stable_with_little_overshoot_over_the_default_set(robust_tuned):
    robust = ROBUST
    result = robust_tuned
    assert result.robust_all_stable and result.robust_worst_overshoot_pct <= 10.0
    plants = monte_carlo_plants([profile_ref(p) for p in robust], 200, seed=1)  # the default set of --seed 1
    assert any(p.profile == profile_ref("mbot-26") and p.terrain == "sand" and p.battery_charge == LOW_BATTERY
               for p in plants)
    scores = Evaluator(EvalContext("wheel", tuple(plants), result.gains, {}, WHEEL_STEPS)).evaluate(result.gains)
    assert all(s.stable and math.isfinite(s.cost) for s in scores)
    assert max(s.overshoot_pct for s in scores) <= 10.0


def test_the_frame_loop_tunes_too(mbot105):
    result = tune(mbot105, "frame", max_evaluations=12)
    assert set(result.loop_gains()) == {"forward", "turn"}
    assert result.gains.left_wheel == result.before.left_wheel  # the wheel loops are left alone
    assert result.cost_after <= result.cost_before
    assert set(result.frame_fit) == {"forward", "turn"}
    # the inner loop closed: about unit gain from set-point to body velocity
    assert result.frame_fit["forward"].gain_m_s_per_duty == pytest.approx(1.0, abs=0.1)


def test_tuning_on_an_identified_model_transfers(mbot105):
    """--link: the simulator's plant is the identified model (lines and time
    constant); identifying that plant again gives the model back."""
    from botlab.sim.robot import SimRobot
    from botlab.tune.identify import identify
    from botlab.tune.plants import PlantSpec, build_plant
    from botlab.tune.tuner import plant_lines_of

    result = tune(mbot105, "wheel", max_evaluations=8, on_link=True)
    lines = plant_lines_of(result.fit, mbot105)
    spec = PlantSpec(profile_ref(mbot105), lines=lines, tau_s=float(np.mean([m.tau_s for m in result.fit.all()])))
    again = identify(SimRobot(mbot105, firmware_config(mbot105), seed=2, plant=build_plant(spec)))
    for wheel in ("left", "right"):
        for direction in ("forward", "reverse"):
            a, b = result.fit.model(wheel, direction), again.model(wheel, direction)
            assert b.gain_m_s_per_duty == pytest.approx(a.gain_m_s_per_duty, rel=0.02)
            assert b.tau_s == pytest.approx(a.tau_s, rel=0.1)


# ------------------------------------------------------------------ the command

def test_the_command_writes_the_gains_into_the_calibration_file(tmp_path, calibration_file):
    path = tmp_path / "calib.toml"
    path.write_bytes(calibration_file.read_bytes())
    before = load_calibration(path)
    done = run_cli("--robot", "mbot-105", "--loop", "wheel", "--calibration", str(path), "--json",
                   "--max-evaluations", "12")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert {"gains", "itae_before", "itae_after", "fit", "margins", "evaluations"} <= set(out)
    after = load_calibration(path)
    assert after.lines == before.lines and after.polarity == before.polarity
    assert after.meta["tune_loop"] == "wheel" and after.meta["tune_itae_after"] == pytest.approx(out["itae_after"])
    for loop, values in out["gains"].items():
        assert dataclasses.asdict(getattr(after.gains, loop)) == pytest.approx(values)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["calib.toml"]  # no temporary left


def test_out_leaves_the_calibration_file_alone(tmp_path, calibration_file):
    out = tmp_path / "tuned.toml"
    done = run_cli("--robot", "mbot-105", "--loop", "wheel", "--calibration", str(calibration_file),
                   "--out", str(out), "--max-evaluations", "8")
    assert done.returncode == 0, done.stderr
    assert "before" in done.stdout and "after" in done.stdout and "ITAE" in done.stdout
    assert load_calibration(out).gains is not None
    assert load_calibration(calibration_file).gains is None


def _unplugged_profile(tmp_path) -> str:
    """mbot-105 whose left motor never turns at the identification duties: no encoder counts."""
    text = resolve_profile_path("mbot-105").read_text()
    text = text.replace('name = "mbot-105"', 'name = "mbot-105-unplugged"')
    text = text.replace("[plant.motor.left.forward]\nslope = 1.449\nintercept = 0.0922",
                        "[plant.motor.left.forward]\nslope = 1.449\nintercept = 0.99")
    text = text.replace("[plant.motor.left.reverse]\nslope = 1.5149\nintercept = -0.0924",
                        "[plant.motor.left.reverse]\nslope = 1.5149\nintercept = -0.99")
    assert "intercept = 0.99" in text and "intercept = -0.99" in text
    path = tmp_path / "unplugged.toml"
    path.write_text(text)
    return str(path)


def test_a_motor_that_does_not_respond_is_reported_and_not_tuned(tmp_path, calibration_file):
    profile = _unplugged_profile(tmp_path)
    path = tmp_path / "calib.toml"
    path.write_bytes(calibration_file.read_bytes())
    done = run_cli("--robot", profile, "--loop", "wheel", "--calibration", str(path), "--force")
    assert done.returncode == 2
    assert "left wheel does not respond" in done.stderr and "encoder counts" in done.stderr
    assert path.read_bytes() == calibration_file.read_bytes()


def test_an_invalid_or_unreadable_calibration_is_refused_naming_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[left.forward]\nslope = -1.0\nintercept = 0.1\n")
    done = run_cli("--robot", "mbot-105", "--loop", "wheel", "--calibration", str(bad))
    assert done.returncode == 2 and str(bad) in done.stderr and "left.forward.slope" in done.stderr
    garbage = tmp_path / "garbage.toml"
    garbage.write_bytes(b"\xff\xfe not toml [[[")
    done = run_cli("--robot", "mbot-105", "--loop", "wheel", "--calibration", str(garbage))
    assert done.returncode == 2 and str(garbage) in done.stderr
    assert garbage.read_bytes() == b"\xff\xfe not toml [[["
    missing = tmp_path / "missing.toml"
    done = run_cli("--robot", "mbot-105", "--loop", "wheel", "--calibration", str(missing))
    assert done.returncode == 2 and str(missing) in done.stderr


def test_an_unreachable_ray_address_fails_within_seconds(tmp_path, calibration_file):
    started = time.perf_counter()
    done = run_cli("--robot", "mbot-105", "--loop", "wheel", "--calibration", str(calibration_file),
                   "--out", str(tmp_path / "x.toml"), "--ray", "127.0.0.1:9")
    assert done.returncode == 2
    assert "no Ray cluster answers" in done.stderr
    assert time.perf_counter() - started < 20.0  # a few seconds of the check, plus start-up and identification
    assert not (tmp_path / "x.toml").exists()


def test_bad_options_are_refused_before_anything_runs(tmp_path, calibration_file):
    for args, message in ((["--workers", "0"], "--workers"), (["--plants", "0"], "--plants"),
                          (["--max-evaluations", "0"], "--max-evaluations"),
                          (["--robust", "no-such-robot"], "unknown robot")):
        done = run_cli("--robot", "mbot-105", "--loop", "wheel", "--out", str(tmp_path / "x.toml"),
                       "--calibration", str(calibration_file), *args)
        assert done.returncode == 2 and message in done.stderr, (args, done.stderr)
    done = run_cli("--robot", "mbot-105", "--loop", "wheel")
    assert done.returncode == 2 and "--out" in done.stderr
    assert not (tmp_path / "x.toml").exists()


# ------------------------------------------------------------------ never written

@pytest.mark.parametrize("field, value, message", [("kp", math.nan, "not finite"), ("ki", math.inf, "not finite"),
                                                   ("kd", -1.0, "gain"), ("d_cutoff_hz", 30.0, "cutoff")])
def test_gains_beyond_the_validated_ranges_are_refused(mbot105, field, value, message):
    bad = dataclasses.replace(REPORT, left_wheel=dataclasses.replace(REPORT.left_wheel, **{field: value}))
    with pytest.raises(ValueError, match=message):
        validate_gains(mbot105, None, bad)


def test_unstable_gains_are_never_written(tmp_path, calibration_file, monkeypatch):
    """Every plant unstable (the evaluator made to say so): the tune fails
    and the command leaves the file as it was."""
    from botlab.cli.app import main
    from botlab.tune import pool

    monkeypatch.setattr(pool.Evaluator, "evaluate", lambda self, gains: [INFEASIBLE] * len(self.context.plants))
    with pytest.raises(TuneFailed, match="nothing is written"):
        tune("mbot-105", "wheel", max_evaluations=3)
    path = tmp_path / "calib.toml"
    path.write_bytes(calibration_file.read_bytes())
    assert main(["tune", "--robot", "mbot-105", "--loop", "wheel", "--calibration", str(path),
                 "--max-evaluations", "3"]) == 2
    assert path.read_bytes() == calibration_file.read_bytes()


# ------------------------------------------------------------------ --link

def test_identification_over_the_link_agrees_with_the_simulator(tmp_path, calibration_file, mbot105):
    """--link: the steps run on a served board (the simulator as an MBot
    board, over a pseudo-terminal with the serial framing, in lockstep with
    the host: tests/lockstep.py), the tune in the simulator on the identified
    model, as `botlab tune --link serial:P` (tune with the link's robots,
    on_link).  The link's model agrees with the direct run's: gains within
    2 %, time constants within 15 %; its dead time is longer by the board's
    pass (4.5 ms) and the host's sampling, within 2 ticks (0.04 s).  Not by
    the link's latency: the step is timed from the board's report of driving
    it (LinkRobot.duty_latency_s; paced by the wall clock, at load 2-7, the
    latencies were 4-27 ms and the dead time 0.027-0.033 s; the latency's
    independence is tested deterministically in tests/test_mbot_link_losses.py).
    Measured in lockstep: gains within 0.12 %, time constants within 1.3 %,
    dead times 0.025-0.032 s against 0.009-0.030 s (longer by 0.023 s at most)."""
    from lockstep import lockstep_link

    from botlab.mbot.link import link_robot_factory

    calibration = load_calibration(calibration_file)
    options = dict(calibration=calibration, terrain="mat", seed=1, max_evaluations=10, workers=1)
    with lockstep_link(tmp_path / "mbot_lcm") as (_, host):
        link = tune(mbot105, "wheel", robot_factory=link_robot_factory(host, mbot105), on_link=True, **options)
    sim = tune(mbot105, "wheel", robot_factory=sim_robot_factory(mbot105), **options)
    a, b = link.as_dict()["fit"], sim.as_dict()["fit"]
    for wheel in ("left", "right"):
        for direction in ("forward", "reverse"):
            x, y = a[wheel][direction], b[wheel][direction]
            assert x["gain_m_s_per_duty"] == pytest.approx(y["gain_m_s_per_duty"], rel=0.02), (wheel, direction)
            assert x["tau_s"] == pytest.approx(y["tau_s"], rel=0.15), (wheel, direction)
            assert 0.0 <= x["dead_time_s"] <= y["dead_time_s"] + 0.04, (wheel, direction)
    write_calibration(tmp_path / "link.toml", calibration.with_gains(link.gains))  # as the CLI writes them
    assert load_calibration(tmp_path / "link.toml").gains is not None


def test_a_tracking_time_round_trips_and_old_files_read_as_clamping(tmp_path, calibration_file):
    cal = load_calibration(calibration_file)
    gains = dataclasses.replace(REPORT, forward=dataclasses.replace(REPORT.forward, tracking_time_s=0.0356))
    path = tmp_path / "c.toml"
    write_calibration(path, cal.with_gains(gains))
    assert load_calibration(path).gains == gains
    text = path.read_text().replace("tracking_time_s = 0.0356\n", "").replace("tracking_time_s = 0.0\n", "")
    assert "tracking_time_s" not in text  # a file from before the key
    path.write_text(text)
    assert load_calibration(path).gains.forward.tracking_time_s == 0.0
