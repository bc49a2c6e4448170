// Tests of the drive controller (core/include/botlab/drive.h).
//
// Every expected value is worked out by hand from the header's equations and
// the MBot #105 calibration lines of the report (botlab_test.hpp):
//   left  forward duty = 1.449  v + 0.0922,  reverse duty = 1.5149 v - 0.0924
//   right forward duty = 1.5339 v + 0.1102,  reverse duty = 1.5583 v - 0.0975
// with wheel base b = 0.15 m and dt = 0.02 s (50 Hz).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "botlab/drive.h"
#include "botlab_test.hpp"

namespace {

using botlab_test::kInf;
using botlab_test::kNaN;
using botlab_test::kMbot105LeftForwardIntercept;
using botlab_test::kMbot105LeftForwardSlope;
using botlab_test::kMbot105LeftReverseIntercept;
using botlab_test::kMbot105LeftReverseSlope;
using botlab_test::kMbot105RightForwardIntercept;
using botlab_test::kMbot105RightForwardSlope;
using botlab_test::kMbot105RightReverseIntercept;
using botlab_test::kMbot105RightReverseSlope;

constexpr float kDt = 0.02f;
constexpr float kBase = 0.15f;
constexpr float kHalfBase = 0.075f;

// The calibration lines, as plain functions (independent of wheel_calibration.c).
float line(float v, float fwd_slope, float fwd_intercept, float rev_slope, float rev_intercept)
{
    return v > 0 ? fwd_slope * v + fwd_intercept : (v < 0 ? rev_slope * v + rev_intercept : 0.0f);
}
float left_line(float v)
{
    return line(v, kMbot105LeftForwardSlope, kMbot105LeftForwardIntercept, kMbot105LeftReverseSlope,
                kMbot105LeftReverseIntercept);
}
float right_line(float v)
{
    return line(v, kMbot105RightForwardSlope, kMbot105RightForwardIntercept, kMbot105RightReverseSlope,
                kMbot105RightReverseIntercept);
}
// Inverse of the lines: the steady-state speed a duty gives (0 in the deadband).
float inverse(float d, float fwd_slope, float fwd_intercept, float rev_slope, float rev_intercept)
{
    return d > fwd_intercept ? (d - fwd_intercept) / fwd_slope
                             : (d < rev_intercept ? (d - rev_intercept) / rev_slope : 0.0f);
}
float left_inverse(float d)
{
    return inverse(d, kMbot105LeftForwardSlope, kMbot105LeftForwardIntercept, kMbot105LeftReverseSlope,
                   kMbot105LeftReverseIntercept);
}
float right_inverse(float d)
{
    return inverse(d, kMbot105RightForwardSlope, kMbot105RightForwardIntercept, kMbot105RightReverseSlope,
                   kMbot105RightReverseIntercept);
}

// Max speed at |duty| = 1, smallest of the four: right reverse,
// (1 - 0.0975) / 1.5583 = 0.579157 m/s (left fwd 0.62650, left rev 0.59911,
// right fwd 0.58009).
const float kMaxSpeed = (1.0f + kMbot105RightReverseIntercept) / kMbot105RightReverseSlope;

botlab_drive_config_t make_config(botlab_gains_preset_t preset = BOTLAB_GAINS_WHEEL_PID)
{
    botlab_drive_config_t c{};
    c.dt_s = kDt;
    c.wheel_base_m = kBase;
    c.left_calibration = botlab_test::mbot105_left_lines();
    c.right_calibration = botlab_test::mbot105_right_lines();
    c.gains = botlab_drive_preset_gains(preset);
    c.wheel_feedforward = false;
    c.max_accel_m_s2 = 0.0f;
    c.max_angular_accel_rad_s2 = 0.0f;
    c.max_wheel_speed_m_s = 0.0f;
    c.command_timeout_s = 0.0f;
    return c;
}

botlab_drive_command_t pwm(float left, float right)
{
    botlab_drive_command_t c{};
    c.mode = BOTLAB_DRIVE_PWM;
    c.duty_left = left;
    c.duty_right = right;
    return c;
}

botlab_drive_command_t body(botlab_drive_mode_t mode, float v, float w)
{
    botlab_drive_command_t c{};
    c.mode = mode;
    c.kind = BOTLAB_SETPOINT_BODY;
    c.vx_m_s = v;
    c.wz_rad_s = w;
    return c;
}

botlab_drive_command_t wheels(botlab_drive_mode_t mode, float left, float right)
{
    botlab_drive_command_t c{};
    c.mode = mode;
    c.kind = BOTLAB_SETPOINT_WHEELS;
    c.left_m_s = left;
    c.right_m_s = right;
    return c;
}

class DriveTest : public ::testing::Test {
protected:
    void init(const botlab_drive_config_t &cfg) { ASSERT_EQ(botlab_drive_init(&drive, &cfg), BOTLAB_OK); }
    void command(const botlab_drive_command_t &c) { ASSERT_EQ(botlab_drive_command(&drive, &c), BOTLAB_OK); }
    botlab_drive_output_t step(float left, float right)
    {
        botlab_drive_output_t out{};
        EXPECT_EQ(botlab_drive_step(&drive, left, right, &out), BOTLAB_OK);
        return out;
    }
    botlab_drive_t drive{};
};

// A tiny first-order wheel: the speed relaxes towards the calibration line's
// steady state for the applied duty, time constant tau.
struct Wheel {
    float (*inverse)(float);
    float tau_s;
    float speed_m_s = 0.0f;
    void apply(float duty) { speed_m_s += kDt / tau_s * (inverse(duty) - speed_m_s); }
};

// ------------------------------------------------------------------ presets

TEST(DrivePresets, WheelPidEqualsReportTable1)
{
    const botlab_drive_gains_t g = botlab_drive_preset_gains(BOTLAB_GAINS_WHEEL_PID);
    for (const botlab_drive_loop_gains_t *w : {&g.left_wheel, &g.right_wheel}) {
        EXPECT_FLOAT_EQ(w->kp, 1.2f);
        EXPECT_FLOAT_EQ(w->ki, 0.4f);
        EXPECT_FLOAT_EQ(w->kd, 0.001f);
        EXPECT_FLOAT_EQ(w->d_cutoff_hz, 20.0f);
        EXPECT_GT(w->integral_limit, 0.0f);
    }
    // Frame loops unused in this mode: all zero.
    for (const botlab_drive_loop_gains_t *f : {&g.forward, &g.turn}) {
        EXPECT_EQ(f->kp, 0.0f);
        EXPECT_EQ(f->ki, 0.0f);
        EXPECT_EQ(f->kd, 0.0f);
        EXPECT_EQ(f->d_cutoff_hz, 0.0f);
        EXPECT_EQ(f->integral_limit, 0.0f);
    }
}

TEST(DrivePresets, FrameSimpleEqualsReportTable3)
{
    const botlab_drive_gains_t g = botlab_drive_preset_gains(BOTLAB_GAINS_FRAME_SIMPLE);
    for (const botlab_drive_loop_gains_t *w : {&g.left_wheel, &g.right_wheel}) {
        EXPECT_FLOAT_EQ(w->kp, 1.8f);
        EXPECT_FLOAT_EQ(w->ki, 0.4f);
        EXPECT_FLOAT_EQ(w->kd, 0.001f);
        EXPECT_FLOAT_EQ(w->d_cutoff_hz, 20.0f);
    }
    EXPECT_FLOAT_EQ(g.forward.kp, 0.9f);
    EXPECT_FLOAT_EQ(g.forward.ki, 0.05f);
    EXPECT_FLOAT_EQ(g.forward.kd, 0.0f);
    EXPECT_FLOAT_EQ(g.forward.d_cutoff_hz, 20.0f);
    EXPECT_FLOAT_EQ(g.turn.kp, 0.3f);
    EXPECT_FLOAT_EQ(g.turn.ki, 0.0f);
    EXPECT_FLOAT_EQ(g.turn.kd, 0.0f);
    EXPECT_FLOAT_EQ(g.turn.d_cutoff_hz, 20.0f);
    // No integral saturation in the simple controller: a big limit everywhere.
    for (const botlab_drive_loop_gains_t *l : {&g.left_wheel, &g.right_wheel, &g.forward, &g.turn}) {
        EXPECT_GE(l->integral_limit, 10.0f);
    }
}

TEST(DrivePresets, FrameAdvancedEqualsReportTable4)
{
    const botlab_drive_gains_t g = botlab_drive_preset_gains(BOTLAB_GAINS_FRAME_ADVANCED);
    for (const botlab_drive_loop_gains_t *w : {&g.left_wheel, &g.right_wheel}) {
        EXPECT_FLOAT_EQ(w->kp, 1.2f);
        EXPECT_FLOAT_EQ(w->ki, 0.4f);
        EXPECT_FLOAT_EQ(w->kd, 0.001f);
        EXPECT_FLOAT_EQ(w->d_cutoff_hz, 20.0f);
        EXPECT_FLOAT_EQ(w->integral_limit, 0.2f);
    }
    EXPECT_FLOAT_EQ(g.forward.kp, 1.1f);
    EXPECT_FLOAT_EQ(g.forward.ki, 0.05f);
    EXPECT_FLOAT_EQ(g.forward.kd, 0.0f);
    EXPECT_FLOAT_EQ(g.forward.d_cutoff_hz, 20.0f);
    EXPECT_FLOAT_EQ(g.forward.integral_limit, 0.1f);
    EXPECT_FLOAT_EQ(g.turn.kp, 0.26f);
    EXPECT_FLOAT_EQ(g.turn.ki, 0.0f);
    EXPECT_FLOAT_EQ(g.turn.kd, 0.0f);
    EXPECT_FLOAT_EQ(g.turn.d_cutoff_hz, 20.0f);
    EXPECT_FLOAT_EQ(g.turn.integral_limit, 0.5f);
}

TEST(DrivePresets, UnknownPresetIsAllZero)
{
    const botlab_drive_gains_t g = botlab_drive_preset_gains(BOTLAB_GAINS_PRESET_COUNT);
    EXPECT_EQ(g.left_wheel.kp, 0.0f);
    EXPECT_EQ(g.right_wheel.ki, 0.0f);
    EXPECT_EQ(g.forward.kp, 0.0f);
    EXPECT_EQ(g.turn.kp, 0.0f);
}

TEST(DrivePresets, EveryPresetPassesValidation)
{
    for (int p = 0; p < BOTLAB_GAINS_PRESET_COUNT; ++p) {
        const botlab_drive_config_t cfg = make_config(static_cast<botlab_gains_preset_t>(p));
        EXPECT_EQ(botlab_drive_validate(&cfg, nullptr), BOTLAB_OK) << "preset " << p;
    }
}

// --------------------------------------------------------- init / limits

TEST_F(DriveTest, MaxWheelSpeedFromCalibrationIsSmallestOfFour)
{
    init(make_config());
    // (1 - 0.0975) / 1.5583, the right wheel in reverse.
    EXPECT_NEAR(drive.max_wheel_speed_m_s, 0.5791568f, 1e-6f);
}

TEST_F(DriveTest, MaxWheelSpeedFromConfigWhenGiven)
{
    botlab_drive_config_t cfg = make_config();
    cfg.max_wheel_speed_m_s = 0.4f;
    init(cfg);
    EXPECT_FLOAT_EQ(drive.max_wheel_speed_m_s, 0.4f);
}

TEST_F(DriveTest, LoopPidsAreConfiguredAsTheHeaderSays)
{
    init(make_config(BOTLAB_GAINS_FRAME_ADVANCED));
    const float m = kMaxSpeed;
    for (const botlab_pid_t *p : {&drive.left_pid, &drive.right_pid}) {
        EXPECT_FLOAT_EQ(p->cfg.out_min, -1.0f);
        EXPECT_FLOAT_EQ(p->cfg.out_max, 1.0f);
        EXPECT_FLOAT_EQ(p->cfg.integral_min, -0.2f);
        EXPECT_FLOAT_EQ(p->cfg.integral_max, 0.2f);
        EXPECT_FLOAT_EQ(p->cfg.kp, 1.2f);
        EXPECT_FLOAT_EQ(p->cfg.d_cutoff_hz, 20.0f);
        EXPECT_FLOAT_EQ(p->cfg.dt_s, kDt);
        EXPECT_EQ(p->cfg.antiwindup, BOTLAB_PID_ANTIWINDUP_CLAMP);
        EXPECT_EQ(p->cfg.derivative, BOTLAB_PID_DERIVATIVE_ON_MEASUREMENT);
    }
    // Forward: +-2 m = +-1.158 m/s; turn: +-4 m / b = +-15.44 rad/s.
    EXPECT_NEAR(drive.forward_pid.cfg.out_max, 2.0f * m, 1e-5f);
    EXPECT_NEAR(drive.forward_pid.cfg.out_min, -2.0f * m, 1e-5f);
    EXPECT_NEAR(drive.turn_pid.cfg.out_max, 4.0f * m / kBase, 1e-4f);
    EXPECT_NEAR(drive.turn_pid.cfg.out_min, -4.0f * m / kBase, 1e-4f);
    EXPECT_FLOAT_EQ(drive.forward_pid.cfg.integral_max, 0.1f);
    EXPECT_FLOAT_EQ(drive.turn_pid.cfg.integral_max, 0.5f);
    EXPECT_EQ(drive.turn_pid.cfg.antiwindup, BOTLAB_PID_ANTIWINDUP_CLAMP);
}

// A loop's tracking time > 0 selects back-calculation anti-windup with that
// Tt (pid.h).  Saturated first step of the left wheel, e = 0.5 - (-1) = 1.5,
// no feed-forward, D = 0 on a first step:
//   I = Ki e dt = 0.4 * 1.5 * 0.02 = 0.012;  u = 1.2 * 1.5 + 0.012 = 1.812;
//   out = 1;  back-calculation: I += dt / Tt (out - u) = 0.012 + 0.2 (1 - 1.812)
//   = -0.1504 with Tt = 0.1 s; CLAMP (Tt = 0) keeps I = 0.012.
TEST_F(DriveTest, TrackingTimeSelectsBackCalculation)
{
    botlab_drive_config_t cfg = make_config(BOTLAB_GAINS_WHEEL_PID);
    cfg.gains.left_wheel.tracking_time_s = 0.1f;
    init(cfg);
    EXPECT_EQ(drive.left_pid.cfg.antiwindup, BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION);
    EXPECT_FLOAT_EQ(drive.left_pid.tracking_time_s, 0.1f);
    EXPECT_EQ(drive.right_pid.cfg.antiwindup, BOTLAB_PID_ANTIWINDUP_CLAMP);
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.5f, 0.5f));
    const botlab_drive_output_t out = step(-1.0f, -1.0f);
    EXPECT_EQ(out.duty_left, 1.0f);
    EXPECT_NEAR(botlab_pid_integral(&drive.left_pid), 0.012f + 0.2f * (1.0f - 1.812f), 1e-6f);
    EXPECT_NEAR(botlab_pid_integral(&drive.right_pid), 0.012f, 1e-7f);
}

