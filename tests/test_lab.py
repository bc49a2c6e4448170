"""The lab end to end: every section in the report's order, metrics.json, and no
half-written report when interrupted."""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from botlab.experiments import lab as lab_module
from botlab.experiments.registry import CALIBRATE, EXPERIMENTS

SECTION_ORDER = [e.key for e in EXPERIMENTS]


def test_the_registry_follows_the_reports_order():
    # the one place the order is spelled out besides the registry: the report's contract
    assert SECTION_ORDER == ["calibrate", "open_closed", "frame", "odometry", "gyrodometry", "square", "comparison",
                             "maze", "umbmark", "tuning"]
    assert len({e.title for e in EXPERIMENTS}) == len(EXPERIMENTS)


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lab") / "report"
    done = subprocess.run([sys.executable, "-m", "botlab.cli", "lab", "--robot", "mbot-105", "--seed", "1",
                           "--out", str(out), "--json"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return out, json.loads(done.stdout)


def test_lab_writes_every_section(lab_run):
    out, metrics = lab_run
    assert json.loads((out / "metrics.json").read_text()) == metrics
    assert list(metrics["meta"]["section_status"]) == SECTION_ORDER
    assert all(status in ("done", "not_built") for status in metrics["meta"]["section_status"].values())
    html = (out / "index.html").read_text()
    positions = [html.index(f'id="sec-{key}"') for key in SECTION_ORDER]
    assert positions == sorted(positions)
    assert "calibration.toml" in {p.name for p in out.iterdir()}


GOLDEN = Path(__file__).parent / "data" / "golden-lab-mbot-105-seed-1.json"
# what legitimately differs between two runs of the same lab: wall time and paths
UNSTABLE_META = ("profile_path", "date_utc", "command_line", "durations_s")


def differences(expected, got, path=""):
    """Every leaf path where two JSON values differ (floats compared exactly)."""
    if isinstance(expected, dict) and isinstance(got, dict):
        found = [f"{path}.{k}: missing" for k in expected.keys() - got.keys()]
        found += [f"{path}.{k}: unexpected" for k in got.keys() - expected.keys()]
        for key in expected.keys() & got.keys():
            found += differences(expected[key], got[key], f"{path}.{key}")
        return found
    if isinstance(expected, list) and isinstance(got, list) and len(expected) == len(got):
        return [d for i, (e, g) in enumerate(zip(expected, got)) for d in differences(e, g, f"{path}[{i}]")]
    return [] if expected == got and type(expected) is type(got) else [f"{path}: {expected!r} -> {got!r}"]


def test_lab_reproduces_the_golden_metrics(lab_run):
    """The guard of the results (docs/architecture.md): the lab's metrics for
    mbot-105, seed 1, as recorded (tools/golden_lab.py), reproduced to the last bit."""
    metrics = json.loads(json.dumps(lab_run[1]))  # a copy: the fixture is shared
    for key in UNSTABLE_META:
        metrics["meta"].pop(key)
    assert differences(json.loads(GOLDEN.read_text()), metrics) == []


def test_lab_meets_the_issue_targets(lab_run):
    _, metrics = lab_run
    step = metrics["frame"]["frame-advanced:v=0.5"]
    assert step["settling_time_s"] <= 0.4 and step["overshoot_pct"] <= 5.0
    assert abs(step["steady_state_error"]) <= 0.005
    assert abs(metrics["odometry"]["straight:1"]["error_pct"]) <= 0.5
    assert abs(metrics["odometry"]["rotation:6.283"]["error_pct"]) <= 1.0


def test_interrupted_lab_leaves_the_old_report(tmp_path, monkeypatch):
    out = tmp_path / "report"
    out.mkdir()
    (out / "run.json").write_text("{}")  # a previous report's marker
    (out / "index.html").write_text("previous")

    def interrupted(ctx):
        raise KeyboardInterrupt

    monkeypatch.setattr(lab_module, "EXPERIMENTS", (replace(CALIBRATE, run=interrupted),))
    from botlab.cli import main
    assert main(["lab", "--out", str(out)]) == 130
    assert (out / "index.html").read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_the_lab_page_reads_offline_in_a_browser(lab_run, tmp_path):
    from test_report_browser import check_in_chromium

    out, _ = lab_run
    figures = (out / "index.html").read_text(encoding="utf-8").count("<figure")
    assert figures >= 20  # calibration, steps, square, comparison, gyrodometry, maze, UMBmark
    assert check_in_chromium(out / "index.html", tmp_path) == figures
