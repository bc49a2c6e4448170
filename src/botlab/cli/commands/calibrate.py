"""botlab calibrate: the MBot's calibration procedure on the robot.

Polarity check, a duty sweep per wheel forward and reverse, and a
least-squares fit of duty = slope * speed + intercept per wheel and direction.
Writes the calibration file every controller reads with --calibration.  A
failed calibration never touches the previous file.  --to-board also writes
it to the FRAM of a board running botlab's image (docs/mbot.md, "botlab's
board topics").

    botlab calibrate --robot mbot-105 --out calib.toml
    botlab calibrate --robot mbot-105 --link serial:/dev/mbot_lcm --out calib.toml --to-board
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
    parser.add_argument("--to-board", action="store_true",
                        help="with --link serial:PATH to a board running botlab's image: after the file, send the "
                             "calibration (lines, polarities, wheel gains) to the board, which keeps it in its FRAM")
    parser.add_argument("--assume-polarity", action="store_true",
                        help="take the profile's motor and encoder polarities instead of checking them with the "
                             "gyro: for a board without an IMU, such as botlab's image (docs/firmware.md)")
    add_terrain_argument(parser)
    add_html_argument(parser)


def run(args: argparse.Namespace) -> dict:
    from botlab.calibration.store import write_calibration
    from botlab.errors import ExperimentFailed
    from botlab.experiments.calibrate.run import PoorFit, check_step_time, run_calibration
    from botlab.experiments.calibrate.section import calibration_metrics

    check_output_file(args.out, "--out")
    check_html_argument(args)  # a bad --html path is refused before the robot moves
    check_to_board(args)       # so is --to-board without a board to write to
    profile = load_robot(args.robot)
    check_step_time(args.step_time, profile.control_rate_hz, "--step-time")  # before the robot moves
    try:
        result = run_calibration(factory_for(profile, args), profile, seed=args.seed, terrain=args.terrain,
                                 duty_step=args.duty_step, step_s=args.step_time,
                                 assume_polarity=args.assume_polarity)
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
    if args.to_board:
        metrics = {**metrics, "to_board": to_board(args, profile, result.calibration, metrics)}
    return metrics


def check_to_board(args: argparse.Namespace) -> None:
    """--to-board needs the board's own port: the simulator has no FRAM, and
    the stock bridge (lcm) does not pass botlab's topics."""
    from botlab.mbot.link import parse_link

    if not getattr(args, "to_board", False):
        return
    spec = getattr(args, "link", "sim") or "sim"
    if parse_link(spec)[0] != "serial":
        raise ValueError(f"--to-board writes to the FRAM of a board running botlab's image, on its port: it needs "
                         f"--link serial:PATH, not --link {spec}")


def to_board(args: argparse.Namespace, profile, calibration, metrics: dict) -> dict:
    """The fitted calibration sent to the board (botlab.mbot.board_calibration);
    exit 1, the file kept, when the board did not take it."""
    from botlab.errors import ExperimentFailed
    from botlab.mbot.board_calibration import calibration_payload, wheel_gains, write_to_board
    from botlab.mbot.link import last_opened_link

    link = last_opened_link()
    if link is None:  # check_to_board let only a serial link through, which factory_for opened
        raise RuntimeError("--to-board: the link to the board is not open")
    answer = write_to_board(link, calibration_payload(calibration, profile))
    answer["gains_source"] = wheel_gains(calibration, profile)[2]
    if not answer["accepted"]:
        unchanged = ", the board was not changed" if answer["outcome"] in ("no-status", "refused") else ""
        raise ExperimentFailed(f"{answer['message']}: the calibration file was written{unchanged}",
                               {**metrics, "to_board": answer})
    if not args.json:
        print("wrote the calibration to the board's FRAM", file=sys.stderr)
    return answer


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
