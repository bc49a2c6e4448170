"""botlab version: the package version and the core it was built with."""

from __future__ import annotations

import argparse

NAME = "version"
HELP = "print botlab's version"
EXPERIMENT = False


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def version_line() -> str:
    """What `botlab version` and `botlab --version` print."""
    from botlab import __version__

    return f"botlab {__version__}"


def run(args: argparse.Namespace) -> dict:
    from botlab import __version__

    if not args.json:
        print(version_line())
    return {"version": __version__}
