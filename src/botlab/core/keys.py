"""The keys of botlab's files (a robot profile, its ``[plant]``), each declared
once: the key's path, the C row it sets (type, unit, default, range, doc:
botlab.core.params) and only where the file's rule differs from the row's.

A reader reads every value through its Key, so the defaults and ranges a
file obeys are the very ones the docs' key tables show: those tables are
made from the same Keys (``key_table``; ``python -m botlab.core.params``
rewrites or checks them between ``<!-- keys: module:NAME -->`` markers).

    >>> from botlab import _core
    >>> tau = Key("motor.tau_s", params.field(_core.SimMotorConfigC, "tau_s"))
    >>> tau.default_text, tau.valid
    ('`0.1`', '> 0')
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, replace
from typing import Any

from botlab.core import params
from botlab.core.params import Field
from botlab.names import spelling
from botlab.tomlkeys import Table


class _Marker:
    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return self.name


ROW = _Marker("ROW")            # the C row's default
REQUIRED = _Marker("REQUIRED")  # no default: the key must be there


@dataclass(frozen=True)
class Derived:
    """A default computed from other keys; `text` says from which, for the docs."""

    text: str


def declared(name: str, type: type, doc: str, unit: str = "", *, lo: float = -math.inf, hi: float = math.inf,
             bounds: str = "any", default: Any = None) -> Field:
    """A row for a key that sets no C field (a profile's name, the control
    rate the firmware's dt_s comes from): declared here, once."""
    kind = "enum" if isinstance(type, enum.EnumMeta) else "text" if type is str else \
        "bool" if type is bool else "number"
    return Field(name=name, kind=kind, type=type, c_type="", default=default, lo=lo, hi=hi, bounds=bounds,
                 unit=unit, doc=doc)


def as_enum(field: Field, enum_type: type) -> Field:
    """A numeric C row that holds an enum's value (a uint8 id), seen as that
    enum: its default is the enum's spelling of the row's."""
    return replace(field, kind="enum", type=enum_type, default=spelling(enum_type(int(field.default)).name))


@dataclass(frozen=True)
class Key:
    """One key of a file and the row it reads."""

    path: str                       # as the docs show it: "motor.{left,right}.{forward,reverse}.slope"
    row: Field
    default: Any = ROW              # ROW, REQUIRED, a value, or a Derived
    maximum: float | None = None    # the file's tighter upper bound (a plausible MBot-class robot)
    positive: bool = False          # the file needs > 0 where the row allows 0
    minimum: float | None = None    # the file's tighter lower bound (likewise)
    choices: tuple | None = None    # the file's allowed values, for numbers (polarity: 1, -1)
    doc: str = ""                   # the docs' meaning, when the row's doc needs the file's context

    @property
    def leaf(self) -> str:
        return self.path.rsplit(".", 1)[-1]

    @property
    def meaning(self) -> str:
        return self.doc or self.row.doc

    def default_value(self) -> Any:
        if self.default is ROW:
            return self.row.default
        if self.default is REQUIRED or isinstance(self.default, Derived):
            return None
        return self.default

    def read(self, table: Table, name: str | None = None, default: Any = ROW) -> Any:
        """The key `name` (default: the path's last part) of `table`, refused
        naming the file, the line and the key when the row or the file's own
        rule refuses it.  `default` overrides the Key's (for a Derived)."""
        name = name or self.leaf
        fallback = self.default_value() if default is ROW else default
        row = self.row
        if row.kind == "enum":
            return table.str(name, fallback, choices=self.choice_names())
        if row.kind == "text":
            return table.str(name, fallback)
        if row.kind == "bool":
            return table.bool(name, fallback)
        if row.type is int:
            value = table.int(name, fallback, choices=self.choices)
        else:
            value = table.float(name, fallback)
        # the file's own, narrower rule first (it is the one the message's range shows), then the row's
        reason = None
        if self.minimum is not None and value < self.minimum:
            reason = f"must be >= {params._number(self.minimum)}"
        elif self.positive and value <= 0:
            reason = "must be > 0"
        elif self.maximum is not None and value > self.maximum:
            reason = f"must be <= {params._number(self.maximum)}"
        reason = reason or row.refusal(value)
        if reason is not None:
            # the whole range, not only the side that refused: the reader sees what would pass
            raise table.error(name, f"{reason}, got {value} (valid: {self.valid})")
        return value

    def choice_names(self) -> tuple[str, ...]:
        return tuple(spelling(name) for name in self.row.type.__members__)

    @property
    def valid(self) -> str:
        if self.choices is not None:
            return ", ".join(f"{c:+d}" if isinstance(c, int) else str(c) for c in self.choices)
        narrowed = self.row
        if self.positive:
            narrowed = replace(narrowed, lo=max(narrowed.lo, 0.0), bounds="above")
        if self.minimum is not None:
            narrowed = replace(narrowed, lo=self.minimum, bounds="closed")
        if self.maximum is not None:
            narrowed = replace(narrowed, hi=self.maximum, bounds="closed" if narrowed.bounds == "any"
                               else narrowed.bounds)
        return narrowed.valid

    @property
    def default_text(self) -> str:
        if self.default is REQUIRED:
            return "required"
        if isinstance(self.default, Derived):
            return self.default.text
        value = self.default_value()
        return f"`{str(value).lower() if isinstance(value, bool) else value}`"

    @property
    def type_text(self) -> str:
        if self.row.kind in ("enum", "text", "bool"):
            return {"enum": "name", "text": "string", "bool": "bool"}[self.row.kind]
        return "int" if self.row.type is int else "float"


def key_table(keys: list[Key] | tuple[Key, ...], prefix: str = "") -> str:
    """The docs' table of a file's keys."""
    lines = ["| key | type | unit | default | valid | meaning |", "|---|---|---|---|---|---|"]
    for key in keys:
        cells = [f"`{prefix}{key.path}`", key.type_text, key.row.unit or "-", key.default_text, key.valid,
                 key.meaning]
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines)


