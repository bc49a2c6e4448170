"""Saved run data: ``run.json`` (everything but arrays) and ``arrays.npz``.

In run.json every numpy array in a figure's data is replaced by a reference
``{"$array": "<section>/<figure>/<path>"}``, where <path> is the array's place
in the data joined by "/" (dict keys and list indices, e.g. ``series/0/y``);
arrays.npz holds the array under that same key.  Arrays come back
bit-identical (dtype, shape and every bit, NaN payloads included).

Outside arrays, values are JSON: numpy scalars become Python numbers, tuples
become lists, and non-finite floats become null (JSON has no NaN; a metric
that is undefined reads as null, and the page shows it as a dash).  Arrays in
meta or metrics are stored as (nested) lists.
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from botlab.atomic import atomic_write_bytes, atomic_write_text
from botlab.report.model import STATUSES, Figure, RunData, Section, Table

__all__ = ["RUN_JSON", "ARRAYS_NPZ", "FORMAT", "FORMAT_VERSION", "RunDataError",
           "save_run", "load_run", "run_document", "jsonable"]

RUN_JSON = "run.json"
ARRAYS_NPZ = "arrays.npz"
FORMAT = "botlab-run"
FORMAT_VERSION = 1
ARRAY_REF = "$array"
# A fixed zip timestamp, so the same arrays give the same bytes.
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)
# The path of a value in a figure's data starts with sections[i].figures[j].data.
_DATA_DEPTH = 5


class RunDataError(ValueError):
    """Saved run data that is missing or malformed; the message names file and key."""


def _where(parts: list[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _encode(value: Any, parts: list[str | int], arrays: dict[str, np.ndarray] | None,
            array_prefix: str) -> Any:
    """JSON form of `value`; arrays go to `arrays` (or become lists when it is None)."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf" or value.ndim > 2:
            raise ValueError(f"{_where(parts)}: arrays must be 1-D or 2-D numeric, "
                             f"got dtype {value.dtype} with shape {value.shape}")
        if arrays is None:
            return _encode(value.tolist(), parts, None, array_prefix)
        key = array_prefix + "/".join(str(p) for p in parts[_DATA_DEPTH:])
        arrays[key] = value
        return {ARRAY_REF: key}
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ValueError(f"{_where(parts)}: keys must be strings, got {k!r}")
            if arrays is not None and ("/" in k or k == ARRAY_REF):
                # figure data: "/" separates array keys, and {"$array": ...} is a reference
                raise ValueError(f"{_where(parts)}: a figure's data keys may not contain '/' "
                                 f"or be {ARRAY_REF!r}, got {k!r}")
            out[k] = _encode(v, parts + [k], arrays, array_prefix)
        return out
    if isinstance(value, (list, tuple)):
        return [_encode(v, parts + [i], arrays, array_prefix) for i, v in enumerate(value)]
    raise ValueError(f"{_where(parts)}: a {type(value).__name__} cannot be saved "
                     f"(use JSON values or numpy arrays)")


def jsonable(value: Any, where: str = "value") -> Any:
    """`value` as strict JSON (numpy scalars unwrapped, NaN -> null, arrays -> lists)."""
    return _encode(value, [where], None, "")


def run_document(run: RunData) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The run.json document of `run` and the arrays it references."""
    arrays: dict[str, np.ndarray] = {}
    sections = []
    for i, s in enumerate(run.sections):
        base: list[str | int] = ["sections", i]
        figures = []
        for j, f in enumerate(s.figures):
            fparts = base + ["figures", j]
            figures.append({"name": f.name, "caption": f.caption, "kind": f.kind,
                            "data": _encode(f.data, fparts + ["data"], arrays, f"{s.key}/{f.name}/")})
        sections.append({
            "key": s.key, "title": s.title, "status": s.status,
            "paragraphs": [str(p) for p in s.paragraphs],
            "tables": [{"caption": t.caption, "columns": list(t.columns),
                        "rows": _encode(t.rows, base + ["tables", k, "rows"], None, ""),
                        "notes": t.notes} for k, t in enumerate(s.tables)],
            "figures": figures,
            "metrics": _encode(s.metrics, base + ["metrics"], None, ""),
        })
    doc = {"format": FORMAT, "version": FORMAT_VERSION,
           "meta": _encode(run.meta, ["meta"], None, ""), "sections": sections}
    return doc, arrays


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """np.savez's layout (np.load reads it), without the wall-clock timestamps."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for key, array in arrays.items():
            info = zipfile.ZipInfo(key + ".npy", date_time=_ZIP_EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            with archive.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, array, allow_pickle=False)
    return buffer.getvalue()


