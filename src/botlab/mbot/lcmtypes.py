"""The MBot's LCM message types, and the channel each travels on.

The classes are lcm-gen's own Python, generated at build time from the project's
``lcmtypes/*.lcm`` (package ``mbot_lcm_msgs``, the MBot's type names, field order and
types, so the fingerprints and bytes are the MBot's) by the pinned ``lcm`` package.
They install as the top-level package ``mbot_lcm_msgs``, the import name they have on a
real MBot (lcmtypes/CMakeLists.txt says why); botlab code imports them from here.

``decode(channel, data)`` is the one way botlab reads a message off the bus: it names
the channel in every refusal, so a link can drop and count a bad message without
guessing what went wrong.
"""

from __future__ import annotations

import io
import struct
from types import MappingProxyType
from typing import Mapping, Union

from mbot_lcm_msgs import (
    mbot_analog_t,
    mbot_encoders_t,
    mbot_imu_t,
    mbot_motor_pwm_t,
    mbot_motor_vel_t,
    path2D_t,
    pose2D_t,
    timestamp_t,
    twist2D_t,
)

__all__ = [
    "CHANNELS", "FINGERPRINT_BYTES", "Message", "TYPES", "decode", "fingerprint",
    "mbot_analog_t", "mbot_encoders_t", "mbot_imu_t", "mbot_motor_pwm_t", "mbot_motor_vel_t",
    "path2D_t", "pose2D_t", "timestamp_t", "twist2D_t",
]

Message = Union[timestamp_t, twist2D_t, pose2D_t, path2D_t, mbot_motor_pwm_t, mbot_motor_vel_t,
                mbot_encoders_t, mbot_imu_t, mbot_analog_t]

# Every type of package mbot_lcm_msgs that botlab speaks, in the order of the MBot's docs.
TYPES: tuple[type, ...] = (timestamp_t, twist2D_t, pose2D_t, path2D_t, mbot_motor_pwm_t,
                           mbot_motor_vel_t, mbot_encoders_t, mbot_imu_t, mbot_analog_t)

# Channel name -> message class: the 13 channels of the MBot's serial bridge (the same
# names as the board's serial topics) and the path follower's CONTROLLER_PATH.
CHANNELS: Mapping[str, type] = MappingProxyType({
    "MBOT_TIMESYNC": timestamp_t,
    "MBOT_ODOMETRY": pose2D_t,
    "MBOT_ODOMETRY_RESET": pose2D_t,
    "MBOT_VEL_CMD": twist2D_t,
    "MBOT_IMU": mbot_imu_t,
    "MBOT_ENCODERS": mbot_encoders_t,
    "MBOT_ENCODERS_RESET": mbot_encoders_t,
    "MBOT_ANALOG_IN": mbot_analog_t,
    "MBOT_MOTOR_PWM_CMD": mbot_motor_pwm_t,
    "MBOT_MOTOR_VEL_CMD": mbot_motor_vel_t,
    "MBOT_MOTOR_VEL": mbot_motor_vel_t,
    "MBOT_MOTOR_PWM": mbot_motor_pwm_t,
    "MBOT_VEL": twist2D_t,
    "CONTROLLER_PATH": path2D_t,
})

# An LCM message starts with its type's 64-bit fingerprint, big-endian.
FINGERPRINT_BYTES = 8


def fingerprint(message_type: type) -> int:
    """The type's LCM fingerprint (the first 8 bytes of each message, big-endian)."""
    return struct.unpack(">Q", message_type._get_packed_fingerprint())[0]


def _type_named_by(fingerprint_value: int) -> str:
    """' (a pose2D_t)' when the fingerprint is another known type's, else ''."""
    for message_type in TYPES:
        if fingerprint(message_type) == fingerprint_value:
            return f" (a {message_type.__name__})"
    return ""


def _check_counts(channel: str, message: object) -> None:
    """A variable-length array's count field must not be negative: lcm's decoder reads a
    negative count as an empty array, and such a message would not encode back as sent."""
    for field, dimensions in zip(type(message).__slots__, type(message).__dimensions__):
        for dimension in dimensions or ():
            if isinstance(dimension, str) and getattr(message, dimension) < 0:
                raise ValueError(f"{channel}: {type(message).__name__}.{dimension} is "
                                 f"{getattr(message, dimension)}, a negative count of {field}")


def decode(channel: str, data: bytes | bytearray | memoryview) -> Message:
    """The message of `channel`'s type encoded in `data` (what an LCM handler receives).

    Raises ValueError naming the channel when the channel is unknown, when `data` does
    not start with the type's fingerprint, ends inside the message, runs on past its end
    (the MBot's encoders never write trailing bytes), or gives an array a negative count.
    """
    message_type = CHANNELS.get(channel)
    if message_type is None:
        raise ValueError(f"unknown LCM channel {channel!r}; known: {', '.join(CHANNELS)}")
    raw = bytes(data)
    name = message_type.__name__
    if len(raw) < FINGERPRINT_BYTES:
        raise ValueError(f"{channel}: {len(raw)} bytes, shorter than the "
                         f"{FINGERPRINT_BYTES}-byte fingerprint of a {name}")
    (found,) = struct.unpack(">Q", raw[:FINGERPRINT_BYTES])
    if found != fingerprint(message_type):
        raise ValueError(f"{channel}: fingerprint 0x{found:016x}{_type_named_by(found)} is not "
                         f"a {name}'s (0x{fingerprint(message_type):016x})")
    buffer = io.BytesIO(raw)
    try:
        message = message_type.decode(buffer)
    except (ValueError, struct.error) as error:  # lcm-gen's decode: short reads, bad fingerprint
        raise ValueError(f"{channel}: {len(raw)} bytes end inside a {name} ({error})") from error
    if buffer.tell() != len(raw):
        raise ValueError(f"{channel}: {len(raw) - buffer.tell()} bytes after the end of a "
                         f"{name} of {buffer.tell()} bytes")
    _check_counts(channel, message)
    return message
