"""Issue 18, defect 19: physical values far outside any MBot-class robot were
accepted (a wheel radius of 1 m, 10 kg per rim, a gyro noise of 1e6, a
calibration slope of 1e30), and count arguments let one command run for
hours (`umbmark --runs 2000`, `tune --plants 100000`).

Every numeric profile and calibration key now has a plausible range: just
outside it is refused naming the file, the key and the range; just inside
the range check passes.  Every count and duration flag has a bound: past it
the command exits 2 before any work, naming the flag, the bound and why;
docs/reliability.md lists them.  The expected ranges of the physically
meaningful keys are written here independently of the declarations.
"""

import argparse
import copy
import math
import re
import tomllib
from pathlib import Path

import pytest
import tomli_w

from botlab.calibration.fit import LineFit
from botlab.calibration.store import CALIBRATION_KEYS, Calibration, calibration_to_toml, load_calibration
from botlab.cli import bounds, main
from botlab.cli.app import build_parser
from botlab.core.drive import preset_gains
from botlab.robot.profile import SOFTWARE_KEYS, load_profile
from botlab.sim.plant import PLANT_KEYS
from botlab.tomlkeys import ConfigFileError

ROOT = Path(__file__).resolve().parents[1]
PROFILE = tomllib.loads(Path(load_profile("mbot-105").path).read_text())


def _calibration_data() -> dict:
    fits = {side: {"forward": LineFit(1.5, 0.1, 0.999, 20, 0.1, 0), "reverse": LineFit(1.5, -0.1, 0.999, 20, -0.1, 0)}
            for side in ("left", "right")}
    return tomllib.loads(calibration_to_toml(Calibration(lines=fits, gains=preset_gains("frame-advanced"))))


CALIBRATION = _calibration_data()


def _numeric(keys):
    return [k for k in keys if k.row.kind == "number" and k.choices is None]


def _limits(key) -> tuple[float, bool, float]:
    """(low, low is inclusive, high) of a key, read back from its docs text
    (`>= 0.005, <= 0.25` or `> 0, <= 1000`): the range the user is told."""
    match = re.fullmatch(r"(>=?) (\S+), <= (\S+)", key.valid)
    assert match, f"{key.path}: {key.valid!r} is not a bounded range"
    return float(match[2]), match[1] == ">=", float(match[3])


def _parts(path: str) -> list[str]:
    """A key's path with the first alternative of each {a,b} group."""
    return [re.sub(r"\{([^,}]+)[^}]*\}", r"\1", part) for part in re.split(r"\.(?![^{]*\})", path)]


def _set(data: dict, parts: list[str], value) -> dict:
    data = copy.deepcopy(data)
    table = data
    for part in parts[:-1]:
        table = table.setdefault(part, {})
    table[parts[-1]] = value
    return data


def _outside(key) -> list:
    low, inclusive, high = _limits(key)
    if key.row.type is int:
        return [int(low) - 1, int(high) + 1]
    step = lambda x: max(abs(x) * 1e-6, 1e-9)  # noqa: E731
    return [low - step(low) if inclusive else low, high + step(high)]


def _inside(key) -> list:
    low, inclusive, high = _limits(key)
    if key.row.type is int:
        return [int(low), int(high)]
    return [low if inclusive else low + max(abs(low) * 1e-6, 1e-9), high]


FILE_KEYS = [("profile", k) for k in _numeric((*SOFTWARE_KEYS, *PLANT_KEYS))] + \
            [("calibration", k) for k in _numeric(CALIBRATION_KEYS)]


def _load(kind: str, data: dict, tmp_path: Path):
    path = tmp_path / f"{kind}.toml"
    path.write_text(tomli_w.dumps(data))
    return path, (load_profile if kind == "profile" else load_calibration)


