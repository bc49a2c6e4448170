"""Every experiment of the lab, registered once, in the report's order.

An ``Experiment`` is the section key (the report's and metrics.json's id), the
title, how the lab runs it (``run(ctx) -> results``, over the lab's robots)
and how its results become the report section (``section(experiment, ctx,
results) -> Section``).  Each experiment's own run and section live side by
side in its folder (``experiments/<name>/run.py``, ``section.py``); what is
here is only the lab's use of them.  The lab (``experiments/lab.py``)
iterates ``EXPERIMENTS``; everything else that needs a key or a title takes
it from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable

from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.calibrate.section import calibration_section
from botlab.experiments.compare.run import run_comparison
from botlab.experiments.compare.section import comparison_section
from botlab.experiments.gyro.run import run_scenarios
from botlab.experiments.gyro.section import gyrodometry_section
from botlab.experiments.maze.run import run_maze
from botlab.experiments.maze.section import maze_section
from botlab.experiments.maze.world import load_maze, shipped_worlds
from botlab.experiments.odometry_check.run import run_odometry_check
from botlab.experiments.odometry_check.section import odometry_section
from botlab.experiments.square.run import run_square
from botlab.experiments.square.section import square_section
from botlab.experiments.step.run import REPORT_ANGULAR_STEPS, REPORT_LINEAR_STEPS, run_step
from botlab.experiments.step.section import frame_section, open_closed_section
from botlab.experiments.tuning.run import run_tuning
from botlab.experiments.tuning.section import tuning_section
from botlab.experiments.umbmark.run import true_corrections
from botlab.experiments.umbmark.section import umbmark_section
from botlab.report import Section

if TYPE_CHECKING:
    from botlab.experiments.lab import LabContext


@dataclass(frozen=True)
class Experiment:
    key: str
    title: str
    run: Callable[[LabContext], Any]
    section: Callable[[Experiment, LabContext, Any], Section]

    def stage(self, ctx: LabContext) -> Section:
        """Runs the experiment and renders its section."""
        return self.section(self, ctx, self.run(ctx))

    def not_built(self, why: str = "") -> Section:
        return Section.not_built(self.key, self.title, why)

    def not_run(self, why: str) -> Section:
        return Section.not_run(self.key, self.title, why)

    def failed(self, error: BaseException) -> Section:
        return Section.failed(self.key, self.title, error)


# ---------------------------------------------------------------- how the lab runs each one

def _calibrate(ctx: LabContext) -> dict:
    for name, profile in ctx.profiles().items():
        if name == ctx.profile.name and ctx.calibration is not None:
            ctx.calibrations[name] = ctx.calibration
            continue
        run = run_calibration(ctx.robot_factory(profile), profile, seed=ctx.seed,
                              assume_polarity=ctx.assume_polarity)
        ctx.calibration_runs[name] = run
        ctx.calibrations[name] = run.calibration
    return ctx.calibration_runs


def _calibrate_section(experiment: Experiment, ctx: LabContext, runs: dict) -> Section:
    if not runs:
        return experiment.not_built("A calibration was given to the lab; no sweep was run.")
    profiles = ctx.profiles()
    return calibration_section(experiment, runs, {name: profiles[name].plant_motors for name in runs})


def _open_closed(ctx: LabContext) -> tuple:
    cal = ctx.calibrations.get(ctx.profile.name)
    factory = ctx.robot_factory()
    open_loop = run_step(factory, ctx.profile, "open-loop", vx_m_s=0.5, duration_s=2.0, seed=ctx.seed, calibration=cal)
    # the same open loop on the profile's generic, uncalibrated lines: the offset the report saw
    uncalibrated = run_step(factory, ctx.profile, "open-loop", vx_m_s=0.5, duration_s=2.0, seed=ctx.seed)
    wheel_pid = run_step(factory, ctx.profile, "wheel-pid", vx_m_s=0.5, duration_s=2.0, seed=ctx.seed, calibration=cal)
    return open_loop, wheel_pid, uncalibrated


def _frame(ctx: LabContext) -> list:
    cal = ctx.calibrations.get(ctx.profile.name)
    factory = ctx.robot_factory()
    results = []
    for controller in ("frame-simple", "frame-advanced"):
        for v, duration in REPORT_LINEAR_STEPS:
            results.append(run_step(factory, ctx.profile, controller, vx_m_s=v, duration_s=duration,
                                    seed=ctx.seed, calibration=cal))
        for w, duration in REPORT_ANGULAR_STEPS:
            results.append(run_step(factory, ctx.profile, controller, wz_rad_s=w, duration_s=duration,
                                    seed=ctx.seed, calibration=cal))
    return results


def _odometry(ctx: LabContext) -> list:
    return run_odometry_check(ctx.robot_factory(), ctx.profile, seed=ctx.seed,
                              calibration=ctx.calibrations.get(ctx.profile.name))


# What a link cannot do: the sections that need the simulator's own controls.
_GYRO_NEEDS = "its scenarios inject IMU faults, slip and a hand turn, which only the simulator can"
_COMPARISON_NEEDS = "it drives every shipped robot, on mat and on sand, and a link drives one robot on its floor"
#: Why UMBmark is not run on a link: its end positions are measured, not known.
UMBMARK_NEEDS = ("UMBmark needs each run's true end position, which only the simulator knows; on a robot, "
                 "`botlab umbmark --link ... --measured FILE` takes the tape-measured ones, and on a served "
                 "simulator `--truth PATH.truth` reads its plant's")
_TUNING_NEEDS = ("the lab tunes in the simulator, robustly over every shipped robot; `botlab tune --link` tunes "
                 "the robot on the link by measurement")


def _gyrodometry(ctx: LabContext) -> dict | None:
    if ctx.simulator_only(_GYRO_NEEDS):
        return None
    # the scenarios of docs/gyrodometry.md, three estimators each: about 2 s
    return run_scenarios(ctx.robot_factory(), ctx.profile, seed=ctx.seed,
                         calibration=ctx.calibrations.get(ctx.profile.name))


def _gyrodometry_section(experiment: Experiment, ctx: LabContext, results: dict | None) -> Section:
    if results is None:
        return experiment.not_run(ctx.simulator_only(_GYRO_NEEDS) or "")
    return gyrodometry_section(experiment, results, ctx.profile.name, ctx.profile.control.gyro_threshold_rate_rad_s,
                               ctx.profile.dt_s)


def _square(ctx: LabContext):
    return run_square(ctx.robot_factory(), ctx.profile, side_m=1.0, seed=ctx.seed,
                      calibration=ctx.calibrations.get(ctx.profile.name))


def _comparison(ctx: LabContext) -> list | None:
    if ctx.simulator_only(_COMPARISON_NEEDS):
        return None
    profiles = ctx.profiles()
    factories = {name: ctx.robot_factory(p) for name, p in profiles.items()}
    return run_comparison(factories, profiles, ctx.calibrations, seed=ctx.seed)


def _maze(ctx: LabContext) -> tuple[list, list[str]]:
    results, notes = [], []
    for name, profile in ctx.profiles().items():
        factory = ctx.robot_factory(profile)
        # the follower steers by odometry: it needs UMBmark's factors (docs/maze.md)
        if ctx.umbmark(name, profile) is not None:
            o = ctx.calibrations[name].odometry
            notes.append(f"{name}: odometry corrected by the UMBmark section's factors: left radius "
                         f"{o.left_radius_factor:.5f}, right {o.right_radius_factor:.5f}, base "
                         f"{o.wheel_base_factor:.5f}, distance scale {o.distance_scale:.5f}.")
        if ctx.umbmark_not_run():
            notes.append(f"{name}: odometry as calibrated, not corrected: {UMBMARK_NEEDS}.")
        cal = ctx.calibrations.get(name)
        for world in shipped_worlds():
            maze = load_maze(world)
            for controller in ("turn-drive", "pursuit"):
                for speed in ("slow", "fast"):
                    results.append(run_maze(factory, profile, maze, controller, speed, seed=ctx.seed,
                                            calibration=cal))
    return results, notes


def _maze_section(experiment: Experiment, ctx: LabContext, results: tuple[list, list[str]]) -> Section:
    runs, notes = results
    return maze_section(experiment, runs, figure_robot=ctx.profile.name, calibration_notes=notes)


def _umbmark(ctx: LabContext) -> tuple[list, dict]:
    # Borenstein's standard test (4 m, 5 runs each way) on every shipped robot: ~6 s each
    runs, truths = [], {}
    for name, profile in ctx.profiles().items():
        run = ctx.umbmark(name, profile)
        if run is None:
            continue
        runs.append(run)
        truths[name] = true_corrections(profile, run.factors_before)
    return runs, truths


def _umbmark_section(experiment: Experiment, ctx: LabContext, results: tuple[list, dict]) -> Section:
    runs, truths = results
    if not runs and ctx.umbmark_not_run():
        return experiment.not_run(ctx.umbmark_not_run() or "")
    if not runs:
        return experiment.not_built("The calibrations given already carry odometry factors: no UMBmark test was run.")
    return umbmark_section(experiment, runs, truths)


def _comparison_section(experiment: Experiment, ctx: LabContext, rows: list | None) -> Section:
    if rows is None:
        return experiment.not_run(ctx.simulator_only(_COMPARISON_NEEDS) or "")
    return comparison_section(experiment, rows)


def _tuning(ctx: LabContext):
    if ctx.simulator_only(_TUNING_NEEDS):
        return None
    # the wheel loop tuned nominally and robustly, on the lab's calibrations: about 1 s
    return run_tuning(ctx.profiles(), ctx.profile.name, ctx.calibrations, seed=ctx.seed)


# ---------------------------------------------------------------- the registry, in the report's order

CALIBRATE = Experiment("calibrate", "Wheel speed calibration", _calibrate, _calibrate_section)
OPEN_CLOSED = Experiment("open_closed", "Open loop against wheel-speed PID", _open_closed,
                         lambda experiment, ctx, r: open_closed_section(experiment, *r))
FRAME = Experiment("frame", "Frame velocity controllers", _frame,
                   lambda experiment, ctx, results: frame_section(experiment, results))
ODOMETRY = Experiment("odometry", "Odometry", _odometry,
                      lambda experiment, ctx, trials: odometry_section(experiment, trials))
GYRODOMETRY = Experiment("gyrodometry", "Gyrodometry", _gyrodometry, _gyrodometry_section)
SQUARE = Experiment("square", "Dead-reckoning square", _square,
                    lambda experiment, ctx, result: square_section(experiment, result))
COMPARISON = Experiment("comparison", "Open loop against feedback, on mat and sand", _comparison,
                        _comparison_section)
MAZE = Experiment("maze", "Maze drive", _maze, _maze_section)
UMBMARK = Experiment("umbmark", "UMBmark odometry calibration", _umbmark, _umbmark_section)
TUNING = Experiment("tuning", "Tuning the wheel loop by measurement", _tuning,
                    lambda experiment, ctx, run: experiment.not_run(ctx.simulator_only(_TUNING_NEEDS) or "")
                    if run is None else tuning_section(experiment, run))

EXPERIMENTS: tuple[Experiment, ...] = (CALIBRATE, OPEN_CLOSED, FRAME, ODOMETRY, GYRODOMETRY, SQUARE, COMPARISON,
                                       MAZE, UMBMARK, TUNING)
BY_KEY: dict[str, Experiment] = {e.key: e for e in EXPERIMENTS}

__all__ = ["BY_KEY", "UMBMARK_NEEDS", "CALIBRATE", "COMPARISON", "EXPERIMENTS", "Experiment", "FRAME", "GYRODOMETRY", "MAZE",
           "ODOMETRY", "OPEN_CLOSED", "SQUARE", "TUNING", "UMBMARK"]
