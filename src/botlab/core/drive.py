"""The robot-side drive controller (core/include/botlab/drive.h)."""

from __future__ import annotations

import functools

from botlab import _core
from botlab.core.params import config_dataclass
from botlab.core._convert import enum_value, from_c, owns_c, to_c
from botlab.core.enums import DRIVE_MODES, GAINS_PRESETS  # re-exported


LoopGains = config_dataclass(_core.DriveLoopGainsC, __name__)  # the C table: drive.h
HeadingGains = config_dataclass(_core.DriveHeadingGainsC, __name__)  # the C table: drive.h
DriveGains = config_dataclass(_core.DriveGainsC, __name__)  # the C table: drive.h


@functools.lru_cache(maxsize=None)
def preset_gains(name: str) -> DriveGains:
    """The report's gain tables, as the core defines them (a frozen value, read once)."""
    preset = enum_value(_core.GainsPreset, name, "gains preset")
    return from_c(DriveGains, _core.drive_preset_gains(preset))


DriveConfig = config_dataclass(_core.DriveConfigC, __name__)  # the C table: drive.h

# fields and defaults: the C table in drive.h; built with pwm(), wheels() or body()
DriveCommand = config_dataclass(_core.DriveCommandC, __name__)


def _pwm(cls, duty_left: float, duty_right: float):
    return cls(mode="pwm", duty_left=duty_left, duty_right=duty_right)


def _wheels(cls, mode: str, left_m_s: float, right_m_s: float):
    return cls(mode=mode, kind="wheels", left_m_s=left_m_s, right_m_s=right_m_s)


def _body(cls, mode: str, vx_m_s: float, wz_rad_s: float):
    return cls(mode=mode, kind="body", vx_m_s=vx_m_s, wz_rad_s=wz_rad_s)


DriveCommand.pwm = classmethod(_pwm)        # duties, PWM mode
DriveCommand.wheels = classmethod(_wheels)  # wheel rim speeds (m/s)
DriveCommand.body = classmethod(_body)      # body velocity (m/s, rad/s)


class Drive:
    """Command in, measured rim speeds in, two duties out."""

    def __init__(self, config: DriveConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.DriveC(to_c(config)))

    def command(self, command: DriveCommand) -> _core.Status:
        return self._c.command(to_c(command))

    def step(self, speed_left_m_s: float, speed_right_m_s: float, yaw_rate_rad_s: float | None = None):
        """Returns (status, output) with output.duty_left, .duty_right, ...
        yaw_rate_rad_s: a measured yaw rate for the heading hold (a gyro's,
        bias removed); None or non-finite: the wheels' rate (drive.h)."""
        if yaw_rate_rad_s is None:
            return self._c.step(speed_left_m_s, speed_right_m_s)
        return self._c.step_yaw_rate(speed_left_m_s, speed_right_m_s, yaw_rate_rad_s)

    def reset(self) -> None:
        self._c.reset()

    @property
    def max_wheel_speed_m_s(self) -> float:
        return self._c.max_wheel_speed_m_s
