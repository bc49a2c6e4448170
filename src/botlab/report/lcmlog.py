"""A real robot's run in the report: an ``lcm-logger`` file of the MBot's channels.

    log = read_lcmlog("run.lcm")                 # refuses a truncated or corrupt file
    sections = lcmlog_sections(log, profile)     # the log, wheels, motion, steps

The file is read with LCM's own event-log reader (``lcm.EventLog``).  That
reader does not say where a file goes wrong: it stops quietly at a truncated
event and mis-reads a corrupt one, so the file's event structure is checked
first, event by event, as LCM lays it out (all big-endian): the sync word
0xEDA1DA01 (int32), the event number (int64), the timestamp in microseconds
(int64), the channel name's length (int32, 1 to 999 bytes, as LCM's reader
accepts), the data length (int32), the channel name, the data.  A file that
breaks this is refused with a ``LcmLogError`` naming the file and the byte
offset where the event that breaks it starts (or the field that is wrong), so
nothing is drawn from half a log.

Each event's data is then decoded with the project's own types
(``botlab.mbot.lcmtypes.decode``); events on a channel that is not the MBot's,
and MBot events that do not decode (a wrong fingerprint, a short or long
message), are counted and skipped, per channel.

Time on the page is the logger's: each event's timestamp (the receive time,
the one clock the host's commands and the board's messages share), in seconds
from the first event of the file.  Wheel values are turned from the link's
wheel sense into botlab's forward sense with ``botlab.mbot.wheels`` (the
MBot's right wheel is mirrored) and the profile's motor polarities; MOTOR_VEL
(rad/s of the wheel) becomes a rim speed with the profile's nominal wheel radius.
"""

from __future__ import annotations

import os
import struct
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from botlab.report.model import Section, Table
from botlab.report.traces import Trace, Traces, trace_sections

__all__ = ["EVENT_HEADER", "LcmLog", "LcmLogError", "SYNC_WORD", "check_event_structure", "lcmlog_sections",
           "lcmlog_traces", "read_lcmlog"]

SYNC_WORD = 0xEDA1DA01
# sync word, event number, timestamp (us), channel length, data length
EVENT_HEADER = struct.Struct(">Iqqii")
_HEADER_FIELDS = ((0, "sync word"), (4, "event number"), (12, "timestamp"), (20, "channel length"),
                  (24, "data length"))
MAX_CHANNEL_BYTES = 999  # LCM's reader refuses a channel name of 1000 bytes or more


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


def _next_sync(f, start: int) -> int | None:
    """The offset of the next sync word at or after `start`, if any (the error path only)."""
    f.seek(start)
    tail, word = f.read(), struct.pack(">I", SYNC_WORD)
    at = tail.find(word)
    return None if at < 0 else start + at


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
            number = len(places)
            header = f.read(EVENT_HEADER.size)
            after = "" if not places else f" (event {number - 1} starts at byte offset {places[-1].offset})"
            if len(header) >= 4 and struct.unpack(">I", header[:4])[0] != SYNC_WORD:
                found = f"0x{struct.unpack('>I', header[:4])[0]:08X}"
                what = "not an LCM log" if number == 0 else f"corrupt: where event {number} starts{after}"
                raise LcmLogError(path, offset, f"{what}, the sync word 0x{SYNC_WORD:08X} is not there "
                                  f"(found {found})")
            if len(header) < EVENT_HEADER.size:
                inside = [name for start, name in _HEADER_FIELDS if start < len(header)][-1] if header else "sync word"
                raise LcmLogError(path, offset, f"truncated: the file ends inside the header of event {number} "
                                  f"({len(header)} of its {EVENT_HEADER.size} bytes, in its {inside})")
            _, eventnum, utime, channel_bytes, data_bytes = EVENT_HEADER.unpack(header)
            if not 0 < channel_bytes <= MAX_CHANNEL_BYTES:
                raise LcmLogError(path, offset + 20, f"corrupt: event {number} (at byte offset {offset}) gives its "
                                  f"channel name {channel_bytes} bytes; an LCM channel name has 1 to "
                                  f"{MAX_CHANNEL_BYTES}")
            if data_bytes < 0:
                raise LcmLogError(path, offset + 24, f"corrupt: event {number} (at byte offset {offset}) gives its "
                                  f"data {data_bytes} bytes")
            end = offset + EVENT_HEADER.size + channel_bytes + data_bytes
            if end > size:
                body = offset + EVENT_HEADER.size
                later = _next_sync(f, body)
                if later is not None:  # a later event exists: this length is wrong, not the file short
                    raise LcmLogError(path, offset, f"corrupt: event {number} declares {channel_bytes} + "
                                      f"{data_bytes} bytes of channel and data, past the end of the file, "
                                      f"yet a sync word follows at byte offset {later}")
                raise LcmLogError(path, offset, f"truncated: event {number} needs "
                                  f"{EVENT_HEADER.size + channel_bytes + data_bytes} bytes (a "
                                  f"{channel_bytes}-byte channel name and {data_bytes} bytes of data), the "
                                  f"file ends {size - offset} bytes after its start")
            raw_channel = f.read(channel_bytes)
            try:
                channel = raw_channel.decode("utf-8")
            except UnicodeDecodeError:
                raise LcmLogError(path, offset + EVENT_HEADER.size, f"corrupt: event {number}'s channel name "
                                  f"{raw_channel[:40]!r} (event at byte offset {offset}) is not text") from None
            places.append(EventPlace(offset, eventnum, utime, channel, data_bytes))
            f.seek(end)
            offset = end
    return places


