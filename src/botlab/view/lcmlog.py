"""A real MBot's LCM log (``lcm-logger``) as a Foxglove MCAP file, on botlab's channels.

    write_mcap("run.lcm", "run.mcap", profile=load_profile("mbot-105"))   # streamed
    write_mcap(read_lcmlog("run.lcm"), "run.mcap")   # a log read whole; or lcm.Events in file order

One row per MBOT_ODOMETRY message (else per MBOT_ENCODERS, then per MBOT_IMU), each
holding the latest value of every other MBot channel, read as a host reads them
(botlab.mbot.wheels); times are ``read_lcmlog``'s, so they never decrease.  McapStream
writes the rows as a log's batches go by (botlab.report.lcmlog.iter_batches), at most
ROWS_PER_SLICE at a time.  A real robot has no truth (world -> odom is the identity); a
log with no MBot message is refused.  docs/foxglove.md, docs/report.md ("A long log")."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from botlab.view.recorder import ViewSession

TRIGGERS = ("MBOT_ODOMETRY", "MBOT_ENCODERS", "MBOT_IMU")
ROWS_PER_SLICE = 20_000

# Each channel's row columns (what _columns makes of it)
COLUMNS: dict[str, tuple[str, ...]] = {
    "MBOT_ODOMETRY": ("odo_x_m", "odo_y_m", "odo_heading_rad"),
    "MBOT_MOTOR_VEL": ("measured_left_m_s", "measured_right_m_s"),
    "MBOT_MOTOR_VEL_CMD": ("setpoint_left_m_s", "setpoint_right_m_s"),
    "MBOT_MOTOR_PWM": ("duty_left", "duty_right"),
    "MBOT_VEL": ("measured_v_m_s", "measured_w_rad_s"),
    "MBOT_VEL_CMD": ("v_target_m_s", "w_target_rad_s"),
    "MBOT_IMU": ("gyro_z_rad_s", "imu_yaw_rad"),
}


def _columns(channel: str, c: dict[str, np.ndarray], polarity: tuple[int, int],
             radius_m: float) -> dict[str, np.ndarray]:
    """A channel's kept fields (botlab.report.lcmlog.KEPT_FIELDS) as the row's columns (COLUMNS), as floats."""
    from botlab.report.lcmlog import wheel_pairs

    if channel == "MBOT_ODOMETRY":
        values = (c["x"], c["y"], c["theta"])
    elif channel in ("MBOT_MOTOR_VEL", "MBOT_MOTOR_VEL_CMD"):
        left, right = wheel_pairs(c["velocity"], polarity)
        values = (left * radius_m, right * radius_m)
    elif channel == "MBOT_MOTOR_PWM":
        values = wheel_pairs(c["pwm"], polarity)
    elif channel in ("MBOT_VEL", "MBOT_VEL_CMD"):
        values = (c["vx"], c["wz"])
    elif channel == "MBOT_IMU":
        values = (c["gyro"][:, 2], c["angles_rpy"][:, 2])
    else:
        return {}
    return {name: np.asarray(v, dtype=float) for name, v in zip(COLUMNS[channel], values)}


def _as_log(source: Any):
    """A read or scanned log as it is; a path scanned (streamed after); lcm.Event objects read into one."""
    from botlab.report.lcmlog import LcmLog, LogBuilder, scan_lcmlog

    if isinstance(source, LcmLog):
        return source
    if isinstance(source, (str, os.PathLike)):
        return scan_lcmlog(source)
    builder = LogBuilder().feed((None, event.timestamp, event.channel, event.data) for event in source)
    if builder.count == 0:
        raise ValueError("the log has no MBot message to convert")
    return builder.log()


class McapStream:
    """The MCAP file of a log (read whole or scanned), written as its batches
    are fed (``feed``; the batches of botlab.report.lcmlog.iter_batches, in
    order), then ``close()`` (-> the path) or ``discard()``.  Holds the latest
    value of each channel between batches, not the log.  A log with no MBot
    message, or none to put on a timeline, is refused here, before anything
    is written."""

    def __init__(self, log, path: str | os.PathLike[str], profile=None) -> None:
        from botlab.mbot.wheels import motor_polarity
        from botlab.report.lcmlog import KEPT_FIELDS
        from botlab.robot.profile import load_profile

        profile = profile if profile is not None else load_profile("mbot-105")
        self.polarity, self.radius_m = motor_polarity(profile), float(profile.geometry.wheel_radius_m)
        if not log.decoded:
            raise ValueError("the log has no MBot message to convert")
        present = [c for c in KEPT_FIELDS if log.decoded.get(c)]
        self.trigger = next((c for c in TRIGGERS if c in present), None)
        if self.trigger is None:
            raise ValueError(f"the log has none of {', '.join(TRIGGERS)}: nothing to put on a timeline")
        self.sources = [c for c in present if c in COLUMNS]
        self.names = ("time_s", *sorted(name for c in self.sources for name in COLUMNS[c]))
        # each channel's latest row values before the batch being fed (NaN before its first message)
        self.latest = {c: dict.fromkeys(COLUMNS[c], np.nan) for c in self.sources}
        self.session = ViewSession(mcap_path=path, rate=None, announce=lambda _text: None,
                                   metadata={"source": "lcm-logger", "robot": profile.name,
                                             "start_utime": str(log.start_utime)})
        try:
            self.run = self.session.begin_run(f"{profile.name} from an LCM log: {', '.join(sorted(log.decoded))}",
                                              profile=profile, first_time_s=log.first_s[self.trigger])
        except BaseException:
            self.session.close(keep=False)
            raise

    def feed(self, batch: dict[str, dict[str, np.ndarray]]) -> None:
        values = {c: _columns(c, batch[c], self.polarity, self.radius_m) for c in self.sources if c in batch}
        rows = batch.get(self.trigger)
        if rows is not None:
            at, time_s = rows["index"], rows["t_s"]
            for start in range(0, at.size, ROWS_PER_SLICE):
                piece = slice(start, start + ROWS_PER_SLICE)
                columns = {"time_s": np.asarray(time_s[piece], dtype=float)}
                for channel in self.sources:
                    here = values.get(channel)
                    # the channel's last message at or before each row's event, this batch's or before it
                    k = (np.searchsorted(batch[channel]["index"], at[piece], side="right") - 1
                         if here is not None else np.full(columns["time_s"].size, -1))
                    for name in COLUMNS[channel]:
                        column = here[name][np.maximum(k, 0)] if here is not None else \
                            np.empty(columns["time_s"].size)
                        column[k < 0] = self.latest[channel][name]
                        columns[name] = column
                self.session.record(self.run, {name: columns[name] for name in self.names})
        for channel, here in values.items():
            for name, column in here.items():
                self.latest[channel][name] = float(column[-1])

    def close(self) -> Path:
        try:
            self.session.flush()
        except BaseException:
            self.session.close(keep=False)
            raise
        written = self.session.close()
        if written is None:
            raise ValueError("the log has no row to convert")
        return written

    def discard(self) -> None:
        self.session.close(keep=False)


def write_mcap(source: Any, path: str | os.PathLike[str], profile=None) -> Path:
    """Writes the MCAP file at path (atomically); returns it.  source: an LcmLog
    (read whole: one batch; scanned: its file read again a batch at a time), a
    log file's path (scanned, then streamed), or lcm.Event objects in file order."""
    from botlab.report.lcmlog import iter_batches

    log = _as_log(source)
    stream = McapStream(log, path, profile)
    try:
        for batch in iter_batches(log):
            stream.feed(batch)
    except BaseException:
        stream.discard()
        raise
    return stream.close()


__all__ = ["COLUMNS", "McapStream", "ROWS_PER_SLICE", "TRIGGERS", "write_mcap"]
