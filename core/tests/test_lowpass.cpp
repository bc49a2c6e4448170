// Tests of the first-order low-pass (core/include/botlab/lowpass.h).
// Expected values come from the closed form of the filter, computed here in
// double precision, never from the implementation.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <limits>

#include "botlab/lowpass.h"
#include "botlab_test.hpp"

namespace {

using botlab_test::kInf;
using botlab_test::kNaN;
using botlab_test::kPi;

// alpha = 1 - exp(-2 pi fc dt): exact ZOH discretisation of tau dy/dt = x - y.
double exact_alpha(double cutoff_hz, double dt_s)
{
    return 1.0 - std::exp(-2.0 * kPi * cutoff_hz * dt_s);
}

botlab_lowpass_t make_filter(float cutoff_hz, float dt_s)
{
    const botlab_lowpass_config_t cfg{cutoff_hz, dt_s};
    botlab_lowpass_t lp{};
    EXPECT_EQ(botlab_lowpass_init(&lp, &cfg), BOTLAB_OK);
    return lp;
}

// The status and path of validating (cutoff_hz, dt_s).
botlab_test::Refusal validate(float cutoff_hz, float dt_s)
{
    const botlab_lowpass_config_t cfg{cutoff_hz, dt_s};
    return botlab_test::refusal(botlab_lowpass_validate, cfg);
}

} // namespace

TEST(Lowpass, AlphaMatchesExactDiscretisation)
{
    // fc = 5 Hz, dt = 10 ms: alpha = 1 - exp(-0.1 pi) = 0.26960...
    const botlab_lowpass_t lp = make_filter(5.0f, 0.01f);
    EXPECT_NEAR(lp.alpha, exact_alpha(5.0, 0.01f), 1e-6);
    EXPECT_NEAR(lp.alpha, 0.2695973, 1e-6);
}

TEST(Lowpass, AlphaAccurateForCutoffFarBelowLoopRate)
{
    // fc = 0.1 Hz at 1 kHz: x = 2 pi 1e-4 = 6.283e-4, alpha = 1 - exp(-x)
    // ~ x - x^2/2 = 6.2812e-4.  Relative 1e-5 is tighter than the error of a
    // float 1 - expf(-x), up to half an ulp of 1 over x = 3e-8 / 6.3e-4 = 5e-5.
    const botlab_lowpass_t lp = make_filter(0.1f, 0.001f);
    const double expected = exact_alpha(0.1f, 0.001f);
    EXPECT_NEAR(lp.alpha, expected, 1e-5 * expected);
}

TEST(Lowpass, UnitStepResponseIsOneMinusPowerOfPole)
{
    // From y[0] = 0 with x = 1: 1 - y[k] = (1 - alpha)(1 - y[k-1]),
    // so y[k] = 1 - (1 - alpha)^k.
    botlab_lowpass_t lp = make_filter(5.0f, 0.01f);
    const double alpha = exact_alpha(5.0, 0.01f);
    for (int k = 1; k <= 60; ++k) {
        const float y = botlab_lowpass_step(&lp, 1.0f);
        EXPECT_NEAR(y, 1.0 - std::pow(1.0 - alpha, k), 2e-6) << "k = " << k;
        EXPECT_EQ(botlab_lowpass_output(&lp), y);
    }
}

TEST(Lowpass, DcGainIsOne)
{
    // Constant x = 2.5: the error decays as (1 - alpha)^k = 0.7304^200 ~ 5e-28,
    // so y = 2.5 up to float rounding.
    botlab_lowpass_t lp = make_filter(5.0f, 0.01f);
    float y = 0.0f;
    for (int k = 0; k < 200; ++k) {
        y = botlab_lowpass_step(&lp, 2.5f);
    }
    EXPECT_NEAR(y, 2.5f, 2.5e-6);
}

