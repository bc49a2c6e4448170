"""botlab tune's bounds (issue 18, defects 12 and 13): the workers it starts,
and a --ray address where something other than Ray listens.

Every server here listens on 127.0.0.1, port 0 (the system picks a free one).
"""

from __future__ import annotations

import http.server
import importlib.util
import json
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from botlab.calibration.store import write_calibration
from botlab.cli.app import main
from botlab.experiments.calibrate.run import run_calibration
from botlab.robot.profile import load_profile
from botlab.sim.robot import sim_robot_factory
from botlab.tune import pool
from botlab.tune.pool import (CONNECT_TIMEOUT_S, MAX_WORKERS, Evaluator, available_cores, check_reachable,
                              plan_workers)


@pytest.fixture(scope="module")
def calibration_file(tmp_path_factory):
    profile = load_profile("mbot-105")
    path = tmp_path_factory.mktemp("cal") / "calib.toml"
    write_calibration(path, run_calibration(sim_robot_factory(profile), profile, seed=1).calibration)
    return path


def tune_args(calibration_file, out, *more: str) -> list[str]:
    return ["tune", "--robot", "mbot-105", "--loop", "wheel", "--calibration", str(calibration_file),
            "--out", str(out), *more]


# ---------------------------------------------------------------- defect 12: the workers

def test_workers_past_the_bound_are_refused_before_anything_runs(calibration_file, tmp_path, capsys):
    out = tmp_path / "x.toml"
    for bad in (str(MAX_WORKERS + 1), "1000"):
        assert main(tune_args(calibration_file, out, "--robust", "mbot-105", "--workers", bad)) == 2
        err = capsys.readouterr().err
        assert f"--workers must be in [1, {MAX_WORKERS}], got {bad}" in err
    assert not out.exists()


def test_workers_are_capped_at_the_cores_and_plants_and_the_json_says_which(calibration_file, tmp_path, capsys,
                                                                            monkeypatch):
    """--workers 64 with 3 Monte Carlo plants (4 with the nominal one): the
    pool gets min(64, cores, 4) processes, and the JSON says so."""
    started = []
    real = pool.WorkerPool

    def counting(n, *a, **k):
        started.append(n)
        return real(n, *a, **k)

    monkeypatch.setattr(pool, "WorkerPool", counting)
    out = tmp_path / "x.toml"
    args = tune_args(calibration_file, out, "--robust", "mbot-105", "--plants", "3", "--max-evaluations", "2",
                     "--workers", str(MAX_WORKERS), "--json")
    assert main(args) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    expected = min(MAX_WORKERS, available_cores(), 4)
    assert result["workers"] == expected and result["workers_requested"] == MAX_WORKERS
    assert result["plants"] == 4
    assert started == ([expected] if expected > 1 else [])  # the processes actually started
    assert f"--workers {MAX_WORKERS}: using {expected}" in captured.err


def test_plan_workers_caps_locally_at_the_cores_and_everywhere_at_the_plants(monkeypatch):
    monkeypatch.setattr(pool, "available_cores", lambda: 2)
    assert plan_workers(1000, 201) == (2, "using 2 (this machine has 2 cores for botlab)")
    assert plan_workers(1000, 201, "local")[0] == 2
    assert plan_workers(2, 201) == (2, None)
    # a cluster's cores are not this machine's: only the plants bound it
    assert plan_workers(50, 201, "10.0.0.5:6379") == (50, None)
    workers, why = plan_workers(50, 4, "10.0.0.5:6379")
    assert workers == 4 and "4 plants" in why
    assert plan_workers(3, 1) == (1, "using 1 (the tune has 1 plant, a worker's share is whole plants)")


def test_the_evaluator_uses_no_more_workers_than_plants():
    from botlab.core.drive import preset_gains
    from botlab.tune import EvalContext, monte_carlo_plants, profile_ref
    from botlab.tune.objective import WHEEL_STEPS

    plants = tuple(monte_carlo_plants([profile_ref("mbot-105")], 1, seed=3))
    context = EvalContext("wheel", plants, preset_gains("frame-advanced"), {}, WHEEL_STEPS)
    with Evaluator(context, workers=8) as one:
        assert (one.backend, one.workers) == ("serial", 1)
    with pytest.raises(ValueError, match=rf"\[1, {MAX_WORKERS}\]"):
        Evaluator(context, workers=MAX_WORKERS + 1)


# ---------------------------------------------------------------- defect 13: not Ray on the address

class _Quiet(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args) -> None:  # no lines on the test's stderr
        pass


