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
    add_force_argument(parser)


def add_truth_argument(parser: argparse.ArgumentParser) -> None:
    """--truth SOCKET: a served simulator's plant in place of the tape measure (botlab.mbot.truth)."""
    parser.add_argument("--truth", metavar="SOCKET",
                        help="on a link to `botlab serve --serial-link PATH` (with or without --firmware): read "
                             "the true end positions from the served plant at SOCKET (PATH.truth, which the serve "
                             "names) in place of the tape measure (docs/mbot.md, \"The served plant's truth\")")


def truth_probe(args: argparse.Namespace):
    """The --truth socket's probe, answering (None without --truth); refused
    before the robot moves when no served plant answers there."""
    if not getattr(args, "truth", None):
        return None
    if (getattr(args, "link", "sim") or "sim") == "sim":
        raise ValueError("--truth reads a served simulator's plant beside its link: give --link serial:PATH "
                         "(the simulator, --link sim, has its own truth)")
    from botlab.mbot.truth import TruthProbe, TruthUnavailable

    probe = TruthProbe(args.truth)
    try:
        probe.read()
    except TruthUnavailable as error:
        raise ValueError(str(error)) from None
    return probe


def add_force_argument(parser: argparse.ArgumentParser) -> None:
    """--force: the one way past check_calibration_robot, for every command with --calibration."""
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


# --- outputs: every path a command writes, checked before anything runs -------------------

#: What an output flag names: a file (written whole at the end, botlab.atomic),
#: a directory (built aside and swapped in whole) or serve's symlink to its
#: pseudo-terminal.
OUTPUT_KINDS = ("file", "directory", "link")
#: Inputs an output may not overwrite (a --calibration written in place is
#: declared as the output's fallback, and allowed).
INPUT_FLAGS = (("robot", "--robot"), ("calibration", "--calibration"), ("measured", "--measured"),
               ("world", "--world"), ("maze", "--maze"), ("lcmlog", "--from-lcmlog"))


def declare_output(parser: argparse.ArgumentParser, flag: str, *, kind: str = "file",
                   fallback: str | None = None) -> None:
    """Lists `flag` among the command's outputs (parser default ``_outputs``):
    the CLI checks every one before the command runs (check_outputs).
    fallback: the flag written instead when `flag` is not given (a calibration
    updated in place: ``--calibration``)."""
    if kind not in OUTPUT_KINDS:
        raise ValueError(f"unknown output kind {kind!r}; valid: {', '.join(OUTPUT_KINDS)}")
    outputs = tuple(parser.get_default("_outputs") or ())
    parser.set_defaults(_outputs=outputs + ((flag, kind, fallback),))


def _dest(flag: str) -> str:
    return flag.lstrip("-").replace("-", "_")


def _given_outputs(args: argparse.Namespace) -> list[tuple[str, str, str, bool]]:
    """(flag, path, kind, in place of an input) of every output given."""
    given = []
    for flag, kind, fallback in getattr(args, "_outputs", ()):
        path, in_place = getattr(args, _dest(flag), None), False
        if path is None and fallback is not None:
            flag, path, in_place = fallback, getattr(args, _dest(fallback), None), True
        if path is not None:
            given.append((flag, str(path), kind, in_place))
    return given


def check_outputs(args: argparse.Namespace) -> None:
    """Refuses, before the command runs (before the robot moves), any output
    that could not be written: an empty path, a path that cannot be created,
    two outputs on one file (after symlinks), a file inside a directory that is
    replaced whole, an output on one of the command's input files.  Every
    message names the flag(s) and the path(s) as given."""
    given = _given_outputs(args)
    for flag, path, kind, _ in given:
        if not path.strip():
            noun = {"directory": "directory", "link": "path for the link"}.get(kind, "file name")
            raise ValueError(f"{flag}: the path is empty; give a {noun}")
        {"file": check_output_file, "directory": check_output_directory, "link": check_link_directory}[kind](
            path, flag)
    for i, (flag, path, kind, _) in enumerate(given):
        for other_flag, other_path, other_kind, _ in given[:i]:
            check_apart((other_flag, other_path, other_kind), (flag, path, kind))
    for dest, input_flag in INPUT_FLAGS:
        value = getattr(args, dest, None)
        if not isinstance(value, str) or not value or not os.path.isfile(value):
            continue
        for flag, path, kind, in_place in given:
            if in_place and flag == input_flag:
                continue
            if _same_file(value, path) and not (input_flag == "--calibration" and _rewrites_calibration(args, flag)):
                raise ValueError(f"{flag} {path}: is the {input_flag} file {value}, which this command reads; "
                                 f"give the output another path")


