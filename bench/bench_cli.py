"""Start-up time of the command line (run by `make bench`, never by the tests).

Median wall time of `botlab --help` and of every subcommand's `--help` over N
runs each, as a user types them (the installed console script, a fresh
interpreter each time).  Goal: every one under 0.15 s.  Parsing imports no
numpy, matplotlib or experiment (tests/test_cli_startup.py checks that).

    python bench/bench_cli.py [--runs N] [--json]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

GOAL_S = 0.15


def botlab_executable() -> str:
    """The installed console script beside this interpreter (the other benchmarks use it too)."""
    beside = Path(sys.executable).with_name("botlab")
    return str(beside) if beside.exists() else (shutil.which("botlab") or "botlab")


def median_s(argv: list[str], runs: int) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(argv, capture_output=True, check=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> int:
    from botlab.cli.commands import COMMAND_MODULES

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=11)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    exe = botlab_executable()
    results = {"botlab --help": median_s([exe, "--help"], args.runs)}
    for module in COMMAND_MODULES:
        name = module.replace("_", "-")
        results[f"botlab {name} --help"] = median_s([exe, name, "--help"], args.runs)
    slowest = max(results.values())
    if args.json:
        print(json.dumps({"median_s": results, "slowest_s": slowest, "goal_s": GOAL_S}))
    else:
        print(f"CLI start-up, median of {args.runs} runs each (goal < {GOAL_S:g} s):")
        for command, seconds in results.items():
            print(f"  {command:32s} {seconds * 1000:6.0f} ms")
        print(f"  slowest {slowest * 1000:.0f} ms: goal {'met' if slowest < GOAL_S else 'MISSED'}")
    return 0 if slowest < GOAL_S else 1


if __name__ == "__main__":
    sys.exit(main())
