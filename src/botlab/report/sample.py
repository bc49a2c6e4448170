"""A synthetic run with every figure kind: an example for experiment authors,
and the fixture of the report's tests.  Its numbers are made up (closed-form
curves), not simulated; nothing here runs an experiment.
"""

from __future__ import annotations

from datetime import datetime, timezone

import numpy as np

from botlab.report.model import Figure, RunData, Section, Table, new_meta
from botlab.robot.profile import resolve_profile_path

__all__ = ["sample_run", "SAMPLE_DATE"]

SAMPLE_DATE = datetime(2024, 5, 1, 12, 0, 0, tzinfo=timezone.utc)


def _calibration_section() -> Section:
    speed = np.linspace(0.1, 0.55, 10)
    lines = {"forward": (1.449, 0.0922), "reverse": (1.5149, -0.0924)}
    points, fitted = [], []
    for direction, (slope, intercept) in lines.items():
        sign = 1.0 if direction == "forward" else -1.0
        s = sign * speed
        points.append({"label": f"{direction} (measured)", "speed": s, "duty": slope * s + intercept})
        fitted.append({"label": f"{direction} fit", "slope": slope, "intercept": intercept,
                       "speed_min": float(min(s)), "speed_max": float(max(s))})
    table = Table("Left wheel calibration lines, duty = slope * speed + intercept.",
                  ["direction", "slope (duty s/m)", "intercept (duty)", "R\u00b2"],
                  [["forward", 1.449, 0.0922, 0.99931], ["reverse", 1.5149, -0.0924, 0.99874]])
    return Section("calibrate", "Wheel calibration", "done",
                   ["Duty against rim speed for the left wheel; each direction gets its own line."],
                   [table], [Figure("left", "Left wheel: duty against rim speed.", "calibration",
                                    {"points": points, "lines": fitted})],
                   {"left": {"forward": {"slope": 1.449, "intercept": 0.0922, "r2": 0.99931}}})


def _step_section() -> Section:
    t = np.arange(0, 101) * 0.02
    setpoint = np.full_like(t, 0.5)
    wheel_pid = 0.5 * (1.0 - np.exp(-t / 0.08))
    open_loop = 0.45 * (1.0 - np.exp(-t / 0.08))
    duty = 0.15 * np.exp(-t / 0.3) + 0.8
    data = {"t": t, "xlabel": "time (s)", "ylabels": ["wheel speed (m/s)", "duty"],
            "series": [{"label": "set-point", "y": setpoint, "style": "dashed"},
                       {"label": "wheel PID", "y": wheel_pid}, {"label": "open loop", "y": open_loop},
                       {"label": "duty (wheel PID)", "y": duty, "axis": 1}]}
    table = Table("Step response to 0.5 m/s.", ["controller", "rise time (s)", "overshoot (%)",
                                                 "settling time (s)"],
                  [["open loop", 0.1758, 0.0, None], ["wheel PID", 0.1758, 0.0, 0.3129]],
                  notes="A dash means the response never settled within 2 %.")
    return Section("step", "Wheel-speed step", "done", ["Set-point 0.5 m/s for 2 s."], [table],
                   [Figure("wheel_speed", "Wheel speed and duty during a 0.5 m/s step.", "timeseries", data)],
                   {"rise_time_s": 0.1758, "overshoot_pct": 0.0, "settling_time_s": None})


def _square_section() -> Section:
    s = np.linspace(0.0, 4.0, 200)
    side, u = np.floor(s).clip(0, 3), s - np.floor(s).clip(0, 3)
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    idx = side.astype(int)
    truth = corners[idx] + (corners[idx + 1] - corners[idx]) * u[:, None]
    drift = truth + 0.03 * s[:, None] * np.array([0.2, 0.5])
    data = {"paths": [{"label": "truth", "x": truth[:, 0], "y": truth[:, 1]},
                      {"label": "odometry", "x": drift[:, 0], "y": drift[:, 1], "style": "dashed"}],
            "walls": [[-0.4, -0.4, 1.4, -0.3], [-0.4, 1.3, 1.4, 1.4]],
            "markers": [{"label": "start", "x": 0.0, "y": 0.0, "marker": "o"},
                        {"label": "end (odometry)", "x": float(drift[-1, 0]), "y": float(drift[-1, 1]),
                         "marker": "x"}],
            "equal": True}
    return Section("square", "1 m square", "done", ["True and estimated path around a 1 m square."], [],
                   [Figure("path", "True path and odometry around the square.", "xy", data)],
                   {"true_end_position_error_m": 0.0, "odometry_vs_truth_position_error_m": 0.1293})


def _umbmark_section() -> Section:
    rng = np.random.default_rng(1)
    cw = rng.normal([0.05, -0.03], 0.01, size=(5, 2))
    ccw = rng.normal([-0.04, -0.06], 0.01, size=(5, 2))
    scatter = {"groups": [{"label": "clockwise", "x": cw[:, 0], "y": cw[:, 1], "marker": "o"},
                          {"label": "counter-clockwise", "x": ccw[:, 0], "y": ccw[:, 1], "marker": "s"}],
               "xlabel": "end x error (m)", "ylabel": "end y error (m)", "equal": True}
    bars = {"categories": ["before", "after"],
            "groups": [{"label": "clockwise", "values": [0.058, 0.012]},
                       {"label": "counter-clockwise", "values": [0.072, None]}],
            "ylabel": "centre-of-gravity error (m)"}
    return Section("umbmark", "UMBmark", "done", ["Five runs each way around a 1 m square."], [],
                   [Figure("clouds", "End-position errors of the clockwise and counter-clockwise runs.",
                           "scatter", scatter),
                    Figure("emax", "Systematic error before and after correction.", "bars", bars)],
                   {"e_d": 1.0021, "e_b": 0.9874})


def sample_run() -> RunData:
    meta = new_meta("mbot-105", resolve_profile_path("mbot-105"), seed=1,
                    command_line=["botlab", "lab", "--robot", "mbot-105", "--out", "report"],
                    durations_s={"calibrate": 4.21, "step": 1.5, "square": 2.75, "umbmark": 9.0},
                    now=SAMPLE_DATE)
    return RunData(meta, [_calibration_section(), _step_section(), _square_section(), _umbmark_section(),
                          Section.not_built("maze", "Maze drive", "It arrives with `botlab maze`.")])
