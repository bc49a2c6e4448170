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

from botlab import _core
from botlab.core.drive import DRIVE_MODES, preset_gains
from botlab.core.keys import REQUIRED, Key, declared, row
from botlab.core.wheel_calibration import CalibrationLine, WheelCalibrationConfig
from botlab.tomlkeys import ConfigFileError, Table, WrongFileKind, load_toml
from botlab.core.enums import HEADING_SOURCES, ODOMETRY_INTEGRATORS  # re-exported

WHEELS = ("left", "right")
DIRECTIONS = ("forward", "reverse")


@dataclass(frozen=True)
class Geometry:
    """Nominal geometry (what controllers and odometry believe)."""

    wheel_radius_m: float
    wheel_base_m: float
    gear_ratio: float
    encoder_resolution: int          # counts per motor-shaft revolution
    left_encoder_polarity: int       # sign that makes forward positive
    right_encoder_polarity: int
    left_motor_polarity: int         # sign from "drive forward" duty to the H-bridge
    right_motor_polarity: int
    body_radius_m: float             # the robot body as a circle, for walls

    @property
    def counts_per_wheel_rev(self) -> float:
        return self.encoder_resolution * self.gear_ratio


@dataclass(frozen=True)
class ControlSettings:
    """Firmware settings of the drive and odometry (defaults: CONTROL below)."""

    gains_preset: str
    max_accel_m_s2: float            # 0 = unlimited
    max_angular_accel_rad_s2: float  # 0 = unlimited
    command_timeout_s: float         # 0 = never
    odometry_integrator: str
    heading_source: str
    gyro_threshold_rate_rad_s: float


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
    slope = LINE["slope"].read(table)
    intercept = LINE["intercept"].read(table)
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


# The profile's keys, each declared once (botlab.core.keys): the C row a key
# sets gives its type, unit, range and default; a key says only where the
# profile's rule differs.  The minima and maxima are the plausible ranges of
# an MBot-class robot (a small differential-drive robot: wheels of mm-cm
# radius, a base of cm, 0.1-10 kg; docs/profile.md, "Plausible ranges"):
# wider than any MBot, narrow enough that a value in the wrong unit (mm for m,
# a percentage for a fraction) is refused, and nothing derived from them
# (counts per metre, the control period) overflows or divides by nearly
# nothing in the core.  Shared by the profile's keys and the plant's.
WHEEL_RADIUS_M = (0.005, 0.25)
WHEEL_BASE_M = (0.03, 1.0)
# duty per m/s: (1 - deadband) / top speed, for top speeds of 0.05-10 m/s
LINE_SLOPE = (0.1, 20.0)
LINE_INTERCEPT = (-1.0, 1.0)
GEAR_RATIO = (1.0, 1000.0)
ENCODER_RESOLUTION = (1, 20_000)   # counts per motor-shaft revolution; x GEAR_RATIO: plant.encoder's range


def _within(bounds: tuple[float, float]) -> dict[str, float]:
    """A Key's plausible minimum and maximum."""
    return {"minimum": bounds[0], "maximum": bounds[1]}


_FW = _core.FirmwareConfigC
_POLARITY = (1, -1)
NAME = Key("name", declared("name", str, "the robot's name, recorded in every result"), REQUIRED)
CONTROL_RATE = Key("control_rate_hz", declared(
    "control_rate_hz", float, "the firmware's control loop rate (its dt_s is the inverse); above twice the "
    "preset's derivative-filter cutoff (40 Hz for every shipped preset)", "Hz", lo=0.0, hi=1000.0,
    bounds="above"), REQUIRED)
