"""The maze experiment (issue 5) on the simulated robots: the targets on every
shipped maze, both robots, both speed presets, both controllers; the CLI's
JSON keys and errors; a jumping pose estimate aborting the run.

The robots are calibrated as the lab calibrates them: wheel lines by the
calibration sweep, then odometry factors by UMBmark in the simulator
(umbmark_calibration).  All 24 runs take about 5 s on the 2-core machine (the
sim runs a 70 s maze in 0.25 s), so every maze is tested on both robots.
"""

import json
import math

import numpy as np
import pytest

from botlab.robot.plan import run_plan_per_tick
from botlab.cli import main
from botlab.core.path_follower import PathFollower, preset
from botlab.experiments.calibrate.run import run_calibration
from botlab.experiments.maze.run import CONTRACT_KEYS, follower_config, run_maze
from botlab.experiments.maze.section import maze_section
from botlab.experiments.maze.world import load_maze, shipped_worlds
from botlab.experiments.registry import MAZE
from botlab.experiments.umbmark.run import has_odometry_factors, umbmark_calibration
from botlab.robot.profile import load_profile
from botlab.robot.protocol import Telemetry
from botlab.sim.plant import read_plant
from botlab.sim.robot import sim_robot_factory

ROBOTS = ("mbot-105", "mbot-26")
WORLDS = tuple(shipped_worlds())
CONTROLLERS = ("turn-drive", "pursuit")
SPEEDS = ("slow", "fast")
SEED = 1


@pytest.fixture(scope="module")
def profiles():
    return {name: load_profile(name) for name in ROBOTS}


@pytest.fixture(scope="module")
def line_calibrations(profiles):
    return {name: run_calibration(sim_robot_factory(p), p, seed=SEED).calibration for name, p in profiles.items()}


@pytest.fixture(scope="module")
def calibrations(profiles, line_calibrations):
    return {name: umbmark_calibration(sim_robot_factory(p), p, line_calibrations[name], seed=SEED)
            for name, p in profiles.items()}


@pytest.fixture(scope="module")
def runs(profiles, calibrations):
    out = {}
    for name, p in profiles.items():
        for world in WORLDS:
            maze = load_maze(world)
            for controller in CONTROLLERS:
                for speed in SPEEDS:
                    out[(name, world, controller, speed)] = run_maze(sim_robot_factory(p), p, maze, controller,
                                                                     speed, seed=SEED,
                                                                     calibration=calibrations[name])
    return out


def test_the_shipped_worlds_are_the_three_of_the_issue():
    assert WORLDS == ("botlab", "s-bends", "square")


@pytest.mark.parametrize("name", ROBOTS)
def test_umbmark_recovers_the_plants_odometry_geometry(name, profiles, calibrations):
    # The factors the odometry needs are the plant's truth over the nominal geometry
    # (docs/simulator.md: the body moves with the true radii and base): for #105
    # 0.04205/0.042 = 1.00119, 0.042/0.042 = 1, 0.1505/0.15 = 1.00333; for #26
    # 0.0422/0.042 = 1.00476, 1, 0.153/0.15 = 1.02.  The sweep calibration does not
    # touch them (all 1.0), UMBmark must find them; the distance scale multiplies both
    # radius factors (firmware_config), so the products are what the odometry uses.
    p, plant, o = profiles[name], read_plant(profiles[name]), calibrations[name].odometry
    assert has_odometry_factors(calibrations[name])
    assert o.left_radius_factor * o.distance_scale == pytest.approx(
        plant.left_wheel_radius_m / p.geometry.wheel_radius_m, abs=3e-4)
    assert o.right_radius_factor * o.distance_scale == pytest.approx(
        plant.right_wheel_radius_m / p.geometry.wheel_radius_m, abs=3e-4)
    assert o.wheel_base_factor == pytest.approx(plant.wheel_base_m / p.geometry.wheel_base_m, abs=1e-3)


@pytest.mark.parametrize("speed", SPEEDS)
@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("name", ROBOTS)
def test_every_run_completes_without_collision_and_ends_on_the_goal(name, world, controller, speed, runs):
    r = runs[(name, world, controller, speed)]
    assert r.completed and not r.aborted and not r.timed_out
    assert r.collisions == 0
    assert r.time_s is not None and 0.0 < r.time_s < 120.0
    # the issue's target: under 5 cm from the centre of G (the goal radius is 2.5 cm)
    assert r.final_position_error_m < 0.05
    # the body (0.1 m radius) in a 0.5 m corridor has 0.15 m either side: no contact
    # means the true path stayed within 0.15 m of the corridor's centre line
    assert r.max_cross_track_m < 0.15
    assert 0.0 < r.rms_cross_track_m <= r.max_cross_track_m
    # Near the figures docs/maze.md reports (the bounds and their margins are those of
    # tests/test_strength_maze.py, which holds seeds 2 and 3 to them): final error
    # <= 3.0 cm (2.80 cm worst documented, 1.07x); cross-track 5.0 cm for turn-then-drive
    # (4.4 cm, 1.14x), 6.5 cm for slow pursuit (6 cm, 1.08x), 10 cm for fast pursuit
    # (9.14 cm, 1.09x); odometry against truth 0.15 cm on mbot-105, 1.0 cm on mbot-26.
    from test_strength_maze import CROSS_TRACK_M, FINAL_ERROR_M, FINAL_ODOMETRY_M
    assert r.final_position_error_m <= FINAL_ERROR_M
    assert r.max_cross_track_m <= CROSS_TRACK_M[(controller, speed)]
    assert r.final_odometry_error_m <= FINAL_ODOMETRY_M[name]


