"""botlab's board image running in the RP2040 emulator (firmware/emulator,
docs/firmware.md "Tested in an emulator"): the very ELF `make firmware`
builds, driven over its USB port by the harness's host, its pins read back
and fed by the harness's motor and encoder model.

Each test is a scripted run of a few seconds of board time (deterministic:
the emulator's time is virtual), and its numbers come from the script (the
times and commands it sent) and from the protocol's own definitions: the 220 Hz
pass, the 1 s TIMESYNC watchdog, the profile's command timeout, the PWM wrap.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from botlab.board_emulator import run_script
from botlab.robot.profile import load_profile
from tests.board_runs import ELF, PASS_US, duties_at, messages, needs_emulator, of, pwm, raw, timesync, write

pytestmark = needs_emulator()

STOCK_ORDER = ["MBOT_ENCODERS", "MBOT_ODOMETRY", "MBOT_IMU", "MBOT_VEL", "MBOT_MOTOR_VEL", "MBOT_ANALOG_IN",
               "MBOT_MOTOR_PWM"]
PROFILE = load_profile("mbot-105")
COMMAND_TIMEOUT_S = PROFILE.control.command_timeout_s
#: The harness runs the CPU in slices of at most 20 µs, and a frame reaches the
#: host a USB poll after its pass: a message's arrival trails its pass by less
#: than this.
ARRIVAL_SLACK_US = 1000.0
#: A pass starts at the first turn of the main loop after it is due; a turn
#: (a USB poll) took at most 2 µs of board time in the runs measured.
POLL_JITTER_US = 3.0


@pytest.fixture(scope="module")
def watchdog_run() -> dict:
    """TIMESYNC at 0.3 s, a PWM command at 0.5 s, then silence: the link goes
    down at 1.3 s; TIMESYNCs again from 2.0 s every 0.5 s; a fresh PWM command at
    2.5 s, which the firmware's command timeout ends at 2.5 s + timeout."""
    actions = [timesync(0.3, 5_000_000), pwm(0.5, 0.5, -0.25)]
    actions += [timesync(2.0 + 0.5 * k, 9_000_000 + 500_000 * k) for k in range(5)]
    actions += [pwm(2.5, -0.4, 0.8)]
    return run_script(actions, int(4.2e6), elf=ELF, battery_code=3300, sample_every_us=10_000)


def test_nothing_is_published_before_the_first_timesync(watchdog_run):
    msgs, counters = messages(watchdog_run)
    assert msgs, "the board published nothing"
    assert min(m.t_us for m in msgs) >= 0.3e6
    assert counters["dropped_bad_checksum"] == 0 and counters["dropped_bad_header"] == 0


