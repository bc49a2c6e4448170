"""The command line starts fast because parsing it imports nothing heavy:
neither numpy nor matplotlib nor any experiment's code (run.py, section.py,
the registry, the report), whatever the command (docs/architecture.md).
Start-up time itself is measured by bench/bench_cli.py, not here."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from botlab.cli.commands import COMMAND_MODULES

HEAVY = ("numpy", "matplotlib", "botlab.report", "botlab.sim", "botlab.calibration", "botlab.experiments.registry",
         "botlab.experiments.lab", "botlab.mbot", "lcm", "foxglove", "mcap")

PROBE = """
import json, sys
from botlab.cli.app import build_parser
parser = build_parser()
argv = json.loads(sys.argv[1])
try:
    parser.parse_args(argv)
except SystemExit:
    pass
print(json.dumps(sorted(m for m in sys.modules)))
"""


def _loaded(argv: list[str]) -> list[str]:
    out = subprocess.run([sys.executable, "-c", PROBE, json.dumps(argv)], capture_output=True, text=True,
                         check=True, timeout=60)
    return json.loads(out.stdout.splitlines()[-1])


def _heavy(modules: list[str]) -> list[str]:
    def heavy(name: str) -> bool:
        if any(name == h or name.startswith(h + ".") for h in HEAVY):
            return True
        # an experiment's code; its options.py (plain data for the choices) is allowed
        parts = name.split(".")
        return len(parts) >= 4 and parts[:2] == ["botlab", "experiments"] and parts[3] != "options"
    return [m for m in modules if heavy(m)]


@pytest.mark.parametrize("argv", [["--help"], ["step", "--controller", "wheel-pid", "--vx", "0.2"],
                                  ["maze", "--world", "botlab"], ["serve", "--serial-link", "/tmp/x"]])
def test_parsing_a_command_line_imports_nothing_heavy(argv):
    assert _heavy(_loaded(argv)) == []


@pytest.mark.parametrize("module", COMMAND_MODULES)
def test_every_subcommands_help_imports_nothing_heavy(module):
    name = module.replace("_", "-")
    assert _heavy(_loaded([name, "--help"])) == []


def test_the_probe_sees_a_heavy_import_when_there_is_one():
    """The check itself: importing an experiment's run module is seen."""
    code = "import botlab.experiments.step.run"
    out = subprocess.run([sys.executable, "-c", code + "; import sys, json; print(json.dumps(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=True, timeout=60)
    assert "botlab.experiments.step.run" in _heavy(json.loads(out.stdout))
    assert "numpy" in _heavy(json.loads(out.stdout))
