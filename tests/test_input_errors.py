"""Every bad input is refused before anything runs, naming the file, the
line and the key as the user wrote them; nothing is lost.

Defect 5: unknown tables and keys outside [plant] were ignored, so a typo
silently became a default.  Defect 6: a calibration of another robot was
used without a word.  Defect 7: output paths were checked only after the
whole run, and the error named a hidden temporary.  Defect 8: binary files
gave a UnicodeDecodeError without the file's name.  Defect 9: a directory
named like a shipped robot shadowed it; a maze cell narrower than the robot
or absurdly large was accepted; run.json with NaN was accepted.
"""

import json
import pathlib
import re

import pytest

from botlab.calibration.fit import LineFit
from botlab.calibration.store import Calibration, load_calibration, write_calibration
from botlab.cli import main
from botlab.experiments.maze.world import MazeError, load_maze
from botlab.experiments.umbmark.analysis import read_measured_positions
from botlab.report.store import RunDataError, load_run
from botlab.robot.profile import ConfigFileError, load_profile

MBOT105 = pathlib.Path(load_profile("mbot-105").path).read_text()


def _variant(tmp_path, old: str, new: str, name: str = "robot.toml") -> pathlib.Path:
    assert old in MBOT105
    path = tmp_path / name
    path.write_text(MBOT105.replace(old, new, 1))
    return path


def _line(path: pathlib.Path, key_or_table: str) -> int:
    """1-based line of `key = ...` or of the header `[table]`."""
    pattern = re.compile(rf"^\s*({re.escape(key_or_table)}\s*=|{re.escape(key_or_table)}\s*$)")
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if pattern.match(line))


@pytest.mark.parametrize("old, new, message", [
    ("[control]", "[contrl]", "unknown table [contrl]; did you mean 'control'?"),
    ("odometry_integrator =", "odometry_integrater =",
     "unknown key 'odometry_integrater' in table [control]; did you mean 'odometry_integrator'?"),
    ("body_radius_m = 0.1", "body_radius = 0.1", "unknown key 'body_radius' in table [geometry]; did you mean"),
    ("control_rate_hz = 50.0", "control_rate_hz = 50.0\ncontrol_rate = 25.0", "unknown key 'control_rate'; did you mean"),
    ("[calibration.left.forward]\nslope = 1.5", "[calibration.left.forward]\nslope = 1.5\nslop = 1.4",
     "unknown key 'slop' in table [calibration.left.forward]; did you mean 'slope'?"),
    ("mass_kg =", "mas_kg =", "unknown key 'mas_kg' in table [plant]; did you mean 'mass_kg'?"),
])
def test_an_unknown_key_or_table_is_refused_with_the_close_match(tmp_path, old, new, message):
    path = _variant(tmp_path, old, new)
    typo = new.split("\n")[-1].split("=")[0].strip()
    with pytest.raises(ConfigFileError) as info:
        load_profile(path)
    assert message in str(info.value)
    assert str(info.value).startswith(f"{path}:{_line(path, typo)}: key ")


def test_the_cli_refuses_the_typo_before_running(tmp_path, capsys):
    path = _variant(tmp_path, "[control]", "[contrl]")
    assert main(["sim", "--robot", str(path), "--duration", "1"]) == 2
    assert f"{path}:{_line(path, '[contrl]')}: key 'contrl': unknown table [contrl]" in capsys.readouterr().err


def _calibration(robot: str) -> Calibration:
    line = {"forward": LineFit(1.5, 0.1, 0.999, 10, 0.1), "reverse": LineFit(1.5, -0.1, 0.999, 10, -0.1)}
    return Calibration(lines={"left": line, "right": line}, meta={"robot": robot, "seed": 1})


def test_an_unknown_calibration_key_is_refused(tmp_path):
    path = tmp_path / "c.toml"
    write_calibration(path, _calibration("mbot-26"))
    path.write_text(path.read_text().replace("[odometry]", "[odometry]\nwheel_base_facter = 1.01"))
    with pytest.raises(ConfigFileError, match=r"c\.toml:\d+: key 'odometry\.wheel_base_facter': unknown key "
                                              r"'wheel_base_facter' in table \[odometry\]; did you mean 'wheel_base_factor'"):
        load_calibration(path)
    path.write_text(path.read_text().replace("[meta]", "[meta]\nrobott = 'x'").replace("wheel_base_facter = 1.01", ""))
    with pytest.raises(ConfigFileError, match=r"unknown key 'robott' in table \[meta\]; did you mean 'robot'"):
        load_calibration(path)
    with pytest.raises(ValueError, match="not calibration meta keys"):
        write_calibration(tmp_path / "d.toml", Calibration(lines=_calibration("x").lines, meta={"colour": "red"}))
    assert not (tmp_path / "d.toml").exists()


@pytest.fixture
def calibration_of_26(tmp_path):
    path = tmp_path / "c26.toml"
    write_calibration(path, _calibration("mbot-26"))
    return path


