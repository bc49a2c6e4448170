"""Defect 2: a lab in which every section failed replaced a good report,
calibration.toml included, and exited 0.  Now: any failed section exits 1
(the page and metrics.json still written, the JSON still printed); every
section failed writes nothing and leaves the old report as it was."""

import json
import pathlib
from dataclasses import replace

import pytest

from botlab.cli import main
from botlab.experiments import lab as lab_module
from botlab.experiments.registry import MAZE, SQUARE
from botlab.report import Section
from botlab.robot.profile import load_profile


@pytest.fixture
def old_report(tmp_path):
    out = tmp_path / "report"
    out.mkdir()
    files = {"index.html": "previous page", "metrics.json": "{}", "calibration.toml": "# the good calibration\n",
             "run.json": "{}"}
    for name, text in files.items():
        (out / name).write_text(text)
    return out, files


def failing(ctx):
    raise ValueError("this robot cannot be driven")


def test_every_section_failed_writes_nothing_and_exits_non_zero(old_report, monkeypatch, capsys):
    out, files = old_report
    monkeypatch.setattr(lab_module, "EXPERIMENTS", tuple(replace(e, run=failing) for e in lab_module.EXPERIMENTS))
    assert main(["lab", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "every section failed" in err and "cannot be driven" in err
    assert {p.name: p.read_text() for p in out.iterdir()} == files
    assert sorted(p.name for p in out.parent.iterdir()) == ["report"]  # no temporary left


def test_one_failed_section_writes_the_page_and_exits_one(old_report, monkeypatch, capsys):
    out, _ = old_report

    def square_done(experiment, ctx, results):
        return Section(experiment.key, experiment.title, metrics={"time_s": 1.0})

    monkeypatch.setattr(lab_module, "EXPERIMENTS", (replace(SQUARE, run=lambda ctx: None, section=square_done),
                                                    replace(MAZE, run=failing)))
    assert main(["lab", "--out", str(out), "--json"]) == 1
    captured = capsys.readouterr()
    metrics = json.loads(captured.out)  # the JSON is printed although the run failed
    assert metrics["meta"]["section_status"] == {"square": "done", "maze": "failed"}
    assert json.loads((out / "metrics.json").read_text()) == metrics
    assert "sections failed: maze" in captured.err


def test_a_negative_seed_is_refused_before_anything_runs(old_report, capsys):
    out, files = old_report
    with pytest.raises(SystemExit) as info:
        main(["lab", "--seed", "-1", "--out", str(out)])
    assert info.value.code == 2
    assert "--seed: must be in [0, 2^63 - 1], got -1" in capsys.readouterr().err
    assert {p.name: p.read_text() for p in out.iterdir()} == files


def test_a_profile_whose_values_overflow_is_refused_before_the_lab(old_report, tmp_path, capsys):
    out, files = old_report
    body = pathlib.Path(load_profile("mbot-105").path).read_text().replace("gear_ratio = 78.0", "gear_ratio = 1e308")
    profile = tmp_path / "huge.toml"
    profile.write_text(body)
    assert main(["lab", "--robot", str(profile), "--out", str(out)]) == 2
    assert "geometry.gear_ratio" in capsys.readouterr().err
    assert {p.name: p.read_text() for p in out.iterdir()} == files




def test_a_directory_that_is_not_a_report_is_refused_before_the_lab_runs(tmp_path, monkeypatch, capsys):
    # think `--out ~`: a non-empty directory without run.json is never swapped away
    (tmp_path / "notes.txt").write_text("mine")
    ran = []
    monkeypatch.setattr(lab_module, "EXPERIMENTS", (replace(SQUARE, run=ran.append),))
    assert main(["lab", "--out", str(tmp_path)]) == 2
    assert "not a botlab report directory; refusing to replace it" in capsys.readouterr().err
    assert ran == [] and (tmp_path / "notes.txt").read_text() == "mine"
