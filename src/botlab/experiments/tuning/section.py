"""The tuning section: the identified model and its fit, the gains, and the
report's, tuned and robust gains' step responses and metrics on both
shipped robots and on sand."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from botlab.experiments.tuning.run import GAIN_SETS, LAB_EVALUATIONS, LAB_MC_SIZE, TuningRun
from botlab.report import Figure, Section, Table
from botlab.tune.objective import TUNED_LOOPS

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment

# the step whose responses the figure overlays
FIGURE_STEP = "left v=0.5"
GAIN_FIELDS = ("kp", "ki", "kd", "d_cutoff_hz", "integral_limit", "tracking_time_s")


def _fit_table(run: TuningRun) -> Table:
    rows = []
    for wheel, directions in run.tuned.fit.models.items():
        for direction, m in directions.items():
            rows.append([wheel, direction, m.gain_m_s_per_duty, m.tau_s, m.dead_time_s, m.residual_rms_m_s, m.r2])
    return Table("The identified plant: first order plus dead time per wheel and direction, fitted by least "
                 "squares to PWM steps (docs/tuning.md).",
                 ["wheel", "direction", "K (m/s per duty)", "tau (s)", "dead time (s)", "residual RMS (m/s)", "R^2"],
                 rows)


def _gains_table(run: TuningRun) -> Table:
    sets = {"profile's preset": run.tuned.before, "SIMC start": run.tuned.simc, "tuned": run.tuned.gains,
            "robust": run.robust.gains}
    rows = [[name, loop, *(getattr(getattr(gains, loop), f) for f in GAIN_FIELDS)]
            for name, gains in sets.items() for loop in TUNED_LOOPS["wheel"]]
    return Table("Wheel-loop gains (duty per m/s): the profile's preset the tune starts from (its \"report\" "
                 "row in metrics.json; the report's gains before issue 20, heading-hold's now), the SIMC rule's start, "
                 "the nominal tune's and the robust tune's.",
                 ["gains", "loop", "Kp", "Ki", "Kd", "D cutoff (Hz)", "integral limit (duty)", "tracking time (s)"],
                 rows)


def _metrics_table(run: TuningRun) -> Table:
    rows = [[spec.label, name, s.itae, s.overshoot_pct, s.saturation_s, s.duty_noise, "yes" if s.stable else "no"]
            for k, spec in enumerate(run.plants) for name in GAIN_SETS for s in (run.scores[name][k],)]
    return Table("The report's step set on each plant (0.25, 0.5 and 1 m/s forward and back, each wheel): ITAE "
                 "on the true rim speed over the set-point, the largest overshoot, time at full duty, duty noise "
                 "(RMS tick-to-tick change in the steady state).",
                 ["plant", "gains", "ITAE (s^2)", "overshoot (%)", "saturated (s)", "duty noise", "stable"], rows)


def _response(score, label: str):
    return next(r for r in score.responses if r.label == label)


def _response_figure(run: TuningRun) -> Figure:
    first = _response(run.scores["report"][0], FIGURE_STEP)
    t = first.t_s
    series = []
    for k, spec in enumerate(run.plants):
        series.append({"label": "set-point", "y": np.full_like(t, first.setpoint), "axis": k, "style": "dotted"})
        for name in GAIN_SETS:
            r = _response(run.scores[name][k], FIGURE_STEP)
            series.append({"label": name if k == 0 else f"{name} ", "y": np.interp(t, r.t_s, r.y), "axis": k})
    return Figure("tuning-steps", "The left wheel's 0.5 m/s step under each gain set; top to bottom: "
                  + "; ".join(spec.label for spec in run.plants) + ".", "timeseries",
                  {"t": t, "series": series,
                   "ylabels": [f"{spec.label.split(',')[0]}\nrim speed (m/s)" for spec in run.plants]})


def _fit_figure(run: TuningRun) -> Figure:
    t, y, du, t_step = run.tuned.fit.steps["left"]["forward"]
    model = run.tuned.fit.model("left", "forward")
    return Figure("tuning-fit", "Identification: the left wheel's measured speed after a forward duty step and "
                  "the fitted first order plus dead time.", "timeseries",
                  {"t": t, "series": [{"label": "measured (encoders)", "y": y},
                                      {"label": "model", "y": model.response(t, du, t_step)},
                                      {"label": "residual", "y": y - model.response(t, du, t_step), "axis": 1}],
                   "ylabels": ["speed (m/s)", "residual (m/s)"]})


def tuning_section(experiment: Experiment, run: TuningRun) -> Section:
    tuned, robust = run.tuned, run.robust
    change = 100.0 * (1.0 - tuned.itae_after / tuned.itae_before)
    metrics = {
        "itae_before": tuned.itae_before, "itae_after": tuned.itae_after, "itae_reduction_pct": change,
        "overshoot_after_pct": tuned.overshoot_after_pct, "robust_worst_overshoot_pct": robust.robust_worst_overshoot_pct,
        "robust_all_stable": robust.robust_all_stable, "robust_plants": robust.plants,
        "plants": {spec.label: {name: run.scores[name][k].as_dict() for name in GAIN_SETS}
                   for k, spec in enumerate(run.plants)},
    }
    return Section(experiment.key, experiment.title, paragraphs=[
        f"The report tuned its loops by hand; here {run.robot}'s wheel loop is tuned by measurement "
        "(`botlab tune`, docs/tuning.md): PWM steps identify a first order plus dead time per wheel and "
        "direction, the SIMC rule gives a start, and Nelder-Mead minimises the ITAE of the report's step set "
        "in the simulator, with penalties for overshoot above 5 %, saturation and duty noise, within a gain "
        "margin of 2 and a phase margin of 35 degrees on the identified models.",
        f"On the lab's calibrated robot the tuned gains' ITAE is {abs(change):.1f} % "
        f"{'below' if change >= 0 else 'above'} the profile's preset's "
        f"({tuned.itae_before:.3g} to {tuned.itae_after:.3g} s^2, overshoot {tuned.overshoot_after_pct:.2g} %): "
        "the calibration feed-forward already carries most of each step, and the fastest steps are at full duty "
        "whatever the gains. The robust gains minimise the worst case over "
        f"{robust.plants - 1} plants (both robots, mat, sand and asphalt, batteries down to 5 %); their worst "
        f"overshoot there is {robust.robust_worst_overshoot_pct:.2g} %.",
        f"The lab's budget is {LAB_EVALUATIONS} evaluations and {LAB_MC_SIZE} plants; `botlab tune` defaults "
        "to 60 and 200 (docs/tuning.md, with its measured figures)."],
        tables=[_fit_table(run), _gains_table(run), _metrics_table(run)],
        figures=[_response_figure(run), _fit_figure(run)], metrics=metrics)


__all__ = ["tuning_section"]
