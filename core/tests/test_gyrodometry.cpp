// Tests of gyrodometry (core/include/botlab/gyrodometry.h), alone and with
// the IMU health monitor in the loop.  Expected headings are sums of the
// hand-chosen increments, written out next to each assertion.
#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>

#include "botlab/gyrodometry.h"
#include "botlab/imu_health.h"

namespace {

using botlab_test::kPi;
using botlab_test::kNaN;
using botlab_test::kInf;

botlab_gyrodometry_t make(const botlab_gyrodometry_config_t &cfg)
{
    botlab_gyrodometry_t g{};
    EXPECT_EQ(botlab_gyrodometry_init(&g, &cfg), BOTLAB_OK);
    return g;
}

botlab_gyrodometry_config_t per_step(float threshold_rad, bool use_health = true, float dt_s = 0.02f)
{
    botlab_gyrodometry_config_t cfg{};
    cfg.threshold_per_step_rad = threshold_rad;
    cfg.threshold_rate_rad_s = 0.0f;
    cfg.dt_s = dt_s;
    cfg.use_health = use_health;
    return cfg;
}

botlab_gyrodometry_config_t per_rate(float threshold_rad_s, float dt_s, bool use_health = true)
{
    botlab_gyrodometry_config_t cfg{};
    cfg.threshold_per_step_rad = 0.0f;
    cfg.threshold_rate_rad_s = threshold_rad_s;
    cfg.dt_s = dt_s;
    cfg.use_health = use_health;
    return cfg;
}

botlab_test::Refusal refuse(const botlab_gyrodometry_config_t &cfg)
{
    return botlab_test::refusal(botlab_gyrodometry_validate, cfg);
}

} // namespace

// ---------------------------------------------------------------- the rule

TEST(Gyrodometry, ReportPreset)
{
    const botlab_gyrodometry_config_t cfg = botlab_gyrodometry_report_config(0.02f);
    EXPECT_FLOAT_EQ(cfg.threshold_per_step_rad, 0.005f);
    EXPECT_EQ(cfg.threshold_rate_rad_s, 0.0f);
    EXPECT_FLOAT_EQ(cfg.dt_s, 0.02f);
    EXPECT_TRUE(cfg.use_health);
    const botlab_gyrodometry_t g = make(cfg);
    EXPECT_FLOAT_EQ(botlab_gyrodometry_threshold(&g), 0.005f);
}

// The table's defaults are the report's preset at 50 Hz; the preset keeps
// them but for the period.
TEST(Gyrodometry, DefaultIsTheReportPresetAt50Hz)
{
    const botlab_gyrodometry_config_t d = botlab_gyrodometry_default_config();
    const botlab_gyrodometry_config_t r = botlab_gyrodometry_report_config(0.02f);
    EXPECT_EQ(refuse(d).status, BOTLAB_OK);
    EXPECT_EQ(d.threshold_per_step_rad, r.threshold_per_step_rad);
    EXPECT_EQ(d.threshold_rate_rad_s, r.threshold_rate_rad_s);
    EXPECT_EQ(d.dt_s, r.dt_s);
    EXPECT_EQ(d.use_health, r.use_health);
    EXPECT_EQ(botlab_gyrodometry_report_config(0.01f).dt_s, 0.01f);
}

TEST(Gyrodometry, SmallDisagreementUsesOdometry)
{
    // |0.013 - 0.010| = 0.003 <= 0.005 -> odometry's 0.010.
    botlab_gyrodometry_t g = make(botlab_gyrodometry_report_config(0.02f));
    EXPECT_FLOAT_EQ(botlab_gyrodometry_step(&g, 0.010f, 0.013f, true), 0.010f);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY);
    EXPECT_NEAR(g.difference_rad, 0.003, 1e-7);
    // |0.007 - 0.010| = 0.003 the other way: odometry.
    EXPECT_FLOAT_EQ(botlab_gyrodometry_step(&g, 0.010f, 0.007f, true), 0.010f);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY);
}

