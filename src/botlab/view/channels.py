"""What a botlab run puts on which Foxglove topic, in Foxglove's own schemas.

One table, ``TOPICS``, says it; the MCAP file and the live server carry the same
channels (docs/foxglove.md, "Topics", lists them).  Frames are REP 105's, the
world for the map: ``odom -> base_link`` is the odometry pose and ``world -> odom``
the odometry's error, so the robot is drawn where it truly is (the identity for a
robot without truth).  The plottable numbers are one protobuf message a tick in
botlab's schema (``botlab.Telemetry``; ``telemetry_descriptor_set()``), NaN where
a run has not the column; log times are the session's timeline, in nanoseconds."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np
from foxglove import Channel, Context, Schema
from foxglove import channels as fch
from foxglove.messages import (ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive,
                               FrameTransforms, KeyValuePair, LinePrimitive, LinePrimitiveLineType, Log, LogLevel,
                               Point3, Pose, PoseInFrame, Quaternion, SceneEntity, SceneEntityDeletion,
                               SceneEntityDeletionType, SceneUpdate, TextPrimitive, Timestamp, Vector3)

WORLD, ODOM, BASE_LINK = "world", "odom", "base_link"
#: A trail segment is published once its points span this much robot time.
TRAIL_PERIOD_S = 0.25
#: Heights drawn in the 3D panel (the simulator is planar: z is for looks only).
WALL_HEIGHT_M = 0.25
BODY_HEIGHT_M = 0.10
PATH_Z_M = 0.005

# The plottable numbers of a control tick: one message on TELEMETRY_TOPIC whose parts
# are (field of botlab.Telemetry, its message, description, ((field, log column, unit,
# description), ...)).
PlotField = tuple[str, str, str, str]
TELEMETRY_TOPIC = "/telemetry"
TELEMETRY_SCHEMA = "botlab.Telemetry"
TELEMETRY_PARTS: tuple[tuple[str, str, str, tuple[PlotField, ...]], ...] = (
    ("wheels", "Wheels", "wheel rim speeds, positive driving the robot forward", (
        ("commanded_left_m_s", "setpoint_left_m_s", "m/s", "the drive's set-point for the left wheel"),
        ("commanded_right_m_s", "setpoint_right_m_s", "m/s", "the drive's set-point for the right wheel"),
        ("measured_left_m_s", "measured_left_m_s", "m/s", "the left wheel's speed from its encoder"),
        ("measured_right_m_s", "measured_right_m_s", "m/s", "the right wheel's speed from its encoder"),
        ("true_left_m_s", "rim_left_m_s", "m/s", "the left rim's true speed (simulator)"),
        ("true_right_m_s", "rim_right_m_s", "m/s", "the right rim's true speed (simulator)"),
        ("ground_left_m_s", "ground_left_m_s", "m/s", "the left contact's true ground speed, slip included"),
        ("ground_right_m_s", "ground_right_m_s", "m/s", "the right contact's true ground speed, slip included"),
    )),
    ("duty", "Duty", "the duties the motors got, in [-1, 1], positive driving forward", (
        ("left", "duty_left", "1", "the left wheel's duty"),
        ("right", "duty_right", "1", "the right wheel's duty"),
    )),
    ("body_velocity", "BodyVelocity", "the body's velocity: forward v and turn rate w (CCW positive)", (
        ("commanded_v_m_s", "v_target_m_s", "m/s", "the drive's shaped forward set-point"),
        ("commanded_w_rad_s", "w_target_rad_s", "rad/s", "the drive's shaped turn-rate set-point"),
        ("measured_v_m_s", "measured_v_m_s", "m/s", "forward speed from the encoders"),
        ("measured_w_rad_s", "measured_w_rad_s", "rad/s", "turn rate the drive controls on"),
    )),
    ("heading", "Heading", "the gyro and the heading estimates (CCW positive)", (
        ("gyro_z_rad_s", "gyro_z_rad_s", "rad/s", "the z gyro as read (bias and noise included)"),
        ("gyro_bias_rad_s", "gyro_bias_rad_s", "rad/s", "the core's estimate of the gyro's bias (simulator)"),
        ("imu_trusted", "imu_trusted", "1", "1 while the core trusts the IMU (simulator)"),
        ("odometry_heading_rad", "odo_heading_rad", "rad", "the odometry's heading, wrapped to (-pi, pi]"),
        ("odometry_heading_unwrapped_rad", "odo_heading_unwrapped_rad", "rad", "the odometry's heading, unwrapped"),
        ("imu_yaw_rad", "imu_yaw_rad", "rad", "the board's integral of its gyro (botlab serve)"),
        ("true_heading_rad", "heading_rad", "rad", "the true heading, wrapped (simulator)"),
        ("true_heading_unwrapped_rad", "heading_unwrapped_rad", "rad", "the true heading, unwrapped (simulator)"),
        ("odometry_heading_error_rad", "odometry_heading_error_rad", "rad",
         "odometry minus true heading, wrapped (simulator)"),
    )),
)
#: The telemetry message also carries the row's own time on the robot's clock.
ROBOT_TIME_FIELD = "robot_time_s"


@dataclass(frozen=True)
class Topic:
    name: str
    schema: str       # the schema's name as the MCAP file and the server give it
    encoding: str     # protobuf (every topic: Foxglove's schemas, and botlab's for the plots)
    per: str          # when a message goes out
    description: str


TOPICS: tuple[Topic, ...] = (
    Topic("/tf", "foxglove.FrameTransforms", "protobuf", "control tick", "world -> odom -> base_link"),
    Topic("/pose/true", "foxglove.PoseInFrame", "protobuf", "control tick with truth",
          "the true pose (simulator), frame world"),
    Topic("/pose/odometry", "foxglove.PoseInFrame", "protobuf", "control tick",
          "the robot's odometry pose, frame world"),
    Topic(TELEMETRY_TOPIC, TELEMETRY_SCHEMA, "protobuf", "control tick",
          "robot_time_s and the plottable numbers: " + "; ".join(f"{part}: {text}" for part, _, text, _ in
                                                                TELEMETRY_PARTS)),
    Topic("/scene/maze", "foxglove.SceneUpdate", "protobuf", "maze", "walls, planned path, start and goal"),
    Topic("/scene/robot", "foxglove.SceneUpdate", "protobuf", "robot", "the robot's body, locked to base_link"),
    Topic("/scene/trails", "foxglove.SceneUpdate", "protobuf", f"{TRAIL_PERIOD_S:g} s of robot time",
          "the true (orange) and odometry (blue) trails of the current robot"),
    Topic("/log", "foxglove.Log", "protobuf", "phase or warning", "experiment phases, warnings, errors"),
)
TOPIC_NAMES: tuple[str, ...] = tuple(t.name for t in TOPICS)

LOG_LEVELS: dict[str, LogLevel] = {"debug": LogLevel.Debug, "info": LogLevel.Info, "warning": LogLevel.Warning,
                                   "error": LogLevel.Error, "fatal": LogLevel.Fatal}

# The per-tick topics take bytes this module encodes (PackedRows) in the SDK's own
# schema; the rare ones (scenes, logs) the SDK's typed channels and message objects.
_RAW_SCHEMAS = {"foxglove.FrameTransforms": FrameTransforms, "foxglove.PoseInFrame": PoseInFrame}
_RAW_TOPICS = ("/scene/trails",)  # per-tick points: encoded here too
_TYPED = {"foxglove.SceneUpdate": fch.SceneUpdateChannel, "foxglove.Log": fch.LogChannel}


def telemetry_descriptor_set() -> bytes:
    """The telemetry's schema: a FileDescriptorSet (google/protobuf/descriptor.proto)
    of botlab/telemetry.proto, package botlab: Telemetry {double robot_time_s = 1;
    Wheels wheels = 2; Duty duty = 3; BodyVelocity body_velocity = 4; Heading
    heading = 5;}, each part's fields doubles numbered 1, 2, ... in TELEMETRY_PARTS's order."""
    def key(number: int, wire: int) -> bytes:
        return _varint(number << 3 | wire)

    def text(number: int, value: str) -> bytes:
        data = value.encode()
        return key(number, 2) + _varint(len(data)) + data

    def sub(number: int, data: bytes) -> bytes:
        return key(number, 2) + _varint(len(data)) + data

    def integer(number: int, value: int) -> bytes:
        return key(number, 0) + _varint(value)

    optional, double, message = 1, 1, 11  # FieldDescriptorProto's LABEL_OPTIONAL, TYPE_DOUBLE, TYPE_MESSAGE

    def field(name: str, number: int, kind: int, type_name: str = "") -> bytes:
        return sub(2, text(1, name) + integer(3, number) + integer(4, optional) + integer(5, kind)
                   + (text(6, type_name) if type_name else b""))

    messages = b""
    top = text(1, TELEMETRY_SCHEMA.split(".", 1)[1]) + field(ROBOT_TIME_FIELD, 1, double)
    for k, (part, message_name, _text, fields) in enumerate(TELEMETRY_PARTS):
        body = text(1, message_name) + b"".join(field(name, j + 1, double) for j, (name, *_rest) in
                                                enumerate(fields))
        messages += sub(4, body)
        top += field(part, k + 2, message, f".botlab.{message_name}")
    file = text(1, "botlab/telemetry.proto") + text(2, "botlab") + messages + sub(4, top) + text(12, "proto3")
    return sub(1, file)


def _varint(value: int) -> bytes:
    out = bytearray()
    while value > 0x7F:
        out.append(value & 0x7F | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


class ChannelSet:
    """Every channel of ``TOPICS`` in one Foxglove context (one per sink kind:
    the MCAP file's and the live server's)."""

    def __init__(self, context: Context) -> None:
        self.context = context
        self.by_topic: dict[str, object] = {}
        for topic in TOPICS:
            if topic.name == TELEMETRY_TOPIC:
                schema = Schema(name=topic.schema, encoding="protobuf", data=telemetry_descriptor_set())
                self.by_topic[topic.name] = Channel(topic.name, schema=schema, message_encoding="protobuf",
                                                    context=context)
            elif topic.schema in _RAW_SCHEMAS or topic.name in _RAW_TOPICS:
                schema = (_RAW_SCHEMAS.get(topic.schema) or SceneUpdate).get_schema()
                self.by_topic[topic.name] = Channel(topic.name, schema=schema, message_encoding="protobuf",
                                                    context=context)
            else:
                self.by_topic[topic.name] = _TYPED[topic.schema](topic.name, context=context)

    def __getitem__(self, topic: str):
        return self.by_topic[topic]

    def close(self) -> None:
        for channel in self.by_topic.values():
            channel.close()


# --- message builders --------------------------------------------------------
def timestamp(t_ns: int) -> Timestamp:
    return Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def yaw_quaternion(heading_rad: float) -> Quaternion:
    half = 0.5 * heading_rad
    return Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


def world_to_odom(true_pose: Sequence, odometry_pose: Sequence) -> tuple:
    """The transform T with T * odometry = true (planar poses x, y, heading;
    numbers or arrays of them): rotation true heading - odometry heading,
    then the translation that maps the odometry position onto the true one."""
    xt, yt, ht = true_pose
    xo, yo, ho = odometry_pose
    rotation = np.subtract(ht, ho)
    c, s = np.cos(rotation), np.sin(rotation)
    return xt - (c * xo - s * yo), yt - (s * xo + c * yo), rotation


# --- the per-tick messages, encoded for a whole batch of rows at once -----------------
# A run logs several messages per control tick: building each as an SDK object and
# having it encode itself costs more than the simulator's tick.  These are the same
# protobuf messages, in the SDK's own schemas (FrameTransforms.get_schema(), ...),
# written with numpy for every row of a batch: wire type 1 (8-byte double) and 0
# (varint) fields and length-delimited sub-messages.  Fields that are always zero
# here (z, the quaternion's x and y) are left out, as protobuf allows; the tests
# decode them with the SDK's schema against the SDK's own encoding.

class PackedRows:
    """n byte strings built column by column: constant bytes, single bytes,
    little-endian doubles and varints; ``finish()`` gives them all."""

    def __init__(self, n: int) -> None:
        self.n = n
        self._parts: list[tuple[np.ndarray, np.ndarray | None]] = []  # (n x width bytes, used width per row)

    def const(self, data: bytes) -> "PackedRows":
        self._parts.append((np.broadcast_to(np.frombuffer(data, np.uint8), (self.n, len(data))), None))
        return self

    def byte(self, values: np.ndarray) -> "PackedRows":
        self._parts.append((np.asarray(values, np.uint8).reshape(self.n, 1), None))
        return self

    def double(self, values: np.ndarray) -> "PackedRows":
        self._parts.append((np.ascontiguousarray(values, "<f8").view(np.uint8).reshape(self.n, 8), None))
        return self

    def bytes_of(self, other: "PackedRows") -> "PackedRows":
        self._parts.extend(other._parts)
        return self

    def varint(self, values: np.ndarray) -> "PackedRows":
        self._parts.append(varint_bytes(values))
        return self

    def lengths(self) -> np.ndarray:
        return sum((np.full(self.n, m.shape[1]) if used is None else used for m, used in self._parts),
                   np.zeros(self.n, np.int64))

    def finish(self) -> list[bytes]:
        matrix = np.concatenate([m for m, _ in self._parts], axis=1)
        mask = np.concatenate([np.ones(m.shape, bool) if used is None else np.arange(m.shape[1]) < used[:, None]
                               for m, used in self._parts], axis=1)
        blob = matrix[mask].tobytes()
        ends = np.cumsum(mask.sum(axis=1)).tolist()
        return [blob[a:b] for a, b in zip([0, *ends[:-1]], ends)]


def varint_bytes(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Non-negative integers as protobuf varints: (n x width bytes, bytes used per row),
    width the longest one's (at most 10)."""
    v = np.asarray(values, np.uint64).copy()
    width = max(1, -(-int(v.max()).bit_length() // 7)) if len(v) else 1
    groups = np.empty((len(v), width), np.uint8)
    used = np.ones(len(v), np.int64)
    for k in range(width):
        rest = v >> np.uint64(7)
        more = rest > 0
        groups[:, k] = (v & np.uint64(0x7F)).astype(np.uint8) | (more.astype(np.uint8) << 7)
        used += more
        v = rest
    return groups, used


def _sub(tag: int, inner: PackedRows) -> PackedRows:
    """A length-delimited field of each row (every length here is under 128: one byte)."""
    length = inner.lengths()
    if len(length) and int(length.max()) > 127:
        raise ValueError("a sub-message of 128 bytes or more needs a longer length prefix")
    return PackedRows(inner.n).const(bytes([tag])).byte(length).bytes_of(inner)


def timestamp_rows(t_ns: np.ndarray) -> PackedRows:
    """google.protobuf.Timestamp of each row (built once a batch, shared by its messages)."""
    t = np.asarray(t_ns, np.int64)
    return PackedRows(len(t)).const(b"\x08").varint(t // 1_000_000_000).const(b"\x10").varint(t % 1_000_000_000)


def _timestamps(t_ns) -> PackedRows:
    return t_ns if isinstance(t_ns, PackedRows) else timestamp_rows(t_ns)


def _planar(n: int, x: np.ndarray, y: np.ndarray, heading_rad: np.ndarray) -> tuple[PackedRows, PackedRows]:
    """Vector3 (x, y) and Quaternion (z, w) of a yaw."""
    half = 0.5 * np.asarray(heading_rad, float)
    vector = PackedRows(n).const(b"\x09").double(x).const(b"\x11").double(y)
    quaternion = PackedRows(n).const(b"\x19").double(np.sin(half)).const(b"\x21").double(np.cos(half))
    return vector, quaternion


def _string(tag: int, text: str) -> bytes:
    data = text.encode()
    return bytes([tag, len(data)]) + data


def pose_in_frame_rows(t_ns, x: np.ndarray, y: np.ndarray, heading_rad: np.ndarray,
                       frame_id: str = WORLD) -> list[bytes]:
    """foxglove.PoseInFrame, one per row, stamped t_ns (ns, or their timestamp_rows)."""
    n = len(x)
    vector, quaternion = _planar(n, x, y, heading_rad)
    pose = PackedRows(n).bytes_of(_sub(0x0A, vector)).bytes_of(_sub(0x12, quaternion))
    return (PackedRows(n).bytes_of(_sub(0x0A, _timestamps(t_ns))).const(_string(0x12, frame_id))
            .bytes_of(_sub(0x1A, pose)).finish())


def frame_transforms_rows(t_ns, world_odom: Sequence[np.ndarray], odometry: Sequence[np.ndarray]
                          ) -> list[bytes]:
    """foxglove.FrameTransforms, one per row: world -> odom, odom -> base_link
    (each an x, y, heading triple of arrays), stamped t_ns (ns, or their timestamp_rows)."""
    n = len(odometry[0])
    stamps = _timestamps(t_ns)
    message = PackedRows(n)
    for (parent, child), (x, y, heading) in (((WORLD, ODOM), world_odom), ((ODOM, BASE_LINK), odometry)):
        vector, quaternion = _planar(n, x, y, heading)
        transform = (PackedRows(n).bytes_of(_sub(0x0A, stamps)).const(_string(0x12, parent))
                     .const(_string(0x1A, child)).bytes_of(_sub(0x22, vector)).bytes_of(_sub(0x2A, quaternion)))
        message.bytes_of(_sub(0x0A, transform))
    return message.finish()


_NAN = np.array([math.nan], "<f8").tobytes()


def telemetry_rows(columns: Mapping[str, np.ndarray], robot_time_s: np.ndarray) -> list[bytes]:
    """botlab.Telemetry, one per row: robot_time_s, then every part's fields from
    their columns; a column the run has not (no truth on a link) is NaN: no line
    in the plot rather than a zero (proto3 reads an absent double as 0)."""
    n = len(robot_time_s)
    rows = PackedRows(n).const(b"\x09").double(robot_time_s)
    for k, (_part, _name, _text, fields) in enumerate(TELEMETRY_PARTS):
        part = PackedRows(n)
        for j, (_, column, *_rest) in enumerate(fields):
            key = bytes([(j + 1) << 3 | 1])
            if column in columns:
                part.const(key).double(columns[column])
            else:
                part.const(key + _NAN)
        rows.bytes_of(_sub((k + 2) << 3 | 2, part))
    return rows.finish()


def log_message(stamp: Timestamp, level: str, text: str, name: str = "botlab") -> Log:
    if level not in LOG_LEVELS:
        raise ValueError(f"unknown log level {level!r}; valid: {', '.join(LOG_LEVELS)}")
    return Log(timestamp=stamp, level=LOG_LEVELS[level], message=text, name=name)


def _color(r: float, g: float, b: float, a: float = 1.0) -> Color:
    return Color(r=r, g=g, b=b, a=a)


WALL_COLOR = _color(0.55, 0.57, 0.60)
PATH_COLOR = _color(0.20, 0.75, 0.30)
GOAL_COLOR = _color(0.95, 0.80, 0.10, 0.8)
BODY_COLOR = _color(0.25, 0.45, 0.90, 0.85)
WHEEL_COLOR = _color(0.10, 0.10, 0.10)
#: The trails' colours (r, g, b, a); the layout draws the poses in the same.
TRUE_TRAIL_RGBA = (1.0, 0.55, 0.10, 1.0)
ODOMETRY_TRAIL_RGBA = (0.20, 0.55, 1.0, 1.0)


def _at(x: float, y: float, z: float = 0.0, heading_rad: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=yaw_quaternion(heading_rad))


def scene_maze(stamp: Timestamp, *, walls: Iterable[Sequence[float]] = (), path: Iterable[Sequence[float]] = (),
               goal: Sequence[float] | None = None, name: str = "") -> SceneUpdate:
    """The maze as three entities: ``walls`` (one cube per rectangle x0, y0,
    x1, y1), ``path`` (the planned polyline) and ``goal`` (a disc)."""
    cubes = [CubePrimitive(pose=_at(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * WALL_HEIGHT_M),
                           size=Vector3(x=abs(x1 - x0), y=abs(y1 - y0), z=WALL_HEIGHT_M), color=WALL_COLOR)
             for x0, y0, x1, y1 in walls]
    points = [Point3(x=float(p[0]), y=float(p[1]), z=PATH_Z_M) for p in path]
    label = [KeyValuePair(key="maze", value=name)] if name else None
    entities = [SceneEntity(timestamp=stamp, frame_id=WORLD, id="walls", cubes=cubes, metadata=label)]
    if points:
        entities.append(SceneEntity(timestamp=stamp, frame_id=WORLD, id="path", lines=[LinePrimitive(
            type=LinePrimitiveLineType.LineStrip, pose=_at(0.0, 0.0), thickness=0.02, points=points,
            color=PATH_COLOR)]))
    if goal is not None:
        gx, gy = float(goal[0]), float(goal[1])
        entities.append(SceneEntity(timestamp=stamp, frame_id=WORLD, id="goal", cylinders=[CylinderPrimitive(
            pose=_at(gx, gy, PATH_Z_M), size=Vector3(x=0.2, y=0.2, z=0.01), bottom_scale=1.0, top_scale=1.0,
            color=GOAL_COLOR)], texts=[TextPrimitive(pose=_at(gx, gy, 0.15), billboard=True, font_size=14.0,
                                                     scale_invariant=True, color=GOAL_COLOR, text="G")]))
    # a new maze replaces the last one's entities
    return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=stamp, type=SceneEntityDeletionType.All)],
                       entities=entities)


