#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <cstdint>

extern "C" {
#include "botlab/sim_encoder.h"
}

namespace {
constexpr double kRadius = 0.0421;
constexpr double kRev = 2.0 * botlab_test::kPi * kRadius;  // rim distance of one revolution
}

TEST(SimEncoder, ExactlyCountsPerRevolutionPerRevolution)
{
    botlab_sim_encoder_t e;
    botlab_sim_encoder_config_t c{20.0 * 78.0, 1, 0};
    ASSERT_EQ(botlab_sim_encoder_init(&e, &c, kRadius), BOTLAB_OK);
    for (int rev = 1; rev <= 5; ++rev) {
        // Just short of a revolution the count is one less; at it, exact.
        botlab_sim_encoder_step(&e, kRev * (1.0 - 1e-6));
        EXPECT_EQ(botlab_sim_encoder_raw(&e), static_cast<uint32_t>(1560 * rev - 1));
        botlab_sim_encoder_step(&e, kRev * 1e-6 + 1e-12);
        EXPECT_EQ(botlab_sim_encoder_raw(&e), static_cast<uint32_t>(1560 * rev));
    }
    EXPECT_NEAR(botlab_sim_encoder_angle_rad(&e), 5 * 2 * botlab_test::kPi, 1e-9);
}

TEST(SimEncoder, CountsAreWholeEdges)
{
    botlab_sim_encoder_t e;
    botlab_sim_encoder_config_t c{1560.0, 1, 0};
    ASSERT_EQ(botlab_sim_encoder_init(&e, &c, kRadius), BOTLAB_OK);
    // 2.5 counts of rim travel: floor -> 2; backwards by 3 counts: floor(-0.5) -> -1.
    const double count_m = kRev / 1560.0;
    botlab_sim_encoder_step(&e, 2.5 * count_m);
    EXPECT_EQ(botlab_sim_encoder_raw(&e), 2u);
    botlab_sim_encoder_step(&e, -3.0 * count_m);
    EXPECT_EQ(botlab_sim_encoder_raw(&e), 0xFFFFFFFFu);
}

TEST(SimEncoder, PolarityNegatesAndTheCounterWraps)
{
    botlab_sim_encoder_t e;
    botlab_sim_encoder_config_t c{1560.0, -1, 5u};
    ASSERT_EQ(botlab_sim_encoder_init(&e, &c, kRadius), BOTLAB_OK);
    botlab_sim_encoder_step(&e, kRev);
    // Forward one revolution with polarity -1 from 5: 5 - 1560 mod 2^32.
    EXPECT_EQ(botlab_sim_encoder_raw(&e), static_cast<uint32_t>(5u - 1560u));
    botlab_sim_encoder_config_t up{1560.0, 1, 0xFFFFFF00u};
    ASSERT_EQ(botlab_sim_encoder_init(&e, &up, kRadius), BOTLAB_OK);
    botlab_sim_encoder_step(&e, kRev);
    // 0xFFFFFF00 + 1560 = 2^32 + 1304.
    EXPECT_EQ(botlab_sim_encoder_raw(&e), 1304u);
}

TEST(SimEncoder, Validates)
{
    botlab_field_path_t field{};
    botlab_sim_encoder_config_t c{0.0, 1, 0};
    EXPECT_EQ(botlab_sim_encoder_validate(&c, &field), BOTLAB_ERR_RESOLUTION); EXPECT_STREQ(field.path, "counts_per_rev");
    c = {NAN, 1, 0};
    EXPECT_EQ(botlab_sim_encoder_validate(&c, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "counts_per_rev");
    c = {1560.0, 2, 0};
    EXPECT_EQ(botlab_sim_encoder_validate(&c, &field), BOTLAB_ERR_POLARITY); EXPECT_STREQ(field.path, "polarity");
    botlab_sim_encoder_t e;
    c = {1560.0, 1, 0};
    EXPECT_EQ(botlab_sim_encoder_init(&e, &c, 0.0), BOTLAB_ERR_RADIUS);
    EXPECT_EQ(botlab_sim_encoder_init(&e, &c, NAN), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_sim_encoder_validate(nullptr, &field), BOTLAB_ERR_NULL);
}
