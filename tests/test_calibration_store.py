"""The calibration file: round trip, refusals that name file and key, atomic writes."""

import pytest

from botlab.calibration.fit import LineFit
from botlab.calibration.store import (Calibration, OdometryCalibration, Polarity, load_calibration,
                                      write_calibration)
from botlab.core.drive import preset_gains
from botlab.tomlkeys import ConfigFileError


def sample() -> Calibration:
    lines = {side: {"forward": LineFit(1.45 + i * 0.1, 0.09, 0.9999, 19, 0.1, 1),
                    "reverse": LineFit(1.51 + i * 0.1, -0.09, 0.9998, 18, -0.1, 0)}
             for i, side in enumerate(("left", "right"))}
    return Calibration(lines=lines, polarity=Polarity(1, -1, 1, -1),
                       odometry=OdometryCalibration(1.002, 0.998, 1.02, 1.001),
                       gains=preset_gains("frame_advanced"), meta={"robot": "mbot-105", "seed": 3})


def test_round_trip(tmp_path):
    path = write_calibration(tmp_path / "c.toml", sample())
    assert load_calibration(path) == sample()


@pytest.mark.parametrize("text, key", [
    ("[left.forward]\nslope = -1.0\nintercept = 0.1\n", "left.forward.slope"),
    ("[left.forward]\nslope = 1.0\nintercept = -0.1\n", "left.forward.intercept"),
    ("[left.forward]\nslope = 1.0\n", "left.forward.intercept"),
])
def test_invalid_file_names_the_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigFileError) as info:
        load_calibration(path)
    assert info.value.key == key and str(path) in str(info.value)


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(ConfigFileError, match="no such file"):
        load_calibration(tmp_path / "absent.toml")


def test_implausible_factor_is_refused_and_the_old_file_kept(tmp_path):
    path = write_calibration(tmp_path / "c.toml", sample())
    before = path.read_bytes()
    bad = sample().with_odometry(OdometryCalibration(wheel_base_factor=1.2))
    with pytest.raises(ConfigFileError, match="odometry.wheel_base_factor.*plausible range 0.9-1.1"):
        write_calibration(path, bad)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]
