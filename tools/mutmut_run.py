#!/usr/bin/env python3
"""mutmut 3 for botlab's Python layer, run from a scratch copy (`make mutate`).

Usage (from the scratch directory that holds src/, tests/ and pyproject.toml):
    python tools/mutmut_run.py run --max-children 2     # any mutmut command
    python tools/mutmut_run.py sample --fraction 0.1 --seed 1 --max-children 2
                                                        # a stratified random sample of the mutants
    python tools/mutmut_run.py score [--survivors] [--sample]   # the score, from mutmut's own results

Why a sample: the run over every package is 16,957 mutants, more than ten core-hours of
tests here (docs/reliability.md, "Python layer: mutmut").  `sample` draws the same
fraction of every module's mutants (seeded, so a rerun draws the same ones), lists them
in mutants/sample.txt and runs only those; `score --sample` estimates each package's
score from them, with a 95 % (Wilson) interval.

Why a wrapper: the editable install of botlab (scikit-build-core's "redirect"
mode) puts an import hook at the front of sys.meta_path that maps every
`botlab.*` module to the working tree's src/, whatever sys.path says.  mutmut
puts its mutants/src first on sys.path; with the hook in place the tests
would import the unmutated sources and every mutant would "survive".  The
wrapper drops that hook before mutmut starts (its forked workers inherit the
change), and the scratch copy of src/botlab carries the compiled botlab._core,
so the extension still resolves from mutants/src.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

def detach_editable_install() -> None:
    """Runs before mutmut: drops the editable install's import hook (module
    docstring).  The tests' own subprocesses (`python -m botlab.cli serve`, ...)
    would get the hook back from its .pth file and import the working tree, which
    may change under a long run: the hook steps aside for a build dir named in
    SKBUILD_EDITABLE_SKIP, and PYTHONPATH points them at the mutants (which carry
    the compiled core), so they run the snapshot and, with mutmut's
    MUTANT_UNDER_TEST inherited, the mutant."""
    hooks = [f for f in sys.meta_path if "_editable_skbc" in type(f).__module__]
    sys.meta_path[:] = [f for f in sys.meta_path if f not in hooks]
    for hook in hooks:
        if getattr(hook, "path", None):
            os.environ["SKBUILD_EDITABLE_SKIP"] = os.pathsep.join(
                p for p in (os.environ.get("SKBUILD_EDITABLE_SKIP", ""), hook.path) if p)
    os.environ["PYTHONPATH"] = os.pathsep.join(
        p for p in (os.path.abspath("mutants/src"), os.environ.get("PYTHONPATH", "")) if p)


def score(show_survivors: bool) -> int:
    mutmut = [sys.executable, __file__]
    subprocess.run(mutmut + ["export-cicd-stats"], check=True, capture_output=True)
    stats = json.loads(Path("mutants/mutmut-cicd-stats.json").read_text())
    killed, total = stats["killed"], stats["total"]
    others = {k: v for k, v in stats.items() if k not in ("killed", "survived", "total") and v}
    print(f"Python layer mutation score (mutmut): {killed}/{total} killed ({100.0 * killed / max(total, 1):.0f} %), "
          f"{stats['survived']} survived" + (f", other: {others}" if others else ""))
    results = subprocess.run(mutmut + ["results"], check=True, capture_output=True, text=True).stdout
    per_file: dict[str, list[str]] = {}
    for line in results.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if status == "survived":
            module = name.split(".x_")[0].split(".xǁ")[0]
            per_file.setdefault(module, []).append(name)
    for module, names in sorted(per_file.items()):
        print(f"  {module}: {len(names)} survived")
        if show_survivors:
            for name in names:
                print(f"    {name}")
    return 0


SAMPLE_FILE = Path("mutants/sample.txt")


def module_of(mutant: str) -> str:
    """botlab.report.lcmlog for botlab.report.lcmlog.x_read__mutmut_3 or its method mutants."""
    return mutant.split(".x_")[0].split(".x\u01c1")[0]


def stratified_sample(names: list[str], fraction: float, seed: int) -> list[str]:
    """`fraction` of each module's mutants (at least one), drawn with a generator seeded
    by the seed and the module's name: the same draw on any machine and in any order."""
    by_module: dict[str, list[str]] = defaultdict(list)
    for name in sorted(names):
        by_module[module_of(name)].append(name)
    chosen = []
    for module, members in sorted(by_module.items()):
        count = min(len(members), max(1, round(fraction * len(members))))
        chosen += random.Random(f"{seed}:{module}").sample(members, count)
    return sorted(chosen)


