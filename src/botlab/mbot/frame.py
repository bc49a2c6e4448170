"""The MBot board's serial frames and payloads (the C core's ``mbot_serial.h``):
frames ``FF FE len_lo len_hi cs1 topic_lo topic_hi payload cs2`` carrying a
message's fields packed little-endian in its ``.lcm`` order; a message here is a
dict keyed by its LCM field names (docs/mbot.md, "The pieces").

    >>> from botlab.mbot.frame import FrameDecoder, encode
    >>> data = encode("MBOT_VEL_CMD", {"utime": 0, "vx": 0.25, "vy": 0.0, "wz": 0.5})
    >>> data[:7].hex(" "), len(data)
    ('ff fe 14 00 eb d6 00', 28)
    >>> decoder = FrameDecoder()
    >>> decoder.feed(b"junk" + data[:10]), decoder.feed(data[10:])
    ([], [('MBOT_VEL_CMD', {'utime': 0, 'vx': 0.25, 'vy': 0.0, 'wz': 0.5})])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

from botlab import _core
from botlab.core._convert import owns_c
from botlab.names import spelling

#: The largest topic id and payload a frame can carry as the stock sender
#: writes it (its low bytes are ``x % 255``, the real low byte only below 255).
MAX_TOPIC_ID: int = _core.MBOT_MAX_TOPIC_ID
MAX_PAYLOAD_BYTES: int = _core.MBOT_MAX_PAYLOAD_BYTES
#: Bytes a frame adds to its payload (7 of header, 1 of checksum).
OVERHEAD_BYTES: int = _core.MBOT_OVERHEAD_BYTES


@dataclass(frozen=True)
class Topic:
    """One topic: its id on the serial link, its channel (for a stock topic
    the LCM channel of the same name), its payload's type (a stock topic's
    LCM type, a board topic's C struct) and packed size, and its direction,
    ``"host-to-board"`` (commands) or ``"board-to-host"``."""

    id: int
    channel: str
    payload: str
    size: int
    direction: str


#: channel -> Topic, in the table's order (mbot_serial.h, BOTLAB_MBOT_TOPICS).
TOPICS: dict[str, Topic] = {
    channel: Topic(topic_id, channel, payload, size, spelling(direction.name))
    for topic_id, channel, payload, size, direction in _core.MBOT_TOPICS
}
#: topic id -> Topic.
TOPICS_BY_ID: dict[int, Topic] = {topic.id: topic for topic in TOPICS.values()}
#: botlab's own topics (the board image's: core's mbot_board.h), channel ->
#: Topic: not in the stock table (a stock host ignores their ids), their
#: payload the C struct each packs, as a dict (botlab._core.mbot_status_unpack
#: and mbot_calibration_pack's keys).  docs/mbot.md, "botlab's board topics".
BOARD_TOPICS: dict[str, Topic] = {
    channel: Topic(topic_id, channel, f"botlab_mbot_{channel.removeprefix('BOTLAB_').lower()}_t", size,
                   spelling(direction.name))
    for topic_id, channel, size, direction in _core.MBOT_BOARD_TOPICS
}
BOARD_TOPICS_BY_ID: dict[int, Topic] = {topic.id: topic for topic in BOARD_TOPICS.values()}
#: A board topic's payload type -> (pack, unpack), the C side's own.
_BOARD_CODECS: dict[str, tuple[Callable[[dict], bytes], Callable[[bytes], dict]]] = {
    "botlab_mbot_status_t": (_core.mbot_status_pack, _core.mbot_status_unpack),
    "botlab_mbot_calibration_t": (_core.mbot_calibration_pack, _core.mbot_calibration_unpack),
}
#: LCM type -> its fields in order, each (name, C type, array length or 0).
PAYLOAD_FIELDS: dict[str, tuple[tuple[str, str, int], ...]] = {
    lcm_type: members for lcm_type, _, members in _core.MBOT_PAYLOADS
}
#: LCM type -> packed size in bytes.
PAYLOAD_SIZES: dict[str, int] = {lcm_type: size for lcm_type, size, _ in _core.MBOT_PAYLOADS}
#: The decoder's counters, name -> what it counts.
COUNTERS: dict[str, str] = dict(_core.MBOT_COUNTERS)


def topic(channel_or_topic: str | Topic) -> Topic:
    """The Topic of a channel name ("MBOT_ENCODERS", or one of botlab's
    BOARD_TOPICS), or the Topic itself."""
    if isinstance(channel_or_topic, Topic):
        return channel_or_topic
    try:
        return TOPICS.get(channel_or_topic) or BOARD_TOPICS[channel_or_topic]
    except (KeyError, TypeError):
        raise ValueError(f"unknown MBot channel {channel_or_topic!r}; valid: "
                         f"{', '.join([*TOPICS, *BOARD_TOPICS])}") from None


def pack(payload: str, fields: Mapping[str, Any]) -> bytes:
    """The packed payload of type ``payload`` ("pose2D_t"): fields must hold
    exactly the type's LCM field names; ValueError names a missing, unknown
    or out-of-range field.  A board topic's payload ("botlab_mbot_status_t")
    takes its nested dict (BOARD_TOPICS)."""
    if payload in _BOARD_CODECS:
        return _BOARD_CODECS[payload][0](dict(fields))
    return _core.mbot_pack(payload, dict(fields))


def unpack(payload: str, data: bytes) -> dict[str, Any]:
    """The fields of a packed payload of type ``payload``; ValueError when
    data is not exactly the type's size."""
    if payload in _BOARD_CODECS:
        return _BOARD_CODECS[payload][1](bytes(data))
    return _core.mbot_unpack(payload, bytes(data))


