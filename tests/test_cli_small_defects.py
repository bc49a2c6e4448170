"""Issue 18, defects 14-17: the live view's exposure, --version, which wheel
does not respond in calibrate, the shortest runs, foxglove-sdk's log lines
and nanobind's leak report at exit (docs/reliability.md, "Issue 18:
exposure and small things").

Nothing here binds or sends anything outside loopback: the warning for a
non-loopback --live-host is tested on the check itself and, for the CLI's
wiring, with the SDK's server replaced by a stand-in that binds nothing."""

from __future__ import annotations

import base64
import os
import select
import socket
import struct
import subprocess
import sys
import textwrap
from pathlib import Path
import time

import numpy as np
import pytest

from botlab.cli.app import main
from botlab.robot.profile import load_profile, resolve_profile_path

STEP = ["step", "--controller", "wheel-pid", "--vx", "0.5", "--duration", "0.3"]


def _run(*args: str, timeout_s: float = 120.0, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout_s, **kwargs)


# --------------------------------------------------------------------------- 14: --live-host
@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.0.2", "127.255.255.254", "::1", "[::1]", "::ffff:127.0.0.1"])
def test_a_loopback_host_is_not_an_exposure(host):
    from botlab.view.live import exposure

    assert exposure(host) is None


@pytest.mark.parametrize("host, reach", [("0.0.0.0", "every network this machine is on"),
                                         ("::", "every network this machine is on"),
                                         ("[::]", "every network this machine is on"),
                                         ("192.168.1.5", "the network of 192.168.1.5"),
                                         ("10.0.0.1", "the network of 10.0.0.1"),
                                         ("fe80::1", "the network of fe80::1")])
def test_any_other_address_is_an_exposure_that_says_who_sees_the_run(host, reach):
    from botlab.view.live import exposure

    warning = exposure(host)
    assert warning is not None
    assert warning.startswith(f"--live-host {host} serves the run to {reach}")
    assert "127.0.0.1" in warning  # the way back: the default


def _resolver(*addresses: str):
    """A stand-in for socket.getaddrinfo: no name is looked up on any network."""
    def resolve(name, port, proto=0):
        if not addresses:
            raise socket.gaierror(socket.EAI_NONAME, "Name or service not known")
        return [(socket.AF_INET6 if ":" in a else socket.AF_INET, socket.SOCK_STREAM, proto, "", (a, 0))
                for a in addresses]
    return resolve


def test_a_name_is_judged_by_every_address_it_resolves_to():
    from botlab.view.live import exposure

    assert exposure("localhost", resolve=_resolver("127.0.0.1", "::1")) is None
    assert "the network of 10.1.2.3" in exposure("robot-host", resolve=_resolver("127.0.0.1", "10.1.2.3"))
    assert exposure("fe80-host", resolve=_resolver("fe80::1%eth0")) is not None  # a scoped address parses
    # a name that does not resolve: no warning; the server cannot bind it and the command is refused
    assert exposure("no-such-host.invalid", resolve=_resolver()) is None


@pytest.mark.parametrize("host, url", [("127.0.0.1", "ws://127.0.0.1:8765"), ("::1", "ws://[::1]:8765"),
                                       ("[::1]", "ws://[::1]:8765"), ("::", "ws://[::]:8765"),
                                       ("localhost", "ws://localhost:8765")])
def test_the_url_puts_an_ipv6_address_in_brackets(host, url):
    from botlab.view.live import live_url

    assert live_url(host, 8765) == url


def test_live_host_without_live_is_refused_as_rate_is(tmp_path, capsys):
    assert main([*STEP, "--live-host", "127.0.0.1"]) == 2
    captured = capsys.readouterr()
    assert "--live-host" in captured.err and "give --live too" in captured.err
    assert captured.out == ""  # nothing ran
    assert main([*STEP, "--mcap", str(tmp_path / "x.mcap"), "--live-host", "127.0.0.1"]) == 2
    assert "--live-host" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_an_empty_live_host_is_refused(capsys):
    assert main([*STEP, "--live", "0", "--live-host", ""]) == 2
    assert "--live-host: empty" in capsys.readouterr().err


class _StandInServer:
    """What foxglove.start_server returns, binding nothing: the CLI's wiring
    of --live-host is seen without a socket on a non-loopback address."""

    def __init__(self, **options) -> None:
        self.options, self.port = options, 49999

    def broadcast_time(self, t_ns: int) -> None:
        pass

    def stop(self) -> None:
        pass


@pytest.fixture
def stand_in_server(monkeypatch):
    import botlab.view.live as live

    started = []

    def start_server(**options):
        started.append(_StandInServer(**options))
        return started[-1]
    monkeypatch.setattr(live.foxglove, "start_server", start_server)
    return started


