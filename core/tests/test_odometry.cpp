// Tests of botlab/odometry.h: increments (eq. 11-12), Euler / midpoint
// (eq. 13-15) / exact-arc integration, heading wrap, correction factors,
// degenerate input and configs.  Expected values come from closed-form
// geometry (circle arcs, chords), computed in double.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "botlab/odometry.h"
#include "botlab_test.hpp"

namespace {

using botlab_test::kInf;
using botlab_test::kPi;
const float kNan = botlab_test::kNaN;
constexpr float kPiF = static_cast<float>(kPi);  // 3.14159274f, the float nearest pi

const botlab_odometry_integrator_t kAll[] = {BOTLAB_ODOMETRY_EULER, BOTLAB_ODOMETRY_MIDPOINT,
                                             BOTLAB_ODOMETRY_EXACT_ARC};

botlab_odometry_config_t cfg_with(botlab_odometry_integrator_t integrator,
                                  float wheel_base_m = 0.15f)
{
    botlab_odometry_config_t cfg{};
    cfg.wheel_base_m = wheel_base_m;
    cfg.left_radius_factor = 1.0f;
    cfg.right_radius_factor = 1.0f;
    cfg.wheel_base_factor = 1.0f;
    cfg.integrator = integrator;
    return cfg;
}

botlab_odometry_t make(const botlab_odometry_config_t &cfg)
{
    botlab_odometry_t odo{};
    EXPECT_EQ(botlab_odometry_init(&odo, &cfg), BOTLAB_OK);
    return odo;
}

void expect_invalid(const botlab_odometry_config_t &cfg, botlab_status_t status, const char *name)
{
    const botlab_test::Refusal r = botlab_test::refusal(botlab_odometry_validate, cfg);
    EXPECT_EQ(r.status, status);
    EXPECT_EQ(r.path, name);
    botlab_odometry_t odo{};
    EXPECT_EQ(botlab_odometry_init(&odo, &cfg), status);
}

// Angle difference folded to [-pi, pi], in double.
double angle_diff(double a, double b) { return std::remainder(a - b, 2.0 * kPi); }

struct CircleRun {
    double error_m;  // |odometry - closed form| at the end
    double chord_m;  // |closed-form end point - start|
};

// A constant-curvature circle: v, omega for n steps of T, from the origin at
// heading 0.  Closed form: x = R sin(w t), y = R (1 - cos(w t)), R = v / w.
CircleRun drive_circle(botlab_odometry_integrator_t integrator, double v, double w, double T, int n)
{
    const double b = 0.15;
    // Per-step arcs: dd = v T and dtheta = w T = (sR - sL) / b.
    const double dd = v * T, dth = w * T;
    const float s_left = static_cast<float>(dd - 0.5 * b * dth);
    const float s_right = static_cast<float>(dd + 0.5 * b * dth);
    botlab_odometry_t odo = make(cfg_with(integrator, static_cast<float>(b)));
    for (int i = 0; i < n; ++i) {
        EXPECT_EQ(botlab_odometry_step(&odo, s_left, s_right), BOTLAB_OK);
    }
    // The float arcs are what the odometry saw: derive the truth from them.
    const double dd_f = 0.5 * (double(s_left) + double(s_right));
    const double dth_f = (double(s_right) - double(s_left)) / double(0.15f);
    const double R = dd_f / dth_f, phi = n * dth_f;
    const double x = R * std::sin(phi), y = R * (1.0 - std::cos(phi));
    const botlab_pose_t *p = botlab_odometry_pose(&odo);
    EXPECT_NEAR(angle_diff(p->heading_rad, phi), 0.0, 1e-5);
    return {std::hypot(p->x_m - x, p->y_m - y), std::hypot(x, y)};
}

}  // namespace

// ---- wrap_angle --------------------------------------------------------------

TEST(OdometryWrap, InsideRangeUnchanged)
{
    for (float a : {0.0f, 0.5f, -0.5f, 3.0f, -3.0f, 3.1415925f}) {
        EXPECT_EQ(botlab_wrap_angle(a), a);
    }
}

TEST(OdometryWrap, PiMapsToPi)
{
    // (-pi, pi] includes pi itself.
    EXPECT_EQ(botlab_wrap_angle(kPiF), kPiF);
}

TEST(OdometryWrap, MinusPiMapsToPi)
{
    // -pi is excluded: -pi + 2 pi = pi.
    EXPECT_EQ(botlab_wrap_angle(-kPiF), kPiF);
}

TEST(OdometryWrap, OutsideRange)
{
    // 3 pi / 2 - 2 pi = -pi / 2;  -3 pi / 2 + 2 pi = pi / 2
    EXPECT_NEAR(botlab_wrap_angle(1.5f * kPiF), -0.5 * kPi, 1e-6);
    EXPECT_NEAR(botlab_wrap_angle(-1.5f * kPiF), 0.5 * kPi, 1e-6);
    // 2 pi -> 0.  +-3 pi -> the direction pi; 3.0f * kPiF rounds to a float
    // that is not exactly 3 float-pi, so which end of (-pi, pi] it lands on
    // is rounding: check the direction and the range, not the sign.
    EXPECT_NEAR(botlab_wrap_angle(2.0f * kPiF), 0.0, 1e-6);
    for (float a : {3.0f * kPiF, -3.0f * kPiF}) {
        const float w = botlab_wrap_angle(a);
        EXPECT_NEAR(angle_diff(w, kPi), 0.0, 1e-6) << a;
        EXPECT_NEAR(std::fabs(w), kPi, 1e-6) << a;
        EXPECT_GT(w, -kPiF);
        EXPECT_LE(w, kPiF);
    }
    // 10 rad - 2 pi = 3.716815 > pi, so - 2 pi once more: 10 - 4 pi = -2.566371
    EXPECT_NEAR(botlab_wrap_angle(10.0f), 10.0 - 4.0 * kPi, 1e-5);
    // 1000 rad = 159 turns + 0.973536: 1000 - 318 pi = 0.973536.  The float
    // 2 pi is 1.75e-7 above 2 pi, so 159 turns shift it by ~2.8e-5.
    EXPECT_NEAR(botlab_wrap_angle(1000.0f), 1000.0 - 318.0 * kPi, 5e-5);
    EXPECT_NEAR(botlab_wrap_angle(-1000.0f), -(1000.0 - 318.0 * kPi), 5e-5);
}

