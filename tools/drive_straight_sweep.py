"""Drive straight: the heading change and cross-track offset of a 1 m straight
step, per robot, speed, terrain and calibration, for a set of drive gains
(docs/core.md, "Heading hold"; docs/lab.md, "Driving straight").

    .venv/bin/python tools/drive_straight_sweep.py                        # the default preset vs the report's
    .venv/bin/python tools/drive_straight_sweep.py --sweep                # the grid the default was chosen on
    .venv/bin/python tools/drive_straight_sweep.py --seeds 1 2 3 --json out.json

The robots: the shipped profiles on their own (uncalibrated) lines, the same
with a calibration made on the mat, and mbot-105 with another +-5 % slope
mismatch between its true motors and those lines (left slopes x1.05, right
x0.95, and the mirror).  Every figure is on the simulator's true pose; a
preset with a heading hold runs it on the gyro (firmware heading_hold_gyro,
as botlab.robot.config sets it).
"""

from __future__ import annotations

import argparse
import copy
import itertools
import json
import math
import sys
from dataclasses import dataclass, replace

from botlab.atomic import atomic_write_text
from botlab.calibration.lines import DIRECTIONS
from botlab.core.drive import DriveGains, preset_gains
from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.step.run import run_step
from botlab.robot.profile import RobotProfile, load_profile, parse_profile
from botlab.sim.robot import sim_robot_factory
from botlab.tomlkeys import load_toml

SPEEDS_M_S = (0.2, 0.5)
TERRAINS = ("mat", "sand")
DISTANCE_M = 1.0


def slope_mismatched(name: str, left_scale: float, right_scale: float) -> RobotProfile:
    """The shipped profile `name` with its true motor slopes scaled (its
    believed lines unchanged): another mismatch of the feed-forward."""
    base = load_profile(name)
    data = copy.deepcopy(load_toml(base.path))
    for side, scale in (("left", left_scale), ("right", right_scale)):
        for direction in DIRECTIONS:
            data["plant"]["motor"][side][direction]["slope"] *= scale
    data["name"] = f"{name} slopes x{left_scale:g}/x{right_scale:g}"
    return parse_profile(base.path, data)


def robots() -> dict[str, RobotProfile]:
    return {"mbot-105": load_profile("mbot-105"), "mbot-26": load_profile("mbot-26"),
            "mbot-105 +5/-5 %": slope_mismatched("mbot-105", 1.05, 0.95),
            "mbot-105 -5/+5 %": slope_mismatched("mbot-105", 0.95, 1.05)}


@dataclass(frozen=True)
class Drift:
    robot: str
    calibrated: bool
    speed_m_s: float
    terrain: str
    seed: int
    heading_deg: float
    cross_track_m: float
    distance_m: float


def drive_straight(profile: RobotProfile, label: str, calibration, speed_m_s: float, terrain: str, seed: int,
                   gains: DriveGains, controller: str = "frame-advanced") -> Drift:
    result = run_step(sim_robot_factory(profile), profile, controller, vx_m_s=speed_m_s,
                      duration_s=DISTANCE_M / speed_m_s, seed=seed, terrain=terrain, calibration=calibration,
                      gains=gains)
    c = result.telemetry.columns
    distance = float(math.hypot(c["x_m"][-1] - c["x_m"][0], c["y_m"][-1] - c["y_m"][0]))
    return Drift(label, calibration is not None, speed_m_s, terrain, seed,
                 math.degrees(result.drift.heading_change_rad), result.drift.cross_track_m, distance)


def calibrations(profiles: dict[str, RobotProfile], seed: int) -> dict[str, object]:
    """A mat calibration of each shipped robot (as `botlab calibrate` makes it)."""
    return {name: run_calibration(sim_robot_factory(profiles[name]), profiles[name], seed=seed).calibration
            for name in ("mbot-105", "mbot-26")}


def sweep_drifts(gains: DriveGains, seeds, profiles, cals, calibrated=(False, True)) -> list[Drift]:
    out = []
    for (label, profile), speed, terrain, seed, cal in itertools.product(profiles.items(), SPEEDS_M_S, TERRAINS,
                                                                         seeds, calibrated):
        if cal and label not in cals:
            continue
        out.append(drive_straight(profile, label, cals[label] if cal else None, speed, terrain, seed, gains))
    return out


