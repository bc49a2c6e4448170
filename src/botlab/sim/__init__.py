"""botlab.sim: the simulated MBot around the real core (sim/ in C).

    >>> from botlab.core.drive import DriveCommand
    >>> from botlab.robot.profile import load_profile
    >>> from botlab.sim import Schedule, Simulator
    >>> sim = Simulator(load_profile("mbot-105"), seed=1)
    >>> log = sim.run(2.0, Schedule().hold(0.0, 2.0, DriveCommand.pwm(0.5, 0.5)))
    >>> 0.25 < float(log.rim_left_m_s[-1]) < 0.30
    True

``SimRobot`` (sim/robot.py) puts it behind the experiments' ``Robot``
interface (botlab.robot.protocol).  The plant model, every [plant] key and
what is not modelled: docs/simulator.md.
"""

from botlab.sim.log import INTEGER_COLUMNS, LOG_COLUMNS, SimLog
from botlab.sim.plant import (DEFAULT_TERRAINS, IMU_FAULTS, TERRAINS, BatteryConfig, EncoderTruth, ImuConfig,
                              MotorConfig, MotorLine, PlantConfig, RubConfig, TerrainConfig, read_plant)
from botlab.sim.robot import SimFaults, SimRobot, sim_robot_factory
from botlab.sim.schedule import Schedule
from botlab.sim.simulator import Region, SimConfig, Simulator, run, sim_config

__all__ = [
    "BatteryConfig", "DEFAULT_TERRAINS", "EncoderTruth", "IMU_FAULTS", "INTEGER_COLUMNS", "ImuConfig",
    "LOG_COLUMNS", "MotorConfig", "MotorLine", "PlantConfig", "Region", "RubConfig", "Schedule", "SimConfig",
    "SimFaults", "SimLog", "SimRobot", "Simulator", "TERRAINS", "TerrainConfig", "read_plant", "run", "sim_config",
    "sim_robot_factory",
]
