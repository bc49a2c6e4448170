"""The lab: every experiment of the report on one robot (plus the comparison
across both shipped robots), collected into one report.

Sections in the report's order: calibration; open versus closed loop; frame
control; odometry; gyrodometry; square; comparison; maze; UMBmark.  A section
whose experiment is not built yet says so.  Progress goes to stderr.  The
experiments and their order are the registry's (experiments/registry.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from botlab.calibration.store import Calibration, calibration_to_toml
from botlab.experiments.calibrate.run import CalibrationRun
from botlab.experiments.registry import EXPERIMENTS, UMBMARK_NEEDS
from botlab.experiments.umbmark.run import UmbmarkRun, has_odometry_factors, run_umbmark
from botlab.report import RunData, Section, new_meta
from botlab.robot.profile import RobotProfile, load_profile, shipped_profiles
from botlab.robot.protocol import RobotFactory, TruthProbe


@dataclass
class LabContext:
    profile: RobotProfile
    factory: Callable[[RobotProfile], RobotFactory]  # profile -> robot factory
    seed: int
    calibration: Calibration | None = None  # given with --calibration: no calibration run
    calibrations: dict[str, Calibration] = field(default_factory=dict)
    calibration_runs: dict[str, CalibrationRun] = field(default_factory=dict)
    umbmark_runs: dict[str, UmbmarkRun] = field(default_factory=dict)
    link: str | None = None  # the link the lab drives its one robot on (None: the simulator)
    assume_polarity: bool = False  # calibrate without the gyro's polarity check (a board without an IMU)
    truth: TruthProbe | None = None  # on a link to a served simulator: its plant's truth (UMBmark's tape)

    def profiles(self) -> dict[str, RobotProfile]:
        """This robot's profile, then every other shipped one (the comparison's
        peers); on a link only this robot's: a link drives one robot."""
        profiles = {self.profile.name: self.profile}
        if self.link is not None:
            return profiles
        for name in shipped_profiles():
            if name not in profiles:
                profiles[name] = load_profile(name)
        return profiles

    def robot_factory(self, profile: RobotProfile | None = None) -> RobotFactory:
        return self.factory(profile or self.profile)

    def simulator_only(self, what: str) -> str | None:
        """Why `what` is not run on this lab's link (None: the lab simulates)."""
        if self.link is None:
            return None
        return f"Not run on {self.link}: {what}. `botlab lab` without --link runs it in the simulator."

    def umbmark_not_run(self) -> str | None:
        """Why UMBmark is not run (None: it is): on a link without a truth probe."""
        return None if self.truth is not None else self.simulator_only(UMBMARK_NEEDS)

    def umbmark(self, name: str, profile: RobotProfile) -> UmbmarkRun | None:
        """UMBmark on this robot, once (the maze needs its factors before the
        UMBmark section, which follows it in the report); the corrected
        calibration replaces the robot's.  None when the calibration already
        had odometry factors (given with --calibration)."""
        if name in self.umbmark_runs:
            return self.umbmark_runs[name]
        cal = self.calibrations.get(name)
        if cal is None:
            raise ValueError(f"UMBmark needs {name}'s wheel-speed calibration, and the calibration stage has none")
        if has_odometry_factors(cal) or self.umbmark_not_run():
            return None
        run = run_umbmark(self.robot_factory(profile), profile, cal, seed=self.seed, probe=self.truth)
        self.umbmark_runs[name] = run
        self.calibrations[name] = run.calibration
        return run


def run_lab(ctx: LabContext, command_line: list[str], progress: Callable[[str, int, int], None] | None = None
            ) -> tuple[RunData, dict[str, str]]:
    """Runs every stage; a failing stage becomes a 'failed' section, the others go on.
    Returns the run data and the extra files (the calibration) for the report directory."""
    durations: dict[str, float] = {}
    all_sections: list[Section] = []
    for index, experiment in enumerate(EXPERIMENTS):
        if progress:
            progress(experiment.title, index, len(EXPERIMENTS))
        start = time.perf_counter()
        try:
            all_sections.append(experiment.stage(ctx))
        except (ValueError, RuntimeError, ArithmeticError) as error:
            # one broken experiment must not cost the others: the page says what failed
            all_sections.append(experiment.failed(error))
        durations[experiment.key] = round(time.perf_counter() - start, 3)
    if progress:
        progress("done", len(EXPERIMENTS), len(EXPERIMENTS))
    meta = new_meta(ctx.profile.name, ctx.profile.path, ctx.seed, command_line, durations)
    extra = {}
    if ctx.profile.name in ctx.calibration_runs:
        extra["calibration.toml"] = calibration_to_toml(ctx.calibrations[ctx.profile.name])
    return RunData(meta, all_sections), extra
