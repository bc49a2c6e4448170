"""What botlab.experiments.umbmark.analysis's results carry, against the robot they were measured on
(issue 9, from the mutation run: the result's geometry fields and the input
checks were not pinned down).  The robot is tests/test_umbmark.py's fine
integration, independent of the module's own model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.experiments.umbmark import analysis as umbmark
from botlab.experiments.umbmark.analysis import analyse, return_errors
from test_umbmark import B, fine_errors


@pytest.mark.parametrize("e_d, e_b", [(1.005, 1.02), (0.992, 0.975)])
def test_the_result_carries_the_test_and_the_legs_curvature(e_d, e_b):
    side = 4.0
    cw, ccw = fine_errors("cw", side, e_d=e_d, e_b=e_b), fine_errors("ccw", side, e_d=e_d, e_b=e_b)
    cw[0] += [0.01, -0.02]      # runs that differ, so the centroid is a real mean
    ccw[4] += [-0.03, 0.005]
    result = analyse(cw, ccw, side, B)
    assert (result.side_m, result.wheel_base_m, result.method) == (side, B, "model")
    np.testing.assert_allclose(result.centroid_cw_m, cw.mean(axis=0), rtol=0, atol=1e-15)
    np.testing.assert_allclose(result.centroid_ccw_m, ccw.mean(axis=0), rtol=0, atol=1e-15)
    # A leg the odometry believes straight is an arc about the drive's instantaneous
    # centre: radius (b_true / 2)(r_R + r_L)/(r_R - r_L) with r_R / r_L = E_d, b_true = E_b b;
    # against the true robot on the unperturbed runs (the fit is exact to ~1e-8 there),
    # and against the reported E_d, E_b on the perturbed ones.
    exact = analyse(fine_errors("cw", side, e_d=e_d, e_b=e_b), fine_errors("ccw", side, e_d=e_d, e_b=e_b), side, B)
    radius = (e_b * B / 2.0) * (e_d + 1.0) / (e_d - 1.0)
    assert exact.radius_m == pytest.approx(radius, rel=1e-6)
    assert exact.beta_rad == pytest.approx(side / radius, rel=1e-6)
    assert exact.type_b_deg == pytest.approx(math.degrees(side / radius), rel=1e-6)
    reported = (result.e_b * B / 2.0) * (result.e_d + 1.0) / (result.e_d - 1.0)
    assert result.radius_m == pytest.approx(reported, rel=1e-9)


def test_without_a_diameter_error_the_legs_are_straight():
    result = analyse(fine_errors("cw", 4.0, e_b=1.02), fine_errors("ccw", 4.0, e_b=1.02), 4.0, B)
    assert result.e_d == pytest.approx(1.0, abs=1e-9)
    # beta fitted to ~1e-10, not exactly 0: the radius is huge, not infinite
    assert abs(result.radius_m) > 1e6


def test_a_single_end_point_is_one_run():
    np.testing.assert_array_equal(return_errors([1.0, 2.0], [0.25, 0.5]), [[0.75, 1.5]])
    with pytest.raises(ValueError, match=r"true_end_xy has 2 runs but odometry_end_xy has 1"):
        return_errors([[0.0, 0.0], [1.0, 1.0]], [0.0, 0.0])
    with pytest.raises(ValueError, match="errors_cw"):
        umbmark.centroids(np.zeros((0, 2)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="true_end_xy"):
        return_errors([1.0, 2.0, 3.0], [0.0, 0.0, 0.0])


def test_borenstein_refuses_errors_beyond_its_geometry():
    # alpha >= pi/2 leaves no turn: x_cw + x_ccw = -4 L alpha; L = 1, alpha = 1.6 -> -6.4
    with pytest.raises(ValueError, match="E_b"):
        umbmark.borenstein([-3.2, 0.0], [-3.2, 0.0], 1.0, B)
    # alpha = 1.5 is still a turn (0.07 rad of it)
    assert umbmark.borenstein([-3.0, 0.0], [-3.0, 0.0], 1.0, B).e_b == pytest.approx(
        (math.pi / 2) / (math.pi / 2 - 1.5))
    # |k| = E_b b sin(beta/2) / L >= 1: a leg bent tighter than the base; L = 0.1, beta = 3 rad
    with pytest.raises(ValueError, match="E_d"):
        umbmark.borenstein([-0.6, 0.0], [0.6, 0.0], 0.1, B)


def test_square_run_reports_its_direction_and_true_heading():
    # Type A only: four true turns of (pi/2)/E_b each, so the true heading ends at
    # -+2 pi / E_b while the odometry believes -+2 pi.
    for direction, sense in (("cw", -1.0), ("ccw", 1.0)):
        run = umbmark.square_run(direction, 4.0, B, e_b=1.02)
        assert run.direction == direction
        assert run.true_heading_rad == pytest.approx(sense * 2 * math.pi / 1.02, rel=1e-12)
    with pytest.raises(ValueError, match="side_m"):
        umbmark.square_run("cw", 0.0, B)
    with pytest.raises(ValueError, match="wheel_base_m"):
        umbmark.square_run("cw", 4.0, 0.0)


def test_the_model_fit_that_cannot_converge_is_refused():
    # One Gauss-Newton iteration from far off cannot reach the tolerance.
    target = np.concatenate([umbmark.model_return_error(d, 4.0, B, 1.01, 1.03) for d in ("cw", "ccw")])
    with pytest.raises(ValueError, match="did not converge"):
        umbmark._fit_model(target, 4.0, B, (1.0, 1.0), max_iterations=1)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_gauss_newton_step_is_refused_as_no_convergence(monkeypatch, bad):
    # A target coordinate that is not finite makes the residual, and so the first
    # Gauss-Newton step, non-finite: the fit stops there and, not having converged,
    # refuses like any fit that does not converge (docs/umbmark.md) instead of
    # returning a result.  (analyse() refuses non-finite errors earlier, by row.)
    target = np.concatenate([umbmark.model_return_error(d, 4.0, B, 1.01, 1.03) for d in ("cw", "ccw")])
    target[0] = bad
    steps = []
    lstsq = np.linalg.lstsq

    def recording_lstsq(*args, **kwargs):
        out = lstsq(*args, **kwargs)
        steps.append(out[0])
        return out

    monkeypatch.setattr(np.linalg, "lstsq", recording_lstsq)
    with pytest.raises(ValueError, match="did not converge"):
        umbmark._fit_model(target, 4.0, B, (1.0, 1.0))
    # the one step taken was the non-finite one: the stop was not the iteration limit
    assert len(steps) == 1 and not np.all(np.isfinite(steps[0]))


def test_analyse_uses_the_plausible_range_it_is_given():
    cw, ccw = fine_errors("cw", 4.0, e_d=1.005, e_b=1.02), fine_errors("ccw", 4.0, e_d=1.005, e_b=1.02)
    assert analyse(cw, ccw, 4.0, B).e_b == pytest.approx(1.02, rel=1e-6)
    with pytest.raises(ValueError, match="E_b"):
        analyse(cw, ccw, 4.0, B, plausible=(0.99, 1.01))


def test_distance_scale_bounds_are_inclusive_and_empty_input_refused():
    assert umbmark.distance_scale([1.1], [1.0]) == pytest.approx(1.1)
    assert umbmark.distance_scale([0.9], [1.0]) == pytest.approx(0.9)
    with pytest.raises(ValueError, match="1-D and of equal length"):
        umbmark.distance_scale([], [])


def test_a_measured_file_missing_the_first_run_names_it(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("direction,run,x_m,y_m\ncw,2,-0.1,-0.05\nccw,1,0.06,-0.03\nccw,2,0.05,-0.02\n")
    with pytest.raises(ValueError, match=r"cw has 1 runs, expected 2 \(missing run 1\)"):
        umbmark.read_measured_positions(path, runs=2)
