"""Driving straight with mismatched feed-forward lines: the heading hold of the
"heading-hold" preset (the gyro's yaw rate, turn priority) against the
report's frame-advanced gains, on the true pose (docs/core.md, "Heading hold";
docs/lab.md, "Driving straight")."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import pytest

from botlab.calibration.lines import DIRECTIONS
import botlab.experiments.step.run as step_run
from botlab.core.drive import preset_gains
from botlab.core.gyro import GyroBiasConfig
from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.step.run import run_step
from botlab.experiments.step.section import step_metrics_document
from botlab.metrics import straight_drift
from botlab.robot.config import firmware_config
from botlab.robot.profile import load_profile, parse_profile
from botlab.sim.robot import sim_robot_factory
from botlab.tomlkeys import load_toml

SEEDS = (1, 2, 3)


def _mismatched(left_scale: float, right_scale: float):
    """mbot-105 whose true motor slopes are scaled: another mismatch of its lines."""
    base = load_profile("mbot-105")
    data = copy.deepcopy(load_toml(base.path))
    for side, scale in (("left", left_scale), ("right", right_scale)):
        for direction in DIRECTIONS:
            data["plant"]["motor"][side][direction]["slope"] *= scale
    return parse_profile(base.path, data)


ROBOTS = {"mbot-105": lambda: load_profile("mbot-105"), "mbot-26": lambda: load_profile("mbot-26"),
          "mbot-105 +5/-5 %": lambda: _mismatched(1.05, 0.95), "mbot-105 -5/+5 %": lambda: _mismatched(0.95, 1.05)}


def _straight(profile, speed_m_s, terrain, seed, gains, calibration=None):
    return run_step(sim_robot_factory(profile), profile, "frame-advanced", vx_m_s=speed_m_s,
                    duration_s=1.0 / speed_m_s, seed=seed, terrain=terrain, gains=gains, calibration=calibration)


@pytest.fixture
def gyro_hold_off(monkeypatch):
    """The firmware without heading_hold_gyro: the hold on the wheels' rate."""
    def config(*args, **kwargs):
        return replace(firmware_config(*args, **kwargs), heading_hold_gyro=False)
    monkeypatch.setattr(step_run, "firmware_config", config)


@pytest.fixture
def power_up_off(monkeypatch):
    """The hold's gyro without gyro_bias.from_power_up: the bias learnt only
    after the settle time, and the wheels' rate until the monitor trusts."""
    def config(*args, **kwargs):
        return replace(firmware_config(*args, **kwargs), gyro_bias=GyroBiasConfig(from_power_up=False))
    monkeypatch.setattr(step_run, "firmware_config", config)


def test_straight_drift_closed_form():
    # From (1, 2) facing +y (pi/2) to (0.9, 3) facing pi/2 + 0.1: the end is
    # 0.1 m to the start line's left (-x), and the heading changed by 0.1.
    d = straight_drift([1.0, 0.95, 0.9], [2.0, 2.5, 3.0], [math.pi / 2, math.pi / 2 + 0.05, math.pi / 2 + 0.1])
    assert d.heading_change_rad == pytest.approx(0.1, abs=1e-12)
    assert d.cross_track_m == pytest.approx(0.1, abs=1e-12)
    with pytest.raises(ValueError, match="at least 2"):
        straight_drift([0.0], [0.0], [0.0])


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("speed_m_s, terrain", [(0.2, "mat"), (0.5, "mat"), (0.2, "sand"), (0.5, "sand")])
def test_heading_hold_drives_a_metre_straight_on_mismatched_lines(robot, speed_m_s, terrain):
    # Measured (tools/drive_straight_sweep.py --seeds 1 2 3, docs/core.md),
    # with the gyro's bias learnt from power-up: at most 0.43 deg and 0.36 cm
    # on the mat, 0.71 deg and 0.88 cm on sand (mbot-105 -5/+5 % at 0.5 m/s);
    # the report's gains: 2.2-36.8 deg, 2-29 cm.  Bounds: 0.55 deg and 0.5 cm
    # on the mat (28 % and 39 % above the worst), 0.85 deg and the issue's
    # 1 cm on sand (20 %, 14 %).
    profile = ROBOTS[robot]()
    heading_bound, cross_bound = (0.55, 0.005) if terrain == "mat" else (0.85, 0.010)
    for seed in SEEDS:
        drift = _straight(profile, speed_m_s, terrain, seed, preset_gains("heading-hold")).drift
        assert abs(math.degrees(drift.heading_change_rad)) <= heading_bound, (seed, drift)
        assert abs(drift.cross_track_m) <= cross_bound, (seed, drift)


