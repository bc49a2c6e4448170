"""The CLI: --help everywhere, one JSON object on stdout, clear errors."""

import importlib
import json
import subprocess
import sys

import pytest

from botlab.cli.app import build_parser, main
from botlab.cli.commands import COMMAND_MODULES


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "botlab.cli", *args], capture_output=True, text=True)


COMMAND_NAMES = [importlib.import_module(f"botlab.cli.commands.{m}").NAME for m in COMMAND_MODULES]


@pytest.mark.parametrize("command", COMMAND_NAMES)
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert "usage: botlab " + command in capsys.readouterr().out


def test_version_json():
    from botlab import __version__

    done = run_cli("version", "--json")
    assert done.returncode == 0
    assert json.loads(done.stdout) == {"version": __version__}


def test_demo_json_is_one_object_with_metrics():
    done = run_cli("demo", "--json", "--duration", "1.0")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)  # exactly one JSON document
    for mode in ("open_loop", "wheel_pid"):
        assert set(result[mode]) == {"rise_time_s", "overshoot_pct", "settling_time_s",
                                     "steady_state_error", "iae", "itae"}
    # feedback reduces the error the uncalibrated feed-forward leaves
    assert result["wheel_pid"]["iae"] < result["open_loop"]["iae"]


def test_unknown_robot_is_a_clear_error():
    done = run_cli("demo", "--robot", "mbot-999")
    assert done.returncode == 2
    assert "unknown robot 'mbot-999'" in done.stderr and "mbot-105" in done.stderr
    assert done.stdout == ""


def test_experiment_commands_share_robot_seed_json():
    parser = build_parser()
    args = parser.parse_args(["demo", "--robot", "mbot-26", "--seed", "7", "--json"])
    assert (args.robot, args.seed, args.json) == ("mbot-26", 7, True)
