"""The simulated MBot behind the ``Robot`` interface of the experiments.

A host program on a real MBot streams its commands (the firmware zeroes the
motors when the last one is older than its timeout); ``SimRobot`` does the
same, re-sending the current command every ``resend_s`` while it advances.
"""

from __future__ import annotations

from typing import Sequence

from botlab.core.drive import DriveCommand
from botlab.core.firmware import FirmwareConfig
from botlab.robot.description import RobotProfile
from botlab.robot.plan import (Hold, PlanRun, Wait, c_steps, check_plan, plan_duration_bound_s, plan_run,
                               trace_capacity)
from botlab.robot.protocol import RobotFactory, Telemetry, check_run_fits
from botlab.sim.plant import TERRAINS, PlantConfig
from botlab.sim.log import LOG_COLUMNS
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
    has_gyro = True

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
        # The simulator advances whole physics steps (a chunk rounded to the
        # nearest): a rest under half a step is no step, and waiting for it
        # to shrink would never end (advance(0.0104) at 1 kHz did not).
        half_step_s = 0.5 / self.sim.plant.physics_rate_hz
        while end - self.sim.time_s >= half_step_s:
            chunk = min(self.resend_s, end - self.sim.time_s)
            logs.append(self.sim.advance(chunk))
            if self._command is not None and end - self.sim.time_s >= half_step_s:
                self.sim.command(self._command)
        log = logs[0].concat(logs) if logs else self.sim.advance(0.0)
        return Telemetry({name: log[name] for name in log.columns})

    def run_plan(self, steps) -> PlanRun:
        """The whole plan in the simulator's loop: one C call, the core's
        runner at every control tick (plan.h, sim_plan.h)."""
        steps = check_plan(steps)
        dt_s = self.profile.dt_s
        check_run_fits(plan_duration_bound_s(steps, dt_s), self.profile.control_rate_hz, "the plan")
        data, results, trace, failed = self.sim._c.run_plan(c_steps(steps), trace_capacity(steps, dt_s))
        run = plan_run(steps, Telemetry.of_rows(LOG_COLUMNS, data), results, trace, failed)
        executed = [s for s, r in zip(steps, run.steps) if r.outcome != "not_run" and not isinstance(s, Wait)]
        if executed:
            last = executed[-1]
            self._command = last.command if isinstance(last, Hold) else DriveCommand.body(last.mode, 0.0, 0.0)
        return run

    def reset_odometry(self) -> None:
        self.sim.reset_odometry(*self.sim.start)

    def set_terrain(self, terrain: str) -> None:
        self.sim.set_terrain(terrain)


def sim_robot_factory(profile: RobotProfile, **defaults) -> RobotFactory:
    """A factory of simulated robots of this profile: factory(firmware_config, seed=, terrain=, ...)."""
    def make(firmware: FirmwareConfig, **options) -> SimRobot:
        return SimRobot(profile, firmware, **{**defaults, **options})
    return make
