"""The served plant's truth (botlab.mbot.truth; docs/mbot.md, "The served plant's
truth"): the socket beside a served link, its probe, and UMBmark over a link
measured by it in place of the tape."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import pytest
from lockstep import lockstep_link

from botlab.mbot.truth import POSE_KEYS, TruthProbe, TruthServer, TruthUnavailable, offer_truth, truth_path


def _pose(x: float = 0.0, y: float = 0.0, heading: float = 0.0, t: float = 0.0) -> dict:
    return {"time_s": t, "x_m": x, "y_m": y, "heading_rad": heading}


def test_the_probe_reads_what_the_serve_reads_at_each_request(tmp_path):
    poses = iter([_pose(0.5, -0.25, 1.0, 2.0), _pose(1.5, 0.75, -3.0, 4.0)])
    with TruthServer(tmp_path / "m.truth", lambda: next(poses)) as server, TruthProbe(server.path) as probe:
        assert probe.read() == _pose(0.5, -0.25, 1.0, 2.0)
        assert probe.pose() == (1.5, 0.75, -3.0)  # a second request on the same connection


def test_a_request_it_does_not_know_is_answered_with_an_error_not_a_hang_up(tmp_path):
    with TruthServer(tmp_path / "m.truth", _pose) as server:
        with socket.socket(socket.AF_UNIX) as sock:
            sock.settimeout(5.0)
            sock.connect(str(server.path))
            stream = sock.makefile("rwb")
            stream.write(b"teleport 1 2\npose\n")
            stream.flush()
            assert "unknown request" in json.loads(stream.readline())["error"]
            assert set(json.loads(stream.readline())) == set(POSE_KEYS)


def test_a_probe_that_hangs_up_unanswered_leaves_no_traceback_and_the_next_is_answered(tmp_path, capsys):
    with TruthServer(tmp_path / "m.truth", lambda: _pose(2.0)) as server:
        with socket.socket(socket.AF_UNIX) as rude:
            rude.connect(str(server.path))
            rude.sendall(b"pose\n" * 20000)  # more answers than a socket buffers, and none read
        deadline = time.monotonic() + 10.0
        while server._server.connections and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not server._server.connections  # its handler ended
        with TruthProbe(server.path) as probe:
            assert probe.pose()[0] == 2.0
    err = capsys.readouterr().err
    assert "Traceback" not in err and "Exception occurred" not in err, err


def test_a_plant_that_cannot_be_read_is_said_to_the_probe(tmp_path):
    def broken() -> dict:
        raise RuntimeError("closing")
    with TruthServer(tmp_path / "m.truth", broken) as server, TruthProbe(server.path) as probe:
        with pytest.raises(TruthUnavailable, match="could not be read: closing"):
            probe.read()
    with TruthServer(tmp_path / "n.truth", lambda: _pose(float("nan"))) as server, TruthProbe(server.path) as probe:
        with pytest.raises(TruthUnavailable, match="not finite"):
            probe.read()


def test_no_serve_there_or_one_that_stopped_is_a_clear_error(tmp_path):
    with pytest.raises(TruthUnavailable, match=r"no served plant answers there.*botlab serve"):
        TruthProbe(tmp_path / "none.truth").read()
    server = TruthServer(tmp_path / "m.truth", _pose)
    with TruthProbe(server.path, timeout_s=2.0) as probe:
        probe.read()
        server.close()  # it hangs up on its probes: they hear the end, not a silence as long as their timeout
        assert not server.path.exists()  # the socket goes with the serve
        with pytest.raises(TruthUnavailable, match="closed the socket"):
            probe.read()


def test_a_killed_serves_socket_is_replaced_and_anything_else_is_refused(tmp_path):
    stale = tmp_path / "m.truth"
    left = socket.socket(socket.AF_UNIX)
    left.bind(str(stale))  # bound, never served: what a killed serve leaves
    left.close()
    with TruthServer(stale, lambda: _pose(1.0)) as server, TruthProbe(server.path) as probe:
        assert probe.pose()[0] == 1.0
    kept = tmp_path / "k.truth"
    kept.write_text("a user's file")
    with pytest.raises(ValueError, match="exists and is not a served plant's truth socket"):
        TruthServer(kept, _pose)
    assert kept.read_text() == "a user's file"
    server, note = offer_truth(tmp_path / "k", _pose)  # the board is served all the same, without truth
    assert server is None and note.startswith("no ground truth offered: ")
    server, note = offer_truth(tmp_path / ("x" * 120), _pose)
    assert server is None and "at most 107 bytes" in note


def test_a_served_link_offers_the_plants_pose_and_takes_it_away_at_close(tmp_path):
    """The probe against the board's own record of its truth after a drive
    (a second reading of the same plant, through the socket)."""
    from botlab.core.drive import DriveCommand
    from botlab.mbot.link import LinkRobot
    from botlab.robot.config import firmware_config
    from botlab.robot.profile import load_profile

    link = tmp_path / "mbot_lcm"
    profile = load_profile("mbot-105")
    with lockstep_link(link) as (served, host):
        assert served.truth_socket == truth_path(link)
        assert served.summary()["truth_socket"] == str(truth_path(link))
        robot = LinkRobot(host, profile, firmware_config(profile))
        robot.command(DriveCommand.body("frame-advanced", 0.3, 0.5))
        robot.advance(1.0)
        with TruthProbe(truth_path(link)) as probe:
            answer = probe.read()
        truth = served.board.truth
        assert answer == {key: truth[key] for key in POSE_KEYS}
        assert answer["x_m"] > 0.2 and answer["heading_rad"] > 0.3  # it moved: not the start pose
    assert not truth_path(link).exists()


@pytest.fixture(scope="module")
def calibration():
    from botlab.experiments.calibrate.run import run_calibration
    from botlab.robot.profile import load_profile
    from botlab.sim.robot import sim_robot_factory

    profile = load_profile("mbot-105")
    return run_calibration(sim_robot_factory(profile), profile, seed=1).calibration


@pytest.mark.parametrize("seed", [1, 2])
def test_umbmark_over_a_link_measured_by_the_probe_finds_the_plants_corrections(tmp_path, calibration, seed):
    """UMBmark on the served board's link, the probe for the tape, against
    the known answer (true_corrections, from the plant's own radii and base)
    within docs/umbmark.md's 0.1 % and 0.5 %, and against the simulator's own
    UMBmark of the same seed (a second method: fresh robots that know their
    truth).  Measured apart: E_d 2e-7 and 2.1e-6, E_b 1.9e-6 and 4.5e-5, the
    straight run 0.11 and 0.45 mm (seeds 1, 2); bounds 1e-4 and 1 mm, about
    twice the worst (the link's latency moves the ends; lockstep: exact runs)."""
    from botlab.experiments.umbmark.run import run_umbmark, true_corrections
    from botlab.mbot.link import link_robot_factory
    from botlab.robot.profile import load_profile
    from botlab.sim.robot import sim_robot_factory

    profile = load_profile("mbot-105")
    link = tmp_path / "mbot_lcm"
    with lockstep_link(link, seed=seed) as (_, host), TruthProbe(truth_path(link)) as probe:
        run = run_umbmark(link_robot_factory(host, profile), profile, calibration, side_m=1.0, runs=1, seed=seed,
                          probe=probe)
    direct = run_umbmark(sim_robot_factory(profile), profile, calibration, side_m=1.0, runs=1, seed=seed)
    truth = true_corrections(profile, calibration.odometry)
    assert run.before.source == "truth" and run.straight.source == "truth"
    assert run.e_d == pytest.approx(truth["e_d"], rel=0.001)
    assert run.e_b == pytest.approx(truth["e_b"], rel=0.005)
    assert run.e_d == pytest.approx(direct.e_d, abs=1e-4)
    assert run.e_b == pytest.approx(direct.e_b, abs=1e-4)
    assert run.straight.true_m == pytest.approx(direct.straight.true_m, abs=1e-3)
    # the test driven again with the corrections, as in the simulator: the tenfold fall
    assert run.emax_syst_after_m is not None and run.emax_syst_after_m <= run.emax_syst_before_m / 10


def _botlab(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "botlab.cli", *args], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})


