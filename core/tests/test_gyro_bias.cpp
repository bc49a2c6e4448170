// Tests of the gyro bias estimator (core/include/botlab/gyro_bias.h).
// Expected estimates are running means and first-order decays computed here
// in double precision.
#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <cstring>
#include <limits>

#include "botlab/gyro_bias.h"

namespace {

using botlab_test::kNaN;
using botlab_test::kInf;
constexpr float kDt = 0.02f;

// tau 10 s at 50 Hz: alpha = 1 - exp(-0.002) = 1.998e-3, running mean for
// the first 1/alpha = 500.5 samples.  No settle time unless a test sets it.
botlab_gyro_bias_config_t test_config(float settle_time_s = 0.0f)
{
    botlab_gyro_bias_config_t cfg{};
    cfg.dt_s = kDt;
    cfg.time_constant_s = 10.0f;
    cfg.settle_time_s = settle_time_s;
    cfg.max_abs_rate_rad_s = 0.1f;
    return cfg;
}

botlab_gyro_bias_t make(const botlab_gyro_bias_config_t &cfg = test_config())
{
    botlab_gyro_bias_t b{};
    EXPECT_EQ(botlab_gyro_bias_init(&b, &cfg), BOTLAB_OK);
    return b;
}

// Zero-mean noise pattern of period 4: +2e-3, -1e-3, -2e-3, +1e-3.
float noise(int k)
{
    static const float pattern[4] = {2e-3f, -1e-3f, -2e-3f, 1e-3f};
    return pattern[k % 4];
}

botlab_test::Refusal refuse(const botlab_gyro_bias_config_t &cfg)
{
    return botlab_test::refusal(botlab_gyro_bias_validate, cfg);
}

} // namespace

TEST(GyroBias, StartsAtZero)
{
    const botlab_gyro_bias_t b = make();
    EXPECT_EQ(botlab_gyro_bias_estimate(&b), 0.0f);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 0u);
}

TEST(GyroBias, AlphaIsExactDiscretisationOfTheTimeConstant)
{
    // alpha = 1 - exp(-dt / tau) = 1 - exp(-0.002) = 1.998002e-3.
    const botlab_gyro_bias_t b = make();
    EXPECT_NEAR(b.alpha, 1.0 - std::exp(-0.02 / 10.0), 1e-9);
}

TEST(GyroBias, FirstSamplesGiveTheirRunningMean)
{
    // n <= 1/alpha: the estimate is the plain mean.  (1 + 2 + 6) e-3 / 3 = 3e-3.
    botlab_gyro_bias_t b = make();
    EXPECT_FLOAT_EQ(botlab_gyro_bias_step(&b, 1e-3f, true, true), 1e-3f);
    EXPECT_NEAR(botlab_gyro_bias_step(&b, 2e-3f, true, true), 1.5e-3, 1e-9);
    EXPECT_NEAR(botlab_gyro_bias_step(&b, 6e-3f, true, true), 3e-3, 1e-9);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 3u);
}

TEST(GyroBias, ConvergesToTheInjectedBiasWhileStill)
{
    // Bias 0.0123 rad/s plus the zero-mean pattern: after 400 samples (100
    // whole periods, still in the running-mean phase) the mean is the bias.
    botlab_gyro_bias_t b = make();
    const float bias = 0.0123f;
    for (int k = 0; k < 400; ++k) botlab_gyro_bias_step(&b, bias + noise(k), true, true);
    EXPECT_NEAR(botlab_gyro_bias_estimate(&b), 0.0123, 1e-6);
}

TEST(GyroBias, LowPassFollowsSlowDriftWithItsTimeConstant)
{
    // 600 samples of b0 = 0.01 (beyond 1/alpha = 500.5, so the low-pass
    // phase has begun), then b1 = 0.02 for k samples: the error decays as
    // (1 - alpha)^k, e.g. k = 500 (10 s = tau): 0.01 e^-1 = 3.68e-3.
    botlab_gyro_bias_t b = make();
    for (int k = 0; k < 600; ++k) botlab_gyro_bias_step(&b, 0.01f, true, true);
    ASSERT_NEAR(botlab_gyro_bias_estimate(&b), 0.01, 1e-7);
    const double alpha = 1.0 - std::exp(-0.002);
    for (int k = 1; k <= 500; ++k) {
        const float est = botlab_gyro_bias_step(&b, 0.02f, true, true);
        const double expected = 0.02 - 0.01 * std::pow(1.0 - alpha, k);
        ASSERT_NEAR(est, expected, 1e-6) << k;
    }
    EXPECT_NEAR(botlab_gyro_bias_estimate(&b), 0.02 - 0.01 * std::exp(-1.0), 2e-6);
}

