"""What the host makes of the board's frames when some are lost on the way
(botlab.mbot.link; docs/mbot.md, "Lost frames"), and the host's commands with
--board-control.

The board is `botlab serve`'s Board on an in-process memq:// bus, stepped one
pass at a time by the host's own reads (the link's pump), so every run here is
the same whatever the machine's load: the board's clock advances only when the
host reads, and the losses are chosen, not suffered (LossyTransport drops every
n-th MBOT_ENCODERS message the host would have received)."""

from __future__ import annotations

import math
import time

import lcm
import pytest
from lockstep import memq_lockstep

from botlab.core.drive import DriveCommand
from botlab.experiments.step.run import run_step
from botlab.mbot import serve
from botlab.mbot.link import (LOSS_FAIL_FRACTION, LOSS_FAIL_GAP_S, LOSS_WARN_FRACTION, Link, LinkError, LinkLosses,
                              LinkRobot, link_robot_factory, report_losses)
from botlab.mbot.transport import BOARD_CHANNELS, LcmTransport, LossyTransport
from botlab.robot.config import firmware_config
from botlab.robot.profile import load_profile

PASS_S = 1.0 / 220.0
PROFILE = load_profile("mbot-105")


def _served(seed: int = 1, lose_every: int | None = None, encoder_timeout_s: float = 5.0):
    """(served board, host link, the lossy transport or None), on one memq bus."""
    lc = lcm.LCM("memq://")
    served = serve(lc, robot="mbot-105", seed=seed, record=True)
    transport = LcmTransport(lc, BOARD_CHANNELS, name="lcm:memq://")
    lossy = None
    if lose_every is not None:
        transport = lossy = LossyTransport(transport, every=lose_every, channels=("MBOT_ENCODERS",))
    host = Link(transport, send_timesync=True, pump=lambda: served.advance(PASS_S),
                encoder_timeout_s=encoder_timeout_s)
    host.wait_for_board(3.0, "no board")
    return served, host, lossy


def _open_loop_step(seed: int, lose_every: int | None):
    served, host, lossy = _served(seed, lose_every)
    start_s = served.board.time_s
    try:
        result = run_step(link_robot_factory(host, PROFILE), PROFILE, "open-loop", vx_m_s=0.5, wz_rad_s=0.0,
                          duration_s=2.0, seed=seed, terrain="mat", calibration=None)
        board_s = served.board.time_s - start_s
    finally:
        host.close()
        served.close()
    return result, host.losses, lossy, board_s


def test_lost_encoder_messages_lose_no_time_and_leave_the_step_as_it_was():
    """1 MBOT_ENCODERS message in 20 lost (5 %), the open-loop step of 0.5 m/s.

    Open loop, the board drives the same duties whatever the host samples, so
    the robot's motion is the same with and without losses; only the host's
    sampling windows differ.  With the lost messages' time counted, each
    window's speed is its counts over its true span, so the overshoot can move
    by the quantisation of one window's speed only: one count on one wheel in
    the shortest window (4 passes, 18.2 ms) moves the body speed (the wheels'
    mean) by 2 pi r / 1560 / 0.0182 s / 2 = 4.6 mm/s, 0.93 % of the set-point.
    Measured over seeds 1-8: at most 0.58 points (seed 1: 1.15 % -> 1.72 %).
    Before the fix (the lost messages' time dropped), seed 1 went to 21 %.
    The losses are counted exactly: the host's count is the filter's."""
    quantum_pct = 2 * math.pi * 0.042 / 1560 / (4 * PASS_S) / 2 / 0.5 * 100
    for seed in (1, 2):
        clean, clean_losses, _, _ = _open_loop_step(seed, None)
        lossy, losses, filter_, board_s = _open_loop_step(seed, 20)
        assert clean_losses.lost == 0 and clean_losses.gaps == 0
        assert losses.lost == filter_.lost > 0
        assert losses.fraction == pytest.approx(1 / 20, abs=0.002)
        assert abs(lossy.metrics.overshoot_pct - clean.metrics.overshoot_pct) <= quantum_pct, seed
        assert lossy.metrics.iae == pytest.approx(clean.metrics.iae, rel=0.05)
        # the time axis lost nothing: the host's clock ran with the board's, to a pass
        assert lossy.telemetry.time_s[-1] == pytest.approx(board_s, abs=PASS_S)