def test_seven_topics_at_220_hz_in_the_stock_order_with_the_synced_clock(watchdog_run):
    msgs, _ = messages(watchdog_run)
    window = [m for m in msgs if 0.4e6 <= m.t_us < 1.2e6 and m.channel in STOCK_ORDER]
    for channel in STOCK_ORDER:
        count = len([m for m in window if m.channel == channel])
        # 0.8 s of passes at 220 Hz: 176, one more or less at the window's edges
        assert abs(count - 0.8 * 220) <= 1, (channel, count)
    first = next(i for i, m in enumerate(window) if m.channel == "MBOT_ENCODERS")
    stock = [m.channel for m in window[first:] if m.channel in STOCK_ORDER]
    for k in range(len(stock) // 7):
        assert stock[7 * k:7 * k + 7] == STOCK_ORDER
    encoders = of(msgs, "MBOT_ENCODERS", 0.4e6, 1.2e6)
    # delta_time is the measured pass: 1/220 s, late by at most one turn of the
    # main loop's USB poll (a few µs), and never drifting: the passes sit on the
    # grid k / 220 s, so n of them span n / 220 s to that same few µs
    deltas = [m.fields["delta_time"] for m in encoders[1:]]
    assert all(abs(d - PASS_US) <= POLL_JITTER_US for d in deltas), sorted(set(deltas))
    assert abs(sum(deltas) - len(deltas) * PASS_US) <= POLL_JITTER_US
    # utime = the TIMESYNC's utime + the board time since it arrived: within a pass
    # of the arrival time the harness saw (the frame leaves after its pass)
    for m in encoders:
        board_us = m.fields["utime"] - 5_000_000 + 0.3e6
        assert 0.0 <= m.t_us - board_us <= ARRIVAL_SLACK_US + PASS_US, (m.t_us, m.fields["utime"])
    # consecutive utimes step by delta_time exactly
    for a, b in zip(encoders, encoders[1:]):
        assert b.fields["utime"] - a.fields["utime"] == b.fields["delta_time"]


def test_a_pwm_command_sets_the_duty_and_direction_on_the_pins(watchdog_run):
    at = duties_at(watchdog_run, 0.8)
    left_duty, left_dir = at["left"]
    right_duty, right_dir = at["right"]
    # compare = round(|duty| * 12 500) of a 12 500-count wrap: the duty to 1e-4
    assert left_duty == pytest.approx(0.5, abs=1e-4)
    assert right_duty == pytest.approx(0.25, abs=1e-4)
    assert left_dir != right_dir  # opposite signs, opposite directions
    assert at["spare"][0] == 0.0
    msgs, _ = messages(watchdog_run)
    reported = of(msgs, "MBOT_MOTOR_PWM", 0.7e6, 0.9e6)
    assert reported and all(m.fields["pwm"][:2] == pytest.approx([0.5, -0.25], abs=1e-6) for m in reported)


def test_publishing_stops_one_second_after_the_last_timesync_and_the_motors_stop(watchdog_run):
    msgs, _ = messages(watchdog_run)
    last_before = max(m.t_us for m in msgs if m.t_us < 1.9e6)
    # the last pass within 1 s of the TIMESYNC handled at ~0.3 s; the next is silent
    assert 1.3e6 - PASS_US - ARRIVAL_SLACK_US <= last_before <= 1.3e6 + PASS_US + ARRIVAL_SLACK_US
    assert not [m for m in msgs if 1.31e6 + ARRIVAL_SLACK_US < m.t_us < 2.0e6]
    assert duties_at(watchdog_run, 1.4)["left"][0] == 0.0
    assert duties_at(watchdog_run, 1.4)["right"][0] == 0.0


def test_a_timesync_alone_never_restarts_the_motors(watchdog_run):
    msgs, _ = messages(watchdog_run)
    assert of(msgs, "MBOT_ENCODERS", 2.05e6, 2.45e6), "publishing resumed with the TIMESYNC"
    for t in (2.1, 2.3, 2.45):
        assert duties_at(watchdog_run, t)["left"][0] == 0.0
        assert duties_at(watchdog_run, t)["right"][0] == 0.0


def test_a_fresh_command_drives_until_the_command_timeout(watchdog_run):
    at = duties_at(watchdog_run, 2.6)
    assert at["left"][0] == pytest.approx(0.4, abs=1e-4)
    assert at["right"][0] == pytest.approx(0.8, abs=1e-4)
    assert duties_at(watchdog_run, 2.5 + COMMAND_TIMEOUT_S - 0.05)["left"][0] == pytest.approx(0.4, abs=1e-4)
    after = duties_at(watchdog_run, 2.5 + COMMAND_TIMEOUT_S + 0.05)
    assert after["left"][0] == 0.0 and after["right"][0] == 0.0
    msgs, _ = messages(watchdog_run)
    status = of(msgs, "BOTLAB_STATUS", (2.5 + COMMAND_TIMEOUT_S + 0.05) * 1e6)
    assert status and status[0].fields["stopped_by"] == 2  # COMMAND_TIMEOUT (mbot_board.h)


def test_the_status_reports_the_image_its_battery_and_loop_health(watchdog_run):
    msgs, _ = messages(watchdog_run)
    status = of(msgs, "BOTLAB_STATUS")
    assert status, "no BOTLAB_STATUS"
    # 22 passes apart (10 Hz)
    gaps = {round((b.fields["passes"] - a.fields["passes"])) for a, b in zip(status, status[1:])
            if b.t_us - a.t_us < 0.2e6}
    assert gaps == {22}
    last = status[-1].fields
    assert tuple(last["version"]) == (0, 1, 0)
    # code 3300 of 4096 at the 3.0 V reference through the 5:1 divider
    assert last["battery_v"] == pytest.approx(3300 / 4096 * 3.0 * 5.0, abs=1e-4)
    assert 0 < last["max_pass_us"] <= 0.10 * PASS_US
    assert last["overruns"] == 0
    assert "botlab-mbot 0.1.0" in watchdog_run["console"]


@pytest.fixture(scope="module")
def garbage_run() -> dict:
    """A TIMESYNC every 0.5 s, and between them bursts of random bytes, frames
    with bad checksums, oversized lengths and unknown topics, then a valid
    PWM command buried in garbage."""
    import random

    rng = random.Random(21)
    actions = [timesync(0.2 + 0.5 * k, 1_000_000 + 500_000 * k) for k in range(5)]
    for k in range(40):
        blob = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 200)))
        if k % 3 == 0:
            blob += b"\xff\xfe\xff\x00" + bytes(20)  # announces 255 bytes: oversized
        if k % 5 == 0:
            good = bytearray.fromhex(write(0, "MBOT_MOTOR_PWM_CMD", {"utime": 0, "pwm": [0.3, 0.3, 0]})["hex"])
            good[-1] ^= 0x55  # bad checksum
            blob += bytes(good)
        actions.append(raw(0.25 + 0.045 * k, blob))
    garbage = bytes(rng.randrange(256) for _ in range(50))
    actions.append(raw(2.0, garbage + bytes.fromhex(pwm(0, 0.3, -0.3)["hex"]) + garbage))
    return run_script(actions, int(2.5e6), elf=ELF, battery_code=3300, sample_every_us=20_000)


