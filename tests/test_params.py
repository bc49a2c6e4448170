"""One declaration per parameter (docs/architecture.md, "Parameters").

The C headers are read here with a parser of their own, independent of the
extension, and compared with what the extension binds, what Python declares
and what the docs show: a config field that misses any of them fails here."""

from __future__ import annotations

import ast
import math
import re
from pathlib import Path

import pytest

from botlab import _core
from botlab.core import params

ROOT = Path(__file__).resolve().parents[1]
HEADERS = sorted((ROOT / "core" / "include" / "botlab").glob("*.h")) + \
    sorted((ROOT / "sim" / "include" / "botlab").glob("*.h"))

STRUCT = re.compile(r"typedef struct\s*\{(?P<body>.*?)\}\s*(?P<name>botlab_\w+_t)\s*;", re.S)
TABLE_USE = re.compile(r"^\s*BOTLAB_DECLARE_FIELDS\((?P<table>BOTLAB_\w+_FIELDS)\)\s*$")
TABLE_DEF = re.compile(r"#define (?P<table>BOTLAB_\w+_FIELDS)\(F, E, S\)(?P<rows>(?:.*\\\n)*.*)")
ROW = re.compile(r"\b(?:(?P<kind>[FES])\(\s*(?P<type>\w+)\s*,\s*(?P<name>\w+)\s*,"
                 r"|(?P<include>BOTLAB_\w+_FIELDS)\(F, E, S\))")


def _without_comments(text: str) -> str:
    return re.sub(r"/\*.*?\*/", "", text, flags=re.S)


def c_tables() -> dict[str, list[tuple[str, str, str]]]:
    """Every field table in the headers: table -> [(kind, type, name)]."""
    raw = {}
    for header in HEADERS:
        text = _without_comments(header.read_text())
        for match in TABLE_DEF.finditer(text):
            raw[match.group("table")] = list(ROW.finditer(match.group("rows").replace("\\\n", " ")))

    def expand(table: str) -> list[tuple[str, str, str]]:
        rows = []
        for m in raw[table]:  # a table may include another's rows, in place
            rows += expand(m["include"]) if m["include"] else [(m["kind"], m["type"], m["name"])]
        return rows

    return {table: expand(table) for table in raw}


def c_config_structs() -> dict[str, str | None]:
    """Every config struct in the headers -> the table it is declared by
    (None when its fields are written out by hand)."""
    structs = {}
    for header in HEADERS:
        text = _without_comments(header.read_text())
        for match in STRUCT.finditer(text):
            name = match.group("name")
            lines = [line for line in match.group("body").splitlines() if line.strip()]
            uses = [TABLE_USE.match(line) for line in lines]
            table = next((u.group("table") for u in uses if u), None)
            if table is None and not _is_config(name):
                continue  # a state or an output struct, not a parameter
            structs[name] = table
            rest = "\n".join(line for line, u in zip(lines, uses) if not u)
            extra = set(re.findall(r"(\w+)(?:\[\w+\])?\s*;", rest)) if table else set()
            assert extra == HAND_WRITTEN.get(name, set()), f"{name}: members outside its table: {extra}"
    return structs


# Members that no row kind can hold (arrays, pointers to caller-owned data, a
# 64-bit seed), declared once in the struct and bound by hand; anything else
# outside a table fails c_config_structs().
HAND_WRITTEN = {
    "botlab_sim_config_t": {"terrains", "regions", "region_count", "world", "seed"},
    "botlab_sim_world_config_t": {"walls"},
}


def _is_config(c_type: str) -> bool:
    """The structs a user or a profile sets: configs, their nested parts
    (gains, calibration lines), and terrain descriptions."""
    return c_type.endswith(("_config_t", "_gains_t", "_line_t", "_terrain_t"))


def bound_configs() -> dict[str, type]:
    return {cls.__c_type__: cls for cls in vars(_core).values()
            if isinstance(cls, type) and hasattr(cls, "__fields__")}


def test_the_parser_reads_the_pid_table_as_the_header_writes_it():
    """The parser itself, on a table whose rows are known (pid.h)."""
    rows = c_tables()["BOTLAB_PID_CONFIG_FIELDS"]
    assert [name for _, _, name in rows] == ["kp", "ki", "kd", "dt_s", "d_cutoff_hz", "out_min", "out_max",
                                            "integral_min", "integral_max", "tracking_time_s",
                                            "integral_band", "antiwindup", "derivative"]
    assert rows[-1] == ("E", "botlab_pid_derivative_t", "derivative")


