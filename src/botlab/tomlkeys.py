"""Typed reading of TOML tables with errors that name the file, the line and the key.

Every profile and calibration key is read through a ``Table`` so that an
invalid file is refused with ``ConfigFileError: FILE:LINE: key 'a.b': reason``.
A table remembers every key its reader asked for; ``refuse_unknown()`` then
refuses any key or table the reader never asked for, with the close match,
so a typo never silently becomes a default.
"""

from __future__ import annotations

import difflib
import math
import os
import re
import tomllib
from pathlib import Path
from typing import Any


class ConfigFileError(ValueError):
    """A TOML file (profile, calibration, ...) was refused; names file, line and key."""

    def __init__(self, path: str | os.PathLike[str], key: str | None, reason: str,
                 line: int | None = None) -> None:
        self.path = str(path)
        self.key = key
        self.reason = reason
        self.line = line if line is not None else (key_line(path, key) if key else None)
        where = f"{self.path}:{self.line}" if self.line else self.path
        where = f"{where}: key '{key}'" if key else where
        super().__init__(f"{where}: {reason}")


class WrongFileKind(ConfigFileError):
    """A file of another kind was given (a calibration for a profile, or the
    other way round); ``kind`` is what it is: "profile" or "calibration"."""

    def __init__(self, path: str | os.PathLike[str], kind: str, reason: str) -> None:
        super().__init__(path, None, reason)
        self.kind = kind


_HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_ASSIGN = re.compile(r"^\s*([A-Za-z0-9_\-.\"' ]+?)\s*=")


def _dotted(text: str) -> str:
    return ".".join(part.strip().strip("\"'") for part in text.split("."))


def key_line(path: str | os.PathLike[str], dotted_key: str | None) -> int | None:
    """The 1-based line where `dotted_key` (a key or a table) is written, or
    None when it cannot be found (inline tables, a file that is not text)."""
    if not dotted_key:
        return None
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    table = ""
    for number, line in enumerate(text.splitlines(), start=1):
        header = _HEADER.match(line)
        if header:
            table = _dotted(header.group(1))
            if table == dotted_key:
                return number
            continue
        assign = _ASSIGN.match(line)
        if assign:
            key = _dotted(assign.group(1))
            full = f"{table}.{key}" if table else key
            if full == dotted_key or full.startswith(dotted_key + "."):
                return number
    return None


def load_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Parses a TOML file; a syntax error or bytes that are not UTF-8 name the file and line."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigFileError(path, None, "no such file") from None
    except IsADirectoryError:
        raise ConfigFileError(path, None, "is a directory, not a TOML file") from None
    except OSError as error:
        raise ConfigFileError(path, None, f"cannot be read ({error.strerror})") from None
    text = decode_utf8(path, raw)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigFileError(path, None, f"not valid TOML ({error})", line=getattr(error, "lineno", None)) from None
    except RecursionError:
        raise ConfigFileError(path, None, "not valid TOML (nested too deeply)") from None
    except ValueError as error:
        # tomllib's own int(): an integer of more than 4300 digits (CPython's limit)
        raise ConfigFileError(path, None, f"not valid TOML ({error})") from None


def byte_position(raw: bytes, offset: int) -> tuple[int, int]:
    """The 1-based (line, column) of byte `offset` of a file's bytes."""
    return raw.count(b"\n", 0, offset) + 1, offset - (raw.rfind(b"\n", 0, offset) + 1) + 1


