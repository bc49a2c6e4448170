"""The guard of the results (docs/architecture.md, "The guard of the results"): the
lab's metrics for mbot-105 at seed 1, compared with the recorded file leaf by leaf.

Integers, strings, booleans and nulls must be equal.  A float may differ from its
recorded value by REL_TOL of its size or ABS_TOL, whichever is larger, because the
Python side's sums and fits (numpy's BLAS dot products and least squares, whose kernels
OpenBLAS and numpy pick by CPU) come out in another order on another CPU.  Why these two
numbers, and why no real change hides under them, is written in docs/architecture.md.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

GOLDEN = Path(__file__).parent / "data" / "golden-lab-mbot-105-seed-1.json"
# what legitimately differs between two runs of the same lab: wall time and paths
UNSTABLE_META = ("profile_path", "date_utc", "command_line", "durations_s")
# Reordering a float64 sum of n terms moves it by at most about n * 2.2e-16 of the
# terms' sum (Higham, "Accuracy and Stability of Numerical Algorithms", 4.2): 6e-13 for
# the lab's longest sums (2,700 samples), a few times more where a fit's intercept
# cancels.  1e-9 is three orders above that and about two below the smallest relative
# change a real difference in the float32 simulator makes (one float32 ulp: 6e-8).
REL_TOL = 1e-9
# For values near zero (errors that cancel to nanometres): 0.1 nm, 0.1 ns, 0.1 nrad,
# 600 times below a float32 pose's resolution at 1 m (6e-8 m).
ABS_TOL = 1e-10


def differences(expected, got, path=""):
    """Every leaf path where two JSON values differ beyond the guard's tolerance."""
    if isinstance(expected, dict) and isinstance(got, dict):
        found = [f"{path}.{k}: missing" for k in expected.keys() - got.keys()]
        found += [f"{path}.{k}: unexpected" for k in got.keys() - expected.keys()]
        for key in sorted(expected.keys() & got.keys()):
            found += differences(expected[key], got[key], f"{path}.{key}")
        return found
    if isinstance(expected, list) and isinstance(got, list) and len(expected) == len(got):
        return [d for i, (e, g) in enumerate(zip(expected, got)) for d in differences(e, g, f"{path}[{i}]")]
    if type(expected) is float and type(got) is float:
        if math.isclose(expected, got, rel_tol=REL_TOL, abs_tol=ABS_TOL):
            return []
    elif expected == got and type(expected) is type(got):
        return []
    return [f"{path}: {expected!r} -> {got!r}"]


def stable(metrics: dict) -> dict:
    """The metrics without what differs between two runs of one lab (a copy)."""
    metrics = json.loads(json.dumps(metrics))
    for key in UNSTABLE_META:
        metrics["meta"].pop(key, None)
    return metrics


def run_lab(out: Path, robot: str = "mbot-105", env: dict | None = None) -> dict:
    """`botlab lab --robot ROBOT --seed 1 --json` in a fresh interpreter: its metrics."""
    done = subprocess.run([sys.executable, "-m", "botlab.cli", "lab", "--robot", robot, "--seed", "1",
                           "--out", str(out), "--json"], capture_output=True, text=True,
                          env=None if env is None else {**os.environ, **env})
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def numpy_dispatch_features() -> list[str]:
    """The CPU features numpy dispatches to on this machine beyond its baseline: all of
    them can be switched off with NPY_DISABLE_CPU_FEATURES (x86-64's AVX2, FMA3,
    AVX512 families; aarch64's ASIMDHP, SVE, ...)."""
    from numpy._core import _multiarray_umath as umath

    return sorted(name for name in umath.__cpu_dispatch__ if umath.__cpu_features__.get(name))
