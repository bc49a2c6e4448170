// Tests of botlab/wheel_calibration.h: duty = slope * v + intercept per
// direction, its inverse, the firmware's boot check.  Numbers are MBot #105's
// left wheel from the report: forward 1.449 / +0.0922, reverse 1.5149 / -0.0924.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "botlab/wheel_calibration.h"
#include "botlab_test.hpp"

namespace {

using botlab_test::kInf;
const float kNan = botlab_test::kNaN;

botlab_wheel_calibration_config_t mbot105_left() { return botlab_test::mbot105_left_lines(); }

botlab_wheel_calibration_t make(const botlab_wheel_calibration_config_t &cfg)
{
    botlab_wheel_calibration_t cal{};
    EXPECT_EQ(botlab_wheel_calibration_init(&cal, &cfg), BOTLAB_OK);
    return cal;
}

// Field name and status of one invalid config.
void expect_invalid(const botlab_wheel_calibration_config_t &cfg, botlab_status_t status,
                    const char *name)
{
    const botlab_test::Refusal r = botlab_test::refusal(botlab_wheel_calibration_validate, cfg);
    EXPECT_EQ(r.status, status);
    EXPECT_EQ(r.path, name);
    botlab_wheel_calibration_t cal{};
    EXPECT_EQ(botlab_wheel_calibration_init(&cal, &cfg), status);
}

}  // namespace

TEST(WheelCalibration, ValidConfigIsAccepted)
{
    const botlab_wheel_calibration_config_t cfg = mbot105_left();
    const botlab_test::Refusal r = botlab_test::refusal(botlab_wheel_calibration_validate, cfg);
    EXPECT_EQ(r.status, BOTLAB_OK);
    EXPECT_EQ(r.path, "");  // no offending field
    EXPECT_EQ(botlab_wheel_calibration_validate(&cfg, nullptr), BOTLAB_OK);
}

TEST(WheelCalibration, DefaultIsTheTablesAndValid)
{
    // Slope 1 duty per m/s, no deadband, in both directions.
    const botlab_wheel_calibration_config_t cfg = botlab_wheel_calibration_default_config();
    EXPECT_EQ(cfg.forward.slope, 1.0f);
    EXPECT_EQ(cfg.forward.intercept, 0.0f);
    EXPECT_EQ(cfg.reverse.slope, 1.0f);
    EXPECT_EQ(cfg.reverse.intercept, 0.0f);
    EXPECT_EQ(botlab_wheel_calibration_validate(&cfg, nullptr), BOTLAB_OK);
}

TEST(WheelCalibration, OneLineChecksSlopeAndFiniteIntercept)
{
    // A line alone has no direction: any finite intercept.
    botlab_calibration_line_t line = botlab_calibration_line_default_config();
    line.intercept = -0.5f;
    EXPECT_EQ(botlab_test::refusal(botlab_calibration_line_validate, line).status, BOTLAB_OK);
    line.slope = 0.0f;
    EXPECT_EQ(botlab_test::refusal(botlab_calibration_line_validate, line).path, "slope");
    EXPECT_EQ(botlab_calibration_line_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
}

TEST(WheelCalibration, ForwardLine)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    // 1.449 * 0.1 + 0.0922 = 0.1449 + 0.0922 = 0.2371
    EXPECT_NEAR(botlab_wheel_calibration_duty(&cal, 0.1f), 0.2371f, 1e-6f);
    // 1.449 * 0.2 + 0.0922 = 0.2898 + 0.0922 = 0.3820
    EXPECT_NEAR(botlab_wheel_calibration_duty(&cal, 0.2f), 0.3820f, 1e-6f);
    // 1.449 * 0.5 + 0.0922 = 0.7245 + 0.0922 = 0.8167
    EXPECT_NEAR(botlab_wheel_calibration_duty(&cal, 0.5f), 0.8167f, 1e-6f);
}

TEST(WheelCalibration, ReverseLine)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    // 1.5149 * -0.1 - 0.0924 = -0.15149 - 0.0924 = -0.24389
    EXPECT_NEAR(botlab_wheel_calibration_duty(&cal, -0.1f), -0.24389f, 1e-6f);
    // 1.5149 * -0.2 - 0.0924 = -0.30298 - 0.0924 = -0.39538
    EXPECT_NEAR(botlab_wheel_calibration_duty(&cal, -0.2f), -0.39538f, 1e-6f);
    // 1.5149 * -0.5 - 0.0924 = -0.75745 - 0.0924 = -0.84985
    EXPECT_NEAR(botlab_wheel_calibration_duty(&cal, -0.5f), -0.84985f, 1e-6f);
}

