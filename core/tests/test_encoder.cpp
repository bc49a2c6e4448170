// Tests of botlab/encoder.h: counts -> angle (eq. 9), arc (eq. 10), speed over
// the measured dt, 32-bit wrap, polarity, degenerate periods and configs.
// Geometry is the MBot's: 20 counts per motor revolution, gear ratio 78,
// wheel radius 0.042 m.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "botlab/encoder.h"
#include "botlab_test.hpp"

namespace {

using botlab_test::kInf;
using botlab_test::kPi;
const float kNan = botlab_test::kNaN;
constexpr double kCountsPerRev = 20.0 * 78.0;  // 1560
constexpr double kRadius = 0.042;

botlab_encoder_config_t mbot_cfg(int8_t polarity = 1)
{
    botlab_encoder_config_t cfg{};
    cfg.encoder_resolution = 20;
    cfg.gear_ratio = 78.0f;
    cfg.wheel_radius_m = 0.042f;
    cfg.polarity = polarity;
    return cfg;
}

botlab_encoder_t make(const botlab_encoder_config_t &cfg)
{
    botlab_encoder_t enc{};
    EXPECT_EQ(botlab_encoder_init(&enc, &cfg), BOTLAB_OK);
    return enc;
}

// Arc of n counts: r * 2 pi n / 1560 (eq. 9-10), in double.
double arc_of(double counts) { return kRadius * 2.0 * kPi * counts / kCountsPerRev; }

void expect_invalid(const botlab_encoder_config_t &cfg, botlab_status_t status, const char *name)
{
    const botlab_test::Refusal r = botlab_test::refusal(botlab_encoder_validate, cfg);
    EXPECT_EQ(r.status, status);
    EXPECT_EQ(r.path, name);
    botlab_encoder_t enc{};
    EXPECT_EQ(botlab_encoder_init(&enc, &cfg), status);
}

}  // namespace

TEST(Encoder, CountsPerRevolution)
{
    const botlab_encoder_t enc = make(mbot_cfg());
    // 20 counts per motor revolution * 78 motor revolutions per wheel revolution
    EXPECT_EQ(botlab_encoder_counts_per_rev(&enc), 1560.0f);
    // rad_per_count = 2 pi / 1560 = 0.00402768...
    EXPECT_NEAR(enc.rad_per_count, 2.0 * kPi / 1560.0, 1e-9);
}

TEST(Encoder, FirstStepLatches)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    s.delta_counts = 99;
    s.arc_m = 99.0f;
    // The first raw value is wherever the counter happens to be: no motion.
    EXPECT_EQ(botlab_encoder_step(&enc, 123456u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 0);
    EXPECT_EQ(s.delta_angle_rad, 0.0f);
    EXPECT_EQ(s.arc_m, 0.0f);
    EXPECT_EQ(s.speed_m_s, 0.0f);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 0);
    EXPECT_EQ(botlab_encoder_angle_rad(&enc), 0.0f);
    // Next step counts from the latched value: 123456 + 78 -> 78 counts.
    EXPECT_EQ(botlab_encoder_step(&enc, 123456u + 78u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 78);
}

TEST(Encoder, FirstStepIgnoresItsDt)
{
    // No previous sample, so no period to check: dt 0 on the first tick is fine.
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    EXPECT_EQ(botlab_encoder_step(&enc, 5u, 0.0f, &s), BOTLAB_OK);
    EXPECT_EQ(s.speed_m_s, 0.0f);
}

TEST(Encoder, OneWheelRevolution)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 1000u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 1000u + 1560u, 0.5f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 1560);
    // 1560 counts = one wheel revolution = 2 pi rad (eq. 9)
    EXPECT_NEAR(s.delta_angle_rad, 2.0 * kPi, 2e-6);
    // arc = r * 2 pi = 0.042 * 6.283185 = 0.263894 m (eq. 10)
    EXPECT_NEAR(s.arc_m, 2.0 * kPi * kRadius, 1e-7);
    // speed = 0.263894 m / 0.5 s = 0.527788 m/s
    EXPECT_NEAR(s.speed_m_s, 2.0 * kPi * kRadius / 0.5, 2e-7);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 1560);
    EXPECT_NEAR(botlab_encoder_angle_rad(&enc), 2.0 * kPi, 2e-6);
}

