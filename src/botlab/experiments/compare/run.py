"""The report's argument as numbers: open loop cannot adapt to the terrain,
feedback converges.  The 0.5 m/s step of every controller on each robot, on
the rubber mat (where the calibration was made) and on sand."""

from __future__ import annotations

from dataclasses import dataclass

from botlab.calibration.store import Calibration
from botlab.experiments.step.run import CONTROLLERS, run_step
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import RobotFactory

TERRAINS = ("mat", "sand")


@dataclass(frozen=True)
class ComparisonRow:
    robot: str
    terrain: str
    controller: str
    setpoint_m_s: float
    steady_state_error_m_s: float
    settling_time_s: float
    overshoot_pct: float
    iae: float

    @property
    def steady_state_error_pct(self) -> float:
        return 100.0 * self.steady_state_error_m_s / self.setpoint_m_s


def run_comparison(factories: dict[str, RobotFactory], profiles: dict[str, RobotProfile],
                   calibrations: dict[str, Calibration], *, seed: int = 1, vx_m_s: float = 0.5,
                   duration_s: float = 3.0, terrains: tuple[str, ...] = TERRAINS) -> list[ComparisonRow]:
    rows = []
    for name, profile in profiles.items():
        for terrain in terrains:
            for controller in CONTROLLERS:
                result = run_step(factories[name], profile, controller, vx_m_s=vx_m_s, duration_s=duration_s,
                                  seed=seed, terrain=terrain, calibration=calibrations.get(name))
                m = result.metrics
                rows.append(ComparisonRow(name, terrain, controller, vx_m_s, m.steady_state_error,
                                          m.settling_time_s, m.overshoot_pct, m.iae))
    return rows
