"""Driving straight with mismatched feed-forward lines: the heading hold of the
"heading-hold" preset against the report's frame-advanced gains, on the true
pose (docs/core.md, "Heading hold"; docs/lab.md, "Driving straight")."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import pytest

from botlab.calibration.lines import DIRECTIONS
from botlab.core.drive import preset_gains
from botlab.experiments.step.run import run_step
from botlab.experiments.step.section import step_metrics_document
from botlab.metrics import straight_drift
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


ROBOTS = {"own lines": lambda: load_profile("mbot-105"), "+5/-5 %": lambda: _mismatched(1.05, 0.95),
          "-5/+5 %": lambda: _mismatched(0.95, 1.05)}


def _straight(profile, speed_m_s, terrain, seed, gains):
    result = run_step(sim_robot_factory(profile), profile, "frame-advanced", vx_m_s=speed_m_s,
                      duration_s=1.0 / speed_m_s, seed=seed, terrain=terrain, gains=gains)
    return result


def test_straight_drift_closed_form():
    # From (1, 2) facing +y (pi/2) to (0.9, 3) facing pi/2 + 0.1: the end is
    # 0.1 m to the start line's left (-x), and the heading changed by 0.1.
    d = straight_drift([1.0, 0.95, 0.9], [2.0, 2.5, 3.0], [math.pi / 2, math.pi / 2 + 0.05, math.pi / 2 + 0.1])
    assert d.heading_change_rad == pytest.approx(0.1, abs=1e-12)
    assert d.cross_track_m == pytest.approx(0.1, abs=1e-12)
    with pytest.raises(ValueError, match="at least 2"):
        straight_drift([0.0], [0.0], [0.0])


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("speed_m_s, terrain", [(0.2, "mat"), (0.5, "mat"), (0.2, "sand")])
def test_heading_hold_drives_a_metre_straight_on_mismatched_lines(robot, speed_m_s, terrain):
    # Measured (tools/drive_straight_sweep.py, seeds 1-3): at most 0.55 deg and
    # 0.43 cm on the mat, 0.56 deg and 0.88 cm on sand at 0.2 m/s (the report's
    # gains: 12.8-33.7 deg, 11-29 cm).  Bounds: 0.7 deg (25 % above the worst)
    # and 0.6 cm on the mat, 1.0 cm (the target) on sand.  Most of what
    # is left is the true wheels' radii, which the odometry does not know.
    profile = ROBOTS[robot]()
    for seed in SEEDS:
        drift = _straight(profile, speed_m_s, terrain, seed, preset_gains("heading-hold")).drift
        assert abs(math.degrees(drift.heading_change_rad)) <= 0.7, (seed, drift)
        assert abs(drift.cross_track_m) <= (0.006 if terrain == "mat" else 0.010), (seed, drift)


def test_without_the_heading_hold_the_same_robot_curves():
    # The same gains with the hold switched off (kp 0) keep the wheel loops'
    # faster integrals: what is left is the turn loop alone, which has no
    # integral (-3 to -5 deg measured on mbot-105's own lines at 0.2 m/s).
    gains = preset_gains("heading-hold")
    off = replace(gains, heading=replace(gains.heading, kp=0.0))
    profile = load_profile("mbot-105")
    for seed in SEEDS:
        drift = _straight(profile, 0.2, "mat", seed, off).drift
        assert abs(math.degrees(drift.heading_change_rad)) > 1.0, (seed, drift)


@pytest.mark.parametrize("seed", SEEDS)
def test_heading_hold_keeps_the_frame_step_within_the_reports_figures(seed):
    # 0.5 m/s on mbot-105: settling 0.19 s, overshoot 1.7 % measured (seed 1);
    # the report's figures: settling <= 0.3 s, overshoot <= 5 %.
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
