"""The MBot serial protocol through the binding (botlab._core) and its Python
face, botlab.mbot.frame.  The byte-level cases are in
core/tests/test_mbot_serial.cpp; here the frames are checked against a
second writer of the frame formula (stock_frame below) and the payloads
against Python's own struct module, both independent of the C core."""

from __future__ import annotations

import doctest
import math
import struct

import pytest
from hypothesis import given, settings, strategies as st

from botlab import _core
from botlab.mbot import frame
from botlab.mbot.frame import FrameDecoder, encode, encode_frame, pack, unpack


def stock_frame(topic: int, payload: bytes) -> bytes:
    """The frame as the reference states the stock sender writes it."""
    n = len(payload)
    len_lo, len_hi, topic_lo, topic_hi = n % 255, n >> 8, topic % 255, topic >> 8
    return (bytes([0xFF, 0xFE, len_lo, len_hi, 255 - ((len_lo + len_hi) % 256), topic_lo, topic_hi]) + payload
            + bytes([255 - ((topic_lo + topic_hi + sum(payload)) % 256)]))


# The stock table (the MBot firmware's topic ids, channels, types, sizes).
STOCK = [
    (201, "MBOT_TIMESYNC", "timestamp_t", 8, "host-to-board"),
    (210, "MBOT_ODOMETRY", "pose2D_t", 20, "board-to-host"),
    (211, "MBOT_ODOMETRY_RESET", "pose2D_t", 20, "host-to-board"),
    (214, "MBOT_VEL_CMD", "twist2D_t", 20, "host-to-board"),
    (220, "MBOT_IMU", "mbot_imu_t", 76, "board-to-host"),
    (221, "MBOT_ENCODERS", "mbot_encoders_t", 48, "board-to-host"),
    (222, "MBOT_ENCODERS_RESET", "mbot_encoders_t", 48, "host-to-board"),
    (223, "MBOT_ANALOG_IN", "mbot_analog_t", 32, "board-to-host"),
    (230, "MBOT_MOTOR_PWM_CMD", "mbot_motor_pwm_t", 20, "host-to-board"),
    (231, "MBOT_MOTOR_VEL_CMD", "mbot_motor_vel_t", 20, "host-to-board"),
    (232, "MBOT_MOTOR_VEL", "mbot_motor_vel_t", 20, "board-to-host"),
    (233, "MBOT_MOTOR_PWM", "mbot_motor_pwm_t", 20, "board-to-host"),
    (234, "MBOT_VEL", "twist2D_t", 20, "board-to-host"),
]

# Each type's fields in .lcm order as (name, struct code, count or 0): the
# little-endian layout written out for Python's struct module.
LAYOUT = {
    "timestamp_t": [("utime", "q", 0)],
    "pose2D_t": [("utime", "q", 0), ("x", "f", 0), ("y", "f", 0), ("theta", "f", 0)],
    "twist2D_t": [("utime", "q", 0), ("vx", "f", 0), ("vy", "f", 0), ("wz", "f", 0)],
    "mbot_motor_pwm_t": [("utime", "q", 0), ("pwm", "f", 3)],
    "mbot_motor_vel_t": [("utime", "q", 0), ("velocity", "f", 3)],
    "mbot_encoders_t": [("utime", "q", 0), ("ticks", "q", 3), ("delta_ticks", "i", 3), ("delta_time", "i", 0)],
    "mbot_imu_t": [("utime", "q", 0), ("gyro", "f", 3), ("accel", "f", 3), ("mag", "f", 3), ("angles_rpy", "f", 3),
                   ("angles_quat", "f", 4), ("temp", "f", 0)],
    "mbot_analog_t": [("utime", "q", 0), ("raw", "h", 4), ("volts", "f", 4)],
}
SIZES = {"timestamp_t": 8, "pose2D_t": 20, "twist2D_t": 20, "mbot_motor_pwm_t": 20, "mbot_motor_vel_t": 20,
         "mbot_encoders_t": 48, "mbot_imu_t": 76, "mbot_analog_t": 32}
C_TYPE = {"q": "int64_t", "i": "int32_t", "h": "int16_t", "f": "float"}


def struct_pack(lcm_type: str, fields: dict) -> bytes:
    fmt, values = "<", []
    for name, code, count in LAYOUT[lcm_type]:
        fmt += f"{count}{code}" if count else code
        values += list(fields[name]) if count else [fields[name]]
    return struct.pack(fmt, *values)


