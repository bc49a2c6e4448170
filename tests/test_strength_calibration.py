"""The calibration's robustness features, each with a test that fails without it,
and the calibration's accuracy bounded near the figures docs/calibration.md
reports, over several seeds (issue 9).

The documented figures (docs/calibration.md, docs/lab.md), worst over seeds 1-30:
mbot-105 0.45 % (slope) and 0.0009 duty (intercept); mbot-26 1.0 % and 0.0022.
Measured again for this test (seeds 1-30): 0.449 %, 0.00086; 0.997 %, 0.00222.
A calibration takes about 10 ms, so ten seeds per robot cost nothing.

What the bounds catch (measured by applying each mutation by hand, seeds 1-10):
- outlier rejection off (fit.py 3 sigma -> 300 sigma): mbot-26 intercept error
  0.0061 (seed 1) and 0.0069 (seed 2), against the bound 0.003;
- the slowest repeat kept instead of the fastest (calibrate.py argmax -> argmin):
  mbot-26 slope error 4.9 % (seed 5), intercepts 0.008-0.029.
"""

from __future__ import annotations


import numpy as np
import pytest
from scopes import module_scope_unless_mutating

from botlab.calibration.fit import fit_line
from botlab.experiments.calibrate.run import SweepPoints, fastest_of, run_calibration
from botlab.robot.profile import DIRECTIONS, WHEELS, load_profile
from botlab.sim.robot import sim_robot_factory

SEEDS = range(1, 11)

# robot: (slope bound, intercept bound), each about 1.3x the documented 30-seed worst:
#   mbot-105: 0.45 % -> 0.6 % (1.33x), 0.0009 -> 0.0012 (1.33x)
#   mbot-26:  1.0 %  -> 1.3 % (1.3x),  0.0022 -> 0.003  (1.36x)
BOUNDS = {"mbot-105": (0.006, 0.0012), "mbot-26": (0.013, 0.003)}


@pytest.fixture(scope=module_scope_unless_mutating)
def runs():
    out = {}
    for name in BOUNDS:
        profile = load_profile(name)
        for seed in SEEDS:
            out[(name, seed)] = (profile, run_calibration(sim_robot_factory(profile), profile, seed=seed))
    return out


def line_errors(profile, lines):
    """Worst relative slope error and worst absolute intercept error against the plant's true lines."""
    slope, intercept = 0.0, 0.0
    for side in WHEELS:
        for d in DIRECTIONS:
            true = getattr(profile.plant_motors.wheel(side), d)
            slope = max(slope, abs(lines[side][d].slope / true.slope - 1.0))
            intercept = max(intercept, abs(lines[side][d].intercept - true.intercept))
    return slope, intercept


@pytest.mark.parametrize("name", list(BOUNDS))
def test_calibration_over_seeds_is_near_the_documented_worst(name, runs):
    slope_bound, intercept_bound = BOUNDS[name]
    for seed in SEEDS:
        profile, run = runs[(name, seed)]
        slope, intercept = line_errors(profile, run.calibration.lines)
        assert slope <= slope_bound, (name, seed, slope)
        assert intercept <= intercept_bound, (name, seed, intercept)


# --------------------------------------------------------------------------- outlier rejection


def test_outlier_rejection_is_what_keeps_mbot26_within_its_bound(runs):
    # mbot-26's rubbing wheel slows some sweep steps of seeds 1 and 2 in both repeats.
    # Refitting the very points the calibration kept without rejection shows what the
    # rejection buys: the intercept error grows past 0.005 (measured 0.0061, 0.0069);
    # with it the lines stay within the 0.003 bound above.
    for seed in (1, 2):
        profile, run = runs[("mbot-26", seed)]
        rejected = sum(run.calibration.lines[s][d].n_rejected for s in WHEELS for d in DIRECTIONS)
        assert rejected > 0, seed
        plain = {s: {d: fit_line(run.points[s][d].speed_m_s, run.points[s][d].duty) for d in DIRECTIONS}
                 for s in WHEELS}
        _, intercept_plain = line_errors(profile, plain)
        _, intercept_kept = line_errors(profile, run.calibration.lines)
        assert intercept_plain > 0.005, seed
        assert intercept_kept <= BOUNDS["mbot-26"][1], seed


