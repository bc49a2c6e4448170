"""Parameters declared once: the C field tables (core/include/botlab/params.h)
seen from Python (docs/architecture.md, "Parameters: one declaration each").

The extension publishes each config's table as the class's ``__fields__``; from
it come the config's frozen dataclass (``config_dataclass``), the checks a file
reader applies before C sees a value (``Field.refusal``) and the docs' tables
(``python -m botlab.core.params`` rewrites or checks them).

    >>> from botlab import _core
    >>> PidConfig = config_dataclass(_core.PidConfigC)
    >>> PidConfig().dt_s, PidConfig().antiwindup
    (0.02, 'clamp')
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import re
import struct
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from botlab.atomic import atomic_write_text
from botlab.names import spelling


@dataclass(frozen=True)
class ProfileDecl:
    """A row's profile key, as the row declares it (params.h,
    BOTLAB_PROFILE_KEY*): botlab.core.keys.row_keys makes the Key."""

    key: str            # the profile's table ("control") or the key's path ("control.odometry_integrator")
    default: Any        # "row", "required" or the profile's value
    bounds: str         # the plausible range, in the row's terms ("any": the row's own)
    lo: float
    hi: float
    doc: str            # the key's meaning, "" for the row's


@dataclass(frozen=True)
class Field:
    """One row of a C field table."""

    name: str
    kind: str           # "number", "bool", "enum" or "struct"
    type: Any           # float, int, bool; the bound enum or C class
    c_type: str         # "float", "double", "int32_t", ... ("" for enum and struct)
    default: Any        # in Python's terms: the float32 value's shortest spelling, an enum's name
    lo: float
    hi: float
    bounds: str         # "any", "finite", "closed" (lo <= v <= hi), "above" (lo < v <= hi)
    unit: str
    doc: str
    profile: ProfileDecl | None = None  # the row is a profile key (params.h)

    def refusal(self, value: Any) -> str | None:
        """Why C would refuse `value` for this field by the table alone, or None.
        (Rules between fields are C's own, after the table.)"""
        if self.kind in ("enum", "struct") or self.bounds == "any":
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"must be a number, got {value!r}"
        if not math.isfinite(value):
            return f"must be finite, got {value!r}"
        if self.bounds == "finite":
            return None
        low = f"> {_number(self.lo)}" if self.bounds == "above" else f">= {_number(self.lo)}"
        too_low = value <= self.lo if self.bounds == "above" else value < self.lo
        if too_low:
            return f"must be {low}" + ("" if math.isinf(self.hi) else f" and <= {_number(self.hi)}")
        if value > self.hi:
            return f"must be <= {_number(self.hi)}"
        return None

    @property
    def valid(self) -> str:
        """The valid range in words, for docs and messages."""
        if self.kind == "enum":
            return ", ".join(spelling(name) for name in self.type.__members__)
        if self.kind == "bool":
            return "true, false"
        if self.bounds in ("any", "finite"):
            return "any" if self.bounds == "any" else "finite"
        low = f"> {_number(self.lo)}" if self.bounds == "above" else f">= {_number(self.lo)}"
        return low if math.isinf(self.hi) else f"{low}, <= {_number(self.hi)}"


def _number(value: float) -> str:
    if float(value).is_integer() and abs(value) < 1e15:
        return str(int(value))
    return f"{value:g}"


def _float32_shortest(value: float) -> float:
    """The shortest decimal that is the same float32: 0.02f reads 0.02, not
    0.019999999552965164 (and converts back to the very same float32)."""
    if not math.isfinite(value):
        return value
    bits = struct.pack("<f", value)
    for digits in range(1, 10):
        candidate = float(f"{value:.{digits}g}")
        if struct.pack("<f", candidate) == bits:
            return candidate
    return value


@functools.cache
def fields(c_class: type) -> tuple[Field, ...]:
    """The field table of a bound C config class, in declaration order."""
    rows = []
    for row in c_class.__fields__:
        kind = row["kind"]
        default = row["default"]
        if kind == "enum":
            default = spelling(default.name)
        elif row.get("c_type") == "float":
            default = _float32_shortest(default)
        python_type = row["type"] if kind in ("enum", "struct") else {"float": float, "int": int,
                                                                      "bool": bool}[row["type"]]
        declared = row.get("profile")
        profile = None if declared is None else ProfileDecl(
            key=declared["key"], default=declared["default"], bounds=declared["bounds"], lo=declared["lo"],
            hi=declared["hi"], doc=declared["doc"])
        rows.append(Field(name=row["name"], kind=kind, type=python_type, c_type=row.get("c_type", ""),
                          default=default, lo=row.get("lo", -math.inf), hi=row.get("hi", math.inf),
                          bounds=row.get("bounds", "any"), unit=row["unit"], doc=row["doc"], profile=profile))
    return tuple(rows)


def field(c_class: type, name: str) -> Field:
    for row in fields(c_class):
        if row.name == name:
            return row
    raise KeyError(f"{python_name(c_class)} has no field {name!r}")


def python_name(c_class: type) -> str:
    """PidConfigC -> PidConfig: the Python dataclass of a C struct."""
    name = c_class.__name__
    return name[:-1] if name.endswith("C") else name


def config_dataclass(c_class: type, module: str | None = None) -> type:
    """The frozen dataclass of a C config struct, made from its field table.

    Enum fields hold botlab's spelling of the value ("frame-advanced"); nested
    configs are the nested structs' dataclasses.  ``_C`` and ``_ENUMS`` are
    what botlab.core._convert needs to copy one into the C struct.  There is
    one class per C struct, whoever asks first; `module` names the module that
    exports it (for pickling and reprs)."""
    cls = _dataclass_of(c_class)
    if module is not None:
        cls.__module__ = module
    return cls


@functools.cache
def _dataclass_of(c_class: type) -> type:
    spec = []
    enums: dict[str, type[enum.Enum]] = {}
    lines = []
    for row in fields(c_class):
        if row.kind == "struct":
            nested = _dataclass_of(row.type)
            spec.append((row.name, nested, dataclasses.field(default_factory=nested,
                                                             metadata={"doc": row.doc})))
            lines.append(f"    {row.name}: {nested.__name__} -- {row.doc}")
            continue
        if row.kind == "enum":
            enums[row.name] = row.type
            annotation: Any = str
        else:
            annotation = row.type
        unit = f" [{row.unit}]" if row.unit else ""
        spec.append((row.name, annotation,
                     dataclasses.field(default=row.default, metadata={"doc": row.doc, "unit": row.unit})))
        lines.append(f"    {row.name}{unit} = {row.default!r}: {row.doc} (valid: {row.valid})")
    doc = (c_class.__doc__ or python_name(c_class)).strip()
    namespace = {"_C": c_class, "_ENUMS": enums,
                 "__doc__": doc + "\n\nFields (from the C field table):\n" + "\n".join(lines)}
    cls = dataclasses.make_dataclass(python_name(c_class), spec, frozen=True, namespace=namespace)
    cls.__module__ = "botlab.core.params"
    return cls


def flat_rows(c_class: type, prefix: str = "") -> list[tuple[str, Field]]:
    """(dotted path, row) of every leaf field, nested structs flattened."""
    out = []
    for row in fields(c_class):
        path = f"{prefix}{row.name}"
        if row.kind == "struct":
            out += flat_rows(row.type, path + ".")
        else:
            out.append((path, row))
    return out


def markdown_table(c_class: type) -> str:
    """The docs' key table of a C config struct."""
    lines = ["| field | type | unit | default | valid | description |",
             "|---|---|---|---|---|---|"]
    for path, row in flat_rows(c_class):
        c_type = row.c_type or ("enum" if row.kind == "enum" else row.kind)
        default = str(row.default).lower() if row.kind == "bool" else row.default
        cells = [f"`{path}`", c_type, row.unit or "-", f"`{default}`", row.valid, row.doc]
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines)