TEST(Gyrodometry, LargeDisagreementUsesGyro)
{
    // |0.016 - 0.010| = 0.006 > 0.005 -> the gyro's 0.016.
    botlab_gyrodometry_t g = make(botlab_gyrodometry_report_config(0.02f));
    EXPECT_FLOAT_EQ(botlab_gyrodometry_step(&g, 0.010f, 0.016f, true), 0.016f);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_GYRO);
    // 0.004 - 0.010 = -0.006: the sign does not matter -> gyro's 0.004.
    EXPECT_FLOAT_EQ(botlab_gyrodometry_step(&g, 0.010f, 0.004f, true), 0.004f);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_GYRO);
    // Heading = 0.016 + 0.004 = 0.020.
    EXPECT_NEAR(botlab_gyrodometry_heading(&g), 0.020, 1e-7);
    EXPECT_EQ(g.gyro_steps, 2u);
    EXPECT_EQ(g.odometry_steps, 0u);
}

TEST(Gyrodometry, DisagreementExactlyAtThresholdUsesOdometry)
{
    // Algorithm 1 switches on |diff| > threshold, strictly: 0.005f - 0 is
    // exactly the threshold.
    botlab_gyrodometry_t g = make(botlab_gyrodometry_report_config(0.02f));
    EXPECT_EQ(botlab_gyrodometry_step(&g, 0.0f, 0.005f, true), 0.0f);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY);
    EXPECT_EQ(botlab_gyrodometry_step(&g, 0.0f, std::nextafter(0.005f, 1.0f), true),
              std::nextafter(0.005f, 1.0f));
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_GYRO);
}

TEST(Gyrodometry, ComparesIncrementsNotAbsoluteHeadings)
{
    // The gyro reads 0.003 rad per step more than odometry for 200 steps:
    // the absolute headings drift 0.6 rad apart, but every increment agrees
    // within 0.005, so gyrodometry stays with odometry: 200 * 0.01 = 2.0.
    botlab_gyrodometry_t g = make(botlab_gyrodometry_report_config(0.02f));
    for (int k = 0; k < 200; ++k) botlab_gyrodometry_step(&g, 0.010f, 0.013f, true);
    EXPECT_NEAR(botlab_gyrodometry_heading(&g), 2.0, 1e-5);
    EXPECT_EQ(g.gyro_steps, 0u);
    EXPECT_EQ(g.odometry_steps, 200u);
}

TEST(Gyrodometry, LiftedAndTurnedRobotFollowsGyro)
{
    // Wheels still (odometry 0) while the robot is turned by hand at 1 rad/s
    // for 1 s at 50 Hz: gyro 0.02 rad per step > 0.005 -> heading 1.0 rad,
    // odometry's would stay 0.
    botlab_gyrodometry_t g = make(botlab_gyrodometry_report_config(0.02f));
    for (int k = 0; k < 50; ++k) botlab_gyrodometry_step(&g, 0.0f, 0.02f, true);
    EXPECT_NEAR(botlab_gyrodometry_heading(&g), 1.0, 1e-5);
}

// ---------------------------------------------------------------- rate form

TEST(Gyrodometry, RateFormEqualsPerStepFormAt50Hz)
{
    // 0.25 rad/s * 0.02 s = 0.005 rad: the same threshold and decisions.
    botlab_gyrodometry_t a = make(per_rate(0.25f, 0.02f));
    botlab_gyrodometry_t b = make(per_step(0.005f));
    EXPECT_FLOAT_EQ(botlab_gyrodometry_threshold(&a), 0.005f);
    const float odo[] = {0.010f, 0.010f, 0.0f, -0.02f, 0.03f};
    const float gyro[] = {0.013f, 0.016f, 0.0049f, -0.0251f, 0.0f};
    for (int k = 0; k < 5; ++k) {
        EXPECT_EQ(botlab_gyrodometry_step(&a, odo[k], gyro[k], true),
                  botlab_gyrodometry_step(&b, odo[k], gyro[k], true)) << k;
        EXPECT_EQ(botlab_gyrodometry_source(&a), botlab_gyrodometry_source(&b)) << k;
    }
}

class GyrodometryRate : public ::testing::TestWithParam<float> {};