def exact_sweep(slope=1.5, intercept=0.1):
    """18 moving points on an exact line duty = slope * v + intercept, duties 0.15 ... 1."""
    duty = np.round(np.arange(0.15, 1.0001, 0.05), 10)
    return (duty - intercept) / slope, duty


def test_rubbing_points_are_dropped_and_the_true_line_recovered():
    speed, duty = exact_sweep()
    # A rubbing wheel runs 5 % slow at two duties (0.45 and 0.75): those points sit
    # 0.05 * slope * v = 0.0175 and 0.0325 duty off the line, 9 and 16 floor sigmas.
    # (At 10 % slow the first, contaminated fit also pushes four good points past
    # 3 sigma, and a dropped point is never re-admitted; the line is still exact.)
    slow = speed.copy()
    slow[[6, 12]] *= 0.95
    fit = fit_line(slow, duty, reject_outliers=True)
    assert fit.n_rejected == 2 and fit.n_points == 16
    assert fit.slope == pytest.approx(1.5, rel=1e-9)
    assert fit.intercept == pytest.approx(0.1, abs=1e-9)
    # Without rejection the same points pull the line visibly off (independent: numpy's polyfit).
    slope, intercept = np.polyfit(slow, duty, 1)
    plain = fit_line(slow, duty)
    assert (plain.slope, plain.intercept) == (pytest.approx(slope), pytest.approx(intercept))
    assert abs(intercept - 0.1) > 0.0015  # 0.0019: twice the documented 0.0009 of mbot-105


def planted(offset_in_sigmas):
    """An exact sweep with one point moved so that its residual after a plain
    least-squares fit (numpy's polyfit, including the point) is the given
    number of floor sigmas (0.002 duty).  The residual of a point displaced by
    delta is delta (1 - h), h its leverage; solved here by scaling."""
    speed, duty = exact_sweep()
    k = 9
    probe = duty.copy()
    probe[k] += 1e-3
    slope, intercept = np.polyfit(speed, probe, 1)
    residual_per_delta = (probe[k] - slope * speed[k] - intercept) / 1e-3   # = 1 - h
    moved = duty.copy()
    moved[k] += offset_in_sigmas * 0.002 / residual_per_delta
    # the other residuals are tiny, so the robust sigma is the 0.002 floor
    slope, intercept = np.polyfit(speed, moved, 1)
    others = np.delete(moved - slope * speed - intercept, k)
    assert 1.4826 * np.median(np.abs(others - np.median(others))) < 0.002
    return speed, moved


def test_the_rejection_threshold_is_three_robust_sigmas():
    # 2.5 sigma is kept, 3.5 sigma dropped: the documented 3 sigma, with the
    # 0.002 duty floor, to within half a sigma either side.
    assert fit_line(*planted(2.5), reject_outliers=True).n_rejected == 0
    inside = fit_line(*planted(3.5), reject_outliers=True)
    assert inside.n_rejected == 1 and inside.n_points == 17
    assert inside.slope == pytest.approx(1.5, rel=1e-9)


def test_the_robust_sigma_is_1_4826_mad_above_the_floor():
    # Residual noise +-0.01 duty alternating: the MAD is about 0.01 and the
    # robust sigma about 0.0148, well above the floor.  A point 0.035 off
    # (2.4 sigma, but 3.5 of an un-scaled MAD) is kept; 0.06 (4 sigma) is dropped.
    speed, duty = exact_sweep()
    noise = 0.01 * np.where(np.arange(speed.size) % 2 == 0, 1.0, -1.0)
    for offset, dropped in ((0.035, 0), (0.06, 1)):
        noisy = duty + noise
        noisy[9] += offset
        assert fit_line(speed, noisy, reject_outliers=True).n_rejected == dropped, offset


