// The plan runner (core/include/botlab/plan.h), stepped by hand: the ticks'
// times and poses are the test's, so each rule of the header is checked on
// the exact tick it names.  Expected values: the header's tick counts
// (lround(duration / T)), the maneuver's own law, a robot that moves as
// commanded (x += v T) or not at all (a stall).  The simulator's loop over
// the same runner is sim/tests/test_plan.cpp.
#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <cstring>
#include <vector>

extern "C" {
#include "botlab/plan.h"
}

namespace {

constexpr double kT = 0.02;

botlab_drive_command_t pwm(float left, float right)
{
    botlab_drive_command_t c;
    std::memset(&c, 0, sizeof(c));
    c.mode = BOTLAB_DRIVE_PWM;
    c.duty_left = left;
    c.duty_right = right;
    return c;
}

botlab_drive_command_t stop_command()
{
    botlab_drive_command_t c;
    std::memset(&c, 0, sizeof(c));
    c.mode = BOTLAB_DRIVE_FRAME_ADVANCED;
    c.kind = BOTLAB_SETPOINT_BODY;
    return c;
}

botlab_plan_step_t hold(const botlab_drive_command_t &c, double duration_s, int32_t kind = BOTLAB_PLAN_HOLD)
{
    botlab_plan_step_t s;
    std::memset(&s, 0, sizeof(s));
    s.kind = kind;
    s.command = c;
    s.duration_s = duration_s;
    return s;
}

botlab_plan_step_t leg(botlab_maneuver_kind_t kind, float amount, float limit_s, double settle_s = 0.1)
{
    botlab_plan_step_t s;
    std::memset(&s, 0, sizeof(s));
    s.kind = BOTLAB_PLAN_MANEUVER;
    s.command = stop_command();
    s.settle_s = settle_s;
    s.lead_ticks = 2;
    s.maneuver = botlab_maneuver_default_config();
    s.maneuver.kind = kind;
    s.maneuver.amount = amount;
    s.maneuver.time_limit_s = limit_s;
    return s;
}

bool same(const botlab_drive_command_t &a, const botlab_drive_command_t &b)
{
    return std::memcmp(&a, &b, sizeof(a)) == 0;
}

// A plan and a robot that moves as commanded (body kind), or not at all.
struct PlanRun {
    std::vector<botlab_plan_step_t> steps;
    std::vector<botlab_plan_result_t> results;
    std::vector<botlab_plan_follow_sample_t> trace = std::vector<botlab_plan_follow_sample_t>(100);
    botlab_plan_t plan{};
    botlab_pose_t pose{};
    bool moves = true;
    float v = 0.0f, w = 0.0f;
    int ticks = 0;

    explicit PlanRun(std::vector<botlab_plan_step_t> s) : steps(std::move(s)), results(steps.size())
    {
        EXPECT_EQ(botlab_plan_init(&plan, steps.data(), static_cast<uint32_t>(steps.size()), kT, results.data(),
                                   trace.data(), static_cast<uint32_t>(trace.size())), BOTLAB_OK);
    }
    void take(const botlab_plan_output_t &out)
    {
        if (out.count > 0 && out.commands[out.count - 1].kind == BOTLAB_SETPOINT_BODY) {
            v = out.commands[out.count - 1].vx_m_s;
            w = out.commands[out.count - 1].wz_rad_s;
        }
    }
    botlab_plan_output_t start()
    {
        botlab_plan_output_t out{};
        EXPECT_EQ(botlab_plan_start(&plan, 0.0, &out), BOTLAB_OK);
        take(out);
        return out;
    }
    botlab_plan_output_t tick()
    {
        ++ticks;
        if (moves) {
            pose.x_m += v * static_cast<float>(kT);
            pose.heading_unwrapped_rad += w * static_cast<float>(kT);
            pose.heading_rad = pose.heading_unwrapped_rad;
        }
        botlab_plan_output_t out{};
        EXPECT_EQ(botlab_plan_step(&plan, ticks * kT, &pose, &out), BOTLAB_OK);
        take(out);
        return out;
    }
    void to_the_end(int max_ticks = 100000)
    {
        while (!plan.done && ticks < max_ticks) {
            tick();
        }
    }
};

} // namespace

