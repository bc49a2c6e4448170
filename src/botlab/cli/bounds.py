"""The bounds of every count and duration argument, declared once.

Each command's counts (--runs, --plants, ...) and durations (--duration,
--timeout, ...) have a documented bound, so that no command starts work it
cannot finish in a stated time: a value past it is refused before anything
runs (exit 2), naming the flag, the bound and why.  Within the bounds, a run
that would take more than NOTICE_S of wall time says so first on stderr
(``this will take about N s``): on a robot over a link a command takes its
robot time, in the simulator that time over SIM_SPEEDUP.  docs/reliability.md
("Bounded runs") lists every bound with the time its maximum takes here.

Parsing imports nothing heavy: the estimates import the experiments' own
figures only when a command runs.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass
from typing import Callable

# A run estimated above this many seconds of wall time is announced first.
NOTICE_S = 30.0
# The simulator runs whole experiments at 10,000-22,700x real time on this
# 2-core machine (docs/simulator.md); a loaded one at half that.  The
# estimates take the slower figure, so they err on the long side.
SIM_SPEEDUP = 5000.0
# Monte Carlo plants evaluated per second and worker (docs/tuning.md: 794 with
# one worker, quiet; 110-200 while loaded, the identification included), for tune's estimate.
TUNE_PLANTS_PER_S = 200.0
TUNE_NOMINAL_EVALUATION_S = 0.02   # one gain set on the nominal plant only


@dataclass(frozen=True)
class Bound:
    """The bound of one flag of one command."""

    flag: str
    limit: float
    unit: str
    why: str
    lower: bool = False     # a step size, whose count is its inverse: a lower bound

    @property
    def dest(self) -> str:
        return self.flag.lstrip("-").replace("-", "_")

    @property
    def text(self) -> str:
        side = "at least" if self.lower else "at most"
        return f"{side} {self.limit:g}{' ' + self.unit if self.unit else ''}"

    def refusal(self, value: float) -> str | None:
        if value is None or isinstance(value, str) or math.isnan(value):
            return None  # a missing value, a word or NaN: the command's own check says what is wrong
        if (value < self.limit) if self.lower else (value > self.limit):
            return f"{self.flag} {value:g}: must be {self.text} ({self.why})"
        return None


BOUNDS: dict[str, tuple[Bound, ...]] = {
    "step": (Bound("--duration", 60.0, "s", "a step settles within a second; 60 s is 30 m of driving at "
                                            "0.5 m/s, twice over for the open-loop test"),),
    "sim": (Bound("--duration", 3600.0, "s", "an hour of sim time, longer than a battery lasts; its log is "
                                             "75 MB at 50 Hz"),),
    "demo": (Bound("--duration", 600.0, "s", "ten minutes of a wheel-speed step, stepped from Python"),),
    "square": (Bound("--side", 20.0, "m", "larger than any lab floor"),
               Bound("--speed", 0.05, "m/s", "slower legs last longer than the square is worth", lower=True)),
    "umbmark": (Bound("--side", 20.0, "m", "larger than any lab floor (Borenstein's square is 4 m)"),
                Bound("--straight", 20.0, "m", "larger than any lab floor"),
                Bound("--runs", 100, "", "20 times Borenstein's 5 runs per direction")),
    "maze": (Bound("--timeout", 1800.0, "s", "half an hour; a shipped maze takes under a minute"),),
    "calibrate": (Bound("--step-time", 10.0, "s", "a wheel settles within a second of a duty step"),
                  Bound("--duty-step", 0.01, "", "101 duty levels per sweep: finer than the board's PWM "
                                                 "resolution helps no fit", lower=True)),
    "tune": (Bound("--plants", 2000, "", "ten times the default Monte Carlo set"),
             Bound("--max-evaluations", 500, "", "Nelder-Mead converges on 3-4 gains within 60-200")),
    "serve": (Bound("--duration", 86400.0, "s", "a day of sim time"),),
}


def document(parser: argparse.ArgumentParser, command: str) -> None:
    """Appends each bound to its flag's --help."""
    for bound in BOUNDS.get(command, ()):
        for action in parser._actions:  # argparse keeps no public list of a parser's options
            if bound.flag in action.option_strings and action.help:
                action.help = f"{action.help}; {bound.text}"