def _rewrites_calibration(args: argparse.Namespace, flag: str) -> bool:
    """--out FILE given the --calibration file itself, on a command that
    updates a calibration (its --out falls back to --calibration): in place."""
    return any(f == flag and fallback == "--calibration" for f, _kind, fallback in getattr(args, "_outputs", ()))


def _real(path: str) -> str:
    return os.path.realpath(path)


def _same_file(a: str, b: str) -> bool:
    if _real(a) == _real(b):
        return True
    try:
        return os.path.samefile(a, b)  # hard links, bind mounts
    except OSError:
        return False


def check_apart(first: tuple[str, str, str], second: tuple[str, str, str]) -> None:
    """(flag, path, kind) twice: two outputs of one command may not land on one file, nor one inside a
    directory output that is replaced whole (it would be swapped away)."""
    (flag_a, path_a, kind_a), (flag_b, path_b, kind_b) = first, second
    if _same_file(path_a, path_b):
        raise ValueError(f"{flag_b} {path_b} and {flag_a} {path_a} are the same file; give each output its own "
                         f"path")
    for (dir_flag, dir_path, dir_kind), (flag, path) in (((flag_a, path_a, kind_a), (flag_b, path_b)),
                                                          ((flag_b, path_b, kind_b), (flag_a, path_a))):
        if dir_kind == "directory" and _real(path).startswith(_real(dir_path).rstrip(os.sep) + os.sep):
            raise ValueError(f"{flag} {path}: is inside {dir_flag} {dir_path}, which is replaced whole at the end; "
                             f"put it outside that directory")


def _probe_directory(directory: Path, flag: str, path: str) -> None:
    """A file can be created in `directory`: tried, not guessed (as root,
    os.access says yes to /proc and to a read-only file system)."""
    import tempfile

    try:
        fd, name = tempfile.mkstemp(prefix=".botlab-check.", suffix=".tmp", dir=directory)
    except OSError as error:
        raise ValueError(f"{flag} {path}: cannot create a file in directory {str(directory)!r}: "
                         f"{error.strerror}") from None
    os.close(fd)
    os.unlink(name)


def check_output_file(path: str | None, flag: str) -> None:
    """Refuses, before anything runs, an output file that could not be written.
    A symlink is judged by the file it points to (botlab.atomic keeps the link);
    a device or FIFO is written through, so it needs only to be writable."""
    if path is None:
        return
    if not str(path).strip():
        raise ValueError(f"{flag}: the path is empty; give a file name")
    from botlab.atomic import output_target

    target = output_target(path)
    if target.is_dir():
        raise ValueError(f"{flag} {path}: is a directory; give a file name")
    if target.exists() and not target.is_file():  # a device, a FIFO: written through, never replaced
        if not os.access(target, os.W_OK):
            raise ValueError(f"{flag} {path}: {str(target)!r} is not writable")
        return
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"{flag} {path}: directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path}: directory {str(parent)!r} is not writable")
    if target.exists() and not os.access(target, os.W_OK):
        raise ValueError(f"{flag} {path}: the file exists and is not writable")
    _probe_directory(parent, flag, path)


def check_output_directory(path: str, flag: str) -> None:
    """Refuses, before anything runs, an output directory that could not be
    made: the nearest existing ancestor must be a writable directory."""
    if not str(path).strip():
        raise ValueError(f"{flag}: the path is empty; give a directory")
    from botlab.atomic import output_target

    target = Path(os.path.abspath(output_target(path)))
    if target.exists() and not target.is_dir():
        raise ValueError(f"{flag} {path}: exists and is not a directory")
    ancestor = target.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{flag} {path}: {str(ancestor)!r} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path}: directory {str(ancestor)!r} is not writable")
    _probe_directory(ancestor, flag, path)