@pytest.mark.parametrize("kind, key", FILE_KEYS, ids=[f"{kind}:{key.path}" for kind, key in FILE_KEYS])
def test_every_numeric_key_has_a_plausible_range_refused_outside_and_accepted_inside(kind, key, tmp_path):
    base = PROFILE if kind == "profile" else CALIBRATION
    parts = _parts(key.path)
    dotted = ".".join(parts)
    for value in _outside(key):
        path, load = _load(kind, _set(base, parts, value), tmp_path)
        with pytest.raises(ConfigFileError) as info:
            load(path)
        message = str(info.value)
        assert info.value.key == dotted, message
        assert re.match(rf"{re.escape(str(path))}:\d+: key '{re.escape(dotted)}': must be ", message), message
        assert f"(valid: {key.valid})" in message, message
    for value in _inside(key):
        path, load = _load(kind, _set(base, parts, value), tmp_path)
        try:
            load(path)
        except ConfigFileError as error:  # a rule between keys may still refuse it, never this key's range
            assert "(valid:" not in str(error) or f"'{dotted}'" not in str(error), str(error)


# Written from the physics of a small differential-drive robot, not read
# from the declarations: wheels of 5 mm-25 cm radius, a base of 3 cm-1 m,
# 0.1-10 kg, gearboxes of 1-1000, top speeds 0.05-10 m/s (slopes 0.1-20
# duty per m/s), batteries of 1-50 V, MEMS gyros.
EXPECTED = {
    "geometry.wheel_radius_m": ">= 0.005, <= 0.25",
    "plant.left_wheel_radius_m": ">= 0.005, <= 0.25",
    "geometry.wheel_base_m": ">= 0.03, <= 1",
    "geometry.gear_ratio": ">= 1, <= 1000",
    "geometry.encoder_resolution": ">= 1, <= 20000",
    "control_rate_hz": "> 0, <= 1000",
    "plant.mass_kg": ">= 0.1, <= 10",
    "plant.motor.tau_s": ">= 0.001, <= 1",
    "plant.motor.{left,right}.{forward,reverse}.slope": ">= 0.1, <= 20",
    "calibration.{left,right}.{forward,reverse}.slope": ">= 0.1, <= 20",
    "plant.battery.full_voltage_v": ">= 1, <= 50",
    "plant.imu.noise_density_rad_s_sqrt_hz": ">= 0, <= 0.1",
    "plant.imu.range_rad_s": ">= 0, <= 100",
    "plant.terrain.{mat,sand,asphalt}.traction": "> 0, <= 2",
    "{left,right}.{forward,reverse}.r2": ">= 0, <= 1",
    "odometry.wheel_base_factor": ">= 0.9, <= 1.1",
    "gains.{left_wheel,right_wheel,forward,turn}.kp": ">= 0, <= 1000",
}


def test_the_physical_keys_have_the_ranges_of_an_mbot_class_robot():
    declared = {k.path: k.valid for k in (*SOFTWARE_KEYS, *PLANT_KEYS, *CALIBRATION_KEYS)}
    assert {path: declared[path] for path in EXPECTED} == EXPECTED


@pytest.mark.parametrize("edit, key, message", [
    # a wheel radius in millimetres, a mass in grams, a time constant in ms, noise in mrad
    ({"geometry": {"wheel_radius_m": 42.0}}, "geometry.wheel_radius_m", "must be <= 0.25, got 42.0"),
    ({"plant": {"mass_kg": 1500.0}}, "plant.mass_kg", "must be <= 10, got 1500.0"),
    ({"plant": {"motor": {"tau_s": 100.0}}}, "plant.motor.tau_s", "must be <= 1, got 100.0"),
    ({"plant": {"imu": {"noise_density_rad_s_sqrt_hz": 1.2}}}, "plant.imu.noise_density_rad_s_sqrt_hz",
     "must be <= 0.1, got 1.2"),
])
def test_a_value_in_the_wrong_unit_is_refused_naming_the_range(edit, key, message, tmp_path):
    data = copy.deepcopy(PROFILE)
    for top, value in edit.items():
        if isinstance(value, dict):
            for name, inner in value.items():
                (data[top][name].update(inner) if isinstance(inner, dict) else data[top].update({name: inner}))
    path = tmp_path / "robot.toml"
    path.write_text(tomli_w.dumps(data))
    with pytest.raises(ConfigFileError) as info:
        load_profile(path)
    assert info.value.key == key and message in str(info.value) and "(valid: " in str(info.value)


