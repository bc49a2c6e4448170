#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>

extern "C" {
#include "botlab/sim_jitter.h"
}

TEST(SimJitter, NoJitterIsTheNominalGrid)
{
    botlab_sim_jitter_t j;
    botlab_sim_jitter_config_t c{0.02, 0.0};
    ASSERT_EQ(botlab_sim_jitter_init(&j, &c, 1), BOTLAB_OK);
    for (int k = 1; k <= 1000; ++k) {
        ASSERT_DOUBLE_EQ(botlab_sim_jitter_next_s(&j), k * 0.02);
    }
}

TEST(SimJitter, PeriodStatistics)
{
    // dt_k = T + e_k - e_{k-1}: mean T, std sigma sqrt(2) (sigma << T/4, so
    // the clamp is 10 sigma away and does not matter).
    botlab_sim_jitter_t j;
    botlab_sim_jitter_config_t c{0.02, 0.0005};
    ASSERT_EQ(botlab_sim_jitter_init(&j, &c, 3), BOTLAB_OK);
    const int n = 40000;
    double last = 0.0, sum = 0.0, sum2 = 0.0;
    for (int k = 0; k < n; ++k) {
        const double t = botlab_sim_jitter_next_s(&j);
        const double dt = t - last;
        last = t;
        if (k == 0) continue;
        sum += dt;
        sum2 += dt * dt;
    }
    const double mean = sum / (n - 1), sd = std::sqrt(sum2 / (n - 1) - mean * mean);
    EXPECT_NEAR(mean, 0.02, 1e-6);
    EXPECT_NEAR(sd, 0.0005 * std::sqrt(2.0), 0.03 * 0.0005 * std::sqrt(2.0));
}

TEST(SimJitter, ClampKeepsTicksInOrder)
{
    botlab_sim_jitter_t j;
    botlab_sim_jitter_config_t c{0.02, 1.0};  // absurd jitter: every offset clamps to +-T/4
    ASSERT_EQ(botlab_sim_jitter_init(&j, &c, 3), BOTLAB_OK);
    double last = 0.0;
    for (int k = 1; k <= 1000; ++k) {
        const double t = botlab_sim_jitter_next_s(&j);
        ASSERT_GE(t - k * 0.02, -0.005 - 1e-15);
        ASSERT_LE(t - k * 0.02, 0.005 + 1e-15);
        ASSERT_GE(t - last, 0.01 - 1e-12);  // at least T/2 apart
        last = t;
    }
}

TEST(SimJitter, ResetRepeatsAndValidates)
{
    botlab_sim_jitter_t j;
    botlab_sim_jitter_config_t c{0.02, 0.001};
    ASSERT_EQ(botlab_sim_jitter_init(&j, &c, 3), BOTLAB_OK);
    const double first = botlab_sim_jitter_next_s(&j);
    botlab_sim_jitter_reset(&j);
    EXPECT_EQ(botlab_sim_jitter_next_s(&j), first);
    botlab_field_path_t field{};
    c = {0.0, 0.0};
    EXPECT_EQ(botlab_sim_jitter_validate(&c, &field), BOTLAB_ERR_PERIOD); EXPECT_STREQ(field.path, "period_s");
    c = {0.02, -1.0};
    EXPECT_EQ(botlab_sim_jitter_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "std_s");
    c = {0.02, NAN};
    EXPECT_EQ(botlab_sim_jitter_validate(&c, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "std_s");
}
