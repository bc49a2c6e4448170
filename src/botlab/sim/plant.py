"""The simulated robot's truth: the profile's ``[plant]`` table, read key by
key with units in the names and the defaults of docs/simulator.md.

Unknown keys in these tables are refused, like wrong types and values out of
range: ``ConfigFileError: FILE: key 'plant.motor.tau_s': must be > 0, got 0``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from botlab import _core
from botlab.core import params
from botlab.core._convert import from_c
from botlab.core.params import config_dataclass
from botlab.names import spelled
from botlab.robot.profile import RobotProfile
from botlab.tomlkeys import Table

# in botlab's one spelling (botlab.names): never-starts, not never_starts
TERRAINS: tuple[str, ...] = spelled(_core.SIM_TERRAINS)
IMU_FAULTS: tuple[str, ...] = spelled(_core.SIM_IMU_FAULTS)
WHEELS = ("left", "right")
DIRECTIONS = ("forward", "reverse")


# The parts of the truth: the C field tables of sim/include/botlab/*.h
MotorLine = config_dataclass(_core.SimMotorLineC, __name__)
MotorConfig = config_dataclass(_core.SimMotorConfigC, __name__)
EncoderTruth = config_dataclass(_core.SimEncoderConfigC, __name__)
RubConfig = config_dataclass(_core.SimRubConfigC, __name__)
BatteryConfig = config_dataclass(_core.SimBatteryConfigC, __name__)
ImuConfig = config_dataclass(_core.SimImuConfigC, __name__)
TerrainConfig = config_dataclass(_core.SimTerrainC, __name__)

# the C defaults of each terrain (botlab_sim_default_config)
DEFAULT_TERRAINS: dict[str, TerrainConfig] = {
    name: from_c(TerrainConfig, getattr(_core.SimConfigC(), name)) for name in TERRAINS}


@dataclass(frozen=True)
class PlantConfig:
    """The profile's [plant] table as read: the simulator's truth beyond the
    firmware's config.  Each value's default, range, unit and meaning are
    those of the sim config's row of the same name (sim.h); read_plant
    fills every field."""

    left_wheel_radius_m: float
    right_wheel_radius_m: float
    wheel_base_m: float
    left_motor: MotorConfig
    right_motor: MotorConfig
    left_encoder: EncoderTruth
    right_encoder: EncoderTruth
    mass_kg: float
    drive_load_fraction: float
    rim_mass_kg: float
    physics_rate_hz: float
    jitter_std_s: float
    timer_resolution_s: float
    initial_terrain: str
    left_rub: RubConfig
    right_rub: RubConfig
    battery: BatteryConfig
    imu: ImuConfig
    imu_fault: str
    terrains: dict[str, TerrainConfig]


_REQUIRED = object()


def _read(table: Table, key: str, c_class: type, default=None, name: str | None = None):
    """One key, read as its C row says: type, default (the row's unless
    given; _REQUIRED: no default), and the row's range."""
    row = params.field(c_class, name or key)
    default = row.default if default is None else (None if default is _REQUIRED else default)
    value = table.int(key, default) if row.type is int else table.float(key, default)
    reason = row.refusal(value)
    if reason is not None:
        raise table.error(key, f"{reason}, got {value}")
    return value


def _read_all(table: Table, c_class: type, **defaults) -> dict:
    """Every row of a C struct without nested structs, as keys of `table`."""
    table.only({row.name for row in params.fields(c_class)})
    return {row.name: _read(table, row.name, c_class, defaults.get(row.name)) for row in params.fields(c_class)}


def _line(table: Table, direction: str) -> MotorLine:
    table.only({"slope", "intercept"})
    slope = _read(table, "slope", _core.SimMotorLineC, _REQUIRED)
    intercept = _read(table, "intercept", _core.SimMotorLineC, _REQUIRED)
    if direction == "forward" and not 0.0 <= intercept < 1.0:
        raise table.error("intercept", f"a forward intercept must be in [0, 1), got {intercept}")
    if direction == "reverse" and not -1.0 < intercept <= 0.0:
        raise table.error("intercept", f"a reverse intercept must be in (-1, 0], got {intercept}")
    return MotorLine(slope, intercept)


def _polarity(table: Table, name: str, default: int) -> int:
    return table.int(name, default, choices=(1, -1))


def _motors(plant: Table, profile: RobotProfile) -> tuple[MotorConfig, MotorConfig]:
    motor = plant.table("motor")
    motor.only({"left", "right", "tau_s", "stall_current_a", "left_polarity", "right_polarity"})
    tau_s = _read(motor, "tau_s", _core.SimMotorConfigC)
    stall_a = _read(motor, "stall_current_a", _core.SimMotorConfigC)
    result = []
    for side in WHEELS:
        wheel = motor.table(side)
        wheel.only(set(DIRECTIONS))
        default_polarity = getattr(profile.geometry, f"{side}_motor_polarity", 1)
        result.append(MotorConfig(
            forward=_line(wheel.table("forward"), "forward"),
            reverse=_line(wheel.table("reverse"), "reverse"),
            tau_s=tau_s, stall_current_a=stall_a,
            polarity=_polarity(motor, f"{side}_polarity", default_polarity)))
    return result[0], result[1]


