"""The step sections: open loop against the wheel PID, and the frame velocity
controllers.  Tables with units, figures as data (botlab.report plots
them), metrics for metrics.json.  No experiment runs here."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from botlab.experiments.step.run import StepResult, body_velocity
from botlab.report import Figure, Section, Table
from botlab.report.numfmt import finite_or_none

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment


def _step_figure(result: StepResult, name: str, caption: str) -> Figure:
    log = result.telemetry
    t = log.time_s - result.command_time_s
    quantity, unit = ("forward speed", "m/s") if result.quantity == "v" else ("turn rate", "rad/s")
    measured = log.measured_v_m_s if result.quantity == "v" else log.measured_w_rad_s
    setpoint = np.where(t >= 0, result.setpoint, 0.0)
    if result.reverse_metrics is not None:
        setpoint = np.where(t >= result.duration_s, -result.setpoint, setpoint)
    setpoint = np.where(t >= result.duration_s * (2 if result.reverse_metrics else 1), 0.0, setpoint)
    series = [{"label": "set-point", "y": setpoint, "style": "dashed"},
              {"label": "measured (encoders)", "y": measured}]
    if "x_m" in log:
        series.append({"label": "true", "y": body_velocity(log, result.quantity, truth=True), "style": "dotted"})
    if result.quantity == "v":
        displacement = np.hypot(log.odo_x_m - log.odo_x_m[0], log.odo_y_m - log.odo_y_m[0])
        series.append({"label": "displacement (odometry)", "y": displacement, "axis": 1})
        lower = "displacement (m)"
    else:
        series.append({"label": "heading (odometry)", "y": log.odo_heading_unwrapped_rad, "axis": 1})
        lower = "heading (rad)"
    return Figure(name, caption, "timeseries", {"t": t, "series": series,
                                                  "ylabels": [f"{quantity} ({unit})", lower]})


def _metric_row(label: str, setpoint: str, m, truth=None) -> list:
    row = [label, setpoint, *(finite_or_none(v) for v in (m.rise_time_s, m.overshoot_pct, m.settling_time_s,
                                                          m.steady_state_error, m.iae, m.itae))]
    if truth is not None:
        row += [finite_or_none(truth.overshoot_pct), finite_or_none(truth.settling_time_s)]
    return row


METRIC_COLUMNS = ["controller", "set-point", "rise time (s)", "overshoot (%)", "settling time (s)",
                  "steady-state error (set-point unit)", "IAE", "ITAE"]
TRUTH_COLUMNS = ["true overshoot (%)", "true settling time (s)"]


def veer_rad_s(result: StepResult, leg: int = 0) -> float:
    """Mean measured turn rate over the second half of a straight leg: how the robot veers."""
    start = result.command_time_s + (leg + 0.5) * result.duration_s
    window = result.telemetry.window(start, result.command_time_s + (leg + 1) * result.duration_s)
    return float(np.mean(window.measured_w_rad_s))


def open_closed_section(experiment: Experiment, open_loop: StepResult, wheel_pid: StepResult,
                        uncalibrated: StepResult) -> Section:
    legs = [("open loop, forward", open_loop, 0), ("open loop, reverse", open_loop, 1),
            ("open loop, uncalibrated, forward", uncalibrated, 0),
            ("open loop, uncalibrated, reverse", uncalibrated, 1), ("wheel PID", wheel_pid, 0)]
    rows = []
    for label, result, leg in legs:
        metrics = result.metrics if leg == 0 else result.reverse_metrics
        sign = 1 if leg == 0 else -1
        rows.append(_metric_row(label, f"{sign * result.setpoint:g} m/s", metrics) + [veer_rad_s(result, leg)])
    return Section(experiment.key, experiment.title, paragraphs=[
        "Open loop turns the calibration lines into duties and never looks back; the wheel PID (the report's "
        "gains: Kp 1.2, Ki 0.4, Kd 0.001, 20 Hz filter, with calibration feed-forward) corrects with the "
        "encoders. Set-point minus measured speed gives the steady-state error, over the last 20 % of each leg. "
        "Calibrated on this very mat, open loop is nearly right; on the profile's generic, uncalibrated lines "
        "(slope 1.5, intercept 0.1) it keeps the offsets the report saw, which nothing corrects: here the two "
        "wheels' errors nearly cancel in the forward speed but not in the turn rate, so the robot veers."],
        tables=[Table("Step metrics on the measured (encoder) forward speed; the veer is the mean measured turn "
                      "rate over the second half of the leg (0 when the robot drives straight).",
                      METRIC_COLUMNS + ["veer (rad/s)"], rows)],
        figures=[_step_figure(open_loop, "open-loop", "Open-loop step, forward then reverse (the report's Fig. 6)."),
                 _step_figure(uncalibrated, "open-loop-uncalibrated",
                              "Open-loop step on the uncalibrated lines: the steady-state offset."),
                 _step_figure(wheel_pid, "wheel-pid", "Wheel-speed PID step (the report's Fig. 8).")],
        metrics={"open_loop": open_loop.metrics.as_dict(), "open_loop_reverse": open_loop.reverse_metrics.as_dict(),
                 "open_loop_uncalibrated": uncalibrated.metrics.as_dict(),
                 "open_loop_uncalibrated_reverse": uncalibrated.reverse_metrics.as_dict(),
                 "wheel_pid": wheel_pid.metrics.as_dict(),
                 "veer_rad_s": {label: veer_rad_s(result, leg) for label, result, leg in legs}})


def step_metrics_document(result: StepResult) -> dict:
    """One step run's metrics: what ``botlab step --json`` prints.  A straight
    step's drift on the true pose (heading_change_deg, cross_track_m) is null
    where it is not known: a turn step, or a robot without ground truth."""
    out = result.metrics.as_dict()
    if result.reverse_metrics is not None:
        out["reverse"] = result.reverse_metrics.as_dict()
    if result.true_metrics is not None:
        out["truth"] = result.true_metrics.as_dict()
    drift = result.drift
    out["heading_change_deg"] = None if drift is None else math.degrees(drift.heading_change_rad)
    out["cross_track_m"] = None if drift is None else drift.cross_track_m
    return out


def _drift_sentence(result: StepResult) -> str:
    drift = result.drift
    if drift is None:
        return ""
    return (f" On the true pose the forward leg turned the robot by {math.degrees(drift.heading_change_rad):+.2f}° "
            f"and ended {100.0 * drift.cross_track_m:+.2f} cm left of the line it started on (heading change and "
            "cross-track offset; a straight step should leave both near 0).")


def step_section(result: StepResult, key: str = "step", title: str = "Step response") -> Section:
    """One step run (``botlab step``): its metrics, with the truth's where the
    robot has one, open loop's reverse leg, and its figure, as the lab draws them."""
    unit = "m/s" if result.quantity == "v" else "rad/s"
    truth = result.true_metrics is not None
    rows = [_metric_row(result.controller, f"{result.setpoint:.4g} {unit}", result.metrics, result.true_metrics)]
    if result.reverse_metrics is not None:
        row = _metric_row(f"{result.controller}, reverse", f"{-result.setpoint:.4g} {unit}", result.reverse_metrics)
        rows.append(row + [None, None] if truth else row)
    quantity = "forward speed" if result.quantity == "v" else "turn rate"
    legs = "forward then reverse, " if result.reverse_metrics is not None else ""
    figure = _step_figure(result, f"{result.controller}-{result.quantity}",
                          f"{result.controller} step of the {quantity} to {result.setpoint:.4g} {unit}, {legs}"
                          f"{result.duration_s:g} s on {result.terrain}.")
    return Section(key, title, paragraphs=[
        f"A step of the {quantity} to {result.setpoint:.4g} {unit} with the {result.controller} controller, held "
        f"{result.duration_s:g} s on {result.terrain}. Metrics on the robot's measured (encoder) velocity: rise "
        "time 10-90 %, overshoot, settling within 2 %, steady-state error over the last 20 % (set-point minus "
        "measured), IAE and ITAE" + ("; the true ones from the simulator's ground truth." if truth else ".")
        + _drift_sentence(result)],
        tables=[Table("Step metrics on the measured (encoder) body velocity"
                      + (", and the true overshoot and settling." if truth else "."),
                      METRIC_COLUMNS + (TRUTH_COLUMNS if truth else []), rows)],
        figures=[figure], metrics=step_metrics_document(result))


