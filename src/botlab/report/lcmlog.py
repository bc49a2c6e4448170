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

import itertools
import math
import os
import struct
from array import array
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from botlab.report.model import Section, Table
from botlab.report.plots import WIDTH_PX
from botlab.report.numfmt import finite_or_none
from botlab.report.traces import StepStream, Trace, Traces, trace_sections

__all__ = ["EVENT_HEADER", "KEPT_FIELDS", "LcmLog", "LcmLogError", "LogBuilder", "LogPage", "SYNC_WORD",
           "TRACE_CHANNELS", "TimeJump", "batch_traces", "check_event_structure", "iter_batches", "iter_events",
           "lcmlog_sections", "lcmlog_traces", "message_dtype", "read_lcmlog", "scan_lcmlog", "thin_path",
           "thin_series"]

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


def iter_events(path: str | os.PathLike[str], size_bytes: int | None = None) -> Iterator[tuple[int, int, str, bytes]]:
    """(byte offset, timestamp µs, channel, data) of every event, in file
    order, read READ_BYTES at a time; LcmLogError at the first event that
    breaks the layout (module docstring) or at a file without any event.
    size_bytes: read no further than that (the size a first reading saw)."""
    unpack = EVENT_HEADER.unpack_from
    header_bytes = EVENT_HEADER.size
    names: dict[bytes, str] = {}
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        if size_bytes is not None:
            size = min(size, size_bytes)
        if size == 0:
            raise LcmLogError(path, 0, "the file is empty: an LCM log holds at least one event")
        buf, base, pos, number, previous = b"", 0, 0, 0, None
        while True:
            if pos + header_bytes > len(buf):
                if base + len(buf) >= size:
                    if pos == len(buf):
                        return
                    _refuse(f, path, size, base + pos, number, previous)
                buf, base, pos = buf[pos:] + f.read(min(READ_BYTES, size - base - len(buf))), base + pos, 0
                continue
            sync, _, utime, channel_bytes, data_bytes = unpack(buf, pos)
            if sync != SYNC_WORD or not 0 < channel_bytes <= MAX_CHANNEL_BYTES or data_bytes < 0:
                _refuse(f, path, size, base + pos, number, previous)
            start = pos + header_bytes + channel_bytes
            end = start + data_bytes
            if end > len(buf):
                if base + end > size:
                    _refuse(f, path, size, base + pos, number, previous)
                buf, base, pos = (buf[pos:] + f.read(min(max(READ_BYTES, end - pos), size - base - len(buf))),
                                  base + pos, 0)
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
        self.extent: list[float] | None = None   # MBOT_ODOMETRY: x min, x max, y min, y max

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

    def flush(self, start_utime: int, decode: bool) -> dict[str, np.ndarray] | None:
        """Counts the pending messages (all of this type's length and fingerprint)
        and, when `decode` and the channel is kept, returns them as columns: t_s
        (s from start_utime, the file's first event's), index (the event's
        number), the kept fields in native byte order.  MBOT_ODOMETRY's x and y
        extent is kept whatever `decode` (thin_path's grid needs it first)."""
        n = len(self.utimes)
        if not n:
            return None
        self.decoded += n
        if self.first_utime is None:
            self.first_utime = self.utimes[0]
        self.last_utime = self.utimes[-1]
        out = None
        if self.keeps:
            records = np.frombuffer(self.data, dtype=self.dtype, count=n) if self.kept else None
            if self.name == "MBOT_ODOMETRY":
                extent = [float(np.fmin.reduce(records["x"])), float(np.fmax.reduce(records["x"])),
                          float(np.fmin.reduce(records["y"])), float(np.fmax.reduce(records["y"]))]
                if self.extent is not None:  # fmin/fmax: a NaN only where every value is one
                    extent = [float(np.fmin(self.extent[0], extent[0])), float(np.fmax(self.extent[1], extent[1])),
                              float(np.fmin(self.extent[2], extent[2])), float(np.fmax(self.extent[3], extent[3]))]
                self.extent = extent
            if decode:
                out = {"t_s": (np.array(self.utimes, dtype=np.int64) - start_utime) / 1e6,
                       "index": np.array(self.indices, dtype=np.int64)}
                for name in self.kept:  # in native byte order (a copy: the pending bytes are let go)
                    column = records[name]
                    out[name] = column.astype(column.dtype.newbyteorder("="))
            del records
        self.data, self.utimes, self.indices = bytearray(), array("q"), array("q")
        return out


