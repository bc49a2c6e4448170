"""`botlab serve` as a user runs it: its own process, a pseudo-terminal or memq://.

A client is botlab's own host end (open_serial), which speaks the board's frames as
the stock bridge does.  No test touches a multicast or non-loopback address.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

from botlab.cli import main
from botlab.mbot.transport import LinkClosed, open_serial

RATE_HZ = 220.0


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "botlab.cli", "serve", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def ready_line(process: subprocess.Popen) -> str:
    line = process.stderr.readline()
    assert line, process.communicate(timeout=10)
    return line.strip()


def test_serve_on_a_serial_link_a_client_connects_the_link_goes_at_exit(tmp_path):
    path = tmp_path / "mbot"
    # 25 s of sim time at 50 times real time: half a second for the client
    process = start("--serial-link", str(path), "--rate", "50", "--duration", "25", "--json")
    try:
        assert ready_line(process) == f"serving mbot-105 on {path}"
        assert path.is_symlink()
        host = open_serial(str(path))
        got: dict[str, list] = {}
        deadline = time.monotonic() + 5.0
        try:
            while len(got.get("MBOT_ENCODERS", [])) < 3 and time.monotonic() < deadline:
                # the board's watchdog runs on sim time: at --rate 50 its second is 20 ms here
                host.send("MBOT_TIMESYNC", {"utime": int(time.time() * 1e6)})
                for channel, fields in host.receive(0.005):
                    got.setdefault(channel, []).append(fields)
        except LinkClosed:
            pass
        host.close()
        out, err = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 0, err
    # the first message counts from boot (0 when the link came up at the very
    # first pass), every later one one pass or more
    encoders = got.get("MBOT_ENCODERS", [])
    assert len(encoders) >= 3 and encoders[0]["delta_time"] >= 0
    assert all(m["delta_time"] > 0 for m in encoders[1:])
    summary = json.loads(out)
    assert summary["robot"] == "mbot-105" and summary["sim_time_s"] == 25.0
    assert summary["messages_sent"]["MBOT_ENCODERS"] >= len(got["MBOT_ENCODERS"])
    assert summary["commands_received"]["MBOT_TIMESYNC"] >= 1 and summary["commands_refused"] == {}
    assert not path.exists() and not path.is_symlink()


def test_serve_on_lcm_supplies_its_own_timesync():
    done = subprocess.run([sys.executable, "-m", "botlab.cli", "serve", "--lcm", "memq://", "--rate", "100",
                           "--duration", "2", "--json"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stderr.splitlines()[0] == "serving mbot-105 on lcm memq://"
    summary = json.loads(done.stdout)
    assert summary["timesync"] == "bridge" and summary["watchdog_timeouts"] == 0
    for channel in ("MBOT_ENCODERS", "MBOT_ODOMETRY", "MBOT_IMU", "MBOT_VEL", "MBOT_MOTOR_VEL",
                    "MBOT_ANALOG_IN", "MBOT_MOTOR_PWM"):
        assert abs(summary["messages_sent"][channel] - 2 * RATE_HZ) <= 2, channel


def _first_encoders(path) -> dict:
    """The board's first MBOT_ENCODERS on the served link, read as a host
    (TIMESYNC, then its frames); the time-out is a fail-safe only."""
    host = open_serial(str(path))
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            host.send("MBOT_TIMESYNC", {"utime": int(time.time() * 1e6)})
            for channel, fields in host.receive(0.05):
                if channel == "MBOT_ENCODERS":
                    return fields
        raise AssertionError(f"no MBOT_ENCODERS on {path}")
    finally:
        host.close()


@pytest.mark.parametrize("stop, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_serving_and_removes_the_link(tmp_path, stop, status):
    path = tmp_path / "mbot"
    process = start("--serial-link", str(path), "--json")
    try:
        assert ready_line(process).startswith("serving mbot-105 on")
        _first_encoders(path)  # the event, not a time: it serves (0.2 s of sleep served < 0.1 s under load)
        process.send_signal(stop)
        out, err = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == status, err
    assert "Traceback" not in err
    assert json.loads(out)["sim_time_s"] > 0.0   # what was served until the stop (it published)
    assert not path.exists() and not path.is_symlink()


@pytest.mark.parametrize("args, flag", [
    (["--lcm", "memq://", "--rate", "0"], "--rate"),
    (["--lcm", "memq://", "--rate", "-2"], "--rate"),
    (["--lcm", "memq://", "--rate", "nan"], "--rate"),
    (["--lcm", "memq://", "--duration", "0"], "--duration"),
    (["--lcm", "memq://", "--duration", "-1"], "--duration"),
    (["--lcm", "memq://", "--duration", "inf"], "--duration"),
    (["--lcm", "memq://", "--robot", "mbot-999"], "--robot"),
    (["--lcm", "nosuchprovider://"], "--lcm"),
    (["--serial-link", "{tmp}/missing-dir/mbot"], "--serial-link"),
    (["--serial-link", "{tmp}/regular"], "--serial-link"),
])
def test_bad_input_exits_2_naming_the_flag(tmp_path, capsys, args, flag):
    regular = tmp_path / "regular"
    regular.write_text("not a port")
    code = main(["serve", *[a.replace("{tmp}", str(tmp_path)) for a in args]])
    err = capsys.readouterr().err
    assert code == 2
    assert f"botlab serve: error: {flag}" in err
    assert regular.read_text() == "not a port"     # never replaced
    assert "serving" not in err


@pytest.mark.parametrize("args", [[], ["--serial-link", "x", "--lcm", "memq://"]])
def test_exactly_one_of_serial_link_and_lcm(args, capsys):
    with pytest.raises(SystemExit) as info:
        main(["serve", *args])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--serial-link" in err and "--lcm" in err


def test_help_names_both_ends(capsys):
    with pytest.raises(SystemExit) as info:
        main(["serve", "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    for flag in ("--serial-link", "--lcm", "--rate", "--duration", "--robot", "--seed", "--json"):
        assert flag in text
    assert "usage: botlab serve" in text
