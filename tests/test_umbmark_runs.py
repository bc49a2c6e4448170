"""UMBmark driven on the simulated robot (experiments/umbmark_run.py, `botlab
umbmark`), against issue 6's targets: on robots whose true wheel-diameter
ratio is off by 0.2-1 % and wheel base by 1-3 %, E_d is recovered within
0.1 %, E_b within 0.5 %, and E_max,syst falls at least tenfold.

The true values come from the profiles' [plant] numbers, written out here:
E_d = D_R / D_L = r_R / r_L and E_b = b_true / b_believed (the fresh
calibration believes the nominal geometry, factors 1).
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from botlab.calibration.store import load_calibration, write_calibration
from botlab.cli import main
from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.registry import UMBMARK
from botlab.experiments.umbmark import analysis as umbmark
from botlab.experiments.umbmark.run import run_umbmark
from botlab.experiments.umbmark.section import umbmark_section
from botlab.robot.profile import load_profile
from botlab.sim import read_plant
from botlab.sim.robot import sim_robot_factory

# a test-only robot: mbot-105 with the right wheel 0.8 % larger and the base
# 1.2 % smaller than believed (the signs opposite to mbot-26's)
TEST_PLANT = {"left_wheel_radius_m": 0.042, "right_wheel_radius_m": 0.042336, "wheel_base_m": 0.1482}


def profile_text() -> str:
    text = Path(load_profile("mbot-105").path).read_text(encoding="utf-8").replace('name = "mbot-105"', 'name = "umb-test"')
    head, plant = text.split("[plant]", 1)
    lines = plant.split("\n")
    for i, line in enumerate(lines):
        key = line.split("=")[0].strip()
        if key in TEST_PLANT:
            lines[i] = f"{key} = {TEST_PLANT[key]}"
    return head + "[plant]" + "\n".join(lines)


def umbmark_on(profile, seed=1, **options):
    factory = sim_robot_factory(profile)
    calibration = run_calibration(factory, profile, seed=seed).calibration
    return run_umbmark(factory, profile, calibration, seed=seed, **options)


@pytest.fixture(scope="module")
def mbot26_run():
    # Borenstein's standard test: 4 m square, 5 runs each way (about 6 s)
    return umbmark_on(load_profile("mbot-26"))


@pytest.fixture(scope="module")
def test_robot_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("profile") / "umb-test.toml"
    path.write_text(profile_text(), encoding="utf-8")
    return umbmark_on(load_profile(str(path)))


def test_the_robots_are_those_the_targets_are_derived_from(test_robot_run):
    # mbot-26 as shipped, and the test robot as written (its nominal geometry is mbot-105's: 0.042 m, 0.15 m)
    p = read_plant(load_profile("mbot-26"))
    assert (p.left_wheel_radius_m, p.right_wheel_radius_m, p.wheel_base_m) == (0.0422, 0.042, 0.153)
    assert test_robot_run.robot == "umb-test"


@pytest.mark.parametrize("name, e_d_true, e_b_true", [
    # mbot-26: r_R / r_L = 0.042 / 0.0422 = 0.995261 (0.47 % off), b = 0.153 / 0.15 = 1.02 (2 %)
    ("mbot26_run", 0.042 / 0.0422, 0.153 / 0.15),
    # the test robot: 0.042336 / 0.042 = 1.008 (0.8 %), 0.1482 / 0.15 = 0.988 (1.2 %)
    ("test_robot_run", 0.042336 / 0.042, 0.1482 / 0.15),
])
def test_umbmark_targets(request, name, e_d_true, e_b_true):
    run = request.getfixturevalue(name)
    assert run.e_d == pytest.approx(e_d_true, rel=0.001)      # within 0.1 %
    assert run.e_b == pytest.approx(e_b_true, rel=0.005)      # within 0.5 %
    assert run.emax_syst_after_m <= run.emax_syst_before_m / 10.0
    # Before: a 4 m square with these errors ends far from where odometry
    # believes: to first order E_max ~ 2 L (|alpha| + |beta|) with alpha =
    # (pi/2)(1 - 1/E_b) per corner and beta = (k_R - k_L) L / b per leg; for
    # mbot-26 alpha = 0.031, beta = 0.124 rad -> ~1.2 m, more (~1.9 m) because
    # a 4 m leg bends by 7 deg, far from first order.
    assert run.emax_syst_before_m > 0.5


def test_the_corrections_compose_into_the_calibration(mbot26_run):
    run = mbot26_run
    f = run.calibration.odometry
    assert f == run.factors_after
    # c_L = 2 / (E_d + 1), c_R = 2 / (1/E_d + 1), base factor = E_b (from 1)
    assert f.left_radius_factor == pytest.approx(2.0 / (run.e_d + 1.0), rel=1e-12)
    assert f.right_radius_factor == pytest.approx(2.0 / (1.0 / run.e_d + 1.0), rel=1e-12)
    assert f.wheel_base_factor == pytest.approx(run.e_b, rel=1e-12)
    # mbot-26's mean true radius 0.0421 over the believed 0.042: scale 1.00238
    assert f.distance_scale == pytest.approx(0.0421 / 0.042, rel=2e-4)
    assert run.calibration.meta["umbmark_e_d"] == run.e_d
    # the classic figures: the before/after scatter and the after zoom
    section = umbmark_section(UMBMARK, [run], {})
    kinds = {f.name: f.kind for f in section.figures}
    assert kinds == {"umbmark-mbot-26-scatter": "scatter", "umbmark-mbot-26-after": "scatter"}
    assert "E_max,syst before (m)" in section.tables[0].columns


def test_each_run_is_a_fresh_robot_with_its_own_seed(mbot26_run):
    seeds = mbot26_run.before.seeds
    assert seeds == {"cw": [2, 3, 4, 5, 6], "ccw": [7, 8, 9, 10, 11]}  # seed + 1 + k, CW first
    assert mbot26_run.after.seeds["cw"][0] == 12
    # run-to-run scatter (rubbing, jitter) is small against the systematic error
    errors = mbot26_run.before.errors_m
    assert float(np.max(np.std(errors["cw"], axis=0))) < 0.05 * mbot26_run.emax_syst_before_m


# --- the CLI, in process (faster than a subprocess; the same main())

def cli(capsys, *args):
    code = main(["umbmark", *args])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if code == 0 and "--json" in args else None), out.err


@pytest.fixture(scope="module")
def mbot26():
    return load_profile("mbot-26")


@pytest.fixture()
def calibration_file(tmp_path, mbot26):
    path = tmp_path / "calib.toml"
    write_calibration(path, run_calibration(sim_robot_factory(mbot26), mbot26, seed=1).calibration)
    return path


def test_json_keys_and_the_file_written(capsys, tmp_path):
    out = tmp_path / "new.toml"
    code, report, err = cli(capsys, "--robot", "mbot-26", "--side", "1", "--runs", "2", "--out", str(out), "--json")
    assert code == 0, err
    assert {"e_d", "e_b", "emax_syst_before_m", "emax_syst_after_m"} <= set(report)  # docs/architecture.md
    written = load_calibration(out).odometry
    assert written.wheel_base_factor == pytest.approx(report["e_b"], rel=1e-12)
    assert written.left_radius_factor == pytest.approx(2.0 / (report["e_d"] + 1.0), rel=1e-12)
    assert report["emax_syst_after_m"] < report["emax_syst_before_m"] / 10.0


def write_measured(path, cw, ccw, header="direction,run,x_m,y_m"):
    rows = ["# written by the test, runs out of order", header]
    rows += [f"ccw,{i + 1},{float(x)!r},{float(y)!r}" for i, (x, y) in reversed(list(enumerate(ccw)))]
    rows += [""]
    rows += [f"CW,{i + 1},{float(x)!r},{float(y)!r}" for i, (x, y) in enumerate(cw)]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")


def test_measured_end_positions_replace_the_truth_end_to_end(capsys, tmp_path, mbot26, calibration_file):
    # The simulator is deterministic: the same seed and calibration drive the
    # same runs, so "measuring" the truth of a first pass with a tape and typing
    # it in must give exactly the first pass's corrections.
    factory = sim_robot_factory(mbot26)
    truth = run_umbmark(factory, mbot26, load_calibration(calibration_file), side_m=1.0, runs=2, seed=1)
    measured = tmp_path / "measured.csv"
    write_measured(measured, truth.before.true_end_m["cw"], truth.before.true_end_m["ccw"])
    out = tmp_path / "out.toml"
    code, report, err = cli(capsys, "--robot", "mbot-26", "--calibration", str(calibration_file), "--out", str(out),
                            "--side", "1", "--runs", "2", "--measured", str(measured),
                            "--measured-distance", repr(truth.straight.true_m), "--json")
    assert code == 0, err
    assert report["source"] == "measured"
    assert report["e_d"] == pytest.approx(truth.e_d, abs=1e-12)
    assert report["e_b"] == pytest.approx(truth.e_b, abs=1e-12)
    assert load_calibration(out).meta["umbmark_source"] == f"measured: {measured}"
    # and the file is really what the analysis used: 5 mm more y on every CCW
    # run moves the CCW centroid, so E_d changes (Type B moves both clouds in y)
    shifted = umbmark.read_measured_positions(measured, runs=2)
    moved = umbmark.MeasuredPositions(shifted.cw, shifted.ccw + np.array([0.0, 0.005]))
    other = run_umbmark(factory, mbot26, load_calibration(calibration_file), side_m=1.0, runs=2, seed=1,
                        measured=moved, measured_distance_m=truth.straight.true_m)
    assert abs(other.e_d - truth.e_d) > 1e-4


def test_implausible_corrections_are_refused_and_nothing_is_written(capsys, tmp_path, calibration_file):
    # End positions a robot with D_R / D_L = 1.12 would reach on a 0.5 m square
    # (the model of botlab.experiments.umbmark.analysis), while the simulated one closes it: E_d =
    # 1.12 is outside 0.9-1.1 and must never reach the file.
    ends = {d: [umbmark.square_run(d, 0.5, 0.15, e_d=1.12).true_xy_m] * 2 for d in ("cw", "ccw")}
    measured = tmp_path / "measured.csv"
    write_measured(measured, ends["cw"], ends["ccw"])
    before = calibration_file.read_bytes()
    code, _, err = cli(capsys, "--robot", "mbot-26", "--calibration", str(calibration_file), "--side", "0.5",
                       "--runs", "2", "--measured", str(measured))
    assert code == 2
    assert "E_d = 1.1" in err and "outside the plausible range 0.9-1.1" in err
    assert calibration_file.read_bytes() == before  # extended in place would have replaced it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["calib.toml", "measured.csv"]


def test_a_measured_file_with_the_wrong_number_of_runs_is_refused(capsys, tmp_path):
    measured = tmp_path / "measured.csv"
    write_measured(measured, [(0.1, 0.1)] * 4, [(0.1, 0.1)] * 5)  # 4 CW runs for --runs 5
    out = tmp_path / "out.toml"
    code, _, err = cli(capsys, "--robot", "mbot-26", "--out", str(out), "--measured", str(measured))
    assert code == 2
    assert "cw has 4 runs, expected 5 (missing run 5)" in err
    assert not out.exists()


def test_a_malformed_row_is_refused_naming_its_line(capsys, tmp_path):
    measured = tmp_path / "measured.csv"
    measured.write_text("direction,run,x_m,y_m\ncw,1,0.1,0.1\ncw,2,-0.098\n", encoding="utf-8")
    out = tmp_path / "out.toml"
    code, _, err = cli(capsys, "--robot", "mbot-26", "--out", str(out), "--runs", "2", "--measured", str(measured))
    assert code == 2
    assert f"{measured}: line 3 ('cw,2,-0.098'): expected 4 fields" in err
    assert not out.exists()


def test_no_output_file_is_refused(capsys):
    code, _, err = cli(capsys, "--robot", "mbot-26")
    assert code == 2 and "--out FILE" in err


@pytest.mark.parametrize("args, message", [(("--runs", "0"), "--runs must be >= 1"),
                                           (("--side", "-1"), "--side must be a positive")])
def test_bad_arguments_are_refused(capsys, tmp_path, args, message):
    code, _, err = cli(capsys, "--robot", "mbot-26", "--out", str(tmp_path / "x.toml"), *args)
    assert code == 2 and message in err


def test_straight_run_scale_recovers_the_mean_radius(mbot26_run):
    # 4 m straight on odometry: the true distance over odometry's is the true
    # mean radius over the believed one, 0.0421 / 0.042 = 1.00238, less the
    # chord of the arc a robot with unequal wheels drives: 1 - turn^2 / 24,
    # turn = (0.042 - 0.0422) / 0.0421 * 4 / 0.153 = -0.124 rad -> 6.4e-4.
    chord = 1.0 - (((0.042 - 0.0422) / 0.0421) * 4.0 / 0.153) ** 2 / 24.0
    assert mbot26_run.straight.scale == pytest.approx(0.0421 / 0.042 * chord, rel=2e-4)
    assert mbot26_run.arc_factor == pytest.approx(1.0 / chord, rel=1e-4)
    assert math.isfinite(mbot26_run.straight.odometry_m)
