"""The per-wheel calibration line duty = slope * rim_speed_m_s + intercept."""

from __future__ import annotations

from botlab import _core
from botlab.core.params import config_dataclass
from botlab.core._convert import owns_c, to_c


CalibrationLine = config_dataclass(_core.CalibrationLineC, __name__)  # the C table: wheel_calibration.h

WheelCalibrationConfig = config_dataclass(_core.WheelCalibrationConfigC, __name__)  # the C table: wheel_calibration.h

class WheelCalibration:
    """Feed-forward duty for a rim speed, and its inverse (zero maps to zero)."""

    def __init__(self, config: WheelCalibrationConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.WheelCalibrationC(to_c(config)))

    def duty(self, rim_speed_m_s: float) -> float:
        return self._c.duty(rim_speed_m_s)

    def speed(self, duty: float) -> float:
        return self._c.speed(duty)

    @property
    def max_forward_m_s(self) -> float:
        return self._c.max_forward_m_s

    @property
    def max_reverse_m_s(self) -> float:
        return self._c.max_reverse_m_s


def identity_line_pair() -> WheelCalibrationConfig:
    """A placeholder calibration: 1 duty per m/s, no deadband."""
    return WheelCalibrationConfig(CalibrationLine(1.0, 0.0), CalibrationLine(1.0, 0.0))


__all__ = ["CalibrationLine", "WheelCalibration", "WheelCalibrationConfig", "identity_line_pair"]
