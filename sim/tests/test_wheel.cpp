#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <cstring>

extern "C" {
#include "botlab/sim_wheel.h"
}

namespace {

constexpr double kSlope = MBOT105_LEFT_FORWARD_SLOPE, kIntercept = MBOT105_LEFT_FORWARD_INTERCEPT;
constexpr double kRevSlope = MBOT105_LEFT_REVERSE_SLOPE, kRevIntercept = MBOT105_LEFT_REVERSE_INTERCEPT;
constexpr double kTau = 0.1, kBodyMass = 0.75, kRimMass = 0.2, kLoad = 5.886;
constexpr double kH = 0.001;

struct Wheel {
    botlab_sim_motor_t motor;
    botlab_sim_wheel_t wheel;
    botlab_sim_wheel_factors_t f;
    botlab_sim_contact_t contact;
    botlab_sim_wheel_step_t out;

    explicit Wheel(botlab_sim_terrain_t terrain = {0.0, 1.0, 30.0})
    {
        botlab_sim_motor_config_t mc;
        std::memset(&mc, 0, sizeof(mc));
        mc.forward = {kSlope, kIntercept};
        mc.reverse = {kRevSlope, kRevIntercept};
        mc.tau_s = kTau;
        mc.stall_current_a = 2.0;
        mc.polarity = 1;
        EXPECT_EQ(botlab_sim_motor_init(&motor, &mc, kBodyMass + kRimMass), BOTLAB_OK);
        botlab_sim_wheel_config_t wc{kBodyMass, kRimMass, kLoad};
        EXPECT_EQ(botlab_sim_wheel_init(&wheel, &wc, &motor), BOTLAB_OK);
        botlab_sim_wheel_factors(&wheel, kH, &f);
        botlab_sim_wheel_contact(&wheel, &terrain, &contact);
    }
    void step(double duty, double rub_n = 0.0)
    {
        botlab_sim_wheel_step(&wheel, &motor, &f, duty, rub_n, &contact, &out);
    }
};

} // namespace

TEST(SimWheel, StepFromRestIsTheExactExponential)
{
    Wheel w;
    const double v_ss = (0.6 - kIntercept) / kSlope;
    double distance = 0.0;
    for (int k = 1; k <= 1000; ++k) {
        w.step(0.6);
        distance += w.out.rim_m;
        const double t = k * kH;
        // v(t) = v_ss (1 - e^(-t/tau));  s(t) = v_ss (t - tau (1 - e^(-t/tau)))
        ASSERT_NEAR(w.wheel.rim_m_s, v_ss * (1.0 - std::exp(-t / kTau)), 1e-12) << k;
        ASSERT_NEAR(distance, v_ss * (t - kTau * (1.0 - std::exp(-t / kTau))), 1e-12) << k;
    }
    EXPECT_FALSE(w.wheel.slipping);
}

TEST(SimWheel, SteadyStateIsTheLineAndGroundEqualsRimOnTheMat)
{
    for (double duty : {0.2, 0.4, 0.6, 0.8, 1.0}) {
        Wheel w;
        for (int k = 0; k < 5000; ++k) w.step(duty);
        const double line = (duty - kIntercept) / kSlope;  // the calibration line inverted
        EXPECT_NEAR(w.wheel.rim_m_s, line, 1e-9 * line) << duty;
        // At constant speed the mat transmits no force: no creep.
        EXPECT_NEAR(w.wheel.ground_m_s, w.wheel.rim_m_s, 1e-12) << duty;
    }
}

TEST(SimWheel, DeadbandHoldsAWheelAtRest)
{
    Wheel w;
    for (int k = 0; k < 100; ++k) w.step(kIntercept - 1e-6);
    EXPECT_EQ(w.wheel.rim_m_s, 0.0);
    EXPECT_EQ(w.out.rim_m, 0.0);
    w.step(kIntercept + 1e-3);
    EXPECT_GT(w.wheel.rim_m_s, 0.0);
}

TEST(SimWheel, RubbingWidensTheDeadband)
{
    // F_d = m_eq / (tau slope) = 0.95 / 0.1449 = 6.556 N per unit duty: a
    // 0.3 N rub needs 0.3 / 6.556 = 0.04576 more duty to start.
    const double extra = 0.3 * kTau * kSlope / (kBodyMass + kRimMass);
    Wheel w;
    w.step(kIntercept + extra - 1e-6, 0.3);
    EXPECT_EQ(w.wheel.rim_m_s, 0.0);
    w.step(kIntercept + extra + 1e-4, 0.3);
    EXPECT_GT(w.wheel.rim_m_s, 0.0);
}

TEST(SimWheel, ReverseUsesTheReverseLine)
{
    Wheel w;
    for (int k = 0; k < 5000; ++k) w.step(-0.5);
    EXPECT_NEAR(w.wheel.rim_m_s, (-0.5 - kRevIntercept) / kRevSlope, 1e-9);
}

TEST(SimWheel, CoastingStopsAtZeroWithoutReversing)
{
    Wheel w;
    for (int k = 0; k < 2000; ++k) w.step(0.6);
    double distance = 0.0;
    for (int k = 0; k < 2000; ++k) {
        w.step(0.0);
        distance += w.out.rim_m;
        ASSERT_GE(w.wheel.rim_m_s, 0.0);
    }
    EXPECT_EQ(w.wheel.rim_m_s, 0.0);
    // Coasting from v0 against the Coulomb target v_ss = -c/slope:
    // distance = v_ss t0 + tau v0, t0 = -tau ln(v_ss / (v_ss - v0)).
    const double v0 = (0.6 - kIntercept) / kSlope * (1.0 - std::exp(-2.0 / kTau));
    const double v_ss = -kIntercept / kSlope;
    const double t0 = -kTau * std::log(v_ss / (v_ss - v0));
    EXPECT_NEAR(distance, v_ss * t0 + kTau * v0, 1e-6);
}