@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("name", ROBOTS)
def test_at_fast_limits_pursuit_beats_turn_then_drive(name, world, runs):
    pursuit, turn_drive = runs[(name, world, "pursuit", "fast")], runs[(name, world, "turn-drive", "fast")]
    assert pursuit.time_s < turn_drive.time_s
    assert pursuit.max_cross_track_m < 0.10


@pytest.mark.parametrize("name", ROBOTS)
def test_slow_limits_take_longer_than_fast(name, runs):
    # The slow limit is a quarter of the fast one (0.2 against 0.8 m/s, the motors reach
    # ~0.6): a slow run cannot be quicker than the fast run of the same controller.
    for world in WORLDS:
        for controller in CONTROLLERS:
            assert runs[(name, world, controller, "slow")].time_s > runs[(name, world, controller, "fast")].time_s


def test_slow_runs_take_at_least_the_path_length_over_the_speed_limit(runs):
    # The botlab maze's planned path is E4 S2 W4 S2 E4 S2 E4 cells of 0.5 m = 11 m;
    # at 0.2 m/s it cannot take less than 55 s.
    maze = load_maze("botlab")
    from botlab.experiments.maze.world import planned_polyline
    length = float(np.sum(np.hypot(*np.diff(planned_polyline(maze), axis=0).T)))
    assert length == pytest.approx(11.0)
    for name in ROBOTS:
        for controller in CONTROLLERS:
            assert runs[(name, "botlab", controller, "slow")].time_s >= length / 0.2


def test_without_odometry_factors_the_odometry_drift_shows(profiles, line_calibrations):
    # Why the maze needs UMBmark: #105's left wheel is 0.12 % larger than believed, so a
    # leg odometry believes straight curves by 0.04205/0.042 - 1 = 1.19e-3 per metre of
    # travel over a 0.1505 m base, 7.9 mrad/m; over the 11 m maze path the true end lands
    # well away from G although the follower reaches G in its odometry.
    p = profiles["mbot-105"]
    assert not has_odometry_factors(line_calibrations["mbot-105"])
    r = run_maze(sim_robot_factory(p), p, load_maze("botlab"), "pursuit", "slow", seed=SEED,
                 calibration=line_calibrations["mbot-105"])
    assert r.final_position_error_m > 0.10
    assert r.final_odometry_error_m > 0.10


def test_the_section_has_every_run_its_targets_and_the_figures(runs):
    section = maze_section(MAZE, runs.values(), figure_robot="mbot-105")
    assert len(section.tables[0].rows) == 24
    assert [row[-1] for row in section.tables[1].rows] == ["yes"] * 4
    # Fig. 19-20: #105 in the botlab maze, both controllers, slow and fast
    assert sorted(f.name for f in section.figures) == sorted(
        f"maze-mbot-105-botlab-{c}-{s}" for c in CONTROLLERS for s in SPEEDS)
    labels = [p["label"] for p in section.figures[0].data["paths"]]
    assert labels == ["planned path", "true", "odometry"] and section.figures[0].data["walls"]
    assert set(section.metrics) == {f"{n}:{w}:{c}:{s}" for (n, w, c, s) in runs}


# --------------------------------------------------------------------------- bad input


class JumpingOdometry:
    """A robot whose odometry pose jumps by jump_m along x (or turns NaN) from
    jump_at_s on: a faulty pose estimate, injected between the robot and the host."""

    def __init__(self, robot, jump_at_s: float, jump_m: float) -> None:
        self._robot, self.jump_at_s, self.jump_m = robot, jump_at_s, jump_m
        self.profile, self.firmware_config, self.has_truth = robot.profile, robot.firmware_config, robot.has_truth

    @property
    def time_s(self) -> float:
        return self._robot.time_s

    def command(self, command) -> None:
        self._robot.command(command)

    def advance(self, duration_s: float) -> Telemetry:
        log = self._robot.advance(duration_s)
        if not len(log):
            return log
        columns = dict(log.columns)
        after = columns["time_s"] >= self.jump_at_s
        columns["odo_x_m"] = np.where(after, columns["odo_x_m"] + self.jump_m, columns["odo_x_m"])
        return Telemetry(columns)

    def reset_odometry(self) -> None:
        self._robot.reset_odometry()

    def run_plan(self, steps):  # the jump sits between robot and host: the plan tick by tick
        return run_plan_per_tick(self, steps)


