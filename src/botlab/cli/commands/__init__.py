"""CLI subcommands: one module each, listed here in the order --help shows them.

A command module defines NAME, HELP, ``configure(parser)`` and
``run(args) -> dict | None``; the dict is what ``--json`` prints.
"""

COMMAND_MODULES: tuple[str, ...] = (
    "lab",
    "calibrate",
    "step",
    "odometry_check",
    "square",
    "maze",
    "umbmark",
    "tune",
    "sim",
    "serve",
    "report",
    "demo",
    "version",
)