def sample(lcm_type: str, k: int = 1) -> dict:
    """A message with distinct, float32-exact values."""
    fields = {}
    for i, (name, code, count) in enumerate(LAYOUT[lcm_type]):
        def value(j: int) -> int | float:
            if code == "f":
                return (k * 10 + i + j) / 4 - 3.5
            return (-1) ** j * (k * 1000 + i * 10 + j)
        fields[name] = [value(j) for j in range(count)] if count else value(0)
    return fields


# --- the tables ---------------------------------------------------------------

def test_topics_are_the_stock_table():
    assert [(t.id, t.channel, t.payload, t.size, t.direction) for t in frame.TOPICS.values()] == STOCK
    assert frame.TOPICS_BY_ID[221] is frame.TOPICS["MBOT_ENCODERS"]


def test_payload_sizes_and_fields_are_the_lcm_layout():
    assert frame.PAYLOAD_SIZES == SIZES
    for lcm_type, layout in LAYOUT.items():
        assert struct.calcsize("<" + "".join(f"{c or ''}{code}" for _, code, c in layout)) == SIZES[lcm_type]
        assert frame.PAYLOAD_FIELDS[lcm_type] == tuple((n, C_TYPE[code], c) for n, code, c in layout)


def test_docstring_examples_hold():
    failures, tried = doctest.testmod(frame, verbose=False)
    assert tried > 0 and failures == 0


# --- frames ---------------------------------------------------------------------

@pytest.mark.parametrize("topic_id, channel, lcm_type, size, direction", STOCK)
def test_every_stock_frame_is_the_stock_senders(topic_id, channel, lcm_type, size, direction):
    payload = bytes((topic_id * 7 + i) % 256 for i in range(size))
    assert encode_frame(topic_id, payload) == stock_frame(topic_id, payload)
    fields = sample(lcm_type)
    assert encode(channel, fields) == stock_frame(topic_id, struct_pack(lcm_type, fields))
    assert encode(frame.TOPICS[channel], fields) == encode(channel, fields)


def test_frame_limits_are_where_modulo_255_is_the_low_byte():
    assert encode_frame(254, bytes(254)) == stock_frame(254, bytes(254))
    assert encode_frame(0, b"") == bytes([0xFF, 0xFE, 0, 0, 0xFF, 0, 0, 0xFF])
    # 255 % 255 == 0: the stock bytes would announce an empty payload, topic 0
    assert stock_frame(201, bytes(255))[2:4] == b"\x00\x00"
    with pytest.raises(ValueError, match="payload of 255 bytes"):
        encode_frame(201, bytes(255))
    for topic_id in (255, 256, -1, 2**40):
        with pytest.raises(ValueError, match="topic id"):
            encode_frame(topic_id, b"")


def test_unknown_channels_are_refused():
    with pytest.raises(ValueError, match="unknown MBot channel 'MBOT_NOPE'"):
        encode("MBOT_NOPE", {})
    with pytest.raises(ValueError, match="unknown MBot payload type"):
        pack("pose3D_t", {})


def test_decoder_binding_counts_and_resets():
    decoder = _core.MbotFrameDecoderC()
    good = stock_frame(210, struct_pack("pose2D_t", sample("pose2D_t")))
    bad_cs2 = good[:-1] + bytes([good[-1] ^ 1])
    unknown = stock_frame(209, bytes(20))
    short = stock_frame(210, bytes(19))
    stream = b"\x01\x02" + good + bad_cs2 + unknown + short + good[:9]
    frames = decoder.feed(stream)
    assert frames == [(210, good[7:-1]), (209, bytes(20)), (210, bytes(19))]
    assert decoder.counters == {"frames_ok": 3, "bytes_skipped": 2 + len(good) - 1, "dropped_bad_header": 0,
                                "dropped_oversized": 0, "dropped_bad_checksum": 1, "dropped_unknown_topic": 0,
                                "dropped_wrong_size": 0}
    assert decoder.pending_bytes == 9
    assert decoder.frames_ok == 3 and decoder.dropped_bad_checksum == 1
    assert decoder.feed(good[9:]) == [(210, good[7:-1])]
    decoder.reset()
    assert decoder.pending_bytes == 0 and set(decoder.counters.values()) == {0}
    # known_only drops and counts what the dispatcher would
    assert decoder.feed(unknown + short + good, known_only=True) == [(210, good[7:-1])]
    assert (decoder.dropped_unknown_topic, decoder.dropped_wrong_size, decoder.frames_ok) == (1, 1, 3)


def test_decoder_oversized_and_its_limits():
    decoder = _core.MbotFrameDecoderC(20)
    assert decoder.max_payload_bytes == 20
    big = stock_frame(220, bytes(range(76)))
    fits = stock_frame(214, bytes(20))
    assert decoder.feed(big + fits) == [(214, bytes(20))]
    assert decoder.dropped_oversized == 1
    assert _core.MbotFrameDecoderC(0).feed(stock_frame(1, b"")) == [(1, b"")]
    for bad in (-1, 65536):
        with pytest.raises(ValueError, match="max_payload_bytes"):
            _core.MbotFrameDecoderC(bad)


