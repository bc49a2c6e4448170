"""The simulated MBot from a profile: the firmware as the robot would be
configured (botlab.robot.config) around the plant of the profile's [plant]."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from botlab import _core
from botlab.core._convert import clear_at_exit, owns_c, to_c, to_c_cached
from botlab.core.params import config_dataclass
from botlab.core.drive import DriveCommand
from botlab.core.firmware import FirmwareConfig
from botlab.robot.config import firmware_config
from botlab.robot.description import RobotProfile
from botlab.robot.protocol import check_run_fits
from botlab.sim.log import LOG_COLUMNS, SimLog
from botlab.sim.plant import IMU_FAULTS, TERRAINS, PlantConfig, read_plant
from botlab.sim.schedule import Schedule, _index


# a rectangle of another terrain: the C table of sim_terrain.h; its terrain
# may be given by name ("sand") or by index
Region = config_dataclass(_core.SimRegionC, __name__)


def _region_tuple(region) -> tuple[float, float, float, float, int]:
    terrain = region.terrain if isinstance(region.terrain, int) else _index(region.terrain, TERRAINS, "terrain")
    return (float(region.x_min_m), float(region.y_min_m), float(region.x_max_m), float(region.y_max_m), terrain)


Region.c_tuple = _region_tuple


# the rows of botlab_sim_config_t's field table (sim.h); the members no row
# kind holds (the terrains, the seed, walls and regions) are set by to_sim_c
SimConfig = config_dataclass(_core.SimConfigC, __name__)


def sim_config(profile: RobotProfile, plant: PlantConfig, firmware: FirmwareConfig, seed: int,
               start: tuple[float, float, float]) -> SimConfig:
    if not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed must be in [0, 2^64), got {seed}")
    return SimConfig(
        physics_rate_hz=plant.physics_rate_hz, control_rate_hz=profile.control_rate_hz,
        jitter_std_s=plant.jitter_std_s, timer_resolution_s=plant.timer_resolution_s, firmware=firmware,
        left_wheel_radius_m=plant.left_wheel_radius_m, right_wheel_radius_m=plant.right_wheel_radius_m,
        wheel_base_m=plant.wheel_base_m, body_radius_m=profile.geometry.body_radius_m,
        mass_kg=plant.mass_kg, drive_load_fraction=plant.drive_load_fraction, rim_mass_kg=plant.rim_mass_kg,
        left_motor=plant.left_motor, right_motor=plant.right_motor,
        left_encoder=plant.left_encoder, right_encoder=plant.right_encoder,
        left_rub=plant.left_rub, right_rub=plant.right_rub, battery=plant.battery, imu=plant.imu,
        initial_terrain=_index(plant.initial_terrain, TERRAINS, "terrain"),
        initial_x_m=float(start[0]), initial_y_m=float(start[1]), initial_heading_rad=float(start[2]),
    )


def to_sim_c(config: SimConfig, plant: PlantConfig, seed: int):
    """The C struct: the table's rows, then the terrains and the seed."""
    c = to_c(config)
    for name in TERRAINS:
        setattr(c, name, to_c(plant.terrains[name]))
    c.seed = int(seed)
    return c


# (profile, plant, firmware, start) -> (SimConfig, its C struct): a profile run
# thousands of times (UMBmark's squares, a tuning sweep) converts once.  The
# profile and plant are kept so their ids are not reused.
_CONFIGS: dict[tuple, tuple] = {}
clear_at_exit(_CONFIGS.clear)  # its C structs are let go at exit (botlab.core._convert.release_c_objects)


def _configs(profile: RobotProfile, plant: PlantConfig, firmware: FirmwareConfig, start: tuple[float, float, float]):
    key = (id(profile), id(plant), firmware, start)
    cached = _CONFIGS.get(key)
    if cached is None or cached[0] is not profile or cached[1] is not plant:
        config = sim_config(profile, plant, firmware, 0, start)
        if len(_CONFIGS) >= 256:
            _CONFIGS.clear()
        cached = _CONFIGS[key] = (profile, plant, config, to_sim_c(config, plant, 0))
    return cached[2], cached[3]