def test_the_host_clock_follows_the_board_through_losses_and_a_closed_loop_fails_past_the_bound():
    """Every 3rd ENCODERS lost (33 %, past the 25 % a run fails at).  With
    duties given the counts and their time stay exact and nothing waited on
    the lost samples: the run goes on, the host's time is the board's to a
    pass.  With the host's wheel PIDs in the loop it fails, robot stopped."""
    served, host, lossy = _served(lose_every=3)
    robot = LinkRobot(host, PROFILE, firmware_config(PROFILE))
    robot.command(DriveCommand.pwm(0.4, 0.4))
    start_s = served.board.time_s
    log = robot.advance(1.0)
    assert robot.time_s == pytest.approx(served.board.time_s - start_s, abs=2 * PASS_S)
    assert log.measured_left_m_s[-10:].mean() == pytest.approx(served.board.truth["rim_left_m_s"], rel=0.05)
    # each loss is one message alone here: every gap is seen; a gap's message
    # count is its span in nominal periods, which the loop's jitter (a quarter
    # period either way at each end) can round to one more now and then
    assert host.losses.gaps == lossy.lost
    assert lossy.lost <= host.losses.lost <= lossy.lost + 2
    robot.command(DriveCommand.wheels("wheel-pid", 0.2, 0.2))
    with pytest.raises(LinkError, match=r"MBOT_ENCODERS messages were lost on the way \(33\.\d %, more than 25 %\)"):
        robot.advance(2.0)
    # the failure stopped the robot: the board's last command (handled at its
    # next pass) is zero duty
    served.advance(PASS_S)
    assert served.board.held_command.duty_left == 0.0 and served.board.held_command.duty_right == 0.0
    host.close()
    served.close()


def test_a_long_gap_makes_the_run_meaningless_and_a_short_one_does_not():
    losses = LinkLosses(received=1000)
    losses.add_gap(5, 5 * PASS_S)
    assert losses.meaningless() is None
    losses.add_gap(23, LOSS_FAIL_GAP_S + 0.001)
    assert "0.101 s of the board's clock were lost in a row" in losses.meaningless()
    few = LinkLosses(received=50)
    few.add_gap(40, 0.09)  # 44 % of a sample too small to judge a fraction on
    assert few.meaningless() is None


def test_losses_are_warned_about_past_the_stated_fraction_and_reported_in_json(capsys, monkeypatch):
    from botlab.mbot import link as link_module

    quiet, noisy = LinkLosses(received=1000), LinkLosses(received=950)
    quiet.add_gap(1, PASS_S)          # 0.1 %: under the 1 % warning
    noisy.add_gap(50, 50 * PASS_S)    # 5 %
    for losses, warned in ((quiet, False), (noisy, True)):
        monkeypatch.setattr(link_module, "_OPENED_LOSSES", [("serial:/tmp/p", losses)])
        result = report_losses({"overshoot_pct": 1.0})
        err = capsys.readouterr().err
        assert ("warning: serial:/tmp/p lost 50 of 1000 MBOT_ENCODERS messages" in err) is warned
        assert result["link"]["frames_lost"] == losses.lost
        assert result["link"]["frames_received"] == losses.received
        assert result["link"]["loss_fraction"] == pytest.approx(losses.lost / (losses.lost + losses.received))
        assert result["link"]["warn_fraction"] == LOSS_WARN_FRACTION
        assert result["link"]["fail_fraction"] == LOSS_FAIL_FRACTION
    assert report_losses({"x": 1}) == {"x": 1}  # taken once: no link, no key


