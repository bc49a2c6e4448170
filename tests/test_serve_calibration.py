"""The served board carries a calibration, as a real MBot does in its FRAM
(docs/mbot.md, "The served board's calibration"): by default one it makes for
itself at start, --calibration FILE, or none with --uncalibrated.  Its own
VEL_CMD loop drives on those lines, so a program that drives it straight (the
MBot API's drive(0.2, 0, 0) for 2 s) sees what a calibrated robot does."""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys

import pytest

from botlab.calibration.store import write_calibration
from botlab.cli.commands.serve import board_calibration
from botlab.mbot.board import Board
from botlab.robot.profile import load_profile

SEEDS = (1, 2, 3)


def _args(**options) -> argparse.Namespace:
    base = {"uncalibrated": False, "calibration": None, "seed": 1, "robot": "mbot-105", "force": False}
    return argparse.Namespace(**{**base, **options})


def _drive_straight(profile, seed: int, calibration) -> tuple[float, float]:
    """(true heading change in degrees, distance in m) of VEL_CMD vx 0.2 m/s,
    wz 0, re-sent at 10 Hz for 2 s, as a program on the MBot API drives."""
    board = Board(profile, seed, calibration=calibration)
    epoch_us = 1_700_000_000_000_000
    board.handle("MBOT_TIMESYNC", {"utime": epoch_us})
    board.run_for(0.05)
    start = board.truth
    for _ in range(20):  # the host's TIMESYNC keeps the board's 1 s watchdog fed, as the bridge's does
        board.handle("MBOT_TIMESYNC", {"utime": epoch_us + round(board.time_s * 1e6)})
        board.handle("MBOT_VEL_CMD", {"utime": 0, "vx": 0.2, "vy": 0.0, "wz": 0.0})
        board.run_for(0.1)
    end = board.truth
    return (math.degrees(end["heading_unwrapped_rad"] - start["heading_unwrapped_rad"]),
            math.hypot(end["x_m"] - start["x_m"], end["y_m"] - start["y_m"]))


def _with_preset(profile, preset: str):
    import dataclasses

    return dataclasses.replace(profile, control=dataclasses.replace(profile.control, gains_preset=preset))


@pytest.mark.parametrize("robot", ["mbot-105", "mbot-26"])
def test_with_the_reports_gains_the_self_calibrated_board_curves_a_third_as_much(robot):
    """With the report's frame-advanced gains (no heading hold, so the
    feed-forward's error shows), measured over seeds 1-3 after 0.39 m:
    self-calibrated -0.27 to -0.42 deg (mbot-105), -0.75 to +2.62 deg
    (mbot-26: seed 1's noise turns it, whatever the calibration);
    uncalibrated -6.9 to -7.5 deg and +9.4 to +12.5 deg.  Bounds: 3 deg
    calibrated (the largest measured plus 0.4), more than 5 deg uncalibrated:
    the test fails if the served board does not use its calibration."""
    profile = _with_preset(load_profile(robot), "frame-advanced")
    for seed in SEEDS:
        calibration, info = board_calibration(_args(robot=robot, seed=seed), profile)
        assert info["source"] == "self"
        heading_deg, distance_m = _drive_straight(profile, seed, calibration)
        assert abs(heading_deg) < 3.0, (robot, seed, heading_deg)
        assert 0.37 < distance_m < 0.41, distance_m  # 0.2 m/s for 2 s, less the ramp: 0.394 m measured
        raw_heading_deg, _ = _drive_straight(profile, seed, None)
        assert abs(raw_heading_deg) > 5.0, (robot, seed, raw_heading_deg)
        assert abs(raw_heading_deg) > 2.5 * abs(heading_deg), (robot, seed, raw_heading_deg, heading_deg)


def test_uncalibrated_is_the_profiles_lines_and_a_file_is_used_as_it_is(tmp_path):
    profile = load_profile("mbot-105")
    calibration, info = board_calibration(_args(uncalibrated=True), profile)
    assert calibration is None and info == {"source": "none"}
    made, _ = board_calibration(_args(), profile)
    path = write_calibration(tmp_path / "board.toml", made)
    loaded, info = board_calibration(_args(calibration=str(path)), profile)
    assert info["source"] == "file" and info["file"] == str(path)
    board = Board(profile, 1, calibration=loaded)
    drive = board.sim.firmware.drive
    for side, line in (("left", drive.left_calibration), ("right", drive.right_calibration)):
        assert math.isclose(float(line.forward.slope), made.lines[side]["forward"].slope, rel_tol=1e-6)
        assert math.isclose(float(line.reverse.intercept), made.lines[side]["reverse"].intercept, rel_tol=1e-6)
    raw = Board(profile, 1).sim.firmware.drive.left_calibration
    assert math.isclose(float(raw.forward.slope), profile.calibration.left.forward.slope, rel_tol=1e-6)


def test_serve_says_which_calibration_on_stderr_and_in_json(tmp_path):
    def serve(*flags):
        done = subprocess.run([sys.executable, "-m", "botlab.cli", "serve", "--lcm", "memq://", "--duration", "0.05",
                               "--rate", "10", "--json", *flags], capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout), done.stderr

    summary, stderr = serve()
    assert summary["calibration"]["source"] == "self"
    assert set(summary["calibration"]["lines"]) == {"left", "right"}
    assert "the board's calibration, made by the board at start" in stderr
    assert stderr.index("serving mbot-105 on lcm memq://") < stderr.index("the board's calibration")
    summary, stderr = serve("--uncalibrated")
    assert summary["calibration"] == {"source": "none"} and "uncalibrated" in stderr
    done = subprocess.run([sys.executable, "-m", "botlab.cli", "serve", "--lcm", "memq://", "--uncalibrated",
                           "--calibration", "x.toml"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "not allowed with argument" in done.stderr
    missing = tmp_path / "none.toml"
    done = subprocess.run([sys.executable, "-m", "botlab.cli", "serve", "--lcm", "memq://", "--calibration",
                           str(missing)], capture_output=True, text=True, timeout=60)
    assert done.returncode != 0 and str(missing) in done.stderr


@pytest.mark.parametrize("robot", ["mbot-105", "mbot-26"])
def test_with_the_default_preset_the_board_drives_straight_calibrated_or_not(robot):
    """The profiles' default preset (heading-hold: the hold on the gyro,
    learnt from power-up) on the board's own VEL_CMD loop, the MBot API's
    drive(0.2, 0, 0) for 2 s: measured over seeds 1-3, self-calibrated
    -0.13 .. +0.93 deg (mbot-105), -0.85 .. +0.22 deg (mbot-26); uncalibrated
    -0.30 .. +0.18 and -0.62 .. -0.12 deg (the report's gains: up to 12.5
    deg).  Bound: issue 20's 2 deg (twice the worst)."""
    profile = load_profile(robot)
    assert profile.control.gains_preset == "heading-hold"
    for seed in SEEDS:
        calibration, info = board_calibration(_args(robot=robot, seed=seed), profile)
        assert info["source"] == "self"
        for lines, cal in (("self-calibrated", calibration), ("uncalibrated", None)):
            heading_deg, distance_m = _drive_straight(profile, seed, cal)
            assert abs(heading_deg) < 2.0, (robot, seed, lines, heading_deg)
            assert 0.37 < distance_m < 0.41, (robot, seed, lines, distance_m)