# <!-- params: PidConfigC --> (a C struct's table), <!-- keys: module:NAME -->
# (a file's keys, botlab.core.keys) or <!-- faults: module:function --> (the
# sim's fault table, botlab.sim.schedule:fault_table), closed by
# <!-- /params -->, <!-- /keys --> or <!-- /faults -->
MARKER = re.compile(r"(<!-- (?P<kind>params|keys|faults): (?P<name>[\w.:]+) -->\n)(?P<table>.*?)"
                    r"(\n<!-- /(?P=kind) -->)", re.S)


def marked_table(kind: str, name: str) -> str:
    """The table a marker names."""
    import importlib

    if kind == "params":
        from botlab import _core

        return markdown_table(getattr(_core, name))
    module, attribute = name.split(":")
    found = getattr(importlib.import_module(module), attribute)
    if kind == "faults":
        return found()
    from botlab.core.keys import key_table

    return key_table(found)


def refresh_tables(text: str) -> str:
    """`text` with every table between its markers made anew."""
    return MARKER.sub(lambda m: m.group(1) + marked_table(m["kind"], m["name"]) + m.group(5), text)


def main(argv: list[str] | None = None) -> int:
    """python -m botlab.core.params [--write] [DOCS_DIR]: check (or rewrite)
    the key tables of the docs against the C field tables."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m botlab.core.params", description=main.__doc__)
    parser.add_argument("docs", nargs="?", default="docs", type=Path)
    parser.add_argument("--write", action="store_true", help="rewrite stale tables in place")
    args = parser.parse_args(argv)
    stale = []
    for page in sorted(args.docs.glob("*.md")):
        text = page.read_text(encoding="utf-8")
        fresh = refresh_tables(text)
        if fresh != text:
            stale.append(page)
            if args.write:
                atomic_write_text(page, fresh)
    for page in stale:
        print(f"{page}: {'rewritten' if args.write else 'stale key table'}", file=sys.stderr)
    return 0 if args.write or not stale else 1


if __name__ == "__main__":
    sys.exit(main())
