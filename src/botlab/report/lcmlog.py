"""A real robot's run in the report: an ``lcm-logger`` file of the MBot's channels.

    log = read_lcmlog("run.lcm")                 # refuses a truncated or corrupt file
    sections = lcmlog_sections(log, profile)     # the log, wheels, motion, steps

The file is read once, front to back, a few MiB at a time, into numpy columns;
each event's structure is checked as LCM lays it out, and a file that breaks it
is refused (``LcmLogError``, naming the byte offset).  MBot events are decoded with
the project's types, others counted and skipped.  Time is the logger's, shifted
where its clock went back (``TimeJump``).  docs/report.md, "A real robot's run",
"A long log" and "Timestamps that go backwards"."""

from __future__ import annotations

import math
import os
import struct
from array import array
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np

from botlab.report.model import Section, Table
from botlab.report.plots import WIDTH_PX
from botlab.report.traces import Trace, Traces, trace_sections

__all__ = ["EVENT_HEADER", "KEPT_FIELDS", "LcmLog", "LcmLogError", "LogBuilder", "SYNC_WORD", "TimeJump",
           "check_event_structure", "iter_events", "lcmlog_sections", "lcmlog_traces", "message_dtype",
           "read_lcmlog"]

SYNC_WORD = 0xEDA1DA01
# sync word, event number, timestamp (us), channel length, data length
EVENT_HEADER = struct.Struct(">Iqqii")
_HEADER_FIELDS = ((0, "sync word"), (4, "event number"), (12, "timestamp"), (20, "channel length"),
                  (24, "data length"))
MAX_CHANNEL_BYTES = 999  # LCM's reader refuses a channel name of 1000 bytes or more
READ_BYTES = 1 << 22     # the file is read 4 MiB at a time
CHUNK_MESSAGES = 8192    # a channel's messages are decoded this many at a time

# The fields of each MBot channel that the page and the MCAP draw: the only
# values kept of a log, with each message's time and event number (ENCODERS:
# those alone, the MCAP's timeline without ODOMETRY).  Every other message is
# counted, and its first and last time kept.
KEPT_FIELDS: dict[str, tuple[str, ...]] = {
    "MBOT_ODOMETRY": ("x", "y", "theta"),
    "MBOT_ENCODERS": (),
    "MBOT_MOTOR_VEL": ("velocity",),
    "MBOT_MOTOR_VEL_CMD": ("velocity",),
    "MBOT_MOTOR_PWM": ("pwm",),
    "MBOT_MOTOR_PWM_CMD": ("pwm",),
    "MBOT_VEL": ("vx", "wz"),
    "MBOT_VEL_CMD": ("vx", "wz"),
    "MBOT_IMU": ("gyro", "angles_rpy"),
}

# lcm-gen's primitive type names -> numpy's, big-endian as LCM encodes them
_PRIMITIVES = {"int8_t": ">i1", "int16_t": ">i2", "int32_t": ">i4", "int64_t": ">i8", "float": ">f4",
               "double": ">f8", "byte": ">u1", "boolean": ">i1"}


class LcmLogError(ValueError):
    """A file that is not a whole LCM event log; the message names the file and the byte offset."""

    def __init__(self, path: str | os.PathLike[str], offset: int, problem: str) -> None:
        self.path = str(path)
        self.offset = offset
        super().__init__(f"{path}: byte offset {offset}: {problem}")


@dataclass(frozen=True)
class EventPlace:
    """Where one event lies in the file, as its header says."""

    offset: int
    eventnum: int
    utime: int
    channel: str
    data_bytes: int


@dataclass(frozen=True)
class TimeJump:
    """An event stamped earlier than the one before it (module docstring:
    the logger's clock went back).  Times in µs as the file holds them."""

    event: int            # the event's number in the file, from 0
    offset: int | None    # its byte offset (None: events not read from a file)
    channel: str
    utime: int            # its timestamp
    previous_utime: int   # the timestamp of the event before it
    previous_channel: str
    start_utime: int      # the file's first event's

    @property
    def back_s(self) -> float:
        """How far the clock went back (s): the shift of every later time."""
        return (self.previous_utime - self.utime) / 1e6

    def describe(self, path: str | os.PathLike[str]) -> str:
        at = (self.utime - self.start_utime) / 1e6
        before = (self.previous_utime - self.start_utime) / 1e6
        where = "" if self.offset is None else f", byte offset {self.offset}"
        return (f"{path}: event {self.event} ({self.channel}{where}) is stamped {self.utime} us "
                f"({at:.6f} s from the first event), {self.back_s:.6f} s before event {self.event - 1} "
                f"({self.previous_channel}, {self.previous_utime} us, {before:.6f} s): the logger's clock went back; "
                f"times from event {self.event} on are shifted {self.back_s:.6f} s later, so that time never goes "
                "back (docs/report.md, \"Timestamps that go backwards\")")