TEST(DrivePresets, ReportLoopsUseClampAntiWindup)
{
    for (int p = 0; p < BOTLAB_GAINS_PRESET_COUNT; ++p) {
        const botlab_drive_gains_t g = botlab_drive_preset_gains(static_cast<botlab_gains_preset_t>(p));
        for (const botlab_drive_loop_gains_t *l : {&g.left_wheel, &g.right_wheel, &g.forward, &g.turn}) {
            EXPECT_EQ(l->tracking_time_s, 0.0f);
        }
    }
}

// ------------------------------------------------------------------- PWM

TEST_F(DriveTest, NoCommandGivesZeroDuty)
{
    init(make_config());
    const botlab_drive_output_t out = step(0.3f, 0.3f);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(out.duty_right, 0.0f);
    EXPECT_FALSE(out.timed_out);
}

TEST_F(DriveTest, PwmPassesDutiesThrough)
{
    init(make_config());
    command(pwm(0.3f, -0.7f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    EXPECT_FLOAT_EQ(out.duty_left, 0.3f);
    EXPECT_FLOAT_EQ(out.duty_right, -0.7f);
}

TEST_F(DriveTest, PwmClampsToUnitRange)
{
    init(make_config());
    command(pwm(1.5f, -2.0f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    EXPECT_EQ(out.duty_left, 1.0f);
    EXPECT_EQ(out.duty_right, -1.0f);
}

TEST_F(DriveTest, MeasuredBodyVelocityIsForwardKinematics)
{
    init(make_config());
    command(pwm(0.0f, 0.0f));
    // v = (0.3 + 0.1) / 2 = 0.2,  w = (0.3 - 0.1) / 0.15 = 1.3333.
    const botlab_drive_output_t out = step(0.1f, 0.3f);
    EXPECT_NEAR(out.v_m_s, 0.2f, 1e-6f);
    EXPECT_NEAR(out.w_rad_s, 0.2f / 0.15f, 1e-5f);
}

// ------------------------------------------------------------- open loop

TEST_F(DriveTest, OpenLoopWheelSetpointsGiveTheLineDuty)
{
    init(make_config());
    command(wheels(BOTLAB_DRIVE_OPEN_LOOP, 0.3f, -0.2f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    // left: 1.449 * 0.3 + 0.0922 = 0.5269; right: 1.5583 * -0.2 - 0.0975 = -0.40916.
    EXPECT_NEAR(out.duty_left, 0.5269f, 1e-5f);
    EXPECT_NEAR(out.duty_right, -0.40916f, 1e-5f);
    EXPECT_NEAR(out.setpoint_left_m_s, 0.3f, 1e-6f);
    EXPECT_NEAR(out.setpoint_right_m_s, -0.2f, 1e-6f);
}

TEST_F(DriveTest, OpenLoopBodySetpointGoesThroughInverseKinematics)
{
    init(make_config());
    command(body(BOTLAB_DRIVE_OPEN_LOOP, 0.3f, 1.0f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    // IK: left 0.3 - 1 * 0.075 = 0.225, right 0.3 + 0.075 = 0.375 (both < 0.579).
    EXPECT_NEAR(out.setpoint_left_m_s, 0.225f, 1e-6f);
    EXPECT_NEAR(out.setpoint_right_m_s, 0.375f, 1e-6f);
    // 1.449 * 0.225 + 0.0922 = 0.418225;  1.5339 * 0.375 + 0.1102 = 0.6854125.
    EXPECT_NEAR(out.duty_left, 0.418225f, 1e-5f);
    EXPECT_NEAR(out.duty_right, 0.6854125f, 1e-5f);
    EXPECT_NEAR(out.v_target_m_s, 0.3f, 1e-6f);
    EXPECT_NEAR(out.w_target_rad_s, 1.0f, 1e-6f);
}

TEST_F(DriveTest, OpenLoopZeroSetpointIsZeroDuty)
{
    init(make_config());
    command(body(BOTLAB_DRIVE_OPEN_LOOP, 0.0f, 0.0f));
    const botlab_drive_output_t out = step(0.2f, 0.2f);  // measured speed is ignored
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(out.duty_right, 0.0f);
}

// ------------------------------------------------------------- wheel PID

TEST_F(DriveTest, WheelPidFirstStepWithoutFeedForward)
{
    init(make_config(BOTLAB_GAINS_WHEEL_PID));
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.2f));
    const botlab_drive_output_t out = step(0.1f, 0.25f);
    // e = (0.2, -0.05); no D on the first step:
    // left  1.2 * 0.2   + 0.4 * 0.2   * 0.02 =  0.24  + 0.0016 =  0.2416
    // right 1.2 * -0.05 + 0.4 * -0.05 * 0.02 = -0.06  - 0.0004 = -0.0604
    EXPECT_NEAR(out.duty_left, 0.2416f, 1e-5f);
    EXPECT_NEAR(out.duty_right, -0.0604f, 1e-5f);
}

TEST_F(DriveTest, WheelPidFirstStepWithFeedForward)
{
    botlab_drive_config_t cfg = make_config(BOTLAB_GAINS_WHEEL_PID);
    cfg.wheel_feedforward = true;
    init(cfg);
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.2f));
    const botlab_drive_output_t out = step(0.1f, 0.25f);
    // ff left 1.449 * 0.3 + 0.0922 = 0.5269, right 1.5339 * 0.2 + 0.1102 = 0.41698;
    // plus the PID terms of the previous test.
    EXPECT_NEAR(out.duty_left, 0.5269f + 0.2416f, 1e-5f);
    EXPECT_NEAR(out.duty_right, 0.41698f - 0.0604f, 1e-5f);
}

TEST_F(DriveTest, WheelPidIntegratesAcrossTicksOfOneCommand)
{
    init(make_config(BOTLAB_GAINS_WHEEL_PID));
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.3f));
    botlab_drive_output_t out{};
    for (int k = 1; k <= 10; ++k) {
        out = step(0.2f, 0.2f);  // constant measurement: the D term stays 0
    }
    // e = 0.1 each tick: 1.2 * 0.1 + 10 * 0.4 * 0.1 * 0.02 = 0.12 + 0.008.
    EXPECT_NEAR(out.duty_left, 0.128f, 1e-5f);
    // Re-sending the same mode keeps the integral: tick 11 = 0.12 + 0.0088.
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.3f));
    out = step(0.2f, 0.2f);
    EXPECT_NEAR(out.duty_left, 0.1288f, 1e-5f);
}