TEST(GyroBias, TimeConstantFarAboveThePeriodIsAPlainRunningMean)
{
    // dt / tau = 1e-30 / 1e30 underflows: alpha = 0, so the estimate is the
    // running mean for ever, here of 1e-3, 3e-3, 5e-3, 7e-3 -> 4e-3.
    botlab_gyro_bias_config_t cfg = test_config();
    cfg.dt_s = 1e-30f;
    cfg.time_constant_s = 1e30f;
    botlab_gyro_bias_t b = make(cfg);
    EXPECT_EQ(b.alpha, 0.0f);
    for (const float x : {1e-3f, 3e-3f, 5e-3f, 7e-3f}) botlab_gyro_bias_step(&b, x, true, true);
    EXPECT_NEAR(botlab_gyro_bias_estimate(&b), 4e-3, 1e-9);
}

TEST(GyroBias, FrozenWhileTheWheelsMove)
{
    botlab_gyro_bias_t b = make();
    for (int k = 0; k < 40; ++k) botlab_gyro_bias_step(&b, 0.01f + noise(k), true, true);
    const float learned = botlab_gyro_bias_estimate(&b);
    const uint32_t samples = botlab_gyro_bias_samples(&b);
    // Turning at 0.05 rad/s (inside the gate) with the wheels moving: ignored.
    for (int k = 0; k < 100; ++k) {
        EXPECT_EQ(botlab_gyro_bias_step(&b, 0.05f, true, false), learned);
    }
    EXPECT_EQ(botlab_gyro_bias_samples(&b), samples);
}

TEST(GyroBias, SettleTicksAreSkippedAfterEveryStop)
{
    // settle 0.2 s at 0.02 s = 10 ticks: still ticks 1..10 skipped, 11 taken.
    botlab_gyro_bias_t b = make(test_config(0.2f));
    EXPECT_EQ(b.settle_ticks, 10u);
    for (int k = 1; k <= 10; ++k) {
        botlab_gyro_bias_step(&b, 0.01f, true, true);
        ASSERT_EQ(botlab_gyro_bias_samples(&b), 0u) << k;
    }
    EXPECT_FLOAT_EQ(botlab_gyro_bias_step(&b, 0.01f, true, true), 0.01f);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 1u);
    // Moving resets the settle count: 10 more skipped ticks after the stop.
    botlab_gyro_bias_step(&b, 0.01f, true, false);
    for (int k = 1; k <= 10; ++k) botlab_gyro_bias_step(&b, 0.03f, true, true);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 1u);
    botlab_gyro_bias_step(&b, 0.03f, true, true);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 2u);
    EXPECT_NEAR(botlab_gyro_bias_estimate(&b), 0.02, 1e-8); // mean of 0.01, 0.03
}

TEST(GyroBias, SettleTimeRoundsUpToWholeTicks)
{
    // ceil(0.05 / 0.02) = ceil(2.5) = 3; ceil(0.2 / 0.02) = 10 despite the
    // float quotient 10.000001.
    EXPECT_EQ(make(test_config(0.05f)).settle_ticks, 3u);
    EXPECT_EQ(make(test_config(0.2f)).settle_ticks, 10u);
    EXPECT_EQ(make(test_config(0.0f)).settle_ticks, 0u);
}

TEST(GyroBias, UntrustedSamplesNeverEnter)
{
    botlab_gyro_bias_t b = make();
    botlab_gyro_bias_step(&b, 0.01f, true, true);
    for (int k = 0; k < 50; ++k) botlab_gyro_bias_step(&b, 0.09f, false, true);
    EXPECT_FLOAT_EQ(botlab_gyro_bias_estimate(&b), 0.01f);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 1u);
}

TEST(GyroBias, NonFiniteSamplesNeverEnterEvenIfCalledTrusted)
{
    botlab_gyro_bias_t b = make();
    botlab_gyro_bias_step(&b, 0.01f, true, true);
    for (const float bad : {kNaN, kInf, -kInf}) {
        EXPECT_FLOAT_EQ(botlab_gyro_bias_step(&b, bad, true, true), 0.01f);
    }
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 1u);
}

TEST(GyroBias, RobotTurnedByHandWithWheelsStillIsNotBias)
{
    // Lifted and turned at 1 rad/s: wheels still, gyro trusted, but far
    // beyond the 0.1 rad/s gate: the estimate keeps 0.01.
    botlab_gyro_bias_t b = make();
    botlab_gyro_bias_step(&b, 0.01f, true, true);
    for (int k = 0; k < 100; ++k) botlab_gyro_bias_step(&b, 1.0f, true, true);
    for (int k = 0; k < 100; ++k) botlab_gyro_bias_step(&b, -1.0f, true, true);
    EXPECT_FLOAT_EQ(botlab_gyro_bias_estimate(&b), 0.01f);
}