TEST(Encoder, NegativePolarityFlipsSign)
{
    botlab_encoder_t enc = make(mbot_cfg(-1));
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 1000u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 1000u + 1560u, 0.5f, &s), BOTLAB_OK);
    // The same raw motion as OneWheelRevolution, read through polarity -1.
    EXPECT_EQ(s.delta_counts, -1560);
    EXPECT_NEAR(s.delta_angle_rad, -2.0 * kPi, 2e-6);
    EXPECT_NEAR(s.arc_m, -2.0 * kPi * kRadius, 1e-7);
    EXPECT_NEAR(s.speed_m_s, -2.0 * kPi * kRadius / 0.5, 2e-7);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), -1560);
    EXPECT_NEAR(botlab_encoder_angle_rad(&enc), -2.0 * kPi, 2e-6);
}

TEST(Encoder, BackwardMotion)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 500u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 500u - 39u, 0.02f, &s), BOTLAB_OK);
    // -39 counts = -39/1560 rev = -1/40 rev: arc = -2 pi 0.042 / 40 = -0.00659734 m
    EXPECT_EQ(s.delta_counts, -39);
    EXPECT_NEAR(s.arc_m, arc_of(-39.0), 1e-8);
    EXPECT_NEAR(s.speed_m_s, arc_of(-39.0) / 0.02, 1e-6);
}

TEST(Encoder, CounterWrapForward)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0xFFFFFFF0u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 0x00000010u, 0.02f, &s), BOTLAB_OK);
    // 0x10 - 0xFFFFFFF0 = 0x10 + 0x10 = 32 (mod 2^32)
    EXPECT_EQ(s.delta_counts, 32);
    EXPECT_NEAR(s.arc_m, arc_of(32.0), 1e-8);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 32);
}

TEST(Encoder, CounterWrapBackward)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0x00000010u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 0xFFFFFFF0u, 0.02f, &s), BOTLAB_OK);
    // 0xFFFFFFF0 - 0x10 = -32 (mod 2^32, read as signed)
    EXPECT_EQ(s.delta_counts, -32);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), -32);
}

TEST(Encoder, WrappedSequenceMatchesUnwrapped)
{
    // The same motion, once across the 2^32 wrap and once far from it, must
    // give bit-identical samples.
    const uint32_t deltas[] = {16u, 16u, 7u, 100u, 3u, 60u};
    botlab_encoder_t wrapped = make(mbot_cfg());
    botlab_encoder_t plain = make(mbot_cfg());
    uint32_t raw_w = 0xFFFFFFE0u;  // crosses 0 after two steps
    uint32_t raw_p = 1000u;
    botlab_encoder_sample_t sw{}, sp{};
    ASSERT_EQ(botlab_encoder_step(&wrapped, raw_w, 0.02f, &sw), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&plain, raw_p, 0.02f, &sp), BOTLAB_OK);
    for (uint32_t d : deltas) {
        raw_w += d;
        raw_p += d;
        ASSERT_EQ(botlab_encoder_step(&wrapped, raw_w, 0.02f, &sw), BOTLAB_OK);
        ASSERT_EQ(botlab_encoder_step(&plain, raw_p, 0.02f, &sp), BOTLAB_OK);
        EXPECT_EQ(sw.delta_counts, static_cast<int32_t>(d));
        EXPECT_EQ(sw.delta_counts, sp.delta_counts);
        EXPECT_EQ(sw.delta_angle_rad, sp.delta_angle_rad);
        EXPECT_EQ(sw.arc_m, sp.arc_m);
        EXPECT_EQ(sw.speed_m_s, sp.speed_m_s);
    }
    EXPECT_LT(raw_w, 0xFFFFFFE0u);  // the wrapped counter did wrap
    // 16 + 16 + 7 + 100 + 3 + 60 = 202
    EXPECT_EQ(botlab_encoder_total_counts(&wrapped), 202);
    EXPECT_EQ(botlab_encoder_angle_rad(&wrapped), botlab_encoder_angle_rad(&plain));
}