TEST_F(DriveTest, WheelPidSaturatesAtFullDuty)
{
    init(make_config(BOTLAB_GAINS_WHEEL_PID));
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.5f, -0.5f));
    // e = +-1.5: 1.2 * 1.5 = 1.8 > 1.
    const botlab_drive_output_t out = step(-1.0f, 1.0f);
    EXPECT_EQ(out.duty_left, 1.0f);
    EXPECT_EQ(out.duty_right, -1.0f);
}

// Closed loop against the first-order plant, 0.3 m/s on both wheels.
// Quasi-static analysis (plant tau << integral time): the wheel speed s obeys
// a s + c = duty = ff + Kp (sp - s) + I, so without feed-forward the error
// e = (a sp + c - I) / (a + Kp) decays as I -> a sp + c with time constant
// (a + Kp) / Ki = (1.449 + 1.2) / 0.4 = 6.62 s (left).  From e0 = 0.5269 /
// 2.649 = 0.199 m/s, after 2 s: e = 0.199 exp(-2 / 6.62) = 0.147 m/s (49 %).
// With the exact feed-forward the integral needs no build-up: only the plant
// lag remains and the error is gone well within 2 s.
TEST_F(DriveTest, WheelPidConvergesWithAndWithoutFeedForward)
{
    for (bool ff : {false, true}) {
        botlab_drive_config_t cfg = make_config(BOTLAB_GAINS_WHEEL_PID);
        cfg.wheel_feedforward = ff;
        init(cfg);
        command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.3f));
        Wheel left{left_inverse, 0.1f}, right{right_inverse, 0.1f};
        for (int k = 0; k < 100; ++k) {  // 2 s
            const botlab_drive_output_t out = step(left.speed_m_s, right.speed_m_s);
            left.apply(out.duty_left);
            right.apply(out.duty_right);
        }
        if (ff) {
            EXPECT_NEAR(left.speed_m_s, 0.3f, 0.003f);
            EXPECT_NEAR(right.speed_m_s, 0.3f, 0.003f);
        } else {
            EXPECT_NEAR(0.3f - left.speed_m_s, 0.147f, 0.015f);
        }
        for (int k = 0; k < 2900; ++k) {  // to 60 s = 9 integral time constants
            const botlab_drive_output_t out = step(left.speed_m_s, right.speed_m_s);
            left.apply(out.duty_left);
            right.apply(out.duty_right);
        }
        EXPECT_NEAR(left.speed_m_s, 0.3f, 0.003f) << "ff " << ff;
        EXPECT_NEAR(right.speed_m_s, 0.3f, 0.003f) << "ff " << ff;
    }
}

// ----------------------------------------------------------- frame loops

TEST_F(DriveTest, FrameSimpleFirstStep)
{
    init(make_config(BOTLAB_GAINS_FRAME_SIMPLE));
    command(body(BOTLAB_DRIVE_FRAME_SIMPLE, 0.3f, 1.0f));
    const float sl = 0.1f, sr = 0.14f;
    const botlab_drive_output_t out = step(sl, sr);
    // Measured: v = 0.12, w = 0.04 / 0.15 = 0.266667.
    const float v = 0.12f, w = 0.04f / 0.15f;
    // Forward PI (Kp 0.9, Ki 0.05), no feed-forward: e = 0.18,
    //   v_cmd = 0.9 * 0.18 + 0.05 * 0.18 * 0.02 = 0.16218.
    const float v_cmd = 0.9f * (0.3f - v) + 0.05f * (0.3f - v) * kDt;
    // Turn P (Kp 0.3): e = 0.733333, w_cmd = 0.22.
    const float w_cmd = 0.3f * (1.0f - w);
    EXPECT_NEAR(v_cmd, 0.16218f, 1e-6f);
    EXPECT_NEAR(w_cmd, 0.22f, 1e-6f);
    // IK: 0.16218 -+ 0.22 * 0.075 = 0.14568, 0.17868.
    const float spl = v_cmd - w_cmd * kHalfBase, spr = v_cmd + w_cmd * kHalfBase;
    EXPECT_NEAR(out.setpoint_left_m_s, spl, 1e-6f);
    EXPECT_NEAR(out.setpoint_right_m_s, spr, 1e-6f);
    // Wheel PI (Kp 1.8, Ki 0.4), no feed-forward, D 0 on the first step:
    //   left 1.808 * 0.04568 = 0.082589, right 1.808 * 0.03868 = 0.069933.
    EXPECT_NEAR(out.duty_left, (1.8f + 0.4f * kDt) * (spl - sl), 1e-5f);
    EXPECT_NEAR(out.duty_right, (1.8f + 0.4f * kDt) * (spr - sr), 1e-5f);
    EXPECT_NEAR(out.duty_left, 0.082589f, 1e-5f);
    EXPECT_NEAR(out.duty_right, 0.069933f, 1e-5f);
}

TEST_F(DriveTest, FrameAdvancedFirstStep)
{
    init(make_config(BOTLAB_GAINS_FRAME_ADVANCED));
    command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.1f, 0.2f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    // At rest: v = w = 0.  The forward error 0.1 m/s is outside the preset's
    // integral band (0.05 m/s), so no integral yet:
    //   v_cmd = 0.1 + 1.1 * 0.1 = 0.21;  turn: w_cmd = 0.2 + 0.26 * 0.2 = 0.252.
    const float v_cmd = 0.21f, w_cmd = 0.252f;
    // IK: left 0.21 - 0.0189 = 0.1911, right 0.2289.
    EXPECT_NEAR(out.setpoint_left_m_s, 0.1911f, 1e-6f);
    EXPECT_NEAR(out.setpoint_right_m_s, 0.2289f, 1e-6f);
    const float spl = v_cmd - w_cmd * kHalfBase, spr = v_cmd + w_cmd * kHalfBase;
    // Wheel errors (the set-points, at rest) are outside the 0.05 m/s band
    // too: duty = ff(line) + 1.2 e
    //   left  1.449 * 0.1911 + 0.0922 + 1.2 * 0.1911 = 0.5984239
    //   right 1.5339 * 0.2289 + 0.1102 + 1.2 * 0.2289 = 0.7359897
    EXPECT_NEAR(out.duty_left, left_line(spl) + 1.2f * spl, 1e-5f);
    EXPECT_NEAR(out.duty_right, right_line(spr) + 1.2f * spr, 1e-5f);
    EXPECT_NEAR(out.duty_left, 0.5984239f, 1e-5f);
    EXPECT_NEAR(out.duty_right, 0.7359897f, 1e-5f);
}

TEST_F(DriveTest, FrameAdvancedIntegratesInsideTheBand)
{
    init(make_config(BOTLAB_GAINS_FRAME_ADVANCED));
    command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.03f, 0.0f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    // Forward error 0.03 <= 0.05: v_cmd = 0.03 + 1.1 * 0.03 + 0.05 * 0.03 * 0.02
    //   = 0.06303;  the wheel errors 0.06303 > 0.05: no wheel integral, so
    //   duty_left = 1.449 * 0.06303 + 0.0922 + 1.2 * 0.06303 = 0.25916647.
    EXPECT_NEAR(out.setpoint_left_m_s, 0.06303f, 1e-6f);
    EXPECT_NEAR(out.duty_left, 0.25916647f, 1e-5f);
}

// The advanced controller against the plant: both levels' integrators and
// feed-forwards make (v, w) = (v_sp, w_sp) a fixed point (the turn loop has
// no integral, but w = w_sp + 0.26 (w_sp - w) has the root w = w_sp).
TEST_F(DriveTest, FrameAdvancedConvergesOnThePlant)
{
    init(make_config(BOTLAB_GAINS_FRAME_ADVANCED));
    command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.25f, 0.5f));
    Wheel left{left_inverse, 0.1f}, right{right_inverse, 0.1f};
    botlab_drive_output_t out{};
    for (int k = 0; k < 1500; ++k) {  // 30 s
        out = step(left.speed_m_s, right.speed_m_s);
        left.apply(out.duty_left);
        right.apply(out.duty_right);
    }
    out = step(left.speed_m_s, right.speed_m_s);
    EXPECT_NEAR(out.v_m_s, 0.25f, 0.0025f);
    EXPECT_NEAR(out.w_rad_s, 0.5f, 0.005f);
}

// The report's complaint about the simple controller: the turn loop is a
// pure P (Ki 0) with no feed-forward, feeding wheel PIs.  At the fixed point
// the wheel integrators make the wheels follow their set-points exactly, so
// w = w_cmd = 0.3 (w_sp - w), i.e. w = 0.3 / 1.3 w_sp = 0.2308 w_sp: a
// steady-state error of 77 % of the set-point.
TEST_F(DriveTest, FrameSimpleTurnKeepsTheSteadyStateErrorOfPureP)
{
    init(make_config(BOTLAB_GAINS_FRAME_SIMPLE));
    const float w_sp = 2.0f;
    command(body(BOTLAB_DRIVE_FRAME_SIMPLE, 0.0f, w_sp));
    Wheel left{left_inverse, 0.1f}, right{right_inverse, 0.1f};
    botlab_drive_output_t out{};
    for (int k = 0; k < 6000; ++k) {  // 120 s
        out = step(left.speed_m_s, right.speed_m_s);
        left.apply(out.duty_left);
        right.apply(out.duty_right);
    }
    out = step(left.speed_m_s, right.speed_m_s);
    const float w_expected = 0.3f / 1.3f * w_sp;  // 0.461538 rad/s
    EXPECT_NEAR(out.w_rad_s, w_expected, 0.01f * w_expected);
    EXPECT_NEAR(out.v_m_s, 0.0f, 1e-3f);
}

// Its forward loop converges, but slowly: with ideal wheel loops (v = v_cmd)
// v = 0.9 (v_sp - v) + I, I' = 0.05 (v_sp - v) gives an error
// e = (v_sp - I) / 1.9 decaying with time constant 1.9 / 0.05 = 38 s, from
// e0 = v_sp / 1.9.  After 10 s: e = 0.526 exp(-10 / 38) = 0.405 v_sp.  The
// real wheel PIs (no feed-forward, integral time (1.449 + 1.8) / 0.4 = 8 s)
// lag a little more, hence the tolerance.
TEST_F(DriveTest, FrameSimpleForwardConvergesSlowly)
{
    init(make_config(BOTLAB_GAINS_FRAME_SIMPLE));
    const float v_sp = 0.3f;
    command(body(BOTLAB_DRIVE_FRAME_SIMPLE, v_sp, 0.0f));
    Wheel left{left_inverse, 0.1f}, right{right_inverse, 0.1f};
    botlab_drive_output_t out{};
    for (int k = 0; k < 500; ++k) {  // 10 s
        out = step(left.speed_m_s, right.speed_m_s);
        left.apply(out.duty_left);
        right.apply(out.duty_right);
    }
    out = step(left.speed_m_s, right.speed_m_s);
    EXPECT_NEAR((v_sp - out.v_m_s) / v_sp, 0.405f, 0.06f);
}

