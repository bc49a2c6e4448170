"""botlab umbmark: UMBmark (Borenstein & Feng 1996) on the robot (docs/umbmark.md).

A straight run for the distance scale, the bidirectional square test, its analysis
(E_max,syst, E_d, E_b), the corrections written into the calibration file as the
odometry's factors (implausible ones refused, nothing written), and the test driven
again with them.  --measured FILE and --measured-distance put your tape-measure
readings in place of the truth; on a served simulator (`botlab serve`, with or
without --firmware) --truth reads its plant's instead.

    botlab umbmark --robot mbot-26 --out calib.toml              # simulator: truth from the plant
    botlab umbmark --robot mbot-26 --calibration calib.toml      # extends calib.toml in place
    botlab umbmark --link serial:/tmp/mbot --truth /tmp/mbot.truth --out calib.toml   # a served board
"""

from __future__ import annotations

import argparse
import math
import sys

from botlab.cli.commands._common import (add_calibration_argument, add_link_arguments, add_terrain_argument,
                                         add_truth_argument, check_output_file, factory_for, progress,
                                         robot_and_calibration, truth_probe)
from botlab.experiments.umbmark.options import DEFAULT_RUNS, DEFAULT_SIDE_M, SPEED_M_S

NAME = "umbmark"
HELP = "UMBmark: bidirectional square test, E_d and E_b, corrections into the calibration file"


def configure(parser: argparse.ArgumentParser) -> None:
    from botlab.cli.commands._common import add_html_argument

    add_link_arguments(parser)
    parser.add_argument("--side", type=float, default=DEFAULT_SIDE_M,
                        help=f"side of the square in m (default {DEFAULT_SIDE_M:g}, Borenstein's)")
    parser.add_argument("--runs", type=int, default=DEFAULT_RUNS,
                        help=f"runs per direction (default {DEFAULT_RUNS})")
    parser.add_argument("--out", metavar="FILE",
                        help="calibration file to write (default: the --calibration file, extended in place)")
    from botlab.cli.commands._common import declare_output
    declare_output(parser, "--out", fallback="--calibration")
    parser.add_argument("--measured", metavar="FILE",
                        help="measured end positions (CSV direction,run,x_m,y_m; docs/umbmark.md) instead of truth")
    parser.add_argument("--measured-distance", type=float, metavar="M",
                        help="measured length of the straight run in m (start to end, straight) instead of truth")
    add_truth_argument(parser)
    parser.add_argument("--straight", type=float, metavar="M",
                        help="length of the distance-scale run in m (default: the side)")
    add_calibration_argument(parser)
    add_terrain_argument(parser)
    add_html_argument(parser)


def run(args: argparse.Namespace) -> dict:
    from botlab.calibration.store import write_calibration
    from botlab.experiments.calibrate.run import run_calibration
    from botlab.experiments.maneuvers import check_leg_fits
    from botlab.experiments.umbmark.analysis import read_measured_positions
    from botlab.experiments.umbmark.run import run_umbmark, true_corrections
    from botlab.cli.commands._common import check_html_argument, write_html_page

    out = args.out or args.calibration
    if not out:
        raise ValueError("give --out FILE (the calibration file to write) or --calibration FILE to extend")
    check_output_file(out, "--out" if args.out else "--calibration")
    check_html_argument(args)  # a bad --html path is refused before the robot moves
    if not (isinstance(args.runs, int) and args.runs >= 1):
        raise ValueError(f"--runs must be >= 1, got {args.runs}")
    if not (math.isfinite(args.side) and args.side > 0.0):
        raise ValueError(f"--side must be a positive number of metres, got {args.side}")
    if args.truth and (args.measured or args.measured_distance is not None):
        raise ValueError("--truth reads the end positions from the served plant: give it or --measured and "
                         "--measured-distance (the tape's), not both")
    # Read the measurements first: a malformed file is refused before the robot moves.
    measured = read_measured_positions(args.measured, runs=args.runs) if args.measured else None
    profile, calibration = robot_and_calibration(args)
    # before the calibration sweep: a leg too long to hold is refused at once
    check_leg_fits(profile.control_rate_hz, max(args.side, args.straight or 0.0), SPEED_M_S, "--side")
    probe = truth_probe(args)  # answering, or refused before the robot moves
    ask_distance, ask_end = None, None
    if getattr(args, "link", "sim") != "sim" and measured is None and probe is None:
        ask_distance, ask_end = tape_prompts(args)
        input("Place the robot at the start, facing +x, with room for the square, and press Enter: ")
    factory = factory_for(profile, args)
    if calibration is None:
        print("no --calibration: calibrating the motors first", file=sys.stderr)
        calibration = run_calibration(factory, profile, seed=args.seed, terrain=args.terrain).calibration
    with progress(f"UMBmark on {profile.name}") as update:
        result = run_umbmark(factory, profile, calibration, side_m=args.side, runs=args.runs, seed=args.seed,
                             terrain=args.terrain, straight_m=args.straight, measured=measured,
                             measured_distance_m=args.measured_distance,
                             measured_source=f"measured: {args.measured}" if args.measured else "",
                             progress=update, ask_distance=ask_distance, ask_end=ask_end, probe=probe)
    path = write_calibration(out, result.calibration)
    report = result.as_dict()
    report["calibration"] = str(path)
    if result.straight.robot_has_truth:
        truth = true_corrections(profile, calibration.odometry)
        report["true_e_d"], report["true_e_b"] = truth["e_d"], truth["e_b"]
    if not args.json:
        print_summary(report)
    print(f"wrote {path}", file=sys.stderr)
    if args.html:
        from botlab.experiments.registry import UMBMARK
        from botlab.experiments.umbmark.section import umbmark_section

        truths = {profile.name: truth} if result.straight.robot_has_truth else {}
        write_html_page(args, profile, [umbmark_section(UMBMARK, [result], truths)])
    return report


