"""Re-records tests/data/golden-lab-mbot-105-seed-1.json: the lab's metrics for
`--robot mbot-105 --seed 1`, timings and paths aside, that
tests/test_lab.py::test_lab_reproduces_the_golden_metrics holds every later
run to, within the tolerance of tests/golden.py.  Run it only for a deliberate change of results, and say
why in the commit (docs/architecture.md, "The guard of the results").

    .venv/bin/python tools/golden_lab.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "data" / "golden-lab-mbot-105-seed-1.json"
sys.path.insert(0, str(ROOT / "tests"))
from golden import UNSTABLE_META  # noqa: E402  (one list, the test's)


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        done = subprocess.run([sys.executable, "-m", "botlab.cli", "lab", "--robot", "mbot-105", "--seed", "1",
                               "--out", str(Path(tmp) / "report"), "--json"], capture_output=True, text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stderr)
        return done.returncode
    metrics = json.loads(done.stdout)
    for key in UNSTABLE_META:
        metrics["meta"].pop(key, None)
    temporary = GOLDEN.with_suffix(".json.tmp")
    temporary.write_text(json.dumps(metrics, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    temporary.replace(GOLDEN)
    print(f"wrote {GOLDEN.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