@dataclass
class LcmLog:
    """A checked log: the count of every channel's decoded messages with their
    first and last times, what was skipped, the clock's jumps back, and, when
    read whole (read_lcmlog), its MBot channels' kept fields as numpy columns
    (each with t_s, seconds from the file's first event, and index, the event's
    number in the file); None when only scanned (scan_lcmlog: iter_batches
    reads them again a batch at a time)."""

    path: Path
    size_bytes: int
    event_count: int
    start_utime: int
    end_utime: int                                            # the last event's time, after the jumps' shifts
    columns: dict[str, dict[str, np.ndarray]] | None = field(default_factory=dict)   # KEPT_FIELDS' channels
    decoded: Counter = field(default_factory=Counter)         # MBot channel -> messages decoded
    first_s: dict[str, float] = field(default_factory=dict)   # MBot channel -> its first message's time
    last_s: dict[str, float] = field(default_factory=dict)
    undecodable: Counter = field(default_factory=Counter)     # MBot channel -> events that did not decode
    other_channels: Counter = field(default_factory=Counter)  # not an MBot channel -> events
    first_error: dict[str, str] = field(default_factory=dict)  # channel -> why its first bad event failed
    time_jumps: list[TimeJump] = field(default_factory=list)
    # MBOT_ODOMETRY's (x min, x max, y min, y max), NaNs ignored; None without odometry
    odometry_extent: tuple[float, float, float, float] | None = None

    @property
    def duration_s(self) -> float:
        return (self.end_utime - self.start_utime) / 1e6

    def rate_hz(self, channel: str) -> float | None:
        """Decoded messages per second between the channel's first and last."""
        n, span = self.decoded.get(channel, 0), self.last_s.get(channel, 0.0) - self.first_s.get(channel, 0.0)
        return (n - 1) / span if n >= 2 and span > 0.0 else None


class LogBuilder:
    """Builds an LcmLog from events fed in file order (``feed``, any number of
    times), holding only a chunk of pending messages per channel and, with
    keep_columns, the kept columns.  Whenever a channel's pending messages reach
    CHUNK_MESSAGES, every channel's are decoded together: a *batch*, {channel:
    columns as LcmLog.columns}, of the MBot messages among consecutive events,
    each batch after the one before in the file and in time, handed to
    on_batch(batch) when given."""

    def __init__(self, path: str | os.PathLike[str] = "", size_bytes: int = 0, *, keep_columns: bool = True,
                 on_batch: Callable[[dict], None] | None = None) -> None:
        from botlab.mbot import lcmtypes

        self.path, self.size_bytes = Path(path), size_bytes
        self.keep_columns, self.on_batch = keep_columns, on_batch
        self.channels = {name: _Channel(name, message_type) for name, message_type in lcmtypes.CHANNELS.items()}
        self._columns: dict[str, dict[str, _Column]] = {}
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
                    self.flush()
            else:
                target.bad(data)
            count += 1
        self.count, self.shift_us, self.last_utime, self.last_raw, self.last_channel = \
            count, shift, last, last_raw, last_channel
        return self

    def flush(self) -> None:
        """Decodes every channel's pending messages: one batch."""
        if self.start_utime is None:
            return
        decode = self.keep_columns or self.on_batch is not None
        batch = {}
        for name, channel in self.channels.items():
            columns = channel.flush(self.start_utime, decode)
            if columns is not None:
                batch[name] = columns
        if not batch:
            return
        if self.keep_columns:
            for name, columns in batch.items():
                kept = self._columns.setdefault(name, {key: _Column() for key in columns})
                for key, values in columns.items():
                    kept[key].extend(values)
        if self.on_batch is not None:
            self.on_batch(batch)

    def log(self) -> LcmLog:
        if self.start_utime is None:
            raise ValueError("the log has no event")
        self.flush()
        start = self.start_utime
        log = LcmLog(self.path, self.size_bytes, self.count, start, self.last_utime, other_channels=self.other,
                     time_jumps=self.jumps, columns={} if self.keep_columns else None)
        for name, channel in self.channels.items():
            if self.keep_columns and name in self._columns:
                log.columns[name] = {key: column.values() for key, column in self._columns.pop(name).items()}
            if channel.decoded:
                log.decoded[name] = channel.decoded
                log.first_s[name] = (channel.first_utime - start) / 1e6
                log.last_s[name] = (channel.last_utime - start) / 1e6
            if channel.undecodable:
                log.undecodable[name] = channel.undecodable
                log.first_error[name] = channel.first_error
            if channel.extent is not None:
                log.odometry_extent = tuple(channel.extent)
        return log


