#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <cstdint>
#include <vector>

extern "C" {
#include "botlab/sim_rng.h"
}

TEST(SimRng, SameSeedAndStreamRepeat)
{
    botlab_sim_rng_t a, b;
    botlab_sim_rng_seed(&a, 42, 1);
    botlab_sim_rng_seed(&b, 42, 1);
    for (int i = 0; i < 1000; ++i) {
        ASSERT_EQ(botlab_sim_rng_next(&a), botlab_sim_rng_next(&b));
    }
}

TEST(SimRng, StreamsAndSeedsDiffer)
{
    botlab_sim_rng_t a, b, c;
    botlab_sim_rng_seed(&a, 42, 1);
    botlab_sim_rng_seed(&b, 42, 2);
    botlab_sim_rng_seed(&c, 43, 1);
    int same_ab = 0, same_ac = 0;
    for (int i = 0; i < 1000; ++i) {
        const uint64_t x = botlab_sim_rng_next(&a);
        same_ab += x == botlab_sim_rng_next(&b);
        same_ac += x == botlab_sim_rng_next(&c);
    }
    // Independent 64-bit words coincide with probability 2^-64 each.
    EXPECT_EQ(same_ab, 0);
    EXPECT_EQ(same_ac, 0);
}

TEST(SimRng, SeedZeroIsUsable)
{
    botlab_sim_rng_t a;
    botlab_sim_rng_seed(&a, 0, 0);
    uint64_t any = 0;
    for (int i = 0; i < 4; ++i) any |= botlab_sim_rng_next(&a);
    EXPECT_NE(any, 0u);
}

TEST(SimRng, UniformMomentsAndRange)
{
    botlab_sim_rng_t rng;
    botlab_sim_rng_seed(&rng, 7, 3);
    const int n = 200000;
    double sum = 0.0, sum2 = 0.0;
    for (int i = 0; i < n; ++i) {
        const double u = botlab_sim_rng_uniform(&rng);
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        sum += u;
        sum2 += u * u;
    }
    const double mean = sum / n, var = sum2 / n - mean * mean;
    // U(0,1): mean 1/2 (std of the estimate sqrt(1/12/n) = 6.5e-4), variance 1/12.
    EXPECT_NEAR(mean, 0.5, 5 * std::sqrt(1.0 / 12.0 / n));
    EXPECT_NEAR(var, 1.0 / 12.0, 0.002);
}

TEST(SimRng, GaussianMoments)
{
    botlab_sim_rng_t rng;
    botlab_sim_rng_seed(&rng, 11, 1);
    const int n = 200000;
    double sum = 0.0, sum2 = 0.0, sum4 = 0.0;
    for (int i = 0; i < n; ++i) {
        const double g = botlab_sim_rng_gaussian(&rng);
        sum += g;
        sum2 += g * g;
        sum4 += g * g * g * g;
    }
    // N(0,1): mean 0 (estimate std 1/sqrt(n) = 2.2e-3), variance 1 (estimate
    // std sqrt(2/n) = 3.2e-3), fourth moment 3 (estimate std sqrt(96/n) = 0.022).
    EXPECT_NEAR(sum / n, 0.0, 5.0 / std::sqrt(n));
    EXPECT_NEAR(sum2 / n, 1.0, 5 * std::sqrt(2.0 / n));
    EXPECT_NEAR(sum4 / n, 3.0, 5 * std::sqrt(96.0 / n));
}

TEST(SimRng, ExponentialMean)
{
    botlab_sim_rng_t rng;
    botlab_sim_rng_seed(&rng, 5, 9);
    const int n = 100000;
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
        const double x = botlab_sim_rng_exponential(&rng, 2.5);
        ASSERT_GE(x, 0.0);
        sum += x;
    }
    // Exp(mean 2.5): the estimate's std is 2.5 / sqrt(n) = 7.9e-3.
    EXPECT_NEAR(sum / n, 2.5, 5 * 2.5 / std::sqrt(n));
}