TEST(Encoder, TotalCountsExceedThirtyTwoBits)
{
    // Eight steps of 2^30 counts: the raw counter wraps twice, the int64
    // total does not: 8 * 2^30 = 2^33.
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    uint32_t raw = 0u;
    ASSERT_EQ(botlab_encoder_step(&enc, raw, 0.02f, &s), BOTLAB_OK);
    for (int i = 0; i < 8; ++i) {
        raw += 1u << 30;
        ASSERT_EQ(botlab_encoder_step(&enc, raw, 0.02f, &s), BOTLAB_OK);
        EXPECT_EQ(s.delta_counts, 1 << 30);
    }
    EXPECT_EQ(botlab_encoder_total_counts(&enc), INT64_C(1) << 33);
}

TEST(Encoder, HalfTurnWithNegativePolarity)
{
    // A raw difference of exactly 2^31 reads as -2^31; polarity -1 makes it
    // +2^31, which the int64 total keeps exactly (the int32 sample saturates).
    botlab_encoder_t enc = make(mbot_cfg(-1));
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 0x80000000u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), INT64_C(1) << 31);
    EXPECT_EQ(s.delta_counts, INT32_MAX);
    EXPECT_GT(s.arc_m, 0.0f);
}

TEST(Encoder, SpeedUsesMeasuredDt)
{
    // The same 10 counts over a short (18 ms) and a long (22 ms) loop:
    // speed = arc / dt, so the ratio is 22 / 18, not 1.
    botlab_encoder_t fast = make(mbot_cfg());
    botlab_encoder_t slow = make(mbot_cfg());
    botlab_encoder_sample_t sf{}, ss{};
    ASSERT_EQ(botlab_encoder_step(&fast, 0u, 0.02f, &sf), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&slow, 0u, 0.02f, &ss), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&fast, 10u, 0.018f, &sf), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&slow, 10u, 0.022f, &ss), BOTLAB_OK);
    EXPECT_EQ(sf.arc_m, ss.arc_m);
    // arc = 0.042 * 2 pi * 10 / 1560 = 0.00169163 m
    EXPECT_NEAR(sf.speed_m_s, arc_of(10.0) / 0.018, 1e-6);  // 0.0939796 m/s
    EXPECT_NEAR(ss.speed_m_s, arc_of(10.0) / 0.022, 1e-6);  // 0.0768924 m/s
    EXPECT_NEAR(sf.speed_m_s / ss.speed_m_s, 22.0 / 18.0, 1e-5);
}

TEST(Encoder, ZeroDtHoldsSpeedAndCountsArc)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 20u, 0.02f, &s), BOTLAB_OK);
    const float held = s.speed_m_s;  // arc_of(20) / 0.02
    EXPECT_NEAR(held, arc_of(20.0) / 0.02, 1e-6);
    // +5 counts with dt = 0: arc counted, speed held, status PERIOD.
    EXPECT_EQ(botlab_encoder_step(&enc, 25u, 0.0f, &s), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(s.delta_counts, 5);
    EXPECT_NEAR(s.arc_m, arc_of(5.0), 1e-8);
    EXPECT_EQ(s.speed_m_s, held);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 25);
}

TEST(Encoder, NegativeDtHoldsSpeedAndCountsArc)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 20u, 0.02f, &s), BOTLAB_OK);
    const float held = s.speed_m_s;
    EXPECT_EQ(botlab_encoder_step(&enc, 23u, -0.02f, &s), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(s.delta_counts, 3);
    EXPECT_NEAR(s.arc_m, arc_of(3.0), 1e-8);
    EXPECT_EQ(s.speed_m_s, held);
}

TEST(Encoder, NanDtHoldsSpeedAndCountsArc)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 20u, 0.02f, &s), BOTLAB_OK);
    const float held = s.speed_m_s;
    EXPECT_EQ(botlab_encoder_step(&enc, 27u, kNan, &s), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(s.delta_counts, 7);
    EXPECT_NEAR(s.arc_m, arc_of(7.0), 1e-8);
    EXPECT_EQ(s.speed_m_s, held);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 27);
}

TEST(Encoder, InfiniteDtHoldsSpeed)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 20u, 0.02f, &s), BOTLAB_OK);
    const float held = s.speed_m_s;
    EXPECT_EQ(botlab_encoder_step(&enc, 21u, kInf, &s), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(s.speed_m_s, held);
    EXPECT_EQ(s.delta_counts, 1);
}

