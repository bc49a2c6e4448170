"""A real robot's run in the report: `botlab report --from-lcmlog FILE`.

The suite records its own lcm-logger file: the simulator served as an MBot on
a memq:// bus (botlab.mbot.serve), a logger subscribed to every channel that
writes each message with LCM's event-log writer at the time it receives it,
and a host that sends TIMESYNC, a VEL_CMD step and then a MOTOR_VEL_CMD step.
The report's step metrics are checked against the simulator's own (its log of
every control tick, not the LCM stream); its wheel speeds against the
simulator's measured ones; its counts against the board's own counters.
Truncated and corrupt copies are refused naming the file and the byte offset,
which the test knows from what it wrote.
"""

from __future__ import annotations

import importlib.util
import json
import math
import struct
from dataclasses import dataclass, field
from pathlib import Path

import lcm
import numpy as np
import pytest

from botlab.cli.app import main
from botlab.mbot import lcmtypes, serve
from botlab.mbot.wheels import motor_polarity, to_link
from botlab.metrics import step_metrics
from botlab.report.lcmlog import LcmLogError, lcmlog_sections, lcmlog_traces, read_lcmlog
from botlab.report.traces import MIN_HOLD_S, find_steps
from botlab.robot.profile import load_profile

EPOCH_US = 1_700_000_000_000_000   # the logger's clock at sim time 0 (2023-11-14)
PASS_S = 1.0 / 220.0               # one main-loop pass of the board
VX_STEP_M_S = 0.3
WHEEL_STEP_M_S = 0.2
HEADER_BYTES = 28                  # sync, event number, timestamp, channel length, data length


@dataclass
class Recording:
    path: Path
    events: list = field(default_factory=list)   # (offset, channel, data) as written
    vx_step_s: float = 0.0
    vx_back_s: float = 0.0
    wheel_step_s: float = 0.0
    end_s: float = 0.0
    board_log: object = None
    published: dict = field(default_factory=dict)
    polarity: tuple = (1, -1)


def record(path: Path) -> Recording:
    profile = load_profile("mbot-105")
    radius = profile.geometry.wheel_radius_m
    rec = Recording(path, polarity=motor_polarity(profile))
    lc = lcm.LCM("memq://")
    served = serve(lc, robot="mbot-105", seed=1, record=True)
    writer = lcm.EventLog(str(path), "w", overwrite=True)
    offset = [0]

    def now_us() -> int:
        return EPOCH_US + int(round(served.board.time_s * 1e6))

    def write(channel: str, data: bytes) -> None:
        writer.write_event(now_us(), channel, data)
        rec.events.append((offset[0], channel, bytes(data)))
        offset[0] += HEADER_BYTES + len(channel.encode()) + len(data)

    subscription = lc.subscribe(".*", write)   # the logger: every channel, as received

    def publish(channel: str, **fields) -> None:
        message = lcmtypes.CHANNELS[channel]()
        for name, value in fields.items():
            setattr(message, name, value)
        lc.publish(channel, message.encode())

    wheel = to_link(WHEEL_STEP_M_S / radius, WHEEL_STEP_M_S / radius, rec.polarity)
    try:
        for k in range(60):   # 6 s in slices of 0.1 s, as a host program would send
            t = served.board.time_s
            if k % 5 == 0:
                publish("MBOT_TIMESYNC", utime=now_us())
            if k < 40:
                vx = VX_STEP_M_S if 5 <= k < 25 else 0.0
                if k == 5:
                    rec.vx_step_s = t
                if k == 25:
                    rec.vx_back_s = t
                publish("MBOT_VEL_CMD", utime=now_us(), vx=vx, vy=0.0, wz=0.0)
            else:
                if k == 40:
                    rec.wheel_step_s = t
                publish("MBOT_MOTOR_VEL_CMD", utime=now_us(), velocity=wheel)
            if k == 30:  # what a real bus carries too: a garbled MBot message, another program's channel
                lc.publish("MBOT_VEL", b"\x00" * 12)
                lc.publish("LIDAR", b"scan")
            served.advance(0.1)
        while lc.handle_timeout(0) > 0:
            pass
        rec.end_s = served.board.time_s
    finally:
        lc.unsubscribe(subscription)
        writer.close()
        served.close()
    rec.board_log = served.board.log
    rec.published = dict(served.board.published)
    return rec


