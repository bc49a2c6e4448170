"""The simulated robot's truth: every key of the profile's ``[plant]`` table,
declared and read here (units in the names, the defaults of
docs/simulator.md), and the ``PlantConfig`` made from those keys.  Unknown
keys are refused like wrong types and values out of range:
``ConfigFileError: FILE: key 'plant.motor.tau_s': must be > 0, got 0``."""

from __future__ import annotations

import dataclasses

from botlab import _core
from botlab.calibration.lines import DIRECTIONS, LINE_INTERCEPT, LINE_SLOPE, WHEELS
from botlab.core import params
from botlab.core._convert import from_c
from botlab.core.params import config_dataclass
from botlab.core.keys import REQUIRED, ROW, Derived, Key, as_enum, declared, key_dataclass, row
from botlab.robot.description import (ENCODER_RESOLUTION, GEAR_RATIO, WHEEL_BASE_M, WHEEL_RADIUS_M, RobotProfile,
                                      _within)
from botlab.tomlkeys import Table
from botlab.core.enums import IMU_FAULTS, TERRAINS  # in botlab's spelling (re-exported)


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


# The [plant] keys, each declared once (botlab.core.keys): the sim config row
# it sets gives type, unit, range and default; a key adds the profile's own
# rule only: the plausible range of an MBot-class robot where the row's is
# wider (docs/profile.md, "Plausible ranges").  The docs' table
# (docs/simulator.md) is made from PLANT_KEYS.
_SIM, _MOTOR, _LINE, _ENC = _core.SimConfigC, _core.SimMotorConfigC, _core.SimMotorLineC, _core.SimEncoderConfigC
_POLARITY = (1, -1)
# What the simulated robot really is, beside the nominal geometry the firmware believes
PLANT_GEOMETRY = {key.leaf: key for key in (
    Key("plant.left_wheel_radius_m", row(_SIM, "left_wheel_radius_m"), REQUIRED, **_within(WHEEL_RADIUS_M)),
    Key("plant.right_wheel_radius_m", row(_SIM, "right_wheel_radius_m"), REQUIRED, **_within(WHEEL_RADIUS_M)),
    Key("plant.wheel_base_m", row(_SIM, "wheel_base_m"), REQUIRED, **_within(WHEEL_BASE_M)),
)}
TOP = {key.leaf: key for key in (
    Key("plant.mass_kg", row(_SIM, "mass_kg"), **_within((0.1, 10.0))),
    Key("plant.drive_load_fraction", row(_SIM, "drive_load_fraction"), minimum=0.1),
    Key("plant.rim_mass_kg", row(_SIM, "rim_mass_kg"), **_within((0.001, 10.0))),
    Key("plant.physics_rate_hz", row(_SIM, "physics_rate_hz"), maximum=50_000.0,
        doc="physics steps per second; >= control_rate_hz"),
    Key("plant.jitter_std_s", row(_SIM, "jitter_std_s"), maximum=0.01,
        doc="std of a tick's offset from its nominal instant"),
    Key("plant.timer_resolution_s", row(_SIM, "timer_resolution_s"), maximum=0.001),
    Key("plant.initial_terrain", as_enum(row(_SIM, "initial_terrain"), _core.SimTerrain),
        doc="the base terrain at the start"),
)}
LINE = {key.leaf: key for key in (
    Key("plant.motor.{left,right}.{forward,reverse}.slope", row(_LINE, "slope"), REQUIRED, **_within(LINE_SLOPE),
        doc="the true steady-state line at nominal voltage on the mat: duty per m/s of rim speed"),
    Key("plant.motor.{left,right}.{forward,reverse}.intercept", row(_LINE, "intercept"), REQUIRED,
        **_within(LINE_INTERCEPT), doc="its intercept (the deadband): forward in [0, 1), reverse in (-1, 0]"),
)}
MOTOR = {key.leaf: key for key in (
    Key("plant.motor.tau_s", row(_MOTOR, "tau_s"), **_within((0.001, 1.0))),
    Key("plant.motor.stall_current_a", row(_MOTOR, "stall_current_a"), maximum=50.0),
    Key("plant.motor.{left,right}_polarity", row(_MOTOR, "polarity"), Derived("`geometry.*_motor_polarity`"),
        choices=_POLARITY),
)}
ENCODER = {key.leaf: key for key in (
    Key("plant.encoder.counts_per_rev", row(_ENC, "counts_per_rev"),
        **_within((ENCODER_RESOLUTION[0] * GEAR_RATIO[0], ENCODER_RESOLUTION[1] * GEAR_RATIO[1])),
        default=Derived("`geometry.encoder_resolution` × `geometry.gear_ratio`")),
    Key("plant.encoder.{left,right}_polarity", row(_ENC, "polarity"), Derived("`geometry.*_encoder_polarity`"),
        choices=_POLARITY),
    Key("plant.encoder.{left,right}_initial_count", row(_ENC, "initial_count"), minimum=0, maximum=0xFFFFFFFF),
)}
IMU_FAULT = Key("plant.imu.fault", declared("fault", _core.SimImuFault,
                                            "the fault from t = 0 (docs/simulator.md, Faults)"), "ok")