TEST(Encoder, DenormalDtThatOverflowsSpeedHoldsSpeed)
{
    // 1560 counts over 1e-40 s: 0.26 m / 1e-40 s = 2.6e39 > FLT_MAX.
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(botlab_encoder_step(&enc, 1560u, 1e-40f, &s), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(s.speed_m_s, 0.0f);
    EXPECT_EQ(s.delta_counts, 1560);
}

TEST(Encoder, SpeedRecoversAfterBadDt)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 10u, 0.0f, &s), BOTLAB_ERR_PERIOD);
    // Next good step: speed from this step's counts (4) over this step's dt.
    ASSERT_EQ(botlab_encoder_step(&enc, 14u, 0.02f, &s), BOTLAB_OK);
    EXPECT_NEAR(s.speed_m_s, arc_of(4.0) / 0.02, 1e-6);
}

TEST(Encoder, NullSampleIsAllowed)
{
    botlab_encoder_t enc = make(mbot_cfg());
    EXPECT_EQ(botlab_encoder_step(&enc, 0u, 0.02f, nullptr), BOTLAB_OK);
    EXPECT_EQ(botlab_encoder_step(&enc, 156u, 0.02f, nullptr), BOTLAB_OK);
    // 156 counts = 1/10 rev: 2 pi / 10 = 0.6283185 rad
    EXPECT_NEAR(botlab_encoder_angle_rad(&enc), 2.0 * kPi / 10.0, 1e-6);
    EXPECT_NEAR(enc.speed_m_s, arc_of(156.0) / 0.02, 1e-6);
}

TEST(Encoder, AngleFromIntegerTotalDoesNotDrift)
{
    // 2000 steps of 7 counts = 14000 counts = 14000 / 1560 rev:
    // angle = 2 pi 14000 / 1560 = 56.38883 rad.  Summing 2000 float increments
    // would accumulate up to ~2000 half-ulps of 56 (~4e-3 rad); from the int64
    // total the angle is within a couple of float roundings (~1e-5 rad).
    botlab_encoder_t enc = make(mbot_cfg());
    uint32_t raw = 0u;
    ASSERT_EQ(botlab_encoder_step(&enc, raw, 0.02f, nullptr), BOTLAB_OK);
    for (int i = 0; i < 2000; ++i) {
        raw += 7u;
        ASSERT_EQ(botlab_encoder_step(&enc, raw, 0.02f, nullptr), BOTLAB_OK);
    }
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 14000);
    EXPECT_NEAR(botlab_encoder_angle_rad(&enc), 2.0 * kPi * 14000.0 / 1560.0, 1.5e-5);
}

TEST(Encoder, ResetClearsStateAndRelatches)
{
    botlab_encoder_t enc = make(mbot_cfg());
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 0u, 0.02f, &s), BOTLAB_OK);
    ASSERT_EQ(botlab_encoder_step(&enc, 300u, 0.02f, &s), BOTLAB_OK);
    botlab_encoder_reset(&enc);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 0);
    EXPECT_EQ(botlab_encoder_angle_rad(&enc), 0.0f);
    EXPECT_EQ(enc.speed_m_s, 0.0f);
    // Config kept: still 1560 counts per revolution.
    EXPECT_EQ(botlab_encoder_counts_per_rev(&enc), 1560.0f);
    // After reset the next sample latches again, even far from the old raw.
    EXPECT_EQ(botlab_encoder_step(&enc, 90000u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 0);
    EXPECT_EQ(botlab_encoder_step(&enc, 90010u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 10);
}

TEST(Encoder, NullPointers)
{
    const botlab_encoder_config_t cfg = mbot_cfg();
    botlab_encoder_t enc{};
    EXPECT_EQ(botlab_encoder_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_encoder_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_encoder_init(&enc, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_encoder_step(nullptr, 0u, 0.02f, nullptr), BOTLAB_ERR_NULL);
}

TEST(Encoder, ValidConfigHasNoField)
{
    const botlab_encoder_config_t cfg = mbot_cfg(-1);
    const botlab_test::Refusal r = botlab_test::refusal(botlab_encoder_validate, cfg);
    EXPECT_EQ(r.status, BOTLAB_OK);
    EXPECT_EQ(r.path, "");
}

TEST(Encoder, DefaultIsTheMbotAndValid)
{
    const botlab_encoder_config_t d = botlab_encoder_default_config();
    const botlab_encoder_config_t mbot = mbot_cfg();
    EXPECT_EQ(d.encoder_resolution, mbot.encoder_resolution);
    EXPECT_EQ(d.gear_ratio, mbot.gear_ratio);
    EXPECT_EQ(d.wheel_radius_m, mbot.wheel_radius_m);
    EXPECT_EQ(d.polarity, 1);
    EXPECT_EQ(d.max_speed_m_s, 0.0f);  // no guard
    EXPECT_EQ(botlab_encoder_validate(&d, nullptr), BOTLAB_OK);
}

TEST(Encoder, InvalidResolution)
{
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.encoder_resolution = 0;
    expect_invalid(cfg, BOTLAB_ERR_RESOLUTION, "encoder_resolution");
    cfg.encoder_resolution = -20;
    expect_invalid(cfg, BOTLAB_ERR_RESOLUTION, "encoder_resolution");
}

TEST(Encoder, InvalidGearRatio)
{
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.gear_ratio = 0.0f;
    expect_invalid(cfg, BOTLAB_ERR_RESOLUTION, "gear_ratio");
    cfg.gear_ratio = -78.0f;
    expect_invalid(cfg, BOTLAB_ERR_RESOLUTION, "gear_ratio");
}

TEST(Encoder, NonFiniteGearRatio)
{
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.gear_ratio = kNan;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "gear_ratio");
    cfg.gear_ratio = kInf;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "gear_ratio");
}

