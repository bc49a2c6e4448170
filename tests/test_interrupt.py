"""Defect 9: a second Ctrl-C during shutdown printed a traceback.  The first
Ctrl-C (or SIGTERM) stops the command and starts its clean-up; later ones
are ignored until it is done: exit 130 (143 for SIGTERM), no traceback,
nothing half-written."""

import os
import signal
import subprocess
import sys
import time

import pytest

# the helpers that watch a signalled command (tests/ is on the path: no package)
from test_signal_lab import BOUND_S, check_stopped, read_until, send_signal, start_marked


def _start(tmp_path):
    out = tmp_path / "u.toml"
    # 80 squares of 20 m per direction (within the bounds of --runs and --side, and under the
    # 30 s that would print an estimate first): seconds of work even at the simulator's speed
    process = subprocess.Popen([sys.executable, "-m", "botlab.cli", "umbmark", "--robot", "mbot-105", "--runs", "80",
                                "--side", "20", "--out", str(out)], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, cwd=tmp_path)
    # wait until it drives (its first progress line), so the signal lands mid-run
    line = process.stderr.readline()
    assert "calibrating" in line, line
    time.sleep(0.5)
    return process, out


@pytest.mark.parametrize("signum, status, word", [(signal.SIGINT, 130, "interrupted"),
                                                  (signal.SIGTERM, 143, "terminated")])
def test_a_burst_of_signals_stops_cleanly(tmp_path, signum, status, word):
    process, out = _start(tmp_path)
    for _ in range(40):  # the first stops it; the others land in its clean-up
        try:
            os.kill(process.pid, signum)
        except ProcessLookupError:
            break
        time.sleep(0.002)
    _, err = process.communicate(timeout=60)
    assert process.returncode == status, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert f"botlab: {word}; no partial output was kept" in err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == []  # no temporary left beside it


# Issue 18, defect 18: every command ends within a bounded time on SIGINT and
# SIGTERM, sent to it or to its process group, with 130 or 143, no process of
# it left and nothing written.  Each runs paced at real time (--live on the
# loopback, port 0: any free one), so the signal lands in its run, right after
# the line that says the run started.  The pools (tune, the lab's and report's
# figures) at many more points: tests/test_signal_lab.py.
LIVE = "live view on"
EVERY_COMMAND = [
    ("lab", ["--out", "report"], LIVE),
    ("step", ["--controller", "frame-advanced", "--vx", "0.3", "--duration", "30", "--html", "s.html"], LIVE),
    ("maze", [], LIVE),
    ("tune", ["--loop", "wheel", "--out", "tuned.toml"], LIVE),
    ("calibrate", ["--out", "c.toml"], LIVE),
    ("umbmark", ["--runs", "100", "--out", "u.toml"], LIVE),
    ("square", [], LIVE),
    ("odometry-check", [], LIVE),
    ("sim", ["--duration", "3600"], LIVE),
    ("serve", ["--serial-link", "link"], "serving"),
]


@pytest.mark.parametrize("k, command, args, started", [(k, *case) for k, case in enumerate(EVERY_COMMAND)],
                         ids=[case[0] for case in EVERY_COMMAND])
def test_every_command_stops_within_its_bound(tmp_path, k, command, args, started):
    signum = (signal.SIGINT, signal.SIGTERM)[k % 2]
    group = k % 4 >= 2  # the process alone, or its group (a terminal's Ctrl-C, `timeout`)
    live = [] if command == "serve" else ["--live", "0"]
    mark = f"interrupt-{command}-{os.getpid()}"
    process = start_marked([sys.executable, "-m", "botlab.cli", command, *live, *args], tmp_path, mark)
    err = read_until(process, started)
    sent = send_signal(process, signum, group)
    err = check_stopped(process, sent, signum, mark, err)
    assert time.monotonic() - sent < BOUND_S
    word = "interrupted" if signum == signal.SIGINT else "terminated"
    if command != "serve":  # serve's own line says it stopped (docs/mbot.md)
        assert f"botlab: {word}; no partial output was kept" in err, err
    assert [p.name for p in tmp_path.iterdir()] == []  # no output, no temporary, serve's link removed
