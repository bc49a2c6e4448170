// Tests of the firmware loop (core/include/botlab/firmware.h): synthetic
// encoder counts in, speeds, pose and duties out.
//
// Geometry of the report (MBot #105): wheel radius 0.042 m, gear ratio 78,
// encoder resolution 20, so counts_per_rev = 1560 and one count is a rim arc
//     a = 0.042 * 2 pi / 1560 = 1.691648e-4 m.
// Wheel base 0.15 m, nominal period 0.02 s.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <cstdint>
#include <initializer_list>

#include "botlab/firmware.h"
#include "botlab_test.hpp"

#include <string>
#include <utility>
#include <vector>

namespace {

using botlab_test::kPi;
constexpr float kDt = 0.02f;
const double kArcPerCount = 0.042 * 2.0 * kPi / 1560.0;  // 1.691648e-4 m

// The shared physical parameters are set at the firmware level only: the
// sub-configs' copies stay 0, which the firmware must ignore (firmware.h).
botlab_firmware_config_t make_config()
{
    botlab_firmware_config_t c{};
    botlab_test::set_nominal_geometry(c, kDt);
    c.odometry.left_radius_factor = 1.0f;
    c.odometry.right_radius_factor = 1.0f;
    c.odometry.wheel_base_factor = 1.0f;
    c.odometry.integrator = BOTLAB_ODOMETRY_MIDPOINT;
    botlab_drive_config_t &d = c.drive;
    d.left_calibration = botlab_test::mbot105_left_lines();
    d.right_calibration = botlab_test::mbot105_right_lines();
    d.gains = botlab_drive_preset_gains(BOTLAB_GAINS_WHEEL_PID);
    d.wheel_feedforward = true;
    return c;
}

botlab_drive_command_t pwm(float left, float right)
{
    botlab_drive_command_t c{};
    c.mode = BOTLAB_DRIVE_PWM;
    c.duty_left = left;
    c.duty_right = right;
    return c;
}

class FirmwareTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        const botlab_firmware_config_t cfg = make_config();
        ASSERT_EQ(botlab_firmware_init(&fw, &cfg), BOTLAB_OK);
    }
    botlab_firmware_output_t step(uint32_t left, uint32_t right, float dt = kDt)
    {
        botlab_firmware_input_t in{left, right, dt, false, 0.0f};
        botlab_firmware_output_t out{};
        EXPECT_EQ(botlab_firmware_step(&fw, &in, &out), BOTLAB_OK);
        return out;
    }
    botlab_firmware_t fw{};
};

// 10 counts per tick on both wheels: arc 10 a = 1.691648e-3 m per tick,
// speed 10 a / 0.02 = 0.0845824 m/s.  The first tick only latches the count,
// so after 1 + N ticks the robot has gone straight x = N * 10 a, y = 0.
TEST_F(FirmwareTest, ConstantCountRateGivesSpeedAndStraightPose)
{
    const int n = 100;
    botlab_firmware_output_t out = step(0u, 0u);
    EXPECT_EQ(out.left.speed_m_s, 0.0f);
    for (int k = 1; k <= n; ++k) {
        out = step(10u * k, 10u * k);
        EXPECT_EQ(out.left.delta_counts, 10);
        EXPECT_NEAR(out.left.speed_m_s, 10.0 * kArcPerCount / 0.02, 1e-6);
        EXPECT_NEAR(out.right.speed_m_s, 10.0 * kArcPerCount / 0.02, 1e-6);
    }
    EXPECT_NEAR(out.pose.x_m, n * 10.0 * kArcPerCount, 1e-5);  // 0.1691648 m
    EXPECT_NEAR(out.pose.y_m, 0.0, 1e-7);
    EXPECT_NEAR(out.pose.heading_rad, 0.0, 1e-7);
    // The drive saw the encoder speeds: v = 0.0845824, w = 0.
    EXPECT_NEAR(out.drive.v_m_s, 10.0 * kArcPerCount / 0.02, 1e-6);
    EXPECT_NEAR(out.drive.w_rad_s, 0.0, 1e-6);
    EXPECT_EQ(out.status, BOTLAB_OK);
}