def scene_robot(stamp: Timestamp, *, body_radius_m: float, wheel_base_m: float, wheel_radius_m: float,
                label: str) -> SceneUpdate:
    """The robot's body in base_link (frame-locked: it moves with the
    transforms): a disc of its body radius, its two wheels, an arrow forward."""
    wheels = [CylinderPrimitive(pose=Pose(position=Vector3(x=0.0, y=side * 0.5 * wheel_base_m, z=wheel_radius_m),
                                          orientation=Quaternion(x=math.sqrt(0.5), y=0.0, z=0.0, w=math.sqrt(0.5))),
                                size=Vector3(x=2 * wheel_radius_m, y=2 * wheel_radius_m, z=0.02),
                                bottom_scale=1.0, top_scale=1.0, color=WHEEL_COLOR) for side in (1.0, -1.0)]
    body = CylinderPrimitive(pose=_at(0.0, 0.0, 0.5 * BODY_HEIGHT_M + 0.01),
                             size=Vector3(x=2 * body_radius_m, y=2 * body_radius_m, z=BODY_HEIGHT_M),
                             bottom_scale=1.0, top_scale=1.0, color=BODY_COLOR)
    arrow = ArrowPrimitive(pose=_at(0.0, 0.0, BODY_HEIGHT_M + 0.02), shaft_length=body_radius_m,
                           shaft_diameter=0.015, head_length=0.04, head_diameter=0.04, color=_color(1, 1, 1))
    text = TextPrimitive(pose=_at(0.0, 0.0, BODY_HEIGHT_M + 0.1), billboard=True, font_size=12.0,
                         scale_invariant=True, color=_color(1, 1, 1), text=label)
    return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=stamp, type=SceneEntityDeletionType.All)],
                       entities=[SceneEntity(timestamp=stamp, frame_id=BASE_LINK, id="robot", frame_locked=True,
                                             cylinders=[body, *wheels], arrows=[arrow], texts=[text])])