def test_without_rejection_requested_nothing_is_dropped():
    speed, duty = exact_sweep()
    slow = speed.copy()
    slow[6] *= 0.9
    assert fit_line(slow, duty).n_rejected == 0


# --------------------------------------------------------------------------- the fastest repeat


def sweep_points(forward, reverse):
    duty = np.array([0.0, 0.5, 1.0])
    return {s: {"forward": SweepPoints(duty, np.array(forward)), "reverse": SweepPoints(-duty, np.array(reverse))}
            for s in WHEELS}


def test_fastest_of_keeps_the_largest_speed_per_duty_in_both_directions():
    # Rubbing only ever slows a wheel, so the faster reading of each duty is the
    # true one; in reverse "faster" is more negative.  Known answers, by hand.
    first = sweep_points([0.0, 0.30, 0.60], [0.0, -0.30, -0.55])
    second = sweep_points([0.0, 0.25, 0.62], [0.0, -0.32, -0.50])
    best = fastest_of([first, second])
    for side in WHEELS:
        np.testing.assert_array_equal(best[side]["forward"].speed_m_s, [0.0, 0.30, 0.62])
        np.testing.assert_array_equal(best[side]["reverse"].speed_m_s, [0.0, -0.32, -0.55])
        np.testing.assert_array_equal(best[side]["forward"].duty, [0.0, 0.5, 1.0])
    # the order of the repeats does not matter
    again = fastest_of([second, first])
    np.testing.assert_array_equal(again["left"]["reverse"].speed_m_s, [0.0, -0.32, -0.55])


# --------------------------------------------------------------------------- the polarity check


def rewired_profile(tmp_path, motor, encoder):
    """mbot-105 with its plant wired (left, right) = motor, encoder instead of (1, -1)."""
    from pathlib import Path

    text = Path(load_profile("mbot-105").path).read_text(encoding="utf-8").replace(
        'name = "mbot-105"', 'name = "rewired"')
    head, plant = text.split("[plant.motor]", 1)
    motor_part, encoder_part = plant.split("[plant.encoder]", 1)
    motor_part = motor_part.replace("left_polarity = 1 ", f"left_polarity = {motor[0]} ", 1).replace(
        "right_polarity = -1", f"right_polarity = {motor[1]}", 1)
    encoder_part = encoder_part.replace("left_polarity = 1", f"left_polarity = {encoder[0]}", 1).replace(
        "right_polarity = -1", f"right_polarity = {encoder[1]}", 1)
    path = tmp_path / f"rewired-{motor[0]}{motor[1]}-{encoder[0]}{encoder[1]}.toml"
    path.write_text(head + "[plant.motor]" + motor_part + "[plant.encoder]" + encoder_part, encoding="utf-8")
    return load_profile(str(path))


@pytest.mark.parametrize("motor, encoder", [((1, -1), (1, -1)), ((-1, 1), (1, 1)), ((1, 1), (-1, -1)),
                                            ((-1, -1), (-1, 1))])
def test_the_polarity_check_finds_how_the_plant_is_wired(tmp_path, motor, encoder):
    # Known answers: the plant's wiring, whatever the profile believes; found from the
    # raw firmware (every polarity +1) by the fastest counter-clockwise turn.
    from botlab.experiments.calibrate.run import _raw_polarity_config, detect_polarity

    profile = rewired_profile(tmp_path, motor, encoder)
    robot = sim_robot_factory(profile)(_raw_polarity_config(profile), terrain="mat", seed=4)
    polarity, trials = detect_polarity(robot)
    assert (polarity.left_motor, polarity.right_motor) == motor
    assert (polarity.left_encoder, polarity.right_encoder) == encoder
    # the four trials: every combination of +-0.4 duty, each with its gyro and counts;
    # the one kept turned counter-clockwise, and the opposite one clockwise
    assert sorted((t["duty_left"], t["duty_right"]) for t in trials) == [(-0.4, -0.4), (-0.4, 0.4), (0.4, -0.4),
                                                                        (0.4, 0.4)]
    rates = sorted(t["gyro_z_rad_s"] for t in trials)
    assert rates[-1] > 1.0 and rates[0] < -1.0   # a +-0.4 duty spin: several rad/s either way


