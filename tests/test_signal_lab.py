"""Issue 18, defect 18: a SIGTERM while the lab drew its figures once hung the
process for good (its main thread joining the pool's manager thread, that one
blocked reading a reply a killed worker had half written, the workers zombies).

The worker pools (botlab.workerpool, behind report/parallel.py and
tune/pool.py) are killed, not waited for, and no half reply can block them;
the CLI exits anyway STOP_DEADLINE_S after the signal.  So: SIGINT and SIGTERM,
sent to the process or to its whole group (as a terminal's Ctrl-C, `timeout`
or systemd do), at any point of a command, end it within BOUND_S with 130 or
143, no process of it left and no partial output kept.

The points are found by watching the command (its stderr progress lines, its
workers' CPU time), never by sleeping, so they fall where meant whatever the
machine's speed; a busy loop keeps one core loaded meanwhile.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import pytest

from botlab.cli.app import STOP_DEADLINE_S
from botlab.workerpool import TEARDOWN_S

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from signal_soak import page_cpu_s, workers_cpu_s  # noqa: E402  (one copy: the soak's)

# The watchdog's deadline plus as much again for a loaded machine: the clean-up
# itself takes TEARDOWN_S at most for a pool, and under 0.5 s here for the
# rest (docs/reliability.md, "Signals").  A fail-safe, not the figure.
BOUND_S = 2 * STOP_DEADLINE_S
assert TEARDOWN_S < STOP_DEADLINE_S
MARK = "BOTLAB_SIGNAL_TEST_MARK"
STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}

pytestmark = pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="needs Linux's /proc")


# --- what a test sees of a process ------------------------------------------

def _marked(mark: str) -> list[str]:
    """The live processes started with MARK=mark in their environment (a
    command and every process it started: workers, a forkserver)."""
    found = []
    needle = f"{MARK}={mark}".encode()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if needle in (entry / "environ").read_bytes().split(b"\0"):
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
                found.append(f"{entry.name} {command[:120]}")
        except OSError:  # gone, or a zombie: not running
            continue
    return found


def _assert_nothing_left(mark: str) -> None:
    # a forkserver ends at its parent's EOF, a worker at its death signal: allow them TEARDOWN_S
    deadline = time.monotonic() + TEARDOWN_S + 1.0
    while (left := _marked(mark)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not left, f"processes left behind: {left}"


def start_marked(args: list[str], cwd: Path, mark: str) -> subprocess.Popen:
    env = dict(os.environ, **{MARK: mark})
    return subprocess.Popen(args, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def send_signal(process: subprocess.Popen, signum: int, group: bool) -> float:
    (os.killpg if group else os.kill)(process.pid, signum)
    return time.monotonic()


def check_stopped(process: subprocess.Popen, sent: float, signum: int, mark: str, err_so_far: str = "") -> str:
    """The process ended within BOUND_S of the signal, with its status, no
    process of it left, no traceback, and without its watchdog; its stderr."""
    try:
        process.wait(timeout=BOUND_S)
    except subprocess.TimeoutExpired:
        left = _marked(mark)
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        pytest.fail(f"still running {BOUND_S:g} s after {signal.Signals(signum).name}; its processes: {left}")
    took_s = time.monotonic() - sent
    try:
        _assert_nothing_left(mark)  # before reading stderr: a process left holds it open
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)  # what is left of its group, if anything
    err = err_so_far + process.communicate()[1]
    assert process.returncode == STATUS[signum], (took_s, err)
    assert "Traceback" not in err and "clean-up took over" not in err, err  # the watchdog had nothing to do
    return err


@pytest.fixture(scope="module")
def loaded():
    """One core kept busy for the module's tests (issue 18: "with the machine loaded")."""
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    yield
    busy.kill()
    busy.wait()


# --- the pools alone: deterministic, each fails with concurrent.futures -----

PNG_SCRIPT = """
import gc, os, signal, struct, sys, time
import multiprocessing.connection
from botlab.cli import app
from botlab.report import parallel
from botlab.report.sample import sample_run

figures = [f for s in sample_run().sections for f in s.figures] * 2

def die_halfway(blob):
    # a reply that announces 1 MB and stops after 10 bytes, as from a worker
    # killed while it writes a PNG (larger than a pipe's 64 KB); on every
    # channel it has, the pool's ones among them (frozen by the fork, hence
    # out of gc.get_objects() until unfrozen)
    gc.unfreeze()
    for c in [o for o in gc.get_objects() if isinstance(o, multiprocessing.connection.Connection)]:
        if not c.closed and c.writable:
            try:
                os.write(c.fileno(), struct.pack("!i", 1_000_000) + bytes(10))
            except OSError:
                pass
    os.kill(os.getpid(), signal.SIGKILL)

def draw_slowly(blob):
    print("drawing", file=sys.stderr, flush=True)
    time.sleep(60)

app._install_stop_handlers()
if sys.argv[1] == "die-halfway":
    expected = parallel.render_pngs(figures, workers=1)
    parallel._render_pickled = die_halfway
    assert parallel.render_pngs(figures, workers=2) == expected
    print("the same pages", file=sys.stderr)
else:
    parallel._render_pickled = draw_slowly
    try:
        parallel.render_pngs(figures, workers=2)
    except KeyboardInterrupt as stop:
        sys.exit(143 if isinstance(stop, app._Stop) else 130)
"""

