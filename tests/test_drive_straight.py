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
    # Measured (tools/drive_straight_sweep.py --seeds 1 2 3, docs/core.md):
    # at most 0.78 deg and 0.77 cm on the mat, 0.88 deg and 1.12 cm on sand
    # (mbot-26 at 0.2 m/s: the gyro's bias, unlearnt in the step's 0.2 s lead,
    # turns it by 0.57 deg in 5 s); the report's gains: 2.2-36.8 deg, 2-29 cm.
    # Bounds: 0.9 deg and 0.9 cm on the mat (15 % above the worst), 1.0 deg
    # and 1.25 cm on sand (12 %).
    profile = ROBOTS[robot]()
    heading_bound, cross_bound = (0.9, 0.009) if terrain == "mat" else (1.0, 0.0125)
    for seed in SEEDS:
        drift = _straight(profile, speed_m_s, terrain, seed, preset_gains("heading-hold")).drift
        assert abs(math.degrees(drift.heading_change_rad)) <= heading_bound, (seed, drift)
        assert abs(drift.cross_track_m) <= cross_bound, (seed, drift)


def test_calibrated_mbot105_is_no_worse():
    # A mat calibration (botlab calibrate's procedure, seed 1): -0.65 .. -0.52 deg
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
    # rise: 1.46 cm of cross-track at worst without turn priority, 0.99 cm
    # with it (measured, seeds 1-3).  Bound between them: 1.2 cm.
    gains = preset_gains("heading-hold")
    off = replace(gains, heading=replace(gains.heading, turn_priority=False))
    profile = ROBOTS["mbot-105 -5/+5 %"]()
    worst = {name: max(abs(_straight(profile, 0.5, "sand", seed, g).drift.cross_track_m) for seed in SEEDS)
             for name, g in (("on", gains), ("off", off))}
    assert worst["on"] <= 0.012 < worst["off"], worst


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
    # 0.5 m/s on mbot-105: settling 0.209-0.217 s, overshoot 1.55-1.98 %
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
