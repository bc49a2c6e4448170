"""botlab serve: the simulated robot served as an MBot, to programs written for one.

--serial-link PATH opens a pseudo-terminal and links its other end at PATH, the
way /dev/mbot_lcm names the real board's port: the stock lcm_serial_server, or
botlab's own `--link serial:PATH`, opens it as the board.  --lcm URL serves on
an LCM bus instead, as the board plus the stock bridge in one process (its
TIMESYNC supplied by the embedded bridge, so the robot is up while served):
every LCM program written for the MBot sees a robot there.  Give exactly one;
there is no default bus (never the robot's multicast unless you name it).

The board behaves as the stock firmware where a program can see it: the
board's seven channels at its main-loop rate (220 Hz) once a TIMESYNC has
arrived, motors stopped and publishing stopped 1 s after the last one, the last
command selecting the mode (botlab closes the loop on MOTOR_VEL_CMD and VEL_CMD
where the stock firmware runs open loop).  See botlab.mbot.board.

Time runs at the wall clock's pace (--rate X: X times faster) for --duration S
of sim time, or until Ctrl-C or SIGTERM; the symlink is removed on the way out.
`serving ROBOT on PATH` on stderr says the robot is ready.
"""

from __future__ import annotations

import argparse
import math
import sys

from botlab.cli.commands._common import add_view_arguments, load_robot, view_session

NAME = "serve"
HELP = "serve the simulated robot as an MBot board (serial pseudo-terminal or LCM)"


def configure(parser: argparse.ArgumentParser) -> None:
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--serial-link", metavar="PATH",
                       help="link a pseudo-terminal at PATH (a symlink) and speak the board's frames on it")
    where.add_argument("--lcm", metavar="URL",
                       help="serve on this LCM bus, e.g. memq:// or udpm://239.255.76.67:7667?ttl=0 (the MBot's)")
    parser.add_argument("--rate", type=float, default=1.0,
                        help="sim time runs X times faster than the wall clock, X > 0 (default 1: real time)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S seconds of sim time (default: serve until Ctrl-C or SIGTERM)")
    add_view_arguments(parser, rate=False)  # serving paces itself (--rate above)


def _check(args: argparse.Namespace) -> None:
    if not args.rate > 0.0:  # NaN too
        raise ValueError(f"--rate must be > 0, got {args.rate}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0.0):
        raise ValueError(f"--duration must be a finite number of seconds > 0, got {args.duration}")


def _open(args: argparse.Namespace, profile):
    from botlab.mbot.serve import check_link_path, serve, serve_serial

    if args.serial_link is not None:
        try:
            check_link_path(args.serial_link)
        except ValueError as error:
            raise ValueError(f"--serial-link {error}") from None
        return serve_serial(args.serial_link, profile, args.seed), args.serial_link
    import lcm

    try:
        lc = lcm.LCM(args.lcm)
    except (RuntimeError, OSError) as error:
        raise ValueError(f"--lcm {args.lcm}: cannot open the bus: {error}") from None
    return serve(lc, profile, args.seed, timesync="bridge", name=f"lcm {args.lcm}"), f"lcm {args.lcm}"


def run(args: argparse.Namespace) -> dict:
    _check(args)
    try:
        profile = load_robot(args.robot)
    except ValueError as error:
        raise ValueError(f"--robot: {error}") from None
    view = view_session(args, paced=False)  # --mcap, --live: every pass the board publishes
    served, where = _open(args, profile)
    try:
        if view is not None:
            from botlab.view.recorder import watch_board

            watch_board(view, served.board)
        print(f"serving {profile.name} on {where}", file=sys.stderr, flush=True)
        try:
            served.run(args.duration, rate=args.rate)
        except KeyboardInterrupt:
            if args.json:  # what was served until the stop, then the usual exit status
                _print_json(served.summary())
            raise
    finally:
        served.close()
    summary = served.summary()
    if not args.json:
        sent = sum(summary["messages_sent"].values())
        print(f"{profile.name}: served {summary['sim_time_s']:g} s on {where}: {sent} messages sent, "
              f"{sum(summary['commands_received'].values())} commands, "
              f"{sum(summary['commands_refused'].values())} refused, {summary['watchdog_timeouts']} timeouts")
    return summary


def _print_json(result: dict) -> None:
    from botlab.cli.app import _print_json as print_json

    print_json(result)
