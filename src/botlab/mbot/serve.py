"""The simulator served as an MBot: a ``Board`` on an LCM bus (``serve``) or on the
board's serial link (``serve_serial``, a pseudo-terminal linked at a path, as
``/dev/mbot_lcm`` names the real port).  ``advance(seconds)`` runs sim time as fast
as possible, ``run(duration_s, rate)`` at rate times the wall clock; ``close()``
lets the link go.  Who sends TIMESYNC, the port's lifetime and its lock:
docs/mbot.md, "serve in detail".

    >>> import lcm
    >>> from botlab.mbot import serve
    >>> lc = lcm.LCM("memq://")
    >>> served = serve(lc, robot="mbot-105", seed=1)     # the module is callable: serve.serve
    >>> served.advance(0.5)                            # no TIMESYNC on the bus: nothing published
    >>> served.board.published.total()
    0
    >>> served.close()
"""

from __future__ import annotations

import fcntl
import math
import os
import re
import sys
import termios
import time
import types
from pathlib import Path
from typing import Any

from botlab.mbot import lcmtypes
from botlab.mbot.board import BOARD_RATE_HZ, Board
from botlab.mbot.truth import offer_truth
from botlab.mbot.transport import (COMMAND_CHANNELS, LcmTransport, SerialTransport, configure_raw, holders_of,
                                   process_command)

#: Who sends the board its TIMESYNC on an LCM bus (module docstring).
TIMESYNC_MODES: tuple[str, ...] = ("bus", "bridge")
#: The embedded bridge's TIMESYNC period, s of sim time.
BRIDGE_TIMESYNC_PERIOD_S = 0.5


class BoardSerialTransport(SerialTransport):
    """The board's end of a pseudo-terminal: a peer that closes its end is not the
    end of the link (the next one may open it); this end holds the other end
    open (``slave_fd``), so the master never reads EIO in the first place."""

    def __init__(self, master_fd: int, slave_fd: int, name: str) -> None:
        super().__init__(master_fd, name)
        self.slave_fd = slave_fd

    def _on_hangup(self) -> bytes:
        return b""

    def flush_unread(self) -> None:
        """Drops the frames written that no peer has read yet."""
        if not self.closed:
            termios.tcflush(self.slave_fd, termios.TCIFLUSH)

    def on_link_down(self) -> None:
        """The watchdog took the link down (no TIMESYNC for 1 s): no stale frames
        for the next peer, and the port's exclusive mode cleared, which a host
        killed while holding it leaves set (this end keeps the terminal open, so
        the kernel never clears it; an advisory lock dies with its holder)."""
        self.flush_unread()
        if not self.closed:
            try:
                fcntl.ioctl(self.slave_fd, termios.TIOCNXCL)
            except OSError:
                pass

    def close(self) -> None:
        if not self.closed:
            os.close(self.slave_fd)
        super().close()


