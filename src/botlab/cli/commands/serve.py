"""botlab serve: the simulated robot served as an MBot, to programs written for one.

--serial-link PATH opens a pseudo-terminal linked at PATH, the way /dev/mbot_lcm
names the real board's port; --lcm URL serves on an LCM bus, as the board plus the
stock bridge in one process.  Give exactly one: there is no default bus.  The board
behaves as the stock firmware where a program can see it (botlab.mbot.board).  Time
runs at the wall clock's pace (--rate X: X times faster) for --duration S of sim
time, or until Ctrl-C or SIGTERM; `serving ROBOT on PATH` on stderr says the robot
is ready.  docs/mbot.md, "The simulator served as an MBot" and "One program per port"."""

from __future__ import annotations

import argparse
import math
import sys

from botlab.cli.commands._common import add_view_arguments, declare_output, load_robot, view_session

NAME = "serve"
HELP = "serve the simulated robot as an MBot board (serial pseudo-terminal or LCM)"

#: --rate's range (docs/mbot.md, "One program per port": serve's numbers). Lowest: a board pass (1/220 s of
#: sim time) then takes 45 ms of wall time, so a host's 0.2 s encoder timeout
#: (botlab.mbot.link.ENCODER_TIMEOUT_S) still spans 4 passes; below 0.023 it spans
#: none and no host can run.  Highest: the board's 1 s watchdog lasts 10 ms of
#: wall time, and serve itself runs about 30x real time flat out on the project's
#: 2-core machine, so a higher rate is not kept, only pretended.
RATE_RANGE = (0.1, 100.0)
#: The fastest rate a host was measured to follow over the serial link (docs/mbot.md).
RATE_MEASURED_WITH_A_HOST = 10.0


def configure(parser: argparse.ArgumentParser) -> None:
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--serial-link", metavar="PATH",
                       help="link a pseudo-terminal at PATH (a symlink) and speak the board's frames on it; "
                            "PATH must not exist, or be a stale link of a serve that was killed")
    where.add_argument("--lcm", metavar="URL",
                       help="serve on this LCM bus, e.g. memq:// or udpm://239.255.76.67:7667?ttl=0 (the MBot's)")
    parser.add_argument("--rate", type=float, default=1.0, metavar="X",
                        help=f"sim time runs X times faster than the wall clock, {RATE_RANGE[0]:g} to "
                             f"{RATE_RANGE[1]:g} (default 1: real time; a host over the link was measured up to "
                             f"{RATE_MEASURED_WITH_A_HOST:g})")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S seconds of sim time, at least one board pass (1/220 s) (default: "
                             "serve until Ctrl-C or SIGTERM)")
    add_view_arguments(parser, rate=False)  # serving paces itself (--rate above)
    declare_output(parser, "--serial-link", kind="link")


def _check(args: argparse.Namespace) -> None:
    from botlab.mbot.board import BOARD_RATE_HZ

    low, high = RATE_RANGE
    if not low <= args.rate <= high:  # NaN and inf too
        raise ValueError(f"--rate must be a finite number from {low:g} to {high:g} (docs/mbot.md), got {args.rate}")
    pass_s = 1.0 / BOARD_RATE_HZ  # a shorter serve would serve nothing (the longest: botlab.cli.bounds)
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration >= pass_s):
        raise ValueError(f"--duration must be a finite number of seconds, at least one board pass "
                         f"({pass_s:.3g} s), got {args.duration}")
    if args.lcm is not None and not args.lcm.strip():
        raise ValueError("--lcm: the URL is empty; name the bus, e.g. memq:// (in this process) or "
                         "udpm://239.255.76.67:7667?ttl=0 (the MBot's): serve has no default bus")


def _open(args: argparse.Namespace, profile):
    from botlab.mbot.serve import check_link_path, serve, serve_serial

    if args.serial_link is not None:
        try:
            check_link_path(args.serial_link)
        except ValueError as error:
            raise ValueError(f"--serial-link {error}") from None
        try:
            return serve_serial(args.serial_link, profile, args.seed), args.serial_link
        except ValueError as error:  # claim_link: another serve's link, or a symlink that is not serve's
            raise ValueError(f"--serial-link {error}") from None
        except OSError as error:  # the OS names the link's hidden temporary, or nothing: name the user's path
            reason = error.strerror if error.filename is not None and error.strerror else error
            raise ValueError(f"--serial-link {args.serial_link}: cannot link the pseudo-terminal there: "
                             f"{reason}") from None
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
    # --mcap, --live: every pass the board publishes; serve runs until it is stopped,
    # so a stop finishes the recording and keeps it
    view = view_session(args, paced=False, keep_on_stop=True)
    served, where = _open(args, profile)
    try:
        if view is not None:
            from botlab.view.recorder import watch_board

            watch_board(view, served.board)
        print(f"serving {profile.name} on {where}", file=sys.stderr, flush=True)
        _print_notes(args, served)  # after the line a program waits for, which stays the first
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


def _print_notes(args: argparse.Namespace, served) -> None:
    for note in served.notes:  # a stale link replaced
        print(f"botlab serve: note: {note}", file=sys.stderr, flush=True)
    if args.serial_link is not None and args.rate > RATE_MEASURED_WITH_A_HOST:
        print(f"botlab serve: note: --rate {args.rate:g} is faster than a host was measured to follow over the "
              f"link (up to {RATE_MEASURED_WITH_A_HOST:g}, docs/mbot.md)", file=sys.stderr, flush=True)


def _print_json(result: dict) -> None:
    from botlab.cli.app import _print_json as print_json

    print_json(result)
