"""Robot profiles: shipped ones load; invalid ones are refused naming file and key."""

import tomllib
from pathlib import Path

import pytest
import tomli_w

from botlab.robot.profile import ConfigFileError, load_profile, shipped_profiles

REPORT_LINES = {
    # the report's equations 1-8: (slope, intercept) per wheel and direction
    "mbot-26": {"left": {"forward": (1.6411, 0.1214), "reverse": (1.7047, -0.0991)},
                "right": {"forward": (1.5508, 0.09), "reverse": (1.55, -0.0942)}},
    "mbot-105": {"left": {"forward": (1.449, 0.0922), "reverse": (1.5149, -0.0924)},
                 "right": {"forward": (1.5339, 0.1102), "reverse": (1.5583, -0.0975)}},
}


def test_shipped_profiles():
    assert {"mbot-105", "mbot-26"} <= set(shipped_profiles())


@pytest.mark.parametrize("name", ["mbot-105", "mbot-26"])
def test_plant_lines_are_the_reports(name):
    profile = load_profile(name)
    assert profile.name == name
    assert profile.geometry.counts_per_wheel_rev == 20 * 78
    for side, directions in REPORT_LINES[name].items():
        for direction, (slope, intercept) in directions.items():
            line = getattr(profile.plant_motors.wheel(side), direction)
            assert (line.slope, line.intercept) == (slope, intercept)


def write_variant(tmp_path: Path, edit) -> Path:
    data = tomllib.loads((Path(load_profile("mbot-105").path)).read_text())
    edit(data)
    path = tmp_path / "robot.toml"
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.mark.parametrize("edit, key", [
    (lambda d: d["geometry"].update(wheel_radius_m=0.0), "geometry.wheel_radius_m"),
    (lambda d: d["geometry"].update(wheel_base_m=-0.15), "geometry.wheel_base_m"),
    (lambda d: d["geometry"].pop("gear_ratio"), "geometry.gear_ratio"),
    (lambda d: d["geometry"].update(encoder_resolution="20"), "geometry.encoder_resolution"),
    (lambda d: d.update(control_rate_hz=0), "control_rate_hz"),
    (lambda d: d["plant"].update(left_wheel_radius_m=-1.0), "plant.left_wheel_radius_m"),
    (lambda d: d["plant"]["motor"]["right"]["reverse"].update(intercept=0.1), "plant.motor.right.reverse.intercept"),
    (lambda d: d["plant"]["motor"]["left"]["forward"].update(slope=0.0), "plant.motor.left.forward.slope"),
    (lambda d: d["control"].update(gains_preset="fastest"), "control.gains_preset"),
    (lambda d: d["geometry"].update(right_encoder_polarity=2), "geometry.right_encoder_polarity"),
])
def test_invalid_profile_names_file_and_key(tmp_path, edit, key):
    path = write_variant(tmp_path, edit)
    with pytest.raises(ConfigFileError) as info:
        load_profile(path)
    assert info.value.key == key
    assert str(path) in str(info.value) and f"'{key}'" in str(info.value)


def test_unknown_robot_lists_the_valid_ones():
    with pytest.raises(ValueError, match="mbot-105.*mbot-26"):
        load_profile("mbot-999")


def test_malformed_toml_names_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("name = \n")
    with pytest.raises(ConfigFileError, match="bad.toml.*not valid TOML"):
        load_profile(path)