def test_every_config_struct_is_declared_by_a_field_table():
    by_hand = sorted(name for name, table in c_config_structs().items() if table is None)
    assert by_hand == [], f"config structs with fields written out by hand: {by_hand}"


def test_every_table_is_bound_field_for_field():
    tables = c_tables()
    bound = bound_configs()
    for c_type, table in c_config_structs().items():
        assert c_type in bound, f"{c_type} ({table}) has no binding with __fields__"
        assert [name for _, _, name in tables[table]] == [row.name for row in params.fields(bound[c_type])], c_type


def test_no_binding_without_a_table():
    assert set(bound_configs()) <= set(c_config_structs())


def test_defaults_come_from_c():
    """A bound class's no-argument constructor holds the table's defaults,
    and the generated dataclass the same (float32 values, shortest spelling)."""
    for cls in bound_configs().values():
        c_default = cls()
        for row in params.fields(cls):
            if row.kind == "number":
                value = getattr(c_default, row.name)
                assert value == row.default or math.isclose(value, row.default, rel_tol=1e-7), (cls, row.name)


def python_sources() -> list[Path]:
    return sorted((ROOT / "src" / "botlab").rglob("*.py"))


def test_no_hand_written_mirror_of_a_c_struct():
    """No Python class of the name of a bound config (PidConfigC -> PidConfig)
    is written by hand: they are made from the table."""
    mirrored = {params.python_name(cls) for cls in bound_configs().values()}
    found = []
    for source in python_sources():
        for node in ast.walk(ast.parse(source.read_text())):
            if isinstance(node, ast.ClassDef) and node.name in mirrored:
                found.append(f"{source.relative_to(ROOT)}: class {node.name}")
    assert found == []


@pytest.mark.parametrize("c_type", sorted(c_config_structs()))
def test_the_docs_show_each_table_as_it_is(c_type):
    cls = bound_configs()[c_type]
    marker = f"<!-- params: {cls.__name__} -->"
    pages = [page for page in (ROOT / "docs").glob("*.md") if marker in page.read_text()]
    assert pages, f"no docs page has the key table of {c_type} ({marker})"
    for page in pages:
        text = page.read_text()
        shown = text.split(marker, 1)[1].split("<!-- /params -->", 1)[0].strip()
        assert shown == params.markdown_table(cls), f"{page.name}: stale table; run python -m botlab.core.params --write"


# Sim config rows that no [plant] key sets, and where each comes from instead.
SIM_ROWS_FROM_ELSEWHERE = {
    "left_motor.polarity": "[plant.motor] left_polarity", "right_motor.polarity": "[plant.motor] right_polarity",
    "left_encoder.polarity": "[plant.encoder] left_polarity",
    "right_encoder.polarity": "[plant.encoder] right_polarity",
    "control_rate_hz": "the profile's control_rate_hz (docs/profile.md)",
    "body_radius_m": "the profile's [geometry] body_radius_m (docs/profile.md)",
    "initial_x_m": "the maze's start cell, or the caller's start pose",
    "initial_y_m": "the maze's start cell, or the caller's start pose",
    "initial_heading_rad": "the maze's start cell, or the caller's start pose",
}


def test_every_plant_row_is_a_documented_profile_key_or_says_where_it_comes_from():
    """Each leaf of the sim config (the firmware's aside) is a key the docs
    list for the profile, or its source is stated above; a new C row that is
    neither fails here."""
    documented = (ROOT / "docs" / "simulator.md").read_text() + (ROOT / "docs" / "profile.md").read_text()
    missing = []
    for path, row in params.flat_rows(_core.SimConfigC):
        if path.startswith("firmware.") or path in SIM_ROWS_FROM_ELSEWHERE:
            continue
        if not re.search(rf"`[^`\n]*\b{row.name}`", documented):
            missing.append(path)
    assert missing == []


def test_the_firmware_rows_handed_down_are_the_firmwares_own():
    """Every handed-down pair names a firmware row and a sub-config row of
    the same type (firmware.h), so one value reaches each module."""
    firmware = {row.name: row for row in params.fields(_core.FirmwareConfigC)}
    for target, source in _core.FirmwareConfigC.__handed_down__:
        sub, name = target.split(".")
        sub_row = params.field(firmware[sub].type, name)
        assert firmware[source].c_type == sub_row.c_type, (target, source)