// ------------------------------------------------------------- shaping

TEST_F(DriveTest, AccelerationLimitRaisesVByMaxAccelDtPerTick)
{
    botlab_drive_config_t cfg = make_config();
    cfg.max_accel_m_s2 = 0.5f;            // 0.5 * 0.02 = 0.01 m/s per tick
    cfg.max_angular_accel_rad_s2 = 2.0f;  // 2 * 0.02 = 0.04 rad/s per tick
    init(cfg);
    command(body(BOTLAB_DRIVE_OPEN_LOOP, 0.3f, 0.6f));
    float prev_v = 0.0f;
    for (int k = 1; k <= 40; ++k) {
        const botlab_drive_output_t out = step(0.0f, 0.0f);
        // v = min(0.01 k, 0.3): reaches 0.3 at k = 30; w = min(0.04 k, 0.6) at k = 15.
        EXPECT_NEAR(out.v_target_m_s, std::fmin(0.01f * k, 0.3f), 1e-5f) << "tick " << k;
        EXPECT_NEAR(out.w_target_rad_s, std::fmin(0.04f * k, 0.6f), 1e-5f) << "tick " << k;
        if (k <= 30) {
            EXPECT_NEAR(out.v_target_m_s - prev_v, 0.01f, 1e-6f) << "tick " << k;
        }
        prev_v = out.v_target_m_s;
    }
    // Braking is limited too: 0.3 -> 0.29 on the next tick.
    command(body(BOTLAB_DRIVE_OPEN_LOOP, 0.0f, 0.6f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    EXPECT_NEAR(out.v_target_m_s, 0.29f, 1e-5f);
}

TEST_F(DriveTest, RampStartsFromTheMeasuredVelocityAfterPwm)
{
    botlab_drive_config_t cfg = make_config();
    cfg.max_accel_m_s2 = 0.5f;
    init(cfg);
    command(pwm(0.4f, 0.4f));
    step(0.2f, 0.2f);  // the robot moves at 0.2 m/s
    command(body(BOTLAB_DRIVE_OPEN_LOOP, 0.5f, 0.0f));
    const botlab_drive_output_t out = step(0.2f, 0.2f);
    // 0.2 + 0.01, not 0 + 0.01.
    EXPECT_NEAR(out.v_target_m_s, 0.21f, 1e-5f);
}

TEST_F(DriveTest, SaturationKeepsCurvatureAndPutsFasterWheelAtMax)
{
    init(make_config());
    command(body(BOTLAB_DRIVE_OPEN_LOOP, 2.0f, 2.0f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    // IK asks 2 -+ 0.15 = 1.85, 2.15: k = m / 2.15 = 0.269375.
    const float k = kMaxSpeed / 2.15f;
    EXPECT_NEAR(out.v_target_m_s, 2.0f * k, 1e-5f);
    EXPECT_NEAR(out.w_target_rad_s, 2.0f * k, 1e-5f);
    EXPECT_NEAR(out.w_target_rad_s / out.v_target_m_s, 1.0f, 1e-5f);  // curvature kept
    EXPECT_NEAR(out.setpoint_right_m_s, kMaxSpeed, 1e-5f);
    EXPECT_NEAR(out.setpoint_left_m_s, 1.85f * k, 1e-5f);
    // Right duty on the forward line at m: 1.5339 * 0.579157 + 0.1102 = 0.998549.
    EXPECT_NEAR(out.duty_right, 0.998549f, 1e-4f);
}

TEST_F(DriveTest, SaturationInReverseScalesOnTheLeftWheel)
{
    init(make_config());
    command(body(BOTLAB_DRIVE_OPEN_LOOP, -2.0f, 2.0f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    // IK: left -2.15, right -1.85: the left wheel is the faster, k = m / 2.15.
    const float k = kMaxSpeed / 2.15f;
    EXPECT_NEAR(out.setpoint_left_m_s, -kMaxSpeed, 1e-5f);
    EXPECT_NEAR(out.setpoint_right_m_s, -1.85f * k, 1e-5f);
    EXPECT_NEAR(out.w_target_rad_s / out.v_target_m_s, -1.0f, 1e-5f);
}

// v and w ramp independently, so the way between two reachable points can
// leave the reachable set: from (0.5, 0) towards (0, 7) with only v limited
// (0.01 m/s per tick), the first tick asks (0.49, 7), i.e. a right wheel of
// 0.49 + 7 * 0.075 = 1.015 m/s, scaled by k = m / 1.015 on the way.
TEST_F(DriveTest, SaturationAlsoAppliesDuringTheRamp)
{
    botlab_drive_config_t cfg = make_config();
    cfg.max_accel_m_s2 = 0.5f;
    init(cfg);
    command(body(BOTLAB_DRIVE_OPEN_LOOP, 0.5f, 0.0f));
    for (int k = 0; k < 60; ++k) step(0.0f, 0.0f);  // reaches 0.5 at tick 50
    // Target (0, 7) is reachable: wheels -+0.525 < m = 0.579.
    command(body(BOTLAB_DRIVE_OPEN_LOOP, 0.0f, 7.0f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    const float k = kMaxSpeed / 1.015f;
    EXPECT_NEAR(out.setpoint_right_m_s, kMaxSpeed, 1e-5f);
    EXPECT_NEAR(out.v_target_m_s, 0.49f * k, 1e-5f);
    EXPECT_NEAR(out.w_target_rad_s, 7.0f * k, 1e-4f);
}

TEST_F(DriveTest, SaturationAppliesToWheelSetpoints)
{
    init(make_config());
    command(wheels(BOTLAB_DRIVE_OPEN_LOOP, 1.0f, 0.5f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    // Both scaled by m / 1.0: left = m, right = 0.5 m (ratio kept).
    EXPECT_NEAR(out.setpoint_left_m_s, kMaxSpeed, 1e-5f);
    EXPECT_NEAR(out.setpoint_right_m_s, 0.5f * kMaxSpeed, 1e-5f);
}

TEST_F(DriveTest, SaturationUsesTheConfiguredMaxSpeed)
{
    botlab_drive_config_t cfg = make_config();
    cfg.max_wheel_speed_m_s = 0.4f;
    init(cfg);
    command(body(BOTLAB_DRIVE_OPEN_LOOP, 0.5f, 0.0f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    EXPECT_NEAR(out.setpoint_left_m_s, 0.4f, 1e-6f);
    EXPECT_NEAR(out.setpoint_right_m_s, 0.4f, 1e-6f);
}

// ------------------------------------------------------------- timeout

TEST_F(DriveTest, TimeoutZeroesDutyOnTheFirstTickPastIt)
{
    botlab_drive_config_t cfg = make_config();
    cfg.command_timeout_s = 0.11f;
    init(cfg);
    command(pwm(0.5f, -0.5f));
    // Tick k sees age k * 0.02: 0.10 at k = 5 (not > 0.11), 0.12 at k = 6.
    for (int k = 1; k <= 5; ++k) {
        const botlab_drive_output_t out = step(0.0f, 0.0f);
        EXPECT_FLOAT_EQ(out.duty_left, 0.5f) << "tick " << k;
        EXPECT_FALSE(out.timed_out) << "tick " << k;
    }
    for (int k = 6; k <= 20; ++k) {
        const botlab_drive_output_t out = step(0.0f, 0.0f);
        EXPECT_EQ(out.duty_left, 0.0f) << "tick " << k;
        EXPECT_EQ(out.duty_right, 0.0f) << "tick " << k;
        EXPECT_TRUE(out.timed_out) << "tick " << k;
    }
    command(pwm(0.5f, -0.5f));  // a fresh command restarts the age
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    EXPECT_FLOAT_EQ(out.duty_left, 0.5f);
    EXPECT_FALSE(out.timed_out);
}

// With dt = 1/16 s and a timeout of 1/4 s (both exact in binary), tick 4
// sees an age of exactly 0.25: not older than the timeout, so the duty is
// still on; tick 5 (0.3125) is the first past it.
TEST_F(DriveTest, AgeEqualToTheTimeoutIsNotYetExpired)
{
    botlab_drive_config_t cfg = make_config();
    cfg.dt_s = 0.0625f;
    for (botlab_drive_loop_gains_t *g : {&cfg.gains.left_wheel, &cfg.gains.right_wheel}) {
        g->d_cutoff_hz = 0.0f;  // 20 Hz is above the Nyquist of 8 Hz here
    }
    cfg.command_timeout_s = 0.25f;
    init(cfg);
    command(pwm(0.5f, 0.5f));
    for (int k = 1; k <= 4; ++k) {
        EXPECT_FLOAT_EQ(step(0.0f, 0.0f).duty_left, 0.5f) << "tick " << k;
    }
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_TRUE(out.timed_out);
}

TEST_F(DriveTest, TimeoutResetsThePids)
{
    botlab_drive_config_t cfg = make_config(BOTLAB_GAINS_WHEEL_PID);
    cfg.command_timeout_s = 0.11f;
    init(cfg);
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.3f));
    for (int k = 0; k < 10; ++k) step(0.2f, 0.2f);  // integral builds, then times out
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.3f));
    const botlab_drive_output_t out = step(0.2f, 0.2f);
    // A fresh first step: 1.2 * 0.1 + 0.4 * 0.1 * 0.02 = 0.1208.
    EXPECT_NEAR(out.duty_left, 0.1208f, 1e-5f);
}

TEST_F(DriveTest, ZeroTimeoutNeverExpires)
{
    init(make_config());
    command(pwm(0.5f, 0.5f));
    botlab_drive_output_t out{};
    for (int k = 0; k < 1000; ++k) out = step(0.0f, 0.0f);
    EXPECT_FLOAT_EQ(out.duty_left, 0.5f);
    EXPECT_FALSE(out.timed_out);
}

// ------------------------------------------------------ mode switching

TEST_F(DriveTest, ModeSwitchClearsTheIntegral)
{
    init(make_config(BOTLAB_GAINS_FRAME_SIMPLE));
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.3f));
    for (int k = 0; k < 50; ++k) step(0.0f, 0.0f);  // wheel integral 50 * 0.4 * 0.3 * 0.02 = 0.12
    command(body(BOTLAB_DRIVE_FRAME_SIMPLE, 0.3f, 0.0f));
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    // Fresh FRAME_SIMPLE first step at rest: v_cmd = 0.9 * 0.3 + 0.05 * 0.3 * 0.02
    // = 0.2703; wheels 1.808 * 0.2703 = 0.4887 (0.12 more with a stale integral).
    EXPECT_NEAR(out.duty_left, 1.808f * 0.2703f, 1e-5f);
    EXPECT_NEAR(out.duty_right, 1.808f * 0.2703f, 1e-5f);
}

TEST_F(DriveTest, ResetClearsTheCommand)
{
    init(make_config());
    command(pwm(0.5f, 0.5f));
    step(0.0f, 0.0f);
    botlab_drive_reset(&drive);
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(out.duty_right, 0.0f);
}

// --------------------------------------------------- degenerate input

TEST_F(DriveTest, NonFiniteCommandIsRefusedAndStops)
{
    init(make_config());
    for (int field = 0; field < 6; ++field) {
        for (float bad : {kNaN, kInf, -kInf}) {
            command(pwm(0.5f, 0.5f));
            ASSERT_FLOAT_EQ(step(0.0f, 0.0f).duty_left, 0.5f);
            botlab_drive_command_t c = pwm(0.5f, 0.5f);
            float *fields[6] = {&c.vx_m_s, &c.wz_rad_s, &c.left_m_s, &c.right_m_s, &c.duty_left,
                                &c.duty_right};
            *fields[field] = bad;
            EXPECT_EQ(botlab_drive_command(&drive, &c), BOTLAB_ERR_NONFINITE) << "field " << field;
            const botlab_drive_output_t out = step(0.0f, 0.0f);
            EXPECT_EQ(out.duty_left, 0.0f) << "field " << field;
            EXPECT_EQ(out.duty_right, 0.0f) << "field " << field;
            EXPECT_EQ(out.setpoint_left_m_s, 0.0f);
            EXPECT_EQ(out.v_target_m_s, 0.0f);
        }
    }
}

// Finite wheel speeds whose FK overflows: w = (3e38 + 3e38) / 0.15 = inf.
TEST_F(DriveTest, WheelSetpointsThatOverflowKinematicsAreRefused)
{
    init(make_config());
    command(pwm(0.5f, 0.5f));
    const botlab_drive_command_t c = wheels(BOTLAB_DRIVE_OPEN_LOOP, -3e38f, 3e38f);
    EXPECT_EQ(botlab_drive_command(&drive, &c), BOTLAB_ERR_NONFINITE);
    const botlab_drive_output_t out = step(0.0f, 0.0f);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(out.duty_right, 0.0f);
    // Huge but representable: saturated to the max speed, never NaN.
    command(wheels(BOTLAB_DRIVE_OPEN_LOOP, 1e37f, 1e37f));
    const botlab_drive_output_t big = step(0.0f, 0.0f);
    EXPECT_NEAR(big.setpoint_left_m_s, kMaxSpeed, 1e-5f);
    EXPECT_NEAR(big.setpoint_right_m_s, kMaxSpeed, 1e-5f);
}

TEST_F(DriveTest, UnknownModeOrKindIsRefusedAndStops)
{
    init(make_config());
    command(pwm(0.5f, 0.5f));
    botlab_drive_command_t c = pwm(0.5f, 0.5f);
    c.mode = static_cast<botlab_drive_mode_t>(BOTLAB_DRIVE_MODE_COUNT);
    EXPECT_EQ(botlab_drive_command(&drive, &c), BOTLAB_ERR_MODE);
    EXPECT_EQ(step(0.0f, 0.0f).duty_left, 0.0f);

    command(pwm(0.5f, 0.5f));
    c = pwm(0.5f, 0.5f);
    c.mode = static_cast<botlab_drive_mode_t>(-1);
    EXPECT_EQ(botlab_drive_command(&drive, &c), BOTLAB_ERR_MODE);
    EXPECT_EQ(step(0.0f, 0.0f).duty_left, 0.0f);

    command(pwm(0.5f, 0.5f));
    c = body(BOTLAB_DRIVE_OPEN_LOOP, 0.2f, 0.0f);
    c.kind = static_cast<botlab_setpoint_kind_t>(2);
    EXPECT_EQ(botlab_drive_command(&drive, &c), BOTLAB_ERR_MODE);
    EXPECT_EQ(step(0.0f, 0.0f).duty_left, 0.0f);
}

TEST_F(DriveTest, NonFiniteMeasuredSpeedGivesZeroDutyThatTick)
{
    botlab_drive_config_t cfg = make_config(BOTLAB_GAINS_WHEEL_PID);
    cfg.wheel_feedforward = true;
    init(cfg);
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.3f));
    for (int k = 0; k < 20; ++k) step(0.2f, 0.2f);
    for (float bad : {kNaN, kInf, -kInf}) {
        botlab_drive_output_t out{};
        EXPECT_EQ(botlab_drive_step(&drive, bad, 0.2f, &out), BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(out.duty_left, 0.0f);
        EXPECT_EQ(out.duty_right, 0.0f);
        EXPECT_TRUE(std::isfinite(out.v_m_s));
        EXPECT_EQ(botlab_drive_step(&drive, 0.2f, bad, &out), BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(out.duty_left, 0.0f);
        EXPECT_EQ(out.duty_right, 0.0f);
        // Next finite tick: PIDs were reset, so it is a first step again:
        // 0.5269 + 1.2 * 0.1 + 0.4 * 0.1 * 0.02 = 0.6477.
        out = step(0.2f, 0.2f);
        EXPECT_NEAR(out.duty_left, 0.5269f + 0.1208f, 1e-5f);
    }
}

TEST_F(DriveTest, NonFiniteMeasuredSpeedStopsPwmToo)
{
    init(make_config());
    command(pwm(0.5f, 0.5f));
    botlab_drive_output_t out{};
    EXPECT_EQ(botlab_drive_step(&drive, kNaN, 0.0f, &out), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(out.duty_right, 0.0f);
    EXPECT_FLOAT_EQ(step(0.0f, 0.0f).duty_left, 0.5f);  // only that tick
}

TEST_F(DriveTest, DutyStaysFiniteAndClampedForHugeInputs)
{
    init(make_config(BOTLAB_GAINS_FRAME_SIMPLE));
    command(body(BOTLAB_DRIVE_FRAME_SIMPLE, 1e30f, -1e30f));
    for (int k = 0; k < 20; ++k) {
        const botlab_drive_output_t out = step(-1e30f, 1e30f);
        EXPECT_TRUE(std::isfinite(out.duty_left));
        EXPECT_TRUE(std::isfinite(out.duty_right));
        EXPECT_LE(std::fabs(out.duty_left), 1.0f);
        EXPECT_LE(std::fabs(out.duty_right), 1.0f);
    }
}

TEST(DriveNull, NullPointersAreRefused)
{
    botlab_drive_t drive{};
    const botlab_drive_config_t cfg = make_config();
    botlab_drive_command_t c = pwm(0.0f, 0.0f);
    EXPECT_EQ(botlab_drive_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_drive_init(&drive, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_drive_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_drive_command(nullptr, &c), BOTLAB_ERR_NULL);
    ASSERT_EQ(botlab_drive_init(&drive, &cfg), BOTLAB_OK);
    EXPECT_EQ(botlab_drive_command(&drive, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_drive_step(nullptr, 0.0f, 0.0f, nullptr), BOTLAB_ERR_NULL);
}

// ---------------------------------------------------------- validation

struct InvalidCase {
    const char *name;
    void (*spoil)(botlab_drive_config_t &);
    botlab_status_t status;
    const char *path;
};

const InvalidCase kInvalid[] = {
    {"dt zero", [](botlab_drive_config_t &c) { c.dt_s = 0.0f; }, BOTLAB_ERR_PERIOD, "dt_s"},
    {"dt negative", [](botlab_drive_config_t &c) { c.dt_s = -0.02f; }, BOTLAB_ERR_PERIOD, "dt_s"},
    {"dt nan", [](botlab_drive_config_t &c) { c.dt_s = kNaN; }, BOTLAB_ERR_NONFINITE, "dt_s"},
    {"base zero", [](botlab_drive_config_t &c) { c.wheel_base_m = 0.0f; }, BOTLAB_ERR_BASE, "wheel_base_m"},
    {"base negative", [](botlab_drive_config_t &c) { c.wheel_base_m = -0.15f; }, BOTLAB_ERR_BASE, "wheel_base_m"},
    {"base inf", [](botlab_drive_config_t &c) { c.wheel_base_m = kInf; }, BOTLAB_ERR_NONFINITE, "wheel_base_m"},
    {"left fwd slope", [](botlab_drive_config_t &c) { c.left_calibration.forward.slope = 0.0f; },
     BOTLAB_ERR_CALIBRATION, "left_calibration.forward.slope"},
    {"left fwd intercept", [](botlab_drive_config_t &c) { c.left_calibration.forward.intercept = -0.01f; },
     BOTLAB_ERR_CALIBRATION, "left_calibration.forward.intercept"},
    {"left rev slope", [](botlab_drive_config_t &c) { c.left_calibration.reverse.slope = -1.0f; },
     BOTLAB_ERR_CALIBRATION, "left_calibration.reverse.slope"},
    {"right rev intercept", [](botlab_drive_config_t &c) { c.right_calibration.reverse.intercept = 0.01f; },
     BOTLAB_ERR_CALIBRATION, "right_calibration.reverse.intercept"},
    {"right fwd slope nan", [](botlab_drive_config_t &c) { c.right_calibration.forward.slope = kNaN; },
     BOTLAB_ERR_NONFINITE, "right_calibration.forward.slope"},
    {"left wheel kp", [](botlab_drive_config_t &c) { c.gains.left_wheel.kp = -1.0f; },
     BOTLAB_ERR_GAIN, "gains.left_wheel.kp"},
    {"right wheel ki", [](botlab_drive_config_t &c) { c.gains.right_wheel.ki = -0.1f; },
     BOTLAB_ERR_GAIN, "gains.right_wheel.ki"},
    {"forward kd nan", [](botlab_drive_config_t &c) { c.gains.forward.kd = kNaN; },
     BOTLAB_ERR_NONFINITE, "gains.forward.kd"},
    {"turn kp", [](botlab_drive_config_t &c) { c.gains.turn.kp = -0.3f; }, BOTLAB_ERR_GAIN, "gains.turn.kp"},
    // Nyquist of dt 0.02 s is 25 Hz.
    {"right wheel cutoff at nyquist", [](botlab_drive_config_t &c) { c.gains.right_wheel.d_cutoff_hz = 25.0f; },
     BOTLAB_ERR_NYQUIST, "gains.right_wheel.d_cutoff_hz"},
    {"turn cutoff negative", [](botlab_drive_config_t &c) { c.gains.turn.d_cutoff_hz = -1.0f; },
     BOTLAB_ERR_NYQUIST, "gains.turn.d_cutoff_hz"},
    {"forward integral limit", [](botlab_drive_config_t &c) { c.gains.forward.integral_limit = -0.1f; },
     BOTLAB_ERR_LIMITS, "gains.forward.integral_limit"},
    {"left integral limit nan", [](botlab_drive_config_t &c) { c.gains.left_wheel.integral_limit = kNaN; },
     BOTLAB_ERR_NONFINITE, "gains.left_wheel.integral_limit"},
    {"accel", [](botlab_drive_config_t &c) { c.max_accel_m_s2 = -1.0f; }, BOTLAB_ERR_RANGE, "max_accel_m_s2"},
    {"angular accel", [](botlab_drive_config_t &c) { c.max_angular_accel_rad_s2 = -1.0f; },
     BOTLAB_ERR_RANGE, "max_angular_accel_rad_s2"},
    {"max speed", [](botlab_drive_config_t &c) { c.max_wheel_speed_m_s = -0.5f; },
     BOTLAB_ERR_RANGE, "max_wheel_speed_m_s"},
    {"timeout", [](botlab_drive_config_t &c) { c.command_timeout_s = -1.0f; },
     BOTLAB_ERR_RANGE, "command_timeout_s"},
    {"timeout nan", [](botlab_drive_config_t &c) { c.command_timeout_s = kNaN; },
     BOTLAB_ERR_NONFINITE, "command_timeout_s"},
    {"accel inf", [](botlab_drive_config_t &c) { c.max_accel_m_s2 = kInf; },
     BOTLAB_ERR_NONFINITE, "max_accel_m_s2"},
};

TEST(DriveValidate, EachInvalidFieldHasItsStatusAndName)
{
    for (const InvalidCase &ic : kInvalid) {
        botlab_drive_config_t cfg = make_config(BOTLAB_GAINS_FRAME_ADVANCED);
        ic.spoil(cfg);
        const botlab_test::Refusal refused = botlab_test::refusal(botlab_drive_validate, cfg);
        EXPECT_EQ(refused.status, ic.status) << ic.name;
        EXPECT_EQ(refused.path, ic.path) << ic.name;
        botlab_drive_t drive{};
        EXPECT_EQ(botlab_drive_init(&drive, &cfg), ic.status) << ic.name;
    }
}

TEST(DriveValidate, CutoffJustBelowNyquistIsAccepted)
{
    botlab_drive_config_t cfg = make_config();
    cfg.gains.left_wheel.d_cutoff_hz = 24.9f;
    EXPECT_EQ(botlab_drive_validate(&cfg, nullptr), BOTLAB_OK);
}

TEST(DriveValidate, ZeroLimitsMeanUnlimitedAndAreValid)
{
    const botlab_drive_config_t cfg = make_config();  // accel, max speed, timeout all 0
    const botlab_test::Refusal refused = botlab_test::refusal(botlab_drive_validate, cfg);
    EXPECT_EQ(refused.status, BOTLAB_OK);
    EXPECT_EQ(refused.path, "");
}

// init sets the frame loops' output limits to 2 m (forward) and 4 m / b
// (turn), m the resolved max wheel speed; validate refuses a config for
// which either is not a finite float (FLT_MAX = 3.4028e38), so init never
// builds a PID with an infinite limit:
//   m = 0.579157 (from the calibration), b = 1e-39 (denormal, > 0):
//     4 m / b = 2.3166 / 1e-39 = 2.3e39 > FLT_MAX  -> RANGE "wheel_base_m";
//     b = 1e-37: 2.3e37 < FLT_MAX, accepted.
//   m = 3e38 (given), b = 0.15: 2 m = 6e38 > FLT_MAX -> RANGE
//     "max_wheel_speed_m_s" (2 m is checked first; 4 m / b = 8e39 too);
//     m = 1e37: 2 m = 2e37, 4 m / b = 2.67e38 < FLT_MAX, accepted.
TEST(DriveValidate, FrameLoopLimitsThatOverflowFloatAreRefused)
{
    struct Case {
        const char *name;
        float wheel_base_m, max_wheel_speed_m_s;
        botlab_status_t status;
        const char *path;  // "" when accepted
    };
    constexpr double kFltMax = std::numeric_limits<float>::max();
    ASSERT_GT(4.0 * kMaxSpeed / 1e-39, kFltMax);
    ASSERT_LT(4.0 * kMaxSpeed / 1e-37, kFltMax);
    ASSERT_GT(2.0 * 3e38, kFltMax);
    ASSERT_LT(4.0 * 1e37 / kBase, kFltMax);
    const Case cases[] = {
        {"denormal base", 1e-39f, 0.0f, BOTLAB_ERR_RANGE, "wheel_base_m"},
        {"tiny normal base", 1e-37f, 0.0f, BOTLAB_OK, ""},
        {"huge max speed", kBase, 3e38f, BOTLAB_ERR_RANGE, "max_wheel_speed_m_s"},
        {"large max speed", kBase, 1e37f, BOTLAB_OK, ""},
    };
    for (const Case &k : cases) {
        botlab_drive_config_t cfg = make_config(BOTLAB_GAINS_FRAME_ADVANCED);
        cfg.wheel_base_m = k.wheel_base_m;
        cfg.max_wheel_speed_m_s = k.max_wheel_speed_m_s;
        const botlab_test::Refusal refused = botlab_test::refusal(botlab_drive_validate, cfg);
        EXPECT_EQ(refused.status, k.status) << k.name;
        EXPECT_EQ(refused.path, k.path) << k.name;
        // validate and init agree.
        botlab_drive_t drive{};
        EXPECT_EQ(botlab_drive_init(&drive, &cfg), k.status) << k.name;
    }
}

// The tables' defaults (dt 0.02 s, base 0.15 m, feed-forward on, all gains
// 0, the wheel_calibration defaults) are a valid, if idle, drive.
TEST(DriveValidate, DefaultConfigIsValid)
{
    const botlab_drive_config_t cfg = botlab_drive_default_config();
    EXPECT_FLOAT_EQ(cfg.dt_s, 0.02f);
    EXPECT_FLOAT_EQ(cfg.wheel_base_m, 0.15f);
    EXPECT_TRUE(cfg.wheel_feedforward);
    EXPECT_EQ(cfg.gains.turn.kp, 0.0f);
    EXPECT_EQ(botlab_test::refusal(botlab_drive_validate, cfg).path, "");
    botlab_drive_t drive{};
    EXPECT_EQ(botlab_drive_init(&drive, &cfg), BOTLAB_OK);
}

// A nested validate on its own names the field inside its struct; the
// period-dependent rule (Nyquist) is the drive's, so a loop alone accepts it.
TEST(DriveValidate, NestedGainsNameTheirOwnFields)
{
    botlab_drive_gains_t g = botlab_drive_preset_gains(BOTLAB_GAINS_FRAME_ADVANCED);
    g.turn.integral_band = -1.0f;
    const botlab_test::Refusal refused = botlab_test::refusal(botlab_drive_gains_validate, g);
    EXPECT_EQ(refused.status, BOTLAB_ERR_GAIN);
    EXPECT_EQ(refused.path, "turn.integral_band");
    botlab_drive_loop_gains_t loop = botlab_drive_loop_gains_default_config();
    loop.d_cutoff_hz = 1000.0f;
    EXPECT_EQ(botlab_test::refusal(botlab_drive_loop_gains_validate, loop).status, BOTLAB_OK);
}

TEST(DriveValidate, NullConfigIsNamedCfg)
{
    botlab_field_path_t where{};
    EXPECT_EQ(botlab_drive_validate(nullptr, &where), BOTLAB_ERR_NULL);
    EXPECT_STREQ(where.path, "cfg");
}

}  // namespace

// A zero body set-point releases the motors: duty exactly 0 whatever the
// measured speeds (encoder noise around rest), in every velocity mode.
TEST_F(DriveTest, ZeroSetpointReleasesTheMotors)
{
    for (botlab_drive_mode_t mode : {BOTLAB_DRIVE_WHEEL_PID, BOTLAB_DRIVE_FRAME_SIMPLE,
                                     BOTLAB_DRIVE_FRAME_ADVANCED, BOTLAB_DRIVE_OPEN_LOOP}) {
        init(make_config(BOTLAB_GAINS_FRAME_ADVANCED));
        command(body(mode, 0.0f, 0.0f));
        for (float noise : {0.0085f, -0.0085f, 0.0f, 0.017f}) {
            const botlab_drive_output_t out = step(noise, -noise);
            EXPECT_EQ(out.duty_left, 0.0f) << mode;
            EXPECT_EQ(out.duty_right, 0.0f) << mode;
        }
    }
}

// ------------------------------------------------------------ heading hold
//
// The heading hold (drive.h, "Heading hold"), isolated: frame-advanced with
// every frame PID at 0, so the turn command is w_sp + kp e + I, with
//   e_k = clamp(e_{k-1} + (w_sp - w_k) dt, +-L),  I_k = clamp(I_{k-1} + ki e_k dt, +-J),
// and the wheel set-points are IK(v_sp, w_cmd): their difference is w_cmd b.
namespace {

botlab_drive_config_t hold_config(float kp, float ki, float limit_rad, float integral_limit_rad_s)
{
    botlab_drive_config_t c = make_config(BOTLAB_GAINS_FRAME_ADVANCED);
    c.gains.forward = botlab_drive_loop_gains_default_config();
    c.gains.turn = botlab_drive_loop_gains_default_config();
    c.gains.heading.kp = kp;
    c.gains.heading.ki = ki;
    c.gains.heading.error_limit_rad = limit_rad;
    c.gains.heading.integral_limit_rad_s = integral_limit_rad_s;
    return c;
}

// Measured rim speeds of a robot at v turning at w.
float left_of(float v, float w) { return v - w * kHalfBase; }
float right_of(float v, float w) { return v + w * kHalfBase; }

float turn_command(const botlab_drive_output_t &o) { return (o.setpoint_right_m_s - o.setpoint_left_m_s) / kBase; }

} // namespace

TEST(DrivePresets, HeadingHoldIsTable4WithFasterWheelsAndTheHold)
{
    const botlab_drive_gains_t r = botlab_drive_preset_gains(BOTLAB_GAINS_FRAME_ADVANCED);
    const botlab_drive_gains_t h = botlab_drive_preset_gains(BOTLAB_GAINS_HEADING_HOLD);
    EXPECT_EQ(r.heading.kp, 0.0f);  // the report's presets hold no heading
    EXPECT_EQ(r.heading.error_limit_rad, 0.0f);
    EXPECT_FALSE(r.heading.turn_priority);
    EXPECT_FLOAT_EQ(h.left_wheel.ki, 16.0f);
    EXPECT_FLOAT_EQ(h.right_wheel.ki, 16.0f);
    EXPECT_FLOAT_EQ(h.left_wheel.integral_band, r.left_wheel.integral_band);
    EXPECT_FLOAT_EQ(h.left_wheel.kp, r.left_wheel.kp);
    EXPECT_FLOAT_EQ(h.forward.kp, r.forward.kp);
    EXPECT_FLOAT_EQ(h.turn.kp, r.turn.kp);
    EXPECT_FLOAT_EQ(h.heading.kp, 20.0f);
    EXPECT_FLOAT_EQ(h.heading.ki, 100.0f);
    EXPECT_FLOAT_EQ(h.heading.error_limit_rad, 0.1f);
    EXPECT_FLOAT_EQ(h.heading.integral_limit_rad_s, 1.0f);
    EXPECT_TRUE(h.heading.turn_priority);
}

TEST_F(DriveTest, HeadingHoldIntegratesTheTurnRateError)
{
    init(hold_config(2.0f, 0.0f, 1.0f, 0.0f));
    command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f));
    // The robot turns at -0.1 rad/s while told to go straight: after k ticks
    // e = 0.1 k dt = 0.002 k rad, and the turn command is 2 e = 0.004 k.
    for (int k = 1; k <= 10; ++k) {
        const botlab_drive_output_t o = step(left_of(0.3f, -0.1f), right_of(0.3f, -0.1f));
        EXPECT_NEAR(o.heading_error_rad, 0.002f * k, 1e-6f) << "tick " << k;
        EXPECT_NEAR(turn_command(o), 0.004f * k, 1e-5f) << "tick " << k;
        EXPECT_NEAR(0.5f * (o.setpoint_left_m_s + o.setpoint_right_m_s), 0.3f, 1e-6f);  // v untouched
    }
    // On course again (w = 0): the error, and so the correction, stays.
    const botlab_drive_output_t o = step(0.3f, 0.3f);
    EXPECT_NEAR(o.heading_error_rad, 0.02f, 1e-6f);
    EXPECT_NEAR(turn_command(o), 0.04f, 1e-5f);
}

TEST_F(DriveTest, HeadingHoldTracksTheShapedTurnSetPoint)
{
    init(hold_config(2.0f, 0.0f, 1.0f, 0.0f));
    command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.5f));
    // Turning at 0.4 of the 0.5 rad/s asked: e = 0.1 dt per tick, and the
    // command is the set-point plus 2 e.
    for (int k = 1; k <= 5; ++k) {
        const botlab_drive_output_t o = step(left_of(0.3f, 0.4f), right_of(0.3f, 0.4f));
        EXPECT_NEAR(o.heading_error_rad, 0.002f * k, 1e-6f);
        EXPECT_NEAR(turn_command(o), 0.5f + 0.004f * k, 1e-5f);
    }
}

TEST_F(DriveTest, HeadingHoldClampsTheErrorAtItsLimit)
{
    init(hold_config(2.0f, 0.0f, 0.01f, 0.0f));
    command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f));
    // -1 rad/s: 0.02 rad per tick, beyond the 0.01 rad limit on the first tick.
    for (int k = 1; k <= 5; ++k) {
        const botlab_drive_output_t o = step(left_of(0.3f, -1.0f), right_of(0.3f, -1.0f));
        EXPECT_FLOAT_EQ(o.heading_error_rad, 0.01f);
        EXPECT_NEAR(turn_command(o), 0.02f, 1e-5f);
    }
    // No wind-up: one tick the other way (+1 rad/s) takes it to -0.01 at once.
    const botlab_drive_output_t o = step(left_of(0.3f, 1.0f), right_of(0.3f, 1.0f));
    EXPECT_FLOAT_EQ(o.heading_error_rad, -0.01f);
}

TEST_F(DriveTest, HeadingHoldIntegralAddsKiTimesTheErrorsSumAndIsClamped)
{
    init(hold_config(1.0f, 10.0f, 1.0f, 0.005f));
    command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f));
    // e_k = 0.002 k; I_k = 10 * 0.02 * sum_{j<=k} 0.002 j = 0.0002 k (k + 1),
    // clamped at 0.005: 0.0004, 0.0012, 0.0024, 0.004, then 0.005.
    const float expected_i[] = {0.0004f, 0.0012f, 0.0024f, 0.004f, 0.005f, 0.005f};
    for (int k = 1; k <= 6; ++k) {
        const botlab_drive_output_t o = step(left_of(0.3f, -0.1f), right_of(0.3f, -0.1f));
        EXPECT_NEAR(turn_command(o), 0.002f * k + expected_i[k - 1], 1e-5f) << "tick " << k;
    }
}

