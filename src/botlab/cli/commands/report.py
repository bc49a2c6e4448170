"""botlab report: draw a saved lab run's page again, without re-running anything.

Reads DIR/run.json and DIR/arrays.npz (written by `botlab lab`) and writes
index.html and metrics.json: into DIR itself by default (each file replaced
atomically, nothing else in DIR touched), or as a complete report directory
under --out.
"""

from __future__ import annotations

import argparse
import sys

NAME = "report"
HELP = "re-render a saved run's report page (index.html, metrics.json) without re-running"
EXPERIMENT = False


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from", dest="source", required=True, metavar="DIR",
                        help="directory of a saved run (holds run.json and arrays.npz)")
    parser.add_argument("--out", metavar="DIR2", default=None,
                        help="write the report here instead (default: in place, into DIR)")
    parser.add_argument("--json", action="store_true",
                        help='print one JSON object: {"index", "sections", "figures"}')


def run(args: argparse.Namespace) -> dict:
    from botlab.report import rerender

    run_data, index = rerender(args.source, args.out)
    result = {
        "index": str(index),
        "sections": [s.key for s in run_data.sections],
        "figures": sum(len(s.figures) for s in run_data.sections),
    }
    if not args.json:
        print(f"wrote {index} ({len(result['sections'])} sections, {result['figures']} figures)")
    else:
        print(f"wrote {index}", file=sys.stderr)
    return result
