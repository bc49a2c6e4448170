"""UMBmark on the robot (Borenstein & Feng 1996; the algebra is
``botlab.experiments.umbmark.analysis``): a straight run for the distance scale,
then ``runs`` squares clockwise and ``runs`` counter-clockwise, each a fresh robot
at the start pose with its own seed (``seed + 1 + k``, CW first), driven slowly
on its own odometry; the analysis (E_max,syst, E_d, E_b; implausible corrections
raise ValueError, so nothing is written from them), the straight run's chord
correction once E_d is known, and the test driven again with the corrections
composed into the calibration's factors.  docs/umbmark.md, "botlab umbmark"."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Callable

import numpy as np

from botlab import __version__
from botlab.calibration.store import Calibration, OdometryCalibration, check_factors
from botlab.experiments.maneuvers import drive_distance
from botlab.experiments.square.run import drive_square
from botlab.experiments.umbmark import analysis
from botlab.experiments.umbmark.options import DEFAULT_RUNS, DEFAULT_SIDE_M, SPEED_M_S, TURN_RATE_RAD_S
from botlab.robot.config import firmware_config
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import RobotFactory, Telemetry, TruthProbe


TURN_DIRECTIONS = analysis.TURN_DIRECTIONS  # ("cw", "ccw")
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class StraightRun:
    """The distance-scale run: odometry's distance against the true one (m)."""

    commanded_m: float
    odometry_m: float
    true_m: float                 # ground truth, or the measured distance
    source: str                   # "truth" or "measured"
    scale: float                  # true / odometry: multiplies the calibration's distance scale
    robot_has_truth: bool         # the true pose is known: a simulator, or a probe of a served one's plant
    telemetry: Telemetry | None = field(default=None, repr=False)


@dataclass(frozen=True)
class SquareTest:
    """One bidirectional test: per direction (runs, 2) arrays in metres, start frame."""

    side_m: float
    factors: OdometryCalibration  # the odometry factors the test ran with
    true_end_m: dict[str, np.ndarray]
    odometry_end_m: dict[str, np.ndarray]
    source: str                   # "truth" or "measured"
    seeds: dict[str, list[int]]

    @property
    def errors_m(self) -> dict[str, np.ndarray]:
        return {d: analysis.return_errors(self.true_end_m[d], self.odometry_end_m[d]) for d in TURN_DIRECTIONS}

    @property
    def centroids_m(self) -> dict[str, tuple[float, float]]:
        c_cw, c_ccw = analysis.centroids(self.errors_m["cw"], self.errors_m["ccw"])
        return {"cw": (float(c_cw[0]), float(c_cw[1])), "ccw": (float(c_ccw[0]), float(c_ccw[1]))}

    @property
    def e_max_syst_m(self) -> float:
        return analysis.e_max_syst(self.errors_m["cw"], self.errors_m["ccw"])


@dataclass(frozen=True)
class UmbmarkRun:
    robot: str
    runs: int
    straight: StraightRun
    before: SquareTest
    result: analysis.UmbmarkResult        # the analysis of `before`
    arc_factor: float                     # 1 / sinc(turn / 2) of the straight run (step 4)
    e_b: float                            # result.e_b * arc_factor: what is written
    factors_before: OdometryCalibration   # the calibration's, as given
    factors_after: OdometryCalibration    # written into the calibration
    calibration: Calibration              # the given one, extended with factors_after
    after: SquareTest | None              # None when the robot has no ground truth

    @property
    def e_d(self) -> float:
        return self.result.e_d

    @property
    def emax_syst_before_m(self) -> float:
        return self.result.e_max_syst_m

    @property
    def emax_syst_after_m(self) -> float | None:
        return None if self.after is None else self.after.e_max_syst_m

    def as_dict(self) -> dict:
        r = self.result
        after = self.emax_syst_after_m
        out = {
            "e_d": self.e_d, "e_b": self.e_b,
            "emax_syst_before_m": self.emax_syst_before_m, "emax_syst_after_m": after,
            "improvement": None if not after else self.emax_syst_before_m / after,
            "side_m": self.before.side_m, "runs": self.runs, "source": self.before.source,
            "type_a_deg": r.type_a_deg, "type_b_deg": r.type_b_deg,
            "centroid_cw_before_m": list(r.centroid_cw_m), "centroid_ccw_before_m": list(r.centroid_ccw_m),
            "c_left": r.c_left, "c_right": r.c_right, "wheel_base_factor": self.e_b,
            # the scale correction written (straight run times the arc factor), and its parts
            "distance_scale": self.straight.scale * self.arc_factor, "straight_scale": self.straight.scale,
            "arc_factor": self.arc_factor,
            "fit_residual_m": r.fit_residual_m,
            "borenstein_e_d": r.borenstein.e_d, "borenstein_e_b": r.borenstein.e_b,
            "straight_odometry_m": self.straight.odometry_m, "straight_true_m": self.straight.true_m,
            "factors_before": vars(self.factors_before).copy(), "factors_after": vars(self.factors_after).copy(),
        }
        if self.after is not None:
            centroids = self.after.centroids_m
            out["centroid_cw_after_m"] = list(centroids["cw"])
            out["centroid_ccw_after_m"] = list(centroids["ccw"])
        return out


