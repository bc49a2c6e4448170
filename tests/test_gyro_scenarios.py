"""Issue 6's gyrodometry scenarios on the simulated robot, against its targets.

Each scenario drives the report's 1 m square (0.25 m/s legs, 1 rad/s turns)
three times on mbot-105: odometry only, gyrodometry with the IMU monitor,
and the report's gyrodometry without it.  Expected magnitudes are derived in
the comments from the profile and the simulator's equations, not from a run.
"""

import math

import numpy as np
import pytest

from botlab.core.firmware import Firmware
from botlab.experiments.gyro.run import (FAULT_SCENARIOS, LIFT_ANGLE_RAD, SCENARIO_KEYS, run_scenario,
                                               run_scenarios)
from botlab.experiments.gyro.section import gyrodometry_section
from botlab.experiments.registry import GYRODOMETRY
from botlab.robot.config import firmware_config
from botlab.robot.profile import load_profile
from botlab.sim.robot import sim_robot_factory


@pytest.fixture(scope="module")
def mbot105():
    return load_profile("mbot-105")


@pytest.fixture(scope="module")
def results(mbot105):
    # all seven scenarios, three estimators each: about 2 s
    return run_scenarios(sim_robot_factory(mbot105), mbot105, seed=1)


def errors_deg(result):
    return {name: math.degrees(run.heading_error_rad) for name, run in result.runs.items()}


def test_nominal_square_gyrodometry_is_no_worse_than_odometry(results):
    e = errors_deg(results["nominal"])
    # mbot-105's true base is 0.15 * 1.0033 (plant 0.1505 m): each believed pi/2
    # turn is really pi/2 / 1.0033, 0.30 deg short, four of them 1.2 deg; its
    # unequal wheels (0.12 %) bend each leg by 0.0012 * 1 m / 0.15 m = 0.46 deg
    # more.  So odometry ends a few degrees off, and gyrodometry, whose
    # increments agree with odometry's within the threshold at every tick,
    # takes odometry's everywhere: the same error.
    assert 1.0 < abs(e["odometry"]) < 5.0
    assert abs(e["gyrodometry"]) <= abs(e["odometry"]) + 1e-9
    assert results["nominal"].runs["gyrodometry"].gyro_steps == 0


def test_a_slipping_wheel_is_seen_by_the_gyro_only(results):
    nominal = errors_deg(results["nominal"])
    e = errors_deg(results["slip"])
    # The right wheel pulls away on traction 0.1: the ground accelerates at
    # most mu g * 0.8 = 0.78 m/s^2 while the rim reaches 0.25 m/s at ~2.5 m/s^2.
    # The rim runs ahead by about v^2 / (2 a_ground) - v^2 / (2 a_rim)
    # = 0.040 - 0.0125 = 0.027 m, which odometry reads as a turn of
    # 0.027 / 0.15 = 0.18 rad (10 deg) that never happened.
    assert abs(e["odometry"]) > abs(nominal["odometry"]) + 6.0
    # The slipping ticks differ by ~0.25 / 0.15 * 0.02 = 0.03 rad, six times the
    # threshold: gyrodometry takes the gyro's and stays near its nominal error.
    assert abs(e["gyrodometry"]) < abs(nominal["gyrodometry"]) + 1.5
    assert abs(e["gyrodometry"]) < abs(e["odometry"]) / 3
    assert results["slip"].runs["gyrodometry"].gyro_steps > 0


def test_lifted_and_turned_odometry_misses_the_quarter_turn(results):
    nominal = errors_deg(results["nominal"])
    e = errors_deg(results["lift"])
    # Turned by pi/2 with the wheels still: odometry never sees it, so its
    # heading is a quarter turn (90 deg) off, less its own nominal drift.
    assert e["odometry"] == pytest.approx(-math.degrees(LIFT_ANGLE_RAD), abs=abs(nominal["odometry"]) + 1.0)
    # 0.5 rad/s is 0.01 rad per tick against odometry's 0, twice the threshold
    # (the report's "picked up and spun around"): the gyro carries the turn.
    # Its increments lose at most a tick at each end of the turn (0.01 rad each).
    assert abs(e["gyrodometry"]) < abs(nominal["gyrodometry"]) + 1.5
    assert abs(e["unmonitored"]) < abs(nominal["gyrodometry"]) + 1.5
    # The lift lasts (pi/2) / 0.5 = 3.1 s = 157 ticks, nearly all from the gyro.
    assert 140 <= results["lift"].runs["gyrodometry"].gyro_steps <= 170


