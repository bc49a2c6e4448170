// Tests of the IMU health monitor (core/include/botlab/imu_health.h).
// Tick counts are derived from the rules in the header: STALE after
// ceil(sample_timeout_s / dt_s) ticks without a sample, NOT_STARTED after
// ceil(startup_timeout_s / dt_s), FROZEN on the frozen_count-th identical
// sample, OK after recover_count good samples.
#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>

#include "botlab/imu_health.h"

namespace {

using botlab_test::kNaN;
using botlab_test::kInf;
constexpr float kDt = 0.02f; // 50 Hz

// startup 0.5 s, stale 0.1 s, frozen at 5 identical, range 10 rad/s, recover 3.
botlab_imu_health_config_t test_config()
{
    botlab_imu_health_config_t cfg{};
    cfg.startup_timeout_s = 0.5f;
    cfg.sample_timeout_s = 0.1f;
    cfg.frozen_count = 5u;
    cfg.max_abs_rate_rad_s = 10.0f;
    cfg.recover_count = 3u;
    return cfg;
}

botlab_imu_health_t make_monitor(const botlab_imu_health_config_t &cfg = test_config())
{
    botlab_imu_health_t mon{};
    EXPECT_EQ(botlab_imu_health_init(&mon, &cfg), BOTLAB_OK);
    return mon;
}

// A live gyro: every sample differs from the previous one (steps of 1e-3
// rad/s are far above a float ulp near 0.05).
float live(int k)
{
    return 0.05f + 0.001f * static_cast<float>(k % 1000);
}

// Feeds n distinct live samples; returns the state after the last.
botlab_imu_state_t feed_live(botlab_imu_health_t &mon, int n, int first = 0)
{
    botlab_imu_state_t st = botlab_imu_health_state(&mon);
    for (int k = 0; k < n; ++k) {
        st = botlab_imu_health_step(&mon, true, live(first + k), kDt);
    }
    return st;
}

// A monitor already in OK (recover_count = 3 live samples after init).
botlab_imu_health_t healthy_monitor(const botlab_imu_health_config_t &cfg = test_config())
{
    botlab_imu_health_t mon = make_monitor(cfg);
    EXPECT_EQ(feed_live(mon, static_cast<int>(cfg.recover_count)), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    return mon;
}

botlab_test::Refusal refuse(const botlab_imu_health_config_t &cfg)
{
    return botlab_test::refusal(botlab_imu_health_validate, cfg);
}

} // namespace

// ---------------------------------------------------------------- start-up

TEST(ImuHealth, StartsInStartingUntrusted)
{
    const botlab_imu_health_t mon = make_monitor();
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_STARTING);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(mon.fault_count, 0u);
}

TEST(ImuHealth, TrustedOnlyAfterRecoverCountGoodSamples)
{
    // recover_count = 3: samples 1 and 2 RECOVERING (untrusted), 3 -> OK.
    botlab_imu_health_t mon = make_monitor();
    EXPECT_EQ(botlab_imu_health_step(&mon, true, live(0), kDt), BOTLAB_IMU_RECOVERING);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_TRUE(mon.changed);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, live(1), kDt), BOTLAB_IMU_RECOVERING);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_FALSE(mon.changed);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, live(2), kDt), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    EXPECT_TRUE(mon.changed);
    EXPECT_EQ(mon.fault_count, 0u); // STARTING and RECOVERING are not faults
}

TEST(ImuHealth, RecoverCountOneTrustsTheFirstSample)
{
    botlab_imu_health_config_t cfg = test_config();
    cfg.recover_count = 1u;
    botlab_imu_health_t mon = make_monitor(cfg);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, live(0), kDt), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
}

TEST(ImuHealth, NotStartedAfterExactlyCeilStartupOverDtTicks)
{
    // 0.5 s / 0.02 s = 25 ticks: 24 ticks STARTING, the 25th NOT_STARTED.
    botlab_imu_health_t mon = make_monitor();
    for (int k = 1; k <= 24; ++k) {
        EXPECT_EQ(botlab_imu_health_step(&mon, false, 0.0f, kDt), BOTLAB_IMU_STARTING) << k;
        EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    }
    EXPECT_EQ(botlab_imu_health_step(&mon, false, 0.0f, kDt), BOTLAB_IMU_NOT_STARTED);
    EXPECT_TRUE(mon.changed);
    EXPECT_EQ(mon.fault_count, 1u);
}

