"""Robot profiles: what the robot's software believes, and (under ``plant``)
what the simulated robot really is.  The key names are a contract
(docs/architecture.md, "Robot profile"); every key is documented in docs/profile.md.

    >>> from botlab.robot.profile import load_profile
    >>> load_profile("mbot-105").geometry.wheel_radius_m
    0.042
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from botlab.core.drive import DRIVE_MODES, GAINS_PRESETS, preset_gains
from botlab.core.wheel_calibration import CalibrationLine, WheelCalibrationConfig
from botlab.tomlkeys import ConfigFileError, Table, WrongFileKind, load_toml

ODOMETRY_INTEGRATORS = ("euler", "midpoint", "exact-arc")
HEADING_SOURCES = ("odometry", "gyrodometry")
WHEELS = ("left", "right")
DIRECTIONS = ("forward", "reverse")


@dataclass(frozen=True)
class Geometry:
    """Nominal geometry (what controllers and odometry believe)."""

    wheel_radius_m: float
    wheel_base_m: float
    gear_ratio: float
    encoder_resolution: int          # counts per motor-shaft revolution
    left_encoder_polarity: int = 1   # sign that makes forward positive
    right_encoder_polarity: int = 1
    left_motor_polarity: int = 1     # sign from "drive forward" duty to the H-bridge
    right_motor_polarity: int = 1
    body_radius_m: float = 0.1       # the robot body as a circle, for walls

    @property
    def counts_per_wheel_rev(self) -> float:
        return self.encoder_resolution * self.gear_ratio


@dataclass(frozen=True)
class ControlSettings:
    """Firmware settings of the drive and odometry."""

    gains_preset: str = "frame-advanced"
    max_accel_m_s2: float = 0.0            # 0 = unlimited
    max_angular_accel_rad_s2: float = 0.0  # 0 = unlimited
    command_timeout_s: float = 1.0         # the MBot firmware's 1 s; 0 = never
    odometry_integrator: str = "midpoint"  # the report's eq. 13-14
    heading_source: str = "odometry"       # or "gyrodometry" (docs/gyrodometry.md)
    gyro_threshold_rate_rad_s: float = 0.25  # Algorithm 1's threshold as a rate (0.005 rad at 50 Hz)


@dataclass(frozen=True)
class MotorLines:
    """Per wheel the two lines duty = slope * rim_speed_m_s + intercept."""

    left: WheelCalibrationConfig
    right: WheelCalibrationConfig

    def wheel(self, side: str) -> WheelCalibrationConfig:
        return self.left if side == "left" else self.right


@dataclass(frozen=True)
class PlantGeometry:
    left_wheel_radius_m: float
    right_wheel_radius_m: float
    wheel_base_m: float


@dataclass(frozen=True)
class RobotProfile:
    name: str
    path: str
    control_rate_hz: float
    geometry: Geometry
    control: ControlSettings
    calibration: MotorLines   # what the firmware believes before `botlab calibrate`
    plant_geometry: PlantGeometry
    plant_motors: MotorLines  # the simulated robot's true lines
    plant: Table              # the whole [plant] table, for the simulator's keys
    raw: dict[str, Any]

    @property
    def dt_s(self) -> float:
        return 1.0 / self.control_rate_hz


def shipped_profiles() -> list[str]:
    """Names of the profiles shipped in the package (``botlab/robots/*.toml``)."""
    folder = resources.files("botlab") / "robots"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def resolve_profile_path(name_or_path: str | os.PathLike[str]) -> Path:
    """A shipped profile's name, or the path of a TOML file.  A shipped name
    always means the shipped profile (a directory of that name in the
    working directory does not shadow it); ./mbot-105.toml names a file."""
    text = str(name_or_path)
    if text in shipped_profiles():
        return Path(str(resources.files("botlab") / "robots" / f"{text}.toml"))
    if text.endswith(".toml") or os.sep in text or Path(text).is_file():
        path = Path(text)
        if path.is_dir():
            raise ConfigFileError(path, None, "is a directory, not a profile file")
        if not path.is_file():
            raise ConfigFileError(path, None, "no such profile file")
        return path
    raise ValueError(f"unknown robot {text!r}; valid: {', '.join(shipped_profiles())} or a path to a .toml file")


def read_line(table: Table, direction: str) -> CalibrationLine:
    """One calibration line, with the MBot firmware's sign rules."""
    slope = table.float("slope", positive=True)
    intercept = table.float("intercept")
    if direction == "forward" and intercept < 0.0:
        raise table.error("intercept", f"a forward intercept must be >= 0, got {intercept}")
    if direction == "reverse" and intercept > 0.0:
        raise table.error("intercept", f"a reverse intercept must be <= 0, got {intercept}")
    return CalibrationLine(slope, intercept)


def read_motor_lines(table: Table) -> MotorLines:
    """Reads ``<table>.{left,right}.{forward,reverse}.{slope,intercept}``."""
    wheels = {}
    for side in WHEELS:
        side_table = table.table(side)
        wheels[side] = WheelCalibrationConfig(*(read_line(side_table.table(d), d) for d in DIRECTIONS))
    return MotorLines(**wheels)


# Plausible ranges for a small differential-drive robot: far wider than any
# MBot, narrow enough that nothing derived from them (counts per metre, the
# control period) overflows a float or divides by nearly nothing in the core.
MAX_WHEEL_RADIUS_M = 1.0
MAX_LENGTH_M = 10.0
MAX_GEAR_RATIO = 1e4
MAX_ENCODER_RESOLUTION = 1_000_000
MAX_CONTROL_RATE_HZ = 10_000.0


def _geometry(root: Table) -> Geometry:
    g = root.table("geometry")
    return Geometry(
        wheel_radius_m=g.float("wheel_radius_m", positive=True, maximum=MAX_WHEEL_RADIUS_M),
        wheel_base_m=g.float("wheel_base_m", positive=True, maximum=MAX_LENGTH_M),
        gear_ratio=g.float("gear_ratio", positive=True, maximum=MAX_GEAR_RATIO),
        encoder_resolution=g.int("encoder_resolution", positive=True, maximum=MAX_ENCODER_RESOLUTION),
        left_encoder_polarity=g.int("left_encoder_polarity", 1, choices=(1, -1)),
        right_encoder_polarity=g.int("right_encoder_polarity", 1, choices=(1, -1)),
        left_motor_polarity=g.int("left_motor_polarity", 1, choices=(1, -1)),
        right_motor_polarity=g.int("right_motor_polarity", 1, choices=(1, -1)),
        body_radius_m=g.float("body_radius_m", 0.1, positive=True, maximum=MAX_LENGTH_M),
    )


def _control(root: Table) -> ControlSettings:
    c = root.table("control", required=False)
    defaults = ControlSettings()
    return ControlSettings(
        gains_preset=c.str("gains_preset", defaults.gains_preset, choices=GAINS_PRESETS),
        max_accel_m_s2=c.float("max_accel_m_s2", defaults.max_accel_m_s2, non_negative=True),
        max_angular_accel_rad_s2=c.float("max_angular_accel_rad_s2", defaults.max_angular_accel_rad_s2,
                                         non_negative=True),
        command_timeout_s=c.float("command_timeout_s", defaults.command_timeout_s, non_negative=True),
        odometry_integrator=c.str("odometry_integrator", defaults.odometry_integrator,
                                  choices=ODOMETRY_INTEGRATORS),
        heading_source=c.str("heading_source", defaults.heading_source, choices=HEADING_SOURCES),
        gyro_threshold_rate_rad_s=c.float("gyro_threshold_rate_rad_s", defaults.gyro_threshold_rate_rad_s,
                                          positive=True),
    )


def _control_rate_hz(root: Table, control: ControlSettings) -> float:
    rate = root.float("control_rate_hz", positive=True, maximum=MAX_CONTROL_RATE_HZ)
    # the drive's derivative filters must sit below Nyquist at this rate
    gains = preset_gains(control.gains_preset)
    cutoff_hz = max(getattr(gains, loop).d_cutoff_hz for loop in ("left_wheel", "right_wheel", "forward", "turn"))
    if not rate > 2.0 * cutoff_hz:
        raise root.error("control_rate_hz", f"must be > {2.0 * cutoff_hz:g} Hz, twice the {cutoff_hz:g} Hz "
                                            f"derivative-filter cutoff of gains_preset {control.gains_preset}; "
                                            f"got {rate:g}")
    return rate


def parse_profile(path: str | os.PathLike[str], data: dict[str, Any]) -> RobotProfile:
    """The profile's own keys; load_profile also checks [plant] and the
    firmware configuration they make, and refuses unknown keys."""
    return _parse(Table(path, data))


def _parse(root: Table) -> RobotProfile:
    path, data = root.path, root.data
    geometry = _geometry(root)
    control = _control(root)
    rate = _control_rate_hz(root, control)
    plant = root.table("plant")
    return RobotProfile(
        name=root.str("name"),
        path=str(path),
        control_rate_hz=rate,
        geometry=geometry,
        control=control,
        calibration=read_motor_lines(root.table("calibration")),
        plant_geometry=PlantGeometry(
            left_wheel_radius_m=plant.float("left_wheel_radius_m", positive=True, maximum=MAX_WHEEL_RADIUS_M),
            right_wheel_radius_m=plant.float("right_wheel_radius_m", positive=True, maximum=MAX_WHEEL_RADIUS_M),
            wheel_base_m=plant.float("wheel_base_m", positive=True, maximum=MAX_LENGTH_M),
        ),
        plant_motors=read_motor_lines(plant.table("motor")),
        plant=plant,
        raw=data,
    )


def load_profile(name_or_path: str | os.PathLike[str]) -> RobotProfile:
    """Loads a shipped profile by name or a TOML file by path; refuses invalid
    ones: a bad value, a [plant] the simulator cannot build, a configuration
    the firmware refuses, or a key or table no reader knows (a typo)."""
    path = resolve_profile_path(name_or_path)
    root = Table(path, load_toml(path))
    if "left" in root.data and "geometry" not in root.data:
        raise WrongFileKind(path, "calibration", "is a calibration file, not a robot profile")
    profile = _parse(root)
    check_buildable(profile)  # reads [plant] through the same tables
    # every reader has now asked for its keys: whatever is left is a typo
    root.refuse_unknown()
    return profile


def check_buildable(profile: RobotProfile) -> None:
    """Builds the simulated robot once, so that a value that passes its own
    check but fails in what it derives (the C core's validation) is refused
    now, naming the profile's file, rather than in the middle of a run."""
    from botlab.sim.simulator import Simulator  # the sim reads [plant]; it imports this module

    try:
        Simulator(profile, seed=0)
    except ConfigFileError:
        raise
    except ValueError as error:
        raise ConfigFileError(profile.path, None, f"the firmware or simulator built from this profile refuses it: "
                                                  f"{error}") from None


__all__ = [
    "ConfigFileError", "ControlSettings", "DRIVE_MODES", "Geometry", "MotorLines", "PlantGeometry",
    "RobotProfile", "load_profile", "parse_profile", "read_motor_lines", "shipped_profiles",
]