TEST(Plan, AHoldIsSentOnEntryAndEveryTickButItsLast)
{
    const auto a = pwm(0.3f, 0.35f), b = pwm(-0.2f, 0.1f);
    PlanRun r({hold(a, 0.1), hold(b, 0.04)});  // 5 ticks, then 2
    auto out = r.start();
    ASSERT_EQ(out.count, 1u);
    EXPECT_TRUE(same(out.commands[0], a));
    for (int k = 1; k <= 4; ++k) {
        out = r.tick();
        ASSERT_EQ(out.count, 1u) << "tick " << k;
        EXPECT_TRUE(same(out.commands[0], a));
    }
    out = r.tick();  // the hold's last tick: the next step is entered
    ASSERT_EQ(out.count, 1u);
    EXPECT_TRUE(same(out.commands[0], b));
    EXPECT_EQ(r.results[0].outcome, BOTLAB_PLAN_COMPLETED);
    EXPECT_EQ(r.results[0].rows, 5u);
    EXPECT_EQ(r.results[1].first_row, 5u);
    EXPECT_NEAR(r.results[0].start_s, kT, 1e-12);
    EXPECT_NEAR(r.results[0].end_s, 5 * kT, 1e-12);
    r.tick();
    out = r.tick();
    EXPECT_EQ(out.count, 0u);
    EXPECT_TRUE(out.done);
    EXPECT_EQ(r.results[1].rows, 2u);
    out = r.tick();  // after the end: nothing
    EXPECT_EQ(out.count, 0u);
    EXPECT_TRUE(out.done);
}

TEST(Plan, AWaitSendsNoNewCommandAndAsksTheHostToKeepTheLast)
{
    PlanRun r({hold(pwm(0.0f, 0.0f), 0.06, BOTLAB_PLAN_WAIT)});  // 3 ticks
    auto out = r.start();
    EXPECT_EQ(out.count, 0u);  // its own command is never sent
    for (int k = 1; k <= 2; ++k) {
        out = r.tick();
        EXPECT_EQ(out.count, 0u);
        EXPECT_TRUE(out.keep_last) << "tick " << k;
    }
    out = r.tick();
    EXPECT_TRUE(out.done);
    EXPECT_EQ(r.results[0].rows, 3u);
}

TEST(Plan, ADriveLeadsInThenStreamsTheLawThenStreamsTheStop)
{
    PlanRun r({leg(BOTLAB_MANEUVER_DRIVE, 0.2f, 10.0f, 0.1)});  // settle: 5 ticks
    EXPECT_EQ(r.start().count, 0u);
    auto out = r.tick();  // the lead's first tick: nothing sent
    EXPECT_EQ(out.count, 0u);
    EXPECT_FALSE(out.keep_last);
    out = r.tick();  // its last: the leg starts here and is stepped at once
    ASSERT_EQ(out.count, 1u);
    EXPECT_GT(out.commands[0].vx_m_s, 0.0f);
    EXPECT_NEAR(r.results[0].leg_start_s, 2 * kT, 1e-12);
    while (r.plan.phase == 1 && r.ticks < 10000) {
        out = r.tick();
    }
    ASSERT_EQ(out.count, 1u);  // the tick that ended the leg: the stop
    EXPECT_TRUE(same(out.commands[0], stop_command()));
    const int ended = r.ticks;
    EXPECT_GE(r.results[0].progress, 0.2f - 0.002f);
    while (!r.plan.done) {
        out = r.tick();
        if (!r.plan.done) {
            ASSERT_EQ(out.count, 1u) << "settle tick " << r.ticks - ended;
            EXPECT_TRUE(same(out.commands[0], stop_command()));
        }
    }
    EXPECT_EQ(r.ticks - ended, 5);
    EXPECT_EQ(r.results[0].outcome, BOTLAB_PLAN_COMPLETED);
    EXPECT_EQ(r.results[0].rows, static_cast<uint32_t>(r.ticks));
}

