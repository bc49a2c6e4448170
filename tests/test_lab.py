"""The lab end to end: every section in the report's order, metrics.json, and no
half-written report when interrupted."""

import ast
import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import botlab
import golden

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
    return out, golden.run_lab(out)


def test_lab_writes_every_section(lab_run):
    out, metrics = lab_run
    assert json.loads((out / "metrics.json").read_text()) == metrics
    assert list(metrics["meta"]["section_status"]) == SECTION_ORDER
    assert all(status in ("done", "not_built") for status in metrics["meta"]["section_status"].values())
    html = (out / "index.html").read_text()
    positions = [html.index(f'id="sec-{key}"') for key in SECTION_ORDER]
    assert positions == sorted(positions)
    assert "calibration.toml" in {p.name for p in out.iterdir()}


def test_lab_reproduces_the_golden_metrics(lab_run):
    """The guard of the results (docs/architecture.md): the lab's metrics for
    mbot-105, seed 1, as recorded (tools/golden_lab.py), within golden.REL_TOL."""
    assert golden.differences(json.loads(golden.GOLDEN.read_text()), golden.stable(lab_run[1])) == []


def test_the_guard_holds_with_numpys_cpu_features_switched_off(tmp_path):
    """numpy's kernels without every CPU feature it dispatches to here (AVX2, FMA3,
    AVX512 on x86-64): the sums come out in another order, the guard still holds."""
    features = golden.numpy_dispatch_features()
    env = {"NPY_DISABLE_CPU_FEATURES": " ".join(features)}
    probe = subprocess.run([sys.executable, "-c", "from numpy._core import _multiarray_umath as u; "
                            "print(sorted(k for k, v in u.__cpu_features__.items() if v))"],
                           capture_output=True, text=True, env={**os.environ, **env}, check=True)
    assert not set(features) & set(ast.literal_eval(probe.stdout)), "the features were not switched off"
    metrics = golden.run_lab(tmp_path / "report", env=env)
    assert golden.differences(json.loads(golden.GOLDEN.read_text()), golden.stable(metrics)) == []


def test_the_guard_sees_one_float32_ulp_of_the_plant(tmp_path):
    """No real change hides under the tolerance: the smallest change the simulator can
    see (its left wheel radius one float32 ulp larger) moves hundreds of numbers."""
    profile = (Path(botlab.__file__).parent / "robots" / "mbot-105.toml").read_text(encoding="utf-8")
    line, radius = "left_wheel_radius_m = 0.04205\n", np.float32(0.04205)
    assert profile.count(line) == 1
    nudged = tmp_path / "mbot-105.toml"
    nudged.write_text(profile.replace(line, f"left_wheel_radius_m = {float(np.nextafter(radius, np.float32(1)))!r}\n"))
    metrics = golden.run_lab(tmp_path / "report", robot=str(nudged))
    moved = golden.differences(json.loads(golden.GOLDEN.read_text()), golden.stable(metrics))
    assert len(moved) >= 100  # 217 of 957 leaves when measured (docs/architecture.md)


def test_the_tolerance_tells_reordered_sums_from_float32_changes():
    golden_value = -0.09315219071669184  # the calibration intercept another CPU's BLAS gives as ...147
    assert golden.differences(golden_value, -0.09315219071669147) == []
    one_float32_ulp = float(np.spacing(np.float32(golden_value)))
    assert golden.differences(golden_value, golden_value + one_float32_ulp) != []
    assert golden.differences(0.0, 5e-11) == [] and golden.differences(0.0, 2e-10) != []
    assert golden.differences(3, 3.0) != [] and golden.differences(882, 879) != []
    assert golden.differences({"a": [1.0]}, {"a": [1.0], "b": 2}) == [".b: unexpected"]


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
