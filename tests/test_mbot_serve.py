"""The simulator served as an MBot board (botlab.mbot.board, botlab.mbot.serve).

Every message is read and every command written with mbot_lcm_msgs types generated
here, independently of the project's: the test writes its own .lcm definitions from
the MBot's facts (field names, types and order of mbot_lcm_msgs), runs the pinned
lcm-gen on them and loads the classes from their files.  The expected numbers come
from the profile's facts (counts per revolution, wheel radii, the plant's motor
lines), the closed form of the stock conventions, or the simulator's truth; never
from the board's own output.  LCM is memq:// only; serial is pseudo-terminals only.
"""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import lcm
import numpy as np
import pytest

from botlab.mbot.board import Board
from botlab.mbot.transport import open_serial
from botlab.robot.profile import load_profile

ROBOT = "mbot-105"
PROFILE = load_profile(ROBOT)
RATE_HZ = 220.0
PERIOD_S = 1.0 / RATE_HZ
HOST_EPOCH_US = 1_700_000_000_000_000  # the host's clock when the board boots (any value)
BOARD_CHANNELS = ("MBOT_ENCODERS", "MBOT_ODOMETRY", "MBOT_IMU", "MBOT_VEL", "MBOT_MOTOR_VEL",
                  "MBOT_ANALOG_IN", "MBOT_MOTOR_PWM")

# mbot_lcm_msgs as the MBot defines it (package, type names, fields in order).
DEFINITIONS = {
    "timestamp_t": "int64_t utime;",
    "twist2D_t": "int64_t utime; float vx; float vy; float wz;",
    "pose2D_t": "int64_t utime; float x; float y; float theta;",
    "mbot_motor_pwm_t": "int64_t utime; float pwm[3];",
    "mbot_motor_vel_t": "int64_t utime; float velocity[3];",
    "mbot_encoders_t": "int64_t utime; int64_t ticks[3]; int32_t delta_ticks[3]; int32_t delta_time;",
    "mbot_imu_t": "int64_t utime; float gyro[3]; float accel[3]; float mag[3]; float angles_rpy[3]; "
                  "float angles_quat[4]; float temp;",
    "mbot_analog_t": "int64_t utime; int16_t raw[4]; float volts[4];",
}
CHANNEL_TYPES = {
    "MBOT_TIMESYNC": "timestamp_t", "MBOT_ODOMETRY": "pose2D_t", "MBOT_ODOMETRY_RESET": "pose2D_t",
    "MBOT_VEL_CMD": "twist2D_t", "MBOT_IMU": "mbot_imu_t", "MBOT_ENCODERS": "mbot_encoders_t",
    "MBOT_ENCODERS_RESET": "mbot_encoders_t", "MBOT_ANALOG_IN": "mbot_analog_t",
    "MBOT_MOTOR_PWM_CMD": "mbot_motor_pwm_t", "MBOT_MOTOR_VEL_CMD": "mbot_motor_vel_t",
    "MBOT_MOTOR_VEL": "mbot_motor_vel_t", "MBOT_MOTOR_PWM": "mbot_motor_pwm_t", "MBOT_VEL": "twist2D_t",
}


