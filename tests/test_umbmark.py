"""Tests of the UMBmark analysis (src/botlab/umbmark.py).

The robot the analysis is tested on is simulated here by an independent fine
integration of wheel kinematics (`fine_square`), not by the module's own
closed-form model; the sign conventions are checked against polygon geometry
and first-order expansions written out in the comments.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from botlab.experiments.umbmark import analysis as umbmark
from botlab.experiments.umbmark.analysis import (
    RadiusAndBaseFactors,
    analyse,
    centroids,
    distance_scale,
    e_max_syst,
    read_measured_positions,
    return_errors,
    square_run,
    updated_factors,
)

B = 0.15  # MBot wheel base, m


# --------------------------------------------------------------------------- an independent robot


def fine_square(direction: str, side_m: float, base_m: float, *, e_d: float = 1.0, e_b: float = 1.0,
                scale: float = 1.0, factors: RadiusAndBaseFactors = RadiusAndBaseFactors(),
                substeps: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """(true end xy, odometry end xy) of one square, by fine midpoint integration.

    Wheel radii: D_R / D_L = e_d with mean `scale` times nominal; true base
    e_b * base_m.  The odometry believes radius factors and base factor
    `factors`.  For each segment the wheel arcs are solved so that the
    odometry believes exactly the ideal leg (side_m, 0) or turn (0, +-pi/2):
        [f_L/2, f_R/2; -f_L/b', f_R/b'] [a_L, a_R] = [dd, dtheta].
    The segment is cut into `substeps` equal pieces and integrated with the
    midpoint rule in both the true and the believed frame.
    """
    r_left, r_right = scale * 2.0 / (e_d + 1.0), scale * 2.0 * e_d / (e_d + 1.0)
    f_l, f_r, f_b = factors.left_radius_factor, factors.right_radius_factor, factors.wheel_base_factor
    believed_base, true_base = f_b * base_m, e_b * base_m
    sense = 1.0 if direction == "ccw" else -1.0
    matrix = np.array([[f_l / 2.0, f_r / 2.0], [-f_l / believed_base, f_r / believed_base]])
    segments = [(side_m, 0.0), (0.0, sense * math.pi / 2.0)] * 4
    poses = {"true": np.zeros(3), "odometry": np.zeros(3)}
    for dd, dtheta in segments:
        a_left, a_right = np.linalg.solve(matrix, [dd, dtheta])
        for frame, (k_l, k_r, base) in {
            "true": (r_left, r_right, true_base),
            "odometry": (f_l, f_r, believed_base),
        }.items():
            s_l, s_r = k_l * a_left / substeps, k_r * a_right / substeps
            step_d, step_theta = (s_l + s_r) / 2.0, (s_r - s_l) / base
            x, y, theta = poses[frame]
            headings = theta + step_theta * (np.arange(substeps) + 0.5)  # midpoints
            poses[frame] = np.array([x + step_d * np.cos(headings).sum(),
                                     y + step_d * np.sin(headings).sum(),
                                     theta + step_theta * substeps])
    return poses["true"][:2], poses["odometry"][:2]


def fine_errors(direction: str, side_m: float, runs: int = 5, noise_m: float = 0.0,
                rng: np.random.Generator | None = None, **robot) -> np.ndarray:
    """Return errors (true - odometry) of `runs` identical runs plus optional noise."""
    true_xy, odometry_xy = fine_square(direction, side_m, B, **robot)
    errors = return_errors(np.tile(true_xy, (runs, 1)), np.tile(odometry_xy, (runs, 1)))
    if noise_m > 0.0:
        assert rng is not None
        errors = errors + rng.normal(0.0, noise_m, errors.shape)
    return errors


# --------------------------------------------------------------------------- basic arithmetic


def test_return_errors_are_true_minus_odometry():
    errors = return_errors([[1.0, 2.0], [0.5, -0.5]], [[0.25, 2.5], [0.5, 0.0]])
    np.testing.assert_array_equal(errors, [[0.75, -0.5], [0.0, -0.5]])


def test_return_errors_refuse_mismatched_or_bad_input():
    with pytest.raises(ValueError, match="2 runs"):
        return_errors([[0.0, 0.0], [1.0, 1.0]], [[0.0, 0.0]])
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        return_errors([[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="row 1 is not finite"):
        return_errors([[0.0, 0.0], [math.nan, 0.0]], [[0.0, 0.0], [0.0, 0.0]])


def test_centroids_and_e_max_syst():
    # CW centroid (0.3, -0.4) -> r = 0.5; CCW (0.1, 0.1) -> r = 0.1414.
    cw = [[0.2, -0.3], [0.4, -0.5]]
    ccw = [[0.0, 0.2], [0.2, 0.0]]
    c_cw, c_ccw = centroids(cw, ccw)
    np.testing.assert_allclose(c_cw, [0.3, -0.4])
    np.testing.assert_allclose(c_ccw, [0.1, 0.1])
    assert e_max_syst(cw, ccw) == pytest.approx(0.5)


@pytest.mark.parametrize("r_left, r_right, e_b", [(1.003, 0.997, 1.0), (0.996, 1.004, 1.02), (1.001, 0.999, 0.985)])
def test_wheel_corrections_are_the_true_wheels_and_close_the_square(r_left, r_right, e_b):
    # A robot built with true wheel radii r_left, r_right (over nominal, mean 1: the
    # distance scale is calibrated) and base e_b.  Its diameter ratio is
    # E_d = r_right / r_left; the corrections for it must be the radii themselves
    # (the known answer of the construction), and with them and E_b its odometry
    # must follow the truth around both squares: the fine integration, which knows
    # nothing of the module's formulas, returns to where the odometry believes.
    e_d = r_right / r_left
    c_left, c_right = umbmark.wheel_corrections(e_d)
    assert (c_left, c_right) == (pytest.approx(r_left, rel=1e-12), pytest.approx(r_right, rel=1e-12))
    factors = RadiusAndBaseFactors(c_left, c_right, e_b)
    for direction in ("cw", "ccw"):
        np.testing.assert_allclose(fine_errors(direction, 4.0, runs=1, e_d=e_d, e_b=e_b, factors=factors),
                                   [[0.0, 0.0]], atol=1e-9)
        # and without them it does not (a 0.2-0.4 % ratio error bends 4 m legs by metres)
        assert np.hypot(*fine_errors(direction, 4.0, runs=1, e_d=e_d, e_b=e_b)[0]) > 0.1


@pytest.mark.parametrize("e_d, e_b", [(1.0005, 1.002), (0.9995, 0.997), (1.001, 1.0)])
def test_borenstein_closed_form_on_a_simulated_wide_robot(e_d, e_b):
    # Borenstein's own setting, where the first-order formulas are meant to hold: a
    # 0.5 m base, small errors, a 4 m square; the robot simulated by fine integration.
    # Expected values from the robot's construction, not from the formulas:
    #  - Type A: each true turn is (pi/2) / E_b, alpha = (pi/2)(1 - 1/E_b) short;
    #  - Type B: a believed-straight leg is an arc of radius R = (b_true/2)(r_R + r_L)/(r_R - r_L)
    #    (the centre of rotation of a differential drive), and its heading change is
    #    L / R = (r_R - r_L) L / b_true, which is the paper's beta.
    # Measured errors of the closed form here: E_d 6e-6, E_b 6e-5, R and beta 1.2 %;
    # bounds 2e-5 (3x), 1.5e-4 (2.4x), 3 % (2.5x).
    base, side = 0.5, 4.0
    end = {d: np.subtract(*fine_square(d, side, base, e_d=e_d, e_b=e_b)) for d in ("cw", "ccw")}
    first = umbmark.borenstein(end["cw"], end["ccw"], side, base)
    r_left, r_right = 2.0 / (e_d + 1.0), 2.0 * e_d / (e_d + 1.0)
    true_base = e_b * base
    assert first.e_d == pytest.approx(e_d, abs=2e-5)
    assert first.e_b == pytest.approx(e_b, abs=1.5e-4)
    assert first.alpha_rad == pytest.approx((math.pi / 2) * (1 - 1 / e_b), abs=1e-4)
    leg_turn = (r_right - r_left) * side / true_base
    assert first.beta_rad == pytest.approx(leg_turn, rel=0.03)
    assert first.radius_m == pytest.approx((true_base / 2) * (r_right + r_left) / (r_right - r_left), rel=0.03)


def test_borenstein_without_type_b_has_infinite_radius_and_unit_ratio():
    first = umbmark.borenstein([-0.1, 0.0], [-0.1, 0.0], 4.0, 0.15)
    assert first.beta_rad == 0.0
    assert first.radius_m == math.inf
    assert first.e_d == 1.0


# --------------------------------------------------------------------------- the model against an independent robot


@pytest.mark.parametrize("direction", ["cw", "ccw"])
@pytest.mark.parametrize(
    "robot",
    [
        dict(e_d=1.005, e_b=1.02),
        dict(e_d=0.992, e_b=0.985),
        dict(e_d=1.01, e_b=1.03, scale=1.004),
        dict(e_d=1.003, e_b=1.01, factors=RadiusAndBaseFactors(0.998, 1.001, 1.015)),
    ],
)
def test_closed_form_model_matches_fine_integration(direction, robot):
    # Midpoint integration of 2000 substeps per segment: the error of an arc
    # of heading change phi in n steps is about L phi^2 / (24 n^2) < 1e-9 m.
    true_xy, odometry_xy = fine_square(direction, 4.0, B, **robot)
    run = square_run(direction, 4.0, B, **robot)
    np.testing.assert_allclose(run.true_xy_m, true_xy, atol=1e-8)
    np.testing.assert_allclose(run.odometry_xy_m, odometry_xy, atol=1e-9)
    # The odometry believes the ideal square: back at the origin, turned +-2 pi.
    np.testing.assert_allclose(run.odometry_xy_m, [0.0, 0.0], atol=1e-12)
    assert run.odometry_heading_rad == pytest.approx(2 * math.pi if direction == "ccw" else -2 * math.pi)


def test_ideal_robot_closes_the_square():
    for direction in ("cw", "ccw"):
        run = square_run(direction, 4.0, B)
        np.testing.assert_allclose(run.true_xy_m, [0.0, 0.0], atol=1e-12)


# --------------------------------------------------------------------------- sign conventions


@pytest.mark.parametrize("e_b", [1.01, 0.98])
def test_type_a_alone_matches_polygon_geometry_and_mirrors_about_x(e_b):
    # Base error only: legs straight, every turn true 90 deg / E_b, so the
    # end point is L * sum_k (cos k g, sin k g), k = 0..3, with g = +-(pi/2)/E_b.
    side = 4.0
    for direction, sense in (("ccw", 1.0), ("cw", -1.0)):
        gamma = sense * (math.pi / 2.0) / e_b
        expected = side * np.array([sum(math.cos(k * gamma) for k in range(4)),
                                    sum(math.sin(k * gamma) for k in range(4))])
        np.testing.assert_allclose(fine_errors(direction, side, e_b=e_b)[0], expected, atol=1e-8)
    # Mirror images about the x axis: same x, opposite y.  First order with
    # alpha = (pi/2)(1 - 1/E_b): CCW (-2 L alpha, +2 L alpha), CW (-2 L alpha, -2 L alpha).
    cw, ccw = fine_errors("cw", side, e_b=e_b)[0], fine_errors("ccw", side, e_b=e_b)[0]
    assert cw[0] == pytest.approx(ccw[0], abs=1e-9)
    assert cw[1] == pytest.approx(-ccw[1], abs=1e-9)
    alpha = (math.pi / 2.0) * (1.0 - 1.0 / e_b)
    assert ccw[0] == pytest.approx(-2 * side * alpha, rel=0.1)
    assert ccw[1] == pytest.approx(2 * side * alpha, rel=0.1)
    # An under-turning robot (E_b > 1) ends behind the start (x < 0).
    assert (ccw[0] < 0) == (e_b > 1)


@pytest.mark.parametrize("e_d", [1.001, 0.999])
def test_type_b_alone_lands_on_the_same_side_for_both_directions(e_d):
    # Diameter error only: each believed-straight leg bends by
    # beta = (k_R - k_L) L / b (left for E_d > 1), here 0.0067 rad.  First
    # order: CCW (+2 L beta, -2 L beta), CW (-2 L beta, -2 L beta): opposite
    # x, the same y, below the x axis when the right wheel is larger.
    side = 1.0
    k_left, k_right = 2.0 / (e_d + 1.0), 2.0 * e_d / (e_d + 1.0)
    beta = (k_right - k_left) * side / B
    cw, ccw = fine_errors("cw", side, e_d=e_d)[0], fine_errors("ccw", side, e_d=e_d)[0]
    assert cw[1] == pytest.approx(ccw[1], rel=0.15)
    assert (cw[1] < 0) == (e_d > 1)
    assert cw[0] == pytest.approx(-ccw[0], rel=0.15)
    assert ccw[0] == pytest.approx(2 * side * beta, rel=0.15)
    assert ccw[1] == pytest.approx(-2 * side * beta, rel=0.15)


@pytest.mark.parametrize("e_d, e_b", [(1.001, 1.0), (1.0, 1.004), (0.999, 0.996), (1.0008, 0.997)])
def test_paper_formulas_hold_in_this_frame_for_small_errors(e_d, e_b):
    # For small errors the paper's alpha = (x_cw + x_ccw) / (-4L) and
    # beta = (x_cw - x_ccw) / (-4L) recover the injected angles with the
    # signs of the module docstring: alpha = (pi/2)(1 - 1/E_b) (> 0 for an
    # under-turn), beta = (k_R - k_L) L / (E_b b) (> 0 for a left bend).
    side = 1.0
    c_cw, c_ccw = centroids(fine_errors("cw", side, e_d=e_d, e_b=e_b),
                            fine_errors("ccw", side, e_d=e_d, e_b=e_b))
    first = umbmark.borenstein(c_cw, c_ccw, side, B)
    alpha = (math.pi / 2.0) * (1.0 - 1.0 / e_b)
    beta = (2.0 * (e_d - 1.0) / (e_d + 1.0)) * side / (e_b * B)
    assert first.alpha_rad == pytest.approx(alpha, abs=0.03 * abs(alpha) + 0.02 * abs(beta) + 1e-9)
    assert first.beta_rad == pytest.approx(beta, abs=0.03 * abs(beta) + 0.02 * abs(alpha) + 1e-9)
    assert first.e_d == pytest.approx(e_d, abs=1e-4)
    assert first.e_b == pytest.approx(e_b, abs=2e-4)


# --------------------------------------------------------------------------- the targets


TARGETS = [(e_d, e_b) for e_d in (1.002, 1.005, 1.01, 0.998, 0.99) for e_b in (1.01, 1.03, 0.97)]


@pytest.mark.parametrize("side", [4.0, 1.0])
@pytest.mark.parametrize("e_d, e_b", TARGETS)
def test_analysis_recovers_injected_errors_within_the_targets(side, e_d, e_b):
    # Issue 6: E_d within 0.1 %, E_b within 0.5 %, on diameter-ratio errors
    # of 0.2-1 % and base errors of 1-3 %, both signs.  With 3 mm of run-to-run
    # noise (seeded) on a robot the analysis has not seen (fine integration).
    rng = np.random.default_rng(6)
    errors_cw = fine_errors("cw", side, noise_m=0.003, rng=rng, e_d=e_d, e_b=e_b)
    errors_ccw = fine_errors("ccw", side, noise_m=0.003, rng=rng, e_d=e_d, e_b=e_b)
    result = analyse(errors_cw, errors_ccw, side_m=side, wheel_base_m=B)
    assert result.e_d == pytest.approx(e_d, rel=1e-3)
    assert result.e_b == pytest.approx(e_b, rel=5e-3)
    assert result.c_right / result.c_left == pytest.approx(result.e_d)
    assert result.wheel_base_factor == result.e_b
    assert result.e_max_syst_m == pytest.approx(max(result.r_cw_m, result.r_ccw_m))


def test_fit_converges_on_many_noisy_sessions():
    # 150 sessions with 5 mm of tape-measure noise per run on a 1 m square
    # (regression: a noisy minimum once made the fit spin without converging).
    # The sessions' noise-free end points come from the independent fine integration,
    # not from the module's own model (which the fit inverts).
    # The spread is what docs/umbmark.md quotes: E_d ~0.01 %, E_b ~0.04 %; measured
    # 0.0083 % and 0.033 %; bounds 0.012 % (1.2x the documented, 1.45x the measured)
    # and 0.05 % (1.25x, 1.5x).  Every session within the 0.1 % and 0.5 %
    # (worst measured 0.027 %, 0.106 %).
    rng = np.random.default_rng(2024)
    base = {d: fine_errors(d, 1.0, e_d=1.004, e_b=1.015) for d in ("cw", "ccw")}
    e_d, e_b = [], []
    for _ in range(150):
        result = analyse(base["cw"] + rng.normal(0.0, 0.005, (5, 2)),
                         base["ccw"] + rng.normal(0.0, 0.005, (5, 2)), 1.0, B)
        e_d.append(result.e_d / 1.004 - 1.0)
        e_b.append(result.e_b / 1.015 - 1.0)
    assert np.std(e_d) < 1.2e-4
    assert np.std(e_b) < 5e-4
    assert max(np.abs(e_d)) < 1e-3 and max(np.abs(e_b)) < 5e-3
    # unbiased
    assert abs(np.mean(e_d)) < 3 * np.std(e_d) / math.sqrt(150) + 1e-6
    assert abs(np.mean(e_b)) < 3 * np.std(e_b) / math.sqrt(150) + 1e-5


def test_analysis_without_noise_is_exact():
    errors_cw = fine_errors("cw", 4.0, e_d=1.005, e_b=1.02)
    errors_ccw = fine_errors("ccw", 4.0, e_d=1.005, e_b=1.02)
    result = analyse(errors_cw, errors_ccw, side_m=4.0, wheel_base_m=B)
    assert result.e_d == pytest.approx(1.005, rel=1e-8)
    assert result.e_b == pytest.approx(1.02, rel=1e-8)
    assert result.fit_residual_m < 1e-7
    # The model's Type A and B angles: alpha = (pi/2)(1 - 1/1.02) = 0.0308 rad,
    # beta = (2 * 0.005 / 2.005) * 4 / (1.02 * 0.15) = 0.1304 rad.
    assert result.alpha_rad == pytest.approx((math.pi / 2) * (1 - 1 / 1.02), rel=1e-6)
    assert result.beta_rad == pytest.approx((0.01 / 2.005) * 4.0 / (1.02 * B), rel=1e-6)
    assert result.type_a_deg == pytest.approx(math.degrees(result.alpha_rad))


def test_first_order_closed_form_is_not_enough_on_an_mbot():
    # Why analyse() fits the model: on a 4 m square with a 0.15 m base, a
    # 1 % diameter error bends each leg by beta = 0.0995 * 4 / 0.15 / 10 = 0.27
    # rad, and the paper's first-order E_b misses 1.03 by more than 0.5 %.
    errors_cw = fine_errors("cw", 4.0, e_d=1.01, e_b=1.03)
    errors_ccw = fine_errors("ccw", 4.0, e_d=1.01, e_b=1.03)
    paper = analyse(errors_cw, errors_ccw, 4.0, B, method="borenstein")
    assert paper.method == "borenstein"
    assert abs(paper.e_b / 1.03 - 1.0) > 5e-3
    assert paper.e_b == paper.borenstein.e_b
    assert paper.fit_residual_m == 0.0


@pytest.mark.parametrize("e_d, e_b", [(1.005, 1.02), (0.992, 0.975), (1.01, 1.03), (1.002, 0.99)])
def test_corrections_cut_e_max_syst_more_than_tenfold(e_d, e_b):
    # Before: the robot with the injected errors and nominal odometry.  After:
    # the same robot, its odometry with the updated factors.  Both with 3 mm
    # of run-to-run noise; Borenstein reports 10-22x on real robots.
    rng = np.random.default_rng(1996)
    before_cw = fine_errors("cw", 4.0, noise_m=0.003, rng=rng, e_d=e_d, e_b=e_b)
    before_ccw = fine_errors("ccw", 4.0, noise_m=0.003, rng=rng, e_d=e_d, e_b=e_b)
    result = analyse(before_cw, before_ccw, 4.0, B)
    factors = updated_factors(result)
    after_cw = fine_errors("cw", 4.0, noise_m=0.003, rng=rng, e_d=e_d, e_b=e_b, factors=factors)
    after_ccw = fine_errors("ccw", 4.0, noise_m=0.003, rng=rng, e_d=e_d, e_b=e_b, factors=factors)
    before, after = e_max_syst(before_cw, before_ccw), e_max_syst(after_cw, after_ccw)
    assert before > 0.1
    assert after < before / 10.0


def test_a_second_pass_composes_with_the_first():
    # After a crude first correction the test runs with factors != 1; its
    # result, composed by multiplication, must give the true wheels:
    # right / left factor = E_d, base factor = E_b.
    # The mean of the believed radii must be the true mean (the distance
    # scale is calibrated first), so the first factors average 1.
    first = RadiusAndBaseFactors(0.999, 1.001, 1.01)
    errors_cw = fine_errors("cw", 4.0, e_d=1.005, e_b=1.02, factors=first)
    errors_ccw = fine_errors("ccw", 4.0, e_d=1.005, e_b=1.02, factors=first)
    believed_base = first.wheel_base_factor * B
    result = analyse(errors_cw, errors_ccw, 4.0, believed_base)
    factors = updated_factors(result, previous=first)
    assert factors.right_radius_factor / factors.left_radius_factor == pytest.approx(1.005, rel=1e-4)
    assert factors.wheel_base_factor == pytest.approx(1.02, rel=1e-4)


def test_uniform_scale_error_looks_like_a_base_error():
    # Scale 1.01 on both wheels and nothing else: every turn is 1.01 x too
    # large, exactly what E_b = 1 / 1.01 does, so UMBmark alone would put the
    # scale into the base (and leave distances 1 % off).  Calibrated first on
    # a straight run, the scale goes into both radius factors and UMBmark
    # then finds E_b = 1.
    errors_cw = fine_errors("cw", 4.0, scale=1.01)
    errors_ccw = fine_errors("ccw", 4.0, scale=1.01)
    blind = analyse(errors_cw, errors_ccw, 4.0, B)
    assert blind.e_b == pytest.approx(1.0 / 1.01, rel=1e-4)
    assert blind.e_d == pytest.approx(1.0, abs=1e-6)
    # Straight runs of 1, 2, 3 m by odometry are 1.01, 2.02, 3.03 m true.
    scale = distance_scale([1.01, 2.02, 3.03], [1.0, 2.0, 3.0])
    assert scale == pytest.approx(1.01)
    calibrated = RadiusAndBaseFactors(scale, scale, 1.0)
    errors_cw = fine_errors("cw", 4.0, scale=1.01, factors=calibrated)
    errors_ccw = fine_errors("ccw", 4.0, scale=1.01, factors=calibrated)
    result = analyse(errors_cw, errors_ccw, 4.0, B)
    assert result.e_b == pytest.approx(1.0, abs=1e-6)
    assert result.e_d == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("scale, e_d, e_b", [(1.02, 1.004, 1.01), (0.985, 0.994, 0.98)])
def test_the_procedure_ends_with_the_true_wheels_relative_to_nominal(scale, e_d, e_b):
    # The whole procedure of docs/umbmark.md on a robot whose true wheels are known:
    # radii scale * 2/(1 + E_d) and scale * 2 E_d/(1 + E_d) of nominal (ratio E_d,
    # mean scale), base E_b.  The distance scale first (straight runs: the odometry's
    # mean wheel arc is 1/scale of the true one), the squares with it, then the
    # composition: the factors must be the true wheels over nominal.
    r_left, r_right = scale * 2.0 / (1.0 + e_d), scale * 2.0 * e_d / (1.0 + e_d)
    measured_scale = distance_scale([scale * d for d in (1.0, 2.0, 3.0)], [1.0, 2.0, 3.0])
    assert measured_scale == pytest.approx(scale, rel=1e-12)
    during = RadiusAndBaseFactors(measured_scale, measured_scale, 1.0)
    robot = dict(e_d=e_d, e_b=e_b, scale=scale, factors=during)
    result = analyse(fine_errors("cw", 4.0, **robot), fine_errors("ccw", 4.0, **robot), 4.0, B)
    factors = updated_factors(result, previous=during)
    assert factors.left_radius_factor == pytest.approx(r_left, rel=1e-7)
    assert factors.right_radius_factor == pytest.approx(r_right, rel=1e-7)
    assert factors.wheel_base_factor == pytest.approx(e_b, rel=1e-7)
    # The scale given to updated_factors instead of in the test's factors: both wheels
    # by it, the base untouched (E_b measured with the scale in place above).
    moved = updated_factors(result, previous=RadiusAndBaseFactors(1.0, 1.0, 1.0), distance_scale=measured_scale)
    assert (moved.left_radius_factor, moved.right_radius_factor, moved.wheel_base_factor) == (
        pytest.approx(r_left, rel=1e-7), pytest.approx(r_right, rel=1e-7), pytest.approx(e_b, rel=1e-7))
    with pytest.raises(ValueError, match="distance_scale"):
        updated_factors(result, distance_scale=0.0)


# --------------------------------------------------------------------------- refusals


def test_implausible_corrections_are_refused_naming_which():
    # E_d = 1.15 (outside 0.9-1.1) with a plausible base, on a 0.25 m square
    # so that a leg bends by a moderate 0.23 rad: refused naming E_d.
    errors_cw = fine_errors("cw", 0.25, e_d=1.15, e_b=1.0)
    errors_ccw = fine_errors("ccw", 0.25, e_d=1.15, e_b=1.0)
    with pytest.raises(ValueError, match=r"E_d = 1\.15 is outside the plausible range 0\.9-1\.1"):
        analyse(errors_cw, errors_ccw, 0.25, B)
    # With the check off the numbers are still computed (for a report).
    assert analyse(errors_cw, errors_ccw, 0.25, B, plausible=None).e_d == pytest.approx(1.15, rel=1e-6)
    errors_cw = fine_errors("cw", 1.0, e_d=1.0, e_b=1.2)
    errors_ccw = fine_errors("ccw", 1.0, e_d=1.0, e_b=1.2)
    with pytest.raises(ValueError, match=r"E_b = 1\.2 is outside"):
        analyse(errors_cw, errors_ccw, 1.0, B)


def test_errors_the_model_cannot_explain_are_refused():
    # CW (-0.05, 0), CCW (+0.05, 0): the x's say beta = 0.1 / 16 rad per leg,
    # which must also put both y's near -2 L beta = -0.05 m; they are 0, so
    # the fit leaves ~0.03 m RMS unexplained, more than 0.1 * 0.05 + 0.01.
    cw, ccw = np.tile([-0.05, 0.0], (5, 1)), np.tile([0.05, 0.0], (5, 1))
    with pytest.raises(ValueError, match="unexplained"):
        analyse(cw, ccw, 4.0, B)
    loose = analyse(cw, ccw, 4.0, B, plausible=None)
    assert loose.fit_residual_m > 0.015


def test_absurd_errors_are_refused_one_way_or_another():
    # A 15 % diameter error on a 4 m square curls every leg by more than a
    # full turn: whatever the fit lands on is refused.
    cw = fine_errors("cw", 4.0, e_d=1.15)
    ccw = fine_errors("ccw", 4.0, e_d=1.15)
    with pytest.raises(ValueError, match="outside the plausible range|unexplained|did not converge"):
        analyse(cw, ccw, 4.0, B)


def test_check_plausible_bounds_are_inclusive():
    umbmark.check_plausible(0.9, 1.1)
    with pytest.raises(ValueError, match="E_b"):
        umbmark.check_plausible(1.0, math.nan)
    with pytest.raises(ValueError, match="E_d"):
        umbmark.check_plausible(0.8999, 1.0)


def test_analyse_refuses_bad_arguments():
    errors = np.zeros((5, 2))
    with pytest.raises(ValueError, match="side_m"):
        analyse(errors, errors, 0.0, B)
    with pytest.raises(ValueError, match="wheel_base_m"):
        analyse(errors, errors, 4.0, -B)
    with pytest.raises(ValueError, match="method"):
        analyse(errors, errors, 4.0, B, method="guess")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="errors_ccw: row 2"):
        analyse(errors, [[0, 0], [0, 0], [math.inf, 0]], 4.0, B)


def test_square_run_refuses_bad_arguments():
    with pytest.raises(ValueError, match="direction"):
        square_run("left", 4.0, B)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="e_d"):
        square_run("cw", 4.0, B, e_d=-1.0)
    with pytest.raises(ValueError, match="wheel_base_factor"):
        square_run("cw", 4.0, B, factors=RadiusAndBaseFactors(1.0, 1.0, math.nan))


def test_distance_scale_least_squares_and_refusals():
    # t = k o through the origin: k = sum(t o) / sum(o^2)
    #   = (0.99 * 1 + 2.01 * 2) / (1 + 4) = 5.01 / 5 = 1.002.
    assert distance_scale([0.99, 2.01], [1.0, 2.0]) == pytest.approx(1.002)
    assert distance_scale(1.5, 1.5) == 1.0
    with pytest.raises(ValueError, match="equal length"):
        distance_scale([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="not finite"):
        distance_scale([math.nan], [1.0])
    with pytest.raises(ValueError, match="all zero"):
        distance_scale([0.0], [0.0])
    with pytest.raises(ValueError, match="outside the plausible range"):
        distance_scale([1.2], [1.0])


# --------------------------------------------------------------------------- measured file


GOOD_FILE = """\
# UMBmark on mbot-105, tape measure, metres in the start frame
direction,run,x_m,y_m
cw,1,-0.101,-0.052
cw,2,-0.098,-0.049
ccw,1,0.061,-0.030

