"""A run's time series as report sections: wheel speeds, duties, body velocity, the
odometry path, the IMU, and the step metrics of every step found.  Two sources
fill the same ``Traces``: a recorded MBot LCM log (``botlab.report.lcmlog``) and
a simulator run (``botlab sim --html``), in botlab's frames (the link's mirrored
right wheel undone by the caller).  A *step* is a change of a commanded value held
for at least ``MIN_HOLD_S`` with no other kind of command meanwhile; its metrics
are ``botlab step``'s over the first ``MAX_STEP_WINDOW_S`` of the hold.  ``find_steps``
takes whole traces, ``StepStream`` the same traces a stretch at a time (a long log,
in bounded memory).  docs/report.md, "A real robot's run" and "A long log"."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field, replace
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from botlab.metrics import step_metrics
from botlab.report.model import Figure, Section, Table
from botlab.report.numfmt import finite_or_none

__all__ = ["MAX_STEP_WINDOW_S", "MIN_HOLD_S", "MIN_RESPONSE_SAMPLES", "MAX_STEP_FIGURES", "STEP_LEAD_S", "Step",
           "StepStream", "Trace", "Traces", "find_steps", "sim_sections", "sim_traces", "trace_sections"]

#: A commanded value must be held this long (s) to count as a step.
MIN_HOLD_S = 0.5
#: ... and the response must have this many samples in the hold.
MIN_RESPONSE_SAMPLES = 10
#: A step's metrics are of the first this many seconds of its hold (all of it
#: when shorter): what a streamed log holds of a step is then bounded by the
#: response's rate, not by how long the command was held.
MAX_STEP_WINDOW_S = 30.0
#: The page draws at most this many steps (the table lists every one).
MAX_STEP_FIGURES = 6
#: A step's figure starts this long (s) before the change, or at time 0.
STEP_LEAD_S = 0.2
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

    # What the sections read of a trace (a streamed log's traces answer the same: botlab.report.lcmlog)
    @property
    def end_s(self) -> float:
        return float(self.t[-1])

    def first(self, column: str) -> float:
        return float(self.columns[column][0])

    def last(self, column: str) -> float:
        return float(self.columns[column][-1])

    def drawn(self, column: str) -> tuple[np.ndarray, np.ndarray]:
        """(t, y) that a figure draws of the column: every sample."""
        return self.t, self.columns[column]

    def drawn_held(self, column: str, end_s: float) -> tuple[np.ndarray, np.ndarray]:
        """A command as it acts: each value held until the next, the last until end_s."""
        t = np.repeat(np.append(self.t, max(end_s, float(self.t[-1]))), 2)[1:-1]
        return t, np.repeat(self.columns[column], 2)

    def drawn_path(self, x: str, y: str) -> tuple[np.ndarray, np.ndarray]:
        return self.columns[x], self.columns[y]

    def path_length(self, x: str, y: str) -> float:
        return float(np.sum(np.hypot(np.diff(self.columns[x]), np.diff(self.columns[y]))))

    def extent(self, column: str) -> dict[str, float | None]:
        y = self.columns[column]
        return {"min": finite_or_none(float(np.min(y))), "max": finite_or_none(float(np.max(y))),
                "mean": finite_or_none(float(np.mean(y)))}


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
    metrics: Any          # botlab.metrics.StepMetrics of the response over window_s
    window_s: float       # the analysis window: the first min(hold_s, MAX_STEP_WINDOW_S) of the hold
    # the response (t, y) from STEP_LEAD_S before the change to the window's end, for its figure
    # (StepStream keeps it for the first MAX_STEP_FIGURES steps; None: read from the traces)
    samples: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False, repr=False)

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
    in time order (module docstring); whole traces (StepStream: a stretch at a time)."""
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
            window_s = min(hold_s, MAX_STEP_WINDOW_S)
            inside = (measured.t > time_s) & (measured.t <= time_s + window_s)
            if np.count_nonzero(inside) < MIN_RESPONSE_SAMPLES:
                continue
            t = np.concatenate([[time_s], measured.t[inside]])
            y = np.concatenate([[0.0], measured[rcolumn][inside] - before])
            steps.append(Step(command, column, time_s, hold_s, before, after,
                              step_metrics(t, y, after - before), window_s))
    return sorted(steps, key=_step_order)


def _step_order(step: Step) -> tuple:
    return (step.time_s, step.command, step.column)