# ---------------------------------------------------------------- the file's structure

def _next_sync(f, start: int) -> int | None:
    """The offset of the next sync word at or after `start`, if any (the error path only)."""
    f.seek(start)
    tail, word = f.read(), struct.pack(">I", SYNC_WORD)
    at = tail.find(word)
    return None if at < 0 else start + at


def _check_event(f, path: str | os.PathLike[str], size: int, offset: int, number: int,
                 previous: int | None) -> EventPlace:
    """The event at `offset` (the file's event `number`; `previous`: the
    offset of the one before), or LcmLogError where it breaks the layout."""
    f.seek(offset)
    header = f.read(EVENT_HEADER.size)
    after = "" if previous is None else f" (event {number - 1} starts at byte offset {previous})"
    if len(header) >= 4 and struct.unpack(">I", header[:4])[0] != SYNC_WORD:
        found = f"0x{struct.unpack('>I', header[:4])[0]:08X}"
        what = "not an LCM log" if number == 0 else f"corrupt: where event {number} starts{after}"
        raise LcmLogError(path, offset, f"{what}, the sync word 0x{SYNC_WORD:08X} is not there (found {found})")
    if len(header) < EVENT_HEADER.size:
        inside = [name for start, name in _HEADER_FIELDS if start < len(header)][-1] if header else "sync word"
        raise LcmLogError(path, offset, f"truncated: the file ends inside the header of event {number} "
                          f"({len(header)} of its {EVENT_HEADER.size} bytes, in its {inside})")
    _, eventnum, utime, channel_bytes, data_bytes = EVENT_HEADER.unpack(header)
    if not 0 < channel_bytes <= MAX_CHANNEL_BYTES:
        raise LcmLogError(path, offset + 20, f"corrupt: event {number} (at byte offset {offset}) gives its "
                          f"channel name {channel_bytes} bytes; an LCM channel name has 1 to {MAX_CHANNEL_BYTES}")
    if data_bytes < 0:
        raise LcmLogError(path, offset + 24, f"corrupt: event {number} (at byte offset {offset}) gives its "
                          f"data {data_bytes} bytes")
    end = offset + EVENT_HEADER.size + channel_bytes + data_bytes
    if end > size:
        later = _next_sync(f, offset + EVENT_HEADER.size)
        if later is not None:  # a later event exists: this length is wrong, not the file short
            raise LcmLogError(path, offset, f"corrupt: event {number} declares {channel_bytes} + {data_bytes} bytes "
                              f"of channel and data, past the end of the file, yet a sync word follows at byte "
                              f"offset {later}")
        raise LcmLogError(path, offset, f"truncated: event {number} needs "
                          f"{EVENT_HEADER.size + channel_bytes + data_bytes} bytes (a {channel_bytes}-byte channel "
                          f"name and {data_bytes} bytes of data), the file ends {size - offset} bytes after its start")
    f.seek(offset + EVENT_HEADER.size)
    raw_channel = f.read(channel_bytes)
    try:
        channel = raw_channel.decode("utf-8")
    except UnicodeDecodeError:
        raise LcmLogError(path, offset + EVENT_HEADER.size, f"corrupt: event {number}'s channel name "
                          f"{raw_channel[:40]!r} (event at byte offset {offset}) is not text") from None
    return EventPlace(offset, eventnum, utime, channel, data_bytes)


def _refuse(f, path, size: int, offset: int, number: int, previous: int | None) -> None:
    """Raises the LcmLogError of the event at `offset`, which the fast reader found broken."""
    _check_event(f, path, size, offset, number, previous)
    raise LcmLogError(path, offset, f"event {number} could not be read")  # not reached: the check raises