_TERRAIN_DEFAULT = Derived("per terrain (Terrain above)")


def _struct_keys(prefix: str, c_class: type, plausible: dict[str, tuple[float | None, float | None]],
                 default=None) -> dict[str, Key]:
    """A key per row of a C struct without nested structs; `plausible`
    names every row's (minimum, maximum) for an MBot-class robot (None: the
    row's own), so that no row of a struct read whole is left unbounded."""
    names = {r.name for r in params.fields(c_class)}
    if set(plausible) != names:
        raise AssertionError(f"{prefix}: plausible ranges for {sorted(plausible)}, rows {sorted(names)}")
    keys = (Key(f"{prefix}.{r.name}", r, ROW if default is None else default,
                minimum=plausible[r.name][0], maximum=plausible[r.name][1])
            for r in params.fields(c_class))
    return {key.leaf: key for key in keys}


RUB = _struct_keys("plant.rub.{left,right}", _core.SimRubConfigC, {
    "force_n": (None, 50.0), "mean_interval_s": (None, 3600.0), "mean_duration_s": (None, 60.0)})
BATTERY = _struct_keys("plant.battery", _core.SimBatteryConfigC, {  # packs of 1-50 V (1S to 11S Li-ion)
    "full_voltage_v": (1.0, 50.0), "empty_voltage_v": (1.0, 50.0), "nominal_voltage_v": (1.0, 50.0),
    "internal_resistance_ohm": (None, 10.0), "capacity_ah": (None, 100.0), "initial_charge": (None, None),
    "idle_current_a": (None, 20.0)})
IMU = _struct_keys("plant.imu", _core.SimImuConfigC, {  # a MEMS gyro, from a BMI160 to a poor one
    "sample_rate_hz": (None, 10_000.0), "noise_density_rad_s_sqrt_hz": (None, 0.1), "bias_rad_s": (-1.0, 1.0),
    "bias_drift_rad_s_sqrt_s": (None, 0.01), "resolution_rad_s": (None, 0.1), "range_rad_s": (None, 100.0)})
TERRAIN = _struct_keys("plant.terrain.{mat,sand,asphalt}", _core.SimTerrainC, {  # a floor's coefficients
    "rolling_resistance": (None, 1.0), "traction": (None, 2.0), "slip_stiffness": (None, 1000.0)},
    _TERRAIN_DEFAULT)
# The profile's [plant] table as read: the simulator's truth beyond the
# firmware's config, a field per scalar key and one per C struct read whole.
PlantConfig = key_dataclass(
    "PlantConfig", {**PLANT_GEOMETRY, **TOP, "imu_fault": IMU_FAULT}, __name__,
    "The profile's [plant] table as read (botlab.sim.plant.read_plant fills every field).",
    structs=(("left_motor", MotorConfig), ("right_motor", MotorConfig), ("left_encoder", EncoderTruth),
             ("right_encoder", EncoderTruth), ("left_rub", RubConfig), ("right_rub", RubConfig),
             ("battery", BatteryConfig), ("imu", ImuConfig), ("terrains", dict[str, TerrainConfig])))
# docs/simulator.md's table
PLANT_KEYS = (*PLANT_GEOMETRY.values(), *TOP.values(), *LINE.values(), *MOTOR.values(), *ENCODER.values(),
              *BATTERY.values(), *IMU.values(), IMU_FAULT, *RUB.values(), *TERRAIN.values())


def _read_all(table: Table, keys: dict[str, Key], **defaults) -> dict:
    """Every key of `keys` from `table`, which may hold no others."""
    table.only(set(keys))
    return {name: key.read(table, default=defaults.get(name, ROW)) for name, key in keys.items()}


def _line(table: Table, direction: str) -> MotorLine:
    line = MotorLine(**_read_all(table, LINE))
    if direction == "forward" and not 0.0 <= line.intercept < 1.0:
        raise table.error("intercept", f"a forward intercept must be in [0, 1), got {line.intercept}")
    if direction == "reverse" and not -1.0 < line.intercept <= 0.0:
        raise table.error("intercept", f"a reverse intercept must be in (-1, 0], got {line.intercept}")
    return line


def _motors(plant: Table, profile: RobotProfile) -> tuple[MotorConfig, MotorConfig]:
    motor = plant.table("motor")
    motor.only({"left", "right", "tau_s", "stall_current_a", "left_polarity", "right_polarity"})
    tau_s = MOTOR["tau_s"].read(motor)
    stall_a = MOTOR["stall_current_a"].read(motor)
    result = []
    for side in WHEELS:
        wheel = motor.table(side)
        wheel.only(set(DIRECTIONS))
        polarity = MOTOR["{left,right}_polarity"].read(motor, f"{side}_polarity",
                                                      getattr(profile.geometry, f"{side}_motor_polarity"))
        result.append(MotorConfig(
            forward=_line(wheel.table("forward"), "forward"),
            reverse=_line(wheel.table("reverse"), "reverse"),
            tau_s=tau_s, stall_current_a=stall_a, polarity=polarity))
    return result[0], result[1]