def worst(drifts: list[Drift]) -> tuple[float, float]:
    return (max(abs(d.heading_deg) for d in drifts), max(abs(d.cross_track_m) for d in drifts))


def with_hold(base: DriveGains, wheel_kp: float, wheel_ki: float, heading_kp: float, heading_ki: float,
              limit_rad: float) -> DriveGains:
    wheel = replace(base.left_wheel, kp=wheel_kp, ki=wheel_ki)
    return replace(base, left_wheel=wheel, right_wheel=wheel,
                   heading=replace(base.heading, kp=heading_kp, ki=heading_ki, error_limit_rad=limit_rad))


def table(drifts: list[Drift]) -> str:
    lines = ["| robot | lines | speed (m/s) | terrain | heading (deg) | cross-track (cm) |", "|---|---|---|---|---|---|"]
    keyed: dict[tuple, list[Drift]] = {}
    for d in drifts:
        keyed.setdefault((d.robot, d.calibrated, d.speed_m_s, d.terrain), []).append(d)
    for (robot, cal, speed, terrain), ds in keyed.items():
        h = [d.heading_deg for d in ds]
        y = [100.0 * d.cross_track_m for d in ds]
        span = (lambda v: f"{v[0]:+.2f}" if len(v) == 1 else f"{min(v):+.2f} .. {max(v):+.2f}")
        lines.append(f"| {robot} | {'calibrated' if cal else 'own'} | {speed:g} | {terrain} | {span(h)} | {span(y)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1])
    parser.add_argument("--sweep", action="store_true", help="the grid of wheel and heading gains")
    parser.add_argument("--json", help="write every run's figures here")
    args = parser.parse_args(argv)
    profiles = robots()
    cals = calibrations(profiles, seed=args.seeds[0])
    results: dict[str, list[Drift]] = {}
    if args.sweep:
        base = preset_gains("heading-hold")
        # (wheel kp, wheel ki, heading kp, heading ki, error limit rad), on the
        # gyro's rate with turn priority: the points measured when heading-hold
        # was chosen (docs/core.md, "Heading hold"; the preset is 1.2, 16, 20, 100, 0.1)
        grid = [(1.2, 4, 5, 20, 0.1), (1.2, 4, 10, 40, 0.1), (1.2, 4, 20, 100, 0.1), (1.2, 12, 20, 100, 0.1),
                (1.2, 16, 20, 100, 0.1), (1.2, 16, 15, 60, 0.1), (1.2, 16, 25, 150, 0.1), (1.5, 16, 20, 100, 0.1),
                (2.0, 16, 20, 100, 0.1), (2.0, 16, 25, 150, 0.1), (2.0, 20, 20, 100, 0.1), (3.0, 30, 20, 100, 0.1)]
        for wheel_kp, wheel_ki, heading_kp, heading_ki, limit in grid:
            gains = with_hold(base, wheel_kp, wheel_ki, heading_kp, heading_ki, limit)
            drifts = sweep_drifts(gains, args.seeds, profiles, cals, calibrated=(False,))
            h, y = worst(drifts)
            key = f"wheel kp {wheel_kp:g} ki {wheel_ki:g}, heading kp {heading_kp:g} ki {heading_ki:g} limit {limit:g} rad"
            results[key] = drifts
            print(f"{key}: worst heading {h:.2f} deg, cross-track {100 * y:.2f} cm", file=sys.stderr)
    else:
        for preset in ("frame-advanced", "heading-hold"):
            drifts = sweep_drifts(preset_gains(preset), args.seeds, profiles, cals)
            results[preset] = drifts
            h, y = worst(drifts)
            print(f"## {preset}: worst heading {h:.2f} deg, cross-track {100 * y:.2f} cm\n\n{table(drifts)}\n")
    if args.json:
        atomic_write_text(args.json, json.dumps({k: [d.__dict__ for d in v] for k, v in results.items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