def test_the_shipped_profiles_lie_inside_every_range():
    for name in ("mbot-105", "mbot-26"):
        load_profile(name)  # refuses anything outside


# --- the bounds of the commands' counts and durations --------------------

REQUIRED = {"step": ["--controller", "frame-advanced", "--vx", "0.5"], "calibrate": ["--out", "{tmp}/c.toml"],
            "umbmark": ["--out", "{tmp}/u.toml"], "tune": ["--loop", "wheel", "--out", "{tmp}/t.toml"],
            "serve": ["--lcm", "memq://"]}
FLAG_BOUNDS = [(command, bound) for command, command_bounds in bounds.BOUNDS.items() for bound in command_bounds]


def _past(bound) -> str:
    if isinstance(bound.limit, int):
        return str(bound.limit - 1 if bound.lower else bound.limit + 1)
    epsilon = bound.limit * 1e-6
    return repr(bound.limit - epsilon if bound.lower else bound.limit + epsilon)


def _argv(command: str, bound, value: str, tmp_path) -> list[str]:
    return [command, *(a.replace("{tmp}", str(tmp_path)) for a in REQUIRED.get(command, [])), bound.flag, value]


@pytest.mark.parametrize("command, bound", FLAG_BOUNDS, ids=[f"{c} {b.flag}" for c, b in FLAG_BOUNDS])
def test_a_count_or_duration_past_its_bound_is_refused_before_any_work(command, bound, tmp_path, monkeypatch,
                                                                       capsys):
    def no_work(*args, **kwargs):
        raise RuntimeError("work started")
    monkeypatch.setattr("botlab.robot.profile.load_profile", no_work)  # every command reads its robot first
    assert main(_argv(command, bound, _past(bound), tmp_path)) == 2
    err = capsys.readouterr().err
    assert "work started" not in err
    assert f"error: {bound.flag} " in err and f"must be {bound.text} ({bound.why})" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, message", [
    (["sim", "--duration", "inf"], "--duration inf: must be at most 3600 s"),
    (["calibrate", "--duty-step=-inf", "--out", "c.toml"], "--duty-step -inf: must be at least 0.01"),
])
def test_an_infinite_value_is_past_the_bound(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command, bound", FLAG_BOUNDS, ids=[f"{c} {b.flag}" for c, b in FLAG_BOUNDS])
def test_the_bound_itself_is_accepted_and_shown_in_the_help(command, bound, tmp_path):
    parser = build_parser()
    args = parser.parse_args(_argv(command, bound, str(bound.limit), tmp_path))
    bounds.check(args)  # no refusal
    subparser = parser._subparsers._group_actions[0].choices[command]
    help_text = " ".join(subparser.format_help().split())
    assert bound.text in help_text


def test_the_docs_list_every_bound():
    text = (ROOT / "docs" / "reliability.md").read_text()
    for command, bound in FLAG_BOUNDS:
        rows = [line for line in text.splitlines() if line.startswith(f"| `{command} {bound.flag}` |")]
        assert len(rows) == 1, (command, bound.flag)
        assert f"| {bound.text} |" in rows[0], rows[0]


def _parsed(argv: list[str]) -> argparse.Namespace:
    return build_parser().parse_args(argv)


def test_a_long_run_on_a_robot_says_how_long_first(capsys):
    # open-loop: forward, then reverse, after a second's lead: 2 * 40 + 1 = 81 s of driving
    args = _parsed(["step", "--controller", "open-loop", "--vx", "0.3", "--duration", "40",
                    "--link", "serial:/nonexistent"])
    assert bounds.announce(args) == pytest.approx(81.0)
    assert "botlab step: this will take about 81 s on the robot" in capsys.readouterr().err
    # the same step in the simulator: 81 s at SIM_SPEEDUP, nothing to say
    assert bounds.announce(_parsed(["step", "--controller", "open-loop", "--vx", "0.3", "--duration", "40"])) == \
        pytest.approx(81.0 / bounds.SIM_SPEEDUP)
    assert capsys.readouterr().err == ""
    # shown live, paced at real time (--live without --rate): the robot's time again
    assert bounds.announce(_parsed(["step", "--controller", "open-loop", "--vx", "0.3", "--duration", "40",
                                    "--live", "0"])) == pytest.approx(81.0)
    assert "about 81 s paced for --live" in capsys.readouterr().err


def test_the_longest_umbmark_in_the_simulator_says_how_long_first(capsys):
    # 2 tests x (100 m straight at 0.2 m/s + 2 x 100 squares of 4 x (100 s + a quarter turn at 1 rad/s + 2 s))
    # + the calibration sweep (4 x 0.7 s polarity + 2 x 2 x (21 x 0.5 s + 1 s)), at SIM_SPEEDUP
    robot_s = 2 * (20 / 0.2 + 200 * 4 * (20 / 0.2 + math.pi / 2 + 2.0)) + 4 * 0.7 + 4 * (21 * 0.5 + 1.0)
    seconds = bounds.announce(_parsed(["umbmark", "--runs", "100", "--side", "20", "--out", "u.toml"]))
    assert seconds == pytest.approx(robot_s / bounds.SIM_SPEEDUP)
    assert "botlab umbmark: this will take about" in capsys.readouterr().err


def test_serve_estimates_its_wall_time_from_the_rate(capsys):
    assert bounds.announce(_parsed(["serve", "--lcm", "memq://", "--duration", "3600", "--rate", "10"])) == 360.0
    assert "this will take about 6 min" in capsys.readouterr().err


def test_gains_outside_their_range_are_never_written(tmp_path):
    from dataclasses import replace

    from botlab.calibration.store import write_calibration

    fits = {side: {"forward": LineFit(1.5, 0.1, 0.999, 20, 0.1, 0), "reverse": LineFit(1.5, -0.1, 0.999, 20, -0.1, 0)}
            for side in ("left", "right")}
    gains = preset_gains("frame-advanced")
    wild = replace(gains, left_wheel=replace(gains.left_wheel, kp=2000.0))  # the refinement's e^8 of a start
    path = tmp_path / "c.toml"
    with pytest.raises(ConfigFileError) as info:
        write_calibration(path, Calibration(lines=fits, gains=wild))
    assert info.value.key == "gains.left_wheel.kp" and "plausible range >= 0, <= 1000" in str(info.value)
    assert not path.exists()
    write_calibration(path, Calibration(lines=fits, gains=gains))
    assert load_calibration(path).gains == gains


def test_the_tunes_monte_carlo_plants_lie_inside_the_ranges():
    # the set perturbs what a profile holds (terrain, battery charge, motor time constant) without
    # reading it again: each perturbed value must still be one a profile could hold
    from botlab.sim.plant import BATTERY, MOTOR
    from botlab.tune.plants import build_plant, monte_carlo_plants

    tau_low, _, tau_high = _limits(MOTOR["tau_s"])
    charge_low, _, charge_high = _limits(BATTERY["initial_charge"])
    for spec in monte_carlo_plants(("mbot-105", "mbot-26"), size=200, seed=1):
        plant = build_plant(spec)
        for motor in (plant.left_motor, plant.right_motor):
            assert tau_low <= motor.tau_s <= tau_high, spec
        assert charge_low <= plant.battery.initial_charge <= charge_high, spec