def _checked_source(path: str | os.PathLike[str]) -> Path:
    source = Path(path)
    if not source.is_file():
        raise ValueError(f"{source}: no such file" if not source.exists() else f"{source}: not a file")
    return source


def read_lcmlog(path: str | os.PathLike[str]) -> LcmLog:
    """Reads the file once, checking each event's structure and decoding the
    MBot channels into whole columns (memory: about 27 bytes an event; a long
    log streams instead: scan_lcmlog and iter_batches); LcmLogError (a
    ValueError) for a file that is not a whole log."""
    source = _checked_source(path)
    return LogBuilder(source, source.stat().st_size).feed(iter_events(source)).log()


def scan_lcmlog(path: str | os.PathLike[str]) -> LcmLog:
    """The first of a long log's two readings: every event's structure checked,
    the channels counted, their spans, the clock's jumps and the odometry's
    extent, and no column kept (``columns`` is None); iter_batches is the second."""
    source = _checked_source(path)
    return LogBuilder(source, source.stat().st_size, keep_columns=False).feed(iter_events(source)).log()


#: The second reading feeds the builder this many events at a time, handing on the batches made meanwhile.
FEED_EVENTS = 4096


def iter_batches(log: LcmLog) -> Iterator[dict[str, dict[str, np.ndarray]]]:
    """The log's MBot channels' kept fields, a batch at a time (LogBuilder), in
    file order: a log read whole is one batch, its columns; a scanned log's file
    is read again, no further than the size the scan saw, and must hold what the
    scan found (else LcmLogError: the file changed in between)."""
    if log.columns is not None:
        if log.columns:
            yield log.columns
        return
    made: list[dict] = []
    builder = LogBuilder(log.path, log.size_bytes, keep_columns=False, on_batch=made.append)
    events = iter_events(log.path, log.size_bytes)
    while True:
        before = builder.count
        builder.feed(itertools.islice(events, FEED_EVENTS))
        if builder.count == before:
            break
        while made:
            yield made.pop(0)
    again = builder.log()  # the last batch
    while made:
        yield made.pop(0)
    found = (again.event_count, again.end_utime, dict(again.decoded))
    if found != (log.event_count, log.end_utime, dict(log.decoded)):
        raise LcmLogError(log.path, min(log.size_bytes, again.size_bytes), "the file changed between its two "
                          f"readings: the first found {log.event_count} events ({sum(log.decoded.values())} MBot "
                          f"messages), the second {again.event_count} ({sum(again.decoded.values())}); read it "
                          "again once the logger has finished")


# ---------------------------------------------------------------- traces in botlab's frames