TEST(OdometryWrap, AlwaysInHalfOpenRange)
{
    for (int i = -2000; i <= 2000; ++i) {
        const float a = 0.0137f * static_cast<float>(i) * static_cast<float>(i % 7 + 1);
        const float w = botlab_wrap_angle(a);
        EXPECT_GT(w, -kPiF) << a;
        EXPECT_LE(w, kPiF) << a;
        // Same direction: the difference is a whole number of turns.
        EXPECT_NEAR(angle_diff(w, a), 0.0, 1e-4) << a;
    }
}

TEST(OdometryWrap, NonFiniteReturnedAsIs)
{
    EXPECT_TRUE(std::isnan(botlab_wrap_angle(kNan)));
    EXPECT_EQ(botlab_wrap_angle(kInf), kInf);
}

// ---- increments ---------------------------------------------------------------

TEST(Odometry, IncrementsEquations11And12)
{
    const botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_MIDPOINT));
    float dd = 0.0f, dth = 0.0f;
    botlab_odometry_increments(&odo, 0.010f, 0.013f, &dd, &dth);
    // dd = (0.013 + 0.010) / 2 = 0.0115;  dtheta = (0.013 - 0.010) / 0.15 = 0.02
    EXPECT_NEAR(dd, 0.0115, 1e-8);
    EXPECT_NEAR(dth, 0.02, 1e-6);
    // Increments do not move the pose.
    EXPECT_EQ(botlab_odometry_pose(&odo)->x_m, 0.0f);
}

TEST(Odometry, RadiusFactorsScaleArcs)
{
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EXACT_ARC);
    cfg.left_radius_factor = 1.1f;
    cfg.right_radius_factor = 0.9f;
    const botlab_odometry_t odo = make(cfg);
    float dd = 0.0f, dth = 0.0f;
    botlab_odometry_increments(&odo, 0.01f, 0.01f, &dd, &dth);
    // sL = 1.1 * 0.01 = 0.011, sR = 0.9 * 0.01 = 0.009
    // dd = (0.009 + 0.011) / 2 = 0.01;  dtheta = (0.009 - 0.011) / 0.15 = -0.0133333
    EXPECT_NEAR(dd, 0.01, 1e-8);
    EXPECT_NEAR(dth, -0.002 / 0.15, 1e-6);
}

TEST(Odometry, WheelBaseFactorScalesRotation)
{
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EXACT_ARC);
    cfg.wheel_base_factor = 2.0f;
    botlab_odometry_t odo = make(cfg);
    // b = 2 * 0.15 = 0.3
    EXPECT_NEAR(odo.effective_base_m, 0.3, 1e-7);
    float dd = 0.0f, dth = 0.0f;
    botlab_odometry_increments(&odo, -0.03f, 0.03f, &dd, &dth);
    // dtheta = (0.03 + 0.03) / 0.3 = 0.2 (half of the nominal 0.4);  dd = 0
    EXPECT_NEAR(dth, 0.2, 1e-6);
    EXPECT_EQ(dd, 0.0f);
    ASSERT_EQ(botlab_odometry_step(&odo, -0.03f, 0.03f), BOTLAB_OK);
    EXPECT_NEAR(botlab_odometry_pose(&odo)->heading_rad, 0.2, 1e-6);
}

TEST(Odometry, IncrementsNullOutputsAllowed)
{
    const botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EULER));
    float dth = 0.0f;
    botlab_odometry_increments(&odo, 0.0f, 0.015f, nullptr, &dth);
    // dtheta = 0.015 / 0.15 = 0.1
    EXPECT_NEAR(dth, 0.1, 1e-6);
    botlab_odometry_increments(&odo, 0.0f, 0.015f, nullptr, nullptr);
}

// ---- integration ----------------------------------------------------------------

TEST(Odometry, StraightLineExactWithAllIntegrators)
{
    for (botlab_odometry_integrator_t integrator : kAll) {
        botlab_odometry_t odo = make(cfg_with(integrator));
        // 40 steps of 0.25 m (exact in binary), equal arcs: dtheta = 0 exactly,
        // x = 40 * 0.25 = 10 m exactly, y = 0 exactly.
        for (int i = 0; i < 40; ++i) {
            ASSERT_EQ(botlab_odometry_step(&odo, 0.25f, 0.25f), BOTLAB_OK);
        }
        const botlab_pose_t *p = botlab_odometry_pose(&odo);
        EXPECT_EQ(p->x_m, 10.0f) << integrator;
        EXPECT_EQ(p->y_m, 0.0f) << integrator;
        EXPECT_EQ(p->heading_rad, 0.0f) << integrator;
        EXPECT_EQ(p->heading_unwrapped_rad, 0.0f) << integrator;
        EXPECT_EQ(odo.last_distance_m, 0.25f);
        EXPECT_EQ(odo.last_dtheta_rad, 0.0f);
    }
}

