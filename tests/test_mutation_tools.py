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


def _mutmut_run():
    import importlib.util

    spec = importlib.util.spec_from_file_location("mutmut_run_under_test", ROOT / "tools" / "mutmut_run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # main() alone detaches the editable install
    return module


def test_the_mutant_sample_takes_the_same_share_of_every_module_and_is_reproducible():
    tool = _mutmut_run()
    names = [f"botlab.a.x_f__mutmut_{i}" for i in range(1, 201)] + \
        [f"botlab.b.x\u01c1C\u01c1m__mutmut_{i}" for i in range(1, 31)] + ["botlab.c.x_g__mutmut_1"]
    assert tool.module_of(names[0]) == "botlab.a" and tool.module_of(names[200]) == "botlab.b"
    sample = tool.stratified_sample(names, 0.1, seed=1)
    by_module = {m: sum(tool.module_of(n) == m for n in sample) for m in ("botlab.a", "botlab.b", "botlab.c")}
    assert by_module == {"botlab.a": 20, "botlab.b": 3, "botlab.c": 1}  # round(0.1 N), at least one
    assert tool.stratified_sample(list(reversed(names)), 0.1, seed=1) == sample  # order-free
    assert tool.stratified_sample(names, 0.1, seed=2) != sample
    assert tool.stratified_sample(names, 1.0, seed=1) == sorted(names)


def test_the_wilson_interval_of_the_score_is_the_textbook_one():
    low, high = _mutmut_run().wilson(80, 100)   # Wilson (1927) for 80 of 100: 0.7112 to 0.8666
    assert abs(low - 0.7112) < 1e-4 and abs(high - 0.8666) < 1e-4
    assert _mutmut_run().wilson(0, 0) == (0.0, 1.0)
