"""botlab serve: the simulated robot served as an MBot, to programs written for one.

--serial-link PATH opens a pseudo-terminal linked at PATH, the way /dev/mbot_lcm
names the real board's port; --lcm URL serves on an LCM bus, as the board plus the
stock bridge in one process.  Give exactly one: there is no default bus.  The board
behaves as the stock firmware where a program can see it (botlab.mbot.board).  Time
runs at the wall clock's pace (--rate X: X times faster) for --duration S of sim
time, or until Ctrl-C or SIGTERM; `serving ROBOT on PATH` on stderr says the robot
is ready.  The board carries a calibration, as a real one does in its FRAM: by
default one it makes for itself at start, or --calibration FILE, or none with
--uncalibrated.  On --serial-link PATH the plant's true pose is also answered
on the socket PATH.truth (umbmark and lab read it with --truth).  docs/mbot.md,
"The simulator served as an MBot", "The served board's calibration", "One
program per port" and "The served plant's truth"."""

from __future__ import annotations

import argparse
import math
import sys

from botlab.cli.commands._common import (add_force_argument, add_view_arguments, declare_output, load_robot,
                                         view_session)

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


def _rate(text: str) -> float:
    """--rate X, or max (math.inf): as fast as it runs."""
    if text.strip().lower() == "max":
        return math.inf
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number or max, got {text!r}") from None


def configure(parser: argparse.ArgumentParser) -> None:
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--serial-link", metavar="PATH",
                       help="link a pseudo-terminal at PATH (a symlink) and speak the board's frames on it; "
                            "PATH must not exist, or be a stale link of a serve that was killed")
    where.add_argument("--lcm", metavar="URL",
                       help="serve on this LCM bus, e.g. memq:// or udpm://239.255.76.67:7667?ttl=0 (the MBot's)")
    parser.add_argument("--rate", type=_rate, default=None, metavar="X",
                        help=f"sim time runs X times faster than the wall clock, {RATE_RANGE[0]:g} to "
                             f"{RATE_RANGE[1]:g} (default 1: real time; a host over the link was measured up to "
                             f"{RATE_MEASURED_WITH_A_HOST:g}); with --firmware, board time per wall time, capped "
                             f"at what the machine emulates (said on stderr), or max")
    parser.add_argument("--firmware", nargs="?", const="", default=None, metavar="IMAGE",
                        help="serve botlab's board image (an ELF; default: the one `make firmware` built, "
                             "build/firmware/botlab-mbot.elf) in the RP2040 emulator, driving the simulated robot "
                             "(docs/firmware.md, \"The board in the loop\"); --serial-link only")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S seconds of sim time, at least one board pass (1/220 s) (default: "
                             "serve until Ctrl-C or SIGTERM)")
    calibration = parser.add_mutually_exclusive_group()
    calibration.add_argument("--calibration", metavar="FILE",
                             help="the board's calibration (its FRAM's), a file `botlab calibrate` wrote (default: "
                                  "the board calibrates itself at start, as a stock MBot was calibrated once)")
    calibration.add_argument("--uncalibrated", action="store_true",
                             help="serve a board that was never calibrated: its loops use the profile's nominal "
                                  "motor lines")
    add_force_argument(parser)
    add_view_arguments(parser, rate=False)  # serving paces itself (--rate above)
    declare_output(parser, "--serial-link", kind="link")


def _check(args: argparse.Namespace) -> None:
    from botlab.mbot.board import BOARD_RATE_HZ

    low, high = RATE_RANGE
    if args.firmware is not None:
        if args.serial_link is None:
            raise ValueError("--firmware serves the board image on its USB serial port: give --serial-link PATH "
                             "(--lcm: run the stock bridge on that port)")
        if args.mcap is not None or args.live is not None:
            raise ValueError("--firmware: --mcap and --live are not recorded for the board in the loop; record "
                             "the host's side (e.g. botlab step --link serial:PATH --mcap FILE)")
        args.rate = 1.0 if args.rate is None else args.rate
        if not (args.rate == math.inf or 0.0 < args.rate <= high):  # NaN too
            raise ValueError(f"--rate must be a number > 0 and at most {high:g}, or max, got {args.rate}")
    else:
        args.rate = 1.0 if args.rate is None else args.rate
    if args.firmware is None and not low <= args.rate <= high:  # NaN and inf too
        raise ValueError(f"--rate must be a finite number from {low:g} to {high:g} (docs/mbot.md), got {args.rate}")
    pass_s = 1.0 / BOARD_RATE_HZ  # a shorter serve would serve nothing (the longest: botlab.cli.bounds)
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration >= pass_s):
        raise ValueError(f"--duration must be a finite number of seconds, at least one board pass "
                         f"({pass_s:.3g} s), got {args.duration}")
    if args.lcm is not None and not args.lcm.strip():
        raise ValueError("--lcm: the URL is empty; name the bus, e.g. memq:// (in this process) or "
                         "udpm://239.255.76.67:7667?ttl=0 (the MBot's): serve has no default bus")


def board_calibration(args: argparse.Namespace, profile) -> tuple[object, dict]:
    """The served board's calibration (None: --uncalibrated) and what --json says
    of it: its source ("self", "file" or "none") and its motor lines."""
    if args.uncalibrated:
        return None, {"source": "none"}
    if args.calibration:
        from botlab.cli.commands._common import robot_and_calibration

        _, calibration = robot_and_calibration(args)
        return calibration, {"source": "file", "file": args.calibration, "lines": _lines(calibration)}
    from botlab.mbot.board_calibration import self_calibration

    calibration = self_calibration(profile, args.seed, meta={"source": "botlab serve: the board's own, made at start"})
    return calibration, {"source": "self", "lines": _lines(calibration)}


