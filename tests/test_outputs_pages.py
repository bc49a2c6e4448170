"""Pages a new user missed (issue 18, defect 17): `botlab calibrate --html FILE`,
and figures in the odometry section (the `odometry-check` page and the lab's).

As in tests/test_report_pages.py, a page is checked against a second derivation:
the same run made through the Python API and drawn with the experiment's own
section.py; the odometry figures' numbers against the table's (the error at the
end of each trial is the table's odometry minus its truth).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from botlab.cli.app import main
from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.calibrate.section import calibration_section
from botlab.experiments.odometry_check.run import OdometryTrial, run_odometry_check
from botlab.experiments.odometry_check.section import odometry_section
from botlab.experiments.registry import CALIBRATE, ODOMETRY
from botlab.report import RunData, render_html
from botlab.robot.profile import load_profile
from botlab.robot.protocol import Telemetry
from botlab.sim.robot import sim_robot_factory

PROFILE = load_profile("mbot-105")
FACTORY = sim_robot_factory(PROFILE)
TRUTH_COLUMNS = ("x_m", "y_m", "heading_rad", "heading_unwrapped_rad")


def sections_of(page: str) -> dict[str, str]:
    return {key: html for html, key in re.findall(r'(<section id="sec-([^"]+)".*?</section>)', page, re.S)}


def section_html(section) -> str:
    return next(iter(sections_of(render_html(RunData({}, [section]))).values()))


@pytest.fixture(scope="module")
def trials():
    return run_odometry_check(FACTORY, PROFILE, seed=1)


# --- calibrate --html ------------------------------------------------------------------------------------

def test_calibrate_writes_its_page_with_the_labs_calibration_section(tmp_path, capsys):
    out, page_path = tmp_path / "c.toml", tmp_path / "calibrate.html"
    assert main(["calibrate", "--out", str(out), "--html", str(page_path)]) == 0
    err = capsys.readouterr().err
    assert f"wrote {page_path}" in err and out.is_file()
    page = page_path.read_text(encoding="utf-8")
    assert re.findall(r'<section id="sec-([^"]+)"', page) == [CALIBRATE.key]
    assert page.count("<img ") == 2  # left and right wheel, as in the lab
    again = run_calibration(FACTORY, PROFILE, seed=1)
    lab = section_html(calibration_section(CALIBRATE, {PROFILE.name: again}, {PROFILE.name: PROFILE.plant_motors}))
    mine = sections_of(page)[CALIBRATE.key]
    # the lab's section, and one paragraph more saying how this sweep was made
    assert re.sub(r"\n<p>This run: .*?</p>", "", mine) == lab
    assert "terrain mat, duty step 0.05, 0.5 s per step, seed 1" in mine


def test_calibrate_refuses_a_bad_page_path_before_the_sweep(tmp_path, capsys, monkeypatch):
    import botlab.experiments.calibrate.run as calibrate_run

    monkeypatch.setattr(calibrate_run, "run_calibration",
                        lambda *a, **k: pytest.fail("the sweep ran before --html was checked"))
    out = tmp_path / "c.toml"
    assert main(["calibrate", "--out", str(out), "--html", str(tmp_path / "missing" / "c.html")]) == 2
    assert f"--html {tmp_path / 'missing' / 'c.html'}: directory" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_calibration_page_without_truth_shows_the_fit_alone():
    """On a link the profile's [plant] lines are not the robot's: no truth columns."""
    run = run_calibration(FACTORY, PROFILE, seed=1)
    section = calibration_section(CALIBRATE, {PROFILE.name: run}, {})
    rows = section.tables[0].rows
    assert len(rows) == 4 and all(row[4] is None and row[5] is None and row[7] is None for row in rows)
    assert [row[3] for row in rows] == [run.calibration.lines[w][d].slope for w in ("left", "right")
                                        for d in ("forward", "reverse")]


# --- the odometry section's figures ----------------------------------------------------------------------

def test_the_odometry_section_has_the_error_and_path_figures(trials):
    section = odometry_section(ODOMETRY, trials)
    assert [f.name for f in section.figures] == ["odometry-error", "odometry-straight-path"]
    error = section.figures[0].data
    assert error["ylabels"] == ["distance error (mm)", "heading error (deg)"]
    for trial, series in zip(trials, error["series"]):
        # the last point is the table's odometry minus truth, in the figure's unit
        end = trial.odometry - trial.truth
        expected = end * 1000.0 if trial.kind == "straight" else math.degrees(end)
        assert series["y"][-1] == pytest.approx(expected, rel=1e-9, abs=1e-12)
        assert series["y"][0] == 0.0 and series["t"][0] == 0.0
        assert series["axis"] == (0 if trial.kind == "straight" else 1)
    path = section.figures[1].data["paths"]
    straight = trials[0].telemetry
    assert [p["label"] for p in path] == ["truth", "odometry"]
    assert np.array_equal(path[1]["x"], straight.odo_x_m) and np.array_equal(path[0]["y"], straight.y_m)


def test_the_odometry_check_page_and_the_lab_draw_the_figures(tmp_path, capsys, trials):
    page_path = tmp_path / "odometry.html"
    assert main(["odometry-check", "--html", str(page_path)]) == 0
    capsys.readouterr()
    page = page_path.read_text(encoding="utf-8")
    assert page.count("<img ") == 2 and "Odometry&#x27;s error as each trial went" in page
    # the lab's section comes from the same code: the registry's builder draws the same figures
    lab = ODOMETRY.section(ODOMETRY, None, trials)
    assert [f.name for f in lab.figures] == ["odometry-error", "odometry-straight-path"]
    assert sections_of(page)[ODOMETRY.key] == section_html(lab)


def test_without_truth_the_figure_is_odometrys_progress(trials):
    """A real robot: the truth is a hand measurement at the end, so the figure
    shows odometry's displacement along each trial as a fraction of its target."""
    blind = [OdometryTrial(t.kind, t.target, t.odometry, None,
                           Telemetry({k: v for k, v in t.telemetry.columns.items() if k not in TRUTH_COLUMNS}))
             for t in trials]
    section = odometry_section(ODOMETRY, blind)
    assert [f.name for f in section.figures] == ["odometry-progress"]
    for trial, series in zip(blind, section.figures[0].data["series"]):
        assert series["y"][-1] == pytest.approx(100.0 * trial.odometry / trial.target, rel=1e-9)
    section_html(section)  # it draws
