"""A long LCM log read as a stream, and a log whose clock goes back (issue 18, defects 10 and 11).

The logs here are written with LCM's own event-log writer from messages made
with the project's types: a board publishing at the stock 220 Hz (ENCODERS,
ODOMETRY, IMU, VEL, MOTOR_VEL, MOTOR_PWM each pass) and a host commanding
MBOT_VEL_CMD every 0.1 s; the board's measured speed is a first-order
response (tau 50 ms) to the command, so the steps have known shapes.  What is
expected is worked out from how the log was written, not from the reader.
"""

from __future__ import annotations

import inspect
import json
import math
import tracemalloc
from pathlib import Path

import lcm
import numpy as np
import pytest

from botlab.cli.app import main
from botlab.mbot import lcmtypes
from botlab.report import lcmlog
from botlab.report.lcmlog import (KEPT_FIELDS, LogBuilder, iter_events, lcmlog_sections, lcmlog_traces,
                                  message_dtype, read_lcmlog, thin_path, thin_series)
from botlab.report.traces import find_steps
from botlab.robot.profile import load_profile

EPOCH_US = 1_700_000_000_000_000
PASS_HZ = 220
TAU_S = 0.05
RADIUS_M = 0.0416
BOARD = ("MBOT_ENCODERS", "MBOT_ODOMETRY", "MBOT_IMU", "MBOT_VEL", "MBOT_MOTOR_VEL", "MBOT_MOTOR_PWM")


def command_at(t_s: float) -> float:
    """The host's forward speed: 0.3 m/s from 1 s, 0 from 2.5 s, 0.2 from 3.5 s."""
    return 0.3 if 1.0 <= t_s < 2.5 else (0.2 if t_s >= 3.5 else 0.0)


def message(channel: str, utime: int, **fields):
    m = lcmtypes.CHANNELS[channel]()
    m.utime = utime
    for name, value in fields.items():
        setattr(m, name, value)
    return m.encode()


def write_log(path: Path, passes: int, jump_at_pass: int | None = None, jump_back_s: float = 2.0) -> list:
    """The log (module docstring) of `passes` board passes; from pass
    jump_at_pass on, the logger's clock reads jump_back_s less.  Returns the
    events as written: (event number, true time us, stamped time us, channel)."""
    writer = lcm.EventLog(str(path), "w", overwrite=True)
    written = []
    v = x = 0.0
    alpha = 1.0 - math.exp(-1.0 / (PASS_HZ * TAU_S))

    def write(true_us: int, channel: str, data: bytes) -> None:
        back = jump_at_pass is not None and true_us >= EPOCH_US + round(jump_at_pass * 1e6 / PASS_HZ)
        stamped = true_us - (round(jump_back_s * 1e6) if back else 0)
        writer.write_event(stamped, channel, data)
        written.append((len(written), true_us, stamped, channel))

    try:
        for k in range(passes):
            t_s = k / PASS_HZ
            us = EPOCH_US + round(t_s * 1e6)
            if k % 22 == 0:  # every 0.1 s, just before the pass
                write(us, "MBOT_VEL_CMD", message("MBOT_VEL_CMD", us, vx=command_at(t_s), vy=0.0, wz=0.0))
            v += alpha * (command_at(t_s) - v)
            x += v / PASS_HZ
            w = v / RADIUS_M
            fields = {"MBOT_ENCODERS": {"ticks": [k, -k, 0], "delta_ticks": [1, -1, 0], "delta_time": 4545},
                      "MBOT_ODOMETRY": {"x": x, "y": 0.0, "theta": 0.0},
                      "MBOT_IMU": {"gyro": [0.0, 0.0, 0.01]},
                      "MBOT_VEL": {"vx": v, "vy": 0.0, "wz": 0.0},
                      "MBOT_MOTOR_VEL": {"velocity": [w, -w, 0.0]},
                      "MBOT_MOTOR_PWM": {"pwm": [0.5 * v, -0.5 * v, 0.0]}}
            for j, channel in enumerate(BOARD):  # the logger receives them 10 us apart
                write(us + 10 * (j + 1), channel, message(channel, us, **fields[channel]))
    finally:
        writer.close()
    return written


# ---------------------------------------------------------------- defect 10: streamed

def test_the_reader_is_a_stream_of_events(tmp_path):
    path = tmp_path / "run.lcm"
    written = write_log(path, 300)
    events = iter_events(path)
    assert inspect.isgenerator(events)
    first = next(events)  # one event read; the rest of the file is not
    assert first[1:3] == (written[0][2], "MBOT_VEL_CMD")
    assert sum(1 for _ in events) == len(written) - 1
    log = read_lcmlog(path)
    assert not hasattr(log, "events") and log.event_count == len(written)
    assert set(log.columns) == {c for c in KEPT_FIELDS if c in dict.fromkeys(BOARD + ("MBOT_VEL_CMD",))}
    assert all(isinstance(v, np.ndarray) for c in log.columns.values() for v in c.values())