def _lines(calibration) -> dict:
    return {side: {direction: {"slope": fit.slope, "intercept": fit.intercept}
                   for direction, fit in directions.items()} for side, directions in calibration.lines.items()}


def _calibration_note(info: dict) -> str:
    if info["source"] == "none":
        return "the board is uncalibrated (--uncalibrated): its loops use the profile's nominal motor lines"
    lines = "; ".join(f"{side} {direction} duty = {fit['slope']:.4g} x speed {fit['intercept']:+.4g}"
                      for side, directions in info["lines"].items() for direction, fit in directions.items())
    where = (f"from {info['file']}" if info["source"] == "file" else
             "made by the board at start, as a stock MBot is calibrated once (--calibration FILE for another, "
             "--uncalibrated for none)")
    return f"the board's calibration, {where}: {lines}"


def _open(args: argparse.Namespace, profile, calibration):
    from botlab.mbot.serve import check_link_path, serve, serve_serial

    if args.serial_link is not None:
        try:
            check_link_path(args.serial_link)
        except ValueError as error:
            raise ValueError(f"--serial-link {error}") from None
        try:
            return serve_serial(args.serial_link, profile, args.seed, calibration=calibration), args.serial_link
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
    return (serve(lc, profile, args.seed, timesync="bridge", name=f"lcm {args.lcm}", calibration=calibration),
            f"lcm {args.lcm}")


def run(args: argparse.Namespace) -> dict:
    _check(args)
    try:
        profile = load_robot(args.robot)
    except ValueError as error:
        raise ValueError(f"--robot: {error}") from None
    if args.firmware is not None:
        return _run_firmware(args, profile)
    # --mcap, --live: every pass the board publishes; serve runs until it is stopped,
    # so a stop finishes the recording and keeps it
    view = view_session(args, paced=False, keep_on_stop=True)
    calibration, calibration_info = board_calibration(args, profile)
    served, where = _open(args, profile, calibration)
    try:
        if view is not None:
            from botlab.view.recorder import watch_board

            watch_board(view, served.board)
        print(f"serving {profile.name} on {where}", file=sys.stderr, flush=True)
        _print_notes(args, served, calibration_info)  # after the line a program waits for, which stays the first
        summary = _serve_to_the_end(args, served, lambda: served.run(args.duration, rate=args.rate),
                                    calibration_info)
    finally:
        served.close()
    if not args.json:
        sent = sum(summary["messages_sent"].values())
        print(f"{profile.name}: served {summary['sim_time_s']:g} s on {where}: {sent} messages sent, "
              f"{sum(summary['commands_received'].values())} commands, "
              f"{sum(summary['commands_refused'].values())} refused, {summary['watchdog_timeouts']} timeouts")
    return summary


def _serve_to_the_end(args: argparse.Namespace, served, serve, calibration_info: dict) -> dict:
    """Runs serve() until its duration or a stop; the summary of what was
    served (closing it first: a serve's last figures come as it stops).  On a
    Ctrl-C or SIGTERM --json still prints it, then the usual exit status."""
    try:
        serve()
    except KeyboardInterrupt:
        if args.json:
            served.close()
            _print_json({**served.summary(), "calibration": calibration_info})
        raise
    served.close()
    return {**served.summary(), "calibration": calibration_info}


def _run_firmware(args: argparse.Namespace, profile) -> dict:
    """The board image in the emulator, its pins on the simulated robot (--firmware)."""
    from botlab.board_emulator import EmulatorUnavailable
    from botlab.mbot.serve import check_link_path
    from botlab.mbot.serve_firmware import FirmwareServed

    try:
        check_link_path(args.serial_link)
    except ValueError as error:
        raise ValueError(f"--serial-link {error}") from None
    calibration, calibration_info = board_calibration(args, profile)
    try:
        served = FirmwareServed(args.serial_link, profile, args.seed, elf=args.firmware or None,
                                calibration=calibration, rate=args.rate, duration_s=args.duration)
    except EmulatorUnavailable as error:
        raise ValueError(f"--firmware: {error}") from None
    except ValueError as error:  # the image's manifest, its robot, the link path
        raise ValueError(f"--firmware: {error}") from None
    try:
        served.wait_ready()
        print(f"serving {profile.name} (firmware {served.version}) on {served.name}", file=sys.stderr, flush=True)
        for note in served.notes:
            print(f"botlab serve: note: {note}", file=sys.stderr, flush=True)
        print(f"botlab serve: note: {_calibration_note(calibration_info)} (in the emulated FRAM)", file=sys.stderr,
              flush=True)
        summary = _serve_to_the_end(args, served, served.run, calibration_info)
    finally:
        served.close()
    if not args.json:
        print(f"{profile.name}: served the firmware {summary['board_time_s']:g} s of board time on {served.name} "
              f"at {summary['achieved_rate']}x the wall clock, {summary['watchdog_resets']} watchdog resets",
              file=sys.stderr)
    return summary


def _print_notes(args: argparse.Namespace, served, calibration_info: dict) -> None:
    for note in served.notes:  # a stale link replaced
        print(f"botlab serve: note: {note}", file=sys.stderr, flush=True)
    print(f"botlab serve: note: {_calibration_note(calibration_info)}", file=sys.stderr, flush=True)
    if args.serial_link is not None and args.rate > RATE_MEASURED_WITH_A_HOST:
        print(f"botlab serve: note: --rate {args.rate:g} is faster than a host was measured to follow over the "
              f"link (up to {RATE_MEASURED_WITH_A_HOST:g}, docs/mbot.md)", file=sys.stderr, flush=True)


def _print_json(result: dict) -> None:
    from botlab.cli.app import _print_json as print_json

    print_json(result)