TEST(ImuHealth, NotStartedWithNonIntegerTimeoutRatio)
{
    // startup 0.05 s at 0.02 s: ceil(2.5) = 3 ticks.
    botlab_imu_health_config_t cfg = test_config();
    cfg.startup_timeout_s = 0.05f;
    botlab_imu_health_t mon = make_monitor(cfg);
    EXPECT_EQ(botlab_imu_health_step(&mon, false, 0.0f, kDt), BOTLAB_IMU_STARTING);
    EXPECT_EQ(botlab_imu_health_step(&mon, false, 0.0f, kDt), BOTLAB_IMU_STARTING);
    EXPECT_EQ(botlab_imu_health_step(&mon, false, 0.0f, kDt), BOTLAB_IMU_NOT_STARTED);
}

TEST(ImuHealth, NeverStartedIsNeverTrustedAndCountedOnce)
{
    botlab_imu_health_t mon = make_monitor();
    for (int k = 0; k < 1000; ++k) {
        botlab_imu_health_step(&mon, false, 0.0f, kDt);
        ASSERT_FALSE(botlab_imu_health_trusted(&mon)) << k;
    }
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_NOT_STARTED);
    EXPECT_EQ(mon.fault_count, 1u); // one entry into the fault, not one per tick
    EXPECT_TRUE(std::isfinite(mon.since_sample_s));
}

TEST(ImuHealth, LateStartRecoversAfterRecoverCount)
{
    botlab_imu_health_t mon = make_monitor();
    for (int k = 0; k < 30; ++k) botlab_imu_health_step(&mon, false, 0.0f, kDt);
    ASSERT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_NOT_STARTED);
    EXPECT_EQ(feed_live(mon, 2), BOTLAB_IMU_RECOVERING);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(feed_live(mon, 1, 2), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
}

// ---------------------------------------------------------------- stale

struct StaleCase {
    float timeout_s, dt_s;
    int ticks; // ceil(timeout / dt), worked out by hand
};

class ImuHealthStale : public ::testing::TestWithParam<StaleCase> {};

TEST_P(ImuHealthStale, StaleAfterExactlyCeilTimeoutOverDtTicks)
{
    const StaleCase c = GetParam();
    botlab_imu_health_config_t cfg = test_config();
    cfg.sample_timeout_s = c.timeout_s;
    botlab_imu_health_t mon = healthy_monitor(cfg);
    for (int k = 1; k < c.ticks; ++k) {
        // Still OK, but a tick without a sample has nothing to trust.
        EXPECT_EQ(botlab_imu_health_step(&mon, false, 0.0f, c.dt_s), BOTLAB_IMU_OK) << k;
        EXPECT_FALSE(botlab_imu_health_trusted(&mon)) << k;
    }
    EXPECT_EQ(botlab_imu_health_step(&mon, false, 0.0f, c.dt_s), BOTLAB_IMU_STALE);
    EXPECT_TRUE(mon.changed);
    EXPECT_EQ(mon.fault_count, 1u);
}

INSTANTIATE_TEST_SUITE_P(Ticks, ImuHealthStale,
                         ::testing::Values(StaleCase{0.1f, 0.02f, 5},  // 5 exactly
                                           StaleCase{0.1f, 0.01f, 10}, // 10 exactly
                                           StaleCase{0.05f, 0.02f, 3}, // ceil(2.5)
                                           StaleCase{0.1f, 0.03f, 4},  // ceil(3.33)
                                           StaleCase{0.1f, 0.04f, 3},  // ceil(2.5)
                                           StaleCase{0.01f, 0.02f, 1}));

TEST(ImuHealth, SampleRestartsTheStaleClock)
{
    // 4 ticks without, one sample, 4 without: never 5 in a row -> never STALE.
    botlab_imu_health_t mon = healthy_monitor();
    int k = 10;
    for (int round = 0; round < 5; ++round) {
        for (int i = 0; i < 4; ++i) {
            EXPECT_EQ(botlab_imu_health_step(&mon, false, 0.0f, kDt), BOTLAB_IMU_OK);
        }
        EXPECT_EQ(botlab_imu_health_step(&mon, true, live(k++), kDt), BOTLAB_IMU_OK);
        EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    }
}