def row_key(row: Field) -> Key:
    """The profile key a C row declares (params.h, BOTLAB_PROFILE_KEY*): its
    path, its default, and the plausible range where it narrows the row's,
    as a Key's minimum, positive and maximum (so the message and the docs'
    range are a hand-written Key's)."""
    decl = row.profile
    if decl is None:
        raise ValueError(f"row {row.name!r} declares no profile key")
    path = decl.key if "." in decl.key else f"{decl.key}.{row.name}"
    default = ROW if decl.default == "row" else REQUIRED if decl.default == "required" else \
        row.type(decl.default)
    minimum = maximum = None
    positive = False
    if decl.bounds in ("closed", "above"):
        row_lo = row.lo if row.bounds in ("closed", "above") else -math.inf
        if decl.bounds == "above":
            # the Key's strict lower bound is > 0 where the row allows 0
            if not (decl.lo == 0.0 and row_lo == 0.0 and row.bounds == "closed"):
                raise ValueError(f"{path}: a plausible range open at {decl.lo} is not a Key's (> 0 over a row's >= 0)")
            positive = True
        elif decl.lo > row_lo:
            minimum = decl.lo
        if decl.hi < row.hi:
            maximum = decl.hi
    return Key(path, row, default, maximum=maximum, positive=positive, minimum=minimum, doc=decl.doc)


def row_keys(c_class: type, table: str) -> dict[str, Key]:
    """The profile's `table` keys that the rows of `c_class` declare, its
    nested configs' included, in row order, by the key's last part: a new
    row with a BOTLAB_PROFILE_KEY tail is a new key with no line in Python.
    A row a struct includes from a shared group (geometry.h) is one key."""
    keys: dict[str, Key] = {}
    for _, field in params.flat_rows(c_class):
        if field.profile is None:
            continue
        key = row_key(field)
        if key.path.split(".", 1)[0] != table:
            continue
        if key.leaf in keys and keys[key.leaf] != key:
            raise ValueError(f"two rows declare the profile key {key.path}")
        keys.setdefault(key.leaf, key)
    return keys


def row(c_class: type, name: str) -> Field:
    """The C row `name` of a bound config class (params.field, re-exported
    for the key declarations)."""
    return params.field(c_class, name)


def value_type(key: Key) -> type:
    """The type of what `key.read` returns: an enum's or a text's spelling
    is a str, a number is the row's int or float."""
    return str if key.row.kind in ("enum", "text") else bool if key.row.kind == "bool" else key.row.type


def key_dataclass(name: str, keys: dict[str, Key], module: str, doc: str, *,
                  structs: tuple[tuple[str, Any], ...] = (), namespace: dict[str, Any] | None = None) -> type:
    """The frozen dataclass of a file's keys, as config_dataclass makes one
    from a C table: a field per Key (named by `keys`), of the type its reader
    returns and with the Key's default (none where the Key is required or
    derived).  `structs` are (name, type) fields that are whole C structs
    (their own config_dataclass), not keys.  ``__keys__`` is the field-to-Key
    map (tests/test_layers.py checks it against the fields)."""
    spec: list[tuple[str, Any, Any]] = []
    for field_name, key in keys.items():
        default = key.default_value()
        has_default = key.default is not REQUIRED and not isinstance(key.default, Derived)
        spec.append((field_name, value_type(key), dataclasses.field(
            **({"default": default} if has_default else {}), metadata={"key": key.path, "unit": key.row.unit})))
    for field_name, field_type in structs:
        spec.append((field_name, field_type, dataclasses.field(metadata={"struct": True})))
    lines = [f"    {n}: {k.path} ({k.default_text}): {k.meaning}" for n, k in keys.items()]
    body = {"__doc__": doc + "\n\nFields (from the keys):\n" + "\n".join(lines), "__keys__": dict(keys),
            **(namespace or {})}
    cls = dataclasses.make_dataclass(name, spec, frozen=True, kw_only=True, namespace=body)
    cls.__module__ = module
    return cls