// Left -5, right +5 counts per tick: a spin in place.  Per tick
// dtheta = (5a - (-5a)) / 0.15 = 10 a / 0.15 = 0.011277655 rad, dd = 0.
TEST_F(FirmwareTest, OppositeCountRatesSpinInPlace)
{
    const int n = 50;
    step(0u, 0u);
    botlab_firmware_output_t out{};
    for (int k = 1; k <= n; ++k) {
        out = step(static_cast<uint32_t>(-5 * k), 5u * k);  // the left counter wraps below 0
    }
    EXPECT_NEAR(out.pose.x_m, 0.0, 1e-7);
    EXPECT_NEAR(out.pose.y_m, 0.0, 1e-7);
    EXPECT_NEAR(out.pose.heading_unwrapped_rad, n * 10.0 * kArcPerCount / 0.15, 1e-5);  // 0.5639 rad
    EXPECT_NEAR(out.drive.w_rad_s, 10.0 * kArcPerCount / 0.15 / 0.02, 1e-4);           // 0.5639 rad/s
}

TEST_F(FirmwareTest, PwmModeReturnsTheCommandedDuty)
{
    const botlab_drive_command_t c = pwm(0.4f, -0.3f);
    ASSERT_EQ(botlab_firmware_command(&fw, &c), BOTLAB_OK);
    step(0u, 0u);
    const botlab_firmware_output_t out = step(10u, 10u);
    EXPECT_FLOAT_EQ(out.duty_left, 0.4f);
    EXPECT_FLOAT_EQ(out.duty_right, -0.3f);
    EXPECT_FLOAT_EQ(out.drive.duty_left, 0.4f);
    EXPECT_FLOAT_EQ(out.drive.duty_right, -0.3f);
}

// A motor wired backwards: the drive still thinks "forward = positive", the
// H-bridge gets the sign flipped; the drive's own output is untouched.
TEST(FirmwareMotorPolarity, NegativePolarityFlipsOnlyTheBridgeDuty)
{
    botlab_firmware_config_t cfg = make_config();
    cfg.right_motor_polarity = -1;
    botlab_firmware_t fw{};
    ASSERT_EQ(botlab_firmware_init(&fw, &cfg), BOTLAB_OK);
    const botlab_drive_command_t c = pwm(0.4f, 0.3f);
    ASSERT_EQ(botlab_firmware_command(&fw, &c), BOTLAB_OK);
    botlab_firmware_input_t in{0u, 0u, kDt, false, 0.0f};
    botlab_firmware_output_t out{};
    ASSERT_EQ(botlab_firmware_step(&fw, &in, &out), BOTLAB_OK);
    EXPECT_FLOAT_EQ(out.duty_left, 0.4f);
    EXPECT_FLOAT_EQ(out.duty_right, -0.3f);
    EXPECT_FLOAT_EQ(out.drive.duty_right, 0.3f);
}

// WHEEL_PID with feed-forward, set-point equal to what the encoders measure
// (s = 0.0845824 m/s).  The latching tick measures 0, so the integral holds
// Ki s dt = 0.4 * 0.0845824 * 0.02 = 6.766592e-4 from it; every later tick
// has zero error, and by tick 5 the derivative kick of the 0 -> s step has
// decayed through the 20 Hz filter (factor exp(-2 pi 20 0.02) = 0.081 per
// tick: below 2e-7 duty).  So the duty is the feed-forward plus that integral:
// left  1.449  * 0.0845824 + 0.0922 + 6.7666e-4 = 0.215437,
// right 1.5339 * 0.0845824 + 0.1102 + 6.7666e-4 = 0.240618.
// This shows the encoder speeds reach the wheel loops.
TEST_F(FirmwareTest, WheelLoopsSeeTheEncoderSpeeds)
{
    const float s = static_cast<float>(10.0 * kArcPerCount / 0.02);
    botlab_drive_command_t c{};
    c.mode = BOTLAB_DRIVE_WHEEL_PID;
    c.kind = BOTLAB_SETPOINT_WHEELS;
    c.left_m_s = s;
    c.right_m_s = s;
    ASSERT_EQ(botlab_firmware_command(&fw, &c), BOTLAB_OK);
    step(0u, 0u);
    botlab_firmware_output_t out{};
    for (int k = 1; k <= 5; ++k) out = step(10u * k, 10u * k);
    EXPECT_NEAR(out.duty_left, 0.215437f, 1e-5f);
    EXPECT_NEAR(out.duty_right, 0.240618f, 1e-5f);
}

