"""botlab lab: every experiment of the report, one report.

    botlab lab --robot mbot-105 --out report
    botlab lab --robot mbot-105 --link serial:/tmp/mbot --out report    # a board, or `botlab serve [--firmware]`
    botlab lab --robot mbot-105 --link serial:/tmp/mbot --truth /tmp/mbot.truth --out report   # served: UMBmark too

Writes OUT/index.html (one self-contained page), OUT/metrics.json and the run
data to re-render it (`botlab report --from OUT`).  The directory is written
to a temporary name and renamed: an interrupted lab leaves no half report.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from botlab.cli.commands._common import add_calibration_argument, add_link_arguments, add_truth_argument, \
    check_output_directory, factory_for, progress, robot_and_calibration, truth_probe, view_session

NAME = "lab"
HELP = "run every experiment and write the report (index.html, metrics.json)"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="report", metavar="DIR", help="report directory (default: report)")
    from botlab.cli.commands._common import declare_output
    declare_output(parser, "--out", kind="directory")
    add_calibration_argument(parser)
    parser.add_argument("--assume-polarity", action="store_true",
                        help="calibrate with the profile's polarities, not the gyro's check: for a board without "
                             "an IMU, such as botlab's image (docs/firmware.md)")
    add_link_arguments(parser)
    add_truth_argument(parser)


def print_summary(run_data) -> None:
    """A few headline figures on stdout; the page has them all."""
    from botlab.experiments.registry import FRAME, ODOMETRY, SQUARE

    print(f"botlab lab on {run_data.meta['robot']} (seed {run_data.meta['seed']})")
    for section in run_data.sections:
        if section.status != "done":
            print(f"  {section.title}: {section.status.replace('_', ' ')}")
            continue
        m = section.metrics
        if section.key == FRAME.key and "frame-advanced:v=0.5" in m:
            s = m["frame-advanced:v=0.5"]
            print(f"  frame-advanced 0.5 m/s step: settling {s['settling_time_s']:.3f} s, overshoot "
                  f"{s['overshoot_pct']:.2f} %, steady-state error {s['steady_state_error']:+.4f} m/s")
        elif section.key == ODOMETRY.key:
            for key, t in m.items():
                print(f"  odometry {key}: error {_figure(t.get('error_pct'), '+.3f', '%')}")
        elif section.key == SQUARE.key:
            print(f"  1 m square: {m['time_s']:.1f} s, true end position error "
                  f"{_figure(m.get('true_end_position_error_m'), '.3f', 'm')}")
        else:
            print(f"  {section.title}: done")


def _figure(value, spec: str, unit: str) -> str:
    """A figure, or why there is none: a robot on a link has no truth to measure against."""
    return "not measured (no truth on the link)" if value is None else f"{value:{spec}} {unit}"


def run(args: argparse.Namespace) -> dict:
    from botlab.errors import ExperimentFailed
    from botlab.experiments.lab import LabContext, run_lab
    from botlab.report import metrics_document, write_report
    from botlab.report.write import check_replaceable

    check_output_directory(args.out, "--out")
    check_replaceable(Path(args.out))  # before a 35 s run, not after it
    profile, calibration = robot_and_calibration(args)
    view = view_session(args)  # --mcap, --live: every robot of every section, one timeline
    probe = truth_probe(args)  # a served plant's truth for UMBmark: answering, or refused now
    if args.link != "sim":
        # one link for the whole lab, opened once: its sections drive its one robot
        factory = factory_for(profile, args)
        ctx = LabContext(profile=profile, factory=lambda p: factory, seed=args.seed, calibration=calibration,
                         link=args.link, assume_polarity=args.assume_polarity, truth=probe)
    else:
        ctx = LabContext(profile=profile, factory=lambda p: factory_for(p, args), seed=args.seed,
                         calibration=calibration, assume_polarity=args.assume_polarity)
    with progress(f"lab on {profile.name}", view=view) as update:
        run_data, extra = run_lab(ctx, ["botlab", *sys.argv[1:]], update)
    failed = [s for s in run_data.sections if s.status == "failed"]
    if failed and len(failed) == len(run_data.sections):
        # nothing worth a page: the previous report (and its calibration) stays
        first = failed[0].paragraphs[0] if failed[0].paragraphs else ""
        raise RuntimeError(f"every section failed, so nothing was written and {args.out} is as it was; "
                           f"the first, {failed[0].key}: {first}")
    index = write_report(run_data, args.out, extra_files=extra)
    if not args.json:
        print_summary(run_data)
    print(f"wrote {index}", file=sys.stderr)
    if failed:
        raise ExperimentFailed(f"sections failed: {', '.join(s.key for s in failed)} (see {index})",
                               metrics_document(run_data))
    return metrics_document(run_data)
