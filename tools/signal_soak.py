"""Signal `botlab report --from RUN` while its workers draw the figures, many times;
count the runs that do not end (docs/reliability.md, "Issue 18: signals").

    .venv/bin/python tools/signal_soak.py --tries 60 --from report

Each try signals the whole process group (as `timeout` and systemd do) with SIGINT
or SIGTERM, in turn at random, once the figure workers have used a random share of
the CPU time a page takes them (measured first); one core is kept busy meanwhile.
A run still alive HANG_S after its signal is a hang: its threads' kernel waits and
its children are printed, then it is killed.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HANG_S = 20.0
CLK_TCK = os.sysconf("SC_CLK_TCK")


def children(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            kids += [int(k) for k in (task / "children").read_text().split()]
        except OSError:
            pass
    return kids


def _stat_fields(pid: int) -> list[str] | None:
    """/proc/PID/stat from its third field (state) on, or None once it is gone."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None


def cpu_s(pid: int) -> float:
    """The CPU time PID itself has used (utime + stime)."""
    fields = _stat_fields(pid)
    return 0.0 if fields is None else (int(fields[11]) + int(fields[12])) / CLK_TCK


def reaped_children_cpu_s(pid: int) -> float:
    """The CPU time of PID's children it has waited for (cutime + cstime)."""
    fields = _stat_fields(pid)
    return 0.0 if fields is None else (int(fields[13]) + int(fields[14])) / CLK_TCK


def workers_cpu_s(pid: int) -> tuple[int, float]:
    """(live children, CPU time of every child so far): the live ones' own and the
    reaped ones', so the figure never falls when a worker exits before the others
    (the live sum alone does).  The reaped part is read first: a child reaped
    between the two reads is missed for that sample rather than counted twice."""
    reaped_s = reaped_children_cpu_s(pid)
    kids = children(pid)
    return len(kids), reaped_s + sum(cpu_s(k) for k in kids)


def redraw(run: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "botlab.cli", "report", "--from", str(run), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)


def page_cpu_s(run: Path, scratch: Path) -> float:
    process = redraw(run, scratch / "baseline")
    most = 0.0
    while process.poll() is None:
        most = max(most, workers_cpu_s(process.pid)[1])
        time.sleep(0.005)
    process.communicate()
    return most


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tries", type=int, default=60)
    parser.add_argument("--from", dest="run", type=Path, required=True, help="a saved lab run (botlab lab --out DIR)")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    hangs, late, took = 0, 0, []
    try:
        with tempfile.TemporaryDirectory() as scratch:
            total_s = page_cpu_s(args.run, Path(scratch))
            print(f"the page takes its workers {total_s:.2f} s of CPU", flush=True)
            for k in range(args.tries):
                process = redraw(args.run, Path(scratch) / f"page{k}")
                share = rng.uniform(0.0, 0.8)
                while process.poll() is None:
                    count, used_s = workers_cpu_s(process.pid)
                    if count and used_s >= share * total_s:
                        break
                    time.sleep(0.002)
                if process.poll() is not None:
                    late += 1
                    process.communicate()
                    continue
                signum = rng.choice([signal.SIGINT, signal.SIGTERM])
                sent = time.monotonic()
                os.killpg(process.pid, signum)
                try:
                    process.wait(timeout=HANG_S)
                    took.append(time.monotonic() - sent)
                    err = process.communicate()[1]
                    if "clean-up took over" in err or process.returncode not in (130, 143):
                        print(f"try {k}: exit {process.returncode}: {err.strip()[-200:]}", flush=True)
                        hangs += "clean-up took over" in err
                except subprocess.TimeoutExpired:
                    hangs += 1
                    waits = " ".join(p.read_text().strip() for p in Path(f"/proc/{process.pid}/task").glob("*/wchan"))
                    print(f"try {k}: HANG after {signal.Signals(signum).name} at {share:.0%} of the page; "
                          f"threads waiting in: {waits}; children: {children(process.pid)}", flush=True)
                    os.killpg(process.pid, signal.SIGKILL)
                    process.communicate()
    finally:
        busy.kill()
        busy.wait()
    took.sort()
    summary = f"{args.tries} tries, {late} ended before the signal, {hangs} hangs"
    if took:
        summary += f"; exit after the signal: median {took[len(took) // 2]:.2f} s, max {took[-1]:.2f} s"
    print(summary)
    return 1 if hangs else 0


if __name__ == "__main__":
    sys.exit(main())
