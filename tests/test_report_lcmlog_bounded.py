"""A long LCM log in bounded memory (issue 18, defect 10): the page and the MCAP built
as the log's batches go by, in two readings (scan_lcmlog, iter_batches).

The logs are written with LCM's own event-log writer from messages made with the
project's types, in several shapes: steps of the body command, wheel and duty
commands that take over from it, a clock that goes back, fast-changing commands
with NaNs and a jittering path, a board without odometry or IMU.  For each, the
streamed page is held to the whole-column one (every sample in memory, then
find_steps, then thin_series / thin_path: the path of the page before) with the
read buffer, the batches and the figures' slices made small, so that each log
spans many of each; the streamed MCAP to the one written from whole columns.
Memory: tracemalloc's peak over the whole streamed path, for a log and its
double and quadruple, and a control with the batching switched off.
"""

from __future__ import annotations

import math
import tracemalloc
from pathlib import Path

import lcm
import numpy as np
import pytest

from botlab.mbot import lcmtypes
from botlab.metrics import step_metrics
from botlab.report import lcmlog, traces
from botlab.report.lcmlog import (LcmLogError, iter_batches, lcmlog_sections, lcmlog_traces, read_lcmlog,
                                  scan_lcmlog, thin_path, thin_series)
from botlab.report.traces import StepStream, find_steps, trace_sections
from botlab.robot.profile import load_profile

EPOCH_US = 1_700_000_000_000_000
PASS_HZ = 220
TAU_S = 0.05
RADIUS_M = 0.0416
BOARD = ("MBOT_ENCODERS", "MBOT_ODOMETRY", "MBOT_IMU", "MBOT_VEL", "MBOT_MOTOR_VEL", "MBOT_MOTOR_PWM")
EPS = float(np.finfo(float).eps)


def message(channel: str, utime: int, **fields) -> bytes:
    m = lcmtypes.CHANNELS[channel]()
    m.utime = utime
    for name, value in fields.items():
        setattr(m, name, value)
    return m.encode()


def steps_plan(t_s: float) -> list:
    """The body command: 0.3 m/s from 1 s, 0 from 2.5 s, 0.2 from 3.5 s on (a long last hold)."""
    return [("MBOT_VEL_CMD", {"vx": 0.3 if 1.0 <= t_s < 2.5 else (0.2 if t_s >= 3.5 else 0.0), "vy": 0.0,
                              "wz": 0.5 if 2.0 <= t_s < 4.0 else 0.0})]


def takeover_plan(t_s: float) -> list:
    """The body command, then wheel commands, then duties, then the body command again."""
    if t_s < 2.0:
        return [("MBOT_VEL_CMD", {"vx": 0.25 if t_s >= 0.5 else 0.0, "vy": 0.0, "wz": 0.0})]
    if t_s < 4.0:
        w = 0.15 / RADIUS_M if t_s < 3.0 else 0.3 / RADIUS_M
        return [("MBOT_MOTOR_VEL_CMD", {"velocity": [w, -w, 0.0]})]
    if t_s < 5.0:
        return [("MBOT_MOTOR_PWM_CMD", {"pwm": [0.4, -0.4, 0.0]})]
    return [("MBOT_VEL_CMD", {"vx": -0.2, "vy": 0.0, "wz": 0.3})]


def fast_plan(rng):
    """Commands that change every 0.1 s (no step) but for a few held ones."""
    def plan(t_s: float) -> list:
        held = int(t_s) % 3 == 0  # held through whole seconds 0, 3, 6, ...: steps
        vx = 0.1 * (int(t_s) % 4) if held else float(rng.uniform(-0.3, 0.3))
        return [("MBOT_VEL_CMD", {"vx": vx, "vy": 0.0, "wz": float(rng.uniform(-1, 1)) if not held else 0.0})]
    return plan