GEOMETRY = {key.leaf: key for key in (
    Key("geometry.wheel_radius_m", row(_FW, "wheel_radius_m"), REQUIRED, **_within(WHEEL_RADIUS_M),
        doc="nominal wheel radius (both wheels)"),
    Key("geometry.wheel_base_m", row(_FW, "wheel_base_m"), REQUIRED, **_within(WHEEL_BASE_M),
        doc="nominal distance between the wheels' contact points"),
    Key("geometry.gear_ratio", row(_FW, "gear_ratio"), REQUIRED, **_within(GEAR_RATIO)),
    Key("geometry.encoder_resolution", row(_FW, "encoder_resolution"), REQUIRED, **_within(ENCODER_RESOLUTION)),
    Key("geometry.left_encoder_polarity", row(_core.EncoderConfigC, "polarity"), choices=_POLARITY,
        doc="sign that makes the left wheel's forward motion count up"),
    Key("geometry.right_encoder_polarity", row(_core.EncoderConfigC, "polarity"), choices=_POLARITY,
        doc="same for the right wheel (the MBot's right axis points outward: -1)"),
    Key("geometry.left_motor_polarity", row(_FW, "left_motor_polarity"), choices=_POLARITY),
    Key("geometry.right_motor_polarity", row(_FW, "right_motor_polarity"), choices=_POLARITY,
        doc="sign from a 'drive forward' duty to the right H-bridge (the MBot's right motor: -1)"),
    Key("geometry.body_radius_m", declared("body_radius_m", float, "the robot body as a circle, for walls",
                                           "m", lo=0.01, hi=1.0, bounds="closed"), 0.1),
)}
CONTROL = {key.leaf: key for key in (
    Key("control.gains_preset", declared("gains_preset", _core.GainsPreset,
                                         "the report's gain table the drive starts with"), "frame-advanced"),
    Key("control.max_accel_m_s2", row(_core.DriveConfigC, "max_accel_m_s2"), maximum=50.0),
    Key("control.max_angular_accel_rad_s2", row(_core.DriveConfigC, "max_angular_accel_rad_s2"), maximum=500.0),
    Key("control.command_timeout_s", row(_core.DriveConfigC, "command_timeout_s"), 1.0, maximum=60.0,
        doc="a command older than this zeroes the motors (0 = never; 1 s as the MBot firmware)"),
    Key("control.odometry_integrator", row(_core.OdometryConfigC, "integrator")),
    Key("control.heading_source", row(_FW, "heading_source"),
        doc="wheels only, or Algorithm 1 with the IMU monitor (docs/gyrodometry.md)"),
    Key("control.gyro_threshold_rate_rad_s", row(_core.GyrodometryConfigC, "threshold_rate_rad_s"), 0.25,
        positive=True, maximum=10.0, doc="Algorithm 1's threshold as a rate: 0.005 rad per step at 50 Hz"),
)}
LINE = {key.leaf: key for key in (
    Key("calibration.{left,right}.{forward,reverse}.slope", row(_core.CalibrationLineC, "slope"), REQUIRED,
        **_within(LINE_SLOPE), doc="the line the firmware holds before `botlab calibrate`"),
    Key("calibration.{left,right}.{forward,reverse}.intercept", row(_core.CalibrationLineC, "intercept"),
        REQUIRED, **_within(LINE_INTERCEPT), doc="forward >= 0, reverse <= 0 (the MBot's boot check)"),
)}
# What the simulated robot really is, beside the simulator's own keys (sim/plant.py)
PLANT_GEOMETRY = {key.leaf: key for key in (
    Key("plant.left_wheel_radius_m", row(_core.SimConfigC, "left_wheel_radius_m"), REQUIRED,
        **_within(WHEEL_RADIUS_M)),
    Key("plant.right_wheel_radius_m", row(_core.SimConfigC, "right_wheel_radius_m"), REQUIRED,
        **_within(WHEEL_RADIUS_M)),
    Key("plant.wheel_base_m", row(_core.SimConfigC, "wheel_base_m"), REQUIRED, **_within(WHEEL_BASE_M)),
)}
# The docs' table of the software's keys (docs/profile.md)
SOFTWARE_KEYS = (NAME, CONTROL_RATE, *GEOMETRY.values(), *CONTROL.values(), *LINE.values())


def _geometry(root: Table) -> Geometry:
    g = root.table("geometry")
    return Geometry(**{name: key.read(g) for name, key in GEOMETRY.items()})


def _control(root: Table) -> ControlSettings:
    c = root.table("control", required=False)
    return ControlSettings(**{name: key.read(c) for name, key in CONTROL.items()})


def _control_rate_hz(root: Table, control: ControlSettings) -> float:
    rate = CONTROL_RATE.read(root)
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
        name=NAME.read(root),
        path=str(path),
        control_rate_hz=rate,
        geometry=geometry,
        control=control,
        calibration=read_motor_lines(root.table("calibration")),
        plant_geometry=PlantGeometry(**{name: key.read(plant) for name, key in PLANT_GEOMETRY.items()}),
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