TEST_F(DriveTest, HeadingHoldIsOffWithZeroGainOrZeroLimit)
{
    for (const botlab_drive_config_t &cfg : {hold_config(0.0f, 20.0f, 0.1f, 1.0f),
                                            hold_config(5.0f, 20.0f, 0.0f, 1.0f)}) {
        init(cfg);
        command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f));
        for (int k = 0; k < 5; ++k) {
            const botlab_drive_output_t o = step(left_of(0.3f, -0.1f), right_of(0.3f, -0.1f));
            EXPECT_EQ(o.heading_error_rad, 0.0f);
            EXPECT_NEAR(turn_command(o), 0.0f, 1e-6f);
        }
    }
}

TEST_F(DriveTest, HeadingHoldRunsOnlyInTheFrameModes)
{
    botlab_drive_config_t cfg = hold_config(2.0f, 0.0f, 1.0f, 0.0f);
    init(cfg);
    command(body(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.0f));
    const botlab_drive_output_t o = step(left_of(0.3f, -0.1f), right_of(0.3f, -0.1f));
    EXPECT_EQ(o.heading_error_rad, 0.0f);
    EXPECT_NEAR(o.setpoint_left_m_s, 0.3f, 1e-6f);
    EXPECT_NEAR(o.setpoint_right_m_s, 0.3f, 1e-6f);
}

