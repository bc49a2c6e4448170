"""Run data: the dataclasses' checks, and run.json + arrays.npz round trips."""

import json
import math
import re

import numpy as np
import pytest

from botlab.report import Figure, RunData, RunDataError, Section, Table, load_run, new_meta, save_run
from botlab.report.sample import SAMPLE_DATE, sample_run
from botlab.robot.profile import resolve_profile_path


def arrays_run() -> RunData:
    """Arrays of several dtypes and shapes, one NaN with a non-default payload."""
    payload_nan = np.array([0x7FF8_0000_DEAD_BEEF], dtype=np.uint64).view(np.float64)
    data = {
        "t": np.linspace(0.0, 1.0, 7),
        "series": [{"label": "f32", "y": np.arange(7, dtype=np.float32) / 3},
                   {"label": "nan", "y": np.concatenate([payload_nan, np.full(6, -0.0)])}],
        "grid": np.arange(12, dtype=np.int32).reshape(3, 4),
        "fortran": np.asfortranarray(np.arange(6.0).reshape(2, 3)),
        "flags": np.array([True, False]),
        "ylabels": ["y (1)"],
        "nested": {"deep": [{"v": np.array([1e-300, 1e300])}]},
    }
    return RunData({"robot": "r", "seed": 3},
                   [Section("s1", "S1", figures=[Figure("f1", "c", "timeseries", data)])])