TEST(Odometry, StraightLineAtAHeading)
{
    for (botlab_odometry_integrator_t integrator : kAll) {
        botlab_odometry_t odo = make(cfg_with(integrator));
        botlab_odometry_reset_to(&odo, 1.0f, -2.0f, static_cast<float>(kPi / 3.0));
        for (int i = 0; i < 10; ++i) {
            ASSERT_EQ(botlab_odometry_step(&odo, 0.1f, 0.1f), BOTLAB_OK);
        }
        // 1 m at 60 deg: (1 + cos 60, -2 + sin 60) = (1.5, -2 + 0.866025)
        const botlab_pose_t *p = botlab_odometry_pose(&odo);
        EXPECT_NEAR(p->x_m, 1.5, 1e-6) << integrator;
        EXPECT_NEAR(p->y_m, -2.0 + std::sqrt(3.0) / 2.0, 1e-6) << integrator;
        EXPECT_NEAR(p->heading_rad, kPi / 3.0, 1e-7) << integrator;
    }
}

TEST(Odometry, PureRotationExactWithAllIntegrators)
{
    for (botlab_odometry_integrator_t integrator : kAll) {
        botlab_odometry_t odo = make(cfg_with(integrator));
        // Opposite arcs +-0.0075 m: dd = 0 exactly, dtheta = 0.015 / 0.15 = 0.1
        for (int i = 0; i < 10; ++i) {
            ASSERT_EQ(botlab_odometry_step(&odo, -0.0075f, 0.0075f), BOTLAB_OK);
        }
        const botlab_pose_t *p = botlab_odometry_pose(&odo);
        EXPECT_EQ(p->x_m, 0.0f) << integrator;
        EXPECT_EQ(p->y_m, 0.0f) << integrator;
        EXPECT_NEAR(p->heading_rad, 1.0, 1e-5) << integrator;  // 10 * 0.1
        EXPECT_NEAR(p->heading_unwrapped_rad, 1.0, 1e-5) << integrator;
    }
}

TEST(Odometry, Ros2DiffDriveControllerCase)
{
    // ROS 2 diff_drive_controller's test: separation 1 m, radius 1 m, left
    // 1 rad and right 2 rad in one step -> arcs 1 m and 2 m.
    // dd = 1.5, dtheta = 1:  x = 1.5 / 1 * (sin 1 - sin 0) = 1.5 sin 1 = 1.262206
    //                        y = -1.5 / 1 * (cos 1 - cos 0) = 1.5 (1 - cos 1) = 0.689544
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EXACT_ARC, 1.0f));
    ASSERT_EQ(botlab_odometry_step(&odo, 1.0f, 2.0f), BOTLAB_OK);
    const botlab_pose_t *p = botlab_odometry_pose(&odo);
    EXPECT_NEAR(p->x_m, 1.5 * std::sin(1.0), 1e-6);
    EXPECT_NEAR(p->y_m, 1.5 * (1.0 - std::cos(1.0)), 1e-6);
    EXPECT_FLOAT_EQ(p->heading_rad, 1.0f);
}

TEST(Odometry, Ros2CaseMidpointAndEulerDiffer)
{
    // The same step through the other integrators, for contrast:
    // midpoint: (1.5 cos 0.5, 1.5 sin 0.5) = (1.316374, 0.719138)
    // Euler:    (1.5 cos 0,   1.5 sin 0)   = (1.5, 0)
    botlab_odometry_t mid = make(cfg_with(BOTLAB_ODOMETRY_MIDPOINT, 1.0f));
    botlab_odometry_t eul = make(cfg_with(BOTLAB_ODOMETRY_EULER, 1.0f));
    ASSERT_EQ(botlab_odometry_step(&mid, 1.0f, 2.0f), BOTLAB_OK);
    ASSERT_EQ(botlab_odometry_step(&eul, 1.0f, 2.0f), BOTLAB_OK);
    EXPECT_NEAR(mid.pose.x_m, 1.5 * std::cos(0.5), 1e-6);
    EXPECT_NEAR(mid.pose.y_m, 1.5 * std::sin(0.5), 1e-6);
    EXPECT_NEAR(eul.pose.x_m, 1.5, 1e-6);
    EXPECT_EQ(eul.pose.y_m, 0.0f);
    EXPECT_FLOAT_EQ(mid.pose.heading_rad, 1.0f);
    EXPECT_FLOAT_EQ(eul.pose.heading_rad, 1.0f);
}

TEST(Odometry, ExactArcSingleLargeTurn)
{
    // A half circle in one step: dd = pi R, dtheta = pi (R = 0.5):
    // x = R (sin pi - sin 0) = 0, y = R (1 - cos pi) = 2 R = 1.
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EXACT_ARC));
    ASSERT_EQ(botlab_odometry_step_increments(&odo, static_cast<float>(kPi * 0.5), kPiF),
              BOTLAB_OK);
    EXPECT_NEAR(odo.pose.x_m, 0.0, 1e-6);
    EXPECT_NEAR(odo.pose.y_m, 1.0, 1e-6);
    EXPECT_EQ(odo.pose.heading_rad, kPiF);
}