TEST_P(GyrodometryRate, RateThresholdMeansTheSameAtAnyLoopRate)
{
    // Threshold 0.25 rad/s.  Odometry turns at 0.5 rad/s; a gyro at 0.7
    // (0.2 rad/s apart, below) must lose and one at 0.8 (0.3 apart, above)
    // must win, whatever the loop period: per step the differences are
    // 0.2 dt and 0.3 dt against a threshold of 0.25 dt.
    const float dt = GetParam();
    botlab_gyrodometry_t g = make(per_rate(0.25f, dt));
    EXPECT_NEAR(botlab_gyrodometry_threshold(&g), 0.25 * dt, 1e-9);
    botlab_gyrodometry_step(&g, 0.5f * dt, 0.7f * dt, true);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY) << dt;
    botlab_gyrodometry_step(&g, 0.5f * dt, 0.8f * dt, true);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_GYRO) << dt;
}

INSTANTIATE_TEST_SUITE_P(LoopRates, GyrodometryRate,
                         ::testing::Values(1.0f / 25.0f, 1.0f / 50.0f, 1.0f / 100.0f));

TEST(Gyrodometry, PerStepThresholdDependsOnLoopRate)
{
    // Why the rate form exists: a 0.3 rad/s disagreement is 0.006 rad per
    // step at 50 Hz (> 0.005: gyro) but only 0.003 at 100 Hz (odometry).
    botlab_gyrodometry_t at50 = make(per_step(0.005f, true, 0.02f));
    botlab_gyrodometry_t at100 = make(per_step(0.005f, true, 0.01f));
    botlab_gyrodometry_step(&at50, 0.0f, 0.3f * 0.02f, true);
    botlab_gyrodometry_step(&at100, 0.0f, 0.3f * 0.01f, true);
    EXPECT_EQ(botlab_gyrodometry_source(&at50), BOTLAB_GYRODOMETRY_SOURCE_GYRO);
    EXPECT_EQ(botlab_gyrodometry_source(&at100), BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY);
}

// ---------------------------------------------------------------- the report's failure

TEST(Gyrodometry, UnmonitoredReportAlgorithmSticksOnAZeroGyro)
{
    // The report: the IMU did not start and read 0 while the robot turned at
    // pi/2 rad/s for 1 s at 50 Hz.  Odometry's increment pi/100 = 0.0314
    // differs from 0 by more than 0.005 every step, so Algorithm 1 takes the
    // gyro's 0: the heading stays exactly 0 while odometry's reaches pi/2.
    botlab_gyrodometry_t g = make(per_step(0.005f, /*use_health=*/false));
    const float dtheta_odo = static_cast<float>(kPi / 100.0);
    float odometry_heading = 0.0f;
    for (int k = 0; k < 50; ++k) {
        botlab_gyrodometry_step(&g, dtheta_odo, 0.0f, /*imu_trusted=*/false);
        odometry_heading += dtheta_odo;
    }
    EXPECT_EQ(botlab_gyrodometry_heading(&g), 0.0f);
    EXPECT_NEAR(odometry_heading, kPi / 2.0, 1e-5);
    EXPECT_EQ(g.gyro_steps, 50u);
}

TEST(Gyrodometry, MonitorAvoidsTheStuckHeadingOfAGyroThatNeverStarted)
{
    // Same turn, the IMU never delivers: the monitor never trusts it, so the
    // fused heading is odometry's pi/2.
    botlab_imu_health_config_t hcfg = botlab_imu_health_default_config();
    botlab_imu_health_t mon{};
    ASSERT_EQ(botlab_imu_health_init(&mon, &hcfg), BOTLAB_OK);
    botlab_gyrodometry_t g = make(per_step(0.005f, true));
    const float dtheta_odo = static_cast<float>(kPi / 100.0);
    for (int k = 0; k < 50; ++k) {
        botlab_imu_health_step(&mon, false, 0.0f, 0.02f);
        botlab_gyrodometry_step(&g, dtheta_odo, 0.0f, botlab_imu_health_trusted(&mon));
    }
    EXPECT_NEAR(botlab_gyrodometry_heading(&g), kPi / 2.0, 1e-5);
    EXPECT_EQ(g.gyro_steps, 0u);
    EXPECT_EQ(g.ignored_gyro_steps, 50u);
    // 50 ticks * 0.02 s = 1 s = startup_timeout_s: NOT_STARTED is reported.
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_NOT_STARTED);
}

