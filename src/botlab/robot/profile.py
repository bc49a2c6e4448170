"""Robot profiles: loading one (a shipped name or a TOML path) and checking
it whole, the top of the robot description's layers: the software's keys
(botlab.robot.description), the plant's (botlab.sim.plant), and a simulator
built once from both.  Every key is documented in docs/profile.md.

    >>> from botlab.robot.profile import load_profile
    >>> load_profile("mbot-105").geometry.wheel_radius_m
    0.042
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any

from botlab.calibration.lines import (DIRECTIONS, LINE, LINE_INTERCEPT, LINE_SLOPE, WHEELS, MotorLines,  # re-exported
                                      read_line, read_motor_lines)
from botlab.core.drive import DRIVE_MODES  # re-exported
from botlab.core.enums import HEADING_SOURCES, ODOMETRY_INTEGRATORS  # re-exported
from botlab.robot.description import (CONTROL, CONTROL_RATE, ENCODER_RESOLUTION, GEAR_RATIO,  # re-exported
                                      GEOMETRY, NAME, SOFTWARE_KEYS, WHEEL_BASE_M, WHEEL_RADIUS_M, ControlSettings,
                                      Geometry, RobotProfile, read_description)
from botlab.sim.plant import PLANT_GEOMETRY, with_truth  # re-exported
from botlab.tomlkeys import ConfigFileError, Table, WrongFileKind, load_toml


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


def parse_profile(path: str | os.PathLike[str], data: dict[str, Any]) -> RobotProfile:
    """The profile's keys, [plant]'s included; load_profile also checks the
    firmware configuration and the simulator they make, and refuses
    unknown keys."""
    return with_truth(read_description(Table(path, data)))


def load_profile(name_or_path: str | os.PathLike[str]) -> RobotProfile:
    """Loads a shipped profile by name or a TOML file by path; refuses invalid
    ones: a bad value, a [plant] the simulator cannot build, a configuration
    the firmware refuses, or a key or table no reader knows (a typo)."""
    path = resolve_profile_path(name_or_path)
    root = Table(path, load_toml(path))
    if "left" in root.data and "geometry" not in root.data:
        raise WrongFileKind(path, "calibration", "is a calibration file, not a robot profile")
    profile = with_truth(read_description(root))
    check_buildable(profile)
    # every reader has now asked for its keys: whatever is left is a typo
    root.refuse_unknown()
    return profile


def check_buildable(profile: RobotProfile) -> None:
    """Builds the simulated robot once, so that a value that passes its own
    check but fails in what it derives (the C core's validation) is refused
    now, naming the profile's file, rather than in the middle of a run."""
    from botlab.sim.simulator import Simulator  # lazy: numpy; parsing a command line loads no profile

    try:
        Simulator(profile, seed=0)
    except ConfigFileError:
        raise
    except ValueError as error:
        raise ConfigFileError(profile.path, None, f"the firmware or simulator built from this profile refuses it: "
                                                  f"{error}") from None


#: The stock MBot board's main-loop rate, Hz (its odometry integrates 1/220 s):
#: the control rate of the served board (botlab.mbot.board) and of the board
#: image (botlab.robot.firmware_config --board).
BOARD_RATE_HZ = 220.0


def board_profile(robot: RobotProfile | str, rate_hz: float = BOARD_RATE_HZ) -> RobotProfile:
    """The profile with the firmware's control rate set to the board's main loop."""
    import math
    from dataclasses import replace

    profile = robot if isinstance(robot, RobotProfile) else load_profile(robot)
    rate_hz = float(rate_hz)
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f"the board's loop rate must be a finite number of Hz > 0, got {rate_hz}")
    return replace(profile, control_rate_hz=rate_hz)


__all__ = [
    "BOARD_RATE_HZ", "board_profile", "ConfigFileError", "ControlSettings", "DIRECTIONS", "DRIVE_MODES", "Geometry", "MotorLines", "RobotProfile",
    "WHEELS", "load_profile", "parse_profile", "read_motor_lines", "resolve_profile_path", "shipped_profiles",
]
