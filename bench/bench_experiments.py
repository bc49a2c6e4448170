"""Whole experiments at the simulator's speed (run by `make bench`, never by the tests).

Issue 13's targets: a frame-advanced step, a 1 m square and a maze run each
at least 10,000x real time end to end (Python included: the robot built,
the plan run in C, the metrics), and the whole `botlab lab` under 5 s.

"Before" is the code these replaced, run in the same process: the same
experiments with the robot driven one control tick at a time from Python
(``run_plan_per_tick`` on the simulator: what every experiment did before
plans, and what a robot on the MBot link still does).  Each figure is the
median of 5 repetitions of as many runs as fit in 0.5 s.

    python bench/bench_experiments.py [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time

from bench_cli import botlab_executable  # this folder: each benchmark runs as a script from it
from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.maze.run import run_maze
from botlab.experiments.maze.world import load_maze
from botlab.experiments.square.run import run_square
from botlab.experiments.step.run import run_step
from botlab.experiments.umbmark.run import umbmark_calibration
from botlab.robot.plan import run_plan_per_tick
from botlab.robot.profile import load_profile
from botlab.sim.robot import SimRobot, sim_robot_factory

GOAL_REAL_TIME = 10_000.0
GOAL_LAB_S = 5.0


class StepwiseSimRobot(SimRobot):
    """The simulator driven tick by tick from Python (the code before plans)."""

    def run_plan(self, steps):
        return run_plan_per_tick(self, steps)


def stepwise_factory(profile, **defaults):
    def make(firmware, **options):
        return StepwiseSimRobot(profile, firmware, **{**defaults, **options})
    return make


def rate(run, sim_s_of) -> tuple[float, float]:
    """(median wall seconds of one run, simulated seconds per wall second)."""
    result = run()
    sim_s = sim_s_of(result)
    walls = []
    for _ in range(5):
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < 0.5:
            run()
            n += 1
        walls.append((time.perf_counter() - start) / n)
    wall_s = statistics.median(walls)
    return wall_s, sim_s / wall_s


def lab_wall_s(runs: int = 3) -> float:
    argv = [botlab_executable(), "lab"]
    times = []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            subprocess.run([*argv, "--out", out], capture_output=True, check=True)
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    profile = load_profile("mbot-105")
    maze = load_maze("botlab")
    fast, slow = sim_robot_factory(profile), stepwise_factory(profile)
    # the maze wants the odometry corrected (docs/maze.md), as the lab does
    calibration = umbmark_calibration(fast, profile, run_calibration(fast, profile, seed=1).calibration, seed=1)
    experiments = {
        "frame-advanced 0.5 m/s step": (lambda f: run_step(f, profile, "frame-advanced", vx_m_s=0.5)),
        "1 m square": (lambda f: run_square(f, profile, side_m=1.0)),
        "maze run (botlab, pursuit, fast)": (lambda f: run_maze(f, profile, maze, "pursuit", "fast",
                                                                 calibration=calibration)),
    }
    results: dict[str, dict] = {}
    for name, experiment in experiments.items():
        sim_s = (lambda r: float(r.telemetry.time_s[-1]))
        wall_s, real_time = rate(lambda: experiment(fast), sim_s)
        before_wall_s, before_real_time = rate(lambda: experiment(slow), sim_s)
        results[name] = {"sim_s": sim_s(experiment(fast)), "wall_ms": 1e3 * wall_s, "real_time": real_time,
                         "before_wall_ms": 1e3 * before_wall_s, "before_real_time": before_real_time,
                         "speedup": before_wall_s / wall_s, "goal_met": real_time >= GOAL_REAL_TIME}
    lab_s = lab_wall_s()
    results["botlab lab"] = {"wall_s": lab_s, "goal_met": lab_s < GOAL_LAB_S}
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    for name, r in results.items():
        if name == "botlab lab":
            print(f"botlab lab (mbot-105, seed 1, median of 3): {r['wall_s']:.2f} s "
                  f"({'meets' if r['goal_met'] else 'MISSES'} the {GOAL_LAB_S:g} s goal)")
            continue
        print(f"{name}: {r['sim_s']:.1f} s simulated in {r['wall_ms']:.2f} ms = {r['real_time']:,.0f}x real time "
              f"({'meets' if r['goal_met'] else 'MISSES'} {GOAL_REAL_TIME:,.0f}x); before (tick by tick from "
              f"Python): {r['before_wall_ms']:.1f} ms = {r['before_real_time']:,.0f}x; {r['speedup']:.0f}x faster")
    return 0


if __name__ == "__main__":
    sys.exit(main())
