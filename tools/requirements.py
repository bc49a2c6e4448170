"""Prints the pinned requirements of pyproject.toml, one per line, so the
Makefile installs exactly what pyproject declares (one list, not two).

    python tools/requirements.py build runtime test   # build-system, dependencies, an extra
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def requirements(groups: list[str]) -> list[str]:
    data = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))
    extras = data["project"].get("optional-dependencies", {})
    out: list[str] = []
    for group in groups:
        if group == "build":
            out += data["build-system"]["requires"]
        elif group == "runtime":
            out += data["project"]["dependencies"]
        elif group in extras:
            out += extras[group]
        else:
            raise SystemExit(f"{PYPROJECT}: no requirement group {group!r} "
                             f"(build, runtime, {', '.join(extras)})")
    return list(dict.fromkeys(out))


if __name__ == "__main__":
    print("\n".join(requirements(sys.argv[1:])))
