"""The motor lines, duty = slope * rim speed + intercept per wheel and
direction: their names (``WHEELS``, ``DIRECTIONS``), their type and their
keys, read with the MBot firmware's sign rules.  The lowest part of a robot's
description: the profile, the plant and the calibration file read lines
through this module (docs/calibration.md, docs/architecture.md "Layers")."""

from __future__ import annotations

from dataclasses import dataclass

from botlab import _core
from botlab.core.keys import REQUIRED, Key, row
from botlab.core.wheel_calibration import CalibrationLine, WheelCalibrationConfig
from botlab.tomlkeys import Table

WHEELS = ("left", "right")
DIRECTIONS = ("forward", "reverse")

# The plausible range of a line for an MBot-class robot (docs/profile.md,
# "Plausible ranges"): duty per m/s is (1 - deadband) / top speed, for top
# speeds of 0.05-10 m/s; an intercept is a duty.
LINE_SLOPE = (0.1, 20.0)
LINE_INTERCEPT = (-1.0, 1.0)


@dataclass(frozen=True)
class MotorLines:
    """Per wheel the two lines duty = slope * rim_speed_m_s + intercept."""

    left: WheelCalibrationConfig
    right: WheelCalibrationConfig

    def wheel(self, side: str) -> WheelCalibrationConfig:
        return self.left if side == "left" else self.right


# A profile's [calibration] lines (the calibration file restates them with its own paths)
LINE = {key.leaf: key for key in (
    Key("calibration.{left,right}.{forward,reverse}.slope", row(_core.CalibrationLineC, "slope"), REQUIRED,
        minimum=LINE_SLOPE[0], maximum=LINE_SLOPE[1], doc="the line the firmware holds before `botlab calibrate`"),
    Key("calibration.{left,right}.{forward,reverse}.intercept", row(_core.CalibrationLineC, "intercept"),
        REQUIRED, minimum=LINE_INTERCEPT[0], maximum=LINE_INTERCEPT[1],
        doc="forward >= 0, reverse <= 0 (the MBot's boot check)"),
)}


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


def motor_lines(left, right) -> MotorLines:
    """The MotorLines of two objects with ``forward`` and ``reverse`` lines
    (``slope``, ``intercept``): the plant's motors, a calibration's fits."""
    def wheel(motor) -> WheelCalibrationConfig:
        return WheelCalibrationConfig(*(CalibrationLine(getattr(motor, d).slope, getattr(motor, d).intercept)
                                        for d in DIRECTIONS))
    return MotorLines(left=wheel(left), right=wheel(right))
