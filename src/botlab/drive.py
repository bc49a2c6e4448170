"""The robot-side drive controller (core/include/botlab/drive.h)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Literal

from botlab import _core
from botlab._convert import enum_value, from_c, to_c
from botlab.names import spelled
from botlab.wheel_calibration import WheelCalibrationConfig, identity_line_pair

DriveMode = Literal["pwm", "open-loop", "wheel-pid", "frame-simple", "frame-advanced"]
GainsPreset = Literal["wheel-pid", "frame-simple", "frame-advanced"]
# in botlab's one spelling (botlab.names); the C enums' names with '-' for '_'
DRIVE_MODES: tuple[str, ...] = spelled(_core.DriveMode.__members__)
GAINS_PRESETS: tuple[str, ...] = spelled(_core.GainsPreset.__members__)


@dataclass(frozen=True)
class LoopGains:
    """One PID loop of the drive; integral_limit clamps the I term (output
    units); the error is integrated only while |error| <= integral_band
    (error units; 0 = always)."""

    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0
    d_cutoff_hz: float = 0.0
    integral_limit: float = 0.0
    integral_band: float = 0.0

    _C: ClassVar = _core.DriveLoopGainsC


@dataclass(frozen=True)
class DriveGains:
    left_wheel: LoopGains = field(default_factory=LoopGains)   # duty per m/s
    right_wheel: LoopGains = field(default_factory=LoopGains)  # duty per m/s
    forward: LoopGains = field(default_factory=LoopGains)      # m/s per m/s
    turn: LoopGains = field(default_factory=LoopGains)         # rad/s per rad/s

    _C: ClassVar = _core.DriveGainsC


def preset_gains(name: GainsPreset | str) -> DriveGains:
    """The report's gain tables, as the core defines them."""
    preset = enum_value(_core.GainsPreset, name, "gains preset")
    return from_c(DriveGains, _core.drive_preset_gains(preset))


@dataclass(frozen=True)
class DriveConfig:
    dt_s: float = 0.02
    wheel_base_m: float = 0.15
    left_calibration: WheelCalibrationConfig = field(default_factory=identity_line_pair)
    right_calibration: WheelCalibrationConfig = field(default_factory=identity_line_pair)
    gains: DriveGains = field(default_factory=DriveGains)
    wheel_feedforward: bool = True
    max_accel_m_s2: float = 0.0            # 0 = unlimited
    max_angular_accel_rad_s2: float = 0.0  # 0 = unlimited
    max_wheel_speed_m_s: float = 0.0       # 0 = from the calibration at |duty| = 1
    command_timeout_s: float = 0.0         # 0 = never

    _C: ClassVar = _core.DriveConfigC


@dataclass(frozen=True)
class DriveCommand:
    """A drive command; build one with pwm(), wheels() or body()."""

    mode: DriveMode = "pwm"
    kind: Literal["body", "wheels"] = "body"
    vx_m_s: float = 0.0
    wz_rad_s: float = 0.0
    left_m_s: float = 0.0
    right_m_s: float = 0.0
    duty_left: float = 0.0
    duty_right: float = 0.0

    _C: ClassVar = _core.DriveCommandC
    _ENUMS: ClassVar = {"mode": _core.DriveMode, "kind": _core.SetpointKind}

    @classmethod
    def pwm(cls, duty_left: float, duty_right: float) -> "DriveCommand":
        return cls(mode="pwm", duty_left=duty_left, duty_right=duty_right)

    @classmethod
    def wheels(cls, mode: DriveMode, left_m_s: float, right_m_s: float) -> "DriveCommand":
        return cls(mode=mode, kind="wheels", left_m_s=left_m_s, right_m_s=right_m_s)

    @classmethod
    def body(cls, mode: DriveMode, vx_m_s: float, wz_rad_s: float) -> "DriveCommand":
        return cls(mode=mode, kind="body", vx_m_s=vx_m_s, wz_rad_s=wz_rad_s)


class Drive:
    """Command in, measured rim speeds in, two duties out."""

    def __init__(self, config: DriveConfig) -> None:
        self.config = config
        self._c = _core.DriveC(to_c(config))

    def command(self, command: DriveCommand) -> _core.Status:
        return self._c.command(to_c(command))

    def step(self, speed_left_m_s: float, speed_right_m_s: float):
        """Returns (status, output) with output.duty_left, .duty_right, ..."""
        return self._c.step(speed_left_m_s, speed_right_m_s)

    def reset(self) -> None:
        self._c.reset()

    @property
    def max_wheel_speed_m_s(self) -> float:
        return self._c.max_wheel_speed_m_s
