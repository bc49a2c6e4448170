"""The maze drive (the report's Fig. 19-20): the robot runs from S to G in the
simulator with walls, the core's path follower steering it on the robot's own
odometry, as one plan step (botlab.robot.plan.Follow): the simulator runs the
whole drive in its own loop, a robot on a link tick by tick.  The odometry starts
at the start pose, so the follower's frame is the maze's.  The metrics
(completed, time_s, collisions, cross-track errors, final_position_error_m) are
the ground truth's; a pose estimate that jumps aborts the run, the robot stopped.
The run is no better than the odometry, so it wants a calibration with odometry
factors (UMBmark).  docs/maze.md: what a run does, its metrics, and why."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from botlab.calibration.store import Calibration
from botlab.core.path_follower import CONTROLLER_NAMES, SPEEDS, PathFollower, PathFollowerConfig, preset
from botlab.experiments.maze.options import DEFAULT_TIMEOUT_S
from botlab.experiments.maze.world import Maze, distance_to_polyline, plan_path, planned_polyline
from botlab.robot.config import firmware_config
from botlab.robot.plan import Follow
from botlab.robot.profile import RobotProfile
from botlab.robot.protocol import RobotFactory, Telemetry, check_run_fits

DRIVE_MODE = "frame-advanced"
SETTLE_S = 0.5  # after the follower's stop: the robot comes to rest before the final error is taken

# The JSON keys of `botlab maze --json` (docs/architecture.md) and the extra ones.
CONTRACT_KEYS = ("completed", "time_s", "collisions", "max_cross_track_m", "rms_cross_track_m",
                 "final_position_error_m")


@dataclass(frozen=True)
class MazeResult:
    robot: str
    maze: str
    controller: str            # CLI name: "turn-drive" or "pursuit"
    speed: str                 # the preset: "slow" or "fast" (vmax/wmax may override its limits)
    vmax_m_s: float
    wmax_rad_s: float
    completed: bool
    aborted: bool
    timed_out: bool
    time_s: float | None
    collisions: int | None
    max_cross_track_m: float | None
    rms_cross_track_m: float | None
    final_position_error_m: float | None
    final_odometry_error_m: float | None  # odometry against truth at the end
    # series for figures: one row per host tick (the follower's view) ...
    follower_t_s: np.ndarray = field(repr=False)
    follower_v_m_s: np.ndarray = field(repr=False)
    follower_w_rad_s: np.ndarray = field(repr=False)
    follower_cross_track_m: np.ndarray = field(repr=False)
    # ... and the robot's telemetry (truth and odometry), the plan and the walls
    telemetry: Telemetry = field(repr=False)
    planned_xy: np.ndarray = field(repr=False)  # (n, 2): S, then the waypoints
    walls: tuple[tuple[float, float, float, float], ...] = field(repr=False)
    goal_xy: tuple[float, float] = (0.0, 0.0)
    start_time_s: float = 0.0

    def as_dict(self) -> dict:
        out = {k: getattr(self, k) for k in CONTRACT_KEYS}
        out.update(aborted=self.aborted, timed_out=self.timed_out, robot=self.robot, maze=self.maze,
                   controller=self.controller, limits=self.speed, vmax_m_s=self.vmax_m_s,
                   wmax_rad_s=self.wmax_rad_s, final_odometry_error_m=self.final_odometry_error_m)
        return out


def follower_config(controller: str, speed: str, vmax_m_s: float | None = None,
                    wmax_rad_s: float | None = None) -> PathFollowerConfig:
    """The preset of the controller and speed, with the limits overridden if given."""
    if controller not in CONTROLLER_NAMES and controller not in CONTROLLER_NAMES.values():
        raise ValueError(f"unknown controller {controller!r}; valid: {', '.join(CONTROLLER_NAMES)}")
    if speed not in SPEEDS:
        raise ValueError(f"unknown speed {speed!r}; valid: {', '.join(SPEEDS)}")
    config = preset(controller, speed)
    for name, value, key in (("speed limit", vmax_m_s, "max_speed_m_s"), ("turn-rate limit", wmax_rad_s,
                                                                        "max_turn_rate_rad_s")):
        if value is None:
            continue
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be a positive finite number, got {value}")
        config = dataclasses.replace(config, **{key: float(value)})
    if config.min_approach_speed_m_s > config.max_speed_m_s:
        # the approach floor may not exceed the speed limit (the follower refuses it)
        config = dataclasses.replace(config, min_approach_speed_m_s=config.max_speed_m_s)
    return config


def _cli_controller(controller: str) -> str:
    for cli, core in CONTROLLER_NAMES.items():
        if controller in (cli, core):
            return cli
    return controller


def run_maze(factory: RobotFactory, profile: RobotProfile, maze: Maze, controller: str = "pursuit",
             speed: str = "slow", *, vmax_m_s: float | None = None, wmax_rad_s: float | None = None,
             seed: int = 1, calibration: Calibration | None = None,
             timeout_s: float = DEFAULT_TIMEOUT_S) -> MazeResult:
    """One run from S to G; see the module doc for the loop and the metrics."""
    if not (math.isfinite(timeout_s) and timeout_s > 0.0):
        raise ValueError(f"timeout must be a positive number of seconds, got {timeout_s}")
    check_run_fits(timeout_s + SETTLE_S, profile.control_rate_hz, "the maze run (its timeout)")
    check_robot_fits(maze, profile)
    config = follower_config(controller, speed, vmax_m_s, wmax_rad_s)
    waypoints = [(x, y, 0.0) for x, y in plan_path(maze)]
    follower = PathFollower(config, waypoints)  # refuses a bad path or config (ValueError)
    robot = factory(firmware_config(profile, calibration, gains=DRIVE_MODE), seed=seed, maze=maze)

    # one tick at rest (the first pose), the follower every tick until it has
    # ramped its command down to a stop at the goal, then a stop and SETTLE_S
    plan = robot.run_plan([Follow(follower, timeout_s, SETTLE_S, DRIVE_MODE)])
    leg = plan.steps[0]
    telemetry = plan.telemetry
    start_t = leg.leg_start_s
    aborted = leg.outcome == "aborted"
    reached_t = leg.reached_s if not aborted else None
    timed_out = reached_t is None and not aborted
    trace = plan.follow_trace

    polyline = planned_polyline(maze)
    metrics = dict.fromkeys(("collisions", "max_e", "rms_e", "final", "odo"))
    if robot.has_truth and len(telemetry):
        run = telemetry.time_s >= start_t - 1e-9
        xy = np.column_stack([telemetry.x_m[run], telemetry.y_m[run]])
        e = distance_to_polyline(xy, polyline) if len(xy) else np.zeros(1)
        metrics["collisions"] = int(telemetry.collisions[-1])  # the sim counts from 0, with this robot
        metrics["max_e"] = float(np.max(e))
        metrics["rms_e"] = float(np.sqrt(np.mean(e ** 2)))
        gx, gy = maze.goal_xy
        metrics["final"] = math.hypot(telemetry.last("x_m") - gx, telemetry.last("y_m") - gy)
        metrics["odo"] = math.hypot(telemetry.last("odo_x_m") - telemetry.last("x_m"),
                                    telemetry.last("odo_y_m") - telemetry.last("y_m"))
    completed = reached_t is not None and not aborted and metrics["collisions"] in (0, None)
    return MazeResult(
        robot=profile.name, maze=maze.name, controller=_cli_controller(controller),
        speed=speed, vmax_m_s=float(f"{config.max_speed_m_s:.6g}"),  # the core keeps float32
        wmax_rad_s=float(f"{config.max_turn_rate_rad_s:.6g}"),
        completed=bool(completed), aborted=aborted, timed_out=timed_out,
        time_s=None if reached_t is None else reached_t - start_t,
        collisions=metrics["collisions"], max_cross_track_m=metrics["max_e"], rms_cross_track_m=metrics["rms_e"],
        final_position_error_m=metrics["final"], final_odometry_error_m=metrics["odo"],
        follower_t_s=trace["time_s"] - start_t, follower_v_m_s=trace["v_m_s"], follower_w_rad_s=trace["w_rad_s"],
        follower_cross_track_m=trace["cross_track_m"], telemetry=telemetry, planned_xy=polyline, walls=maze.walls,
        goal_xy=maze.goal_xy, start_time_s=start_t)


def check_robot_fits(maze: Maze, profile: RobotProfile) -> None:
    """A corridor one cell wide must be wider than the robot's body."""
    across_m = 2.0 * profile.geometry.body_radius_m
    if not maze.cell_m > across_m:
        raise ValueError(f"{maze.name}: cell_m {maze.cell_m:g} m is narrower than {profile.name} "
                         f"({across_m:g} m across, geometry.body_radius_m {profile.geometry.body_radius_m:g} m): "
                         "the robot cannot pass a corridor one cell wide")


__all__ = ["CONTRACT_KEYS", "DEFAULT_TIMEOUT_S", "MazeResult", "follower_config", "run_maze"]
