"""A real MBot's LCM log (``lcm-logger``) as a Foxglove MCAP file, on botlab's channels.

    write_mcap(events, "run.mcap", profile=load_profile("mbot-105"))

``events``: the log's ``lcm.Event``s in file order (``botlab.report.lcmlog.read_lcmlog``
reads and checks them); ``botlab report --from-lcmlog FILE --mcap OUT`` calls this.
One row per MBOT_ODOMETRY message (the board publishes it every main-loop
pass; a log without it: per MBOT_ENCODERS, then per MBOT_IMU), at the event's
time since the log's first event.  Each row holds the latest value of every
other MBot channel the log has (null in the plots before its first message),
read as a host reads them (botlab.mbot.wheels: each wheel's own sense to the
robot's, rad/s to rim m/s with the profile's nominal radius):

    MBOT_ODOMETRY       odometry pose (/tf, /pose/odometry)
    MBOT_MOTOR_VEL      measured wheel speeds        MBOT_MOTOR_VEL_CMD   commanded wheel speeds
    MBOT_MOTOR_PWM      duties                       MBOT_VEL / _VEL_CMD  measured / commanded v, w
    MBOT_IMU            gyro z, the board's yaw

A real robot has no truth: world -> odom is the identity.  Events that do not
decode are skipped (the report says which); a log with no MBot message is
refused, nothing written.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Iterable

from botlab.view.recorder import ViewSession

TRIGGERS = ("MBOT_ODOMETRY", "MBOT_ENCODERS", "MBOT_IMU")


def _columns(channel: str, message: Any, polarity: tuple[int, int], radius_m: float) -> dict[str, float]:
    from botlab.mbot.wheels import from_link

    if channel == "MBOT_ODOMETRY":
        return {"odo_x_m": message.x, "odo_y_m": message.y, "odo_heading_rad": message.theta}
    if channel in ("MBOT_MOTOR_VEL", "MBOT_MOTOR_VEL_CMD"):
        left, right = from_link(message.velocity, polarity)
        prefix = "measured" if channel == "MBOT_MOTOR_VEL" else "setpoint"
        return {f"{prefix}_left_m_s": left * radius_m, f"{prefix}_right_m_s": right * radius_m}
    if channel == "MBOT_MOTOR_PWM":
        left, right = from_link(message.pwm, polarity)
        return {"duty_left": left, "duty_right": right}
    if channel == "MBOT_VEL":
        return {"measured_v_m_s": message.vx, "measured_w_rad_s": message.wz}
    if channel == "MBOT_VEL_CMD":
        return {"v_target_m_s": message.vx, "w_target_rad_s": message.wz}
    if channel == "MBOT_IMU":
        return {"gyro_z_rad_s": message.gyro[2], "imu_yaw_rad": message.angles_rpy[2]}
    return {}


def write_mcap(events: Iterable[Any], path: str | os.PathLike[str], profile=None) -> Path:
    """Writes the MCAP file at path (atomically); returns it."""
    from botlab.mbot import lcmtypes
    from botlab.mbot.wheels import motor_polarity
    from botlab.robot.profile import load_profile

    profile = profile if profile is not None else load_profile("mbot-105")
    polarity, radius_m = motor_polarity(profile), float(profile.geometry.wheel_radius_m)
    decoded = []
    for event in events:
        if event.channel not in lcmtypes.CHANNELS:
            continue
        try:
            decoded.append((event.timestamp, event.channel, lcmtypes.decode(event.channel, event.data)))
        except ValueError:
            continue
    if not decoded:
        raise ValueError("the log has no MBot message to convert")
    channels = {channel for _, channel, _ in decoded}
    trigger = next((c for c in TRIGGERS if c in channels), None)
    if trigger is None:
        raise ValueError(f"the log has none of {', '.join(TRIGGERS)}: nothing to put on a timeline")
    start_us = min(t for t, _, _ in decoded)
    names = {name for c in channels for name in _columns(c, _sample(decoded, c), polarity, radius_m)}
    latest = dict.fromkeys(names, math.nan)
    rows: dict[str, list[float]] = {name: [] for name in ("time_s", *sorted(names))}
    for t_us, channel, message in decoded:
        latest.update(_columns(channel, message, polarity, radius_m))
        if channel == trigger:
            rows["time_s"].append((t_us - start_us) * 1e-6)
            for name in names:
                rows[name].append(latest[name])
    session = ViewSession(mcap_path=path, rate=None, announce=lambda _text: None,
                          metadata={"source": "lcm-logger", "robot": profile.name, "start_utime": str(start_us)})
    try:
        session.record_run(f"{profile.name} from an LCM log: {', '.join(sorted(channels))}", rows, profile=profile)
    except BaseException:
        session.close(keep=False)
        raise
    written = session.close()
    if written is None:
        raise ValueError("the log has no row to convert")
    return written


def _sample(decoded, channel: str):
    return next(message for _, c, message in decoded if c == channel)


__all__ = ["TRIGGERS", "write_mcap"]
