#!/usr/bin/env python3
"""mutmut 3 for botlab's Python layer, run from a scratch copy (`make mutate`).

Usage (from the scratch directory that holds src/, tests/ and pyproject.toml):
    python tools/mutmut_run.py run --max-children 2     # any mutmut command
    python tools/mutmut_run.py score [--survivors]      # the score, from mutmut's own results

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

import json
import subprocess
import sys
from pathlib import Path

sys.meta_path[:] = [f for f in sys.meta_path if "_editable_skbc" not in type(f).__module__]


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


def main() -> int:
    if sys.argv[1:2] == ["score"]:
        return score("--survivors" in sys.argv[2:])
    from mutmut.__main__ import cli

    sys.argv[0] = "mutmut"
    return cli()


if __name__ == "__main__":
    sys.exit(main())
