"""Soak (issue 9, "Hardening"; run by `make bench`, never by `make test`):
one simulated hour of maze laps per shipped robot.

Each robot is calibrated as `botlab maze --calibrate` would (the duty sweep,
then UMBmark for the odometry factors), then drives the botlab maze S -> G,
G -> S, S -> G ... for SOAK_S of sim time: the core's path follower (pursuit,
fast limits) steering on the firmware's odometry every control tick, one
command per tick, as run_maze does (experiments/maze/run.py).  At each end of the
corridor the host re-localises (ODOMETRY_RESET to the true pose, as the
course's SLAM would), so every lap tests the loops and not an hour of
accumulated drift.  Checked, every tick:

- no NaN or infinity in any of the log's 52 columns;
- every PID integral within its clamp, |I| <= integral_limit (exact: the
  core clamps the stored integral);
- every derivative filter within 2 v_max / T, the largest step of the
  measured signal between two ticks (wheel, forward: v_max = the encoder
  guard's speed / 4, the calibration's full-duty speed; turn: 2 v_max / b)
  passed through a first-order low-pass, which cannot exceed its input;
- the shaped set-point within the drive's reach (|v| <= v_max, |w| <= 2 v_max / b);
- no encoder sample refused by the plausibility guard (nothing in this
  plant corrupts a count: a refusal would be a false alarm);
- every lap reaches its end without a collision;
- memory flat: the resident set size at the end of the hour is within
  RSS_GROWTH_BOUND_KIB of the one at the end of lap 1 (the loop keeps only
  per-lap summaries, so any growth is a leak in the sim, the core or the
  bindings).

Prints the figures per robot (laps, completed laps, collisions, ticks, the
largest |I| / limit of each loop, the largest filter state against its bound,
RSS at lap 1 and at the end).  Exit status 1 if a check fails.

    python bench/bench_soak.py [--duration S] [--robot NAME ...] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

SOAK_S = 3600.0
LAP_TIMEOUT_S = 120.0
RSS_GROWTH_BOUND_KIB = 256  # 64 pages: a leak of 1.5 bytes per tick over the hour's 180,000 ticks
LOOPS = ("left", "right", "forward", "turn")


def rss_kib() -> int:
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def calibrated_firmware(profile):
    from botlab.experiments.calibrate.run import run_calibration
    from botlab.experiments.maze.run import DRIVE_MODE
    from botlab.experiments.umbmark.run import umbmark_calibration
    from botlab.robot.config import firmware_config
    from botlab.sim.robot import sim_robot_factory

    factory = sim_robot_factory(profile)
    lines = run_calibration(factory, profile, seed=1).calibration
    calibration = umbmark_calibration(factory, profile, lines, seed=1)
    return firmware_config(profile, calibration, gains=DRIVE_MODE)


def soak(robot: str, duration_s: float) -> dict:
    from botlab.core.drive import DriveCommand
    from botlab.experiments.maze.run import DRIVE_MODE, follower_config
    from botlab.experiments.maze.world import load_maze, plan_path
    from botlab.core.path_follower import PathFollower
    from botlab.robot.profile import load_profile
    from botlab.sim import Simulator

    profile = load_profile(robot)
    maze = load_maze("botlab")
    firmware = calibrated_firmware(profile)
    sim = Simulator(profile, seed=1, firmware=firmware, maze=maze)
    dt = profile.dt_s
    config = follower_config("pursuit", "fast")
    forward = [(x, y, 0.0) for x, y in plan_path(maze)]
    start = maze.cell_center(maze.start_cell)
    backward = [(x, y, 0.0) for x, y in reversed([start] + [p[:2] for p in forward[:-1]])]

    state = sim.core_state()
    v_max = state["left_guard_speed_m_s"] / 4.0  # the calibration's full-duty speed (firmware.h)
    base_m = firmware.wheel_base_m
    filter_bound = {"left": 2 * v_max / dt, "right": 2 * v_max / dt, "forward": 2 * v_max / dt,
                    "turn": 2 * (2 * v_max / base_m) / dt}
    worst_integral = dict.fromkeys(LOOPS, 0.0)   # max |I| / limit
    worst_filter = dict.fromkeys(LOOPS, 0.0)     # max |d filter| / bound
    worst_v = worst_w = 0.0
    nonfinite_rows = 0
    ticks = 0
    laps = completed = 0
    lap_times: list[float] = []
    rss_lap1 = None
    last_collisions = 0
    collisions = 0
    wall_t0 = time.perf_counter()

    while sim.time_s < duration_s - 1e-9:
        sim.reset_odometry(*_true_pose(sim))
        path = forward if laps % 2 == 0 else backward
        follower = PathFollower(config, path)
        pose = _odometry_pose(sim)
        lap_start = sim.time_s
        reached = False
        while sim.time_s < min(lap_start + LAP_TIMEOUT_S, duration_s) - 1e-9:
            _, out = follower.step(pose[0], pose[1], pose[2], dt)
            if out.status.name == "ABORTED":
                break
            if out.status.name == "REACHED":
                reached = True
            sim.command(DriveCommand.body(DRIVE_MODE, out.v_m_s, out.w_rad_s))
            if reached and out.v_m_s == 0.0 and out.w_rad_s == 0.0:
                break
            log = sim.advance(dt)
            if len(log) == 0:
                continue
            ticks += len(log)
            nonfinite_rows += int(np.count_nonzero(~np.isfinite(log.data).all(axis=1)))
            row = log.data[-1]
            pose = (row[_COL["odo_x_m"]], row[_COL["odo_y_m"]], row[_COL["odo_heading_rad"]])
            s = sim.core_state()
            for loop in LOOPS:
                limit = s[f"{loop}_integral_limit"]
                worst_integral[loop] = max(worst_integral[loop], abs(s[f"{loop}_integral"]) / limit)
                worst_filter[loop] = max(worst_filter[loop], abs(s[f"{loop}_d_filter"]) / filter_bound[loop])
            worst_v = max(worst_v, abs(s["v_shaped_m_s"]) / v_max)
            worst_w = max(worst_w, abs(s["w_shaped_rad_s"]) / (2 * v_max / base_m))
        cut = not reached and sim.time_s >= duration_s - 1e-9  # the hour ended mid-lap: not a failure
        laps += 0 if cut else 1
        collisions_now = int(sim.last.collisions[-1]) if len(sim.last) else last_collisions
        lap_collisions = collisions_now - last_collisions
        last_collisions = collisions_now
        collisions += lap_collisions
        if reached and lap_collisions == 0:
            completed += 1
            lap_times.append(sim.time_s - lap_start)
        if rss_lap1 is None:
            rss_lap1 = rss_kib()
    rss_end = rss_kib()
    s = sim.core_state()
    return {
        "robot": robot,
        "sim_s": sim.time_s,
        "wall_s": time.perf_counter() - wall_t0,
        "ticks": ticks,
        "laps": laps,  # begun and ended within the duration (a lap cut by its end is not counted)
        "completed_laps": completed,
        "collisions": collisions,
        "lap_time_s": [min(lap_times), float(np.median(lap_times)), max(lap_times)] if lap_times else None,
        "nonfinite_rows": nonfinite_rows,
        "max_integral_over_limit": worst_integral,
        "max_filter_over_bound": worst_filter,
        "max_v_shaped_over_reach": worst_v,
        "max_w_shaped_over_reach": worst_w,
        "implausible_samples": int(s["left_implausible_samples"] + s["right_implausible_samples"]),
        "battery_charge_end": s["battery_charge"],
        "rss_lap1_kib": rss_lap1,
        "rss_end_kib": rss_end,
    }


def _true_pose(sim) -> tuple[float, float, float]:
    last = sim.last
    if len(last) == 0 or sim.time_s == 0.0:
        return sim.start
    row = last.data[-1]
    return (row[_COL["x_m"]], row[_COL["y_m"]], row[_COL["heading_rad"]])


def _odometry_pose(sim) -> tuple[float, float, float]:
    last = sim.last
    if len(last) == 0 or sim.time_s == 0.0:
        return sim.start
    row = last.data[-1]
    return (row[_COL["odo_x_m"]], row[_COL["odo_y_m"]], row[_COL["odo_heading_rad"]])


def _columns() -> dict[str, int]:
    from botlab.sim import LOG_COLUMNS
    return {name: i for i, name in enumerate(LOG_COLUMNS)}


_COL: dict[str, int] = {}


def failures(r: dict) -> list[str]:
    bad = []
    if r["nonfinite_rows"]:
        bad.append(f"{r['nonfinite_rows']} rows with NaN or infinity")
    for loop in LOOPS:
        if r["max_integral_over_limit"][loop] > 1.0 + 1e-6:
            bad.append(f"{loop} integral beyond its limit ({r['max_integral_over_limit'][loop]:.4f})")
        if r["max_filter_over_bound"][loop] > 1.0:
            bad.append(f"{loop} derivative filter beyond 2 v_max / T ({r['max_filter_over_bound'][loop]:.4f})")
    if r["max_v_shaped_over_reach"] > 1.0 + 1e-6 or r["max_w_shaped_over_reach"] > 1.0 + 1e-6:
        bad.append("shaped set-point beyond the drive's reach")
    if r["completed_laps"] != r["laps"] or r["collisions"]:
        bad.append(f"{r['laps'] - r['completed_laps']} laps not completed, {r['collisions']} collisions")
    if r["implausible_samples"]:
        bad.append(f"{r['implausible_samples']} encoder samples refused by the guard (a false alarm)")
    if r["rss_end_kib"] - r["rss_lap1_kib"] > RSS_GROWTH_BOUND_KIB:
        bad.append(f"RSS grew {r['rss_end_kib'] - r['rss_lap1_kib']} KiB (bound {RSS_GROWTH_BOUND_KIB} KiB)")
    return bad


def main(argv: list[str] | None = None) -> int:
    from botlab.robot.profile import shipped_profiles

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=SOAK_S, help="sim seconds per robot (default 3600)")
    parser.add_argument("--robot", action="append", help="a shipped robot (default: every one)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    _COL.update(_columns())
    robots = args.robot or list(shipped_profiles())
    results = [soak(robot, args.duration) for robot in robots]
    ok = True
    for r in results:
        r["failures"] = failures(r)
        ok = ok and not r["failures"]
    if args.json:
        print(json.dumps(results, indent=2))
        return 0 if ok else 1
    print(f"soak: {args.duration:.0f} s of maze laps (botlab maze, pursuit, fast) per robot")
    for r in results:
        lt = r["lap_time_s"]
        print(f"  {r['robot']}: {r['sim_s']:.0f} sim s in {r['wall_s']:.1f} wall s, {r['ticks']} ticks, "
              f"{r['laps']} laps ({r['completed_laps']} completed without collision, {r['collisions']} collisions)"
              + (f", lap {lt[0]:.1f} / {lt[1]:.1f} / {lt[2]:.1f} s (min / median / max)" if lt else ""))
        print(f"    non-finite rows: {r['nonfinite_rows']}; encoder samples refused: {r['implausible_samples']}; "
              f"battery charge at the end {r['battery_charge_end']:.3f}")
        print("    max |integral| / limit: " + ", ".join(f"{k} {v:.3f}" for k, v in r["max_integral_over_limit"].items()))
        print("    max |D filter| / (2 v_max / T): "
              + ", ".join(f"{k} {v:.4f}" for k, v in r["max_filter_over_bound"].items()))
        print(f"    max |shaped v| / v_max {r['max_v_shaped_over_reach']:.3f}, "
              f"max |shaped w| / (2 v_max / b) {r['max_w_shaped_over_reach']:.3f}")
        print(f"    RSS: {r['rss_lap1_kib']} KiB after lap 1, {r['rss_end_kib']} KiB at the end "
              f"({r['rss_end_kib'] - r['rss_lap1_kib']:+d} KiB; bound {RSS_GROWTH_BOUND_KIB} KiB)")
        for f in r["failures"]:
            print(f"    FAIL: {f}")
    print("soak: " + ("every check passed" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