def test_a_host_that_was_not_scheduled_for_a_while_reads_what_waited_before_judging_the_silence():
    """The encoder timeout is about the board: a host that did not run for
    longer than it (a loaded machine) finds the messages waiting and goes on."""
    served, host, _ = _served(encoder_timeout_s=0.2)
    robot = LinkRobot(host, PROFILE, firmware_config(PROFILE))
    robot.command(DriveCommand.pwm(0.3, 0.3))
    real_on_message = robot._on_message
    stalled = []

    def on_message(channel, fields):
        if channel == "MBOT_MOTOR_PWM" and not stalled and robot.time_s > 0.2:  # after a pass's ENCODERS
            stalled.append(True)
            time.sleep(0.3)  # the host is not scheduled: past the 0.2 s timeout
        return real_on_message(channel, fields)

    robot._on_message = on_message
    log = robot.advance(0.6)
    assert stalled and len(log) == 30
    host.close()
    served.close()


def test_board_control_pwm_commands_are_in_each_wheels_own_sense():
    """--board-control with a duty command: MBOT_MOTOR_PWM_CMD carries the
    H-bridge duties, the right wheel's mirrored (polarity -1), so both wheels
    of the served board drive the robot forward."""
    served, host, _ = _served()
    sent = []
    real_send = host.transport.send

    def send(channel, fields):
        sent.append((channel, dict(fields)))
        real_send(channel, fields)

    host.transport.send = send
    robot = LinkRobot(host, PROFILE, firmware_config(PROFILE), board_control=True)
    robot.command(DriveCommand.pwm(0.3, 0.3))
    robot.advance(0.5)
    truth = served.board.truth
    host.close()
    served.close()
    pwm = [fields["pwm"] for channel, fields in sent if channel == "MBOT_MOTOR_PWM_CMD"]
    assert pwm[0] == pytest.approx([0.3, -0.3, 0.0])
    assert truth["rim_left_m_s"] > 0.1 and truth["rim_right_m_s"] > 0.1


class _UntimedLinkRobot(LinkRobot):
    """A LinkRobot that does not report its duties' latency (as before issue 18)."""

    duty_latency_s = property(lambda self: None, lambda self, value: None)


def _identified_dead_times(lag_passes: int, robot_class=LinkRobot):
    """identify() over the memq link, the board running 1 + lag_passes passes
    for each host read: the host's duties reach the motors that much later."""
    from botlab.tune.identify import identify

    with memq_lockstep("mbot-105", seed=1, passes_per_read=1 + lag_passes) as (_, host):
        models = identify(robot_class(host, PROFILE, firmware_config(PROFILE)), "link")
    return {(w, d): models.model(w, d).dead_time_s for w in ("left", "right") for d in ("forward", "reverse")}


def test_identification_times_the_step_from_the_board_so_the_links_latency_adds_no_dead_time():
    """The tune's dead time over the link must not depend on how late the
    host's duties arrive (a loaded machine: tests/test_tune_cli.py once measured
    0.053 s against 0.049 s).  Here the lag is made, not suffered: 9 passes per
    host read against 1, a latency of 10-30 ms of board time more.  The step is
    timed from the board's report of driving the new duties, so the dead times
    agree to within the report's granularity, a pass, and the sampling's phase
    (measured: within 1.6 ms); the bound is 10 ms, half a control period.
    Timed from the host's command instead (as before), the latency is in the
    dead time: 0.035-0.037 s become 0.058-0.065 s, 21-29 ms more."""
    prompt, late = _identified_dead_times(0), _identified_dead_times(8)
    for key in prompt:
        assert abs(late[key] - prompt[key]) < 0.010, key
    untimed_prompt, untimed_late = _identified_dead_times(0, _UntimedLinkRobot), _identified_dead_times(8, _UntimedLinkRobot)
    assert min(untimed_late[key] - untimed_prompt[key] for key in prompt) > 0.015