TUNE_SCRIPT = """
import sys, time

def evaluate_slowly(gains, indices):
    print("evaluating", file=sys.stderr, flush=True)
    time.sleep(60)

if __name__ == "__main__":  # the forkserver's workers import this file too
    from botlab.cli import app
    from botlab.core.drive import preset_gains
    from botlab.tune import EvalContext, monte_carlo_plants, pool, profile_ref
    from botlab.tune.objective import WHEEL_STEPS

    app._install_stop_handlers()
    pool._pool_task = evaluate_slowly
    gains = preset_gains("frame-advanced")
    plants = tuple(monte_carlo_plants([profile_ref("mbot-105")], 4, seed=3))
    try:
        with pool.Evaluator(EvalContext("wheel", plants, gains, {}, WHEEL_STEPS), workers=2) as evaluator:
            evaluator.evaluate(gains)
    except KeyboardInterrupt as stop:
        sys.exit(143 if isinstance(stop, app._Stop) else 130)
"""


def _script(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "script.py"
    path.write_text(textwrap.dedent(text))
    return path


def test_a_worker_dying_halfway_through_its_reply_hangs_nothing(tmp_path):
    """The hang itself: with concurrent.futures the parent waited for ever."""
    mark = uuid.uuid4().hex
    process = start_marked([sys.executable, str(_script(tmp_path, PNG_SCRIPT)), "die-halfway"], tmp_path, mark)
    try:
        _, err = process.communicate(timeout=60 + BOUND_S)  # 20 figures drawn here: a few seconds
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        pytest.fail("render_pngs hung on a worker that died halfway through its reply")
    assert process.returncode == 0 and "the same pages" in err, err
    _assert_nothing_left(mark)


@pytest.mark.parametrize("script, line", [(PNG_SCRIPT, "drawing"), (TUNE_SCRIPT, "evaluating")], ids=["figures", "tune"])
@pytest.mark.parametrize("signum, group", [(signal.SIGTERM, False), (signal.SIGINT, True), (signal.SIGINT, False)],
                         ids=["SIGTERM-to-the-process", "SIGINT-to-the-group", "SIGINT-to-the-process"])
def test_a_signal_while_workers_run_kills_them_at_once(tmp_path, script, line, signum, group):
    """Each worker is in a 60 s task: concurrent.futures' shutdown waited for
    it; the pool now kills it, and the process ends at once."""
    mark = uuid.uuid4().hex
    process = start_marked([sys.executable, str(_script(tmp_path, script)), "slow"], tmp_path, mark)
    seen = 0
    err = ""
    while seen < 2:  # both workers in their task
        text = process.stderr.readline()
        assert text, f"ended before both workers started: {err}"
        err += text
        seen += text.count(line)  # two workers' lines may come interleaved
    sent = send_signal(process, signum, group)
    check_stopped(process, sent, signum, mark, err)
    assert time.monotonic() - sent < BOUND_S


STUCK_SCRIPT = """
import sys, threading, time
from botlab.cli import app

threading.Thread(target=time.sleep, args=(60,), daemon=True).start()  # another thread a signal may go to
app._install_stop_handlers()
try:
    print("running", file=sys.stderr, flush=True)
    time.sleep(60)
finally:
    threading.Event().wait()  # a clean-up stuck for good (the pool's join was one)
"""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_stuck_clean_up_ends_at_the_deadline_with_the_status(tmp_path, signum):
    """The last resort: STOP_DEADLINE_S after the signal the process exits
    with its status, whatever its threads are doing."""
    mark = uuid.uuid4().hex
    process = start_marked([sys.executable, str(_script(tmp_path, STUCK_SCRIPT))], tmp_path, mark)
    read_until(process, "running")
    sent = send_signal(process, signum, group=False)
    try:
        _, err = process.communicate(timeout=BOUND_S)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        pytest.fail(f"a stuck clean-up still ran {BOUND_S:g} s after the signal")
    took_s = time.monotonic() - sent
    assert process.returncode == STATUS[signum], err
    assert f"the clean-up took over {STOP_DEADLINE_S:g} s; exiting now" in err
    assert STOP_DEADLINE_S <= took_s < BOUND_S


# --- the commands, signalled at points spread over their run ----------------

def _botlab(*args: str) -> list[str]:
    return [sys.executable, "-m", "botlab.cli", *args]


def read_until(process: subprocess.Popen, text: str) -> str:
    err = ""
    while True:
        line = process.stderr.readline()
        assert line, f"ended before {text!r}: {err}"
        err += line
        if text in line:
            return err


def _alternate(k: int) -> tuple[int, bool]:
    """The k-th point's signal and target: SIGTERM and SIGINT, the process and its group, in turn."""
    return (signal.SIGTERM, signal.SIGINT)[k % 2], k % 4 >= 2


#: Unsignalled redraws measured for the figure phase's CPU time: one redraw's
#: varies from run to run (4.3-6.3 s for its workers over 12 runs here, 2026-12-24,
#: on an idle machine), so the least of three is taken.
BASELINE_REDRAWS = 3
#: Where the test signals a redraw, as shares of that least figure.  The last is
#: 0.7, not more: a redraw that took under 80 % of the earlier figure (0.76 of the
#: most was seen) ended before a 0.8 point was reached, and the test then failed
#: on the machine's speed, not on the code (fresh-check of b8b94fd).
SIGNAL_SHARES = [0.0, 0.2, 0.4, 0.6, 0.7]


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory, loaded):
    """One whole lab, not signalled: the run data `report --from` redraws; and
    the CPU time a redraw's figure workers take (the points of the figure
    phase), measured on the same command the tests signal, the least of
    BASELINE_REDRAWS."""
    where = tmp_path_factory.mktemp("lab")
    mark = uuid.uuid4().hex
    process = start_marked(_botlab("lab", "--out", "saved"), where, mark)
    _, err = process.communicate()
    assert process.returncode in (0, 1), err
    saved = where / "saved"
    baselines = [where / f"baseline{k}" for k in range(BASELINE_REDRAWS)]
    for scratch in baselines:
        scratch.mkdir()
    total_s = min(page_cpu_s(saved, scratch) for scratch in baselines)
    assert total_s > 0, "the figures were not drawn by workers"
    return saved, total_s


