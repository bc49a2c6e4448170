"""The simulated robot's truth: the profile's ``[plant]`` table, read key by
key with units in the names and the defaults of docs/simulator.md.

Unknown keys in these tables are refused, like wrong types and values out of
range: ``ConfigFileError: FILE: key 'plant.motor.tau_s': must be > 0, got 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from botlab import _core
from botlab.names import spelled
from botlab.profile import RobotProfile
from botlab.tomlkeys import Table

# in botlab's one spelling (botlab.names): never-starts, not never_starts
TERRAINS: tuple[str, ...] = spelled(_core.SIM_TERRAINS)
IMU_FAULTS: tuple[str, ...] = spelled(_core.SIM_IMU_FAULTS)
WHEELS = ("left", "right")
DIRECTIONS = ("forward", "reverse")


@dataclass(frozen=True)
class MotorLine:
    """duty = slope * rim_speed_m_s + intercept, at steady state."""

    slope: float
    intercept: float

    _C: ClassVar = _core.SimMotorLineC


@dataclass(frozen=True)
class MotorConfig:
    forward: MotorLine
    reverse: MotorLine
    tau_s: float = 0.1
    stall_current_a: float = 2.0
    polarity: int = 1

    _C: ClassVar = _core.SimMotorConfigC


@dataclass(frozen=True)
class EncoderTruth:
    counts_per_rev: float = 1560.0
    polarity: int = 1
    initial_count: int = 0

    _C: ClassVar = _core.SimEncoderConfigC


@dataclass(frozen=True)
class RubConfig:
    force_n: float = 0.0          # 0 = never rubs
    mean_interval_s: float = 5.0
    mean_duration_s: float = 0.3

    _C: ClassVar = _core.SimRubConfigC


@dataclass(frozen=True)
class BatteryConfig:
    full_voltage_v: float = 12.6
    empty_voltage_v: float = 11.4
    nominal_voltage_v: float = 12.2
    internal_resistance_ohm: float = 0.1
    capacity_ah: float = 6.0
    initial_charge: float = 0.75
    idle_current_a: float = 0.8

    _C: ClassVar = _core.SimBatteryConfigC


@dataclass(frozen=True)
class ImuConfig:
    sample_rate_hz: float = 100.0
    noise_density_rad_s_sqrt_hz: float = 1.2e-4
    bias_rad_s: float = 0.002
    bias_drift_rad_s_sqrt_s: float = 5e-5
    resolution_rad_s: float = 1.0653e-3
    range_rad_s: float = 34.9

    _C: ClassVar = _core.SimImuConfigC


@dataclass(frozen=True)
class TerrainConfig:
    rolling_resistance: float   # extra over the mat, x normal load
    traction: float             # mu
    slip_stiffness: float       # C_s

    _C: ClassVar = _core.SimTerrainC


DEFAULT_TERRAINS: dict[str, TerrainConfig] = {
    "mat": TerrainConfig(0.0, 1.0, 30.0),
    "sand": TerrainConfig(0.1, 0.45, 8.0),
    "asphalt": TerrainConfig(0.01, 0.8, 25.0),
}


@dataclass(frozen=True)
class PlantConfig:
    """Everything the simulator needs beyond the firmware's own config."""

    left_wheel_radius_m: float
    right_wheel_radius_m: float
    wheel_base_m: float
    left_motor: MotorConfig
    right_motor: MotorConfig
    left_encoder: EncoderTruth
    right_encoder: EncoderTruth
    mass_kg: float = 1.5
    drive_load_fraction: float = 0.8
    rim_mass_kg: float = 0.2
    physics_rate_hz: float = 1000.0
    jitter_std_s: float = 0.0005
    timer_resolution_s: float = 1e-6
    initial_terrain: str = "mat"
    left_rub: RubConfig = field(default_factory=RubConfig)
    right_rub: RubConfig = field(default_factory=RubConfig)
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    imu_fault: str = "ok"
    terrains: dict[str, TerrainConfig] = field(default_factory=lambda: dict(DEFAULT_TERRAINS))


def _only(table: Table, allowed: set[str]) -> None:
    table.only(allowed)