TEST(ImuHealth, StaleRecoversAfterRecoverCountGoodSamples)
{
    botlab_imu_health_t mon = healthy_monitor();
    for (int k = 0; k < 5; ++k) botlab_imu_health_step(&mon, false, 0.0f, kDt);
    ASSERT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_STALE);
    EXPECT_EQ(feed_live(mon, 1, 100), BOTLAB_IMU_RECOVERING);
    EXPECT_EQ(feed_live(mon, 1, 101), BOTLAB_IMU_RECOVERING);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(feed_live(mon, 1, 102), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
}

TEST(ImuHealth, GapDuringRecoveryDoesNotResetCountUnlessStale)
{
    // Good, gap of 2 ticks (< 5), good, good -> OK on the third good sample.
    botlab_imu_health_t mon = make_monitor();
    feed_live(mon, 1);
    botlab_imu_health_step(&mon, false, 0.0f, kDt);
    botlab_imu_health_step(&mon, false, 0.0f, kDt);
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_RECOVERING);
    EXPECT_EQ(feed_live(mon, 1, 1), BOTLAB_IMU_RECOVERING);
    EXPECT_EQ(feed_live(mon, 1, 2), BOTLAB_IMU_OK);
}

TEST(ImuHealth, HugeDtStaysFinite)
{
    botlab_imu_health_t mon = healthy_monitor();
    for (int k = 0; k < 3; ++k) botlab_imu_health_step(&mon, false, 0.0f, FLT_MAX);
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_STALE);
    EXPECT_TRUE(std::isfinite(mon.since_sample_s));
}

// ---------------------------------------------------------------- frozen

TEST(ImuHealth, FrozenOnExactlyTheNthIdenticalSample)
{
    // frozen_count = 5: the first copy of v differs from the previous live
    // sample (trusted), copies 2..4 are repeats (OK but untrusted), copy 5
    // makes the run 5 long -> FROZEN.
    botlab_imu_health_t mon = healthy_monitor();
    const float v = 0.7f;
    EXPECT_EQ(botlab_imu_health_step(&mon, true, v, kDt), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    for (int copy = 2; copy <= 4; ++copy) {
        EXPECT_EQ(botlab_imu_health_step(&mon, true, v, kDt), BOTLAB_IMU_OK) << copy;
        EXPECT_FALSE(botlab_imu_health_trusted(&mon)) << copy;
    }
    EXPECT_EQ(botlab_imu_health_step(&mon, true, v, kDt), BOTLAB_IMU_FROZEN);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_TRUE(mon.changed);
    EXPECT_EQ(mon.fault_count, 1u);
    // Further copies keep it FROZEN without counting a new fault.
    for (int k = 0; k < 50; ++k) botlab_imu_health_step(&mon, true, v, kDt);
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_FROZEN);
    EXPECT_EQ(mon.fault_count, 1u);
}

TEST(ImuHealth, FrozenCountTwoFreezesOnFirstRepeat)
{
    botlab_imu_health_config_t cfg = test_config();
    cfg.frozen_count = 2u;
    botlab_imu_health_t mon = healthy_monitor(cfg);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.3f, kDt), BOTLAB_IMU_OK);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.3f, kDt), BOTLAB_IMU_FROZEN);
}

TEST(ImuHealth, FreezeHoldingTheLastValueIsNeverTrusted)
{
    // The driver keeps returning the last live sample: the first copy is
    // already a repeat, so no frozen sample is ever trusted.
    botlab_imu_health_t mon = healthy_monitor();
    const float last = live(2); // the last sample healthy_monitor fed
    for (int k = 0; k < 20; ++k) {
        botlab_imu_health_step(&mon, true, last, kDt);
        ASSERT_FALSE(botlab_imu_health_trusted(&mon)) << k;
    }
    // 1 live + 4 copies = 5 identical -> FROZEN on the 4th copy.
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_FROZEN);
}