TEST(Lowpass, CutoffZeroIsPassThrough)
{
    // cutoff 0 is documented as "no filtering": alpha = 1, y[k] = x[k] exactly
    // (the formula itself would give alpha = 0, a frozen output).
    botlab_lowpass_t lp = make_filter(0.0f, 0.01f);
    EXPECT_EQ(lp.alpha, 1.0f);
    for (float x : {0.3f, -7.25f, 1.0e6f, 1.0e-30f, 0.1f}) {
        EXPECT_EQ(botlab_lowpass_step(&lp, x), x);
    }
}

TEST(Lowpass, CutoffAtNyquistRefused)
{
    // dt = 10 ms: Nyquist = 1 / (2 dt) = 50 Hz, refused exactly at 50 Hz.
    const float dt = 0.01f;
    const float nyquist = 1.0f / (2.0f * dt);
    EXPECT_EQ(validate(nyquist, dt).status, BOTLAB_ERR_NYQUIST);
    EXPECT_EQ(validate(nyquist, dt).path, "cutoff_hz");

    const botlab_lowpass_config_t cfg{nyquist, dt};
    botlab_lowpass_t lp{};
    EXPECT_EQ(botlab_lowpass_init(&lp, &cfg), BOTLAB_ERR_NYQUIST);
}

TEST(Lowpass, CutoffJustBelowNyquistAccepted)
{
    // One float step below 50 Hz is a legal cutoff; alpha = 1 - exp(-pi) there.
    const float dt = 0.01f;
    const float below = std::nextafter(1.0f / (2.0f * dt), 0.0f);
    EXPECT_EQ(validate(below, dt).status, BOTLAB_OK);
    EXPECT_EQ(validate(below, dt).path, "");  // no refused field
    const botlab_lowpass_t lp = make_filter(below, dt);
    EXPECT_NEAR(lp.alpha, 1.0 - std::exp(-kPi), 1e-6);
}

TEST(Lowpass, CutoffAboveNyquistOrNegativeRefused)
{
    EXPECT_EQ(validate(80.0f, 0.01f).status, BOTLAB_ERR_NYQUIST);
    EXPECT_EQ(validate(80.0f, 0.01f).path, "cutoff_hz");
    EXPECT_EQ(validate(-1.0f, 0.01f).status, BOTLAB_ERR_NYQUIST);
    EXPECT_EQ(validate(-1.0f, 0.01f).path, "cutoff_hz");
}

TEST(Lowpass, NonPositivePeriodRefused)
{
    for (float dt : {0.0f, -0.0f, -0.01f}) {
        EXPECT_EQ(validate(5.0f, dt).status, BOTLAB_ERR_PERIOD) << "dt = " << dt;
        EXPECT_EQ(validate(5.0f, dt).path, "dt_s");
        const botlab_lowpass_config_t cfg{5.0f, dt};
        botlab_lowpass_t lp{};
        EXPECT_EQ(botlab_lowpass_init(&lp, &cfg), BOTLAB_ERR_PERIOD);
    }
}

