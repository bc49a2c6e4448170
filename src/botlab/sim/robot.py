"""The simulated MBot behind the ``Robot`` interface of the experiments.

A host program on a real MBot streams its commands (the firmware zeroes the
motors when the last one is older than its timeout); ``SimRobot`` does the
same, re-sending the current command every ``resend_s`` while it advances.
"""

from __future__ import annotations

from typing import Sequence

from botlab.core.drive import DriveCommand
from botlab.core.firmware import FirmwareConfig
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import RobotFactory, Telemetry, check_run_fits
from botlab.sim.plant import TERRAINS, PlantConfig
from botlab.sim.schedule import Schedule
from botlab.sim.simulator import Region, Simulator

__all__ = ["SimFaults", "SimRobot", "TERRAINS", "sim_robot_factory"]


class SimFaults:
    """The simulator's fault injection (botlab.robot.protocol.FaultInjection)."""

    def __init__(self, sim: Simulator) -> None:
        self._sim = sim

    def imu_fault(self, fault: str, after_s: float = 0.0) -> float:
        if after_s == 0.0:
            self._sim.set_imu_fault(fault)
        else:
            self._sim.schedule(Schedule().imu_fault(after_s, fault))
        return self._sim.time_s + after_s

    def hand_turn(self, rate_rad_s: float) -> None:
        self._sim.set_hand_turn(rate_rad_s)


class SimRobot:
    has_truth = True

    def __init__(self, profile: RobotProfile, firmware: FirmwareConfig, *, seed: int = 1, terrain: str = "mat",
                 maze=None, regions: Sequence[Region] = (), start: tuple[float, float, float] | None = None,
                 resend_s: float = 0.1, plant: PlantConfig | None = None) -> None:
        if terrain not in TERRAINS:
            raise ValueError(f"unknown terrain {terrain!r}; valid: {', '.join(TERRAINS)}")
        self.profile = profile
        self.firmware_config = firmware
        # plant: another truth than the profile's [plant] (a scenario's slick floor)
        self.sim = Simulator(profile, seed=seed, firmware=firmware, maze=maze, regions=regions, start=start,
                             plant=plant)
        self.sim.set_terrain(terrain)
        self.faults = SimFaults(self.sim)
        self.resend_s = resend_s
        self._command: DriveCommand | None = None

    @property
    def time_s(self) -> float:
        return self.sim.time_s

    def command(self, command: DriveCommand) -> None:
        status = self.sim.command(command)
        if status.name != "OK":
            raise ValueError(f"the firmware refused the command {command}: {status.name.lower()}")
        self._command = command

    def advance(self, duration_s: float) -> Telemetry:
        check_run_fits(duration_s, self.profile.control_rate_hz, "the robot's advance")
        logs = []
        end = self.sim.time_s + duration_s
        while end - self.sim.time_s > 1e-9:
            chunk = min(self.resend_s, end - self.sim.time_s)
            logs.append(self.sim.advance(chunk))
            if self._command is not None and end - self.sim.time_s > 1e-9:
                self.sim.command(self._command)
        log = logs[0].concat(logs) if logs else self.sim.advance(0.0)
        return Telemetry({name: log[name] for name in log.columns})

    def reset_odometry(self) -> None:
        self.sim.reset_odometry(*self.sim.start)

    def set_terrain(self, terrain: str) -> None:
        self.sim.set_terrain(terrain)


def sim_robot_factory(profile: RobotProfile, **defaults) -> RobotFactory:
    """A factory of simulated robots of this profile: factory(firmware_config, seed=, terrain=, ...)."""
    def make(firmware: FirmwareConfig, **options) -> SimRobot:
        return SimRobot(profile, firmware, **{**defaults, **options})
    return make
