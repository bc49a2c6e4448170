"""The profile keys of C rows come from the rows themselves (params.h's
BOTLAB_PROFILE_KEY tail; docs/architecture.md, "Where a change goes"): a
profile-settable field is one C row, and no Python line restates its key,
default or plausible range."""

from __future__ import annotations

import math

import pytest

from botlab import _core
from botlab.core import params
from botlab.core.keys import REQUIRED, ROW, Key, row_key, row_keys
from botlab.robot.description import CONTROL, GEOMETRY, SOFTWARE_KEYS
from botlab.tomlkeys import ConfigFileError, Table

# C rows whose keys are written in Python, and why: the tail cannot say it.
HAND_WRITTEN_ROW_KEYS = {
    # botlab.robot.description: a choice of +1 or -1, and one encoder row is two keys
    "geometry.left_encoder_polarity", "geometry.right_encoder_polarity",
    "geometry.left_motor_polarity", "geometry.right_motor_polarity",
    # botlab.calibration.lines: one line row is eight keys, of the profile and of the calibration file
    "calibration.{left,right}.{forward,reverse}.slope", "calibration.{left,right}.{forward,reverse}.intercept",
}


def c_rows() -> list[params.Field]:
    return [row for cls in vars(_core).values() if isinstance(cls, type) and hasattr(cls, "__fields__")
            for row in params.fields(cls)]


def declaring_rows() -> list[params.Field]:
    """The firmware config's rows (nested included) that declare a profile key."""
    return [row for _, row in params.flat_rows(_core.FirmwareConfigC) if row.profile is not None]


def test_every_profile_key_of_a_c_row_is_the_rows_declaration():
    """Each software key that sets a C row is made from that row's tail
    (row_key), but for the polarities named above; and the tail is the one
    declaration: every row that declares a key is in the profile's keys."""
    rows = c_rows()
    by_hand = sorted(k.path for k in SOFTWARE_KEYS if k.row in rows and k.row.profile is None)
    assert by_hand == sorted(HAND_WRITTEN_ROW_KEYS)
    for key in SOFTWARE_KEYS:
        if key.row.profile is not None:
            assert key == row_key(key.row), key.path
    declared = {row_key(row).path for row in declaring_rows()}
    assert declared <= {key.path for key in SOFTWARE_KEYS}
    assert {row_key(row).path for row in declaring_rows()} == \
        {k.path for k in (*GEOMETRY.values(), *CONTROL.values()) if k.row.profile is not None}


# What the rows declare (params.h tails of drive.h, odometry.h, firmware.h,
# gyrodometry.h, geometry.h), as the profile's keys had them written by hand:
# default, and the range in words as the docs and the messages show it.
EXPECTED = {
    "control.max_accel_m_s2": (0.0, ">= 0, <= 50"),
    "control.max_angular_accel_rad_s2": (0.0, ">= 0, <= 500"),
    "control.command_timeout_s": (1.0, ">= 0, <= 60"),
    "control.odometry_integrator": ("midpoint", "euler, midpoint, exact-arc"),
    "control.heading_source": ("odometry", "odometry, gyrodometry"),
    "control.gyro_threshold_rate_rad_s": (0.25, "> 0, <= 10"),
    "geometry.wheel_radius_m": (None, ">= 0.005, <= 0.25"),
    "geometry.wheel_base_m": (None, ">= 0.03, <= 1"),
    "geometry.gear_ratio": (None, ">= 1, <= 1000"),
    "geometry.encoder_resolution": (None, ">= 1, <= 20000"),
}


def test_the_rows_keys_keep_their_defaults_and_ranges():
    keys = {k.path: k for k in SOFTWARE_KEYS}
    for path, (default, valid) in EXPECTED.items():
        assert keys[path].default_value() == default, path
        assert keys[path].valid == valid, path
        assert (keys[path].default is REQUIRED) == (default is None), path


def _Table(data: dict) -> Table:
    """A profile's [control] table holding `data`."""
    return Table("robot.toml", data, "control")


def _fake_drive_config(profile: dict | None) -> type:
    """A bound class as the binding makes one (``__fields__``), for a drive
    table with one new row: what adding a C row with its tail gives Python."""
    row = {"name": "max_jerk_m_s3", "kind": "number", "c_type": "float", "type": "float", "default": 0.0,
           "lo": 0.0, "hi": math.inf, "bounds": "closed", "status": "BOTLAB_ERR_RANGE", "unit": "m/s^3",
           "doc": "jerk limit of the body set-point; 0 = unlimited", "profile": profile}
    return type("FakeDriveConfigC", (), {"__fields__": (row,)})