TEST(Lowpass, NonFiniteConfigRefused)
{
    for (float bad : {kNaN, kInf, -kInf}) {
        EXPECT_EQ(validate(5.0f, bad).status, BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(validate(5.0f, bad).path, "dt_s");
        EXPECT_EQ(validate(bad, 0.01f).status, BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(validate(bad, 0.01f).path, "cutoff_hz");
    }
}

TEST(Lowpass, DefaultIsTheTablesAndValid)
{
    const botlab_lowpass_config_t cfg = botlab_lowpass_default_config();
    EXPECT_EQ(cfg.cutoff_hz, 0.0f);  // no filtering
    EXPECT_EQ(cfg.dt_s, 0.02f);      // the 50 Hz control period
    EXPECT_EQ(validate(cfg.cutoff_hz, cfg.dt_s).status, BOTLAB_OK);
}

TEST(Lowpass, NullRefused)
{
    botlab_field_path_t where{};
    EXPECT_EQ(botlab_lowpass_validate(nullptr, &where), BOTLAB_ERR_NULL);
    EXPECT_STREQ(where.path, "cfg");
    EXPECT_EQ(botlab_lowpass_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
    const botlab_lowpass_config_t cfg{5.0f, 0.01f};
    botlab_lowpass_t lp{};
    EXPECT_EQ(botlab_lowpass_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_lowpass_init(&lp, nullptr), BOTLAB_ERR_NULL);
}

TEST(Lowpass, InitFailureLeavesStateUntouched)
{
    botlab_lowpass_t lp = make_filter(5.0f, 0.01f);
    botlab_lowpass_reset_to(&lp, 0.75f);
    const float alpha = lp.alpha;
    const botlab_lowpass_config_t bad{5.0f, 0.0f};
    EXPECT_EQ(botlab_lowpass_init(&lp, &bad), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(lp.alpha, alpha);
    EXPECT_EQ(botlab_lowpass_output(&lp), 0.75f);
}

TEST(Lowpass, NonFiniteInputHeld)
{
    // Two unit steps give y2 = 1 - (1 - alpha)^2.  NaN, +inf and -inf samples
    // return y2 and leave the state alone, so the next unit step gives
    // y3 = 1 - (1 - alpha)^3, as if the bad samples never arrived.
    botlab_lowpass_t lp = make_filter(5.0f, 0.01f);
    const double alpha = exact_alpha(5.0, 0.01f);
    botlab_lowpass_step(&lp, 1.0f);
    const float y2 = botlab_lowpass_step(&lp, 1.0f);
    EXPECT_NEAR(y2, 1.0 - std::pow(1.0 - alpha, 2), 1e-6);
    for (float bad : {kNaN, kInf, -kInf}) {
        EXPECT_EQ(botlab_lowpass_step(&lp, bad), y2);
        EXPECT_EQ(botlab_lowpass_output(&lp), y2);
    }
    EXPECT_NEAR(botlab_lowpass_step(&lp, 1.0f), 1.0 - std::pow(1.0 - alpha, 3), 1e-6);
}

TEST(Lowpass, OverflowingUpdateHeld)
{
    // From -FLT_MAX, x = +FLT_MAX makes x - y = 2 FLT_MAX = inf in float:
    // the update is refused and the state stays finite.
    botlab_lowpass_t lp = make_filter(5.0f, 0.01f);
    botlab_lowpass_reset_to(&lp, -FLT_MAX);
    EXPECT_EQ(botlab_lowpass_step(&lp, FLT_MAX), -FLT_MAX);
    EXPECT_TRUE(std::isfinite(botlab_lowpass_output(&lp)));
}

TEST(Lowpass, ResetClearsToZero)
{
    // After reset the state is 0, so a unit step gives y1 = alpha again.
    botlab_lowpass_t lp = make_filter(5.0f, 0.01f);
    for (int k = 0; k < 5; ++k) {
        botlab_lowpass_step(&lp, 3.0f);
    }
    botlab_lowpass_reset(&lp);
    EXPECT_EQ(botlab_lowpass_output(&lp), 0.0f);
    EXPECT_NEAR(botlab_lowpass_step(&lp, 1.0f), exact_alpha(5.0, 0.01f), 1e-6);
}

TEST(Lowpass, ResetToStartsFromValue)
{
    // State preset to 2: input 2 keeps y = 2 (no bump, DC gain 1), and
    // input 0 gives y1 = 2 + alpha (0 - 2) = 2 (1 - alpha).
    botlab_lowpass_t lp = make_filter(5.0f, 0.01f);
    botlab_lowpass_reset_to(&lp, 2.0f);
    EXPECT_EQ(botlab_lowpass_output(&lp), 2.0f);
    EXPECT_EQ(botlab_lowpass_step(&lp, 2.0f), 2.0f);
    EXPECT_NEAR(botlab_lowpass_step(&lp, 0.0f), 2.0 * (1.0 - exact_alpha(5.0, 0.01f)), 2e-6);
}

TEST(Lowpass, ResetToNonFiniteIgnored)
{
    botlab_lowpass_t lp = make_filter(5.0f, 0.01f);
    botlab_lowpass_reset_to(&lp, 0.5f);
    for (float bad : {kNaN, kInf, -kInf}) {
        botlab_lowpass_reset_to(&lp, bad);
        EXPECT_EQ(botlab_lowpass_output(&lp), 0.5f);
    }
}