def run_sample(fraction: float, seed: int, max_children: int) -> int:
    """mutmut's own run (generation, stats, clean tests) with its mutants cut to the sample."""
    import mutmut.__main__ as mm

    names: list[str] = []  # filled once the mutants exist; mutmut's run reads it afterwards
    collect = mm.collect_source_file_mutation_data

    def collect_sample(*, mutant_names):
        mutants, by_path = collect(mutant_names=())
        if mutant_names is names:
            if not names:
                names[:] = stratified_sample([name for _, name, _ in mutants], fraction, seed)
                SAMPLE_FILE.write_text("".join(f"{name}\n" for name in names))
                print(f"sampled {len(names)} of {len(mutants)} mutants (fraction {fraction:g}, seed {seed}): "
                      f"{SAMPLE_FILE}", flush=True)
            chosen = set(names)
            mutants = [entry for entry in mutants if entry[1] in chosen]
        return mutants, by_path

    mm.collect_source_file_mutation_data = collect_sample
    mm._run(names, max_children)
    return 0


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a proportion k / n."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def sample_score(show_survivors: bool) -> int:
    """Per package: mutants, sampled, killed, survived, no tests, and the killed share
    of the sampled mutants that tests ran (with its interval); all: weighted by each
    module's mutants (the stratified estimate)."""
    results = subprocess.run([sys.executable, __file__, "results", "--all", "true"], check=True,
                             capture_output=True, text=True).stdout
    status = {}
    for line in results.splitlines():
        name, _, state = line.strip().rpartition(": ")
        status[name] = state
    sampled = SAMPLE_FILE.read_text().split()
    population: dict[str, int] = defaultdict(int)
    for name in status:
        population[module_of(name)] += 1
    rows: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    survivors = []
    for name in sampled:
        state = status.get(name, "missing")
        module = module_of(name)
        package = ".".join(module.split(".")[:2])
        for key in (package, "all"):
            rows[key][state] += 1
        if state == "survived":
            survivors.append(name)
    weighted = tested_weight = 0.0
    per_module: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for name in sampled:
        per_module[module_of(name)][status.get(name, "missing")] += 1
    for module, counts in per_module.items():
        tested = counts["killed"] + counts["timeout"] + counts["survived"]
        if tested:
            share = population[module] * tested / sum(counts.values())   # the module's tested mutants
            weighted += share * (counts["killed"] + counts["timeout"]) / tested
            tested_weight += share
    print("| package | mutants | sampled | killed | timeout | survived | no tests | not checked | killed of tested (95 % interval) |")
    print("|---|---|---|---|---|---|---|---|---|")
    packages = defaultdict(int)
    for module, n in population.items():
        packages[".".join(module.split(".")[:2])] += n
    for key in sorted(rows, key=lambda k: (k == "all", k)):
        c = rows[key]
        killed = c["killed"] + c["timeout"]
        tested = killed + c["survived"]
        low, high = wilson(killed, tested)
        total = sum(population.values()) if key == "all" else packages[key]
        share = f"{100 * killed / tested:.0f} % ({100 * low:.0f}-{100 * high:.0f} %)" if tested else "-"
        print(f"| {key} | {total} | {sum(c.values())} | {c['killed']} | {c['timeout']} | {c['survived']} | "
              f"{c['no tests']} | {c['not checked'] + c['missing']} | {share} |")
    if tested_weight:
        print(f"\nstratified estimate over every module's tested mutants: {100 * weighted / tested_weight:.1f} % killed")
    if show_survivors:
        for name in survivors:
            print(f"  survived: {name}")
    return 0


def main() -> int:
    detach_editable_install()
    if sys.argv[1:2] == ["sample"]:
        parser = argparse.ArgumentParser(prog="mutmut_run.py sample")
        parser.add_argument("--fraction", type=float, default=0.1)
        parser.add_argument("--seed", type=int, default=1)
        parser.add_argument("--max-children", type=int, default=2)
        args = parser.parse_args(sys.argv[2:])
        if not 0.0 < args.fraction <= 1.0:
            parser.error(f"--fraction {args.fraction}: a share of the mutants, in (0, 1]")
        sys.argv[1:] = ["run"]  # mutmut reads its command line for its own options
        return run_sample(args.fraction, args.seed, args.max_children)
    if sys.argv[1:2] == ["score"]:
        if "--sample" in sys.argv[2:]:
            return sample_score("--survivors" in sys.argv[2:])
        return score("--survivors" in sys.argv[2:])
    from mutmut.__main__ import cli

    sys.argv[0] = "mutmut"
    return cli()


if __name__ == "__main__":
    sys.exit(main())
