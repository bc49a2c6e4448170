"""Atheris (libFuzzer for Python) harnesses of the file loaders.

    python fuzz/fuzz_loaders.py profile|calibration|maze [libFuzzer flags] [corpus dirs]

Each input's bytes are written to a file and handed to the file-level entry
point (load_profile, load_calibration, load_maze), as a user's file would be.
The contract checked: the file loads, or it is refused with a ValueError
that names the file (ConfigFileError, MazeError).  Anything else is a
finding: a UnicodeDecodeError (a ValueError, but not a refusal: it names no
file), KeyError, TypeError, OverflowError, RecursionError...
"""

from __future__ import annotations

import inspect
import os
import sys
import tempfile
import traceback

import atheris  # noqa: I001

from botlab.calibration.store import load_calibration  # noqa: E402
from botlab.experiments.maze.world import load_maze  # noqa: E402
from botlab.robot.profile import load_profile  # noqa: E402

INSTRUMENTED = ("botlab", "tomllib")


def instrument_loaded_modules() -> int:
    """Coverage feedback for the loaders and the TOML parser they feed.

    atheris.instrument_imports() misses botlab's modules (the editable
    install loads them through its own finder) and instrument_all() takes
    15 s here, so the functions and methods of just these packages are
    instrumented in place."""
    count = 0
    seen: set[int] = set()

    def visit(obj: object) -> None:
        nonlocal count
        if isinstance(obj, (staticmethod, classmethod)):
            obj = obj.__func__
        if isinstance(obj, property):
            for accessor in (obj.fget, obj.fset):
                if accessor is not None:
                    visit(accessor)
            return
        if id(obj) in seen or not str(getattr(obj, "__module__", "")).startswith(INSTRUMENTED):
            return
        seen.add(id(obj))
        if inspect.isfunction(obj):
            atheris.instrument_func(obj)
            count += 1
        elif inspect.isclass(obj):
            for member in vars(obj).values():
                visit(member)

    for name, module in list(sys.modules.items()):
        if name.split(".")[0] in INSTRUMENTED:
            for obj in list(vars(module).values()):
                visit(obj)
    return count

LOADERS = {
    "profile": (load_profile, "robot.toml"),
    "calibration": (load_calibration, "calibration.toml"),
    "maze": (load_maze, "maze.txt"),
}


class UndocumentedRefusal(AssertionError):
    """A ValueError that does not name the file it refused."""


def make_test_one(harness: str):
    loader, file_name = LOADERS[harness]
    path = os.path.join(tempfile.mkdtemp(prefix=f"botlab-fuzz-{harness}-"), file_name)

    def test_one(data: bytes) -> None:
        with open(path, "wb") as handle:
            handle.write(data)
        try:
            loader(path)
        except UnicodeError:
            raise
        except ValueError as error:
            if path not in str(error):
                # atheris prints only the last traceback: carry the loader's one.
                where = "".join(traceback.format_exception(error))
                raise UndocumentedRefusal(f"a refusal without the file name:\n{where}") from error

    return test_one


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in LOADERS:
        sys.exit(f"usage: {sys.argv[0]} {'|'.join(LOADERS)} [libFuzzer flags] [corpus dirs]")
    harness = sys.argv.pop(1)
    instrument_loaded_modules()
    atheris.Setup(sys.argv, make_test_one(harness))
    atheris.Fuzz()


if __name__ == "__main__":
    main()