ccw,2,0.058,-0.027
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "measured.csv"
    path.write_text(text, encoding="utf-8")
    return path


def test_measured_file_is_read_by_run(tmp_path):
    measured = read_measured_positions(write(tmp_path, GOOD_FILE), runs=2)
    np.testing.assert_allclose(measured.cw, [[-0.101, -0.052], [-0.098, -0.049]])
    np.testing.assert_allclose(measured.ccw, [[0.061, -0.030], [0.058, -0.027]])


def test_measured_file_from_a_spreadsheet_with_byte_order_mark(tmp_path):
    path = tmp_path / "measured.csv"
    path.write_bytes("\ufeffdirection,run,x_m,y_m\r\ncw,1,0.5,0.25\r\nccw,1,-0.5,0.125\r\n".encode())
    measured = read_measured_positions(path, runs=1)
    np.testing.assert_array_equal(measured.cw, [[0.5, 0.25]])
    np.testing.assert_array_equal(measured.ccw, [[-0.5, 0.125]])


def test_measured_file_rows_in_any_order_and_case(tmp_path):
    text = "Direction, Run, X_m, Y_m\nCCW,2,1,2\ncw,2,5,6\nccw,1,3,4\nCW,1,7,8\n"
    measured = read_measured_positions(write(tmp_path, text), runs=2)
    np.testing.assert_array_equal(measured.cw, [[7, 8], [5, 6]])
    np.testing.assert_array_equal(measured.ccw, [[3, 4], [1, 2]])


