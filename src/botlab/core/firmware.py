"""The firmware's control loop: encoders, odometry and drive in one tick."""

from __future__ import annotations

from botlab import _core
from botlab.core.params import config_dataclass
from botlab.core._convert import owns_c, to_c
from botlab.core.drive import DriveCommand
# imported for their dataclasses too: each names the nested configs' classes
# (botlab.core.params.config_dataclass) before FirmwareConfig holds them
from botlab.core import gyro as _gyro  # noqa: F401
from botlab.core.odometry import Pose


FirmwareConfig = config_dataclass(_core.FirmwareConfigC, __name__)  # the C table: firmware.h

class Firmware:
    def __init__(self, config: FirmwareConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.FirmwareC(to_c(config)))

    def command(self, command: DriveCommand) -> _core.Status:
        return self._c.command(to_c(command))

    def step(self, left_count: int, right_count: int, measured_dt_s: float,
             gyro_new_sample: bool = False, gyro_z_rad_s: float = 0.0):
        """One tick from raw 32-bit counts (and the latest gyro sample);
        returns the output (duties, pose, IMU state, ...)."""
        return self._c.step(left_count & 0xFFFFFFFF, right_count & 0xFFFFFFFF, measured_dt_s,
                            gyro_new_sample, gyro_z_rad_s)

    @staticmethod
    def pose_of(output) -> Pose:
        return Pose(*output.pose)

    def reset(self) -> None:
        self._c.reset()

    def reset_odometry(self, x_m: float = 0.0, y_m: float = 0.0, heading_rad: float = 0.0) -> None:
        """As the board's ODOMETRY_RESET: the pose is set, nothing else changes."""
        self._c.reset_odometry(x_m, y_m, heading_rad)
