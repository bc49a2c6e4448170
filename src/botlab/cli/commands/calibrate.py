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

from botlab.cli.commands._common import (add_html_argument, add_link_arguments, add_terrain_argument,
                                         check_html_argument, check_output_file, declare_output, factory_for,
                                         load_robot, write_html_page)

NAME = "calibrate"
HELP = "calibrate the motors: polarity, duty sweep, line fit; writes a calibration file"


def configure(parser: argparse.ArgumentParser) -> None:
    add_link_arguments(parser)
    parser.add_argument("--out", required=True, metavar="FILE", help="calibration file to write (TOML)")
    declare_output(parser, "--out")
    parser.add_argument("--duty-step", type=float, default=0.05, help="duty increment of the sweep (default 0.05)")
    parser.add_argument("--step-time", type=float, default=0.5, help="seconds per duty step (default 0.5)")
    add_terrain_argument(parser)
    add_html_argument(parser)


def run(args: argparse.Namespace) -> dict:
    from botlab.calibration.store import write_calibration
    from botlab.errors import ExperimentFailed
    from botlab.experiments.calibrate.run import PoorFit, check_step_time, run_calibration
    from botlab.experiments.calibrate.section import calibration_metrics

    check_output_file(args.out, "--out")
    check_html_argument(args)  # a bad --html path is refused before the robot moves
    profile = load_robot(args.robot)
    check_step_time(args.step_time, profile.control_rate_hz, "--step-time")  # before the robot moves
    try:
        result = run_calibration(factory_for(profile, args), profile, seed=args.seed, terrain=args.terrain,
                                 duty_step=args.duty_step, step_s=args.step_time)
    except PoorFit as poor:  # exit 1, the lines in --json, no file (docs/calibration.md, "Fit quality")
        raise ExperimentFailed(str(poor), calibration_metrics(poor.run)) from None
    path = write_calibration(args.out, result.calibration)
    metrics = calibration_metrics(result)
    if not args.json:
        for side, directions in metrics.items():
            for direction, line in directions.items():
                print(f"{side:5s} {direction:7s} duty = {line['slope']:.4f} * speed {line['intercept']:+.4f}"
                      f"   (r2 {line['r2']:.4f})")
        print(f"wrote {path}", file=sys.stderr)
    if args.html:
        write_html_page(args, profile, [calibrate_page_section(args, profile, result)])
    return metrics


def calibrate_page_section(args: argparse.Namespace, profile, result):
    """--html: the lab's calibration section for this one robot, and how this
    run's sweep was made.  The profile's [plant] lines are the truth only on
    the simulator: on a link the table shows the fitted lines alone."""
    from botlab.experiments.calibrate.section import calibration_section
    from botlab.experiments.registry import CALIBRATE

    truths = {profile.name: profile.plant_motors} if "x_m" in result.telemetry else {}
    section = calibration_section(CALIBRATE, {profile.name: result}, truths)
    link = getattr(args, "link", "sim") or "sim"
    section.paragraphs.append(f"This run: {profile.name} on {'the simulator' if link == 'sim' else link}, "
                              f"terrain {args.terrain}, duty step {args.duty_step:g}, {args.step_time:g} s per "
                              f"step, seed {args.seed}; written to {args.out}.")
    return section