TEST(Gyrodometry, MonitorLimitsAFreezeToZeroMidTurnToOneStep)
{
    // The gyro is healthy (reads the true pi/2 rad/s with a little noise, so
    // gyro and odometry agree and odometry is used), then freezes at exactly
    // 0 for the rest of the turn.  The first 0 is not yet a repeat: trusted,
    // it disagrees by pi/100 > 0.005 and wins (one step lost).  Every later 0
    // is a repeat: never trusted, odometry is used.  So over 50 steps the
    // fused heading is 49 * pi/100 = pi/2 - pi/100, the unmonitored one
    // 10 * pi/100 (it sticks from the freeze on).
    const float dt = 0.02f;
    const float rate = static_cast<float>(kPi / 2.0);
    const float dtheta_odo = static_cast<float>(kPi / 100.0);
    botlab_imu_health_config_t hcfg = botlab_imu_health_default_config();
    hcfg.recover_count = 1u;
    botlab_imu_health_t mon{};
    ASSERT_EQ(botlab_imu_health_init(&mon, &hcfg), BOTLAB_OK);
    botlab_gyrodometry_t monitored = make(per_step(0.005f, true));
    botlab_gyrodometry_t unmonitored = make(per_step(0.005f, false));
    for (int k = 0; k < 50; ++k) {
        const bool frozen = k >= 10;
        // live noise of +-1e-3 rad/s keeps successive samples distinct
        const float gyro = frozen ? 0.0f : rate + ((k % 2 == 0) ? 1e-3f : -1e-3f);
        botlab_imu_health_step(&mon, true, gyro, dt);
        const bool trusted = botlab_imu_health_trusted(&mon);
        botlab_gyrodometry_step(&monitored, dtheta_odo, gyro * dt, trusted);
        botlab_gyrodometry_step(&unmonitored, dtheta_odo, gyro * dt, trusted);
    }
    EXPECT_NEAR(botlab_gyrodometry_heading(&monitored), 49.0 * kPi / 100.0, 1e-5);
    EXPECT_EQ(monitored.gyro_steps, 1u);
    EXPECT_NEAR(botlab_gyrodometry_heading(&unmonitored), 10.0 * kPi / 100.0, 1e-5);
    // 1 + 9 repeats = 10 = frozen_count by step 19: the fault is reported.
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_FROZEN);
}

TEST(Gyrodometry, MonitorLosesNothingWhenTheFreezeHoldsTheLastValue)
{
    // The driver keeps returning the last live sample while the robot stops
    // turning (odometry 0): every copy is a repeat, never trusted, so the
    // fused heading follows odometry exactly: 10 * pi/100 + 40 * 0.
    const float dt = 0.02f;
    const float dtheta_turn = static_cast<float>(kPi / 100.0);
    botlab_imu_health_config_t hcfg = botlab_imu_health_default_config();
    hcfg.recover_count = 1u;
    botlab_imu_health_t mon{};
    ASSERT_EQ(botlab_imu_health_init(&mon, &hcfg), BOTLAB_OK);
    botlab_gyrodometry_t g = make(per_step(0.005f, true));
    botlab_gyrodometry_t unmonitored = make(per_step(0.005f, false));
    float last = 0.0f;
    for (int k = 0; k < 50; ++k) {
        const bool frozen = k >= 10;
        const float dtheta_odo = frozen ? 0.0f : dtheta_turn;
        const float gyro = frozen ? last : static_cast<float>(kPi / 2.0) + 1e-4f * static_cast<float>(k);
        last = gyro;
        botlab_imu_health_step(&mon, true, gyro, dt);
        const bool trusted = botlab_imu_health_trusted(&mon);
        botlab_gyrodometry_step(&g, dtheta_odo, gyro * dt, trusted);
        botlab_gyrodometry_step(&unmonitored, dtheta_odo, gyro * dt, trusted);
    }
    EXPECT_NEAR(botlab_gyrodometry_heading(&g), 10.0 * kPi / 100.0, 1e-5);
    EXPECT_EQ(g.gyro_steps, 0u);
    // Unmonitored, the held pi/2 rad/s (0.0314 per step vs 0) keeps turning
    // the heading for 40 more steps: 50 * 0.0314 (within the noise 1e-4 k dt).
    EXPECT_NEAR(botlab_gyrodometry_heading(&unmonitored), 50.0 * kPi / 100.0, 2e-3);
}