// The same motion seen through counters that wrap: one starting 45 counts
// below 2^32 (wraps upwards on tick 5), the other 25 above 0 going backwards
// (wraps downwards on tick 3).  The increments mod 2^32 are the same, so
// every output equals the unwrapped run's, bit for bit.
TEST_F(FirmwareTest, ThirtyTwoBitWrapMidRunChangesNothing)
{
    botlab_firmware_t ref{};
    const botlab_firmware_config_t cfg = make_config();
    ASSERT_EQ(botlab_firmware_init(&ref, &cfg), BOTLAB_OK);
    const uint32_t left0 = UINT32_MAX - 44u;  // 2^32 - 45
    const uint32_t right0 = 25u;
    const uint32_t ref0 = 1000000u;
    for (int k = 0; k <= 20; ++k) {
        const uint32_t dl = 10u * static_cast<uint32_t>(k);
        const uint32_t dr = 12u * static_cast<uint32_t>(k);
        botlab_firmware_input_t in{left0 + dl, right0 - dr, kDt, false, 0.0f};
        botlab_firmware_input_t in_ref{ref0 + dl, ref0 - dr, kDt, false, 0.0f};
        botlab_firmware_output_t out{}, out_ref{};
        ASSERT_EQ(botlab_firmware_step(&fw, &in, &out), BOTLAB_OK);
        ASSERT_EQ(botlab_firmware_step(&ref, &in_ref, &out_ref), BOTLAB_OK);
        EXPECT_EQ(out.left.delta_counts, out_ref.left.delta_counts) << "tick " << k;
        EXPECT_EQ(out.right.delta_counts, out_ref.right.delta_counts) << "tick " << k;
        EXPECT_EQ(out.left.speed_m_s, out_ref.left.speed_m_s) << "tick " << k;
        EXPECT_EQ(out.right.speed_m_s, out_ref.right.speed_m_s) << "tick " << k;
        EXPECT_EQ(out.pose.x_m, out_ref.pose.x_m) << "tick " << k;
        EXPECT_EQ(out.pose.y_m, out_ref.pose.y_m) << "tick " << k;
        EXPECT_EQ(out.pose.heading_rad, out_ref.pose.heading_rad) << "tick " << k;
        if (k > 0) {
            EXPECT_EQ(out.left.delta_counts, 10) << "tick " << k;
            EXPECT_EQ(out.right.delta_counts, -12) << "tick " << k;
        }
    }
}

// Loop jitter: the true rim speed is 0.1 m/s, and each tick lasts however
// long the board took.  Counts c_k per tick and measured dt_k = c_k a / 0.1
// (16.9, 20.3, 13.5, 18.6 ms ...): the speed is c_k a / dt_k = 0.1 m/s every
// tick, where the nominal 20 ms would have given 0.1 dt_k / 0.02 (up to 32 %
// off).
TEST_F(FirmwareTest, JitteredMeasuredDtGivesTheRightSpeed)
{
    const double v = 0.1;
    step(0u, 0u);
    uint32_t count = 0u;
    for (int c : {10, 12, 8, 11, 9, 13, 10, 7}) {
        count += static_cast<uint32_t>(c);
        const float dt = static_cast<float>(c * kArcPerCount / v);
        const botlab_firmware_output_t out = step(count, count, dt);
        EXPECT_NEAR(out.left.speed_m_s, v, 1e-6) << "counts " << c;
        EXPECT_NEAR(out.right.speed_m_s, v, 1e-6) << "counts " << c;
        EXPECT_NEAR(out.drive.v_m_s, v, 1e-6) << "counts " << c;
    }
}

