"""How MBot messages travel: the board's serial frames or an LCM bus, one interface.

A message is ``(channel, fields)``: the MBot channel name and a dict keyed by its
``mbot_lcm_msgs`` type's fields.  ``SerialTransport(fd)`` speaks frames on a file
descriptor (a pseudo-terminal's master, or the board's port opened by
``open_serial``); ``LcmTransport(lc, receive=CHANNELS)`` uses an ``lcm.LCM`` bus.
What cannot be read is dropped and counted in ``dropped`` by reason, never raised;
only the loss of the link raises ``LinkClosed``.  docs/mbot.md, "Lost frames"."""

from __future__ import annotations

import errno
import fcntl
import os
import re
import select
import stat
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
    what its host does not take.  Frames stay whole on the wire: the end of a
    frame the buffer took only in part is kept (``pending_bytes``) and written
    before any later frame, which is dropped while it cannot be.  A cut frame
    would swallow the frames behind it into its announced length, the stop
    frames of an exiting host among them.  receive() returns every complete
    frame read within timeout_s."""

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
        self._pending = b""  # the unwritten end of a frame begun on the wire
        self._hung_up: LinkClosed | None = None  # the other end's close, seen after frames still to hand out

    @property
    def pending_bytes(self) -> int:
        return len(self._pending)

    def send(self, channel: str, fields: Mapping[str, Any]) -> None:
        self.write(frame.encode(channel, fields))

    def write(self, data: bytes) -> None:
        """One whole frame, or nothing (counted) while the port is full."""
        if self.closed:
            raise LinkClosed(f"{self.name}: closed")
        if self.flush_pending() > 0:
            self.dropped["send_buffer_full"] += 1
            return
        written = self._write_some(data)
        if written < len(data):
            if written == 0:
                self.dropped["send_buffer_full"] += 1
                return
            self.dropped["send_partial"] += 1  # taken in part: its end follows before anything else
            self._pending = data[written:]
            self.flush_pending()

    def flush_pending(self) -> int:
        """Writes what the port takes of a frame begun earlier; the bytes left."""
        if self._pending:
            self._pending = self._pending[self._write_some(self._pending):]
        return len(self._pending)

    def _write_some(self, data: bytes) -> int:
        try:
            written = os.write(self.fd, data)
        except BlockingIOError:
            return 0
        except OSError as error:
            if error.errno in (errno.EIO, errno.EBADF, errno.ENXIO, errno.EPIPE):
                raise LinkClosed(f"{self.name}: {os.strerror(error.errno)}") from None
            raise
        self.bytes_written += written
        return written

    def receive(self, timeout_s: float = 0.0) -> list[Message]:
        """Every frame read within timeout_s.  When the other end closes after
        this call has read frames, they are returned and the next call raises:
        a host's last frames (its stop) are never lost to its hang-up."""
        if self.closed:
            raise LinkClosed(f"{self.name}: closed")
        if self._hung_up is not None:
            raise self._hung_up
        out: list[Message] = []
        deadline = time.monotonic() + max(0.0, timeout_s)
        while True:
            try:
                chunk = self._read_available(max(0.0, deadline - time.monotonic()) if not out else 0.0)
            except LinkClosed as hangup:
                if not out:
                    raise
                self._hung_up = hangup
                return out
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


class PortTransport(SerialTransport):
    """The host's end of the board's port, held exclusively (``open_serial``):
    closing it clears the terminal's exclusive mode before the fd goes (the
    advisory lock goes with the fd), so a port that outlives this end, as a
    served pseudo-terminal does, can be opened again by a user who is not root."""

    def close(self) -> None:
        if not self.closed and self.owns_fd:
            try:
                fcntl.ioctl(self.fd, termios.TIOCNXCL)
            except OSError:
                pass
        super().close()


#: An open of the port by another process that lasts less than this is not a
#: holder: a second botlab that lost the lock to this one and is closing.
TRANSIENT_OPEN_S = 0.05