def write_log(path: Path, passes: int, plan=steps_plan, *, board=BOARD, jump_at_pass: int | None = None,
              nan_every: int | None = None, jitter_m: float = 0.0, seed: int = 1) -> int:
    """A board at 220 Hz following a host that sends plan(t) every 0.1 s (a first-order
    response, tau 50 ms, to the last body or wheel command); from jump_at_pass on, the
    logger's clock reads 2 s less.  Returns the number of events written."""
    rng = np.random.default_rng(seed)
    writer = lcm.EventLog(str(path), "w", overwrite=True)
    alpha = 1.0 - math.exp(-1.0 / (PASS_HZ * TAU_S))
    v = wz = x = y = heading = 0.0
    wheel = [0.0, 0.0]
    target = {"v": 0.0, "wz": 0.0, "wheels": None}
    count = 0
    try:
        for k in range(passes):
            t_s = k / PASS_HZ
            us = EPOCH_US + round(t_s * 1e6)
            stamp = us - (2_000_000 if jump_at_pass is not None and k >= jump_at_pass else 0)
            if k % 22 == 0:
                for channel, fields in plan(t_s):
                    writer.write_event(stamp, channel, message(channel, us, **fields))
                    count += 1
                    if channel == "MBOT_VEL_CMD":
                        target.update(v=fields["vx"], wz=fields["wz"], wheels=None)
                    elif channel == "MBOT_MOTOR_VEL_CMD":
                        target["wheels"] = [fields["velocity"][0] * RADIUS_M, -fields["velocity"][1] * RADIUS_M]
            goal = target["wheels"] or [target["v"], target["v"]]
            wheel = [w + alpha * (g - w) for w, g in zip(wheel, goal)]
            v, wz = 0.5 * (wheel[0] + wheel[1]), wz + alpha * (target["wz"] - wz)
            heading += wz / PASS_HZ
            x += v * math.cos(heading) / PASS_HZ + jitter_m * rng.normal()
            y += v * math.sin(heading) / PASS_HZ + jitter_m * rng.normal()
            bad = nan_every is not None and k % nan_every == 7
            fields = {"MBOT_ENCODERS": {"ticks": [k, -k, 0], "delta_ticks": [1, -1, 0], "delta_time": 4545},
                      "MBOT_ODOMETRY": {"x": math.nan if bad else x, "y": y, "theta": heading},
                      "MBOT_IMU": {"gyro": [0.0, 0.0, wz + 0.01], "angles_rpy": [0.0, 0.0, heading]},
                      "MBOT_VEL": {"vx": math.nan if bad else v, "vy": 0.0, "wz": wz},
                      "MBOT_MOTOR_VEL": {"velocity": [wheel[0] / RADIUS_M, -wheel[1] / RADIUS_M, 0.0]},
                      "MBOT_MOTOR_PWM": {"pwm": [0.5 * wheel[0], -0.5 * wheel[1], 0.0]}}
            for j, channel in enumerate(board):  # the logger receives them 10 us apart
                writer.write_event(stamp + 10 * (j + 1), channel, message(channel, us, **fields[channel]))
                count += 1
    finally:
        writer.close()
    return count


@pytest.fixture
def small(monkeypatch):
    """Buffers, batches and figure slices made small, so that a few seconds of log
    span many of each (a batch every 48 messages of a channel: about 300 events)."""
    monkeypatch.setattr(lcmlog, "READ_BYTES", 4096)
    monkeypatch.setattr(lcmlog, "CHUNK_MESSAGES", 48)
    monkeypatch.setattr(lcmlog, "FEED_EVENTS", 100)
    monkeypatch.setattr(lcmlog, "THIN_SLICES", 40)
    monkeypatch.setattr(lcmlog, "PATH_CELLS", 60)
    monkeypatch.setattr(lcmlog, "MAX_PATH_POINTS", 150)
    monkeypatch.setattr(traces, "MAX_STEP_WINDOW_S", 1.2)


# ---------------------------------------------------------------- the page before: whole columns

def whole_column_sections(log, profile) -> list:
    """The page as it was built before the streaming: every sample of every trace
    in memory, find_steps over them, then each wheels and motion figure thinned."""
    sections = [lcmlog._log_section(log, profile), *trace_sections(lcmlog_traces(log, profile))]
    held = drawn = 0
    for section in sections:
        if section.key not in ("wheels", "motion"):
            continue
        for figure in section.figures:
            for series in figure.data.get("series", ()):
                held += len(series["t"])
                series["t"], series["y"] = thin_series(series["t"], series["y"], slices=lcmlog.THIN_SLICES)
                drawn += len(series["t"])
            if figure.kind == "timeseries":
                figure.data["t"] = figure.data["series"][0]["t"]
            for path in figure.data.get("paths", ()):
                held += len(path["x"])
                path["x"], path["y"] = thin_path(path["x"], path["y"], cells=lcmlog.PATH_CELLS,
                                                 most=lcmlog.MAX_PATH_POINTS)
                drawn += len(path["x"])
    if drawn < held:
        sections[0].paragraphs.append(f"drawn {drawn} of {held}")
    return sections


