"""botlab.sim end to end on the shipped profiles: the issue's validation
numbers through the Python API.  Expected values come from the profile's
lines and the plant's closed-form equations (docs/simulator.md)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from botlab.cli import main
from botlab.core.drive import DriveCommand
from botlab.experiments.maze.world import parse_maze
from botlab.robot.profile import load_profile
from botlab.sim import LOG_COLUMNS, Region, Schedule, SimLog, Simulator, read_plant
from botlab.sim.plant import MotorLine

G = 9.80665


def line_speed(line: MotorLine, duty: float) -> float:
    """The calibration line inverted: duty = slope v + intercept."""
    return (duty - line.intercept) / line.slope


def battery_scale(plant, log: SimLog, k: int) -> float:
    return float(log.battery_v[k]) / plant.battery.nominal_voltage_v


def quiet(profile_name: str, **imu):
    """The shipped plant without loop jitter, gyro noise and rubbing."""
    profile = load_profile(profile_name)
    plant = read_plant(profile)
    plant = replace(plant, jitter_std_s=0.0, left_rub=replace(plant.left_rub, force_n=0.0),
                    right_rub=replace(plant.right_rub, force_n=0.0),
                    imu=replace(plant.imu, **imu) if imu else plant.imu)
    return profile, plant


@pytest.mark.parametrize("duty", [0.3, 0.45, 0.6, 0.75, 0.9, -0.3, -0.45, -0.6, -0.75, -0.9])
def test_steady_state_follows_the_profiles_lines_within_1_percent(duty):
    profile, plant = quiet("mbot-105")
    log = Simulator(profile, plant=plant).run(3.0, Schedule().hold(0.0, 3.0, DriveCommand.pwm(duty, duty)))
    end = len(log) - 1
    direction = "forward" if duty > 0 else "reverse"
    for side in ("left", "right"):
        line = getattr(getattr(plant, f"{side}_motor"), direction)
        expected = line_speed(line, duty)
        assert log[f"rim_{side}_m_s"][end] == pytest.approx(expected, rel=0.01)
        # the battery's sag is the only departure: with duty_eff = duty V_t / V_nom it is exact
        exact = line_speed(line, duty * battery_scale(plant, log, end))
        assert log[f"rim_{side}_m_s"][end] == pytest.approx(exact, rel=2e-3)


def test_step_response_has_the_configured_time_constant():
    profile, plant = quiet("mbot-105")
    tau = plant.left_motor.tau_s
    log = Simulator(profile, plant=plant).run(1.0, Schedule().hold(0.0, 1.0, DriveCommand.pwm(0.6, 0.6)))
    v_ss = float(np.mean(log.rim_left_m_s[-5:]))
    t, v = log.time_s, log.rim_left_m_s
    pick = (t > 0.0) & (t <= 3 * tau)
    # v = v_ss (1 - e^(-t/tau))  =>  ln(1 - v/v_ss) = -t / tau: fit the slope
    slope = np.polyfit(t[pick], np.log(1.0 - v[pick] / v_ss), 1)[0]
    assert -1.0 / slope == pytest.approx(tau, rel=0.02)


def test_counts_per_wheel_revolution_are_exact():
    profile, plant = quiet("mbot-105")
    log = Simulator(profile, plant=plant).run(4.0, Schedule().hold(0.0, 4.0, DriveCommand.pwm(0.6, 0.4)))
    cpr = profile.geometry.encoder_resolution * profile.geometry.gear_ratio
    left = np.floor(log.wheel_angle_left_rad * cpr / (2 * math.pi)).astype(np.int64) % 2**32
    right = (-np.floor(log.wheel_angle_right_rad * cpr / (2 * math.pi)).astype(np.int64)) % 2**32
    assert np.array_equal(log.count_left.astype(np.int64), left)
    assert np.array_equal(log.count_right.astype(np.int64), right)
    assert log.wheel_angle_left_rad[-1] > 3 * 2 * math.pi


def test_gyro_noise_has_the_configured_statistics():
    # 50 Hz: one sample per tick; density 0.005 -> sigma = 0.005 sqrt(50) = 0.0354 rad/s,
    # far above the 1.07e-3 LSB, whose quantisation adds LSB^2 / 12 to the variance.
    profile, plant = quiet("mbot-105", sample_rate_hz=50.0, noise_density_rad_s_sqrt_hz=0.005,
                           bias_drift_rad_s_sqrt_s=0.0)
    log = Simulator(profile, plant=plant).run(60.0)
    g = log.gyro_z_rad_s[log.gyro_new > 0]
    lsb = plant.imu.resolution_rad_s
    sigma = math.sqrt((0.005 * math.sqrt(50.0)) ** 2 + lsb**2 / 12)
    assert len(g) >= 2990
    assert np.std(g) == pytest.approx(sigma, rel=0.05)
    assert np.mean(g) == pytest.approx(plant.imu.bias_rad_s, abs=5 * sigma / math.sqrt(len(g)))
    # every reading is a whole number of LSBs
    assert np.allclose(np.round(g / lsb) * lsb, g, atol=1e-12)


def test_open_loop_straight_on_mbot_26_veers_as_its_lines_imply():
    profile, plant = quiet("mbot-26")
    log = Simulator(profile, plant=plant).run(10.0, Schedule().hold(0.0, 10.0, DriveCommand.pwm(0.5, 0.5)))
    k5, k10 = np.searchsorted(log.time_s, 5.0), len(log) - 1
    d = 0.5 * battery_scale(plant, log, k10)
    v_left = line_speed(plant.left_motor.forward, d)     # (0.5 - 0.1214) / 1.6411
    v_right = line_speed(plant.right_motor.forward, d)   # (0.5 - 0.09) / 1.5508
    w = (v_right - v_left) / plant.wheel_base_m          # > 0: to the left, as the report saw
    turned = log.heading_unwrapped_rad[k10] - log.heading_unwrapped_rad[k5]
    assert w > 0.2
    assert turned / (log.time_s[k10] - log.time_s[k5]) == pytest.approx(w, rel=0.01)


ARENA = """# cell_m: 0.5
#######
#     #
#S   G#
#     #
#######
"""


def test_a_wall_stops_the_robot_and_the_collision_is_counted_and_timed():
    maze = parse_maze(ARENA, "arena")
    profile, plant = quiet("mbot-105")
    # a symmetric robot drives straight at the east wall (x = 3.0)
    plant = replace(plant, right_motor=replace(plant.left_motor, polarity=plant.right_motor.polarity),
                    right_wheel_radius_m=plant.left_wheel_radius_m)
    sim = Simulator(profile, plant=plant, maze=maze)
    log = sim.run(10.0, Schedule().hold(0.0, 10.0, DriveCommand.pwm(0.6, 0.6)))
    r = profile.geometry.body_radius_m
    assert np.all(log.x_m <= 3.0 - r + 1e-9)        # never through the wall
    assert log.x_m[-1] == pytest.approx(3.0 - r, abs=1e-6)
    assert log.collisions[-1] == 1
    assert log.in_contact[-1] == 1
    # (3.0 - 0.1 - 0.75) m at v = (0.6 - 0.0922) / 1.449 = 0.350 m/s (+ tau of lag): arrives ~6.2 s
    v = line_speed(plant.left_motor.forward, 0.6)
    arrival = (3.0 - r - 0.75) / v + plant.left_motor.tau_s
    assert log.contact_time_s[-1] == pytest.approx(10.0 - arrival, abs=0.1)
    # stalled: the wheels stop, the encoders and the odometry stop too
    assert abs(log.rim_left_m_s[-1]) < 0.01
    k9 = np.searchsorted(log.time_s, 9.0)
    assert log.odo_x_m[-1] - log.odo_x_m[k9] == pytest.approx(0.0, abs=1e-4)


def test_on_sand_open_loop_error_grows_while_the_closed_loop_converges():
    profile, plant = quiet("mbot-105")
    sp = 0.3
    firmware_lines = {"calibration": None}

    def run(mode: str, terrain: str) -> SimLog:
        # the firmware knows the plant's own lines, as after `botlab calibrate` on the mat
        from botlab.robot.config import firmware_config
        fw = firmware_config(profile, **firmware_lines)
        fw = replace(fw, drive=replace(fw.drive, left_calibration=_lines(plant.left_motor),
                                       right_calibration=_lines(plant.right_motor)))
        sim = Simulator(profile, plant=plant, firmware=fw)
        return sim.run(30.0, Schedule().terrain(0.0, terrain).hold(0.0, 30.0, DriveCommand.wheels(mode, sp, sp)))

    def speed(log: SimLog) -> float:
        late = log.time_s >= 25.0
        return float(np.mean(0.5 * (log.rim_left_m_s[late] + log.rim_right_m_s[late])))

    err_mat = abs(speed(run("open_loop", "mat")) - sp)
    err_sand = abs(speed(run("open_loop", "sand")) - sp)
    # extra rolling resistance c_rr N per wheel costs c_rr N tau / m_eq of speed
    n = plant.mass_kg * G * plant.drive_load_fraction / 2
    m_eq = plant.mass_kg / 2 + plant.rim_mass_kg
    loss = plant.terrains["sand"].rolling_resistance * n * plant.left_motor.tau_s / m_eq
    assert err_sand == pytest.approx(loss, rel=0.05)
    assert err_sand > 10 * err_mat
    pid = run("wheel_pid", "sand")
    assert speed(pid) == pytest.approx(sp, rel=0.01)
    late = pid.time_s >= 25.0
    assert float(np.mean(pid.measured_left_m_s[late])) == pytest.approx(sp, rel=0.01)


def _lines(motor):
    from botlab.core.wheel_calibration import CalibrationLine, WheelCalibrationConfig
    return WheelCalibrationConfig(CalibrationLine(motor.forward.slope, motor.forward.intercept),
                                  CalibrationLine(motor.reverse.slope, motor.reverse.intercept))


def test_a_frozen_gyro_repeats_its_value():
    profile = load_profile("mbot-105")
    schedule = Schedule().hold(0.0, 4.0, DriveCommand.pwm(-0.4, 0.4)).imu_fault(2.0, "freeze")
    log = Simulator(profile, seed=4).run(4.0, schedule)
    # The tick nearest 2 s may come (jitter) just before the sample of 2 s that
    # the freeze then holds: look from one tick later on.
    before = log.gyro_z_rad_s[(log.time_s > 1.0) & (log.time_s < 2.0)]
    after = log.gyro_z_rad_s[log.time_s > 2.02]
    assert np.unique(before).size >= 3          # a live gyro: noise (about one LSB)
    assert abs(after[0]) > 1.0                  # it froze while turning...
    assert np.all(after == after[0])            # ...and repeats that value bit for bit
    assert np.all(log.gyro_new[log.time_s > 2.02] >= 1)  # while samples keep arriving
    assert log.heading_unwrapped_rad[-1] - log.heading_unwrapped_rad[log.time_s <= 2.02][-1] > 1.0


def test_same_seed_same_bits_other_seed_other_noise():
    schedule = Schedule().hold(0.0, 5.0, DriveCommand.body("frame_advanced", 0.3, 0.4))
    a = Simulator(load_profile("mbot-26"), seed=7).run(5.0, schedule)
    b = Simulator(load_profile("mbot-26"), seed=7).run(5.0, schedule)
    c = Simulator(load_profile("mbot-26"), seed=8).run(5.0, schedule)
    assert a.data.tobytes() == b.data.tobytes()
    n = min(len(a), len(c))
    assert np.count_nonzero(a.gyro_z_rad_s[:n] != c.gyro_z_rad_s[:n]) > n // 2
    assert np.count_nonzero(a.measured_dt_s[:n] != c.measured_dt_s[:n]) > n // 2


def test_incremental_advance_equals_one_run():
    cmd = DriveCommand.body("frame_advanced", 0.25, 0.3)
    whole = Simulator(load_profile("mbot-105"), seed=3).run(2.0, Schedule().hold(0.0, 2.0, cmd))
    sim = Simulator(load_profile("mbot-105"), seed=3)
    parts = []
    for k in range(20):  # the host sends the command every 0.1 s
        sim.command(cmd)
        parts.append(sim.advance(0.1))
    step = SimLog.concat(parts)
    assert step.data.tobytes() == whole.data.tobytes()
    assert sim.time_s == pytest.approx(2.0)
    assert sim.last.data.tobytes() == step.data[-1:].tobytes()


def test_terrain_regions_and_events():
    profile, plant = quiet("mbot-105")
    strip = Region(1.0, -5.0, 1.5, 5.0, "sand")
    log = Simulator(profile, plant=plant, regions=[strip]).run(
        8.0, Schedule().hold(0.0, 8.0, DriveCommand.wheels("open_loop", 0.3, 0.3)).imu_fault(1.0, "zero"))
    assert np.any(log.terrain_left == 1) and np.any(log.terrain_right == 1)
    assert np.all(log.gyro_z_rad_s[log.time_s > 1.0 + 1e-9] == 0.0)
    with pytest.raises(ValueError, match="unknown terrain 'ice'"):
        Schedule().terrain(0.0, "ice")
    with pytest.raises(ValueError, match="unknown IMU fault"):
        Schedule().imu_fault(0.0, "melted")
    with pytest.raises(ValueError, match="event time"):
        Schedule().terrain(-1.0, "sand")


def test_log_columns_and_csv_round_trip(tmp_path):
    log = Simulator(load_profile("mbot-105"), seed=2).run(1.0, Schedule().hold(0.0, 1.0, DriveCommand.pwm(0.4, 0.4)))
    for name in ("time_s", "x_m", "y_m", "heading_rad", "rim_left_m_s", "ground_right_m_s", "odo_x_m",
                 "measured_left_m_s", "duty_left", "count_left", "gyro_z_rad_s", "mode", "collisions"):
        assert name in LOG_COLUMNS
    assert log.data.shape == (len(log), len(LOG_COLUMNS))
    path = log.to_csv(tmp_path / "run.csv")
    back = SimLog.from_csv(path)
    assert np.array_equal(back.data, log.data)


def test_cli_sim_writes_the_log(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["sim", "--robot", "mbot-105", "--duration", "2", "--vx", "0.2", "--wz", "0.5",
                 "--seed", "3", "--log", str(out), "--json"]) == 0
    import json
    result = json.loads(capsys.readouterr().out)
    log = SimLog.from_csv(out)
    assert result["rows"] == len(log)
    assert result["true_pose"][0] == pytest.approx(float(log.x_m[-1]))
    # 2 s at 0.5 rad/s (after the rise): the robot turned left by most of 1 rad
    assert 0.6 < log.heading_unwrapped_rad[-1] < 1.05


def test_mbot_26_rubs_sporadically_and_105_never():
    schedule = Schedule().hold(0.0, 30.0, DriveCommand.pwm(0.5, 0.5))
    log26 = Simulator(load_profile("mbot-26"), seed=5).run(30.0, schedule)
    log105 = Simulator(load_profile("mbot-105"), seed=5).run(30.0, schedule)
    rubbing = log26.rub_left_n > 0
    # left: episodes of ~0.4 s every ~4 s -> ~10 % of the time (3 episodes at least in 30 s)
    assert 0.02 < rubbing.mean() < 0.3
    assert np.count_nonzero(np.diff(rubbing.astype(int)) == 1) >= 3
    assert np.all(log105.rub_left_n == 0) and np.all(log105.rub_right_n == 0)


def test_the_battery_drains_over_a_run():
    log = Simulator(load_profile("mbot-105"), seed=1).run(20.0, Schedule().hold(0.0, 20.0, DriveCommand.pwm(0.8, 0.8)))
    assert log.battery_charge[-1] < log.battery_charge[0]
    # idle 0.8 A plus the motors for 20 s of a 6 Ah pack: at least 0.8 * 20 / 3600 / 6 = 7.4e-4
    assert log.battery_charge[0] - log.battery_charge[-1] > 7.4e-4
    assert log.battery_v[-1] < log.battery_v[0]
