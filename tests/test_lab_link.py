"""`botlab lab --link`: the lab on one robot over a link (docs/lab.md, docs/firmware.md
"The board in the loop").  The sections that need the simulator's own controls say
why they were not run; the others run on the link's robot (the whole lab against the
emulated firmware is `make bench`'s and docs/firmware.md's figure)."""

from __future__ import annotations

import pytest

from botlab.calibration.store import Calibration
from botlab.calibration.fit import LineFit
from botlab.experiments import registry
from botlab.experiments.lab import LabContext
from botlab.robot.profile import load_profile


def _ctx(link: str | None) -> LabContext:
    def no_robot(profile):
        raise AssertionError("a section that is not run on a link drove a robot")
    return LabContext(profile=load_profile("mbot-105"), factory=no_robot, seed=1, link=link)


def test_on_a_link_the_lab_drives_only_the_links_robot():
    assert list(_ctx("serial:/tmp/x").profiles()) == ["mbot-105"]
    assert len(_ctx(None).profiles()) >= 2  # the simulator's lab compares every shipped robot


@pytest.mark.parametrize("experiment", [registry.GYRODOMETRY, registry.COMPARISON, registry.TUNING])
def test_sections_that_need_the_simulator_are_not_run_on_a_link_and_say_why(experiment):
    section = experiment.stage(_ctx("serial:/tmp/x"))
    assert section.status == "not_run"
    assert section.paragraphs[0].startswith("Not run on serial:/tmp/x: ")
    assert "without --link runs it in the simulator" in section.paragraphs[0]


def test_umbmark_is_not_run_on_a_link_and_the_maze_says_its_odometry_is_uncorrected():
    ctx = _ctx("serial:/tmp/x")
    fit = LineFit(slope=1.5, intercept=0.1, r2=1.0, n_points=10, deadband_duty=0.1)
    ctx.calibrations["mbot-105"] = Calibration(lines={s: {d: fit for d in ("forward", "reverse")}
                                                      for s in ("left", "right")})
    assert ctx.umbmark("mbot-105", ctx.profile) is None
    section = registry.UMBMARK.stage(ctx)
    assert section.status == "not_run" and "--measured FILE" in section.paragraphs[0]


def test_with_a_truth_probe_the_lab_runs_umbmark_on_the_link_with_it():
    """lab --link serial:P --truth P.truth: UMBmark is run, measured by the
    probe (the probe is what run_umbmark is given: a robot on a link has no
    truth of its own)."""
    from botlab.experiments import lab

    class Probe:
        def pose(self):
            return (0.0, 0.0, 0.0)

    ctx = _ctx("serial:/tmp/x")
    assert "--truth PATH.truth" in ctx.umbmark_not_run()
    ctx.truth = Probe()
    ctx.factory = lambda profile: "the link's robots"
    assert ctx.umbmark_not_run() is None
    fit = LineFit(slope=1.5, intercept=0.1, r2=1.0, n_points=10, deadband_duty=0.1)
    ctx.calibrations["mbot-105"] = Calibration(lines={s: {d: fit for d in ("forward", "reverse")}
                                                      for s in ("left", "right")})
    given = {}

    def fake_umbmark(factory, profile, calibration, *, seed, probe):
        given["probe"], given["factory"] = probe, factory
        raise RuntimeError("stop here")
    original, lab.run_umbmark = lab.run_umbmark, fake_umbmark
    try:
        with pytest.raises(RuntimeError, match="stop here"):
            ctx.umbmark("mbot-105", ctx.profile)
    finally:
        lab.run_umbmark = original
    assert given == {"probe": ctx.truth, "factory": "the link's robots"}


def test_the_labs_summary_on_a_link_says_which_figures_need_the_truth(capsys):
    """On a link the square's true end error and the odometry's error are
    null (no truth): the summary says so instead of failing after the report."""
    from types import SimpleNamespace

    from botlab.cli.commands.lab import print_summary

    sections = [SimpleNamespace(status="done", key=registry.ODOMETRY.key, title="Odometry",
                                metrics={"straight:1": {"odometry": 0.999, "truth": None, "error_pct": None}}),
                SimpleNamespace(status="done", key=registry.SQUARE.key, title="Square",
                                metrics={"time_s": 32.7, "true_end_position_error_m": None}),
                SimpleNamespace(status="done", key=registry.SQUARE.key, title="Square",
                                metrics={"time_s": 33.1, "true_end_position_error_m": 0.0123})]
    print_summary(SimpleNamespace(meta={"robot": "mbot-105", "seed": 1}, sections=sections))
    out = capsys.readouterr().out
    assert "odometry straight:1: error not measured (no truth on the link)" in out
    assert "1 m square: 32.7 s, true end position error not measured (no truth on the link)" in out
    assert "1 m square: 33.1 s, true end position error 0.012 m" in out
