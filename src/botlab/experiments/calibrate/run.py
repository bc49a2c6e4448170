"""The MBot's calibration procedure, run on a robot (docs/calibration.md).

1. Polarity, as mbot_calibrate_classic: the four duty combinations (+-0.4, +-0.4)
   with every polarity +1; the one that turns the robot counter-clockwise fastest
   fixes both motor polarities, the counts seen in it both encoder polarities.
2. Sweep: both wheels at the same duty from 0 to 1 and from 0 to -1 in steps of
   `duty_step`, `step_s` each, the rim speed from the counts over the step's last
   `(1 - settle_fraction)`; `repeats` sweeps, the fastest kept at each duty
   (rubbing only ever slows a wheel).
3. Fit duty = slope * speed + intercept per wheel and direction on the points
   where the wheel moved, outliers dropped (calibration.fit.fit_line)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any

import numpy as np

from botlab import __version__
from botlab.calibration.fit import MIN_R2, fit_line
from botlab.calibration.store import Calibration, Polarity
from botlab.core.drive import DriveCommand
from botlab.core.firmware import FirmwareConfig
from botlab.robot.config import firmware_config
from botlab.robot.profile import DIRECTIONS, WHEELS, RobotProfile
from botlab.robot.protocol import (MIN_RUN_TICKS, Robot, RobotFactory, Telemetry, check_run_fits, check_run_ticks,
                                   count_delta, no_response, wheel_silent)

POLARITY_DUTY = 0.4
POLARITY_STEP_S = 0.4
POLARITY_REST_S = 0.3
SWEEP_REST_S = 1.0
# The gyro saw the robot turn when a trial's mean rate passes this: above a
# MEMS gyro's zero-rate offset at rest (a few deg/s, under 0.09 rad/s) twice
# over, a sixth of the slowest turn one working wheel gives at duty 0.4
# (1.17 rad/s on mbot-105 pivoting about a dead wheel).
TURNED_RAD_S = 0.2
# One wheel silent, the other turning: the robot's turn over the other
# wheel's arc, times the wheel base, is 1 when the silent wheel stood still
# (the robot pivots about it: its motor does not drive it) and 2 when it
# turned as fast the other way (a spin: only its encoder is silent).  Between
# the two: the geometry is nominal and the wheels may slip, so the midpoint.
PIVOT_SPIN_SPLIT = 1.5


@dataclass(frozen=True)
class SweepPoints:
    duty: np.ndarray      # commanded duty (signed like the direction)
    speed_m_s: np.ndarray  # measured steady rim speed


@dataclass(frozen=True)
class CalibrationRun:
    calibration: Calibration
    points: dict[str, dict[str, SweepPoints]]  # wheel -> direction -> points
    polarity_trials: list[dict[str, float]]    # per duty combination: duties, gyro, counts
    telemetry: Telemetry = field(repr=False)


class PoorFit(RuntimeError):
    """A line fitted below the quality a sweep gives (calibration.fit.MIN_R2):
    the calibration is refused, never written.  ``run`` is the whole run, for
    the figures."""

    def __init__(self, message: str, run: CalibrationRun) -> None:
        super().__init__(message)
        self.run = run


def check_fit_quality(run: CalibrationRun) -> None:
    """Raises PoorFit naming every wheel and direction whose line is poor."""
    lines = run.calibration.lines
    poor = [f"{side} {direction}: r2 {lines[side][direction].r2:.4f} (slope {lines[side][direction].slope:.4g}, "
            f"intercept {lines[side][direction].intercept:+.4g})"
            for side in WHEELS for direction in DIRECTIONS if lines[side][direction].poor]
    if poor:
        raise PoorFit(f"calibration refused, nothing written: {'; '.join(poor)}; a sweep's line fits with r2 >= "
                      f"{MIN_R2:g} (docs/calibration.md, \"Fit quality\"): the measurement went wrong (a link "
                      f"losing frames, a wheel blocked or slipping); run it again", run)


def _raw_polarity_config(profile: RobotProfile) -> FirmwareConfig:
    """The firmware as flashed before calibration: every polarity +1."""
    return firmware_config(profile, polarity=Polarity(1, 1, 1, 1))


class PolarityCheckFailed(RuntimeError):
    """No combination turned the robot counter-clockwise on the gyro; no_gyro:
    the gyro read exactly 0 throughout (a board without an IMU)."""

    def __init__(self, message: str, trials: list[dict[str, float]], no_gyro: bool) -> None:
        super().__init__(message)
        self.trials = trials
        self.no_gyro = no_gyro


def profile_polarity(profile: RobotProfile) -> Polarity:
    g = profile.geometry
    return Polarity(g.left_encoder_polarity, g.right_encoder_polarity, g.left_motor_polarity, g.right_motor_polarity)


def detect_polarity(robot: Robot) -> tuple[Polarity, list[dict[str, float]]]:
    trials = []
    for left in (POLARITY_DUTY, -POLARITY_DUTY):
        for right in (POLARITY_DUTY, -POLARITY_DUTY):
            robot.command(DriveCommand.pwm(left, right))
            log = robot.advance(POLARITY_STEP_S)
            half = log.window(log.time_s[0] + POLARITY_STEP_S / 2, math.inf)
            gyro, t = np.asarray(log.gyro_z_rad_s, dtype=float), np.asarray(log.time_s, dtype=float)
            trials.append({"duty_left": left, "duty_right": right,
                           "gyro_z_rad_s": float(np.mean(half.gyro_z_rad_s)),
                           # the heading the gyro saw turn over the rows the counts span
                           "turn_rad": float(0.5 * np.sum((gyro[1:] + gyro[:-1]) * np.diff(t))),
                           "counts_left": count_delta(log.count_left[0], log.count_left[-1]),
                           "counts_right": count_delta(log.count_right[0], log.count_right[-1])})
            robot.command(DriveCommand.pwm(0.0, 0.0))
            robot.advance(POLARITY_REST_S)
    ccw = max(trials, key=lambda t: t["gyro_z_rad_s"])
    if not ccw["gyro_z_rad_s"] > 0.0 or wheel_silent(ccw["counts_left"]) or wheel_silent(ccw["counts_right"]):
        no_gyro = all(t["gyro_z_rad_s"] == 0.0 for t in trials)
        raise PolarityCheckFailed(f"polarity check failed: {polarity_failure(trials, robot.profile)} (gyro z "
                           f"{ccw['gyro_z_rad_s']:.3g} rad/s, counts {ccw['counts_left']}, {ccw['counts_right']} in "
                           "the most counter-clockwise combination)"
                           + ("; the gyro read exactly 0 throughout, as a board without an IMU does (botlab's "
                              "image): --assume-polarity takes the profile's polarities instead" if no_gyro else ""),
                                  trials, no_gyro)
    # In the CCW combination the left wheel went backward and the right forward.
    polarity = Polarity(
        left_encoder=-int(np.sign(ccw["counts_left"])),
        right_encoder=int(np.sign(ccw["counts_right"])),
        left_motor=-int(np.sign(ccw["duty_left"])),
        right_motor=int(np.sign(ccw["duty_right"])),
    )
    return polarity, trials


def polarity_failure(trials: list[dict[str, float]], profile: RobotProfile) -> str:
    """Why the polarity check found no counter-clockwise turn with both
    encoders counting, in the words tune uses (botlab.robot.protocol.no_response),
    telling a motor from an encoder where the gyro and the other wheel allow."""
    during = f"the four {POLARITY_DUTY:g}-duty polarity trials"
    most = {side: max((int(t[f"counts_{side}"]) for t in trials), key=abs) for side in WHEELS}
    silent = [side for side in WHEELS if wheel_silent(most[side])]
    turned = max(trials, key=lambda t: abs(t["gyro_z_rad_s"]))
    gyro_saw = abs(turned["gyro_z_rad_s"]) >= TURNED_RAD_S
    if len(silent) == 2:
        if gyro_saw:
            return (f"neither encoder counts ({most['left']}, {most['right']}) over {during}, yet the gyro saw the "
                    f"robot turn at {turned['gyro_z_rad_s']:.3g} rad/s: are both encoders unplugged?")
        return (f"neither wheel responds: {most['left']}, {most['right']} encoder counts and gyro z at most "
                f"{turned['gyro_z_rad_s']:.3g} rad/s over {during}; are the motors powered (battery, motor switch)?")
    if len(silent) == 1:
        (dead,) = silent
        other = "right" if dead == "left" else "left"
        if not gyro_saw:
            saw = f"{turned['gyro_z_rad_s']:.3g} rad/s at most"
            return no_response(dead, most[dead], during) + f" (and the gyro saw no turn: {saw})"
        g = profile.geometry
        arc_m = abs(turned[f"counts_{other}"]) * 2.0 * math.pi * g.wheel_radius_m / g.counts_per_wheel_rev
        ratio = abs(turned["turn_rad"]) * g.wheel_base_m / arc_m if arc_m > 0.0 else math.inf
        turn = f"{abs(turned['turn_rad']):.3g} rad for the {other} wheel's {arc_m:.3g} m: {ratio:.2f} times a pivot"
        if ratio < PIVOT_SPIN_SPLIT:
            cause = (f"the robot pivoted about it ({turn}; a spin is 2), so the {dead} wheel did not turn: its motor "
                     "does not drive it (unplugged, its motor driver, or the wheel jammed)")
        else:
            cause = (f"the robot spun ({turn} about a still wheel), so the {dead} wheel turned: its encoder reads "
                     "nothing (unplugged or broken)")
        return no_response(dead, most[dead], during, cause)
    ccw = max(trials, key=lambda t: t["gyro_z_rad_s"])
    quiet = [side for side in WHEELS if wheel_silent(ccw[f"counts_{side}"])]
    if ccw["gyro_z_rad_s"] > 0.0 and quiet:  # both wheels count, but one not in the turn that fixes the polarity
        side = quiet[0]
        return no_response(side, int(ccw[f"counts_{side}"]), f"the combination that turned the robot counter-"
                           f"clockwise (duty {ccw['duty_left']:+g}, {ccw['duty_right']:+g}), though it counted in "
                           "others", "does its motor or its driver work in one direction only?")
    return (f"both wheels turn ({most['left']}, {most['right']} encoder counts) but no combination turned the robot "
            f"counter-clockwise on the gyro: is the IMU working and mounted flat?")


def fastest_of(repeats: list[dict[str, dict[str, SweepPoints]]]) -> dict[str, dict[str, SweepPoints]]:
    """Per wheel, direction and duty, the repeat with the largest |speed|."""
    out = {}
    for side in WHEELS:
        out[side] = {}
        for d in DIRECTIONS:
            speeds = np.stack([r[side][d].speed_m_s for r in repeats])
            best = np.argmax(np.abs(speeds), axis=0)
            out[side][d] = SweepPoints(repeats[0][side][d].duty, speeds[best, np.arange(speeds.shape[1])])
    return out


def sweep(robot: Robot, profile: RobotProfile, duty_step: float, step_s: float,
          settle_fraction: float) -> tuple[dict[str, dict[str, SweepPoints]], Telemetry]:
    """Both wheels at each duty; speeds from encoder counts (polarity applied by the firmware's config)."""
    metres_per_count = 2.0 * math.pi * profile.geometry.wheel_radius_m / profile.geometry.counts_per_wheel_rev
    levels = duty_levels(duty_step)
    points: dict[str, dict[str, list[tuple[float, float]]]] = {s: {d: [] for d in DIRECTIONS} for s in WHEELS}
    logs = []
    for direction, sign in (("forward", 1.0), ("reverse", -1.0)):
        for level in levels:
            duty = sign * float(level)
            robot.command(DriveCommand.pwm(duty, duty))
            log = robot.advance(step_s)
            logs.append(log)
            steady = log.window(log.time_s[0] + settle_fraction * step_s, math.inf)
            span_s = float(steady.time_s[-1] - steady.time_s[0])
            for side, polarity in (("left", robot_polarity(robot, "left")), ("right", robot_polarity(robot, "right"))):
                counts = steady.columns[f"count_{side}"]
                speed = polarity * count_delta(counts[0], counts[-1]) * metres_per_count / span_s
                points[side][direction].append((duty, speed))
        robot.command(DriveCommand.pwm(0.0, 0.0))
        logs.append(robot.advance(SWEEP_REST_S))
    return ({s: {d: SweepPoints(np.array([p[0] for p in points[s][d]]), np.array([p[1] for p in points[s][d]]))
                 for d in DIRECTIONS} for s in WHEELS}, Telemetry.concat(logs))


def check_step_time(step_s: float, control_rate_hz: float, what: str, settle_fraction: float = 0.5) -> None:
    """Refuses a duty step whose steady part (after settle_fraction of it)
    spans fewer than MIN_RUN_TICKS control ticks: its speed is counts over that
    span (at 50 Hz and the default half: at least 0.2 s)."""
    check_run_ticks(step_s, control_rate_hz, what, ticks=math.ceil(MIN_RUN_TICKS / (1.0 - settle_fraction) - 1e-9))


def duty_levels(duty_step: float) -> np.ndarray:
    return np.round(np.arange(0.0, 1.0 + duty_step / 2, duty_step), 10)


def calibration_duration_s(duty_step: float, step_s: float, repeats: int) -> float:
    """How long the whole procedure drives: the polarity check and the sweeps."""
    polarity_s = 4 * (POLARITY_STEP_S + POLARITY_REST_S)
    return polarity_s + repeats * 2 * (len(duty_levels(duty_step)) * step_s + SWEEP_REST_S)


def robot_polarity(robot: Robot, side: str) -> int:
    """The encoder polarity the robot's firmware was flashed with."""
    config: FirmwareConfig = robot.firmware_config  # type: ignore[attr-defined]
    return int(getattr(config, f"{side}_encoder").polarity)


def run_calibration(factory: RobotFactory, profile: RobotProfile, *, seed: int, terrain: str = "mat",
                    duty_step: float = 0.05, step_s: float = 0.5, settle_fraction: float = 0.5,
                    repeats: int = 2, meta: dict[str, Any] | None = None,
                    assume_polarity: bool = False) -> CalibrationRun:
    """The calibration procedure; assume_polarity: take the profile's
    polarities instead of checking them with the gyro (a board without an IMU,
    such as botlab's image: docs/firmware.md, "The IMU")."""
    if not 0.0 < duty_step <= 0.5:
        raise ValueError(f"duty_step must be in (0, 0.5], got {duty_step}")
    if not step_s > 0.0 or not 0.0 <= settle_fraction < 1.0:
        raise ValueError("step_s must be > 0 and settle_fraction in [0, 1)")
    check_step_time(step_s, profile.control_rate_hz, "step_s", settle_fraction)
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    # the sweeps' logs are kept until the fit: refuse a procedure they would not fit
    check_run_fits(calibration_duration_s(duty_step, step_s, repeats), profile.control_rate_hz,
                   f"the calibration ({repeats} sweeps of {step_s:g} s per duty step of {duty_step:g})")
    polarity_source = "gyro check"
    if assume_polarity:
        polarity, trials, polarity_source = profile_polarity(profile), [], "profile (assumed)"
    else:
        robot = factory(_raw_polarity_config(profile), terrain=terrain, seed=seed)
        try:
            polarity, trials = detect_polarity(robot)
        except PolarityCheckFailed as failed:
            # a robot that says it has no gyro (botlab's board image): its profile's, said so
            if not (failed.no_gyro and not getattr(robot, "has_gyro", True)):
                raise
            polarity, trials = profile_polarity(profile), failed.trials
            polarity_source = "profile (the board has no IMU)"
    robot = factory(firmware_config(profile, polarity=polarity), terrain=terrain, seed=seed + 1)
    sweeps = [sweep(robot, profile, duty_step, step_s, settle_fraction) for _ in range(repeats)]
    points = fastest_of([points for points, _ in sweeps])
    log = Telemetry.concat([log for _, log in sweeps])
    lines = {s: {d: fit_line(points[s][d].speed_m_s, points[s][d].duty, reject_outliers=True) for d in DIRECTIONS}
             for s in WHEELS}
    info = {"robot": profile.name, "terrain": terrain, "seed": seed,
            "date": datetime.now(timezone.utc).replace(microsecond=0).isoformat(),
            "botlab_version": __version__, "source": "botlab calibrate",
            "duty_step": duty_step, "step_s": step_s, "repeats": repeats,
            "polarity_source": polarity_source}
    info.update(meta or {})
    calibration = Calibration(lines=lines, polarity=polarity, meta=info)
    run = CalibrationRun(calibration, points, trials, log)
    check_fit_quality(run)
    return run