def true_corrections(profile: RobotProfile, factors: OdometryCalibration) -> dict[str, float]:
    """What UMBmark should find on a simulated robot that runs with ``factors``:
    E_d = (r_R / r_R believed) / (r_L / r_L believed), E_b = b / b believed,
    and the distance scale = true mean radius / believed mean radius."""
    from botlab.sim import read_plant

    plant, g = read_plant(profile), profile.geometry
    left_believed = g.wheel_radius_m * factors.left_radius_factor * factors.distance_scale
    right_believed = g.wheel_radius_m * factors.right_radius_factor * factors.distance_scale
    left, right = plant.left_wheel_radius_m / left_believed, plant.right_wheel_radius_m / right_believed
    return {"e_d": right / left, "e_b": plant.wheel_base_m / (g.wheel_base_m * factors.wheel_base_factor),
            "distance_scale": 0.5 * (left + right)}


def _start_frame(x: np.ndarray, y: np.ndarray, heading0: float) -> np.ndarray:
    """The last point of (x, y) in the frame of the first point and heading0."""
    return _in_frame((float(x[0]), float(y[0]), heading0), (float(x[-1]), float(y[-1])))


def _in_frame(start: tuple[float, float, float], end: tuple[float, ...]) -> np.ndarray:
    """The point `end` (x, y, ...) in the frame of the pose `start`: x forward, y left."""
    dx, dy = end[0] - start[0], end[1] - start[1]
    c, s = math.cos(start[2]), math.sin(start[2])
    return np.array([c * dx + s * dy, -s * dx + c * dy])


def _robot(factory: RobotFactory, profile: RobotProfile, calibration: Calibration, seed: int, terrain: str):
    # UMBmark calibrates the wheels' odometry: the gyro stays out of the heading.
    config = firmware_config(profile, calibration, gains="frame-advanced", heading_source="odometry")
    return factory(config, seed=seed, terrain=terrain)


def _probe_before(probe: TruthProbe | None, robot, needed: bool) -> tuple[float, float, float] | None:
    """The probe's pose before a run, where it is the run's truth: needed (no
    tape readings given) and the robot has none of its own."""
    return probe.pose() if probe is not None and needed and not robot.has_truth else None


# On a robot without ground truth the tape measure gives it, after each run:
# ask_distance() -> the straight run's length (m); ask_end(direction, run) ->
# the end position (x_m, y_m) in the start frame (x forward, y left).
AskDistance = Callable[[], float]
AskEnd = Callable[[str, int], tuple[float, float]]


def straight_run(factory: RobotFactory, profile: RobotProfile, calibration: Calibration, *, distance_m: float,
                 seed: int, terrain: str = "mat", measured_m: float | None = None,
                 speed_m_s: float = SPEED_M_S, ask_distance: AskDistance | None = None,
                 probe: TruthProbe | None = None) -> StraightRun:
    """Drives distance_m straight on odometry; scale = true / odometry distance.
    The true distance is the tape's (measured_m, start to end, straight; or
    asked for once the run is over), the truth, or the probe's (read before
    and after the run, the robot standing still)."""
    robot = _robot(factory, profile, calibration, seed, terrain)
    start = _probe_before(probe, robot, measured_m is None)
    log = drive_distance(robot, distance_m, speed_m_s=speed_m_s)
    odometry_m = math.hypot(log.last("odo_x_m") - log.odo_x_m[0], log.last("odo_y_m") - log.odo_y_m[0])
    has_truth = bool(robot.has_truth) or probe is not None
    if measured_m is not None:
        true_m, source = float(measured_m), "measured"
    elif robot.has_truth:
        true_m, source = math.hypot(log.last("x_m") - log.x_m[0], log.last("y_m") - log.y_m[0]), "truth"
    elif start is not None:
        assert probe is not None
        true_m, source = float(np.hypot(*_in_frame(start, probe.pose()))), "truth"
    elif ask_distance is not None:
        true_m, source = float(ask_distance()), "measured"
    else:
        raise ValueError("the robot has no ground truth: give the straight run's measured distance")
    scale = analysis.distance_scale([true_m], [odometry_m])
    return StraightRun(distance_m, odometry_m, true_m, source, scale, has_truth, log)