def test_a_new_row_with_its_tail_is_a_profile_key_refused_outside_its_range():
    """One C row (here as the binding would publish it) is the whole key: its
    path, default, range and message, with no Python line."""
    tail = {"key": "control", "default": "row", "bounds": "closed", "lo": 0.0, "hi": 200.0, "doc": ""}
    keys = row_keys(_fake_drive_config(tail), "control")
    assert list(keys) == ["max_jerk_m_s3"]
    key = keys["max_jerk_m_s3"]
    assert (key.path, key.default, key.maximum, key.minimum, key.valid) == \
        ("control.max_jerk_m_s3", ROW, 200.0, None, ">= 0, <= 200")
    assert key.read(_Table({"max_jerk_m_s3": 150.0})) == 150.0
    with pytest.raises(ConfigFileError, match=r"max_jerk_m_s3.*must be <= 200, got 250\.0 \(valid: >= 0, <= 200\)"):
        key.read(_Table({"max_jerk_m_s3": 250.0}))
    with pytest.raises(ConfigFileError, match=r"must be >= 0, got -1\.0 \(valid: >= 0, <= 200\)"):
        key.read(_Table({"max_jerk_m_s3": -1.0}))
    # without the tail the row is no key: the tail is what makes one
    assert row_keys(_fake_drive_config(None), "control") == {}


def test_a_tail_the_key_cannot_say_is_refused():
    """An open lower bound other than > 0 over a row's >= 0 has no Key
    spelling: refused when the keys are made, not silently widened."""
    tail = {"key": "control", "default": "row", "bounds": "above", "lo": 1.0, "hi": 200.0, "doc": ""}
    with pytest.raises(ValueError, match="plausible range open at 1.0"):
        row_keys(_fake_drive_config(tail), "control")


def test_a_profile_value_past_a_rows_plausible_range_is_refused_naming_it(tmp_path):
    """End to end on a real row: the drive's max_accel_m_s2 (C takes any
    value >= 0) refused above its tail's 50 in a profile."""
    import tomllib

    import tomli_w
    from botlab.robot.profile import load_profile

    from pathlib import Path

    data = tomllib.loads(Path(load_profile("mbot-105").path).read_text(encoding="utf-8"))
    data.setdefault("control", {})["max_accel_m_s2"] = 51.0
    path = tmp_path / "robot.toml"
    path.write_text(tomli_w.dumps(data))
    with pytest.raises(ConfigFileError, match=r"control\.max_accel_m_s2.*must be <= 50, got 51\.0 "
                                              r"\(valid: >= 0, <= 50\)"):
        load_profile(path)
    assert isinstance(CONTROL["max_accel_m_s2"], Key)


def _other_value(key: Key, current):
    """A value of `key` other than `current`, inside its plausible range."""
    row = key.row
    if row.kind == "enum":
        spellings = [member.lower().replace("_", "-") for member in row.type.__members__]
        return next(choice for choice in spellings if choice != str(current))
    lo, hi = row.profile.lo, row.profile.hi
    return (lo + hi) / 3.0 if not math.isclose((lo + hi) / 3.0, float(current)) else (lo + hi) / 2.0


def test_every_control_key_a_row_declares_reaches_the_firmware_config():
    """A [control] key that is read but never set in the firmware's config
    would be a silent no-op: each row-declared key, set to another plausible
    value, shows up in firmware_config's field of that row (every path of it)."""
    import dataclasses

    from botlab.robot.config import firmware_config
    from botlab.robot.profile import load_profile

    profile = load_profile("mbot-105")
    paths = {}
    for path, row in params.flat_rows(_core.FirmwareConfigC):
        paths.setdefault(id(row), []).append(path)
    declared = [(name, key) for name, key in CONTROL.items() if key.row.profile is not None]
    assert len(declared) >= 5
    for name, key in declared:
        value = _other_value(key, getattr(profile.control, name))
        changed = dataclasses.replace(profile, control=dataclasses.replace(profile.control, **{name: value}))
        config = firmware_config(changed)
        rows = [p for p, row in params.flat_rows(_core.FirmwareConfigC) if row == key.row]
        assert rows, name
        for path in rows:
            got = config
            for part in path.split("."):
                got = getattr(got, part)
            if key.row.kind == "enum":
                assert str(got) == value, (name, path, got, value)
            else:
                assert math.isclose(float(got), float(value), rel_tol=1e-6), (name, path, got, value)
