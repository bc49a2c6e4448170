#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>

extern "C" {
#include "botlab/sim_terrain.h"
}

TEST(SimTerrain, OutsideEveryRegionIsTheBase)
{
    EXPECT_EQ(botlab_sim_terrain_at(nullptr, 0, BOTLAB_SIM_TERRAIN_ASPHALT, 1.0, 2.0), BOTLAB_SIM_TERRAIN_ASPHALT);
    const botlab_sim_region_t r[] = {{0.0, 0.0, 1.0, 1.0, BOTLAB_SIM_TERRAIN_SAND}};
    EXPECT_EQ(botlab_sim_terrain_at(r, 1, BOTLAB_SIM_TERRAIN_MAT, 1.5, 0.5), BOTLAB_SIM_TERRAIN_MAT);
    EXPECT_EQ(botlab_sim_terrain_at(r, 1, BOTLAB_SIM_TERRAIN_MAT, 0.5, -0.01), BOTLAB_SIM_TERRAIN_MAT);
}

TEST(SimTerrain, RegionsIncludeTheirEdgesAndTheLastWins)
{
    const botlab_sim_region_t r[] = {
        {0.0, 0.0, 2.0, 2.0, BOTLAB_SIM_TERRAIN_SAND},
        {1.0, 1.0, 3.0, 3.0, BOTLAB_SIM_TERRAIN_ASPHALT},
    };
    EXPECT_EQ(botlab_sim_terrain_at(r, 2, BOTLAB_SIM_TERRAIN_MAT, 0.5, 0.5), BOTLAB_SIM_TERRAIN_SAND);
    EXPECT_EQ(botlab_sim_terrain_at(r, 2, BOTLAB_SIM_TERRAIN_MAT, 1.5, 1.5), BOTLAB_SIM_TERRAIN_ASPHALT);
    EXPECT_EQ(botlab_sim_terrain_at(r, 2, BOTLAB_SIM_TERRAIN_MAT, 2.0, 0.0), BOTLAB_SIM_TERRAIN_SAND);
    EXPECT_EQ(botlab_sim_terrain_at(r, 2, BOTLAB_SIM_TERRAIN_MAT, 3.0, 3.0), BOTLAB_SIM_TERRAIN_ASPHALT);
}

TEST(SimTerrain, Names)
{
    EXPECT_STREQ(botlab_sim_terrain_name(BOTLAB_SIM_TERRAIN_MAT), "mat");
    EXPECT_STREQ(botlab_sim_terrain_name(BOTLAB_SIM_TERRAIN_SAND), "sand");
    EXPECT_STREQ(botlab_sim_terrain_name(BOTLAB_SIM_TERRAIN_ASPHALT), "asphalt");
    EXPECT_STREQ(botlab_sim_terrain_name(7), "unknown");
}

TEST(SimTerrain, ValidatesTerrains)
{
    botlab_field_path_t field{};
    botlab_sim_terrain_t t{0.1, 0.45, 8.0};
    EXPECT_EQ(botlab_sim_terrain_validate(&t, &field), BOTLAB_OK);
    t = {-0.1, 0.45, 8.0};
    EXPECT_EQ(botlab_sim_terrain_validate(&t, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "rolling_resistance");
    t = {0.1, 0.0, 8.0};
    EXPECT_EQ(botlab_sim_terrain_validate(&t, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "traction");
    t = {0.1, 0.45, 0.0};
    EXPECT_EQ(botlab_sim_terrain_validate(&t, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "slip_stiffness");
    t = {0.1, NAN, 8.0};
    EXPECT_EQ(botlab_sim_terrain_validate(&t, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "traction");
    EXPECT_EQ(botlab_sim_terrain_validate(nullptr, &field), BOTLAB_ERR_NULL);
}

TEST(SimTerrain, ValidatesRegions)
{
    botlab_field_path_t field{};
    botlab_sim_region_t r{0.0, 0.0, 1.0, 1.0, BOTLAB_SIM_TERRAIN_SAND};
    EXPECT_EQ(botlab_sim_region_validate(&r, &field), BOTLAB_OK);
    r = {2.0, 0.0, 1.0, 1.0, BOTLAB_SIM_TERRAIN_SAND};
    EXPECT_EQ(botlab_sim_region_validate(&r, &field), BOTLAB_ERR_LIMITS); EXPECT_STREQ(field.path, "x_max_m");
    r = {0.0, 2.0, 1.0, 1.0, BOTLAB_SIM_TERRAIN_SAND};
    EXPECT_EQ(botlab_sim_region_validate(&r, &field), BOTLAB_ERR_LIMITS); EXPECT_STREQ(field.path, "y_max_m");
    r = {0.0, 0.0, 1.0, 1.0, BOTLAB_SIM_TERRAIN_COUNT};
    EXPECT_EQ(botlab_sim_region_validate(&r, &field), BOTLAB_ERR_MODE); EXPECT_STREQ(field.path, "terrain");
    r = {0.0, 0.0, INFINITY, 1.0, BOTLAB_SIM_TERRAIN_SAND};
    EXPECT_EQ(botlab_sim_region_validate(&r, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "x_max_m");
}