TEST(Encoder, CountsPerRevolutionOverflow)
{
    // 20 * 3e38 overflows float: counts_per_rev would be inf, 2 pi / it 0.
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.gear_ratio = 3e38f;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "gear_ratio");
}

TEST(Encoder, InvalidRadius)
{
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.wheel_radius_m = 0.0f;
    expect_invalid(cfg, BOTLAB_ERR_RADIUS, "wheel_radius_m");
    cfg.wheel_radius_m = -0.042f;
    expect_invalid(cfg, BOTLAB_ERR_RADIUS, "wheel_radius_m");
}

TEST(Encoder, NonFiniteRadius)
{
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.wheel_radius_m = kNan;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "wheel_radius_m");
    cfg.wheel_radius_m = -kInf;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "wheel_radius_m");
}

TEST(Encoder, LargestStepAngleAndArcMustBeFinite)
{
    // The largest step the counter can show is 2^31 counts; its angle
    // 2 pi 2^31 / (20 g) = 6.7465e8 / g rad and its arc r times that must be
    // finite floats (FLT_MAX = 3.4028e38).
    constexpr double kFltMax = std::numeric_limits<float>::max();
    constexpr double kTwoPow31 = 2147483648.0;
    // MBot: 2^31 * 2 pi / 1560 = 8.6495e6 rad, 0.042 * that = 3.6328e5 m.
    botlab_encoder_config_t cfg = mbot_cfg();
    EXPECT_EQ(botlab_test::refusal(botlab_encoder_validate, cfg).path, "");
    EXPECT_EQ(botlab_encoder_validate(&cfg, nullptr), BOTLAB_OK);
    // Gear ratio: the angle overflows below 6.7465e8 / FLT_MAX = 1.98e-30.
    // 1e-30 gives 6.7e38 rad, a denormal 1e-39 6.7e47: NONFINITE; 1e-29
    // gives 6.7e37 rad (arc 2.8e36 m) and passes.
    ASSERT_GT(2.0 * kPi * kTwoPow31 / (20.0 * 1e-30), kFltMax);
    ASSERT_LT(2.0 * kPi * kTwoPow31 / (20.0 * 1e-29), kFltMax);
    for (float g : {1e-30f, 1e-39f}) {
        cfg.gear_ratio = g;
        expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "gear_ratio");
    }
    cfg.gear_ratio = 1e-29f;
    EXPECT_EQ(botlab_encoder_validate(&cfg, nullptr), BOTLAB_OK);
    // Wheel radius at gear 78: the arc overflows above FLT_MAX / 8.6495e6 =
    // 3.93e31 m. 1e32 gives 8.6e38 m: RANGE; 1e31 gives 8.6e37 m and passes.
    cfg = mbot_cfg();
    ASSERT_GT(1e32 * 2.0 * kPi * kTwoPow31 / kCountsPerRev, kFltMax);
    ASSERT_LT(1e31 * 2.0 * kPi * kTwoPow31 / kCountsPerRev, kFltMax);
    cfg.wheel_radius_m = 1e32f;
    expect_invalid(cfg, BOTLAB_ERR_RANGE, "wheel_radius_m");
    cfg.wheel_radius_m = 1e31f;
    EXPECT_EQ(botlab_encoder_validate(&cfg, nullptr), BOTLAB_OK);
}

