#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>

extern "C" {
#include "botlab/sim_body.h"
}

TEST(SimBody, StraightLine)
{
    botlab_sim_body_t b;
    ASSERT_EQ(botlab_sim_body_init(&b, 0.15, 1.0, 2.0, botlab_test::kPi / 2), BOTLAB_OK);
    for (int k = 0; k < 1000; ++k) botlab_sim_body_step(&b, 0.001, 0.001);
    // 1000 steps of 1 mm heading +y.
    EXPECT_NEAR(b.x_m, 1.0, 1e-12);
    EXPECT_NEAR(b.y_m, 3.0, 1e-12);
    EXPECT_DOUBLE_EQ(b.heading_rad, botlab_test::kPi / 2);
}

TEST(SimBody, ConstantWheelSpeedsTraceTheExactCircle)
{
    // sL = 1 mm, sR = 2 mm per step, base 0.15: R = b (sR + sL) / (2 (sR - sL)) = 0.225 m,
    // dtheta = 1/150 rad per step.  From the origin heading +x:
    //   x = R sin(theta), y = R (1 - cos(theta)).
    botlab_sim_body_t b;
    ASSERT_EQ(botlab_sim_body_init(&b, 0.15, 0.0, 0.0, 0.0), BOTLAB_OK);
    for (int k = 1; k <= 3000; ++k) {
        botlab_sim_body_step(&b, 0.001, 0.002);
        if (k % 20 == 0) botlab_sim_body_resync(&b);
    }
    const double theta = 3000.0 / 150.0;
    EXPECT_NEAR(b.heading_rad, theta, 1e-12);
    EXPECT_NEAR(b.x_m, 0.225 * std::sin(theta), 1e-11);
    EXPECT_NEAR(b.y_m, 0.225 * (1.0 - std::cos(theta)), 1e-11);
}

TEST(SimBody, LargeStepsUseTheClosedFormToo)
{
    // |dtheta| = 0.1 rad per step (beyond the series' range): still the exact arc.
    botlab_sim_body_t b;
    ASSERT_EQ(botlab_sim_body_init(&b, 0.1, 0.0, 0.0, 0.0), BOTLAB_OK);
    for (int k = 0; k < 10; ++k) botlab_sim_body_step(&b, 0.0, 0.01);
    // R = 0.1 * 0.01 / (2 * 0.01) = 0.05, theta = 1.
    EXPECT_NEAR(b.x_m, 0.05 * std::sin(1.0), 1e-14);
    EXPECT_NEAR(b.y_m, 0.05 * (1.0 - std::cos(1.0)), 1e-14);
}

TEST(SimBody, SpinInPlaceKeepsTheCentre)
{
    botlab_sim_body_t b;
    ASSERT_EQ(botlab_sim_body_init(&b, 0.15, 0.5, 0.5, 0.0), BOTLAB_OK);
    for (int k = 0; k < 1000; ++k) botlab_sim_body_step(&b, -0.001, 0.001);
    EXPECT_NEAR(b.x_m, 0.5, 1e-15);
    EXPECT_NEAR(b.y_m, 0.5, 1e-15);
    // dtheta = 0.002 / 0.15 per step
    EXPECT_NEAR(b.heading_rad, 1000 * 0.002 / 0.15, 1e-12);
}

TEST(SimBody, HeadingWrapsToMinusPiPi)
{
    EXPECT_NEAR(botlab_sim_wrap_angle(3 * botlab_test::kPi / 2), -botlab_test::kPi / 2, 1e-15);
    EXPECT_NEAR(botlab_sim_wrap_angle(-3 * botlab_test::kPi / 2), botlab_test::kPi / 2, 1e-15);
    EXPECT_DOUBLE_EQ(botlab_sim_wrap_angle(botlab_test::kPi), botlab_test::kPi);
    EXPECT_DOUBLE_EQ(botlab_sim_wrap_angle(-botlab_test::kPi), botlab_test::kPi);
    EXPECT_NEAR(botlab_sim_wrap_angle(20.0), 20.0 - 6 * botlab_test::kPi, 1e-14);
}

TEST(SimBody, InitRefuses)
{
    botlab_sim_body_t b;
    EXPECT_EQ(botlab_sim_body_init(&b, 0.0, 0, 0, 0), BOTLAB_ERR_BASE);
    EXPECT_EQ(botlab_sim_body_init(&b, 0.15, NAN, 0, 0), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_sim_body_init(nullptr, 0.15, 0, 0, 0), BOTLAB_ERR_NULL);
}
