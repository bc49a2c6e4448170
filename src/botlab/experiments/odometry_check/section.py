"""The odometry section: each trial's odometry against the ground truth, in a
table and in figures (the errors as each trial went, the straight run's two
paths).  No experiment runs here: the figures are drawn from the trials'
telemetry."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from botlab.experiments.odometry_check.run import OdometryTrial
from botlab.report import Figure, Section, Table

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment


def _label(trial: OdometryTrial) -> str:
    if trial.kind == "straight":
        return f"{trial.target:g} m straight"
    return f"{math.degrees(trial.target):g} deg rotation"


def _displacement(log, kind: str, truth: bool) -> np.ndarray:
    """Each row's displacement from the trial's start: distance (m) for a
    straight, the unwrapped heading (rad) for a rotation; odometry's or the truth's."""
    if kind == "straight":
        x, y = (log.x_m, log.y_m) if truth else (log.odo_x_m, log.odo_y_m)
        return np.hypot(x - x[0], y - y[0])
    heading = log.heading_unwrapped_rad if truth else log.odo_heading_unwrapped_rad
    return heading - heading[0]


def _figures(trials: list[OdometryTrial]) -> list[Figure]:
    """With the truth (the simulator): odometry's error along each trial and the
    straight run's true and odometry paths.  On a real robot, where the truth is
    one hand measurement at the end: odometry's displacement along each trial,
    as a fraction of its target."""
    with_truth = [t for t in trials if "x_m" in t.telemetry]
    figures = []
    if with_truth:
        series = []
        for t in with_truth:
            log = t.telemetry
            error = _displacement(log, t.kind, False) - _displacement(log, t.kind, True)
            straight = t.kind == "straight"
            series.append({"label": _label(t), "t": log.time_s - log.time_s[0], "axis": 0 if straight else 1,
                           "y": error * 1000.0 if straight else np.degrees(error)})
        axes = sorted({s["axis"] for s in series})
        for s in series:
            s["axis"] = axes.index(s["axis"])
        ylabels = {0: "distance error (mm)", 1: "heading error (deg)"}
        figures.append(Figure(
            "odometry-error", "Odometry's error as each trial went: odometry's displacement from the trial's "
            "start minus the true one (the table's error is the last point, relative to the truth).",
            "timeseries", {"t": series[0]["t"], "series": series, "ylabels": [ylabels[a] for a in axes]}))
        for t in with_truth:
            if t.kind != "straight":
                continue
            log = t.telemetry
            figures.append(Figure(
                "odometry-straight-path", f"The {t.target:g} m straight: true and odometry paths (the y axis is "
                "stretched to show the drift across the run).", "xy",
                {"paths": [{"label": "truth", "x": log.x_m, "y": log.y_m},
                           {"label": "odometry", "x": log.odo_x_m, "y": log.odo_y_m, "style": "dashed"}],
                 "markers": [{"label": "start", "x": float(log.x_m[0]), "y": float(log.y_m[0]), "marker": "o"}],
                 "equal": False}))
            break
    elif trials:
        series = [{"label": _label(t), "t": t.telemetry.time_s - t.telemetry.time_s[0],
                   "y": 100.0 * _displacement(t.telemetry, t.kind, False) / t.target} for t in trials]
        figures.append(Figure(
            "odometry-progress", "Odometry's displacement as each trial went, as a percentage of its target "
            "(the truth of a real robot is the hand measurement at the end, in the table).", "timeseries",
            {"t": series[0]["t"], "series": series, "ylabel": "odometry displacement (% of target)"}))
    return figures


def odometry_section(experiment: Experiment, trials: list[OdometryTrial]) -> Section:
    rows = []
    for t in trials:
        unit = "m" if t.kind == "straight" else "rad"
        rows.append([t.kind, f"{t.target:.4g} {unit}", t.odometry, t.truth, t.error_pct])
    metrics = {f"{t.kind}:{t.target:.4g}": {"odometry": t.odometry, "truth": t.truth, "error_pct": t.error_pct}
               for t in trials}
    return Section(experiment.key, experiment.title, paragraphs=[
        "The report's validation: a 1 m straight and rotations of pi/2, pi, 3pi/2 and 2pi, each driven on the "
        "robot's own odometry; odometry's displacement against the simulator's ground truth. The true wheel radii "
        "and base differ slightly from the nominal ones the odometry believes: that is the systematic error."],
        tables=[Table("Odometry against ground truth (error = 100 (odometry - truth) / truth).",
                      ["test", "target", "odometry (m or rad)", "truth (m or rad)", "error (%)"], rows)],
        figures=_figures(trials), metrics=metrics)