def check_link_directory(path: str, flag: str) -> None:
    """serve's link: its directory exists and takes a new name (what may stand
    at the path itself is botlab.mbot.serve.check_link_path's rule)."""
    if not str(path).strip():
        raise ValueError(f"{flag}: the path is empty; give a path for the link")
    parent = Path(path).parent
    if not parent.is_dir():
        raise ValueError(f"{flag} {path}: directory {str(parent)!r} does not exist")
    _probe_directory(parent, flag, path)


def add_html_argument(parser: argparse.ArgumentParser) -> None:
    """--html FILE: the run's figures and metrics on the lab's page (docs/report.md)."""
    parser.add_argument("--html", metavar="FILE", default=None,
                        help="also write this run's figures and metrics as one offline HTML page, the lab "
                             "report's page (docs/report.md)")
    declare_output(parser, "--html")


def check_html_argument(args: argparse.Namespace) -> None:
    """Before the run: refuses an --html FILE that could not be written, and
    notes when the run starts (the page's run time)."""
    import time

    check_output_file(getattr(args, "html", None), "--html")
    args.html_started_s = time.perf_counter()


def write_html_page(args: argparse.Namespace, profile: "RobotProfile", sections: list) -> None:
    """After the run: --html FILE, the run's sections on the lab's page, written
    atomically by botlab.report.write_page (the one code path of every page)."""
    import time

    from botlab.report import new_meta, write_page

    started = getattr(args, "html_started_s", None)
    durations = {} if started is None or not sections else {sections[0].key: round(time.perf_counter() - started, 3)}
    meta = new_meta(profile.name, profile.path, args.seed, ["botlab", *sys.argv[1:]], durations)
    meta["title"] = f"botlab {args.command}: {profile.name}"
    try:
        path = write_page(args.html, sections, meta, standalone=True)
    except OSError as error:  # checked before the run, but the disk may have filled or the folder gone since
        raise ValueError(f"--html {args.html}: {error.strerror or error}") from None
    print(f"wrote {path}", file=sys.stderr)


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
    add_view_arguments(parser)


def factory_for(profile: "RobotProfile", args: argparse.Namespace | None = None) -> "RobotFactory":
    """The robots the command drives: the simulator, or a real MBot over
    args.link (opened now, failing within 3 s when no board answers; the
    CLI closes it, motors stopped, however the command ends).  With --mcap or
    --live its robots are recorded on the command's view (view_session)."""
    spec = getattr(args, "link", "sim") or "sim"
    board_control = bool(getattr(args, "board_control", False))
    view = view_session(args)  # before a link opens: a bad --mcap or a busy port fails first
    if spec == "sim":
        if board_control:
            raise ValueError("--board-control needs a real robot: --link serial:PATH or --link lcm[:URL]")
        from botlab.sim.robot import sim_robot_factory

        return _viewed(sim_robot_factory(profile), view)
    from botlab.mbot.link import Link, link_robot_factory, parse_link

    parse_link(spec)  # refuses a malformed --link before anything opens
    print(f"botlab: connecting to {spec} ...", file=sys.stderr, flush=True)
    link = Link.open(spec)
    print(f"botlab: connected to {link.name}", file=sys.stderr, flush=True)
    return _viewed(link_robot_factory(link, profile, board_control=board_control), view)


def _viewed(factory: "RobotFactory", view) -> "RobotFactory":
    return factory if view is None else view.wrap(factory)


def add_view_arguments(parser: argparse.ArgumentParser, *, rate: bool = True) -> None:
    """--mcap FILE, --live [PORT], --live-host HOST and (rate) --rate X: the run
    in Foxglove (docs/foxglove.md).  Parsing imports no SDK: botlab.view's
    package holds only the defaults."""
    from botlab.view import DEFAULT_HOST, DEFAULT_PORT

    group = parser.add_argument_group("Foxglove view (docs/foxglove.md)")
    group.add_argument("--mcap", metavar="FILE",
                       help="record the run for Foxglove: an MCAP file of frames, poses, the maze, trails, wheel "
                            "speeds, duties, body velocity, heading and phases, written when the command ends")
    group.add_argument("--live", nargs="?", type=_live_port, const=DEFAULT_PORT, default=None, metavar="PORT",
                       help=f"serve the run live to Foxglove (WebSocket) on PORT (default {DEFAULT_PORT}; 0: any "
                            f"free port) while the command runs"
                            + (", the robot's clock paced at real time (--rate)" if rate else ""))
    group.add_argument("--live-host", default=None, metavar="HOST",
                       help=f"with --live: the address it binds (default {DEFAULT_HOST}: this machine only; any "
                            "other address shows the run to its network, with a warning)")
    declare_output(parser, "--mcap")
    if rate:
        group.add_argument("--rate", type=float, default=None, metavar="X",
                           help="with --live: the robot's clock runs X times faster than real time, X > 0 "
                                "(default 1; inf: as fast as it computes)")


