"""What the maze experiment offers its callers (the CLI's defaults): plain
data, so the command line can show it without loading the experiment."""

from __future__ import annotations

from importlib import resources

DEFAULT_TIMEOUT_S = 120.0


def shipped_worlds() -> list[str]:
    """Names of the mazes shipped in the package (``botlab/worlds/*.txt``)."""
    folder = resources.files("botlab") / "worlds"
    return sorted(p.name[:-4] for p in folder.iterdir() if p.name.endswith(".txt"))