def save_run(run: RunData, directory: str | os.PathLike[str]) -> Path:
    """Write directory/run.json and directory/arrays.npz (each atomically)."""
    doc, arrays = run_document(run)
    target = Path(directory)
    target.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(target / ARRAYS_NPZ, _npz_bytes(arrays))
    atomic_write_text(target / RUN_JSON, json.dumps(doc, indent=1, ensure_ascii=False, allow_nan=False) + "\n")
    return target


class _Reader:
    """Typed access to the parsed run.json; every failure names the file and key."""

    def __init__(self, path: Path, arrays: Callable[[str, str], np.ndarray]) -> None:
        self.path = path
        self.array = arrays

    def fail(self, where: str, problem: str) -> RunDataError:
        return RunDataError(f"{self.path}: key '{where}': {problem}")

    def get(self, obj: dict, key: str, kind: type | tuple[type, ...], where: str) -> Any:
        at = f"{where}.{key}" if where else key
        if key not in obj:
            raise self.fail(at, "missing")
        value = obj[key]
        if not isinstance(value, kind):
            names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
            raise self.fail(at, f"expected {names}, got {type(value).__name__}")
        return value

    def strings(self, obj: dict, key: str, where: str) -> list[str]:
        values = self.get(obj, key, list, where)
        for i, v in enumerate(values):
            if not isinstance(v, str):
                raise self.fail(f"{where}.{key}[{i}]", f"expected str, got {type(v).__name__}")
        return values

    def decode(self, value: Any, where: str) -> Any:
        if isinstance(value, dict):
            if set(value) == {ARRAY_REF}:
                return self.array(value[ARRAY_REF], where)
            return {k: self.decode(v, f"{where}.{k}") for k, v in value.items()}
        if isinstance(value, list):
            return [self.decode(v, f"{where}[{i}]") for i, v in enumerate(value)]
        return value