TEST(Odometry, CircleIntegratorErrors)
{
    // v = 0.3 m/s, w = 2.5 rad/s (R = 0.12 m), T = 0.04 s, 50 steps:
    // phi = w T = 0.1 rad per step, 5 rad in all.
    //
    // Per step the exact chord has length dd sin(phi/2)/(phi/2) and points at
    // theta + phi/2.  Midpoint moves dd along that same direction, so its path
    // is the exact one scaled about the start by k = (phi/2)/sin(phi/2):
    //     e_mid = (k - 1) |p_N|,  k - 1 ~ phi^2/24 = 4.167e-4
    // Euler moves dd along theta, phi/2 behind the chord: the exact path
    // scaled by k and rotated by -phi/2:
    //     e_euler = |k e^{-i phi/2} - 1| |p_N| ~ (phi/2) |p_N|
    // |p_N| = 2 R |sin(N phi / 2)| = 0.24 |sin 2.5| = 0.143636 m, so
    //     e_mid = 5.985e-5 m,  e_euler = 7.19e-3 m.
    // Bounds from the literature (maximised over N): Euler <= v T = 12 mm,
    // midpoint <= v T (w T) / 12 = 0.1 mm.
    const double v = 0.3, w = 2.5, T = 0.04;
    const int n = 50;
    const double phi = w * T;
    const double k = (phi / 2.0) / std::sin(phi / 2.0);
    const double chord = 2.0 * (v / w) * std::fabs(std::sin(n * phi / 2.0));
    const double e_mid = (k - 1.0) * chord;
    const double e_euler =
        std::sqrt(k * k - 2.0 * k * std::cos(phi / 2.0) + 1.0) * chord;

    const CircleRun exact = drive_circle(BOTLAB_ODOMETRY_EXACT_ARC, v, w, T, n);
    const CircleRun mid = drive_circle(BOTLAB_ODOMETRY_MIDPOINT, v, w, T, n);
    const CircleRun eul = drive_circle(BOTLAB_ODOMETRY_EULER, v, w, T, n);

    EXPECT_NEAR(exact.chord_m, chord, 1e-5);  // the float arcs are ~ the nominal ones
    // Exact arc: only float rounding, 50 steps of ~1e-8 m.
    EXPECT_LT(exact.error_m, 2e-6);
    // Midpoint and Euler: the closed-form errors above, to 5 % (plus rounding).
    EXPECT_NEAR(mid.error_m, e_mid, 0.05 * e_mid + 2e-6);
    EXPECT_NEAR(eul.error_m, e_euler, 0.05 * e_euler);
    EXPECT_LT(exact.error_m, mid.error_m);
    EXPECT_LT(mid.error_m, eul.error_m);
    EXPECT_LT(mid.error_m, v * T * (w * T) / 12.0);
    EXPECT_LT(eul.error_m, v * T);
}

TEST(Odometry, FullCircleManySteps)
{
    // 0.2 m/s on R = 0.4 m (w = 0.5 rad/s) at 50 Hz for one full turn: the
    // exact arc returns to the start; 2 pi / (0.5 * 0.02) = 628.3 steps, use
    // 628 and compare with the closed form at phi = 628 * 0.01 = 6.28 rad.
    const CircleRun exact = drive_circle(BOTLAB_ODOMETRY_EXACT_ARC, 0.2, 0.5, 0.02, 628);
    EXPECT_LT(exact.error_m, 2e-5);  // 628 steps of float rounding on 0.8 m
}

TEST(Odometry, TinyDthetaUsesStraightFormWithoutNan)
{
    for (float dth : {0.0f, 1e-7f, -1e-7f, 9.9e-7f, 1e-30f}) {
        botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EXACT_ARC));
        ASSERT_EQ(botlab_odometry_step_increments(&odo, 1.0f, dth), BOTLAB_OK);
        // dx = 1 * cos(dth/2) ~ 1, dy = 1 * sin(dth/2) ~ dth/2 (the arc's limit)
        EXPECT_FALSE(std::isnan(odo.pose.x_m));
        EXPECT_FALSE(std::isnan(odo.pose.y_m));
        EXPECT_NEAR(odo.pose.x_m, 1.0, 1e-7) << dth;
        EXPECT_NEAR(odo.pose.y_m, 0.5 * dth, 1e-12) << dth;
        EXPECT_EQ(odo.pose.heading_unwrapped_rad, dth);
    }
}

TEST(Odometry, ExactArcContinuousAcrossThreshold)
{
    // Just below and just above |dtheta| = 1e-6 the two forms agree:
    // sin(d/2)/(d/2) = 1 - d^2/24 ~ 1 - 4e-14.
    botlab_odometry_t below = make(cfg_with(BOTLAB_ODOMETRY_EXACT_ARC));
    botlab_odometry_t above = make(cfg_with(BOTLAB_ODOMETRY_EXACT_ARC));
    ASSERT_EQ(botlab_odometry_step_increments(&below, 2.0f, 0.99e-6f), BOTLAB_OK);
    ASSERT_EQ(botlab_odometry_step_increments(&above, 2.0f, 1.01e-6f), BOTLAB_OK);
    EXPECT_NEAR(below.pose.x_m, above.pose.x_m, 1e-7);
    // y = 2 * sin(d/2) ~ d: 0.99e-6 vs 1.01e-6
    EXPECT_NEAR(below.pose.y_m, 0.99e-6, 1e-12);
    EXPECT_NEAR(above.pose.y_m, 1.01e-6, 1e-12);
}

