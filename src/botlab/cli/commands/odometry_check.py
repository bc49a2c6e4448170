"""botlab odometry-check: the report's odometry validation.

A 1 m straight and rotations of pi/2, pi, 3pi/2 and 2pi, driven on odometry;
odometry against ground truth, error in %.

    botlab odometry-check --robot mbot-105 --json
"""

from __future__ import annotations

import argparse
import math
import sys

from botlab.cli.commands._common import (add_calibration_argument, add_link_arguments, add_terrain_argument,
                                         factory_for, robot_and_calibration)

NAME = "odometry-check"
HELP = "1 m straight and rotations of pi/2..2pi: odometry against truth, in %"


def configure(parser: argparse.ArgumentParser) -> None:
    from botlab.cli.commands._common import add_html_argument

    add_link_arguments(parser)
    add_calibration_argument(parser)
    add_terrain_argument(parser)
    add_html_argument(parser)


def hand_measure(kind: str, target: float, odometry: float) -> float:
    """On a real robot: the displacement measured by hand, asked on the terminal."""
    what = ("distance, start to end, by tape (m)" if kind == "straight"
            else "rotation, counter-clockwise positive, by protractor (degrees)")
    while True:
        text = input(f"{kind} of {target:g} {'m' if kind == 'straight' else 'rad'} done (odometry: {odometry:.4f}). "
                     f"Measured {what}: ")
        try:
            value = float(text)
        except ValueError:
            continue
        if math.isfinite(value):
            input("Put the robot back at the start and press Enter: ")
            return value if kind == "straight" else math.radians(value)


def run(args: argparse.Namespace) -> dict:
    from botlab.cli.commands._common import check_html_argument, write_html_page
    from botlab.experiments.odometry_check.run import run_odometry_check

    check_html_argument(args)  # a bad --html path is refused before the robot moves
    profile, calibration = robot_and_calibration(args)
    measure = hand_measure if getattr(args, "link", "sim") != "sim" and sys.stdin.isatty() else None
    trials = run_odometry_check(factory_for(profile, args), profile, seed=args.seed, terrain=args.terrain,
                                calibration=calibration, measure=measure)
    out = {"trials": [{"kind": t.kind, "target": t.target, "odometry": t.odometry, "truth": t.truth,
                       "error_pct": t.error_pct} for t in trials]}
    if not args.json:
        for t in trials:
            unit = "m" if t.kind == "straight" else "rad"
            truth = "(not measured)" if t.truth is None else f"truth {t.truth:8.4f}  error {t.error_pct:+.3f} %"
            print(f"{t.kind:8s} {t.target:7.4f} {unit:3s}  odometry {t.odometry:8.4f}  {truth}")
    if args.html:
        from botlab.experiments.odometry_check.section import odometry_section
        from botlab.experiments.registry import ODOMETRY

        write_html_page(args, profile, [odometry_section(ODOMETRY, trials)])
    return out