def test_the_bulk_decode_is_lcmtypes_decode_message_by_message(tmp_path):
    """A second method: every kept field of every message, decoded by numpy in
    chunks, equals what botlab.mbot.lcmtypes.decode gives for that event."""
    path = tmp_path / "run.lcm"
    write_log(path, 400)
    log = read_lcmlog(path)
    reader = lcm.EventLog(str(path), "r")
    by_channel: dict[str, list] = {}
    for number, event in enumerate(reader):
        if event.channel in KEPT_FIELDS:
            by_channel.setdefault(event.channel, []).append((number, event.timestamp,
                                                             lcmtypes.decode(event.channel, event.data)))
    reader.close()
    assert set(by_channel) == set(log.columns)
    for channel, messages in by_channel.items():
        columns = log.columns[channel]
        assert columns["index"].tolist() == [n for n, _, _ in messages]
        np.testing.assert_array_equal(columns["t_s"], [(t - EPOCH_US) / 1e6 for _, t, _ in messages])
        for name in KEPT_FIELDS[channel]:
            np.testing.assert_array_equal(columns[name], np.array([getattr(m, name) for _, _, m in messages],
                                                                  dtype=np.float32), err_msg=f"{channel}.{name}")


def test_message_dtype_is_the_lcm_layout_of_every_fixed_size_type():
    for message_type in lcmtypes.TYPES:
        dtype = message_dtype(message_type)
        if message_type.__name__ == "path2D_t":  # a variable-length array of a nested type
            assert dtype is None
            continue
        assert dtype.itemsize == len(message_type().encode()), message_type.__name__


