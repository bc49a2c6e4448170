"""Gyrodometry with an IMU health monitor and a gyro-bias estimator
(core/include/botlab/{imu_health,gyro_bias,gyrodometry}.h; docs/gyrodometry.md)."""

from __future__ import annotations

from botlab import _core
from botlab.core._convert import owns_c, to_c
from botlab.core.params import config_dataclass

# fields, defaults, units and docs: the C field tables (imu_health.h, gyro_bias.h, gyrodometry.h)
ImuHealthConfig = config_dataclass(_core.ImuHealthConfigC, __name__)
GyroBiasConfig = config_dataclass(_core.GyroBiasConfigC, __name__)
GyrodometryConfig = config_dataclass(_core.GyrodometryConfigC, __name__)


class ImuHealth:
    def __init__(self, config: ImuHealthConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.ImuHealthC(to_c(config)))

    def step(self, new_sample: bool, gyro_z_rad_s: float, dt_s: float) -> _core.ImuState:
        return self._c.step(new_sample, gyro_z_rad_s, dt_s)

    @property
    def trusted(self) -> bool:
        return self._c.trusted

    @property
    def state(self) -> _core.ImuState:
        return self._c.state


class Gyrodometry:
    def __init__(self, config: GyrodometryConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.GyrodometryC(to_c(config)))

    def step(self, dtheta_odometry_rad: float, dtheta_gyro_rad: float, imu_trusted: bool) -> float:
        return self._c.step(dtheta_odometry_rad, dtheta_gyro_rad, imu_trusted)

    @property
    def heading_rad(self) -> float:
        return self._c.heading_rad

    @property
    def source(self) -> _core.GyrodometrySource:
        return self._c.source


class GyroBias:
    def __init__(self, config: GyroBiasConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.GyroBiasC(to_c(config)))

    def step(self, gyro_z_rad_s: float, sample_trusted: bool, wheels_still: bool) -> float:
        return self._c.step(gyro_z_rad_s, sample_trusted, wheels_still)

    @property
    def estimate(self) -> float:
        return self._c.estimate