def test_truth_is_refused_without_a_link_with_the_tape_or_with_nobody_there(tmp_path):
    cal = tmp_path / "cal.toml"
    out = str(tmp_path / "out.toml")
    common = ("umbmark", "--robot", "mbot-105", "--out", out, "--runs", "1", "--side", "1")
    sim = _botlab(*common, "--truth", str(tmp_path / "m.truth"))
    assert sim.returncode == 2 and "--truth reads a served simulator's plant" in sim.stderr
    tape = _botlab(*common, "--link", f"serial:{tmp_path / 'm'}", "--truth", str(tmp_path / "m.truth"),
                   "--measured", str(cal))
    assert tape.returncode == 2 and "not both" in tape.stderr
    nobody = _botlab(*common, "--link", f"serial:{tmp_path / 'm'}", "--truth", str(tmp_path / "m.truth"))
    assert nobody.returncode == 2 and f"--truth {tmp_path / 'm.truth'}: no served plant answers there" in nobody.stderr
    assert "connecting" not in nobody.stderr  # refused before the link opened
    lab = _botlab("lab", "--robot", "mbot-105", "--out", str(tmp_path / "r"), "--link", f"serial:{tmp_path / 'm'}",
                  "--truth", str(tmp_path / "m.truth"))
    assert lab.returncode == 2 and "no served plant answers there" in lab.stderr and "connecting" not in lab.stderr
