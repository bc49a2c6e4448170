"""The benchmarks (make bench) are not run by the tests, so a rename in the
package can break them unseen (bench_soak imported a function from the
module it had left).  Every ``from botlab... import name`` in bench/ must
resolve."""

from __future__ import annotations

import ast
import importlib
import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


def _imports():
    for script in sorted(BENCH.glob("*.py")):
        for node in ast.walk(ast.parse(script.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("botlab"):
                for alias in node.names:
                    yield script.name, node.module, alias.name


@pytest.mark.parametrize(("script", "module", "name"), list(_imports()))
def test_every_botlab_name_a_benchmark_imports_exists(script, module, name):
    imported = importlib.import_module(module)
    assert hasattr(imported, name) or importlib.util.find_spec(f"{module}.{name}") is not None, \
        f"{script}: from {module} import {name}"
