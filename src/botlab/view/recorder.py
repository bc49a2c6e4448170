"""A view of what a command drives: an MCAP file and/or a live Foxglove server.

    session = ViewSession(mcap_path="run.mcap", live_port=None)
    factory = session.wrap(sim_robot_factory(profile))   # every robot it makes is recorded
    session.close()                                      # run.mcap appears (atomically)

``wrap`` puts a thin proxy in front of each robot that hands every Telemetry row
to the session, so results are the same with and without a view; each robot is
one run on the session's timeline, after the previous one.  The file is streamed
into a ``botlab.atomic.AtomicFile``: kept by ``close(keep=True)``, removed on Ctrl-C
or SIGTERM.  docs/foxglove.md, "Python"."""

from __future__ import annotations

import atexit
import math
import os
import sys
from collections import Counter
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import foxglove
import numpy as np
from foxglove import Context
from foxglove.mcap import MCAPWriteOptions

from botlab.atomic import AtomicFile
from botlab.robot.plan import Drive, Hold, Turn, Wait
from botlab.view import channels as ch
from botlab.view.live import DEFAULT_HOST, DRAIN_S, LiveServer, Pacer

#: A drive command is logged as a phase when the one before it was held this
#: long (robot time), or when the mode changes: a follower's stream of
#: per-tick commands is not a phase each.
PHASE_MIN_S = 0.2
#: Rows are published in batches (a robot that advances one tick at a time, as
#: the maze's follower does, would otherwise pay the per-call cost every tick):
#: a batch goes out once it holds BATCH_ROWS rows or spans BATCH_S of robot
#: time (LIVE_BATCH_S when a person watches), before any log message (so the
#: streams stay in time order) and when the run or the session ends.
BATCH_ROWS = 2000
BATCH_S = 40.0
LIVE_BATCH_S = 0.1
#: The log columns the channels use (the rest of a row is not kept).
ROW_COLUMNS: frozenset[str] = frozenset({
    "time_s", "x_m", "y_m", "heading_rad", "odo_x_m", "odo_y_m", "odo_heading_rad", "collisions", "imu_trusted",
    "timed_out", *(column for *_, fields in ch.TELEMETRY_PARTS for _, column, _, _ in fields),
}) - {"odometry_heading_error_rad"}

#: zstd level of the file's chunks: level 1 writes a file as small as the default
#: level's (3) in half the time; compressed in the logging thread (threads=0), not
#: on the other core the robot's own work may need (bench/bench_view.py).
MCAP_ZSTD_LEVEL = 1

_OPEN: list["ViewSession"] = []


def close_open_sessions(keep: bool = True) -> list[Path]:
    """Closes every open session (the CLI's exit path); keep=False (a stopped
    command) discards their files, except a recording whose natural end is a
    stop (``keep_on_stop``: ``botlab serve``'s).  Returns the files written."""
    written = []
    for session in list(_OPEN):
        path = session.close(keep=keep or session.keep_on_stop)
        if path is not None:
            written.append(path)
    return written


atexit.register(close_open_sessions)


def _wrap_angle(angle_rad: np.ndarray) -> np.ndarray:
    wrapped = np.remainder(angle_rad + math.pi, 2.0 * math.pi) - math.pi
    return np.where(wrapped == -math.pi, math.pi, wrapped)


