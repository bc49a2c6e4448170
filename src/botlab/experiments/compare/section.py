"""The comparison section: open loop against feedback on both robots, on mat
and sand.  No experiment runs here."""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable

from botlab.experiments.compare.run import ComparisonRow
from botlab.report import Figure, Section, Table
from botlab.report.numfmt import finite_or_none

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment


def comparison_section(experiment: Experiment, rows: Iterable[ComparisonRow]) -> Section:
    rows = list(rows)
    table_rows = [[r.robot, r.terrain, r.controller, r.steady_state_error_m_s, r.steady_state_error_pct,
                   finite_or_none(r.settling_time_s), r.overshoot_pct, r.iae] for r in rows]
    metrics = {f"{r.robot}:{r.terrain}:{r.controller}": {"steady_state_error": r.steady_state_error_m_s,
                                                         "settling_time_s": finite_or_none(r.settling_time_s),
                                                         "iae": r.iae}
               for r in rows}
    categories = sorted({f"{r.robot} {r.terrain}" for r in rows})
    controllers = list(dict.fromkeys(r.controller for r in rows))
    by = {(f"{r.robot} {r.terrain}", r.controller): abs(r.steady_state_error_pct) for r in rows}
    figure = Figure("comparison-bars", "Steady-state error of the 0.5 m/s step by controller, robot and terrain.",
                    "bars", {"categories": categories,
                             "groups": [{"label": c, "values": [by.get((cat, c)) for cat in categories]}
                                        for c in controllers],
                             "ylabel": "|steady-state error| (%)"})
    return Section(experiment.key, experiment.title, paragraphs=[
        "The report's argument as numbers: calibrated on the rubber mat, open loop holds its speed there but not "
        "on sand, where rolling resistance and slip change the duty a speed needs; the feedback controllers "
        "converge on both."],
        tables=[Table("0.5 m/s step, 3 s: steady-state error over the last 20 %, settling within 2 %.",
                      ["robot", "terrain", "controller", "steady-state error (m/s)", "steady-state error (%)",
                       "settling time (s)", "overshoot (%)", "IAE (m)"], table_rows)],
        figures=[figure], metrics=metrics)