TEST(GyroBias, GateIsInclusive)
{
    // |x| <= 0.1 enters; the next float above does not.
    botlab_gyro_bias_t b = make();
    botlab_gyro_bias_step(&b, -0.1f, true, true);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 1u);
    botlab_gyro_bias_step(&b, std::nextafter(0.1f, 1.0f), true, true);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 1u);
}

TEST(GyroBias, ResetForgetsEverything)
{
    botlab_gyro_bias_t b = make(test_config(0.2f));
    for (int k = 0; k < 30; ++k) botlab_gyro_bias_step(&b, 0.01f, true, true);
    botlab_gyro_bias_reset(&b);
    EXPECT_EQ(botlab_gyro_bias_estimate(&b), 0.0f);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 0u);
    EXPECT_EQ(b.still_ticks, 0u);
    EXPECT_EQ(b.settle_ticks, 10u); // config kept
}

TEST(GyroBias, DefaultConfig)
{
    const botlab_gyro_bias_config_t cfg = botlab_gyro_bias_default_config();
    EXPECT_EQ(refuse(cfg).status, BOTLAB_OK);
    EXPECT_EQ(refuse(cfg).path, "");
    EXPECT_FLOAT_EQ(cfg.dt_s, 0.02f);
    EXPECT_FLOAT_EQ(cfg.time_constant_s, 10.0f);
    EXPECT_FLOAT_EQ(cfg.settle_time_s, 0.2f);
    EXPECT_FLOAT_EQ(cfg.max_abs_rate_rad_s, 0.1f);
}

TEST(GyroBias, NullPointers)
{
    const botlab_gyro_bias_config_t cfg = test_config();
    botlab_gyro_bias_t b{};
    botlab_field_path_t where{};
    EXPECT_EQ(botlab_gyro_bias_validate(nullptr, &where), BOTLAB_ERR_NULL);
    EXPECT_STREQ(where.path, "cfg");
    EXPECT_EQ(botlab_gyro_bias_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_gyro_bias_init(&b, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_gyro_bias_step(nullptr, 0.01f, true, true), 0.0f);
    EXPECT_EQ(botlab_gyro_bias_estimate(nullptr), 0.0f);
    EXPECT_EQ(botlab_gyro_bias_samples(nullptr), 0u);
    botlab_gyro_bias_reset(nullptr);
}

TEST(GyroBiasConfig, Period)
{
    botlab_gyro_bias_config_t cfg = test_config();
    cfg.dt_s = 0.0f;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_PERIOD);
    EXPECT_EQ(refuse(cfg).path, "dt_s");
    cfg.dt_s = kNaN;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(cfg).path, "dt_s");
}

TEST(GyroBiasConfig, TimeConstant)
{
    botlab_gyro_bias_config_t cfg = test_config();
    cfg.time_constant_s = 0.0f;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_GAIN);
    EXPECT_EQ(refuse(cfg).path, "time_constant_s");
    cfg.time_constant_s = kInf;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(cfg).path, "time_constant_s");
}

TEST(GyroBiasConfig, SettleTime)
{
    botlab_gyro_bias_config_t cfg = test_config();
    cfg.settle_time_s = -0.1f;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(cfg).path, "settle_time_s");
    cfg.settle_time_s = kNaN;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(cfg).path, "settle_time_s");
    cfg.settle_time_s = 1e30f; // 5e31 ticks do not fit the counter
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(cfg).path, "settle_time_s");
}

TEST(GyroBiasConfig, Gate)
{
    botlab_gyro_bias_config_t cfg = test_config();
    cfg.max_abs_rate_rad_s = 0.0f;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_LIMITS);
    EXPECT_EQ(refuse(cfg).path, "max_abs_rate_rad_s");
    cfg.max_abs_rate_rad_s = kNaN;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(cfg).path, "max_abs_rate_rad_s");
}

TEST(GyroBiasConfig, InitLeavesStateUntouchedOnError)
{
    botlab_gyro_bias_t b{};
    std::memset(&b, 0x3C, sizeof b);
    botlab_gyro_bias_t before;
    std::memcpy(&before, &b, sizeof b);
    botlab_gyro_bias_config_t cfg = test_config();
    cfg.time_constant_s = -1.0f;
    EXPECT_EQ(botlab_gyro_bias_init(&b, &cfg), BOTLAB_ERR_GAIN);
    EXPECT_EQ(std::memcmp(&before, &b, sizeof b), 0);
}

// From power-up (from_power_up, gyro_bias.h): good samples the monitor does
// not trust yet are held while the robot has not moved, and the first
// trusted sample commits them as their running mean.
namespace {

botlab_gyro_bias_t make_power_up(float settle_time_s = 0.2f)
{
    botlab_gyro_bias_config_t cfg = test_config(settle_time_s);
    cfg.from_power_up = true;
    return make(cfg);
}

} // namespace

