"""UMBmark (Borenstein & Feng 1996): systematic odometry errors from a bidirectional
square.  Pure functions over numpy arrays; file reading sits at the edge
(:func:`read_measured_positions`).  :func:`analyse` starts from Borenstein's
closed forms and fits the exact kinematic model of the test (:func:`square_run`)
to both centroids; ``method="borenstein"`` keeps the paper's values.  The method,
the sign conventions (REP 103; Type A ``alpha_rad``, Type B ``beta_rad``, ``e_d``,
``e_b`` and the corrections) and the file format: docs/umbmark.md.

    >>> import numpy as np
    >>> def errors(direction):
    ...     run = square_run(direction, 4.0, 0.15, e_d=1.005, e_b=1.02)
    ...     return np.array([run.true_xy_m - run.odometry_xy_m] * 5)
    >>> result = analyse(errors("cw"), errors("ccw"), side_m=4.0, wheel_base_m=0.15)
    >>> round(result.e_d, 6), round(result.e_b, 6)
    (1.005, 1.02)
"""

from __future__ import annotations

import csv
import math
from dataclasses import asdict, dataclass
from os import PathLike
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from botlab.tomlkeys import decode_utf8

Direction = Literal["cw", "ccw"]
Method = Literal["model", "borenstein"]
TURN_DIRECTIONS: tuple[Direction, Direction] = ("cw", "ccw")

#: Corrections outside this range are refused (issue 6: "say E_d outside 0.9-1.1").
PLAUSIBLE_RANGE: tuple[float, float] = (0.9, 1.1)
#: A model fit leaving more than this unexplained (RMS over the four centroid
#: coordinates) is refused: 0.1 * E_max,syst + 0.01 m.
MISFIT_RELATIVE, MISFIT_FLOOR_M = 0.1, 0.01
#: Header of the measured-positions file (``--measured FILE``).
MEASURED_HEADER: tuple[str, ...] = ("direction", "run", "x_m", "y_m")

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------- errors