def test_another_robots_calibration_is_refused_unless_forced(calibration_of_26, capsys):
    argv = ["step", "--robot", "mbot-105", "--controller", "frame-advanced", "--vx", "0.5", "--duration", "0.5",
            "--calibration", str(calibration_of_26)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"{calibration_of_26}: this calibration was made on robot 'mbot-26' but --robot is 'mbot-105'" in err
    assert "--force" in err
    assert main(argv + ["--force", "--json"]) == 0
    captured = capsys.readouterr()
    assert "made on robot 'mbot-26', used on 'mbot-105' (--force)" in captured.err
    assert "settling_time_s" in json.loads(captured.out)
    # on its own robot it is used without a word
    assert main(["step", "--robot", "mbot-26", *argv[3:], "--json"]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize("argv, flag", [
    (["umbmark", "--calibration", "CAL", "--out", "nodir/u.toml"], "--out nodir/u.toml"),
    (["calibrate", "--out", "nodir/c.toml"], "--out nodir/c.toml"),
    (["sim", "--log", "nodir/run.csv"], "--log nodir/run.csv"),
])
def test_an_output_path_is_checked_before_the_robot_moves(argv, flag, calibration_of_26, tmp_path, monkeypatch,
                                                          capsys):
    monkeypatch.chdir(tmp_path)
    argv = [a.replace("CAL", str(calibration_of_26)) for a in argv] + ["--robot", "mbot-26"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"{flag}: directory 'nodir' does not exist" in err
    assert "[" not in err.split("error:")[1]  # no progress line: nothing was driven
    assert ".tmp" not in err


def test_a_failed_atomic_write_names_the_users_file(tmp_path):
    with pytest.raises(OSError, match=re.escape(f"cannot write {tmp_path / 'nodir' / 'c.toml'}")) as info:
        write_calibration(tmp_path / "nodir" / "c.toml", _calibration("mbot-26"))
    assert ".tmp" not in str(info.value)


def test_the_lab_output_must_be_a_directory(tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    assert main(["lab", "--out", str(tmp_path / "afile")]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


@pytest.mark.parametrize("loader, suffix", [(load_profile, ".toml"), (load_calibration, ".toml"),
                                            (load_maze, ".txt"), (read_measured_positions, ".csv")])
def test_a_binary_file_is_refused_naming_the_file_and_line(loader, suffix, tmp_path):
    path = tmp_path / f"binary{suffix}"
    path.write_bytes(b"# fine\nname = \"x\"\n\xff\xfe\x00junk\n")
    with pytest.raises(ValueError) as info:
        loader(path)
    message = str(info.value)
    assert message.startswith(f"{path}:3") and "not UTF-8 text (byte 0xff" in message


@pytest.mark.parametrize("old, new, key, reason", [
    ("gear_ratio = 78.0", "gear_ratio = 1e308", "geometry.gear_ratio", "must be <= 1000, got 1e+308"),
    ("control_rate_hz = 50.0", "control_rate_hz = 1e-6", "control_rate_hz",
     "must be > 40 Hz, twice the 20 Hz derivative-filter cutoff of gains_preset heading-hold"),
    ("encoder_resolution = 20 ", "encoder_resolution = 2000000000 ", "geometry.encoder_resolution",
     "must be <= 20000"),
    ("wheel_radius_m = 0.042", "wheel_radius_m = 1e30", "geometry.wheel_radius_m", "must be <= 0.25"),
])
def test_a_value_that_would_fail_after_conversion_names_the_profile_key(tmp_path, old, new, key, reason):
    path = _variant(tmp_path, old, new)
    with pytest.raises(ConfigFileError) as info:
        load_profile(path)
    assert info.value.key == key and reason in info.value.reason
    assert str(info.value).startswith(f"{path}:{_line(path, new.split('=')[0].strip())}: key '{key}'")
    assert "SimConfig" not in str(info.value)


def test_a_directory_named_like_a_shipped_robot_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mbot-105").mkdir()
    assert load_profile("mbot-105").name == "mbot-105"
    with pytest.raises(ConfigFileError, match="is a directory"):
        load_profile("./mbot-105")


@pytest.mark.parametrize("header, message", [
    ("# cell_m: 50", "cell_m must be <= 10 m"),
    ("# cell_m: 1e300", "cell_m must be <= 10 m"),
])
def test_an_absurd_maze_cell_is_refused_naming_the_line(tmp_path, header, message):
    path = tmp_path / "m.txt"
    path.write_text(f"{header}\n#####\n#S G#\n#####\n")
    with pytest.raises(MazeError, match=re.escape(f"{path}:1:11: {message}")):
        load_maze(path)


def test_a_maze_narrower_than_the_robot_is_refused_before_driving(tmp_path, capsys):
    path = tmp_path / "narrow.txt"
    path.write_text("# cell_m: 0.15\n#####\n#S G#\n#####\n")  # mbot-105 is 0.2 m across
    assert main(["maze", "--world", str(path)]) == 2
    assert "cell_m 0.15 m is narrower than mbot-105 (0.2 m across, geometry.body_radius_m 0.1 m)" in \
        capsys.readouterr().err


def test_a_maze_that_does_not_complete_exits_one_with_its_json(capsys):
    assert main(["maze", "--world", "square", "--timeout", "1", "--json"]) == 1
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert result["completed"] is False and result["timed_out"] is True
    assert "did not complete (timed out after 1 s)" in captured.err


def test_run_json_with_nan_is_refused_naming_line_and_column(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "run.json").write_text('{"format": "botlab-run",\n "x": [1, NaN]}')
    with pytest.raises(RunDataError, match=re.escape(f"{out / 'run.json'}: not strict JSON (line 2, column 11): "
                                                     "NaN is not a JSON number")):
        load_run(out)


def test_a_profile_and_a_calibration_given_for_each_other_are_named(calibration_of_26, capsys):
    profile = load_profile("mbot-105").path
    assert main(["step", "--controller", "wheel-pid", "--vx", "0.3", "--calibration", profile]) == 2
    assert "is a robot profile, not a calibration file (a profile goes to --robot)" in capsys.readouterr().err
    assert main(["step", "--controller", "wheel-pid", "--vx", "0.3", "--robot", str(calibration_of_26)]) == 2
    assert "is a calibration file, not a robot profile" in capsys.readouterr().err
