"""A calibration line fitted below the quality a sweep gives is refused, never
written (calibration.fit.MIN_R2; docs/calibration.md, "Fit quality").

The bad sweep is made the way the link once made one: the left wheel's counts
in the reverse sweep read at a rate that changes from one duty step to the next
(a host that dropped the lost frames' time: issue 18 fitted that line with r2
0.728).  Everything else is the simulator's."""

from __future__ import annotations

import json

import numpy as np
import pytest

from botlab.calibration.fit import MIN_R2, fit_line
from botlab.experiments.calibrate.run import PoorFit, run_calibration
from botlab.robot.profile import load_profile
from botlab.robot.protocol import Telemetry
from botlab.sim.robot import sim_robot_factory

PROFILE = load_profile("mbot-105")
# the rate the left wheel's counts are read at, step after step of the reverse sweep
SCALES = (0.55, 1.6, 0.8, 1.35, 0.6, 1.5)


class _MiscountingRobot:
    """A simulated robot whose left encoder, driven in reverse, is read at a
    rate that changes with each advance (each duty step of the sweep)."""

    def __init__(self, inner) -> None:
        self._inner = inner
        self._reverse = False
        self._advances = 0

    def __getattr__(self, name):
        return getattr(self._inner, name)

    def command(self, command) -> None:
        self._reverse = command.mode == "pwm" and command.duty_left < 0.0
        self._inner.command(command)

    def advance(self, duration_s: float) -> Telemetry:
        log = self._inner.advance(duration_s)
        if not self._reverse:
            return log
        self._advances += 1
        columns = dict(log.columns)
        counts = columns["count_left"]
        scale = SCALES[self._advances % len(SCALES)]
        columns["count_left"] = np.round(counts[0] + (counts - counts[0]) * scale)
        return Telemetry(columns)


def _miscounting_factory(profile):
    make = sim_robot_factory(profile)
    return lambda firmware, **options: _MiscountingRobot(make(firmware, **options))


def test_a_sweeps_line_is_far_above_the_bound_and_a_broken_one_below():
    speed = np.linspace(0.05, 0.6, 19)
    good = fit_line(speed, 1.5 * speed + 0.09 + np.random.default_rng(1).normal(0.0, 0.0005, speed.size))
    assert good.r2 > 0.9999 and not good.poor
    # the residual RMS at the bound: sqrt((1 - MIN_R2) * var(duty)), 0.027 duty on a 0.1-1 sweep
    duty = np.linspace(0.1, 1.0, 19)
    assert np.sqrt((1 - MIN_R2) * np.var(duty)) == pytest.approx(0.027, abs=0.001)
    broken = fit_line(speed, 1.5 * speed + 0.09 + np.random.default_rng(1).normal(0.0, 0.1, speed.size))
    assert broken.poor


def test_a_simulated_calibration_passes_the_bound():
    run = run_calibration(sim_robot_factory(PROFILE), PROFILE, seed=3)
    assert min(run.calibration.lines[s][d].r2 for s in ("left", "right") for d in ("forward", "reverse")) > 0.9999


def test_a_poor_line_is_refused_naming_its_wheel_direction_and_r2():
    with pytest.raises(PoorFit, match=r"calibration refused, nothing written: left reverse: r2 0\.\d{4} ") as refused:
        run_calibration(_miscounting_factory(PROFILE), PROFILE, seed=1)
    lines = refused.value.run.calibration.lines
    assert lines["left"]["reverse"].r2 < MIN_R2
    assert "right" not in str(refused.value).split("; a sweep")[0]  # the good lines are not named
    assert all(lines[s][d].r2 > 0.9999 for s, d in (("left", "forward"), ("right", "forward"), ("right", "reverse")))


def test_calibrate_refuses_a_poor_line_with_status_1_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from botlab.cli import app
    from botlab.cli.commands import calibrate

    monkeypatch.setattr(calibrate, "factory_for", lambda profile, args: _miscounting_factory(profile))
    out = tmp_path / "c.toml"
    previous = tmp_path / "kept.toml"
    previous.write_text("# a calibration from before\n")
    assert app.main(["calibrate", "--out", str(out), "--json"]) == 1
    assert app.main(["calibrate", "--out", str(previous)]) == 1
    captured = capsys.readouterr()
    assert not out.exists()
    assert previous.read_text() == "# a calibration from before\n"  # a refused calibration replaces nothing
    assert "left reverse: r2 0." in captured.err
    metrics = json.loads(captured.out.splitlines()[0])
    assert metrics["left"]["reverse"]["r2"] < MIN_R2 <= metrics["left"]["forward"]["r2"]
