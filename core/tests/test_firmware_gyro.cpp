// The firmware loop with gyrodometry (firmware.h, heading_source GYRODOMETRY):
// the gyro enters the pose only through the health monitor, the bias
// estimator and Algorithm 1 on per-tick increments.
//
// Geometry as test_firmware.cpp: one count is a = 0.042 * 2 pi / 1560 m of rim,
// wheel base b = 0.15 m, so opposite counts (-n, +n) turn the robot by
//     dtheta_odo = 2 n a / b  per tick.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "botlab/firmware.h"
#include "botlab_test.hpp"

namespace {

using botlab_test::kPi;
constexpr float kDt = 0.02f;
const double kArc = 0.042 * 2.0 * kPi / 1560.0;

botlab_firmware_config_t gyro_config()
{
    // The shared parameters at the firmware level (firmware.h hands them down).
    botlab_firmware_config_t c{};
    botlab_test::set_nominal_geometry(c, kDt);
    c.odometry = botlab_odometry_default_config();
    c.odometry.integrator = BOTLAB_ODOMETRY_MIDPOINT;
    c.drive.left_calibration.forward = {1.5f, 0.1f};
    c.drive.left_calibration.reverse = {1.5f, -0.1f};
    c.drive.right_calibration = c.drive.left_calibration;
    c.drive.gains = botlab_drive_preset_gains(BOTLAB_GAINS_WHEEL_PID);
    c.heading_source = BOTLAB_HEADING_GYRODOMETRY;
    c.imu_health = botlab_imu_health_default_config();
    c.gyro_bias = botlab_gyro_bias_default_config();
    c.gyrodometry = botlab_gyrodometry_report_config(kDt);
    return c;
}

class FirmwareGyro : public ::testing::Test {
protected:
    botlab_firmware_t fw{};
    uint32_t left = 1000u, right = 1000u;
    // A live gyro never repeats its bits: a tiny alternating dither keeps it "live".
    int tick = 0;
    void SetUp() override
    {
        const botlab_firmware_config_t cfg = gyro_config();
        ASSERT_EQ(botlab_firmware_init(&fw, &cfg), BOTLAB_OK);
    }
    botlab_firmware_output_t step(int dl, int dr, bool gyro_new, float gyro_z)
    {
        left += (uint32_t)dl;
        right += (uint32_t)dr;
        const float dither = (tick++ % 2 == 0) ? 1e-6f : -1e-6f;
        botlab_firmware_input_t in{left, right, kDt, gyro_new, gyro_z + (gyro_new ? dither : 0.0f)};
        botlab_firmware_output_t out{};
        (void)botlab_firmware_step(&fw, &in, &out);
        return out;
    }
};

TEST_F(FirmwareGyro, AgreeingGyroKeepsOdometrysHeading)
{
    // Spin at 3 counts per tick: dtheta_odo = 6 a / b = 6.766e-3 rad per tick;
    // the gyro reports the same rate, so |gyro - odo| < 0.005 and odometry is used.
    const double dtheta = 6.0 * kArc / 0.15;
    botlab_firmware_output_t out{};
    for (int k = 0; k < 100; ++k) {
        out = step(-3, 3, true, (float)(dtheta / kDt));
    }
    EXPECT_EQ(out.heading_source_used, BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY);
    EXPECT_TRUE(out.imu_trusted);
    // first tick only latches the counts: 99 increments
    EXPECT_NEAR(out.pose.heading_unwrapped_rad, 99.0 * dtheta, 1e-4);
}

TEST_F(FirmwareGyro, LiftedAndTurnedFollowsTheGyro)
{
    // Wheels still (no counts) while the gyro reads 1 rad/s for 50 ticks:
    // gyro increment 0.02 rad per tick differs from odometry's 0 by more than
    // 0.005, so the heading follows the gyro: 50 * 0.02 = 1 rad (the bias gate
    // at 0.1 rad/s keeps this rotation out of the bias estimate).
    // A live gyro at rest first, long enough for the monitor to trust it
    // (recover_count good samples after the first).
    const botlab_imu_health_config_t health = botlab_imu_health_default_config();
    for (uint32_t k = 0; k < health.recover_count + 2u; ++k) {
        (void)step(0, 0, true, 0.0f);
    }
    ASSERT_TRUE(botlab_imu_health_trusted(&fw.imu_health));
    botlab_firmware_output_t out{};
    for (int k = 0; k < 50; ++k) {
        out = step(0, 0, true, 1.0f);
    }
    EXPECT_EQ(out.heading_source_used, BOTLAB_GYRODOMETRY_SOURCE_GYRO);
    EXPECT_NEAR(out.pose.heading_unwrapped_rad, 1.0, 1e-3);
    EXPECT_NEAR(out.pose.x_m, 0.0, 1e-9);
}

TEST_F(FirmwareGyro, AGyroThatNeverStartsLeavesOdometry)
{
    // No sample ever: the monitor never trusts the IMU; the heading is the
    // wheels' alone, 99 * 6 a / b after 100 ticks of (-3, +3) counts.
    const double dtheta = 6.0 * kArc / 0.15;
    botlab_firmware_output_t out{};
    for (int k = 0; k < 100; ++k) {
        out = step(-3, 3, false, 0.0f);
    }
    EXPECT_FALSE(out.imu_trusted);
    EXPECT_EQ(out.imu_state, BOTLAB_IMU_NOT_STARTED);
    EXPECT_NEAR(out.pose.heading_unwrapped_rad, 99.0 * dtheta, 1e-4);
}

TEST_F(FirmwareGyro, NonFiniteGyroNeverReachesTheHeading)
{
    const double dtheta = 6.0 * kArc / 0.15;
    botlab_firmware_output_t out{};
    for (int k = 0; k < 40; ++k) {
        out = step(-3, 3, true, std::numeric_limits<float>::quiet_NaN());
        ASSERT_TRUE(std::isfinite(out.pose.heading_rad));
    }
    EXPECT_FALSE(out.imu_trusted);
    EXPECT_NEAR(out.pose.heading_unwrapped_rad, 39.0 * dtheta, 1e-4);
}

TEST_F(FirmwareGyro, BiasLearntAtRestIsSubtracted)
{
    // 20 s still with a gyro offset of 0.02 rad/s (below the 0.1 rad/s gate):
    // the estimate converges to the offset, so a later still spell adds no
    // heading although the raw gyro increment would be 0.02 * 0.02 = 4e-4 rad
    // per tick (below the threshold anyway: odometry's 0 is used, as it must).
    botlab_firmware_output_t out{};
    for (int k = 0; k < 1000; ++k) {
        out = step(0, 0, true, 0.02f);
    }
    EXPECT_NEAR(out.gyro_bias_rad_s, 0.02, 1e-4);
    EXPECT_NEAR(out.dtheta_gyro_rad, 0.0, 1e-5);
    EXPECT_NEAR(out.pose.heading_unwrapped_rad, 0.0, 1e-9);
}

TEST(FirmwareGyroConfig, FusionConfigsValidatedOnlyWhenUsed)
{
    botlab_firmware_config_t c = gyro_config();
    c.gyro_bias.time_constant_s = 0.0f;
    botlab_test::Refusal r = botlab_test::refusal(botlab_firmware_validate, c);
    EXPECT_EQ(r.status, BOTLAB_ERR_GAIN);
    EXPECT_EQ(r.path, "gyro_bias.time_constant_s");
    c.heading_source = BOTLAB_HEADING_ODOMETRY;  // the gyro is then ignored whole
    EXPECT_EQ(botlab_test::refusal(botlab_firmware_validate, c).status, BOTLAB_OK);
    c.heading_source = (botlab_heading_source_t)7;
    r = botlab_test::refusal(botlab_firmware_validate, c);
    EXPECT_EQ(r.status, BOTLAB_ERR_MODE);
    EXPECT_EQ(r.path, "heading_source");
}

TEST(FirmwareGyroConfig, GyroPeriodIsTheFirmwaresHandedDown)
{
    // The gyro modules' own dt_s are ignored: 0 there is no error, and a
    // bad firmware dt_s is named at the firmware level.
    botlab_firmware_config_t c = gyro_config();
    c.gyrodometry.dt_s = 0.0f;
    c.gyro_bias.dt_s = 0.0f;
    EXPECT_EQ(botlab_test::refusal(botlab_firmware_validate, c).status, BOTLAB_OK);
    c.dt_s = 0.0f;
    const botlab_test::Refusal r = botlab_test::refusal(botlab_firmware_validate, c);
    EXPECT_EQ(r.status, BOTLAB_ERR_PERIOD);
    EXPECT_EQ(r.path, "dt_s");
}

// The drive's heading hold on the gyro (firmware.h, heading_hold_gyro): with
// the wheels' heading source the monitor and the bias still run, and the
// drive is given gyro - bias while the IMU is trusted, NaN otherwise.
class FirmwareHoldGyro : public ::testing::Test {
protected:
    botlab_firmware_t fw{};
    uint32_t left = 1000u, right = 1000u;
    int tick = 0;
    void init(bool hold_gyro)
    {
        botlab_firmware_config_t c = gyro_config();
        c.heading_source = BOTLAB_HEADING_ODOMETRY;
        c.heading_hold_gyro = hold_gyro;
        c.drive.gains = botlab_drive_preset_gains(BOTLAB_GAINS_HEADING_HOLD);
        ASSERT_EQ(botlab_firmware_init(&fw, &c), BOTLAB_OK);
        const botlab_imu_health_config_t health = botlab_imu_health_default_config();
        for (uint32_t k = 0; k < health.recover_count + 2u; ++k) {
            (void)step(0, 0, true, 0.0f);
        }
        botlab_drive_command_t cmd{};
        cmd.mode = BOTLAB_DRIVE_FRAME_ADVANCED;
        cmd.kind = BOTLAB_SETPOINT_BODY;
        cmd.vx_m_s = 0.3f;
        ASSERT_EQ(botlab_firmware_command(&fw, &cmd), BOTLAB_OK);
    }
    botlab_firmware_output_t step(int dl, int dr, bool gyro_new, float gyro_z)
    {
        left += (uint32_t)dl;
        right += (uint32_t)dr;
        const float dither = (tick++ % 2 == 0) ? 1e-6f : -1e-6f;
        botlab_firmware_input_t in{left, right, kDt, gyro_new, gyro_z + (gyro_new ? dither : 0.0f)};
        botlab_firmware_output_t out{};
        EXPECT_EQ(botlab_firmware_step(&fw, &in, &out), BOTLAB_OK);
        return out;
    }
};

TEST_F(FirmwareHoldGyro, TrustedGyroFeedsTheHoldNotThePose)
{
    init(true);
    // Equal counts (straight by the wheels) while the gyro reads -0.1 rad/s.
    botlab_firmware_output_t out{};
    for (int k = 1; k <= 5; ++k) {
        out = step(3, 3, true, -0.1f);
        ASSERT_TRUE(out.imu_trusted);
        EXPECT_NEAR(out.hold_yaw_rate_rad_s, -0.1f - out.gyro_bias_rad_s, 2e-6f);
        EXPECT_TRUE(out.drive.heading_from_gyro);
        // the hold's error grows by 0.1 dt a tick (its first tick after the command at k = 1)
        EXPECT_NEAR(out.drive.heading_error_rad, 0.002f * k, 1e-5f) << k;
    }
    EXPECT_EQ(out.heading_source_used, BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY);
    EXPECT_EQ(out.pose.heading_rad, 0.0f);  // the pose keeps the wheels' heading
}

TEST_F(FirmwareHoldGyro, UntrustedOrOffGivesTheWheels)
{
    init(true);
    // A non-finite sample: the monitor distrusts it, the hold takes the wheels' rate.
    const botlab_firmware_output_t bad = step(3, 3, true, std::numeric_limits<float>::quiet_NaN());
    EXPECT_FALSE(bad.imu_trusted);
    EXPECT_TRUE(std::isnan(bad.hold_yaw_rate_rad_s));
    EXPECT_FALSE(bad.drive.heading_from_gyro);
    EXPECT_EQ(bad.drive.heading_error_rad, 0.0f);  // equal counts: nothing to hold
    init(false);
    const botlab_firmware_output_t off = step(3, 3, true, -0.1f);
    EXPECT_TRUE(std::isnan(off.hold_yaw_rate_rad_s));
    EXPECT_FALSE(off.drive.heading_from_gyro);
    EXPECT_EQ(off.imu_state, BOTLAB_IMU_STARTING);  // nothing of the gyro runs
}

TEST(FirmwareHoldGyroConfig, GyroConfigsAreCheckedForTheHoldToo)
{
    botlab_firmware_config_t c = gyro_config();
    c.heading_source = BOTLAB_HEADING_ODOMETRY;
    c.gyro_bias.time_constant_s = 0.0f;
    EXPECT_EQ(botlab_test::refusal(botlab_firmware_validate, c).status, BOTLAB_OK);
    c.heading_hold_gyro = true;
    const botlab_test::Refusal r = botlab_test::refusal(botlab_firmware_validate, c);
    EXPECT_EQ(r.status, BOTLAB_ERR_GAIN);
    EXPECT_EQ(r.path, "gyro_bias.time_constant_s");
}


// From power-up (gyro_bias.from_power_up, firmware.h): a step commanded
// before the monitor trusts the IMU holds on the gyro, less the bias of the
// samples held since power-up, not on the wheels' rate.
TEST(FirmwareHoldGyroPowerUp, BeforeTheMonitorTrustsTheHoldTakesTheProvisionalGyro)
{
    for (const bool from_power_up : {true, false}) {
        botlab_firmware_config_t c = gyro_config();
        c.heading_source = BOTLAB_HEADING_ODOMETRY;
        c.heading_hold_gyro = true;
        c.gyro_bias.from_power_up = from_power_up;
        c.drive.gains = botlab_drive_preset_gains(BOTLAB_GAINS_HEADING_HOLD);
        botlab_firmware_t fw{};
        ASSERT_EQ(botlab_firmware_init(&fw, &c), BOTLAB_OK);
        uint32_t left = 1000u, right = 1000u;
        int tick = 0;
        auto step = [&](int dl, int dr, float gyro_z) {
            left += (uint32_t)dl;
            right += (uint32_t)dr;
            const float dither = (tick++ % 2 == 0) ? 1e-6f : -1e-6f;
            botlab_firmware_input_t in{left, right, kDt, true, gyro_z + dither};
            botlab_firmware_output_t out{};
            EXPECT_EQ(botlab_firmware_step(&fw, &in, &out), BOTLAB_OK);
            return out;
        };
        // Four still ticks of a gyro reading its bias 0.002 rad/s (recover_count 10: not trusted).
        for (int k = 0; k < 4; ++k) {
            (void)step(0, 0, 0.002f);
        }
        botlab_drive_command_t cmd{};
        cmd.mode = BOTLAB_DRIVE_FRAME_ADVANCED;
        cmd.kind = BOTLAB_SETPOINT_BODY;
        cmd.vx_m_s = 0.3f;
        ASSERT_EQ(botlab_firmware_command(&fw, &cmd), BOTLAB_OK);
        // The wheels spin up unequally (a turn by their counts) while the gyro sees none.
        const botlab_firmware_output_t out = step(1, 4, 0.002f);
        ASSERT_FALSE(out.imu_trusted);
        if (from_power_up) {
            EXPECT_EQ(botlab_gyro_bias_held(&fw.gyro_bias), 4u);
            EXPECT_TRUE(out.drive.heading_from_gyro);
            EXPECT_NEAR(out.hold_yaw_rate_rad_s, 0.0f, 2e-6f);  // 0.002 - the held mean 0.002
            EXPECT_NEAR(out.drive.heading_error_rad, 0.0f, 1e-7f);
        } else {
            EXPECT_TRUE(std::isnan(out.hold_yaw_rate_rad_s));
            EXPECT_FALSE(out.drive.heading_from_gyro);
            // the wheels' phantom turn: (4 - 1) a / b rad/s for one tick
            EXPECT_NEAR(out.drive.heading_error_rad, -3.0 * kArc / 0.15, 1e-6);
        }
    }
}

}  // namespace