TEST(Odometry, SmallDthetaPrecision)
{
    // dtheta = 1e-4 over dd = 1 m from heading 1 rad.  The header's form,
    // (sin(1 + 1e-4) - sin 1) / 1e-4, cancels ~4 of float's 7 digits; the
    // result must instead match the double closed form to float precision:
    // x = 1 + (sin(1.0001) - sin 1)/1e-4 ... relative to the start (x0 = 0).
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EXACT_ARC));
    botlab_odometry_reset_to(&odo, 0.0f, 0.0f, 1.0f);
    ASSERT_EQ(botlab_odometry_step_increments(&odo, 1.0f, 1e-4f), BOTLAB_OK);
    const double d = double(1e-4f);
    const double x = (std::sin(1.0 + d) - std::sin(1.0)) / d;   // 0.540260
    const double y = -(std::cos(1.0 + d) - std::cos(1.0)) / d;  // 0.841498
    EXPECT_NEAR(odo.pose.x_m, x, 3e-7);
    EXPECT_NEAR(odo.pose.y_m, y, 3e-7);
}

TEST(Odometry, HeadingWrapsWhileUnwrappedGrows)
{
    // Three full turns in place in 600 steps of 2 pi / 200: unwrapped 6 pi,
    // wrapped back near 0 and always inside (-pi, pi].
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_MIDPOINT));
    const float dth = static_cast<float>(2.0 * kPi / 200.0);
    bool crossed = false;
    float previous = 0.0f;
    for (int i = 0; i < 600; ++i) {
        ASSERT_EQ(botlab_odometry_step_increments(&odo, 0.0f, dth), BOTLAB_OK);
        const float h = odo.pose.heading_rad;
        EXPECT_GT(h, -kPiF);
        EXPECT_LE(h, kPiF);
        if (h < previous) crossed = true;  // jumped from ~ +pi to ~ -pi
        previous = h;
        // The wrapped heading is the unwrapped one folded back.
        EXPECT_NEAR(angle_diff(h, odo.pose.heading_unwrapped_rad), 0.0, 1e-4);
    }
    EXPECT_TRUE(crossed);
    EXPECT_NEAR(odo.pose.heading_unwrapped_rad, 6.0 * kPi, 1e-4);
    EXPECT_NEAR(angle_diff(odo.pose.heading_rad, 0.0), 0.0, 1e-4);
    // Negative direction: unwrapped goes to -6 pi.
    botlab_odometry_reset(&odo);
    for (int i = 0; i < 600; ++i) {
        ASSERT_EQ(botlab_odometry_step_increments(&odo, 0.0f, -dth), BOTLAB_OK);
    }
    EXPECT_NEAR(odo.pose.heading_unwrapped_rad, -6.0 * kPi, 1e-4);
    EXPECT_NEAR(angle_diff(odo.pose.heading_rad, 0.0), 0.0, 1e-4);
}

TEST(Odometry, HeadingAfterHalfTurnIsPlusPi)
{
    // Exactly pi in one step from 0: wrapped heading is +pi, not -pi.
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EULER));
    ASSERT_EQ(botlab_odometry_step_increments(&odo, 0.0f, kPiF), BOTLAB_OK);
    EXPECT_EQ(odo.pose.heading_rad, kPiF);
    // From -pi/2, a step of -pi/2 lands on -pi, reported as +pi.
    botlab_odometry_reset_to(&odo, 0.0f, 0.0f, -0.5f * kPiF);
    ASSERT_EQ(botlab_odometry_step_increments(&odo, 0.0f, -0.5f * kPiF), BOTLAB_OK);
    EXPECT_EQ(odo.pose.heading_rad, kPiF);
    EXPECT_EQ(odo.pose.heading_unwrapped_rad, -kPiF);
}

TEST(Odometry, IntegrationUsesWrappedHeading)
{
    // After 3 turns the pose must move as from heading 0: 1 m forward -> +x.
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EULER));
    botlab_odometry_reset_to(&odo, 0.0f, 0.0f, 6.0f * kPiF);
    EXPECT_NEAR(odo.pose.heading_rad, 0.0, 1e-6);
    EXPECT_EQ(odo.pose.heading_unwrapped_rad, 6.0f * kPiF);
    ASSERT_EQ(botlab_odometry_step_increments(&odo, 1.0f, 0.0f), BOTLAB_OK);
    EXPECT_NEAR(odo.pose.x_m, 1.0, 1e-6);
    EXPECT_NEAR(odo.pose.y_m, 0.0, 1e-6);
}

TEST(Odometry, FactorsScaleTheStep)
{
    // left factor 0.5, right 1.5, base factor 2 (b = 0.3 m), arcs 0.02 / 0.02:
    // sL = 0.01, sR = 0.03;  dd = 0.02, dtheta = 0.02 / 0.3 = 0.0666667.
    // Exact arc from 0: x = dd/dth sin(dth) = 0.3 sin(0.0666667) = 0.0199852
    //                   y = dd/dth (1 - cos dth) = 0.3 (1 - cos 0.0666667) = 0.000666420
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EXACT_ARC);
    cfg.left_radius_factor = 0.5f;
    cfg.right_radius_factor = 1.5f;
    cfg.wheel_base_factor = 2.0f;
    botlab_odometry_t odo = make(cfg);
    ASSERT_EQ(botlab_odometry_step(&odo, 0.02f, 0.02f), BOTLAB_OK);
    const double dth = 0.02 / 0.3;
    EXPECT_NEAR(odo.pose.x_m, 0.3 * std::sin(dth), 1e-8);
    EXPECT_NEAR(odo.pose.y_m, 0.3 * (1.0 - std::cos(dth)), 1e-8);
    EXPECT_NEAR(odo.pose.heading_rad, dth, 1e-7);
    EXPECT_NEAR(odo.last_distance_m, 0.02, 1e-9);
    EXPECT_NEAR(odo.last_dtheta_rad, dth, 1e-7);
}