@pytest.mark.parametrize(
    "bad_row, message",
    [
        ("cw,2,-0.098", r"line 4 \('cw,2,-0\.098'\): expected 4 fields"),
        ("left,2,-0.098,-0.049", r"line 4 .*direction must be cw or ccw"),
        ("cw,two,-0.098,-0.049", r"line 4 .*run must be an integer"),
        ("cw,3,-0.098,-0.049", r"line 4 .*run must be 1\.\.2, got 3"),
        ("cw,2,abc,-0.049", r"line 4 .*x_m must be a number"),
        ("cw,2,-0.098,nan", r"line 4 .*y_m must be finite"),
        ("cw,1,-0.098,-0.049", r"line 4 .*cw run 1 repeats line 3"),
    ],
)
def test_malformed_rows_are_refused_naming_the_line(tmp_path, bad_row, message):
    text = GOOD_FILE.replace("cw,2,-0.098,-0.049", bad_row)
    with pytest.raises(ValueError, match=message):
        read_measured_positions(write(tmp_path, text), runs=2)


def test_wrong_number_of_runs_is_refused(tmp_path):
    # The good file has 2 runs per direction; 5 are expected by default.
    with pytest.raises(ValueError, match=r"cw has 2 runs, expected 5 \(missing run 3, 4, 5\)"):
        read_measured_positions(write(tmp_path, GOOD_FILE))
    text = GOOD_FILE.replace("ccw,2,0.058,-0.027\n", "")
    with pytest.raises(ValueError, match=r"ccw has 1 runs, expected 2 \(missing run 2\)"):
        read_measured_positions(write(tmp_path, text), runs=2)


