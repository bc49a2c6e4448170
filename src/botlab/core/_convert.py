"""Config dataclasses to the C structs of ``botlab._core``.

Each config dataclass names its C struct in ``_C`` and its enum-valued fields
in ``_ENUMS``; field names are those of the C struct, so one generic copy
serves every module and C's own validation stays the single source of truth.
"""

from __future__ import annotations

import atexit
import dataclasses
import functools
import enum
import typing
import weakref
from typing import Any, Callable

from botlab.names import spelling


def enum_value(enum_type: type[enum.Enum], value: str | enum.Enum, where: str) -> enum.Enum:
    """Looks up a C enum by its lower-case name ('midpoint'), or passes it through."""
    if isinstance(value, enum_type):
        return value
    if isinstance(value, str):
        key = value.strip().upper().replace("-", "_")
        if key in enum_type.__members__:
            return enum_type.__members__[key]
    valid = ", ".join(spelling(name) for name in enum_type.__members__)
    raise ValueError(f"{where}: unknown value {value!r}; valid: {valid}")


def to_c(config: Any, where: str | None = None) -> Any:
    """Copies a config dataclass, recursively, into a new C struct."""
    where = where or type(config).__name__
    c_struct = type(config)._C()
    enums: dict[str, type[enum.Enum]] = getattr(type(config), "_ENUMS", {})
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        field_where = f"{where}.{field.name}"
        if dataclasses.is_dataclass(value):
            value = to_c(value, field_where)
        elif field.name in enums:
            value = enum_value(enums[field.name], value, field_where)
        try:
            setattr(c_struct, field.name, value)
        except TypeError as error:
            raise ValueError(f"{field_where}: expected a number, got {value!r}") from error
    return c_struct


@functools.lru_cache(maxsize=1024)
def to_c_cached(config: Any) -> Any:
    """to_c of a frozen (hashable) config, converted once: a command re-sent
    every tick, a plan run thousands of times.  The C struct is shared:
    pass it to C (which copies it), never change it."""
    return to_c(config)


def from_c(config_type: type, c_struct: Any) -> Any:
    """The inverse of to_c: a config dataclass filled from a C struct by field name."""
    enums: dict[str, type[enum.Enum]] = getattr(config_type, "_ENUMS", {})
    nested = _nested_types(config_type)
    values = {}
    for field in dataclasses.fields(config_type):
        value = getattr(c_struct, field.name)
        if field.name in enums:
            value = spelling(enums[field.name](value).name)
        elif field.name in nested:
            value = from_c(nested[field.name], value)
        values[field.name] = value
    return config_type(**values)


def _nested_types(config_type: type) -> dict[str, type]:
    hints = typing.get_type_hints(config_type)
    return {name: hint for name, hint in hints.items() if dataclasses.is_dataclass(hint)}


# --- the C objects at interpreter exit --------------------------------------
# An lcm.LCM is invisible to Python's garbage collector, so a script's own
# subscription (a function: its globals hold the LCM and whatever the script
# made, a botlab.mbot.serve board, a LinkRobot) keeps all of that alive past
# the interpreter's end, and nanobind reports the C objects still held, their
# types and functions as leaked.  So every Python object that owns a C object
# says so (owns_c), each module-level cache of C objects registers its clear
# (clear_at_exit), and at exit botlab lets go of them all.
_OWNERS: "weakref.WeakSet[Any]" = weakref.WeakSet()
_CACHES: list[Callable[[], None]] = []


def owns_c(owner: Any, c_object: Any) -> Any:
    """c_object, to be held as owner._c: released at interpreter exit."""
    _OWNERS.add(owner)
    return c_object


def clear_at_exit(clear: Callable[[], None]) -> None:
    """Registers a module-level cache of C objects to be emptied at exit."""
    _CACHES.append(clear)


@atexit.register
def release_c_objects() -> None:
    """Drops every C object botlab holds (run at interpreter exit: no botlab
    object is usable after it)."""
    for owner in list(_OWNERS):
        owner._c = None
    for clear in _CACHES:
        clear()


clear_at_exit(to_c_cached.cache_clear)