def decode_utf8(path: str | os.PathLike[str], raw: bytes) -> str:
    """UTF-8 text of a file, or an error naming the file, line and byte offset."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as error:
        line, _ = byte_position(raw, error.start)
        raise ConfigFileError(path, None, f"not UTF-8 text (byte 0x{raw[error.start]:02x} at offset {error.start}); "
                                          "is this a binary file?", line=line) from None


def close_match(name: str, known: set[str]) -> str:
    """', did you mean X?' when a known name is close, else ''."""
    match = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
    return f"; did you mean '{match[0]}'?" if match else ""


class Table:
    """A view of one TOML table that knows its file and dotted position."""

    def __init__(self, path: str | os.PathLike[str], data: dict[str, Any], prefix: str = "") -> None:
        self.path = str(path)
        self.data = data
        self.prefix = prefix
        self.known: set[str] = set()            # every key the reader asked for
        self.children: dict[str, Table] = {}

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def error(self, name: str | None, reason: str) -> ConfigFileError:
        return ConfigFileError(self.path, self.key(name) if name else (self.prefix or None), reason)

    def has(self, name: str) -> bool:
        self.known.add(name)
        return name in self.data

    def table(self, name: str, required: bool = True) -> "Table":
        self.known.add(name)
        if name in self.children:
            return self.children[name]
        value = self.data.get(name)
        if value is None:
            if required:
                raise self.error(name, "missing table")
            value = {}
        if not isinstance(value, dict):
            raise self.error(name, f"expected a table, got {type(value).__name__}")
        child = Table(self.path, value, self.key(name))
        self.children[name] = child
        return child

    def allow(self, *names: str) -> None:
        """Keys that are valid though this reader does not read them here."""
        self.known.update(names)

    def only(self, names: set[str] | tuple[str, ...]) -> None:
        """These keys are this table's schema: any other one is refused now."""
        self.known.update(names)
        self._refuse_here()

    def refuse_unknown(self) -> None:
        """Refuses the first key or table, here or below, that no reader asked for."""
        self._refuse_here()
        for child in self.children.values():
            child.refuse_unknown()

    def _refuse_here(self) -> None:
        for name, value in self.data.items():
            if name not in self.known:
                what = "table" if isinstance(value, dict) else "key"
                shown = f"[{self.key(name)}]" if what == "table" else f"'{name}'"
                inside = f" in table [{self.prefix}]" if self.prefix else ""
                valid = f"; valid here: {', '.join(sorted(self.known))}" if self.known else ""
                raise ConfigFileError(self.path, self.key(name),
                                      f"unknown {what} {shown}{inside}{close_match(name, self.known) or valid}")

    def _value(self, name: str, default: Any) -> Any:
        self.known.add(name)
        if name in self.data:
            return self.data[name]
        if default is None:
            raise self.error(name, "missing key")
        return default

    def float(self, name: str, default: float | None = None, *, positive: bool = False,
              non_negative: bool = False, minimum: float | None = None,
              maximum: float | None = None) -> float:
        value = self._value(name, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(name, f"expected a number, got {value!r}")
        try:
            value = float(value)
        except OverflowError:
            raise self.error(name, f"must be finite, got {value}") from None
        if not math.isfinite(value):
            raise self.error(name, f"must be finite, got {value}")
        if positive and value <= 0.0:
            raise self.error(name, f"must be > 0, got {value}")
        if non_negative and value < 0.0:
            raise self.error(name, f"must be >= 0, got {value}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise self.error(name, f"must be <= {maximum}, got {value}")
        return value

    def int(self, name: str, default: int | None = None, *, positive: bool = False,
            choices: tuple[int, ...] | None = None, minimum: int | None = None,
            maximum: int | None = None) -> int:
        value = self._value(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"expected an integer, got {value!r}")
        if positive and value <= 0:
            raise self.error(name, f"must be > 0, got {value}")
        if choices is not None and value not in choices:
            raise self.error(name, f"must be one of {list(choices)}, got {value}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise self.error(name, f"must be <= {maximum}, got {value}")
        return value

    def str(self, name: str, default: str | None = None, *, choices: tuple[str, ...] | None = None) -> str:
        """With choices, the value is returned in the choices' own spelling;
        '_' and '-' are the same letter (botlab.names)."""
        from botlab.names import spelling

        value = self._value(name, default)
        if not isinstance(value, str):
            raise self.error(name, f"expected a string, got {value!r}")
        if choices is not None:
            by_spelling = {spelling(c): c for c in choices}
            if spelling(value) not in by_spelling:
                raise self.error(name, f"must be one of {', '.join(choices)}; got {value!r}"
                                       f"{close_match(spelling(value), set(by_spelling))}")
            return by_spelling[spelling(value)]
        return value

    def bool(self, name: str, default: bool | None = None) -> bool:
        value = self._value(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"expected true or false, got {value!r}")
        return value