@pytest.fixture
def web_server():
    """A plain HTTP server on 127.0.0.1 (what a new user's --ray typo hit)."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Quiet)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.fixture
def silent_server():
    """Accepts connections and never says a word; yields (address, accepted event)."""
    listener = socket.create_server(("127.0.0.1", 0))
    accepted = threading.Event()
    held = []
    stop = threading.Event()

    def serve() -> None:
        listener.settimeout(0.1)
        while not stop.is_set():
            try:
                connection, _ = listener.accept()
            except (socket.timeout, OSError):
                continue
            held.append(connection)
            accepted.set()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield f"127.0.0.1:{listener.getsockname()[1]}", accepted
    stop.set()
    thread.join(2.0)
    for connection in held:
        connection.close()
    listener.close()


@pytest.fixture
def http2_stub():
    """What Ray's GCS does first on a connection, as any gRPC server: its SETTINGS frame (RFC 9113, 3.4)."""
    listener = socket.create_server(("127.0.0.1", 0))

    def serve() -> None:
        try:
            connection, _ = listener.accept()
        except OSError:
            return
        with connection:
            connection.sendall(bytes([0, 0, 6, 4, 0, 0, 0, 0, 0]) + bytes([0, 3, 0, 0, 0, 100]))
            connection.recv(1024)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield f"127.0.0.1:{listener.getsockname()[1]}"
    listener.close()


def test_a_web_server_is_not_taken_for_ray(web_server):
    with pytest.raises(RuntimeError) as caught:
        check_reachable(web_server)
    message = str(caught.value)
    assert f"--ray {web_server}" in message and "not Ray" in message and "answered b'" in message


def test_a_server_that_never_answers_fails_at_the_probes_time_out(silent_server):
    address, _ = silent_server
    started = time.monotonic()
    with pytest.raises(RuntimeError, match="did not answer within 0.5 s"):
        check_reachable(address, timeout_s=0.5)
    elapsed = time.monotonic() - started
    assert elapsed >= 0.5 - 0.01  # it waited its time-out, and then gave up (no other wait on the way)
    assert elapsed < 0.5 + 5.0


def test_an_http2_server_passes_the_probe(http2_stub):
    check_reachable(http2_stub)  # no error: what a GCS answers is accepted


def test_tune_with_a_web_server_as_ray_exits_2_naming_the_address_before_ray_starts(
        web_server, calibration_file, tmp_path, capsys, monkeypatch):
    """Before: the address accepted TCP, so ray.init was called and waited
    90 s and more.  Now the probe refuses it first; ray.init is never reached."""
    def no_ray(*args, **kwargs):  # where ray.init would be called (ray itself is not imported here)
        raise AssertionError("ray.init reached with a web server's address")
    monkeypatch.setattr(Evaluator, "_start_ray", no_ray)
    out = tmp_path / "x.toml"
    assert main(tune_args(calibration_file, out, "--robust", "mbot-105", "--plants", "2", "--ray",
                          web_server)) == 2
    err = capsys.readouterr().err
    assert f"--ray {web_server}" in err and "not Ray" in err and "ray.init reached" not in err
    assert not out.exists()


def test_the_command_fails_within_seconds_on_a_web_server(web_server, calibration_file, tmp_path):
    """As a user runs it: exit 2, the message names the address, within the
    probe's time-out plus the interpreter's start (bound: 30 s, far below
    the 90 s and more it waited before)."""
    out = tmp_path / "x.toml"
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "botlab.cli", *tune_args(calibration_file, out, "--ray", web_server)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert f"--ray {web_server}" in done.stderr and "not Ray" in done.stderr
    assert time.monotonic() - started < CONNECT_TIMEOUT_S + 27.0
    assert not out.exists()


def test_sigterm_during_the_probe_ends_the_command_at_once(silent_server, calibration_file, tmp_path):
    """The probe waits in socket calls, which a signal interrupts: SIGTERM
    ends the command with 143 before the probe's own time-out would."""
    address, accepted = silent_server
    out = tmp_path / "x.toml"
    with subprocess.Popen([sys.executable, "-m", "botlab.cli", *tune_args(calibration_file, out, "--ray", address)],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) as process:
        try:
            assert accepted.wait(60.0), "the command never connected"
            signalled = time.monotonic()
            process.send_signal(signal.SIGTERM)
            code = process.wait(timeout=60.0)
            waited = time.monotonic() - signalled
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        err = process.stderr.read()
    assert code == 143, err
    assert waited < CONNECT_TIMEOUT_S  # the probe's time-out (3 s) had not run out: the signal ended it
    assert not out.exists()


@pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                    reason="Ray is an optional extra (pip install 'botlab[ray]'); not installed")
def test_a_live_ray_gcs_passes_the_probe():
    """A second method: the probe against Ray's own GCS (a local instance on the loopback)."""
    from botlab.core.drive import preset_gains
    from botlab.tune import EvalContext, monte_carlo_plants, profile_ref
    from botlab.tune.objective import WHEEL_STEPS

    plants = tuple(monte_carlo_plants([profile_ref("mbot-105")], 2, seed=3))
    context = EvalContext("wheel", plants, preset_gains("frame-advanced"), {}, WHEEL_STEPS)
    with Evaluator(context, workers=2, ray_address="local"):
        import ray

        gcs = ray.get_runtime_context().gcs_address
        assert gcs.startswith("127.0.0.1:")
        check_reachable(gcs)