@dataclass
class LcmLog:
    """A checked log: its events (``lcm.Event``: timestamp, channel, data) in
    file order, the decoded MBot messages per channel as (time s, message),
    and what was skipped."""

    path: Path
    size_bytes: int
    events: list[Any]
    start_utime: int
    messages: dict[str, list[tuple[float, Any]]] = field(default_factory=dict)
    undecodable: Counter = field(default_factory=Counter)   # MBot channel -> events that did not decode
    other_channels: Counter = field(default_factory=Counter)  # not an MBot channel -> events
    first_error: dict[str, str] = field(default_factory=dict)  # channel -> why its first bad event failed

    @property
    def duration_s(self) -> float:
        if not self.events:
            return 0.0
        return (max(e.timestamp for e in self.events) - self.start_utime) / 1e6


def read_lcmlog(path: str | os.PathLike[str]) -> LcmLog:
    """Checks the file's event structure, reads it with lcm.EventLog and decodes
    the MBot channels; LcmLogError (a ValueError) for a file that is not a whole log."""
    import lcm

    from botlab.mbot import lcmtypes

    source = Path(path)
    if not source.is_file():
        raise ValueError(f"{source}: no such file" if not source.exists() else f"{source}: not a file")
    places = check_event_structure(source)
    reader = lcm.EventLog(str(source), "r")
    events = []
    try:
        for place in places:
            if reader.tell() != place.offset:
                raise LcmLogError(source, reader.tell(), f"LCM's reader is at this offset where event "
                                  f"{len(events)} starts at {place.offset}")
            event = reader.read_next_event()
            if event is None or event.channel != place.channel or len(event.data) != place.data_bytes:
                raise LcmLogError(source, place.offset, f"LCM's reader does not read event {len(events)} as "
                                  "its header describes it")
            events.append(event)
    finally:
        reader.close()
    log = LcmLog(source, source.stat().st_size, events, min(e.timestamp for e in events))
    for event in events:
        channel = event.channel
        if channel not in lcmtypes.CHANNELS:
            log.other_channels[channel] += 1
            continue
        try:
            message = lcmtypes.decode(channel, event.data)
        except ValueError as error:
            log.undecodable[channel] += 1
            log.first_error.setdefault(channel, str(error))
            continue
        log.messages.setdefault(channel, []).append(((event.timestamp - log.start_utime) / 1e6, message))
    return log


# ---------------------------------------------------------------- traces in botlab's frames

def _times(entries) -> np.ndarray:
    return np.array([t for t, _ in entries], dtype=float)