class RecordingRobot:
    """A simulated robot that records every command, and can hide its turning
    (gyro reads 0 and the encoders stop) to fake a robot that cannot turn."""

    def __init__(self, robot, frozen: bool = False, dead=(), gyro_scale: float = 1.0) -> None:
        self._robot, self.commands = robot, []
        # frozen: no turn seen at all; dead: a subset of "gyro", "left", "right" reading
        # nothing; gyro_scale: a gyro reading that much of the true rate
        self.dead = {"gyro", "left", "right"} if frozen else set(dead)
        self.frozen, self.gyro_scale = bool(self.dead) or gyro_scale != 1.0, gyro_scale
        self.profile, self.firmware_config, self.has_truth = robot.profile, robot.firmware_config, robot.has_truth

    @property
    def time_s(self):
        return self._robot.time_s

    def command(self, command) -> None:
        self.commands.append(command)
        self._robot.command(command)

    def advance(self, duration_s):
        from botlab.robot.protocol import Telemetry

        log = self._robot.advance(duration_s)
        if not self.frozen or not len(log):
            return log
        columns = dict(log.columns)
        columns["gyro_z_rad_s"] = columns["gyro_z_rad_s"] * (0.0 if "gyro" in self.dead else self.gyro_scale)
        for side in WHEELS:
            if side in self.dead:
                columns[f"count_{side}"] = np.full_like(columns[f"count_{side}"], columns[f"count_{side}"][0])
        return Telemetry(columns)


def test_the_polarity_check_rests_the_wheels_between_trials():
    # A real robot must not drive off between the trials: after each trial's
    # command comes a zero-duty one (the rest), four times.
    from botlab.experiments.calibrate.run import _raw_polarity_config, detect_polarity

    profile = load_profile("mbot-105")
    robot = RecordingRobot(sim_robot_factory(profile)(_raw_polarity_config(profile), terrain="mat", seed=1))
    detect_polarity(robot)
    duties = [(c.duty_left, c.duty_right) for c in robot.commands]
    assert duties[1::2] == [(0.0, 0.0)] * 4
    assert all(abs(left) == 0.4 and abs(right) == 0.4 for left, right in duties[0::2])


def test_a_robot_that_does_not_turn_fails_the_polarity_check_with_its_readings():
    from botlab.experiments.calibrate.run import _raw_polarity_config, detect_polarity

    profile = load_profile("mbot-105")
    robot = RecordingRobot(sim_robot_factory(profile)(_raw_polarity_config(profile), terrain="mat", seed=1),
                           frozen=True)
    with pytest.raises(RuntimeError, match=r"polarity check failed: .*gyro z 0 rad/s, counts 0, 0"):
        detect_polarity(robot)


# --------------------------------------------------------------------------- the procedure as documented


def test_the_sweep_is_the_documented_procedure(runs):
    # docs/lab.md: duty 0 ... +-1 in 0.05 steps of 0.5 s, twice; the meta records it.
    _, run = runs[("mbot-105", 1)]
    levels = np.round(np.arange(21) * 0.05, 10)
    for side in WHEELS:
        np.testing.assert_array_equal(run.points[side]["forward"].duty, levels)
        np.testing.assert_array_equal(run.points[side]["reverse"].duty, -levels)
    meta = run.calibration.meta
    assert (meta["robot"], meta["terrain"], meta["seed"]) == ("mbot-105", "mat", 1)
    assert (meta["duty_step"], meta["step_s"], meta["repeats"]) == (0.05, 0.5, 2)
    # The telemetry kept is the two sweeps: 2 x 2 directions x (21 steps of 0.5 s + 1 s
    # rest) = 46 s at the control rate; the whole procedure adds the polarity check's
    # 4 x (0.4 s + 0.3 s rest) = 2.8 s.
    t = run.telemetry.time_s
    assert t[-1] - t[0] == pytest.approx(46.0, abs=0.05)
    from botlab.experiments.calibrate.run import calibration_duration_s

    assert calibration_duration_s(0.05, 0.5, 2) == pytest.approx(48.8)
    assert calibration_duration_s(0.1, 0.25, 1) == pytest.approx(2.8 + 2 * (11 * 0.25 + 1.0))


