"""The first commands a newcomer types, and one spelling for every value.

Defect 1: `botlab --help` crashed on a '%' in a subcommand's help, plain
`botlab` listed nothing.  Defect 11: `step --controller frame-advanced` but
`sim --mode frame_advanced`, each refusing the other's spelling; `--speed`
was m/s in `square` but slow|fast in `maze`.
"""

import json
import pathlib
import re
import subprocess
import sys

import pytest

from botlab.cli import main
from botlab.core.drive import DRIVE_MODES, GAINS_PRESETS
from botlab.core.path_follower import CONTROLLER_NAMES
from botlab.robot.profile import ODOMETRY_INTEGRATORS, load_profile
from botlab.sim import IMU_FAULTS, TERRAINS


def botlab(*args: str) -> subprocess.CompletedProcess:
    """The installed command, as a user runs it (its own process and signals)."""
    return subprocess.run([sys.executable, "-m", "botlab.cli", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_top_level_help_lists_every_command(flag):
    done = botlab(flag)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    for name in ("lab", "calibrate", "step", "odometry-check", "square", "maze", "umbmark", "sim", "report"):
        assert re.search(rf"^\s+{re.escape(name)}\b", done.stdout, re.M), name
    # the '%' of odometry-check's help is printed, not taken for a format
    assert "in %" in done.stdout


def test_plain_botlab_lists_the_commands_and_is_a_usage_error():
    done = botlab()
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert "odometry-check" in done.stdout and "COMMAND --help" in done.stdout


def _help(command: str, capsys) -> str:
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command, flag, values", [
    ("sim", "--mode", [m for m in DRIVE_MODES if m != "pwm"]),
    ("sim", "--terrain", TERRAINS),
    ("step", "--controller", ["open-loop", "wheel-pid", "frame-simple", "frame-advanced", "heading-hold"]),
    ("step", "--terrain", TERRAINS),
    ("square", "--heading", ["odometry", "gyrodometry"]),
    ("maze", "--controller", list(CONTROLLER_NAMES)),
    ("maze", "--limits", ["slow", "fast"]),
])
def test_help_shows_the_accepted_values(command, flag, values, capsys):
    text = _help(command, capsys)
    assert f"{flag} {{{','.join(values)}}}" in text.replace("\n", " ").replace("  ", " ") or \
        "{" + ",".join(values) + "}" in text


def test_one_spelling_everywhere():
    # what botlab lists, the profile holds and the CLI takes: words joined by '-'
    for names in (DRIVE_MODES, GAINS_PRESETS, ODOMETRY_INTEGRATORS, IMU_FAULTS, TERRAINS, tuple(CONTROLLER_NAMES)):
        assert all("_" not in n for n in names), names
    assert load_profile("mbot-105").control.gains_preset == "heading-hold"
    assert "frame-advanced" in DRIVE_MODES and "exact-arc" in ODOMETRY_INTEGRATORS and "never-starts" in IMU_FAULTS


@pytest.mark.parametrize("spelling", ["frame-advanced", "frame_advanced"])
def test_sim_and_step_take_the_same_spelling_and_the_alias(spelling, capsys):
    assert main(["sim", "--duration", "0.2", "--mode", spelling, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mode"] == "frame-advanced"
    assert main(["step", "--controller", spelling, "--vx", "0.3", "--duration", "0.3", "--json"]) == 0
    assert "settling_time_s" in json.loads(capsys.readouterr().out)


def test_a_profile_written_with_underscores_still_loads(tmp_path):
    body = pathlib.Path(load_profile("mbot-105").path).read_text()
    body = body.replace('gains_preset = "heading-hold"', 'gains_preset = "frame_advanced"')
    body = body.replace('odometry_integrator = "midpoint"', 'odometry_integrator = "exact_arc"')
    path = tmp_path / "old-spelling.toml"
    path.write_text(body)
    profile = load_profile(path)
    assert (profile.control.gains_preset, profile.control.odometry_integrator) == ("frame-advanced", "exact-arc")


def test_speed_is_metres_per_second_in_maze_as_in_square(capsys):
    square_help, maze_help = _help("square", capsys), _help("maze", capsys)
    assert "--speed SPEED" in square_help and "m/s" in square_help
    assert "--speed M_S" in maze_help and "--limits" in maze_help
    # --speed 0.3 in the maze is the speed limit in m/s
    code = main(["maze", "--world", "square", "--speed", "0.3", "--turn-rate", "1.5", "--timeout", "0.5", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 1  # 0.5 s is too short to finish: not completed
    assert (result["vmax_m_s"], result["wmax_rad_s"], result["limits"]) == (0.3, 1.5, "slow")


def test_maze_speed_words_are_read_as_the_limits_with_a_note(capsys):
    code = main(["maze", "--world", "square", "--speed", "fast", "--timeout", "0.5", "--json"])
    captured = capsys.readouterr()
    assert code == 1
    assert json.loads(captured.out)["limits"] == "fast"
    assert "--speed takes m/s" in captured.err
    assert main(["maze", "--speed", "fast", "--limits", "slow"]) == 2
