"""The simulator's [plant] keys: read from the shipped profiles, defaults,
and refusal of invalid profiles naming the file and the key."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import pytest

from botlab.robot.profile import load_profile, resolve_profile_path
from botlab.sim import DEFAULT_TERRAINS, BatteryConfig, ImuConfig, Simulator, read_plant
from botlab.tomlkeys import ConfigFileError


def test_shipped_profiles_carry_the_reports_lines_and_the_plant_keys():
    p105 = read_plant(load_profile("mbot-105"))
    # report eq. 5-8
    assert (p105.left_motor.forward.slope, p105.left_motor.forward.intercept) == (1.449, 0.0922)
    assert (p105.right_motor.reverse.slope, p105.right_motor.reverse.intercept) == (1.5583, -0.0975)
    assert p105.left_motor.tau_s == 0.1
    assert p105.left_encoder.counts_per_rev == 20 * 78
    assert (p105.left_encoder.polarity, p105.right_encoder.polarity) == (1, -1)
    assert (p105.left_motor.polarity, p105.right_motor.polarity) == (1, -1)
    assert p105.left_rub.force_n == 0.0 and p105.right_rub.force_n == 0.0
    p26 = read_plant(load_profile("mbot-26"))
    # report eq. 1-4, and the rubbing wheels
    assert (p26.left_motor.forward.slope, p26.left_motor.forward.intercept) == (1.6411, 0.1214)
    assert (p26.right_motor.forward.slope, p26.right_motor.forward.intercept) == (1.5508, 0.09)
    assert p26.left_rub.force_n > 0.0 and p26.right_rub.force_n > 0.0
    assert p26.terrains["sand"].rolling_resistance > p26.terrains["mat"].rolling_resistance == 0.0


def test_the_battery_starts_at_the_nominal_voltage_of_the_lines():
    b = read_plant(load_profile("mbot-105")).battery
    # V_t = V_empty + (V_full - V_empty) q - I_idle R, within 0.5 % of nominal
    v_t = b.empty_voltage_v + (b.full_voltage_v - b.empty_voltage_v) * b.initial_charge \
        - b.idle_current_a * b.internal_resistance_ohm
    assert v_t == pytest.approx(b.nominal_voltage_v, rel=5e-3)


def _write(tmp_path: Path, edit) -> Path:
    text = resolve_profile_path("mbot-105").read_text(encoding="utf-8")
    path = tmp_path / "robot.toml"
    path.write_text(edit(text), encoding="utf-8")
    return path


def _minimal(text: str) -> str:
    """The profile without any of the simulator's optional [plant] keys."""
    keep, skip = [], False
    optional_tables = ("[plant.motor]", "[plant.encoder]", "[plant.battery]", "[plant.imu]", "[plant.terrain.",
                       "[plant.rub.")
    optional_keys = ("mass_kg", "drive_load_fraction", "rim_mass_kg", "physics_rate_hz", "jitter_std_s",
                     "timer_resolution_s", "initial_terrain")
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            skip = stripped.startswith(optional_tables) and not stripped.startswith("[plant.motor.")
        if skip or stripped.split("=")[0].strip() in optional_keys:
            continue
        keep.append(line)
    return "\n".join(keep) + "\n"


def test_missing_keys_take_the_documented_defaults(tmp_path):
    plant = read_plant(load_profile(_write(tmp_path, _minimal)))
    assert plant.mass_kg == 1.5 and plant.rim_mass_kg == 0.2 and plant.drive_load_fraction == 0.8
    assert plant.physics_rate_hz == 1000.0 and plant.jitter_std_s == 0.0005
    assert plant.left_motor.tau_s == 0.1
    assert plant.battery == BatteryConfig()
    assert plant.imu == ImuConfig()
    assert plant.terrains == DEFAULT_TERRAINS
    assert plant.imu_fault == "ok" and plant.initial_terrain == "mat"
    # the polarities follow what the firmware believes ([geometry])
    assert (plant.right_encoder.polarity, plant.right_motor.polarity) == (-1, -1)


@pytest.mark.parametrize("old, new, key", [
    ("tau_s = 0.1", "tau_s = 0.0", "plant.motor.tau_s"),
    ("tau_s = 0.1", "tau_s = \"fast\"", "plant.motor.tau_s"),
    ("tau_s = 0.1", "tua_s = 0.1", "plant.motor.tua_s"),
    ("mass_kg = 1.5", "mass_kg = -1.5", "plant.mass_kg"),
    ("drive_load_fraction = 0.8", "drive_load_fraction = 1.2", "plant.drive_load_fraction"),
    ("initial_terrain = \"mat\"", "initial_terrain = \"ice\"", "plant.initial_terrain"),
    ("fault = \"ok\"", "fault = \"melted\"", "plant.imu.fault"),
    ("sample_rate_hz = 100.0", "sample_rate_hz = 5000.0", "plant.imu.sample_rate_hz"),
    ("noise_density_rad_s_sqrt_hz = 1.2e-4", "noise_density_rad_s_sqrt_hz = -1.0",
     "plant.imu.noise_density_rad_s_sqrt_hz"),
    ("empty_voltage_v = 11.4", "empty_voltage_v = 13.0", "plant.battery.empty_voltage_v"),
    ("initial_charge = 0.75", "initial_charge = 1.5", "plant.battery.initial_charge"),
    ("left_initial_count = 0", "left_initial_count = 4294967296", "plant.encoder.left_initial_count"),
    ("left_polarity = 1              #", "left_polarity = 2              #", "plant.motor.left_polarity"),
    ("counts_per_rev = 1560.0", "counts_per_rev = 0.0", "plant.encoder.counts_per_rev"),
    ("traction = 0.45", "traction = 0.0", "plant.terrain.sand.traction"),
    ("physics_rate_hz = 1000.0", "physics_rate_hz = 10.0", "plant.physics_rate_hz"),
    ("intercept = 0.0922", "intercept = -0.0922", "plant.motor.left.forward.intercept"),
])
def test_an_invalid_profile_is_refused_naming_file_and_key(tmp_path, old, new, key):
    path = _write(tmp_path, lambda t: t.replace(old, new, 1))
    assert path.read_text() != resolve_profile_path("mbot-105").read_text()
    line = _line_of(path, new)
    with pytest.raises(ConfigFileError, match=re.escape(f"{path}:{line}: key '{key}'")):
        read_plant(load_profile(path))


def _line_of(path, text: str) -> int:
    """1-based line of the first line that starts with text (what the error must point at)."""
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if line.strip().startswith(text))


def test_unknown_plant_table_is_refused(tmp_path):
    path = _write(tmp_path, lambda t: t + "\n[plant.wind]\nspeed_m_s = 3.0\n")
    with pytest.raises(ConfigFileError, match=re.escape(f"{path}:{_line_of(path, '[plant.wind]')}: key 'plant.wind'")):
        Simulator(load_profile(path))


def test_c_validation_names_the_field_for_values_python_lets_through():
    profile = load_profile("mbot-105")
    plant = read_plant(profile)
    bad = replace(plant, rim_mass_kg=0.0)  # bypasses the TOML reader
    with pytest.raises(ValueError, match=r"SimConfig\.rim_mass_kg: "):
        Simulator(profile, plant=bad)