def summed_bound(values: np.ndarray) -> float:
    """How far two orders of summing `values` may differ: n eps sum|v| (Higham,
    Accuracy and Stability of Numerical Algorithms, 4.2), twice (both sums)."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return 2.0 * values.size * EPS * float(np.sum(np.abs(values)))


def assert_same(expected, got, where: str, sums: dict) -> None:
    """expected == got, leaf by leaf; arrays bit for bit; a float that is a sum
    (a mean, a path length) within its bound in `sums` (keyed by its leaf name)."""
    if isinstance(expected, dict):
        assert set(expected) == set(got), where
        for key in expected:
            assert_same(expected[key], got[key], f"{where}/{key}", sums)
    elif isinstance(expected, (list, tuple)):
        assert len(expected) == len(got), where
        for i, (a, b) in enumerate(zip(expected, got)):
            assert_same(a, b, f"{where}/{i}", sums)
    elif isinstance(expected, np.ndarray) or isinstance(got, np.ndarray):
        a, b = np.asarray(expected), np.asarray(got)
        assert a.shape == b.shape and np.array_equal(a, b, equal_nan=True), where
    elif isinstance(expected, float) and isinstance(got, float) and math.isnan(expected):
        assert math.isnan(got), where
    elif isinstance(expected, float) and isinstance(got, float) and where in sums:
        assert got == pytest.approx(expected, abs=sums[where], rel=0), where
    else:
        assert expected == got, where


def page_tree(sections) -> dict:
    """The sections by key (in order), each as plain values: what run.json and metrics.json hold."""
    return {s.key: {"title": s.title, "paragraphs": s.paragraphs,
                    "tables": [(t.caption, t.columns, t.rows, t.notes) for t in s.tables],
                    "figures": [(f.name, f.caption, f.kind, f.data) for f in s.figures], "metrics": s.metrics}
            for s in sections}


def step_numbers(steps) -> np.ndarray:
    return np.array([[s.time_s, s.hold_s, s.initial, s.final, s.window_s, *s.metrics.as_dict().values()]
                     for s in steps])


def sum_bounds(log, profile) -> dict:
    """The bound of every mean and path length on the page (summed_bound of its samples)."""
    whole = lcmlog_traces(log, profile)
    bounds = {}
    for section, metric, trace, column in (("wheels", "wheel_speed_m_s/left", "wheel_speed", "left"),
                                           ("wheels", "wheel_speed_m_s/right", "wheel_speed", "right"),
                                           ("wheels", "duty/left", "duty", "left"),
                                           ("wheels", "duty/right", "duty", "right"),
                                           ("motion", "forward_speed_m_s", "body", "vx"),
                                           ("motion", "turn_rate_rad_s", "body", "wz"),
                                           ("motion", "gyro_z_rad_s", "gyro", "z")):
        found = whole.get(trace)
        if found is not None:
            bounds[f"/{section}/metrics/{metric}/mean"] = summed_bound(found[column]) / len(found)
    odometry = whole.get("odometry")
    if odometry is not None:
        bounds["/motion/metrics/odometry/distance_m"] = summed_bound(
            np.hypot(np.diff(odometry["x"]), np.diff(odometry["y"])))
    return bounds


SHAPES = {
    "steps": dict(passes=1500),
    "takeover": dict(passes=1400, plan=takeover_plan),
    "jump": dict(passes=1300, jump_at_pass=700),
    "fast, NaNs, a jittering path": dict(passes=2200, plan="fast", nan_every=97, jitter_m=0.002),
    "no odometry, no IMU": dict(passes=900, board=("MBOT_ENCODERS", "MBOT_VEL", "MBOT_MOTOR_VEL",
                                                   "MBOT_MOTOR_PWM")),
}


def write_shape(path: Path, shape: str, seed: int = 1) -> int:
    options = dict(SHAPES[shape])
    if options.get("plan") == "fast":
        options["plan"] = fast_plan(np.random.default_rng(seed))
    return write_log(path, seed=seed, **options)


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_the_streamed_page_is_the_whole_column_one(tmp_path, small, shape):
    profile = load_profile("mbot-105")
    path = tmp_path / "run.lcm"
    events = write_shape(path, shape)
    whole = read_lcmlog(path)
    scanned = scan_lcmlog(path)
    assert scanned.columns is None and scanned.event_count == whole.event_count == events
    batches = sum(1 for _ in iter_batches(scanned))
    assert batches >= events // 400  # the log spans many batches
    expected = whole_column_sections(whole, profile)
    got = lcmlog_sections(scanned, profile)
    bounds = sum_bounds(whole, profile)
    # the log read whole goes the same way (one batch)
    assert_same(page_tree(got), page_tree(lcmlog_sections(whole, profile)), "", bounds)
    # the one paragraph written differently above: the count of samples drawn
    if expected[0].paragraphs[-1].startswith("drawn "):
        drawn, held = map(int, expected[0].paragraphs[-1].split()[1::2])
        assert f"draw {drawn} of their {held} samples" in got[0].paragraphs[-1]
        expected[0].paragraphs.pop()
        got[0].paragraphs.pop()
    assert [s.key for s in got] == [s.key for s in expected]
    assert_same(page_tree(expected), page_tree(got), "", bounds)
    # the figures were thinned: what is compared is the thinning, not a copy
    by = {s.key: s for s in got}
    if "wheels" in by:
        speed = by["wheels"].figures[0].data["series"][0]
        assert len(speed["t"]) <= 4 * lcmlog.THIN_SLICES < whole.decoded["MBOT_MOTOR_VEL"]


def mcap_messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    from mcap.reader import make_reader

    topics: dict[str, list[tuple[int, bytes]]] = {}
    with open(path, "rb") as stream:
        for _schema, channel, msg in make_reader(stream).iter_messages(log_time_order=False):
            topics.setdefault(channel.topic, []).append((msg.log_time, bytes(msg.data)))
    return topics


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_the_streamed_mcap_is_the_whole_column_one(tmp_path, small, shape):
    """write_mcap of the log read whole (one batch: each row's latest values looked
    up over whole columns, as the writer did before) and of the file streamed in
    small batches: the same messages on every topic, in the same order."""
    from botlab.view import recorder
    from botlab.view.lcmlog import write_mcap

    profile = load_profile("mbot-105")
    path = tmp_path / "run.lcm"
    write_shape(path, shape)
    whole = mcap_messages(write_mcap(read_lcmlog(path), tmp_path / "whole.mcap", profile=profile))
    streamed = mcap_messages(write_mcap(path, tmp_path / "streamed.mcap", profile=profile))
    assert sorted(whole) == sorted(streamed) and "/telemetry" in whole
    for topic in whole:
        assert whole[topic] == streamed[topic], topic
    rows = read_lcmlog(path).decoded["MBOT_ODOMETRY" if "MBOT_ODOMETRY" in SHAPES[shape].get("board", BOARD)
                                     else "MBOT_ENCODERS"]
    assert len(whole["/telemetry"]) == rows > recorder.BATCH_ROWS // 4


def test_the_shapes_hold_what_they_are_for(tmp_path, small):
    """The logs above exercise what they are named for (else the comparison proves little)."""
    profile = load_profile("mbot-105")
    found = {}
    for shape in SHAPES:
        path = tmp_path / f"{shape}.lcm"
        write_shape(path, shape)
        log = read_lcmlog(path)
        found[shape] = (log, find_steps(lcmlog_traces(log, profile)))
    steps = found["steps"][1]
    assert len(steps) == 5 and any(s.hold_s > s.window_s for s in steps)   # a hold longer than the window
    kinds = {s.command for s in found["takeover"][1]}
    assert kinds == {"body_command", "wheel_command"}
    assert len(found["jump"][0].time_jumps) == 1
    fast_log, fast_steps = found["fast, NaNs, a jittering path"]
    assert 2 <= len(fast_steps) and np.isnan(fast_log.columns["MBOT_ODOMETRY"]["x"]).any()
    thinned = thin_path(fast_log.columns["MBOT_ODOMETRY"]["x"], fast_log.columns["MBOT_ODOMETRY"]["y"],
                        cells=lcmlog.PATH_CELLS, most=lcmlog.MAX_PATH_POINTS)
    assert lcmlog.MAX_PATH_POINTS // 2 <= thinned[0].size <= lcmlog.MAX_PATH_POINTS + 1   # decimated
    assert "MBOT_ODOMETRY" not in found["no odometry, no IMU"][0].decoded


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_step_stream_finds_find_steps_steps_in_any_stretches(tmp_path, small, seed):
    """StepStream fed the traces cut at random places (a stretch of one sample
    too) finds exactly find_steps' steps, with the same figure samples."""
    profile = load_profile("mbot-105")
    path = tmp_path / "run.lcm"
    write_shape(path, "fast, NaNs, a jittering path" if seed == 3 else "takeover", seed=seed)
    whole = lcmlog_traces(read_lcmlog(path), profile)
    expected = find_steps(whole)
    names = [n for n in ("wheel_speed", "wheel_command", "duty_command", "body", "body_command") if whole.get(n)]
    end_s = max(whole.get(n).t[-1] for n in names)
    rng = np.random.default_rng(seed)
    cuts = np.sort(np.r_[rng.uniform(0.0, end_s, 60), rng.choice(whole.get("body_command").t, 5)])
    stream = StepStream()
    for lo, hi in zip(np.r_[-1.0, cuts], np.r_[cuts, np.inf]):
        stretch = {}
        for n in names:
            trace = whole.get(n)
            keep = (trace.t > lo) & (trace.t <= hi)
            stretch[n] = (trace.t[keep], {c: v[keep] for c, v in trace.columns.items()})
        stream.feed(stretch)
    got = stream.steps()
    assert [(s.command, s.column) for s in got] == [(s.command, s.column) for s in expected] and len(got) >= 3
    np.testing.assert_array_equal(step_numbers(got), step_numbers(expected))  # NaN where both have one
    for step in got[:traces.MAX_STEP_FIGURES]:
        measured = whole.get(traces._RESPONSES[(step.command, step.column)][0])
        lead = min(traces.STEP_LEAD_S, step.time_s)
        keep = (measured.t >= step.time_s - lead) & (measured.t <= step.time_s + step.window_s)
        np.testing.assert_array_equal(step.samples[0], measured.t[keep])
    assert all(step.samples is None for step in got[traces.MAX_STEP_FIGURES:])