@dataclass
class _Candidate:
    """A change of one command value that may turn out a step (StepStream)."""

    pair: tuple[str, str]
    time_s: float
    before: float
    after: float
    lead_s: float                     # time_s - the figure's lead: the earliest sample kept
    cap_s: float                      # time_s + MAX_STEP_WINDOW_S: the latest sample it can need
    limit_s: float | None = None      # once the next change came: time_s + (that time - time_s), as find_steps
    other_s: float = math.inf         # the first sample of another kind of command after time_s
    parts: list = field(default_factory=list)   # (t, y) of the response between lead_s and the end it can need
    new: bool = True                  # opened in the stretch being fed: also reads the previous stretch's tail

    def needs_until(self) -> float:
        if self.limit_s is None:
            return self.cap_s
        # the window's end, time_s + min(hold, MAX), rounds at most a few ulps past limit_s
        return min(self.cap_s, self.limit_s + 8.0 * float(np.spacing(abs(self.limit_s))))


class StepStream:
    """find_steps over traces fed a stretch at a time (``feed``), then ``steps()``:
    the same steps with the same metrics, holding per step at most its analysis
    window of the response (MAX_STEP_WINDOW_S, plus STEP_LEAD_S for the first
    MAX_STEP_FIGURES steps' figures), not the traces.  A stretch maps a trace's
    name to (t, {column: values}); every stretch's samples are no earlier than
    any of the stretches before (a log read in file order, its time made
    non-decreasing)."""

    def __init__(self, min_hold_s: float = MIN_HOLD_S) -> None:
        self.min_hold_s = min_hold_s
        self.window_s = MAX_STEP_WINDOW_S
        self.previous = {pair: 0.0 for pair in _RESPONSES}   # each value's last change (0 before any)
        self.pending: dict[tuple[str, str], _Candidate] = {}
        self.closing: list[_Candidate] = []                  # the next change came; waiting for time to pass
        self.tail: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]] = {}   # each response's last STEP_LEAD_S
        self.last_s: dict[str, float] = {}                   # each trace's latest sample
        self.now_s = -math.inf                               # the latest sample of any trace: later ones are >=
        self._steps: list[Step] = []
        self._order: list[tuple] = []

    def feed(self, stretch: Mapping[str, tuple[np.ndarray, Mapping[str, np.ndarray]]]) -> None:
        stretch = {name: trace for name, trace in stretch.items() if len(trace[0])}
        for (command, column) in _RESPONSES:
            if command in stretch:
                self._changes(command, column, *stretch[command])
        candidates = [*self.pending.values(), *self.closing]
        for candidate in candidates:
            if candidate.other_s == math.inf:
                for other in _COMMANDS:
                    if other != candidate.pair[0] and other in stretch:
                        t = stretch[other][0]
                        k = int(np.searchsorted(t, candidate.time_s, side="right"))
                        if k < t.size:  # the first after time_s: a later one cannot come earlier
                            candidate.other_s = min(candidate.other_s, float(t[k]))
        for candidate in candidates:
            response, rcolumn = _RESPONSES[candidate.pair][:2]
            hi = candidate.needs_until()
            sources = [self.tail.get(response)] if candidate.new else []
            sources.append(stretch.get(response))
            for source in sources:
                if source is None:
                    continue
                t = source[0]
                a, b = np.searchsorted(t, candidate.lead_s, side="left"), np.searchsorted(t, hi, side="right")
                if b > a:
                    candidate.parts.append((t[a:b], source[1][rcolumn][a:b]))
            candidate.new = False
        for name, (t, columns) in stretch.items():
            self.last_s[name] = float(t[-1])
            self.now_s = max(self.now_s, float(t[-1]))
        for response in {r for r, _, _, _ in _RESPONSES.values()}:
            if response in stretch:  # what a step opened in the next stretch can need from before it
                t, columns = stretch[response]
                old = self.tail.get(response)
                if old is not None:
                    t = np.concatenate([old[0], t])
                    columns = {c: np.concatenate([old[1][c], v]) for c, v in columns.items()}
                k = np.searchsorted(t, self.now_s - STEP_LEAD_S, side="left")
                self.tail[response] = (t[k:].copy(), {c: v[k:].copy() for c, v in columns.items()})
        self._settle()

    def _changes(self, command: str, column: str, t: np.ndarray, columns: Mapping[str, np.ndarray]) -> None:
        pair, values = (command, column), columns[column]
        previous = self.previous[pair]
        if np.all(np.abs(values - previous) <= _SAME * max(1.0, abs(previous))):
            return  # re-sent, not changed (the usual stretch; commands are few, so the loop below is rare)
        for k in range(t.size):
            if abs(values[k] - previous) > _SAME * max(1.0, abs(previous)):
                time_s = float(t[k])
                if pair in self.pending:
                    self._close(self.pending.pop(pair), time_s)
                self.pending[pair] = _Candidate(pair, time_s, previous, float(values[k]),
                                                time_s - min(STEP_LEAD_S, time_s), time_s + self.window_s)
                previous = float(values[k])
        self.previous[pair] = previous

    def _close(self, candidate: _Candidate, until_s: float) -> None:
        candidate.limit_s = candidate.time_s + (until_s - candidate.time_s)
        self.closing.append(candidate)

    def _settle(self, final: bool = False) -> None:
        """Turns into steps (or drops) the candidates that no later sample can change."""
        waiting = []
        for candidate in self.closing:
            if not (final or candidate.limit_s < self.now_s):
                waiting.append(candidate)
                continue
            until = candidate.other_s if candidate.other_s < candidate.limit_s else candidate.limit_s
            hold_s = until - candidate.time_s
            window_s = min(hold_s, self.window_s)
            if not (final or candidate.time_s + window_s < self.now_s):
                waiting.append(candidate)
                continue
            if hold_s >= self.min_hold_s:
                self._step(candidate, hold_s, window_s)
        self.closing = waiting

    def _step(self, candidate: _Candidate, hold_s: float, window_s: float) -> None:
        parts = candidate.parts
        t = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0)
        y = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0)
        time_s, end_s = candidate.time_s, candidate.time_s + window_s
        inside = (t > time_s) & (t <= end_s)
        if np.count_nonzero(inside) < MIN_RESPONSE_SAMPLES:
            return
        metrics = step_metrics(np.concatenate([[time_s], t[inside]]),
                               np.concatenate([[0.0], y[inside] - candidate.before]),
                               candidate.after - candidate.before)
        keep = (t >= candidate.lead_s) & (t <= end_s)
        step = Step(*candidate.pair, time_s, hold_s, candidate.before, candidate.after, metrics, window_s,
                    samples=(t[keep], y[keep]))
        key = _step_order(step)
        at = bisect.bisect_right(self._order, key)
        if at >= MAX_STEP_FIGURES:
            step = replace(step, samples=None)
        self._order.insert(at, key)
        self._steps.insert(at, step)
        if len(self._steps) > MAX_STEP_FIGURES and self._steps[MAX_STEP_FIGURES].samples is not None:
            self._steps[MAX_STEP_FIGURES] = replace(self._steps[MAX_STEP_FIGURES], samples=None)

    def steps(self) -> list[Step]:
        """Every step, in time order: the stream has ended (a last hold ends at the
        later of its command's and its response's last samples, as find_steps)."""
        for pair, candidate in list(self.pending.items()):
            response = _RESPONSES[pair][0]
            end_s = max(self.last_s.get(pair[0], -math.inf), self.last_s.get(response, -math.inf))
            self._close(candidate, end_s)
        self.pending = {}
        self._settle(final=True)
        return list(self._steps)


