"""The live view: Foxglove's WebSocket server (foxglove-sdk) on a run's channels.

``LiveServer`` serves one Foxglove context (the channels of
``botlab.view.channels``) on ``ws://HOST:PORT`` with Foxglove's protocol
(subprotocol ``foxglove.sdk.v1``, botlab.view.SUBPROTOCOL): a viewer (the Foxglove app: Open
connection, Foxglove WebSocket) sees the channels advertised, subscribes, and
gets each message as it is logged.  Bound to 127.0.0.1 unless told otherwise:
a robot's data is not put on a network by default.  Port 0 takes a free one
(``LiveServer.port`` says which).

A viewer gets what is logged after it subscribes; the scene (maze, robot
body, trails so far) is logged rarely, so the server keeps the latest of those
and sends them again to a channel's new subscriber (``remember``).

``Pacer`` holds a run to the wall clock: ``wait(t_s)`` sleeps until the wall
clock has run (t_s - t0) / rate since the first call, so a person watches the
simulated robot at its own pace (rate 1) or faster; a run that cannot keep up
is not rushed afterwards (the pacing restarts from where it is).
"""

from __future__ import annotations

import math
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
           "SUBPROTOCOL"]