# The trails are per-tick data too (a point a tick): encoded here, in the SDK's
# SceneUpdate schema, from points packed for a whole batch (trail_points).
_TRAIL_Z = np.array([PATH_Z_M * 2], "<f8").tobytes()
_IDENTITY_POSE = b"\x12\x0d\x0a\x00\x12\x09\x21" + np.array([1.0], "<f8").tobytes()  # LinePrimitive.pose
_TRAIL_THICKNESS = b"\x19" + np.array([0.01], "<f8").tobytes()


def _color_bytes(color: tuple[float, float, float, float]) -> bytes:
    body = b"".join(bytes([tag]) + np.array([value], "<f8").tobytes()
                    for tag, value in zip((0x09, 0x11, 0x19, 0x21), color))
    return b"\x32" + bytes([len(body)]) + body  # LinePrimitive.color


_TRAIL_COLORS = {"true": _color_bytes(TRUE_TRAIL_RGBA), "odometry": _color_bytes(ODOMETRY_TRAIL_RGBA)}


def _length_delimited(tag: int, body: bytes) -> bytes:
    return bytes([tag]) + _varint(len(body)) + body


def _stamp_bytes(t_ns: int) -> bytes:
    return _length_delimited(0x0A, b"\x08" + _varint(t_ns // 1_000_000_000) + b"\x10" + _varint(t_ns % 1_000_000_000))


def trail_points(x: np.ndarray, y: np.ndarray) -> list[bytes]:
    """Each row's point as a LinePrimitive.points entry (foxglove.Point3, z just above the floor)."""
    return (PackedRows(len(x)).const(b"\x2a\x1b\x09").double(x).const(b"\x11").double(y)
            .const(b"\x19" + _TRAIL_Z).finish())


def trail_clear(t_ns: int) -> bytes:
    """Removes the trails of the robot before (each robot of a command draws its own):
    a SceneUpdate deleting every entity of the topic."""
    return _length_delimited(0x0A, _stamp_bytes(t_ns) + b"\x10\x01")


def trail_segments(t_ns: int, segment: int, run: int, trails: Mapping[str, Sequence[bytes]]) -> bytes:
    """One segment of each trail (``true``, ``odometry``): a foxglove.SceneUpdate of
    line strips through the points (trail_points), which start with the previous
    segment's last one (no gaps); kept for the rest of the run (no lifetime)."""
    stamp = _stamp_bytes(t_ns)
    update = b""
    for kind, points in trails.items():
        if len(points) < 2:
            continue
        line = _IDENTITY_POSE + _TRAIL_THICKNESS + b"".join(points) + _TRAIL_COLORS[kind]
        entity = (stamp + _length_delimited(0x12, WORLD.encode()) + _length_delimited(0x1A, f"{kind}/{run}/{segment}"
                  .encode()) + _length_delimited(0x5A, line))
        update += _length_delimited(0x12, entity)
    return update


__all__ = ["BASE_LINK", "ChannelSet", "LOG_LEVELS", "ODOM", "PackedRows", "ROBOT_TIME_FIELD",
           "TELEMETRY_PARTS", "TELEMETRY_SCHEMA", "TELEMETRY_TOPIC", "TOPICS", "TOPIC_NAMES", "TRAIL_PERIOD_S", "Topic",
           "WORLD", "frame_transforms_rows", "log_message", "pose_in_frame_rows", "scene_maze", "scene_robot",
           "telemetry_descriptor_set", "telemetry_rows", "timestamp", "timestamp_rows", "trail_clear", "trail_points",
           "trail_segments", "varint_bytes", "world_to_odom", "yaw_quaternion"]