class Served:
    """A board on a transport.  ``board``: the Board (its counters, the
    simulator and its truth); ``transport``: the link (its drop counters);
    ``name``: where it is served ("serial:/tmp/mbot", "lcm memq://")."""

    def __init__(self, board: Board, transport, name: str, *, timesync: str = "bus", cleanup=None) -> None:
        if timesync not in TIMESYNC_MODES:
            raise ValueError(f"unknown timesync {timesync!r}; valid: {', '.join(TIMESYNC_MODES)}")
        self.board = board
        self.transport = transport
        self.name = name
        self.timesync = timesync
        self._cleanup = cleanup
        self._start_s = board.time_s
        self._host_epoch_us = int(time.time() * 1e6)  # the embedded bridge's clock at sim time 0
        self._last_bridge_sync_s: float | None = None
        self.notes: list[str] = []  # what serving here replaced (a stale link), for the caller to say
        self.truth_socket: Path | None = None  # the plant's truth beside a served port (botlab.mbot.truth)
        self.closed = False

    # --- one step of the loop --------------------------------------------------
    def handle_pending(self, timeout_s: float = 0.0) -> int:
        """Handles the messages that arrive within timeout_s; how many."""
        messages = self.transport.receive(timeout_s)
        for channel, fields in messages:
            self.board.handle(channel, fields)
        return len(messages)

    def _bridge(self) -> None:
        if self.timesync != "bridge":
            return
        now = self.board.time_s
        if self._last_bridge_sync_s is None or now - self._last_bridge_sync_s >= BRIDGE_TIMESYNC_PERIOD_S - 1e-9:
            self.board.handle("MBOT_TIMESYNC", {"utime": self._host_epoch_us + int(round(now * 1e6))})
            self._last_bridge_sync_s = now

    def _step(self) -> None:
        for channel, fields in self.board.step():
            self.transport.send(channel, fields)

    def _pass(self, steps_left: int) -> int:
        """Physics steps until one main-loop pass is done (or steps_left are);
        the steps taken."""
        passes, taken = self.board.passes, 0
        while taken < steps_left and self.board.passes == passes:
            self._step()
            taken += 1
        return taken

    # --- time ------------------------------------------------------------------
    def advance(self, seconds: float) -> None:
        """Runs `seconds` of sim time as fast as possible: before each main-loop
        pass the messages that arrived are handled, then the pass publishes."""
        steps = self.board.steps_in(seconds)
        while steps > 0:
            self.handle_pending(0.0)
            self._bridge()
            steps -= self._pass(steps)

    def run(self, duration_s: float | None = None, rate: float = 1.0) -> None:
        """Serves at `rate` times real time (math.inf: as fast as possible) for
        duration_s of sim time (None: until interrupted), waiting for messages
        until each pass's wall-clock time."""
        rate = float(rate)
        if not rate > 0.0:  # NaN too
            raise ValueError(f"rate must be > 0, got {rate}")
        steps = None if duration_s is None else self.board.steps_in(duration_s)
        if duration_s is not None and not duration_s > 0.0:
            raise ValueError(f"duration_s must be > 0, got {duration_s}")
        wall_start, sim_start = time.monotonic(), self.board.time_s
        while steps is None or steps > 0:
            due = wall_start + (self.board.next_pass_s - sim_start) / rate if math.isfinite(rate) else wall_start
            self._receive_until(due)
            self._bridge()
            taken = self._pass(sys.maxsize if steps is None else steps)
            if steps is not None:
                steps -= taken

    def _receive_until(self, wall_s: float) -> None:
        while True:
            left_s = wall_s - time.monotonic()
            self.handle_pending(max(0.0, left_s))
            if left_s <= 0.0 or time.monotonic() >= wall_s:
                return

    @property
    def served_s(self) -> float:
        """Sim time served so far."""
        return self.board.time_s - self._start_s

    def summary(self) -> dict[str, Any]:
        """What was served: messages per channel, commands, drops, sim time."""
        counters = dict(getattr(self.transport, "counters", {}))
        dropped = {name: count for name, count in counters.items()
                   if name not in ("frames_ok",) and count}
        return {
            "robot": self.board.profile.name, "on": self.name, "timesync": self.timesync,
            "rate_hz": self.board.profile.control_rate_hz, "sim_time_s": round(self.served_s, 9),
            "passes": self.board.passes, "watchdog_timeouts": self.board.timeouts,
            "messages_sent": dict(self.board.published), "commands_received": dict(self.board.received),
            "commands_refused": dict(self.board.refused), "messages_ignored": dict(self.board.ignored),
            "dropped": dropped, "frames_ok": counters.get("frames_ok"),
            "truth_socket": None if self.truth_socket is None else str(self.truth_socket),
        }

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.transport.close()
        finally:
            if self._cleanup is not None:
                self._cleanup()

    def __enter__(self) -> "Served":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve(lc, robot="mbot-105", seed: int = 1, *, timesync: str = "bus", rate_hz: float = BOARD_RATE_HZ,
          record: bool = False, name: str = "lcm", calibration=None) -> Served:
    """The simulated board on an ``lcm.LCM`` bus: subscribed to the command
    channels, publishing the board's.  timesync: "bus" or "bridge" (module
    docstring); record: keep the sim log (``served.board.log``); calibration:
    the board's own (``Board``; ``botlab serve`` makes one by default)."""
    if timesync not in TIMESYNC_MODES:
        raise ValueError(f"unknown timesync {timesync!r}; valid: {', '.join(TIMESYNC_MODES)}")
    board = Board(robot, seed, rate_hz=rate_hz, record=record, calibration=calibration)
    transport = LcmTransport(lc, COMMAND_CHANNELS, name=name)
    return Served(board, transport, name, timesync=timesync)