// What resets the PIDs resets the heading: a fresh error after each.
class HeadingHoldReset : public DriveTest {
protected:
    void charge()
    {
        command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f));
        for (int k = 0; k < 5; ++k) step(left_of(0.3f, -0.1f), right_of(0.3f, -0.1f));
        ASSERT_GE(drive.heading_error_rad, 0.01f - 1e-6f);  // 0.002 rad a tick, from 0 or more
    }
    void expect_fresh()
    {
        command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f));
        const botlab_drive_output_t o = step(left_of(0.3f, -0.1f), right_of(0.3f, -0.1f));
        EXPECT_NEAR(o.heading_error_rad, 0.002f, 1e-6f);  // one tick's worth
    }
};

TEST_F(HeadingHoldReset, OnAModeSwitch)
{
    init(hold_config(2.0f, 10.0f, 1.0f, 1.0f));
    charge();
    command(body(BOTLAB_DRIVE_FRAME_SIMPLE, 0.3f, 0.0f));
    EXPECT_EQ(drive.heading_error_rad, 0.0f);
    EXPECT_EQ(drive.heading_integral_rad_s, 0.0f);
    const botlab_drive_output_t o = step(left_of(0.3f, -0.1f), right_of(0.3f, -0.1f));
    EXPECT_NEAR(o.heading_error_rad, 0.002f, 1e-6f);  // the simple mode holds it too, from 0
}