def test_calibrated_mbot105_is_no_worse():
    # A mat calibration (botlab calibrate's procedure, seed 1): -0.68 .. +0.21 deg
    # measured at 0.2 m/s on the mat (the report's gains: -0.76 .. -0.58);
    # bound: the 0.7 deg.
    profile = load_profile("mbot-105")
    cal = run_calibration(sim_robot_factory(profile), profile, seed=1).calibration
    for seed in SEEDS:
        drift = _straight(profile, 0.2, "mat", seed, preset_gains("heading-hold"), calibration=cal).drift
        assert abs(math.degrees(drift.heading_change_rad)) <= 0.7, (seed, drift)


@pytest.mark.parametrize("speed_m_s", [0.2, 0.5])
def test_without_the_gyro_mbot26_turns_with_its_odometry(gyro_hold_off, speed_m_s):
    # The hold on the wheels' rate keeps the odometry's heading, and mbot-26's
    # true left radius is 0.48 % above the nominal one: -1.82 .. -1.66 deg
    # measured (0.2 and 0.5 m/s, mat) against -0.75 .. -0.28 with the gyro.
    profile = load_profile("mbot-26")
    for seed in SEEDS:
        drift = _straight(profile, speed_m_s, "mat", seed, preset_gains("heading-hold")).drift
        assert math.degrees(drift.heading_change_rad) < -1.4, (seed, drift)


def test_without_turn_priority_the_saturated_step_on_sand_drifts():
    # mbot-105 -5/+5 % at 0.5 m/s on sand, where both duties reach 1 in the
    # rise: 1.57 cm of cross-track at worst without turn priority, 0.88 cm
    # with it (measured, seeds 1-3).  Bound between them: 1.2 cm.
    gains = preset_gains("heading-hold")
    off = replace(gains, heading=replace(gains.heading, turn_priority=False))
    profile = ROBOTS["mbot-105 -5/+5 %"]()
    worst = {name: max(abs(_straight(profile, 0.5, "sand", seed, g).drift.cross_track_m) for seed in SEEDS)
             for name, g in (("on", gains), ("off", off))}
    assert worst["on"] <= 0.012 < worst["off"], worst


def test_without_learning_from_power_up_the_gyros_bias_turns_mbot26(power_up_off):
    # mbot-26's own lines at 0.2 m/s on sand, the step 0.2 s after power-up:
    # without from_power_up the bias (0.002 rad/s) is never learnt and the
    # first ticks hold on the wheels' rate, -0.88 .. -0.56 deg and
    # -1.12 .. -0.52 cm measured; with it -0.42 .. -0.13 deg, -0.57 .. -0.23 cm
    # (seeds 1-3).  Bound between them: the 1 cm.
    profile = load_profile("mbot-26")
    results = [_straight(profile, 0.2, "sand", seed, preset_gains("heading-hold")) for seed in SEEDS]
    assert max(abs(r.drift.cross_track_m) for r in results) > 0.010, [r.drift for r in results]
    c = results[0].telemetry.columns
    first_trusted = next(k for k, t in enumerate(c["imu_trusted"]) if t)
    assert c["gyro_bias_rad_s"][first_trusted] == 0.0  # nothing learnt before the step


def test_from_power_up_the_hold_ignores_the_wheels_spin_up_on_sand():
    # mbot-105 -5/+5 % at 0.5 m/s on sand: the wheels spin in the sand in the
    # first ticks (slip), and a hold on their rate before the monitor trusts
    # the gyro took a -0.9 deg phantom turn that the robot then made for real
    # (0.65 deg, 0.99 cm at worst without from_power_up; 0.71 deg / 0.88 cm
    # with it).  And the bias the telemetry shows on the first trusted tick:
    # the mean of the ~10 still samples since power-up, the profile's 0.002
    # rad/s within 3 sigma of such a mean (per sample: noise 1.2e-4 * sqrt(100
    # Hz) = 1.2e-3 and the 1.065e-3 rad/s quantisation step / sqrt(12), 1.25e-3
    # rad/s in all; over 9 samples 4.2e-4, 3 sigma 1.25e-3; measured 0.00213,
    # 0.00189, 0.00095).
    profile = ROBOTS["mbot-105 -5/+5 %"]()
    for seed in SEEDS:
        result = _straight(profile, 0.5, "sand", seed, preset_gains("heading-hold"))
        c = result.telemetry.columns
        first_trusted = next(k for k, t in enumerate(c["imu_trusted"]) if t)
        assert abs(c["gyro_bias_rad_s"][first_trusted] - 0.002) <= 1.25e-3, (seed, c["gyro_bias_rad_s"][first_trusted])
        assert abs(result.drift.cross_track_m) <= 0.010, (seed, result.drift)


