// Tests of the maneuvers (core/include/botlab/maneuver.h).  Expected
// outputs are the header's law evaluated here in double precision.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "botlab/maneuver.h"
#include "botlab_test.hpp"

namespace {

using botlab_test::kInf;
using botlab_test::kNaN;
using botlab_test::kPi;

botlab_maneuver_config_t drive(float distance_m)
{
    botlab_maneuver_config_t c = botlab_maneuver_default_config();
    c.kind = BOTLAB_MANEUVER_DRIVE;
    c.amount = distance_m;
    c.top = 0.25f;
    c.floor = 0.03f;
    c.gain_per_s = 2.0f;
    c.heading_hold_gain_per_s = 2.0f;
    c.tolerance = 0.002f;
    c.time_limit_s = 10.0f;
    return c;
}

botlab_maneuver_config_t turn(float angle_rad)
{
    botlab_maneuver_config_t c = drive(1.0f);
    c.kind = BOTLAB_MANEUVER_TURN;
    c.amount = angle_rad;
    c.top = 1.0f;
    c.floor = 0.1f;
    c.gain_per_s = 3.0f;
    c.tolerance = 0.003f;
    return c;
}

botlab_maneuver_t started(const botlab_maneuver_config_t &c, float x, float y, float h)
{
    botlab_maneuver_t m{};
    EXPECT_EQ(botlab_maneuver_init(&m, &c), BOTLAB_OK);
    EXPECT_EQ(botlab_maneuver_start(&m, x, y, h), BOTLAB_OK);
    return m;
}

double clamp(double x, double lo, double hi) { return std::min(std::max(x, lo), hi); }

TEST(Maneuver, DriveSpeedIsTheProportionalLawAlongTheStartHeading)
{
    const double h0 = 0.7;  // the leg runs along (cos 0.7, sin 0.7) from (1, 2)
    auto m = started(drive(1.0f), 1.0f, 2.0f, static_cast<float>(h0));
    for (double along : {0.0, 0.5, 0.8, 0.9, 0.95, 0.99}) {
        // 0.03 m off the line to the left, heading 0.1 rad off: the law uses the projection only
        const double x = 1.0 + along * std::cos(h0) - 0.03 * std::sin(h0);
        const double y = 2.0 + along * std::sin(h0) + 0.03 * std::cos(h0);
        botlab_maneuver_output_t out{};
        ASSERT_EQ(botlab_maneuver_step(&m, static_cast<float>(x), static_cast<float>(y),
                                       static_cast<float>(h0 + 0.1), 1.0f, &out), BOTLAB_OK);
        EXPECT_EQ(out.status, BOTLAB_MANEUVER_RUNNING);
        EXPECT_NEAR(out.vx_m_s, clamp(2.0 * (1.0 - along), 0.03, 0.25), 2e-6) << along;
        EXPECT_NEAR(out.wz_rad_s, 2.0 * -0.1, 2e-6);
        EXPECT_NEAR(out.progress, along, 2e-6);
    }
}

TEST(Maneuver, DriveEndsWithinToleranceAndStaysDone)
{
    auto m = started(drive(1.0f), 0.0f, 0.0f, 0.0f);
    botlab_maneuver_output_t out{};
    ASSERT_EQ(botlab_maneuver_step(&m, 0.9975f, 0.0f, 0.0f, 1.0f, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_MANEUVER_RUNNING);  // 2.5 mm left > 2 mm
    ASSERT_EQ(botlab_maneuver_step(&m, 0.9985f, 0.0f, 0.0f, 1.1f, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_MANEUVER_DONE);
    EXPECT_EQ(out.vx_m_s, 0.0f);
    EXPECT_EQ(out.wz_rad_s, 0.0f);
    // the robot rolls back: still done (sticky)
    ASSERT_EQ(botlab_maneuver_step(&m, 0.5f, 0.0f, 0.0f, 1.2f, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_MANEUVER_DONE);
}

TEST(Maneuver, AnOvershootCountsAsDone)
{
    auto m = started(drive(0.5f), 0.0f, 0.0f, 0.0f);
    botlab_maneuver_output_t out{};
    ASSERT_EQ(botlab_maneuver_step(&m, 0.6f, 0.0f, 0.0f, 1.0f, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_MANEUVER_DONE);
}

TEST(Maneuver, TurnRateFollowsTheSignAndTheLaw)
{
    for (double angle : {kPi / 2, -kPi / 2}) {
        auto m = started(turn(static_cast<float>(angle)), 0.0f, 0.0f, 10.0f);  // unwrapped start
        const double s = angle > 0 ? 1.0 : -1.0;
        for (double turned_frac : {0.0, 0.5, 0.9, 0.98}) {
            const double turned = turned_frac * angle;
            botlab_maneuver_output_t out{};
            ASSERT_EQ(botlab_maneuver_step(&m, 0.0f, 0.0f, static_cast<float>(10.0 + turned), 0.5f, &out),
                      BOTLAB_OK);
            EXPECT_EQ(out.vx_m_s, 0.0f);
            EXPECT_NEAR(out.wz_rad_s, s * clamp(3.0 * s * (angle - turned), 0.1, 1.0), 3e-6);
        }
    }
}

TEST(Maneuver, FloorAboveTopIsCappedAtTop)
{
    auto c = drive(1.0f);
    c.top = 0.02f;  // below the 0.03 floor
    auto m = started(c, 0.0f, 0.0f, 0.0f);
    botlab_maneuver_output_t out{};
    ASSERT_EQ(botlab_maneuver_step(&m, 0.99f, 0.0f, 0.0f, 0.1f, &out), BOTLAB_OK);
    EXPECT_FLOAT_EQ(out.vx_m_s, 0.02f);
}

TEST(Maneuver, PastTheLimitTimesOutOrGivesUp)
{
    auto m = started(drive(1.0f), 0.0f, 0.0f, 0.0f);
    botlab_maneuver_output_t out{};
    ASSERT_EQ(botlab_maneuver_step(&m, 0.1f, 0.0f, 0.0f, 9.99f, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_MANEUVER_RUNNING);
    ASSERT_EQ(botlab_maneuver_step(&m, 0.1f, 0.0f, 0.0f, 10.0f, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_MANEUVER_TIMED_OUT);
    EXPECT_EQ(out.vx_m_s, 0.0f);
    auto c = turn(1.0f);
    c.give_up = true;
    auto g = started(c, 0.0f, 0.0f, 0.0f);
    ASSERT_EQ(botlab_maneuver_step(&g, 0.0f, 0.0f, 0.2f, 11.0f, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_MANEUVER_GAVE_UP);
    EXPECT_NEAR(out.progress, 0.2f, 1e-7);
}

TEST(Maneuver, DoneWinsOverTheLimitOnTheSameTick)
{
    auto m = started(drive(1.0f), 0.0f, 0.0f, 0.0f);
    botlab_maneuver_output_t out{};
    ASSERT_EQ(botlab_maneuver_step(&m, 1.0f, 0.0f, 0.0f, 20.0f, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_MANEUVER_DONE);
}

TEST(Maneuver, NonFinitePoseStopsThatTickAndChangesNothing)
{
    auto m = started(drive(1.0f), 0.0f, 0.0f, 0.0f);
    botlab_maneuver_output_t out{};
    for (float bad : {kNaN, kInf}) {
        out.vx_m_s = 5.0f;
        EXPECT_EQ(botlab_maneuver_step(&m, bad, 0.0f, 0.0f, 1.0f, &out), BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(out.vx_m_s, 0.0f);
        EXPECT_EQ(botlab_maneuver_step(&m, 0.0f, 0.0f, 0.0f, bad, &out), BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(out.status, BOTLAB_MANEUVER_RUNNING);
    }
    ASSERT_EQ(botlab_maneuver_step(&m, 0.5f, 0.0f, 0.0f, 1.0f, &out), BOTLAB_OK);
    EXPECT_NEAR(out.vx_m_s, 0.25f, 1e-7);
    EXPECT_EQ(botlab_maneuver_start(&m, kNaN, 0.0f, 0.0f), BOTLAB_ERR_NONFINITE);
}

TEST(Maneuver, StepBeforeStartIsRefusedWithTheRobotStill)
{
    botlab_maneuver_t m{};
    const auto c = drive(1.0f);
    ASSERT_EQ(botlab_maneuver_init(&m, &c), BOTLAB_OK);
    botlab_maneuver_output_t out{};
    out.vx_m_s = 1.0f;
    EXPECT_EQ(botlab_maneuver_step(&m, 0.0f, 0.0f, 0.0f, 0.0f, &out), BOTLAB_ERR_RANGE);
    EXPECT_EQ(out.vx_m_s, 0.0f);
    EXPECT_EQ(botlab_maneuver_step(nullptr, 0.0f, 0.0f, 0.0f, 0.0f, &out), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_maneuver_step(&m, 0.0f, 0.0f, 0.0f, 0.0f, nullptr), BOTLAB_ERR_NULL);
}

TEST(Maneuver, ValidationNamesTheField)
{
    auto c = drive(-1.0f);
    EXPECT_EQ(botlab_test::refusal(botlab_maneuver_validate, c).path, "amount");
    c = turn(0.0f);
    EXPECT_EQ(botlab_test::refusal(botlab_maneuver_validate, c).status, BOTLAB_ERR_RANGE);
    c = drive(1.0f);
    c.top = 0.0f;
    EXPECT_EQ(botlab_test::refusal(botlab_maneuver_validate, c).path, "top");
    c = drive(1.0f);
    c.tolerance = kNaN;
    auto r = botlab_test::refusal(botlab_maneuver_validate, c);
    EXPECT_EQ(r.status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(r.path, "tolerance");
    c = drive(1.0f);
    c.kind = static_cast<botlab_maneuver_kind_t>(7);
    EXPECT_EQ(botlab_test::refusal(botlab_maneuver_validate, c).path, "kind");
    EXPECT_EQ(botlab_test::refusal(botlab_maneuver_validate, drive(1.0f)).path, "");
    botlab_maneuver_t m{};
    m.progress = 42.0f;
    c = drive(0.0f);
    EXPECT_EQ(botlab_maneuver_init(&m, &c), BOTLAB_ERR_RANGE);
    EXPECT_EQ(m.progress, 42.0f);  // untouched on error
}

} // namespace
