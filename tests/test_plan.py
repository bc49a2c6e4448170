"""Plans (botlab.robot.plan): one runner, the core's (plan.h), in two loops.
The simulator steps it inside its own C loop (one call, sim_plan.h); any
other robot is driven by the host's per-tick loop (run_plan_per_tick),
which steps the same runner through the bindings.  On a robot that
advances one control tick at a time the two loops must log exactly the
same thing, and a loop that is one tick off must not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab import _core
from botlab.core.drive import DriveCommand
from botlab.core.path_follower import PathFollower, preset
from botlab.experiments.maneuvers import drive_distance
from botlab.robot.config import firmware_config
from botlab.robot.plan import (KINDS, OUTCOMES, Drive, Follow, Hold, Turn, Wait, plan_duration_bound_s,
                               run_plan_per_tick)
from botlab.robot.profile import load_profile
from botlab.robot.protocol import Telemetry
from botlab.sim.robot import SimRobot
from botlab.sim.schedule import Schedule


@pytest.fixture(scope="module")
def mbot105():
    return load_profile("mbot-105")


def _robot(profile, seed=3):
    return SimRobot(profile, firmware_config(profile, None, gains="frame-advanced"), seed=seed)


class TickRobot:
    """A simulated robot behind command() and advance() only, whose advance
    runs exactly round(d / T) control ticks and re-sends the last command
    before each one (a host streaming it): what a robot on the MBot link
    does.  The physics is stepped one step at a time up to each tick."""

    has_truth = True

    def __init__(self, robot: SimRobot) -> None:
        self._robot = robot
        self.profile = robot.profile
        self.firmware_config = robot.firmware_config
        self.faults = None
        self._command = None

    @property
    def time_s(self) -> float:
        return self._robot.sim.time_s

    def command(self, command: DriveCommand) -> None:
        self._robot.sim.command(command)
        self._command = command

    def advance(self, duration_s: float) -> Telemetry:
        sim = self._robot.sim
        h_s = 1.0 / self._robot.sim.plant.physics_rate_hz
        ticks = round(duration_s / self.profile.dt_s)
        rows = []
        while len(rows) < ticks:
            if self._command is not None:
                sim.command(self._command)
            log = sim.advance(h_s)
            while not len(log):
                log = sim.advance(h_s)
            rows.append(log.data)
        data = np.concatenate(rows) if rows else np.empty((0, len(sim.last.data[0])))
        return Telemetry.of_rows(sim.last.columns, data)

    def run_plan(self, steps):
        return run_plan_per_tick(self, steps)


def _follower():
    return PathFollower(preset("pure_pursuit", "slow"), [(0.6, 0.0, 0.0), (1.0, 0.5, 0.0)])


def _plan(follow_lead_ticks=1):
    mode = "frame-advanced"
    return [Wait(0.1), Hold(DriveCommand.body(mode, 0.2, 0.3), 0.6), Drive(0.6, speed_m_s=0.3),
            Turn(-math.pi / 3), Follow(_follower(), timeout_s=20.0, lead_ticks=follow_lead_ticks),
            Hold(DriveCommand.body(mode, 0.0, 0.0), 0.2)]


def test_the_tables_are_the_cores():
    assert OUTCOMES == tuple(name.lower() for name in _core.PlanOutcome.__members__)
    assert KINDS == tuple(name.lower() for name in _core.PlanKind.__members__)


def test_every_kind_of_step_is_in_the_plan_the_loops_compare():
    kinds = {type(step) for step in _plan()}
    assert kinds == {Wait, Hold, Drive, Turn, Follow}


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_sim_loop_and_the_host_loop_log_the_same_through_the_one_runner(mbot105, seed):
    plan = _plan()
    fast = _robot(mbot105, seed).run_plan(plan)
    slow = TickRobot(_robot(mbot105, seed)).run_plan(plan)
    assert not fast.failed and not slow.failed
    assert [r.outcome for r in fast.steps] == ["completed"] * len(plan)
    assert [r.outcome for r in slow.steps] == [r.outcome for r in fast.steps]
    assert len(fast.telemetry) == len(slow.telemetry) > 500  # the drive alone takes > 2 s (100 ticks)
    for name in ("time_s", "odo_x_m", "odo_heading_unwrapped_rad", "duty_left", "duty_right", "x_m", "mode",
                 "v_target_m_s", "w_target_rad_s"):
        np.testing.assert_array_equal(fast.telemetry.columns[name], slow.telemetry.columns[name], err_msg=name)
    for a, b in zip(fast.steps, slow.steps):
        assert a.rows == b.rows
        assert (a.start_s, a.end_s) == (b.start_s, b.end_s)
        assert a.progress == b.progress
        assert (a.reached_s is None) == (b.reached_s is None)
        if a.leg_start_s == a.leg_start_s:  # the legs: started on the same tick
            assert a.leg_start_s == b.leg_start_s
    for name in ("time_s", "v_m_s", "w_rad_s", "cross_track_m", "status"):
        np.testing.assert_array_equal(fast.follow_trace[name], slow.follow_trace[name], err_msg=name)


def test_a_host_loop_one_tick_off_does_not_log_the_same(mbot105):
    """The comparison above can see a one-tick shift: the host loop with the
    path leg's lead one tick longer logs another run."""
    fast = _robot(mbot105, 1).run_plan(_plan())
    shifted = TickRobot(_robot(mbot105, 1)).run_plan(_plan(follow_lead_ticks=2))
    a, b = fast.steps[4], shifted.steps[4]
    assert [r.rows for r in fast.steps[:4]] == [r.rows for r in shifted.steps[:4]]  # the same up to the path
    assert a.leg_start_s == fast.telemetry.time_s[a.rows.start]
    assert b.leg_start_s == shifted.telemetry.time_s[b.rows.start + 1]  # one tick later
    n = min(len(fast.telemetry), len(shifted.telemetry))
    for name in ("odo_x_m", "v_target_m_s"):
        assert not np.array_equal(fast.telemetry.columns[name][:n], shifted.telemetry.columns[name][:n]), name


