"""The step and odometry experiments on mbot-105, bounded near the figures
docs/lab.md reports, over ten seeds (issue 9), and the odometry's errors
against a closed form derived from the plant's true geometry.

docs/lab.md reports seed 1: frame-advanced 0.5 m/s settling 0.19 s, rise 0.13 s,
overshoot 1.5 %, steady-state error -0.0004 m/s; calibrated open loop -0.2 %;
odometry 1 m straight -0.07 %, 2 pi rotation +0.28 %.  Each experiment takes a
few milliseconds, so ten seeds (each with its own calibration, as the lab does)
cost about 0.5 s.  Measured over seeds 1-30 since the steps are plans
(commanded on a tick, issue 13): settling (true velocity) 0.179-0.183 s, rise
0.131-0.136 s, overshoot at most 1.70 %, |steady-state error| <= 0.00056 m/s.
"""

from __future__ import annotations

import math
import os

import pytest

from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.odometry_check.run import run_odometry_check
from botlab.experiments.step.run import run_step
from botlab.robot.profile import load_profile
from botlab.sim.plant import read_plant
from botlab.sim.robot import sim_robot_factory

SEEDS = range(1, 11)


def module_scope_unless_mutating(fixture_name, config):
    """Module scope, but function scope under mutmut (tests/test_strength_calibration.py: why)."""
    return "function" if "MUTANT_UNDER_TEST" in os.environ else "module"


@pytest.fixture(scope="module")
def mbot105():
    return load_profile("mbot-105")


@pytest.fixture(scope=module_scope_unless_mutating)
def per_seed(mbot105):
    factory = sim_robot_factory(mbot105)
    out = {}
    for seed in SEEDS:
        cal = run_calibration(factory, mbot105, seed=seed).calibration
        out[seed] = {
            "advanced": run_step(factory, mbot105, "frame-advanced", vx_m_s=0.5, duration_s=2.0, seed=seed,
                                 calibration=cal),
            "open": run_step(factory, mbot105, "open-loop", vx_m_s=0.5, duration_s=2.0, seed=seed, calibration=cal),
            "odometry": {(t.kind, round(t.target, 3)): t
                         for t in run_odometry_check(factory, mbot105, seed=seed, calibration=cal)},
        }
    return out


def test_frame_advanced_step_over_seeds_is_near_the_documented_figures(per_seed):
    for seed, runs in per_seed.items():
        m, true = runs["advanced"].metrics, runs["advanced"].true_metrics
        # settling on the true velocity: documented 0.19 s, worst of 30 seeds 0.183 s; bound 0.25 s (1.37x)
        assert true.settling_time_s <= 0.25, seed
        # rise: documented 0.13 s, 0.131-0.136 s over the seeds; bound 0.15 s (1.1x); and not faster
        # than the wheels can: 0.12 s
        assert 0.12 <= m.rise_time_s <= 0.15, seed
        # overshoot: documented 1.5 %, worst over the seeds 1.70 %; bound 2.5 % (1.47x of the worst)
        assert 0.0 <= m.overshoot_pct <= 2.5, seed
        # steady-state error: documented -0.0004 m/s (0.09 %), worst of 30 seeds 0.00056; bound 0.0006 m/s
        assert abs(m.steady_state_error) <= 0.0006, seed


def test_measured_settling_over_seeds_meets_the_target(per_seed):
    # The measured (encoder) settling: documented 0.19 s, 0.187-0.192 s over seeds 1-30 since the
    # step is commanded on a tick (seed 7 was 0.499 s before: docs/reliability.md, "Known limits").
    # Bound 0.25 s (1.3x of 0.192), on every seed.
    for seed, runs in per_seed.items():
        assert runs["advanced"].metrics.settling_time_s <= 0.25, seed


def test_calibrated_open_loop_holds_the_speed_over_seeds(per_seed):
    # documented -0.2 %; 0.16-0.25 % over the seeds; bound 0.35 % of 0.5 m/s (1.4x of the worst)
    for seed, runs in per_seed.items():
        assert abs(runs["open"].metrics.steady_state_error) <= 0.0035 * 0.5, seed


def closed_form_odometry_errors(profile):
    """Odometry error (%) of a straight run and of an in-place rotation, from the
    plant's true geometry against the nominal one the odometry believes.

    The odometry turns encoder angles phi into arcs with the nominal radius r0.
    Straight, both wheels roll the same true distance s: phi_i = s / r_i, so the
    odometry's distance is r0 (1/r_L + 1/r_R) s / 2.  In place, both wheels roll
    arcs of the same length s the other way: the true turn is 2 s / b, the
    odometry's r0 (1/r_L + 1/r_R) s / b0.
    """
    plant = read_plant(profile)
    r0, b0 = profile.geometry.wheel_radius_m, profile.geometry.wheel_base_m
    k = r0 * (1.0 / plant.left_wheel_radius_m + 1.0 / plant.right_wheel_radius_m) / 2.0
    return 100.0 * (k - 1.0), 100.0 * (k * plant.wheel_base_m / b0 - 1.0)


def test_odometry_errors_over_seeds_are_the_plants_geometry(mbot105, per_seed):
    straight, rotation = closed_form_odometry_errors(mbot105)
    # mbot-105: left wheel 42.05 mm against 42, base 150.5 mm against 150:
    # straight -0.059 %, rotation +0.274 % (docs/lab.md: -0.07 % and +0.28 % at seed 1).
    assert straight == pytest.approx(-0.0594, abs=1e-3)
    assert rotation == pytest.approx(0.2737, abs=1e-3)
    for seed, runs in per_seed.items():
        trials = runs["odometry"]
        # measured over seeds 1-10: straight 0.003-0.010 points off the closed form, bound 0.02 (2x);
        # the 2 pi rotation 0.015 points at most, bound 0.03 (2x)
        assert trials[("straight", 1.0)].error_pct == pytest.approx(straight, abs=0.02), seed
        assert trials[("rotation", round(2 * math.pi, 3))].error_pct == pytest.approx(rotation, abs=0.03), seed