def _xy_array(values: ArrayLike, name: str) -> FloatArray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim == 1 and array.shape == (2,):
        array = array.reshape(1, 2)
    if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] == 0:
        raise ValueError(f"{name}: expected an (n, 2) array of x, y in metres, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        row = int(np.argwhere(~np.isfinite(array))[0][0])
        raise ValueError(f"{name}: row {row} is not finite: {array[row].tolist()}")
    return array


def return_errors(true_end_xy: ArrayLike, odometry_end_xy: ArrayLike) -> FloatArray:
    """Return errors of n runs: true end - odometry end, shape (n, 2), metres."""
    true_xy = _xy_array(true_end_xy, "true_end_xy")
    odometry_xy = _xy_array(odometry_end_xy, "odometry_end_xy")
    if true_xy.shape != odometry_xy.shape:
        raise ValueError(
            f"true_end_xy has {true_xy.shape[0]} runs but odometry_end_xy has {odometry_xy.shape[0]}"
        )
    return true_xy - odometry_xy


def centroids(errors_cw: ArrayLike, errors_ccw: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Centroids (x, y) of the CW and CCW return errors (the systematic part)."""
    cw = _xy_array(errors_cw, "errors_cw")
    ccw = _xy_array(errors_ccw, "errors_ccw")
    return cw.mean(axis=0), ccw.mean(axis=0)


def e_max_syst(errors_cw: ArrayLike, errors_ccw: ArrayLike) -> float:
    """E_max,syst = max(r_cw, r_ccw), r the centroid's distance from the origin (m)."""
    c_cw, c_ccw = centroids(errors_cw, errors_ccw)
    return float(max(np.hypot(*c_cw), np.hypot(*c_ccw)))


# --------------------------------------------------------------------------- model


@dataclass(frozen=True)
class RadiusAndBaseFactors:
    """The wheel-radius and wheel-base correction factors of the odometry
    (odometry.h; 1 = nominal) that the UMBmark model believes and corrects.
    The calibration file stores them with a distance scale as
    ``botlab.calibration.store.OdometryCalibration``."""

    left_radius_factor: float = 1.0
    right_radius_factor: float = 1.0
    wheel_base_factor: float = 1.0


@dataclass(frozen=True)
class SquareRun:
    """End of one modelled square run; headings are continuous (unwrapped)."""

    direction: Direction
    true_xy_m: FloatArray
    true_heading_rad: float
    odometry_xy_m: FloatArray
    odometry_heading_rad: float


def wheel_radius_ratios(e_d: float, scale: float = 1.0) -> tuple[float, float]:
    """True (left, right) wheel radius over nominal for D_R / D_L = e_d, mean = scale."""
    return scale * 2.0 / (e_d + 1.0), scale * 2.0 * e_d / (e_d + 1.0)


def _arc(pose: list[float], distance_m: float, dtheta_rad: float) -> None:
    """Moves pose [x, y, heading] along an exact arc (constant wheel-speed ratio).

    The chord of an arc of length d turning by dtheta has length
    d * sin(dtheta/2) / (dtheta/2) and points along heading + dtheta/2; unlike
    R (sin(h + dtheta) - sin h) this has no cancellation for small dtheta.
    """
    x, y, heading = pose
    half = 0.5 * dtheta_rad
    chord = distance_m if half == 0.0 else distance_m * math.sin(half) / half
    mid = heading + half
    pose[:] = [x + chord * math.cos(mid), y + chord * math.sin(mid), heading + dtheta_rad]


def square_run(
    direction: Direction,
    side_m: float,
    wheel_base_m: float,
    *,
    e_d: float = 1.0,
    e_b: float = 1.0,
    scale: float = 1.0,
    factors: RadiusAndBaseFactors = RadiusAndBaseFactors(),
) -> SquareRun:
    """Kinematic model of one UMBmark run (closed form, exact for the idealised test).

    The true robot has wheel radii ``wheel_radius_ratios(e_d, scale)`` times the
    nominal one and base ``e_b * wheel_base_m``; the odometry believes the
    nominal radius and base times ``factors``.  Steered by its odometry, the
    robot turns the wheels so that the odometry sees exactly 4 straight legs
    of ``side_m`` and 4 in-place turns of 90 degrees (left for ``"ccw"``, right
    for ``"cw"``); with the wheel speeds in a constant ratio within a segment,
    each true segment is an exact arc.  Wheel arcs are in units of the nominal
    radius times the wheel angle, so the nominal radius cancels.
    """
    if direction not in TURN_DIRECTIONS:
        raise ValueError(f"direction must be 'cw' or 'ccw', got {direction!r}")
    for name, value in (("side_m", side_m), ("wheel_base_m", wheel_base_m), ("e_d", e_d),
                        ("e_b", e_b), ("scale", scale), *asdict(factors).items()):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    k_left, k_right = wheel_radius_ratios(e_d, scale)
    f_left, f_right = factors.left_radius_factor, factors.right_radius_factor
    believed_base_m = factors.wheel_base_factor * wheel_base_m
    true_base_m = e_b * wheel_base_m
    turn_rad = (math.pi / 2.0) if direction == "ccw" else (-math.pi / 2.0)
    # Wheel arcs (nominal radius * wheel angle) that the odometry reads as the
    # ideal segment: a leg (believed arcs both side_m), a turn (believed arcs
    # -+ turn * base / 2).
    leg = (side_m / f_left, side_m / f_right)
    half_turn_m = 0.5 * turn_rad * believed_base_m
    turn = (-half_turn_m / f_left, half_turn_m / f_right)
    true_pose = [0.0, 0.0, 0.0]
    odometry_pose = [0.0, 0.0, 0.0]
    for _ in range(4):
        for arc_left, arc_right in (leg, turn):
            s_left, s_right = k_left * arc_left, k_right * arc_right
            _arc(true_pose, 0.5 * (s_left + s_right), (s_right - s_left) / true_base_m)
            b_left, b_right = f_left * arc_left, f_right * arc_right
            _arc(odometry_pose, 0.5 * (b_left + b_right), (b_right - b_left) / believed_base_m)
    return SquareRun(
        direction=direction,
        true_xy_m=np.array(true_pose[:2]),
        true_heading_rad=true_pose[2],
        odometry_xy_m=np.array(odometry_pose[:2]),
        odometry_heading_rad=odometry_pose[2],
    )


def model_return_error(direction: Direction, side_m: float, wheel_base_m: float,
                       e_d: float, e_b: float) -> FloatArray:
    """Return error (true - odometry end) that :func:`square_run` predicts."""
    run = square_run(direction, side_m, wheel_base_m, e_d=e_d, e_b=e_b)
    return run.true_xy_m - run.odometry_xy_m


# --------------------------------------------------------------------------- analysis


@dataclass(frozen=True)
class Borenstein:
    """The paper's first-order values from the x coordinates of the centroids."""

    alpha_rad: float  # Type A error: (x_cw + x_ccw) / (-4 L)
    beta_rad: float   # Type B error: (x_cw - x_ccw) / (-4 L)
    radius_m: float   # (L / 2) / sin(beta / 2); inf when beta == 0
    e_d: float        # (R + b/2) / (R - b/2), b = e_b * b_nominal
    e_b: float        # (pi/2) / (pi/2 - alpha)


def borenstein(centroid_cw: ArrayLike, centroid_ccw: ArrayLike, side_m: float,
               wheel_base_m: float) -> Borenstein:
    """Borenstein & Feng's closed forms (first order in alpha and beta)."""
    x_cw = float(np.asarray(centroid_cw, dtype=np.float64)[0])
    x_ccw = float(np.asarray(centroid_ccw, dtype=np.float64)[0])
    alpha = (x_cw + x_ccw) / (-4.0 * side_m)
    beta = (x_cw - x_ccw) / (-4.0 * side_m)
    if not alpha < math.pi / 2.0:
        raise ValueError(f"E_b: the Type A error alpha = {alpha:.4g} rad leaves no turn (>= pi/2)")
    e_b = (math.pi / 2.0) / (math.pi / 2.0 - alpha)
    # E_d = (R + b/2) / (R - b/2) with 1/R = 2 sin(beta/2) / L, written
    # without R so that beta = 0 (R infinite) gives exactly 1.
    k = e_b * wheel_base_m * math.sin(beta / 2.0) / side_m
    if not abs(k) < 1.0:
        raise ValueError(f"E_d: the Type B error beta = {beta:.4g} rad bends a leg tighter than the wheel base")
    e_d = (1.0 + k) / (1.0 - k)
    radius = math.inf if beta == 0.0 else (side_m / 2.0) / math.sin(beta / 2.0)
    return Borenstein(alpha, beta, radius, e_d, e_b)


def wheel_corrections(e_d: float) -> tuple[float, float]:
    """(c_left, c_right) = (2 / (E_d + 1), 2 / (1 / E_d + 1)): mean diameter kept."""
    return 2.0 / (e_d + 1.0), 2.0 / (1.0 / e_d + 1.0)


def check_plausible(e_d: float, e_b: float, plausible: tuple[float, float] = PLAUSIBLE_RANGE) -> None:
    """Refuses corrections outside ``plausible``: ValueError naming E_d or E_b."""
    low, high = plausible
    for name, value in (("E_d", e_d), ("E_b", e_b)):
        if not (math.isfinite(value) and low <= value <= high):
            raise ValueError(
                f"{name} = {value:.6g} is outside the plausible range {low:g}-{high:g}: "
                "refusing to write it (check the test, the measurements and the frame)"
            )


def _fit_model(target: FloatArray, side_m: float, wheel_base_m: float, start: tuple[float, float],
               max_iterations: int = 50) -> tuple[float, float, float]:
    """Gauss-Newton on (E_d, E_b) so the model's CW, CCW errors match target (4,)."""

    def predict(params: FloatArray) -> FloatArray:
        e_d, e_b = float(params[0]), float(params[1])
        return np.concatenate([model_return_error(d, side_m, wheel_base_m, e_d, e_b) for d in TURN_DIRECTIONS])

    def cost(params: FloatArray) -> float:
        return float(np.sum((predict(params) - target) ** 2))

    params = np.array(start, dtype=np.float64)
    step_h = 1e-6
    tolerance = 1e-10  # on E_d and E_b, both ~1
    converged = False
    for _ in range(max_iterations):
        residual = predict(params) - target
        current = float(np.sum(residual**2))
        jacobian = np.empty((4, 2))
        for j in range(2):
            delta = np.zeros(2)
            delta[j] = step_h
            jacobian[:, j] = (predict(params + delta) - predict(params - delta)) / (2.0 * step_h)
        step, *_ = np.linalg.lstsq(jacobian, -residual, rcond=None)
        if not np.all(np.isfinite(step)):
            break
        # Backtracking: halve the Gauss-Newton step until the parameters stay
        # physical (> 0) and the misfit strictly falls, so large errors (a
        # strongly bent square) converge instead of oscillating.  A step that
        # has shrunk below the tolerance means no better point is left.
        while float(np.max(np.abs(step))) >= tolerance:
            trial = params + step
            if np.all(trial > 0.0) and cost(trial) < current:
                params = trial
                break
            step = step / 2.0
        else:
            converged = True
            break
    if not converged:
        raise ValueError("UMBmark: the model fit did not converge; the errors do not look like a square test")
    residual = predict(params) - target
    return float(params[0]), float(params[1]), float(np.sqrt(np.mean(residual**2)))


@dataclass(frozen=True)
class UmbmarkResult:
    """UMBmark numbers; see the module docstring for signs and units."""

    side_m: float
    wheel_base_m: float              # the believed (nominal * factor) base the test ran with
    method: Method
    centroid_cw_m: tuple[float, float]
    centroid_ccw_m: tuple[float, float]
    r_cw_m: float
    r_ccw_m: float
    e_max_syst_m: float              # max(r_cw, r_ccw)
    alpha_rad: float                 # Type A error (per corner), of the model when fitted
    beta_rad: float                  # Type B error (per leg), of the model when fitted
    radius_m: float                  # curvature radius of a leg (model: L / beta), inf when beta == 0
    e_d: float                       # D_R / D_L
    e_b: float                       # true base / believed base
    c_left: float                    # 2 / (E_d + 1)
    c_right: float                   # 2 / (1 / E_d + 1)
    wheel_base_factor: float         # = e_b
    fit_residual_m: float            # RMS misfit of the model (0 for "borenstein")
    borenstein: Borenstein           # the paper's first-order values, for comparison

    @property
    def type_a_deg(self) -> float:
        return math.degrees(self.alpha_rad)

    @property
    def type_b_deg(self) -> float:
        return math.degrees(self.beta_rad)


def analyse(
    errors_cw: ArrayLike,
    errors_ccw: ArrayLike,
    side_m: float,
    wheel_base_m: float,
    *,
    method: Method = "model",
    plausible: tuple[float, float] | None = PLAUSIBLE_RANGE,
) -> UmbmarkResult:
    """UMBmark analysis of the return errors (true - odometry) of the CW and CCW runs.

    ``wheel_base_m`` is the base the odometry used during the test.  With
    ``method="model"`` E_d and E_b are fitted to both centroids with the exact
    kinematic model (start: Borenstein's closed form); ``"borenstein"`` returns
    the paper's closed form.  Corrections outside ``plausible`` (default
    0.9-1.1) raise ValueError naming E_d or E_b, and so does a model fit that
    leaves more than 0.1 * E_max,syst + 0.01 m unexplained; ``plausible=None``
    skips both checks.
    """
    if method not in ("model", "borenstein"):
        raise ValueError(f"method must be 'model' or 'borenstein', got {method!r}")
    for name, value in (("side_m", side_m), ("wheel_base_m", wheel_base_m)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    c_cw, c_ccw = centroids(errors_cw, errors_ccw)
    first = borenstein(c_cw, c_ccw, side_m, wheel_base_m)
    if method == "borenstein":
        e_d, e_b, residual = first.e_d, first.e_b, 0.0
        alpha, beta, radius = first.alpha_rad, first.beta_rad, first.radius_m
    else:
        start = (min(max(first.e_d, 0.5), 2.0), min(max(first.e_b, 0.5), 2.0))
        e_d, e_b, residual = _fit_model(np.concatenate([c_cw, c_ccw]), side_m, wheel_base_m, start)
        # The model's own Type A and B angles: the turn deficit per corner and
        # the heading change over a believed-straight leg.
        alpha = (math.pi / 2.0) * (1.0 - 1.0 / e_b)
        k_left, k_right = wheel_radius_ratios(e_d)
        beta = (k_right - k_left) * side_m / (e_b * wheel_base_m)
        radius = math.inf if beta == 0.0 else side_m / beta
    r_cw, r_ccw = float(np.hypot(*c_cw)), float(np.hypot(*c_ccw))
    if plausible is not None:
        check_plausible(e_d, e_b, plausible)
        misfit_limit = MISFIT_RELATIVE * max(r_cw, r_ccw) + MISFIT_FLOOR_M
        if residual > misfit_limit:
            raise ValueError(
                f"UMBmark: the square-test model leaves {residual:.4f} m unexplained (limit "
                f"{misfit_limit:.4f} m): these errors do not come from wheel diameters and base "
                "alone (check the measurements, the frame and the signs); refusing the corrections"
            )
    c_left, c_right = wheel_corrections(e_d)
    return UmbmarkResult(
        side_m=side_m,
        wheel_base_m=wheel_base_m,
        method=method,
        centroid_cw_m=(float(c_cw[0]), float(c_cw[1])),
        centroid_ccw_m=(float(c_ccw[0]), float(c_ccw[1])),
        r_cw_m=r_cw,
        r_ccw_m=r_ccw,
        e_max_syst_m=max(r_cw, r_ccw),
        alpha_rad=alpha,
        beta_rad=beta,
        radius_m=radius,
        e_d=e_d,
        e_b=e_b,
        c_left=c_left,
        c_right=c_right,
        wheel_base_factor=e_b,
        fit_residual_m=residual,
        borenstein=first,
    )


def updated_factors(result: UmbmarkResult, previous: RadiusAndBaseFactors = RadiusAndBaseFactors(),
                    distance_scale: float = 1.0) -> RadiusAndBaseFactors:
    """The odometry factors to write after a test run with ``previous`` factors.

    UMBmark measures the robot relative to what its odometry believed, so the
    corrections compose by multiplication; ``distance_scale`` (from a straight
    run, :func:`distance_scale`) scales both wheels.  Pass 1.0 when the scale
    was already in ``previous`` during the test.
    """
    if not (math.isfinite(distance_scale) and distance_scale > 0.0):
        raise ValueError(f"distance_scale must be a positive finite number, got {distance_scale!r}")
    return RadiusAndBaseFactors(
        left_radius_factor=previous.left_radius_factor * result.c_left * distance_scale,
        right_radius_factor=previous.right_radius_factor * result.c_right * distance_scale,
        wheel_base_factor=previous.wheel_base_factor * result.e_b,
    )


# --------------------------------------------------------------------------- distance scale


def distance_scale(true_distance_m: ArrayLike, odometry_distance_m: ArrayLike,
                   plausible: tuple[float, float] | None = PLAUSIBLE_RANGE) -> float:
    """Uniform wheel-radius scale from straight runs: true = scale * odometry.

    Least squares through the origin over the runs, sum(t * o) / sum(o^2); the
    factor multiplies both wheel-radius factors.  Refused (ValueError) when a
    distance is not finite, the odometry distances are all zero, or the scale
    falls outside ``plausible``.
    """
    true_m = np.atleast_1d(np.asarray(true_distance_m, dtype=np.float64))
    odometry_m = np.atleast_1d(np.asarray(odometry_distance_m, dtype=np.float64))
    if true_m.shape != odometry_m.shape or true_m.ndim != 1 or true_m.size == 0:
        raise ValueError(f"distance arrays must be 1-D and of equal length, got {true_m.shape} and {odometry_m.shape}")
    if not (np.all(np.isfinite(true_m)) and np.all(np.isfinite(odometry_m))):
        raise ValueError("distance_scale: a distance is not finite")
    denominator = float(np.dot(odometry_m, odometry_m))
    if denominator == 0.0:
        raise ValueError("distance_scale: the odometry distances are all zero")
    scale = float(np.dot(true_m, odometry_m)) / denominator
    if plausible is not None:
        low, high = plausible
        if not low <= scale <= high:
            raise ValueError(f"distance scale = {scale:.6g} is outside the plausible range {low:g}-{high:g}")
    return scale


# --------------------------------------------------------------------------- measured file


@dataclass(frozen=True)
class MeasuredPositions:
    """True end positions measured on a real robot, (runs, 2) per direction, by run."""

    cw: FloatArray
    ccw: FloatArray


def read_measured_positions(path: str | PathLike[str], runs: int = 5) -> MeasuredPositions:
    """Reads the ``--measured FILE`` CSV (format in docs/umbmark.md).

    Header ``direction,run,x_m,y_m``, then one row per run: ``cw`` or ``ccw``,
    the run number 1..runs, and the true end position in metres in the start
    frame (x along the start heading, y to its left).  Blank lines and lines
    starting with ``#`` are skipped.  Any fault raises ValueError naming the
    file and the line.
    """
    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    file = Path(path)
    rows: dict[Direction, dict[int, tuple[int, tuple[float, float]]]] = {"cw": {}, "ccw": {}}
    header_seen = False
    try:
        raw = file.read_bytes()
    except OSError as error:
        raise ValueError(f"{file}: cannot be read ({error.strerror})") from None
    # utf-8-sig: a spreadsheet's "CSV UTF-8" export starts with a byte-order mark.
    text_all = decode_utf8(file, raw[3:] if raw.startswith(b"\xef\xbb\xbf") else raw)
    for line_number, line in enumerate(text_all.splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        where = f"{file}: line {line_number} ({text!r})"
        fields = [field.strip() for field in next(csv.reader([text]))]
        if not header_seen:
            if tuple(field.lower() for field in fields) != MEASURED_HEADER:
                raise ValueError(f"{where}: expected the header {','.join(MEASURED_HEADER)}")
            header_seen = True
            continue
        if len(fields) != len(MEASURED_HEADER):
            raise ValueError(f"{where}: expected 4 fields direction,run,x_m,y_m, got {len(fields)}")
        direction = fields[0].lower()
        if direction not in TURN_DIRECTIONS:
            raise ValueError(f"{where}: direction must be cw or ccw, got {fields[0]!r}")
        try:
            run = int(fields[1])
        except ValueError:
            raise ValueError(f"{where}: run must be an integer, got {fields[1]!r}") from None
        if not 1 <= run <= runs:
            raise ValueError(f"{where}: run must be 1..{runs}, got {run}")
        xy = []
        for name, field in zip(MEASURED_HEADER[2:], fields[2:]):
            try:
                value = float(field)
            except ValueError:
                raise ValueError(f"{where}: {name} must be a number in metres, got {field!r}") from None
            if not math.isfinite(value):
                raise ValueError(f"{where}: {name} must be finite, got {field!r}")
            xy.append(value)
        seen = rows[direction]  # type: ignore[index]
        if run in seen:
            raise ValueError(f"{where}: {direction} run {run} repeats line {seen[run][0]}")
        seen[run] = (line_number, (xy[0], xy[1]))
    if not header_seen:
        raise ValueError(f"{file}: no header line {','.join(MEASURED_HEADER)}")
    arrays = {}
    for direction in TURN_DIRECTIONS:
        seen = rows[direction]
        missing = [run for run in range(1, runs + 1) if run not in seen]
        if missing:
            raise ValueError(
                f"{file}: {direction} has {len(seen)} runs, expected {runs} "
                f"(missing run {', '.join(map(str, missing))})"
            )
        arrays[direction] = np.array([seen[run][1] for run in range(1, runs + 1)], dtype=np.float64)
    return MeasuredPositions(cw=arrays["cw"], ccw=arrays["ccw"])


__all__ = [
    "TURN_DIRECTIONS",
    "MEASURED_HEADER",
    "MISFIT_FLOOR_M",
    "MISFIT_RELATIVE",
    "PLAUSIBLE_RANGE",
    "Borenstein",
    "MeasuredPositions",
    "RadiusAndBaseFactors",
    "SquareRun",
    "UmbmarkResult",
    "analyse",
    "borenstein",
    "centroids",
    "check_plausible",
    "distance_scale",
    "e_max_syst",
    "model_return_error",
    "read_measured_positions",
    "return_errors",
    "square_run",
    "updated_factors",
    "wheel_corrections",
    "wheel_radius_ratios",
]