def _encoders(plant: Table, profile: RobotProfile) -> tuple[EncoderTruth, EncoderTruth]:
    enc = plant.table("encoder", required=False)
    enc.only({"counts_per_rev", "left_polarity", "right_polarity", "left_initial_count", "right_initial_count"})
    g = profile.geometry
    # by default the truth is what the firmware believes: resolution x gear ratio
    cpr = _read(enc, "counts_per_rev", _core.SimEncoderConfigC, float(g.encoder_resolution * g.gear_ratio))
    result = []
    for side in WHEELS:
        initial = _read(enc, f"{side}_initial_count", _core.SimEncoderConfigC, name="initial_count")
        if not 0 <= initial <= 0xFFFFFFFF:
            raise enc.error(f"{side}_initial_count", f"must be in [0, 2^32 - 1], got {initial}")
        result.append(EncoderTruth(cpr, _polarity(enc, f"{side}_polarity", getattr(g, f"{side}_encoder_polarity")),
                                   initial))
    return result[0], result[1]


def _rub(plant: Table) -> tuple[RubConfig, RubConfig]:
    rub = plant.table("rub", required=False)
    rub.only(set(WHEELS))
    return tuple(RubConfig(**_read_all(rub.table(side, required=False), _core.SimRubConfigC)) for side in WHEELS)


def _battery(plant: Table) -> BatteryConfig:
    t = plant.table("battery", required=False)
    battery = BatteryConfig(**_read_all(t, _core.SimBatteryConfigC))
    if battery.empty_voltage_v > battery.full_voltage_v:
        raise t.error("empty_voltage_v", f"must be <= full_voltage_v ({battery.full_voltage_v}), "
                                         f"got {battery.empty_voltage_v}")
    return battery


def _imu(plant: Table, physics_rate_hz: float) -> tuple[ImuConfig, str]:
    t = plant.table("imu", required=False)
    t.allow("fault")  # not a C field: the fault the run starts with (an event)
    imu = ImuConfig(**_read_all(t, _core.SimImuConfigC))
    if imu.sample_rate_hz > physics_rate_hz:
        raise t.error("sample_rate_hz", f"must be <= plant.physics_rate_hz ({physics_rate_hz}), "
                                        f"got {imu.sample_rate_hz}")
    return imu, t.str("fault", "ok", choices=IMU_FAULTS)


def _terrains(plant: Table) -> dict[str, TerrainConfig]:
    t = plant.table("terrain", required=False)
    t.only(set(TERRAINS))
    result = {}
    for name in TERRAINS:
        defaults = dataclasses.asdict(DEFAULT_TERRAINS[name])
        result[name] = TerrainConfig(**_read_all(t.table(name, required=False), _core.SimTerrainC, **defaults))
    return result


# the keys of [plant] itself that are sim config rows of the same name
_SIM_ROWS = ("mass_kg", "drive_load_fraction", "rim_mass_kg", "jitter_std_s", "timer_resolution_s")
PLANT_KEYS = {"left_wheel_radius_m", "right_wheel_radius_m", "wheel_base_m", "physics_rate_hz", "initial_terrain",
              "motor", "encoder", "rub", "battery", "imu", "terrain", *_SIM_ROWS}


def read_plant(profile: RobotProfile) -> PlantConfig:
    """The profile's [plant] table as a PlantConfig; refuses an invalid one
    naming the file and the key."""
    plant: Table = profile.plant
    plant.only(PLANT_KEYS)
    sim = _core.SimConfigC
    physics = _read(plant, "physics_rate_hz", sim)
    if physics < profile.control_rate_hz:
        raise plant.error("physics_rate_hz", f"must be >= control_rate_hz ({profile.control_rate_hz}), got {physics}")
    left_motor, right_motor = _motors(plant, profile)
    left_encoder, right_encoder = _encoders(plant, profile)
    left_rub, right_rub = _rub(plant)
    imu, fault = _imu(plant, physics)
    return PlantConfig(
        left_wheel_radius_m=_read(plant, "left_wheel_radius_m", sim, _REQUIRED),
        right_wheel_radius_m=_read(plant, "right_wheel_radius_m", sim, _REQUIRED),
        wheel_base_m=_read(plant, "wheel_base_m", sim, _REQUIRED),
        left_motor=left_motor, right_motor=right_motor,
        left_encoder=left_encoder, right_encoder=right_encoder,
        physics_rate_hz=physics,
        initial_terrain=plant.str("initial_terrain", "mat", choices=TERRAINS),
        left_rub=left_rub, right_rub=right_rub,
        battery=_battery(plant), imu=imu, imu_fault=fault,
        terrains=_terrains(plant),
        **{key: _read(plant, key, sim) for key in _SIM_ROWS},
    )


__all__ = [
    "BatteryConfig", "DEFAULT_TERRAINS", "EncoderTruth", "IMU_FAULTS", "ImuConfig", "MotorConfig", "MotorLine",
    "PlantConfig", "RubConfig", "TERRAINS", "TerrainConfig", "read_plant",
]