// ---------------------------------------------------------------- health and bad input

TEST(Gyrodometry, UntrustedGyroIsIgnoredWithHealth)
{
    // Trusted = false, gyro 0.5 vs odometry 0.01: odometry, counted ignored.
    botlab_gyrodometry_t g = make(per_step(0.005f, true));
    EXPECT_FLOAT_EQ(botlab_gyrodometry_step(&g, 0.01f, 0.5f, false), 0.01f);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY);
    EXPECT_EQ(g.ignored_gyro_steps, 1u);
    EXPECT_EQ(g.difference_rad, 0.0f); // not compared
}

TEST(Gyrodometry, WithoutHealthTheTrustFlagIsIgnored)
{
    botlab_gyrodometry_t g = make(per_step(0.005f, false));
    EXPECT_FLOAT_EQ(botlab_gyrodometry_step(&g, 0.01f, 0.5f, false), 0.5f);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_GYRO);
}

TEST(Gyrodometry, NonFiniteGyroNeverReachesTheOutput)
{
    // In both modes, trusted or not: odometry's 0.01 each time, 6 * 0.01.
    for (const bool use_health : {true, false}) {
        botlab_gyrodometry_t g = make(per_step(0.005f, use_health));
        for (const float bad : {kNaN, kInf, -kInf}) {
            for (const bool trusted : {true, false}) {
                EXPECT_FLOAT_EQ(botlab_gyrodometry_step(&g, 0.01f, bad, trusted), 0.01f);
                EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY);
            }
        }
        EXPECT_NEAR(botlab_gyrodometry_heading(&g), 0.06, 1e-6);
        EXPECT_EQ(g.ignored_gyro_steps, 6u);
    }
}

TEST(Gyrodometry, NonFiniteOdometryIsPassedOnForTheOdometryToRefuse)
{
    botlab_gyrodometry_t g = make(per_step(0.005f, true));
    botlab_gyrodometry_step(&g, 0.01f, 0.01f, true);
    EXPECT_TRUE(std::isnan(botlab_gyrodometry_step(&g, kNaN, 0.2f, true)));
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_NONE);
    EXPECT_EQ(botlab_gyrodometry_step(&g, kInf, 0.2f, true), kInf);
    EXPECT_FLOAT_EQ(botlab_gyrodometry_heading(&g), 0.01f); // unchanged
    EXPECT_EQ(g.odometry_steps + g.gyro_steps, 1u);         // not counted
}

TEST(Gyrodometry, OverflowingDifferenceMeansDisagreement)
{
    // 3e38 - (-3e38) overflows to inf: they disagree, the gyro wins.
    botlab_gyrodometry_t g = make(per_step(0.005f, true));
    EXPECT_EQ(botlab_gyrodometry_step(&g, -3e38f, 3e38f, true), 3e38f);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_GYRO);
}

TEST(Gyrodometry, HeadingSumNeverOverflows)
{
    botlab_gyrodometry_t g = make(per_step(0.005f, true));
    botlab_gyrodometry_step(&g, 3e38f, 3e38f, true);
    botlab_gyrodometry_step(&g, 3e38f, 3e38f, true); // 6e38 > FLT_MAX: kept
    EXPECT_EQ(botlab_gyrodometry_heading(&g), 3e38f);
}