TEST(Plan, AStalledDriveTimesOutStopsForOneTickAndEndsThePlan)
{
    PlanRun r({leg(BOTLAB_MANEUVER_DRIVE, 1.0f, 1.0f), hold(pwm(0.5f, 0.5f), 1.0)});
    r.moves = false;
    r.start();
    r.to_the_end();
    EXPECT_EQ(r.results[0].outcome, BOTLAB_PLAN_TIMED_OUT);
    EXPECT_TRUE(r.plan.failed);
    EXPECT_EQ(r.results[1].outcome, BOTLAB_PLAN_NOT_RUN);
    EXPECT_LT(r.results[1].start_s, 0.0);
    // timed out at the first tick at or past the 1 s limit, then one stop tick
    EXPECT_NEAR(r.results[0].end_s - r.results[0].leg_start_s, 1.0 + kT, 1e-6);
}

TEST(Plan, AGiveUpTurnIsAResultAndThePlanGoesOn)
{
    auto t = leg(BOTLAB_MANEUVER_TURN, 100.0f, 1.0f);
    t.maneuver.give_up = true;
    PlanRun r({t, hold(pwm(0.0f, 0.0f), 0.1)});
    r.moves = false;
    r.start();
    r.to_the_end();
    EXPECT_EQ(r.results[0].outcome, BOTLAB_PLAN_GAVE_UP);
    EXPECT_EQ(r.results[1].outcome, BOTLAB_PLAN_COMPLETED);
    EXPECT_FALSE(r.plan.failed);
}

TEST(Plan, AFollowOnAPoseJumpIsAbortedAndTheNextHoldIsSentOnTheSameTick)
{
    botlab_path_follower_config_t cfg = botlab_path_follower_preset(BOTLAB_PATH_PURE_PURSUIT, BOTLAB_PATH_SPEED_SLOW);
    cfg.max_pose_jump_m = 0.001f;
    const botlab_waypoint_t path[] = {{1.0f, 0.0f, 0.0f}};
    botlab_path_follower_t follower{};
    ASSERT_EQ(botlab_path_follower_init(&follower, &cfg, path, 1), BOTLAB_OK);
    botlab_plan_step_t f;
    std::memset(&f, 0, sizeof(f));
    f.kind = BOTLAB_PLAN_FOLLOW;
    f.command = stop_command();
    f.duration_s = 20.0;
    f.lead_ticks = 1;
    f.follower = &follower;
    const auto h = pwm(0.1f, 0.1f);
    PlanRun r({f, hold(h, 0.1)});
    r.moves = false;
    r.start();
    auto out = r.tick();  // the follower's first pose
    ASSERT_EQ(out.count, 1u);
    EXPECT_EQ(r.plan.trace_rows, 1u);
    r.pose.x_m = 0.5f;  // a jump
    out = r.tick();
    EXPECT_EQ(r.results[0].outcome, BOTLAB_PLAN_ABORTED);
    ASSERT_EQ(out.count, 2u);  // settle_s = 0: the stop, then the hold's command
    EXPECT_TRUE(same(out.commands[0], stop_command()));
    EXPECT_TRUE(same(out.commands[1], h));
    EXPECT_EQ(r.trace[1].status, BOTLAB_PATH_ABORTED);
    EXPECT_NEAR(r.trace[1].time_s, 2 * kT, 1e-12);
}

TEST(Plan, ResetRunsThePlanAgainTickForTick)
{
    PlanRun r({hold(pwm(0.2f, 0.2f), 0.1), leg(BOTLAB_MANEUVER_TURN, 0.5f, 5.0f)});
    r.start();
    r.to_the_end();
    const std::vector<botlab_plan_result_t> first = r.results;
    const int ticks = r.ticks;
    ASSERT_EQ(botlab_plan_reset(&r.plan), BOTLAB_OK);
    EXPECT_EQ(r.results[0].outcome, BOTLAB_PLAN_NOT_RUN);
    r.ticks = 0;
    r.pose = botlab_pose_t{};
    r.v = r.w = 0.0f;
    r.start();
    r.to_the_end();
    EXPECT_EQ(r.ticks, ticks);
    EXPECT_EQ(std::memcmp(first.data(), r.results.data(), sizeof(first[0]) * first.size()), 0);
}

