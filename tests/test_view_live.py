"""--live [PORT]: Foxglove's WebSocket server while a command runs.  A client
on loopback speaks Foxglove's protocol (subprotocol, serverInfo, advertise,
subscribe, binary message data) to a command run in a subprocess."""

from __future__ import annotations

import base64
import json
import re
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import defaultdict

import pytest
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from websockets.sync.client import connect

from test_view_mcap import ALL_TOPICS, schemas

# The subprotocol of foxglove-sdk 0.30's server (the older foxglove.websocket.v1 is refused).
SUBPROTOCOL = "foxglove.sdk.v1"
ANNOUNCE = re.compile(r"live view on ws://(?P<host>[0-9.]+):(?P<port>\d+)")
OP_MESSAGE_DATA, OP_TIME = 0x01, 0x02


class Command:
    """A botlab command in a subprocess; stderr read in a thread (its live URL)."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "botlab.cli", *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self.url: str | None = None
        self.announced = threading.Event()
        self.started_s = time.monotonic()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line)
            match = ANNOUNCE.search(line)
            if match and self.url is None:
                self.url = f"ws://{match['host']}:{match['port']}"
                self.announced_s = time.monotonic()
                self.announced.set()
        self.announced.set()

    def wait_url(self, timeout_s: float = 20.0) -> str:
        assert self.announced.wait(timeout_s) and self.url, "".join(self.lines)
        return self.url

    def finish(self, timeout_s: float = 30.0) -> tuple[int, str]:
        """Waits for the command; its stdout (stderr stays the reader thread's)."""
        out = self.proc.stdout.read()
        self.proc.wait(timeout=timeout_s)
        self.ended_s = time.monotonic()
        self.reader.join(timeout_s)
        return self.proc.returncode, out

    def __enter__(self) -> "Command":
        return self

    def __exit__(self, *_exc) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self.reader.join(5.0)
        self.proc.stdout.close()
        self.proc.stderr.close()


class Client:
    """Foxglove's WebSocket protocol, the client's end."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}
        self.subscriptions: dict[int, str] = {}
        self.received: dict[str, list[tuple[int, bytes, float]]] = defaultdict(list)  # (log time, data, wall)
        self.times: list[int] = []

    def handshake(self, timeout_s: float = 5.0) -> None:
        deadline = time.monotonic() + timeout_s
        while (self.server_info is None or not self.channels) and time.monotonic() < deadline:
            self._handle(self.ws.recv(timeout=deadline - time.monotonic()))

    def subscribe(self, *topics: str) -> None:
        by_topic = {c["topic"]: cid for cid, c in self.channels.items()}
        subs = []
        for topic in topics:
            sid = len(self.subscriptions) + 1
            self.subscriptions[sid] = topic
            subs.append({"id": sid, "channelId": by_topic[topic]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def pump(self, until, timeout_s: float = 20.0) -> None:
        """Handles messages until until(self) holds or the server closes."""
        deadline = time.monotonic() + timeout_s
        while not until(self) and time.monotonic() < deadline:
            try:
                self._handle(self.ws.recv(timeout=0.2))
            except TimeoutError:
                continue
            except Exception:  # the server stopped with the command
                return

    def _handle(self, message) -> None:
        if isinstance(message, str):
            data = json.loads(message)
            if data["op"] == "serverInfo":
                self.server_info = data
            elif data["op"] == "advertise":
                self.channels.update({c["id"]: c for c in data["channels"]})
            return
        if message[0] == OP_MESSAGE_DATA:
            sid, log_time = struct.unpack_from("<IQ", message, 1)
            self.received[self.subscriptions[sid]].append((log_time, bytes(message[13:]), time.monotonic()))
        elif message[0] == OP_TIME:
            self.times.append(struct.unpack_from("<Q", message, 1)[0])

    def __enter__(self) -> "Client":
        self._connection = connect(self.url, subprotocols=[SUBPROTOCOL], open_timeout=5)
        self.ws = self._connection.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self._connection.__exit__(*exc)


def test_the_subprotocol_is_the_one_the_code_names():
    from botlab.view import SUBPROTOCOL as named

    assert named == SUBPROTOCOL


def test_a_step_served_live_advertises_the_files_channels_and_streams_them_at_real_time(tmp_path):
    path = tmp_path / "live.mcap"
    with Command("step", "--controller", "wheel-pid", "--vx", "0.5", "--duration", "1", "--live", "0",
                 "--mcap", str(path), "--json") as command:
        url = command.wait_url()
        assert url.startswith("ws://127.0.0.1:")  # loopback unless --live-host says otherwise
        with Client(url) as client:
            client.handshake()
            assert client.ws.subprotocol == SUBPROTOCOL
            topics = {c["topic"]: c for c in client.channels.values()}
            assert set(topics) == ALL_TOPICS
            client.subscribe(*topics)
            client.pump(lambda c: False, timeout_s=20.0)  # until the command ends and the server with it
        code, out = command.finish()
    assert code == 0, "".join(command.lines)
    json.loads(out)  # one JSON object on stdout, the view's notes on stderr

    # the same channels as the file, with the same schemas
    recorded = schemas(path)
    for topic, (schema, encoding) in recorded.items():
        assert (topics[topic]["schemaName"], topics[topic]["encoding"]) == (schema, encoding)
    # every telemetry message sent live is the file's, byte for byte, from the first one received on
    with open(path, "rb") as stream:
        in_file = [(m.log_time, m.data) for _, _, m in make_reader(stream).iter_messages(topics=["/telemetry"])]
    live = [(t, data) for t, data, _ in client.received["/telemetry"]]
    assert len(live) >= 0.7 * len(in_file)  # the few rows before the subscription are not sent
    start = in_file.index(live[0])
    assert live == in_file[start:]  # none lost, the last ones too (the server drains before it stops)
    # decoded with the schema the server advertised (protobuf: a FileDescriptorSet, base64)
    telemetry = topics["/telemetry"]
    assert (telemetry["schemaEncoding"], telemetry["schemaName"]) == ("protobuf", "botlab.Telemetry")
    decode = ProtobufDecoderFactory().decoder_for("protobuf", Schema(
        id=1, name=telemetry["schemaName"], encoding="protobuf", data=base64.b64decode(telemetry["schema"])))
    last = decode(live[-1][1])
    assert last.wheels.commanded_left_m_s == 0.0  # the step ends stopped
    assert last.robot_time_s == pytest.approx((live[-1][0] - live[0][0]) * 1e-9 + decode(live[0][1]).robot_time_s)
    # the robot's body was published before the subscription: a new subscriber gets it again
    assert client.received["/scene/robot"]
    # paced at real time: each message arrives (its robot time - the first's) after the first
    tf = client.received["/tf"]
    # one transform a tick: from the first telemetry message on (the two
    # subscriptions start a few ticks apart), as many as telemetry messages
    assert len([m for m in tf if m[0] >= live[0][0]]) == len(live)
    t0, w0 = tf[0][0], tf[0][2]
    lags = [(wall - w0) - (t - t0) * 1e-9 for t, _, wall in tf]
    assert max(abs(lag) for lag in lags) < 0.25, max(lags, key=abs)
    assert (tf[-1][0] - t0) * 1e-9 > 1.0
    assert client.times  # the server's clock follows the robot's


def test_a_late_subscriber_still_gets_the_maze():
    with Command("sim", "--duration", "1.5", "--maze", "square", "--live", "0", "--rate", "2") as command:
        with Client(command.wait_url()) as client:
            client.handshake()
            client.subscribe("/tf")
            client.pump(lambda c: len(c.received["/tf"]) >= 10)
            assert len(client.received["/tf"]) >= 10  # the maze was published before this
            client.subscribe("/scene/maze")
            client.pump(lambda c: c.received["/scene/maze"], timeout_s=10.0)
        code, _ = command.finish()
    assert code == 0, "".join(command.lines)
    (_, scene, _), = client.received["/scene/maze"]
    assert b"walls" in scene and b"path" in scene  # the entities' ids, in the protobuf bytes


def test_serve_live_keeps_up_with_the_boards_220_hz():
    with Command("serve", "--lcm", "memq://", "--live", "0", "--duration", "2.5", "--json") as command:
        with Client(command.wait_url()) as client:
            client.handshake()
            client.subscribe("/tf", "/telemetry", "/pose/odometry")
            client.pump(lambda c: False, timeout_s=20.0)
        code, out = command.finish()
    assert code == 0, "".join(command.lines)
    summary = json.loads(out)
    for topic in ("/tf", "/telemetry", "/pose/odometry"):
        times = [t for t, _, _ in client.received[topic]]
        assert len(times) > 300, topic
        # no pass missing between the first message received and the last: the passes sit on
        # the grid k / 220 s, each early or late by at most a quarter period, so the window
        # holds round(window * 220) + 1 of them
        assert len(times) == round((times[-1] - times[0]) * 1e-9 * 220) + 1, topic
        assert len(times) <= summary["messages_sent"]["MBOT_ENCODERS"]


def test_live_on_a_port_in_use_is_refused_naming_it():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with Command("step", "--controller", "wheel-pid", "--vx", "0.5", "--live", str(port)) as command:
            code, _ = command.finish()
    assert code == 2
    assert f"127.0.0.1:{port}" in "".join(command.lines)


@pytest.mark.parametrize("port", ["-1", "65536", "http"])
def test_a_bad_port_is_refused(port, capsys):
    from botlab.cli.app import main

    with pytest.raises(SystemExit) as exit_:
        main(["step", "--controller", "wheel-pid", "--vx", "0.5", "--live", port])
    assert exit_.value.code == 2
    assert "--live" in capsys.readouterr().err