@pytest.fixture(scope="module")
def types(tmp_path_factory) -> dict[str, type]:
    """Type name -> class, generated here by lcm-gen from our own definitions."""
    folder = tmp_path_factory.mktemp("independent_lcmtypes")
    source = folder / "mbot_lcm_msgs.lcm"
    source.write_text("package mbot_lcm_msgs;\n" + "".join(
        f"struct {name} {{ {fields} }}\n" for name, fields in DEFINITIONS.items()), encoding="utf-8")
    lcm_gen = Path(lcm.LCM_BIN_DIR) / "lcm-gen"
    subprocess.run([str(lcm_gen), "-p", "--ppath", str(folder / "py"), str(source)], check=True,
                   capture_output=True)
    classes = {}
    for name in DEFINITIONS:
        path = folder / "py" / "mbot_lcm_msgs" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(f"independent_mbot_lcm_msgs_{name}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        classes[name] = getattr(module, name)
    # generated here, not the project's build
    assert all(cls.__module__.startswith("independent_") for cls in classes.values())
    return classes


class Rig:
    """A served board on a memq:// bus and a host on the same bus, speaking the
    independent types; ``advance`` returns what the board published meanwhile."""

    def __init__(self, types, *, timesync="bus", seed=1, robot=ROBOT):
        from botlab.mbot import serve

        self.types = types
        self.lc = lcm.LCM("memq://")
        self.inbox: list[tuple[str, object]] = []
        self.subscriptions = [self.lc.subscribe(channel, self._on_message) for channel in BOARD_CHANNELS]
        self.served = serve(self.lc, robot=robot, seed=seed, timesync=timesync, record=True)
        self.board = self.served.board

    def _on_message(self, channel, data):
        self.inbox.append((channel, self.types[CHANNEL_TYPES[channel]].decode(data)))

    def send(self, channel, **fields):
        message = self.types[CHANNEL_TYPES[channel]]()
        for name, value in fields.items():
            setattr(message, name, value)
        self.lc.publish(channel, message.encode())

    def sync(self) -> int:
        """A TIMESYNC from a host whose clock reads HOST_EPOCH_US at board time 0."""
        utime = HOST_EPOCH_US + int(round(self.board.time_s * 1e6))
        self.send("MBOT_TIMESYNC", utime=utime)
        return utime

    def advance(self, seconds, *, sync_every_s=None):
        """Runs `seconds`; with sync_every_s the host sends TIMESYNC that often."""
        if sync_every_s is None:
            self.served.advance(seconds)
        else:
            left = seconds
            while left > 1e-9:
                self.sync()
                chunk = min(sync_every_s, left)
                self.served.advance(chunk)
                left -= chunk
        while self.lc.handle_timeout(0) > 0:
            pass
        out, self.inbox = self.inbox, []
        return out

    def close(self):
        self.served.close()
        for subscription in self.subscriptions:  # no cycle through the bus outlives the test
            self.lc.unsubscribe(subscription)
        self.subscriptions = []  # a subscription holds its handler, and so this rig


@pytest.fixture
def rig(types):
    made = Rig(types)
    yield made
    made.close()


def of(messages, channel):
    return [m for c, m in messages if c == channel]


# ---- the link: TIMESYNC, rates, the clock ------------------------------------------

def test_nothing_is_published_before_a_timesync(rig):
    rig.send("MBOT_VEL_CMD", vx=0.2, vy=0.0, wz=0.0)  # held, but the link is down
    assert rig.advance(2.0) == []
    assert rig.board.published.total() == 0
    assert abs(rig.board.truth["rim_left_m_s"]) < 1e-9   # the motors stay at 0 meanwhile
    rig.sync()
    assert {c for c, _ in rig.advance(0.1)} == set(BOARD_CHANNELS)


def test_every_channel_at_the_main_loop_rate_stamped_with_the_timesync_clock(rig):
    rig.advance(0.3)
    sync_utime = rig.sync()
    sync_time_s = rig.board.time_s
    messages = rig.advance(1.0)
    for channel in BOARD_CHANNELS:
        assert abs(len(of(messages, channel)) - RATE_HZ) <= 1, channel
    encoders = of(messages, "MBOT_ENCODERS")
    utimes = np.array([m.utime for m in encoders])
    # the board's clock: the TIMESYNC's utime plus the sim time since it, µs
    rows = rig.board.log
    ticks_after = rows.time_s[rows.time_s > sync_time_s + 1e-9]
    expected = sync_utime + np.round(ticks_after * 1e6).astype(np.int64) - round(sync_time_s * 1e6)
    assert np.array_equal(utimes, expected[:len(utimes)])
    # every message of a pass carries the pass's stamp; passes one period apart
    assert all(m.utime == encoders[0].utime for m in (of(messages, c)[0] for c in BOARD_CHANNELS))
    assert abs(np.mean(np.diff(utimes)) - PERIOD_S * 1e6) < 5.0
    # delta_time is the µs between two ENCODERS messages
    assert [m.delta_time for m in encoders[1:]] == list(np.diff(utimes))


def test_vel_cmd_drives_forward_and_encoders_odometry_match_the_truth(rig):
    rig.sync()
    first = of(rig.advance(0.05), "MBOT_ENCODERS")[-1]
    start = rig.board.truth
    rig.send("MBOT_VEL_CMD", vx=0.2, vy=0.0, wz=0.0)
    messages = rig.advance(3.0, sync_every_s=0.5)
    truth = rig.board.truth
    assert truth["x_m"] - start["x_m"] > 0.5           # forward is +x (REP 103)
    last_encoders = of(messages, "MBOT_ENCODERS")[-1]
    counts_per_rev = PROFILE.geometry.encoder_resolution * PROFILE.geometry.gear_ratio  # 20 * 78
    for wheel, side, sign in ((0, "left", +1), (1, "right", -1)):  # mbot-105: the right axis points outward
        radius_m = getattr(PROFILE.plant_geometry, f"{side}_wheel_radius_m")
        # each wheel's rim travel from the truth's wheel angle, in counts
        rim_m = (truth[f"wheel_angle_{side}_rad"] - start[f"wheel_angle_{side}_rad"]) * radius_m
        expected_counts = rim_m / (2 * math.pi * radius_m) * counts_per_rev
        moved = last_encoders.ticks[wheel] - first.ticks[wheel]
        assert np.sign(moved) == sign, side
        assert abs(abs(moved) - expected_counts) <= 2, side
        # the same from the distance the robot drove (a straight-ish run: within 3 %)
        distance_m = math.hypot(truth["x_m"] - start["x_m"], truth["y_m"] - start["y_m"])
        assert abs(abs(moved) / (distance_m / (2 * math.pi * radius_m) * counts_per_rev) - 1) < 0.03, side
        # delta_ticks add up to the ticks
        assert sum(m.delta_ticks[wheel] for m in of(messages, "MBOT_ENCODERS")) == moved
    odometry = of(messages, "MBOT_ODOMETRY")[-1]
    # the firmware's odometry starts at the truth's pose; nominal radius 0.042 against the true
    # 0.04205/0.042: within 1 cm after 0.6 m
    assert abs(odometry.x - truth["x_m"]) < 0.01 and abs(odometry.y - truth["y_m"]) < 0.01
    assert odometry.x > 0.5
    vel = of(messages, "MBOT_VEL")[-1]
    assert abs(vel.vx - 0.2) < 0.05 and vel.vy == 0.0
    # MOTOR_VEL in wheel sense: forward is a negative right wheel
    motor_vel = np.mean([m.velocity for m in of(messages, "MBOT_MOTOR_VEL")[-110:]], axis=0)
    nominal_r = PROFILE.geometry.wheel_radius_m
    assert motor_vel[0] > 0 > motor_vel[1]
    assert abs(motor_vel[0] * nominal_r - 0.2) < 0.02 and abs(-motor_vel[1] * nominal_r - 0.2) < 0.02


def test_imu_and_analog_in(rig):
    rig.sync()
    rig.send("MBOT_VEL_CMD", vx=0.0, vy=0.0, wz=1.0)
    start_heading = rig.board.truth["heading_unwrapped_rad"]
    messages = rig.advance(2.0, sync_every_s=0.5)
    imu = of(messages, "MBOT_IMU")
    turned = rig.board.truth["heading_unwrapped_rad"] - start_heading
    assert turned > 1.0                                       # counter-clockwise
    # the board's integral of its gyro follows the true turn (bias 0.002 rad/s, noise)
    assert abs(imu[-1].angles_rpy[2] - imu[0].angles_rpy[2] - turned) < 0.05
    yaw = imu[-1].angles_rpy[2]
    assert np.allclose(imu[-1].angles_quat, [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)], atol=1e-6)
    assert imu[-1].gyro[2] > 0.5 and list(imu[-1].gyro[:2]) == [0.0, 0.0]
    assert np.allclose(imu[-1].accel, [0, 0, 9.81], atol=1e-5) and imu[-1].temp == 25.0
    analog = of(messages, "MBOT_ANALOG_IN")[-1]
    battery_v = rig.board.truth["battery_v"]
    assert abs(analog.volts[3] - battery_v) < 1e-5           # the divider undone
    assert analog.raw[3] == round(battery_v / 5 / 3.3 * 4095)  # 12-bit code at the pin
    assert list(analog.raw[:3]) == [0, 0, 0]