TEST_F(HeadingHoldReset, OnAStop)
{
    init(hold_config(2.0f, 10.0f, 1.0f, 1.0f));
    charge();
    command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.0f, 0.0f));
    const botlab_drive_output_t stopped = step(left_of(0.3f, -0.1f), right_of(0.3f, -0.1f));
    EXPECT_EQ(stopped.heading_error_rad, 0.0f);
    EXPECT_EQ(drive.heading_error_rad, 0.0f);
    expect_fresh();
}

TEST_F(HeadingHoldReset, OnATimeout)
{
    botlab_drive_config_t cfg = hold_config(2.0f, 10.0f, 1.0f, 1.0f);
    cfg.command_timeout_s = 0.11f;  // tick 6 of a command times out
    init(cfg);
    charge();
    step(0.3f, 0.3f);  // tick 6: timed out
    EXPECT_EQ(drive.heading_error_rad, 0.0f);
    EXPECT_EQ(drive.heading_integral_rad_s, 0.0f);
    expect_fresh();
}

TEST_F(HeadingHoldReset, OnANonFiniteSpeedAndOnReset)
{
    init(hold_config(2.0f, 10.0f, 1.0f, 1.0f));
    charge();
    botlab_drive_output_t o{};
    EXPECT_EQ(botlab_drive_step(&drive, kNaN, 0.3f, &o), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(drive.heading_error_rad, 0.0f);
    expect_fresh();
    charge();
    botlab_drive_reset(&drive);
    EXPECT_EQ(drive.heading_error_rad, 0.0f);
    EXPECT_EQ(drive.heading_integral_rad_s, 0.0f);
    expect_fresh();
}

// A period of 0 never reaches the hold (validate refuses dt_s <= 0), and a
// correction that overflows a float is refused by name.
TEST(DriveHeadingGains, Validation)
{
    botlab_drive_config_t cfg = hold_config(2.0f, 0.0f, 1.0f, 0.0f);
    EXPECT_EQ(botlab_drive_validate(&cfg, nullptr), BOTLAB_OK);
    cfg.dt_s = 0.0f;
    EXPECT_EQ(botlab_test::refusal(botlab_drive_validate, cfg).status, BOTLAB_ERR_PERIOD);
    cfg = hold_config(3e38f, 0.0f, 10.0f, 0.0f);
    const auto r = botlab_test::refusal(botlab_drive_validate, cfg);
    EXPECT_EQ(r.status, BOTLAB_ERR_RANGE);
    EXPECT_EQ(r.path, "gains.heading.kp");
    for (float bad : {-1.0f, kNaN, kInf}) {
        cfg = hold_config(bad, 0.0f, 0.1f, 0.0f);
        EXPECT_NE(botlab_drive_validate(&cfg, nullptr), BOTLAB_OK) << bad;
        cfg = hold_config(1.0f, 0.0f, bad, 0.0f);
        EXPECT_NE(botlab_drive_validate(&cfg, nullptr), BOTLAB_OK) << bad;
    }
}

// ---------------------------------------------- the hold's measured yaw rate
//
// botlab_drive_step_yaw_rate (drive.h, "Heading hold"): a finite yaw rate r
// replaces the wheels' w in the hold's error, e_k = e_{k-1} + (w_sp - r) dt;
// a non-finite one is no fault, and the hold takes the wheels' w.

TEST_F(DriveTest, HeadingHoldIntegratesTheGivenYawRate)
{
    init(hold_config(2.0f, 0.0f, 1.0f, 0.0f));
    command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f));
    // The wheels say straight (0.3, 0.3) while the gyro sees -0.1 rad/s (a
    // wheel larger than the odometry believes): e = 0.002 k, command 2 e.
    for (int k = 1; k <= 10; ++k) {
        botlab_drive_output_t o{};
        ASSERT_EQ(botlab_drive_step_yaw_rate(&drive, 0.3f, 0.3f, -0.1f, &o), BOTLAB_OK);
        EXPECT_TRUE(o.heading_from_gyro);
        EXPECT_NEAR(o.heading_error_rad, 0.002f * k, 1e-6f) << "tick " << k;
        EXPECT_NEAR(turn_command(o), 0.004f * k, 1e-5f) << "tick " << k;
        EXPECT_EQ(o.w_rad_s, 0.0f);  // the measured body rate stays the wheels'
    }
    // The wheels alone would see nothing to correct.
    const botlab_drive_output_t o = step(0.3f, 0.3f);
    EXPECT_FALSE(o.heading_from_gyro);
    EXPECT_NEAR(o.heading_error_rad, 0.02f, 1e-6f);  // kept, not grown
}