@pytest.mark.parametrize("k, after", list(enumerate(["[1/10]", "[4/10]", "[7/10]", "[10/10] done"])))
def test_the_lab_stops_cleanly_at_each_step(tmp_path, loaded, k, after):
    signum, group = _alternate(k)
    mark = uuid.uuid4().hex
    process = start_marked(_botlab("lab", "--out", "report"), tmp_path, mark)
    err = read_until(process, after)
    sent = send_signal(process, signum, group)
    err = check_stopped(process, sent, signum, mark, err)
    assert "no partial output was kept" in err
    assert [p.name for p in tmp_path.iterdir()] == []  # no report, no temporary beside it


@pytest.mark.parametrize("k, fraction", list(enumerate(SIGNAL_SHARES)))
def test_redrawing_the_page_stops_cleanly_while_the_figures_are_drawn(tmp_path, lab_run, k, fraction):
    """Signalled once the figure workers have used `fraction` of the CPU time
    they took for the whole page: while they draw, whatever the machine's speed."""
    saved, total_s = lab_run
    signum, group = _alternate(k + 1)
    mark = uuid.uuid4().hex
    process = start_marked(_botlab("report", "--from", str(saved), "--out", "page"), tmp_path, mark)
    while True:
        count, used_s = workers_cpu_s(process.pid)
        if count and used_s >= fraction * total_s:
            break
        assert process.poll() is None, f"finished before {fraction:.0%} of the figures: {process.communicate()[1]}"
        time.sleep(0.002)
    sent = send_signal(process, signum, group)
    err = check_stopped(process, sent, signum, mark)
    assert "no partial output was kept" in err
    assert [p.name for p in tmp_path.iterdir()] == []


@pytest.mark.parametrize("k, after", list(enumerate(["SIMC start", "refining (3 evaluations)"])))
def test_tune_stops_cleanly_with_its_pool(tmp_path, loaded, k, after):
    """When the pool starts (its forkserver and workers), and in the search."""
    signum, group = _alternate(k + 2)
    mark = uuid.uuid4().hex
    process = start_marked(_botlab("tune", "--loop", "wheel", "--robust", "mbot-105", "mbot-26", "--plants", "20",
                             "--workers", "2", "--max-evaluations", "40", "--out", "tuned.toml"), tmp_path, mark)
    err = read_until(process, after)
    sent = send_signal(process, signum, group)
    err = check_stopped(process, sent, signum, mark, err)
    assert "no partial output was kept" in err
    assert [p.name for p in tmp_path.iterdir()] == []