# ---- the watchdog -----------------------------------------------------------------

def test_watchdog_stops_motors_and_publishing_one_second_after_the_last_timesync(rig):
    rig.sync()
    rig.send("MBOT_VEL_CMD", vx=0.2, vy=0.0, wz=0.0)
    rig.advance(1.5, sync_every_s=0.5)  # only TIMESYNC refreshes the timer: 1.5 s on one command
    assert rig.board.truth["rim_left_m_s"] > 0.15
    last_sync_utime = rig.sync()
    last_sync_s = rig.board.time_s
    messages = []
    for _ in range(3):  # the host goes on commanding for 0.75 s, but sends no TIMESYNC
        rig.send("MBOT_VEL_CMD", vx=0.2, vy=0.0, wz=0.0)
        messages += rig.advance(0.25)
    messages += rig.advance(1.25)
    deadline_s = last_sync_s + 1.0
    # publishing stopped: the last stamp is within the second (and within a tick of its end)
    last_utime = max(m.utime for _, m in messages)
    assert last_sync_utime + 1e6 - 1.25 * PERIOD_S * 1e6 <= last_utime <= last_sync_utime + 1e6
    # the motors: every pass after the deadline has zero duty, the ones before drive
    log = rig.board.log
    after = log.time_s > deadline_s
    assert np.all(log.duty_left[after] == 0.0) and np.all(log.duty_right[after] == 0.0)
    assert log.time_s[after][0] <= deadline_s + 1.25 * PERIOD_S  # within 1 s + one tick
    before = (log.time_s > last_sync_s) & (log.time_s <= deadline_s - 0.002)
    assert np.all(np.abs(log.duty_left[before]) > 0.1)
    # the robot stops: its speed decays (first order, tau 0.1 s) to rest
    speed = (log.rim_left_m_s + log.rim_right_m_s) / 2
    at = np.searchsorted(log.time_s, [deadline_s, deadline_s + 0.3, deadline_s + 0.9])
    assert speed[at[1]] < 0.2 * speed[at[0]] and abs(speed[at[2]]) < 0.005
    assert rig.board.timeouts == 1 and rig.board.held_command is None
    # a new TIMESYNC brings the link back; the old command is not restarted
    rig.sync()
    resumed = rig.advance(0.5)
    assert {c for c, _ in resumed} == set(BOARD_CHANNELS)
    assert abs(rig.board.truth["rim_left_m_s"]) < 0.005
    rig.send("MBOT_VEL_CMD", vx=0.2, vy=0.0, wz=0.0)
    rig.advance(0.8, sync_every_s=0.4)
    assert rig.board.truth["rim_left_m_s"] > 0.15
    # a command sent while the link is down is held, and drives once a TIMESYNC brings it up
    assert rig.advance(1.5) and rig.board.timeouts == 2
    rig.send("MBOT_VEL_CMD", vx=-0.2, vy=0.0, wz=0.0)
    assert rig.advance(0.5) == [] and abs(rig.board.truth["rim_left_m_s"]) < 0.005
    rig.sync()
    rig.advance(0.8)
    assert rig.board.truth["rim_left_m_s"] < -0.15