TEST_F(DriveTest, NonFiniteYawRateFallsBackToTheWheels)
{
    botlab_drive_t wheels_only{};
    const botlab_drive_config_t cfg = hold_config(2.0f, 10.0f, 1.0f, 1.0f);
    for (float bad : {kNaN, kInf, -kInf}) {
        init(cfg);
        ASSERT_EQ(botlab_drive_init(&wheels_only, &cfg), BOTLAB_OK);
        command(body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f));
        const botlab_drive_command_t c = body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f);
        ASSERT_EQ(botlab_drive_command(&wheels_only, &c), BOTLAB_OK);
        for (int k = 1; k <= 5; ++k) {
            botlab_drive_output_t o{}, ref{};
            // A gyro tick between bad ones: the hold switches per tick.
            const float rate = (k == 3) ? -0.1f : bad;
            ASSERT_EQ(botlab_drive_step_yaw_rate(&drive, left_of(0.3f, -0.1f), right_of(0.3f, -0.1f), rate, &o),
                      BOTLAB_OK) << bad;
            ASSERT_EQ(botlab_drive_step(&wheels_only, left_of(0.3f, -0.1f), right_of(0.3f, -0.1f), &ref), BOTLAB_OK);
            EXPECT_EQ(o.heading_from_gyro, k == 3);
            // Both rates are -0.1 rad/s, so both drives agree to rounding.
            EXPECT_NEAR(o.heading_error_rad, 0.002f * k, 1e-6f) << bad << " tick " << k;
            EXPECT_NEAR(o.duty_left, ref.duty_left, 1e-6f);
            EXPECT_NEAR(o.duty_right, ref.duty_right, 1e-6f);
        }
    }
}

TEST_F(DriveTest, YawRateIsUnusedWithoutTheHold)
{
    // kp 0: the given rate changes nothing, bit for bit.
    botlab_drive_t ref{};
    const botlab_drive_config_t cfg = hold_config(0.0f, 0.0f, 0.1f, 0.0f);
    init(cfg);
    ASSERT_EQ(botlab_drive_init(&ref, &cfg), BOTLAB_OK);
    const botlab_drive_command_t c = body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3f, 0.0f);
    command(c);
    ASSERT_EQ(botlab_drive_command(&ref, &c), BOTLAB_OK);
    for (int k = 0; k < 5; ++k) {
        botlab_drive_output_t o{}, r{};
        ASSERT_EQ(botlab_drive_step_yaw_rate(&drive, 0.3f, 0.31f, 1.0f, &o), BOTLAB_OK);
        ASSERT_EQ(botlab_drive_step(&ref, 0.3f, 0.31f, &r), BOTLAB_OK);
        EXPECT_EQ(o.duty_left, r.duty_left);
        EXPECT_EQ(o.duty_right, r.duty_right);
        EXPECT_EQ(o.heading_error_rad, 0.0f);
    }
}

// ------------------------------------------------------------ turn priority
//
// drive.h, "Turn priority", isolated: WHEEL_PID without feed-forward, wheel
// loops P only (kp 2), measured speeds 0, so each duty before the
// desaturation is 2 times its set-point (the wheel loops' limits are +-2).

namespace {

botlab_drive_config_t priority_config(bool turn_priority)
{
    botlab_drive_config_t c = make_config(BOTLAB_GAINS_WHEEL_PID);
    c.gains.left_wheel.kp = 2.0f;
    c.gains.left_wheel.ki = 0.0f;
    c.gains.left_wheel.kd = 0.0f;
    c.gains.right_wheel = c.gains.left_wheel;
    c.gains.heading.turn_priority = turn_priority;
    c.max_wheel_speed_m_s = 1.0f;  // set-points up to 1 m/s unscaled
    return c;
}

}  // namespace

TEST_F(DriveTest, TurnPriorityShiftsBothDutiesAndKeepsTheirDifference)
{
    struct Case {
        float left_m_s, right_m_s;   // set-points: raw duties 2x these
        float duty_left, duty_right; // with turn priority
    };
    const Case cases[] = {
        {0.7f, 0.6f, 1.0f, 0.8f},     // 1.4, 1.2: both down by 0.4
        {0.6f, 0.9f, 0.4f, 1.0f},     // 1.2, 1.8: both down by 0.8
        {-0.7f, -0.6f, -1.0f, -0.8f}, // -1.4, -1.2: both up by 0.4
        {0.4f, 0.3f, 0.8f, 0.6f},     // within range: untouched
        {0.9f, -0.3f, 1.0f, -1.0f},   // 1.8, -0.6: 2.4 apart, centred (-0.6) then clamped
        {0.95f, 0.9f, 1.0f, 0.9f},    // 1.9, 1.8: the PIDs' +-2 limit leaves them apart
    };
    for (const Case &k : cases) {
        init(priority_config(true));
        command(wheels(BOTLAB_DRIVE_WHEEL_PID, k.left_m_s, k.right_m_s));
        const botlab_drive_output_t o = step(0.0f, 0.0f);
        EXPECT_NEAR(o.duty_left, k.duty_left, 1e-6f) << k.left_m_s << ", " << k.right_m_s;
        EXPECT_NEAR(o.duty_right, k.duty_right, 1e-6f) << k.left_m_s << ", " << k.right_m_s;
    }
}

TEST_F(DriveTest, WithoutTurnPriorityEachDutyIsClampedAlone)
{
    init(priority_config(false));
    command(wheels(BOTLAB_DRIVE_WHEEL_PID, 0.7f, 0.6f));
    const botlab_drive_output_t o = step(0.0f, 0.0f);
    EXPECT_EQ(o.duty_left, 1.0f);   // the turn (0.2 of duty) is lost
    EXPECT_EQ(o.duty_right, 1.0f);
}

TEST_F(DriveTest, TurnPriorityKeepsDutiesFiniteAndInRange)
{
    init(priority_config(true));
    for (float v : {1e30f, -1e30f, 1e6f}) {
        command(wheels(BOTLAB_DRIVE_WHEEL_PID, v, -v));
        const botlab_drive_output_t o = step(0.0f, 0.0f);
        EXPECT_TRUE(std::isfinite(o.duty_left) && std::isfinite(o.duty_right));
        EXPECT_LE(std::fabs(o.duty_left), 1.0f);
        EXPECT_LE(std::fabs(o.duty_right), 1.0f);
    }
}

// ---------------------------------------------------- the wheels' settling
//
// Issue 20's wheel target: a steady error below 0.5 % within 0.5 s.  A
// first-order wheel (tau 0.1 s, the profiles' gripping time constant) whose
// true slope is 10 % above the left line the feed-forward believes; WHEEL_PID
// with the feed-forward, a 0.3 m/s step.  The loop's characteristic
// polynomial (continuous time, the band aside), with a = 1.1 x 1.449 =
// 1.594 duty per m/s the true slope,
//     tau s^2 + (1 + Kp / a) s + Ki / a = 0,
// has its roots at -8.8 +- 5.4i /s for Kp 1.2, Ki 16 (e^{-8.8 x 0.5} = 1.2 %
// of the error left at 0.5 s; 0.12 % measured at 0.5 s), at -1.6 /s for
// Ki 4 (the former heading-hold preset: e^{-0.8} = 45 %) and at -0.15 /s for
// the report's Ki 0.4.
namespace {

float mismatched_left_inverse(float d)
{
    return inverse(d, 1.1f * kMbot105LeftForwardSlope, kMbot105LeftForwardIntercept,
                   1.1f * kMbot105LeftReverseSlope, kMbot105LeftReverseIntercept);
}

// The worst relative speed error over 0.5 .. 2 s after the step.
float worst_error_after_half_a_second(const botlab_drive_gains_t &gains)
{
    botlab_drive_config_t cfg = make_config(BOTLAB_GAINS_WHEEL_PID);
    cfg.gains = gains;
    cfg.wheel_feedforward = true;
    botlab_drive_t d{};
    EXPECT_EQ(botlab_drive_init(&d, &cfg), BOTLAB_OK);
    const botlab_drive_command_t c = wheels(BOTLAB_DRIVE_WHEEL_PID, 0.3f, 0.3f);
    EXPECT_EQ(botlab_drive_command(&d, &c), BOTLAB_OK);
    Wheel wheel{mismatched_left_inverse, 0.1f};
    float worst = 0.0f;
    for (int k = 1; k <= 100; ++k) {
        botlab_drive_output_t o{};
        EXPECT_EQ(botlab_drive_step(&d, wheel.speed_m_s, 0.3f, &o), BOTLAB_OK);
        wheel.apply(o.duty_left);
        if (k * kDt >= 0.5f - 1e-6f) {
            worst = std::fmax(worst, std::fabs(wheel.speed_m_s - 0.3f) / 0.3f);
        }
    }
    return worst;
}

}  // namespace

TEST(DriveWheelSettling, HeadingHoldWheelsRemoveATenPercentLineErrorWithinHalfASecond)
{
    EXPECT_LT(worst_error_after_half_a_second(botlab_drive_preset_gains(BOTLAB_GAINS_HEADING_HOLD)), 0.005f);
}

TEST(DriveWheelSettling, TheReportsWheelsDoNot)
{
    EXPECT_GT(worst_error_after_half_a_second(botlab_drive_preset_gains(BOTLAB_GAINS_FRAME_ADVANCED)), 0.02f);
}
