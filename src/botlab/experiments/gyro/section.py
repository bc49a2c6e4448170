"""The report's gyrodometry section from the scenario results
(experiments/gyro_scenarios.py): a table per estimator and scenario, the
targets (docs/gyrodometry.md) with their measured values, and a heading-error figure per
scenario.  No experiment runs here."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from botlab.experiments.gyro.run import ESTIMATOR_LABELS, ScenarioResult
from botlab.report import Figure, Section, Table

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment

# botlab's bound for the IMU faults (docs/gyrodometry.md): never worse than odometry alone by more than this.
FAULT_MARGIN_DEG = 2.0
STYLES = {"odometry": "solid", "gyrodometry": "dashed", "unmonitored": "dotted"}


def _figure(result: ScenarioResult) -> Figure:
    s = result.scenario
    series = []
    stacked = s.imu_fault is not None and "unmonitored" in result.runs
    for name, run in result.runs.items():
        entry = {"label": ESTIMATOR_LABELS[name], "y": np.degrees(run.heading_error_series_rad),
                 "t": run.time_s, "style": STYLES[name]}
        if stacked and name == "unmonitored":
            entry["axis"] = 1  # its stuck heading is hundreds of degrees off: its own axis
        series.append(entry)
    data = {"t": result.runs[next(iter(result.runs))].time_s, "series": series}
    when = "" if result.disturbance_time_s is None else f" The disturbance begins at {result.disturbance_time_s:.1f} s."
    if stacked:
        data["ylabels"] = ["heading error (deg)", "heading error, no monitor (deg)"]
    else:
        data["ylabel"] = "heading error (deg)"
    return Figure(f"gyro-{s.key}", f"{s.title}: heading error (estimate - truth) of each estimator over the "
                  f"{result.side_m:g} m square.{when}", "timeseries", data)


def _targets(results: dict[str, ScenarioResult]) -> list[list]:
    rows = []
    if "nominal" in results:
        r = results["nominal"]
        odo, gyro = abs(r.heading_error_deg("odometry")), abs(r.heading_error_deg("gyrodometry"))
        rows.append(["nominal", "|gyrodometry| <= |odometry|", f"{gyro:.3g} deg vs {odo:.3g} deg",
                     "yes" if gyro <= odo + 1e-9 else "no"])
    for key in ("slip", "lift"):
        if key in results:
            r = results[key]
            odo, gyro = abs(r.heading_error_deg("odometry")), abs(r.heading_error_deg("gyrodometry"))
            rows.append([key, "gyrodometry small where odometry is large", f"{gyro:.3g} deg vs {odo:.3g} deg",
                         "yes" if gyro < odo / 3 else "no"])
    for key, r in results.items():
        if r.scenario.imu_fault is None:
            continue
        odo, gyro = abs(r.heading_error_deg("odometry")), abs(r.heading_error_deg("gyrodometry"))
        rows.append([key, f"|gyrodometry| <= |odometry| + {FAULT_MARGIN_DEG:g} deg",
                     f"{gyro:.3g} deg vs {odo:.3g} deg", "yes" if gyro <= odo + FAULT_MARGIN_DEG else "no"])
    return rows


def gyrodometry_section(experiment: Experiment, results: dict[str, ScenarioResult], robot: str,
                        threshold_rate_rad_s: float, dt_s: float) -> Section:
    rows = []
    for key, r in results.items():
        for name, run in r.runs.items():
            d = run.as_dict()
            rows.append([r.scenario.title, ESTIMATOR_LABELS[name], d["heading_error_deg"],
                         d["max_abs_heading_error_deg"], d["gyro_steps"], d["turns_timed_out"],
                         "—" if name == "odometry" else d["final_imu_state"]])
    threshold = threshold_rate_rad_s * dt_s
    paragraphs = [
        f"The {next(iter(results.values())).side_m:g} m square of the report on {robot}, driven on the firmware's "
        "own pose estimate three times per scenario: with odometry only (the MBot firmware), with gyrodometry and "
        "the IMU health monitor (botlab's default), and with the report's gyrodometry without the monitor. Each "
        "run is a fresh robot with the same seed. The heading error is the estimator's heading minus the true "
        "heading; since the robot steers by its estimate, it is also where the robot really ends up pointing.",
        f"Gyrodometry compares the per-tick heading increments of the gyro and the wheels and takes the gyro's "
        f"only when they differ by more than {threshold:.4g} rad per tick ({threshold_rate_rad_s:g} rad/s at "
        f"{1 / dt_s:g} Hz). In ordinary driving they never do, so gyrodometry is odometry, bit for bit, and keeps "
        "odometry's systematic error (the nominal square). A wheel spinning on a slick patch or a robot turned by "
        "hand makes them differ by far more, and there the gyro's increments carry the heading.",
        "The IMU faults: with the monitor, a frozen, stale or never-started gyro is distrusted from its first bad "
        "sample and the heading is odometry's, exactly. A gyro that freezes to a new value (reads 0 from some "
        "sample on) is trusted for that first sample only, which costs at most one tick of the turn rate "
        "(0.02 rad, 1.15 deg, at 1 rad/s). Without the monitor the report's algorithm trusts the dead gyro "
        "against the turning wheels, the heading sticks, and each turn spins until the maneuver gives up on it.",
    ]
    for r in results.values():
        paragraphs.append(f"{r.scenario.title}: {r.scenario.what}")
    tables = [
        Table("Heading error at the end of the square, per scenario and estimator (estimate - truth).",
              ["scenario", "estimator", "heading error (deg)", "max |heading error| (deg)", "gyro ticks",
               "turns timed out", "IMU state at the end"], rows,
              notes="Gyro ticks: control ticks whose heading increment came from the gyro."),
        Table("botlab's targets for gyrodometry (docs/gyrodometry.md), measured.", ["scenario", "target", "measured", "met"], _targets(results)),
    ]
    metrics = {key: r.as_dict() for key, r in results.items()}
    metrics["threshold_rad_per_tick"] = threshold
    return Section(experiment.key, experiment.title, paragraphs=paragraphs, tables=tables,
                   figures=[_figure(r) for r in results.values()], metrics=metrics)


__all__ = ["FAULT_MARGIN_DEG", "gyrodometry_section"]