# ---- the drive modes --------------------------------------------------------------

def _steady(log, column, from_s):
    return float(np.mean(log[column][log.time_s > from_s]))


def test_motor_pwm_cmd_drives_the_h_bridges_to_the_plants_line_speed(rig):
    rig.sync()
    # H-bridge duties: the right motor is mirrored (polarity -1), so -0.5 drives it forward
    rig.send("MBOT_MOTOR_PWM_CMD", pwm=[0.5, -0.5, 0.0])
    messages = rig.advance(2.5, sync_every_s=0.5)
    log = rig.board.log
    from_s = log.time_s[-1] - 0.5        # 2 s after the step: 20 time constants
    battery = _steady(log, "battery_v", from_s) / PROFILE.raw["plant"]["battery"]["nominal_voltage_v"]
    for wheel, side in ((0, "left"), (1, "right")):
        line = getattr(PROFILE.plant_motors, side).forward  # duty = slope * v + intercept
        expected_m_s = (0.5 * battery - line.intercept) / line.slope
        assert abs(_steady(log, f"rim_{side}_m_s", from_s) / expected_m_s - 1) < 0.01, side
        # MOTOR_VEL reports the wheel's rad/s in wheel sense
        reported = np.mean([m.velocity[wheel] for m in of(messages, "MBOT_MOTOR_VEL")[-110:]])
        radius_m = getattr(PROFILE.plant_geometry, f"{side}_wheel_radius_m")
        sign = 1 if side == "left" else -1
        assert abs(reported / (sign * expected_m_s / radius_m) - 1) < 0.02, side
    assert np.allclose(of(messages, "MBOT_MOTOR_PWM")[-1].pwm, [0.5, -0.5, 0.0])