TEST(ImuHealth, ZeroFromPowerUpIsNeverTrusted)
{
    // The report's IMU: reads exactly 0 from the start.  First 0 is good
    // (RECOVERING, 1 of 3), the repeats neither count nor reset, the 5th
    // makes it FROZEN.  Never trusted.
    botlab_imu_health_t mon = make_monitor();
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.0f, kDt), BOTLAB_IMU_RECOVERING);
    for (int k = 2; k <= 4; ++k) {
        EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.0f, kDt), BOTLAB_IMU_RECOVERING) << k;
    }
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.0f, kDt), BOTLAB_IMU_FROZEN);
    for (int k = 0; k < 100; ++k) {
        botlab_imu_health_step(&mon, true, 0.0f, kDt);
        ASSERT_FALSE(botlab_imu_health_trusted(&mon));
    }
}

TEST(ImuHealth, SingleRepeatInALiveStreamIsSkippedNotFrozen)
{
    // a, a, b: the repeat is untrusted, b differs -> run ends, trusted again
    // at once (OK was never left, so no recovery is needed).
    botlab_imu_health_t mon = healthy_monitor();
    botlab_imu_health_step(&mon, true, 0.4f, kDt);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    botlab_imu_health_step(&mon, true, 0.4f, kDt);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.41f, kDt), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(mon.identical_count, 1u);
    EXPECT_EQ(mon.fault_count, 0u);
}

TEST(ImuHealth, RepeatsSeparatedByNewValuesNeverFreeze)
{
    // a a a a b b b b a a a a ...: runs of 4 < 5 never freeze.
    botlab_imu_health_t mon = healthy_monitor();
    for (int run = 0; run < 20; ++run) {
        const float v = (run % 2 == 0) ? 0.2f : 0.3f;
        for (int i = 0; i < 4; ++i) {
            ASSERT_EQ(botlab_imu_health_step(&mon, true, v, kDt), BOTLAB_IMU_OK);
        }
    }
}

TEST(ImuHealth, FrozenRecoversAfterRecoverCountDistinctSamples)
{
    botlab_imu_health_t mon = healthy_monitor();
    for (int k = 0; k < 5; ++k) botlab_imu_health_step(&mon, true, 0.9f, kDt);
    ASSERT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_FROZEN);
    EXPECT_EQ(feed_live(mon, 2, 10), BOTLAB_IMU_RECOVERING);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(feed_live(mon, 1, 12), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
}

TEST(ImuHealth, RepeatWhileRecoveringNeitherCountsNorResets)
{
    // After FROZEN: a (1), a repeat (still 1), b (2), c (3) -> OK at c.
    botlab_imu_health_t mon = healthy_monitor();
    for (int k = 0; k < 5; ++k) botlab_imu_health_step(&mon, true, 0.9f, kDt);
    ASSERT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_FROZEN);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.1f, kDt), BOTLAB_IMU_RECOVERING);
    EXPECT_EQ(mon.good_count, 1u);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.1f, kDt), BOTLAB_IMU_RECOVERING);
    EXPECT_EQ(mon.good_count, 1u);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.2f, kDt), BOTLAB_IMU_RECOVERING);
    EXPECT_EQ(mon.good_count, 2u);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.3f, kDt), BOTLAB_IMU_OK);
}

TEST(ImuHealth, ComparisonIsOnBitsSoPlusAndMinusZeroDiffer)
{
    // +0.0f and -0.0f compare equal as floats but not as bit patterns: the
    // header's rule is bit identity.
    botlab_imu_health_t mon = healthy_monitor();
    botlab_imu_health_step(&mon, true, 0.0f, kDt);
    botlab_imu_health_step(&mon, true, -0.0f, kDt);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(mon.identical_count, 1u);
}

// ---------------------------------------------------------------- bad values