def test_missing_or_wrong_header_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"line 1 .*expected the header direction,run,x_m,y_m"):
        read_measured_positions(write(tmp_path, "cw,1,0,0\n"), runs=1)
    with pytest.raises(ValueError, match="no header line"):
        read_measured_positions(write(tmp_path, "# nothing\n\n"), runs=1)
    with pytest.raises(ValueError, match="runs must be >= 1"):
        read_measured_positions(write(tmp_path, GOOD_FILE), runs=0)


def test_measured_file_feeds_the_analysis(tmp_path):
    # A real-robot session: the tape-measured ends, odometry ends logged by the
    # robot (here (0, 0)), return errors, analysis.
    true_cw, _ = fine_square("cw", 4.0, B, e_d=1.004, e_b=1.015)
    true_ccw, _ = fine_square("ccw", 4.0, B, e_d=1.004, e_b=1.015)
    rows = ["direction,run,x_m,y_m"]
    rows += [f"cw,{k},{true_cw[0]:.4f},{true_cw[1]:.4f}" for k in range(1, 6)]
    rows += [f"ccw,{k},{true_ccw[0]:.4f},{true_ccw[1]:.4f}" for k in range(1, 6)]
    measured = read_measured_positions(write(tmp_path, "\n".join(rows) + "\n"))
    odometry = np.zeros((5, 2))
    result = analyse(return_errors(measured.cw, odometry), return_errors(measured.ccw, odometry), 4.0, B)
    # 0.1 mm rounding of the measurements: still within the targets.
    assert result.e_d == pytest.approx(1.004, rel=1e-3)
    assert result.e_b == pytest.approx(1.015, rel=5e-3)
