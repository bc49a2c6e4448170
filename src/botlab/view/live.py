"""The live view: Foxglove's WebSocket server (foxglove-sdk) on a run's channels.

``LiveServer`` serves the channels of ``botlab.view.channels`` on ``ws://HOST:PORT``
(subprotocol ``foxglove.sdk.v1``), bound to 127.0.0.1 unless told otherwise; a host
that is not loopback is told as a warning (``exposure``: the protocol has no
authentication).  Port 0 takes a free one.  The scene, logged rarely, is kept and
sent again to a new subscriber (``remember``).  ``Pacer`` holds a run to the wall
clock at ``rate`` times real time.  docs/foxglove.md, "Live, step by step"."""

from __future__ import annotations

import ipaddress
import logging
import math
import re
import socket
import sys
import threading
import time
from typing import Any, Callable

import foxglove
from foxglove import Context
from foxglove.websocket import Capability, ChannelView, Client

from botlab.view import DEFAULT_HOST, DEFAULT_PORT, SUBPROTOCOL
#: Rows are published in pieces of this much robot time, each at its wall-clock time.
PACE_CHUNK_S = 0.05
#: Behind the wall clock by more than this: start pacing again from now.
CATCH_UP_LIMIT_S = 0.25
#: At the end of a command, the server waits this long before it stops, for
#: the last messages to reach the viewers.
DRAIN_S = 0.25


#: foxglove-sdk logs through Python's logging (pyo3-log), under this logger;
#: unrouted, its errors reach stderr bare (Python's last-resort handler).
SDK_LOGGER = "foxglove"
#: An SDK error about one client: "Error receiving from client 127.0.0.1:5000: IO error: ...".
_CLIENT_ERROR = re.compile(r"^Error (?:receiving from|sending message to) client (?P<client>\S+?): (?P<why>.*)$")
#: What a client that went away (closed its tab, lost its network, was killed) makes the SDK say.
_GONE = ("Connection reset", "Broken pipe", "without closing handshake", "os error 104", "os error 32")


class _SdkLog(logging.Handler):
    """foxglove-sdk's log lines on stderr as botlab's ("botlab: live view: ..."):
    a client that goes away is one line, "client ADDRESS disconnected (why)",
    however many of its reads and writes failed; anything else is the SDK's
    message, prefixed."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self._gone: set[str] = set()   # clients already reported disconnected
        self._gone_lock = threading.Lock()

    def line(self, record: logging.LogRecord) -> str | None:
        """The line a record prints as, or None (a disconnect already said)."""
        message = record.getMessage()
        match = _CLIENT_ERROR.match(message)
        if match and any(mark in match["why"] for mark in _GONE):
            with self._gone_lock:
                if match["client"] in self._gone:
                    return None
                self._gone.add(match["client"])
            why = match["why"].split(": ", 1)[-1]
            return f"botlab: live view: client {match['client']} disconnected ({why})"
        level = "" if record.levelno < logging.WARNING else f"{record.levelname.lower()}: "
        return f"botlab: live view: {level}{message}"

    def emit(self, record: logging.LogRecord) -> None:
        try:
            line = self.line(record)
            if line is not None:
                print(line, file=sys.stderr, flush=True)  # sys.stderr now: a test's capture, the CLI's stderr
        except Exception:
            self.handleError(record)


def route_sdk_logging() -> None:
    """Sends foxglove-sdk's log through _SdkLog (once), warnings and above,
    unless the program configured that logger itself."""
    logger = logging.getLogger(SDK_LOGGER)
    if logger.handlers:
        return
    logger.addHandler(_SdkLog())
    logger.propagate = False
    if logger.level == logging.NOTSET:
        logger.setLevel(logging.WARNING)


route_sdk_logging()


def bare_host(host: str) -> str:
    """host without the brackets a URL puts around an IPv6 address ("[::1]")."""
    return host[1:-1] if host.startswith("[") and host.endswith("]") else host


def live_url(host: str, port: int) -> str:
    """The server's WebSocket URL: an IPv6 address in brackets (RFC 3986), ws://[::1]:8765."""
    bare = bare_host(host)
    return f"ws://[{bare}]:{port}" if ":" in bare else f"ws://{bare}:{port}"


def _loopback(address: ipaddress.IPv4Address | ipaddress.IPv6Address) -> bool:
    if isinstance(address, ipaddress.IPv6Address) and address.ipv4_mapped is not None:
        address = address.ipv4_mapped  # ::ffff:127.0.0.1 is 127.0.0.1 (not is_loopback before Python 3.13)
    return address.is_loopback


