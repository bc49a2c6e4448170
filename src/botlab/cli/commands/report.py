"""botlab report: draw a saved lab run's page again, or a real robot's LCM log's.

    botlab report --from report                       # re-render, without re-running anything
    botlab report --from-lcmlog run.lcm --robot mbot-105 --out report

--from DIR re-renders DIR/run.json and DIR/arrays.npz (written by `botlab lab`)
into DIR, or into a new report directory under --out.  --from-lcmlog FILE draws
an lcm-logger file of the MBot's channels, refusing a truncated or corrupt one
(naming the byte offset; nothing written); --mcap FILE converts it for Foxglove.
docs/report.md, "Re-rendering" and "A real robot's run"."""

from __future__ import annotations

import argparse
import sys

NAME = "report"
HELP = "re-render a saved run's report page (index.html, metrics.json), or draw one from an MBot's LCM log"
EXPERIMENT = False


def configure(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--from", dest="source", metavar="DIR",
                        help="directory of a saved run (holds run.json and arrays.npz)")
    source.add_argument("--from-lcmlog", dest="lcmlog", metavar="FILE",
                        help="an lcm-logger file of an MBot's channels: its wheel speeds, duties, body velocity, "
                             "odometry path, IMU and the metrics of every step it holds")
    parser.add_argument("--out", metavar="DIR2", default=None,
                        help="write the report here instead (default: with --from, in place, into DIR; with "
                             "--from-lcmlog, report)")
    parser.add_argument("--robot", default=None, metavar="NAME|PATH",
                        help="with --from-lcmlog: the robot's profile, for its wheel radius and motor polarities "
                             "(default: mbot-105)")
    parser.add_argument("--mcap", metavar="FILE", default=None,
                        help="with --from-lcmlog: also convert the log to MCAP for Foxglove")
    from botlab.cli.commands._common import declare_output
    declare_output(parser, "--out", kind="directory")
    declare_output(parser, "--mcap")
    parser.add_argument("--json", action="store_true",
                        help='print one JSON object: {"index", "sections", "figures"}')


def _mcap_writer():
    """botlab.view.lcmlog.McapStream(log, path, profile), where this botlab has it."""
    import importlib
    import importlib.util

    try:
        found = importlib.util.find_spec("botlab.view.lcmlog") is not None
    except ModuleNotFoundError:  # no botlab.view package at all
        found = False
    if not found:
        raise ValueError("--mcap: not available in this botlab (the MCAP writer, botlab.view.lcmlog, is not "
                         "installed); nothing was read or written")
    return importlib.import_module("botlab.view.lcmlog").McapStream


#: --from-lcmlog names this many of a log's clock jumps back on stderr, then counts the rest.
MAX_JUMP_WARNINGS = 5


def _warn_time_jumps(log) -> None:
    """Each time the logger's clock went back: a warning naming the event (the rule: docs/report.md)."""
    for jump in log.time_jumps[:MAX_JUMP_WARNINGS]:
        print(f"botlab report: warning: {jump.describe(log.path)}", file=sys.stderr)
    if len(log.time_jumps) > MAX_JUMP_WARNINGS:
        print(f"botlab report: warning: {log.path}: the clock went back {len(log.time_jumps)} times in all "
              f"(by {sum(j.back_s for j in log.time_jumps):.6f} s); the page's log section lists them",
              file=sys.stderr)


def _from_lcmlog(args: argparse.Namespace) -> tuple:
    from datetime import datetime, timezone
    from pathlib import Path

    from botlab.cli.commands._common import check_apart, check_output_directory, check_output_file, load_robot
    from botlab.report import RunData, new_meta, write_report
    from botlab.report.lcmlog import lcmlog_sections, scan_lcmlog
    from botlab.report.write import check_replaceable

    out = args.out or "report"
    check_output_directory(out, "--out")
    check_replaceable(Path(out))
    mcap_stream = None
    if args.mcap:
        mcap_stream = _mcap_writer()
        check_output_file(args.mcap, "--mcap")
        # --out's default (report) is not seen by the CLI's check: the MCAP, finished
        # first, must not be inside the directory swapped in after it
        check_apart(("--out", out, "directory"), ("--mcap", args.mcap, "file"))
    profile = load_robot(args.robot or "mbot-105")
    # two readings, so that memory does not grow with the log (docs/report.md, "A long log"): the
    # scan refuses a truncated or corrupt log before anything is written; the second feeds the page and the MCAP
    log = scan_lcmlog(args.lcmlog)
    _warn_time_jumps(log)
    mcap = mcap_stream(log, args.mcap, profile=profile) if mcap_stream is not None else None  # may refuse the log
    try:
        sections = lcmlog_sections(log, profile, also=[mcap] if mcap is not None else [])
        if mcap is not None:
            mcap.close()
    except BaseException:
        if mcap is not None:
            mcap.discard()
        raise
    if mcap is not None:
        print(f"wrote {args.mcap}", file=sys.stderr)
    # the log's own date (its first event's), so that the same log draws the same page
    start = datetime.fromtimestamp(log.start_utime / 1e6, tz=timezone.utc)
    meta = new_meta(profile.name, profile.path, 0, ["botlab", *sys.argv[1:]], now=start)
    meta.update(seed=None, title=f"botlab report: LCM log {log.path.name}",
                source=f"{log.path} (lcm-logger file, {log.event_count} events, {log.size_bytes} bytes)")
    return sections, write_report(RunData(meta, sections), out)


def run(args: argparse.Namespace) -> dict:
    if args.lcmlog is None:
        for flag, value in (("--robot", args.robot), ("--mcap", args.mcap)):
            if value is not None:
                raise ValueError(f"{flag} goes with --from-lcmlog FILE (a saved run already has its robot)")
        from botlab.report import rerender

        run_data, index = rerender(args.source, args.out)
        sections = run_data.sections
    else:
        sections, index = _from_lcmlog(args)
    result = {
        "index": str(index),
        "sections": [s.key for s in sections],
        "figures": sum(len(s.figures) for s in sections),
    }
    if not args.json:
        print(f"wrote {index} ({len(result['sections'])} sections, {result['figures']} figures)")
    else:
        print(f"wrote {index}", file=sys.stderr)
    return result