# One declaration per fact (core/include/botlab/geometry.h, period.h): the
# robot's nominal geometry and the control period are shared by several
# modules, each fact one row there.
GEOMETRY_HEADER = ROOT / "core" / "include" / "botlab" / "geometry.h"
PERIOD_HEADER = ROOT / "core" / "include" / "botlab" / "period.h"
SHARED_HEADERS = (GEOMETRY_HEADER, PERIOD_HEADER)
SHARED_GEOMETRY = {"wheel_base_m", "wheel_radius_m", "gear_ratio", "encoder_resolution"}
# Rows of the same name that are another fact, and why (geometry.h): the
# simulated plant's truth, which the nominal geometry is a belief about.
OTHER_FACT_OF_THE_SAME_NAME = {
    ("BOTLAB_SIM_CONFIG_FIELDS", "wheel_base_m"): "the plant's true wheel base (sim.h)",
}


def declared_rows() -> dict[str, tuple[Path, list[str]]]:
    """Every table -> (its header, the names of the rows it writes itself),
    leaving out the rows it includes from another table."""
    found = {}
    for header in HEADERS:
        for match in TABLE_DEF.finditer(_without_comments(header.read_text())):
            rows = ROW.finditer(match.group("rows").replace("\\\n", " "))
            found[match.group("table")] = (header, [m["name"] for m in rows if not m["include"]])
    return found


def shared_rows(header: Path) -> list[str]:
    return [name for h, names in declared_rows().values() if h == header for name in names]


def test_each_shared_fact_is_declared_by_one_row():
    """The wheel base, wheel radius, gear ratio and encoder resolution are
    each one row of geometry.h, the control period dt_s one row of
    period.h; no other C table writes a row of such a name (the sim's plant
    truth excepted, by name, above): the drive, odometry, encoder, pid,
    lowpass, gyro and firmware tables include the shared rows instead."""
    tables = declared_rows()
    in_shared = [name for header in SHARED_HEADERS for name in shared_rows(header)]
    assert SHARED_GEOMETRY <= set(shared_rows(GEOMETRY_HEADER)), "geometry.h must declare each shared geometry fact"
    assert shared_rows(PERIOD_HEADER) == ["dt_s"], "period.h declares the control period, one row"
    assert len(in_shared) == len(set(in_shared)), "a shared fact declared twice"
    again = sorted(f"{table}.{name}" for table, (header, names) in tables.items() if header not in SHARED_HEADERS
                   for name in names if name in in_shared and (table, name) not in OTHER_FACT_OF_THE_SAME_NAME)
    assert again == [], f"rows restating a shared fact (include its group instead): {again}"
    expanded = c_tables()
    for table in ("BOTLAB_DRIVE_CONFIG_FIELDS", "BOTLAB_ODOMETRY_CONFIG_FIELDS", "BOTLAB_ENCODER_CONFIG_FIELDS"):
        assert {name for _, _, name in expanded[table]} & SHARED_GEOMETRY, f"{table} holds no geometry"
    for table in ("BOTLAB_DRIVE_CONFIG_FIELDS", "BOTLAB_PID_CONFIG_FIELDS", "BOTLAB_LOWPASS_CONFIG_FIELDS",
                  "BOTLAB_GYRO_BIAS_CONFIG_FIELDS", "BOTLAB_GYRODOMETRY_CONFIG_FIELDS",
                  "BOTLAB_FIRMWARE_CONFIG_FIELDS"):
        assert "dt_s" in {name for _, _, name in expanded[table]}, f"{table} lost its dt_s field"
    assert SHARED_GEOMETRY <= {name for _, _, name in expanded["BOTLAB_FIRMWARE_CONFIG_FIELDS"]}


def test_every_shared_copy_in_a_firmware_config_is_handed_down():
    """Each sub-config of the firmware that holds a geometry row or the
    control period gets the firmware's value of it (the generated hand-down,
    firmware.h), so no copy is left unread-but-different; and the binding's
    __geometry__ lists the geometry rows as geometry.h declares them."""
    geometry = _core.FirmwareConfigC.__geometry__
    assert sorted(geometry) == sorted(shared_rows(GEOMETRY_HEADER))
    shared = [*geometry, *shared_rows(PERIOD_HEADER)]
    handed = set(_core.FirmwareConfigC.__handed_down__)
    missing = [f"{row.name}.{name}" for row in params.fields(_core.FirmwareConfigC) if row.kind == "struct"
               for name in shared if name in {r.name for r in params.fields(row.type)}
               and (f"{row.name}.{name}", name) not in handed]
    assert missing == []
    assert {("drive.dt_s", "dt_s"), ("gyro_bias.dt_s", "dt_s"), ("gyrodometry.dt_s", "dt_s")} <= handed