def test_a_malformed_stream_never_stops_the_loop(garbage_run):
    msgs, _ = messages(garbage_run)
    encoders = of(msgs, "MBOT_ENCODERS", 0.3e6, 2.4e6)
    # every pass published, garbage or not
    assert abs(len(encoders) - 2.1 * 220) <= 2
    gaps = [b.t_us - a.t_us for a, b in zip(encoders, encoders[1:])]
    assert max(gaps) < 2 * PASS_US + ARRIVAL_SLACK_US
    status = of(msgs, "BOTLAB_STATUS")[-1].fields
    dropped = status["decoder"]
    assert dropped["dropped_bad_checksum"] >= 8 and dropped["dropped_oversized"] >= 14
    assert status["overruns"] == 0
    # the one valid command among the garbage was acted on
    at = duties_at(garbage_run, 2.2)
    assert at["left"][0] == pytest.approx(0.3, abs=1e-4) and at["right"][0] == pytest.approx(0.3, abs=1e-4)
    assert at["left"][1] != at["right"][1]
    assert duties_at(garbage_run, 1.9)["left"][0] == 0.0  # the corrupted ones were not


# --- the hardware watchdog ------------------------------------------------------

HANG_MAGIC = 0x48414E47  # "HANG"


@pytest.fixture(scope="module")
def hang_run() -> dict:
    """Driving at 0.5 duty, the main loop is made to hang at 0.6 s (as a debugger
    would: the hang request in RAM), then TIMESYNC again at 1.0 s."""
    actions = [timesync(0.2, 1_000_000), pwm(0.3, 0.5, 0.5),
               {"t_us": 600_000, "action": "poke", "symbol": "BOTLAB_HANG_REQUEST", "u32": HANG_MAGIC},
               timesync(1.0, 2_000_000), timesync(1.5, 2_500_000)]
    return run_script(actions, int(1.8e6), elf=ELF, battery_code=3300, sample_every_us=10_000)