def test_a_board_that_stopped_the_motors_on_its_own_fails_the_run():
    """The board's watchdog (no TIMESYNC for 1 s of its clock, a host that fell
    behind a fast board) stops the motors; when TIMESYNC comes back the board
    publishes again, motors at zero until the next command.  The host sees it
    report zero duties against its own and fails the run, rather than measure
    a robot that was stopped in the middle (a tune's gain 17 % off)."""
    served, host, _ = _served()
    robot = LinkRobot(host, PROFILE, firmware_config(PROFILE))
    robot.command(DriveCommand.pwm(0.4, 0.4))
    robot.advance(0.5)
    host.send_timesync = False
    served.advance(1.2)            # the host does not answer: the watchdog trips
    assert served.board.timeouts == 1
    host.send_timesync = True
    host._sync(force=True)         # late, the host's TIMESYNC brings the board back up
    with pytest.raises(LinkError, match=r"the board published nothing for 0\.\d\d s of its clock: its watchdog stopped the motors .*the robot was stopped"):
        robot.advance(1.0)
    host.close()
    served.close()


def test_a_command_over_the_link_reports_its_losses_in_json(tmp_path):
    """`botlab step --link serial:P --json` against `botlab serve`: the JSON
    holds the `link` object (what was received and lost, and the bounds).
    The CLI's own path, two processes on the wall clock, so nothing of the
    run's timing is judged, and the board serves at --rate 1: the host
    survives a stall of about 0.36 s, some 10x a loaded machine's (the port
    holds 0.26 s of the board's frames, and a run fails for 0.1 s of them
    lost in a row; docs/mbot.md, "Lost frames"); at --rate 5, five times less."""
    import json
    import signal
    import subprocess
    import sys

    port = tmp_path / "mbot_lcm"
    board = subprocess.Popen([sys.executable, "-m", "botlab.cli", "serve", "--robot", "mbot-105", "--serial-link",
                              str(port), "--rate", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert board.stderr.readline().strip() == f"serving mbot-105 on {port}"
        host = subprocess.run([sys.executable, "-m", "botlab.cli", "step", "--controller", "open-loop", "--vx", "0.3",
                               "--duration", "1", "--link", f"serial:{port}", "--json"],
                              capture_output=True, text=True, timeout=120)
    finally:
        board.send_signal(signal.SIGTERM)
        board.communicate(timeout=30)
    assert host.returncode == 0, host.stderr
    link = json.loads(host.stdout)["link"]
    assert link["name"] == f"serial:{port}"
    # the open-loop test drives 1 s forward and 1 s back, at 220 messages a second
    assert link["frames_received"] + link["frames_lost"] > 400
    assert link["loss_fraction"] == pytest.approx(link["frames_lost"] / (link["frames_received"] + link["frames_lost"]))
    assert (link["warn_fraction"], link["fail_fraction"], link["fail_gap_s"]) == (LOSS_WARN_FRACTION,
                                                                                  LOSS_FAIL_FRACTION, LOSS_FAIL_GAP_S)


def test_a_command_run_in_process_reports_only_the_links_it_opened(capsys, monkeypatch):
    """A script (or a test) that opened a link of its own and then calls the
    CLI's main() in the same process: the command drove the simulator, so its
    --json has no `link` object, and the script's link is not reported as the
    command's (found by mutmut's test order: a link test, then report's)."""
    import json

    from botlab.cli.app import main
    from botlab.mbot import link as link_module

    monkeypatch.setattr(link_module, "_OPENED_LOSSES", [("serial:/tmp/a-scripts-own", LinkLosses(received=10))])
    assert main(["step", "--controller", "open-loop", "--vx", "0.2", "--duration", "0.2", "--json"]) == 0
    captured = capsys.readouterr()
    assert "link" not in json.loads(captured.out)
    assert "a-scripts-own" not in captured.err
