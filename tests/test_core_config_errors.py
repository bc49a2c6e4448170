"""Invalid configurations raise ValueError naming the field (validated by the C core)."""

import math

import pytest

from botlab.core.control import Lowpass, LowpassConfig, Pid, PidConfig
from botlab.core.drive import Drive, DriveCommand, DriveConfig, DriveGains, LoopGains, preset_gains
from botlab.core.firmware import Firmware, FirmwareConfig
from botlab.core.odometry import Encoder, EncoderConfig, Odometry, OdometryConfig
from botlab.core.wheel_calibration import CalibrationLine, WheelCalibration, WheelCalibrationConfig


@pytest.mark.parametrize("make, message", [
    (lambda: Lowpass(LowpassConfig(cutoff_hz=25.0, dt_s=0.02)), r"LowpassConfig\.cutoff_hz: .*Nyquist"),
    (lambda: Lowpass(LowpassConfig(cutoff_hz=5.0, dt_s=0.0)), r"LowpassConfig\.dt_s: .*dt_s must be > 0"),
    (lambda: Pid(PidConfig(kp=-1.0)), r"PidConfig\.kp: gains"),
    (lambda: Pid(PidConfig(ki=math.nan)), r"PidConfig\.ki: non-finite"),
    (lambda: Pid(PidConfig(out_min=1.0, out_max=-1.0)), r"PidConfig\.out_min: limits"),
    (lambda: Pid(PidConfig(antiwindup="sometimes")), r"PidConfig\.antiwindup: unknown value 'sometimes'; valid: none, clamp"),
    (lambda: Pid(PidConfig(kp="fast")), r"PidConfig\.kp: expected a number"),
    (lambda: Encoder(EncoderConfig(wheel_radius_m=0.0)), r"EncoderConfig\.wheel_radius_m: wheel radius"),
    (lambda: Encoder(EncoderConfig(polarity=0)), r"EncoderConfig\.polarity: polarity"),
    (lambda: Encoder(EncoderConfig(encoder_resolution=0)), r"EncoderConfig\.encoder_resolution: encoder counts"),
    (lambda: Odometry(OdometryConfig(wheel_base_m=-0.15)), r"OdometryConfig\.wheel_base_m: wheel base"),
    (lambda: Odometry(OdometryConfig(wheel_base_factor=0.0)), r"OdometryConfig\.wheel_base_factor: correction factor"),
    (lambda: Odometry(OdometryConfig(integrator="rk4")), r"OdometryConfig\.integrator: unknown value 'rk4'"),
    (lambda: WheelCalibration(WheelCalibrationConfig(CalibrationLine(0.0, 0.1), CalibrationLine(1.5, -0.1))),
     r"WheelCalibrationConfig\.forward\.slope: calibration"),
    (lambda: WheelCalibration(WheelCalibrationConfig(CalibrationLine(1.5, -0.1), CalibrationLine(1.5, -0.1))),
     r"WheelCalibrationConfig\.forward\.intercept: calibration"),
    (lambda: Drive(DriveConfig(dt_s=-0.02)), r"DriveConfig\.dt_s: period"),
    (lambda: Drive(DriveConfig(gains=DriveGains(left_wheel=LoopGains(kp=-1.0)))), r"DriveConfig\.gains\.left_wheel\.kp: gains"),
    (lambda: Drive(DriveConfig(gains=DriveGains(turn=LoopGains(d_cutoff_hz=30.0)))), r"DriveConfig\.gains\.turn\.d_cutoff_hz: cutoff"),
    (lambda: Drive(DriveConfig(command_timeout_s=-1.0)), r"DriveConfig\.command_timeout_s: value out of range"),
    (lambda: Firmware(FirmwareConfig(left_motor_polarity=2)), r"FirmwareConfig\.left_motor_polarity: polarity"),
    # the wheel base is the firmware's, handed down to odometry and drive (firmware.h)
    (lambda: Firmware(FirmwareConfig(wheel_base_m=0.0)), r"FirmwareConfig\.wheel_base_m: wheel base"),
])
def test_invalid_config_names_the_field(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_unknown_drive_mode_lists_the_valid_ones():
    drive = Drive(DriveConfig(gains=preset_gains("wheel_pid")))
    with pytest.raises(ValueError, match="DriveCommand.mode: unknown value 'turbo'; valid: pwm, open-loop, wheel-pid, frame-simple, frame-advanced"):
        drive.command(DriveCommand(mode="turbo"))


def test_non_finite_command_never_reaches_the_motors():
    drive = Drive(DriveConfig(gains=preset_gains("wheel_pid")))
    drive.command(DriveCommand.pwm(0.5, 0.5))
    status, out = drive.step(0.0, 0.0)
    assert (out.duty_left, out.duty_right) == (0.5, 0.5)
    assert drive.command(DriveCommand.pwm(math.nan, 0.5)).name == "NONFINITE"
    status, out = drive.step(0.0, 0.0)
    assert (out.duty_left, out.duty_right) == (0.0, 0.0)  # refused command acts as a stop
    drive.command(DriveCommand.body("wheel_pid", 0.3, 0.0))
    status, out = drive.step(math.inf, 0.0)
    assert status.name == "NONFINITE" and (out.duty_left, out.duty_right) == (0.0, 0.0)


def test_presets_are_the_reports_tables():
    advanced = preset_gains("frame_advanced")
    assert (advanced.left_wheel.kp, advanced.left_wheel.ki, advanced.left_wheel.kd) == pytest.approx((1.2, 0.4, 0.001))
    assert (advanced.forward.kp, advanced.forward.ki, advanced.turn.kp) == pytest.approx((1.1, 0.05, 0.26))
    simple = preset_gains("frame_simple")
    assert (simple.left_wheel.kp, simple.forward.kp, simple.forward.ki, simple.turn.kp) == pytest.approx((1.8, 0.9, 0.05, 0.3))
    assert preset_gains("wheel_pid").right_wheel.d_cutoff_hz == pytest.approx(20.0)


def test_robot_config_builds_a_valid_firmware_for_every_profile():
    from botlab.robot.profile import load_profile, shipped_profiles
    from botlab.robot.config import firmware_config

    for name in shipped_profiles():
        profile = load_profile(name)
        for source in ("odometry", "gyrodometry"):
            config = firmware_config(profile, heading_source=source)
            Firmware(config)  # validated by the core
            # 0.25 rad/s at the profile's rate is the report's 0.005 rad per step at 50 Hz
            assert config.gyrodometry.threshold_rate_rad_s * profile.dt_s == pytest.approx(0.005)


def test_gyrodometry_config_errors_name_the_field():
    from botlab.core.gyro import GyrodometryConfig

    # dt_s is handed down from the firmware (firmware.h): the gyro's own fields are named by their full path
    bad = FirmwareConfig(heading_source="gyrodometry", gyrodometry=GyrodometryConfig(threshold_per_step_rad=-1.0))
    with pytest.raises(ValueError, match=r"FirmwareConfig\.gyrodometry\.threshold_per_step_rad"):
        Firmware(bad)
    with pytest.raises(ValueError, match=r"FirmwareConfig\.heading_source: unknown value 'compass'"):
        Firmware(FirmwareConfig(heading_source="compass"))