def check_link_path(path: str | os.PathLike[str]) -> Path:
    """The symlink path to serve at: refused when it names an existing file or
    directory that is not a symlink (never replaced), or its folder is missing."""
    target = Path(path)
    if target.is_symlink():
        return target
    if target.exists():
        raise ValueError(f"{target}: exists and is not a symlink; refusing to replace it")
    if not target.parent.is_dir():
        raise ValueError(f"{target}: no such directory {str(target.parent)!r}")
    return target


#: A dangling link to a pseudo-terminal that no longer exists: a serve's, left
#: by one that was killed (a device's name never points into /dev/pts).
_PTS_LINK = re.compile(r"/dev/pts/[^/]+")


def lock_path(link: Path) -> Path:
    """The lock file beside a served link: held (flock) by the serve that made
    the link for as long as it runs, and holding its pid and the link's target."""
    return link.with_name(f".{link.name}.botlab-serve.lock")


class LinkClaim:
    """One serve's hold on its link path (``claim_link``): the lock file's fd,
    locked; ``note``: what was replaced, if anything (a stale link), for stderr."""

    def __init__(self, link: Path, lock_fd: int, note: str | None) -> None:
        self.link = link
        self.lock = lock_path(link)
        self.lock_fd = lock_fd
        self.note = note
        self.target: str | None = None

    def record(self, target: str) -> None:
        """Writes who serves and what the link points to, for a later serve to judge."""
        self.target = target
        os.ftruncate(self.lock_fd, 0)
        os.pwrite(self.lock_fd, f"pid {os.getpid()}\nlink {target}\n".encode(), 0)

    def link_to(self, target: str) -> None:
        """Makes the link point at target: recorded first (a serve killed from
        here on leaves a link its record names), then an atomic rename over the
        path, so a program opening it never sees it half made."""
        temporary = self.link.with_name(f".{self.link.name}.{os.getpid()}.tmp")
        try:
            if temporary.is_symlink():
                temporary.unlink()
            os.symlink(target, temporary)
            self.record(target)
            os.replace(temporary, self.link)
        except BaseException:
            if temporary.is_symlink():
                temporary.unlink()
            raise

    def release(self) -> None:
        """Removes the link if it is still this serve's, then the lock file."""
        if self.lock_fd < 0:
            return
        try:
            if self.target is not None and os.readlink(self.link) == self.target:
                self.link.unlink()
        except OSError:
            pass
        try:  # unlinked while still locked: a serve that opened it meanwhile sees a new file (claim_link)
            if os.path.samestat(os.fstat(self.lock_fd), os.stat(self.lock, follow_symlinks=False)):
                self.lock.unlink()
        except OSError:
            pass
        os.close(self.lock_fd)
        self.lock_fd = -1


def claim_link(path: str | os.PathLike[str]) -> LinkClaim:
    """Takes the path to serve at, or refuses it (ValueError naming the path).

    Refused: a path that exists and is not a symlink; a path another live
    serve holds (its lock file is locked: named with its pid); a symlink that
    is not a serve's own (to a device, such as udev's /dev/mbot_lcm, to a
    file, to a terminal another program holds).  Replaced, with a note: the
    link a killed serve left (its lock file is free and names that target), or
    a dangling link to a pseudo-terminal that no longer exists."""
    link = check_link_path(path)
    claim = LinkClaim(link, _lock(lock_path(link), link), None)
    try:
        previous = _read_record(claim.lock_fd)
        if link.is_symlink():
            target = os.readlink(link)
            if previous.get("link") == target:
                claim.note = (f"replacing the stale link {link} -> {target}: botlab serve pid "
                              f"{previous.get('pid', '?')}, which made it, is no longer running")
            elif _PTS_LINK.fullmatch(target) and not os.path.exists(target):
                claim.note = (f"replacing the stale link {link} -> {target}: that pseudo-terminal no longer exists "
                              f"(a serve that was killed)")
            else:
                raise ValueError(f"{link}: a symlink to {target}{_held_by(link)}, not a link botlab serve made; "
                                 f"refusing to replace it (remove it yourself if it is stale, or serve at another "
                                 f"path)")
    except BaseException:
        claim.release()  # the lock file goes too: it guarded nothing
        raise
    return claim