// A non-positive measured dt cannot give a speed: the encoder keeps the last
// one and says PERIOD, the arc still reaches the odometry, and the tick's
// status is that first fault.
TEST_F(FirmwareTest, ZeroMeasuredDtIsReportedAndKeepsTheLastSpeed)
{
    step(0u, 0u);
    step(10u, 10u);
    botlab_firmware_input_t in{20u, 20u, 0.0f, false, 0.0f};
    botlab_firmware_output_t out{};
    EXPECT_EQ(botlab_firmware_step(&fw, &in, &out), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(out.status, BOTLAB_ERR_PERIOD);
    EXPECT_NEAR(out.left.speed_m_s, 10.0 * kArcPerCount / 0.02, 1e-6);
    EXPECT_NEAR(out.pose.x_m, 20.0 * kArcPerCount, 1e-7);
}

TEST_F(FirmwareTest, ResetReturnsToTheOriginAndStops)
{
    const botlab_drive_command_t c = pwm(0.4f, 0.4f);
    ASSERT_EQ(botlab_firmware_command(&fw, &c), BOTLAB_OK);
    step(0u, 0u);
    step(100u, 100u);
    botlab_firmware_reset(&fw);
    // After reset the first tick latches again (no jump from 100 to 500).
    const botlab_firmware_output_t out = step(500u, 500u);
    EXPECT_EQ(out.pose.x_m, 0.0f);
    EXPECT_EQ(out.left.speed_m_s, 0.0f);
    EXPECT_EQ(out.duty_left, 0.0f);  // the command was cleared
}

// The encoder guard's speed (firmware.h): 4 times the faster direction of
// each wheel's calibration at |duty| = 1: left max((1 - 0.0922) / 1.449,
// (1 - 0.0924) / 1.5149) = 0.62650, right (1 - 0.1102) / 1.5339 = 0.58009.
TEST_F(FirmwareTest, TheEncoderGuardIsDerivedFromTheCalibration)
{
    EXPECT_NEAR(fw.left_encoder.cfg.max_speed_m_s, 4.0 * (1.0 - 0.0922) / 1.449, 1e-5);
    EXPECT_NEAR(fw.right_encoder.cfg.max_speed_m_s, 4.0 * (1.0 - 0.1102) / 1.5339, 1e-5);
    botlab_firmware_config_t cfg = make_config();
    cfg.drive.max_wheel_speed_m_s = 1.0f;  // a configured limit above the lines' speed counts
    cfg.right_encoder.max_speed_m_s = 0.5f; // a given guard is used as given
    botlab_firmware_t other{};
    ASSERT_EQ(botlab_firmware_init(&other, &cfg), BOTLAB_OK);
    EXPECT_FLOAT_EQ(other.left_encoder.cfg.max_speed_m_s, 4.0f);
    EXPECT_FLOAT_EQ(other.right_encoder.cfg.max_speed_m_s, 0.5f);
    EXPECT_EQ(other.cfg.left_encoder.max_speed_m_s, 0.0f);  // the config is kept as given
}

// A corrupted read of a million counts on one wheel: the tick reports RANGE
// and that wheel adds nothing to the pose; the next tick brings both ticks'
// counts, so from then on the heading equals the clean run's and the
// position differs only by the two ticks' increments being taken at other
// midpoint headings.  Both glitched increments are turned by s_L / (2 b)
// against the clean ones (midpoint headings, s_L, s_R the arcs of a tick),
// and the first is s_L / 2 shorter and the second s_L / 2 longer, at clean
// headings (s_R - s_L) / b apart, so the offset is at most
//     e = (s_L + s_R) s_L / (2 b) + (s_L / 2) |s_R - s_L| / b
// (2.29e-5 m here, against a tick's travel of 1.9 mm).
TEST_F(FirmwareTest, AMillionCountGlitchLeavesThePoseAsWithoutIt)
{
    botlab_firmware_t ref{};
    const botlab_firmware_config_t cfg = make_config();
    ASSERT_EQ(botlab_firmware_init(&ref, &cfg), BOTLAB_OK);
    botlab_firmware_output_t out{}, out_ref{};
    for (uint32_t k = 0; k <= 20; ++k) {
        const uint32_t l = 10u * k, r = 12u * k;
        botlab_firmware_input_t in{k == 10 ? l + 1000000u : l, r, kDt, false, 0.0f};
        botlab_firmware_input_t in_ref{l, r, kDt, false, 0.0f};
        const botlab_status_t st = botlab_firmware_step(&fw, &in, &out);
        ASSERT_EQ(botlab_firmware_step(&ref, &in_ref, &out_ref), BOTLAB_OK);
        EXPECT_EQ(st, k == 10 ? BOTLAB_ERR_RANGE : BOTLAB_OK) << "tick " << k;
        EXPECT_EQ(out.status, st);
        if (k == 10) {
            EXPECT_EQ(out.left.delta_counts, 0);
            EXPECT_EQ(out.left.speed_m_s, out_ref.left.speed_m_s);  // held: the same steady speed
        }
        if (k > 10) {
            const double s_l = 10 * kArcPerCount, s_r = 12 * kArcPerCount, b = 0.15;
            const double e = (s_l + s_r) * s_l / (2 * b) + 0.5 * s_l * std::fabs(s_r - s_l) / b;
            EXPECT_LE(std::hypot(out.pose.x_m - out_ref.pose.x_m, out.pose.y_m - out_ref.pose.y_m),
                      1.01 * e + 1e-7) << "tick " << k;
            EXPECT_NEAR(out.pose.heading_rad, out_ref.pose.heading_rad, 1e-6f) << "tick " << k;
            EXPECT_NEAR(out.left.speed_m_s, out_ref.left.speed_m_s, 1e-5f) << "tick " << k;
        }
    }
    EXPECT_EQ(fw.left_encoder.implausible_samples, 1u);
}

// Command timeout 0.11 s with every tick three periods late (0.06 s): the
// command's age is 0.06 at the first tick, 0.12 > 0.11 at the second, so
// the duty is 0 from the second late tick: 0.12 s after, as in time.  Aged
// in ticks (0.02 each) it would run until the sixth: 0.36 s.
TEST(FirmwareTimeout, TheCommandAgesByTheMeasuredDt)
{
    botlab_firmware_config_t cfg = make_config();
    cfg.drive.command_timeout_s = 0.11f;
    botlab_firmware_t fw{};
    ASSERT_EQ(botlab_firmware_init(&fw, &cfg), BOTLAB_OK);
    const botlab_drive_command_t c = pwm(0.4f, 0.4f);
    botlab_firmware_input_t in{0u, 0u, kDt, false, 0.0f};
    botlab_firmware_output_t out{};
    botlab_firmware_step(&fw, &in, &out);
    ASSERT_EQ(botlab_firmware_command(&fw, &c), BOTLAB_OK);
    in.measured_dt_s = 3.0f * kDt;
    botlab_firmware_step(&fw, &in, &out);
    EXPECT_FLOAT_EQ(out.duty_left, 0.4f);
    EXPECT_NEAR(fw.drive.command_age_s, 0.06f, 1e-6f);
    botlab_firmware_step(&fw, &in, &out);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_TRUE(out.drive.timed_out);
}

// A bad measured dt ages the command by the nominal period (the drive's own).
TEST(FirmwareTimeout, ABadDtAgesByTheNominalPeriod)
{
    botlab_firmware_config_t cfg = make_config();
    cfg.drive.command_timeout_s = 0.11f;
    botlab_firmware_t fw{};
    ASSERT_EQ(botlab_firmware_init(&fw, &cfg), BOTLAB_OK);
    const botlab_drive_command_t c = pwm(0.4f, 0.4f);
    ASSERT_EQ(botlab_firmware_command(&fw, &c), BOTLAB_OK);
    botlab_firmware_output_t out{};
    for (float dt : {0.0f, -1.0f, std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
        botlab_firmware_input_t in{0u, 0u, dt, false, 0.0f};
        botlab_firmware_step(&fw, &in, &out);
    }
    EXPECT_NEAR(fw.drive.command_age_s, 4 * kDt, 1e-6f);
    EXPECT_FLOAT_EQ(out.duty_left, 0.4f);
}

// Jitter both ways: the age is the sum of the measured periods.
TEST(FirmwareTimeout, JitterAgesByTheMeasuredTime)
{
    botlab_firmware_config_t cfg = make_config();
    cfg.drive.command_timeout_s = 1.0f;
    botlab_firmware_t fw{};
    ASSERT_EQ(botlab_firmware_init(&fw, &cfg), BOTLAB_OK);
    const botlab_drive_command_t c = pwm(0.4f, 0.4f);
    ASSERT_EQ(botlab_firmware_command(&fw, &c), BOTLAB_OK);
    botlab_firmware_output_t out{};
    double total = 0.0;
    for (float dt : {0.019f, 0.021f, 0.0185f, 0.0223f}) {
        botlab_firmware_input_t in{0u, 0u, dt, false, 0.0f};
        botlab_firmware_step(&fw, &in, &out);
        total += dt;
    }
    EXPECT_NEAR(fw.drive.command_age_s, total, 1e-6);
}

botlab_test::Refusal refused(const botlab_firmware_config_t &cfg)
{
    return botlab_test::refusal(botlab_firmware_validate, cfg);
}

TEST(FirmwareValidate, SubConfigErrorsNameTheFullPath)
{
    botlab_firmware_config_t cfg = make_config();
    EXPECT_EQ(refused(cfg).status, BOTLAB_OK);
    EXPECT_EQ(refused(cfg).path, "");
    cfg.right_encoder.polarity = 0;
    EXPECT_EQ(refused(cfg).status, BOTLAB_ERR_POLARITY);
    EXPECT_EQ(refused(cfg).path, "right_encoder.polarity");
    cfg = make_config();
    cfg.odometry.wheel_base_factor = 0.0f;
    EXPECT_EQ(refused(cfg).status, BOTLAB_ERR_FACTOR);
    EXPECT_EQ(refused(cfg).path, "odometry.wheel_base_factor");
    cfg = make_config();
    cfg.drive.gains.left_wheel.kp = -1.0f;
    EXPECT_EQ(refused(cfg).status, BOTLAB_ERR_GAIN);
    EXPECT_EQ(refused(cfg).path, "drive.gains.left_wheel.kp");
    cfg = make_config();
    cfg.drive.right_calibration.reverse.intercept = 0.1f;
    EXPECT_EQ(refused(cfg).status, BOTLAB_ERR_CALIBRATION);
    EXPECT_EQ(refused(cfg).path, "drive.right_calibration.reverse.intercept");
    for (int8_t bad : {int8_t{0}, int8_t{2}, int8_t{-2}}) {
        cfg = make_config();
        cfg.left_motor_polarity = bad;
        EXPECT_EQ(refused(cfg).status, BOTLAB_ERR_POLARITY);
        EXPECT_EQ(refused(cfg).path, "left_motor_polarity");
        cfg = make_config();
        cfg.right_motor_polarity = bad;
        EXPECT_EQ(refused(cfg).status, BOTLAB_ERR_POLARITY);
        EXPECT_EQ(refused(cfg).path, "right_motor_polarity");
    }
}

TEST(FirmwareValidate, SharedFieldsAreRefusedAtTheFirmwareLevel)
{
    const std::vector<std::pair<void (*)(botlab_firmware_config_t &), botlab_test::Refusal>> cases = {
        {[](botlab_firmware_config_t &c) { c.dt_s = 0.0f; }, {BOTLAB_ERR_PERIOD, "dt_s"}},
        {[](botlab_firmware_config_t &c) { c.dt_s = botlab_test::kNaN; }, {BOTLAB_ERR_NONFINITE, "dt_s"}},
        {[](botlab_firmware_config_t &c) { c.wheel_base_m = 0.0f; }, {BOTLAB_ERR_BASE, "wheel_base_m"}},
        {[](botlab_firmware_config_t &c) { c.wheel_radius_m = -0.042f; }, {BOTLAB_ERR_RADIUS, "wheel_radius_m"}},
        {[](botlab_firmware_config_t &c) { c.gear_ratio = 0.0f; }, {BOTLAB_ERR_RESOLUTION, "gear_ratio"}},
        {[](botlab_firmware_config_t &c) { c.encoder_resolution = 0; }, {BOTLAB_ERR_RESOLUTION, "encoder_resolution"}},
        // Valid alone, refused by the encoders' rule between fields (20 * 3e38
        // overflows): still named where the caller set it, not "left_encoder.gear_ratio".
        {[](botlab_firmware_config_t &c) { c.gear_ratio = 3e38f; }, {BOTLAB_ERR_NONFINITE, "gear_ratio"}},
        {[](botlab_firmware_config_t &c) { c.wheel_radius_m = 1e32f; }, {BOTLAB_ERR_RANGE, "wheel_radius_m"}},
    };
    for (const auto &test : cases) {
        botlab_firmware_config_t cfg = make_config();
        test.first(cfg);
        const botlab_test::Refusal r = refused(cfg);
        EXPECT_EQ(r.status, test.second.status) << test.second.path;
        EXPECT_EQ(r.path, test.second.path);
        botlab_firmware_t fw{};
        EXPECT_EQ(botlab_firmware_init(&fw, &cfg), test.second.status);
    }
}

TEST(FirmwareValidate, SubConfigCopiesOfSharedFieldsAreIgnored)
{
    // make_config leaves them 0; garbage there changes nothing either.
    botlab_firmware_config_t cfg = make_config();
    cfg.drive.dt_s = botlab_test::kNaN;
    cfg.odometry.wheel_base_m = -1.0f;
    cfg.left_encoder.gear_ratio = botlab_test::kInf;
    EXPECT_EQ(refused(cfg).status, BOTLAB_OK);
    botlab_firmware_t fw{};
    ASSERT_EQ(botlab_firmware_init(&fw, &cfg), BOTLAB_OK);
    // Each module got the firmware-level value, bit for bit.
    EXPECT_EQ(fw.cfg.drive.dt_s, kDt);
    EXPECT_EQ(fw.drive.cfg.dt_s, kDt);
    EXPECT_EQ(fw.cfg.gyro_bias.dt_s, kDt);
    EXPECT_EQ(fw.cfg.gyrodometry.dt_s, kDt);
    EXPECT_EQ(fw.odometry.cfg.wheel_base_m, 0.15f);
    EXPECT_EQ(fw.drive.cfg.wheel_base_m, 0.15f);
    for (const botlab_encoder_t *enc : {&fw.left_encoder, &fw.right_encoder}) {
        EXPECT_EQ(enc->cfg.wheel_radius_m, 0.042f);
        EXPECT_EQ(enc->cfg.gear_ratio, 78.0f);
        EXPECT_EQ(enc->cfg.encoder_resolution, 20);
    }
}

TEST(FirmwareValidate, UsedConfigHandsDownEveryListedField)
{
    const botlab_firmware_config_t cfg = make_config();
    const botlab_firmware_config_t used = botlab_firmware_used_config(&cfg);
    int n = 0;
#define CHECK_HANDED_DOWN(sub, field, source) \
    EXPECT_EQ(used.sub.field, cfg.source) << #sub "." #field; \
    ++n;
    BOTLAB_FIRMWARE_HANDED_DOWN(CHECK_HANDED_DOWN)
#undef CHECK_HANDED_DOWN
    EXPECT_EQ(n, 11);
    // Everything else is the caller's.
    EXPECT_EQ(used.drive.gains.left_wheel.kp, cfg.drive.gains.left_wheel.kp);
    EXPECT_EQ(used.left_encoder.polarity, cfg.left_encoder.polarity);
}

TEST(FirmwareValidate, DefaultIsValidAndHandsDownItsOwnValues)
{
    const botlab_firmware_config_t d = botlab_firmware_default_config();
    EXPECT_EQ(d.dt_s, 0.02f);
    EXPECT_EQ(d.heading_source, BOTLAB_HEADING_ODOMETRY);
    EXPECT_EQ(d.left_motor_polarity, 1);
    EXPECT_EQ(refused(d).status, BOTLAB_OK);
    // The sub-tables' own defaults agree with the firmware's shared ones.
    const botlab_firmware_config_t used = botlab_firmware_used_config(&d);
    EXPECT_EQ(used.drive.dt_s, d.drive.dt_s);
    EXPECT_EQ(used.odometry.wheel_base_m, d.odometry.wheel_base_m);
    EXPECT_EQ(used.left_encoder.wheel_radius_m, d.left_encoder.wheel_radius_m);
}

TEST(FirmwareValidate, NullCfgIsNamed)
{
    botlab_field_path_t where{};
    EXPECT_EQ(botlab_firmware_validate(nullptr, &where), BOTLAB_ERR_NULL);
    EXPECT_STREQ(where.path, "cfg");
}

TEST(FirmwareNull, NullPointersAreRefused)
{
    botlab_firmware_t fw{};
    const botlab_firmware_config_t cfg = make_config();
    EXPECT_EQ(botlab_firmware_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_firmware_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
    ASSERT_EQ(botlab_firmware_init(&fw, &cfg), BOTLAB_OK);
    botlab_firmware_input_t in{0u, 0u, kDt, false, 0.0f};
    botlab_firmware_output_t out{};
    EXPECT_EQ(botlab_firmware_step(&fw, nullptr, &out), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_firmware_step(&fw, &in, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_firmware_step(nullptr, &in, &out), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_firmware_command(nullptr, nullptr), BOTLAB_ERR_NULL);
}

}  // namespace
