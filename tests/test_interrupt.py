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
