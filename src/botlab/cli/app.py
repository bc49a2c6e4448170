"""The ``botlab`` command line.

Every subcommand has --help; experiment subcommands take --robot, --seed and
--json (exactly one JSON object on stdout; progress and logs go to stderr).

Exit status: 0 done; 1 the experiment ran but did not reach its goal (a maze
not completed, a lab section failed; the JSON is still printed); 2 refused
(bad input, nothing run or written); 130 interrupted (Ctrl-C), 143
terminated (SIGTERM): nothing half-written is kept.
"""

from __future__ import annotations

import _thread
import argparse
import importlib
import json
import math
import os
import signal
import sys
import time
from types import ModuleType
from typing import Any, Sequence

from botlab.cli import bounds
from botlab.cli.commands import COMMAND_MODULES
from botlab.cli.commands._common import check_outputs
from botlab.errors import ExperimentFailed

# Seeds index every random stream and are offset per run (seed + 1, ...):
# the upper bound leaves room for the offsets below the C core's 2^64.
MAX_SEED = 2**63 - 1


def _commands() -> list[ModuleType]:
    return [importlib.import_module(f"botlab.cli.commands.{name}") for name in COMMAND_MODULES]


def seed_type(text: str) -> int:
    try:
        seed = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 0 <= seed <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be in [0, 2^63 - 1], got {seed}")
    return seed


def add_experiment_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", default="mbot-105",
                        help="a shipped profile name (mbot-105, mbot-26) or a path to a profile .toml (default: mbot-105)")
    parser.add_argument("--seed", type=seed_type, default=1,
                        help="seed of every random source, 0 to 2^63 - 1 (default: 1)")
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def _help_text(text: str) -> str:
    """argparse %-formats help strings: a literal % must be doubled."""
    return text.replace("%", "%%")


class _VersionAction(argparse.Action):
    """--version: prints what `botlab version` prints, and exits 0.  Not
    argparse's "version" action: that needs the text when the parser is built,
    and looking the version up costs every command's start-up."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="print botlab's version (as `botlab version`) and exit")

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        from botlab.cli.commands.version import version_line

        print(version_line())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="botlab",
        description="Motion control and odometry for MBot-class robots, on a simulator that runs the firmware's code.",
        epilog="`botlab COMMAND --help` shows a command's options.  Start with: botlab lab --out report",
    )
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _commands():
        command = sub.add_parser(module.NAME, help=_help_text(module.HELP), description=module.__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
        if getattr(module, "EXPERIMENT", True):
            add_experiment_arguments(command)
        module.configure(command)
        bounds.document(command, module.NAME)
        command.set_defaults(_module=module)
    return parser


def _jsonable(value: Any) -> Any:
    """JSON has no NaN: a metric that is undefined becomes null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return _jsonable(value.item())
    return value


class _Stop(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the same clean-up, another exit status."""


# How long the clean-up after a signal may take before the process exits
# anyway (docs/reliability.md, "Signals"): it takes under 0.5 s here (worker
# pools are killed, not waited for); past this, something is stuck.
STOP_DEADLINE_S = 5.0


def _install_stop_handlers() -> None:
    """The first Ctrl-C or SIGTERM stops the command; any later one is
    ignored, so that the clean-up it started (temporary files removed, the
    old report left in place) is never cut short by a traceback.  If the
    clean-up has not ended STOP_DEADLINE_S later, the process exits then
    with the same status."""
    def stop(signum: int, _frame) -> None:
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)
        status = 130 if signum == signal.SIGINT else 143
        # A thread of its own, not a timer signal (which any thread may take,
        # leaving the main one asleep), and started by _thread, not threading,
        # whose locks this handler may have interrupted the main thread holding.
        try:
            _thread.start_new_thread(_give_up_after, (STOP_DEADLINE_S, status))
        except RuntimeError:  # the interpreter is already shutting down: it ends anyway
            pass
        raise (KeyboardInterrupt if signum == signal.SIGINT else _Stop)()
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)


def _give_up_after(deadline_s: float, status: int) -> None:
    time.sleep(deadline_s)
    # something is stuck: no Python-level clean-up is safe any more; one write, then out
    os.write(2, f"botlab: the clean-up took over {deadline_s:g} s; exiting now\n".encode())
    os._exit(status)


def _print_json(result: Any) -> None:
    json.dump(_jsonable(result if result is not None else {}), sys.stdout, allow_nan=False)
    sys.stdout.write("\n")
    sys.stdout.flush()


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if argv is None:  # the real command line, not a test calling main()
        _install_stop_handlers()
    link = sys.modules.get("botlab.mbot.link")
    if link is not None:  # a link opened before this command (by a script calling main()) is not its
        link.forget_opened_losses()
    try:
        try:
            check_outputs(args)  # every output path of the command, before it runs (before a robot moves)
            bounds.check(args)     # a count or duration past its bound: refused before anything runs
            bounds.announce(args)  # a long run says how long first
            result = _link_report(args._module.run(args))
        except ExperimentFailed as failure:
            failure.result = _link_report(failure.result)
            if getattr(args, "json", False):
                _print_json(failure.result)
            print(f"botlab {args.command}: {failure}", file=sys.stderr)
            return 1
        except (ValueError, OSError, RuntimeError) as error:
            print(f"botlab {args.command}: error: {error}", file=sys.stderr)
            return 2
        if getattr(args, "json", False):
            _print_json(result)
        return 0
    except _Stop:
        print(f"botlab: terminated; {_kept(_close_views(keep=False))}", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"botlab: interrupted; {_kept(_close_views(keep=False))}", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # stdout closed early (`botlab ... | head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        # a real robot is left stopped however the command ended (docs/mbot.md)
        link = sys.modules.get("botlab.mbot.link")
        if link is not None:
            link.close_open_links()
        _close_views(keep=True)


def _link_report(result: Any) -> Any:
    """A command that drove a robot over the MBot link says what the link lost
    (a warning past a stated fraction, the `link` object of --json: docs/mbot.md,
    "Lost frames").  A no-op unless a link was opened."""
    link = sys.modules.get("botlab.mbot.link")
    return result if link is None else link.report_losses(result)


def _close_views(keep: bool) -> list:
    """Finishes the command's Foxglove views (docs/foxglove.md): the --mcap file
    renamed into place (keep) or removed (a stopped command keeps nothing but
    serve's recording, whose end is a stop), the --live server stopped.  A
    no-op unless a view was opened.  Returns the files written."""
    recorder = sys.modules.get("botlab.view.recorder")
    return recorder.close_open_sessions(keep=keep) if recorder is not None else []


def _kept(written: list) -> str:
    """What a stopped command kept: nothing partial; a recording finished at the stop."""
    if not written:
        return "no partial output was kept"
    return f"{', '.join(map(str, written))} finished at the stop and kept; no other output was kept"

