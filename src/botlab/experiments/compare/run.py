"""The report's argument as numbers: open loop cannot adapt to the terrain,
feedback converges.  The 0.5 m/s step of every controller on each robot, on
the rubber mat (where the calibration was made) and on sand, with the lab's
calibration and without one (the profile's lines), each with its drift from
the straight line (issue 20; docs/lab.md)."""

from __future__ import annotations

import math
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
    calibrated: bool = True
    heading_change_deg: float | None = None   # the step's drift on the true pose (None: no truth)
    cross_track_m: float | None = None

    @property
    def steady_state_error_pct(self) -> float:
        return 100.0 * self.steady_state_error_m_s / self.setpoint_m_s


def run_comparison(factories: dict[str, RobotFactory], profiles: dict[str, RobotProfile],
                   calibrations: dict[str, Calibration], *, seed: int = 1, vx_m_s: float = 0.5,
                   duration_s: float = 3.0, terrains: tuple[str, ...] = TERRAINS) -> list[ComparisonRow]:
    rows = []
    for name, profile in profiles.items():
        lines = [calibrations[name], None] if calibrations.get(name) is not None else [None]
        for calibration in lines:
            for terrain in terrains:
                for controller in CONTROLLERS:
                    result = run_step(factories[name], profile, controller, vx_m_s=vx_m_s, duration_s=duration_s,
                                      seed=seed, terrain=terrain, calibration=calibration)
                    m, drift = result.metrics, result.drift
                    rows.append(ComparisonRow(
                        name, terrain, controller, vx_m_s, m.steady_state_error, m.settling_time_s, m.overshoot_pct,
                        m.iae, calibrated=calibration is not None,
                        heading_change_deg=None if drift is None else math.degrees(drift.heading_change_rad),
                        cross_track_m=None if drift is None else drift.cross_track_m))
    return rows