def square_test(factory: RobotFactory, profile: RobotProfile, calibration: Calibration, *, side_m: float,
                runs: int, first_seed: int, terrain: str = "mat",
                measured: analysis.MeasuredPositions | None = None, speed_m_s: float = SPEED_M_S,
                turn_rate_rad_s: float = TURN_RATE_RAD_S, progress: Progress | None = None,
                progress_offset: int = 0, progress_total: int = 0, ask_end: AskEnd | None = None,
                probe: TruthProbe | None = None) -> SquareTest:
    """runs CW then runs CCW, each a fresh robot; true ends from `measured`,
    the truth, the probe (read before and after each run: each end in its
    run's start frame, so the robot need not be put back), or (a robot
    without truth) asked for after each run."""
    true_end: dict[str, list] = {d: [] for d in TURN_DIRECTIONS}
    odometry_end: dict[str, list] = {d: [] for d in TURN_DIRECTIONS}
    seeds: dict[str, list[int]] = {d: [] for d in TURN_DIRECTIONS}
    asked = False
    for k, (direction, run) in enumerate((d, i) for d in TURN_DIRECTIONS for i in range(runs)):
        if progress:
            progress(f"{direction.upper()} run {run + 1} of {runs}", progress_offset + k, progress_total)
        seed = first_seed + k
        robot = _robot(factory, profile, calibration, seed, terrain)
        start = _probe_before(probe, robot, measured is None)
        log = drive_square(robot, side_m, speed_m_s, turn_rate_rad_s, clockwise=direction == "cw")
        odometry_end[direction].append(_start_frame(log.odo_x_m, log.odo_y_m, log.odo_heading_unwrapped_rad[0]))
        if measured is None:
            if robot.has_truth:
                true_end[direction].append(_start_frame(log.x_m, log.y_m, log.heading_unwrapped_rad[0]))
            elif start is not None:
                assert probe is not None
                true_end[direction].append(_in_frame(start, probe.pose()))
            elif ask_end is not None:
                true_end[direction].append(np.array(ask_end(direction, run), dtype=float))
                asked = True
            else:
                raise ValueError("the robot has no ground truth: give the measured end positions (measured)")
        seeds[direction].append(seed)
    if measured is not None:
        true_end = {"cw": list(measured.cw), "ccw": list(measured.ccw)}
        source = "measured"
    else:
        source = "measured" if asked else "truth"
    return SquareTest(side_m, calibration.odometry, {d: np.array(true_end[d]) for d in TURN_DIRECTIONS},
                      {d: np.array(odometry_end[d]) for d in TURN_DIRECTIONS}, source, seeds)


def arc_factor(result: analysis.UmbmarkResult, straight_m: float) -> float:
    """1 / sinc(turn / 2): the straight run's arc length over its chord, with
    turn = beta * straight / side its true heading change (beta per leg of side)."""
    half = 0.5 * result.beta_rad * straight_m / result.side_m
    return 1.0 if half == 0.0 else half / math.sin(half)


