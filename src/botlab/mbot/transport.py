"""How MBot messages travel: the board's serial frames or an LCM bus, one interface.

A message is ``(channel, fields)``: the MBot channel name (``MBOT_ENCODERS``) and a
dict keyed by its ``mbot_lcm_msgs`` type's field names, arrays as lists (the shape
``botlab.mbot.frame`` packs).  Both ends of the link use the same transports:

- ``SerialTransport(fd)``: frames on a file descriptor, the board's end (a
  pseudo-terminal's master, ``botlab serve --serial-link``) or the host's (the
  board's port opened by ``open_serial``, as ``lcm_serial_server`` opens
  ``/dev/mbot_lcm``).
- ``LcmTransport(lc, receive=CHANNELS)``: messages on an ``lcm.LCM`` bus, received
  on the channels given (the board subscribes to the commands, the host to the
  board's channels) and published on any.

What cannot be read (a corrupt frame, a wrong fingerprint, a message of the wrong
size) is dropped and counted in ``dropped`` by reason, never raised: a link must
survive garbage.  Only the loss of the link itself raises ``LinkClosed``.
"""

from __future__ import annotations

import errno
import os
import select
import termios
import time
import tty
from collections import Counter
from typing import Any, Iterable, Mapping, Protocol

from botlab.mbot import frame

Message = tuple[str, dict[str, Any]]

#: The board's channels (it publishes them), and the host's commands (it sends them).
BOARD_CHANNELS: tuple[str, ...] = tuple(t.channel for t in frame.TOPICS.values() if t.direction == "board-to-host")
COMMAND_CHANNELS: tuple[str, ...] = tuple(t.channel for t in frame.TOPICS.values() if t.direction == "host-to-board")


class LinkClosed(ConnectionError):
    """The other end went away (the port closed, the device unplugged)."""


class Transport(Protocol):
    name: str                 # what the link is, for messages: "serial:/dev/mbot_lcm"
    dropped: Counter          # messages dropped, by reason

    def send(self, channel: str, fields: Mapping[str, Any]) -> None: ...

    def receive(self, timeout_s: float = 0.0) -> list[Message]: ...

    def close(self) -> None: ...


class SerialTransport:
    """Frames on a non-blocking file descriptor.

    send() never blocks: when the other end does not read and the buffer is full
    (a pseudo-terminal no one has opened, a host that stalls), the frame is
    dropped and counted as ``send_buffer_full``, as the board's USB stack drops
    what its host does not take.  receive() returns every complete frame read
    within timeout_s."""

    READ_BYTES = 65536

    def __init__(self, fd: int, name: str, *, owns_fd: bool = True) -> None:
        self.fd = fd
        self.name = name
        self.owns_fd = owns_fd
        os.set_blocking(fd, False)
        self.decoder = frame.FrameDecoder()
        self.dropped: Counter = Counter()
        self.bytes_read = 0
        self.bytes_written = 0
        self.last_read_s = 0.0
        self.closed = False

    def send(self, channel: str, fields: Mapping[str, Any]) -> None:
        self.write(frame.encode(channel, fields))

    def write(self, data: bytes) -> None:
        if self.closed:
            raise LinkClosed(f"{self.name}: closed")
        try:
            written = os.write(self.fd, data)
        except BlockingIOError:
            self.dropped["send_buffer_full"] += 1
            return
        except OSError as error:
            if error.errno in (errno.EIO, errno.EBADF, errno.ENXIO, errno.EPIPE):
                raise LinkClosed(f"{self.name}: {os.strerror(error.errno)}") from None
            raise
        self.bytes_written += written
        if written < len(data):  # a partial frame: the rest would corrupt the next one
            self.dropped["send_partial"] += 1
            try:
                self.bytes_written += os.write(self.fd, data[written:])
            except BlockingIOError:
                pass

    def receive(self, timeout_s: float = 0.0) -> list[Message]:
        if self.closed:
            raise LinkClosed(f"{self.name}: closed")
        out: list[Message] = []
        deadline = time.monotonic() + max(0.0, timeout_s)
        while True:
            chunk = self._read_available(max(0.0, deadline - time.monotonic()) if not out else 0.0)
            if chunk:
                self.last_read_s = time.monotonic()  # before decoding: a latency starts at the read
                self.bytes_read += len(chunk)
                out += self.decoder.feed(chunk)
                continue
            if out or time.monotonic() >= deadline:
                return out

    def _read_available(self, wait_s: float) -> bytes:
        try:
            ready, _, _ = select.select([self.fd], [], [], wait_s)
        except InterruptedError:
            return b""
        if not ready:
            return b""
        try:
            data = os.read(self.fd, self.READ_BYTES)
        except BlockingIOError:
            return b""
        except OSError as error:
            if error.errno == errno.EIO:  # a pseudo-terminal whose other end closed
                return self._on_hangup()
            raise LinkClosed(f"{self.name}: {os.strerror(error.errno)}") from None
        if data == b"":
            return self._on_hangup()
        return data

    def _on_hangup(self) -> bytes:
        """The other end closed.  Overridden by a board's end, which keeps serving."""
        raise LinkClosed(f"{self.name}: the other end closed the link")

    @property
    def counters(self) -> dict[str, int]:
        """The decoder's frame counters and this end's drops, by name."""
        return {**self.decoder.counters, **self.dropped}

    def close(self) -> None:
        if not self.closed and self.owns_fd:
            os.close(self.fd)
        self.closed = True


