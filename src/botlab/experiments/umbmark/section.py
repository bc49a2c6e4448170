"""The report's UMBmark section from experiments/umbmark_run.py results: the
classic scatter of the CW and CCW return errors before and after the
correction (Borenstein & Feng's Fig. 7 and 9), and the numbers with units.
No experiment runs here."""

from __future__ import annotations

from typing import TYPE_CHECKING

from botlab.experiments.umbmark.run import SquareTest, UmbmarkRun
from botlab.report import Figure, Section, Table

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment


def _groups(test: SquareTest, when: str, scale: float = 1.0) -> list[dict]:
    errors = test.errors_m
    return [{"label": f"{d.upper()} {when}", "x": scale * errors[d][:, 0], "y": scale * errors[d][:, 1],
             "marker": marker} for d, marker in (("cw", "o" if when == "before" else "s"),
                                                 ("ccw", "^" if when == "before" else "D"))]


def _centroid_markers(test: SquareTest, when: str, scale: float = 1.0) -> list[dict]:
    c = test.centroids_m
    return [{"label": f"centroids {when}", "x": [scale * c["cw"][0], scale * c["ccw"][0]],
             "y": [scale * c["cw"][1], scale * c["ccw"][1]], "marker": "x"}]


def _figures(run: UmbmarkRun) -> list[Figure]:
    name = run.robot
    groups = _groups(run.before, "before")
    markers = _centroid_markers(run.before, "before")
    if run.after is not None:
        groups += _groups(run.after, "after")
    figures = [Figure(f"umbmark-{name}-scatter", f"{name}: return position errors (true - odometry end) of the "
                      f"{run.runs} CW and {run.runs} CCW runs of the {run.before.side_m:g} m square, before and "
                      "after the correction, with the centroids before (Borenstein & Feng's Fig. 7).", "scatter",
                      {"groups": groups, "markers": markers, "xlabel": "x error (m)", "ylabel": "y error (m)",
                       "equal": True})]
    if run.after is not None:
        figures.append(Figure(f"umbmark-{name}-after", f"{name}: the return errors after the correction, in "
                              "millimetres, with their centroids.", "scatter",
                              {"groups": _groups(run.after, "after", 1000.0),
                               "markers": _centroid_markers(run.after, "after", 1000.0),
                               "xlabel": "x error (mm)", "ylabel": "y error (mm)", "equal": True}))
    return figures



def umbmark_section(experiment: Experiment, runs: list[UmbmarkRun],
                    truths: dict[str, dict[str, float]] | None = None) -> Section:
    """truths: per robot, what the simulated plant says (umbmark_run.true_corrections)."""
    truths = truths or {}
    rows, centroid_rows, figures, metrics = [], [], [], {}
    for run in runs:
        t = truths.get(run.robot, {})
        d = run.as_dict()
        after = run.emax_syst_after_m
        error_d = None if "e_d" not in t else 100.0 * (run.e_d / t["e_d"] - 1.0)
        error_b = None if "e_b" not in t else 100.0 * (run.e_b / t["e_b"] - 1.0)
        rows.append([run.robot, run.e_d, t.get("e_d"), error_d, run.e_b, t.get("e_b"), error_b,
                     run.result.type_a_deg, run.result.type_b_deg, run.emax_syst_before_m, after,
                     None if not after else run.emax_syst_before_m / after, d["distance_scale"],
                     t.get("distance_scale")])
        for test, when in ((run.before, "before"), (run.after, "after")):
            if test is None:
                continue
            for direction, (x, y) in test.centroids_m.items():
                centroid_rows.append([run.robot, when, direction.upper(), 1000.0 * x, 1000.0 * y,
                                      1000.0 * float((x * x + y * y) ** 0.5)])
        figures += _figures(run)
        metrics[run.robot] = {**d, **({f"true_{k}": v for k, v in t.items()})}
    side = runs[0].before.side_m if runs else 4.0
    n = runs[0].runs if runs else 5
    paragraphs = [
        f"Borenstein and Feng's bidirectional square test: a straight run for the distance scale, then {n} runs "
        f"clockwise and {n} counter-clockwise around a {side:g} m square, each driven slowly on the robot's own "
        "odometry (0.2 m/s legs, turns in place at pi/4 rad/s, a full stop at every corner) from the start pose "
        "with a fresh robot and its own seed. The return error of a run is the true end position minus the "
        "odometry's, in the start frame (x along the start heading, y to its left); here the truth is the "
        "simulator's, on a real robot it is your tape measure.",
        "The Type A error (alpha, the wheel base) mirrors the two clouds about the x axis; the Type B error "
        "(beta, unequal wheels) moves both to the same side. botlab fits the exact kinematic model of the test "
        "to both centroids (the paper's formulas are first order, and a 0.15 m wheel base makes a 1 % diameter "
        "error bend a 4 m leg by 15 degrees), writes E_d into the wheel-radius factors and E_b into the "
        "wheel-base factor, and drives the test again with them. E_max,syst is the larger distance of the two "
        "centroids from the origin.",
    ]
    tables = [
        Table("UMBmark: the corrections found, against the simulated plant's truth, and E_max,syst before and "
              "after.", ["robot", "E_d", "true E_d", "E_d error (%)", "E_b", "true E_b", "E_b error (%)",
                         "Type A (deg per corner)", "Type B (deg per leg)", "E_max,syst before (m)",
                         "E_max,syst after (m)", "improvement (x)", "distance scale", "true distance scale"],
              rows, notes="E_d = D_R / D_L and E_b = true / believed wheel base, both relative to what the "
                          "odometry believed during the test; distance scale: true / believed mean wheel radius."),
        Table("Centroids of the return errors.", ["robot", "test", "direction", "x (mm)", "y (mm)", "r (mm)"],
              centroid_rows),
    ]
    return Section(experiment.key, experiment.title, paragraphs=paragraphs, tables=tables,
                   figures=figures, metrics=metrics)


__all__ = ["umbmark_section"]
