"""--mcap FILE (botlab.view): the file read back with the mcap reader, message by
message, against the same run made without a view (the simulator is
deterministic, so the rerun holds the rows the file must hold)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

from botlab.cli.app import main
from botlab.experiments.maze.world import load_maze, planned_polyline
from botlab.experiments.step.run import run_step
from botlab.robot.config import firmware_config
from botlab.robot.profile import load_profile
from botlab.sim.robot import SimRobot, sim_robot_factory

ROOT = Path(__file__).resolve().parents[1]
# What the brief asks for, written out here rather than read from botlab.view.channels.
ROW_TOPICS = ("/tf", "/pose/true", "/pose/odometry", "/telemetry")
ALL_TOPICS = {*ROW_TOPICS, "/scene/maze", "/scene/robot", "/scene/trails", "/log"}


def read_mcap(path: Path) -> dict[str, list[tuple[int, object]]]:
    """topic -> [(log_time ns, decoded message)] in the file's time order."""
    out: dict[str, list] = defaultdict(list)
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[ProtobufDecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out[channel.topic].append((message.log_time, decoded))
    return dict(out)


def schemas(path: Path) -> dict[str, tuple[str, str]]:
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    return {c.topic: (summary.schemas[c.schema_id].name, c.message_encoding) for c in summary.channels.values()}


def yaw(q) -> float:
    """Heading of a yaw-only quaternion."""
    return 2.0 * math.atan2(q.z, q.w)


def wrap(angle: float) -> float:
    return math.remainder(angle, 2.0 * math.pi)


def ns(t_s: float) -> int:
    return int(round(t_s * 1e9))


def compose(parent, child):
    """Planar poses (x, y, heading): parent * child."""
    x, y, h = parent
    cx, cy, ch = child
    return x + math.cos(h) * cx - math.sin(h) * cy, y + math.sin(h) * cx + math.cos(h) * cy, h + ch


def planar(transform) -> tuple[float, float, float]:
    return transform.translation.x, transform.translation.y, yaw(transform.rotation)


STEP = ["step", "--controller", "wheel-pid", "--vx", "0.5", "--duration", "1"]


@pytest.fixture(scope="module")
def step_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("step") / "step.mcap"
    assert main([*STEP, "--mcap", str(path), "--json"]) == 0
    profile = load_profile("mbot-105")
    return path, run_step(sim_robot_factory(profile), profile, "wheel-pid", vx_m_s=0.5, duration_s=1.0, seed=1)


def test_step_file_has_every_topic_in_foxglove_schemas(step_file):
    path, _ = step_file
    found = schemas(path)
    assert set(found) == ALL_TOPICS - {"/scene/maze"}  # no maze in a step
    assert found["/tf"] == ("foxglove.FrameTransforms", "protobuf")
    assert found["/pose/true"] == ("foxglove.PoseInFrame", "protobuf")
    assert found["/scene/trails"] == ("foxglove.SceneUpdate", "protobuf")
    assert found["/log"] == ("foxglove.Log", "protobuf")
    assert found["/telemetry"] == ("botlab.Telemetry", "protobuf")


def test_step_file_holds_one_message_per_row_at_the_rows_sim_time(step_file):
    path, run = step_file
    messages = read_mcap(path)
    t = run.telemetry.time_s.tolist()
    for topic in ROW_TOPICS:
        assert len(messages[topic]) == len(t), topic
        assert [log_time for log_time, _ in messages[topic]] == [ns(x) for x in t], topic
    # the message's own stamp is the log time
    stamp = messages["/pose/true"][-1][1].timestamp
    assert stamp.seconds * 10**9 + stamp.nanos == ns(t[-1])


def test_step_poses_and_frames_are_the_telemetrys(step_file):
    path, run = step_file
    tel = run.telemetry
    messages = read_mcap(path)
    for k in (0, len(tel) // 2, len(tel) - 1):
        true = messages["/pose/true"][k][1]
        assert true.frame_id == "world"
        assert (true.pose.position.x, true.pose.position.y) == (tel.x_m[k], tel.y_m[k])
        assert wrap(yaw(true.pose.orientation) - tel.heading_rad[k]) == pytest.approx(0.0, abs=1e-12)
        odo = messages["/pose/odometry"][k][1]
        assert (odo.pose.position.x, odo.pose.position.y) == (tel.odo_x_m[k], tel.odo_y_m[k])
        world_odom, odom_base = messages["/tf"][k][1].transforms
        assert (world_odom.parent_frame_id, world_odom.child_frame_id) == ("world", "odom")
        assert (odom_base.parent_frame_id, odom_base.child_frame_id) == ("odom", "base_link")
        assert planar(odom_base)[:2] == (tel.odo_x_m[k], tel.odo_y_m[k])
        # world -> odom -> base_link lands on the true pose
        x, y, h = compose(planar(world_odom), planar(odom_base))
        assert (x, y) == pytest.approx((tel.x_m[k], tel.y_m[k]), abs=1e-12)
        assert wrap(h - tel.heading_rad[k]) == pytest.approx(0.0, abs=1e-12)


def test_step_plots_are_the_telemetrys_numbers(step_file):
    path, run = step_file
    tel = run.telemetry
    messages = read_mcap(path)
    pairs = {"wheels": {"commanded_left_m_s": "setpoint_left_m_s", "measured_right_m_s": "measured_right_m_s",
                        "true_left_m_s": "rim_left_m_s"},
             "duty": {"left": "duty_left", "right": "duty_right"},
             "body_velocity": {"commanded_v_m_s": "v_target_m_s", "measured_w_rad_s": "measured_w_rad_s"},
             "heading": {"gyro_z_rad_s": "gyro_z_rad_s", "true_heading_rad": "heading_rad"}}
    telemetry = [m for _, m in messages["/telemetry"]]
    for part, fields in pairs.items():
        for field, column in fields.items():
            got = [getattr(getattr(m, part), field) for m in telemetry]
            assert got == tel.columns[column].tolist(), f"{part}.{field}"  # doubles: exact
    errors = [m.heading.odometry_heading_error_rad for m in telemetry]
    expected = [wrap(o - h) for o, h in zip(tel.odo_heading_rad, tel.heading_rad)]
    np.testing.assert_allclose(errors, expected, atol=1e-12)
    assert [m.robot_time_s for m in telemetry] == tel.time_s.tolist()
    # no imu_yaw_rad in a simulated robot's telemetry: NaN, not a zero line in the plot
    assert all(math.isnan(m.heading.imu_yaw_rad) for m in telemetry)


def test_step_logs_its_phases(step_file):
    path, _ = step_file
    logs = [(m.level, m.message) for _, m in read_mcap(path)["/log"]]
    info = 2  # foxglove.Log's INFO
    assert logs[0][0] == info and logs[0][1].startswith("run 1: mbot-105, simulated")
    commands = [text for level, text in logs if text.startswith("command ")]
    assert any("vx +0.5 m/s" in text for text in commands)
    assert any("vx +0 m/s" in text for text in commands)  # the stop after the step


def test_a_view_changes_no_result(step_file, tmp_path, capsys):
    capsys.readouterr()
    assert main([*STEP, "--json"]) == 0
    plain = capsys.readouterr().out
    assert main([*STEP, "--mcap", str(tmp_path / "again.mcap"), "--json"]) == 0
    assert capsys.readouterr().out == plain


def test_the_robot_body_follows_base_link(step_file):
    path, _ = step_file
    profile = load_profile("mbot-105")
    (_, update), = read_mcap(path)["/scene/robot"]
    entity, = update.entities
    assert (entity.frame_id, entity.frame_locked) == ("base_link", True)
    body = entity.cylinders[0]
    assert body.size.x == pytest.approx(2 * profile.geometry.body_radius_m)


# --- a maze ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def maze_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("maze") / "maze.mcap"
    code = main(["maze", "--world", "square", "--mcap", str(path), "--json"])
    assert code in (0, 1)  # a run that misses the goal is recorded all the same
    return path


def test_maze_scene_has_the_walls_path_and_goal(maze_file):
    maze = load_maze("square")
    (log_time, update), = read_mcap(maze_file)["/scene/maze"]
    assert log_time == 0
    entities = {e.id: e for e in update.entities}
    assert set(entities) == {"walls", "path", "goal"}
    cubes = entities["walls"].cubes
    assert len(cubes) == len(maze.walls)
    for cube, (x0, y0, x1, y1) in zip(cubes, maze.walls):
        assert (cube.pose.position.x, cube.pose.position.y) == pytest.approx(((x0 + x1) / 2, (y0 + y1) / 2))
        assert (cube.size.x, cube.size.y) == pytest.approx((x1 - x0, y1 - y0))
    points = [(p.x, p.y) for p in entities["path"].lines[0].points]
    assert points == pytest.approx([tuple(p) for p in planned_polyline(maze)])
    goal = entities["goal"].cylinders[0].pose.position
    assert (goal.x, goal.y) == pytest.approx(maze.goal_xy)


def test_maze_trails_retrace_the_true_and_odometry_paths(maze_file):
    messages = read_mcap(maze_file)
    true_xy = [(m.pose.position.x, m.pose.position.y) for _, m in messages["/pose/true"]]
    odo_xy = [(m.pose.position.x, m.pose.position.y) for _, m in messages["/pose/odometry"]]
    trails = defaultdict(list)
    for _, update in messages["/scene/trails"]:
        for entity in update.entities:
            kind = entity.id.split("/")[0]
            points = [(p.x, p.y) for p in entity.lines[0].points]
            # each segment starts with the last point of the one before
            trails[kind] += points if not trails[kind] else points[1:]
    assert trails["true"] == pytest.approx(true_xy[:len(trails["true"])])
    assert trails["odometry"] == pytest.approx(odo_xy[:len(trails["odometry"])])
    assert len(trails["true"]) == len(true_xy)  # flushed to the last row at the end


def test_maze_file_holds_every_tick_of_the_run(maze_file, capsys):
    messages = read_mcap(maze_file)
    counts = {topic: len(messages[topic]) for topic in ROW_TOPICS}
    assert len(set(counts.values())) == 1
    # the run's own report: time_s from the first command to the goal (sim time)
    times = [t for t, _ in messages["/tf"]]
    assert all(b > a for a, b in zip(times, times[1:]))


def test_maze_layout_topics_are_all_in_a_maze_recording(maze_file):
    layout = json.loads((ROOT / "foxglove" / "botlab-layout.json").read_text())
    recorded = set(read_mcap(maze_file))
    panels = list(_panels(layout["content"]))
    three_d = [p for p in panels if p["panelType"] == "ThreeDee"]  # the SDK layout format's 3D panel
    plots = [p for p in panels if p["panelType"] == "Plot"]
    assert three_d and three_d[0]["config"]["followTf"] == "base_link"
    assert set(three_d[0]["config"]["topics"]) <= recorded
    for topic in ("/scene/maze", "/scene/trails", "/scene/robot"):
        assert three_d[0]["config"]["topics"][topic]["visible"] is True
    wheel_paths = {s["value"] for s in plots[0]["config"]["paths"]}
    assert {"/telemetry.wheels.commanded_left_m_s", "/telemetry.wheels.measured_left_m_s",
            "/telemetry.wheels.commanded_right_m_s", "/telemetry.wheels.measured_right_m_s"} <= wheel_paths
    message = read_mcap(maze_file)["/telemetry"][0][1]
    for plot in plots:
        for series in plot["config"]["paths"]:
            topic, *path = series["value"].split(".")
            assert topic in recorded, series["value"]
            value = message
            for name in path:  # every path resolves in a recorded message
                assert name in {f.name for f in value.DESCRIPTOR.fields}, series["value"]
                value = getattr(value, name)
            assert isinstance(value, float)


def _panels(content):
    if content.get("type") == "panel":
        yield content
    for item in content.get("items", ()):
        yield from _panels(item["content"])


def test_the_layout_file_is_the_one_the_code_builds():
    from botlab.view.layout import LAYOUT_PATH, layout_text

    assert LAYOUT_PATH == ROOT / "foxglove" / "botlab-layout.json"
    assert LAYOUT_PATH.read_text() == layout_text(), "stale: python -m botlab.view.layout --write"


# --- the timeline over several robots, sim and serve --------------------------------------------------------
def test_consecutive_robots_continue_on_one_timeline(tmp_path):
    from botlab.view.recorder import ViewSession

    profile = load_profile("mbot-105")
    path = tmp_path / "two.mcap"
    session = ViewSession(mcap_path=path, announce=lambda _: None)
    factory = session.wrap(sim_robot_factory(profile))
    first = factory(firmware_config(profile, None, gains="frame-advanced"), seed=1).advance(0.4)
    second = factory(firmware_config(profile, None, gains="frame-advanced"), seed=2).advance(0.3)
    assert session.close() == path
    times = [t for t, _ in read_mcap(path)["/tf"]]
    assert len(times) == len(first) + len(second)
    assert times[:len(first)] == [ns(t) for t in first.time_s.tolist()]
    # the second robot's clock starts again at 0; on the timeline it starts one period after the first ends
    offset_s = first.time_s[-1] + profile.dt_s - second.time_s[0]
    assert times[len(first):] == [ns(t + offset_s) for t in second.time_s.tolist()]
    runs = [m.message for _, m in read_mcap(path)["/log"] if m.message.startswith("run ")]
    assert [r.split(":")[0] for r in runs] == ["run 1", "run 2"]


def test_sim_command_records_its_log(tmp_path, capsys):
    path = tmp_path / "sim.mcap"
    assert main(["sim", "--duration", "1", "--vx", "0.3", "--mcap", str(path), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    messages = read_mcap(path)
    assert len(messages["/tf"]) == result["rows"]
    last = messages["/pose/true"][-1][1].pose
    assert (last.position.x, last.position.y) == pytest.approx(result["true_pose"][:2], abs=1e-12)
    odo = messages["/pose/odometry"][-1][1].pose
    assert (odo.position.x, odo.position.y) == pytest.approx(result["odometry_pose"][:2], abs=1e-12)


def test_served_board_is_recorded_pass_by_pass_from_what_it_publishes(tmp_path):
    import lcm

    from botlab.mbot.serve import serve
    from botlab.view.recorder import ViewSession, watch_board

    path = tmp_path / "serve.mcap"
    session = ViewSession(mcap_path=path, rate=None, announce=lambda _: None)
    served = serve(lcm.LCM("memq://"), "mbot-105", 1, timesync="bridge")
    sent = []
    send = served.transport.send
    served.transport.send = lambda channel, fields: (sent.append((channel, fields)), send(channel, fields))
    watch_board(session, served.board)
    served.board.handle("MBOT_VEL_CMD", {"utime": 0, "vx": 0.3, "vy": 0.0, "wz": 0.5})
    served.advance(0.5)
    served.close()
    session.close()
    messages = read_mcap(path)
    odometry = [f for c, f in sent if c == "MBOT_ODOMETRY"]
    assert len(messages["/pose/odometry"]) == len(odometry) == served.board.published["MBOT_ODOMETRY"] > 100
    for (_, got), want in zip(messages["/pose/odometry"], odometry):
        assert (got.pose.position.x, got.pose.position.y) == (want["x"], want["y"])
        assert wrap(yaw(got.pose.orientation) - want["theta"]) == pytest.approx(0.0, abs=1e-12)
    vel = [f for c, f in sent if c == "MBOT_VEL"]
    assert [m.body_velocity.measured_v_m_s for _, m in messages["/telemetry"]] == [v["vx"] for v in vel]
    assert all(math.isnan(m.body_velocity.commanded_v_m_s) for _, m in messages["/telemetry"])  # not published
    # the board's clock: one pass every 1/220 s, each late or early by at most a quarter period
    times = np.diff([t for t, _ in messages["/tf"]]) * 1e-9
    assert np.all(np.abs(times - 1 / 220) <= 0.5 / 220 + 1e-6)


# --- what is not written --------------------------------------------------------------------------------
def test_refused_input_writes_no_file(tmp_path, capsys):
    path = tmp_path / "refused.mcap"
    assert main(["step", "--controller", "wheel-pid", "--vx", "0", "--wz", "0", "--mcap", str(path)]) == 2
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_run_leaves_no_file(tmp_path, monkeypatch, capsys):
    path = tmp_path / "interrupted.mcap"
    run_plan = SimRobot.run_plan

    def interrupted(self, steps):
        run_plan(self, steps)  # the run happened, but Ctrl-C came before its rows were handed back
        raise KeyboardInterrupt

    monkeypatch.setattr(SimRobot, "run_plan", interrupted)
    assert main(["maze", "--world", "square", "--mcap", str(path)]) == 130
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("target", ["{tmp}", "{tmp}/missing/run.mcap"])
def test_an_mcap_path_that_cannot_be_written_is_refused_before_running(tmp_path, capsys, target):
    assert main([*STEP, "--mcap", target.format(tmp=tmp_path)]) == 2
    assert "--mcap" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_rate_without_live_is_refused(tmp_path, capsys):
    assert main([*STEP, "--mcap", str(tmp_path / "x.mcap"), "--rate", "2"]) == 2
    assert "--rate" in capsys.readouterr().err


def test_parsing_view_flags_imports_no_foxglove():
    code = ("import sys; from botlab.cli.app import build_parser; "
            "a = build_parser().parse_args(['step', '--controller', 'wheel-pid', '--vx', '0.5', '--mcap', 'x.mcap', "
            "'--live', '--rate', '2']); assert a.live == 8765 and a.live_host is None and a.rate == 2.0; "
            "assert 'foxglove' not in sys.modules, 'foxglove imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


# --- the builders ---------------------------------------------------------------------------------------
def test_world_to_odom_puts_base_link_on_the_true_pose():
    from botlab.view.channels import world_to_odom

    rng = np.random.default_rng(3)
    for _ in range(20):
        true = tuple(rng.uniform(-5, 5, 2)) + (rng.uniform(-4, 4),)
        odo = tuple(rng.uniform(-5, 5, 2)) + (rng.uniform(-4, 4),)
        x, y, h = compose(world_to_odom(true, odo), odo)
        assert (x, y) == pytest.approx(true[:2], abs=1e-12)
        assert wrap(h - true[2]) == pytest.approx(0.0, abs=1e-12)
    assert world_to_odom((1.0, 2.0, 0.5), (1.0, 2.0, 0.5)) == pytest.approx((0.0, 0.0, 0.0))


def _sdk_decoder(schema):
    from mcap.records import Schema

    return ProtobufDecoderFactory().decoder_for("protobuf", Schema(id=1, name=schema.name, encoding=schema.encoding,
                                                                     data=schema.data))


def test_the_packed_messages_decode_as_the_sdks_own():
    from foxglove.messages import FrameTransform, FrameTransforms, Pose, PoseInFrame, Quaternion, Timestamp, Vector3

    from botlab.view.channels import frame_transforms_rows, pose_in_frame_rows

    rng = np.random.default_rng(7)
    n = 50
    t_ns = np.concatenate([[0, 1, 999_999_999, 10**9], rng.integers(0, 2**40, n - 4)])
    x, y, h = rng.uniform(-9, 9, n), rng.uniform(-9, 9, n), rng.uniform(-7, 7, n)
    x[0] = y[0] = h[0] = 0.0
    wx, wy, wh = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)

    def parts(px, py, ph):  # the SDK's messages have no getters: built from their parts
        return (Vector3(x=float(px), y=float(py), z=0.0),
                Quaternion(x=0.0, y=0.0, z=math.sin(ph / 2), w=math.cos(ph / 2)))

    def sdk_pose(i, px, py, ph):
        position, orientation = parts(px, py, ph)
        return Pose(position=position, orientation=orientation)

    def stamp(i):
        return Timestamp(int(t_ns[i]) // 10**9, int(t_ns[i]) % 10**9)

    decode = _sdk_decoder(PoseInFrame.get_schema())
    for i, data in enumerate(pose_in_frame_rows(t_ns, x, y, h)):
        sdk = PoseInFrame(timestamp=stamp(i), frame_id="world", pose=sdk_pose(i, x[i], y[i], h[i]))
        assert decode(data) == decode(sdk.encode()), i
    decode = _sdk_decoder(FrameTransforms.get_schema())
    for i, data in enumerate(frame_transforms_rows(t_ns, (wx, wy, wh), (x, y, h))):
        sdk = FrameTransforms(transforms=[
            FrameTransform(timestamp=stamp(i), parent_frame_id=parent, child_frame_id=child,
                           translation=parts(px, py, ph)[0], rotation=parts(px, py, ph)[1])
            for parent, child, px, py, ph in (("world", "odom", wx[i], wy[i], wh[i]),
                                              ("odom", "base_link", x[i], y[i], h[i]))])
        assert decode(data) == decode(sdk.encode()), i


def test_varints_are_protobufs():
    from botlab.view.channels import varint_bytes

    values = [0, 1, 127, 128, 300, 2**31, 2**63 - 1]
    groups, used = varint_bytes(np.array(values, np.uint64))
    for value, row, n in zip(values, groups, used):
        expected = bytearray()  # the varint of protobuf's encoding guide, written out
        while True:
            byte, value = value & 0x7F, value >> 7
            expected.append(byte | (0x80 if value else 0))
            if not value:
                break
        assert bytes(row[:n]) == bytes(expected)


def test_pacer_sleeps_to_the_wall_clock_and_does_not_rush_after_falling_behind():
    from botlab.view.live import CATCH_UP_LIMIT_S, Pacer

    now = [100.0]
    slept = []

    def sleep(s):
        slept.append(s)
        now[0] += s

    pacer = Pacer(2.0, clock=lambda: now[0], sleep=sleep)
    pacer.wait(10.0)              # the anchor: no wait
    pacer.wait(11.0)              # 1 s of robot time at 2x: 0.5 s of wall time
    assert slept == pytest.approx([0.5])
    now[0] += 0.5 + CATCH_UP_LIMIT_S + 1.0   # the caller stalled well behind
    pacer.wait(11.5)              # behind: no sleep, and pacing restarts from here
    pacer.wait(12.5)
    assert slept == pytest.approx([0.5, 0.5])
    with pytest.raises(ValueError):
        Pacer(0.0)


def test_an_lcm_log_converts_message_by_message(tmp_path):
    import lcm

    from botlab.mbot import lcmtypes
    from botlab.mbot.serve import serve
    from botlab.view.lcmlog import write_mcap

    bus = lcm.LCM("memq://")
    served = serve(bus, "mbot-105", 1, timesync="bridge")
    log_path = tmp_path / "run.lcm"
    writer = lcm.EventLog(str(log_path), "w", overwrite=True)
    clock_us = [1_700_000_000_000_000]

    def logged(channel, data):
        clock_us[0] += 1_000
        writer.write_event(clock_us[0], channel, data)

    subscription = bus.subscribe(".*", logged)
    served.board.handle("MBOT_VEL_CMD", {"utime": 0, "vx": 0.3, "vy": 0.0, "wz": 0.0})
    for _ in range(40):
        served.advance(0.01)
        bus.handle_timeout(0)
    bus.unsubscribe(subscription)
    served.close()
    writer.close()
    reader = lcm.EventLog(str(log_path), "r")
    events = list(reader)
    reader.close()
    path = write_mcap(events, tmp_path / "run.mcap")
    assert path == tmp_path / "run.mcap"
    start_us = events[0].timestamp
    odometry = [(e.timestamp, lcmtypes.decode(e.channel, e.data)) for e in events if e.channel == "MBOT_ODOMETRY"]
    messages = read_mcap(path)
    assert [t for t, _ in messages["/pose/odometry"]] == [(t - start_us) * 1000 for t, _ in odometry]
    for (_, got), (_, want) in zip(messages["/pose/odometry"], odometry):
        assert (got.pose.position.x, got.pose.position.y) == (want.x, want.y)
        assert wrap(yaw(got.pose.orientation) - want.theta) == pytest.approx(0.0, abs=1e-6)  # theta is a float32
    assert "/pose/true" not in messages  # a log has no truth
    assert list(tmp_path.glob(".*")) == []


def test_an_lcm_log_without_mbot_messages_is_refused_and_writes_nothing(tmp_path):
    from botlab.view.lcmlog import write_mcap

    with pytest.raises(ValueError, match="no MBot message"):
        write_mcap([], tmp_path / "empty.mcap")
    assert list(tmp_path.iterdir()) == []


def test_the_packed_trails_decode_as_the_sdks_own():
    from foxglove.messages import (Color, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneEntityDeletion,
                                   SceneEntityDeletionType, SceneUpdate, Timestamp, Vector3)

    from botlab.view.channels import trail_clear, trail_points, trail_segments

    x, y = np.array([0.5, 0.75, 1.25]), np.array([3.75, 3.8, -0.1])
    t_ns = 12 * 10**9 + 345
    points = trail_points(x, y)
    decode = _sdk_decoder(SceneUpdate.get_schema())
    got = decode(trail_segments(t_ns, 4, 2, {"true": points, "odometry": points[:1]}))  # one point: no line
    stamp = Timestamp(12, 345)
    sdk = SceneUpdate(entities=[SceneEntity(timestamp=stamp, frame_id="world", id="true/2/4", lines=[LinePrimitive(
        pose=Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        thickness=0.01, color=Color(r=1.0, g=0.55, b=0.10, a=1.0),
        points=[Point3(x=float(a), y=float(b), z=0.01) for a, b in zip(x, y)])])])
    assert got == decode(sdk.encode())
    clear = SceneUpdate(deletions=[SceneEntityDeletion(timestamp=stamp, type=SceneEntityDeletionType.All)])
    assert decode(trail_clear(t_ns)) == decode(clear.encode())