def encode_frame(topic_id: int, payload: bytes) -> bytes:
    """The frame of raw payload bytes on any topic id (0..254, payload up to
    254 bytes), byte for byte as the stock sender writes it."""
    return _core.mbot_encode_frame(topic_id, bytes(payload))


def encode(channel_or_topic: str | Topic, fields: Mapping[str, Any]) -> bytes:
    """The frame of a message: packed as the topic's payload type, framed.

    >>> encode("MBOT_TIMESYNC", {"utime": 1}).hex(" ")
    'ff fe 08 00 f7 c9 00 01 00 00 00 00 00 00 00 35'
    """
    t = topic(channel_or_topic)
    return encode_frame(t.id, pack(t.payload, fields))


class FrameDecoder:
    """Frames out of a byte stream, in any chunking, as (channel, fields).

    The stock topics (TOPICS) and botlab's board topics (BOARD_TOPICS: a
    botlab board's BOTLAB_STATUS) are known.  Garbage, frames with a bad
    header or checksum, frames longer than ``max_payload_bytes``, unknown
    topic ids and known topics of the wrong payload size (a board topic's
    too) are dropped and counted (``counters``); the search resumes
    right after a dropped frame's first byte, so a real frame hidden inside a
    false start is still found.

    >>> decoder = FrameDecoder()
    >>> frame = encode("MBOT_ODOMETRY", {"utime": 5, "x": 1.0, "y": 0.0, "theta": 0.5})
    >>> decoder.feed(frame + encode_frame(209, b"") + frame[:-1] + b"\\x00")
    [('MBOT_ODOMETRY', {'utime': 5, 'x': 1.0, 'y': 0.0, 'theta': 0.5})]
    >>> decoder.counters["dropped_unknown_topic"], decoder.counters["dropped_bad_checksum"]
    (1, 1)
    """

    def __init__(self, max_payload_bytes: int = MAX_PAYLOAD_BYTES) -> None:
        self._c = owns_c(self, _core.MbotFrameDecoderC(max_payload_bytes))

    def feed(self, data: bytes) -> list[tuple[str, dict[str, Any]]]:
        """The messages completed by ``data`` (with the bytes held from before),
        in stream order; never raises on any byte content."""
        out = []
        for topic_id, payload in self._c.feed(bytes(data), known_only=True, board_topics=True):
            t = TOPICS_BY_ID.get(topic_id) or BOARD_TOPICS_BY_ID[topic_id]
            out.append((t.channel, unpack(t.payload, payload)))
        return out

    @property
    def counters(self) -> dict[str, int]:
        """Each of ``COUNTERS`` -> its count since construction or reset."""
        return self._c.counters

    @property
    def pending_bytes(self) -> int:
        """Bytes held for a frame not yet complete."""
        return self._c.pending_bytes

    @property
    def max_payload_bytes(self) -> int:
        return self._c.max_payload_bytes

    def reset(self) -> None:
        """Forgets the bytes held and zeroes the counters."""
        self._c.reset()
