#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>

extern "C" {
#include "botlab/sim_battery.h"
}

namespace {
botlab_sim_battery_config_t pack()
{
    // 12.6 V full, 11.4 V empty, lines at 12 V, 0.1 ohm, 2 Ah, half charged.
    return botlab_sim_battery_config_t{12.6, 11.4, 12.0, 0.1, 2.0, 0.5, 0.5};
}
} // namespace

TEST(SimBattery, OpenCircuitFollowsTheCharge)
{
    botlab_sim_battery_t b;
    auto c = pack();
    ASSERT_EQ(botlab_sim_battery_init(&b, &c), BOTLAB_OK);
    // V_oc = 11.4 + 1.2 * 0.5 = 12.0; at rest only the idle 0.5 A: V_t = 12.0 - 0.05.
    EXPECT_NEAR(botlab_sim_battery_open_circuit_v(&b), 12.0, 1e-12);
    EXPECT_NEAR(b.terminal_v, 11.95, 1e-12);
    EXPECT_NEAR(botlab_sim_battery_scale(&b), 11.95 / 12.0, 1e-12);
}

TEST(SimBattery, SagsUnderLoadAndDrains)
{
    botlab_sim_battery_t b;
    auto c = pack();
    ASSERT_EQ(botlab_sim_battery_init(&b, &c), BOTLAB_OK);
    botlab_sim_battery_step(&b, 1.5, 360.0);
    // I = 0.5 + 1.5 = 2 A for 360 s = 0.2 Ah of 2 Ah: q = 0.5 - 0.1 = 0.4.
    EXPECT_NEAR(b.charge, 0.4, 1e-12);
    // V_t = (11.4 + 1.2 * 0.4) - 2 * 0.1 = 11.68
    EXPECT_NEAR(b.terminal_v, 11.68, 1e-12);
}

TEST(SimBattery, ZeroCapacityNeverDrainsAndEmptyClampsAtZero)
{
    botlab_sim_battery_t b;
    auto c = pack();
    c.capacity_ah = 0.0;
    ASSERT_EQ(botlab_sim_battery_init(&b, &c), BOTLAB_OK);
    botlab_sim_battery_step(&b, 10.0, 1e6);
    EXPECT_EQ(b.charge, 0.5);
    c = pack();
    ASSERT_EQ(botlab_sim_battery_init(&b, &c), BOTLAB_OK);
    botlab_sim_battery_step(&b, 100.0, 1e6);
    EXPECT_EQ(b.charge, 0.0);
    // A negative (regenerative) motor current is not returned to the pack.
    c = pack();
    ASSERT_EQ(botlab_sim_battery_init(&b, &c), BOTLAB_OK);
    botlab_sim_battery_step(&b, -3.0, 1.0);
    EXPECT_DOUBLE_EQ(b.current_a, 0.5);
}

TEST(SimBattery, TerminalVoltageNeverNegative)
{
    botlab_sim_battery_t b;
    auto c = pack();
    ASSERT_EQ(botlab_sim_battery_init(&b, &c), BOTLAB_OK);
    botlab_sim_battery_step(&b, 1000.0, 1e-6);  // 1000 A * 0.1 ohm > V_oc
    EXPECT_EQ(b.terminal_v, 0.0);
}

TEST(SimBattery, ValidatesEachField)
{
    botlab_field_path_t field{};
    auto c = pack();
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_OK);
    c = pack(); c.full_voltage_v = 0.0;
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "full_voltage_v");
    c = pack(); c.empty_voltage_v = 13.0;
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_ERR_LIMITS); EXPECT_STREQ(field.path, "empty_voltage_v");
    c = pack(); c.empty_voltage_v = 0.0;
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "empty_voltage_v");
    c = pack(); c.nominal_voltage_v = -12.0;
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "nominal_voltage_v");
    c = pack(); c.internal_resistance_ohm = -0.1;
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "internal_resistance_ohm");
    c = pack(); c.capacity_ah = -1.0;
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "capacity_ah");
    c = pack(); c.initial_charge = 1.5;
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "initial_charge");
    c = pack(); c.idle_current_a = -0.5;
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "idle_current_a");
    c = pack(); c.internal_resistance_ohm = NAN;
    EXPECT_EQ(botlab_sim_battery_validate(&c, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "internal_resistance_ohm");
    EXPECT_EQ(botlab_sim_battery_validate(nullptr, &field), BOTLAB_ERR_NULL);
}
