"""botlab odometry-check: the report's odometry validation.

A 1 m straight and rotations of pi/2, pi, 3pi/2 and 2pi, driven on odometry;
odometry against ground truth, error in %.

    botlab odometry-check --robot mbot-105 --json
"""

from __future__ import annotations

import argparse

from botlab.cli.commands._common import (add_calibration_argument, add_terrain_argument, factory_for,
                                         robot_and_calibration)
from botlab.experiments.odometry_check.run import run_odometry_check

NAME = "odometry-check"
HELP = "1 m straight and rotations of pi/2..2pi: odometry against truth, in %"


def configure(parser: argparse.ArgumentParser) -> None:
    add_calibration_argument(parser)
    add_terrain_argument(parser)


def run(args: argparse.Namespace) -> dict:
    profile, calibration = robot_and_calibration(args)
    trials = run_odometry_check(factory_for(profile), profile, seed=args.seed, terrain=args.terrain,
                                calibration=calibration)
    out = {"trials": [{"kind": t.kind, "target": t.target, "odometry": t.odometry, "truth": t.truth,
                       "error_pct": t.error_pct} for t in trials]}
    if not args.json:
        for t in trials:
            unit = "m" if t.kind == "straight" else "rad"
            print(f"{t.kind:8s} {t.target:7.4f} {unit:3s}  odometry {t.odometry:8.4f}  truth {t.truth:8.4f}"
                  f"  error {t.error_pct:+.3f} %")
    return out
