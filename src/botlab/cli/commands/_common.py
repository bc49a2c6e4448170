"""What the experiment subcommands share: the robot, the calibration, progress.

Parsing the command line imports this module and every command's configure():
nothing here (or there) may import numpy, matplotlib or the experiments at the
top level; they are imported inside the functions that run a command."""

from __future__ import annotations

import argparse
import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterator

if TYPE_CHECKING:
    from botlab.calibration.store import Calibration
    from botlab.robot.profile import RobotProfile
    from botlab.robot.protocol import RobotFactory


def add_calibration_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--calibration", metavar="FILE",
                        help="calibration file from `botlab calibrate` (default: the profile's uncalibrated lines)")
    parser.add_argument("--force", action="store_true",
                        help="use a --calibration made on another robot than --robot (refused otherwise)")


def add_terrain_argument(parser: argparse.ArgumentParser) -> None:
    from botlab.core.enums import TERRAINS
    from botlab.names import add_choice_argument

    add_choice_argument(parser, "--terrain", TERRAINS, default="mat", help="floor under the robot (default: mat)")


def load_robot(name_or_path: str) -> "RobotProfile":
    """The --robot profile; a calibration file given there is told where it goes."""
    from botlab.robot.profile import load_profile
    from botlab.tomlkeys import WrongFileKind

    try:
        return load_profile(name_or_path)
    except WrongFileKind as error:
        raise WrongFileKind(error.path, error.kind, f"{error.reason} (a calibration goes to --calibration)") from None


def load_calibration_file(path: str) -> "Calibration":
    """The --calibration file; a profile given there is told where it goes."""
    from botlab.calibration.store import load_calibration
    from botlab.tomlkeys import WrongFileKind

    try:
        return load_calibration(path)
    except WrongFileKind as error:
        raise WrongFileKind(error.path, error.kind, f"{error.reason} (a profile goes to --robot)") from None


def robot_and_calibration(args: argparse.Namespace) -> "tuple[RobotProfile, Calibration | None]":
    """The profile, and the calibration checked to be this robot's (unless --force)."""
    profile = load_robot(args.robot)
    path = getattr(args, "calibration", None)
    if not path:
        return profile, None
    calibration = load_calibration_file(path)
    check_calibration_robot(calibration, profile, path, force=getattr(args, "force", False))
    return profile, calibration


def check_calibration_robot(calibration: "Calibration", profile: "RobotProfile", path: str, *, force: bool) -> None:
    """Each robot's motors differ (the report's MBot #26 and #105 by up to
    10 % in slope): another robot's lines make every controller worse."""
    made_on = calibration.meta.get("robot")
    if made_on is None or made_on == profile.name:
        return
    if force:
        print(f"botlab: warning: {path} was made on robot {made_on!r}, used on {profile.name!r} (--force)",
              file=sys.stderr)
        return
    raise ValueError(f"{path}: this calibration was made on robot {made_on!r} but --robot is {profile.name!r}; "
                     f"each robot's motors differ, so calibrate this one (botlab calibrate --robot {profile.name} "
                     f"--out FILE) or pass --force to use it anyway")


def check_output_file(path: str | None, flag: str) -> None:
    """Refuses, before anything runs, an output file that could not be written."""
    if not path:
        return
    target = Path(path)
    if target.is_dir():
        raise ValueError(f"{flag} {path}: is a directory; give a file name")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"{flag} {path}: directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path}: directory {str(parent)!r} is not writable")
    if target.exists() and not os.access(target, os.W_OK):
        raise ValueError(f"{flag} {path}: the file exists and is not writable")


def check_output_directory(path: str, flag: str) -> None:
    """Refuses, before anything runs, an output directory that could not be
    made: the nearest existing ancestor must be a writable directory."""
    target = Path(os.path.abspath(path))
    if target.exists() and not target.is_dir():
        raise ValueError(f"{flag} {path}: exists and is not a directory")
    ancestor = target.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{flag} {path}: {str(ancestor)!r} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path}: directory {str(ancestor)!r} is not writable")


def add_link_arguments(parser: argparse.ArgumentParser) -> None:
    """--link and --board-control: which robot the command drives (docs/mbot.md)."""
    parser.add_argument("--link", default="sim", metavar="sim|serial:PATH|lcm[:URL]",
                        help="the robot driven: sim (the simulator, default); serial:PATH, a real MBot's board "
                             "(or `botlab serve`) on its port, botlab speaking the frames in place of "
                             "lcm_serial_server; lcm[:URL], through the stock bridge on the robot's LCM bus "
                             "(default URL the MBot's). --robot still names the profile")
    parser.add_argument("--board-control", action="store_true",
                        help="on a link: send velocity commands and let the board's firmware control, "
                             "instead of botlab's core on the host commanding the duties")


def factory_for(profile: "RobotProfile", args: argparse.Namespace | None = None) -> "RobotFactory":
    """The robots the command drives: the simulator, or a real MBot over
    args.link (opened now, failing within 3 s when no board answers; the
    CLI closes it, motors stopped, however the command ends)."""
    spec = getattr(args, "link", "sim") or "sim"
    board_control = bool(getattr(args, "board_control", False))
    if spec == "sim":
        if board_control:
            raise ValueError("--board-control needs a real robot: --link serial:PATH or --link lcm[:URL]")
        from botlab.sim.robot import sim_robot_factory

        return sim_robot_factory(profile)
    from botlab.mbot.link import Link, link_robot_factory, parse_link

    parse_link(spec)  # refuses a malformed --link before anything opens
    print(f"botlab: connecting to {spec} ...", file=sys.stderr, flush=True)
    link = Link.open(spec)
    print(f"botlab: connected to {link.name}", file=sys.stderr, flush=True)
    return link_robot_factory(link, profile, board_control=board_control)


@contextmanager
def progress(description: str, enabled: bool = True) -> Iterator[Callable[[str, int, int], None]]:
    """A rich progress bar on stderr; yields update(step_title, done, total)."""
    if not enabled or not sys.stderr.isatty():
        def plain(title: str, done: int, total: int) -> None:
            print(f"[{done}/{total}] {title}", file=sys.stderr, flush=True)
        yield plain
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    # stderr: with --json, stdout carries exactly one JSON object
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), console=Console(stderr=True)) as bar:
        task = bar.add_task(description, total=1)

        def update(title: str, done: int, total: int) -> None:
            bar.update(task, description=f"{description}: {title}", completed=done, total=total)
        yield update