// step_increments() on its own: n equal increments (dd, dtheta) from the origin,
// against closed-form sums computed in double, independent of the integrators'
// code.  With phi = dtheta and k = 0 .. n-1:
//   EULER      x = dd sum cos(k phi)         = dd sin(n phi/2) cos((n-1) phi/2) / sin(phi/2)
//   MIDPOINT   x = dd sum cos((k+1/2) phi)   = dd sin(n phi/2) cos(n phi/2) / sin(phi/2)
//   EXACT_ARC  the circle of radius R = dd/phi: x = R sin(n phi), y = R (1 - cos(n phi))
// (y likewise with sin for cos).  Float accumulation over 40 steps of 0.02 m:
// about 1e-6 m; bound 2e-5 m.
TEST(Odometry, StepIncrementsFollowTheClosedFormSums)
{
    const int n = 40;
    const double dd = 0.02, phi = 0.05;
    const double half = std::sin(n * phi / 2.0) / std::sin(phi / 2.0);
    struct {
        botlab_odometry_integrator_t integrator;
        double x, y;
    } expected[] = {
        {BOTLAB_ODOMETRY_EULER, dd * half * std::cos((n - 1) * phi / 2.0), dd * half * std::sin((n - 1) * phi / 2.0)},
        {BOTLAB_ODOMETRY_MIDPOINT, dd * half * std::cos(n * phi / 2.0), dd * half * std::sin(n * phi / 2.0)},
        {BOTLAB_ODOMETRY_EXACT_ARC, dd / phi * std::sin(n * phi), dd / phi * (1.0 - std::cos(n * phi))},
    };
    for (const auto &e : expected) {
        // factors != 1 must not touch increments given directly (they apply to arcs only)
        botlab_odometry_config_t cfg = cfg_with(e.integrator);
        cfg.left_radius_factor = 1.02f;
        cfg.right_radius_factor = 0.97f;
        cfg.wheel_base_factor = 1.05f;
        botlab_odometry_t odo = make(cfg);
        for (int k = 0; k < n; ++k) {
            ASSERT_EQ(botlab_odometry_step_increments(&odo, static_cast<float>(dd), static_cast<float>(phi)),
                      BOTLAB_OK);
        }
        EXPECT_NEAR(odo.pose.x_m, e.x, 2e-5) << e.integrator;
        EXPECT_NEAR(odo.pose.y_m, e.y, 2e-5) << e.integrator;
        EXPECT_NEAR(odo.pose.heading_unwrapped_rad, n * phi, 1e-5) << e.integrator;
        EXPECT_NEAR(odo.pose.heading_rad, n * phi, 1e-5) << e.integrator;  // 2 rad: no wrap
    }
    // The three differ by more than the bound, so each integrator is told apart:
    // Euler lags the circle, the midpoint rule sits on its chord polygon.
    EXPECT_GT(std::hypot(expected[0].x - expected[2].x, expected[0].y - expected[2].y), 1e-3);
    EXPECT_GT(std::hypot(expected[1].x - expected[2].x, expected[1].y - expected[2].y), 5e-5);
}

// step() with correction factors against the increments written out in double
// from the header's equations (not from botlab_odometry_increments()):
//   sL = fL aL, sR = fR aR, b = fb b0, dd = (sR + sL)/2, dtheta = (sR - sL)/b,
// then the exact-arc pose of each step, accumulated in double.
TEST(Odometry, StepWithFactorsMatchesIncrementsWrittenOut)
{
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EXACT_ARC);
    cfg.left_radius_factor = 1.02f;
    cfg.right_radius_factor = 0.97f;
    cfg.wheel_base_factor = 1.05f;
    const double fl = 1.02, fr = 0.97, b = 1.05 * 0.15;
    const double arcs[][2] = {{0.010, 0.012}, {0.011, 0.009}, {-0.005, 0.006},
                              {0.020, 0.020}, {0.0, 0.0}, {-0.01, -0.013}};
    botlab_odometry_t odo = make(cfg);
    double x = 0.0, y = 0.0, th = 0.0;
    for (const auto &arc : arcs) {
        ASSERT_EQ(botlab_odometry_step(&odo, static_cast<float>(arc[0]), static_cast<float>(arc[1])), BOTLAB_OK);
        const double sl = fl * arc[0], sr = fr * arc[1];
        const double dd = (sr + sl) / 2.0, dth = (sr - sl) / b;
        if (std::fabs(dth) < 1e-9) {
            x += dd * std::cos(th);
            y += dd * std::sin(th);
        } else {
            x += dd / dth * (std::sin(th + dth) - std::sin(th));
            y -= dd / dth * (std::cos(th + dth) - std::cos(th));
        }
        th += dth;
        EXPECT_NEAR(odo.last_distance_m, dd, 1e-7);
        EXPECT_NEAR(odo.last_dtheta_rad, dth, 1e-6);
        EXPECT_NEAR(odo.pose.x_m, x, 1e-6);
        EXPECT_NEAR(odo.pose.y_m, y, 1e-6);
        EXPECT_NEAR(odo.pose.heading_unwrapped_rad, th, 1e-6);
    }
    EXPECT_GT(std::fabs(x), 0.01);  // it did move
}

// ---- degenerate input ------------------------------------------------------------

