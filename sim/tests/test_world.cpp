#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <cstdint>
#include <vector>

extern "C" {
#include "botlab/sim_world.h"
}

namespace {

// 3 x 3 cells of 0.5 m from (0, 0); only the centre cell (1, 1) is a wall:
// the box [0.5, 1.0] x [0.5, 1.0].
struct OneBox {
    uint8_t walls[9] = {0, 0, 0, 0, 1, 0, 0, 0, 0};
    botlab_sim_world_t world;
    OneBox()
    {
        botlab_sim_world_config_t c{walls, 3, 3, 0.5, 0.0, 0.0};
        EXPECT_EQ(botlab_sim_world_init(&world, &c), BOTLAB_OK);
    }
};

} // namespace

TEST(SimWorld, PushesOutOfAFace)
{
    OneBox b;
    botlab_sim_contacts_t contacts;
    double x = 0.45, y = 0.75;  // 0.05 m left of the face x = 0.5, radius 0.1
    botlab_sim_world_resolve(&b.world, &x, &y, 0.1, &contacts);
    ASSERT_EQ(contacts.count, 1);
    EXPECT_NEAR(x, 0.4, 1e-15);  // centre at r from the face
    EXPECT_DOUBLE_EQ(y, 0.75);
    EXPECT_DOUBLE_EQ(contacts.nx[0], -1.0);
    EXPECT_DOUBLE_EQ(contacts.ny[0], 0.0);
    EXPECT_EQ(contacts.clearance_m, 0.0);
}

TEST(SimWorld, PushesOutOfACornerRadially)
{
    OneBox b;
    botlab_sim_contacts_t contacts;
    double x = 0.45, y = 0.45;  // distance to corner (0.5, 0.5) = 0.0707 < 0.1
    botlab_sim_world_resolve(&b.world, &x, &y, 0.1, &contacts);
    ASSERT_EQ(contacts.count, 1);
    EXPECT_NEAR(std::hypot(0.5 - x, 0.5 - y), 0.1, 1e-15);
    EXPECT_NEAR(contacts.nx[0], -std::sqrt(0.5), 1e-15);
    EXPECT_NEAR(contacts.ny[0], -std::sqrt(0.5), 1e-15);
}

TEST(SimWorld, CentreInsideTheCellLeavesByTheNearestFace)
{
    OneBox b;
    botlab_sim_contacts_t contacts;
    double x = 0.95, y = 0.6;  // nearest face x = 1.0 (0.05 away)
    botlab_sim_world_resolve(&b.world, &x, &y, 0.1, &contacts);
    ASSERT_EQ(contacts.count, 1);
    EXPECT_NEAR(x, 1.1, 1e-15);
    EXPECT_DOUBLE_EQ(y, 0.6);
    EXPECT_DOUBLE_EQ(contacts.nx[0], 1.0);
}

TEST(SimWorld, FreeCircleIsUntouchedAndReportsItsClearance)
{
    OneBox b;
    botlab_sim_contacts_t contacts;
    double x = 0.25, y = 0.75;  // face at 0.25: gap 0.25 - 0.1 = 0.15, below m = 0.25
    botlab_sim_world_resolve(&b.world, &x, &y, 0.1, &contacts);
    EXPECT_EQ(contacts.count, 0);
    EXPECT_DOUBLE_EQ(x, 0.25);
    EXPECT_NEAR(contacts.clearance_m, 0.15, 1e-15);
    // Far from everything the clearance is capped at half a cell.
    x = 5.0; y = 5.0;
    botlab_sim_world_resolve(&b.world, &x, &y, 0.1, &contacts);
    EXPECT_EQ(contacts.count, 0);
    EXPECT_DOUBLE_EQ(contacts.clearance_m, 0.25);
}

TEST(SimWorld, TouchingIsAContactWithoutAPush)
{
    OneBox b;
    botlab_sim_contacts_t contacts;
    double x = 0.4 - 0.5e-6, y = 0.75;  // within the 1 um skin
    botlab_sim_world_resolve(&b.world, &x, &y, 0.1, &contacts);
    EXPECT_EQ(contacts.count, 1);
    EXPECT_DOUBLE_EQ(x, 0.4 - 0.5e-6);
}

TEST(SimWorld, CollisionsCountEntriesAndTimeAccumulates)
{
    OneBox b;
    for (int k = 0; k < 10; ++k) botlab_sim_world_account(&b.world, k >= 3 && k < 7, 0.001);
    botlab_sim_world_account(&b.world, true, 0.001);
    EXPECT_EQ(b.world.collisions, 2u);
    EXPECT_NEAR(b.world.contact_time_s, 0.005, 1e-15);
    botlab_sim_world_reset(&b.world);
    EXPECT_EQ(b.world.collisions, 0u);
}

TEST(SimWorld, GridOrientationRowZeroIsTheBottom)
{
    // 2 x 2, wall only at (i=1, j=0): bottom right.
    uint8_t walls[4] = {0, 1, 0, 0};
    botlab_sim_world_t w;
    botlab_sim_world_config_t c{walls, 2, 2, 1.0, -1.0, -1.0};
    ASSERT_EQ(botlab_sim_world_init(&w, &c), BOTLAB_OK);
    EXPECT_TRUE(botlab_sim_world_is_wall(&w, 1, 0));
    EXPECT_FALSE(botlab_sim_world_is_wall(&w, 0, 1));
    EXPECT_FALSE(botlab_sim_world_is_wall(&w, 5, 0));
    botlab_sim_contacts_t contacts;
    double x = 0.5, y = 0.05;  // above the box [0, 1] x [-1, 0]
    botlab_sim_world_resolve(&w, &x, &y, 0.1, &contacts);
    ASSERT_EQ(contacts.count, 1);
    EXPECT_NEAR(y, 0.1, 1e-15);
}

TEST(SimWorld, NoWallsAndValidation)
{
    botlab_sim_world_t w;
    botlab_sim_world_config_t c{nullptr, 0, 0, 0.0, 0.0, 0.0};
    ASSERT_EQ(botlab_sim_world_init(&w, &c), BOTLAB_OK);
    botlab_sim_contacts_t contacts;
    double x = 0.0, y = 0.0;
    botlab_sim_world_resolve(&w, &x, &y, 0.1, &contacts);
    EXPECT_EQ(contacts.count, 0);
    EXPECT_TRUE(std::isinf(contacts.clearance_m));
    uint8_t walls[1] = {1};
    botlab_field_path_t field{};
    c = {walls, 0, 1, 0.5, 0.0, 0.0};
    EXPECT_EQ(botlab_sim_world_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "width_cells");
    c = {walls, 1, 0, 0.5, 0.0, 0.0};
    EXPECT_EQ(botlab_sim_world_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "height_cells");
    c = {walls, 1, 1, 0.0, 0.0, 0.0};
    EXPECT_EQ(botlab_sim_world_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "cell_m");
    c = {walls, 1, 1, 0.5, NAN, 0.0};
    EXPECT_EQ(botlab_sim_world_validate(&c, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "origin_x_m");
}
