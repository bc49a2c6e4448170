"""The path follower through the Python API (closed-form cases are in
core/tests/test_path_follower.cpp)."""

import math

import pytest

from botlab.core.path_follower import PathFollower, preset


@pytest.mark.parametrize("controller", ["turn-drive", "pursuit"])
@pytest.mark.parametrize("speed, v_max, w_max", [("slow", 0.2, math.pi / 4), ("fast", 0.8, math.pi)])
def test_presets_carry_the_reports_limits(controller, speed, v_max, w_max):
    config = preset(controller, speed)
    assert config.max_speed_m_s == pytest.approx(v_max)
    assert config.max_turn_rate_rad_s == pytest.approx(w_max)
    assert (config.forward_kp, config.turn_kp) == pytest.approx((1.2, 3.0))


def test_straight_line_on_a_unicycle_reaches_the_goal():
    config = preset("pursuit", "slow")
    follower = PathFollower(config, [(1.0, 0.0, 0.0)])
    x = y = heading = 0.0
    dt = 0.02
    for _ in range(2000):
        status, out = follower.step(x, y, heading, dt)
        x += out.v_m_s * math.cos(heading) * dt
        y += out.v_m_s * math.sin(heading) * dt
        heading += out.w_rad_s * dt
        if out.status.name == "REACHED" and out.v_m_s == 0.0:
            break
    assert out.status.name == "REACHED"
    assert abs(x - 1.0) <= config.goal_tolerance_m + 1e-6 and abs(y) < 1e-6


@pytest.mark.parametrize("path, match", [([], "path"), ([(1.0, 0.0, 0.0), (1.0, 0.0, 0.0)], "path"),
                                         ([(math.nan, 0.0, 0.0)], "path")])
def test_bad_paths_are_refused(path, match):
    with pytest.raises(ValueError, match=match):
        PathFollower(preset("turn-drive", "slow"), path)


def test_a_jumping_pose_aborts_and_stops():
    follower = PathFollower(preset("turn-drive", "slow"), [(1.0, 0.0, 0.0)])
    follower.step(0.0, 0.0, 0.0, 0.02)
    _, out = follower.step(0.5, 0.0, 0.0, 0.02)  # 0.5 m in one tick > max_pose_jump_m
    assert out.status.name == "ABORTED" and (out.v_m_s, out.w_rad_s) == (0.0, 0.0)