TEST(Odometry, NonFiniteArcLeavesPoseUnchanged)
{
    for (botlab_odometry_integrator_t integrator : kAll) {
        botlab_odometry_t odo = make(cfg_with(integrator));
        ASSERT_EQ(botlab_odometry_step(&odo, 0.01f, 0.012f), BOTLAB_OK);
        const botlab_odometry_t before = odo;
        for (float bad : {kNan, kInf, -kInf}) {
            EXPECT_EQ(botlab_odometry_step(&odo, bad, 0.01f), BOTLAB_ERR_NONFINITE);
            EXPECT_EQ(botlab_odometry_step(&odo, 0.01f, bad), BOTLAB_ERR_NONFINITE);
            EXPECT_EQ(std::memcmp(&odo, &before, sizeof odo), 0) << integrator;
        }
    }
}

TEST(Odometry, NonFiniteIncrementLeavesPoseUnchanged)
{
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EXACT_ARC));
    ASSERT_EQ(botlab_odometry_step(&odo, 0.01f, 0.012f), BOTLAB_OK);
    const botlab_odometry_t before = odo;
    for (float bad : {kNan, kInf, -kInf}) {
        EXPECT_EQ(botlab_odometry_step_increments(&odo, bad, 0.0f), BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(botlab_odometry_step_increments(&odo, 0.01f, bad), BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(std::memcmp(&odo, &before, sizeof odo), 0);
    }
}

TEST(Odometry, OverflowLeavesPoseUnchanged)
{
    // Two steps of 3e38 m: the second would make x = 6e38 > FLT_MAX.
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EULER));
    ASSERT_EQ(botlab_odometry_step_increments(&odo, 3e38f, 0.0f), BOTLAB_OK);
    const botlab_odometry_t before = odo;
    EXPECT_EQ(botlab_odometry_step_increments(&odo, 3e38f, 0.0f), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(std::memcmp(&odo, &before, sizeof odo), 0);
    // Finite arcs whose dtheta overflows: (3e38 + 3e38) / 0.15 = inf.
    botlab_odometry_t odo2 = make(cfg_with(BOTLAB_ODOMETRY_EULER));
    EXPECT_EQ(botlab_odometry_step(&odo2, -3e38f, 3e38f), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(odo2.pose.x_m, 0.0f);
    EXPECT_EQ(odo2.pose.heading_unwrapped_rad, 0.0f);
}

TEST(Odometry, OverflowOfYAloneLeavesPoseUnchanged)
{
    // The same along +y (heading pi/2: cos is -4.4e-8, so x stays finite):
    // only y overflows, and the step must still be refused.
    for (botlab_odometry_integrator_t integrator : kAll) {
        botlab_odometry_t odo = make(cfg_with(integrator));
        botlab_odometry_reset_to(&odo, 0.0f, 3e38f, kPiF / 2.0f);
        const botlab_odometry_t before = odo;
        EXPECT_EQ(botlab_odometry_step_increments(&odo, 3e38f, 0.0f), BOTLAB_ERR_NONFINITE) << integrator;
        EXPECT_EQ(std::memcmp(&odo, &before, sizeof odo), 0) << integrator;
    }
}

TEST(Odometry, NullPointers)
{
    const botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EULER);
    botlab_odometry_t odo{};
    EXPECT_EQ(botlab_odometry_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_odometry_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_odometry_init(&odo, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_odometry_step(nullptr, 0.0f, 0.0f), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_odometry_step_increments(nullptr, 0.0f, 0.0f), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_odometry_pose(nullptr), nullptr);
}

// ---- reset ---------------------------------------------------------------------------

TEST(Odometry, ResetReturnsToOrigin)
{
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_MIDPOINT));
    for (int i = 0; i < 5; ++i) {
        ASSERT_EQ(botlab_odometry_step(&odo, 0.01f, 0.02f), BOTLAB_OK);
    }
    botlab_odometry_reset(&odo);
    const botlab_pose_t *p = botlab_odometry_pose(&odo);
    EXPECT_EQ(p->x_m, 0.0f);
    EXPECT_EQ(p->y_m, 0.0f);
    EXPECT_EQ(p->heading_rad, 0.0f);
    EXPECT_EQ(p->heading_unwrapped_rad, 0.0f);
    EXPECT_EQ(odo.last_distance_m, 0.0f);
    EXPECT_EQ(odo.last_dtheta_rad, 0.0f);
    // Config kept: b = 0.15, so arcs -0.0075 / +0.0075 turn by 0.1 rad.
    ASSERT_EQ(botlab_odometry_step(&odo, -0.0075f, 0.0075f), BOTLAB_OK);
    EXPECT_NEAR(p->heading_rad, 0.1, 1e-6);
}

TEST(Odometry, ResetToSetsPose)
{
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EXACT_ARC));
    botlab_odometry_reset_to(&odo, 1.0f, 2.0f, 4.0f);
    const botlab_pose_t *p = botlab_odometry_pose(&odo);
    EXPECT_EQ(p->x_m, 1.0f);
    EXPECT_EQ(p->y_m, 2.0f);
    // 4 rad > pi: reported as 4 - 2 pi = -2.283185; unwrapped keeps 4.
    EXPECT_NEAR(p->heading_rad, 4.0 - 2.0 * kPi, 1e-6);
    EXPECT_EQ(p->heading_unwrapped_rad, 4.0f);
    // Then 0.5 m straight along 4 rad: (1 + 0.5 cos 4, 2 + 0.5 sin 4)
    ASSERT_EQ(botlab_odometry_step(&odo, 0.5f, 0.5f), BOTLAB_OK);
    EXPECT_NEAR(p->x_m, 1.0 + 0.5 * std::cos(4.0), 1e-6);
    EXPECT_NEAR(p->y_m, 2.0 + 0.5 * std::sin(4.0), 1e-6);
}

