"""The path follower of the core (core/include/botlab/path_follower.h;
docs/path_follower.md): turn-then-drive or regulated pure pursuit, from a
path of waypoints and the pose estimate to v and w for the drive."""

from __future__ import annotations

from typing import Sequence

from botlab import _core
from botlab.core._convert import enum_value, from_c, owns_c, to_c
from botlab.core.enums import PATH_CONTROLLER_SHORT_NAMES, PATH_SPEEDS
from botlab.core.params import config_dataclass

# Short CLI names of the controllers (the C names are accepted too), and the
# speed presets (the C value table)
CONTROLLER_NAMES = PATH_CONTROLLER_SHORT_NAMES
SPEEDS = PATH_SPEEDS


# fields, defaults, units and docs: the C field table (path_follower.h)
PathFollowerConfig = config_dataclass(_core.PathFollowerConfigC, __name__)


def preset(controller: str, speed: str) -> PathFollowerConfig:
    """The report's limits: slow 0.2 m/s and pi/4 rad/s, fast 0.8 m/s and pi rad/s."""
    controller = CONTROLLER_NAMES.get(controller, controller)
    c = _core.path_follower_preset(enum_value(_core.PathController, controller, "controller"),
                                   enum_value(_core.PathSpeed, speed, "speed"))
    return from_c(PathFollowerConfig, c)


class PathFollower:
    def __init__(self, config: PathFollowerConfig, path: Sequence[tuple[float, float, float]]) -> None:
        self.config = config
        self._c = owns_c(self, _core.PathFollowerC(to_c(config), [tuple(map(float, p)) for p in path]))

    def step(self, x_m: float, y_m: float, heading_rad: float, dt_s: float):
        """Returns (status, output) with output.v_m_s, .w_rad_s, .status, .cross_track_m, ..."""
        return self._c.step(x_m, y_m, heading_rad, dt_s)

    def reset(self) -> None:
        self._c.reset()

    @property
    def n_waypoints(self) -> int:
        return self._c.n_waypoints
