"""`botlab report --from-lcmlog` on a long log (run by `make bench`, never by the tests).

Writes a synthetic lcm-logger file of an MBot driving for each of --minutes
(default 30, 60 and 120) at the stock board's real rates: the seven topics of every main-loop pass
at 220 Hz (ENCODERS, ODOMETRY, IMU, VEL, MOTOR_VEL, ANALOG_IN, MOTOR_PWM, in
the board's order), and the host's MBOT_VEL_CMD every 0.1 s and MBOT_TIMESYNC
every 0.5 s; the commanded forward speed steps every 4 s through 0, 0.3, 0.5,
0, -0.3 m/s (so the log holds 450 steps per half hour), the measured values a
first-order response (tau 80 ms) with noise.  The file is built with numpy in
a temporary directory (LCM's layout, big-endian: sync word, event number,
timestamp, channel length, data length, channel, data; each message in its
mbot_lcm_msgs layout with its fingerprint; a sample is checked with
botlab.mbot.lcmtypes.decode), then `botlab report --from-lcmlog FILE --out DIR
--mcap FILE` runs as a user runs it, in a subprocess, and is measured:

- peak RSS of that process (ru_maxrss of RUSAGE_CHILDREN; target: under
  300 MB for the 30-minute log, and flat with the log's length: the longest
  log's within FLAT_RSS_MB of the shortest's);
- events per second over its wall time (target: at least 100,000), and per
  second of its CPU time (the command's and its drawing workers': the
  steadier figure when other work shares the machine).

Before (the whole log held in memory as lcm.Event and message objects, until
issue 18): a 30-minute log of 2.4 M events took 55 s and 2.6 GB peak RSS; then
(whole columns, issue 18's first fix) 216 MB for 30 minutes, 341 MB for 60.

    python bench/bench_lcmlog.py [--minutes M [M ...]] [--no-mcap] [--keep DIR] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench_cli import botlab_executable  # this folder: each benchmark runs as a script from it

RSS_GOAL_MB = 300.0
FLAT_RSS_MB = 20.0       # the longest log's peak RSS above the shortest's, at most
RATE_GOAL_EVENTS_S = 100_000.0
PASS_HZ = 220            # the stock board's main loop
SLICE_S = 0.1            # the host sends VEL_CMD every 0.1 s
TIMESYNC_EVERY = 5       # ... and TIMESYNC every 5th slice (0.5 s)
STEP_EVERY_S = 4.0
STEP_VALUES_M_S = (0.0, 0.3, 0.5, 0.0, -0.3)
TAU_S = 0.08
WHEEL_RADIUS_M = 0.0416  # mbot-105's nominal
WHEEL_BASE_M = 0.1550
TICKS_PER_M = 20 * 78 / (2 * np.pi * WHEEL_RADIUS_M)
EPOCH_US = 1_700_000_000_000_000
SYNC_WORD = 0xEDA1DA01

_HEADER = [("sync", ">u4"), ("eventnum", ">i8"), ("timestamp", ">i8"), ("channel_bytes", ">i4"),
           ("data_bytes", ">i4")]
# each type's layout after its 8-byte fingerprint (lcmtypes/*.lcm), big-endian as LCM encodes
_LAYOUTS = {
    "timestamp_t": [("utime", ">i8")],
    "twist2D_t": [("utime", ">i8"), ("vx", ">f4"), ("vy", ">f4"), ("wz", ">f4")],
    "pose2D_t": [("utime", ">i8"), ("x", ">f4"), ("y", ">f4"), ("theta", ">f4")],
    "mbot_imu_t": [("utime", ">i8"), ("gyro", ">f4", 3), ("accel", ">f4", 3), ("mag", ">f4", 3),
                   ("angles_rpy", ">f4", 3), ("angles_quat", ">f4", 4), ("temp", ">f4")],
    "mbot_motor_pwm_t": [("utime", ">i8"), ("pwm", ">f4", 3)],
    "mbot_motor_vel_t": [("utime", ">i8"), ("velocity", ">f4", 3)],
    "mbot_encoders_t": [("utime", ">i8"), ("ticks", ">i8", 3), ("delta_ticks", ">i4", 3), ("delta_time", ">i4")],
    "mbot_analog_t": [("utime", ">i8"), ("raw", ">i2", 4), ("volts", ">f4", 4)],
}
BOARD_TOPICS = (("MBOT_ENCODERS", "mbot_encoders_t"), ("MBOT_ODOMETRY", "pose2D_t"), ("MBOT_IMU", "mbot_imu_t"),
                ("MBOT_VEL", "twist2D_t"), ("MBOT_MOTOR_VEL", "mbot_motor_vel_t"),
                ("MBOT_ANALOG_IN", "mbot_analog_t"), ("MBOT_MOTOR_PWM", "mbot_motor_pwm_t"))


def _fingerprints() -> dict[str, int]:
    from botlab.mbot import lcmtypes

    return {t.__name__: lcmtypes.fingerprint(t) for t in lcmtypes.TYPES}


def _event_dtype(channel: str, type_name: str) -> np.dtype:
    data = np.dtype([("fingerprint", ">u8"), *_LAYOUTS[type_name]])
    return np.dtype([*_HEADER, ("channel", f"S{len(channel)}"), ("data", data)])


def _fill(record, eventnum, utime_us, channel: str, fingerprint: int) -> None:
    record["sync"] = SYNC_WORD
    record["eventnum"] = eventnum
    record["timestamp"] = utime_us
    record["channel_bytes"] = len(channel)
    record["data_bytes"] = record.dtype["data"].itemsize
    record["channel"] = channel.encode()
    record["data"]["fingerprint"] = fingerprint
    record["data"]["utime"] = utime_us


def _host_event(eventnum: int, utime_us: int, channel: str, type_name: str, fingerprint: int, **values) -> bytes:
    record = np.zeros((), dtype=_event_dtype(channel, type_name))
    _fill(record, eventnum, utime_us, channel, fingerprint)
    for name, value in values.items():
        record["data"][name] = value
    return record.tobytes()


def write_log(path: Path, minutes: float, seed: int = 1) -> dict:
    """The synthetic log (module docstring); its event count and size."""
    rng = np.random.default_rng(seed)
    fp = _fingerprints()
    tick_dtype = np.dtype([(channel, _event_dtype(channel, type_name)) for channel, type_name in BOARD_TOPICS])
    per_slice = round(PASS_HZ * SLICE_S)
    slices = round(minutes * 60.0 / SLICE_S)
    dt_s = 1.0 / PASS_HZ
    alpha = 1.0 - np.exp(-dt_s / TAU_S)
    eventnum, v, x, y, theta, ticks = 0, 0.0, 0.0, 0.0, 0.0, np.zeros(2)
    with open(path, "wb") as f:
        for k in range(slices):
            t0_s = k * SLICE_S
            utime0 = EPOCH_US + round(t0_s * 1e6)
            vx = STEP_VALUES_M_S[int(t0_s // STEP_EVERY_S) % len(STEP_VALUES_M_S)]
            if k % TIMESYNC_EVERY == 0:
                f.write(_host_event(eventnum, utime0, "MBOT_TIMESYNC", "timestamp_t", fp["timestamp_t"]))
                eventnum += 1
            f.write(_host_event(eventnum, utime0 + 5, "MBOT_VEL_CMD", "twist2D_t", fp["twist2D_t"], vx=vx))
            eventnum += 1
            # the board's passes in this slice: a first-order response, with noise
            n = per_slice
            noise = rng.normal(0.0, 0.004, n)
            speeds = np.empty(n)
            for i in range(n):
                v += alpha * (vx - v)
                speeds[i] = v
            measured = speeds + noise
            wz = rng.normal(0.0, 0.01, n)
            heading = theta + np.cumsum(wz) * dt_s
            xs = x + np.cumsum(measured * np.cos(heading)) * dt_s
            ys = y + np.cumsum(measured * np.sin(heading)) * dt_s
            x, y, theta = float(xs[-1]), float(ys[-1]), float(heading[-1])
            arc = np.cumsum(measured) * dt_s
            block = np.zeros(n, dtype=tick_dtype)
            pass_utime = utime0 + 100 + np.round(np.arange(n) * dt_s * 1e6).astype(np.int64)
            for j, (channel, type_name) in enumerate(BOARD_TOPICS):
                # the logger stamps each on receipt: 7 events of one pass, 20 us apart
                _fill(block[channel], eventnum + j + 7 * np.arange(n), pass_utime + 20 * j, channel, fp[type_name])
            eventnum += 7 * n
            wheel = measured / WHEEL_RADIUS_M
            enc = block["MBOT_ENCODERS"]["data"]
            enc["ticks"][:, 0] = ticks[0] + np.round(arc * TICKS_PER_M)
            enc["ticks"][:, 1] = ticks[1] - np.round(arc * TICKS_PER_M)
            ticks = enc["ticks"][-1, :2].astype(float)
            enc["delta_time"] = round(dt_s * 1e6)
            odometry = block["MBOT_ODOMETRY"]["data"]
            odometry["x"], odometry["y"], odometry["theta"] = xs, ys, np.angle(np.exp(1j * heading))
            imu = block["MBOT_IMU"]["data"]
            imu["gyro"][:, 2] = wz + rng.normal(0.0, 0.002, n)
            imu["accel"][:, 2] = 9.81
            imu["angles_rpy"][:, 2] = heading
            imu["angles_quat"][:, 0] = 1.0
            vel = block["MBOT_VEL"]["data"]
            vel["vx"], vel["wz"] = measured, wz
            motor = block["MBOT_MOTOR_VEL"]["data"]
            motor["velocity"][:, 0], motor["velocity"][:, 1] = wheel, -wheel  # the right wheel is mirrored
            analog = block["MBOT_ANALOG_IN"]["data"]
            analog["volts"][:, 0] = 11.1
            pwm = block["MBOT_MOTOR_PWM"]["data"]
            pwm["pwm"][:, 0], pwm["pwm"][:, 1] = 1.5 * measured, -1.5 * measured
            f.write(block.tobytes())
    return {"events": eventnum, "bytes": path.stat().st_size, "minutes": minutes}


def check_sample(path: Path, events: int = 200) -> None:
    """The first events decode with botlab's own types (the layout above is right)."""
    import lcm

    from botlab.mbot import lcmtypes

    reader = lcm.EventLog(str(path), "r")
    try:
        for _ in range(events):
            event = reader.read_next_event()
            lcmtypes.decode(event.channel, event.data)
    finally:
        reader.close()


