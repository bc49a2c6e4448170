"""botlab calibrate: the MBot's calibration procedure on the robot.

Polarity check, a duty sweep per wheel forward and reverse, and a
least-squares fit of duty = slope * speed + intercept per wheel and direction.
Writes the calibration file every controller reads with --calibration.  A
failed calibration never touches the previous file.

    botlab calibrate --robot mbot-105 --out calib.toml
"""

from __future__ import annotations

import argparse
import sys

from botlab.cli.commands._common import (add_link_arguments, add_terrain_argument, check_output_file, factory_for,
                                         load_robot)

NAME = "calibrate"
HELP = "calibrate the motors: polarity, duty sweep, line fit; writes a calibration file"


def configure(parser: argparse.ArgumentParser) -> None:
    add_link_arguments(parser)
    parser.add_argument("--out", required=True, metavar="FILE", help="calibration file to write (TOML)")
    parser.add_argument("--duty-step", type=float, default=0.05, help="duty increment of the sweep (default 0.05)")
    parser.add_argument("--step-time", type=float, default=0.5, help="seconds per duty step (default 0.5)")
    add_terrain_argument(parser)


def run(args: argparse.Namespace) -> dict:
    from botlab.calibration.store import write_calibration
    from botlab.experiments.calibrate.run import run_calibration
    from botlab.experiments.calibrate.section import calibration_metrics

    check_output_file(args.out, "--out")
    profile = load_robot(args.robot)
    result = run_calibration(factory_for(profile, args), profile, seed=args.seed, terrain=args.terrain,
                             duty_step=args.duty_step, step_s=args.step_time)
    path = write_calibration(args.out, result.calibration)
    metrics = calibration_metrics(result)
    if not args.json:
        for side, directions in metrics.items():
            for direction, line in directions.items():
                print(f"{side:5s} {direction:7s} duty = {line['slope']:.4f} * speed {line['intercept']:+.4f}"
                      f"   (r2 {line['r2']:.4f})")
        print(f"wrote {path}", file=sys.stderr)
    return metrics
