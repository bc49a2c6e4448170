// The plan in the simulator's loop (sim_plan.h: the core's runner, plan.h,
// at the sim's control ticks); the sequencer alone is core/tests/test_plan.cpp.  Expected values: a schedule run of the same commands (a second
// method), the maneuver's tolerance and the follower's goal tolerance, the
// tick grid of the fixture (no jitter: ticks at k * 20 ms).
#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <cstring>
#include <vector>

#include "sim_test_util.hpp"

namespace {

constexpr double kT = 0.02;  // the fixture's control period

botlab_plan_step_t hold(const botlab_drive_command_t &c, double duration_s)
{
    botlab_plan_step_t s;
    std::memset(&s, 0, sizeof(s));
    s.kind = BOTLAB_PLAN_HOLD;
    s.command = c;
    s.duration_s = duration_s;
    return s;
}

botlab_plan_step_t leg(botlab_maneuver_kind_t kind, float amount, float top, float floor, float gain,
                           float tolerance, float limit_s)
{
    botlab_plan_step_t s;
    std::memset(&s, 0, sizeof(s));
    s.kind = BOTLAB_PLAN_MANEUVER;
    s.command = fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.0, 0.0);
    s.settle_s = 0.5;
    s.lead_ticks = 2;
    s.maneuver = botlab_maneuver_default_config();
    s.maneuver.kind = kind;
    s.maneuver.amount = amount;
    s.maneuver.top = top;
    s.maneuver.floor = floor;
    s.maneuver.gain_per_s = gain;
    s.maneuver.tolerance = tolerance;
    s.maneuver.time_limit_s = limit_s;
    return s;
}

botlab_plan_step_t follow(botlab_path_follower_t *follower, double timeout_s, double settle_s)
{
    botlab_plan_step_t s;
    std::memset(&s, 0, sizeof(s));
    s.kind = BOTLAB_PLAN_FOLLOW;
    s.command = fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.0, 0.0);
    s.duration_s = timeout_s;
    s.settle_s = settle_s;
    s.lead_ticks = 1;
    s.follower = follower;
    return s;
}

botlab_plan_step_t drive_leg(float distance_m)
{
    return leg(BOTLAB_MANEUVER_DRIVE, distance_m, 0.25f, 0.03f, 2.0f, 0.002f, 15.0f);
}

struct PlanRun {
    std::unique_ptr<botlab_sim_t> sim{new botlab_sim_t()};
    std::vector<botlab_sim_log_row_t> rows;
    std::vector<botlab_plan_result_t> results;
    std::vector<botlab_plan_follow_sample_t> trace;
    botlab_plan_t plan{};
    botlab_status_t status = BOTLAB_OK;
};

void run_plan(PlanRun &r, const botlab_sim_config_t &cfg, const std::vector<botlab_plan_step_t> &steps,
              const std::vector<botlab_sim_event_t> &events = {})
{
    ASSERT_EQ(botlab_sim_init(r.sim.get(), &cfg), BOTLAB_OK);
    if (!events.empty()) {
        ASSERT_EQ(botlab_sim_set_schedule(r.sim.get(), events.data(), static_cast<uint32_t>(events.size())),
                  BOTLAB_OK);
    }
    r.results.resize(steps.size());
    r.trace.resize(4000);
    ASSERT_EQ(botlab_plan_init(&r.plan, steps.data(), static_cast<uint32_t>(steps.size()), kT, r.results.data(),
                               r.trace.data(), static_cast<uint32_t>(r.trace.size())), BOTLAB_OK);
    const double bound_s = botlab_plan_max_duration_s(&r.plan);
    r.rows.resize(botlab_sim_max_rows(r.sim.get(), bound_s));
    uint32_t n = 0;
    r.status = botlab_sim_run_plan(r.sim.get(), &r.plan, r.rows.data(), static_cast<uint32_t>(r.rows.size()), &n);
    r.rows.resize(n);
    r.trace.resize(r.plan.trace_rows);
}

} // namespace