def wheel_pairs(values: np.ndarray, polarity: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """A column of the link's wheel arrays (n x 3) as forward-sense (left,
    right) arrays: botlab.mbot.wheels.from_link, row by row."""
    from botlab.mbot.wheels import LEFT, RIGHT

    values = np.asarray(values, dtype=float)
    return values[:, LEFT] * polarity[LEFT], values[:, RIGHT] * polarity[RIGHT]


#: Each trace of a log: the MBot channel it is read from.
TRACE_CHANNELS = {"wheel_speed": "MBOT_MOTOR_VEL", "wheel_command": "MBOT_MOTOR_VEL_CMD", "duty": "MBOT_MOTOR_PWM",
                  "duty_command": "MBOT_MOTOR_PWM_CMD", "body": "MBOT_VEL", "body_command": "MBOT_VEL_CMD",
                  "odometry": "MBOT_ODOMETRY", "gyro": "MBOT_IMU", "imu_heading": "MBOT_IMU"}


def batch_traces(batch: dict[str, dict[str, np.ndarray]], polarity: tuple[int, int],
                 radius_m: float) -> dict[str, tuple[np.ndarray, dict[str, np.ndarray]]]:
    """A batch's (or a whole log's) MBot channels as traces in botlab's frames
    and units (module docstring): trace name -> (t, {column: float64 values})."""
    out = {}

    def wheels(name: str, field_name: str, scale: float) -> None:
        c = batch.get(TRACE_CHANNELS[name])
        if c is not None:
            left, right = wheel_pairs(c[field_name], polarity)
            out[name] = (c["t_s"], {"left": left * scale, "right": right * scale})

    def floats(name: str, **columns: Callable[[dict], np.ndarray]) -> None:
        c = batch.get(TRACE_CHANNELS[name])
        if c is not None:
            out[name] = (c["t_s"], {k: np.asarray(f(c), dtype=float) for k, f in columns.items()})

    wheels("wheel_speed", "velocity", radius_m)
    wheels("wheel_command", "velocity", radius_m)
    wheels("duty", "pwm", 1.0)
    wheels("duty_command", "pwm", 1.0)
    floats("body", vx=lambda c: c["vx"], wz=lambda c: c["wz"])
    floats("body_command", vx=lambda c: c["vx"], wz=lambda c: c["wz"])
    floats("odometry", x=lambda c: c["x"], y=lambda c: c["y"], theta=lambda c: c["theta"])
    floats("gyro", z=lambda c: c["gyro"][:, 2])
    floats("imu_heading", yaw=lambda c: c["angles_rpy"][:, 2])
    return out


def _frames(profile) -> tuple[tuple[int, int], float]:
    from botlab.mbot.wheels import motor_polarity

    return motor_polarity(profile), float(profile.geometry.wheel_radius_m)


def lcmlog_traces(log: LcmLog, profile) -> Traces:
    """A log read whole: its MBot channels as traces in botlab's frames and units (module docstring)."""
    if log.columns is None:
        raise ValueError(f"{log.path}: scanned, not read whole: its traces are read a batch at a time "
                         "(iter_batches, lcmlog_sections), or read it whole with read_lcmlog")
    return Traces(**{name: Trace(t, columns) for name, (t, columns) in batch_traces(log.columns,
                                                                                   *_frames(profile)).items()})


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


def thin_series(t: np.ndarray, y: np.ndarray, slices: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) reduced to the first, last, lowest and highest sample of each of
    `slices` (default THIN_SLICES) equal slices of t's span, in time order; t
    must be sorted.  A series of at most 4 samples per slice is returned as it
    is; one whose times are all equal is one slice."""
    slices = THIN_SLICES if slices is None else slices
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.size <= 4 * slices:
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


def _path_stride(kept: int, most: int) -> int:
    """Past `most` kept points, every stride-th: the least power of 2 that
    leaves at most `most` (a power of 2, so that a stream can halve what it holds)."""
    stride = 1
    while -(-kept // stride) > most:
        stride *= 2
    return stride


def thin_path(x: np.ndarray, y: np.ndarray, cells: int | None = None,
              most: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A path with the points dropped that stay in the grid cell (`cells`,
    default PATH_CELLS, across its extent) of the point before them; the first
    and last kept; past `most` (default MAX_PATH_POINTS) points, every k-th of
    those, k the least power of 2 that leaves at most `most`, and the last."""
    cells = PATH_CELLS if cells is None else cells
    most = MAX_PATH_POINTS if most is None else most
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
    stride = _path_stride(keep.size, most)
    if stride > 1:
        keep = np.unique(np.append(keep[::stride], keep[-1]))
    return x[keep], y[keep]


# ---------------------------------------------------------------- the page, a batch at a time

class _M4:
    """thin_series of a series fed in pieces, in time order, whose first and
    last times and length are known before (a scanned log's): the same samples,
    holding at most 4 a slice (or the whole series where it is that short)."""

    def __init__(self, first_s: float, last_s: float, count: int) -> None:
        slices = THIN_SLICES
        self.count, self.seen = count, 0
        self.parts: list | None = [] if count <= 4 * slices else None
        if self.parts is None:  # thin_series' edges, to the bit
            self.edges = first_s + (last_s - first_s) * np.arange(slices) / slices
            self.ords = np.full((4, slices), -1, dtype=np.int64)   # each slice's first, last, lowest, highest
            self.t, self.y = np.zeros((4, slices)), np.zeros((4, slices))
            self.extreme = np.array([np.full(slices, np.inf), np.full(slices, -np.inf)])

    def _set(self, row: int, slices: np.ndarray, at: np.ndarray, t: np.ndarray, y: np.ndarray) -> None:
        self.ords[row, slices] = self.seen + at
        self.t[row, slices], self.y[row, slices] = t[at], y[at]

    def feed(self, t: np.ndarray, y: np.ndarray) -> None:
        n = t.size
        if self.parts is not None:
            self.parts.append((np.array(t, dtype=float), np.array(y, dtype=float)))
            return
        if not n:
            return
        ids = np.searchsorted(self.edges, t, side="right") - 1      # a sample's slice: the last edge at or before it
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        slices = ids[starts]
        self._set(0, slices[self.ords[0, slices] < 0], starts[self.ords[0, slices] < 0], t, y)
        self._set(1, slices, np.r_[starts[1:], n] - 1, t, y)
        slice_of = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, n]))
        for k, (reduce, fill, better) in enumerate(((np.minimum, np.inf, np.less), (np.maximum, -np.inf, np.greater))):
            values = np.where(np.isnan(y), fill, y)
            extreme = reduce.reduceat(values, starts)
            hits = np.flatnonzero(values == extreme[slice_of])
            _, first = np.unique(slice_of[hits], return_index=True)
            # an earlier piece's extreme stands on a tie: thin_series keeps a slice's first
            take = (self.ords[2 + k, slices] < 0) | better(extreme, self.extreme[k, slices])
            self.extreme[k, slices[take]] = extreme[take]
            self._set(2 + k, slices[take], hits[first][take], t, y)
        self.seen += n

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        if self.parts is not None:
            if not self.parts:
                return np.zeros(0), np.zeros(0)
            return np.concatenate([p[0] for p in self.parts]), np.concatenate([p[1] for p in self.parts])
        ords = self.ords.ravel()
        valid = ords >= 0
        _, at = np.unique(ords[valid], return_index=True)
        return self.t.ravel()[valid][at], self.y.ravel()[valid][at]