TEST(Odometry, ResetToNonFiniteIsIgnored)
{
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EXACT_ARC));
    botlab_odometry_reset_to(&odo, 1.0f, 2.0f, 0.5f);
    const botlab_odometry_t before = odo;
    botlab_odometry_reset_to(&odo, kNan, 0.0f, 0.0f);
    botlab_odometry_reset_to(&odo, 0.0f, kInf, 0.0f);
    botlab_odometry_reset_to(&odo, 0.0f, 0.0f, kNan);
    EXPECT_EQ(std::memcmp(&odo, &before, sizeof odo), 0);
}

// ---- configuration ----------------------------------------------------------------------

TEST(Odometry, ValidConfigHasNoField)
{
    for (botlab_odometry_integrator_t integrator : kAll) {
        const botlab_odometry_config_t cfg = cfg_with(integrator);
        const botlab_test::Refusal r = botlab_test::refusal(botlab_odometry_validate, cfg);
        EXPECT_EQ(r.status, BOTLAB_OK);
        EXPECT_EQ(r.path, "");
    }
}

TEST(Odometry, DefaultIsTheTablesAndValid)
{
    const botlab_odometry_config_t d = botlab_odometry_default_config();
    const botlab_odometry_config_t nominal = cfg_with(BOTLAB_ODOMETRY_MIDPOINT);
    EXPECT_EQ(d.wheel_base_m, nominal.wheel_base_m);
    EXPECT_EQ(d.left_radius_factor, 1.0f);
    EXPECT_EQ(d.right_radius_factor, 1.0f);
    EXPECT_EQ(d.wheel_base_factor, 1.0f);
    EXPECT_EQ(d.integrator, BOTLAB_ODOMETRY_MIDPOINT);
    EXPECT_EQ(botlab_odometry_validate(&d, nullptr), BOTLAB_OK);
}

TEST(Odometry, InvalidWheelBase)
{
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EULER);
    cfg.wheel_base_m = 0.0f;
    expect_invalid(cfg, BOTLAB_ERR_BASE, "wheel_base_m");
    cfg.wheel_base_m = -0.15f;
    expect_invalid(cfg, BOTLAB_ERR_BASE, "wheel_base_m");
}

TEST(Odometry, NonFiniteWheelBase)
{
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EULER);
    cfg.wheel_base_m = kNan;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "wheel_base_m");
    cfg.wheel_base_m = kInf;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "wheel_base_m");
}

TEST(Odometry, InvalidLeftRadiusFactor)
{
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EULER);
    cfg.left_radius_factor = 0.0f;
    expect_invalid(cfg, BOTLAB_ERR_FACTOR, "left_radius_factor");
    cfg.left_radius_factor = -1.0f;
    expect_invalid(cfg, BOTLAB_ERR_FACTOR, "left_radius_factor");
    cfg.left_radius_factor = kNan;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "left_radius_factor");
}

TEST(Odometry, InvalidRightRadiusFactor)
{
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EULER);
    cfg.right_radius_factor = 0.0f;
    expect_invalid(cfg, BOTLAB_ERR_FACTOR, "right_radius_factor");
    cfg.right_radius_factor = -1.0f;
    expect_invalid(cfg, BOTLAB_ERR_FACTOR, "right_radius_factor");
    cfg.right_radius_factor = kInf;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "right_radius_factor");
}

TEST(Odometry, InvalidWheelBaseFactor)
{
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EULER);
    cfg.wheel_base_factor = 0.0f;
    expect_invalid(cfg, BOTLAB_ERR_FACTOR, "wheel_base_factor");
    cfg.wheel_base_factor = -1.0f;
    expect_invalid(cfg, BOTLAB_ERR_FACTOR, "wheel_base_factor");
    cfg.wheel_base_factor = kNan;
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "wheel_base_factor");
}

TEST(Odometry, EffectiveBaseOverflowOrUnderflow)
{
    // Each factor valid, the product b = factor * base is not.
    botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EULER, 1e30f);
    cfg.wheel_base_factor = 1e30f;  // 1e60 overflows float
    expect_invalid(cfg, BOTLAB_ERR_NONFINITE, "wheel_base_factor");
    cfg = cfg_with(BOTLAB_ODOMETRY_EULER, 1e-30f);
    cfg.wheel_base_factor = 1e-30f;  // 1e-60 underflows to 0
    expect_invalid(cfg, BOTLAB_ERR_BASE, "wheel_base_factor");
}

TEST(Odometry, UnknownIntegrator)
{
    for (int mode : {3, -1, 100}) {
        botlab_odometry_config_t cfg = cfg_with(BOTLAB_ODOMETRY_EULER);
        cfg.integrator = static_cast<botlab_odometry_integrator_t>(mode);
        expect_invalid(cfg, BOTLAB_ERR_MODE, "integrator");
    }
}

TEST(Odometry, FailedInitLeavesStateUntouched)
{
    botlab_odometry_t odo = make(cfg_with(BOTLAB_ODOMETRY_EULER));
    ASSERT_EQ(botlab_odometry_step(&odo, 0.01f, 0.02f), BOTLAB_OK);
    const botlab_odometry_t before = odo;
    botlab_odometry_config_t bad = cfg_with(BOTLAB_ODOMETRY_EULER);
    bad.wheel_base_m = 0.0f;
    EXPECT_EQ(botlab_odometry_init(&odo, &bad), BOTLAB_ERR_BASE);
    EXPECT_EQ(std::memcmp(&odo, &before, sizeof odo), 0);
}