def test_without_the_heading_hold_the_same_robot_curves():
    # The same gains with the hold switched off (kp 0) keep the wheel loops'
    # faster integrals: what is left is the turn loop alone, which has no
    # integral.
    gains = preset_gains("heading-hold")
    off = replace(gains, heading=replace(gains.heading, kp=0.0))
    profile = load_profile("mbot-105")
    for seed in SEEDS:
        drift = _straight(profile, 0.2, "mat", seed, off).drift
        assert abs(math.degrees(drift.heading_change_rad)) > 1.0, (seed, drift)


@pytest.mark.parametrize("seed", SEEDS)
def test_heading_hold_keeps_the_frame_step_within_the_reports_figures(seed):
    # 0.5 m/s on mbot-105: settling 0.211-0.217 s, overshoot 1.16-1.82 %
    # measured (seeds 1-3); the report's figures: settling <= 0.3 s,
    # overshoot <= 5 %.
    profile = load_profile("mbot-105")
    m = _straight(profile, 0.5, "mat", seed, preset_gains("heading-hold")).metrics
    assert m.settling_time_s <= 0.3
    assert m.overshoot_pct <= 5.0


def test_step_document_carries_the_drift():
    profile = load_profile("mbot-105")
    straight = run_step(sim_robot_factory(profile), profile, "frame-advanced", vx_m_s=0.2, duration_s=5.0)
    doc = step_metrics_document(straight)
    # the issue's figure for the report's gains on mbot-105's own lines: -14.3 deg, y -0.139 m
    assert doc["heading_change_deg"] == pytest.approx(-14.3, abs=0.1)
    assert doc["cross_track_m"] == pytest.approx(-0.139, abs=0.002)
    turn = run_step(sim_robot_factory(profile), profile, "frame-advanced", wz_rad_s=1.0, duration_s=1.0)
    doc = step_metrics_document(turn)
    assert doc["heading_change_deg"] is None and doc["cross_track_m"] is None


def _straight_over_the_link(monkeypatch, profile, speed_m_s, seed):
    """The same step with the host's firmware over the link, host and board in
    lockstep on memq:// (as tests/test_mbot_end_to_end.py's lockstep step);
    the true heading change over the step's leg from the served board's truth
    at each of the host's control ticks (a link robot has no truth)."""
    from lockstep import memq_lockstep

    from botlab.mbot.link import LinkRobot, link_robot_factory

    truth: list[float] = []
    plain_step = LinkRobot._step
    with memq_lockstep(profile.name, seed=seed) as (served, host):  # the pump paces the board
        def recording_step(self):
            row = plain_step(self)
            truth.append(served.board.truth["heading_unwrapped_rad"])
            return row

        monkeypatch.setattr(LinkRobot, "_step", recording_step)
        result = run_step(link_robot_factory(host, profile), profile, "frame-advanced", vx_m_s=speed_m_s,
                          duration_s=1.0 / speed_m_s, seed=seed, gains=preset_gains("heading-hold"))
    leg = [k for k, v in enumerate(result.telemetry.columns["v_target_m_s"]) if v > 0.0]
    # from the tick before the command, as run_step's drift on the direct run
    return truth[leg[-1]] - truth[max(leg[0] - 1, 0)], result


@pytest.mark.parametrize("robot", ["mbot-105", "mbot-26"])
@pytest.mark.parametrize("speed_m_s", [0.2, 0.5])
def test_over_the_link_the_host_holds_the_heading_as_the_direct_run(monkeypatch, robot, speed_m_s):
    # Issue 20, item 4: the host's firmware over the link takes the gyro rate
    # from MBOT_IMU (LinkRobot) into the same hold as the board's.  Measured
    # (seeds 1-3, mat): -0.44 .. +0.16 deg over the link (mbot-105 -0.44 ..
    # -0.23 at 0.2 m/s, -0.06 .. +0.16 at 0.5; mbot-26 -0.09 .. +0.04), the
    # direct run -0.36 .. +0.08; without the gyro on the host (heading_hold_gyro
    # off) mbot-26 turns -1.79 .. -1.55 deg over the link, with the report's
    # gains +19.9 deg.  Bound: the direct run's, 0.55 deg on the mat
    # (test_heading_hold_drives_a_metre_straight_on_mismatched_lines).
    profile = load_profile(robot)
    for seed in SEEDS:
        heading_rad, result = _straight_over_the_link(monkeypatch, profile, speed_m_s, seed)
        assert abs(math.degrees(heading_rad)) <= 0.55, (robot, speed_m_s, seed, math.degrees(heading_rad))
