"""botlab sim: one run of the simulated robot, logged to CSV.

The host streams one body-velocity command (vx, wz) every 0.1 s for the whole
run, as a program talking to MBOT_VEL_CMD would; the firmware's drive mode is
--mode.  The log has one row per control tick (docs/simulator.md, columns of
botlab.sim.LOG_COLUMNS).
"""

from __future__ import annotations

import argparse
import math
import sys

from botlab.cli.commands._common import add_view_arguments, check_output_file, declare_output, load_robot, view_session
from botlab.core.enums import DRIVE_MODES, TERRAINS
from botlab.names import add_choice_argument

NAME = "sim"
HELP = "run the simulated robot at a body velocity and log it to CSV"


def configure(parser: argparse.ArgumentParser) -> None:
    from botlab.cli.commands._common import add_html_argument

    parser.add_argument("--duration", type=float, default=10.0, help="seconds of sim time (default 10)")
    parser.add_argument("--vx", type=float, default=0.2, help="forward velocity set-point, m/s (default 0.2)")
    parser.add_argument("--wz", type=float, default=0.0, help="turn rate set-point, rad/s (default 0)")
    add_choice_argument(parser, "--mode", [m for m in DRIVE_MODES if m != "pwm"], default="frame-advanced",
                        help="the firmware's drive mode (default: frame-advanced)")
    add_choice_argument(parser, "--terrain", TERRAINS, default=None, help="base terrain (default: the profile's)")
    parser.add_argument("--maze", default=None, help="a shipped world name or a maze file: walls and start")
    parser.add_argument("--log", default=None, metavar="FILE.csv", help="write the log as CSV")
    declare_output(parser, "--log")
    add_html_argument(parser)
    add_view_arguments(parser)


def run(args: argparse.Namespace) -> dict:
    from botlab.experiments.maze.run import check_robot_fits
    from botlab.experiments.maze.world import load_maze
    from botlab.robot.protocol import check_run_fits, check_run_ticks
    from botlab.core.drive import DriveCommand
    from botlab.sim import Schedule, Simulator
    from botlab.cli.commands._common import check_html_argument, write_html_page

    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration must be > 0, got {args.duration}")
    if not (math.isfinite(args.vx) and math.isfinite(args.wz)):
        raise ValueError("--vx and --wz must be finite")
    check_output_file(args.log, "--log")
    check_html_argument(args)
    profile = load_robot(args.robot)
    # before the schedule: a held command is one event every 0.1 s
    check_run_fits(args.duration, profile.control_rate_hz, "--duration")
    check_run_ticks(args.duration, profile.control_rate_hz, "--duration")  # the result reads the last rows
    maze = load_maze(args.maze) if args.maze else None
    if maze is not None:
        check_robot_fits(maze, profile)
    view = view_session(args)  # --mcap, --live: opened before the run, recorded after it
    sim = Simulator(profile, seed=args.seed, maze=maze)
    schedule = Schedule()
    if args.terrain is not None:
        schedule.terrain(0.0, args.terrain)
    schedule.hold(0.0, args.duration, DriveCommand.body(args.mode, args.vx, args.wz))
    log = sim.run(args.duration, schedule)
    if view is not None:
        view.record_run(f"{profile.name} at vx {args.vx:g} m/s, wz {args.wz:g} rad/s ({args.mode}), seed {args.seed}",
                        log.as_dict(), profile=profile, maze=maze)
    if args.log:
        log.to_csv(args.log)
    n = len(log) - 1
    result = {
        "robot": profile.name, "seed": args.seed, "duration_s": args.duration, "rows": len(log),
        "mode": args.mode, "vx_m_s": args.vx, "wz_rad_s": args.wz,
        "true_pose": [float(log.x_m[n]), float(log.y_m[n]), float(log.heading_rad[n])],
        "odometry_pose": [float(log.odo_x_m[n]), float(log.odo_y_m[n]), float(log.odo_heading_rad[n])],
        "odometry_error_m": float(math.hypot(log.x_m[n] - log.odo_x_m[n], log.y_m[n] - log.odo_y_m[n])),
        "collisions": int(log.collisions[n]),
        "contact_time_s": float(log.contact_time_s[n]),
        "battery_v": float(log.battery_v[n]),
        "log": args.log,
    }
    if not args.json:
        print(f"{profile.name}: {args.duration:g} s at vx {args.vx:g} m/s, wz {args.wz:g} rad/s ({args.mode}), "
              f"seed {args.seed}")
        print(f"  true pose     x {result['true_pose'][0]:+.4f} m  y {result['true_pose'][1]:+.4f} m  "
              f"heading {result['true_pose'][2]:+.4f} rad")
        print(f"  odometry pose x {result['odometry_pose'][0]:+.4f} m  y {result['odometry_pose'][1]:+.4f} m  "
              f"heading {result['odometry_pose'][2]:+.4f} rad  (error {result['odometry_error_m']:.4f} m)")
        print(f"  collisions {result['collisions']}  battery {result['battery_v']:.3f} V")
        if args.log:
            print(f"  log: {args.log} ({len(log)} rows)", file=sys.stderr)
    if args.html:
        from botlab.report.traces import sim_sections

        write_html_page(args, profile, sim_sections(log, result, maze.walls if maze is not None else ()))
    return result
