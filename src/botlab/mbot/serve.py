"""The simulator served as an MBot: a ``Board`` on the board's serial link or on an LCM bus.

    >>> import lcm
    >>> from botlab.mbot import serve
    >>> lc = lcm.LCM("memq://")
    >>> served = serve(lc, robot="mbot-105", seed=1)     # the module is callable: serve.serve
    >>> served.advance(0.5)                            # no TIMESYNC on the bus: nothing published
    >>> served.board.published.total()
    0
    >>> lc.publish("MBOT_TIMESYNC", serve.lcmtypes.timestamp_t().encode())
    >>> served.advance(1.0)
    >>> abs(served.board.published["MBOT_ENCODERS"] - 220) <= 1   # one a pass at 220 Hz
    True
    >>> served.close()

Two ends:

- ``serve(lc, robot, seed)``: on an existing ``lcm.LCM`` (``memq://`` in one
  process): the board subscribes to the command channels and publishes its own.
  On a real robot the stock bridge (``lcm_serial_server``) sends the board a
  TIMESYNC once a second; here ``timesync`` says who does.  ``"bus"`` (the
  default of this API, so a test can let the watchdog trip): TIMESYNC must come
  on the MBOT_TIMESYNC channel, as the board requires it on its port.
  ``"bridge"`` (the default of ``botlab serve --lcm``, "the board plus the
  bridge in one process"): the embedded bridge sends one every
  ``BRIDGE_TIMESYNC_PERIOD_S`` of sim time from a host clock that starts at
  the wall clock and runs with the sim, so the robot is up while it is served
  (every 0.5 s where the stock bridge waits 1 s: the board's 1 s watchdog must
  never trip between two of them); TIMESYNCs on the bus are honoured as well.
  The embedded bridge's TIMESYNC is handed to the board, not published.
- ``serve_serial(path, robot, seed)``: a pseudo-terminal whose other end is
  linked at ``path`` (a symlink, as ``/dev/mbot_lcm`` names the real board's
  port), so the stock bridge or botlab's ``open_serial`` can open it as the
  board.  The peer may open and close it any number of times: this end holds
  the other end open itself, so a hang-up never ends serving, and frames
  written while nobody reads are dropped (``send_buffer_full``) once the
  terminal's buffer is full; when the watchdog takes the link down the frames
  not yet read are flushed, so a peer that opens the port later does not read
  stale ones.  Nothing is published before a TIMESYNC arrives over the port.
  ``close()`` removes the symlink.

Time: ``advance(seconds)`` runs that much sim time as fast as possible,
handling the messages that arrived before each main-loop pass;
``run(duration_s=None, rate=1.0)`` runs at ``rate`` times the wall clock
(``math.inf``: as fast as possible), waiting for messages between passes, for
``duration_s`` of sim time or until interrupted (KeyboardInterrupt, which the
CLI raises for SIGTERM too: the caller closes in ``finally``).
"""

from __future__ import annotations

import math
import os
import sys
import termios
import time
import types
from pathlib import Path
from typing import Any

from botlab.mbot import lcmtypes
from botlab.mbot.board import BOARD_RATE_HZ, Board
from botlab.mbot.transport import COMMAND_CHANNELS, LcmTransport, SerialTransport, configure_raw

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
          record: bool = False, name: str = "lcm") -> Served:
    """The simulated board on an ``lcm.LCM`` bus: subscribed to the command
    channels, publishing the board's.  timesync: "bus" or "bridge" (module
    docstring); record: keep the sim log (``served.board.log``)."""
    if timesync not in TIMESYNC_MODES:
        raise ValueError(f"unknown timesync {timesync!r}; valid: {', '.join(TIMESYNC_MODES)}")
    board = Board(robot, seed, rate_hz=rate_hz, record=record)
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


def serve_serial(path: str | os.PathLike[str], robot="mbot-105", seed: int = 1, *,
                 rate_hz: float = BOARD_RATE_HZ, record: bool = False) -> Served:
    """The simulated board on a pseudo-terminal linked at `path` (module
    docstring).  An existing symlink at path is replaced (a previous serve
    that was killed); any other file is refused."""
    link = check_link_path(path)
    board = Board(robot, seed, rate_hz=rate_hz, record=record)
    master_fd, slave_fd = os.openpty()
    try:
        configure_raw(slave_fd)
        slave_name = os.ttyname(slave_fd)
        temporary = link.with_name(f".{link.name}.{os.getpid()}.tmp")
        if temporary.is_symlink():
            temporary.unlink()
        os.symlink(slave_name, temporary)
        os.replace(temporary, link)
    except BaseException:
        os.close(master_fd)
        os.close(slave_fd)
        raise
    transport = BoardSerialTransport(master_fd, slave_fd, f"serial:{link}")
    board.on_link_down = transport.flush_unread

    def remove_link() -> None:
        try:
            if os.readlink(link) == slave_name:  # still ours: not replaced by another serve
                link.unlink()
        except OSError:
            pass

    return Served(board, transport, str(link), timesync="bus", cleanup=remove_link)


class _CallableModule(types.ModuleType):
    """``from botlab.mbot import serve`` gives this module (the import system
    sets the package attribute to it): calling it calls ``serve.serve``."""

    def __call__(self, lc, robot="mbot-105", seed: int = 1, **options) -> Served:
        return serve(lc, robot, seed, **options)


sys.modules[__name__].__class__ = _CallableModule

__all__ = ["BRIDGE_TIMESYNC_PERIOD_S", "BoardSerialTransport", "Served", "TIMESYNC_MODES", "check_link_path",
           "lcmtypes", "serve", "serve_serial"]
