"""The maze runs on seeds other than the lab's, bounded near the figures
docs/maze.md reports (issue 9).  tests/test_maze_runs.py holds seed 1 to the same
bounds; this file adds seeds 2 and 3: the whole 24-run set on each, with a
calibration sweep and a UMBmark calibration of the same seed, as the lab does.
About 20 s on the 2-core machine, most of it the four UMBmark calibrations.

docs/maze.md, seed 1 and seeds 2-8 run outside the tests: every run completed
with 0 collisions; final error at most 2.80 cm (seed 5); turn-then-drive's max
cross-track 4.0-4.4 cm; slow pursuit's 5-6 cm; fast pursuit's 8.0-9.1 cm.
Measured over seeds 1-5 when this test was written (the working tree of
issue 9): final error <= 2.80 cm; cross-track <= 4.58 (turn-then-drive),
5.95 (slow pursuit), 9.14 cm (fast pursuit).
"""

from __future__ import annotations

import pytest

from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.maze.run import run_maze
from botlab.experiments.maze.world import load_maze, shipped_worlds
from botlab.experiments.umbmark.run import umbmark_calibration
from botlab.robot.profile import load_profile
from botlab.sim.plant import read_plant
from botlab.sim.robot import sim_robot_factory

ROBOTS = ("mbot-105", "mbot-26")
SEEDS = (2, 3)
WORLDS = tuple(shipped_worlds())

# Bounds and their margins (documented worst -> bound):
FINAL_ERROR_M = 0.030               # 2.80 cm over seeds 1-8 -> 3.0 cm (1.07x); the goal radius is 2.5 cm
CROSS_TRACK_M = {                   # (controller, speed) -> bound
    ("turn-drive", "slow"): 0.050,  # 4.4 cm -> 5.0 cm (1.14x)
    ("turn-drive", "fast"): 0.050,
    ("pursuit", "slow"): 0.065,     # 6 cm (5.95 measured) -> 6.5 cm (1.08x)
    ("pursuit", "fast"): 0.100,     # 9.14 cm -> 10 cm (1.09x), the target
}
# Odometry against truth at the end (docs/maze.md): mbot-105 within 0.08 cm (bound
# 0.15 cm, 1.9x); mbot-26 0.21-0.33 cm at seed 1 and up to 0.77 cm at seeds 4-5
# (bound 1.0 cm, 1.3x of 0.77).
FINAL_ODOMETRY_M = {"mbot-105": 0.0015, "mbot-26": 0.010}


@pytest.fixture(scope="module")
def calibrations():
    out = {}
    for name in ROBOTS:
        profile = load_profile(name)
        factory = sim_robot_factory(profile)
        for seed in SEEDS:
            lines = run_calibration(factory, profile, seed=seed).calibration
            out[(name, seed)] = umbmark_calibration(factory, profile, lines, seed=seed)
    return out


@pytest.fixture(scope="module")
def runs(calibrations):
    out = {}
    for name in ROBOTS:
        profile = load_profile(name)
        factory = sim_robot_factory(profile)
        for seed in SEEDS:
            calibration = calibrations[(name, seed)]
            for world in WORLDS:
                maze = load_maze(world)
                for controller, speed in CROSS_TRACK_M:
                    out[(name, seed, world, controller, speed)] = run_maze(
                        factory, profile, maze, controller, speed, seed=seed, calibration=calibration)
    return out


def test_every_run_of_seeds_2_and_3_is_near_the_documented_figures(runs):
    assert len(runs) == len(ROBOTS) * len(SEEDS) * len(WORLDS) * len(CROSS_TRACK_M)
    for (name, seed, world, controller, speed), r in runs.items():
        where = (name, seed, world, controller, speed)
        assert r.completed and r.collisions == 0, where
        assert r.final_position_error_m <= FINAL_ERROR_M, where
        assert r.max_cross_track_m <= CROSS_TRACK_M[(controller, speed)], where
        assert r.final_odometry_error_m <= FINAL_ODOMETRY_M[name], where


def test_at_fast_limits_pursuit_beats_turn_then_drive_on_every_seed(runs):
    for name in ROBOTS:
        for seed in SEEDS:
            for world in WORLDS:
                pursuit = runs[(name, seed, world, "pursuit", "fast")].time_s
                turn_drive = runs[(name, seed, world, "turn-drive", "fast")].time_s
                # docs/maze.md: fast pursuit is 1.5-2x quicker; bound 1.3x
                assert pursuit * 1.3 < turn_drive, (name, seed, world)


# UMBmark's factors (2 m squares, as the maze stage measures them) against the plants'
# true geometry: E_d = r_R / r_L, E_b = b / b_nominal, and the left wheel's total factor
# (radius factor times distance scale) = r_L / r_nominal.  docs/umbmark.md (seed 1):
# mbot-105 E_d 0.998813 (truth 0.998811), E_b 1.003365 (1.003333); mbot-26 E_d 0.995269
# (0.995261), E_b 1.01975 (1.02).  Measured over seeds 1-5: E_d within 2.5e-5, E_b within
# 0.004 % (mbot-105) and 0.051 % (mbot-26), the left wheel within 1.7e-4.
# Bounds: E_d 5e-5 (2x), E_b 0.01 % (mbot-105, 2.8x) and 0.08 % (mbot-26, 1.6x; the
# documented 0.025 % is seed 1's), left wheel 3e-4 (1.8x).
E_B_BOUND = {"mbot-105": 1e-4, "mbot-26": 8e-4}


@pytest.mark.parametrize("name", ROBOTS)
def test_umbmark_factors_over_seeds_are_near_the_plants_geometry(name, calibrations):
    profile = load_profile(name)
    plant, nominal = read_plant(profile), profile.geometry
    e_d_true = plant.right_wheel_radius_m / plant.left_wheel_radius_m
    e_b_true = plant.wheel_base_m / nominal.wheel_base_m
    for seed in SEEDS:
        f = calibrations[(name, seed)].odometry
        assert f.right_radius_factor / f.left_radius_factor == pytest.approx(e_d_true, rel=5e-5), seed
        assert f.wheel_base_factor == pytest.approx(e_b_true, rel=E_B_BOUND[name]), seed
        left = f.left_radius_factor * f.distance_scale
        assert left == pytest.approx(plant.left_wheel_radius_m / nominal.wheel_radius_m, rel=3e-4), seed