def test_motor_vel_cmd_reaches_the_commanded_wheel_speed(rig):
    rig.sync()
    rig.send("MBOT_MOTOR_VEL_CMD", velocity=[6.0, -6.0, 0.0])   # rad/s, wheel sense: both forward
    messages = rig.advance(2.5, sync_every_s=0.5)
    log = rig.board.log
    late = log.time_s > log.time_s[-1] - 0.5
    for wheel, side, sign in ((0, "left", 1), (1, "right", -1)):
        # the true wheel's angular speed (the truth's wheel angle over the last 0.5 s)
        angle = log[f"wheel_angle_{side}_rad"][late]
        rate = (angle[-1] - angle[0]) / (log.time_s[late][-1] - log.time_s[late][0])
        assert abs(rate / 6.0 - 1) < 0.03, side
        reported = np.mean([m.velocity[wheel] for m in of(messages, "MBOT_MOTOR_VEL")[-110:]])
        assert abs(reported / (sign * 6.0) - 1) < 0.03, side
    assert rig.board.truth["x_m"] > 0.2


def test_encoders_reset_writes_the_counters_and_they_count_on(rig):
    rig.sync()
    rig.send("MBOT_VEL_CMD", vx=0.2, vy=0.0, wz=0.0)
    before = of(rig.advance(0.6, sync_every_s=0.3), "MBOT_ENCODERS")[-1]
    assert before.ticks[0] > 100 and before.ticks[1] < -100    # counted away from 0 first
    rig.sync()
    rig.send("MBOT_ENCODERS_RESET", ticks=[1000, -2000, 0], delta_ticks=[0, 0, 0], delta_time=0)
    encoders = of(rig.advance(0.6, sync_every_s=0.3), "MBOT_ENCODERS")
    # the reset is handled between two passes: the next message holds the requested
    # ticks plus the counts of that one pass (moving at 0.2 m/s: about 5 a pass)
    first = encoders[0]
    assert [first.ticks[w] - first.delta_ticks[w] for w in (0, 1)] == [1000, -2000] and first.ticks[2] == 0
    assert 2 <= first.delta_ticks[0] <= 9 and -9 <= first.delta_ticks[1] <= -2   # no jump: a reset is not motion
    for wheel, requested in ((0, 1000), (1, -2000)):
        assert encoders[-1].ticks[wheel] - requested == sum(m.delta_ticks[wheel] for m in encoders)
    assert encoders[-1].ticks[0] > 1000 + 100 and encoders[-1].ticks[1] < -2000 - 100


def test_odometry_reset_sets_the_pose(rig):
    rig.sync()
    rig.advance(0.1)
    rig.send("MBOT_ODOMETRY_RESET", x=1.0, y=-2.0, theta=0.5)
    odometry = of(rig.advance(0.05), "MBOT_ODOMETRY")[0]
    assert (odometry.x, odometry.y) == (1.0, -2.0) and odometry.theta == pytest.approx(0.5, abs=1e-7)
    rig.send("MBOT_VEL_CMD", vx=0.2, vy=0.0, wz=0.0)
    odometry = of(rig.advance(1.0, sync_every_s=0.5), "MBOT_ODOMETRY")[-1]
    # forward along the reset heading 0.5 rad
    moved = (odometry.x - 1.0, odometry.y + 2.0)
    assert math.hypot(*moved) > 0.1
    assert abs(math.atan2(moved[1], moved[0]) - 0.5) < 0.1


# ---- bad input ---------------------------------------------------------------------