TEST(SimPlan, HoldsLogExactlyWhatTheSameScheduleLogs)
{
    const auto a = fixture_pwm(0.3, 0.35), b = fixture_pwm(-0.2, 0.1);
    PlanRun p;
    run_plan(p, fixture_config(), {hold(a, 1.0), hold(b, 0.5)});
    ASSERT_EQ(p.status, BOTLAB_OK);
    ASSERT_EQ(p.rows.size(), 75u);  // 50 + 25 ticks
    EXPECT_EQ(p.results[0].rows, 50u);
    EXPECT_EQ(p.results[1].first_row, 50u);
    EXPECT_NEAR(p.results[1].start_s, 1.0, 1e-9);
    EXPECT_TRUE(p.plan.done);
    auto s = run_sim(fixture_config(), {command_at(0.0, a), command_at(1.0, b)}, 1.5);
    ASSERT_GE(s.rows.size(), 75u);
    for (size_t i = 0; i < 75; ++i) {
        ASSERT_EQ(std::memcmp(&p.rows[i], &s.rows[i], sizeof(botlab_sim_log_row_t)), 0) << "row " << i;
    }
}

TEST(SimPlan, AWaitSendsNoNewCommandSoTheLastOneStands)
{
    const auto a = fixture_pwm(0.3, 0.35);
    botlab_plan_step_t wait = hold(fixture_pwm(0.0, 0.0), 0.5);  // its own command is never sent
    wait.kind = BOTLAB_PLAN_WAIT;
    PlanRun p;
    run_plan(p, fixture_config(), {wait, hold(a, 0.5), wait});
    ASSERT_EQ(p.rows.size(), 75u);
    auto s = run_sim(fixture_config(), {command_at(0.5, a)}, 1.5);
    ASSERT_GE(s.rows.size(), 75u);
    for (size_t i = 0; i < 75; ++i) {
        ASSERT_EQ(std::memcmp(&p.rows[i], &s.rows[i], sizeof(botlab_sim_log_row_t)), 0) << "row " << i;
    }
    EXPECT_EQ(p.rows[10].mode, -1.0);  // no command before the hold
    EXPECT_EQ(p.rows[74].duty_left, s.rows[74].duty_left);
    EXPECT_GT(p.rows[74].duty_left, 0.0);
}

TEST(SimPlan, AWaitKeepsStreamingTheLastCommandPastTheFirmwaresTimeout)
{
    auto cfg = fixture_config();
    cfg.firmware.drive.command_timeout_s = 0.2f;
    botlab_plan_step_t wait = hold(fixture_pwm(0.0, 0.0), 1.0);
    wait.kind = BOTLAB_PLAN_WAIT;
    PlanRun p;
    run_plan(p, cfg, {hold(fixture_pwm(0.3, 0.35), 0.1), wait});
    EXPECT_EQ(p.rows.back().timed_out, 0.0);
    EXPECT_GT(p.rows.back().duty_left, 0.0);
    // a schedule that commands once and stops: the firmware's timeout ends it
    auto s = run_sim(cfg, {command_at(0.0, fixture_pwm(0.3, 0.35))}, 1.1);
    EXPECT_EQ(s.rows.back().timed_out, 1.0);
}

TEST(SimPlan, ADriveLegStopsWithinItsToleranceAndSettles)
{
    PlanRun p;
    run_plan(p, fixture_config(), {drive_leg(1.0f)});
    ASSERT_EQ(p.status, BOTLAB_OK);
    const auto &r = p.results[0];
    EXPECT_EQ(r.outcome, BOTLAB_PLAN_COMPLETED);
    EXPECT_NEAR(r.leg_start_s, kT, 1e-9);  // the second tick of the lead
    EXPECT_GE(r.progress, 1.0f - 0.002f);
    // one tick at the floor speed past the tolerance at most, then the frame controller's stop
    EXPECT_LT(r.progress, 1.0f);
    const auto &last = p.rows.back();
    EXPECT_NEAR(last.odo_x_m, 1.0, 0.01);
    EXPECT_NEAR(last.measured_v_m_s, 0.0, 1e-3);
    // 25 settle ticks after the one that ended the leg
    EXPECT_NEAR(r.end_s - p.rows[p.rows.size() - 26].time_s, 25 * kT, 1e-9);
    EXPECT_EQ(r.rows, p.rows.size());
    // at 0.25 m/s the cruise alone takes (1 - 0.125) / 0.25 = 3.5 s
    EXPECT_GT(r.end_s - r.leg_start_s, 3.5);
}