def iter_events(path: str | os.PathLike[str]) -> Iterator[tuple[int, int, str, bytes]]:
    """(byte offset, timestamp µs, channel, data) of every event, in file
    order, read READ_BYTES at a time; LcmLogError at the first event that
    breaks the layout (module docstring) or at a file without any event."""
    unpack = EVENT_HEADER.unpack_from
    header_bytes = EVENT_HEADER.size
    names: dict[bytes, str] = {}
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        if size == 0:
            raise LcmLogError(path, 0, "the file is empty: an LCM log holds at least one event")
        buf, base, pos, number, previous = b"", 0, 0, 0, None
        while True:
            if pos + header_bytes > len(buf):
                if base + len(buf) >= size:
                    if pos == len(buf):
                        return
                    _refuse(f, path, size, base + pos, number, previous)
                buf, base, pos = buf[pos:] + f.read(READ_BYTES), base + pos, 0
                continue
            sync, _, utime, channel_bytes, data_bytes = unpack(buf, pos)
            if sync != SYNC_WORD or not 0 < channel_bytes <= MAX_CHANNEL_BYTES or data_bytes < 0:
                _refuse(f, path, size, base + pos, number, previous)
            start = pos + header_bytes + channel_bytes
            end = start + data_bytes
            if end > len(buf):
                if base + end > size:
                    _refuse(f, path, size, base + pos, number, previous)
                buf, base, pos = buf[pos:] + f.read(max(READ_BYTES, end - pos)), base + pos, 0
                continue
            raw = buf[pos + header_bytes:start]
            channel = names.get(raw)
            if channel is None:
                try:
                    channel = names[raw] = raw.decode("utf-8")
                except UnicodeDecodeError:
                    _refuse(f, path, size, base + pos, number, previous)
            yield base + pos, utime, channel, buf[start:end]
            previous, number, pos = base + pos, number + 1, end


def check_event_structure(path: str | os.PathLike[str]) -> list[EventPlace]:
    """Every event's place in the file; LcmLogError at the first that breaks
    the event layout (module docstring) or at a file without any event."""
    places: list[EventPlace] = []
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        if size == 0:
            raise LcmLogError(path, 0, "the file is empty: an LCM log holds at least one event")
        offset = 0
        while offset < size:
            place = _check_event(f, path, size, offset, len(places), places[-1].offset if places else None)
            places.append(place)
            offset = place.offset + EVENT_HEADER.size + len(place.channel.encode("utf-8")) + place.data_bytes
    return places


# ---------------------------------------------------------------- decoding, a chunk at a time

def message_dtype(message_type: type) -> np.dtype | None:
    """The numpy layout of one message of lcm-gen's class `message_type`
    (its fingerprint, then its fields as the class declares them); None for
    a type with a variable-length array or a nested type (CONTROLLER_PATH's)."""
    fields: list[tuple] = [("fingerprint", ">u8")]
    for name, typename, dimensions in zip(message_type.__slots__, message_type.__typenames__,
                                          message_type.__dimensions__):
        base = _PRIMITIVES.get(typename)
        if base is None or any(isinstance(d, str) for d in dimensions or ()):
            return None
        fields.append((name, base, tuple(dimensions)) if dimensions else (name, base))
    return np.dtype(fields)