TEST(ImuHealth, NonFiniteSamplesAreNeverTrusted)
{
    for (const float bad : {kNaN, kInf, -kInf}) {
        botlab_imu_health_t mon = healthy_monitor();
        EXPECT_EQ(botlab_imu_health_step(&mon, true, bad, kDt), BOTLAB_IMU_NONFINITE);
        EXPECT_FALSE(botlab_imu_health_trusted(&mon));
        EXPECT_EQ(mon.fault_count, 1u);
        // Recovery needs 3 good samples again.
        EXPECT_EQ(feed_live(mon, 2, 50), BOTLAB_IMU_RECOVERING);
        EXPECT_EQ(feed_live(mon, 1, 52), BOTLAB_IMU_OK);
    }
}

TEST(ImuHealth, OutOfRangeSamplesAreNeverTrusted)
{
    // max 10 rad/s: 10 is in range (|x| <= max), the next float above and
    // -10.5 are out.
    botlab_imu_health_t mon = healthy_monitor();
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 10.0f, kDt), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(botlab_imu_health_step(&mon, true, -10.0f, kDt), BOTLAB_IMU_OK);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, std::nextafter(10.0f, 20.0f), kDt),
              BOTLAB_IMU_OUT_OF_RANGE);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(botlab_imu_health_step(&mon, true, -10.5f, kDt), BOTLAB_IMU_OUT_OF_RANGE);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(mon.fault_count, 1u); // stayed in the same fault
}

TEST(ImuHealth, BadSampleBetweenFaultsCountsAsNewFault)
{
    botlab_imu_health_t mon = healthy_monitor();
    botlab_imu_health_step(&mon, true, kNaN, kDt);
    botlab_imu_health_step(&mon, true, 50.0f, kDt);
    botlab_imu_health_step(&mon, true, kNaN, kDt);
    EXPECT_EQ(mon.fault_count, 3u);
}

TEST(ImuHealth, BadSampleResetsRecoveryCount)
{
    botlab_imu_health_t mon = make_monitor();
    feed_live(mon, 2);
    EXPECT_EQ(mon.good_count, 2u);
    botlab_imu_health_step(&mon, true, kNaN, kDt);
    EXPECT_EQ(feed_live(mon, 2, 10), BOTLAB_IMU_RECOVERING); // 2 of 3 again
    EXPECT_EQ(feed_live(mon, 1, 12), BOTLAB_IMU_OK);
}

TEST(ImuHealth, BadSampleEndsTheIdenticalRun)
{
    // a a a a NaN a: the run of 4 is cut by the NaN, so the last a starts a
    // new run (good, RECOVERING 1 of 3) instead of freezing.
    botlab_imu_health_t mon = healthy_monitor();
    for (int k = 0; k < 4; ++k) botlab_imu_health_step(&mon, true, 0.6f, kDt);
    botlab_imu_health_step(&mon, true, kNaN, kDt);
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.6f, kDt), BOTLAB_IMU_RECOVERING);
    EXPECT_EQ(mon.good_count, 1u);
    EXPECT_EQ(mon.identical_count, 1u);
}

TEST(ImuHealth, NonPositiveOrNonFiniteDtDoesNotAdvanceTime)
{
    for (const float dt : {0.0f, -0.02f, kNaN, kInf}) {
        botlab_imu_health_t mon = make_monitor();
        for (int k = 0; k < 100; ++k) botlab_imu_health_step(&mon, false, 0.0f, dt);
        EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_STARTING) << dt;
        EXPECT_EQ(mon.since_sample_s, 0.0f);
    }
}

TEST(ImuHealth, SampleWithBadDtIsStillJudged)
{
    botlab_imu_health_t mon = healthy_monitor();
    EXPECT_EQ(botlab_imu_health_step(&mon, true, live(20), kNaN), BOTLAB_IMU_OK);
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(botlab_imu_health_step(&mon, true, kNaN, 0.0f), BOTLAB_IMU_NONFINITE);
}

// ---------------------------------------------------------------- lifecycle

TEST(ImuHealth, ResetReturnsToStarting)
{
    botlab_imu_health_t mon = healthy_monitor();
    botlab_imu_health_step(&mon, true, kNaN, kDt);
    botlab_imu_health_reset(&mon);
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_STARTING);
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_EQ(mon.fault_count, 0u);
    EXPECT_FALSE(mon.started);
    // The previous sample is forgotten: the same value is not a repeat.
    EXPECT_EQ(botlab_imu_health_step(&mon, true, 0.05f, kDt), BOTLAB_IMU_RECOVERING);
    EXPECT_EQ(mon.good_count, 1u);
}

