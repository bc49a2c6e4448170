"""The dead-reckoning square's section: the true and odometry paths, the
velocities, the errors at the end.  No experiment runs here."""

from __future__ import annotations

from typing import TYPE_CHECKING

from botlab.experiments.square.run import SquareResult
from botlab.report import Figure, Section, Table

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment


def square_section(experiment: Experiment, result: SquareResult) -> Section:
    log = result.telemetry
    paths = [{"label": "odometry", "x": log.odo_x_m, "y": log.odo_y_m, "style": "dashed"}]
    if "x_m" in log:
        paths.insert(0, {"label": "truth", "x": log.x_m, "y": log.y_m})
    s = result.side_m
    paths.append({"label": "intended square", "x": [0, s, s, 0, 0], "y": [0, 0, s, s, 0], "style": "dotted"})
    t = log.time_s - log.time_s[0]
    figures = [
        Figure("square-path", f"The {s:g} m square: true and odometry paths (the report's Fig. 17).", "xy",
               {"paths": paths, "markers": [{"label": "start", "x": 0.0, "y": 0.0, "marker": "o"}]}),
        Figure("square-velocity", "Linear and angular velocity during the square, measured by the encoders "
               "(the report's Fig. 18).", "timeseries",
               {"t": t, "series": [{"label": "v", "y": log.measured_v_m_s},
                                   {"label": "w", "y": log.measured_w_rad_s, "axis": 1}],
                "ylabels": ["linear velocity (m/s)", "angular velocity (rad/s)"]}),
    ]
    d = result.as_dict()
    rows = [["time", d["time_s"], "s"],
            ["true end position error", d["true_end_position_error_m"], "m"],
            ["true end heading error", d["true_end_heading_error_rad"], "rad"],
            ["odometry vs truth, position", d["odometry_vs_truth_position_error_m"], "m"],
            ["odometry vs truth, heading", d["odometry_vs_truth_heading_error_rad"], "rad"]]
    return Section(experiment.key, experiment.title, paragraphs=[
        f"A {s:g} m square driven on odometry with the advanced frame controller: four legs, each followed by a "
        "left turn of pi/2 in place."],
        tables=[Table("End of the square.", ["quantity", "value", "unit"], rows)], figures=figures, metrics=d)