class _HeldM4:
    """The M4 of a command drawn as it acts (traces.Trace.drawn_held): each
    value held until the next, the last until end_s; 2 samples a command."""

    def __init__(self, first_s: float, last_s: float, count: int, end_s: float) -> None:
        self.end_s = max(end_s, last_s)
        self.m4 = _M4(first_s, self.end_s, 2 * count)
        self.previous: float | None = None
        self.done: tuple | None = None

    def feed(self, t: np.ndarray, v: np.ndarray) -> None:
        if not t.size:
            return
        tt = np.repeat(t, 2)
        yy = np.repeat(v, 2)
        yy[2::2] = v[:-1]                  # (t_k, v_k-1) then (t_k, v_k)
        if self.previous is None:
            tt, yy = tt[1:], yy[1:]        # the first command: (t_0, v_0) alone
        else:
            yy[0] = self.previous
        self.m4.feed(tt, yy)
        self.previous = float(v[-1])

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        if self.done is None:
            self.m4.feed(np.array([self.end_s]), np.array([self.previous]))
            self.done = self.m4.result()
        return self.done


class _PathThin:
    """thin_path of a path fed in pieces, knowing its length and extent before."""

    def __init__(self, count: int, extent: tuple[float, float, float, float]) -> None:
        self.count, self.most, self.seen = count, MAX_PATH_POINTS, 0
        self.parts: list | None = [] if count <= 2 else None
        x_lo, x_hi, y_lo, y_hi = extent
        self.cell = max(float(x_hi - x_lo), float(y_hi - y_lo), 1e-9) / PATH_CELLS
        self.kept, self.stride = 0, 1      # points kept so far; every stride-th of them held
        self.held: list[tuple[np.ndarray, np.ndarray]] = []
        self.previous = None               # the last point's cell
        self.last = None                   # the last point kept

    def feed(self, x: np.ndarray, y: np.ndarray) -> None:
        n = x.size
        if self.parts is not None:
            self.parts.append((np.array(x, dtype=float), np.array(y, dtype=float)))
            return
        if not n:
            return
        ix, iy = np.floor(x / self.cell), np.floor(y / self.cell)
        moved = np.ones(n, dtype=bool)
        moved[1:] = (ix[1:] != ix[:-1]) | (iy[1:] != iy[:-1])
        if self.previous is not None:
            moved[0] = (ix[0] != self.previous[0]) | (iy[0] != self.previous[1])
        self.seen += n
        if self.seen == self.count:
            moved[-1] = True
        self.previous = (ix[-1], iy[-1])
        at = np.flatnonzero(moved)
        if not at.size:
            return
        pick = at[(self.kept + np.arange(at.size)) % self.stride == 0]
        if pick.size:
            self.held.append((x[pick], y[pick]))
        self.kept += at.size
        self.last = (float(x[at[-1]]), float(y[at[-1]]))
        halve = -(-self.kept // self.stride) > self.most
        if halve or len(self.held) > 32:  # one array, not a piece per batch (each piece's overhead would add up)
            hx, hy = np.concatenate([h[0] for h in self.held]), np.concatenate([h[1] for h in self.held])
            while -(-self.kept // self.stride) > self.most:
                hx, hy, self.stride = hx[::2], hy[::2], self.stride * 2
            self.held = [(hx, hy)]

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        parts = self.parts if self.parts is not None else list(self.held)
        if self.parts is None and self.kept and (self.kept - 1) % self.stride:
            parts.append((np.array([self.last[0]]), np.array([self.last[1]])))
        if not parts:
            return np.zeros(0), np.zeros(0)
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


class _StreamedTrace:
    """One trace of a log read a batch at a time: what the sections read of a
    trace (traces.Trace's end_s, first, last, drawn, drawn_held, drawn_path,
    path_length, extent), gathered as the batches go by; what its figures draw
    thinned as it comes (the samples thin_series and thin_path keep)."""

    def __init__(self, count: int, first_s: float, last_s: float, columns: tuple[str, ...], *,
                 series: bool = False, held_end_s: float | None = None,
                 extent: tuple[float, float, float, float] | None = None) -> None:
        self.count, self.end_s = count, last_s
        self.series = {c: _M4(first_s, last_s, count) for c in columns} if series else {}
        self.held = {c: _HeldM4(first_s, last_s, count, held_end_s) for c in columns} \
            if held_end_s is not None else {}
        self.path = _PathThin(count, extent) if extent is not None else None
        self.low = dict.fromkeys(columns, np.inf)
        self.high = dict.fromkeys(columns, -np.inf)
        self.total = dict.fromkeys(columns, 0.0)
        self.firsts: dict[str, float] = {}
        self.lasts: dict[str, float] = {}
        self.length_m = 0.0
        self.drawn_samples = [0, 0]        # what the figures held, and drew (the log section says)

    def __len__(self) -> int:
        return self.count

    def feed(self, t: np.ndarray, columns: dict[str, np.ndarray]) -> None:
        if not t.size:
            return
        for name, values in columns.items():
            if name in self.series:
                self.series[name].feed(t, values)
            if name in self.held:
                self.held[name].feed(t, values)
            # np.minimum, not min(): a NaN stays, as np.min's
            self.low[name] = float(np.minimum(self.low[name], np.min(values)))
            self.high[name] = float(np.maximum(self.high[name], np.max(values)))
            self.total[name] += float(np.sum(values))
            self.firsts.setdefault(name, float(values[0]))
        if self.path is not None:
            x, y = columns["x"], columns["y"]
            if "x" in self.lasts:
                x, y = np.r_[self.lasts["x"], x], np.r_[self.lasts["y"], y]
            self.length_m += float(np.sum(np.hypot(np.diff(x), np.diff(y))))
            self.path.feed(columns["x"], columns["y"])
        for name, values in columns.items():
            self.lasts[name] = float(values[-1])

    def first(self, column: str) -> float:
        return self.firsts[column]

    def last(self, column: str) -> float:
        return self.lasts[column]

    def _drawn(self, held: int, t: np.ndarray) -> None:
        self.drawn_samples[0] += held
        self.drawn_samples[1] += t.size

    def drawn(self, column: str) -> tuple[np.ndarray, np.ndarray]:
        t, y = self.series[column].result()
        self._drawn(self.count, t)
        return t, y

    def drawn_held(self, column: str, end_s: float) -> tuple[np.ndarray, np.ndarray]:
        held = self.held[column]
        if max(end_s, self.end_s) != held.end_s:
            raise ValueError(f"a held command drawn until {end_s} s, gathered until {held.end_s} s")
        t, y = held.result()
        self._drawn(2 * self.count, t)
        return t, y

    def drawn_path(self, x: str, y: str) -> tuple[np.ndarray, np.ndarray]:
        px, py = self.path.result()
        self._drawn(self.count, px)
        return px, py

    def path_length(self, x: str, y: str) -> float:
        return self.length_m

    def extent(self, column: str) -> dict[str, float | None]:
        return {"min": finite_or_none(self.low[column]), "max": finite_or_none(self.high[column]),
                "mean": finite_or_none(self.total[column] / self.count)}


# The traces a log's page draws: measured (their series thinned, their extents),
# commands (drawn held until their response's last sample) and the path.
_MEASURED = ("wheel_speed", "duty", "body", "gyro", "imu_heading")
_COMMAND_RESPONSES = {"wheel_command": "wheel_speed", "duty_command": "duty", "body_command": "body"}


class LogPage:
    """lcmlog_sections, built as a log's batches go by (``feed``, then
    ``sections()``).  What it holds does not grow with the log: per drawn
    series 4 samples in each of THIN_SLICES slices (or the whole series when it
    is no longer), at most MAX_PATH_POINTS of the path, a few numbers per
    column (lowest, highest, sum, first, last), and traces.StepStream's steps:
    the response over each open step's window (at most MAX_STEP_WINDOW_S), and
    one Step per step found (the output: a row each in the steps table)."""

    def __init__(self, log: LcmLog, profile) -> None:
        self.log, self.profile = log, profile
        self.polarity, self.radius_m = _frames(profile)
        columns = {"wheel_speed": ("left", "right"), "wheel_command": ("left", "right"),
                   "duty": ("left", "right"), "duty_command": ("left", "right"), "body": ("vx", "wz"),
                   "body_command": ("vx", "wz"), "odometry": ("x", "y", "theta"), "gyro": ("z",),
                   "imu_heading": ("yaw",)}
        here = {name: channel for name, channel in TRACE_CHANNELS.items() if log.decoded.get(channel)}
        self.traces: dict[str, _StreamedTrace] = {}
        for name, channel in here.items():
            response = _COMMAND_RESPONSES.get(name)
            self.traces[name] = _StreamedTrace(
                log.decoded[channel], log.first_s[channel], log.last_s[channel], columns[name],
                series=name in _MEASURED,
                held_end_s=log.last_s[here[response]] if response in here else None,
                extent=log.odometry_extent if name == "odometry" else None)
        self.steps = StepStream()

    def feed(self, batch: dict[str, dict[str, np.ndarray]]) -> None:
        traces = batch_traces(batch, self.polarity, self.radius_m)
        for name, (t, columns) in traces.items():
            self.traces[name].feed(t, columns)
        self.steps.feed(traces)

    def sections(self) -> list[Section]:
        sections = [_log_section(self.log, self.profile),
                    *trace_sections(Traces(**self.traces), steps=self.steps.steps())]
        held = sum(trace.drawn_samples[0] for trace in self.traces.values())
        drawn = sum(trace.drawn_samples[1] for trace in self.traces.values())
        if drawn < held:
            sections[0].paragraphs.append(
                f"The wheels' and motion's figures draw {drawn} of their {held} samples: in each of {THIN_SLICES} "
                "equal slices of a series' time its first, last, lowest and highest (twice the figure's width in "
                f"pixels, so the same lines), and a path's points {PATH_CELLS} grid cells across apart; the metrics "
                "and the steps are of every sample.")
        return sections


def lcmlog_sections(log: LcmLog, profile, *, also: Iterable = ()) -> list[Section]:
    """The page of a log: what it holds, then the wheels, motion and steps,
    built a batch at a time (LogPage; a log read whole is one batch, a scanned
    one is read again).  The metrics and steps are of every sample (a step's
    over its analysis window, traces.MAX_STEP_WINDOW_S); the wheels' and
    motion's figures are thinned (thin_series, thin_path), so that a long log's
    page costs what a short one's does.  also: more consumers of the same
    batches (``feed(batch)``; the CLI's MCAP writer), so one reading serves both."""
    page = LogPage(log, profile)
    also = list(also)
    for batch in iter_batches(log):
        page.feed(batch)
        for consumer in also:
            consumer.feed(batch)
    return page.sections()