# The keys of the profile (botlab.core.keys): declared once, read through
# their declaration, shown in the docs from it.
def _declared_keys():
    from botlab.robot.profile import SOFTWARE_KEYS
    from botlab.sim.plant import PLANT_KEYS

    return SOFTWARE_KEYS + PLANT_KEYS


def _expanded(path: str) -> list[str]:
    """motor.{left,right}.x -> motor.left.x, motor.right.x"""
    match = re.search(r"\{([^}]*)\}", path)
    if not match:
        return [path]
    return [p for choice in match.group(1).split(",")
            for p in _expanded(path[:match.start()] + choice + path[match.end():])]


@pytest.mark.parametrize("marker", ["botlab.robot.description:SOFTWARE_KEYS", "botlab.sim.plant:PLANT_KEYS"])
def test_the_docs_show_each_key_table_as_it_is(marker):
    from botlab.core.keys import key_table

    module, name = marker.split(":")
    keys = getattr(__import__(module, fromlist=[name]), name)
    opening = f"<!-- keys: {marker} -->"
    pages = [page for page in (ROOT / "docs").glob("*.md") if opening in page.read_text()]
    assert len(pages) == 1, marker
    shown = pages[0].read_text().split(opening, 1)[1].split("<!-- /keys -->", 1)[0].strip()
    assert shown == key_table(keys), f"{pages[0].name}: stale; run python -m botlab.core.params --write"


def test_no_key_restates_its_rows_default():
    """A key gives a default only where the profile's differs from the C
    row's (the 1 s command timeout): a copy of the row's default is a second
    declaration of it."""
    from botlab.core.keys import ROW

    copies = [key.path for key in _declared_keys()
              if key.default is not ROW and key.row.c_type and key.default == key.row.default]
    assert copies == []


def test_every_declared_key_is_read_and_every_shipped_key_is_declared(tmp_path):
    """A profile holding every declared key (each at a value its key accepts)
    loads; and every key of the shipped profiles is a declared one."""
    import tomllib

    import tomli_w
    from botlab.core.keys import REQUIRED, Derived
    from botlab.robot.profile import load_profile, shipped_profiles

    declared = {p for key in _declared_keys() for p in _expanded(key.path)}
    root = ROOT / "src" / "botlab" / "robots"
    for name in shipped_profiles():
        data = tomllib.loads((root / f"{name}.toml").read_text())

        def leaves(table, prefix=""):
            for k, v in table.items():
                yield from leaves(v, f"{prefix}{k}.") if isinstance(v, dict) else [f"{prefix}{k}"]

        assert set(leaves(data)) - declared == set(), name
    full = tomllib.loads((root / "mbot-105.toml").read_text())
    for key in _declared_keys():
        if key.default is REQUIRED or isinstance(key.default, Derived):
            continue
        for path in _expanded(key.path):
            *tables, leaf = path.split(".")
            node = full
            for t in tables:
                node = node.setdefault(t, {})
            node.setdefault(leaf, key.default_value())
    for path in _expanded("plant.motor.{left,right}_polarity") + _expanded("plant.encoder.{left,right}_polarity"):
        *tables, leaf = path.split(".")
        node = full
        for t in tables:
            node = node[t]
        node.setdefault(leaf, 1 if "left" in leaf else -1)
    (tmp_path / "every.toml").write_text(tomli_w.dumps(full))
    load_profile(tmp_path / "every.toml")  # refuses any key no reader asks for


def test_the_type_stubs_carry_every_bound_field_with_its_doc():
    """The extension ships _core.pyi made by nanobind's stubgen at build
    time: each config class has a typed property per C row, documented by
    the row's doc."""
    stub = Path(_core.__file__).with_name("_core.pyi")
    assert stub.is_file(), f"no type stubs beside {_core.__file__}"
    tree = ast.parse(stub.read_text())
    classes = {node.name: node for node in tree.body if isinstance(node, ast.ClassDef)}
    for cls in bound_configs().values():
        assert cls.__name__ in classes, cls.__name__
        properties = {}
        for node in classes[cls.__name__].body:
            if isinstance(node, ast.FunctionDef) and any(
                    isinstance(d, ast.Name) and d.id == "property" for d in node.decorator_list):
                properties[node.name] = (ast.get_docstring(node) or "", node.returns)
        for row in params.fields(cls):
            assert row.name in properties, f"{cls.__name__}.{row.name} missing from _core.pyi"
            doc, returns = properties[row.name]
            assert doc == row.doc, f"{cls.__name__}.{row.name}"
            assert returns is not None
