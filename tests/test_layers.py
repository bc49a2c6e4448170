"""The import picture of src/botlab (docs/architecture.md, "Layers"): the
robot description's modules stack without a circle and no import runs back
up; the profile's dataclasses are made from the key tables; module
docstrings stay short."""

from __future__ import annotations

import ast
import dataclasses
import re
from pathlib import Path

import pytest

from botlab.core.keys import REQUIRED, Derived

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

# The robot description's layers, lowest first: a module may import its own
# layer and those below, never one above (docs/architecture.md states the same
# order: the test below holds the two equal).  A module is in the layer of the
# longest prefix that names it; a botlab module in no layer (experiments, cli,
# mbot, tune, ...) sits above them all.
LAYERS = (
    ("core", ("botlab._core", "botlab.core", "botlab.tomlkeys", "botlab.names", "botlab.atomic", "botlab.errors")),
    ("calibration", ("botlab.calibration",)),
    ("robot", ("botlab.robot",)),
    ("sim", ("botlab.sim",)),
    # the loader checks a profile by building a Simulator; the firmware image's
    # config generator loads a profile
    ("profile", ("botlab.robot.profile", "botlab.robot.firmware_config")),
)
# No docstring of a module of src/botlab runs longer than this many lines: a
# few lines of what the module is for and a pointer to its docs page.
MAX_MODULE_DOCSTRING_LINES = 15