@pytest.mark.parametrize("key", FAULT_SCENARIOS)
def test_imu_faults_never_cost_more_than_two_degrees_over_odometry(results, key):
    e = errors_deg(results[key])
    # The bound: with the monitor, never worse than odometry alone by 2 deg.
    assert abs(e["gyrodometry"]) <= abs(e["odometry"]) + 2.0
    if key != "imu-zero":
        # A held, stale or absent sample is distrusted from its first tick: the
        # fused heading is odometry's exactly.
        assert e["gyrodometry"] == pytest.approx(e["odometry"], abs=1e-6)


def test_a_gyro_reading_zero_costs_at_most_one_tick_of_the_turn(results):
    e = errors_deg(results["imu-zero"])
    # Its first zero is a new value, trusted: one tick of 1 rad/s * 0.02 s =
    # 1.15 deg of the turn is lost, after which the repeats are distrusted.
    assert results["imu-zero"].runs["gyrodometry"].gyro_steps == 1
    assert abs(e["gyrodometry"] - e["odometry"]) <= math.degrees(0.02) * 1.1


@pytest.mark.parametrize("key", FAULT_SCENARIOS)
def test_without_the_monitor_the_heading_sticks(results, key):
    run = results[key].runs["unmonitored"]
    # A dead gyro reads ~0 while the wheels turn at 1 rad/s (0.02 rad per tick,
    # four times the threshold): the report's algorithm takes the gyro's 0, the
    # estimate stops turning and the turn spins until it gives up (6 s).  Every
    # turn after the fault times out, each leaving the estimate about 6 rad behind.
    turns_after = 4 if key == "imu-never-starts" else 3
    assert run.turns_timed_out == turns_after
    assert run.heading_error_rad < -turns_after * 4.0
    assert abs(math.degrees(run.heading_error_rad)) > 100 * abs(errors_deg(results[key])["odometry"])


def test_the_monitor_names_the_fault(results):
    states = {key: results[key].runs["gyrodometry"].final_imu_state for key in FAULT_SCENARIOS}
    assert states == {"imu-freeze": "FROZEN", "imu-never-starts": "NOT_STARTED", "imu-stop": "STALE",
                      "imu-zero": "FROZEN"}


def test_section_has_a_figure_per_scenario_and_every_target_met(results, mbot105):
    section = gyrodometry_section(GYRODOMETRY, results, mbot105.name, mbot105.control.gyro_threshold_rate_rad_s,
                                  mbot105.dt_s)
    assert [f.name for f in section.figures] == [f"gyro-{key}" for key in SCENARIO_KEYS]
    targets = section.tables[1]
    assert len(targets.rows) == len(SCENARIO_KEYS)
    assert all(row[-1] == "yes" for row in targets.rows), targets.rows
    assert set(section.metrics) >= set(SCENARIO_KEYS)


def test_unknown_scenario_is_refused(mbot105):
    with pytest.raises(ValueError, match="unknown gyrodometry scenario 'flood'.*nominal"):
        run_scenario(sim_robot_factory(mbot105), mbot105, "flood")


# --- bad input: non-finite and out-of-range gyro samples never reach the heading

def still_firmware(profile, use_health):
    fw = Firmware(firmware_config(profile, heading_source="gyrodometry", gyro_use_health=use_health))
    rng = np.random.default_rng(1)
    out = None
    for _ in range(50):  # 1 s still with a live gyro: the monitor is OK and trusts it
        out = fw.step(0, 0, profile.dt_s, True, float(rng.normal(0.0, 0.002)))
    return fw, out


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e3, -50.0])
def test_a_bad_gyro_sample_never_reaches_the_heading(mbot105, bad):
    fw, before = still_firmware(mbot105, use_health=True)
    after = fw.step(0, 0, mbot105.dt_s, True, bad)
    # still wheels: odometry's increment is 0, so the heading could only move by the gyro
    assert after.pose[2] == before.pose[2]
    # NaN/inf are NONFINITE; beyond the 34.9 rad/s full scale OUT_OF_RANGE
    assert after.imu_state.name == ("NONFINITE" if not math.isfinite(bad) else "OUT_OF_RANGE")


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_even_without_the_monitor_a_non_finite_sample_is_refused(mbot105, bad):
    fw, before = still_firmware(mbot105, use_health=False)
    after = fw.step(0, 0, mbot105.dt_s, True, bad)
    assert after.pose[2] == before.pose[2]


def test_a_valid_fast_sample_does_move_the_heading(mbot105):
    # The probe can fail: a good, in-range 20 rad/s sample (the robot spun by
    # hand) is 20 * 0.02 = 0.4 rad in one tick, and it is taken.
    fw, before = still_firmware(mbot105, use_health=True)
    after = fw.step(0, 0, mbot105.dt_s, True, 20.0)
    assert after.pose[2] - before.pose[2] == pytest.approx(0.4, abs=0.01)
