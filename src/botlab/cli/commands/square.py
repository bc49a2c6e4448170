"""botlab square: the report's dead-reckoning square, timed.

    botlab square --robot mbot-105 --side 1.0 --json
"""

from __future__ import annotations

import argparse
import math

from botlab.cli.commands._common import (add_calibration_argument, add_link_arguments, add_terrain_argument,
                                         factory_for, robot_and_calibration)
from botlab.names import add_choice_argument
from botlab.core.enums import HEADING_SOURCES

NAME = "square"
HELP = "drive a square on odometry: end pose against the start, odometry against truth"


def configure(parser: argparse.ArgumentParser) -> None:
    from botlab.cli.commands._common import add_html_argument

    add_link_arguments(parser)
    parser.add_argument("--side", type=float, default=1.0, help="side of the square in m (default 1.0)")
    parser.add_argument("--speed", type=float, default=0.25, help="speed on the legs in m/s (default 0.25)")
    add_choice_argument(parser, "--heading", HEADING_SOURCES, default=None,
                        help="heading source of the firmware (default: the profile's)")
    add_calibration_argument(parser)
    add_terrain_argument(parser)
    add_html_argument(parser)


def run(args: argparse.Namespace) -> dict:
    from botlab.cli.commands._common import check_html_argument, write_html_page
    from botlab.experiments.square.run import run_square

    check_html_argument(args)  # a bad --html path is refused before the robot moves
    if not (math.isfinite(args.side) and args.side > 0.0):
        raise ValueError(f"--side must be a positive number of metres, got {args.side}")
    profile, calibration = robot_and_calibration(args)
    result = run_square(factory_for(profile, args), profile, side_m=args.side, seed=args.seed, terrain=args.terrain,
                        calibration=calibration, speed_m_s=args.speed, heading_source=args.heading)
    out = result.as_dict()
    if not args.json:
        for key, value in out.items():
            print(f"{key:40s} {value if value is None else round(value, 5)}")
    if args.html:
        from botlab.experiments.registry import SQUARE
        from botlab.experiments.square.section import square_section

        write_html_page(args, profile, [square_section(SQUARE, result)])
    return out