# ---------------------------------------------------------------- the sections

# The sections read a trace only through end_s, first, last, drawn, drawn_held,
# drawn_path, path_length and extent (Trace's methods), so that a streamed log's
# traces, which hold no samples but what their figures draw, build the same sections.

def _series(trace: Trace, column: str, label: str, axis: int = 0, style: str = "solid") -> dict:
    t, y = trace.drawn(column)
    return {"label": label, "t": t, "y": y, "axis": axis, "style": style}


def _held(trace: Trace, column: str, label: str, end_s: float, axis: int = 0) -> dict:
    """A command as it acts: each value held until the next (drawn dashed)."""
    t, y = trace.drawn_held(column, end_s)
    return {"label": label, "t": t, "y": y, "axis": axis, "style": "dashed"}


def _timeseries(name: str, caption: str, series: list[dict], ylabels: list[str]) -> Figure:
    t = series[0]["t"]
    return Figure(name, caption, "timeseries", {"t": t, "series": series, "ylabels": ylabels})


def _extent(trace: Trace, column: str) -> dict[str, float | None]:
    return trace.extent(column)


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
            end_s = speed.end_s
            series += [_held(command, "left", "left (commanded)", end_s),
                       _held(command, "right", "right (commanded)", end_s)]
        figures.append(_timeseries("wheel-speeds", "Wheel speeds (rim speed, each wheel's forward sense).",
                                   series, ["wheel speed (m/s)"]))
        metrics["wheel_speed_m_s"] = {side: _extent(speed, side) for side in ("left", "right")}
    if duty is not None:
        series = [_series(duty, "left", "left"), _series(duty, "right", "right")]
        command = traces.get("duty_command")
        if command is not None:
            end_s = duty.end_s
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
            end_s = body.end_s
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
            x, y = truth.drawn_path("x", "y")
            paths.append({"label": "truth", "x": x, "y": y})
        x, y = odometry.drawn_path("x", "y")
        paths.append({"label": "odometry", "x": x, "y": y, "style": "dashed" if truth is not None else "solid"})
        markers = [{"label": "start", "x": odometry.first("x"), "y": odometry.first("y"), "marker": "o"},
                   {"label": "end", "x": odometry.last("x"), "y": odometry.last("y"), "marker": "s"}]
        data: dict[str, Any] = {"paths": paths, "markers": markers}
        if traces.walls:
            data["walls"] = [list(map(float, w)) for w in traces.walls]
        figures.append(Figure("path", "The path by odometry" + (" and the true one" if truth is not None else "")
                              + ", x forward and y left of the start.", "xy", data))
        metrics["odometry"] = {"distance_m": odometry.path_length("x", "y"), "end_x_m": odometry.last("x"),
                               "end_y_m": odometry.last("y"), "end_theta_rad": odometry.last("theta")}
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
    if step.samples is not None:  # kept by StepStream
        t, y = step.samples
    else:
        measured = traces.get(response)
        lead = min(STEP_LEAD_S, step.time_s)  # a little of the time before the change
        keep = (measured.t >= step.time_s - lead) & (measured.t <= step.time_s + step.window_s)
        t, y = measured.t[keep], measured[rcolumn][keep]
    t = t - step.time_s
    setpoint = np.where(t >= 0.0, step.final, step.initial)
    shown = "" if step.window_s >= step.hold_s else f" (the first {step.window_s:g} s drawn)"
    return Figure(f"step-{index}", f"Step {index}: {quantity} from {step.initial:.4g} to {step.final:.4g} {unit} "
                  f"at {step.time_s:.3f} s, held {step.hold_s:.2f} s{shown}.", "timeseries",
                  {"t": t, "xlabel": "time from the step (s)", "ylabels": [f"{quantity} ({unit})"],
                   "series": [{"label": "commanded", "y": setpoint, "style": "dashed"},
                              {"label": "measured", "y": y}]})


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
                                "hold_s": s.hold_s, "window_s": s.window_s, "from": s.initial, "to": s.final,
                                **m.as_dict()}
    figures = [_step_figure(traces, s, i) for i, s in enumerate(steps[:MAX_STEP_FIGURES], start=1)]
    if len(steps) > MAX_STEP_FIGURES:
        paragraph += f" The first {MAX_STEP_FIGURES} of the {len(steps)} steps are drawn."
    longer = [i for i, s in enumerate(steps, start=1) if s.window_s < s.hold_s]
    if longer:
        named = ", ".join(map(str, longer[:10])) + (f" and {len(longer) - 10} more" if len(longer) > 10 else "")
        paragraph += (f" Step{'s' if len(longer) > 1 else ''} {named} {'were' if len(longer) > 1 else 'was'} held "
                      f"longer than {MAX_STEP_WINDOW_S:g} s: {'their' if len(longer) > 1 else 'its'} metrics are of "
                      f"the first {MAX_STEP_WINDOW_S:g} s of the hold.")
    return Section(key, "Steps", paragraphs=[paragraph],
                   tables=[Table("The steps found, and the metrics of each response.", STEP_COLUMNS, rows,
                                 notes="A dash: undefined (for example a response that never settled).")],
                   figures=figures, metrics=metrics)


def trace_sections(traces: Traces, prefix: str = "", steps: Sequence[Step] | None = None) -> list[Section]:
    """The sections of `traces` that have data: wheels, motion, steps (keys
    prefixed with `prefix`); steps: found already (StepStream), else find_steps."""
    steps = find_steps(traces) if steps is None else steps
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