TEST(GyroBiasPowerUp, HeldSamplesCommitOnTheFirstTrustedOneEvenWhileMoving)
{
    botlab_gyro_bias_t b = make_power_up();
    // Five good, untrusted, still samples: 0.002 + noise(0..4), mean 0.002 + 0.4e-3.
    for (int k = 0; k < 5; ++k) {
        EXPECT_EQ(botlab_gyro_bias_step_power_up(&b, 0.002f + noise(k), false, true, false, true), 0.0f);
    }
    EXPECT_EQ(botlab_gyro_bias_held(&b), 5u);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 0u);
    EXPECT_NEAR(botlab_gyro_bias_provisional(&b), 0.0024, 1e-7);
    // The wheels turn: nothing more is held (a turning robot's rate is no bias) ...
    (void)botlab_gyro_bias_step_power_up(&b, 0.05f, false, true, false, false);
    EXPECT_EQ(botlab_gyro_bias_held(&b), 5u);
    // ... and the first trusted sample, while moving, commits the five only.
    EXPECT_NEAR(botlab_gyro_bias_step_power_up(&b, 0.05f, true, true, false, false), 0.0024, 1e-7);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 5u);
    EXPECT_EQ(botlab_gyro_bias_held(&b), 0u);
}

TEST(GyroBiasPowerUp, NoSettleTimeUntilTheWheelsFirstTurn)
{
    // settle 0.2 s = 10 ticks: without from_power_up the first 10 still ticks
    // take nothing; from power-up every trusted still tick counts.
    botlab_gyro_bias_t plain = make(test_config(0.2f));
    botlab_gyro_bias_t up = make_power_up(0.2f);
    double sum = 0.0;
    for (int k = 0; k < 4; ++k) {
        (void)botlab_gyro_bias_step_power_up(&plain, 0.002f + noise(k), true, true, false, true);
        (void)botlab_gyro_bias_step_power_up(&up, 0.002f + noise(k), true, true, false, true);
        sum += 0.002 + noise(k);
    }
    EXPECT_EQ(botlab_gyro_bias_samples(&plain), 0u);
    EXPECT_EQ(botlab_gyro_bias_samples(&up), 4u);
    EXPECT_NEAR(botlab_gyro_bias_estimate(&up), sum / 4.0, 1e-7);
    // Once moved, the settle rule is back: 10 still ticks before a sample.
    (void)botlab_gyro_bias_step_power_up(&up, 0.0f, true, true, false, false);
    for (int k = 0; k < 10; ++k) {
        (void)botlab_gyro_bias_step_power_up(&up, 0.01f, true, true, false, true);
    }
    EXPECT_EQ(botlab_gyro_bias_samples(&up), 4u);
    (void)botlab_gyro_bias_step_power_up(&up, 0.01f, true, true, false, true);
    EXPECT_EQ(botlab_gyro_bias_samples(&up), 5u);
}

TEST(GyroBiasPowerUp, AFaultDropsTheHeldSamples)
{
    botlab_gyro_bias_t b = make_power_up();
    for (int k = 0; k < 5; ++k) {
        (void)botlab_gyro_bias_step_power_up(&b, 0.002f, false, true, false, true);
    }
    (void)botlab_gyro_bias_step_power_up(&b, kNaN, false, false, true, true);
    EXPECT_EQ(botlab_gyro_bias_held(&b), 0u);
    (void)botlab_gyro_bias_step_power_up(&b, 0.05f, false, true, false, false);
    EXPECT_EQ(botlab_gyro_bias_step_power_up(&b, 0.05f, true, true, false, false), 0.0f);
    EXPECT_EQ(botlab_gyro_bias_samples(&b), 0u);
    // An implausible rate (a hand turn) or NaN is never held either.
    botlab_gyro_bias_t c = make_power_up();
    (void)botlab_gyro_bias_step_power_up(&c, 0.5f, false, true, false, true);
    (void)botlab_gyro_bias_step_power_up(&c, kNaN, false, true, false, true);
    EXPECT_EQ(botlab_gyro_bias_held(&c), 0u);
}

TEST(GyroBiasPowerUp, OffIsThePlainStep)
{
    botlab_gyro_bias_t a = make(test_config(0.2f));
    botlab_gyro_bias_t b = make(test_config(0.2f));
    for (int k = 0; k < 30; ++k) {
        const bool still = (k % 7) != 3;
        const float z = 0.002f + noise(k);
        EXPECT_EQ(botlab_gyro_bias_step_power_up(&a, z, k > 5, true, false, still),
                  botlab_gyro_bias_step(&b, z, k > 5, still)) << k;
    }
    EXPECT_EQ(botlab_gyro_bias_held(&a), 0u);
    EXPECT_EQ(botlab_gyro_bias_step_power_up(nullptr, 0.0f, true, true, false, true), 0.0f);
    EXPECT_EQ(botlab_gyro_bias_provisional(nullptr), 0.0f);
}