TEST(Encoder, InvalidPolarity)
{
    for (int p : {0, 2, -2, 127, -128}) {
        botlab_encoder_config_t cfg = mbot_cfg();
        cfg.polarity = static_cast<int8_t>(p);
        expect_invalid(cfg, BOTLAB_ERR_POLARITY, "polarity");
    }
}

// ------------------------------------------------ plausibility guard
// max_speed_m_s = 1 m/s at dt = 0.02: 0.02 m of rim per tick, 0.02 / a
// counts (a = 2 pi 0.042 / 1560 = 1.6916e-4 m): 118.23 + 1 = 119.23 counts
// are plausible, 120 are not.

namespace {

botlab_encoder_t guarded(float max_speed_m_s = 1.0f)
{
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.max_speed_m_s = max_speed_m_s;
    botlab_encoder_t enc = make(cfg);
    botlab_encoder_step(&enc, 1000u, 0.02f, nullptr);  // latch
    return enc;
}

}  // namespace

TEST(EncoderGuard, TheBoundIsTheMaxSpeedOverTheSpanPlusOneCount)
{
    const double limit = 1.0 * 0.02 / arc_of(1.0) + 1.0;
    ASSERT_GT(limit, 119.0);
    ASSERT_LT(limit, 120.0);
    botlab_encoder_t enc = guarded();
    botlab_encoder_sample_t s{};
    EXPECT_EQ(botlab_encoder_step(&enc, 1000u + 119u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 119);
    EXPECT_EQ(botlab_encoder_step(&enc, 1119u + 120u, 0.02f, &s), BOTLAB_ERR_RANGE);
    EXPECT_EQ(s.delta_counts, 0);
    EXPECT_EQ(enc.implausible_samples, 1u);
    // Backwards alike.
    botlab_encoder_t back = guarded();
    EXPECT_EQ(botlab_encoder_step(&back, 1000u - 119u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(botlab_encoder_step(&back, 881u - 120u, 0.02f, &s), BOTLAB_ERR_RANGE);
}

TEST(EncoderGuard, TheBoundScalesWithTheMeasuredDt)
{
    // Three periods late (a loop overrun): three times the travel is plausible.
    botlab_encoder_t enc = guarded();
    botlab_encoder_sample_t s{};
    EXPECT_EQ(botlab_encoder_step(&enc, 1000u + 300u, 0.06f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 300);
    EXPECT_NEAR(s.speed_m_s, arc_of(300) / 0.06, 1e-6);
}

// One corrupted read: dropped, the speed held, and the next read, counted
// against the last good one, brings the dropped tick's motion with it: the
// total is exact and the speed is the arc over both periods.
TEST(EncoderGuard, ASpikeIsDroppedAndItsTickIsRecoveredByTheNextSample)
{
    botlab_encoder_t enc = guarded();
    botlab_encoder_sample_t s{};
    ASSERT_EQ(botlab_encoder_step(&enc, 1050u, 0.02f, &s), BOTLAB_OK);  // 50 counts, 0.42 m/s
    const float speed = s.speed_m_s;
    EXPECT_EQ(botlab_encoder_step(&enc, 1100u + 1000000u, 0.02f, &s), BOTLAB_ERR_RANGE);
    EXPECT_EQ(s.delta_counts, 0);
    EXPECT_EQ(s.arc_m, 0.0f);
    EXPECT_EQ(s.speed_m_s, speed);  // held
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 50);
    EXPECT_EQ(botlab_encoder_step(&enc, 1150u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 100);  // both ticks
    EXPECT_NEAR(s.speed_m_s, arc_of(100) / 0.04, 1e-6);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 150);  // nothing lost
    EXPECT_EQ(enc.implausible_samples, 1u);
    EXPECT_EQ(botlab_encoder_step(&enc, 1200u, 0.02f, &s), BOTLAB_OK);
    EXPECT_NEAR(s.speed_m_s, arc_of(50) / 0.02, 1e-6);  // back to one period
}

// The counter itself jumped (a reset, a swapped wire): the second
// implausible sample in a row becomes the new reference; the two ticks'
// motion is lost and counting goes on from there.
TEST(EncoderGuard, APersistentJumpIsRelatchedOnTheSecondSample)
{
    botlab_encoder_t enc = guarded();
    botlab_encoder_sample_t s{};
    EXPECT_EQ(botlab_encoder_step(&enc, 1000u + 1000000u, 0.02f, &s), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_encoder_step(&enc, 1050u + 1000000u, 0.02f, &s), BOTLAB_ERR_RANGE);
    EXPECT_EQ(s.delta_counts, 0);
    EXPECT_EQ(botlab_encoder_total_counts(&enc), 0);
    EXPECT_EQ(botlab_encoder_step(&enc, 1100u + 1000000u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 50);
    EXPECT_NEAR(s.speed_m_s, arc_of(50) / 0.02, 1e-6);  // one period: the span restarted
    EXPECT_EQ(enc.implausible_samples, 2u);
}

TEST(EncoderGuard, AJumpAcrossTheWrapIsStillAJump)
{
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.max_speed_m_s = 1.0f;
    botlab_encoder_t enc = make(cfg);
    botlab_encoder_sample_t s{};
    botlab_encoder_step(&enc, 0xFFFFFFF0u, 0.02f, nullptr);
    EXPECT_EQ(botlab_encoder_step(&enc, 0x00000010u, 0.02f, &s), BOTLAB_OK);  // +32 across the wrap
    EXPECT_EQ(s.delta_counts, 32);
    EXPECT_EQ(botlab_encoder_step(&enc, 0x80000010u, 0.02f, &s), BOTLAB_ERR_RANGE);  // half a turn of 2^32
}

TEST(EncoderGuard, ZeroMeansNoGuard)
{
    botlab_encoder_t enc = guarded(0.0f);
    botlab_encoder_sample_t s{};
    EXPECT_EQ(botlab_encoder_step(&enc, 1000u + 1000000u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 1000000);
    EXPECT_EQ(enc.implausible_samples, 0u);
}

// Without a valid period there is no span to judge by: counted as without
// the guard (and the speed held, as always with a bad dt).
TEST(EncoderGuard, ABadDtCannotBeJudgedAndIsCounted)
{
    botlab_encoder_t enc = guarded();
    botlab_encoder_sample_t s{};
    EXPECT_EQ(botlab_encoder_step(&enc, 1000u + 5000u, 0.0f, &s), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(s.delta_counts, 5000);
    EXPECT_EQ(botlab_encoder_step(&enc, 6000u + 5000u, kNan, &s), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(s.delta_counts, 5000);
    EXPECT_EQ(enc.implausible_samples, 0u);
}

TEST(EncoderGuard, TheFirstSampleOnlyLatches)
{
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.max_speed_m_s = 1.0f;
    botlab_encoder_t enc = make(cfg);
    botlab_encoder_sample_t s{};
    EXPECT_EQ(botlab_encoder_step(&enc, 123456789u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 0);
}

TEST(EncoderGuard, ResetClearsARejection)
{
    botlab_encoder_t enc = guarded();
    EXPECT_EQ(botlab_encoder_step(&enc, 1000u + 1000000u, 0.02f, nullptr), BOTLAB_ERR_RANGE);
    botlab_encoder_reset(&enc);
    EXPECT_EQ(enc.implausible_samples, 0u);
    botlab_encoder_step(&enc, 5000u, 0.02f, nullptr);  // latch again
    botlab_encoder_sample_t s{};
    // A second jump after the reset is a first rejection (not a re-latch).
    EXPECT_EQ(botlab_encoder_step(&enc, 5000u + 1000000u, 0.02f, &s), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_encoder_step(&enc, 5050u, 0.02f, &s), BOTLAB_OK);
    EXPECT_EQ(s.delta_counts, 50);
}

TEST(EncoderGuard, InvalidMaxSpeed)
{
    botlab_encoder_config_t cfg = mbot_cfg();
    cfg.max_speed_m_s = -1.0f;
    expect_invalid(cfg, BOTLAB_ERR_RANGE, "max_speed_m_s");
    cfg.max_speed_m_s = kNan;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "max_speed_m_s");
    cfg.max_speed_m_s = kInf;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "max_speed_m_s");
}