class _Column:
    """A numpy column grown in place, its capacity raised by an eighth when
    full (amortised: each value copied about 8 times in all; at most an
    eighth spare): no chunks to join at the end, where a join would hold the
    column twice and leave the freed chunks in the process's heap (measured:
    30 MB more RSS for a 30-minute log)."""

    def __init__(self) -> None:
        self.array: np.ndarray | None = None
        self.n = 0

    def extend(self, values: np.ndarray) -> None:
        m = len(values)
        if self.array is None:
            self.array = np.empty((max(m, 1),) + values.shape[1:], dtype=values.dtype)
        elif self.n + m > len(self.array):
            grown = np.empty((max(len(self.array) + len(self.array) // 8, self.n + m),) + self.array.shape[1:],
                             dtype=self.array.dtype)
            grown[:self.n] = self.array[:self.n]
            self.array = grown
        self.array[self.n:self.n + m] = values
        self.n += m

    def values(self) -> np.ndarray:
        """The column: a view of its filled part."""
        return np.zeros(0) if self.array is None else self.array[:self.n]


class _Channel:
    """One MBot channel's messages: counted, their first and last times, and
    the kept fields as numpy columns (decoded CHUNK_MESSAGES at a time)."""

    def __init__(self, name: str, message_type: type) -> None:
        self.name = name
        self.dtype = message_dtype(message_type)
        self.size = None if self.dtype is None else self.dtype.itemsize
        self.fingerprint = message_type._get_packed_fingerprint()
        self.keeps = name in KEPT_FIELDS
        self.kept = KEPT_FIELDS.get(name, ())
        self.decoded = self.undecodable = 0
        self.first_error: str | None = None
        self.first_utime: int | None = None
        self.last_utime: int | None = None
        # pending: the messages not yet decoded into columns (no object per message)
        self.data = bytearray()
        self.utimes = array("q")
        self.indices = array("q")
        self._columns = {name: _Column() for name in ("t_s", "index", *self.kept)}

    def bad(self, data: bytes) -> None:
        from botlab.mbot import lcmtypes

        self.undecodable += 1
        if self.first_error is None:
            try:
                lcmtypes.decode(self.name, data)
                self.first_error = "does not decode"  # not reached: decode refuses what the checks refused
            except ValueError as error:
                self.first_error = str(error)

    def add_variable(self, index: int, utime: int, data: bytes) -> None:
        """A message of a variable-length type, decoded on its own."""
        from botlab.mbot import lcmtypes

        try:
            lcmtypes.decode(self.name, data)
        except ValueError as error:
            self.undecodable += 1
            self.first_error = self.first_error or str(error)
            return
        self.decoded += 1
        self.first_utime = utime if self.first_utime is None else self.first_utime
        self.last_utime = utime

    def flush(self, start_utime: int) -> None:
        """Decodes the pending messages (all of this type's length and fingerprint)
        into the columns; times in s from start_utime, the file's first event's."""
        n = len(self.utimes)
        if not n:
            return
        self.decoded += n
        if self.first_utime is None:
            self.first_utime = self.utimes[0]
        self.last_utime = self.utimes[-1]
        if self.keeps:
            if self.kept:
                records = np.frombuffer(self.data, dtype=self.dtype, count=n)
                for name in self.kept:  # in native byte order
                    column = records[name]
                    self._columns[name].extend(column.astype(column.dtype.newbyteorder("="), copy=False))
                del records, column
            self._columns["t_s"].extend((np.array(self.utimes, dtype=np.int64) - start_utime) / 1e6)
            self._columns["index"].extend(np.array(self.indices, dtype=np.int64))
        self.data, self.utimes, self.indices = bytearray(), array("q"), array("q")

    def columns(self, start_utime: int) -> dict[str, np.ndarray]:
        """t_s (from the first event of the file), index (the event's number), the kept fields."""
        self.flush(start_utime)
        out = {}
        for name in list(self._columns):
            out[name] = self._columns.pop(name).values()
        self._columns = {name: _Column() for name in out}
        return out


@dataclass
class LcmLog:
    """A checked log: its MBot channels' kept fields as numpy columns (each
    with t_s, seconds from the file's first event, and index, the event's
    number in the file), the count of every channel's decoded messages with
    their first and last times, what was skipped, and the clock's jumps back."""

    path: Path
    size_bytes: int
    event_count: int
    start_utime: int
    end_utime: int                                            # the last event's time, after the jumps' shifts
    columns: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)   # KEPT_FIELDS' channels
    decoded: Counter = field(default_factory=Counter)         # MBot channel -> messages decoded
    first_s: dict[str, float] = field(default_factory=dict)   # MBot channel -> its first message's time
    last_s: dict[str, float] = field(default_factory=dict)
    undecodable: Counter = field(default_factory=Counter)     # MBot channel -> events that did not decode
    other_channels: Counter = field(default_factory=Counter)  # not an MBot channel -> events
    first_error: dict[str, str] = field(default_factory=dict)  # channel -> why its first bad event failed
    time_jumps: list[TimeJump] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        return (self.end_utime - self.start_utime) / 1e6

    def rate_hz(self, channel: str) -> float | None:
        """Decoded messages per second between the channel's first and last."""
        n, span = self.decoded.get(channel, 0), self.last_s.get(channel, 0.0) - self.first_s.get(channel, 0.0)
        return (n - 1) / span if n >= 2 and span > 0.0 else None


class LogBuilder:
    """Builds an LcmLog from events fed in file order (``feed``, any number of
    times), holding only the kept columns and a chunk of pending messages per
    channel."""

    def __init__(self, path: str | os.PathLike[str] = "", size_bytes: int = 0) -> None:
        from botlab.mbot import lcmtypes

        self.path, self.size_bytes = Path(path), size_bytes
        self.channels = {name: _Channel(name, message_type) for name, message_type in lcmtypes.CHANNELS.items()}
        self.other: Counter = Counter()
        self.jumps: list[TimeJump] = []
        self.count = 0
        self.start_utime: int | None = None
        self.last_utime = 0          # the last event's time, shifted
        self.last_raw = 0            # ... as the file holds it
        self.last_channel = ""
        self.shift_us = 0            # what every time from here on is shifted by (the jumps back so far)

    def feed(self, events: Iterable[tuple[int, int, str, Any]]) -> "LogBuilder":
        """Every (byte offset or None, timestamp µs, channel, data bytes) of
        `events`, in file order: the hot loop of a log's reading."""
        channels, other, jumps = self.channels, self.other, self.jumps
        count, shift, last, last_raw, last_channel = self.count, self.shift_us, self.last_utime, self.last_raw, \
            self.last_channel
        start = self.start_utime
        for offset, utime, channel, data in events:
            if start is None:
                start = self.start_utime = last = last_raw = utime
            shifted = utime + shift
            if shifted < last:  # the logger's clock went back: the file's order stands
                jumps.append(TimeJump(count, offset, channel, utime, last_raw, last_channel, start))
                shift += last - shifted
                shifted = last
            last, last_raw, last_channel = shifted, utime, channel
            target = channels.get(channel)
            if target is None:
                other[channel] += 1
            elif target.size is None:
                target.add_variable(count, shifted, data)
            elif len(data) == target.size and data[:8] == target.fingerprint:
                target.data += data
                target.utimes.append(shifted)
                target.indices.append(count)
                if len(target.utimes) >= CHUNK_MESSAGES:
                    target.flush(start)
            else:
                target.bad(data)
            count += 1
        self.count, self.shift_us, self.last_utime, self.last_raw, self.last_channel = \
            count, shift, last, last_raw, last_channel
        return self

    def log(self) -> LcmLog:
        if self.start_utime is None:
            raise ValueError("the log has no event")
        start = self.start_utime
        log = LcmLog(self.path, self.size_bytes, self.count, start, self.last_utime, other_channels=self.other,
                     time_jumps=self.jumps)
        for name, channel in self.channels.items():
            channel.flush(start)
            if channel.keeps and channel.decoded:
                log.columns[name] = channel.columns(start)
            if channel.decoded:
                log.decoded[name] = channel.decoded
                log.first_s[name] = (channel.first_utime - start) / 1e6
                log.last_s[name] = (channel.last_utime - start) / 1e6
            if channel.undecodable:
                log.undecodable[name] = channel.undecodable
                log.first_error[name] = channel.first_error
        return log


def read_lcmlog(path: str | os.PathLike[str]) -> LcmLog:
    """Reads the file once, checking each event's structure and decoding the
    MBot channels; LcmLogError (a ValueError) for a file that is not a whole log."""
    source = Path(path)
    if not source.is_file():
        raise ValueError(f"{source}: no such file" if not source.exists() else f"{source}: not a file")
    return LogBuilder(source, source.stat().st_size).feed(iter_events(source)).log()


# ---------------------------------------------------------------- traces in botlab's frames

def wheel_pairs(values: np.ndarray, polarity: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """A column of the link's wheel arrays (n x 3) as forward-sense (left,
    right) arrays: botlab.mbot.wheels.from_link, row by row."""
    from botlab.mbot.wheels import LEFT, RIGHT

    values = np.asarray(values, dtype=float)
    return values[:, LEFT] * polarity[LEFT], values[:, RIGHT] * polarity[RIGHT]


def lcmlog_traces(log: LcmLog, profile) -> Traces:
    """The log's MBot channels as traces in botlab's frames and units (module docstring)."""
    from botlab.mbot.wheels import motor_polarity

    polarity = motor_polarity(profile)
    radius_m = float(profile.geometry.wheel_radius_m)
    c = log.columns

    def wheels(channel: str, values: str, scale: float) -> Trace | None:
        if channel not in c:
            return None
        left, right = wheel_pairs(c[channel][values], polarity)
        return Trace(c[channel]["t_s"], {"left": left * scale, "right": right * scale})

    def body(channel: str) -> Trace | None:
        return None if channel not in c else Trace(c[channel]["t_s"], {"vx": c[channel]["vx"], "wz": c[channel]["wz"]})

    odometry, imu = c.get("MBOT_ODOMETRY"), c.get("MBOT_IMU")
    return Traces(
        wheel_speed=wheels("MBOT_MOTOR_VEL", "velocity", radius_m),
        wheel_command=wheels("MBOT_MOTOR_VEL_CMD", "velocity", radius_m),
        duty=wheels("MBOT_MOTOR_PWM", "pwm", 1.0),
        duty_command=wheels("MBOT_MOTOR_PWM_CMD", "pwm", 1.0),
        body=body("MBOT_VEL"),
        body_command=body("MBOT_VEL_CMD"),
        odometry=None if odometry is None else Trace(odometry["t_s"], {
            "x": odometry["x"], "y": odometry["y"], "theta": odometry["theta"]}),
        gyro=None if imu is None else Trace(imu["t_s"], {"z": imu["gyro"][:, 2]}),
        imu_heading=None if imu is None else Trace(imu["t_s"], {"yaw": imu["angles_rpy"][:, 2]}),
    )


def _jumps_paragraph(log: LcmLog) -> str:
    jumps = log.time_jumps
    shown = "; ".join(f"event {j.event} ({j.channel}) at {(j.previous_utime - log.start_utime) / 1e6:.3f} s of the "
                      f"file's clock, back {j.back_s:.3f} s" for j in jumps[:5])
    more = f"; and {len(jumps) - 5} more" if len(jumps) > 5 else ""
    total = sum(j.back_s for j in jumps)
    return (f"The logger's clock went back {len(jumps)} time{'s' if len(jumps) != 1 else ''} ({shown}{more}): the "
            "events are in the order the logger received them, so from each such event on every time is shifted "
            f"later by the jump (by {total:.3f} s in all), the event stamped with the time of the one before it; "
            "time on this page never goes back.")


def _log_section(log: LcmLog, profile) -> Section:
    from botlab.mbot import lcmtypes

    rows = []
    channels = sorted(set(log.decoded) | set(log.undecodable) | set(log.other_channels))
    for channel in channels:
        decoded = log.decoded.get(channel, 0)
        bad = log.undecodable.get(channel, 0)
        known = channel in lcmtypes.CHANNELS
        rows.append([channel, lcmtypes.CHANNELS[channel].__name__ if known else "(not an MBot channel)",
                     decoded + bad + log.other_channels.get(channel, 0), decoded, bad if known else None,
                     log.rate_hz(channel), log.first_s.get(channel)])
    skipped = sum(log.undecodable.values()) + sum(log.other_channels.values())
    paragraphs = [
        f"{log.path.name}: {log.event_count} events in {log.size_bytes} bytes over {log.duration_s:.3f} s, each "
        "event's structure checked as LCM lays it out; the MBot channels decoded with botlab's mbot_lcm_msgs "
        "types. Times are the logger's (each event's timestamp), from the first event. Wheel values are in each "
        f"wheel's forward sense, with {profile.name}'s motor polarities and nominal wheel radius "
        f"({float(profile.geometry.wheel_radius_m):g} m)."]
    if log.time_jumps:
        paragraphs.append(_jumps_paragraph(log))
    if skipped:
        parts = [f"{n} on {c} (did not decode: {log.first_error[c]})" for c, n in sorted(log.undecodable.items())]
        parts += [f"{n} on {c} (not an MBot channel)" for c, n in sorted(log.other_channels.items())]
        paragraphs.append(f"Skipped {skipped} events: " + "; ".join(parts) + ".")
    metrics = {"file": str(log.path), "bytes": log.size_bytes, "events": log.event_count,
               "duration_s": log.duration_s, "start_utime": log.start_utime,
               "decoded": dict(sorted(log.decoded.items())),
               "undecodable": dict(sorted(log.undecodable.items())),
               "other_channels": dict(sorted(log.other_channels.items())),
               "time_jumps": [{"event": j.event, "offset": j.offset, "channel": j.channel, "utime": j.utime,
                               "previous_utime": j.previous_utime, "back_s": j.back_s} for j in log.time_jumps]}
    return Section("log", "The log", paragraphs=paragraphs,
                   tables=[Table("Channels in the log.", ["channel", "type", "events", "decoded", "undecodable",
                                                          "rate (Hz)", "first (s)"], rows,
                                 notes="Rate: decoded messages per second between the first and the last.")],
                   metrics=metrics)


# ---------------------------------------------------------------- figures of a long log

#: A figure's series is thinned to the first, last, lowest and highest of its
#: samples in each of this many slices of its time span: twice the plot's width
#: in pixels, so that each pixel column keeps the extremes it draws (the "M4"
#: aggregation of Jugel et al., VLDB 2014: the same line at that width).
THIN_SLICES = 2 * WIDTH_PX
#: A path is thinned to one point per cell of a grid this many cells across
#: its extent (and then, past MAX_PATH_POINTS, evenly).
PATH_CELLS = 4 * WIDTH_PX
MAX_PATH_POINTS = 50_000


def thin_series(t: np.ndarray, y: np.ndarray, slices: int = THIN_SLICES) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) reduced to the first, last, lowest and highest sample of each of
    `slices` equal slices of t's span, in time order; t must be sorted.  A
    series of at most 4 samples per slice is returned as it is."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.size <= 4 * slices or not t[-1] > t[0]:
        return t, y
    edges = np.searchsorted(t, t[0] + (t[-1] - t[0]) * np.arange(slices) / slices, side="left")
    starts = np.unique(edges)                          # the first sample of every slice that has one
    ends = np.append(starts[1:], t.size) - 1           # ... and its last
    slice_of = np.repeat(np.arange(starts.size), np.diff(np.append(starts, t.size)))
    keep = np.zeros(t.size, dtype=bool)
    keep[starts] = keep[ends] = True
    for reduce, fill in ((np.minimum, np.inf), (np.maximum, -np.inf)):
        values = np.where(np.isnan(y), fill, y)        # a NaN is neither the lowest nor the highest
        extreme = reduce.reduceat(values, starts)
        hits = np.flatnonzero(values == extreme[slice_of])
        _, first = np.unique(slice_of[hits], return_index=True)  # one per slice: its first
        keep[hits[first]] = True
    return t[keep], y[keep]


def thin_path(x: np.ndarray, y: np.ndarray, cells: int = PATH_CELLS,
              most: int = MAX_PATH_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """A path with the points dropped that stay in the grid cell (`cells`
    across its extent) of the point kept before them; the first and last kept;
    past `most` points, every k-th of those."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size <= 2:
        return x, y
    span = max(float(np.nanmax(x) - np.nanmin(x)), float(np.nanmax(y) - np.nanmin(y)), 1e-9)
    cell = span / cells
    ix, iy = np.floor(x / cell), np.floor(y / cell)
    moved = np.ones(x.size, dtype=bool)
    moved[1:] = (ix[1:] != ix[:-1]) | (iy[1:] != iy[:-1])
    moved[-1] = True
    keep = np.flatnonzero(moved)
    if keep.size > most:
        keep = np.unique(np.append(keep[::math.ceil(keep.size / most)], keep[-1]))
    return x[keep], y[keep]


def _thin_figure(figure) -> int:
    """Thins a wheels or motion figure in place; the samples it held."""
    data, held = figure.data, 0
    if figure.kind == "timeseries":
        for series in data["series"]:
            held += len(series["t"])
            series["t"], series["y"] = thin_series(series["t"], series["y"])
        data["t"] = data["series"][0]["t"]
    elif figure.kind == "xy":
        for path in data["paths"]:
            held += len(path["x"])
            path["x"], path["y"] = thin_path(path["x"], path["y"])
    return held


def lcmlog_sections(log: LcmLog, profile) -> list[Section]:
    """The page of a log: what it holds, then the wheels, motion and steps.
    The metrics and steps are of every sample; the wheels' and motion's
    figures are thinned (thin_series, thin_path), so that a long log's page
    costs what a short one's does."""
    sections = [_log_section(log, profile), *trace_sections(lcmlog_traces(log, profile))]
    held = drawn = 0
    for section in sections:
        if section.key in ("wheels", "motion"):
            for figure in section.figures:
                held += _thin_figure(figure)
                drawn += sum(len(s["t"]) for s in figure.data.get("series", ())) + \
                    sum(len(p["x"]) for p in figure.data.get("paths", ()))
    if drawn < held:
        sections[0].paragraphs.append(
            f"The wheels' and motion's figures draw {drawn} of their {held} samples: in each of {THIN_SLICES} "
            "equal slices of a series' time its first, last, lowest and highest (twice the figure's width in "
            f"pixels, so the same lines), and a path's points {PATH_CELLS} grid cells across apart; the metrics "
            "and the steps are of every sample.")
    return sections
