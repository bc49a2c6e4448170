"""The calibration section: the fitted lines against the simulated robot's true
lines, and a duty-speed figure per robot and wheel.  No experiment runs here."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from botlab.experiments.calibrate.run import CalibrationRun
from botlab.report import Figure, Section, Table
from botlab.robot.profile import DIRECTIONS, WHEELS, MotorLines

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment


def calibration_metrics(run: CalibrationRun) -> dict:
    return {side: {d: {"slope": run.calibration.lines[side][d].slope,
                       "intercept": run.calibration.lines[side][d].intercept,
                       "r2": run.calibration.lines[side][d].r2} for d in DIRECTIONS} for side in WHEELS}


def calibration_section(experiment: Experiment, runs: dict[str, CalibrationRun],
                        truths: dict[str, MotorLines]) -> Section:
    """truths: each simulated robot's true lines (a robot left out, a real one,
    shows its fitted lines alone)."""
    rows, figures, metrics = [], [], {}
    for robot, run in runs.items():
        metrics[robot] = calibration_metrics(run)
        metrics[robot]["polarity"] = vars(run.calibration.polarity).copy()
        for side in WHEELS:
            points, lines = [], []
            for d in DIRECTIONS:
                fit = run.calibration.lines[side][d]
                if robot in truths:
                    true = getattr(truths[robot].wheel(side), d)
                    known = [true.slope, 100 * (fit.slope - true.slope) / true.slope, fit.intercept, true.intercept,
                             fit.intercept - true.intercept]
                else:  # a real robot's true lines are not known: the fit alone
                    known = [None, None, fit.intercept, None, None]
                rows.append([robot, side, d, fit.slope, *known, f"{fit.r2:.6f}", fit.n_points, fit.n_rejected])
                p = run.points[side][d]
                points.append({"label": f"{d} (measured)", "speed": p.speed_m_s, "duty": p.duty})
                moving = p.speed_m_s[np.abs(p.speed_m_s) > 1e-3]
                lines.append({"label": f"{d} fit", "slope": fit.slope, "intercept": fit.intercept,
                              "speed_min": float(np.min(moving)), "speed_max": float(np.max(moving))})
            figures.append(Figure(f"calibration-{robot}-{side}",
                                  f"{robot} {side} motor calibration: duty against rim speed, forward and reverse "
                                  "sweeps and their least-squares lines (the report's Fig. 1-4).",
                                  "calibration", {"points": points, "lines": lines}))
    table = Table("Fitted calibration lines against the simulated robot's true lines "
                  "(duty = slope * speed + intercept; fit on the points where the wheel moved).",
                  ["robot", "wheel", "direction", "slope (duty s/m)", "true slope (duty s/m)", "slope error (%)",
                   "intercept (duty)", "true intercept (duty)", "intercept error (duty)", "R²", "points",
                   "outliers dropped"], rows)
    return Section(experiment.key, experiment.title, paragraphs=[
        "The MBot's calibration procedure, run on the simulated robots on the rubber mat: a polarity check "
        "(four duty combinations; the one that turns the robot counter-clockwise fastest by the gyro fixes the "
        "motor and encoder polarities), then a duty sweep from 0 to 1 in steps of 0.05, 0.5 s per step, forward "
        "and reverse, and a least-squares fit per wheel and direction on the points where the wheel moved "
        "(divided by the number of those points, unlike the MBot firmware's fit)."],
        tables=[table], figures=figures, metrics=metrics)