def test_a_real_frame_inside_a_false_start_is_found():
    real = stock_frame(223, struct_pack("mbot_analog_t", sample("mbot_analog_t")))
    false_start = bytes([0xFF, 0xFE, 0x05, 0x00, 0xFA, 0x00, 0x00])  # valid header, 5 bytes
    decoder = FrameDecoder()
    assert decoder.feed(false_start + real) == [("MBOT_ANALOG_IN", sample("mbot_analog_t"))]
    assert decoder.counters["dropped_bad_checksum"] == 1


# --- payloads -------------------------------------------------------------------

@pytest.mark.parametrize("lcm_type", list(LAYOUT))
def test_pack_is_the_little_endian_struct_and_unpack_its_inverse(lcm_type):
    fields = sample(lcm_type, k=3)
    data = pack(lcm_type, fields)
    assert data == struct_pack(lcm_type, fields)
    assert len(data) == SIZES[lcm_type]
    assert unpack(lcm_type, data) == fields
    assert list(unpack(lcm_type, data)) == [name for name, _, _ in LAYOUT[lcm_type]]  # .lcm order
    with pytest.raises(ValueError, match=f"{lcm_type} packs to {SIZES[lcm_type]} bytes, got"):
        unpack(lcm_type, data[:-1])
    with pytest.raises(ValueError):
        unpack(lcm_type, data + b"\x00")


def test_known_bytes_of_a_pose():
    # utime 1, x 1.0 (3F800000), y -2.0 (C0000000), theta 0.5 (3F000000)
    assert pack("pose2D_t", {"utime": 1, "x": 1.0, "y": -2.0, "theta": 0.5}) == bytes.fromhex(
        "0100000000000000" "0000803f" "000000c0" "0000003f")


def test_integer_limits_round_trip():
    fields = {"utime": -2**63, "ticks": [2**63 - 1, -1, 2**32], "delta_ticks": [-2**31, 2**31 - 1, 0],
              "delta_time": 4545}
    assert unpack("mbot_encoders_t", pack("mbot_encoders_t", fields)) == fields
    analog = {"utime": 0, "raw": [-32768, 32767, -1, 0], "volts": [0.0, 1.0, 2.5, 12.0]}
    assert pack("mbot_analog_t", analog)[8:16] == bytes.fromhex("0080ff7fffff0000")


def test_non_finite_floats_pass_through():
    out = unpack("twist2D_t", pack("twist2D_t", {"utime": 0, "vx": math.inf, "vy": -math.inf, "wz": math.nan}))
    assert out["vx"] == math.inf and out["vy"] == -math.inf and math.isnan(out["wz"])


@pytest.mark.parametrize("fields, match", [
    ({"utime": 0, "x": 0.0, "y": 0.0}, r"pose2D_t\.theta: missing"),
    ({"utime": 0, "x": 0.0, "y": 0.0, "theta": 0.0, "z": 1.0}, "pose2D_t has no field 'z'"),
    ({"utime": 0.5, "x": 0.0, "y": 0.0, "theta": 0.0}, r"pose2D_t\.utime: an integer"),
    ({"utime": 2**63, "x": 0.0, "y": 0.0, "theta": 0.0}, r"pose2D_t\.utime: an integer"),
    ({"utime": 0, "x": "1", "y": 0.0, "theta": 0.0}, r"pose2D_t\.x: a number"),
    ({"utime": 0, "x": 1e39, "y": 0.0, "theta": 0.0}, r"pose2D_t\.x: beyond the float32 range"),
])
def test_bad_fields_are_refused_by_name(fields, match):
    with pytest.raises(ValueError, match=match):
        pack("pose2D_t", fields)


@pytest.mark.parametrize("raw, match", [([0, 0, 0], "a sequence of 4"), ([0, 0, 0, 40000], r"raw: an integer"),
                                        ("abcd", "a sequence of 4"), (7, "a sequence of 4")])
def test_bad_arrays_are_refused_by_name(raw, match):
    with pytest.raises(ValueError, match=match):
        pack("mbot_analog_t", {"utime": 0, "raw": raw, "volts": [0.0] * 4})


# --- the Python decoder ------------------------------------------------------------