def modules(src: Path) -> dict[str, Path]:
    found = {}
    for path in (src / "botlab").rglob("*.py"):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def _type_checking(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (
        (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
        or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"))


def _import_nodes(tree: ast.AST):
    """Every import that can run: at module level and inside functions (lazy
    imports), but not under ``if TYPE_CHECKING:`` (never executed)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if _type_checking(node):
            stack.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def imports_of(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The botlab modules `name` imports, with the packages whose
    ``__init__`` an import runs (a package's own modules excepted)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    targets = set()
    for node in _import_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
            continue
        base = node.module or ""
        if node.level:
            parts = package.split(".")[: len(package.split(".")) - node.level + 1]
            base = ".".join(parts + ([base] if base else []))
        for alias in node.names:
            full = f"{base}.{alias.name}"
            targets.add(full if full in known else base)
    result = set()
    for target in targets:
        parts = target.split(".")
        for i in range(2, len(parts) + 1):  # botlab.sim.plant also runs botlab/sim/__init__.py
            prefix = ".".join(parts[:i])
            if prefix in known and prefix != name and not name.startswith(prefix + "."):
                result.add(prefix)
    return result


def import_graph(src: Path) -> dict[str, set[str]]:
    known = modules(src)
    return {name: imports_of(name, path, known) for name, path in known.items()}


def layer_of(module: str) -> int | None:
    best, level = -1, None
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, level = len(prefix), index
    return level


def climbs(graph: dict[str, set[str]]) -> list[str]:
    """Imports from a layered module to a module of a higher layer (or none)."""
    found = []
    for module, targets in graph.items():
        level = layer_of(module)
        if level is None:
            continue
        for target in sorted(targets):
            target_level = layer_of(target)
            if target_level is None or target_level > level:
                up = "no layer" if target_level is None else LAYERS[target_level][0]
                found.append(f"{module} ({LAYERS[level][0]}) imports {target} ({up})")
    return sorted(found)


def circles(graph: dict[str, set[str]], members: set[str]) -> list[list[str]]:
    """The strongly connected components of more than one module among
    `members` (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ()) & members):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(members):
        if v not in index:
            visit(v)
    return found


def described(graph: dict[str, set[str]]) -> set[str]:
    """The robot description's, the simulator's and the calibration's modules."""
    return {m for m in graph if m.startswith(("botlab.robot", "botlab.sim", "botlab.calibration"))}


def test_the_robot_description_has_no_circle():
    graph = import_graph(SRC)
    assert circles(graph, described(graph)) == []


def test_no_import_runs_back_up_a_layer():
    assert climbs(import_graph(SRC)) == []


def test_the_checks_see_a_circle_a_climb_and_a_lazy_import(tmp_path):
    package = tmp_path / "botlab"
    (package / "sim").mkdir(parents=True)
    (package / "robot").mkdir()
    for init in (package, package / "sim", package / "robot"):
        (init / "__init__.py").write_text("")
    (package / "robot" / "config.py").write_text("def f():\n    from botlab.sim import plant\n")
    (package / "sim" / "plant.py").write_text("from botlab.robot.config import f\n")
    (package / "robot" / "protocol.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from botlab.sim.plant import x\n")
    graph = import_graph(tmp_path)
    assert graph["botlab.robot.config"] == {"botlab.sim", "botlab.sim.plant"}
    assert graph["botlab.robot.protocol"] == set()
    assert circles(graph, described(graph)) == [["botlab.robot.config", "botlab.sim.plant"]]
    assert climbs(graph) == ["botlab.robot.config (robot) imports botlab.sim (sim)",
                             "botlab.robot.config (robot) imports botlab.sim.plant (sim)"]


def test_the_docs_state_the_tests_layer_order():
    text = (ROOT / "docs" / "architecture.md").read_text()
    stated = re.search(r"The layers stack, highest first: (.+?)\.\n", text)
    assert stated is not None, "docs/architecture.md states no layer order"
    names = [part.strip(" `") for part in stated.group(1).split("→")]
    assert names == [name for name, _ in reversed(LAYERS)]


def _value_type(key) -> type:
    """What a key's reader returns, from its row: a spelling for an enum or a text."""
    if key.row.kind in ("enum", "text"):
        return str
    return bool if key.row.kind == "bool" else key.row.type


def _generated():
    from botlab.robot import description
    from botlab.sim import plant

    return (
        (description.Geometry, description.GEOMETRY, {}),
        (description.ControlSettings, description.CONTROL, {}),
        (plant.PlantConfig, {**plant.PLANT_GEOMETRY, **plant.TOP, "imu_fault": plant.IMU_FAULT},
         {"left_motor": plant.MotorConfig, "right_motor": plant.MotorConfig, "left_encoder": plant.EncoderTruth,
          "right_encoder": plant.EncoderTruth, "left_rub": plant.RubConfig, "right_rub": plant.RubConfig,
          "battery": plant.BatteryConfig, "imu": plant.ImuConfig, "terrains": dict[str, plant.TerrainConfig]}),
    )


@pytest.mark.parametrize("cls, keys, structs", _generated(), ids=lambda x: getattr(x, "__name__", ""))
def test_the_profile_dataclasses_are_the_key_tables(cls, keys, structs):
    fields = {f.name: f for f in dataclasses.fields(cls)}
    assert set(fields) == set(keys) | set(structs), "a field that is no key (or a key with no field)"
    for name, key in keys.items():
        field = fields[name]
        assert field.type is _value_type(key), name
        if key.default is REQUIRED or isinstance(key.default, Derived):
            assert field.default is dataclasses.MISSING, name
        else:
            assert field.default == key.default_value() and type(field.default) is type(key.default_value()), name
    for name, struct in structs.items():
        assert fields[name].type == struct, name  # a whole C struct's own config_dataclass


@pytest.mark.parametrize("robot", ["mbot-105", "mbot-26"])
def test_a_loaded_profile_holds_values_of_the_fields_types(robot):
    from botlab.robot.profile import load_profile

    profile = load_profile(robot)
    for value in (profile.geometry, profile.control, profile.truth):
        for field in dataclasses.fields(value):
            if "key" in field.metadata:
                assert type(getattr(value, field.name)) is field.type, (type(value).__name__, field.name)


def test_every_control_key_reaches_the_firmware_config():
    """robot/config.py maps [control] to the C config by row, not by hand: each
    key that names a C row is set on exactly one of the configs it builds."""
    from botlab import _core
    from botlab.robot.config import control_settings
    from botlab.robot.description import CONTROL
    from botlab.robot.profile import load_profile

    profile = load_profile("mbot-105")
    built = (_core.DriveConfigC, _core.OdometryConfigC, _core.FirmwareConfigC, _core.GyrodometryConfigC)
    set_by = {}
    for c_class in built:
        for row_name in control_settings(profile, c_class):
            set_by.setdefault(row_name, []).append(c_class.__name__)
    # gains_preset is declared (it names a gain table, the drive's gains come from it)
    c_keys = {key.row.name for name, key in CONTROL.items() if name != "gains_preset"}
    assert {name: len(classes) for name, classes in set_by.items()} == {name: 1 for name in c_keys}

def test_the_simulator_takes_a_loaded_profile_never_a_name():
    """Loading by name is the loader's, a layer above the simulator."""
    from botlab.robot.profile import load_profile
    from botlab.sim.simulator import Simulator

    with pytest.raises(TypeError, match="loaded RobotProfile"):
        Simulator("mbot-105")
    assert Simulator(load_profile("mbot-105")).profile.name == "mbot-105"

def test_module_docstrings_are_short():
    long = []
    for name, path in sorted(modules(SRC).items()):
        doc = ast.get_docstring(ast.parse(path.read_text()), clean=False)
        if doc and len(doc.splitlines()) > MAX_MODULE_DOCSTRING_LINES:
            long.append(f"{name}: {len(doc.splitlines())} lines")
    assert long == [], f"module docstrings over {MAX_MODULE_DOCSTRING_LINES} lines"


def test_where_a_change_goes_names_files_that_exist():
    """docs/architecture.md, "Where a change goes": every file a recipe names
    is there (a placeholder, NAME or <name>, stands for the new one), and the
    sensor fault's recipe is its three files."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    section = text.split("## Where a change goes", 1)[1].split("\n## ", 1)[0]
    named = set(re.findall(r"`((?:core|sim|src|tests|lcmtypes|docs|robot|experiments)/[\w./<>*-]+"
                           r"\.(?:h|c|cpp|py|md|lcm))`", section))
    # a package path (robot/config.py) is under src/botlab
    missing = sorted(path for path in named if not any(mark in path for mark in ("NAME", "<", "*"))
                     and not (ROOT / path).is_file() and not (SRC / "botlab" / path).is_file())
    assert missing == []
    fault = section.split("**A new sensor fault** (3 files).", 1)[1].split("\n\n", 1)[0]
    assert {"sim/src/sim_faults.c", "sim/tests/test_fault_NAME.cpp"} <= set(re.findall(r"`([\w/.]+\.(?:c|cpp))`", fault))