TEST(ImuHealth, DefaultConfigIsValidAndDocumented)
{
    const botlab_imu_health_config_t cfg = botlab_imu_health_default_config();
    EXPECT_EQ(refuse(cfg).status, BOTLAB_OK);
    EXPECT_EQ(refuse(cfg).path, "");
    EXPECT_FLOAT_EQ(cfg.startup_timeout_s, 1.0f);
    EXPECT_FLOAT_EQ(cfg.sample_timeout_s, 0.1f);
    EXPECT_EQ(cfg.frozen_count, 10u);
    EXPECT_NEAR(cfg.max_abs_rate_rad_s, 2000.0 * botlab_test::kPi / 180.0, 1e-5); // 2000 deg/s
    EXPECT_EQ(cfg.recover_count, 10u);
}

TEST(ImuHealth, NullPointers)
{
    const botlab_imu_health_config_t cfg = test_config();
    botlab_imu_health_t mon{};
    botlab_field_path_t where{};
    EXPECT_EQ(botlab_imu_health_validate(nullptr, &where), BOTLAB_ERR_NULL);
    EXPECT_STREQ(where.path, "cfg");
    EXPECT_EQ(botlab_imu_health_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_imu_health_init(&mon, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_imu_health_step(nullptr, true, 0.1f, kDt), BOTLAB_IMU_NOT_STARTED);
    EXPECT_EQ(botlab_imu_health_state(nullptr), BOTLAB_IMU_NOT_STARTED);
    EXPECT_FALSE(botlab_imu_health_trusted(nullptr));
    botlab_imu_health_reset(nullptr); // must not crash
}

TEST(ImuHealth, StateNamesAndFaults)
{
    EXPECT_STREQ(botlab_imu_state_name(BOTLAB_IMU_OK), "ok");
    EXPECT_STREQ(botlab_imu_state_name(BOTLAB_IMU_STARTING), "starting");
    EXPECT_STREQ(botlab_imu_state_name(BOTLAB_IMU_NOT_STARTED), "not_started");
    EXPECT_STREQ(botlab_imu_state_name(BOTLAB_IMU_STALE), "stale");
    EXPECT_STREQ(botlab_imu_state_name(BOTLAB_IMU_FROZEN), "frozen");
    EXPECT_STREQ(botlab_imu_state_name(BOTLAB_IMU_OUT_OF_RANGE), "out_of_range");
    EXPECT_STREQ(botlab_imu_state_name(BOTLAB_IMU_NONFINITE), "nonfinite");
    EXPECT_STREQ(botlab_imu_state_name(BOTLAB_IMU_RECOVERING), "recovering");
    EXPECT_STREQ(botlab_imu_state_name(BOTLAB_IMU_STATE_COUNT), "unknown");
    EXPECT_FALSE(botlab_imu_state_is_fault(BOTLAB_IMU_OK));
    EXPECT_FALSE(botlab_imu_state_is_fault(BOTLAB_IMU_STARTING));
    EXPECT_FALSE(botlab_imu_state_is_fault(BOTLAB_IMU_RECOVERING));
    EXPECT_TRUE(botlab_imu_state_is_fault(BOTLAB_IMU_NOT_STARTED));
    EXPECT_TRUE(botlab_imu_state_is_fault(BOTLAB_IMU_STALE));
    EXPECT_TRUE(botlab_imu_state_is_fault(BOTLAB_IMU_FROZEN));
    EXPECT_TRUE(botlab_imu_state_is_fault(BOTLAB_IMU_OUT_OF_RANGE));
    EXPECT_TRUE(botlab_imu_state_is_fault(BOTLAB_IMU_NONFINITE));
}

// ---------------------------------------------------------------- validation

TEST(ImuHealthConfig, ValidHasNoField)
{
    EXPECT_EQ(refuse(test_config()).status, BOTLAB_OK);
    EXPECT_EQ(refuse(test_config()).path, "");
}

TEST(ImuHealthConfig, StartupTimeout)
{
    botlab_imu_health_config_t cfg = test_config();
    cfg.startup_timeout_s = 0.0f;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(cfg).path, "startup_timeout_s");
    cfg.startup_timeout_s = -1.0f;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_RANGE);
    cfg.startup_timeout_s = kNaN;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(cfg).path, "startup_timeout_s");
}

