"""A run's time series as report sections: wheel speeds, duties, body velocity, the
odometry path, the IMU, and the step metrics of every step found.  Two sources
fill the same ``Traces``: a recorded MBot LCM log (``botlab.report.lcmlog``) and
a simulator run (``botlab sim --html``), in botlab's frames (the link's mirrored
right wheel undone by the caller).  A *step* is a change of a commanded value held
for at least ``MIN_HOLD_S`` with no other kind of command meanwhile; its metrics
are ``botlab step``'s.  docs/report.md, "A real robot's run"."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from botlab.metrics import step_metrics
from botlab.report.model import Figure, Section, Table
from botlab.report.numfmt import finite_or_none

__all__ = ["MIN_HOLD_S", "MIN_RESPONSE_SAMPLES", "MAX_STEP_FIGURES", "Step", "Trace", "Traces", "find_steps",
           "sim_sections", "sim_traces", "trace_sections"]

#: A commanded value must be held this long (s) to count as a step.
MIN_HOLD_S = 0.5
#: ... and the response must have this many samples in the hold.
MIN_RESPONSE_SAMPLES = 10
#: The page draws at most this many steps (the table lists every one).
MAX_STEP_FIGURES = 6
# Two commanded values closer than this are the same value re-sent.
_SAME = 1e-9

# What a command's columns steer, and how the page names them:
# command trace, column -> (response trace, column, quantity, unit)
_RESPONSES: dict[tuple[str, str], tuple[str, str, str, str]] = {
    ("body_command", "vx"): ("body", "vx", "forward speed", "m/s"),
    ("body_command", "wz"): ("body", "wz", "turn rate", "rad/s"),
    ("wheel_command", "left"): ("wheel_speed", "left", "left wheel speed", "m/s"),
    ("wheel_command", "right"): ("wheel_speed", "right", "right wheel speed", "m/s"),
}


@dataclass(frozen=True)
class Trace:
    """One stream: its sample times (s) and named columns of the same length."""

    t: np.ndarray
    columns: Mapping[str, np.ndarray]

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1:
            raise ValueError(f"a trace's times must be 1-D, got shape {t.shape}")
        columns = {name: np.asarray(v, dtype=float) for name, v in self.columns.items()}
        for name, values in columns.items():
            if values.shape != t.shape:
                raise ValueError(f"trace column {name!r} has {values.size} samples, its times {t.size}")
        order = np.argsort(t, kind="stable")  # a log's receive order is not always time order
        object.__setattr__(self, "t", t[order])
        object.__setattr__(self, "columns", {name: v[order] for name, v in columns.items()})

    def __len__(self) -> int:
        return int(self.t.size)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


@dataclass
class Traces:
    """The streams of one run; any may be missing (None).

    wheel_speed (left, right; m/s), wheel_setpoint (left, right; the drive's
    own set-points, drawn only), wheel_command (left, right; commanded wheel
    speeds: steps are found on them), duty (left, right; [-1, 1]),
    duty_command (left, right; commanded duties, drawn only), body (vx,
    wz: measured body velocity), body_command (vx, wz: commanded; steps),
    odometry (x, y, theta), truth (x, y: the simulator's), gyro (z; rad/s),
    imu_heading (yaw; rad).  walls: maze walls [x0, y0, x1, y1] for the path.
    """

    wheel_speed: Trace | None = None
    wheel_setpoint: Trace | None = None
    wheel_command: Trace | None = None
    duty: Trace | None = None
    duty_command: Trace | None = None
    body: Trace | None = None
    body_command: Trace | None = None
    odometry: Trace | None = None
    truth: Trace | None = None
    gyro: Trace | None = None
    imu_heading: Trace | None = None
    walls: list[list[float]] = field(default_factory=list)

    def get(self, name: str) -> Trace | None:
        trace = getattr(self, name)
        return trace if trace is not None and len(trace) else None


@dataclass(frozen=True)
class Step:
    """A held change of one commanded value, and its response's metrics."""

    command: str          # "body_command" or "wheel_command"
    column: str           # "vx", "wz", "left", "right"
    time_s: float         # when the new value was first commanded
    hold_s: float         # how long it was held
    initial: float        # the value before
    final: float          # the value held
    metrics: Any          # botlab.metrics.StepMetrics of the response

    @property
    def quantity(self) -> str:
        return _RESPONSES[(self.command, self.column)][2]

    @property
    def unit(self) -> str:
        return _RESPONSES[(self.command, self.column)][3]

    @property
    def channel(self) -> str:
        """The MBot command it was sent on, and which value of it."""
        name = {"body_command": "MBOT_VEL_CMD", "wheel_command": "MBOT_MOTOR_VEL_CMD"}[self.command]
        return f"{name} {self.column}"


def _changes(t: np.ndarray, values: np.ndarray, end_s: float) -> list[tuple[float, float, float, float]]:
    """(time, hold, before, after) of every change of a command stream; before
    its first sample the value is 0 (a robot that has not been commanded is stopped)."""
    out = []
    previous = 0.0
    starts = []
    for k in range(t.size):
        if abs(values[k] - previous) > _SAME * max(1.0, abs(previous)):
            starts.append((float(t[k]), previous, float(values[k])))
            previous = float(values[k])
    for i, (time_s, before, after) in enumerate(starts):
        until = starts[i + 1][0] if i + 1 < len(starts) else end_s
        out.append((time_s, until - time_s, before, after))
    return out


_COMMANDS = ("body_command", "wheel_command", "duty_command")


def _taken_over(traces: Traces, command: str, time_s: float, until_s: float) -> float:
    """When another kind of command first arrives after time_s (the board then
    drives by it), or until_s."""
    for other in _COMMANDS:
        trace = traces.get(other)
        if other == command or trace is None:
            continue
        later = trace.t[(trace.t > time_s) & (trace.t < until_s)]
        if later.size:
            until_s = float(later[0])
    return until_s


def find_steps(traces: Traces, min_hold_s: float = MIN_HOLD_S) -> list[Step]:
    """Every step of the commands in `traces` with the metrics of its response,
    in time order (module docstring)."""
    steps = []
    for (command, column), (response, rcolumn, _, _) in _RESPONSES.items():
        commands, measured = traces.get(command), traces.get(response)
        if commands is None or measured is None:
            continue
        end_s = float(max(commands.t[-1], measured.t[-1]))
        for time_s, hold_s, before, after in _changes(commands.t, commands[column], end_s):
            hold_s = _taken_over(traces, command, time_s, time_s + hold_s) - time_s
            if hold_s < min_hold_s:
                continue
            inside = (measured.t > time_s) & (measured.t <= time_s + hold_s)
            if np.count_nonzero(inside) < MIN_RESPONSE_SAMPLES:
                continue
            t = np.concatenate([[time_s], measured.t[inside]])
            y = np.concatenate([[0.0], measured[rcolumn][inside] - before])
            steps.append(Step(command, column, time_s, hold_s, before, after,
                              step_metrics(t, y, after - before)))
    return sorted(steps, key=lambda s: (s.time_s, s.command, s.column))


# ---------------------------------------------------------------- the sections

def _series(trace: Trace, column: str, label: str, axis: int = 0, style: str = "solid") -> dict:
    return {"label": label, "t": trace.t, "y": trace[column], "axis": axis, "style": style}


def _held(trace: Trace, column: str, label: str, end_s: float, axis: int = 0) -> dict:
    """A command as it acts: each value held until the next (drawn dashed)."""
    t = np.repeat(np.append(trace.t, max(end_s, float(trace.t[-1]))), 2)[1:-1]
    y = np.repeat(trace[column], 2)
    return {"label": label, "t": t, "y": y, "axis": axis, "style": "dashed"}


def _timeseries(name: str, caption: str, series: list[dict], ylabels: list[str]) -> Figure:
    t = series[0]["t"]
    return Figure(name, caption, "timeseries", {"t": t, "series": series, "ylabels": ylabels})


def _extent(trace: Trace, column: str) -> dict[str, float | None]:
    y = trace[column]
    return {"min": finite_or_none(float(np.min(y))), "max": finite_or_none(float(np.max(y))),
            "mean": finite_or_none(float(np.mean(y)))}


def _wheels_section(traces: Traces, key: str) -> Section | None:
    speed, duty = traces.get("wheel_speed"), traces.get("duty")
    if speed is None and duty is None:
        return None
    figures, metrics = [], {}
    if speed is not None:
        series = [_series(speed, "left", "left (measured)"), _series(speed, "right", "right (measured)")]
        setpoint, command = traces.get("wheel_setpoint"), traces.get("wheel_command")
        if setpoint is not None:
            series += [_series(setpoint, "left", "left (set-point)", style="dashed"),
                       _series(setpoint, "right", "right (set-point)", style="dashed")]
        if command is not None:
            end_s = float(speed.t[-1])
            series += [_held(command, "left", "left (commanded)", end_s),
                       _held(command, "right", "right (commanded)", end_s)]
        figures.append(_timeseries("wheel-speeds", "Wheel speeds (rim speed, each wheel's forward sense).",
                                   series, ["wheel speed (m/s)"]))
        metrics["wheel_speed_m_s"] = {side: _extent(speed, side) for side in ("left", "right")}
    if duty is not None:
        series = [_series(duty, "left", "left"), _series(duty, "right", "right")]
        command = traces.get("duty_command")
        if command is not None:
            end_s = float(duty.t[-1])
            series += [_held(command, "left", "left (commanded)", end_s),
                       _held(command, "right", "right (commanded)", end_s)]
        figures.append(_timeseries("duties", "Motor duties (each wheel's forward sense; 1 is full forward).",
                                   series, ["duty"]))
        metrics["duty"] = {side: _extent(duty, side) for side in ("left", "right")}
    return Section(key, "Wheels", paragraphs=[
        "Each wheel's speed and duty in its forward sense: positive drives the robot forward, so the MBot's "
        "mirrored right wheel reads positive when the robot drives forward (its raw values are negated)."],
        figures=figures, metrics=metrics)


def _motion_section(traces: Traces, key: str) -> Section | None:
    body, odometry, gyro = traces.get("body"), traces.get("odometry"), traces.get("gyro")
    if body is None and odometry is None and gyro is None:
        return None
    figures, metrics = [], {}
    if body is not None:
        series = [_series(body, "vx", "v (measured)"), _series(body, "wz", "w (measured)", axis=1)]
        command = traces.get("body_command")
        if command is not None:
            end_s = float(body.t[-1])
            series += [_held(command, "vx", "v (commanded)", end_s),
                       _held(command, "wz", "w (commanded)", end_s, axis=1)]
        figures.append(_timeseries("body-velocity", "Body velocity: forward speed v and turn rate w, measured "
                                   "by the firmware from the encoders, and the commands.", series,
                                   ["forward speed (m/s)", "turn rate (rad/s)"]))
        metrics["forward_speed_m_s"] = _extent(body, "vx")
        metrics["turn_rate_rad_s"] = _extent(body, "wz")
    if odometry is not None:
        paths = []
        truth = traces.get("truth")
        if truth is not None:
            paths.append({"label": "truth", "x": truth["x"], "y": truth["y"]})
        paths.append({"label": "odometry", "x": odometry["x"], "y": odometry["y"],
                      "style": "dashed" if truth is not None else "solid"})
        markers = [{"label": "start", "x": float(odometry["x"][0]), "y": float(odometry["y"][0]), "marker": "o"},
                   {"label": "end", "x": float(odometry["x"][-1]), "y": float(odometry["y"][-1]), "marker": "s"}]
        data: dict[str, Any] = {"paths": paths, "markers": markers}
        if traces.walls:
            data["walls"] = [list(map(float, w)) for w in traces.walls]
        figures.append(Figure("path", "The path by odometry" + (" and the true one" if truth is not None else "")
                              + ", x forward and y left of the start.", "xy", data))
        step = np.hypot(np.diff(odometry["x"]), np.diff(odometry["y"]))
        metrics["odometry"] = {"distance_m": float(np.sum(step)), "end_x_m": float(odometry["x"][-1]),
                               "end_y_m": float(odometry["y"][-1]), "end_theta_rad": float(odometry["theta"][-1])}
    if gyro is not None:
        series = [_series(gyro, "z", "gyro z")]
        if body is not None:
            series.append(_series(body, "wz", "w from the encoders", style="dashed"))
        axes = ["turn rate (rad/s)"]
        heading = traces.get("imu_heading")
        if heading is not None:
            series.append(_series(heading, "yaw", "IMU heading", axis=1))
            axes.append("heading (rad)")
        figures.append(_timeseries("imu", "The IMU: the z gyro against the encoders' turn rate"
                                   + (", and the board's IMU heading." if heading is not None else "."),
                                   series, axes))
        metrics["gyro_z_rad_s"] = _extent(gyro, "z")
    return Section(key, "Motion", paragraphs=[
        "Body velocity, the path and the IMU. v is positive forward, w and the heading counter-clockwise."],
        figures=figures, metrics=metrics)


STEP_COLUMNS = ["step", "commanded", "at (s)", "held (s)", "from", "to", "rise time (s)", "overshoot (%)",
                "settling time (s)", "steady-state error (set-point unit)", "IAE", "ITAE"]


def _step_figure(traces: Traces, step: Step, index: int) -> Figure:
    response, rcolumn, quantity, unit = _RESPONSES[(step.command, step.column)]
    measured = traces.get(response)
    lead = min(0.2, step.time_s)  # a little of the time before the change
    keep = (measured.t >= step.time_s - lead) & (measured.t <= step.time_s + step.hold_s)
    t = measured.t[keep] - step.time_s
    setpoint = np.where(t >= 0.0, step.final, step.initial)
    return Figure(f"step-{index}", f"Step {index}: {quantity} from {step.initial:.4g} to {step.final:.4g} {unit} "
                  f"at {step.time_s:.3f} s, held {step.hold_s:.2f} s.", "timeseries",
                  {"t": t, "xlabel": "time from the step (s)", "ylabels": [f"{quantity} ({unit})"],
                   "series": [{"label": "commanded", "y": setpoint, "style": "dashed"},
                              {"label": "measured", "y": measured[rcolumn][keep]}]})


def _steps_section(traces: Traces, key: str, steps: Sequence[Step]) -> Section | None:
    has_commands = traces.get("body_command") is not None or traces.get("wheel_command") is not None
    if not has_commands:
        return None
    hold = f"{MIN_HOLD_S:g} s"
    paragraph = (f"A step is a commanded value (MBOT_VEL_CMD's v or w, a wheel of MBOT_MOTOR_VEL_CMD) that changes "
                 f"and is then held for at least {hold}; its metrics are the measured response's from the change "
                 "to the next change, relative to the value before: rise time 10-90 %, overshoot, settling within "
                 "2 %, steady-state error over the last 20 % (set-point minus measured), IAE and ITAE.")
    if not steps:
        return Section(key, "Steps", paragraphs=[paragraph, "No command in this run was held long enough to be "
                                                 "a step."], metrics={"count": 0})
    rows, metrics = [], {"count": len(steps)}
    for i, s in enumerate(steps, start=1):
        m = s.metrics
        rows.append([i, f"{s.quantity} ({s.unit})", s.time_s, s.hold_s, s.initial, s.final,
                     *(finite_or_none(v) for v in (m.rise_time_s, m.overshoot_pct, m.settling_time_s,
                                                   m.steady_state_error, m.iae, m.itae))])
        metrics[f"step_{i}"] = {"command": s.channel, "quantity": s.quantity, "unit": s.unit, "time_s": s.time_s,
                                "hold_s": s.hold_s, "from": s.initial, "to": s.final, **m.as_dict()}
    figures = [_step_figure(traces, s, i) for i, s in enumerate(steps[:MAX_STEP_FIGURES], start=1)]
    if len(steps) > MAX_STEP_FIGURES:
        paragraph += f" The first {MAX_STEP_FIGURES} of the {len(steps)} steps are drawn."
    return Section(key, "Steps", paragraphs=[paragraph],
                   tables=[Table("The steps found, and the metrics of each response.", STEP_COLUMNS, rows,
                                 notes="A dash: undefined (for example a response that never settled).")],
                   figures=figures, metrics=metrics)


def trace_sections(traces: Traces, prefix: str = "") -> list[Section]:
    """The sections of `traces` that have data: wheels, motion, steps (keys
    prefixed with `prefix`)."""
    steps = find_steps(traces)
    sections = [_wheels_section(traces, f"{prefix}wheels"), _motion_section(traces, f"{prefix}motion"),
                _steps_section(traces, f"{prefix}steps", steps)]
    return [s for s in sections if s is not None]


def _trace(t: Iterable[float], **columns: Iterable[float]) -> Trace:
    return Trace(np.asarray(list(t), dtype=float), {k: np.asarray(list(v), dtype=float) for k, v in columns.items()})


def sim_traces(log, vx_m_s: float, wz_rad_s: float, walls: Sequence[Sequence[float]] = ()) -> Traces:
    """The traces of a simulator run (a ``SimLog``) that held the body command
    (vx, wz) from time 0, as ``botlab sim`` does."""
    t = log.time_s
    has_truth = "x_m" in log.columns
    return Traces(
        wheel_speed=Trace(t, {"left": log.measured_left_m_s, "right": log.measured_right_m_s}),
        wheel_setpoint=Trace(t, {"left": log.setpoint_left_m_s, "right": log.setpoint_right_m_s}),
        duty=Trace(t, {"left": log.duty_left, "right": log.duty_right}),
        body=Trace(t, {"vx": log.measured_v_m_s, "wz": log.measured_w_rad_s}),
        body_command=_trace([0.0, float(t[-1])], vx=[vx_m_s] * 2, wz=[wz_rad_s] * 2),
        odometry=Trace(t, {"x": log.odo_x_m, "y": log.odo_y_m, "theta": log.odo_heading_rad}),
        truth=Trace(t, {"x": log.x_m, "y": log.y_m}) if has_truth else None,
        gyro=Trace(t, {"z": log.gyro_z_rad_s}),
        walls=[list(map(float, w)) for w in walls],
    )


def sim_sections(log, result: Mapping[str, Any], walls: Sequence[Sequence[float]] = ()) -> list[Section]:
    """``botlab sim --html``: the run (its end poses, the command's JSON as the
    metrics), then the trace sections of its log."""
    true_pose, odometry_pose = result["true_pose"], result["odometry_pose"]
    run = Section("run", "Simulator run", paragraphs=[
        f"{result['robot']} held vx {result['vx_m_s']:g} m/s, wz {result['wz_rad_s']:g} rad/s "
        f"({result['mode']}) for {result['duration_s']:g} s of simulated time, seed {result['seed']}: "
        f"{result['rows']} control ticks. The true pose is the simulator's, the odometry pose the firmware's."],
        tables=[Table("The pose at the end of the run.", ["pose", "x (m)", "y (m)", "heading (rad)"],
                      [["true", *true_pose], ["odometry", *odometry_pose]],
                      notes=f"Odometry against truth: {result['odometry_error_m']:.4g} m; collisions: "
                            f"{result['collisions']}; battery at the end: {result['battery_v']:.4g} V.")],
        metrics=dict(result))
    traces = sim_traces(log, float(result["vx_m_s"]), float(result["wz_rad_s"]), walls)
    return [run, *trace_sections(traces)]