class Simulator:
    """One simulated robot.

    ``run(duration_s, schedule)`` restarts at t = 0 and runs the whole
    duration in one C call; ``command()`` / ``advance()`` drive it step by
    step from where it is.  Logs are SimLog (one row per control tick).

    profile: a loaded RobotProfile (botlab.robot.profile.load_profile).  firmware: the core's
    config (default: botlab.robot.config.firmware_config(profile,
    calibration, gains, heading_source)).  plant: the truth (default: the
    profile's [plant]).  maze: a botlab.experiments.maze.world.Maze for walls, and the start
    pose (centre of S, heading +x) unless start is given.  regions: terrain
    rectangles.  odometry_at_start: the core's odometry starts at the start
    pose (as after an ODOMETRY_RESET message), so truth and odometry share a
    frame.
    """

    def __init__(self, profile: RobotProfile, seed: int = 1, *, calibration=None, gains=None,
                 heading_source: str | None = None, firmware: FirmwareConfig | None = None,
                 plant: PlantConfig | None = None, maze=None, regions: Sequence[Region] = (),
                 start: tuple[float, float, float] | None = None, odometry_at_start: bool = True) -> None:
        if not isinstance(profile, RobotProfile):  # a name would need the loader, a layer above
            raise TypeError(f"Simulator takes a loaded RobotProfile (botlab.robot.profile.load_profile), "
                            f"got {profile!r}")
        self.profile = profile
        self.plant = plant if plant is not None else read_plant(self.profile)
        self.firmware = firmware if firmware is not None else firmware_config(
            self.profile, calibration, gains=gains, heading_source=heading_source)
        self.maze = maze
        if start is None:
            start = maze.start_pose if maze is not None else (0.0, 0.0, 0.0)
        self.start = (float(start[0]), float(start[1]), float(start[2]))
        self.seed = int(seed)
        self.regions = tuple(regions)
        self.odometry_at_start = odometry_at_start
        if not 0 <= self.seed < 2**64:
            raise ValueError(f"seed must be in [0, 2^64), got {seed}")
        self.config, c_config = _configs(self.profile, self.plant, self.firmware, self.start)
        c_config.seed = self.seed  # the shared struct: SimC copies it now
        walls = np.ascontiguousarray(maze.wall_grid(), dtype=np.uint8) if maze is not None else None
        cell_m = float(maze.cell_m) if maze is not None else 0.5
        self._c = owns_c(self, _core.SimC(c_config, walls, cell_m, 0.0, 0.0, [r.c_tuple() for r in self.regions]))
        self._restart()

    def _restart(self) -> None:
        if self.plant.imu_fault != "ok":
            self._c.set_imu_fault(_index(self.plant.imu_fault, IMU_FAULTS, "IMU fault"))
        if self.odometry_at_start:
            self._c.reset_odometry(*self.start)

    # --- whole runs ---------------------------------------------------------
    def run(self, duration_s: float, schedule: Schedule | None = None) -> SimLog:
        """Restarts at t = 0, applies the schedule, runs duration_s: one C call."""
        self._check_fits(duration_s)
        self.reset()
        if schedule is not None:
            self._c.set_schedule(schedule.c_events())
        return SimLog(self._c.advance(float(duration_s)))

    def _check_fits(self, duration_s: float) -> None:
        check_run_fits(float(duration_s), self.profile.control_rate_hz, "the simulated run",
                       row_bytes=8 * len(LOG_COLUMNS))

    # --- step by step -------------------------------------------------------
    def reset(self) -> None:
        """Back to t = 0: plant, noise streams, firmware; schedule dropped."""
        self._c.reset()
        self._restart()

    def schedule(self, schedule: Schedule) -> None:
        """Replaces the pending schedule; its times count from now."""
        self._c.set_schedule(schedule.c_events(offset_s=self.time_s))

    def command(self, command: DriveCommand) -> _core.Status:
        return self._c.command(to_c_cached(command))

    def set_imu_fault(self, fault: str) -> None:
        self._c.set_imu_fault(_index(fault, IMU_FAULTS, "IMU fault"))

    def set_terrain(self, terrain: str) -> None:
        self._c.set_terrain(_index(terrain, TERRAINS, "terrain"))

    def set_hand_turn(self, rate_rad_s: float) -> None:
        """The robot lifted and turned about its centre at rate_rad_s (CCW
        positive) from now on; 0 puts it down.  The encoders see nothing, the
        gyro sees the turn; keep the robot still meanwhile (sim.h)."""
        self._c.set_hand_turn(float(rate_rad_s))

    def advance(self, duration_s: float) -> SimLog:
        """Runs duration_s (whole physics steps) from now; the ticks' rows."""
        self._check_fits(duration_s)
        return SimLog(self._c.advance(float(duration_s)))

    def drive_board(self, duty_left: float, duty_right: float, duration_s: float) -> tuple[float, float, float]:
        """The board outside (sim_board.h: botlab's image in the emulator):
        its H-bridge duties held for duration_s, the core no longer driving; what
        its pins then read: the left and right encoders' raw counters as real
        numbers, and the battery's volts."""
        return self._c.drive_board(float(duty_left), float(duty_right), float(duration_s))

    def reset_odometry(self, x_m: float = 0.0, y_m: float = 0.0, heading_rad: float = 0.0) -> None:
        """As the firmware's ODOMETRY_RESET message: the core's pose is set."""
        self._c.reset_odometry(float(x_m), float(y_m), float(heading_rad))

    @property
    def time_s(self) -> float:
        return self._c.time_s

    def core_state(self) -> dict:
        """The firmware's inner state, read-only: PID integrals, filter states,
        encoder samples refused (what a soak or a fault test bounds)."""
        return dict(self._c.core_state())

    @property
    def last(self) -> SimLog:
        """The last control tick's row (zeros before the first)."""
        return SimLog(self._c.last_row())


def run(profile: RobotProfile, duration_s: float, schedule: Schedule | Iterable = (), seed: int = 1,
        **kwargs) -> SimLog:
    """One run: ``run(load_profile("mbot-105"), 10, Schedule().command(0, cmd), seed=3)``."""
    if not isinstance(schedule, Schedule):
        built = Schedule()
        for t, cmd in schedule:
            built.command(t, cmd)
        schedule = built
    return Simulator(profile, seed, **kwargs).run(duration_s, schedule)


__all__ = ["Region", "SimConfig", "Simulator", "run", "sim_config"]