def tape_prompts(args: argparse.Namespace):
    """On a real robot the end positions come from a tape measure: asked for
    on the terminal after each run (or read from --measured FILE)."""
    if not sys.stdin.isatty():
        raise ValueError("on a real robot UMBmark needs the tape-measured end positions: give --measured FILE "
                         "(and --measured-distance M), or run it in a terminal to be asked after each run; a "
                         "served simulator's plant answers --truth PATH.truth")

    def number_pair(prompt: str) -> tuple[float, float]:
        while True:
            fields = input(prompt).replace(",", " ").split()
            try:
                values = [float(f) for f in fields]
            except ValueError:
                values = []
            if len(values) == 2 and all(math.isfinite(v) for v in values):
                return values[0], values[1]
            print("  two numbers in metres, e.g. 0.012 -0.034", file=sys.stderr)

    def ask_distance() -> float:
        if args.measured_distance is not None:
            return float(args.measured_distance)
        while True:
            text = input("Straight run done. Its length, start to end, by tape (m): ")
            try:
                value = float(text)
            except ValueError:
                value = math.nan
            if math.isfinite(value) and value > 0.0:
                input("Put the robot back at the start, facing +x, and press Enter: ")
                return value
            print("  a positive number of metres", file=sys.stderr)

    def ask_end(direction: str, run: int) -> tuple[float, float]:
        x, y = number_pair(f"{direction.upper()} run {run + 1} of {args.runs} done. The robot's centre from the "
                           f"start point, x forward and y left of the start heading (m): x y? ")
        input("Put the robot back at the start, facing +x, and press Enter: ")
        return x, y

    return ask_distance, ask_end


def print_summary(r: dict) -> None:
    after = r["emax_syst_after_m"]
    print(f"UMBmark, {r['runs']} runs per direction, {r['side_m']:g} m square ({r['source']} end positions)")
    print(f"  centroid CW  before ({r['centroid_cw_before_m'][0]:+.4f}, {r['centroid_cw_before_m'][1]:+.4f}) m")
    print(f"  centroid CCW before ({r['centroid_ccw_before_m'][0]:+.4f}, {r['centroid_ccw_before_m'][1]:+.4f}) m")
    print(f"  Type A {r['type_a_deg']:+.3f} deg per corner, Type B {r['type_b_deg']:+.3f} deg per leg")
    print(f"  E_d = {r['e_d']:.6f}   E_b = {r['e_b']:.6f}   distance scale x {r['distance_scale']:.6f}")
    print(f"  E_max,syst before {r['emax_syst_before_m']:.4f} m, after "
          + ("(not measured)" if after is None else f"{after:.4f} m ({r['improvement']:.0f} x smaller)"))