NAN, INF = float("nan"), float("inf")
BAD_COMMANDS = [
    ("MBOT_VEL_CMD", {"vx": NAN, "vy": 0.0, "wz": 0.0}),
    ("MBOT_VEL_CMD", {"vx": 0.1, "vy": 0.0, "wz": INF}),
    ("MBOT_VEL_CMD", {"vx": 0.1, "vy": -INF, "wz": 0.0}),
    ("MBOT_VEL_CMD", {"vx": 1e4, "vy": 0.0, "wz": 0.0}),
    ("MBOT_MOTOR_PWM_CMD", {"pwm": [NAN, 0.0, 0.0]}),
    ("MBOT_MOTOR_PWM_CMD", {"pwm": [0.5, INF, 0.0]}),
    ("MBOT_MOTOR_PWM_CMD", {"pwm": [1.01, 0.0, 0.0]}),
    ("MBOT_MOTOR_PWM_CMD", {"pwm": [0.0, -1.5, 0.0]}),
    ("MBOT_MOTOR_VEL_CMD", {"velocity": [NAN, 0.0, 0.0]}),
    ("MBOT_MOTOR_VEL_CMD", {"velocity": [1e6, -1e6, 0.0]}),
    ("MBOT_ODOMETRY_RESET", {"x": NAN, "y": 0.0, "theta": 0.0}),
    ("MBOT_ODOMETRY_RESET", {"x": 0.0, "y": 0.0, "theta": INF}),
    ("MBOT_ODOMETRY_RESET", {"x": 1e9, "y": 0.0, "theta": 0.0}),
    ("MBOT_ENCODERS_RESET", {"ticks": [2**63 - 1, 0, 0], "delta_ticks": [0, 0, 0], "delta_time": 0}),
    ("MBOT_TIMESYNC", {"utime": -1}),
]


@pytest.mark.parametrize("channel, fields", BAD_COMMANDS, ids=[f"{c}-{i}" for i, (c, _) in enumerate(BAD_COMMANDS)])
def test_a_bad_command_is_refused_and_counted_the_robot_keeps_its_state(rig, channel, fields):
    rig.sync()
    rig.send("MBOT_VEL_CMD", vx=0.2, vy=0.0, wz=0.0)
    before = of(rig.advance(1.0, sync_every_s=0.5), "MBOT_ODOMETRY")[-1]
    held = rig.board.held_command
    rig.sync()
    rig.send(channel, **fields)
    messages = rig.advance(0.5, sync_every_s=0.25)
    assert rig.board.refused[channel] == 1 and sum(rig.board.refused.values()) == 1
    assert rig.board.refusals[-1].startswith(channel)
    assert rig.board.held_command == held
    assert rig.board.truth["rim_left_m_s"] > 0.15          # still driving the last safe command
    after = of(messages, "MBOT_ODOMETRY")
    assert after[0].x >= before.x and math.isfinite(after[-1].x) and after[-1].x > before.x
    assert all(math.isfinite(v) for m in of(messages, "MBOT_MOTOR_PWM") for v in m.pwm)
    assert rig.board.timeouts == 0


def test_wrong_fingerprint_and_short_lcm_messages_are_counted_serving_goes_on(rig, types):
    rig.sync()
    pose = types["pose2D_t"]()  # the same size as a twist2D_t, another fingerprint
    rig.lc.publish("MBOT_VEL_CMD", pose.encode())
    rig.lc.publish("MBOT_MOTOR_PWM_CMD", b"\x00\x01")
    messages = rig.advance(0.2)
    assert rig.served.transport.dropped == {"undecodable MBOT_VEL_CMD": 1, "undecodable MBOT_MOTOR_PWM_CMD": 1}
    assert len(of(messages, "MBOT_ENCODERS")) > 40 and rig.board.received["MBOT_VEL_CMD"] == 0
    rig.send("MBOT_VEL_CMD", vx=0.2, vy=0.0, wz=0.0)
    rig.advance(0.8, sync_every_s=0.5)
    assert rig.board.truth["rim_left_m_s"] > 0.15