TEST(ImuHealthConfig, SampleTimeout)
{
    botlab_imu_health_config_t cfg = test_config();
    cfg.sample_timeout_s = 0.0f;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(cfg).path, "sample_timeout_s");
    cfg.sample_timeout_s = kInf;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(cfg).path, "sample_timeout_s");
}

TEST(ImuHealthConfig, FrozenCount)
{
    botlab_imu_health_config_t cfg = test_config();
    for (const uint32_t n : {0u, 1u}) {
        cfg.frozen_count = n; // one sample is not a run
        EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_RANGE);
        EXPECT_EQ(refuse(cfg).path, "frozen_count");
    }
    cfg.frozen_count = 2u;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_OK);
}

TEST(ImuHealthConfig, MaxAbsRate)
{
    botlab_imu_health_config_t cfg = test_config();
    cfg.max_abs_rate_rad_s = 0.0f;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_LIMITS);
    EXPECT_EQ(refuse(cfg).path, "max_abs_rate_rad_s");
    cfg.max_abs_rate_rad_s = -3.0f;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_LIMITS);
    cfg.max_abs_rate_rad_s = kInf;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(refuse(cfg).path, "max_abs_rate_rad_s");
}

TEST(ImuHealthConfig, RecoverCount)
{
    botlab_imu_health_config_t cfg = test_config();
    cfg.recover_count = 0u;
    EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(refuse(cfg).path, "recover_count");
}

TEST(ImuHealthConfig, InitLeavesMonitorUntouchedOnError)
{
    botlab_imu_health_config_t cfg = test_config();
    cfg.recover_count = 0u;
    botlab_imu_health_t mon{};
    std::memset(&mon, 0xA5, sizeof mon);
    botlab_imu_health_t before;
    std::memcpy(&before, &mon, sizeof mon);
    EXPECT_EQ(botlab_imu_health_init(&mon, &cfg), BOTLAB_ERR_RANGE);
    EXPECT_EQ(std::memcmp(&before, &mon, sizeof mon), 0);
}

// Provisional: a repeat (before frozen_count) or a missing sample (before the
// stale timeout) while OK; never in a fault, never for a fresh good sample.
TEST(ImuHealthProvisional, RepeatsAndGapsWhileOk)
{
    botlab_imu_health_t mon;
    botlab_imu_health_config_t cfg = botlab_imu_health_default_config();
    cfg.recover_count = 1u;
    ASSERT_EQ(botlab_imu_health_init(&mon, &cfg), BOTLAB_OK);
    (void)botlab_imu_health_step(&mon, true, 0.5f, 0.02f);
    ASSERT_TRUE(botlab_imu_health_trusted(&mon));
    EXPECT_FALSE(botlab_imu_health_provisional(&mon));
    (void)botlab_imu_health_step(&mon, true, 0.5f, 0.02f);  // a repeat
    EXPECT_FALSE(botlab_imu_health_trusted(&mon));
    EXPECT_TRUE(botlab_imu_health_provisional(&mon));
    (void)botlab_imu_health_step(&mon, false, 0.0f, 0.02f);  // no sample, 0.02 s < 0.1 s
    EXPECT_TRUE(botlab_imu_health_provisional(&mon));
    (void)botlab_imu_health_step(&mon, true, 0.51f, 0.02f);  // alive again
    EXPECT_TRUE(botlab_imu_health_trusted(&mon));
    EXPECT_FALSE(botlab_imu_health_provisional(&mon));
    // frozen_count (10) identical samples: the 10th is FROZEN, no longer provisional
    for (uint32_t k = 1; k < cfg.frozen_count; ++k) {
        (void)botlab_imu_health_step(&mon, true, 0.51f, 0.02f);
        EXPECT_EQ(botlab_imu_health_provisional(&mon), k + 1 < cfg.frozen_count) << k;
    }
    EXPECT_EQ(botlab_imu_health_state(&mon), BOTLAB_IMU_FROZEN);
}