def test_decoder_yields_channels_and_fields_and_counts_dispatch_drops():
    decoder = FrameDecoder()
    enc = encode("MBOT_ENCODERS", sample("mbot_encoders_t"))
    out = decoder.feed(encode_frame(99, b"abc") + encode_frame(221, bytes(47)) + enc)
    assert out == [("MBOT_ENCODERS", sample("mbot_encoders_t"))]
    counters = decoder.counters
    assert (counters["frames_ok"], counters["dropped_unknown_topic"], counters["dropped_wrong_size"]) == (3, 1, 1)
    assert set(counters) == set(frame.COUNTERS)
    decoder.reset()
    assert set(decoder.counters.values()) == {0}


def test_one_byte_at_a_time_is_the_whole_stream():
    stream = b"".join(b"\x00\xfe" + encode(t.channel, sample(t.payload, k)) for k, t in enumerate(frame.TOPICS.values()))
    whole = FrameDecoder().feed(stream)
    assert [channel for channel, _ in whole] == list(frame.TOPICS)
    bytewise = FrameDecoder()
    assert [m for i in range(len(stream)) for m in bytewise.feed(stream[i:i + 1])] == whole
    assert bytewise.counters["bytes_skipped"] == 2 * len(frame.TOPICS)


# --- properties (hypothesis) -----------------------------------------------------

def _field_values(code: str):
    if code == "f":
        return st.floats(width=32, allow_nan=False)
    bits = {"q": 64, "i": 32, "h": 16}[code]
    return st.integers(-2**(bits - 1), 2**(bits - 1) - 1)


@st.composite
def messages(draw):
    t = draw(st.sampled_from(list(frame.TOPICS.values())))
    fields = {name: draw(st.lists(_field_values(code), min_size=count, max_size=count)) if count
              else draw(_field_values(code)) for name, code, count in LAYOUT[t.payload]}
    return t.channel, fields


# Garbage that holds no FF can never start a frame, and a lone FF or an FF FE
# right before a frame fails its own checks: with either, the valid frames
# are exactly what must come out.
garbage = st.one_of(st.binary(max_size=40).map(lambda b: b.replace(b"\xff", b"\x00")),
                    st.just(b"\xff"), st.just(b"\xff\xfe"))
# False starts with a valid header (topic 0) announcing 5 or 6 bytes: the
# candidate's payload and cs2 are then the next frame's first bytes, FF FE
# len_lo 00 cs1 (summing to 252 mod 256 whatever len is) and its topic_lo
# (for 5) or topic_hi (for 6).  Its cs2 check expects 255 - 252 = 3, or
# 255 - (252 + topic_lo) % 256: a stock topic (201..234) fails both, so the
# real frame must be found right after the false FF.
false_starts = st.sampled_from([bytes([0xFF, 0xFE, 5, 0, 0xFA, 0, 0]), bytes([0xFF, 0xFE, 6, 0, 0xF9, 0, 0])])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.one_of(garbage, false_starts), messages()), max_size=12), garbage, st.integers(1, 50))
def test_garbage_between_valid_frames_leaves_exactly_the_frames(pairs, tail, chunk):
    stream = b"".join(g + encode(channel, fields) for g, (channel, fields) in pairs) + tail
    decoder = FrameDecoder()
    out = [m for i in range(0, len(stream), chunk) for m in decoder.feed(stream[i:i + chunk])]
    assert out == [message for _, message in pairs]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(garbage, st.integers(0, 254), st.binary(max_size=254)), max_size=8),
       st.integers(1, 300))
def test_raw_frames_of_any_topic_and_payload_come_back(parts, chunk):
    stream = b"".join(g + encode_frame(topic_id, payload) for g, topic_id, payload in parts)
    decoder = _core.MbotFrameDecoderC()
    out = [f for i in range(0, len(stream), chunk) for f in decoder.feed(stream[i:i + chunk])]
    assert out == [(topic_id, payload) for _, topic_id, payload in parts]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600), st.integers(1, 64), st.integers(0, 254))
def test_any_bytes_never_raise_and_every_byte_is_accounted_for(data, chunk, max_payload):
    whole = _core.MbotFrameDecoderC(max_payload)
    frames = whole.feed(data)
    pieces = _core.MbotFrameDecoderC(max_payload)
    assert [f for i in range(0, len(data), chunk) for f in pieces.feed(data[i:i + chunk])] == frames
    assert pieces.counters == whole.counters
    c = whole.counters
    assert (sum(frame.OVERHEAD_BYTES + len(p) for _, p in frames) + c["bytes_skipped"] + c["dropped_bad_header"]
            + c["dropped_oversized"] + c["dropped_bad_checksum"] + whole.pending_bytes) == len(data)
    FrameDecoder(max_payload).feed(data)  # the Python face never raises either