def run_umbmark(factory: RobotFactory, profile: RobotProfile, calibration: Calibration, *,
                side_m: float = DEFAULT_SIDE_M, runs: int = DEFAULT_RUNS, seed: int = 1, terrain: str = "mat",
                straight_m: float | None = None, measured: analysis.MeasuredPositions | None = None,
                measured_distance_m: float | None = None, measured_source: str = "",
                speed_m_s: float = SPEED_M_S, turn_rate_rad_s: float = TURN_RATE_RAD_S,
                progress: Progress | None = None, ask_distance: AskDistance | None = None,
                ask_end: AskEnd | None = None, probe: TruthProbe | None = None) -> UmbmarkRun:
    """The whole procedure of the module docstring on the robot from ``factory``.

    ``calibration`` is the one to extend (its motor lines drive the robot, its
    odometry factors are the starting point).  ``measured`` (from
    ``analysis.read_measured_positions``) replaces the ground truth of the
    first test's end positions, ``measured_distance_m`` that of the straight
    run.  ``probe`` stands in for the truth on a robot without its own (a
    served simulator's plant, botlab.mbot.truth): the test is then driven
    again with the corrections, as in the simulator.  Raises ValueError,
    before anything could be written, when a correction is implausible (E_d
    or E_b outside 0.9-1.1, a scale or a resulting factor outside 0.9-1.1) or
    the errors do not fit the model.
    """
    if not (isinstance(runs, int) and runs >= 1):
        raise ValueError(f"runs must be a whole number >= 1, got {runs!r}")
    for name, value in (("side_m", side_m), ("speed_m_s", speed_m_s), ("turn_rate_rad_s", turn_rate_rad_s)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    straight_m = side_m if straight_m is None else straight_m
    if not (math.isfinite(straight_m) and straight_m > 0.0):
        raise ValueError(f"the straight run must be a positive number of metres, got {straight_m!r}")
    if measured is not None and (len(measured.cw) != runs or len(measured.ccw) != runs):
        raise ValueError(f"the measured positions hold {len(measured.cw)} CW and {len(measured.ccw)} CCW runs, "
                         f"expected {runs} each")
    total = 4 * runs + 2
    previous = calibration.odometry
    if progress:
        progress("straight run (distance scale)", 0, total)
    straight = straight_run(factory, profile, calibration, distance_m=straight_m, seed=seed, terrain=terrain,
                            measured_m=measured_distance_m, speed_m_s=speed_m_s, ask_distance=ask_distance,
                            probe=probe)
    scaled = OdometryCalibration(previous.left_radius_factor, previous.right_radius_factor,
                             previous.wheel_base_factor, previous.distance_scale * straight.scale)
    check_factors(scaled, "the corrected calibration")
    test_calibration = calibration.with_odometry(scaled)
    before = square_test(factory, profile, test_calibration, side_m=side_m, runs=runs, first_seed=seed + 1,
                         terrain=terrain, measured=measured, speed_m_s=speed_m_s, turn_rate_rad_s=turn_rate_rad_s,
                         progress=progress, progress_offset=1, progress_total=total, ask_end=ask_end,
                         probe=probe)
    errors = before.errors_m
    believed_base_m = profile.geometry.wheel_base_m * scaled.wheel_base_factor
    result = analysis.analyse(errors["cw"], errors["ccw"], side_m, believed_base_m)  # refuses implausible ones
    factor = arc_factor(result, straight.odometry_m)
    e_b = result.e_b * factor
    analysis.check_plausible(result.e_d, e_b)
    after_factors = OdometryCalibration(
        left_radius_factor=scaled.left_radius_factor * result.c_left,
        right_radius_factor=scaled.right_radius_factor * result.c_right,
        wheel_base_factor=scaled.wheel_base_factor * e_b,
        distance_scale=scaled.distance_scale * factor,
    )
    check_factors(after_factors, "the corrected calibration")
    meta = {
        "umbmark_date": datetime.now(timezone.utc).replace(microsecond=0).isoformat(),
        "umbmark_botlab_version": __version__, "umbmark_seed": seed, "umbmark_side_m": side_m,
        "umbmark_runs": runs, "umbmark_terrain": terrain,
        "umbmark_source": measured_source or before.source, "umbmark_e_d": result.e_d, "umbmark_e_b": e_b,
        "umbmark_emax_syst_before_m": result.e_max_syst_m,
    }
    corrected = calibration.with_odometry(after_factors, **meta)
    after = None
    if straight.robot_has_truth:
        after = square_test(factory, profile, corrected, side_m=side_m, runs=runs, first_seed=seed + 1 + 2 * runs,
                            terrain=terrain, speed_m_s=speed_m_s, turn_rate_rad_s=turn_rate_rad_s,
                            progress=progress, progress_offset=1 + 2 * runs, progress_total=total, probe=probe)
        corrected = corrected.with_odometry(after_factors, umbmark_emax_syst_after_m=after.e_max_syst_m)
    if progress:
        progress("done", total, total)
    return UmbmarkRun(profile.name, runs, straight, before, result, factor, e_b, previous, after_factors,
                      corrected, after)


def has_odometry_factors(calibration: Calibration | None) -> bool:
    """True when the calibration carries odometry corrections (not all nominal)."""
    return calibration is not None and calibration.odometry != OdometryCalibration()


def umbmark_calibration(factory: RobotFactory, profile: RobotProfile, calibration: Calibration | None, *,
                        seed: int = 1) -> Calibration:
    """The calibration with odometry factors from UMBmark on a simulated robot,
    ground truth standing in for the tape measure (docs/umbmark.md); the
    corrections compose with the calibration's own.  The maze wants them
    (docs/maze.md)."""
    if calibration is None:
        raise ValueError("the UMBmark test needs a wheel-speed calibration first (botlab calibrate)")
    return run_umbmark(factory, profile, calibration, seed=seed).calibration


__all__ = [
    "DEFAULT_RUNS", "DEFAULT_SIDE_M", "SPEED_M_S", "TURN_RATE_RAD_S", "SquareTest", "StraightRun", "UmbmarkRun",
    "arc_factor", "has_odometry_factors", "run_umbmark", "square_test", "straight_run", "true_corrections",
    "umbmark_calibration",
]