def _line(table: Table, direction: str) -> MotorLine:
    _only(table, {"slope", "intercept"})
    slope = table.float("slope", positive=True)
    intercept = table.float("intercept")
    if direction == "forward" and not 0.0 <= intercept < 1.0:
        raise table.error("intercept", f"a forward intercept must be in [0, 1), got {intercept}")
    if direction == "reverse" and not -1.0 < intercept <= 0.0:
        raise table.error("intercept", f"a reverse intercept must be in (-1, 0], got {intercept}")
    return MotorLine(slope, intercept)


def _polarity(table: Table, name: str, default: int) -> int:
    return table.int(name, default, choices=(1, -1))


def _motors(plant: Table, profile: RobotProfile) -> tuple[MotorConfig, MotorConfig]:
    motor = plant.table("motor")
    _only(motor, {"left", "right", "tau_s", "stall_current_a", "left_polarity", "right_polarity"})
    tau_s = motor.float("tau_s", 0.1, positive=True)
    stall_a = motor.float("stall_current_a", 2.0, non_negative=True)
    g = profile.geometry
    result = []
    for side in WHEELS:
        wheel = motor.table(side)
        _only(wheel, set(DIRECTIONS))
        default_polarity = getattr(g, f"{side}_motor_polarity", 1)
        result.append(MotorConfig(
            forward=_line(wheel.table("forward"), "forward"),
            reverse=_line(wheel.table("reverse"), "reverse"),
            tau_s=tau_s, stall_current_a=stall_a,
            polarity=_polarity(motor, f"{side}_polarity", default_polarity)))
    return result[0], result[1]


def _encoders(plant: Table, profile: RobotProfile) -> tuple[EncoderTruth, EncoderTruth]:
    enc = plant.table("encoder", required=False)
    _only(enc, {"counts_per_rev", "left_polarity", "right_polarity", "left_initial_count", "right_initial_count"})
    g = profile.geometry
    cpr = enc.float("counts_per_rev", float(g.encoder_resolution * g.gear_ratio), positive=True)
    result = []
    for side in WHEELS:
        initial = enc.int(f"{side}_initial_count", 0)
        if not 0 <= initial <= 0xFFFFFFFF:
            raise enc.error(f"{side}_initial_count", f"must be in [0, 2^32 - 1], got {initial}")
        result.append(EncoderTruth(cpr, _polarity(enc, f"{side}_polarity", getattr(g, f"{side}_encoder_polarity")),
                                   initial))
    return result[0], result[1]


def _rub(plant: Table) -> tuple[RubConfig, RubConfig]:
    rub = plant.table("rub", required=False)
    _only(rub, set(WHEELS))
    result = []
    for side in WHEELS:
        t = rub.table(side, required=False)
        _only(t, {"force_n", "mean_interval_s", "mean_duration_s"})
        d = RubConfig()
        result.append(RubConfig(t.float("force_n", d.force_n, non_negative=True),
                                t.float("mean_interval_s", d.mean_interval_s, positive=True),
                                t.float("mean_duration_s", d.mean_duration_s, positive=True)))
    return result[0], result[1]


def _battery(plant: Table) -> BatteryConfig:
    t = plant.table("battery", required=False)
    d = BatteryConfig()
    _only(t, set(BatteryConfig.__dataclass_fields__))
    full = t.float("full_voltage_v", d.full_voltage_v, positive=True)
    empty = t.float("empty_voltage_v", d.empty_voltage_v, positive=True)
    if empty > full:
        raise t.error("empty_voltage_v", f"must be <= full_voltage_v ({full}), got {empty}")
    return BatteryConfig(
        full_voltage_v=full, empty_voltage_v=empty,
        nominal_voltage_v=t.float("nominal_voltage_v", d.nominal_voltage_v, positive=True),
        internal_resistance_ohm=t.float("internal_resistance_ohm", d.internal_resistance_ohm, non_negative=True),
        capacity_ah=t.float("capacity_ah", d.capacity_ah, non_negative=True),
        initial_charge=t.float("initial_charge", d.initial_charge, minimum=0.0, maximum=1.0),
        idle_current_a=t.float("idle_current_a", d.idle_current_a, non_negative=True))