@pytest.mark.parametrize("jump_m", [0.3, math.nan])
def test_a_jumping_pose_stops_the_robot_and_reports_aborted(jump_m, profiles, calibrations):
    p = profiles["mbot-105"]
    base = sim_robot_factory(p)
    r = run_maze(lambda firmware, **kw: JumpingOdometry(base(firmware, **kw), 5.0, jump_m), p, load_maze("botlab"),
                 "pursuit", "slow", seed=SEED, calibration=calibrations["mbot-105"])
    # 0.3 m in one tick is past the preset's max_pose_jump_m of 0.1 m; NaN is not finite
    assert r.aborted and not r.completed and r.time_s is None
    # the follower's last output is an immediate stop (no ramp)
    assert (r.follower_v_m_s[-1], r.follower_w_rad_s[-1]) == (0.0, 0.0)
    assert r.follower_t_s[-1] == pytest.approx(5.0, abs=2 * p.dt_s)
    log = r.telemetry
    abort_t = r.start_time_s + r.follower_t_s[-1]
    after = log.time_s >= abort_t
    moved = math.hypot(log.x_m[after][-1] - log.x_m[after][0], log.y_m[after][-1] - log.y_m[after][0])
    # From at most 0.2 m/s, a zero command brings the wheels to rest within the motor's
    # tau = 0.1 s plus a tick of latency and one of measurement: 0.2 (0.1 + 0.04) = 2.8 cm.
    assert moved < 0.05
    assert abs(log.ground_left_m_s[-1]) < 1e-3 and abs(log.ground_right_m_s[-1]) < 1e-3


def test_the_follower_refuses_a_bad_path():
    with pytest.raises(ValueError, match="path"):
        PathFollower(preset("pursuit", "slow"), [(1.0, 0.0, 0.0), (1.0, 0.0, 0.0)])  # a repeated waypoint


def test_a_timeout_is_not_completed(profiles, calibrations):
    p = profiles["mbot-105"]
    r = run_maze(sim_robot_factory(p), p, load_maze("botlab"), "turn-drive", "slow", seed=SEED,
                 calibration=calibrations["mbot-105"], timeout_s=5.0)
    assert r.timed_out and not r.completed and not r.aborted and r.time_s is None
    assert r.final_position_error_m > 1.0  # 5 s at 0.2 m/s is at most 1 m along an 11 m path


def test_limit_overrides_and_their_refusals():
    config = follower_config("pursuit", "fast", vmax_m_s=0.5, wmax_rad_s=2.0)
    assert (config.max_speed_m_s, config.max_turn_rate_rad_s) == pytest.approx((0.5, 2.0))
    assert config.regulated_min_radius_m == preset("pursuit", "fast").regulated_min_radius_m
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="speed limit"):
            follower_config("pursuit", "fast", vmax_m_s=bad)
    with pytest.raises(ValueError, match="turn-drive"):
        follower_config("zigzag", "fast")


# --------------------------------------------------------------------------- CLI


def test_maze_json_has_the_contract_keys(capsys):
    code = main(["maze", "--robot", "mbot-105", "--world", "square", "--controller", "pursuit", "--speed", "fast",
                 "--calibrate", "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    result = json.loads(captured.out)  # exactly one JSON object
    assert set(CONTRACT_KEYS) <= set(result)
    assert set(CONTRACT_KEYS) == {"completed", "time_s", "collisions", "max_cross_track_m", "rms_cross_track_m",
                                  "final_position_error_m"}
    assert result["completed"] is True and result["collisions"] == 0
    assert result["final_position_error_m"] < 0.05 and result["aborted"] is False


def test_an_unknown_world_lists_the_shipped_ones(capsys):
    assert main(["maze", "--world", "atlantis"]) == 2
    err = capsys.readouterr().err
    assert "unknown world 'atlantis'" in err and "botlab, s-bends, square" in err


def test_an_unknown_controller_lists_the_valid_ones(capsys):
    with pytest.raises(SystemExit) as info:
        main(["maze", "--controller", "zigzag"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "zigzag" in err and "turn-drive" in err and "pursuit" in err


def test_a_malformed_maze_file_is_refused_with_line_and_column(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("#####\n#S G#\n##x##\n", encoding="utf-8")
    assert main(["maze", "--world", str(bad)]) == 2
    assert f"{bad}:3:3: unknown character 'x'" in capsys.readouterr().err