def test_a_calibration_on_sand_sees_the_sands_rolling_resistance():
    # Sand's extra rolling resistance costs a wheel 0.062 m/s at any duty (docs/simulator.md,
    # docs/lab.md: open loop falls 0.062 m/s short): the sand line sits that speed to the
    # right, its intercept slope * 0.062 duty further out.  Measured 0.0612-0.0617 m/s;
    # bound 0.003 m/s either side of 0.062.
    profile = load_profile("mbot-105")
    factory = sim_robot_factory(profile)
    mat = run_calibration(factory, profile, seed=1).calibration
    sand = run_calibration(factory, profile, seed=1, terrain="sand").calibration
    assert sand.meta["terrain"] == "sand"
    for side in WHEELS:
        for d, sign in (("forward", 1.0), ("reverse", -1.0)):
            shift = sign * (sand.lines[side][d].intercept - mat.lines[side][d].intercept) / mat.lines[side][d].slope
            assert shift == pytest.approx(0.062, abs=0.003), (side, d)


@pytest.mark.parametrize("options, message", [
    (dict(duty_step=0.0), "duty_step"), (dict(duty_step=0.51), "duty_step"),
    (dict(step_s=0.0), "step_s"), (dict(settle_fraction=1.0), "settle_fraction"),
    (dict(settle_fraction=-0.1), "settle_fraction"), (dict(repeats=0), "repeats"),
])
def test_bad_procedure_arguments_are_refused(options, message):
    profile = load_profile("mbot-105")
    with pytest.raises(ValueError, match=message):
        run_calibration(sim_robot_factory(profile), profile, seed=1, **options)


def test_the_extreme_allowed_arguments_are_accepted():
    # the closed ends of the documented ranges: duty_step 0.5, settle_fraction 0, one sweep
    profile = load_profile("mbot-105")
    run = run_calibration(sim_robot_factory(profile), profile, seed=1, duty_step=0.5, settle_fraction=0.0,
                          repeats=1, step_s=0.5)
    np.testing.assert_array_equal(run.points["left"]["forward"].duty, [0.0, 0.5, 1.0])
    assert run.calibration.meta["repeats"] == 1


# --------------------------------------------------------------------------- fit_line's edges (mutation run)


def test_r2_is_the_squared_correlation():
    # For a least-squares line, 1 - SS_res / SS_tot equals the squared Pearson
    # correlation of the points (a second method: numpy's corrcoef).
    speed = np.linspace(0.05, 0.6, 12)
    duty = 1.5 * speed + 0.1 + 0.01 * np.sin(7.0 * speed * 10)
    fit = fit_line(speed, duty)
    assert fit.r2 == pytest.approx(np.corrcoef(speed, duty)[0, 1] ** 2, rel=1e-12)
    assert fit.r2 < 0.9999  # the wiggle is visible: not the trivial 1


def test_the_moving_threshold_is_strict_and_the_deadband_is_the_smallest_moving_duty():
    # |speed| > 1 mm/s moves; exactly 1 mm/s does not.  The points in any order.
    speed = np.array([0.4, 0.001, 0.1, 0.0, 0.25, 0.0011])
    duty = np.array([0.7, 0.11, 0.25, 0.05, 0.475, 0.115])
    fit = fit_line(speed, duty)
    assert fit.n_points == 4                      # 0.4, 0.1, 0.25, 0.0011
    assert fit.deadband_duty == pytest.approx(0.115)