def lcmlog_traces(log: LcmLog, profile) -> Traces:
    """The log's MBot channels as traces in botlab's frames and units (module docstring)."""
    from botlab.mbot.wheels import from_link, motor_polarity

    polarity = motor_polarity(profile)
    radius_m = float(profile.geometry.wheel_radius_m)
    m = log.messages

    def wheels(channel: str, values: str, scale: float) -> Trace | None:
        entries = m.get(channel)
        if not entries:
            return None
        pairs = np.array([from_link(getattr(msg, values), polarity) for _, msg in entries], dtype=float) * scale
        return Trace(_times(entries), {"left": pairs[:, 0], "right": pairs[:, 1]})

    def body(channel: str) -> Trace | None:
        entries = m.get(channel)
        if not entries:
            return None
        return Trace(_times(entries), {"vx": [msg.vx for _, msg in entries], "wz": [msg.wz for _, msg in entries]})

    odometry = m.get("MBOT_ODOMETRY")
    imu = m.get("MBOT_IMU")
    return Traces(
        wheel_speed=wheels("MBOT_MOTOR_VEL", "velocity", radius_m),
        wheel_command=wheels("MBOT_MOTOR_VEL_CMD", "velocity", radius_m),
        duty=wheels("MBOT_MOTOR_PWM", "pwm", 1.0),
        duty_command=wheels("MBOT_MOTOR_PWM_CMD", "pwm", 1.0),
        body=body("MBOT_VEL"),
        body_command=body("MBOT_VEL_CMD"),
        odometry=None if not odometry else Trace(_times(odometry), {
            "x": [msg.x for _, msg in odometry], "y": [msg.y for _, msg in odometry],
            "theta": [msg.theta for _, msg in odometry]}),
        gyro=None if not imu else Trace(_times(imu), {"z": [msg.gyro[2] for _, msg in imu]}),
        imu_heading=None if not imu else Trace(_times(imu), {"yaw": [msg.angles_rpy[2] for _, msg in imu]}),
    )


def _log_section(log: LcmLog, profile) -> Section:
    from botlab.mbot import lcmtypes

    rows = []
    channels = sorted(set(log.messages) | set(log.undecodable) | set(log.other_channels))
    for channel in channels:
        entries = log.messages.get(channel, [])
        decoded = len(entries)
        bad = log.undecodable.get(channel, 0)
        known = channel in lcmtypes.CHANNELS
        span = entries[-1][0] - entries[0][0] if decoded >= 2 else None
        rate = (decoded - 1) / span if span else None
        rows.append([channel, lcmtypes.CHANNELS[channel].__name__ if known else "(not an MBot channel)",
                     decoded + bad + log.other_channels.get(channel, 0), decoded, bad if known else None,
                     rate, entries[0][0] if entries else None])
    skipped = sum(log.undecodable.values()) + sum(log.other_channels.values())
    paragraphs = [
        f"{log.path.name}: {len(log.events)} events in {log.size_bytes} bytes over {log.duration_s:.3f} s, read "
        "with LCM's event-log reader; the MBot channels decoded with botlab's mbot_lcm_msgs types. Times are "
        "the logger's (each event's timestamp), from the first event. Wheel values are in each wheel's forward "
        f"sense, with {profile.name}'s motor polarities and nominal wheel radius "
        f"({float(profile.geometry.wheel_radius_m):g} m)."]
    if skipped:
        parts = [f"{n} on {c} (did not decode: {log.first_error[c]})" for c, n in sorted(log.undecodable.items())]
        parts += [f"{n} on {c} (not an MBot channel)" for c, n in sorted(log.other_channels.items())]
        paragraphs.append(f"Skipped {skipped} events: " + "; ".join(parts) + ".")
    metrics = {"file": str(log.path), "bytes": log.size_bytes, "events": len(log.events),
               "duration_s": log.duration_s, "start_utime": log.start_utime,
               "decoded": {c: len(v) for c, v in sorted(log.messages.items())},
               "undecodable": dict(sorted(log.undecodable.items())),
               "other_channels": dict(sorted(log.other_channels.items()))}
    return Section("log", "The log", paragraphs=paragraphs,
                   tables=[Table("Channels in the log.", ["channel", "type", "events", "decoded", "undecodable",
                                                          "rate (Hz)", "first (s)"], rows,
                                 notes="Rate: decoded messages per second between the first and the last.")],
                   metrics=metrics)


def lcmlog_sections(log: LcmLog, profile) -> list[Section]:
    """The page of a log: what it holds, then the wheels, motion and steps."""
    return [_log_section(log, profile), *trace_sections(lcmlog_traces(log, profile))]
