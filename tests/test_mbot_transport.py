"""The serial transport's two guarantees at the edges of a link (issue 18): frames
are whole on the wire whatever the port takes, and the frames read in the call that
sees the other end close are handed out before the close is.  Both lost an exiting
host's stop frames: tests/test_mbot_link.py's Ctrl-C test failed 8 times in 10 at load
5 on the second, and the first cuts a frame whenever a port is full."""

from __future__ import annotations

import os

import pytest

from botlab.mbot import frame
from botlab.mbot.transport import LinkClosed, SerialTransport, configure_raw

STOP = {"utime": 0, "pwm": [0.0, 0.0, 0.0]}


def test_the_frames_read_with_the_other_ends_close_come_before_it():
    master, slave = os.openpty()
    configure_raw(slave)
    board = SerialTransport(master, "board")
    try:
        for _ in range(3):
            os.write(slave, frame.encode("MBOT_MOTOR_PWM_CMD", STOP))
        os.close(slave)  # the host's exit: its frames and the end in one read of the board's
        got = board.receive(0.5)
        assert [channel for channel, _ in got] == ["MBOT_MOTOR_PWM_CMD"] * 3
        with pytest.raises(LinkClosed):
            board.receive(0.5)
    finally:
        board.close()


def test_a_frame_the_port_takes_in_part_is_finished_before_the_next():
    """A pseudo-terminal takes what fits of a write (a pipe would refuse it whole)."""
    master, slave = os.openpty()
    configure_raw(slave)
    os.set_blocking(master, False)
    host = SerialTransport(slave, "host")
    try:
        sent = 0
        while host.dropped["send_partial"] == 0:  # nobody reads: the port fills
            host.send("MBOT_MOTOR_PWM_CMD", STOP)
            sent += 1
            assert sent < 100_000, "the port never took a frame in part"
        assert host.pending_bytes > 0
        host.send("MBOT_MOTOR_PWM_CMD", STOP)  # still full: dropped whole, never cut
        assert host.dropped["send_buffer_full"] >= 1
        decoder = frame.FrameDecoder()
        got = []
        while host.pending_bytes or len(got) < sent:
            try:
                got += decoder.feed(os.read(master, 4096))  # the board reads
            except BlockingIOError:
                pass
            if host.pending_bytes:
                host.flush_pending()
            assert len(got) <= sent
            if not host.pending_bytes and len(got) < sent:
                continue
        host.send("MBOT_MOTOR_PWM_CMD", STOP)  # after the cut frame's end: whole
        got += decoder.feed(os.read(master, 4096))
        assert len(got) == sent + 1
        assert decoder.counters["dropped_bad_checksum"] == decoder.counters["dropped_bad_header"] == 0
    finally:
        host.close()
        os.close(master)
