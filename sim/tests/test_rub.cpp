#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>

extern "C" {
#include "botlab/sim_rub.h"
}

TEST(SimRub, ZeroForceNeverRubs)
{
    botlab_sim_rub_t r;
    botlab_sim_rub_config_t c{0.0, 0.0, 0.0};
    ASSERT_EQ(botlab_sim_rub_init(&r, &c, 1, 4), BOTLAB_OK);
    for (int k = 0; k < 100000; ++k) {
        ASSERT_EQ(botlab_sim_rub_force_n(&r, k * 0.01), 0.0);
    }
    EXPECT_EQ(r.episodes, 0.0);
}

TEST(SimRub, TimeFractionAndEpisodeRateMatchTheMeans)
{
    // Alternating renewal process: the rubbing share of time is
    // d / (i + d) = 0.4 / 3.4 = 0.1176; episodes per second 1 / (i + d).
    botlab_sim_rub_t r;
    botlab_sim_rub_config_t c{0.3, 3.0, 0.4};
    ASSERT_EQ(botlab_sim_rub_init(&r, &c, 7, 4), BOTLAB_OK);
    const double dt = 0.001, total = 20000.0;
    double rubbing = 0.0;
    for (long k = 0; k < static_cast<long>(total / dt); ++k) {
        const double f = botlab_sim_rub_force_n(&r, k * dt);
        ASSERT_TRUE(f == 0.0 || f == 0.3);
        rubbing += f > 0.0 ? dt : 0.0;
    }
    // ~5900 episodes: the share's relative std ~ sqrt(2/5900) ~ 2 %; allow 8 %.
    EXPECT_NEAR(rubbing / total, 0.4 / 3.4, 0.08 * 0.4 / 3.4);
    EXPECT_NEAR(r.episodes / total, 1.0 / 3.4, 0.05 / 3.4);
}

TEST(SimRub, SeededAndIndependentPerStream)
{
    botlab_sim_rub_config_t c{0.3, 1.0, 0.2};
    botlab_sim_rub_t a, b, other;
    ASSERT_EQ(botlab_sim_rub_init(&a, &c, 3, 4), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_rub_init(&b, &c, 3, 4), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_rub_init(&other, &c, 3, 5), BOTLAB_OK);
    int differ = 0;
    for (int k = 0; k < 100000; ++k) {
        const double t = k * 0.001;
        const double fa = botlab_sim_rub_force_n(&a, t);
        ASSERT_EQ(fa, botlab_sim_rub_force_n(&b, t));
        differ += fa != botlab_sim_rub_force_n(&other, t);
    }
    EXPECT_GT(differ, 0);
    // reset restarts the same sequence
    botlab_sim_rub_reset(&a);
    botlab_sim_rub_reset(&b);
    EXPECT_EQ(a.next_toggle_s, b.next_toggle_s);
}

TEST(SimRub, ValidatesEachField)
{
    botlab_field_path_t field{};
    botlab_sim_rub_config_t c{0.3, 1.0, 0.2};
    EXPECT_EQ(botlab_sim_rub_validate(&c, &field), BOTLAB_OK);
    c = {-0.3, 1.0, 0.2};
    EXPECT_EQ(botlab_sim_rub_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "force_n");
    c = {0.3, 0.0, 0.2};
    EXPECT_EQ(botlab_sim_rub_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "mean_interval_s");
    c = {0.3, 1.0, 0.0};
    EXPECT_EQ(botlab_sim_rub_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "mean_duration_s");
    c = {0.0, -1.0, 0.0};
    EXPECT_EQ(botlab_sim_rub_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "mean_interval_s");
    c = {NAN, 1.0, 0.2};
    EXPECT_EQ(botlab_sim_rub_validate(&c, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "force_n");
    EXPECT_EQ(botlab_sim_rub_validate(nullptr, &field), BOTLAB_ERR_NULL);
}