@pytest.fixture(scope="module")
def rec(tmp_path_factory) -> Recording:
    return record(tmp_path_factory.mktemp("lcmlog") / "run.lcm")


@pytest.fixture(scope="module")
def log(rec):
    return read_lcmlog(rec.path)


def sim_step(rec: Recording, column: str, start_s: float, hold_s: float, before: float, after: float):
    """The simulator's own metrics of a step: its log of every control tick."""
    t = rec.board_log.time_s
    inside = (t > start_s) & (t <= start_s + hold_s)
    y = rec.board_log[column][inside]
    return step_metrics(np.r_[start_s, t[inside]], np.r_[0.0, y - before], after - before)


# ---------------------------------------------------------------- reading

def test_every_event_is_read_and_the_mbot_channels_decoded(rec, log):
    assert log.event_count == len(rec.events)
    # the board's own counters: every message it published is decoded, no more
    for channel, count in rec.published.items():
        assert log.decoded[channel] == count, channel
    assert log.decoded["MBOT_VEL_CMD"] == 40 and log.decoded["MBOT_MOTOR_VEL_CMD"] == 20
    assert log.decoded["MBOT_TIMESYNC"] == 12
    # the garbled message and the foreign channel are counted and skipped
    assert dict(log.undecodable) == {"MBOT_VEL": 1}
    assert dict(log.other_channels) == {"LIDAR": 1}
    assert "fingerprint" in log.first_error["MBOT_VEL"] or "bytes" in log.first_error["MBOT_VEL"]
    assert log.start_utime == EPOCH_US