def _encoders(plant: Table, profile: RobotProfile) -> tuple[EncoderTruth, EncoderTruth]:
    enc = plant.table("encoder", required=False)
    enc.only({"counts_per_rev", "left_polarity", "right_polarity", "left_initial_count", "right_initial_count"})
    g = profile.geometry
    # by default the truth is what the firmware believes: resolution x gear ratio
    cpr = ENCODER["counts_per_rev"].read(enc, default=float(g.encoder_resolution * g.gear_ratio))
    result = []
    for side in WHEELS:
        polarity = ENCODER["{left,right}_polarity"].read(enc, f"{side}_polarity",
                                                        getattr(g, f"{side}_encoder_polarity"))
        initial = ENCODER["{left,right}_initial_count"].read(enc, f"{side}_initial_count")
        result.append(EncoderTruth(cpr, polarity, initial))
    return result[0], result[1]


def _rub(plant: Table) -> tuple[RubConfig, RubConfig]:
    rub = plant.table("rub", required=False)
    rub.only(set(WHEELS))
    return tuple(RubConfig(**_read_all(rub.table(side, required=False), RUB)) for side in WHEELS)


def _battery(plant: Table) -> BatteryConfig:
    t = plant.table("battery", required=False)
    battery = BatteryConfig(**_read_all(t, BATTERY))
    if battery.empty_voltage_v > battery.full_voltage_v:
        raise t.error("empty_voltage_v", f"must be <= full_voltage_v ({battery.full_voltage_v}), "
                                         f"got {battery.empty_voltage_v}")
    return battery


def _imu(plant: Table, physics_rate_hz: float) -> tuple[ImuConfig, str]:
    t = plant.table("imu", required=False)
    t.allow("fault")  # not a C field: the fault the run starts with (an event)
    imu = ImuConfig(**_read_all(t, IMU))
    if imu.sample_rate_hz > physics_rate_hz:
        raise t.error("sample_rate_hz", f"must be <= plant.physics_rate_hz ({physics_rate_hz}), "
                                        f"got {imu.sample_rate_hz}")
    return imu, IMU_FAULT.read(t)


def _terrains(plant: Table) -> dict[str, TerrainConfig]:
    t = plant.table("terrain", required=False)
    t.only(set(TERRAINS))
    result = {}
    for name in TERRAINS:
        defaults = dataclasses.asdict(DEFAULT_TERRAINS[name])
        result[name] = TerrainConfig(**_read_all(t.table(name, required=False), TERRAIN, **defaults))
    return result


_TABLES = {"motor", "encoder", "rub", "battery", "imu", "terrain"}


# read_plant's results by profile (the profile kept, so its id is not reused):
# thousands of simulated runs of one profile read its table once.
_READ: dict[int, tuple[RobotProfile, PlantConfig]] = {}


def read_plant(profile: RobotProfile) -> PlantConfig:
    """The profile's [plant] table as a PlantConfig; refuses an invalid one
    naming the file and the key.  Read once per profile object: the result
    is shared, so change it with dataclasses.replace, never in place."""
    cached = _READ.get(id(profile))
    if cached is not None and cached[0] is profile:
        return cached[1]
    result = _read_plant(profile)
    if len(_READ) >= 64:
        _READ.clear()
    _READ[id(profile)] = (profile, result)
    return result


def with_truth(profile: RobotProfile) -> RobotProfile:
    """The profile with its [plant] read (``profile.truth``), refused naming
    the file and the key when invalid."""
    loaded = dataclasses.replace(profile, truth=read_plant(profile))
    _READ[id(loaded)] = (loaded, loaded.truth)
    return loaded


def _read_plant(profile: RobotProfile) -> PlantConfig:
    plant: Table = profile.plant
    plant.only({*PLANT_GEOMETRY, *TOP, *_TABLES})
    physics = TOP["physics_rate_hz"].read(plant)
    if physics < profile.control_rate_hz:
        raise plant.error("physics_rate_hz", f"must be >= control_rate_hz ({profile.control_rate_hz}), got {physics}")
    left_motor, right_motor = _motors(plant, profile)
    left_encoder, right_encoder = _encoders(plant, profile)
    left_rub, right_rub = _rub(plant)
    imu, fault = _imu(plant, physics)
    top = {name: key.read(plant) for name, key in TOP.items() if name != "physics_rate_hz"}
    return PlantConfig(
        **{name: key.read(plant) for name, key in PLANT_GEOMETRY.items()},
        left_motor=left_motor, right_motor=right_motor,
        left_encoder=left_encoder, right_encoder=right_encoder,
        physics_rate_hz=physics,
        left_rub=left_rub, right_rub=right_rub,
        battery=_battery(plant), imu=imu, imu_fault=fault,
        terrains=_terrains(plant),
        **top,
    )


__all__ = [
    "BatteryConfig", "DEFAULT_TERRAINS", "EncoderTruth", "IMU_FAULTS", "ImuConfig", "MotorConfig", "MotorLine",
    "PLANT_GEOMETRY", "PLANT_KEYS", "PlantConfig", "RubConfig", "TERRAINS", "TerrainConfig", "read_plant", "with_truth",
]
