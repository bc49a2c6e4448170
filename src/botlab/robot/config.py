"""What the firmware is configured with: the profile's nominal beliefs,
overridden by a calibration file where one is given.  The one place where a
profile and a calibration become a FirmwareConfig (and its DriveConfig)."""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

from botlab import _core
from botlab.calibration.store import Calibration, Polarity
from botlab.core import params
from botlab.core.drive import DriveConfig, DriveGains, preset_gains
from botlab.core.firmware import FirmwareConfig
from botlab.core.gyro import GyroBiasConfig, GyrodometryConfig
from botlab.core.odometry import EncoderConfig, OdometryConfig
from botlab.robot.description import CONTROL, RobotProfile


def nominal_geometry(profile: RobotProfile, config_type: type = FirmwareConfig) -> dict[str, Any]:
    """The profile's [geometry] value of each geometry row (core geometry.h,
    FirmwareConfigC.__geometry__) that `config_type` holds, by the row's
    name: a new geometry row is read with no change here."""
    held = {f.name for f in fields(config_type)}
    return {name: getattr(profile.geometry, name) for name in _core.FirmwareConfigC.__geometry__
            if name in held}


def control_settings(profile: RobotProfile, c_class: type) -> dict[str, Any]:
    """The profile's [control] value of each row of `c_class` a key names
    (robot/description.py's CONTROL, made from the rows' profile tails), by
    the row's name: a new [control] key of a drive, odometry, gyrodometry or
    firmware row is read and set with no change here."""
    rows = params.fields(c_class)
    return {key.row.name: getattr(profile.control, name) for name, key in CONTROL.items() if key.row in rows}


def drive_config(profile: RobotProfile, calibration: Calibration | None = None,
                 gains: DriveGains | str | None = None) -> DriveConfig:
    """The drive controller's part of the firmware config: the calibration's
    motor lines (the profile's nominal ones without one) and gains (a
    DriveGains, a preset name, or None for the calibration's tuned gains if
    any, else the profile's preset)."""
    lines = calibration.motor_lines() if calibration is not None else profile.calibration
    if isinstance(gains, str):
        gains = preset_gains(gains)
    elif gains is None:
        gains = calibration.gains if calibration is not None and calibration.gains is not None \
            else preset_gains(profile.control.gains_preset)
    return DriveConfig(dt_s=profile.dt_s, **nominal_geometry(profile, DriveConfig),
                       left_calibration=lines.left, right_calibration=lines.right, gains=gains,
                       wheel_feedforward=True, **control_settings(profile, _core.DriveConfigC))


def firmware_config(profile: RobotProfile, calibration: Calibration | None = None,
                    gains: DriveGains | str | None = None, heading_source: str | None = None,
                    gyro_use_health: bool = True, polarity: Polarity | None = None) -> FirmwareConfig:
    """gains: a DriveGains, a preset name, or None for the calibration's tuned
    gains if any, else the profile's preset.  heading_source: "odometry" or
    "gyrodometry" (None: the profile's); gyro_use_health False is the
    report's unmonitored Algorithm 1; polarity overrides both the
    calibration's and the profile's (the calibration procedure uses it)."""
    g = profile.geometry
    if polarity is None and calibration is not None:
        polarity = calibration.polarity
    factors = calibration.odometry if calibration is not None else None

    # The control period and the geometry are set once, on the firmware, which
    # hands them down to its modules (firmware.h); the modules' own copies in a
    # FirmwareConfig are not read, so they are left at their defaults here.
    def encoder(polarity_value: int) -> EncoderConfig:
        return EncoderConfig(polarity=polarity_value)

    odometry = OdometryConfig(**control_settings(profile, _core.OdometryConfigC))
    if factors is not None:
        odometry = replace(odometry,
                           left_radius_factor=factors.left_radius_factor * factors.distance_scale,
                           right_radius_factor=factors.right_radius_factor * factors.distance_scale,
                           wheel_base_factor=factors.wheel_base_factor)
    settings = control_settings(profile, _core.FirmwareConfigC)
    drive = drive_config(profile, calibration, gains)
    # Every MBot has its IMU: a heading hold takes the gyro's yaw rate while
    # the monitor trusts it (firmware.h).  Without a hold the rate is unused,
    # and the gyro stays off as on the MBot firmware (the report's presets).
    hold_gyro = drive.gains.heading.kp > 0.0 and drive.gains.heading.error_limit_rad > 0.0
    settings["heading_hold_gyro"] = hold_gyro
    # The hold's gyro learns its bias from power-up, as a stock MBot
    # calibrates its gyro at boot (gyro_bias.h, from_power_up): a step
    # commanded before the monitor trusts the IMU otherwise holds a heading
    # that turns at the bias.  Without a hold the estimator is as it was.
    gyro_bias = GyroBiasConfig(from_power_up=hold_gyro)
    if heading_source:
        settings["heading_source"] = heading_source
    return FirmwareConfig(
        dt_s=profile.dt_s, **nominal_geometry(profile), **settings,
        left_encoder=encoder(polarity.left_encoder if polarity else g.left_encoder_polarity),
        right_encoder=encoder(polarity.right_encoder if polarity else g.right_encoder_polarity),
        odometry=odometry,
        drive=drive,
        left_motor_polarity=polarity.left_motor if polarity else g.left_motor_polarity,
        right_motor_polarity=polarity.right_motor if polarity else g.right_motor_polarity,
        gyro_bias=gyro_bias,
        gyrodometry=GyrodometryConfig(threshold_per_step_rad=0.0, use_health=gyro_use_health,
                                      **control_settings(profile, _core.GyrodometryConfigC)),
    )