def test_wheel_speeds_are_in_botlabs_forward_sense(rec, log):
    traces = lcmlog_traces(log, load_profile("mbot-105"))
    raw_right = log.columns["MBOT_MOTOR_VEL"]["velocity"][:, 1]
    forward = traces.wheel_speed["right"]
    driving = forward > 0.1
    assert driving.sum() > 100
    assert np.all(raw_right[driving] < 0.0)  # on the link the mirrored right wheel reads negative
    # the simulator's own measured rim speeds, tick by tick (float32 on the wire)
    published = rec.board_log.measured_right_m_s[-len(forward):]
    np.testing.assert_allclose(forward, published, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(traces.wheel_speed["left"], rec.board_log.measured_left_m_s[-len(forward):],
                               rtol=1e-6, atol=1e-7)
    # a duty is the H-bridge's on the wire, botlab's forward duty in the trace
    np.testing.assert_allclose(traces.duty["right"], rec.board_log.duty_right[-len(forward):], rtol=1e-6, atol=1e-7)


def test_the_steps_are_found_with_the_simulators_own_metrics(rec, log):
    traces = lcmlog_traces(log, load_profile("mbot-105"))
    steps = find_steps(traces)
    found = [(s.command, s.column, round(s.time_s, 3), round(s.initial, 3), round(s.final, 3)) for s in steps]
    assert found == [
        ("body_command", "vx", round(rec.vx_step_s, 3), 0.0, VX_STEP_M_S),
        ("body_command", "vx", round(rec.vx_back_s, 3), VX_STEP_M_S, 0.0),
        ("wheel_command", "left", round(rec.wheel_step_s, 3), 0.0, WHEEL_STEP_M_S),
        ("wheel_command", "right", round(rec.wheel_step_s, 3), 0.0, WHEEL_STEP_M_S),
    ]
    # the logger stamps on receipt: times from the log's first event, which came at sim time 0
    up, down, left, right = steps
    assert up.hold_s == pytest.approx(2.0, abs=1e-3)
    assert down.hold_s == pytest.approx(rec.wheel_step_s - rec.vx_back_s, abs=1e-3)  # the wheel command took over
    expected = [
        (up, sim_step(rec, "measured_v_m_s", rec.vx_step_s, 2.0, 0.0, up.final)),
        (down, sim_step(rec, "measured_v_m_s", rec.vx_back_s, down.hold_s, up.final, 0.0)),
        (left, sim_step(rec, "measured_left_m_s", rec.wheel_step_s, left.hold_s, 0.0, left.final)),
        (right, sim_step(rec, "measured_right_m_s", rec.wheel_step_s, right.hold_s, 0.0, right.final)),
    ]
    for step, own in expected:
        m = step.metrics
        where = (step.channel, step.time_s)
        assert m.rise_time_s == pytest.approx(own.rise_time_s, abs=PASS_S), where
        assert m.overshoot_pct == pytest.approx(own.overshoot_pct, abs=0.5), where
        if math.isfinite(own.settling_time_s):
            assert m.settling_time_s == pytest.approx(own.settling_time_s, abs=2 * PASS_S), where
        assert m.steady_state_error == pytest.approx(own.steady_state_error, abs=1e-3), where
        assert m.iae == pytest.approx(own.iae, rel=0.05, abs=1e-4), where
    assert 0.0 < up.metrics.rise_time_s < 0.5 and up.metrics.iae > 0.0


def test_a_command_held_too_short_is_no_step(rec, log):
    traces = lcmlog_traces(log, load_profile("mbot-105"))
    # held: the vx step 2 s, its way back 1.5 s (until the wheel command), the wheel steps 2 s
    assert [(s.command, s.column) for s in find_steps(traces, min_hold_s=1.8)] == [
        ("body_command", "vx"), ("wheel_command", "left"), ("wheel_command", "right")]
    assert find_steps(traces, min_hold_s=10.0) == []
    assert MIN_HOLD_S < 1.5


def test_sections_hold_the_figures_and_metrics(log):
    sections = lcmlog_sections(log, load_profile("mbot-105"))
    assert [s.key for s in sections] == ["log", "wheels", "motion", "steps"]
    by = {s.key: s for s in sections}
    assert [f.name for f in by["wheels"].figures] == ["wheel-speeds", "duties"]
    assert [f.name for f in by["motion"].figures] == ["body-velocity", "path", "imu"]
    assert by["steps"].metrics["count"] == 4 and len(by["steps"].figures) == 4
    assert by["log"].metrics["undecodable"] == {"MBOT_VEL": 1}
    assert by["log"].metrics["events"] == log.event_count


# ---------------------------------------------------------------- refused logs

def copy_with(rec: Recording, tmp_path: Path, name: str, edit) -> Path:
    data = bytearray(rec.path.read_bytes())
    data = edit(data)
    target = tmp_path / name
    target.write_bytes(bytes(data))
    return target


def refusal(path: Path) -> LcmLogError:
    with pytest.raises(LcmLogError) as caught:
        read_lcmlog(path)
    assert str(path) in str(caught.value)
    assert f"byte offset {caught.value.offset}" in str(caught.value)
    return caught.value


def test_a_log_cut_inside_an_event_is_refused_at_that_events_offset(rec, tmp_path):
    last_offset, channel, data = rec.events[-1]
    cut = copy_with(rec, tmp_path, "cut.lcm", lambda d: d[:-3])
    error = refusal(cut)
    assert error.offset == last_offset and "truncated" in str(error)
    # cut inside the header of an event in the middle
    middle_offset = rec.events[len(rec.events) // 2][0]
    header = copy_with(rec, tmp_path, "header.lcm", lambda d: d[:middle_offset + 10])
    error = refusal(header)
    assert error.offset == middle_offset and "header" in str(error)


def test_a_corrupt_sync_word_is_refused_at_its_offset(rec, tmp_path):
    offset = rec.events[100][0]

    def flip(d):
        d[offset + 1] ^= 0xFF
        return d
    error = refusal(copy_with(rec, tmp_path, "sync.lcm", flip))
    assert error.offset == offset and "sync word" in str(error)


def test_a_corrupt_data_length_is_refused(rec, tmp_path):
    offset, channel, data = rec.events[200]
    shorter = len(data) - 5

    def shorten(d):
        d[offset + 24:offset + 28] = struct.pack(">i", shorter)
        return d
    error = refusal(copy_with(rec, tmp_path, "short.lcm", shorten))
    # the event now ends early: the next one is looked for where no event starts
    assert error.offset == offset + HEADER_BYTES + len(channel) + shorter

    def lengthen(d):
        d[offset + 24:offset + 28] = struct.pack(">i", 10 ** 9)
        return d
    error = refusal(copy_with(rec, tmp_path, "long.lcm", lengthen))
    assert error.offset == offset and "corrupt" in str(error)


def test_a_file_that_is_no_log_is_refused_at_byte_0(tmp_path):
    text = tmp_path / "notes.lcm"
    text.write_text("not an LCM log at all\n")
    assert refusal(text).offset == 0
    empty = tmp_path / "empty.lcm"
    empty.write_bytes(b"")
    assert refusal(empty).offset == 0


# ---------------------------------------------------------------- the command

def test_report_from_lcmlog_writes_the_page_and_metrics(rec, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["report", "--from-lcmlog", str(rec.path), "--robot", "mbot-105", "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["index"] == str(out / "index.html")
    page = (out / "index.html").read_text(encoding="utf-8")
    assert page.count("<img ") == 2 + 3 + 4 and "Table 1." in page and "Table 2." in page
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["log"]["events"] == len(rec.events)
    steps = {k: v for k, v in metrics["steps"].items() if k != "count"}
    assert len(steps) == 4
    assert [steps[f"step_{i}"]["command"] for i in range(1, 5)] == [
        "MBOT_VEL_CMD vx", "MBOT_VEL_CMD vx", "MBOT_MOTOR_VEL_CMD left", "MBOT_MOTOR_VEL_CMD right"]
    up = steps["step_1"]
    own = sim_step(rec, "measured_v_m_s", rec.vx_step_s, 2.0, 0.0, up["to"])
    assert up["rise_time_s"] == pytest.approx(own.rise_time_s, abs=PASS_S)
    # a report directory like the lab's: it re-renders
    assert main(["report", "--from", str(out)]) == 0


@pytest.mark.parametrize("damage", ["truncated", "corrupt"])
def test_report_refuses_a_damaged_log_and_writes_nothing(rec, tmp_path, capsys, damage):
    offset = rec.events[50][0]

    def edit(d):
        if damage == "truncated":
            return d[:offset + 40]
        d[offset:offset + 4] = b"\x00\x00\x00\x00"
        return d
    bad = copy_with(rec, tmp_path, f"{damage}.lcm", edit)
    out = tmp_path / "report"
    assert main(["report", "--from-lcmlog", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and f"byte offset {offset}" in err and damage in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [bad.name]


def test_report_arguments_are_checked_before_reading(rec, tmp_path, capsys):
    assert main(["report", "--from-lcmlog", str(tmp_path / "missing.lcm"), "--out", str(tmp_path / "r")]) == 2
    assert "missing.lcm" in capsys.readouterr().err
    assert main(["report", "--from", str(tmp_path), "--robot", "mbot-105"]) == 2
    assert "--robot" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["report"])  # one of --from, --from-lcmlog
    capsys.readouterr()


def test_mcap_conversion_or_its_refusal(rec, tmp_path, capsys):
    target = tmp_path / "run.mcap"
    out = tmp_path / "report"
    code = main(["report", "--from-lcmlog", str(rec.path), "--out", str(out), "--mcap", str(target)])
    err = capsys.readouterr().err
    if importlib.util.find_spec("botlab.view.lcmlog") is None:
        assert code == 2 and "--mcap" in err and "not available" in err
        assert not out.exists() and not target.exists()
    else:
        assert code == 0, err
        assert target.is_file() and target.stat().st_size > 0