def run_report(log: Path, out: Path, mcap: Path | None) -> dict:
    argv = [botlab_executable(), "report", "--from-lcmlog", str(log), "--out", str(out), "--json"]
    if mcap is not None:
        argv += ["--mcap", str(mcap)]
    with tempfile.TemporaryFile() as stdout, tempfile.TemporaryFile() as stderr:
        start = time.perf_counter()
        child = subprocess.Popen(argv, stdout=stdout, stderr=stderr)
        # this child's own rusage (its drawing workers' included), not the largest of every child so far
        _, status, usage = os.wait4(child.pid, 0)
        wall_s = time.perf_counter() - start
        child.returncode = os.waitstatus_to_exitcode(status)
        stdout.seek(0)
        stderr.seek(0)
        if child.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} exited {child.returncode}: {stderr.read().decode()}")
        result = json.loads(stdout.read())
    # CPU time (the command and the page's drawing workers): the steadier figure on a shared machine
    return {"wall_s": wall_s, "cpu_s": usage.ru_utime + usage.ru_stime, "peak_rss_mb": usage.ru_maxrss / 1024.0,
            "result": result}


def measure(minutes: float, folder: Path, mcap: bool) -> dict:
    """One log of `minutes` written into folder and reported on: its figures."""
    log = folder / f"run-{minutes:g}.lcm"
    written = time.perf_counter()
    shape = write_log(log, minutes)
    written = time.perf_counter() - written
    check_sample(log)
    try:
        measured = run_report(log, folder / f"report-{minutes:g}", folder / f"run-{minutes:g}.mcap" if mcap else None)
    finally:
        log.unlink()  # a 120-minute log is 0.9 GB: one on the disk at a time
    return {"minutes": minutes, "events": shape["events"], "bytes": shape["bytes"], "mcap": mcap,
            "wall_s": measured["wall_s"], "events_per_s": shape["events"] / measured["wall_s"],
            "cpu_s": measured["cpu_s"], "events_per_cpu_s": shape["events"] / measured["cpu_s"],
            "peak_rss_mb": measured["peak_rss_mb"], "log_written_s": written}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, nargs="+", default=[30.0, 60.0, 120.0])
    parser.add_argument("--no-mcap", action="store_true", help="without --mcap (the page only)")
    parser.add_argument("--keep", metavar="DIR", help="write the outputs here and keep them")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_lcmlog-") as scratch:
        folder = Path(args.keep) if args.keep else Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        for minutes in args.minutes:
            runs.append(measure(minutes, folder, not args.no_mcap))
            run = runs[-1]
            if not args.json:
                print(f"botlab report --from-lcmlog{'' if args.no_mcap else ' --mcap'}: a {minutes:g}-minute log, "
                      f"{run['events']:,} events, {run['bytes'] / 1e6:.0f} MB (written in {run['log_written_s']:.1f} s)")
                print(f"  wall {run['wall_s']:.1f} s: {run['events_per_s']:,.0f} events/s (goal >= "
                      f"{RATE_GOAL_EVENTS_S:,.0f}); CPU {run['cpu_s']:.1f} s: {run['events_per_cpu_s']:,.0f} events "
                      f"per CPU-second; peak RSS {run['peak_rss_mb']:.0f} MB (goal < {RSS_GOAL_MB:g} MB)", flush=True)
    by_length = sorted(runs, key=lambda r: r["minutes"])
    growth_mb = by_length[-1]["peak_rss_mb"] - by_length[0]["peak_rss_mb"]
    met = all(r["peak_rss_mb"] < RSS_GOAL_MB and r["events_per_s"] >= RATE_GOAL_EVENTS_S for r in runs) and \
        growth_mb <= FLAT_RSS_MB
    if args.json:
        print(json.dumps({"runs": runs, "rss_growth_mb": growth_mb, "rss_goal_mb": RSS_GOAL_MB,
                          "flat_rss_mb": FLAT_RSS_MB, "rate_goal_events_per_s": RATE_GOAL_EVENTS_S, "met": met}))
    else:
        if len(runs) > 1:
            print(f"  peak RSS from {by_length[0]['minutes']:g} to {by_length[-1]['minutes']:g} minutes: "
                  f"{growth_mb:+.0f} MB (goal: at most {FLAT_RSS_MB:g} MB)")
        print(f"  goals {'met' if met else 'MISSED'}")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