def _live_port(text: str) -> int:
    try:
        port = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port number 0-65535 (0: any free port), got {port}")
    return port


def view_session(args: argparse.Namespace | None, *, paced: bool = True, keep_on_stop: bool = False):
    """The command's Foxglove view (--mcap, --live): opened on first use, shared
    by every robot the command makes, None without those flags.  The CLI closes
    it however the command ends (botlab.view.recorder.close_open_sessions).
    paced: the view paces the robot's clock (--rate); False where the command
    paces itself (botlab serve).  keep_on_stop: the --mcap file is finished and
    kept when the command is stopped (botlab serve, which runs until it is)."""
    if args is None:
        return None
    session = getattr(args, "_view_session", None)
    if session is not None:
        return session
    mcap, live = getattr(args, "mcap", None), getattr(args, "live", None)
    rate = getattr(args, "rate", None) if paced else None
    if rate is not None and live is None:
        raise ValueError("--rate paces the live view: give --live too")
    if rate is not None and not rate > 0.0:  # NaN too
        raise ValueError(f"--rate must be > 0, got {rate}")
    live_host = getattr(args, "live_host", None)
    if live_host is not None and live is None:  # the rule of --rate: a flag of --live needs --live
        raise ValueError("--live-host is the address --live binds: give --live too")
    if live_host == "":
        raise ValueError("--live-host: empty; give an address (default 127.0.0.1)")
    if not mcap and live is None:
        return None
    check_output_file(mcap, "--mcap")
    from botlab.view import DEFAULT_HOST
    from botlab.view.recorder import ViewSession

    metadata = {"command": str(getattr(args, "command", "")), "robot": str(getattr(args, "robot", "")),
                "seed": str(getattr(args, "seed", ""))}
    try:
        session = ViewSession(mcap_path=mcap or None, live_port=live,
                              live_host=live_host or DEFAULT_HOST,
                              rate=(1.0 if rate is None else rate) if paced else None, metadata=metadata,
                              keep_on_stop=keep_on_stop)
    except OSError as error:
        if not mcap or error.errno is None:
            raise
        raise ValueError(f"--mcap {mcap}: {error.strerror}") from None
    args._view_session = session
    return session


def view_note(args: argparse.Namespace | None, level: str, text: str) -> None:
    """A phase or a warning on the command's Foxglove view, if it has one."""
    session = getattr(args, "_view_session", None) if args is not None else None
    if session is not None:
        session.log(level, text)


@contextmanager
def progress(description: str, enabled: bool = True, view=None) -> Iterator[Callable[[str, int, int], None]]:
    """A rich progress bar on stderr; yields update(step_title, done, total).
    view: the command's Foxglove view (view_session), which logs each step as a phase."""
    if not enabled or not sys.stderr.isatty():
        def plain(title: str, done: int, total: int) -> None:
            print(f"[{done}/{total}] {title}", file=sys.stderr, flush=True)
        yield _logged(plain, view, description)
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    # stderr: with --json, stdout carries exactly one JSON object
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), console=Console(stderr=True)) as bar:
        task = bar.add_task(description, total=1)

        def update(title: str, done: int, total: int) -> None:
            bar.update(task, description=f"{description}: {title}", completed=done, total=total)
        yield _logged(update, view, description)


def _logged(update: Callable[[str, int, int], None], view, description: str) -> Callable[[str, int, int], None]:
    if view is None:
        return update

    def both(title: str, done: int, total: int) -> None:
        view.log("info", f"{description}: {title} ({done}/{total})")
        update(title, done, total)
    return both
