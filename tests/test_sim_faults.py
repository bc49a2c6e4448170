"""The simulator's faults through botlab.sim.Schedule, on the shipped
profiles as the experiments build them (sim/tests/test_faults.cpp has the
figures on the quiet fixture; this is the same faults reaching the C sim
from Python, and the shipped robots' own firmware config)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from botlab.core.drive import DriveCommand
from botlab.robot.profile import load_profile
from botlab.sim import Schedule, Simulator

MODE = "frame-advanced"
DT = 0.02
COUNT_M = 2 * math.pi * 0.042 / 1560  # nominal rim travel per count


@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator(load_profile("mbot-105"), seed=3)


def cruise(until_s: float = 6.0) -> Schedule:
    return Schedule().hold(0.0, until_s, DriveCommand.body(MODE, 0.3, 0.0))


def test_a_million_count_glitch_leaves_the_shipped_robots_odometry_as_without_it(sim):
    clean = sim.run(6.0, cruise())
    glitched = sim.run(6.0, cruise().encoder_glitch(3.005, "left", 1_000_000))
    k = int(np.searchsorted(glitched.time_s, 3.005))
    assert glitched.count_left[k] == (clean.count_left[k] + 1_000_000) % 2**32  # the core did read it
    assert sim.core_state()["left_implausible_samples"] == 1
    gap = np.hypot(glitched.odo_x_m - clean.odo_x_m, glitched.odo_y_m - clean.odo_y_m)
    travel = 0.3 * DT  # one tick's travel
    assert gap[k] < travel          # the dropped tick: one tick behind at most
    assert np.max(gap[k + 1:]) < travel
    assert np.all(np.isfinite(glitched.data))
    # The speed estimate: held on the dropped tick (the previous tick's), then
    # within the clean run's own error against the truth (or one count per
    # period, whichever is larger).
    assert glitched.measured_left_m_s[k] == glitched.measured_left_m_s[k - 1]
    clean_err = np.max(np.abs(clean.measured_left_m_s[k:] - clean.rim_left_m_s[k:]))
    err = np.max(np.abs(glitched.measured_left_m_s[k + 1:] - glitched.rim_left_m_s[k + 1:]))
    assert err <= max(clean_err, COUNT_M / DT)


def test_the_command_stream_stopping_zeroes_the_motors_within_the_profiles_timeout_plus_a_tick(sim):
    timeout_s = sim.firmware.drive.command_timeout_s
    log = sim.run(5.0, cruise(2.0))  # the last command at 1.9 s (re-sent every 0.1 s)
    t_last = 1.9
    after = log.time_s >= t_last
    zero = after & (log.duty_left == 0.0) & (log.duty_right == 0.0)
    t_zero = log.time_s[np.argmax(zero)]
    # The age counts the tick that takes the command (drive.h), so the stop
    # comes between one period before and one after the timeout; the
    # profile's loop jitter moves a tick by at most T/4 (sim_jitter.h).
    jitter = DT / 4
    assert t_last + timeout_s - DT - jitter < t_zero <= t_last + timeout_s + DT + jitter
    assert np.all(log.duty_left[log.time_s >= t_zero] == 0.0)
    assert np.all(log.duty_right[log.time_s >= t_zero] == 0.0)
    assert np.all(log.duty_left[after & (log.time_s < t_zero)] != 0.0)


def test_an_overrun_misses_ticks_and_the_next_one_measures_three_periods(sim):
    log = sim.run(4.0, cruise().loop_overrun(2.005))
    clean = sim.run(4.0, cruise())
    assert len(log) == len(clean) - 2
    k = int(np.searchsorted(log.time_s, 2.005))
    assert log.measured_dt_s[k] == pytest.approx(3 * DT, abs=2e-3)  # the profile's jitter is on
    assert np.all(np.abs(log.duty_left) <= 1.0) and np.all(np.isfinite(log.data))


def test_a_brownout_caps_the_supply_and_a_stall_holds_the_wheels(sim):
    log = sim.run(6.0, cruise().brownout(2.0, 6.0, 1.0).stall(4.0, "both", 1.0))
    during = (log.time_s >= 2.0) & (log.time_s < 3.0 - 1e-9)
    assert np.all(log.battery_v[during] == 6.0)
    assert np.all(log.battery_v[(log.time_s > 3.0 + 1e-9)] > 11.0)
    held = (log.time_s > 4.05) & (log.time_s < 5.0 - 1e-9)
    assert np.all(log.rim_left_m_s[held] == 0.0) and np.all(log.rim_right_m_s[held] == 0.0)
    state = sim.core_state()
    for loop in ("left", "right", "forward", "turn"):
        assert abs(state[f"{loop}_integral"]) <= state[f"{loop}_integral_limit"]
    assert log.rim_left_m_s[-1] == pytest.approx(0.3, abs=0.02)  # recovered


@pytest.mark.parametrize("build, match", [
    (lambda s: s.encoder_glitch(0.0, "middle", 5), "unknown wheel"),
    (lambda s: s.encoder_glitch(0.0, "left", 0.5), "integer"),
    (lambda s: s.loop_overrun(0.0, 1.5), "integer"),
    (lambda s: s.stall(0.0, "front", 1.0), "unknown wheels"),
])
def test_the_schedule_refuses_bad_fault_arguments(build, match):
    with pytest.raises(ValueError, match=match):
        build(Schedule())


@pytest.mark.parametrize("build, field", [
    (lambda s: s.encoder_glitch(0.0, "left", 0), "amount"),
    (lambda s: s.encoder_glitch(0.0, "left", 2**31), "amount"),
    (lambda s: s.loop_overrun(0.0, 0), "value"),
    (lambda s: s.brownout(0.0, -1.0, 1.0), "amount"),
    (lambda s: s.brownout(0.0, 6.0, 0.0), "duration_s"),
    (lambda s: s.stall(0.0, "left", math.inf), "duration_s"),
])
def test_the_c_sim_refuses_bad_fault_values_naming_the_field(sim, build, field):
    with pytest.raises(ValueError, match=rf"Schedule\.events\[0\]\.{field}"):
        sim.run(0.1, build(Schedule()))


# --- the fault table (sim/src/sim_faults.c, read through the binding) ---
ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent
NOT_FAULTS = {"COMMAND", "IMU_FAULT", "TERRAIN"}  # the event kinds before the fault table


def test_every_fault_row_has_its_schedule_method_and_its_docs_row():
    """The C table is the one list: each event kind past the three that are
    not faults is a row, in row order from SIM_EVENT_FIRST_FAULT, each row a
    Schedule method made from it (none written by hand), and the docs' table
    is the generated one, row for row the kinds the binding lists."""
    from botlab import _core
    from botlab.sim import schedule

    kinds = {name: member.value for name, member in _core.SimEventKind.__members__.items()}
    assert {f.name.upper(): f.kind for f in schedule.FAULTS} == \
        {name: kind for name, kind in kinds.items() if name not in NOT_FAULTS}
    assert [f.kind for f in schedule.FAULTS] == \
        list(range(_core.SIM_EVENT_FIRST_FAULT, _core.SIM_EVENT_FIRST_FAULT + len(schedule.FAULTS)))
    assert sorted(kinds[name] for name in NOT_FAULTS) == list(range(_core.SIM_EVENT_FIRST_FAULT))
    made = schedule._fault_method(schedule.FAULTS[0]).__code__
    for fault in schedule.FAULTS:
        method = Schedule.__dict__[fault.name]
        assert method.__code__ is made, f"Schedule.{fault.name} is written by hand"
        assert list(__import__("inspect").signature(method).parameters) == \
            ["self", "t_s"] + [p.name for p in fault.params]
    opening = "<!-- faults: botlab.sim.schedule:fault_table -->"
    text = (ROOT / "docs" / "simulator.md").read_text()
    assert opening in text
    shown = text.split(opening, 1)[1].split("<!-- /faults -->", 1)[0].strip()
    assert shown == schedule.fault_table(), "docs/simulator.md: stale fault table; run python -m botlab.core.params --write"
    for fault in schedule.FAULTS:
        assert f"| {fault.name.replace('_', ' ')} | `{fault.call}` |" in shown
    rows = [line for line in shown.splitlines()[2:]]
    assert [line.split(" | ", 1)[0].removeprefix("| ") for line in rows] == \
        [name.lower().replace("_", " ") for name, kind in kinds.items() if name not in NOT_FAULTS]


def test_a_fault_row_is_one_place_in_the_simulator():
    """A new sensor fault is its row (sim_faults.c: its hooks and its entry
    in the table), its test and the regenerated docs: no other file of the
    simulator or the binding names a fault kind, so none needs a line for
    one (docs/architecture.md, "Where a change goes")."""
    from botlab.sim import schedule

    names = [f.name.upper() for f in schedule.FAULTS]
    sources = [p for folder in ("sim/include", "sim/src", "src/botlab/_ext", "src/botlab/sim")
               for p in sorted((ROOT / folder).rglob("*")) if p.suffix in (".h", ".c", ".cpp", ".py")]

    def code(path):  # what a compiler or Python reads: comments are not a declaration
        text = path.read_text()
        if path.suffix == ".py":
            return re.sub(r"#.*", "", text)
        return re.sub(r"//.*", "", re.sub(r"/\*.*?\*/", "", text, flags=re.S))

    naming = sorted({str(p.relative_to(ROOT)) for p in sources for name in names
                     if re.search(rf"\b{name}\b|\bBOTLAB_SIM_EVENT_{name}\b", code(p))})
    assert naming == ["sim/src/sim_faults.c"]


def test_a_fault_by_name_is_the_same_event_as_its_method():
    by_method = Schedule().stall(1.0, "left", 0.5).loop_overrun(2.0).stuck_encoder(3.0, "right", 0.25)
    by_name = (Schedule().fault(1.0, "stall", wheels="left", duration_s=0.5).fault(2.0, "loop_overrun")
               .fault(3.0, "stuck_encoder", wheel="right", duration_s=0.25))
    assert by_method.c_events() == by_name.c_events()
    assert by_method.c_events()[1][2] == 2  # the row's default: missed_ticks=2
    with pytest.raises(ValueError, match="unknown fault"):
        Schedule().fault(0.0, "gremlin")
    with pytest.raises(TypeError, match="needs duration_s"):
        Schedule().fault(0.0, "stuck_encoder", wheel="left")
    with pytest.raises(TypeError, match="takes no counts"):
        Schedule().fault(0.0, "stuck_encoder", wheel="left", duration_s=1.0, counts=3)
    with pytest.raises(ValueError, match="unknown wheel"):
        Schedule().stuck_encoder(0.0, "middle", 1.0)


@pytest.mark.parametrize("build, field", [
    (lambda s: s.stuck_encoder(0.0, "left", 0.0), "duration_s"),
    (lambda s: s.stuck_encoder(0.0, "left", math.nan), "duration_s"),
])
def test_the_c_sim_refuses_a_bad_stuck_encoder_naming_the_field(sim, build, field):
    with pytest.raises(ValueError, match=rf"Schedule\.events\[0\]\.{field}"):
        sim.run(0.1, build(Schedule()))


def test_a_stuck_left_encoder_costs_the_odometry_v_T_over_the_wheel_base(sim):
    """A 0.5 s freeze of the left counter in a 0.3 m/s straight drive.  Open
    loop (the calibration's feed-forward), so the duties, and the robot, do
    not depend on the reads: the truth is the run without the fault, and the
    odometry's heading error is the left wheel's travel meanwhile over the
    wheel base, v T / b, as the odometry measures distance (its radius)."""
    cmd = DriveCommand.body("open-loop", 0.3, 0.0)
    t0_s, freeze_s = 3.0, 0.5
    clean = sim.run(6.0, Schedule().hold(0.0, 6.0, cmd))
    stuck = sim.run(6.0, Schedule().hold(0.0, 6.0, cmd).stuck_encoder(t0_s, "left", freeze_s))
    assert sim.core_state()["left_implausible_samples"] == 0  # no jump at the resume: nothing to refuse
    assert np.array_equal(stuck.heading_unwrapped_rad, clean.heading_unwrapped_rad)  # the same robot
    assert np.array_equal(stuck.count_right, clean.count_right)
    fw = sim.firmware
    counts_per_rev = fw.encoder_resolution * fw.gear_ratio
    m_per_count = 2 * math.pi * fw.wheel_radius_m / counts_per_rev  # as the odometry counts
    heading_error = stuck.odo_heading_unwrapped_rad[-1] - clean.odo_heading_unwrapped_rad[-1]
    lost = (int(clean.count_left[-1]) - int(stuck.count_left[-1])) % 2**32  # for good, after the resume
    # 1. The odometry is short by exactly the counts lost (its float32 sums: < 1e-4 rad over 300 ticks).
    assert heading_error == pytest.approx(lost * m_per_count / fw.wheel_base_m, abs=1e-4)
    # 2. The closed form: the wheel's true travel in the freeze, v T (angle from the truth, interpolated
    #    between ticks at the freeze's physics boundaries), in the odometry's counts; the counter
    #    floors at both ends, so the counts lost are within one count of it.
    angle = np.interp([t0_s, t0_s + freeze_s], clean.time_s, clean.wheel_angle_left_rad)
    v_m_s = (angle[1] - angle[0]) * sim.config.left_wheel_radius_m / freeze_s
    closed_form = v_m_s * freeze_s * (fw.wheel_radius_m / sim.config.left_wheel_radius_m) / fw.wheel_base_m
    assert heading_error == pytest.approx(closed_form, abs=m_per_count / fw.wheel_base_m + 1e-4)
    print(f"[figure] stuck left encoder {freeze_s} s at v = {v_m_s:.4f} m/s (open loop): {lost} counts lost, "
          f"odometry heading error {heading_error:.4f} rad, closed form v T / b {closed_form:.4f} rad")
