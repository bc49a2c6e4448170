"""Encoders and odometry of the core (encoder.h, odometry.h).

Example: the ROS 2 diff_drive_controller case, one exact-arc step.
    >>> from botlab.core.odometry import Odometry, OdometryConfig
    >>> odo = Odometry(OdometryConfig(wheel_base_m=1.0, integrator="exact-arc"))
    >>> _ = odo.step(1.0, 2.0)
    >>> [round(v, 4) for v in odo.pose[:3]]
    [1.2622, 0.6895, 1.0]
"""

from __future__ import annotations

from typing import Literal, NamedTuple

from botlab import _core
from botlab.core.params import config_dataclass
from botlab.core._convert import owns_c, to_c

Integrator = Literal["euler", "midpoint", "exact-arc"]


class Pose(NamedTuple):
    x_m: float
    y_m: float
    heading_rad: float            # wrapped to (-pi, pi]
    heading_unwrapped_rad: float  # continuous


EncoderConfig = config_dataclass(_core.EncoderConfigC, __name__)  # the C table: encoder.h

class Encoder:
    """Raw 32-bit counts to arc and speed over the measured dt."""

    def __init__(self, config: EncoderConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.EncoderC(to_c(config)))

    def step(self, raw_count: int, measured_dt_s: float):
        """Returns (status, sample) with sample.delta_counts, .arc_m, .speed_m_s."""
        return self._c.step(raw_count & 0xFFFFFFFF, measured_dt_s)

    def reset(self) -> None:
        self._c.reset()

    @property
    def counts_per_rev(self) -> float:
        return self._c.counts_per_rev

    @property
    def total_counts(self) -> int:
        return self._c.total_counts

    @property
    def angle_rad(self) -> float:
        return self._c.angle_rad


OdometryConfig = config_dataclass(_core.OdometryConfigC, __name__)  # the C table: odometry.h

class Odometry:
    """Pose from per-step wheel arcs (report eq. 11-15)."""

    def __init__(self, config: OdometryConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.OdometryC(to_c(config)))

    def step(self, arc_left_m: float, arc_right_m: float) -> _core.Status:
        return self._c.step(arc_left_m, arc_right_m)

    def step_increments(self, distance_m: float, dtheta_rad: float) -> _core.Status:
        return self._c.step_increments(distance_m, dtheta_rad)

    def increments(self, arc_left_m: float, arc_right_m: float) -> tuple[float, float]:
        return self._c.increments(arc_left_m, arc_right_m)

    def reset(self, x_m: float = 0.0, y_m: float = 0.0, heading_rad: float = 0.0) -> None:
        self._c.reset_to(x_m, y_m, heading_rad)

    @property
    def pose(self) -> Pose:
        return Pose(*self._c.pose)


def wrap_angle(angle_rad: float) -> float:
    """Wraps to (-pi, pi], in single precision as on the robot."""
    return _core.wrap_angle(angle_rad)