TEST(Gyrodometry, ResetClearsState)
{
    botlab_gyrodometry_t g = make(per_step(0.005f, true));
    botlab_gyrodometry_step(&g, 0.01f, 0.5f, true);
    botlab_gyrodometry_reset(&g);
    EXPECT_EQ(botlab_gyrodometry_heading(&g), 0.0f);
    EXPECT_EQ(botlab_gyrodometry_source(&g), BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY);
    EXPECT_EQ(g.gyro_steps, 0u);
    EXPECT_EQ(g.odometry_steps, 0u);
    EXPECT_EQ(g.ignored_gyro_steps, 0u);
    EXPECT_FLOAT_EQ(botlab_gyrodometry_threshold(&g), 0.005f); // config kept
}

TEST(Gyrodometry, NullPointers)
{
    const botlab_gyrodometry_config_t cfg = per_step(0.005f);
    botlab_gyrodometry_t g{};
    botlab_field_path_t where{};
    EXPECT_EQ(botlab_gyrodometry_validate(nullptr, &where), BOTLAB_ERR_NULL);
    EXPECT_STREQ(where.path, "cfg");
    EXPECT_EQ(botlab_gyrodometry_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_gyrodometry_init(&g, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_gyrodometry_step(nullptr, 0.25f, 1.0f, true), 0.25f);
    EXPECT_EQ(botlab_gyrodometry_heading(nullptr), 0.0f);
    EXPECT_EQ(botlab_gyrodometry_source(nullptr), BOTLAB_GYRODOMETRY_SOURCE_NONE);
    EXPECT_EQ(botlab_gyrodometry_threshold(nullptr), 0.0f);
    botlab_gyrodometry_reset(nullptr);
}

TEST(Gyrodometry, SourceNames)
{
    EXPECT_STREQ(botlab_gyrodometry_source_name(BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY), "odometry");
    EXPECT_STREQ(botlab_gyrodometry_source_name(BOTLAB_GYRODOMETRY_SOURCE_GYRO), "gyro");
    EXPECT_STREQ(botlab_gyrodometry_source_name(BOTLAB_GYRODOMETRY_SOURCE_NONE), "none");
    EXPECT_STREQ(botlab_gyrodometry_source_name(static_cast<botlab_gyrodometry_source_t>(7)),
                 "unknown");
}

// ---------------------------------------------------------------- validation

TEST(GyrodometryConfig, ValidHasNoField)
{
    EXPECT_EQ(refuse(per_step(0.005f)).status, BOTLAB_OK);
    EXPECT_EQ(refuse(per_step(0.005f)).path, "");
    EXPECT_EQ(refuse(per_rate(0.25f, 0.02f)).status, BOTLAB_OK);
}

TEST(GyrodometryConfig, Period)
{
    EXPECT_EQ(refuse(per_step(0.005f, true, 0.0f)).status, BOTLAB_ERR_PERIOD);
    EXPECT_EQ(refuse(per_step(0.005f, true, 0.0f)).path, "dt_s");
    EXPECT_EQ(refuse(per_step(0.005f, true, -0.02f)).status, BOTLAB_ERR_PERIOD);
    EXPECT_EQ(refuse(per_step(0.005f, true, kNaN)).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(per_step(0.005f, true, kNaN)).path, "dt_s");
}

TEST(GyrodometryConfig, NegativeOrNonFiniteThresholds)
{
    EXPECT_EQ(refuse(per_step(-0.005f)).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(per_step(-0.005f)).path, "threshold_per_step_rad");
    EXPECT_EQ(refuse(per_step(kInf)).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(per_step(kInf)).path, "threshold_per_step_rad");
    EXPECT_EQ(refuse(per_rate(-0.25f, 0.02f)).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(per_rate(-0.25f, 0.02f)).path, "threshold_rate_rad_s");
    EXPECT_EQ(refuse(per_rate(kNaN, 0.02f)).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(per_rate(kNaN, 0.02f)).path, "threshold_rate_rad_s");
}

TEST(GyrodometryConfig, ExactlyOneThresholdForm)
{
    botlab_gyrodometry_config_t both = per_step(0.005f);
    both.threshold_rate_rad_s = 0.25f;
    EXPECT_EQ(refuse(both).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(both).path, "threshold");
    EXPECT_EQ(refuse(per_step(0.0f)).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(per_step(0.0f)).path, "threshold");
}

TEST(GyrodometryConfig, RateTimesPeriodMustBeAPositiveFloat)
{
    // 1e-30 * 1e-20 underflows to 0; 1e30 * 1e30 overflows.
    EXPECT_EQ(refuse(per_rate(1e-30f, 1e-20f)).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(per_rate(1e-30f, 1e-20f)).path, "threshold");
    EXPECT_EQ(refuse(per_rate(1e30f, 1e30f)).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(per_rate(1e30f, 1e30f)).path, "threshold");
}

TEST(GyrodometryConfig, InitLeavesStateUntouchedOnError)
{
    botlab_gyrodometry_t g{};
    std::memset(&g, 0x5A, sizeof g);
    botlab_gyrodometry_t before;
    std::memcpy(&before, &g, sizeof g);
    const botlab_gyrodometry_config_t cfg = per_step(0.0f);
    EXPECT_EQ(botlab_gyrodometry_init(&g, &cfg), BOTLAB_ERR_RANGE);
    EXPECT_EQ(std::memcmp(&before, &g, sizeof g), 0);
}

// Provisional ticks: held aside, committed by the next trusted tick.  At the
// 0.005 rad preset, three ticks where the gyro turns 0.01 rad and odometry 0
// (a robot turned by hand): 2 provisional + 1 trusted give 3 * 0.01 rad.
TEST(GyrodometryProvisional, CommittedWhenTheGyroProvesAlive)
{
    botlab_gyrodometry_t g;
    const botlab_gyrodometry_config_t cfg = botlab_gyrodometry_report_config(0.02f);
    ASSERT_EQ(botlab_gyrodometry_init(&g, &cfg), BOTLAB_OK);
    EXPECT_EQ(botlab_gyrodometry_step_provisional(&g, 0.0f, 0.01f), 0.0f);
    EXPECT_EQ(botlab_gyrodometry_step_provisional(&g, 0.0f, 0.01f), 0.0f);
    EXPECT_FLOAT_EQ(botlab_gyrodometry_step(&g, 0.0f, 0.01f, true), 0.03f);
    EXPECT_FLOAT_EQ(botlab_gyrodometry_heading(&g), 0.03f);
}

// ... and dropped when the monitor declares a fault (the repeats were a freeze).
TEST(GyrodometryProvisional, DroppedWhenTheGyroIsUntrusted)
{
    botlab_gyrodometry_t g;
    const botlab_gyrodometry_config_t cfg = botlab_gyrodometry_report_config(0.02f);
    ASSERT_EQ(botlab_gyrodometry_init(&g, &cfg), BOTLAB_OK);
    // odometry turns 0.02 rad a tick while the frozen gyro holds 0
    for (int k = 0; k < 9; ++k) {
        EXPECT_EQ(botlab_gyrodometry_step_provisional(&g, 0.02f, 0.0f), 0.02f);
    }
    EXPECT_EQ(botlab_gyrodometry_step(&g, 0.02f, 0.0f, false), 0.02f);  // FROZEN: untrusted
    EXPECT_FLOAT_EQ(botlab_gyrodometry_heading(&g), 0.2f);              // odometry's exactly
    EXPECT_EQ(botlab_gyrodometry_step(&g, 0.0f, 0.0f, true), 0.0f);     // nothing left over
}

// Within the threshold the rule picks odometry: nothing is held.
TEST(GyrodometryProvisional, AgreementHoldsNothing)
{
    botlab_gyrodometry_t g;
    const botlab_gyrodometry_config_t cfg = botlab_gyrodometry_report_config(0.02f);
    ASSERT_EQ(botlab_gyrodometry_init(&g, &cfg), BOTLAB_OK);
    (void)botlab_gyrodometry_step_provisional(&g, 0.010f, 0.012f);  // |0.002| <= 0.005
    EXPECT_FLOAT_EQ(botlab_gyrodometry_step(&g, 0.010f, 0.012f, true), 0.010f);
}
