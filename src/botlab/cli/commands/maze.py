"""botlab maze: drive from S to G through a maze in the simulator with walls,
the core's path follower steering on the robot's own odometry.

    botlab maze --robot mbot-105 --world botlab --controller pursuit --limits fast --calibrate --json
    botlab maze --world my-maze.txt --controller turn-drive --speed 0.4 --turn-rate 2.0 --calibration cal.toml

Reports completed, time_s, collisions, max_cross_track_m, rms_cross_track_m
(true path against the planned path) and final_position_error_m (true
distance from the centre of G when the run ends); docs/maze.md.  A run
that does not complete exits with status 1 (its JSON is still printed).  The
follower steers by odometry: without odometry factors in the calibration
(UMBmark) the shipped robots' odometry drifts 15-35 cm over a maze, so pass
a calibration that has them, or --calibrate.
"""

from __future__ import annotations

import argparse
import sys

from botlab.cli.commands._common import (add_calibration_argument, add_link_arguments, factory_for,
                                         robot_and_calibration)
from botlab.core.enums import PATH_CONTROLLER_SHORT_NAMES as CONTROLLER_NAMES, PATH_SPEEDS as SPEEDS
from botlab.experiments.maze.options import DEFAULT_TIMEOUT_S, shipped_worlds
from botlab.names import add_choice_argument

NAME = "maze"
HELP = "drive a maze from S to G with the path follower: completion, time, collisions, cross-track, final error"


def configure(parser: argparse.ArgumentParser) -> None:
    from botlab.cli.commands._common import add_html_argument

    add_link_arguments(parser)
    parser.add_argument("--world", default="botlab", metavar="NAME|FILE",
                        help=f"a shipped maze ({', '.join(shipped_worlds())}) or a maze file (default: botlab)")
    add_choice_argument(parser, "--controller", tuple(CONTROLLER_NAMES), default="pursuit",
                        help="turn-drive (turn in place, then drive) or pursuit (regulated pure pursuit); "
                             "default: pursuit")
    add_choice_argument(parser, "--limits", SPEEDS, default=None,
                        help="the report's limits: slow 0.2 m/s, pi/4 rad/s; fast 0.8 m/s, pi rad/s (default: slow)")
    parser.add_argument("--speed", type=_speed, default=None, metavar="M_S",
                        help="speed limit in m/s, overriding the limits' (as --speed everywhere: a speed in m/s)")
    parser.add_argument("--turn-rate", type=float, default=None, metavar="RAD_S",
                        help="turn-rate limit in rad/s, overriding the limits'")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                        help=f"give up after this many seconds (default {DEFAULT_TIMEOUT_S:g})")
    add_calibration_argument(parser)
    parser.add_argument("--calibrate", action="store_true",
                        help="calibrate first: wheel lines (as botlab calibrate, unless --calibration gives "
                             "them) and, in the simulator, odometry factors by UMBmark (unless the calibration "
                             "has them; on a link UMBmark needs measured end positions: botlab umbmark)")
    add_html_argument(parser)


def _speed(text: str) -> float | str:
    """m/s; the words slow and fast (this flag's meaning before --limits)
    are still read as the limits, so that older scripts keep working."""
    if text.strip().lower() in SPEEDS:
        return text.strip().lower()
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a speed in m/s, got {text!r} (the presets are --limits "
                                         f"{'|'.join(SPEEDS)})") from None


def _limits_and_speed(args: argparse.Namespace) -> tuple[str, float | None]:
    if isinstance(args.speed, str):
        if args.limits is not None and args.limits != args.speed:
            raise ValueError(f"--speed {args.speed} and --limits {args.limits} disagree; give --limits only")
        print(f"botlab maze: note: --speed {args.speed} is read as --limits {args.speed}; --speed takes m/s",
              file=sys.stderr)
        return args.speed, None
    return args.limits or "slow", args.speed


def run(args: argparse.Namespace) -> dict:
    from botlab.errors import ExperimentFailed
    from botlab.experiments.maze.run import run_maze
    from botlab.experiments.maze.world import load_maze
    from botlab.experiments.umbmark.run import has_odometry_factors, umbmark_calibration
    from botlab.cli.commands._common import view_note
    from botlab.cli.commands._common import check_html_argument, write_html_page

    check_html_argument(args)  # a bad --html path is refused before the robot moves
    limits, speed_m_s = _limits_and_speed(args)
    profile, calibration = robot_and_calibration(args)
    maze = load_maze(args.world)  # unknown names list the shipped ones; malformed files name line and column
    factory = factory_for(profile, args)
    if args.calibrate:
        if calibration is None:
            from botlab.experiments.calibrate.run import run_calibration

            print("calibrating the wheel lines ...", file=sys.stderr, flush=True)
            view_note(args, "info", "calibrating the wheel lines")
            calibration = run_calibration(factory, profile, seed=args.seed).calibration
        if not has_odometry_factors(calibration) and getattr(args, "link", "sim") != "sim":
            # UMBmark needs each run's true end position, which a link's robot does not know
            print("botlab maze: note: --calibrate on a link calibrates the wheel lines only: UMBmark needs the "
                  "tape-measured end positions (botlab umbmark --link ... --measured FILE)", file=sys.stderr,
                  flush=True)
        elif not has_odometry_factors(calibration):
            print("measuring the odometry factors (UMBmark in the simulator) ...", file=sys.stderr, flush=True)
            view_note(args, "info", "measuring the odometry factors (UMBmark)")
            calibration = umbmark_calibration(factory, profile, calibration, seed=args.seed)
    if not has_odometry_factors(calibration):
        print("botlab maze: note: no odometry factors in the calibration: the odometry the follower steers by "
              "drifts (docs/maze.md); pass --calibrate or a calibration from botlab umbmark",
              file=sys.stderr, flush=True)
        view_note(args, "warning", "no odometry factors in the calibration: the odometry drifts")
    result = run_maze(factory, profile, maze, args.controller, limits, vmax_m_s=speed_m_s,
                      wmax_rad_s=args.turn_rate, seed=args.seed, calibration=calibration, timeout_s=args.timeout)
    out = result.as_dict()
    if not args.json:
        for key, value in out.items():
            shown = round(value, 5) if isinstance(value, float) else value
            print(f"{key:28s} {shown}")
    if args.html:  # a run that misses its goal gets its picture too
        from botlab.experiments.maze.section import maze_section
        from botlab.experiments.registry import MAZE

        write_html_page(args, profile, [maze_section(MAZE, [result], figure_robot=profile.name,
                                                     figure_maze=result.maze)])
    if not result.completed:
        why = "aborted by the follower" if result.aborted else (
            f"timed out after {args.timeout:g} s" if result.timed_out else f"{result.collisions} collisions")
        view_note(args, "error", f"the maze run did not complete ({why})")
        raise ExperimentFailed(f"the run did not complete ({why})", out)
    return out