TEST(SimWheel, SandCostsSpeedAndCreeps)
{
    // Sand: c_rr 0.1, mu 0.45, C_s 8.  F_rr = 0.1 * 5.886 = 0.5886 N.
    Wheel w(botlab_sim_terrain_t{0.1, 0.45, 8.0});
    for (int k = 0; k < 8000; ++k) w.step(0.6);
    const double line = (0.6 - kIntercept) / kSlope;
    // Steady state: v = line - F_rr tau / m_eq.
    EXPECT_NEAR(w.wheel.rim_m_s, line - 0.5886 * kTau / (kBodyMass + kRimMass), 1e-6);
    // The ground carries F_rr: slip ratio s = F_rr / (C_s N) = c_rr / C_s = 0.0125.
    EXPECT_NEAR(w.wheel.ground_m_s, w.wheel.rim_m_s * (1.0 - 0.1 / 8.0), 1e-9);
    EXPECT_FALSE(w.wheel.slipping);
}

TEST(SimWheel, FullDutyOnLowTractionSpinsTheWheel)
{
    // mu N = 0.2 * 5.886 = 1.177 N, below the m_b a = 0.75 * 6.27 = 4.7 N a
    // gripping start would need.
    Wheel w(botlab_sim_terrain_t{0.0, 0.2, 8.0});
    w.step(1.0);
    EXPECT_TRUE(w.wheel.slipping);
    // While slipping, the body share accelerates at mu N / m_b exactly.
    const double g0 = w.wheel.ground_m_s;
    w.step(1.0);
    ASSERT_TRUE(w.wheel.slipping);
    EXPECT_NEAR(w.wheel.ground_m_s - g0, 0.2 * kLoad / kBodyMass * kH, 1e-12);
    EXPECT_GT(w.wheel.rim_m_s, w.wheel.ground_m_s);
    // It grips again once the speeds meet, and settles on the line.
    for (int k = 0; k < 8000; ++k) w.step(1.0);
    EXPECT_FALSE(w.wheel.slipping);
    EXPECT_NEAR(w.wheel.rim_m_s, (1.0 - kIntercept) / kSlope, 1e-6);
    EXPECT_NEAR(w.wheel.ground_m_s, w.wheel.rim_m_s, 1e-9);
}

TEST(SimWheel, PushMovesTheRimOnlyWhenGripping)
{
    Wheel w;
    for (int k = 0; k < 500; ++k) w.step(0.6);
    const double rim = w.wheel.rim_m_s, ground = w.wheel.ground_m_s;
    ASSERT_GT(rim, ground);  // accelerating: the tyre creeps
    botlab_sim_wheel_push(&w.wheel, -0.1);
    EXPECT_DOUBLE_EQ(w.wheel.ground_m_s, ground - 0.1);
    EXPECT_DOUBLE_EQ(w.wheel.rim_m_s, ground - 0.1);  // held: rim = ground
    w.wheel.slipping = true;
    w.wheel.rim_m_s = rim;
    botlab_sim_wheel_push(&w.wheel, -0.05);
    EXPECT_DOUBLE_EQ(w.wheel.rim_m_s, rim);
    EXPECT_DOUBLE_EQ(w.wheel.ground_m_s, ground - 0.15);
}

TEST(SimWheel, FactorsAreTheExponentials)
{
    Wheel w;
    botlab_sim_wheel_factors_t f;
    botlab_sim_wheel_factors(&w.wheel, 0.0025, &f);
    EXPECT_DOUBLE_EQ(f.grip_decay, std::exp(-0.0025 / kTau));
    EXPECT_DOUBLE_EQ(f.grip_gain, kTau * (1.0 - std::exp(-0.0025 / kTau)));
    // tau_w = tau m_w / m_eq = 0.1 * 0.2 / 0.95
    const double tau_w = kTau * kRimMass / (kBodyMass + kRimMass);
    EXPECT_NEAR(f.slip_decay, std::exp(-0.0025 / tau_w), 1e-15);
    EXPECT_DOUBLE_EQ(f.inv_h, 400.0);
}

TEST(SimWheel, ValidatesEachField)
{
    botlab_field_path_t field{};
    botlab_sim_wheel_config_t c{kBodyMass, kRimMass, kLoad};
    EXPECT_EQ(botlab_sim_wheel_validate(&c, &field), BOTLAB_OK);
    c = {0.0, kRimMass, kLoad};
    EXPECT_EQ(botlab_sim_wheel_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "body_mass_kg");
    c = {kBodyMass, -1.0, kLoad};
    EXPECT_EQ(botlab_sim_wheel_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "rim_mass_kg");
    c = {kBodyMass, kRimMass, 0.0};
    EXPECT_EQ(botlab_sim_wheel_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "normal_load_n");
    c = {NAN, kRimMass, kLoad};
    EXPECT_EQ(botlab_sim_wheel_validate(&c, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "body_mass_kg");
    EXPECT_EQ(botlab_sim_wheel_validate(nullptr, &field), BOTLAB_ERR_NULL);
}