def test_a_hung_loop_resets_the_board_through_the_hardware_watchdog_into_a_stopped_state(hang_run):
    resets = hang_run["resets"]
    assert len(resets) == 1 and resets[0]["reason"] == "timer"
    # the last feed was the last pass before 0.6 s: 100 ms later the watchdog fires
    assert 0.6e6 + 100e3 - PASS_US <= resets[0]["t_us"] <= 0.6e6 + 100e3 + 2 * PASS_US
    assert duties_at(hang_run, 0.5)["left"][0] == pytest.approx(0.5, abs=1e-4)
    for t in (0.72, 0.9, 1.2, 1.7):  # after the reset: stopped, TIMESYNC or not
        assert duties_at(hang_run, t)["left"][0] == 0.0 and duties_at(hang_run, t)["right"][0] == 0.0
    msgs, _ = messages(hang_run)
    assert not [m for m in msgs if resets[0]["t_us"] < m.t_us < 1.0e6], "published before a new TIMESYNC"
    status = of(msgs, "BOTLAB_STATUS", 1.0e6)
    assert status and status[-1].fields["watchdog_reset"] is True
    before = of(msgs, "BOTLAB_STATUS", 0, 0.6e6)
    assert before and before[-1].fields["watchdog_reset"] is False


# --- an image whose own config the core refuses --------------------------------------

def image_with_config_value(elf: Path, out: Path, field: str, value: float) -> Path:
    """A copy of `elf` whose botlab_fw_config holds `value` (a float) in `field`,
    as a corrupted flash would: the byte at the symbol's address is found
    through the program header that loads it."""
    import struct
    import subprocess

    from botlab import _core
    from tests.test_firmware_build import _layout

    nm = subprocess.run(["arm-none-eabi-nm", "--defined-only", str(elf)], check=True, capture_output=True,
                        text=True).stdout
    address = next(int(line.split()[0], 16) for line in nm.splitlines() if line.endswith(" botlab_fw_config"))
    offset_in_config = next(offset for path, offset, fmt in _layout(_core.FirmwareConfigC)[0]
                            if path == field and fmt == "<f")
    data = bytearray(elf.read_bytes())
    phoff, = struct.unpack_from("<I", data, 28)
    phentsize, phnum = struct.unpack_from("<HH", data, 42)
    for k in range(phnum):
        p_type, p_offset, p_vaddr, _paddr, p_filesz = struct.unpack_from("<IIIII", data, phoff + k * phentsize)
        if p_type == 1 and p_vaddr <= address < p_vaddr + p_filesz:
            struct.pack_into("<f", data, p_offset + address - p_vaddr + offset_in_config, value)
            out.write_bytes(bytes(data))
            return out
    raise AssertionError(f"no loaded segment holds botlab_fw_config at {address:#x}")


@pytest.fixture(scope="module")
def refused_run(tmp_path_factory) -> dict:
    """The image with a NaN pass period in its config; a host syncs at 0.2 s and
    commands half duty at 0.3 s, as it would on any board; 2.5 s of board time."""
    elf = image_with_config_value(ELF, tmp_path_factory.mktemp("refused") / "nan-dt.elf", "dt_s", math.nan)
    actions = [timesync(0.2, 1_000_000), pwm(0.3, 0.5, 0.5), timesync(1.0, 1_800_000), pwm(1.1, 0.5, 0.5)]
    return run_script(actions, int(2.5e6), elf=elf, battery_code=3300, sample_every_us=10_000)


def test_an_image_whose_config_is_refused_stays_up_stopped_and_says_why(refused_run):
    """No pass runs: nothing published, the motors at 0 throughout whatever the
    host sends, no reset (one would only refuse the same config again), and the
    console's line names the status once a second (at 1 s and 2 s, as the
    running image's line)."""
    from botlab import _core

    assert refused_run["resets"] == []
    msgs, _ = messages(refused_run)
    assert msgs == []
    assert refused_run["samples"], "no pin samples"
    for sample in refused_run["samples"]:
        assert all(w["pwm_duty"] == 0.0 for w in sample["wheels"]), sample
    why = (f"botlab-mbot 0.1.0 cannot start: its config is refused ({_core.status_name(_core.Status.NONFINITE)}): "
           "the motors stay off and nothing is published")
    assert refused_run["console"] == f"{why}\r\n" * 2, refused_run["console"]