def walk_arrays(value, path=""):
    if isinstance(value, np.ndarray):
        yield path, value
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from walk_arrays(v, f"{path}/{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from walk_arrays(v, f"{path}/{i}")


def test_arrays_come_back_bit_identical(tmp_path):
    run = arrays_run()
    save_run(run, tmp_path)
    back = load_run(tmp_path)
    before = dict(walk_arrays(run.sections[0].figures[0].data))
    after = dict(walk_arrays(back.sections[0].figures[0].data))
    assert set(before) == set(after) and len(before) == 7
    for key, a in before.items():
        b = after[key]
        assert (b.dtype, b.shape) == (a.dtype, a.shape), key
        assert np.ascontiguousarray(b).tobytes() == np.ascontiguousarray(a).tobytes(), key
    # the NaN's payload bits and the sign of -0.0 survive
    nan_back = after["/series/1/y"]
    assert nan_back[:1].view(np.uint64)[0] == 0x7FF8_0000_DEAD_BEEF
    assert math.copysign(1.0, nan_back[1]) == -1.0


def test_arrays_are_keyed_section_figure_path_and_referenced_from_run_json(tmp_path):
    save_run(arrays_run(), tmp_path)
    with np.load(tmp_path / "arrays.npz") as archive:
        keys = sorted(archive.files)
    assert keys == sorted(["s1/f1/t", "s1/f1/series/0/y", "s1/f1/series/1/y", "s1/f1/grid",
                           "s1/f1/fortran", "s1/f1/flags", "s1/f1/nested/deep/0/v"])
    doc = json.loads((tmp_path / "run.json").read_text())
    data = doc["sections"][0]["figures"][0]["data"]
    assert data["series"][0] == {"label": "f32", "y": {"$array": "s1/f1/series/0/y"}}
    assert data["ylabels"] == ["y (1)"]
    assert doc["format"] == "botlab-run" and doc["version"] == 1


def test_everything_else_round_trips_equal(tmp_path):
    run = sample_run()
    save_run(run, tmp_path)
    back = load_run(tmp_path)
    assert back.meta == run.meta
    assert [s.key for s in back.sections] == ["calibrate", "step", "square", "umbmark", "maze"]
    for a, b in zip(run.sections, back.sections):
        assert (a.key, a.title, a.status, a.paragraphs, a.tables, a.metrics) == \
               (b.key, b.title, b.status, b.paragraphs, b.tables, b.metrics)
        assert [(f.name, f.caption, f.kind) for f in a.figures] == [(f.name, f.caption, f.kind) for f in b.figures]
    step = back.section("step")
    assert step.tables[0].rows[0] == ["open loop", 0.1758, 0.0, None]
    assert back.section("maze").status == "not_built"


def test_saving_twice_gives_the_same_bytes(tmp_path):
    save_run(sample_run(), tmp_path / "a")
    save_run(sample_run(), tmp_path / "b")
    for name in ("run.json", "arrays.npz"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_json_values_numpy_scalars_and_non_finite_floats(tmp_path):
    metrics = {"n": np.int64(4), "x": np.float32(0.5), "nan": math.nan, "inf": np.float64(np.inf),
               "gains": np.array([1.0, 0.5]), "pair": (1, 2), "ok": True}
    table = Table("t", ["a (s)", "b"], [[np.float64(1.25), math.nan]])
    run = RunData({"seed": np.int32(9)}, [Section("s", "S", metrics=metrics, tables=[table])])
    save_run(run, tmp_path)
    back = load_run(tmp_path).sections[0]
    assert back.metrics == {"n": 4, "x": 0.5, "nan": None, "inf": None, "gains": [1.0, 0.5],
                            "pair": [1, 2], "ok": True}
    assert type(back.metrics["n"]) is int
    assert back.tables[0].rows == [[1.25, None]]
    assert load_run(tmp_path).meta == {"seed": 9}


@pytest.mark.parametrize("data, where", [
    ({"x": object()}, "sections[0].figures[0].data.x"),
    ({"s": [{"y": np.zeros((2, 2, 2))}]}, "sections[0].figures[0].data.s[0].y"),
    ({"s": [{"y": np.array(["a", "b"])}]}, "sections[0].figures[0].data.s[0].y"),
    ({"a/b": 1}, "sections[0].figures[0].data"),
    ({"$array": "x"}, "sections[0].figures[0].data"),
])
def test_unsaveable_data_is_refused_with_its_place(tmp_path, data, where):
    run = RunData({}, [Section("s", "S", figures=[Figure("f", "c", "xy", data)])])
    with pytest.raises(ValueError) as info:
        save_run(run, tmp_path)
    assert str(info.value).startswith(where + ":")
    assert not (tmp_path / "run.json").exists()


def test_model_checks():
    with pytest.raises(ValueError, match="row 1 has 1 cells, the header has 2"):
        Table("t", ["a (s)", "b (m)"], [[1, 2], [3]])
    with pytest.raises(ValueError, match="row 0 column 1 is a list"):
        Table("t", ["a (s)", "b (m)"], [[1, [2]]])
    with pytest.raises(ValueError, match="status must be one of"):
        Section("s", "S", status="skipped")
    with pytest.raises(ValueError, match="file-safe id"):
        Section("my section", "S")
    with pytest.raises(ValueError, match="file-safe id"):
        Figure("a/b", "c", "xy", {})
    with pytest.raises(ValueError, match="reserved"):
        Section("meta", "Meta")
    with pytest.raises(ValueError, match=r"figure names repeat: \['f'\]"):
        Section("s", "S", figures=[Figure("f", "1", "xy", {}), Figure("f", "2", "xy", {})])
    with pytest.raises(ValueError, match=r"section keys repeat: \['s'\]"):
        RunData({}, [Section("s", "S"), Section("s", "T")])


def test_not_built_and_failed_sections_say_so_plainly():
    s = Section.not_built("maze", "Maze drive")
    assert s.status == "not_built" and not s.figures and not s.metrics
    assert s.paragraphs == ["This experiment is not built yet, so this run has no results for it."]
    f = Section.failed("step", "Step", ZeroDivisionError("division by zero"))
    assert f.status == "failed"
    assert f.paragraphs == ["This experiment failed in this run: ZeroDivisionError: division by zero"]


def test_new_meta_copies_the_profile_and_fixes_the_date():
    path = resolve_profile_path("mbot-26")
    meta = new_meta("mbot-26", path, seed=7, command_line=["botlab", "lab", "--out", "my report"],
                    durations_s={"step": 1}, now=SAMPLE_DATE)
    from botlab import __version__
    assert meta == {"robot": "mbot-26", "profile_path": str(path), "profile_toml": path.read_text(),
                    "botlab_version": __version__, "seed": 7, "date_utc": "2024-05-01T12:00:00+00:00",
                    "command_line": "botlab lab --out 'my report'", "durations_s": {"step": 1.0}}
    now = new_meta("mbot-26", path, 1, "botlab lab")["date_utc"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", now)
    with pytest.raises(ValueError, match="duration of 'step'"):
        new_meta("mbot-26", path, 1, "x", durations_s={"step": -1.0})


# --- errors on reading: they name the file and the key ---------------------------

@pytest.fixture
def saved(tmp_path):
    save_run(sample_run(), tmp_path)
    return tmp_path


def edit_run_json(directory, change):
    path = directory / "run.json"
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))
    return path


def test_missing_directory(tmp_path):
    with pytest.raises(RunDataError, match=re.escape(f"{tmp_path / 'nope'}: no such directory")):
        load_run(tmp_path / "nope")


def test_directory_without_run_json(tmp_path):
    with pytest.raises(RunDataError, match=re.escape(f"{tmp_path / 'run.json'}: missing")):
        load_run(tmp_path)


def test_corrupt_json_names_the_file_and_the_line(saved):
    (saved / "run.json").write_text('{"format": "botlab-run",\n "version": 1,\n "meta": {,}}')
    with pytest.raises(RunDataError, match=re.escape(f"{saved / 'run.json'}: not valid JSON (line 3, column 11)")):
        load_run(saved)


@pytest.mark.parametrize("change, key, problem", [
    (lambda d: d["sections"][1]["figures"][0].pop("kind"), "sections[1].figures[0].kind", "missing"),
    (lambda d: d.pop("meta"), "meta", "missing"),
    (lambda d: d["sections"][0].update(paragraphs="text"), "sections[0].paragraphs", "expected list, got str"),
    (lambda d: d["sections"][2].update(status="maybe"), "sections[2].status", "expected one of"),
    (lambda d: d["sections"][0]["tables"][0].update(columns=["a", 3]), "sections[0].tables[0].columns[1]",
     "expected str, got int"),
    (lambda d: d["sections"][1]["tables"][0]["rows"][0].pop(), "sections[1].tables[0]", "row 0 has 3 cells"),
    (lambda d: d.update(version=99), "version", "this botlab reads version 1"),
    (lambda d: d.update(format="other"), "format", "expected 'botlab-run'"),
])
def test_malformed_run_json_names_the_key(saved, change, key, problem):
    path = edit_run_json(saved, change)
    with pytest.raises(RunDataError) as info:
        load_run(saved)
    message = str(info.value)
    assert message.startswith(f"{path}: key '{key}': "), message
    assert problem in message


def test_missing_arrays_file_names_it_and_the_reference(saved):
    (saved / "arrays.npz").unlink()
    with pytest.raises(RunDataError) as info:
        load_run(saved)
    message = str(info.value)
    assert message.startswith(f"{saved / 'arrays.npz'}: missing")
    assert "sections[0].figures[0].data.points[0].speed" in message


def test_missing_array_key_names_it(saved):
    edit_run_json(saved, lambda d: d["sections"][1]["figures"][0]["data"]["series"][0]
                  .update(y={"$array": "step/wheel_speed/nothing"}))
    with pytest.raises(RunDataError, match=re.escape(f"{saved / 'arrays.npz'}: has no array "
                                                     "'step/wheel_speed/nothing' (referred to by")):
        load_run(saved)


def test_corrupt_arrays_file(saved):
    (saved / "arrays.npz").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(RunDataError, match=re.escape(f"{saved / 'arrays.npz'}: not a readable .npz archive")):
        load_run(saved)
