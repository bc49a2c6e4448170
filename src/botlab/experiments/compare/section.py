"""The comparison section: open loop against feedback on both robots, on mat
and sand.  No experiment runs here."""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable

from botlab.experiments.compare.run import ComparisonRow
from botlab.report import Figure, Section, Table
from botlab.report.numfmt import finite_or_none

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment


def _key(r: ComparisonRow) -> str:
    """metrics.json's key of a row: the calibrated rows keep the names they had before issue 20."""
    return f"{r.robot}:{r.terrain}:{r.controller}" + ("" if r.calibrated else ":uncalibrated")


def comparison_section(experiment: Experiment, rows: Iterable[ComparisonRow]) -> Section:
    rows = list(rows)
    table_rows = [[r.robot, r.terrain, r.controller, "calibrated" if r.calibrated else "profile's",
                   r.steady_state_error_m_s, r.steady_state_error_pct, finite_or_none(r.settling_time_s),
                   r.overshoot_pct, r.iae, r.heading_change_deg,
                   None if r.cross_track_m is None else 100.0 * r.cross_track_m] for r in rows]
    metrics = {_key(r): {"steady_state_error": r.steady_state_error_m_s,
                         "settling_time_s": finite_or_none(r.settling_time_s), "iae": r.iae,
                         "heading_change_deg": r.heading_change_deg, "cross_track_m": r.cross_track_m}
               for r in rows}
    calibrated = [r for r in rows if r.calibrated]
    categories = sorted({f"{r.robot} {r.terrain}" for r in calibrated})
    controllers = list(dict.fromkeys(r.controller for r in calibrated))
    by = {(f"{r.robot} {r.terrain}", r.controller): abs(r.steady_state_error_pct) for r in calibrated}
    figure = Figure("comparison-bars", "Steady-state error of the 0.5 m/s step by controller, robot and terrain "
                    "(calibrated).", "bars",
                    {"categories": categories,
                     "groups": [{"label": c, "values": [by.get((cat, c)) for cat in categories]}
                                for c in controllers],
                     "ylabel": "|steady-state error| (%)"})
    paragraphs = [
        "The report's argument as numbers: calibrated on the rubber mat, open loop holds its speed there but not "
        "on sand, where rolling resistance and slip change the duty a speed needs; the feedback controllers "
        "converge on both."]
    if any(not r.calibrated for r in rows):
        paragraphs.append(
            "Each run again without the calibration (the profile's nominal lines, a robot never calibrated), and "
            "each run's drift from its straight line on the true pose: the heading change and the end's "
            "cross-track offset over the step (docs/lab.md). A loop that holds only the speed leaves a wrong "
            "feed-forward's difference between the wheels as a turn.")
    return Section(experiment.key, experiment.title, paragraphs=paragraphs,
                   tables=[Table("0.5 m/s step, 3 s: steady-state error over the last 20 %, settling within 2 %; "
                                 "drift over the step (heading change, cross-track at its end).",
                                 ["robot", "terrain", "controller", "lines", "steady-state error (m/s)",
                                  "steady-state error (%)", "settling time (s)", "overshoot (%)", "IAE (m)",
                                  "heading change (deg)", "cross-track (cm)"], table_rows)],
                   figures=[figure], metrics=metrics)