# --- the FRAM ----------------------------------------------------------------------

def stock_block(motor_polarity, encoder_polarity, slope_pos, itrcpt_pos, slope_neg, itrcpt_neg) -> bytes:
    """The stock image's 72-byte mbot_params_t (mbot_board.h), packed here by hand."""
    import struct

    return struct.pack("<3i3i3f3f3f3f", *motor_polarity, *encoder_polarity, *slope_pos, *itrcpt_pos,
                       *slope_neg, *itrcpt_neg)


def status_after(result: dict, t_s: float) -> dict:
    msgs, _ = messages(result)
    status = of(msgs, "BOTLAB_STATUS", t_s * 1e6)
    assert status, "no BOTLAB_STATUS"
    return status[-1].fields


def test_a_stock_calibration_in_the_fram_is_read_at_boot():
    from botlab import _core

    block = stock_block((1, 1, 1), (1, 1, 1), (0.061, 0.059, 0.0), (0.09, 0.085, 0.0),
                        (0.062, 0.060, 0.0), (-0.088, -0.083, 0.0))
    assert _core.mbot_fram_stock_block({"motor_polarity": [1, 1, 1], "encoder_polarity": [1, 1, 1],
                                        "slope_pos": [0.061, 0.059, 0.0], "itrcpt_pos": [0.09, 0.085, 0.0],
                                        "slope_neg": [0.062, 0.060, 0.0],
                                        "itrcpt_neg": [-0.088, -0.083, 0.0]}) == block
    fram = block + bytes(512 - len(block))
    result = run_script([timesync(0.2, 1_000_000)], int(0.5e6), elf=ELF, fram=fram, battery_code=3300)
    assert status_after(result, 0.2)["calibration_source"] == 1  # STOCK_FRAM
    # an implausible one (a polarity of 0) is not used: the image's own lines
    bad = stock_block((0, 1, 1), (1, 1, 1), (0.061, 0.059, 0.0), (0.09, 0.085, 0.0),
                      (0.062, 0.060, 0.0), (-0.088, -0.083, 0.0)) + bytes(440)
    result = run_script([timesync(0.2, 1_000_000)], int(0.5e6), elf=ELF, fram=bad, battery_code=3300)
    assert status_after(result, 0.2)["calibration_source"] == 0  # PROFILE


def test_a_calibration_written_to_the_board_survives_a_reboot():
    from botlab import _core

    calibration = {
        "left": {"forward": {"slope": 1.61, "intercept": 0.071}, "reverse": {"slope": 1.58, "intercept": -0.069}},
        "right": {"forward": {"slope": 1.49, "intercept": 0.083}, "reverse": {"slope": 1.52, "intercept": -0.08}},
        "polarity": {"left_encoder": 1, "right_encoder": -1, "left_motor": 1, "right_motor": -1},
        "gains": {"left": {"kp": 0.9, "ki": 16.0, "kd": 0.0}, "right": {"kp": 0.95, "ki": 15.0, "kd": 0.0}},
    }
    first = run_script([timesync(0.2, 1_000_000), write(0.5, "BOTLAB_CALIBRATION", calibration)], int(0.8e6),
                       elf=ELF, battery_code=3300)
    status = status_after(first, 0.6)
    assert status["calibrations_accepted"] == 1 and status["persist_failures"] == 0
    assert status["calibration_source"] == 2
    fram = bytes.fromhex(first["fram_hex"])
    stored = _core.mbot_fram_botlab_parse(fram[0x80:0x80 + 72])
    assert stored is not None

    def f32(x: float) -> float:
        import struct

        return struct.unpack("<f", struct.pack("<f", x))[0]

    for side in ("left", "right"):
        for direction in ("forward", "reverse"):
            for key in ("slope", "intercept"):
                assert stored[side][direction][key] == f32(calibration[side][direction][key])
    assert stored["polarity"] == calibration["polarity"]
    # power on again with that FRAM: botlab's block is what the board uses
    second = run_script([timesync(0.2, 1_000_000)], int(0.5e6), elf=ELF, fram=fram, battery_code=3300)
    assert status_after(second, 0.2)["calibration_source"] == 2
    assert status_after(second, 0.2)["calibrations_accepted"] == 0