def _table_of(columns: Mapping[str, Any], names: tuple[str, ...], layouts: dict
              ) -> tuple[np.ndarray | None, tuple[int, ...] | None]:
    """(table, the names' column indices) when every column is a view of one
    float64 table (rows x columns, as a simulator's log is), else (None, None).
    The layout is worked out once per table shape and column set, and checked
    cheaply after (every column's base is the table)."""
    first = columns["time_s"]
    table = getattr(first, "base", None)
    if not (isinstance(table, np.ndarray) and table.ndim == 2 and table.dtype == np.float64
            and table.shape[0] == len(first) and table.flags.c_contiguous):
        return None, None
    if any(getattr(columns[name], "base", None) is not table for name in names[::7]):  # a sample: checked
        return None, None                                                            # in full below, once
    key = (names, table.shape[1])
    if key not in layouts:
        start, step = table.__array_interface__["data"][0], table.strides[1]
        offsets = [columns[name].__array_interface__["data"][0] - start for name in names]
        views = all(getattr(columns[name], "base", None) is table and columns[name].strides == (table.strides[0],)
                    for name in names)
        layouts[key] = tuple(o // step for o in offsets) if views and all(o % step == 0 for o in offsets) else None
    layout = layouts[key]
    return (table, layout) if layout is not None else (None, None)


def describe_command(command) -> str:
    if command.mode == "pwm":
        return f"pwm duties {command.duty_left:+.3g} / {command.duty_right:+.3g}"
    if command.kind == "wheels":
        return f"{command.mode}: wheels {command.left_m_s:+.3g} / {command.right_m_s:+.3g} m/s"
    return f"{command.mode}: vx {command.vx_m_s:+.3g} m/s, wz {command.wz_rad_s:+.3g} rad/s"


def describe_step(step) -> str:
    """A plan step in a few words, for the log channel."""
    if isinstance(step, Hold):
        return f"command {describe_command(step.command)} for {step.duration_s:g} s"
    if isinstance(step, Drive):
        return f"drive {step.distance_m:g} m at {step.speed_m_s:g} m/s"
    if isinstance(step, Turn):
        return f"turn {step.angle_rad:+.3g} rad at {step.rate_rad_s:g} rad/s"
    if isinstance(step, Wait):
        return f"wait {step.duration_s:g} s"
    return f"follow the path ({step.follower.n_waypoints} waypoints)"


class Run:
    """One robot's stretch of the session's timeline."""

    def __init__(self, index: int, offset_s: float, label: str) -> None:
        self.index = index
        self.offset_s = offset_s
        self.label = label
        self.rows = 0
        self.segment = 0
        self.trail_period: int | None = None   # the TRAIL_PERIOD_S window of the last row
        self.trails: dict[str, list[bytes]] = {"true": [], "odometry": []}  # channels.trail_points
        self.last: dict[str, float] = {}   # the previous row's counters (collisions, imu_trusted, ...)
        self.table_kind: tuple | None = None  # (names, layout, width, column count, two names) of its telemetry


class ViewSession:
    """The sinks of one command (MCAP file, live server) and its timeline."""

    def __init__(self, *, mcap_path: str | os.PathLike[str] | None = None, live_port: int | None = None,
                 live_host: str = DEFAULT_HOST, rate: float | None = 1.0, name: str = "botlab",
                 metadata: Mapping[str, str] | None = None, announce: Callable[[str], None] | None = None,
                 keep_on_stop: bool = False) -> None:
        if mcap_path is None and live_port is None:
            raise ValueError("a view needs an MCAP file, a live port or both")
        if rate is not None and not rate > 0.0:  # NaN too
            raise ValueError(f"--rate must be > 0, got {rate}")
        self.name = name
        self._announce = announce or (lambda text: print(f"botlab: {text}", file=sys.stderr, flush=True))
        self.mcap_path = Path(mcap_path) if mcap_path is not None else None
        self.keep_on_stop = keep_on_stop
        self._sinks: list[ch.ChannelSet] = []
        self._writer = None
        self._output: AtomicFile | None = None
        self.live: LiveServer | None = None
        self.closed = False
        self.messages: Counter = Counter()     # per topic, as logged (once, whatever the sinks)
        self.rows = 0
        self.runs: list[Run] = []
        self._end_s: float | None = None       # the timeline's last row (view time, s)
        self._now_s = 0.0                      # where logs go when no row is being written
        self._maze_key: object = None
        self._pacer: Pacer | None = None
        self._pending: list[list[Sequence[float]]] = []   # per record call: the ROW_COLUMNS it had
        self._pending_kind: tuple = ((), None)   # (the columns kept, their table layout or None)
        self._names: dict[tuple[str, ...], tuple[str, ...]] = {}
        self._layouts: dict[tuple, tuple[int, ...] | None] = {}
        self._pending_run: Run | None = None
        self._pending_rows = 0
        self._pending_start_s = 0.0
        self._pending_end_s = 0.0                # the last waiting row (timeline s)
        self._pending_logs: list[tuple[float, str, str]] = []   # (timeline s, level, text), waiting with the rows
        self._batch_s = BATCH_S if live_port is None else LIVE_BATCH_S
        try:
            if self.mcap_path is not None:
                context = Context()
                self._output = AtomicFile(self.mcap_path)
                # the SDK writes the temporary by its name (its own file, in Rust: no Python
                # call that a signal could interrupt halfway); this handle is not used
                self._output.file.close()
                self._writer = foxglove.open_mcap(self._output.temporary, allow_overwrite=True, context=context,
                                                  writer_options=MCAPWriteOptions(compression_level=MCAP_ZSTD_LEVEL,
                                                                                  compression_threads=0))
                if metadata:
                    self._writer.write_metadata("botlab", dict(metadata))
                self._sinks.append(ch.ChannelSet(context))
            if live_port is not None:
                context = Context()
                live_channels = ch.ChannelSet(context)
                self.live = LiveServer(context, live_channels, host=live_host, port=live_port, name=name)
                self._sinks.append(live_channels)
                if rate is not None and math.isfinite(rate):
                    self._pacer = Pacer(rate, on_time=self.live.broadcast_time)
                pace = f"paced at {rate:g}x real time" if self._pacer is not None else "unpaced"
                if self.live.exposure is not None:  # not loopback: say so before anything is served
                    self._announce(f"warning: {self.live.exposure}")
                self._announce(f"live view on {self.live.url} (Foxglove: Open connection, "
                               f"Foxglove WebSocket); {pace}")
        except BaseException:
            self._abort()
            raise
        self._log_by_topic = {t: [s[t].log for s in self._sinks] for t in ch.TOPIC_NAMES}
        # the per-tick channels take encoded bytes, logged through their base channel
        self._raw_logs = {t: [s[t].base.log for s in self._sinks] for t in ch.TOPIC_NAMES
                          if isinstance(self._sinks[0][t], foxglove.Channel)} if self._sinks else {}
        _OPEN.append(self)

    # --- sinks ---------------------------------------------------------------
    def _emit(self, topic: str, message: Any, t_ns: int, replay: str | None = None) -> None:
        """Logs on every sink; replay ("replace" or "append"): what a viewer that
        subscribes later is sent again (live only)."""
        for log in self._log_by_topic[topic]:
            log(message, log_time=t_ns)
        self.messages[topic] += 1
        if self.live is not None and replay is not None:
            self.live.remember(topic, message, t_ns, append=replay == "append")

    def _abort(self) -> None:
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception:
                pass
            self._writer = None
        if self._output is not None:
            self._output.discard()
        if self.live is not None:
            self.live.stop()

    # --- the timeline --------------------------------------------------------
    @property
    def now_ns(self) -> int:
        return int(round(self._now_s * 1e9))

    def begin_run(self, label: str, *, profile=None, first_time_s: float = 0.0, dt_s: float | None = None) -> Run:
        """A new run (a robot) starting where the timeline ends: its time
        first_time_s lands one control period after the previous run's last row."""
        self.flush()
        period = dt_s if dt_s is not None else (profile.dt_s if profile is not None else 0.0)
        offset = 0.0 if self._end_s is None else self._end_s + period - first_time_s
        self._flush_trails()
        run = Run(len(self.runs) + 1, offset, label)
        self.runs.append(run)
        self._now_s = max(self._now_s, offset + first_time_s)
        stamp_ns = self.now_ns
        stamp = ch.timestamp(stamp_ns)
        if len(self.runs) > 1:
            self._emit("/scene/trails", ch.trail_clear(stamp_ns), stamp_ns, replay="replace")
        if profile is not None:
            g = profile.geometry
            self._emit("/scene/robot", ch.scene_robot(stamp, body_radius_m=float(g.body_radius_m),
                                                      wheel_base_m=float(g.wheel_base_m),
                                                      wheel_radius_m=float(g.wheel_radius_m), label=profile.name),
                       stamp_ns, replay="replace")
        self.log("info", f"run {run.index}: {label}")
        return run

    def log(self, level: str, text: str, at_s: float | None = None) -> None:
        """A phase or a warning at timeline time at_s (default: the last row
        recorded).  While rows wait in a batch it waits with them, and goes out
        in time order among them (a log never cuts a batch short)."""
        if self.closed:
            return
        at_s = max(self._now_s, self._pending_end_s if self._pending else self._now_s) if at_s is None else at_s
        if self._pending:
            self._pending_logs.append((at_s, level, text))
        else:
            self._emit_log(at_s, level, text)

    def _emit_log(self, at_s: float, level: str, text: str) -> None:
        self._now_s = max(self._now_s, at_s)
        t_ns = int(round(at_s * 1e9))
        self._emit("/log", ch.log_message(ch.timestamp(t_ns), level, text, self.name), t_ns)

    def scene(self, *, walls: Sequence[Sequence[float]] = (), path: Sequence[Sequence[float]] = (),
              goal: Sequence[float] | None = None, name: str = "") -> None:
        """The world drawn under the robot: wall rectangles (x0, y0, x1, y1), the
        planned path (x, y points) and the goal; replaces any earlier scene."""
        self.flush()
        t_ns = self.now_ns
        self._emit("/scene/maze", ch.scene_maze(ch.timestamp(t_ns), walls=walls, path=path, goal=goal, name=name),
                   t_ns, replay="replace")

    def scene_maze(self, maze) -> None:
        """A maze (botlab.experiments.maze.world.Maze) as the scene, once per maze."""
        key = (maze.name, maze.walls)
        if key == self._maze_key:
            return
        from botlab.experiments.maze.world import planned_polyline

        self._maze_key = key
        self.scene(walls=maze.walls, path=planned_polyline(maze).tolist(), goal=maze.goal_xy, name=maze.name)

    # --- rows ----------------------------------------------------------------
    def record(self, run: Run, columns: Mapping[str, Sequence[float]]) -> None:
        """Rows of one run (one per control tick; ``time_s`` and any log columns,
        by the names of botlab.robot.protocol / botlab.sim.log), published in
        batches (BATCH_ROWS)."""
        time_s = columns.get("time_s")
        if self.closed or time_s is None or len(time_s) == 0:
            return
        table = getattr(time_s, "base", None)
        fast = run.table_kind  # the run's last table layout: checked cheaply, not worked out again
        if (fast is not None and type(table) is np.ndarray and table.shape == (len(time_s), fast[2])
                and len(columns) == fast[3] and columns[fast[4]].base is table and columns[fast[5]].base is table):
            kind = fast[:2]
        else:
            keys = tuple(columns)
            names = self._names.get(keys)
            if names is None:  # a robot's telemetry has the same columns every tick
                names = self._names[keys] = tuple(name for name in keys if name in ROW_COLUMNS)
            table, layout = _table_of(columns, names, self._layouts)
            kind = (names, layout)
            run.table_kind = None if layout is None else (names, layout, table.shape[1], len(columns), names[1],
                                                          names[-1])
        layout = kind[1]
        if self._pending and (run is not self._pending_run or kind != self._pending_kind):
            self.flush()
        if not self._pending:
            self._pending_run, self._pending_kind, self._pending_start_s = run, kind, float(time_s[0])
        self._pending_end_s = float(time_s[-1]) + run.offset_s
        # a simulator's columns are views of one table: keep the table (one object, not one per column)
        self._pending.append(table if layout is not None else [columns[name] for name in names])
        self._pending_rows += len(time_s)
        if self._pending_rows >= BATCH_ROWS or float(time_s[-1]) - self._pending_start_s >= self._batch_s:
            self.flush()

    def flush(self) -> None:
        """Publishes the rows waiting in the batch."""
        if not self._pending:
            return
        parts, run, (names, layout) = self._pending, self._pending_run, self._pending_kind
        self._pending, self._pending_run, self._pending_rows = [], None, 0
        if layout is not None:
            table = parts[0] if len(parts) == 1 else np.concatenate(parts)
            columns = {name: table[:, index] for name, index in zip(names, layout)}
        elif len(parts) == 1:
            columns = {name: np.asarray(values, dtype=float) for name, values in zip(names, parts[0])}
        else:
            columns = {name: np.concatenate([part[j] for part in parts]).astype(float, copy=False)
                       for j, name in enumerate(names)}
        self._publish(run, columns)
        logs, self._pending_logs = self._pending_logs, []
        for at_s, level, text in logs:  # those after the batch's last row
            self._emit_log(at_s, level, text)

    def _publish(self, run: Run, columns: Mapping[str, np.ndarray]) -> None:
        """Every channel's messages for these rows, in chunks of robot time
        (each paced to the wall clock when live; trails and warnings between)."""
        robot_t = columns["time_s"]
        n = len(robot_t)
        view_s = robot_t + run.offset_s
        t_ns_array = np.rint(view_s * 1e9).astype(np.int64)
        t_ns = t_ns_array.tolist()
        col = dict(columns)
        odometry = all(c in col for c in ("odo_x_m", "odo_y_m", "odo_heading_rad"))
        truth = all(c in col for c in ("x_m", "y_m", "heading_rad"))
        if odometry and truth:
            col["odometry_heading_error_rad"] = _wrap_angle(col["odo_heading_rad"] - col["heading_rad"])
        streams: list[tuple[str, list, list]] = []   # (topic, messages, log functions)
        stamps = ch.timestamp_rows(t_ns_array)
        if odometry:
            odo = (col["odo_x_m"], col["odo_y_m"], col["odo_heading_rad"])
            if truth:
                world_odom = ch.world_to_odom((col["x_m"], col["y_m"], col["heading_rad"]), odo)
            else:
                world_odom = (np.zeros(n), np.zeros(n), np.zeros(n))
            streams.append(("/tf", ch.frame_transforms_rows(stamps, world_odom, odo), self._raw_logs["/tf"]))
            streams.append(("/pose/odometry", ch.pose_in_frame_rows(stamps, *odo),
                            self._raw_logs["/pose/odometry"]))
        if truth:
            streams.append(("/pose/true", ch.pose_in_frame_rows(stamps, col["x_m"], col["y_m"],
                                                                 col["heading_rad"]),
                            self._raw_logs["/pose/true"]))
        streams.append((ch.TELEMETRY_TOPIC, ch.telemetry_rows(col, robot_t), self._raw_logs[ch.TELEMETRY_TOPIC]))
        events = self._events(run, col)
        # chunks: the pacing's pieces when live, else the trails' period
        paced = self._pacer is not None
        chunk_s = self._pacer.chunk_s if paced else ch.TRAIL_PERIOD_S
        cut = np.flatnonzero(np.diff(np.floor(view_s / chunk_s))) + 1
        period = np.floor(view_s / ch.TRAIL_PERIOD_S).astype(np.int64).tolist()
        bounds = [0, *cut.tolist(), n]
        xy_true = ch.trail_points(col["x_m"], col["y_m"]) if truth else None
        xy_odo = ch.trail_points(col["odo_x_m"], col["odo_y_m"]) if odometry else None
        event_rows = sorted(events)
        done = 0
        try:
            if not paced:  # nobody watches the clock: each stream in one go, each channel in time order
                for topic, messages, logs in streams:
                    for log in logs:
                        for message, t in zip(messages, t_ns):
                            log(message, t)
                    self.messages[topic] += n
            for lo, hi in zip(bounds[:-1], bounds[1:]):
                if lo == hi:
                    continue
                if run.trail_period is not None and period[lo] != run.trail_period:
                    self._flush_trails(run)  # a trail segment per TRAIL_PERIOD_S window of the timeline
                if paced:
                    self._pacer.wait(float(view_s[lo]), t_ns[lo])
                    for topic, messages, logs in streams:
                        for log in logs:
                            for message, t in zip(messages[lo:hi], t_ns[lo:hi]):
                                log(message, t)
                        self.messages[topic] += hi - lo
                if xy_true is not None:
                    run.trails["true"].extend(xy_true[lo:hi])
                if xy_odo is not None:
                    run.trails["odometry"].extend(xy_odo[lo:hi])
                done = hi
                run.rows += hi - lo
                self.rows += hi - lo
                self._end_s = self._now_s = float(view_s[hi - 1])
                # this chunk's warnings and the logs that waited for it, in time order
                due = [(float(view_s[i]), level, text) for i in event_rows if lo <= i < hi for level, text in events[i]]
                while self._pending_logs and self._pending_logs[0][0] <= self._end_s + 1e-12:
                    due.append(self._pending_logs.pop(0))
                for at_s, level, text in sorted(due, key=lambda entry: entry[0]):
                    self._emit_log(at_s, level, text)
                self._now_s = float(view_s[hi - 1])
                run.trail_period = period[hi - 1]
        finally:
            if done < n:  # interrupted: the timeline ends at the last row published
                self._end_s = float(view_s[done - 1]) if done else self._end_s

    def _events(self, run: Run, col: Mapping[str, np.ndarray]) -> dict[int, list[tuple[str, str]]]:
        """Warnings at the rows where a counter or a flag changes (vectorised)."""
        events: dict[int, list[tuple[str, str]]] = {}

        def changes(name: str, rule: Callable[[np.ndarray, np.ndarray], np.ndarray], text: Callable[[int], str]):
            if name not in col:
                return
            values = col[name]
            before = np.concatenate([[run.last.get(name, values[0])], values[:-1]])
            for i in np.flatnonzero(rule(before, values)).tolist():
                events.setdefault(i, []).append(("warning", text(i)))
            run.last[name] = float(values[-1])

        t = col["time_s"]
        where = (lambda i: f" at ({col['x_m'][i]:.3f}, {col['y_m'][i]:.3f}) m") if "x_m" in col else (lambda i: "")
        changes("collisions", lambda a, b: b > a,
                lambda i: f"wall contact {int(col['collisions'][i])} at robot time {t[i]:.3f} s{where(i)}")
        changes("imu_trusted", lambda a, b: (a > 0.5) & (b < 0.5),
                lambda i: f"the core stopped trusting the IMU at robot time {t[i]:.3f} s")
        changes("timed_out", lambda a, b: (a < 0.5) & (b > 0.5),
                lambda i: f"the firmware's command timeout stopped the motors at robot time {t[i]:.3f} s")
        return events

    def _flush_trails(self, run: Run | None = None) -> None:
        run = run if run is not None else (self.runs[-1] if self.runs else None)
        if run is None or all(len(points) < 2 for points in run.trails.values()):
            return
        t_ns = self.now_ns
        self._emit("/scene/trails", ch.trail_segments(t_ns, run.segment, run.index, run.trails), t_ns,
                   replay="append")
        run.segment += 1
        for kind, points in run.trails.items():
            run.trails[kind] = points[-1:]  # the next segment starts where this one ends

    def record_run(self, label: str, columns: Mapping[str, Sequence[float]], *, profile=None, maze=None) -> Run:
        """A whole run at once (a SimLog's columns, as ``botlab sim`` makes it)."""
        times = columns.get("time_s", ())
        run = self.begin_run(label, profile=profile, first_time_s=float(times[0]) if len(times) else 0.0)
        if maze is not None:
            self.scene_maze(maze)
        self.record(run, columns)
        self.flush()
        return run

    # --- robots --------------------------------------------------------------
    def wrap(self, factory: Callable[..., Any]) -> Callable[..., Any]:
        """A factory of the same robots, each recorded as a run of this session."""
        def make(firmware, **options):
            return ViewedRobot(factory(firmware, **options), self, options)
        return make

    # --- the end -------------------------------------------------------------
    def close(self, keep: bool = True) -> Path | None:
        """Finishes the view: the MCAP file renamed into place (keep and rows
        recorded) or removed; the live server stopped.  Returns the file written."""
        if self.closed:
            return None
        written = None
        try:
            if keep:
                self.flush()
                self._flush_trails()
            self.closed = True
            if self._writer is not None:
                self._writer.close()
                self._writer = None
                if keep and self.rows:
                    self._output.commit()
                    written = self.mcap_path
                    self._announce(f"wrote {self.mcap_path} ({sum(self.messages.values())} messages, "
                                   f"{self.rows} rows of {len(self.runs)} run(s))")
                elif keep:
                    self._announce(f"--mcap {self.mcap_path}: nothing was driven, so no file was written")
        finally:
            self.closed = True
            if self._output is not None and not self._output.done:
                self._output.discard()
            if self.live is not None:
                self.live.stop(drain_s=DRAIN_S if keep else 0.0)
            if self in _OPEN:
                _OPEN.remove(self)
        return written

    def __enter__(self) -> "ViewSession":
        return self

    def __exit__(self, exc_type, *_exc) -> None:
        self.close(keep=exc_type is None or not issubclass(exc_type, KeyboardInterrupt) or self.keep_on_stop)


class ViewedFaults:
    """A robot's fault injection, each injection logged as a warning."""

    def __init__(self, faults, robot: "ViewedRobot") -> None:
        self._faults = faults
        self._robot = robot

    def imu_fault(self, fault: str, after_s: float = 0.0) -> float:
        at_s = self._faults.imu_fault(fault, after_s)
        self._robot._note("warning", f"IMU fault {fault!r} injected, striking at robot time {at_s:.3f} s")
        return at_s

    def hand_turn(self, rate_rad_s: float) -> None:
        self._faults.hand_turn(rate_rad_s)
        self._robot._note("warning", f"robot lifted and turned by hand at {rate_rad_s:+.3g} rad/s" if rate_rad_s
                          else "robot put down (hand turn ended)")


class ViewedRobot:
    """A robot whose rows go to a view session; the robot itself is untouched
    (every other attribute is the robot's)."""

    def __init__(self, robot, session: ViewSession, options: Mapping[str, Any]) -> None:
        object.__setattr__(self, "_robot", robot)
        object.__setattr__(self, "_session", session)
        object.__setattr__(self, "_options", dict(options))
        object.__setattr__(self, "_run", None)
        object.__setattr__(self, "_command", None)
        object.__setattr__(self, "_command_since_s", 0.0)
        object.__setattr__(self, "faults", None if robot.faults is None else ViewedFaults(robot.faults, self))

    def __getattr__(self, name: str):
        return getattr(self._robot, name)

    def __setattr__(self, name: str, value) -> None:
        setattr(self._robot, name, value)  # e.g. a LinkRobot's latencies_s

    @property
    def time_s(self) -> float:
        return self._robot.time_s

    def _label(self) -> str:
        robot = self._robot
        parts = [robot.profile.name, "simulated" if robot.has_truth else "on a link",
                 f"heading source {robot.firmware_config.heading_source}"]
        for key in ("seed", "terrain"):
            if key in self._options:
                parts.append(f"{key} {self._options[key]}")
        maze = self._options.get("maze")
        if maze is not None:
            parts.append(f"maze {maze.name}")
        return ", ".join(str(p) for p in parts)

    def _ensure_run(self) -> Run:
        if self._run is None:
            session = self._session
            maze = self._options.get("maze")
            run = session.begin_run(self._label(), profile=self._robot.profile, first_time_s=self._robot.time_s)
            object.__setattr__(self, "_run", run)
            if maze is not None:
                session.scene_maze(maze)
        return self._run

    def _note(self, level: str, text: str) -> None:
        run = self._ensure_run()
        self._session.log(level, text, at_s=self._robot.time_s + run.offset_s)

    def command(self, command) -> None:
        self._robot.command(command)
        previous = self._command
        if previous is not None and vars(command) == vars(previous):  # the same command again
            return
        now_s = self._robot.time_s
        if previous is None or previous.mode != command.mode or now_s - self._command_since_s >= PHASE_MIN_S:
            self._note("info", f"command {describe_command(command)}")
        object.__setattr__(self, "_command", command)
        object.__setattr__(self, "_command_since_s", now_s)

    def advance(self, duration_s: float):
        run = self._run if self._run is not None else self._ensure_run()
        telemetry = self._robot.advance(duration_s)
        self._session.record(run, telemetry.columns)
        return telemetry

    def run_plan(self, steps):
        """The robot's own plan run; its rows, and a note where each step began, go to the session."""
        run = self._run if self._run is not None else self._ensure_run()
        plan = self._robot.run_plan(steps)
        for result in plan.steps:
            if result.outcome == "not_run":
                continue
            ended = "" if result.outcome == "completed" else f" ({result.outcome.replace('_', ' ')})"
            level = "warning" if result.outcome in ("timed_out", "aborted") else "info"
            self._session.log(level, describe_step(result.step) + ended, at_s=result.start_s + run.offset_s)
        self._session.record(run, plan.telemetry.columns)
        return plan

    def reset_odometry(self) -> None:
        self._robot.reset_odometry()
        self._note("info", "odometry reset")


def board_row(board, messages: Sequence[tuple[str, Mapping[str, Any]]]) -> dict[str, list[float]]:
    """One served pass as a row: the board's truth, and what it published,
    read back as a host reads it (botlab.mbot.wheels: each wheel's own sense
    to the robot's)."""
    from botlab.mbot.wheels import from_link

    truth = board.truth
    row = {name: [truth[name]] for name in ("time_s", "x_m", "y_m", "heading_rad", "heading_unwrapped_rad",
                                            "rim_left_m_s", "rim_right_m_s", "ground_left_m_s", "ground_right_m_s")}
    radius = board.wheel_radius_m
    for channel, fields in messages:
        if channel == "MBOT_ODOMETRY":
            row.update(odo_x_m=[fields["x"]], odo_y_m=[fields["y"]], odo_heading_rad=[fields["theta"]])
        elif channel == "MBOT_MOTOR_VEL":
            left, right = from_link(fields["velocity"], board.polarity)
            row.update(measured_left_m_s=[left * radius], measured_right_m_s=[right * radius])
        elif channel == "MBOT_MOTOR_PWM":
            left, right = from_link(fields["pwm"], board.polarity)
            row.update(duty_left=[left], duty_right=[right])
        elif channel == "MBOT_IMU":
            row.update(gyro_z_rad_s=[fields["gyro"][2]], imu_yaw_rad=[fields["angles_rpy"][2]])
        elif channel == "MBOT_VEL":
            row.update(measured_v_m_s=[fields["vx"]], measured_w_rad_s=[fields["wz"]])
    return row


def watch_board(session: ViewSession, board) -> Run:
    """Records every main-loop pass of a served board (botlab.mbot.board.Board,
    as ``botlab serve`` runs it) that published: its truth and its messages, at
    the board's time.  The board's ``step`` is wrapped on this instance only."""
    run = session.begin_run(f"{board.profile.name} served as an MBot board, {board.profile.control_rate_hz:g} Hz "
                            f"main loop", profile=board.profile, first_time_s=board.time_s)
    step = board.step

    def observed_step():
        messages = step()
        if messages:
            session.record(run, board_row(board, messages))
        return messages

    board.step = observed_step
    return run


__all__ = ["PHASE_MIN_S", "Run", "ViewSession", "ViewedRobot", "board_row", "close_open_sessions",
           "describe_command", "watch_board"]