def _lock(lock: Path, link: Path) -> int:
    """The lock file, created if needed and locked; ValueError naming the live
    serve that holds it."""
    for _ in range(5):
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o644)
        except OSError as error:
            raise ValueError(f"{link}: cannot create its lock file {lock}: {os.strerror(error.errno)}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = _read_record(fd).get("pid")
            os.close(fd)
            who = (f"botlab serve pid {pid} ({process_command(int(pid))})" if pid and pid.isdigit()
                   else "a botlab serve that is starting (no pid recorded yet)")
            raise ValueError(f"{link}: already served by {who}; stop it first, or serve at another path") from None
        try:
            if os.path.samestat(os.fstat(fd), os.stat(lock, follow_symlinks=False)):
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)  # the serve that held it removed it on its way out: take the new one
    raise ValueError(f"{link}: its lock file {lock} keeps changing; is another serve starting and stopping?")


def _read_record(fd: int) -> dict[str, str]:
    try:
        text = os.pread(fd, 4096, 0).decode(errors="replace")
    except OSError:
        return {}
    return dict(line.split(" ", 1) for line in text.splitlines() if " " in line)


def _held_by(link: Path) -> str:
    """' (open in pid N (command))' when a process has the link's device open."""
    holders = holders_of(str(link))
    return "".join(f", open in pid {pid} ({command})" for pid, command in holders[:3])


def serve_serial(path: str | os.PathLike[str], robot="mbot-105", seed: int = 1, *,
                 rate_hz: float = BOARD_RATE_HZ, record: bool = False, calibration=None) -> Served:
    """The simulated board on a pseudo-terminal linked at `path` (module
    docstring).  The path is claimed by ``claim_link`` (a stale link of a
    killed serve replaced, with ``served.notes`` saying so; anything else that
    exists refused); at close the link is removed if it is still this one."""
    claim = claim_link(path)
    link = claim.link
    try:
        board = Board(robot, seed, rate_hz=rate_hz, record=record, calibration=calibration)
        master_fd, slave_fd = os.openpty()
    except BaseException:
        claim.release()
        raise
    try:
        configure_raw(slave_fd)
        claim.link_to(os.ttyname(slave_fd))
    except BaseException:
        os.close(master_fd)
        os.close(slave_fd)
        claim.release()
        raise
    transport = BoardSerialTransport(master_fd, slave_fd, f"serial:{link}")
    board.on_link_down = transport.on_link_down
    truth, truth_note = offer_truth(link, lambda: board.truth)  # the board's last pass: written whole

    def cleanup() -> None:
        try:
            if truth is not None:
                truth.close()
        finally:
            claim.release()

    served = Served(board, transport, str(link), timesync="bus", cleanup=cleanup)
    served.truth_socket = truth.path if truth is not None else None
    served.notes = ([claim.note] if claim.note else []) + [truth_note]
    return served


class _CallableModule(types.ModuleType):
    """``from botlab.mbot import serve`` gives this module (the import system
    sets the package attribute to it): calling it calls ``serve.serve``."""

    def __call__(self, lc, robot="mbot-105", seed: int = 1, **options) -> Served:
        return serve(lc, robot, seed, **options)


sys.modules[__name__].__class__ = _CallableModule

__all__ = ["BRIDGE_TIMESYNC_PERIOD_S", "BoardSerialTransport", "LinkClaim", "Served", "TIMESYNC_MODES",
           "check_link_path", "claim_link", "lcmtypes", "lock_path", "serve", "serve_serial"]
