"""The lab report's maze section from maze runs (botlab.experiments.maze.run):
a table of every run with units, botlab's targets against what was
measured, and xy figures (walls, planned path, true and odometry traces)
like the report's Fig. 19-20.  No experiment runs here."""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable, Sequence

from botlab.experiments.maze.run import MazeResult
from botlab.report import Figure, Section, Table

if TYPE_CHECKING:
    from botlab.experiments.registry import Experiment

# botlab's targets for the maze (docs/maze.md); asserted by tests/test_maze_runs.py.
FINAL_ERROR_TARGET_M = 0.05
FAST_PURSUIT_CROSS_TRACK_TARGET_M = 0.10


def _cm(value: float | None) -> float | None:
    return None if value is None else 100.0 * value


def run_key(r: MazeResult) -> str:
    return f"{r.robot}:{r.maze}:{r.controller}:{r.speed}"


def maze_figure(r: MazeResult) -> Figure:
    log = r.telemetry
    run = log.time_s >= r.start_time_s - 1e-9
    paths = [{"label": "planned path", "x": r.planned_xy[:, 0], "y": r.planned_xy[:, 1], "style": "dotted"}]
    if "x_m" in log:
        paths.append({"label": "true", "x": log.x_m[run], "y": log.y_m[run]})
    paths.append({"label": "odometry", "x": log.odo_x_m[run], "y": log.odo_y_m[run], "style": "dashed"})
    limits = f"{r.vmax_m_s:.2g} m/s, {r.wmax_rad_s:.3g} rad/s"
    time = "did not finish" if r.time_s is None else f"{r.time_s:.1f} s"
    return Figure(f"maze-{r.robot}-{r.maze}-{r.controller}-{r.speed}",
                  f"{r.robot} through the {r.maze} maze, {r.controller}, {r.speed} limits ({limits}): {time}, "
                  f"max cross-track {_cm(r.max_cross_track_m) or 0:.1f} cm (the report's Fig. "
                  f"{19 if r.speed == 'slow' else 20}).", "xy",
                  {"paths": paths, "walls": [list(w) for w in r.walls],
                   "markers": [{"label": "S", "x": float(r.planned_xy[0, 0]), "y": float(r.planned_xy[0, 1]),
                                "marker": "o"},
                               {"label": "G", "x": r.goal_xy[0], "y": r.goal_xy[1], "marker": "*"}]})


def _targets(results: Sequence[MazeResult]) -> list[list]:
    rows = []
    all_done = all(r.completed and r.collisions == 0 for r in results)
    rows.append(["every run completes with zero collisions", "all", f"{sum(r.completed for r in results)} of "
                 f"{len(results)} completed, {sum(r.collisions or 0 for r in results)} collisions",
                 "yes" if all_done else "no"])
    finals = [r.final_position_error_m for r in results if r.final_position_error_m is not None]
    worst = max(finals) if finals else None
    rows.append(["final position error < 5 cm", "all", None if worst is None else f"worst {100 * worst:.2f} cm",
                 "yes" if worst is not None and len(finals) == len(results) and worst < FINAL_ERROR_TARGET_M
                 else "no"])
    by = {(r.robot, r.maze, r.controller, r.speed): r for r in results}
    pairs = [(by[(robot, maze, "turn-drive", "fast")], p) for (robot, maze, c, s), p in by.items()
             if c == "pursuit" and s == "fast" and (robot, maze, "turn-drive", "fast") in by]
    faster = [p.time_s is not None and (t.time_s is None or p.time_s < t.time_s) for t, p in pairs]
    if pairs:  # a target about pairs says nothing of runs without their pair (one `botlab maze` run)
        rows.append(["fast: pursuit finishes before turn-then-drive", "fast",
                     f"{sum(faster)} of {len(pairs)} (robot, maze) pairs", "yes" if all(faster) else "no"])
    fast = [r for r in results if r.controller == "pursuit" and r.speed == "fast"]
    fast_pursuit = [r.max_cross_track_m for r in fast if r.max_cross_track_m is not None]
    worst_e = max(fast_pursuit) if fast_pursuit else None
    if fast:
        rows.append(["fast: pursuit max cross-track < 10 cm", "fast, pursuit",
                     None if worst_e is None else f"worst {100 * worst_e:.2f} cm",
                     "yes" if worst_e is not None and worst_e < FAST_PURSUIT_CROSS_TRACK_TARGET_M else "no"])
    return rows


def maze_section(experiment: Experiment, results: Iterable[MazeResult], figure_robot: str,
                 figure_maze: str = "botlab", calibration_notes: Sequence[str] = ()) -> Section:
    results = list(results)
    rows = [[r.robot, r.maze, r.controller, r.speed, "yes" if r.completed else ("aborted" if r.aborted else "no"),
             r.time_s, r.collisions, _cm(r.max_cross_track_m), _cm(r.rms_cross_track_m),
             _cm(r.final_position_error_m), _cm(r.final_odometry_error_m)] for r in results]
    table = Table("Every maze run: the true path against the planned path (S centre through the waypoints), "
                  "the true distance from G's centre after the robot has stopped, and odometry against truth "
                  "at the end.",
                  ["robot", "maze", "controller", "speed", "completed", "time (s)", "collisions",
                   "max cross-track (cm)", "RMS cross-track (cm)", "final position error (cm)",
                   "odometry vs truth at end (cm)"], rows,
                  notes="slow: 0.2 m/s, pi/4 rad/s; fast: 0.8 m/s, pi rad/s (above the motors' ~0.6 m/s: the "
                        "drive scales v and w together, keeping the arc). time: first command to the follower's "
                        "REACHED.")
    targets = Table("botlab's targets for the maze (docs/maze.md) against the runs above.", ["target", "runs", "measured", "met"],
                    _targets(results))
    figures = [maze_figure(r) for r in results if r.robot == figure_robot and r.maze == figure_maze]
    metrics = {run_key(r): r.as_dict() for r in results}
    paragraphs = [
        "Each robot drives from S to G in the simulator with walls. The core's path follower (docs/path_follower.md) "
        "runs as the MBot's host program would: every control tick it reads the robot's odometry pose, steps "
        "along the planned path (the shortest path of free cells, with waypoints where it turns) and sends the "
        "body velocity (v, w) to the advanced frame controller. Turn-then-drive is the report's and the MBot "
        "course's motion controller (forward Kp 1.2, turn Kp 3.0); pursuit is a regulated pure pursuit after "
        "Nav2's. The body is a 0.1 m circle in 0.5 m corridors: 15 cm of clearance each side.",
        *calibration_notes,
    ]
    return Section(experiment.key, experiment.title, paragraphs=paragraphs, tables=[table, targets], figures=figures,
                   metrics=metrics)


__all__ = ["FAST_PURSUIT_CROSS_TRACK_TARGET_M", "FINAL_ERROR_TARGET_M", "maze_figure", "maze_section", "run_key"]
