"""make mutate's inputs stay in step with the sources (docs/reliability.md, "Mutation
testing"): a C mutation whose text an edit removed would test nothing, and eight had gone
stale unnoticed between issue 10 and issue 18, so pytest checks them on every run."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_c_mutation_matches_its_source_once():
    done = subprocess.run([sys.executable, str(ROOT / "tools" / "mutate_c.py"), "--check"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_the_c_mutations_cover_the_modules_added_since_issue_13():
    listed = subprocess.run([sys.executable, str(ROOT / "tools" / "mutate_c.py"), "--list"],
                            capture_output=True, text=True, check=True).stdout
    for source in ("core/src/mbot_serial.c", "core/src/maneuver.c", "core/src/plan.c"):
        assert listed.count(source) >= 5, source


def test_mutmut_mutates_the_new_packages_and_runs_existing_tests():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]
    for package in ("mbot", "tune", "view", "report"):
        assert f"src/botlab/{package}/*.py" in config["only_mutate"]
    for pattern in config["only_mutate"]:
        assert list(ROOT.glob(pattern)), pattern
    for test_file in config["pytest_add_cli_args_test_selection"]:
        assert (ROOT / test_file).is_file(), test_file