def _read_arrays(path: Path) -> dict[str, np.ndarray] | None:
    if not path.is_file():
        return None
    try:
        # our own handle: np.load leaks the one it opens when the archive is corrupt
        with open(path, "rb") as handle:
            archive = np.load(handle, allow_pickle=False)
            if not isinstance(archive, np.lib.npyio.NpzFile):
                raise ValueError("a single .npy array, not an .npz archive")
            with archive:
                return {key: archive[key] for key in archive.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as error:
        raise RunDataError(f"{path}: not a readable .npz archive ({error})") from None


def strict_json(text: str, path: Path) -> Any:
    """json.loads, refusing NaN and Infinity: they are not JSON (RFC 8259),
    and save_run never writes them."""
    def refuse(token: str) -> None:
        # parse_constant is not told where: find the token outside strings
        index = _constant_position(text, token)
        line = text.count("\n", 0, index) + 1
        column = index - (text.rfind("\n", 0, index) + 1) + 1
        raise RunDataError(f"{path}: not strict JSON (line {line}, column {column}): {token} is not a JSON "
                           "number (write null for a missing value)")
    return json.loads(text, parse_constant=refuse)


def _constant_position(text: str, token: str) -> int:
    index, in_string = 0, False
    while index < len(text):
        char = text[index]
        if in_string:
            if char == "\\":
                index += 2  # an escaped character, a quote included
                continue
            in_string = char != '"'
        elif char == '"':
            in_string = True
        elif text.startswith(token, index):
            return index
        index += 1
    return 0


def load_run(directory: str | os.PathLike[str]) -> RunData:
    """Read back what `save_run` wrote: same values, arrays bit-identical."""
    source = Path(directory)
    if not source.is_dir():
        raise RunDataError(f"{source}: " + ("not a directory" if source.exists() else "no such directory"))
    run_json = source / RUN_JSON
    if not run_json.is_file():
        raise RunDataError(f"{run_json}: missing, so {source} holds no saved botlab run "
                           f"(write one with `botlab lab --out {source}`)")
    try:
        doc = strict_json(run_json.read_text(encoding="utf-8"), run_json)
    except json.JSONDecodeError as error:
        raise RunDataError(f"{run_json}: not valid JSON (line {error.lineno}, column {error.colno}): "
                           f"{error.msg}") from None
    except UnicodeDecodeError as error:
        raise RunDataError(f"{run_json}: not UTF-8 text ({error})") from None
    npz_path = source / ARRAYS_NPZ
    arrays = _read_arrays(npz_path)

    def array(key: Any, where: str) -> np.ndarray:
        if arrays is None:
            raise RunDataError(f"{npz_path}: missing, and {run_json} key '{where}' refers to array {key!r}")
        if not isinstance(key, str) or key not in arrays:
            raise RunDataError(f"{npz_path}: has no array {key!r} (referred to by {run_json} key '{where}')")
        return arrays[key]

    r = _Reader(run_json, array)
    if not isinstance(doc, dict):
        raise RunDataError(f"{run_json}: expected a JSON object at the top, got {type(doc).__name__}")
    if r.get(doc, "format", str, "") != FORMAT:
        raise r.fail("format", f"expected {FORMAT!r}, got {doc['format']!r}")
    version = r.get(doc, "version", int, "")
    if version != FORMAT_VERSION:
        raise r.fail("version", f"this botlab reads version {FORMAT_VERSION}, the file is version {version}")
    meta = r.get(doc, "meta", dict, "")
    sections = [_section(r, s, f"sections[{i}]")
                for i, s in enumerate(r.get(doc, "sections", list, ""))]
    try:
        return RunData(meta=meta, sections=sections)
    except ValueError as error:
        raise r.fail("sections", str(error)) from None


def _section(r: _Reader, doc: Any, where: str) -> Section:
    if not isinstance(doc, dict):
        raise r.fail(where, f"expected object, got {type(doc).__name__}")
    status = r.get(doc, "status", str, where)
    if status not in STATUSES:
        raise r.fail(f"{where}.status", f"expected one of {STATUSES}, got {status!r}")
    tables = []
    for k, t in enumerate(r.get(doc, "tables", list, where)):
        at = f"{where}.tables[{k}]"
        if not isinstance(t, dict):
            raise r.fail(at, f"expected object, got {type(t).__name__}")
        try:
            tables.append(Table(caption=r.get(t, "caption", str, at), columns=r.strings(t, "columns", at),
                                rows=r.get(t, "rows", list, at), notes=r.get(t, "notes", str, at)))
        except (ValueError, TypeError) as error:
            if isinstance(error, RunDataError):
                raise
            raise r.fail(at, str(error)) from None
    figures = []
    for j, f in enumerate(r.get(doc, "figures", list, where)):
        at = f"{where}.figures[{j}]"
        if not isinstance(f, dict):
            raise r.fail(at, f"expected object, got {type(f).__name__}")
        name = r.get(f, "name", str, at)
        try:
            figures.append(Figure(name=name, caption=r.get(f, "caption", str, at),
                                  kind=r.get(f, "kind", str, at),
                                  data=r.decode(r.get(f, "data", dict, at), f"{at}.data")))
        except RunDataError:
            raise
        except ValueError as error:
            raise r.fail(f"{at}.name", str(error)) from None
    key = r.get(doc, "key", str, where)
    try:
        return Section(key=key, title=r.get(doc, "title", str, where), status=status,
                       paragraphs=r.strings(doc, "paragraphs", where), tables=tables, figures=figures,
                       metrics=r.get(doc, "metrics", dict, where))
    except RunDataError:
        raise
    except ValueError as error:
        raise r.fail(f"{where}.key", str(error)) from None
