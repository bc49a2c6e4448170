"""The odometry section: each trial's odometry against the ground truth.
No experiment runs here."""

from __future__ import annotations

from typing import TYPE_CHECKING

from botlab.experiments.odometry_check.run import OdometryTrial
from botlab.report import Section, Table

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment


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
        metrics=metrics)
