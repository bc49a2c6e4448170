"""What writing the lab's report page costs (run by `make bench`, never by the tests).

Runs `botlab lab` once (or takes a report directory, --from DIR), reads its
saved run back and times `write_report` of it into a fresh directory: the
figures drawn by the worker pool (`botlab.report.parallel`, the default) and,
alternated with it, drawn one by one in this process (workers=1).  Medians of
--repeats runs, wall and CPU time (this process and its workers; the CPU time
is the steadier figure on a shared machine).  Goal: the page of the full lab
(33 figures) in at most 1.2 s wall.  Both ways must give the same bytes.

Before (constrained layout and `savefig`, one by one, as up to commit
2337c75; measured once, not kept): 3.48 s wall for the 33-figure page on the
same 2-core machine (3.15 s for the 31 figures the lab had then).

    python bench/bench_report.py [--from DIR] [--repeats N] [--json]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_cli import botlab_executable  # this folder: each benchmark runs as a script from it
from botlab.report import load_run, write_report

GOAL_S = 1.2
BEFORE_S = 3.48  # measured once with the old path, see above


def cpu_s() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)  # the pool's workers, once joined
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def one_write(run, workers: int | None, scratch: Path) -> tuple[float, float, str]:
    """(wall s, CPU s, sha256 of index.html) of one write_report."""
    out = Path(tempfile.mkdtemp(dir=scratch)) / "report"
    cpu0, wall0 = cpu_s(), time.perf_counter()
    index = write_report(run, out, workers=workers)
    wall, cpu = time.perf_counter() - wall0, cpu_s() - cpu0
    digest = hashlib.sha256(index.read_bytes()).hexdigest()
    shutil.rmtree(out.parent)
    return wall, cpu, digest


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--from", dest="source", metavar="DIR", help="a report directory (default: run botlab lab)")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_report-") as scratch:
        source = Path(args.source) if args.source else Path(scratch) / "lab"
        if not args.source:
            subprocess.run([botlab_executable(), "lab", "--out", str(source)], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        run = load_run(source)
        n_figures = sum(len(s.figures) for s in run.sections)
        one_write(run, None, Path(scratch))  # warm: imports, font caches
        times: dict[str, list[tuple[float, float]]] = {"pool": [], "serial": []}
        digests = set()
        for _ in range(args.repeats):
            for name, workers in (("pool", None), ("serial", 1)):
                wall, cpu, digest = one_write(run, workers, Path(scratch))
                times[name].append((wall, cpu))
                digests.add(digest)
    median = {name: {"wall_s": statistics.median(w for w, _ in t), "cpu_s": statistics.median(c for _, c in t)}
              for name, t in times.items()}
    same = len(digests) == 1
    met = median["pool"]["wall_s"] <= GOAL_S
    if args.json:
        print(json.dumps({"figures": n_figures, "median": median, "same_bytes": same, "goal_s": GOAL_S,
                          "before_s": BEFORE_S}))
    else:
        print(f"write_report of the lab's page ({n_figures} figures), median of {args.repeats} runs each "
              f"(goal <= {GOAL_S:g} s wall):")
        print(f"  before (constrained layout, savefig; stated) {BEFORE_S:6.2f} s wall (33 figures)")
        for name, label in (("serial", "one by one (workers=1)"), ("pool", "worker pool (default)")):
            m = median[name]
            print(f"  {label:44s} {m['wall_s']:6.2f} s wall  {m['cpu_s']:6.2f} s CPU")
        print(f"  same bytes both ways: {'yes' if same else 'NO'}; goal {'met' if met else 'MISSED'}")
    return 0 if met and same else 1


if __name__ == "__main__":
    sys.exit(main())
