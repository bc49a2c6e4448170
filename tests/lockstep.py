"""A host and a served board in lockstep over a real pseudo-terminal, in one
process: the link's tests without the wall clock in the loop (docs/mbot.md,
"botlab on a host", the tests).

``serve_serial`` serves the board on a pty; the host's ``Link`` opens the port
with ``open_serial`` and speaks the serial framing, as ``--link serial:P``
does.  Its pump runs one board pass per read of the host, once every byte
the host wrote has reached the board; the read returns once every byte the
pass wrote has reached the host (a pty hands bytes over asynchronously: a
loaded machine delays some of them).  So each run is the same, byte for byte,
whatever the machine's load, and the link adds its own latency in board time
only.
"""

from __future__ import annotations

import contextlib
import time
from typing import Iterator

#: One pass of the board's 220 Hz main loop: what the pump advances.
PASS_S = 1.0 / 220.0
#: A fail-safe for bytes that never arrive (a broken pty); a pass's bytes
#: take microseconds, or a loaded machine's scheduling delay.
DELIVERY_FAIL_SAFE_S = 10.0
#: The host's encoder timeout in lockstep: wall time means nothing here (the
#: pump, not a clock, paces the board), so only a board stuck for good trips it.
LOCKSTEP_ENCODER_TIMEOUT_S = 5.0


class WholePasses:
    """The host's end of the port (a PortTransport), reading each pass whole:
    receive() returns once it has read every byte the board has written."""

    def __init__(self, port, board_transport) -> None:
        self._port = port
        self._board = board_transport

    def __getattr__(self, name: str):
        return getattr(self._port, name)

    def receive(self, timeout_s: float = 0.0):
        messages = self._port.receive(0.0)
        deadline = time.monotonic() + DELIVERY_FAIL_SAFE_S
        while self._port.bytes_read < self._board.bytes_written:
            if time.monotonic() > deadline:
                raise AssertionError(f"{self._port.name}: {self._board.bytes_written - self._port.bytes_read} "
                                     f"bytes the board wrote never arrived")
            messages += self._port.receive(0.01)
        return messages


def pump_one_pass(served, port) -> None:
    """The host's frames handed to the board, then one pass of its loop."""
    deadline = time.monotonic() + DELIVERY_FAIL_SAFE_S
    while served.transport.bytes_read < port.bytes_written:
        if time.monotonic() > deadline:
            raise AssertionError(f"{served.name}: {port.bytes_written - served.transport.bytes_read} bytes the "
                                 f"host wrote never arrived")
        served.handle_pending(0.01)
    served.advance(PASS_S)


@contextlib.contextmanager
def lockstep_link(path, robot: str = "mbot-105", seed: int = 1, calibration=None) -> Iterator[tuple]:
    """(served, link): the board served at path (``serve_serial``, seed and
    board calibration as ``botlab serve --seed --calibration``) and the host's
    Link on it, connected; both closed at the end, the host's stop first."""
    from botlab.mbot.link import Link
    from botlab.mbot.serve import serve_serial
    from botlab.mbot.transport import open_serial

    served = serve_serial(path, robot, seed, calibration=calibration)
    try:
        port = open_serial(str(path))
        link = Link(WholePasses(port, served.transport), send_timesync=True, pump=lambda: pump_one_pass(served, port),
                    encoder_timeout_s=LOCKSTEP_ENCODER_TIMEOUT_S)
        try:
            link.wait_for_board(3.0, f"no board answering on {path}")
            yield served, link
        finally:
            link.close()
    finally:
        served.close()


@contextlib.contextmanager
def memq_lockstep(robot: str = "mbot-105", seed: int = 1, passes_per_read: int = 1) -> Iterator[tuple]:
    """(served, link) on an in-process LCM bus (memq://): the board serves
    `passes_per_read` passes for each read of the host (more than one: the
    host's commands reach the motors that much later).  Connected; both closed
    at the end, the host's stop first."""
    import lcm

    from botlab.mbot import serve
    from botlab.mbot.link import Link
    from botlab.mbot.transport import BOARD_CHANNELS, LcmTransport

    lc = lcm.LCM("memq://")
    served = serve(lc, robot=robot, seed=seed)
    try:
        link = Link(LcmTransport(lc, BOARD_CHANNELS, name="lcm:memq://"), send_timesync=True,
                    pump=lambda: served.advance(passes_per_read * PASS_S),
                    encoder_timeout_s=LOCKSTEP_ENCODER_TIMEOUT_S)
        try:
            link.wait_for_board(3.0, "no board")
            yield served, link
        finally:
            link.close()
    finally:
        served.close()