def exposure(host: str, resolve: Callable[..., list] = socket.getaddrinfo) -> str | None:
    """None when serving on host keeps the run on this machine (every address
    it names is loopback: 127.0.0.0/8, ::1); otherwise who else can see it.
    A name is resolved as the server will resolve it (``resolve``, the
    system's resolver): "localhost" is loopback; a name that resolves to any
    other address is not; a name that does not resolve gets no warning, as
    the server then cannot bind it and the command is refused."""
    bare = bare_host(host)
    try:
        addresses = [ipaddress.ip_address(bare)]
    except ValueError:  # a name
        try:
            found = resolve(bare, None, proto=socket.IPPROTO_TCP)
        except (OSError, UnicodeError):
            return None
        addresses = [ipaddress.ip_address(info[4][0].split("%", 1)[0]) for info in found]
        if not addresses:
            return None
    if all(_loopback(a) for a in addresses):
        return None
    if any(a.is_unspecified for a in addresses):
        reach = "every network this machine is on"
    else:
        reach = "the network of " + ", ".join(sorted({str(a) for a in addresses if not _loopback(a)}))
    return (f"--live-host {host} serves the run to {reach}: anyone who reaches the port sees it (Foxglove's "
            f"WebSocket has no password); the default {DEFAULT_HOST} keeps it on this machine")


class _Listener:
    """Foxglove's ServerListener: a new subscriber gets the remembered scene."""

    def __init__(self, server: "LiveServer") -> None:
        self._server = server

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self._server.replay(channel.topic)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        return None


class LiveServer:
    """A Foxglove WebSocket server on a context whose channels are ``channels``
    (a botlab.view.channels.ChannelSet)."""

    def __init__(self, context: Context, channels, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 name: str = "botlab") -> None:
        self.channels = channels
        self._lock = threading.Lock()
        self._remembered: dict[str, list[tuple[Any, int]]] = {}
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=context,
                                                capabilities=[Capability.Time], server_listener=_Listener(self))
        except Exception as error:  # the SDK's error for a port in use or a host it cannot bind
            raise OSError(f"--live: cannot serve on {host}:{port}: {error}") from None
        self.host = host
        self.port = int(self.server.port)
        self.url = live_url(host, self.port)
        #: None on loopback; otherwise the warning: who else sees the run (``exposure``)
        self.exposure = exposure(host)
        self.stopped = False

    def remember(self, topic: str, message: Any, t_ns: int, *, append: bool = False) -> None:
        with self._lock:
            kept = self._remembered.setdefault(topic, [])
            if not append:
                kept.clear()
            kept.append((message, t_ns))

    def replay(self, topic: str) -> None:
        with self._lock:
            kept = list(self._remembered.get(topic, ()))
        for message, t_ns in kept:
            self.channels[topic].log(message, log_time=t_ns)

    def broadcast_time(self, t_ns: int) -> None:
        if not self.stopped:
            self.server.broadcast_time(t_ns)

    def stop(self, drain_s: float = 0.0) -> None:
        """Stops serving, after drain_s for the messages still on their way."""
        if not self.stopped:
            self.stopped = True
            if drain_s > 0.0:
                time.sleep(drain_s)
            self.server.stop()


class Pacer:
    """Sleeps so that robot time t_s is published at its wall-clock time."""

    def __init__(self, rate: float, *, on_time: Callable[[int], None] | None = None,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep) -> None:
        if not (rate > 0.0 and math.isfinite(rate)):
            raise ValueError(f"the pacing rate must be a finite number > 0, got {rate}")
        self.rate = float(rate)
        self.chunk_s = PACE_CHUNK_S
        self._on_time = on_time
        self._clock = clock
        self._sleep = sleep
        self._anchor: tuple[float, float] | None = None  # (wall s, robot s)

    def wait(self, t_s: float, t_ns: int | None = None) -> None:
        now = self._clock()
        if self._anchor is None:
            self._anchor = (now, t_s)
        wall0, t0 = self._anchor
        delay_s = wall0 + (t_s - t0) / self.rate - now
        if delay_s > 0.0:
            self._sleep(delay_s)
        elif delay_s < -CATCH_UP_LIMIT_S or t_s < t0:
            self._anchor = (now, t_s)
        if self._on_time is not None and t_ns is not None:
            self._on_time(t_ns)


__all__ = ["CATCH_UP_LIMIT_S", "DEFAULT_HOST", "DEFAULT_PORT", "DRAIN_S", "LiveServer", "PACE_CHUNK_S", "Pacer",
           "SDK_LOGGER", "SUBPROTOCOL", "bare_host", "exposure", "live_url", "route_sdk_logging"]