@pytest.mark.parametrize("host, warned", [("0.0.0.0", True), ("192.168.1.5", True), ("127.0.0.1", False),
                                          ("::1", False)])
def test_the_cli_warns_before_serving_on_a_host_that_is_not_loopback(stand_in_server, capsys, host, warned):
    assert main([*STEP, "--live", "0", "--live-host", host, "--rate", "inf"]) == 0
    err = capsys.readouterr().err
    assert [s.options["host"] for s in stand_in_server] == [host]  # the host reached the SDK as given
    warning = f"botlab: warning: --live-host {host} serves the run to "
    assert (warning in err) == warned, err
    if warned:
        assert err.index(warning) < err.index("live view on ")  # said before the URL


def _ipv6_loopback() -> bool:
    try:
        with socket.socket(socket.AF_INET6, socket.SOCK_STREAM) as probe:
            probe.bind(("::1", 0))
        return True
    except OSError:
        return False


@pytest.mark.skipif(not _ipv6_loopback(), reason="this machine has no IPv6 loopback")
def test_a_live_view_on_ipv6_loopback_prints_a_url_that_works():
    """The URL printed is the one a client connects to: ws://[::1]:PORT."""
    import re

    from websockets.sync.client import connect

    from botlab.view import SUBPROTOCOL

    proc = subprocess.Popen([sys.executable, "-m", "botlab.cli", "step", "--controller", "wheel-pid", "--vx", "0.5",
                             "--duration", "1", "--live", "0", "--live-host", "::1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        line, match = "", None
        while match is None:
            line = proc.stderr.readline()
            assert line, "the command ended without announcing its live view"
            match = re.search(r"live view on (ws://\S+) ", line)
        assert match[1].startswith("ws://[::1]:"), line
        with connect(match[1], subprotocols=[SUBPROTOCOL], open_timeout=10) as ws:
            assert ws.subprotocol == SUBPROTOCOL
        rest = proc.stderr.read()
        assert proc.wait(timeout=60) == 0, rest
        assert "warning" not in line + rest
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()


# --------------------------------------------------------------------------- 15: --version
def test_version_flag_prints_what_the_version_command_prints():
    flag, command = _run("-m", "botlab.cli", "--version"), _run("-m", "botlab.cli", "version")
    assert (flag.returncode, command.returncode) == (0, 0), flag.stderr
    assert flag.stdout == command.stdout and flag.stdout.startswith("botlab ")


def test_the_version_flag_imports_nothing_heavy():
    from test_cli_startup import _heavy, _loaded

    assert _heavy(_loaded(["--version"])) == []


# --------------------------------------------------------------------------- 16: which wheel
def _dead_motor_profile(tmp_path, side: str) -> str:
    """mbot-105 whose `side` motor never turns at the polarity check's duty:
    its deadband the whole range (the motor unplugged), as tune's test makes it."""
    text = resolve_profile_path("mbot-105").read_text()
    for direction, sign in (("forward", ""), ("reverse", "-")):
        head = f"[plant.motor.{side}.{direction}]\n"
        start = text.index(head) + len(head)
        end = text.index("\n", text.index("intercept", start))
        text = text[:start] + f"slope = 1.5\nintercept = {sign}0.99" + text[end:]
    text = text.replace('name = "mbot-105"', f'name = "mbot-105-dead-{side}-motor"')
    path = tmp_path / f"dead-{side}.toml"
    path.write_text(text)
    return str(path)


class _DeadEncoder:
    """A simulated robot one of whose encoders reads nothing (its count frozen):
    the motors drive, the wheel turns, the count does not move."""

    def __init__(self, robot, side: str) -> None:
        self._robot, self.side = robot, side
        self.profile, self.firmware_config = robot.profile, robot.firmware_config

    def command(self, command) -> None:
        self._robot.command(command)

    def advance(self, duration_s):
        from botlab.robot.protocol import Telemetry

        columns = dict(self._robot.advance(duration_s).columns)
        counts = columns[f"count_{self.side}"]
        columns[f"count_{self.side}"] = np.full_like(counts, counts[0])
        return Telemetry(columns)


def _polarity_failure(robot) -> str:
    from botlab.experiments.calibrate.run import detect_polarity

    with pytest.raises(RuntimeError) as failure:
        detect_polarity(robot)
    return str(failure.value)


def _raw_robot(profile):
    from botlab.experiments.calibrate.run import _raw_polarity_config
    from botlab.sim.robot import sim_robot_factory

    return sim_robot_factory(profile)(_raw_polarity_config(profile), terrain="mat", seed=1)


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_dead_motor_is_named_as_its_wheels_motor(tmp_path, side):
    message = _polarity_failure(_raw_robot(load_profile(_dead_motor_profile(tmp_path, side))))
    assert message.startswith(f"polarity check failed: the {side} wheel does not respond: 0 encoder counts")
    assert "pivoted about it" in message and "its motor does not drive it" in message, message
    assert "encoder reads nothing" not in message


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_dead_encoder_is_named_as_its_wheels_encoder(side):
    message = _polarity_failure(_DeadEncoder(_raw_robot(load_profile("mbot-105")), side))
    assert message.startswith(f"polarity check failed: the {side} wheel does not respond: 0 encoder counts")
    assert "the robot spun" in message and "its encoder reads nothing" in message, message
    assert "motor does not drive" not in message


def test_calibrate_names_the_wheel_and_writes_nothing(tmp_path, capsys):
    """The user's command of the issue: a dead left motor, no calibration."""
    out = tmp_path / "c.toml"
    assert main(["calibrate", "--robot", _dead_motor_profile(tmp_path, "left"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "the left wheel does not respond" in err and "its motor does not drive it" in err
    assert "counts 0, -335" in err  # the readings are still given
    assert not out.exists()


def test_tune_and_calibrate_say_it_in_one_sentence(tmp_path):
    """One piece of code for both (botlab.robot.protocol.no_response)."""
    from botlab.robot.config import firmware_config
    from botlab.sim.robot import SimRobot
    from botlab.tune.identify import NoResponse, identify

    profile = load_profile(_dead_motor_profile(tmp_path, "left"))
    with pytest.raises(NoResponse) as tune:
        identify(SimRobot(profile, firmware_config(profile), seed=1))
    calibrate = _polarity_failure(_raw_robot(profile))
    common = "the left wheel does not respond: 0 encoder counts over the "
    assert str(tune.value).startswith(common) and calibrate.startswith("polarity check failed: " + common)


# --------------------------------------------------------------------------- 17: the shortest runs
@pytest.mark.parametrize("argv, flag", [(["step", "--controller", "wheel-pid", "--vx", "0.5", "--duration", "1e-6"],
                                         "--duration"),
                                        (["step", "--controller", "open-loop", "--vx", "0.5", "--duration", "0.01"],
                                         "--duration"),
                                        (["step", "--controller", "wheel-pid", "--wz", "1", "--duration", "nan"],
                                         "--duration"),
                                        (["sim", "--duration", "1e-6"], "--duration"),
                                        (["demo", "--duration", "1e-6"], "--duration"),
                                        (["calibrate", "--out", "{tmp}/c.toml", "--step-time", "0.1"],
                                         "--step-time")])
def test_a_run_shorter_than_a_few_control_ticks_is_refused_naming_the_flag(tmp_path, capsys, argv, flag):
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err
    assert f"{flag} must be a finite number of seconds, at least " in err and "control ticks" in err, err
    assert "Traceback" not in err and list(tmp_path.iterdir()) == []


def test_the_shortest_step_allowed_runs(capsys):
    """5 control ticks (0.1 s at 50 Hz) is enough for the metrics to be computed."""
    from botlab.robot.protocol import MIN_RUN_TICKS

    duration_s = MIN_RUN_TICKS / load_profile("mbot-105").control_rate_hz
    assert main(["step", "--controller", "wheel-pid", "--vx", "0.5", "--duration", repr(duration_s)]) == 0
    assert main(["step", "--controller", "wheel-pid", "--vx", "0.5", "--duration", repr(duration_s * 0.99)]) == 2


def test_a_sim_robot_advance_shorter_than_half_a_physics_step_returns():
    """SimRobot.advance waited for a rest under half a physics step to shrink
    (advance(0.0104) at 1 kHz looped for ever): in a subprocess, so that a
    regression fails on the timeout instead of hanging the suite."""
    code = textwrap.dedent("""
        from botlab.robot.config import firmware_config
        from botlab.robot.profile import load_profile
        from botlab.sim.robot import sim_robot_factory
        profile = load_profile("mbot-105")
        robot = sim_robot_factory(profile)(firmware_config(profile), seed=1)
        for duration_s in (0.0104, 1e-6, 0.0004):
            start_s = robot.time_s
            robot.advance(duration_s)
            print(round(robot.time_s - start_s, 9))
    """)
    done = _run("-c", code, timeout_s=120)
    assert done.returncode == 0, done.stderr
    # whole physics steps (1 ms): the nearest to each duration
    assert done.stdout.split() == ["0.01", "0.0", "0.0"]


def _websocket_handshake(port: int) -> socket.socket:
    """A Foxglove client's opening, by hand: the upgrade request and its 101."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                  f"Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n").encode())
    reply = b""
    while b"\r\n\r\n" not in reply:
        chunk = sock.recv(4096)
        assert chunk, reply
        reply += chunk
    assert reply.startswith(b"HTTP/1.1 101"), reply
    return sock


def test_a_client_that_resets_its_connection_is_one_prefixed_line():
    """foxglove-sdk logged 'Error receiving from client ... Connection reset
    by peer' bare on stderr (one line per failed read or write).  In a process of
    its own: the SDK's runtime thread outlives the server, and a live thread in the
    test process would stop the page's figures from being drawn in parallel
    (botlab.report.parallel)."""
    script = textwrap.dedent(f"""
        import socket, struct, sys, time
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from foxglove import Context
        from botlab.view import channels as ch
        from botlab.view.live import LiveServer
        from test_cli_small_defects import _websocket_handshake

        context = Context()
        server = LiveServer(context, ch.ChannelSet(context), port=0)
        try:
            sock = _websocket_handshake(server.port)
            print("client 127.0.0.1:%d" % sock.getsockname()[1], flush=True)
            time.sleep(0.2)  # the server's greeting on its way, so that both its read and its write fail
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            sock.close()  # linger 0: a TCP reset, as from a killed viewer
            sys.stdin.readline()  # the test has read the line and waited for any second one
        finally:
            server.stop()
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        client = child.stdout.readline().strip()
        # the SDK's line on the reset; 60 s is only a fail-safe
        assert select.select([child.stderr], [], [], 60.0)[0], "no line from the live view"
        first = child.stderr.readline()
        time.sleep(0.5)  # any second line about the same client would be here by now
        _, rest = child.communicate("\n", timeout=60)
    finally:
        child.kill()
    err = first + rest
    lines = [line for line in err.splitlines() if line.strip()]
    assert child.returncode == 0, err
    assert lines == [f"botlab: live view: {client} disconnected (Connection reset by peer (os error 104))"] \
        or (len(lines) == 1 and lines[0].startswith(f"botlab: live view: {client} disconnected (")), err


def test_any_other_sdk_message_is_prefixed():
    import logging

    from botlab.view.live import SDK_LOGGER, _SdkLog

    handler = _SdkLog()
    record = logging.LogRecord(f"{SDK_LOGGER}.websocket", logging.WARNING, __file__, 1, "Slow client %s", ("x",),
                               None)
    assert handler.line(record) == "botlab: live view: warning: Slow client x"
    assert logging.getLogger(SDK_LOGGER).propagate is False  # not also printed bare by the root's handler


LEAK_SCRIPTS = {
    # the script: a board served on the script's own LCM object, which it
    # also subscribes to itself (a function whose globals hold the LCM and the board)
    "serve": """
        import lcm
        from botlab.mbot import serve
        lc = lcm.LCM("memq://")
        seen = []
        lc.subscribe("MBOT_ENCODERS", lambda channel, data: seen.append(channel))
        served = serve(lc, robot="mbot-105", seed=1, timesync="bridge")
        served.advance(0.5)
        lc.handle_timeout(0)
        assert seen
    """,
    "serve, closed": """
        import lcm
        from botlab.mbot import serve
        lc = lcm.LCM("memq://")
        lc.subscribe("MBOT_ENCODERS", lambda channel, data: None)
        served = serve(lc, robot="mbot-105", seed=1, timesync="bridge")
        served.advance(0.5)
        served.close()
    """,
    # a host's LinkRobot (the core on the host: FirmwareC) on the same kind of bus
    "link": """
        import lcm
        from botlab.core.drive import DriveCommand
        from botlab.mbot import serve
        from botlab.mbot.link import Link, LinkRobot
        from botlab.mbot.transport import BOARD_CHANNELS, LcmTransport
        from botlab.robot.config import firmware_config
        from botlab.robot.profile import load_profile
        lc = lcm.LCM("memq://")
        lc.subscribe("MBOT_ODOMETRY", lambda channel, data: None)
        served = serve(lc, robot="mbot-105", seed=1)
        host = Link(LcmTransport(lc, BOARD_CHANNELS, name="lcm:memq://"), send_timesync=True,
                    pump=lambda: served.advance(1.0 / 220.0))
        host.encoder_timeout_s = 5.0
        host.wait_for_board(3.0, "no board")
        profile = load_profile("mbot-105")
        robot = LinkRobot(host, profile, firmware_config(profile))
        robot.command(DriveCommand.body("frame-advanced", 0.3, 0.0))
        robot.advance(0.2)
        host.close()
        served.close()
    """,
}


@pytest.mark.parametrize("script", sorted(LEAK_SCRIPTS))
def test_a_script_with_its_own_lcm_subscriptions_exits_without_a_leak_report(script):
    done = _run("-c", textwrap.dedent(LEAK_SCRIPTS[script]))
    assert done.returncode == 0, done.stderr
    assert "leaked" not in done.stderr, done.stderr[:2000]