TEST(SimPlan, ATurnLegTurnsByItsAngle)
{
    PlanRun p;
    run_plan(p, fixture_config(),
             {leg(BOTLAB_MANEUVER_TURN, static_cast<float>(-botlab_test::kPi / 2), 1.0f, 0.1f, 3.0f, 0.003f,
                  10.0f)});
    const auto &r = p.results[0];
    EXPECT_EQ(r.outcome, BOTLAB_PLAN_COMPLETED);
    EXPECT_LE(std::fabs(r.progress + botlab_test::kPi / 2), 0.003 + 1e-6);
    EXPECT_NEAR(p.rows.back().odo_heading_unwrapped_rad, -botlab_test::kPi / 2, 0.02);
}

TEST(SimPlan, AStalledDriveTimesOutStopsTheRobotAndEndsThePlan)
{
    botlab_sim_event_t stall;
    std::memset(&stall, 0, sizeof(stall));
    stall.kind = fault_kind("STALL");
    stall.value = 3;
    stall.duration_s = 100.0;
    auto short_leg = leg(BOTLAB_MANEUVER_DRIVE, 1.0f, 0.25f, 0.03f, 2.0f, 0.002f, 2.0f);
    PlanRun p;
    run_plan(p, fixture_config(), {short_leg, drive_leg(0.5f)}, {stall});
    const auto &r = p.results[0];
    EXPECT_EQ(r.outcome, BOTLAB_PLAN_TIMED_OUT);
    EXPECT_TRUE(p.plan.failed);
    EXPECT_EQ(p.results[1].outcome, BOTLAB_PLAN_NOT_RUN);
    EXPECT_LT(p.results[1].start_s, 0.0);
    // timed out at the first tick at or after the 2 s limit, then one stop tick
    EXPECT_NEAR(r.end_s - r.leg_start_s, 2.0 + kT, 1e-6);
    EXPECT_EQ(p.rows.back().v_target_m_s, 0.0);
}

TEST(SimPlan, AGiveUpTurnIsAResultAndThePlanGoesOn)
{
    auto t = leg(BOTLAB_MANEUVER_TURN, 100.0f, 1.0f, 0.1f, 3.0f, 0.003f, 1.0f);
    t.maneuver.give_up = true;
    PlanRun p;
    run_plan(p, fixture_config(), {t, hold(fixture_pwm(0.0, 0.0), 0.1)});
    EXPECT_EQ(p.results[0].outcome, BOTLAB_PLAN_GAVE_UP);
    EXPECT_EQ(p.results[1].outcome, BOTLAB_PLAN_COMPLETED);
    EXPECT_FALSE(p.plan.failed);
}

TEST(SimPlan, FollowReachesTheGoalAndTracesEveryTick)
{
    botlab_path_follower_config_t cfg = botlab_path_follower_preset(BOTLAB_PATH_PURE_PURSUIT, BOTLAB_PATH_SPEED_SLOW);
    const botlab_waypoint_t path[] = {{0.5f, 0.0f, 0.0f}, {1.0f, 0.5f, 0.0f}};
    botlab_path_follower_t follower{};
    ASSERT_EQ(botlab_path_follower_init(&follower, &cfg, path, 2), BOTLAB_OK);
    PlanRun p;
    run_plan(p, fixture_config(), {follow(&follower, 30.0, 0.5)});
    const auto &r = p.results[0];
    EXPECT_EQ(r.outcome, BOTLAB_PLAN_COMPLETED);
    ASSERT_GT(r.reached_s, 0.0);
    const auto &last = p.rows.back();
    EXPECT_LT(std::hypot(last.odo_x_m - 1.0, last.odo_y_m - 0.5), cfg.goal_tolerance_m + 0.01);
    // one sample per tick of the leg: from its start to the tick that ended it
    ASSERT_FALSE(p.trace.empty());
    EXPECT_NEAR(p.trace.front().time_s, r.leg_start_s, 1e-9);
    const size_t leg_ticks = static_cast<size_t>(std::lround((p.trace.back().time_s - r.leg_start_s) / kT)) + 1;
    EXPECT_EQ(p.trace.size(), leg_ticks);
    EXPECT_EQ(p.trace.back().v_m_s, 0.0f);
}