def test_a_boards_own_channel_sent_to_it_is_ignored_and_counted():
    board = Board(ROBOT, 1)
    assert not board.handle("MBOT_ENCODERS", {"utime": 0, "ticks": [0, 0, 0], "delta_ticks": [0, 0, 0],
                                              "delta_time": 0})
    assert board.ignored == {"MBOT_ENCODERS": 1} and not board.refused
    assert not board.handle("MBOT_VEL_CMD", {"utime": 0, "vx": 0.1})  # missing fields: malformed
    assert board.refused == {"MBOT_VEL_CMD": 1}


# ---- the Python API ----------------------------------------------------------------

def test_bridge_mode_supplies_timesync_itself(types):
    rig = Rig(types, timesync="bridge")
    try:
        messages = rig.advance(2.0)  # no TIMESYNC from anyone on the bus
        encoders = of(messages, "MBOT_ENCODERS")
        assert abs(len(encoders) - 2 * RATE_HZ) <= 2 and rig.board.timeouts == 0
        utimes = np.diff([m.utime for m in encoders])
        assert np.all(utimes > 0) and abs(np.mean(utimes) - PERIOD_S * 1e6) < 5.0
    finally:
        rig.close()


def test_serve_is_importable_lazily_and_callable():
    code = ("import sys, botlab.mbot; light = 'botlab.mbot.serve' not in sys.modules and 'botlab.sim' not in "
            "sys.modules; from botlab.mbot import serve; import botlab.mbot.serve as m; "
            "print(light, callable(serve), m is serve, callable(m.serve_serial))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["True", "True", "True", "True"]


def test_the_examples_in_the_docstrings_run():
    import doctest

    from botlab.mbot import board, serve

    for module in (board, serve):
        failures, tried = doctest.testmod(module, verbose=False)
        assert tried > 0 and failures == 0, module.__name__


def test_bad_arguments_of_the_api():
    from botlab.mbot import serve

    lc = lcm.LCM("memq://")
    with pytest.raises(ValueError, match="timesync"):
        serve(lc, timesync="sometimes")
    for rate_hz in (0.0, -1.0, NAN, INF):
        with pytest.raises(ValueError, match="loop rate"):
            Board(ROBOT, 1, rate_hz=rate_hz)
    with pytest.raises(ValueError, match="30 Hz main loop"):  # the derivative filters' Nyquist
        Board(ROBOT, 1, rate_hz=30.0)
    served = serve(lc)
    with pytest.raises(ValueError, match="rate"):
        served.run(0.1, rate=0.0)
    with pytest.raises(ValueError, match="duration"):
        served.advance(NAN)
    served.close()


def test_board_rate_is_an_option():
    board = Board(ROBOT, 1, rate_hz=100.0)
    board.handle("MBOT_TIMESYNC", {"utime": 0})
    published = board.run_for(0.9)
    assert abs(sum(1 for c, _ in published if c == "MBOT_ENCODERS") - 90) <= 1


def test_run_paces_the_sim_to_the_wall_clock(types):
    import time

    rig = Rig(types, timesync="bridge")
    # The pacing is judged by the wall-clock times the run waits until (each
    # pass's due time), not by how long it took: a loaded machine makes any
    # run slower (the old bounds of 0.5 s and 1 s of wall time were the
    # machine's), never faster than its due times.
    dues: list[float] = []
    receive_until = rig.served._receive_until
    rig.served._receive_until = lambda wall_s: (dues.append(wall_s), receive_until(wall_s))[1]
    try:
        start = time.monotonic()
        rig.served.run(duration_s=0.5, rate=5.0)   # 0.1 s of wall time
        end = time.monotonic()
        assert start <= dues[0] and dues[-1] <= end  # every wait was kept
        assert dues[-1] - dues[0] == pytest.approx(0.5 / 5.0, rel=0.01)  # 0.5 s of sim over 0.1 s of wall
        assert all(b - a == pytest.approx(1.0 / RATE_HZ / 5.0, rel=1e-6) for a, b in zip(dues, dues[1:]))
        assert rig.served.served_s == pytest.approx(0.5, abs=1e-9)
        dues.clear()
        start = time.monotonic()
        rig.served.run(duration_s=2.0, rate=math.inf)
        assert len(set(dues)) == 1 and start <= dues[0] <= time.monotonic()  # never waits: all due at once
        assert rig.served.served_s == pytest.approx(2.5, abs=1e-9)
        assert rig.served.summary()["messages_sent"]["MBOT_ENCODERS"] == pytest.approx(2.5 * RATE_HZ, abs=2)
    finally:
        rig.close()


# ---- serial ------------------------------------------------------------------------

def _read_frames(host, served, seconds, chunk_s=0.05, sync=True):
    """Advances the board in chunks, the host reading between them (and sending
    TIMESYNC, as the bridge does); the frames by channel."""
    got = defaultdict(list)
    for _ in range(int(round(seconds / chunk_s))):
        if sync:
            host.send("MBOT_TIMESYNC", {"utime": HOST_EPOCH_US + int(served.board.time_s * 1e6)})
        served.advance(chunk_s)
        for channel, fields in host.receive(0.0):
            got[channel].append(fields)
    return got


def test_serial_end_to_end_with_garbage_and_reopening(tmp_path):
    from botlab.mbot.serve import serve_serial

    path = tmp_path / "mbot"
    served = serve_serial(path, ROBOT, 1)
    try:
        assert path.is_symlink() and os.readlink(path).startswith("/dev/pts/")
        host = open_serial(str(path))
        served.advance(0.5)
        assert host.receive(0.0) == []          # nothing before a TIMESYNC over the port
        host.send("MBOT_VEL_CMD", {"utime": 0, "vx": 0.2, "vy": 0.0, "wz": 0.0})
        got = _read_frames(host, served, 1.0)
        assert set(got) == set(BOARD_CHANNELS)
        assert abs(len(got["MBOT_ENCODERS"]) - RATE_HZ) <= 2
        assert served.board.truth["x_m"] > 0.05
        assert got["MBOT_ENCODERS"][-1]["ticks"][0] > 0 > got["MBOT_ENCODERS"][-1]["ticks"][1]
        assert got["MBOT_ODOMETRY"][-1]["x"] == pytest.approx(served.board.truth["x_m"], abs=0.01)
        # garbage and a corrupted frame from the host: counted, serving goes on
        host.write(b"\x00garbage\xff\xfe\x05")
        host.write(b"\xff\xfe\x14\x00\xeb\xd6\x00" + bytes(20) + b"\x00")   # a VEL_CMD with a bad checksum
        got = _read_frames(host, served, 0.3)
        counters = served.transport.counters
        assert counters["bytes_skipped"] > 0 and counters["dropped_bad_checksum"] >= 1
        assert len(got["MBOT_ENCODERS"]) > 60 and served.board.truth["rim_left_m_s"] > 0.15
        # the host closes the port and opens it again: the board serves on
        host.close()
        served.advance(0.3)
        host = open_serial(str(path))
        got = _read_frames(host, served, 0.3)
        assert len(got["MBOT_ENCODERS"]) > 60
        # gone for longer than the watchdog: a new host reads no stale frames
        host.close()
        served.advance(2.0)
        assert served.board.timeouts == 1
        host = open_serial(str(path))
        sync_utime = HOST_EPOCH_US + 10**12
        host.send("MBOT_TIMESYNC", {"utime": sync_utime})
        got = defaultdict(list)
        for _ in range(4):
            served.advance(0.05)
            for channel, fields in host.receive(0.0):
                got[channel].append(fields)
        assert len(got["MBOT_ENCODERS"]) > 40
        assert min(f["utime"] for frames in got.values() for f in frames) > sync_utime
        host.close()
    finally:
        served.close()
    assert not path.exists() and not path.is_symlink()


def test_serial_link_path_rules(tmp_path):
    from botlab.mbot.serve import serve_serial

    regular = tmp_path / "file"
    regular.write_text("keep me")
    with pytest.raises(ValueError, match="not a symlink"):
        serve_serial(regular)
    assert regular.read_text() == "keep me"
    with pytest.raises(ValueError, match="no such directory"):
        serve_serial(tmp_path / "missing" / "mbot")
    stale = tmp_path / "stale"
    stale.symlink_to("/dev/pts/nothing-here")   # left by a serve that was killed: replaced
    served = serve_serial(stale)
    assert os.readlink(stale).startswith("/dev/pts/") and os.readlink(stale) != "/dev/pts/nothing-here"
    served.close()
    assert not stale.is_symlink()
