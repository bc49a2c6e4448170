"""A real MBot's LCM log (``lcm-logger``) as a Foxglove MCAP file, on botlab's channels.

    write_mcap(read_lcmlog("run.lcm"), "run.mcap", profile=load_profile("mbot-105"))
    write_mcap(events, "run.mcap")               # lcm.Event objects, in file order

One row per MBOT_ODOMETRY message (else per MBOT_ENCODERS, then per MBOT_IMU), each
holding the latest value of every other MBot channel, read as a host reads them
(botlab.mbot.wheels); times are ``read_lcmlog``'s, so they never decrease.  Rows are
written ROWS_PER_SLICE at a time.  A real robot has no truth (world -> odom is the
identity); a log with no MBot message is refused.  docs/foxglove.md."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from botlab.view.recorder import ViewSession

TRIGGERS = ("MBOT_ODOMETRY", "MBOT_ENCODERS", "MBOT_IMU")
ROWS_PER_SLICE = 20_000


def _columns(channel: str, c: dict[str, np.ndarray], polarity: tuple[int, int],
             radius_m: float) -> dict[str, np.ndarray]:
    """A channel's kept fields (botlab.report.lcmlog.KEPT_FIELDS) as the row's columns."""
    from botlab.report.lcmlog import wheel_pairs

    if channel == "MBOT_ODOMETRY":
        return {"odo_x_m": c["x"], "odo_y_m": c["y"], "odo_heading_rad": c["theta"]}
    if channel in ("MBOT_MOTOR_VEL", "MBOT_MOTOR_VEL_CMD"):
        left, right = wheel_pairs(c["velocity"], polarity)
        prefix = "measured" if channel == "MBOT_MOTOR_VEL" else "setpoint"
        return {f"{prefix}_left_m_s": left * radius_m, f"{prefix}_right_m_s": right * radius_m}
    if channel == "MBOT_MOTOR_PWM":
        left, right = wheel_pairs(c["pwm"], polarity)
        return {"duty_left": left, "duty_right": right}
    if channel == "MBOT_VEL":
        return {"measured_v_m_s": c["vx"], "measured_w_rad_s": c["wz"]}
    if channel == "MBOT_VEL_CMD":
        return {"v_target_m_s": c["vx"], "w_target_rad_s": c["wz"]}
    if channel == "MBOT_IMU":
        return {"gyro_z_rad_s": c["gyro"][:, 2], "imu_yaw_rad": c["angles_rpy"][:, 2]}
    return {}


def _as_log(source: Any):
    """A read log as it is; lcm.Event objects read into one."""
    from botlab.report.lcmlog import LcmLog, LogBuilder

    if isinstance(source, LcmLog):
        return source
    builder = LogBuilder().feed((None, event.timestamp, event.channel, event.data) for event in source)
    if builder.count == 0:
        raise ValueError("the log has no MBot message to convert")
    return builder.log()


def _latest(index: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """values of the last message at or before each event number in `at` (NaN before the first)."""
    k = np.searchsorted(index, at, side="right") - 1
    out = np.asarray(values, dtype=float)[np.maximum(k, 0)]
    out[k < 0] = np.nan
    return out


def write_mcap(source: Any, path: str | os.PathLike[str], profile=None) -> Path:
    """Writes the MCAP file at path (atomically); returns it."""
    from botlab.mbot.wheels import motor_polarity
    from botlab.robot.profile import load_profile

    profile = profile if profile is not None else load_profile("mbot-105")
    polarity, radius_m = motor_polarity(profile), float(profile.geometry.wheel_radius_m)
    log = _as_log(source)
    if not log.decoded:
        raise ValueError("the log has no MBot message to convert")
    trigger = next((c for c in TRIGGERS if c in log.columns), None)
    if trigger is None:
        raise ValueError(f"the log has none of {', '.join(TRIGGERS)}: nothing to put on a timeline")
    sources = {channel: (c["index"], _columns(channel, c, polarity, radius_m)) for channel, c in log.columns.items()}
    names = sorted(name for _, columns in sources.values() for name in columns)
    at, time_s = log.columns[trigger]["index"], log.columns[trigger]["t_s"]
    session = ViewSession(mcap_path=path, rate=None, announce=lambda _text: None,
                          metadata={"source": "lcm-logger", "robot": profile.name,
                                    "start_utime": str(log.start_utime)})
    try:
        run = session.begin_run(f"{profile.name} from an LCM log: {', '.join(sorted(log.decoded))}",
                                profile=profile, first_time_s=float(time_s[0]))
        for start in range(0, at.size, ROWS_PER_SLICE):
            rows = slice(start, start + ROWS_PER_SLICE)
            columns = {"time_s": np.asarray(time_s[rows], dtype=float)}
            for index, values in sources.values():
                for name, column in values.items():
                    columns[name] = _latest(index, column, at[rows])
            session.record(run, {name: columns[name] for name in ("time_s", *names)})
        session.flush()
    except BaseException:
        session.close(keep=False)
        raise
    written = session.close()
    if written is None:
        raise ValueError("the log has no row to convert")
    return written


__all__ = ["ROWS_PER_SLICE", "TRIGGERS", "write_mcap"]