def test_shapes_and_degenerate_sweeps_are_refused():
    with pytest.raises(ValueError, match="same length"):
        fit_line([0.1, 0.2, 0.3], [0.2, 0.3])
    with pytest.raises(ValueError, match="1-D"):
        fit_line([[0.1, 0.2], [0.3, 0.4]], [[0.2, 0.3], [0.4, 0.5]])
    with pytest.raises(ValueError, match="only 0 of 3 points moved"):
        fit_line([0.0, 0.0, 0.0], [0.0, 0.05, 0.1])
    with pytest.raises(ValueError, match="same speed"):
        fit_line([0.5, 0.5, 0.0], [0.8, 0.9, 0.0])


def test_rejection_works_down_to_four_points_and_keeps_three():
    # 4 points, one far off: dropped, the 3 left are exact.  (Fewer than 3 would be
    # left by dropping from 3, so 3 points are never thinned.)
    speed = np.array([0.1, 0.2, 0.3, 0.4])
    duty = 1.5 * speed + 0.1
    duty[2] += 0.05
    fit = fit_line(speed, duty, reject_outliers=True)
    assert (fit.n_points, fit.n_rejected) == (3, 1)
    assert fit.slope == pytest.approx(1.5, rel=1e-9)


def test_rejection_repeats_until_none_is_dropped():
    # A point 0.3 duty off (the last duty, at the end of the lever) drags the first fit so
    # far that a second point, 0.01 off (5 floor sigmas), hides inside 3 sigma of it;
    # once the first is dropped and the line refitted, the second shows and goes too:
    # two passes, one point each, and the exact line.  Every moving point is either
    # kept or counted as rejected.
    speed, duty = exact_sweep()
    duty = duty.copy()
    duty[17] += 0.3
    duty[8] += 0.01
    first = np.polyfit(speed, duty, 1)
    assert abs(duty[8] - np.polyval(first, speed[8])) < 3 * 0.002   # hidden in the first pass
    fit = fit_line(speed, duty, reject_outliers=True)
    assert (fit.n_points, fit.n_rejected) == (16, 2)
    assert fit.n_points + fit.n_rejected == speed.size
    assert fit.slope == pytest.approx(1.5, rel=1e-9)
    assert fit.intercept == pytest.approx(0.1, abs=1e-9)


def test_a_rewired_robot_is_swept_with_the_polarity_found(tmp_path):
    # The sweep must drive the firmware with the polarity the check found, not the one
    # the profile believes: on a plant wired unlike its profile, the lines still come
    # out right (same bounds as mbot-105 above) and positive.
    profile = rewired_profile(tmp_path, (-1, 1), (1, 1))
    run = run_calibration(sim_robot_factory(profile), profile, seed=2)
    p = run.calibration.polarity
    assert (p.left_motor, p.right_motor, p.left_encoder, p.right_encoder) == (-1, 1, 1, 1)
    slope, intercept = line_errors(profile, run.calibration.lines)
    assert slope <= BOUNDS["mbot-105"][0] and intercept <= BOUNDS["mbot-105"][1]


@pytest.mark.parametrize("dead", [("left",), ("right",), ("gyro",)])
def test_one_dead_sensor_fails_the_polarity_check(dead):
    # The check needs a turn seen by the gyro and counts on both encoders (docs/lab.md).
    from botlab.experiments.calibrate.run import _raw_polarity_config, detect_polarity

    profile = load_profile("mbot-105")
    robot = RecordingRobot(sim_robot_factory(profile)(_raw_polarity_config(profile), terrain="mat", seed=1),
                           dead=dead)
    with pytest.raises(RuntimeError, match="polarity check failed"):
        detect_polarity(robot)