def open_serial(path: str) -> SerialTransport:
    """The board's port opened as the stock bridge opens it: raw, 115200 baud (the
    rate is nominal on USB), reads non-blocking.  A missing path or a device that
    is not a terminal is refused naming the path."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise LinkClosed(f"serial:{path}: no such device (is the MBot plugged in, or `botlab serve "
                         f"--serial-link {path}` running?)") from None
    except OSError as error:
        raise LinkClosed(f"serial:{path}: cannot open: {os.strerror(error.errno)}") from None
    try:
        configure_raw(fd)
    except termios.error:
        os.close(fd)
        raise LinkClosed(f"serial:{path}: not a serial port (a terminal device is needed)") from None
    return SerialTransport(fd, f"serial:{path}")


def configure_raw(fd: int) -> None:
    """Raw mode, 8N1, no echo, 115200 baud: the bridge's settings."""
    tty.setraw(fd, termios.TCSANOW)
    attrs = termios.tcgetattr(fd)
    attrs[4] = attrs[5] = termios.B115200
    termios.tcsetattr(fd, termios.TCSANOW, attrs)


class LcmTransport:
    """MBot messages on an ``lcm.LCM`` bus.

    receive_channels: the channels this end listens to (the board: the commands;
    the host: the board's).  A message that does not decode as its channel's type
    (a wrong fingerprint, a short message) is dropped and counted under its
    channel; the bus keeps going."""

    def __init__(self, lc, receive_channels: Iterable[str], name: str = "lcm") -> None:
        from botlab.mbot import lcmtypes

        self._lcmtypes = lcmtypes
        self.lc = lc
        self.name = name
        self.dropped: Counter = Counter()
        self._inbox: list[Message] = []
        self._subscriptions = [lc.subscribe(channel, self._on_message) for channel in receive_channels]
        self.closed = False

    def _on_message(self, channel: str, data: bytes) -> None:
        try:
            message = self._lcmtypes.decode(channel, data)
        except ValueError:
            self.dropped[f"undecodable {channel}"] += 1
            return
        self._inbox.append((channel, message_fields(message)))

    def send(self, channel: str, fields: Mapping[str, Any]) -> None:
        self.lc.publish(channel, lcm_message(channel, fields).encode())

    def receive(self, timeout_s: float = 0.0) -> list[Message]:
        if self.closed:
            raise LinkClosed(f"{self.name}: closed")
        deadline = time.monotonic() + max(0.0, timeout_s)
        # handle_timeout(0) handles one pending message at most: drain them all
        while self.lc.handle_timeout(0) > 0:
            pass
        while not self._inbox:
            left_ms = int((deadline - time.monotonic()) * 1000)
            if left_ms <= 0:
                break
            if self.lc.handle_timeout(left_ms) > 0:
                while self.lc.handle_timeout(0) > 0:
                    pass
        out, self._inbox = self._inbox, []
        return out

    @property
    def counters(self) -> dict[str, int]:
        return dict(self.dropped)

    def close(self) -> None:
        if not self.closed:
            for subscription in self._subscriptions:
                self.lc.unsubscribe(subscription)
        self.closed = True


def message_fields(message) -> dict[str, Any]:
    """An lcm-gen message as the fields dict (arrays as lists)."""
    return {name: list(value) if isinstance(value, (list, tuple)) else value
            for name, value in ((slot, getattr(message, slot)) for slot in type(message).__slots__)}


def lcm_message(channel: str, fields: Mapping[str, Any]):
    """The channel's lcm-gen message holding `fields` (missing ones keep lcm's zeros)."""
    from botlab.mbot import lcmtypes

    message = lcmtypes.CHANNELS[channel]()
    for name, value in fields.items():
        setattr(message, name, list(value) if isinstance(value, (list, tuple)) else value)
    return message