TEST(WheelCalibration, ZeroSpeedGivesZeroDutyExactly)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    // Neither intercept applies at rest: no creeping.
    EXPECT_EQ(botlab_wheel_calibration_duty(&cal, 0.0f), 0.0f);
    EXPECT_EQ(botlab_wheel_calibration_duty(&cal, -0.0f), 0.0f);
}

TEST(WheelCalibration, DutyIsNotClipped)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    // 1.449 * 1 + 0.0922 = 1.5412 > 1: clipping is the drive's job.
    EXPECT_NEAR(botlab_wheel_calibration_duty(&cal, 1.0f), 1.5412f, 1e-6f);
    // 1.5149 * -1 - 0.0924 = -1.6073
    EXPECT_NEAR(botlab_wheel_calibration_duty(&cal, -1.0f), -1.6073f, 1e-6f);
}

TEST(WheelCalibration, InverseLines)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    // (0.5 - 0.0922) / 1.449 = 0.4078 / 1.449 = 0.281435...
    EXPECT_NEAR(botlab_wheel_calibration_speed(&cal, 0.5f), 0.4078f / 1.449f, 1e-6f);
    // (-0.5 + 0.0924) / 1.5149 = -0.4076 / 1.5149 = -0.269061...
    EXPECT_NEAR(botlab_wheel_calibration_speed(&cal, -0.5f), -0.4076f / 1.5149f, 1e-6f);
}

TEST(WheelCalibration, InverseRoundTrips)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    // speed(duty(v)) = ((s v + c) - c) / s = v on either line.
    for (float v : {-0.6f, -0.3f, -0.05f, -0.001f, 0.001f, 0.05f, 0.3f, 0.6f}) {
        const float duty = botlab_wheel_calibration_duty(&cal, v);
        EXPECT_NEAR(botlab_wheel_calibration_speed(&cal, duty), v, 1e-6f) << "v = " << v;
    }
}

TEST(WheelCalibration, DeadbandGivesZeroSpeed)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    // -0.0924 <= duty <= 0.0922 does not overcome friction: speed 0.
    for (float duty : {-0.0924f, -0.09f, -0.05f, 0.0f, 0.05f, 0.09f, 0.0922f}) {
        EXPECT_EQ(botlab_wheel_calibration_speed(&cal, duty), 0.0f) << "duty = " << duty;
    }
    // Just outside the deadband the speed is small and of the right sign:
    // (0.1 - 0.0922) / 1.449 = 0.0078 / 1.449 = 0.005383
    EXPECT_NEAR(botlab_wheel_calibration_speed(&cal, 0.1f), 0.0078f / 1.449f, 1e-6f);
    // (-0.1 + 0.0924) / 1.5149 = -0.0076 / 1.5149 = -0.005017
    EXPECT_NEAR(botlab_wheel_calibration_speed(&cal, -0.1f), -0.0076f / 1.5149f, 1e-6f);
}

TEST(WheelCalibration, MaxSpeedsAtFullDuty)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    // forward: (1 - 0.0922) / 1.449 = 0.9078 / 1.449 = 0.626501 m/s
    EXPECT_NEAR(botlab_wheel_calibration_max_forward_m_s(&cal), 0.626501f, 1e-5f);
    // reverse: |(-1 + 0.0924) / 1.5149| = 0.9076 / 1.5149 = 0.599115 m/s
    EXPECT_NEAR(botlab_wheel_calibration_max_reverse_m_s(&cal), 0.599115f, 1e-5f);
}

TEST(WheelCalibration, MaxSpeedZeroWhenDeadbandExceedsFullDuty)
{
    botlab_wheel_calibration_config_t cfg = mbot105_left();
    cfg.forward.intercept = 1.2f;   // valid (>= 0) but full duty cannot start it
    cfg.reverse.intercept = -1.0f;  // exactly full duty: still inside the deadband
    const botlab_wheel_calibration_t cal = make(cfg);
    EXPECT_EQ(botlab_wheel_calibration_max_forward_m_s(&cal), 0.0f);
    EXPECT_EQ(botlab_wheel_calibration_max_reverse_m_s(&cal), 0.0f);
    EXPECT_FALSE(std::signbit(botlab_wheel_calibration_max_reverse_m_s(&cal)));  // +0
}