# --- the wheel loop ------------------------------------------------------------------

COUNTS_PER_REV = PROFILE.geometry.encoder_resolution * PROFILE.geometry.gear_ratio


def test_motor_vel_cmd_converges_on_the_harness_motor_through_the_wheel_pid():
    """The harness's motors turn the wheel at 2.5 rev/s at full duty with a 0.1
    deadband: 10 % faster than the profile's lines (duty = 1.5 v + 0.1, 2.27 rev/s
    at full duty) believe, so the calibration's feed-forward alone overshoots and
    the PID's integral takes the difference up.  One count a pass is 0.89 rad/s
    at 220 Hz: the speeds are compared as means over the last second."""
    target_rad_s = [6.0, -4.0]  # link sense (mbot_board.h: MOTOR_VEL_CMD)
    actions = [timesync(0.1 + 0.5 * k, 1_000_000 + 500_000 * k) for k in range(6)]
    actions += [write(0.2 + 0.4 * k, "MBOT_MOTOR_VEL_CMD", {"utime": 0, "velocity": [*target_rad_s, 0.0]})
                for k in range(6)]
    motor = {"free_speed": 2.5 * COUNTS_PER_REV, "time_constant_s": 0.05, "deadband": 0.1}
    result = run_script(actions, int(2.6e6), elf=ELF, battery_code=3300, sample_every_us=10_000, motor=motor)
    msgs, _ = messages(result)
    settled = of(msgs, "MBOT_MOTOR_VEL", 1.6e6, 2.6e6)
    assert settled
    for wheel, want in enumerate(target_rad_s):
        mean = sum(m.fields["velocity"][wheel] for m in settled) / len(settled)
        assert mean == pytest.approx(want, rel=0.02), (wheel, mean)
    # and the harness's own wheels turn at that speed (counts per second -> rad/s)
    late = [s for s in result["samples"] if s["t_us"] >= 1.6e6]
    for name, want in (("left", target_rad_s[0]), ("right", target_rad_s[1])):
        speeds = [w["speed_counts_per_s"] for s in late for w in s["wheels"] if w["wheel"] == name]
        true_rad_s = sum(speeds) / len(speeds) * 2 * math.pi / COUNTS_PER_REV
        assert abs(true_rad_s) == pytest.approx(abs(want), rel=0.03), (name, true_rad_s)


def test_the_heaviest_pass_stays_within_a_tenth_of_the_period():
    """The budget (docs/firmware.md, "Budget"): the worst pass, in board time
    (the emulator's 125 MHz cycles / 125, the image's own float library), while
    VEL_CMD runs the frame-advanced controller with its heading hold, turning
    both ways and reversing, the status and the frames going out: at most 10 %
    of the 4545 µs pass."""
    actions = [timesync(0.1 + 0.5 * k, 1_000_000 + 500_000 * k) for k in range(4)]
    for k, (vx, wz) in enumerate([(0.3, 0.5), (-0.2, -1.0), (0.45, 2.0), (0.1, -2.5)]):
        actions.append(write(0.2 + 0.4 * k, "MBOT_VEL_CMD", {"utime": 0, "vx": vx, "vy": 0.0, "wz": wz}))
    result = run_script(actions, int(1.9e6), elf=ELF, battery_code=3300)
    status = status_after(result, 1.8)
    assert status["drive_mode"] == 4  # FRAME_ADVANCED
    assert 0 < status["max_pass_us"] <= 0.10 * PASS_US, status["max_pass_us"]
    assert status["overruns"] == 0