TEST(Plan, TheCallsRefuseWhatTheHeaderRefuses)
{
    std::vector<botlab_plan_step_t> steps = {hold(pwm(0.1f, 0.1f), 1.0)};
    std::vector<botlab_plan_result_t> results(1);
    botlab_plan_t plan{};
    botlab_plan_output_t out{};
    const botlab_pose_t pose{};
    EXPECT_EQ(botlab_plan_init(&plan, steps.data(), 1, 0.0, results.data(), nullptr, 0), BOTLAB_ERR_PERIOD);
    ASSERT_EQ(botlab_plan_init(&plan, steps.data(), 1, kT, results.data(), nullptr, 0), BOTLAB_OK);
    EXPECT_EQ(botlab_plan_step(&plan, 0.0, &pose, &out), BOTLAB_ERR_RANGE);  // before start
    ASSERT_EQ(botlab_plan_start(&plan, 0.0, &out), BOTLAB_OK);
    EXPECT_EQ(botlab_plan_start(&plan, 0.0, &out), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_plan_step(&plan, std::nan(""), &pose, &out), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(out.count, 0u);
    EXPECT_EQ(botlab_plan_step(&plan, kT, nullptr, &out), BOTLAB_ERR_NULL);
}

TEST(Plan, ValidationNamesTheStepAndField)
{
    std::vector<botlab_plan_step_t> steps = {hold(pwm(0.1f, 0.1f), 1.0), leg(BOTLAB_MANEUVER_DRIVE, -1.0f, 15.0f)};
    botlab_field_path_t where{};
    EXPECT_EQ(botlab_plan_validate(steps.data(), 2, &where), BOTLAB_ERR_RANGE);
    EXPECT_STREQ(where.path, "steps[1].maneuver.amount");
    steps[1] = leg(BOTLAB_MANEUVER_DRIVE, 1.0f, 15.0f);
    steps[1].lead_ticks = 0;
    EXPECT_EQ(botlab_plan_validate(steps.data(), 2, &where), BOTLAB_ERR_RANGE);
    EXPECT_STREQ(where.path, "steps[1].lead_ticks");
    steps[1].lead_ticks = 2;
    steps[0].duration_s = std::nan("");
    EXPECT_EQ(botlab_plan_validate(steps.data(), 2, &where), BOTLAB_ERR_NONFINITE);
    EXPECT_STREQ(where.path, "steps[0].duration_s");
    steps[0] = hold(pwm(0.1f, 0.1f), 1.0);
    steps[0].kind = BOTLAB_PLAN_FOLLOW;
    steps[0].lead_ticks = 1;
    EXPECT_EQ(botlab_plan_validate(steps.data(), 2, &where), BOTLAB_ERR_NULL);
    EXPECT_STREQ(where.path, "steps[0].follower");
    steps[0].kind = 9;
    EXPECT_EQ(botlab_plan_validate(steps.data(), 2, &where), BOTLAB_ERR_MODE);
    EXPECT_STREQ(where.path, "steps[0].kind");
    std::vector<botlab_plan_step_t> many(12, hold(pwm(0.1f, 0.1f), 1.0));
    many[11].settle_s = -1.0;
    EXPECT_EQ(botlab_plan_validate(many.data(), 12, &where), BOTLAB_ERR_RANGE);
    EXPECT_STREQ(where.path, "steps[11].settle_s");
    EXPECT_EQ(botlab_plan_validate(nullptr, 1, &where), BOTLAB_ERR_NULL);
    botlab_plan_t plan{};
    EXPECT_EQ(botlab_plan_init(&plan, steps.data(), 2, kT, nullptr, nullptr, 0), BOTLAB_ERR_NULL);
}

TEST(Plan, TheDurationBoundIsEachStepsLongestTimePlusATick)
{
    // closed form (plan.h): a hold its duration; a leg its lead ticks, two more,
    // its time limit and its settle; every step one tick more
    auto d = leg(BOTLAB_MANEUVER_DRIVE, 1.0f, 4.0f, 0.5);
    d.lead_ticks = 3;
    std::vector<botlab_plan_step_t> steps = {hold(pwm(0.1f, 0.1f), 1.5), d};
    std::vector<botlab_plan_result_t> results(steps.size());
    botlab_plan_t plan{};
    ASSERT_EQ(botlab_plan_init(&plan, steps.data(), 2, kT, results.data(), nullptr, 0), BOTLAB_OK);
    const double expected_s = (1.5 + kT) + ((3 + 2) * kT + 4.0 + 0.5 + kT);
    EXPECT_NEAR(botlab_plan_max_duration_s(&plan), expected_s, 1e-12);
}