TEST(WheelCalibration, ZeroInterceptsAreValid)
{
    botlab_wheel_calibration_config_t cfg = mbot105_left();
    cfg.forward.intercept = 0.0f;
    cfg.reverse.intercept = 0.0f;
    const botlab_wheel_calibration_t cal = make(cfg);
    // No deadband: duty 0.1449 -> 0.1449 / 1.449 = 0.1 m/s
    EXPECT_NEAR(botlab_wheel_calibration_speed(&cal, 0.1449f), 0.1f, 1e-6f);
    EXPECT_EQ(botlab_wheel_calibration_speed(&cal, 0.0f), 0.0f);
}

TEST(WheelCalibration, NanArgumentMapsToZero)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    EXPECT_EQ(botlab_wheel_calibration_duty(&cal, kNan), 0.0f);
    EXPECT_EQ(botlab_wheel_calibration_speed(&cal, kNan), 0.0f);
}

TEST(WheelCalibration, InfiniteArgumentMapsToZero)
{
    const botlab_wheel_calibration_t cal = make(mbot105_left());
    EXPECT_EQ(botlab_wheel_calibration_duty(&cal, kInf), 0.0f);
    EXPECT_EQ(botlab_wheel_calibration_duty(&cal, -kInf), 0.0f);
    EXPECT_EQ(botlab_wheel_calibration_speed(&cal, kInf), 0.0f);
    EXPECT_EQ(botlab_wheel_calibration_speed(&cal, -kInf), 0.0f);
}

TEST(WheelCalibration, NullPointers)
{
    const botlab_wheel_calibration_config_t cfg = mbot105_left();
    botlab_wheel_calibration_t cal{};
    EXPECT_EQ(botlab_wheel_calibration_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_wheel_calibration_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_wheel_calibration_init(&cal, nullptr), BOTLAB_ERR_NULL);
}

TEST(WheelCalibration, InvalidForwardSlope)
{
    botlab_wheel_calibration_config_t cfg = mbot105_left();
    cfg.forward.slope = 0.0f;
    expect_invalid(cfg, BOTLAB_ERR_CALIBRATION, "forward.slope");
    cfg.forward.slope = -1.449f;
    expect_invalid(cfg, BOTLAB_ERR_CALIBRATION, "forward.slope");
}

TEST(WheelCalibration, InvalidForwardIntercept)
{
    botlab_wheel_calibration_config_t cfg = mbot105_left();
    cfg.forward.intercept = -0.01f;
    expect_invalid(cfg, BOTLAB_ERR_CALIBRATION, "forward.intercept");
}

TEST(WheelCalibration, InvalidReverseSlope)
{
    botlab_wheel_calibration_config_t cfg = mbot105_left();
    cfg.reverse.slope = 0.0f;
    expect_invalid(cfg, BOTLAB_ERR_CALIBRATION, "reverse.slope");
    cfg.reverse.slope = -1.5149f;
    expect_invalid(cfg, BOTLAB_ERR_CALIBRATION, "reverse.slope");
}

TEST(WheelCalibration, InvalidReverseIntercept)
{
    botlab_wheel_calibration_config_t cfg = mbot105_left();
    cfg.reverse.intercept = 0.01f;
    expect_invalid(cfg, BOTLAB_ERR_CALIBRATION, "reverse.intercept");
}

TEST(WheelCalibration, NonFiniteFieldsAreNamed)
{
    // NaN fails every comparison: it must be reported as non-finite, not as
    // a sign error, and each field by its own name.
    for (float bad : {kNan, kInf, -kInf}) {
        botlab_wheel_calibration_config_t cfg = mbot105_left();
        cfg.forward.slope = bad;
        expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "forward.slope");
        cfg = mbot105_left();
        cfg.forward.intercept = bad;
        expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "forward.intercept");
        cfg = mbot105_left();
        cfg.reverse.slope = bad;
        expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "reverse.slope");
        cfg = mbot105_left();
        cfg.reverse.intercept = bad;
        expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "reverse.intercept");
    }
}

TEST(WheelCalibration, FailedInitLeavesStateUntouched)
{
    const botlab_wheel_calibration_t good = make(mbot105_left());
    botlab_wheel_calibration_t cal = good;
    botlab_wheel_calibration_config_t bad = mbot105_left();
    bad.forward.slope = -1.0f;
    EXPECT_EQ(botlab_wheel_calibration_init(&cal, &bad), BOTLAB_ERR_CALIBRATION);
    EXPECT_EQ(std::memcmp(&cal, &good, sizeof cal), 0);
}