def _imu(plant: Table, physics_rate_hz: float) -> tuple[ImuConfig, str]:
    t = plant.table("imu", required=False)
    d = ImuConfig()
    _only(t, set(ImuConfig.__dataclass_fields__) | {"fault"})
    rate = t.float("sample_rate_hz", d.sample_rate_hz, positive=True)
    if rate > physics_rate_hz:
        raise t.error("sample_rate_hz", f"must be <= plant.physics_rate_hz ({physics_rate_hz}), got {rate}")
    imu = ImuConfig(
        sample_rate_hz=rate,
        noise_density_rad_s_sqrt_hz=t.float("noise_density_rad_s_sqrt_hz", d.noise_density_rad_s_sqrt_hz,
                                            non_negative=True),
        bias_rad_s=t.float("bias_rad_s", d.bias_rad_s),
        bias_drift_rad_s_sqrt_s=t.float("bias_drift_rad_s_sqrt_s", d.bias_drift_rad_s_sqrt_s, non_negative=True),
        resolution_rad_s=t.float("resolution_rad_s", d.resolution_rad_s, non_negative=True),
        range_rad_s=t.float("range_rad_s", d.range_rad_s, non_negative=True))
    return imu, t.str("fault", "ok", choices=IMU_FAULTS)


def _terrains(plant: Table) -> dict[str, TerrainConfig]:
    t = plant.table("terrain", required=False)
    _only(t, set(TERRAINS))
    result = {}
    for name in TERRAINS:
        sub = t.table(name, required=False)
        d = DEFAULT_TERRAINS[name]
        _only(sub, {"rolling_resistance", "traction", "slip_stiffness"})
        result[name] = TerrainConfig(sub.float("rolling_resistance", d.rolling_resistance, non_negative=True),
                                     sub.float("traction", d.traction, positive=True),
                                     sub.float("slip_stiffness", d.slip_stiffness, positive=True))
    return result


PLANT_KEYS = {
    "left_wheel_radius_m", "right_wheel_radius_m", "wheel_base_m", "mass_kg", "drive_load_fraction",
    "rim_mass_kg", "physics_rate_hz", "jitter_std_s", "timer_resolution_s", "initial_terrain",
    "motor", "encoder", "rub", "battery", "imu", "terrain",
}


def read_plant(profile: RobotProfile) -> PlantConfig:
    """The profile's [plant] table as a PlantConfig; refuses an invalid one
    naming the file and the key."""
    plant: Table = profile.plant
    _only(plant, PLANT_KEYS)
    physics = plant.float("physics_rate_hz", 1000.0, positive=True)
    if physics < profile.control_rate_hz:
        raise plant.error("physics_rate_hz", f"must be >= control_rate_hz ({profile.control_rate_hz}), got {physics}")
    left_motor, right_motor = _motors(plant, profile)
    left_encoder, right_encoder = _encoders(plant, profile)
    left_rub, right_rub = _rub(plant)
    imu, fault = _imu(plant, physics)
    fraction = plant.float("drive_load_fraction", 0.8, positive=True, maximum=1.0)
    return PlantConfig(
        left_wheel_radius_m=plant.float("left_wheel_radius_m", positive=True),
        right_wheel_radius_m=plant.float("right_wheel_radius_m", positive=True),
        wheel_base_m=plant.float("wheel_base_m", positive=True),
        left_motor=left_motor, right_motor=right_motor,
        left_encoder=left_encoder, right_encoder=right_encoder,
        mass_kg=plant.float("mass_kg", 1.5, positive=True),
        drive_load_fraction=fraction,
        rim_mass_kg=plant.float("rim_mass_kg", 0.2, positive=True),
        physics_rate_hz=physics,
        jitter_std_s=plant.float("jitter_std_s", 0.0005, non_negative=True),
        timer_resolution_s=plant.float("timer_resolution_s", 1e-6, non_negative=True),
        initial_terrain=plant.str("initial_terrain", "mat", choices=TERRAINS),
        left_rub=left_rub, right_rub=right_rub,
        battery=_battery(plant), imu=imu, imu_fault=fault,
        terrains=_terrains(plant),
    )


__all__ = [
    "BatteryConfig", "DEFAULT_TERRAINS", "EncoderTruth", "IMU_FAULTS", "ImuConfig", "MotorConfig", "MotorLine",
    "PlantConfig", "RubConfig", "TERRAINS", "TerrainConfig", "read_plant",
]