def check(args: argparse.Namespace) -> None:
    """Refuses, before anything runs, a value past its flag's bound."""
    for bound in BOUNDS.get(getattr(args, "command", ""), ()):
        reason = bound.refusal(getattr(args, bound.dest, None))
        if reason is not None:
            raise ValueError(reason)


def announce(args: argparse.Namespace) -> float | None:
    """Prints the run's wall-time estimate on stderr when it passes NOTICE_S;
    returns the estimate (None for a command without one)."""
    estimate = _ESTIMATES.get(getattr(args, "command", ""))
    if estimate is None:
        return None
    try:
        seconds = estimate(args)
    except (TypeError, ValueError, ArithmeticError):
        return None  # an argument the command itself refuses, with its own message
    if seconds is not None and math.isfinite(seconds) and seconds > NOTICE_S:
        where = "on the robot" if _on_link(args) else \
            "paced for --live" if getattr(args, "live", None) is not None else "in the simulator"
        print(f"botlab {args.command}: this will take about {_duration(seconds)} {where}", file=sys.stderr,
              flush=True)
    return seconds


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _on_link(args: argparse.Namespace) -> bool:
    return (getattr(args, "link", "sim") or "sim") != "sim"


def _wall(args: argparse.Namespace, robot_s: float) -> float:
    """A robot over a link runs in real time; the simulator SIM_SPEEDUP
    faster, or paced at --rate (default 1) when --live shows it."""
    if _on_link(args):
        return robot_s
    if getattr(args, "live", None) is not None:
        rate = getattr(args, "rate", None) or 1.0
        return robot_s / min(rate, SIM_SPEEDUP)
    return robot_s / SIM_SPEEDUP


def _calibration_s(args: argparse.Namespace, duty_step: float = 0.05, step_s: float = 0.5) -> float:
    from botlab.experiments.calibrate.run import calibration_duration_s

    return calibration_duration_s(duty_step, step_s, 2)


def _square_legs_s(side_m: float, speed_m_s: float, turn_rate_rad_s: float = 1.0) -> float:
    """Four legs and four quarter turns, each with a second to settle."""
    return 4.0 * (side_m / speed_m_s + (math.pi / 2) / turn_rate_rad_s + 2.0)


def _step(args) -> float:
    legs = 2.0 if args.controller == "open-loop" else 1.0
    return _wall(args, legs * args.duration + 1.0)


def _square(args) -> float:
    return _wall(args, _square_legs_s(args.side, args.speed))


def _umbmark(args) -> float:
    from botlab.experiments.umbmark.options import SPEED_M_S

    straight_m = args.straight or args.side
    # the test before and after the corrections, each after the straight run
    test_s = straight_m / SPEED_M_S + 2 * args.runs * _square_legs_s(args.side, SPEED_M_S)
    calibration_s = 0.0 if args.calibration else _calibration_s(args)
    return _wall(args, calibration_s + 2 * test_s)


def _calibrate(args) -> float:
    return _wall(args, _calibration_s(args, args.duty_step, args.step_time))


def _tune(args) -> float:
    if not args.robust:
        return TUNE_NOMINAL_EVALUATION_S * args.max_evaluations
    cores = os.cpu_count() or 1
    workers = max(1, min(args.workers or cores, cores))  # more workers than cores run no faster
    return (args.plants + 1) * args.max_evaluations / (TUNE_PLANTS_PER_S * workers)


def _serve(args) -> float | None:
    return None if args.duration is None else args.duration / args.rate


_ESTIMATES: dict[str, Callable[[argparse.Namespace], float | None]] = {
    "step": _step, "sim": lambda args: _wall(args, args.duration), "square": _square, "umbmark": _umbmark,
    "maze": lambda args: _wall(args, args.timeout), "calibrate": _calibrate, "tune": _tune, "serve": _serve,
}