def test_the_legs_end_within_their_tolerances(mbot105):
    run = _robot(mbot105).run_plan(_plan())
    drive, turn, follow = run.steps[2], run.steps[3], run.steps[4]
    assert 0.6 - 0.002 <= drive.progress < 0.6  # it stops on the tick the remaining drops below 2 mm
    assert abs(turn.progress + math.pi / 3) <= 0.003
    assert follow.reached_s is not None
    end = run.telemetry.columns
    goal_error = math.hypot(end["odo_x_m"][follow.rows][-1] - 1.0, end["odo_y_m"][follow.rows][-1] - 0.5)
    assert goal_error < preset("pure_pursuit", "slow").goal_tolerance_m + 0.01
    # the trace holds one row per tick of the path leg
    assert len(run.follow_trace["time_s"]) == round((run.follow_trace["time_s"][-1] - follow.leg_start_s)
                                                    / mbot105.dt_s) + 1


def test_the_run_goes_on_from_where_the_plan_left_it(mbot105):
    robot = _robot(mbot105)
    run = robot.run_plan([Drive(0.3)])
    later = robot.advance(0.2)
    assert later.time_s[0] > run.telemetry.time_s[-1]
    assert later.time_s[0] - run.telemetry.time_s[-1] < 1.5 * mbot105.dt_s
    assert abs(later.last("measured_v_m_s")) < 0.01  # still stopped: the plan's last command


def test_a_stalled_leg_fails_the_plan_and_leaves_the_robot_stopped(mbot105):
    robot = _robot(mbot105)
    robot.sim.schedule(Schedule().stall(0.0, "both", 100.0))
    run = robot.run_plan([Drive(1.0), Turn(1.0), Hold(DriveCommand.pwm(0.5, 0.5), 1.0)])
    assert run.failed
    assert [r.outcome for r in run.steps] == ["timed_out", "not_run", "not_run"]
    assert run.failure() is run.steps[0]
    assert math.isnan(run.steps[1].start_s)
    limit = Drive(1.0).time_limit_s
    # timed out at the first tick past the limit, then one tick of the stop
    assert run.steps[0].end_s - run.steps[0].leg_start_s == pytest.approx(limit + mbot105.dt_s, abs=1.5 * mbot105.dt_s)
    assert run.telemetry.last("v_target_m_s") == 0.0


def test_a_stalled_robot_makes_drive_distance_raise(mbot105):
    robot = _robot(mbot105)
    robot.sim.schedule(Schedule().stall(0.0, "both", 100.0))
    with pytest.raises(RuntimeError, match=r"the drive leg did not finish: .* the robot is stopped"):
        drive_distance(robot, 1.0)


def test_a_turn_that_gives_up_is_a_result(mbot105):
    robot = _robot(mbot105)
    robot.sim.schedule(Schedule().stall(0.0, "both", 100.0))
    run = robot.run_plan([Turn(1.0, give_up_after_s=1.0), Wait(0.1)])
    assert not run.failed
    assert [r.outcome for r in run.steps] == ["gave_up", "completed"]


def test_bad_steps_are_refused_before_anything_runs(mbot105):
    robot = _robot(mbot105)
    with pytest.raises(TypeError, match="plan step 1: expected Hold, Wait, Drive, Turn or Follow, got str"):
        robot.run_plan([Wait(0.1), "drive"])
    with pytest.raises(ValueError, match="distance and speed must be finite and > 0"):
        Drive(-1.0)
    with pytest.raises(ValueError, match="a hold's duration_s must be finite and >= 0"):
        Hold(DriveCommand.pwm(0.1, 0.1), math.nan)
    with pytest.raises(ValueError, match="the angle must be finite and non-zero"):
        Turn(0.0)
    with pytest.raises(ValueError, match="would log .* GiB"):
        robot.run_plan([Wait(1e9)])
    assert robot.time_s == 0.0


def test_the_duration_bound_holds_every_plan_it_bounds(mbot105):
    plan = _plan()
    run = _robot(mbot105).run_plan(plan)
    assert run.telemetry.time_s[-1] <= plan_duration_bound_s(plan, mbot105.dt_s)