def open_serial(path: str) -> PortTransport:
    """The board's port opened as the stock bridge opens it: raw, 115200 baud (the
    rate is nominal on USB), reads non-blocking, and held by one program only
    (``claim_port``).  A missing path, a device that is not a terminal, and a
    port another program holds are refused naming the path."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise LinkClosed(f"serial:{path}: no such device (is the MBot plugged in, or `botlab serve "
                         f"--serial-link {path}` running?)") from None
    except OSError as error:
        if error.errno == errno.EBUSY:  # another opener set TIOCEXCL, and we are not root
            raise LinkClosed(_busy_message(path, holders_of(path))) from None
        raise LinkClosed(f"serial:{path}: cannot open: {os.strerror(error.errno)}") from None
    try:
        if not os.isatty(fd):
            raise LinkClosed(f"serial:{path}: not a serial port (a terminal device is needed)")
        claim_port(fd, path)  # before configure_raw: never touch the settings of a port someone else holds
        configure_raw(fd)
    except termios.error:
        os.close(fd)
        raise LinkClosed(f"serial:{path}: not a serial port (a terminal device is needed)") from None
    except BaseException:
        os.close(fd)
        raise
    return PortTransport(fd, f"serial:{path}")


def claim_port(fd: int, path: str) -> None:
    """Makes this open of the port the only one, or refuses it (LinkClosed,
    naming the port and the process that holds it).

    Two frames' writers on one port interleave their bytes and both drive the
    robot, so:
    1. an advisory lock, ``flock(LOCK_EX | LOCK_NB)`` on the device: refuses a
       second botlab (or pyserial's ``exclusive=True``) even as root, and
       goes with the holder's fd, so a killed holder leaves no stale lock;
    2. any other process that has the device open, locked or not (the stock
       ``lcm_serial_server`` takes no lock), found in ``/proc/*/fd``: refused
       too; a pseudo-terminal's other end (``botlab serve``, which holds both)
       is the board, not a competitor;
    3. ``TIOCEXCL``: the kernel refuses later opens (EBUSY) of programs that
       take no lock, unless they are root, which it does not stop."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise LinkClosed(_busy_message(path, holders_of(path, exclude_fd=fd))) from None
    others = holders_of(path, exclude_fd=fd)
    if others:  # once more a moment later: another botlab that lost the lock race is closing its fd
        time.sleep(TRANSIENT_OPEN_S)
        others = holders_of(path, exclude_fd=fd)
    if others:
        raise LinkClosed(_busy_message(path, others))
    fcntl.ioctl(fd, termios.TIOCEXCL)


def _busy_message(path: str, holders: list[tuple[int, str]]) -> str:
    if holders:
        who = "; ".join(f"pid {pid} ({command})" for pid, command in holders)
        return (f"serial:{path}: busy: already open in {who}; only one program may drive the board at a time: "
                f"stop it first (the stock bridge: docs/mbot.md)")
    return (f"serial:{path}: busy: another open of it holds its lock or exclusive mode (not one of the processes "
            f"this user can see: another user's or container's, or an earlier open in this same program); "
            f"close it first")


def process_command(pid: int) -> str:
    """A process's command line, for messages ('?' when it cannot be read)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as file:
            words = file.read().split(b"\0")
        text = " ".join(w.decode(errors="replace") for w in words if w)
        if not text:
            with open(f"/proc/{pid}/comm", "rb") as file:
                text = f"[{file.read().decode(errors='replace').strip()}]"
    except OSError:
        return "?"
    return text if len(text) <= 200 else text[:197] + "..."


_PTMX = ("/dev/ptmx", "/dev/pts/ptmx")


def holders_of(path: str, exclude_fd: int | None = None) -> list[tuple[int, str]]:
    """The processes (pid, command line) that have the character device at
    path open, by ``/proc/*/fd``, except this process's exclude_fd and the
    board's end of a pseudo-terminal (a process holding its master).  Only
    the processes this user may inspect are seen: root sees all."""
    try:
        status = os.stat(path)
    except OSError:
        return []
    if not stat.S_ISCHR(status.st_mode):
        return []
    device = _device_identity(status)
    pts = re.fullmatch(r"/dev/pts/(\d+)", os.path.realpath(path))
    openers: set[int] = set()
    board_ends: set[int] = set()
    me = os.getpid()
    for pid, fd, target in _open_files():
        if pid == me and fd == exclude_fd:
            continue
        if target in _PTMX:
            # the master of this terminal; a kernel that does not say which
            # (before tty-index in fdinfo) gets the benefit of the doubt
            if pts is not None and _pty_index(pid, fd) in (int(pts.group(1)), None):
                board_ends.add(pid)
        elif target.startswith("/dev/") and _device(pid, fd) == device:
            openers.add(pid)
    return [(pid, process_command(pid)) for pid in sorted(openers - board_ends)]


def _open_files():
    """(pid, fd, what the fd links to) of every process this user may inspect
    (none without Linux's /proc)."""
    try:
        entries = list(os.scandir("/proc"))
    except OSError:
        return
    for entry in entries:
        if not entry.name.isdigit():
            continue
        try:
            fds = os.listdir(f"/proc/{entry.name}/fd")
        except OSError:  # gone, or another user's
            continue
        for name in fds:
            try:
                yield int(entry.name), int(name), os.readlink(f"/proc/{entry.name}/fd/{name}")
            except OSError:
                continue


# Unix98 pseudo-terminal slaves (Linux's devices.txt): their numbers repeat in
# every devpts instance (a container's, a chroot's), so a terminal is also
# told apart by the instance it is in.
_PTS_MAJORS = range(136, 144)


def _device_identity(status: os.stat_result) -> tuple[int | None, int]:
    """What names one device: its number, and for a pseudo-terminal its devpts."""
    if os.major(status.st_rdev) in _PTS_MAJORS:
        return status.st_dev, status.st_rdev
    return None, status.st_rdev


def _device(pid: int, fd: int) -> tuple[int | None, int] | None:
    try:
        status = os.stat(f"/proc/{pid}/fd/{fd}")
    except OSError:
        return None
    return _device_identity(status) if stat.S_ISCHR(status.st_mode) else None


def _pty_index(pid: int, fd: int) -> int | None:
    """The pseudo-terminal a /dev/ptmx fd is the master of (Linux's fdinfo
    ``tty-index``), None where the kernel does not say."""
    try:
        with open(f"/proc/{pid}/fdinfo/{fd}") as file:
            for line in file:
                if line.startswith("tty-index:"):
                    return int(line.split(":", 1)[1])
    except (OSError, ValueError):
        pass
    return None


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


class LossyTransport:
    """A transport that loses every ``every``-th message it receives on
    ``channels`` (all when None), as a congested port loses frames: for tests
    and measurements of what losses do (docs/mbot.md, "Lost frames").  What it
    loses is counted in ``lost``; everything else is the wrapped transport's.

        >>> import lcm
        >>> lossy = LossyTransport(LcmTransport(lcm.LCM("memq://"), ["MBOT_ENCODERS"]), every=20,
        ...                        channels=("MBOT_ENCODERS",))
        >>> lossy.lost
        0
    """

    def __init__(self, inner: Transport, every: int, channels: Iterable[str] | None = None) -> None:
        if not (isinstance(every, int) and every >= 2):
            raise ValueError(f"every must be an int >= 2 (lose 1 message in `every`), got {every!r}")
        self.inner = inner
        self.name = inner.name
        self.every = every
        self.channels = None if channels is None else frozenset(channels)
        self.seen = 0
        self.lost = 0

    @property
    def dropped(self) -> Counter:
        return self.inner.dropped

    def __getattr__(self, name: str) -> Any:  # last_read_s, counters, fd: the wrapped transport's
        return getattr(self.inner, name)

    def send(self, channel: str, fields: Mapping[str, Any]) -> None:
        self.inner.send(channel, fields)

    def receive(self, timeout_s: float = 0.0) -> list[Message]:
        out = []
        for message in self.inner.receive(timeout_s):
            if self.channels is None or message[0] in self.channels:
                self.seen += 1
                if self.seen % self.every == 0:
                    self.lost += 1
                    continue
            out.append(message)
        return out

    def close(self) -> None:
        self.inner.close()
