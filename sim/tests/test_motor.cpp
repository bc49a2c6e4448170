#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <cstring>

extern "C" {
#include "botlab/sim_motor.h"
}

namespace {

// MBot #105's left lines (mbot105_lines.h)
constexpr double kLfSlope = MBOT105_LEFT_FORWARD_SLOPE, kLfIntercept = MBOT105_LEFT_FORWARD_INTERCEPT;
constexpr double kLrSlope = MBOT105_LEFT_REVERSE_SLOPE, kLrIntercept = MBOT105_LEFT_REVERSE_INTERCEPT;

botlab_sim_motor_config_t line105_left()
{
    botlab_sim_motor_config_t c;
    std::memset(&c, 0, sizeof(c));
    c.forward = {kLfSlope, kLfIntercept}; // report eq. 5
    c.reverse = {kLrSlope, kLrIntercept}; // report eq. 6
    c.tau_s = 0.1;
    c.stall_current_a = 2.0;
    c.polarity = 1;
    return c;
}

botlab_status_t validate(const botlab_sim_motor_config_t &c, botlab_field_path_t *field)
{
    return botlab_sim_motor_validate(&c, field);
}

} // namespace

TEST(SimMotor, TargetInvertsTheLines)
{
    botlab_sim_motor_t m;
    auto c = line105_left();
    ASSERT_EQ(botlab_sim_motor_init(&m, &c, 0.95), BOTLAB_OK);
    // duty = 1.449 v + 0.0922  =>  v = (0.6 - 0.0922) / 1.449 = 0.350449...
    EXPECT_NEAR(botlab_sim_motor_target_m_s(&m, 0.6, 0.0, 1), (0.6 - kLfIntercept) / kLfSlope, 1e-15);
    // reverse: v = (-0.6 + 0.0924) / 1.5149
    EXPECT_NEAR(botlab_sim_motor_target_m_s(&m, -0.6, 0.0, -1), (-0.6 - kLrIntercept) / kLrSlope, 1e-15);
}

TEST(SimMotor, LoadCostsTauOverMassPerNewton)
{
    botlab_sim_motor_t m;
    auto c = line105_left();
    ASSERT_EQ(botlab_sim_motor_init(&m, &c, 0.95), BOTLAB_OK);
    // 1 N against forward motion: tau / m_eq = 0.1 / 0.95 m/s less.
    const double free_v = botlab_sim_motor_target_m_s(&m, 0.6, 0.0, 1);
    EXPECT_NEAR(free_v - botlab_sim_motor_target_m_s(&m, 0.6, 1.0, 1), 0.1 / 0.95, 1e-15);
    // Force per duty F_d = m_eq / (tau slope) = 0.95 / (0.1 * 1.449) = 6.556 N.
    EXPECT_NEAR(botlab_sim_motor_force_per_duty_n(&m, 1), 0.95 / (0.1 * kLfSlope), 1e-12);
    EXPECT_NEAR(botlab_sim_motor_force_per_duty_n(&m, -1), 0.95 / (0.1 * kLrSlope), 1e-12);
}

TEST(SimMotor, CurrentIsTheResistiveShare)
{
    botlab_sim_motor_t m;
    auto c = line105_left();
    ASSERT_EQ(botlab_sim_motor_init(&m, &c, 0.95), BOTLAB_OK);
    // At rest and duty 1: the stall current.
    EXPECT_DOUBLE_EQ(botlab_sim_motor_current_a(&m, 1.0, 0.0, 1), 2.0);
    // On the line (steady state): i = I_stall * intercept, the Coulomb share.
    const double v = (0.6 - kLfIntercept) / kLfSlope;
    EXPECT_NEAR(botlab_sim_motor_current_a(&m, 0.6, v, 1), 2.0 * kLfIntercept, 1e-12);
}

TEST(SimMotor, ValidatesEachField)
{
    botlab_field_path_t field{};
    auto c = line105_left();
    EXPECT_EQ(validate(c, &field), BOTLAB_OK);

    c = line105_left(); c.forward.slope = 0.0;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_CALIBRATION); EXPECT_STREQ(field.path, "forward.slope");
    c = line105_left(); c.forward.intercept = -0.01;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_CALIBRATION); EXPECT_STREQ(field.path, "forward.intercept");
    c = line105_left(); c.forward.intercept = 1.0;  // deadband swallows full duty
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_CALIBRATION); EXPECT_STREQ(field.path, "forward.intercept");
    c = line105_left(); c.reverse.slope = -1.0;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_CALIBRATION); EXPECT_STREQ(field.path, "reverse.slope");
    c = line105_left(); c.reverse.intercept = 0.01;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_CALIBRATION); EXPECT_STREQ(field.path, "reverse.intercept");
    c = line105_left(); c.reverse.intercept = -1.0;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_CALIBRATION); EXPECT_STREQ(field.path, "reverse.intercept");
    c = line105_left(); c.tau_s = 0.0;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_GAIN); EXPECT_STREQ(field.path, "tau_s");
    c = line105_left(); c.stall_current_a = -1.0;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "stall_current_a");
    c = line105_left(); c.polarity = 0;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_POLARITY); EXPECT_STREQ(field.path, "polarity");
    c = line105_left(); c.tau_s = NAN;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "tau_s");
    c = line105_left(); c.forward.slope = INFINITY;
    EXPECT_EQ(validate(c, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "forward.slope");
    EXPECT_EQ(botlab_sim_motor_validate(nullptr, &field), BOTLAB_ERR_NULL);
}

TEST(SimMotor, InitRefusesBadMass)
{
    botlab_sim_motor_t m;
    auto c = line105_left();
    EXPECT_EQ(botlab_sim_motor_init(&m, &c, 0.0), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_sim_motor_init(&m, &c, NAN), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_sim_motor_init(nullptr, &c, 1.0), BOTLAB_ERR_NULL);
}