TEST(SimPlan, AFollowThatRunsOutOfTimeIsAResult)
{
    botlab_path_follower_config_t cfg = botlab_path_follower_preset(BOTLAB_PATH_PURE_PURSUIT, BOTLAB_PATH_SPEED_SLOW);
    const botlab_waypoint_t path[] = {{5.0f, 0.0f, 0.0f}};
    botlab_path_follower_t follower{};
    ASSERT_EQ(botlab_path_follower_init(&follower, &cfg, path, 1), BOTLAB_OK);
    PlanRun p;
    run_plan(p, fixture_config(), {follow(&follower, 2.0, 0.0), hold(fixture_pwm(0.0, 0.0), 0.1)});
    EXPECT_EQ(p.results[0].outcome, BOTLAB_PLAN_TIMED_OUT);
    EXPECT_LT(p.results[0].reached_s, 0.0);
    EXPECT_EQ(p.results[1].outcome, BOTLAB_PLAN_COMPLETED);
    EXPECT_NEAR(p.results[0].end_s - p.results[0].leg_start_s, 2.0, 1e-6);
}

// The validation and the duration bound are the runner's: core/tests/test_plan.cpp.

TEST(SimPlan, AnEmptyPlanRunsNoTime)
{
    PlanRun p;
    run_plan(p, fixture_config(), {});
    EXPECT_EQ(p.status, BOTLAB_OK);
    EXPECT_TRUE(p.rows.empty());
    EXPECT_EQ(botlab_sim_time_s(p.sim.get()), 0.0);
}

// Tests that kill the plan's mutants of issue 18 (tools/mutate_c.py, plan-*).

TEST(SimPlan, AHoldStreamsItsCommandPastTheFirmwaresTimeout)
{
    auto cfg = fixture_config();
    cfg.firmware.drive.command_timeout_s = 0.2f;
    PlanRun p;
    run_plan(p, cfg, {hold(fixture_pwm(0.3, 0.35), 1.0)});
    ASSERT_EQ(p.rows.size(), 50u);
    for (const auto &row : p.rows) {
        ASSERT_EQ(row.timed_out, 0.0) << "t " << row.time_s;
    }
    EXPECT_GT(p.rows.back().duty_left, 0.0);
}

TEST(SimPlan, ASettleStreamsTheStopSoTheFirmwareNeverTimesOut)
{
    auto cfg = fixture_config();
    cfg.firmware.drive.command_timeout_s = 0.2f;
    auto d = drive_leg(0.2f);
    d.settle_s = 1.0;  // five timeouts long
    PlanRun p;
    run_plan(p, cfg, {d});
    ASSERT_EQ(p.results[0].outcome, BOTLAB_PLAN_COMPLETED);
    EXPECT_EQ(p.rows.back().timed_out, 0.0);
    EXPECT_EQ(p.rows.back().v_target_m_s, 0.0);
}

TEST(SimPlan, AFollowOnABadPoseIsAbortedAndThePlanGoesOn)
{
    botlab_path_follower_config_t cfg = botlab_path_follower_preset(BOTLAB_PATH_PURE_PURSUIT, BOTLAB_PATH_SPEED_SLOW);
    // a pose "jump" of 1 mm: the robot's first ticks at speed move it farther than that
    cfg.max_pose_jump_m = 0.001f;
    const botlab_waypoint_t path[] = {{1.0f, 0.0f, 0.0f}};
    botlab_path_follower_t follower{};
    ASSERT_EQ(botlab_path_follower_init(&follower, &cfg, path, 1), BOTLAB_OK);
    PlanRun p;
    run_plan(p, fixture_config(), {follow(&follower, 20.0, 0.0), hold(fixture_pwm(0.0, 0.0), 0.1)});
    EXPECT_EQ(p.results[0].outcome, BOTLAB_PLAN_ABORTED);
    EXPECT_LT(p.results[0].reached_s, 0.0);
    EXPECT_EQ(p.results[1].outcome, BOTLAB_PLAN_COMPLETED);
    EXPECT_LT(p.results[0].end_s - p.results[0].leg_start_s, 5.0);
}