def test_a_hold_longer_than_the_window_has_the_metrics_of_its_first_window(tmp_path, small):
    """The last step (0.2 m/s from 3.5 s, held to the end at 6.8 s) is measured over
    its first MAX_STEP_WINDOW_S: expected from the log's own samples, cut by hand."""
    profile = load_profile("mbot-105")
    path = tmp_path / "run.lcm"
    write_log(path, 1500)
    log = scan_lcmlog(path)
    sections = {s.key: s for s in lcmlog_sections(log, profile)}
    whole = lcmlog_traces(read_lcmlog(path), profile)
    steps = sections["steps"].metrics
    number, last = next((k, v) for k, v in steps.items() if k != "count" and v["to"] == pytest.approx(0.2))
    number = int(number.split("_")[1])
    assert (last["command"], last["from"]) == ("MBOT_VEL_CMD vx", 0.0)
    assert last["hold_s"] == pytest.approx(1499 / PASS_HZ + 60e-6 - 3.5, abs=2.0 / PASS_HZ)
    assert last["window_s"] == traces.MAX_STEP_WINDOW_S < last["hold_s"]
    body = whole.body
    start = last["time_s"]
    inside = (body.t > start) & (body.t <= start + 1.2)
    size = last["to"] - last["from"]  # 0.2 as a float32 on the wire
    own = step_metrics(np.r_[start, body.t[inside]], np.r_[0.0, body["vx"][inside]], size)
    for key, value in own.as_dict().items():
        assert last[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    # its figure: the window, from STEP_LEAD_S before the change
    figure = next(f for f in sections["steps"].figures if f.name == f"step-{number}")
    assert figure.data["t"][0] == pytest.approx(-traces.STEP_LEAD_S, abs=1.0 / PASS_HZ)
    assert 1.2 - 1.0 / PASS_HZ < figure.data["t"][-1] <= 1.2 and "(the first 1.2 s drawn)" in figure.caption
    paragraph = sections["steps"].paragraphs[0]
    longer = [int(k.split("_")[1]) for k, v in steps.items() if k != "count" and v["hold_s"] > 1.2]
    assert number in longer and len(longer) == 4  # all but the vx step from 1 s to 2.5 s... (1.5 s > 1.2 too)
    assert f"Steps {', '.join(map(str, longer))} were held longer than 1.2 s: their metrics are of the first 1.2 s" \
        in paragraph


def test_a_file_that_changes_between_the_two_readings_is_refused(tmp_path, small):
    path = tmp_path / "run.lcm"
    write_log(path, 400)
    log = scan_lcmlog(path)
    before = [b for b in iter_batches(log)]
    # events appended after the scan: the second reading stops where the scan did
    with open(path, "ab") as f:
        f.write(path.read_bytes()[:2000])
    again = list(iter_batches(log))
    assert len(again) == len(before)
    for a, b in zip(before, again):
        for channel in a:
            np.testing.assert_array_equal(a[channel]["t_s"], b[channel]["t_s"])
    # an event's data changed in place: no longer the MBot message the scan counted
    data = bytearray(path.read_bytes())
    data[28 + len("MBOT_VEL_CMD")] ^= 0xFF  # the first event's data: its fingerprint
    path.write_bytes(bytes(data))
    with pytest.raises(LcmLogError, match="changed between its two readings") as caught:
        list(iter_batches(log))
    assert str(path) in str(caught.value)


# ---------------------------------------------------------------- memory

def streamed_peak(path: Path, tmp_path: Path) -> int:
    """tracemalloc's peak over what `botlab report --from-lcmlog FILE --mcap FILE`
    runs before drawing: the scan, the second reading feeding the page and the MCAP."""
    from botlab.view.lcmlog import McapStream

    profile = load_profile("mbot-105")
    tracemalloc.start()
    try:
        log = scan_lcmlog(path)
        mcap = McapStream(log, tmp_path / f"{path.stem}.mcap", profile)
        sections = lcmlog_sections(log, profile, also=[mcap])
        mcap.close()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert sections[-1].metrics["count"] == 5
    last = [s for k, s in sections[-1].metrics.items() if k != "count" and s["time_s"] > 3.4]
    assert len(last) == 2 and all(s["window_s"] < s["hold_s"] for s in last)  # held to the end: windowed
    return peak


@pytest.fixture(scope="module")
def memory_logs(tmp_path_factory) -> dict[int, Path]:
    """The same run of 1,200, 2,400 and 4,800 passes (5.5 to 22 s; 7,300 to 29,000
    events, 30 to 120 batches): five steps in the first 4 s, the last two held to
    the end, longer than the window."""
    folder = tmp_path_factory.mktemp("memory")
    logs = {}
    for passes in (1200, 2400, 4800):
        logs[passes] = folder / f"run-{passes}.lcm"
        write_log(logs[passes], passes)
    return logs


#: What doubling or quadrupling the log may add to the streamed path's peak
#: (about 590 kB): allocator noise, not data (measured: within 14 kB either way;
#: the kept columns of the 3,600 passes added would be 22,000 events x 27
#: bytes, 590 kB, and the control below adds 6 MB).
FLAT_BYTES = 64 * 1024


@pytest.fixture
def small_mcap_batches(monkeypatch):
    """The MCAP recorder's batch of rows made small too (its own bound: BATCH_ROWS rows)."""
    from botlab.view import recorder

    monkeypatch.setattr(recorder, "BATCH_ROWS", 200)


def test_the_streamed_paths_peak_memory_does_not_grow_with_the_log(tmp_path, small, small_mcap_batches,
                                                                    memory_logs):
    peaks = {passes: streamed_peak(path, tmp_path) for passes, path in memory_logs.items()}
    assert peaks[2400] - peaks[1200] < FLAT_BYTES, peaks
    assert peaks[4800] - peaks[1200] < FLAT_BYTES, peaks


def test_the_memory_check_fails_when_the_log_is_held_whole(tmp_path, small, small_mcap_batches, memory_logs,
                                                           monkeypatch):
    """The control: with no batch until the end (every message pending, as a
    reader that holds the log would), the same measure grows with the log, by
    far more than FLAT_BYTES."""
    monkeypatch.setattr(lcmlog, "CHUNK_MESSAGES", 10 ** 9)
    peaks = {passes: streamed_peak(path, tmp_path) for passes, path in memory_logs.items()}
    assert peaks[4800] - peaks[1200] > 10 * FLAT_BYTES, peaks


# ---------------------------------------------------------------- the thinning's rules

def test_thin_path_past_its_most_keeps_every_power_of_two_th_and_the_last():
    x = np.arange(1000.0)  # a straight line, one cell a point: every point kept before the limit
    px, _ = thin_path(x, np.zeros(1000), cells=1000, most=300)
    stride = 4  # the least power of 2 that leaves at most 300 of 1000: ceil(1000/4) = 250
    np.testing.assert_array_equal(px, np.r_[x[::stride], x[-1]])
    px, _ = thin_path(x, np.zeros(1000), cells=1000, most=1000)
    np.testing.assert_array_equal(px, x)


def test_a_series_whose_times_are_all_equal_is_one_slice():
    t = np.zeros(500)
    y = np.sin(np.arange(500.0))
    tt, yy = thin_series(t, y, slices=10)
    expected = sorted({0, 499, int(np.argmin(y)), int(np.argmax(y))})
    np.testing.assert_array_equal(yy, y[expected])