def test_a_weak_gyro_still_finds_the_polarity():
    # Only the sign of the turn rate matters: a gyro reading 5 % of the rate (well
    # under 1 rad/s here) gives the same answer.
    from botlab.experiments.calibrate.run import _raw_polarity_config, detect_polarity

    profile = load_profile("mbot-105")
    robot = RecordingRobot(sim_robot_factory(profile)(_raw_polarity_config(profile), terrain="mat", seed=1),
                           gyro_scale=0.05)
    polarity, trials = detect_polarity(robot)
    assert max(t["gyro_z_rad_s"] for t in trials) < 1.0
    g = profile.geometry
    assert (polarity.left_motor, polarity.right_motor) == (g.left_motor_polarity, g.right_motor_polarity)


def test_the_calibration_keeps_its_polarity_trials_and_a_utc_date(runs):
    from datetime import datetime, timezone

    _, run = runs[("mbot-105", 1)]
    assert len(run.polarity_trials) == 4
    date = datetime.fromisoformat(run.calibration.meta["date"])
    assert date.tzinfo is not None and date.utcoffset() == timezone.utc.utcoffset(None)
    assert date.microsecond == 0


def test_a_flat_line_fits_with_r2_one():
    # every point at the same duty: slope 0, and nothing left unexplained
    fit = fit_line([0.1, 0.2, 0.3], [0.5, 0.5, 0.5])
    assert (fit.slope, fit.intercept, fit.r2) == (pytest.approx(0.0, abs=1e-12), pytest.approx(0.5), 1.0)


def test_equal_speeds_are_refused_whatever_their_rounding():
    # Regression (found by the mutation run's follow-up): n sum v^2 - (sum v)^2 of equal
    # speeds is rounding noise, positive for about a third of speeds (0.01 m/s three
    # times gave a slope of 32).  Every speed from 0.01 to 0.7 m/s, 3, 5 and 7 points.
    for v in np.round(np.linspace(0.01, 0.7, 300), 4):
        for n in (3, 5, 7):
            with pytest.raises(ValueError, match="same speed"):
                fit_line([v] * n, [0.2 + 0.1 * i for i in range(n)])


def _gyroless_factory(profile, has_gyro: bool):
    """Robots whose gyro reads exactly 0 (botlab's board image has no IMU
    driver), saying so (has_gyro False) or not."""
    factory = sim_robot_factory(profile)

    def make(firmware, **options):
        robot = RecordingRobot(factory(firmware, **options), dead=("gyro",))
        robot.has_gyro = has_gyro
        return robot
    return make


def test_a_board_without_an_imu_is_calibrated_on_its_profiles_polarities_and_says_so():
    from botlab.experiments.calibrate.run import run_calibration

    profile = load_profile("mbot-105")
    run = run_calibration(_gyroless_factory(profile, has_gyro=False), profile, seed=1)
    g, p = profile.geometry, run.calibration.polarity
    assert (p.left_motor, p.right_motor, p.left_encoder, p.right_encoder) == (
        g.left_motor_polarity, g.right_motor_polarity, g.left_encoder_polarity, g.right_encoder_polarity)
    assert run.calibration.meta["polarity_source"] == "profile (the board has no IMU)"
    slope, intercept = line_errors(profile, run.calibration.lines)
    assert slope <= BOUNDS["mbot-105"][0] and intercept <= BOUNDS["mbot-105"][1]


def test_a_robot_with_an_imu_that_reads_nothing_still_fails_the_polarity_check():
    # a stock board's IMU reading 0 is a fault, not a board without one: no fallback
    from botlab.experiments.calibrate.run import run_calibration

    profile = load_profile("mbot-105")
    with pytest.raises(RuntimeError, match=r"gyro read exactly 0 throughout.*--assume-polarity"):
        run_calibration(_gyroless_factory(profile, has_gyro=True), profile, seed=1)


def test_assume_polarity_skips_the_check_and_takes_the_profiles():
    from botlab.experiments.calibrate.run import run_calibration

    profile = load_profile("mbot-105")
    run = run_calibration(_gyroless_factory(profile, has_gyro=True), profile, seed=1, assume_polarity=True)
    assert run.polarity_trials == []
    assert run.calibration.meta["polarity_source"] == "profile (assumed)"
