"""The calibration file (TOML), written by ``botlab calibrate`` and extended by
``botlab umbmark`` and ``botlab tune``; read by every controller via
``--calibration FILE``.  Format (all keys documented in docs/calibration.md):

    [meta]            robot, terrain, seed, date, botlab_version, source
    [polarity]        left_encoder, right_encoder, left_motor, right_motor (+1/-1)
    [left.forward]    slope, intercept, r2, n_points, deadband_duty
    [left.reverse] [right.forward] [right.reverse]   likewise
    [odometry]        left_radius_factor, right_radius_factor, wheel_base_factor,
                      distance_scale                      (optional; 1 = none)
    [gains.<loop>]    kp, ki, kd, d_cutoff_hz, integral_limit, integral_band, tracking_time_s
                      (optional; tracking_time_s defaults to 0, CLAMP anti-windup)

A failed or interrupted write never replaces the previous file (atomic rename).
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import tomli_w

from botlab.atomic import atomic_write_text
from botlab.calibration.fit import LineFit
from botlab.core.drive import DriveGains, LoopGains
from botlab.core.wheel_calibration import WheelCalibrationConfig
from botlab import _core
from botlab.core.keys import Derived, Key, declared, row
from botlab.calibration.lines import DIRECTIONS, LINE, LINE_INTERCEPT, WHEELS, MotorLines, read_line
from botlab.tomlkeys import ConfigFileError, Table, WrongFileKind, load_toml

GAIN_LOOPS = ("left_wheel", "right_wheel", "forward", "turn")
# a [gains.<loop>] table's keys: the rows of drive.h's loop-gains table
GAIN_KEYS = ("kp", "ki", "kd", "d_cutoff_hz", "integral_limit", "integral_band", "tracking_time_s")
# [meta]: where the file came from.  The tools write these; any other key is
# refused like a typo anywhere else in the file.
META_KEYS = (
    "robot", "terrain", "seed", "date", "botlab_version", "source", "duty_step", "step_s", "repeats", "polarity_source",
    "umbmark_date", "umbmark_botlab_version", "umbmark_seed", "umbmark_side_m", "umbmark_runs", "umbmark_terrain",
    "umbmark_source", "umbmark_e_d", "umbmark_e_b", "umbmark_emax_syst_before_m", "umbmark_emax_syst_after_m",
    "tune_date", "tune_botlab_version", "tune_seed", "tune_loop", "tune_terrain", "tune_robust", "tune_plants",
    "tune_source", "tune_itae_before", "tune_itae_after",
)
# UMBmark-style corrections outside this band are a measurement fault, not a robot.
PLAUSIBLE_FACTOR = (0.9, 1.1)

# The file's numeric keys, each declared once (botlab.core.keys) with its
# plausible range for an MBot-class robot; docs/calibration.md's table is
# made from CALIBRATION_KEYS.  The lines obey the profile's own line keys.
_LINES = "{left,right}.{forward,reverse}"
FIT = {key.leaf: key for key in (
    replace(LINE["slope"], path=f"{_LINES}.slope", doc="the fitted line duty = slope · speed + intercept"),
    replace(LINE["intercept"], path=f"{_LINES}.intercept"),
    Key(f"{_LINES}.r2", declared("r2", float, "coefficient of determination of the least-squares fit", lo=0.0,
                                 hi=1.0, bounds="closed"), 1.0),
    Key(f"{_LINES}.n_points", declared("n_points", int, "sweep points that moved the wheel and were kept",
                                       lo=0.0, hi=100_000.0, bounds="closed"), 0),
    Key(f"{_LINES}.deadband_duty", declared("deadband_duty", float, "smallest duty at which the wheel moved",
                                            "duty", lo=LINE_INTERCEPT[0], hi=LINE_INTERCEPT[1], bounds="closed"),
        Derived("the intercept")),
    Key(f"{_LINES}.n_rejected", declared("n_rejected", int, "outliers dropped (a rubbing wheel)", lo=0.0,
                                         hi=100_000.0, bounds="closed"), 0),
)}
_FACTOR_DOCS = {"left_radius_factor": "UMBmark's c_L (1 = none)", "right_radius_factor": "UMBmark's c_R",
                "wheel_base_factor": "UMBmark's E_b",
                "distance_scale": "straight-run scale, applied to both radius factors"}
FACTORS = {key.leaf: key for key in (
    Key(f"odometry.{name}", declared(name, float, doc, lo=PLAUSIBLE_FACTOR[0], hi=PLAUSIBLE_FACTOR[1],
                                     bounds="closed"), 1.0) for name, doc in _FACTOR_DOCS.items())}
# [gains.<loop>]: drive.h's loop-gains rows (>= 0 there), bounded to what a
# small robot's loops can use: duty or m/s per m/s of error and rad/s per
# rad/s, with room for a tune's refinement (its search spans e^+-8 of the
# start, the report's presets are kp 0.26-1.8, ki 0-0.4)
_GAIN_MAXIMA = {"kp": 1000.0, "ki": 10_000.0, "kd": 100.0, "d_cutoff_hz": 500.0, "integral_limit": 100.0,
                "integral_band": 100.0, "tracking_time_s": 100.0}
GAINS = {key.leaf: key for key in (
    Key(f"gains.{{left_wheel,right_wheel,forward,turn}}.{name}", row(_core.DriveLoopGainsC, name), minimum=0.0,
        maximum=maximum) for name, maximum in _GAIN_MAXIMA.items())}
CALIBRATION_KEYS = (*FIT.values(), *FACTORS.values(), *GAINS.values())


@dataclass(frozen=True)
class OdometryCalibration:
    """The [odometry] table of a calibration file: the factors the firmware's
    odometry is configured with (1 = nominal), UMBmark's radius and base
    corrections composed with the straight-run distance scale."""

    left_radius_factor: float = 1.0
    right_radius_factor: float = 1.0
    wheel_base_factor: float = 1.0
    distance_scale: float = 1.0  # straight-run scale, applied to both radius factors


@dataclass(frozen=True)
class Polarity:
    left_encoder: int = 1
    right_encoder: int = 1
    left_motor: int = 1
    right_motor: int = 1


@dataclass(frozen=True)
class Calibration:
    lines: dict[str, dict[str, LineFit]]  # wheel -> direction -> fit
    polarity: Polarity = field(default_factory=Polarity)
    odometry: OdometryCalibration = field(default_factory=OdometryCalibration)
    gains: DriveGains | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def motor_lines(self) -> MotorLines:
        from botlab.core.wheel_calibration import CalibrationLine

        def wheel(side: str) -> WheelCalibrationConfig:
            return WheelCalibrationConfig(*(CalibrationLine(self.lines[side][d].slope, self.lines[side][d].intercept)
                                            for d in DIRECTIONS))
        return MotorLines(left=wheel("left"), right=wheel("right"))

    def with_odometry(self, factors: OdometryCalibration, **meta: Any) -> "Calibration":
        return replace(self, odometry=factors, meta={**self.meta, **meta})

    def with_gains(self, gains: DriveGains, **meta: Any) -> "Calibration":
        return replace(self, gains=gains, meta={**self.meta, **meta})


def calibration_to_toml(cal: Calibration) -> str:
    data: dict[str, Any] = {"meta": dict(cal.meta), "polarity": asdict(cal.polarity)}
    for side in WHEELS:
        data[side] = {d: asdict(cal.lines[side][d]) for d in DIRECTIONS}
    data["odometry"] = asdict(cal.odometry)
    if cal.gains is not None:
        data["gains"] = {loop: asdict(getattr(cal.gains, loop)) for loop in GAIN_LOOPS}
    return tomli_w.dumps(data)


def write_calibration(path: str | os.PathLike[str], cal: Calibration) -> Path:
    """Writes atomically: the old file survives any failure."""
    check_factors(cal.odometry, path)
    check_gains(cal.gains, path)
    unknown = sorted(set(cal.meta) - set(META_KEYS))
    if unknown:  # the file would be refused when read back
        raise ValueError(f"{path}: meta keys {unknown} are not calibration meta keys ({', '.join(META_KEYS)})")
    return atomic_write_text(Path(path), calibration_to_toml(cal))


def check_factors(factors: OdometryCalibration, path: str | os.PathLike[str] = "<calibration>") -> None:
    low, high = PLAUSIBLE_FACTOR
    for name, value in asdict(factors).items():
        if not low <= value <= high:
            raise ConfigFileError(path, f"odometry.{name}",
                                  f"{value:.6g} is outside the plausible range {low}-{high}; refusing to write it")


def check_gains(gains: DriveGains | None, path: str | os.PathLike[str] = "<calibration>") -> None:
    """Gains the file could not be read back with are never written."""
    if gains is None:
        return
    for loop in GAIN_LOOPS:
        for name, key in GAINS.items():
            value = getattr(getattr(gains, loop), name)
            if not (math.isfinite(value) and key.minimum <= value <= key.maximum):
                raise ConfigFileError(path, f"gains.{loop}.{name}", f"{value:.6g} is outside the plausible range "
                                                                   f"{key.valid}; refusing to write it")


def _line_fit(table: Table, direction: str) -> LineFit:
    line = read_line(table, direction)
    return LineFit(line.slope, line.intercept, FIT["r2"].read(table), FIT["n_points"].read(table),
                   FIT["deadband_duty"].read(table, default=line.intercept), FIT["n_rejected"].read(table))


def load_calibration(path: str | os.PathLike[str]) -> Calibration:
    """Reads and validates a calibration file; errors name the file, line and
    key, and an unknown table or key (a typo) is refused."""
    root = Table(path, load_toml(path))
    if "geometry" in root.data and "left" not in root.data:
        raise WrongFileKind(path, "profile", "is a robot profile, not a calibration file")
    lines = {side: {d: _line_fit(root.table(side).table(d), d) for d in DIRECTIONS} for side in WHEELS}
    pol = root.table("polarity", required=False)
    polarity = Polarity(*(pol.int(k, 1, choices=(1, -1)) for k in ("left_encoder", "right_encoder",
                                                                    "left_motor", "right_motor")))
    odo = root.table("odometry", required=False)
    factors = OdometryCalibration(**{name: key.read(odo) for name, key in FACTORS.items()})
    gains = None
    if root.has("gains"):
        g = root.table("gains")
        gains = DriveGains(*(LoopGains(**{k: GAINS[k].read(g.table(loop)) for k in GAIN_KEYS})
                             for loop in GAIN_LOOPS))
    meta_table = root.table("meta", required=False)
    meta_table.only(META_KEYS)
    meta = dict(meta_table.data)
    if "robot" in meta:
        meta["robot"] = meta_table.str("robot")
    root.refuse_unknown()
    return Calibration(lines=lines, polarity=polarity, odometry=factors, gains=gains, meta=meta)