def _peak_bytes(path: Path) -> tuple[int, int]:
    """(tracemalloc peak while the log is read, bytes of its kept columns)."""
    tracemalloc.start()
    try:
        log = read_lcmlog(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak, sum(v.nbytes for c in log.columns.values() for v in c.values())


def test_reading_holds_no_more_per_event_than_the_kept_columns(tmp_path, monkeypatch):
    """Doubling the log adds to the reader's peak memory no more than its
    kept columns grow (numpy: 8-byte times and event numbers and the fields'
    float32s, 16 to 40 bytes a message), plus a quarter: a column's spare
    capacity (at most an eighth) and the copy of one column as it grows (a
    column is at most 12 bytes a message of the 27 kept on average): not
    the Python objects of every event (lcm.Event, its bytes, the decoded
    message: several hundred bytes each, as the reader held before).  The
    read buffer and the chunks are made small, so that these logs span many
    of each."""
    monkeypatch.setattr(lcmlog, "READ_BYTES", 1 << 16)
    monkeypatch.setattr(lcmlog, "CHUNK_MESSAGES", 512)
    short, long = tmp_path / "short.lcm", tmp_path / "long.lcm"
    n_short = len(write_log(short, 6000))
    n_long = len(write_log(long, 12000))
    peak_short, kept_short = _peak_bytes(short)
    peak_long, kept_long = _peak_bytes(long)
    added_events = n_long - n_short
    assert kept_long - kept_short < 40 * added_events  # the kept columns themselves: under 40 bytes an event
    assert peak_long - peak_short <= 1.25 * (kept_long - kept_short)
    # and what is held besides the columns is bounded: the read buffer, joined once, and a chunk per channel
    bound = 3 * lcmlog.READ_BYTES + len(lcmtypes.CHANNELS) * lcmlog.CHUNK_MESSAGES * (96 + 16) * 2
    assert peak_long - kept_long <= bound


def test_a_long_series_is_thinned_to_the_same_extremes_per_pixel_column():
    t = np.linspace(0.0, 100.0, 200_001)
    y = np.sin(t * 7.0) + (t > 50.0)  # a step in the middle
    y[12345] = 5.0                     # a spike: one sample
    y[23456] = np.nan
    tt, yy = thin_series(t, y, slices=100)
    assert tt.size <= 4 * 100 and np.all(np.diff(tt) >= 0)
    edges = np.linspace(0.0, 100.0, 101)
    for k in range(100):  # every slice keeps its own lowest and highest, first and last
        inside = (t >= edges[k]) & ((t < edges[k + 1]) if k < 99 else (t <= edges[k + 1]))
        kept = (tt >= edges[k]) & ((tt < edges[k + 1]) if k < 99 else (tt <= edges[k + 1]))
        assert np.nanmax(yy[kept]) == np.nanmax(y[inside]) and np.nanmin(yy[kept]) == np.nanmin(y[inside])
        assert tt[kept][0] == t[inside][0] and tt[kept][-1] == t[inside][-1]
    assert 5.0 in yy
    short = np.arange(10.0)
    assert thin_series(short, short)[0].size == 10
    x = np.cos(np.linspace(0, 20, 100_000))
    px, py = thin_path(x, np.sin(np.linspace(0, 20, 100_000)), cells=400)
    assert px.size < 100_000 // 10 and (px[0], px[-1]) == (x[0], x[-1])


# ---------------------------------------------------------------- defect 11: time that goes back

PASSES = 1100                    # 5 s of the board
JUMP_PASS = 660                  # at 3.0 s the logger's clock goes back 2 s


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("jump")
    straight, jumped = folder / "straight.lcm", folder / "jumped.lcm"
    return (straight, write_log(straight, PASSES)), (jumped, write_log(jumped, PASSES, JUMP_PASS))


def test_the_jump_is_found_and_time_made_non_decreasing_by_the_stated_rule(logs):
    (_, truth), (jumped, written) = logs
    log = read_lcmlog(jumped)
    first_back = next(number for number, true_us, stamped, _ in written if stamped != true_us)
    assert len(log.time_jumps) == 1
    jump = log.time_jumps[0]
    assert (jump.event, jump.channel) == (first_back, written[first_back][3])
    assert jump.utime == written[first_back][2] and jump.previous_utime == written[first_back - 1][2]
    assert jump.back_s == pytest.approx(2.0 - (written[first_back][1] - written[first_back - 1][1]) / 1e6)
    # the rule: file order stands; from the jump on, times are shifted so that
    # the event after it is stamped as the one before; expected from the truth:
    gap_us = written[first_back][1] - written[first_back - 1][1]
    expected = {}
    for number, true_us, _, channel in written:
        expected.setdefault(channel, []).append(true_us - (gap_us if number >= first_back else 0))
    for channel, columns in log.columns.items():
        assert np.all(np.diff(columns["t_s"]) >= 0), channel
        np.testing.assert_allclose(columns["t_s"], (np.array(expected[channel]) - EPOCH_US) / 1e6, atol=1e-9,
                                   err_msg=channel)
    assert log.duration_s == pytest.approx((written[-1][1] - gap_us - written[0][1]) / 1e6)
    assert log.rate_hz("MBOT_VEL") == pytest.approx(PASS_HZ, rel=2e-3)


def test_the_steps_of_a_jumped_log_are_those_of_the_straight_one(logs):
    (straight, _), (jumped, _) = logs
    profile = load_profile("mbot-105")
    own = find_steps(lcmlog_traces(read_lcmlog(straight), profile))
    found = find_steps(lcmlog_traces(read_lcmlog(jumped), profile))
    assert [(s.column, s.initial, s.final) for s in own] == [("vx", 0.0, pytest.approx(0.3)),
                                                             ("vx", pytest.approx(0.3), 0.0),
                                                             ("vx", 0.0, pytest.approx(0.2))]
    assert len(found) == len(own)
    for a, b in zip(found, own):
        # the jump (between two passes, 1/220 s apart) removes one pass gap from later times
        assert a.time_s == pytest.approx(b.time_s, abs=1.01 / PASS_HZ)
        assert a.metrics.rise_time_s == pytest.approx(b.metrics.rise_time_s, abs=1.01 / PASS_HZ)
        assert a.metrics.overshoot_pct == pytest.approx(b.metrics.overshoot_pct, abs=1e-6)


def test_report_warns_of_the_jump_and_its_mcap_times_never_go_back(logs, tmp_path, capsys):
    from mcap.reader import make_reader

    (_, _), (jumped, written) = logs
    first_back = next(number for number, true_us, stamped, _ in written if stamped != true_us)
    out, mcap = tmp_path / "report", tmp_path / "run.mcap"
    assert main(["report", "--from-lcmlog", str(jumped), "--out", str(out), "--mcap", str(mcap), "--json"]) == 0
    err = capsys.readouterr().err
    warning = next(line for line in err.splitlines() if "warning" in line)
    assert str(jumped) in warning and f"event {first_back} ({written[first_back][3]}" in warning
    assert str(written[first_back][2]) in warning and str(written[first_back - 1][2]) in warning
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["log"]["duration_s"] == pytest.approx((PASSES - 1) / PASS_HZ, abs=1.01 / PASS_HZ)
    assert [j["event"] for j in metrics["log"]["time_jumps"]] == [first_back]
    assert metrics["steps"]["count"] == 3
    assert "went back" in (out / "index.html").read_text()
    with open(mcap, "rb") as stream:
        times: dict[str, list[int]] = {}
        for _schema, channel, msg in make_reader(stream).iter_messages(log_time_order=False):
            times.setdefault(channel.topic, []).append(msg.log_time)
    assert times["/pose/odometry"]
    for topic, stamps in times.items():
        assert all(b >= a for a, b in zip(stamps, stamps[1:])), topic


def test_events_not_from_a_file_are_read_the_same_way(logs):
    (_, _), (jumped, _) = logs
    reader = lcm.EventLog(str(jumped), "r")
    built = LogBuilder().feed((None, e.timestamp, e.channel, e.data) for e in reader).log()
    reader.close()
    from_file = read_lcmlog(jumped)
    assert built.event_count == from_file.event_count and len(built.time_jumps) == 1
    assert built.time_jumps[0].offset is None and "byte offset" not in built.time_jumps[0].describe("x")
    for channel, columns in from_file.columns.items():
        np.testing.assert_array_equal(built.columns[channel]["t_s"], columns["t_s"])
    sections = lcmlog_sections(from_file, load_profile("mbot-105"))
    assert any("went back 1 time" in p for p in sections[0].paragraphs)
