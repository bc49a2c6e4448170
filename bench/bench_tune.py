"""botlab tune's figures (run by `make bench`, never by the tests).

1. A default tune, as a user types it: `botlab tune --robot mbot-105 --loop
   wheel --robust mbot-105 mbot-26 --out FILE` (the default 200-plant Monte
   Carlo set, 60 evaluations, the default workers; the motors calibrated
   first since no --calibration is given), wall time of the whole command.
   Goal: under a minute.  Also the nominal tune (no --robust) through the API.
2. Monte Carlo throughput: the 200-plant set evaluated for one gain set,
   `--repeats` times, with 1 and with 2 workers of the local process pool
   (after a first, warm-up evaluation: the workers' start-up is paid once per
   tune, not per evaluation); plants per second and the speed-up.  Goal:
   near-linear, a speed-up of at least 1.7 with 2 workers.  With Ray
   installed, Ray local with 2 workers too.  The method for more workers is
   the same: `--workers N` (or a Ray cluster's CPUs) and this ratio.

    python bench/bench_tune.py [--repeats N] [--json]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_cli import botlab_executable  # this folder: each benchmark runs as a script from it
from botlab.core.drive import preset_gains
from botlab.tune import EvalContext, Evaluator, monte_carlo_plants, profile_ref, tune
from botlab.tune.objective import WHEEL_STEPS

GOAL_TUNE_S = 60.0
GOAL_SPEEDUP = 1.7


def default_tune_s() -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run([botlab_executable(), "tune", "--robot", "mbot-105", "--loop", "wheel", "--robust",
                        "mbot-105", "mbot-26", "--out", str(Path(tmp) / "tuned.toml"), "--json"],
                       capture_output=True, check=True)
        return time.perf_counter() - start


def throughput(context: EvalContext, workers: int, repeats: int, ray: str | None = None) -> float:
    """Plants evaluated per second, the pool warm."""
    gains = preset_gains("frame-advanced")
    with Evaluator(context, workers=workers, ray_address=ray) as evaluator:
        evaluator.evaluate(gains)
        start = time.perf_counter()
        for _ in range(repeats):
            evaluator.evaluate(gains)
        elapsed = time.perf_counter() - start
    return repeats * len(context.plants) / elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    tune_s = default_tune_s()
    start = time.perf_counter()
    nominal = tune("mbot-105", "wheel")
    nominal_s = time.perf_counter() - start
    plants = tuple(monte_carlo_plants([profile_ref("mbot-105"), profile_ref("mbot-26")], 200, seed=1))
    context = EvalContext("wheel", plants, preset_gains("frame-advanced"), {}, WHEEL_STEPS)
    one = throughput(context, 1, args.repeats)
    two = throughput(context, 2, args.repeats)
    ray = throughput(context, 2, args.repeats, ray="local") if importlib.util.find_spec("ray") else None
    speedup = two / one
    results = {"default_tune_s": tune_s, "nominal_tune_s": nominal_s, "nominal_itae_before": nominal.itae_before,
               "nominal_itae_after": nominal.itae_after, "plants_per_s_1_worker": one, "plants_per_s_2_workers": two,
               "speedup_2_workers": speedup, "plants_per_s_ray_local_2": ray, "goal_tune_s": GOAL_TUNE_S,
               "goal_speedup": GOAL_SPEEDUP}
    if args.json:
        print(json.dumps(results))
    else:
        print(f"botlab tune --robust mbot-105 mbot-26 (200 plants, 60 evaluations, motors calibrated first): "
              f"{tune_s:.1f} s (goal < {GOAL_TUNE_S:g} s: {'met' if tune_s < GOAL_TUNE_S else 'MISSED'})")
        print(f"nominal tune (API, mbot-105 on the mat): {nominal_s:.2f} s, ITAE {nominal.itae_before:.4f} -> "
              f"{nominal.itae_after:.4f} s^2 ({100 * (1 - nominal.itae_after / nominal.itae_before):.0f} % lower)")
        print(f"Monte Carlo evaluation, 200 plants x {args.repeats}: 1 worker {one:.0f} plants/s, 2 workers "
              f"{two:.0f} plants/s: speed-up {speedup:.2f} (goal >= {GOAL_SPEEDUP:g}: "
              f"{'met' if speedup >= GOAL_SPEEDUP else 'MISSED'})")
        if ray is not None:
            print(f"  Ray local, 2 workers: {ray:.0f} plants/s ({ray / one:.2f} x one worker)")
    return 0 if tune_s < GOAL_TUNE_S else 1


if __name__ == "__main__":
    sys.exit(main())