def frame_section(experiment: Experiment, results: list[StepResult]) -> Section:
    rows, figures, metrics = [], [], {}
    truth = all(r.true_metrics is not None for r in results)  # a link's robot has none
    for r in results:
        unit = "m/s" if r.quantity == "v" else "rad/s"
        rows.append(_metric_row(r.controller, f"{r.setpoint:.4g} {unit}", r.metrics, r.true_metrics))
        key = f"{r.controller}:{r.quantity}={r.setpoint:.4g}"
        metrics[key] = r.metrics.as_dict()
        if r.true_metrics is not None:
            metrics[key]["truth"] = r.true_metrics.as_dict()
        if r.controller == "frame-advanced":
            figures.append(_step_figure(r, f"{r.controller}-{r.quantity}-{len(figures)}",
                                        f"Frame-advanced step of {r.setpoint:.4g} {unit} for {r.duration_s:g} s "
                                        "(the report's Fig. 11-16)."))
    return Section(experiment.key, experiment.title, paragraphs=[
        "The simple frame controller (report Fig. 9) puts PIDs on the forward and turn velocity in front of the "
        "wheel PIDs; the advanced one (Fig. 10) adds feed-forward at both levels and integral saturation. "
        "Each runs the report's set-points: 0.25, 0.5 m/s for 2 s, 1 m/s for 1 s, and pi/8, pi/2, pi rad/s for 2 s "
        "(1 m/s is beyond what the motors reach: the drive scales the command to the wheels' limit). "
        "The encoders quantise the measured turn rate to about 0.056 rad/s per count per tick "
        "(8.5 mm/s of rim speed over the 0.15 m base at 50 Hz): at pi/8 rad/s that is 14 %, so the "
        "measured overshoot and settling of the small turn steps are quantisation; the true ones are beside them."],
        tables=[Table("Step metrics on the measured (encoder) body velocity"
                      + (", and the true overshoot and settling." if truth else "."),
                      METRIC_COLUMNS + (TRUTH_COLUMNS if truth else []), rows)],
        figures=figures, metrics=metrics)
