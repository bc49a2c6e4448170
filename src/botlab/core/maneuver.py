"""The maneuvers of the core (core/include/botlab/maneuver.h): drive a
distance or turn an angle on odometry, the proportional law a host program
steps once per control tick."""

from __future__ import annotations

from botlab import _core
from botlab.core._convert import owns_c, to_c
from botlab.core.params import config_dataclass

# fields, defaults, units and docs: the C field table (maneuver.h)
ManeuverConfig = config_dataclass(_core.ManeuverConfigC, __name__)


class Maneuver:
    def __init__(self, config: ManeuverConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.ManeuverC(to_c(config)))  # refuses a bad config (ValueError naming the field)

    def start(self, x_m: float, y_m: float, heading_unwrapped_rad: float) -> None:
        self._c.start(x_m, y_m, heading_unwrapped_rad)

    def step(self, x_m: float, y_m: float, heading_unwrapped_rad: float, elapsed_s: float):
        """Returns (status, output) with output.vx_m_s, .wz_rad_s, .status, .progress."""
        return self._c.step(x_m, y_m, heading_unwrapped_rad, elapsed_s)


__all__ = ["Maneuver", "ManeuverConfig"]
