"""The lab's comparison section shows each controller's drift from the
straight line, calibrated and not, on mat and sand (issue 20; docs/lab.md)."""

from __future__ import annotations

import math

import pytest
from scopes import module_scope_unless_mutating

from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.compare.run import run_comparison
from botlab.experiments.compare.section import comparison_section
from botlab.experiments.registry import COMPARISON
from botlab.experiments.step.run import CONTROLLERS, run_step
from botlab.robot.profile import load_profile
from botlab.sim.robot import sim_robot_factory


@pytest.fixture(scope=module_scope_unless_mutating)
def rows():
    profile = load_profile("mbot-105")
    factory = sim_robot_factory(profile)
    calibration = run_calibration(factory, profile, seed=1).calibration
    return profile, calibration, run_comparison({"mbot-105": factory}, {"mbot-105": profile},
                                                {"mbot-105": calibration}, seed=1)


def test_every_controller_runs_calibrated_and_not_on_both_terrains(rows):
    _, _, found = rows
    assert sorted({(r.terrain, r.controller, r.calibrated) for r in found}) == sorted(
        (t, c, cal) for t in ("mat", "sand") for c in CONTROLLERS for cal in (True, False))
    assert len(found) == 2 * 2 * len(CONTROLLERS)


def test_the_drift_is_the_steps_true_pose_from_its_start_to_its_end(rows):
    """Second method: the step's own telemetry, its true pose at the forward
    leg's ends (the tick the command was sent on, and the hold's 150th tick
    counting that one: the plan counts a hold's ticks), turned into the start's frame by
    hand."""
    profile, calibration, found = rows
    for r in found:
        step = run_step(sim_robot_factory(profile), profile, r.controller, vx_m_s=0.5, duration_s=3.0, seed=1,
                        terrain=r.terrain, calibration=calibration if r.calibrated else None)
        c = step.telemetry.columns
        t = c["time_s"]
        start = int(abs(t - step.command_time_s).argmin())  # the pose the command found
        end = start + round(3.0 * profile.control_rate_hz) - 1   # the hold's last tick: 150, the command's first
        h0 = c["heading_unwrapped_rad"][start]
        dx, dy = c["x_m"][end] - c["x_m"][start], c["y_m"][end] - c["y_m"][start]
        assert r.heading_change_deg == pytest.approx(math.degrees(c["heading_unwrapped_rad"][end] - h0), abs=1e-9)
        assert r.cross_track_m == pytest.approx(dy * math.cos(h0) - dx * math.sin(h0), abs=1e-9)


def test_without_its_calibration_the_speed_loop_curves_and_with_it_it_does_not(rows):
    """Measured (seed 1, 1.5 m at 0.5 m/s): frame-advanced -2.6 deg (mat) and
    -3.4 deg (sand) calibrated, -17.9 and -19.7 deg on the profile's lines;
    open loop -0.7 / -44.5 deg.  Bounds: 5 deg calibrated, 10 deg uncalibrated
    (half the measured), for the loops that hold speed only."""
    _, _, found = rows
    by = {(r.terrain, r.controller, r.calibrated): r for r in found}
    for terrain in ("mat", "sand"):
        for controller in ("open-loop", "wheel-pid", "frame-advanced"):
            assert abs(by[terrain, controller, True].heading_change_deg) < 5.0, (terrain, controller)
            assert abs(by[terrain, controller, False].heading_change_deg) > 10.0, (terrain, controller)


def test_the_section_keeps_its_keys_and_adds_the_uncalibrated_rows(rows):
    _, _, found = rows
    section = comparison_section(COMPARISON, found)
    assert "mbot-105:mat:frame-advanced" in section.metrics
    assert "mbot-105:sand:open-loop:uncalibrated" in section.metrics
    entry = section.metrics["mbot-105:mat:frame-advanced"]
    assert set(entry) == {"steady_state_error", "settling_time_s", "iae", "heading_change_deg", "cross_track_m"}
    table = section.tables[0]
    assert table.columns[3] == "lines" and {row[3] for row in table.rows} == {"calibrated", "profile's"}


def test_the_default_heading_hold_drives_straight_calibrated_or_not(rows):
    """The profiles' default (heading-hold), measured (seed 1, 1.5 m at
    0.5 m/s, mbot-105): 0.05 / 0.13 deg on the mat and 0.23 / 0.30 deg on
    sand (calibrated / not), cross-track 0.1-0.7 cm.  Bounds: issue 20's 1 deg
    and 1 cm (its 1 m target; this step is longer)."""
    _, _, found = rows
    for r in found:
        if r.controller == "heading-hold":
            assert abs(r.heading_change_deg) < 1.0, (r.terrain, r.calibrated, r.heading_change_deg)
            assert abs(r.cross_track_m) < 0.01, (r.terrain, r.calibrated, r.cross_track_m)
