// Tests of the PID controller (core/include/botlab/pid.h).
//
// Most cases use dt = 1/64 s and gains that are powers of two, so every
// expected value is a short dyadic fraction: exact in float, derived by hand
// in the comment next to the assertion, and compared with EXPECT_EQ.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "botlab/pid.h"
#include "botlab_test.hpp"

namespace {

using botlab_test::kInf;
using botlab_test::kNaN;
using botlab_test::kPi;
constexpr float kDt = 1.0f / 64.0f;

// The table's defaults (pid.h) with another period.
botlab_pid_config_t pid_defaults(float dt_s)
{
    botlab_pid_config_t cfg = botlab_pid_default_config();
    cfg.dt_s = dt_s;
    return cfg;
}

botlab_pid_config_t config(float kp, float ki, float kd, float limit = 10.0f)
{
    botlab_pid_config_t cfg = pid_defaults(kDt);
    cfg.kp = kp;
    cfg.ki = ki;
    cfg.kd = kd;
    cfg.out_min = -limit;
    cfg.out_max = limit;
    cfg.integral_min = -limit;
    cfg.integral_max = limit;
    return cfg;
}

botlab_pid_t make_pid(const botlab_pid_config_t &cfg)
{
    botlab_pid_t pid{};
    EXPECT_EQ(botlab_pid_init(&pid, &cfg), BOTLAB_OK);
    return pid;
}

// Writes an arbitrary integer into an enum field, the way a corrupted config
// or a foreign caller would (the C side reads it as its compatible integer).
template <typename Enum> void set_raw(Enum &field, int value)
{
    static_assert(sizeof(Enum) == sizeof(int), "enum stored as int");
    std::memcpy(&field, &value, sizeof value);
}

// Pure I controller, ki = 8, dt = 1/64, out limits +-1: e = +1 for 40 steps
// (increment ki e dt = 0.125 per step, the output saturates at step 8), then
// e = -1 for 40 steps.  Returns the outputs of the reversed phase.
struct WindupRun {
    float integral_after_saturation;
    std::vector<float> saturated_outputs;
    std::vector<float> recovery;
};

WindupRun run_windup(botlab_pid_antiwindup_t mode, float integral_limit, float tracking_time_s)
{
    botlab_pid_config_t cfg = config(0.0f, 8.0f, 0.0f, 1.0f);
    cfg.integral_min = -integral_limit;
    cfg.integral_max = integral_limit;
    cfg.antiwindup = mode;
    cfg.tracking_time_s = tracking_time_s;
    botlab_pid_t pid = make_pid(cfg);
    WindupRun run{};
    for (int k = 0; k < 40; ++k) {
        run.saturated_outputs.push_back(botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f));
    }
    run.integral_after_saturation = botlab_pid_integral(&pid);
    for (int k = 0; k < 40; ++k) {
        run.recovery.push_back(botlab_pid_step(&pid, -1.0f, 0.0f, 0.0f));
    }
    return run;
}

// Number of reversed steps during which the output stays at the limit.
int steps_at_limit(const std::vector<float> &recovery)
{
    int n = 0;
    while (n < static_cast<int>(recovery.size()) && recovery[n] >= 1.0f) {
        ++n;
    }
    return n;
}

} // namespace

// --- configuration -------------------------------------------------------

TEST(Pid, DefaultConfigIsDocumentedAndValid)
{
    const botlab_pid_config_t cfg = pid_defaults(0.02f);
    EXPECT_EQ(cfg.kp, 0.0f);
    EXPECT_EQ(cfg.ki, 0.0f);
    EXPECT_EQ(cfg.kd, 0.0f);
    EXPECT_EQ(cfg.dt_s, 0.02f);
    EXPECT_EQ(cfg.d_cutoff_hz, 0.0f);
    EXPECT_EQ(cfg.out_min, -1.0f);
    EXPECT_EQ(cfg.out_max, 1.0f);
    EXPECT_EQ(cfg.integral_min, -1.0f);
    EXPECT_EQ(cfg.integral_max, 1.0f);
    EXPECT_EQ(cfg.tracking_time_s, 0.0f);
    EXPECT_EQ(cfg.antiwindup, BOTLAB_PID_ANTIWINDUP_CLAMP);
    EXPECT_EQ(cfg.derivative, BOTLAB_PID_DERIVATIVE_ON_MEASUREMENT);
        EXPECT_EQ(botlab_test::refusal(botlab_pid_validate, cfg).path, "");
    EXPECT_EQ(botlab_pid_validate(&cfg, nullptr), BOTLAB_OK);
}

TEST(Pid, InitRefusesNonPositivePeriod)
{
    for (float dt : {0.0f, -0.0f, -0.02f}) {
        const botlab_pid_config_t cfg = pid_defaults(dt);
        botlab_pid_t pid{};
        EXPECT_EQ(botlab_pid_init(&pid, &cfg), BOTLAB_ERR_PERIOD) << "dt = " << dt;
        const botlab_test::Refusal refused = botlab_test::refusal(botlab_pid_validate, cfg);
        EXPECT_EQ(refused.status, BOTLAB_ERR_PERIOD);
        EXPECT_EQ(refused.path, "dt_s");
    }
}

TEST(Pid, EveryInvalidFieldHasItsStatusAndName)
{
    // A valid, non-default base: dt = 10 ms, so Nyquist = 1 / (2 dt) = 50 Hz.
    botlab_pid_config_t base = pid_defaults(0.01f);
    base.kp = 1.0f;
    base.ki = 1.0f;
    base.kd = 0.1f;
    base.d_cutoff_hz = 10.0f;
    base.integral_min = -0.5f;
    base.integral_max = 0.5f;
    base.antiwindup = BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION;
    base.derivative = BOTLAB_PID_DERIVATIVE_ON_ERROR;
    ASSERT_EQ(botlab_pid_validate(&base, nullptr), BOTLAB_OK);

    using Mutation = std::function<void(botlab_pid_config_t &)>;
    struct Case {
        const char *what;
        Mutation mutate;
        botlab_status_t status;
        const char *field;
    };
    const float nyquist = 1.0f / (2.0f * 0.01f);
    const std::vector<Case> cases = {
        {"kp < 0", [](auto &c) { c.kp = -1.0f; }, BOTLAB_ERR_GAIN, "kp"},
        {"kp NaN", [](auto &c) { c.kp = kNaN; }, BOTLAB_ERR_NONFINITE, "kp"},
        {"kp inf", [](auto &c) { c.kp = kInf; }, BOTLAB_ERR_NONFINITE, "kp"},
        {"ki < 0", [](auto &c) { c.ki = -0.5f; }, BOTLAB_ERR_GAIN, "ki"},
        {"ki NaN", [](auto &c) { c.ki = kNaN; }, BOTLAB_ERR_NONFINITE, "ki"},
        {"ki inf", [](auto &c) { c.ki = kInf; }, BOTLAB_ERR_NONFINITE, "ki"},
        {"kd < 0", [](auto &c) { c.kd = -1e-3f; }, BOTLAB_ERR_GAIN, "kd"},
        {"kd NaN", [](auto &c) { c.kd = kNaN; }, BOTLAB_ERR_NONFINITE, "kd"},
        {"kd -inf", [](auto &c) { c.kd = -kInf; }, BOTLAB_ERR_NONFINITE, "kd"},
        {"dt 0", [](auto &c) { c.dt_s = 0.0f; }, BOTLAB_ERR_PERIOD, "dt_s"},
        {"dt < 0", [](auto &c) { c.dt_s = -0.01f; }, BOTLAB_ERR_PERIOD, "dt_s"},
        {"dt NaN", [](auto &c) { c.dt_s = kNaN; }, BOTLAB_ERR_NONFINITE, "dt_s"},
        {"dt inf", [](auto &c) { c.dt_s = kInf; }, BOTLAB_ERR_NONFINITE, "dt_s"},
        {"d_cutoff at Nyquist", [=](auto &c) { c.d_cutoff_hz = nyquist; }, BOTLAB_ERR_NYQUIST,
         "d_cutoff_hz"},
        {"d_cutoff above Nyquist", [](auto &c) { c.d_cutoff_hz = 80.0f; }, BOTLAB_ERR_NYQUIST,
         "d_cutoff_hz"},
        {"d_cutoff < 0", [](auto &c) { c.d_cutoff_hz = -1.0f; }, BOTLAB_ERR_NYQUIST,
         "d_cutoff_hz"},
        {"d_cutoff NaN", [](auto &c) { c.d_cutoff_hz = kNaN; }, BOTLAB_ERR_NONFINITE,
         "d_cutoff_hz"},
        {"out_min NaN", [](auto &c) { c.out_min = kNaN; }, BOTLAB_ERR_NONFINITE, "out_min"},
        {"out_min -inf", [](auto &c) { c.out_min = -kInf; }, BOTLAB_ERR_NONFINITE, "out_min"},
        {"out_max inf", [](auto &c) { c.out_max = kInf; }, BOTLAB_ERR_NONFINITE, "out_max"},
        {"out_min > out_max", [](auto &c) { c.out_min = 2.0f; }, BOTLAB_ERR_LIMITS, "out_min"},
        {"integral_min NaN", [](auto &c) { c.integral_min = kNaN; }, BOTLAB_ERR_NONFINITE,
         "integral_min"},
        {"integral_max inf", [](auto &c) { c.integral_max = kInf; }, BOTLAB_ERR_NONFINITE,
         "integral_max"},
        {"integral_min > integral_max", [](auto &c) { c.integral_min = 0.75f; },
         BOTLAB_ERR_LIMITS, "integral_min"},
        {"tracking_time < 0", [](auto &c) { c.tracking_time_s = -0.1f; }, BOTLAB_ERR_GAIN,
         "tracking_time_s"},
        {"tracking_time NaN", [](auto &c) { c.tracking_time_s = kNaN; }, BOTLAB_ERR_NONFINITE,
         "tracking_time_s"},
        {"antiwindup 4", [](auto &c) { set_raw(c.antiwindup, 4); }, BOTLAB_ERR_MODE,
         "antiwindup"},
        {"antiwindup -1", [](auto &c) { set_raw(c.antiwindup, -1); }, BOTLAB_ERR_MODE,
         "antiwindup"},
        {"derivative 2", [](auto &c) { set_raw(c.derivative, 2); }, BOTLAB_ERR_MODE,
         "derivative"},
        {"derivative -1", [](auto &c) { set_raw(c.derivative, -1); }, BOTLAB_ERR_MODE,
         "derivative"},
    };
    std::set<botlab_status_t> seen;
    for (const Case &tc : cases) {
        SCOPED_TRACE(tc.what);
        botlab_pid_config_t cfg = base;
        tc.mutate(cfg);
        const botlab_test::Refusal refused = botlab_test::refusal(botlab_pid_validate, cfg);
        EXPECT_EQ(refused.status, tc.status);
        EXPECT_EQ(refused.path, tc.field);
        botlab_pid_t pid{};
        EXPECT_EQ(botlab_pid_init(&pid, &cfg), tc.status);
        seen.insert(tc.status);
    }
    // Six distinct fault kinds, one status each.
    EXPECT_EQ(seen.size(), 6u);
}

TEST(Pid, BoundaryConfigsAccepted)
{
    // Just below Nyquist, equal limits and zero gains are all legal.
    botlab_pid_config_t cfg = pid_defaults(0.01f);
    cfg.d_cutoff_hz = std::nextafter(1.0f / (2.0f * 0.01f), 0.0f);
    cfg.out_min = cfg.out_max = 0.25f;
    cfg.integral_min = cfg.integral_max = 0.0f;
        EXPECT_EQ(botlab_test::refusal(botlab_pid_validate, cfg).path, "");
    EXPECT_EQ(botlab_pid_validate(&cfg, nullptr), BOTLAB_OK);
    botlab_pid_t pid = make_pid(cfg);
    // out_min == out_max: the output is that value whatever the error.
    EXPECT_EQ(botlab_pid_step(&pid, 5.0f, 0.0f, 0.0f), 0.25f);
}

TEST(Pid, NullRefused)
{
    botlab_field_path_t where{};
    EXPECT_EQ(botlab_pid_validate(nullptr, &where), BOTLAB_ERR_NULL);
    const botlab_test::Refusal refused{BOTLAB_ERR_NULL, where.path};
    EXPECT_EQ(refused.status, BOTLAB_ERR_NULL);
    EXPECT_EQ(refused.path, "cfg");
    const botlab_pid_config_t cfg = pid_defaults(0.01f);
    botlab_pid_t pid{};
    EXPECT_EQ(botlab_pid_init(nullptr, &cfg), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_pid_init(&pid, nullptr), BOTLAB_ERR_NULL);
    float out = 0.0f;
    EXPECT_EQ(botlab_pid_step_checked(nullptr, 0.0f, 0.0f, 0.0f, &out), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_pid_set_gains(nullptr, 1.0f, 0.0f, 0.0f), BOTLAB_ERR_NULL);
}

TEST(Pid, InitFailureLeavesStateUntouched)
{
    botlab_pid_t pid = make_pid(config(1.0f, 0.0f, 0.0f));
    botlab_pid_step(&pid, 0.5f, 0.0f, 0.0f); // P = 1 * 0.5
    botlab_pid_config_t bad = config(2.0f, 0.0f, 0.0f);
    bad.dt_s = 0.0f;
    EXPECT_EQ(botlab_pid_init(&pid, &bad), BOTLAB_ERR_PERIOD);
    EXPECT_EQ(botlab_pid_output(&pid), 0.5f);
    EXPECT_EQ(pid.cfg.kp, 1.0f);
    EXPECT_EQ(pid.cfg.dt_s, kDt);
}

// --- P, I, limits, feed-forward -----------------------------------------

TEST(Pid, PureProportional)
{
    // u = kp e: 1.5 * (1 - 0.25) = 1.125, then 1.5 * (1 - 1.25) = -0.375.
    botlab_pid_t pid = make_pid(config(1.5f, 0.0f, 0.0f));
    EXPECT_EQ(botlab_pid_step(&pid, 1.0f, 0.25f, 0.0f), 1.125f);
    EXPECT_EQ(pid.p_term, 1.125f);
    EXPECT_EQ(botlab_pid_step(&pid, 1.0f, 1.25f, 0.0f), -0.375f);
    EXPECT_EQ(botlab_pid_integral(&pid), 0.0f);
}

TEST(Pid, PureIntegralRamp)
{
    // ki = 8, e = 0.5, dt = 1/64: I[k] = ki e dt k = 0.0625 k, and u = I[k]
    // (this step's error is integrated before the output is formed).
    botlab_pid_t pid = make_pid(config(0.0f, 8.0f, 0.0f));
    for (int k = 1; k <= 20; ++k) {
        const float out = botlab_pid_step(&pid, 0.5f, 0.0f, 0.0f);
        EXPECT_EQ(botlab_pid_integral(&pid), 0.0625f * static_cast<float>(k)) << "k = " << k;
        EXPECT_EQ(out, 0.0625f * static_cast<float>(k)) << "k = " << k;
    }
}

TEST(Pid, IntegralClampedToItsLimits)
{
    // ki = 8, e = +1: +0.125 per step, reaches integral_max = 0.5 at step 4 and
    // stays there; the output 0.5 is below out_max = 1, so the integral limit,
    // not the output limit, is what holds it.  Then e = -1: -0.125 per step
    // from 0.5 reaches integral_min = -0.25 after 6 steps and stays there.
    botlab_pid_config_t cfg = config(0.0f, 8.0f, 0.0f, 1.0f);
    cfg.integral_min = -0.25f;
    cfg.integral_max = 0.5f;
    botlab_pid_t pid = make_pid(cfg);
    for (int k = 0; k < 20; ++k) {
        botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f);
    }
    EXPECT_EQ(botlab_pid_integral(&pid), 0.5f);
    EXPECT_EQ(botlab_pid_output(&pid), 0.5f);
    for (int k = 0; k < 20; ++k) {
        botlab_pid_step(&pid, -1.0f, 0.0f, 0.0f);
    }
    EXPECT_EQ(botlab_pid_integral(&pid), -0.25f);
    EXPECT_EQ(botlab_pid_output(&pid), -0.25f);
}

TEST(Pid, OutputLimits)
{
    // kp = 2 with out in [-0.5, 0.75]: e = 1 -> u = 2 -> 0.75; e = -1 -> -2 -> -0.5;
    // e = 0.25 -> 0.5, inside.
    botlab_pid_config_t cfg = config(2.0f, 0.0f, 0.0f);
    cfg.out_min = -0.5f;
    cfg.out_max = 0.75f;
    botlab_pid_t pid = make_pid(cfg);
    EXPECT_EQ(botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f), 0.75f);
    EXPECT_EQ(botlab_pid_step(&pid, -1.0f, 0.0f, 0.0f), -0.5f);
    EXPECT_EQ(botlab_pid_step(&pid, 0.25f, 0.0f, 0.0f), 0.5f);
}

TEST(Pid, FeedforwardAddedBeforeSaturation)
{
    // kp = 1, out +-1.  e = 0.5, ff = 0.25: u = 0.75.
    // e = 0.5, ff = 0.75: u = 1.25 -> 1.  Were ff added after the clamp the
    // result would be clamp(0.5) + 0.75 = 1.25, beyond the limit.
    botlab_pid_t pid = make_pid(config(1.0f, 0.0f, 0.0f, 1.0f));
    EXPECT_EQ(botlab_pid_step(&pid, 0.5f, 0.0f, 0.25f), 0.75f);
    EXPECT_EQ(botlab_pid_step(&pid, 0.5f, 0.0f, 0.75f), 1.0f);
    EXPECT_EQ(botlab_pid_step(&pid, -0.5f, 0.0f, -0.75f), -1.0f);
    // ff alone (zero error) is passed through: u = 0.5.
    EXPECT_EQ(botlab_pid_step(&pid, 0.0f, 0.0f, 0.5f), 0.5f);
}

// --- anti-windup ---------------------------------------------------------
//
// Scenario of run_windup: pure I, ki = 8, dt = 1/64, out +-1, e = +1 for 40
// steps then e = -1.  Each step moves the integral by ki |e| dt = 0.125; the
// output reaches the limit 1 at step 8.  Recovery delay = number of reversed
// steps still at the limit.

TEST(Pid, WindupNoneDelaysRecovery)
{
    // NONE: the accumulator integrates all 40 steps: 40 * 0.125 = 5, although
    // only clamp(5, -1, 1) = 1 reaches u.  After the reversal it must unwind
    // (5 - 1) / 0.125 = 32 steps before u leaves 1; step 33 gives 5 - 33 * 0.125
    // = 0.875.
    const WindupRun run = run_windup(BOTLAB_PID_ANTIWINDUP_NONE, 1.0f, 0.0f);
    EXPECT_EQ(run.integral_after_saturation, 5.0f);
    EXPECT_EQ(run.saturated_outputs.back(), 1.0f);
    EXPECT_EQ(steps_at_limit(run.recovery), 32);
    EXPECT_EQ(run.recovery[32], 0.875f);
}

TEST(Pid, WindupClampRecoversAtOnce)
{
    // CLAMP with integral limits = output limits: the stored integral stops at
    // 1, so the first reversed step gives 1 - 0.125 = 0.875: no delay.
    const WindupRun run = run_windup(BOTLAB_PID_ANTIWINDUP_CLAMP, 1.0f, 0.0f);
    EXPECT_EQ(run.integral_after_saturation, 1.0f);
    EXPECT_EQ(run.saturated_outputs.back(), 1.0f);
    EXPECT_EQ(steps_at_limit(run.recovery), 0);
    EXPECT_EQ(run.recovery[0], 0.875f);
    EXPECT_EQ(run.recovery[1], 0.75f);
}

TEST(Pid, WindupClampOnlyAsGoodAsItsIntegralLimits)
{
    // CLAMP with integral limits +-10, wider than the output: 40 * 0.125 = 5 < 10
    // is stored, and the recovery is delayed (5 - 1) / 0.125 = 32 steps, like NONE.
    const WindupRun run = run_windup(BOTLAB_PID_ANTIWINDUP_CLAMP, 10.0f, 0.0f);
    EXPECT_EQ(run.integral_after_saturation, 5.0f);
    EXPECT_EQ(steps_at_limit(run.recovery), 32);
}

TEST(Pid, WindupConditionalRecoversAtOnce)
{
    // CONDITIONAL with integral limits +-10 (so only the condition acts):
    // steps 1..8 integrate up to u0 = 0.875 -> 1.0; from step 9 u0 = 1 >= out_max
    // with a positive increment, so integration is skipped: I stays 1.
    // Reversed: the increment is negative, integration resumes: 0.875 at once.
    const WindupRun run = run_windup(BOTLAB_PID_ANTIWINDUP_CONDITIONAL, 10.0f, 0.0f);
    EXPECT_EQ(run.integral_after_saturation, 1.0f);
    EXPECT_EQ(run.saturated_outputs[7], 1.0f);
    EXPECT_EQ(steps_at_limit(run.recovery), 0);
    EXPECT_EQ(run.recovery[0], 0.875f);
}

TEST(Pid, WindupBackCalculationRecoversAtOnce)
{
    // BACK_CALCULATION, integral limits +-10, Tt = dt: gain dt / Tt = 1.
    // Step 9: I = 1 + 0.125 = 1.125, u = 1.125, out = 1, I += 1 * (1 - 1.125) -> 1.
    // So I stays 1, and the first reversed step gives 0.875: no delay.
    const WindupRun run = run_windup(BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION, 10.0f, kDt);
    EXPECT_EQ(run.integral_after_saturation, 1.0f);
    EXPECT_EQ(steps_at_limit(run.recovery), 0);
    EXPECT_EQ(run.recovery[0], 0.875f);
}

TEST(Pid, WindupBackCalculationSlowTrackingBoundsWindup)
{
    // Tt = 2 dt, gain g = 1/2.  Saturated fixed point: 0 = inc + g (1 - I - inc)
    // with inc = 0.125 -> I* = 1 + inc (1/g - 1) = 1.125 (= 1 + ki e (Tt - dt)),
    // reached geometrically (error halves each step, 32 steps ~ 2^-32).
    // Reversed: step 1 gives I* - 0.125 = 1.0 (still at the limit), step 2 gives
    // 0.875: a delay of (I* - 1) / 0.125 = 1 step, against 32 for NONE.
    const WindupRun run = run_windup(BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION, 10.0f, 2.0f * kDt);
    EXPECT_NEAR(run.integral_after_saturation, 1.125f, 1e-6);
    EXPECT_NEAR(run.recovery[0], 1.0f, 1e-6);
    EXPECT_NEAR(run.recovery[1], 0.875f, 1e-6);
}

TEST(Pid, BackCalculationUpdateOnOneStep)
{
    // kp = 1, ki = 4, Tt = 1/16 s, dt = 1/64: gain dt / Tt = 0.25.  Preloaded
    // I = 0.75.  e = 1: P = 1, I = 0.75 + 4 * 1/64 = 0.8125, u = 1.8125, out = 1,
    // then I += 0.25 * (1 - 1.8125) = -0.203125 -> 0.609375.
    botlab_pid_config_t cfg = config(1.0f, 4.0f, 0.0f, 1.0f);
    cfg.integral_min = -10.0f;
    cfg.integral_max = 10.0f;
    cfg.antiwindup = BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION;
    cfg.tracking_time_s = 0.0625f;
    botlab_pid_t pid = make_pid(cfg);
    botlab_pid_reset_to(&pid, 0.75f, 0.0f);
    EXPECT_EQ(botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f), 1.0f);
    EXPECT_EQ(botlab_pid_integral(&pid), 0.609375f);
}

TEST(Pid, BackCalculationWithDefaultTrackingTime)
{
    // kp = 2, ki = 8, kd = 0: default Tt = Ti = kp / ki = 0.25 s, gain
    // dt / Tt = 1/16.  Preloaded I = 0.5.  e = 1: P = 2, I = 0.5 + 8/64 = 0.625,
    // u = 2.625, out = 1, I += (1 - 2.625) / 16 = -0.1015625 -> 0.5234375.
    botlab_pid_config_t cfg = config(2.0f, 8.0f, 0.0f, 1.0f);
    cfg.antiwindup = BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION;
    botlab_pid_t pid = make_pid(cfg);
    botlab_pid_reset_to(&pid, 0.5f, 0.0f);
    EXPECT_EQ(botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f), 1.0f);
    EXPECT_EQ(botlab_pid_integral(&pid), 0.5234375f);
}

TEST(Pid, DefaultTrackingTime)
{
    botlab_pid_config_t cfg = config(2.0f, 8.0f, 0.5f);
    cfg.antiwindup = BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION;
    // Ti = kp/ki = 0.25, Td = kd/kp = 0.25: sqrt(Ti Td) = sqrt(kd/ki) = 0.25 s,
    // gain dt / Tt = (1/64) / 0.25 = 1/16.
    botlab_pid_t pid = make_pid(cfg);
    EXPECT_EQ(pid.tracking_time_s, 0.25f);
    EXPECT_EQ(pid.tracking_gain, 0.0625f);

    // kd = 0: Tt = Ti = kp / ki = 4 / 8 = 0.5 s (sqrt(kd/ki) would be 0).
    cfg.kd = 0.0f;
    cfg.kp = 4.0f;
    pid = make_pid(cfg);
    EXPECT_EQ(pid.tracking_time_s, 0.5f);

    // A given Tt is kept: 0.5 s, gain (1/64) / 0.5 = 1/32.
    cfg.tracking_time_s = 0.5f;
    cfg.kd = 0.5f;
    pid = make_pid(cfg);
    EXPECT_EQ(pid.tracking_time_s, 0.5f);
    EXPECT_EQ(pid.tracking_gain, 0.03125f);

    // ki = 0: Ti = kp / 0 = inf, nothing to track, gain 0.
    cfg.tracking_time_s = 0.0f;
    cfg.ki = 0.0f;
    pid = make_pid(cfg);
    EXPECT_TRUE(std::isinf(pid.tracking_time_s));
    EXPECT_EQ(pid.tracking_gain, 0.0f);

    // Pure I (kp = kd = 0): Ti = 0 < dt, gain capped at 1 (track in one step).
    cfg = config(0.0f, 8.0f, 0.0f);
    cfg.antiwindup = BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION;
    pid = make_pid(cfg);
    EXPECT_EQ(pid.tracking_time_s, 0.0f);
    EXPECT_EQ(pid.tracking_gain, 1.0f);
}

TEST(Pid, SetGainsReResolvesDefaultTrackingTime)
{
    // (2, 8, 0.5): Tt = 0.25 s; set_gains(4, 8, 0): Tt = Ti = 4/8 = 0.5 s.
    botlab_pid_config_t cfg = config(2.0f, 8.0f, 0.5f);
    cfg.antiwindup = BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION;
    botlab_pid_t pid = make_pid(cfg);
    ASSERT_EQ(botlab_pid_set_gains(&pid, 4.0f, 8.0f, 0.0f), BOTLAB_OK);
    EXPECT_EQ(pid.tracking_time_s, 0.5f);
    EXPECT_EQ(pid.tracking_gain, 0.03125f);
}

// --- derivative ----------------------------------------------------------

TEST(Pid, DerivativeKickOnlyOnError)
{
    // kd = 0.25, unfiltered.  Step 1 (sp 0, meas 0) seeds the history.
    // Step 2: set-point jumps to 1, measurement stays 0.
    //   on error:       de/dt = (1 - 0) / (1/64) = 64  -> D = 0.25 * 64 = 16
    //   on measurement: d(-meas)/dt = 0                -> D = 0
    for (auto mode : {BOTLAB_PID_DERIVATIVE_ON_ERROR, BOTLAB_PID_DERIVATIVE_ON_MEASUREMENT}) {
        botlab_pid_config_t cfg = config(0.0f, 0.0f, 0.25f, 100.0f);
        cfg.derivative = mode;
        botlab_pid_t pid = make_pid(cfg);
        EXPECT_EQ(botlab_pid_step(&pid, 0.0f, 0.0f, 0.0f), 0.0f);
        const float expected = (mode == BOTLAB_PID_DERIVATIVE_ON_ERROR) ? 16.0f : 0.0f;
        EXPECT_EQ(botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f), expected) << "mode " << mode;
        EXPECT_EQ(pid.d_term, expected);
    }
}

TEST(Pid, DerivativeModesAgreeForConstantSetpoint)
{
    // Constant set-point 1, measurement 0 -> 0.5: de/dt = d(-meas)/dt = -0.5 * 64
    // = -32, D = 0.25 * -32 = -8 in both modes.
    for (auto mode : {BOTLAB_PID_DERIVATIVE_ON_ERROR, BOTLAB_PID_DERIVATIVE_ON_MEASUREMENT}) {
        botlab_pid_config_t cfg = config(0.0f, 0.0f, 0.25f, 100.0f);
        cfg.derivative = mode;
        botlab_pid_t pid = make_pid(cfg);
        botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f);
        EXPECT_EQ(botlab_pid_step(&pid, 1.0f, 0.5f, 0.0f), -8.0f) << "mode " << mode;
    }
}

TEST(Pid, DerivativeZeroOnFirstStep)
{
    // No history after init: a measurement of 5 (or an error of 5) is not a
    // jump from 0.  D = 0, so u = 0.
    for (auto mode : {BOTLAB_PID_DERIVATIVE_ON_ERROR, BOTLAB_PID_DERIVATIVE_ON_MEASUREMENT}) {
        botlab_pid_config_t cfg = config(0.0f, 0.0f, 0.25f, 100.0f);
        cfg.derivative = mode;
        botlab_pid_t pid = make_pid(cfg);
        EXPECT_EQ(botlab_pid_step(&pid, 0.0f, 5.0f, 0.0f), 0.0f) << "mode " << mode;
    }
}

TEST(Pid, DerivativeFilterAfterOneAndTwoSteps)
{
    // d_cutoff = 4 Hz, dt = 1/64: alpha = 1 - exp(-2 pi 4 / 64) = 1 - exp(-pi/8).
    // Measurement 0, -0.5, -1.0: slope of -meas = 0.5 * 64 = 32 per step.
    // Filter from 0: y1 = alpha * 32, y2 = 32 (1 - (1 - alpha)^2).
    // D = kd y with kd = 0.25.
    botlab_pid_config_t cfg = config(0.0f, 0.0f, 0.25f, 100.0f);
    cfg.d_cutoff_hz = 4.0f;
    botlab_pid_t pid = make_pid(cfg);
    const double alpha = 1.0 - std::exp(-kPi / 8.0);
    EXPECT_EQ(botlab_pid_step(&pid, 0.0f, 0.0f, 0.0f), 0.0f);
    EXPECT_NEAR(botlab_pid_step(&pid, 0.0f, -0.5f, 0.0f), 0.25 * alpha * 32.0, 1e-5);
    EXPECT_NEAR(pid.d_term, 0.25 * alpha * 32.0, 1e-5);
    EXPECT_NEAR(botlab_pid_step(&pid, 0.0f, -1.0f, 0.0f),
                0.25 * 32.0 * (1.0 - (1.0 - alpha) * (1.0 - alpha)), 1e-5);
}

// --- gains, reset --------------------------------------------------------

TEST(Pid, SetGainsWithoutBump)
{
    // kp = 1, ki = 8; four steps of e = 0.5 store I = 4 * 8 * 0.5 / 64 = 0.25.
    // With e = 0 the output is I = 0.25.  Changing ki to 2 keeps the stored
    // term, so the next zero-error output is still 0.25 (an integral stored as
    // sum(e dt) = 0.03125 would jump to 2 * 0.03125 = 0.0625).
    // Then e = 0.5: I = 0.25 + 2 * 0.5 / 64 = 0.265625, u = 0.5 + 0.265625.
    botlab_pid_t pid = make_pid(config(1.0f, 8.0f, 0.0f));
    for (int k = 0; k < 4; ++k) {
        botlab_pid_step(&pid, 0.5f, 0.0f, 0.0f);
    }
    EXPECT_EQ(botlab_pid_step(&pid, 0.0f, 0.0f, 0.0f), 0.25f);
    ASSERT_EQ(botlab_pid_set_gains(&pid, 1.0f, 2.0f, 0.0f), BOTLAB_OK);
    EXPECT_EQ(botlab_pid_step(&pid, 0.0f, 0.0f, 0.0f), 0.25f);
    EXPECT_EQ(botlab_pid_step(&pid, 0.5f, 0.0f, 0.0f), 0.765625f);
}

TEST(Pid, SetGainsRefusesInvalidAndKeepsState)
{
    botlab_pid_t pid = make_pid(config(1.0f, 8.0f, 0.25f));
    botlab_pid_step(&pid, 0.5f, 0.0f, 0.0f);
    const botlab_pid_t before = pid;
    struct Case {
        float kp, ki, kd;
        botlab_status_t status;
    };
    for (const Case &c : {Case{-1.0f, 8.0f, 0.25f, BOTLAB_ERR_GAIN},
                          Case{1.0f, -8.0f, 0.25f, BOTLAB_ERR_GAIN},
                          Case{1.0f, 8.0f, -0.25f, BOTLAB_ERR_GAIN},
                          Case{kNaN, 8.0f, 0.25f, BOTLAB_ERR_NONFINITE},
                          Case{1.0f, kInf, 0.25f, BOTLAB_ERR_NONFINITE},
                          Case{1.0f, 8.0f, -kInf, BOTLAB_ERR_NONFINITE}}) {
        EXPECT_EQ(botlab_pid_set_gains(&pid, c.kp, c.ki, c.kd), c.status);
        EXPECT_EQ(pid.cfg.kp, 1.0f);
        EXPECT_EQ(pid.cfg.ki, 8.0f);
        EXPECT_EQ(pid.cfg.kd, 0.25f);
        EXPECT_EQ(pid.integral, before.integral);
        EXPECT_EQ(pid.tracking_gain, before.tracking_gain);
        EXPECT_EQ(pid.output, before.output);
    }
}

TEST(Pid, ResetClearsState)
{
    // After reset: integral 0, output clamp(0) = 0, no derivative history, so
    // a step with e = 0 and measurement 3 (a jump from the last -1) gives 0.
    botlab_pid_t pid = make_pid(config(1.0f, 8.0f, 0.25f));
    for (int k = 0; k < 5; ++k) {
        botlab_pid_step(&pid, 1.0f, -1.0f, 0.0f);
    }
    ASSERT_NE(botlab_pid_integral(&pid), 0.0f);
    botlab_pid_reset(&pid);
    EXPECT_EQ(botlab_pid_integral(&pid), 0.0f);
    EXPECT_EQ(botlab_pid_output(&pid), 0.0f);
    EXPECT_EQ(botlab_pid_step(&pid, 3.0f, 3.0f, 0.0f), 0.0f);
}

TEST(Pid, ResetOutputIsClampedZero)
{
    // out in [0.25, 1]: clamp(0) = 0.25.
    botlab_pid_config_t cfg = config(1.0f, 0.0f, 0.0f);
    cfg.out_min = 0.25f;
    cfg.out_max = 1.0f;
    botlab_pid_t pid = make_pid(cfg);
    EXPECT_EQ(botlab_pid_output(&pid), 0.25f);
    botlab_pid_step(&pid, 0.75f, 0.0f, 0.0f);
    botlab_pid_reset(&pid);
    EXPECT_EQ(botlab_pid_output(&pid), 0.25f);
}

TEST(Pid, ResetToIsBumpless)
{
    // reset_to(0.5, ff = 0.125): I = 0.5 - 0.125 = 0.375.  Next step with
    // e = 0 (sp = meas = 3) and ff = 0.125: P = 0, D = 0 (history cleared, so
    // meas 3 is no jump), u = 0.375 + 0.125 = 0.5: the output does not move.
    botlab_pid_t pid = make_pid(config(2.0f, 8.0f, 0.5f, 1.0f));
    for (int k = 0; k < 3; ++k) {
        botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f);
    }
    botlab_pid_reset_to(&pid, 0.5f, 0.125f);
    EXPECT_EQ(botlab_pid_output(&pid), 0.5f);
    EXPECT_EQ(botlab_pid_integral(&pid), 0.375f);
    EXPECT_EQ(botlab_pid_step(&pid, 3.0f, 3.0f, 0.125f), 0.5f);
}

TEST(Pid, ResetToBeyondLimitsIsClamped)
{
    // reset_to(1.5, 0) with out +-1: output clamp(1.5) = 1, I = 1 - 0 = 1, so
    // the next zero-error step gives 1, not 1.5 and not a wound-up integral.
    botlab_pid_t pid = make_pid(config(2.0f, 8.0f, 0.0f, 1.0f));
    botlab_pid_reset_to(&pid, 1.5f, 0.0f);
    EXPECT_EQ(botlab_pid_output(&pid), 1.0f);
    EXPECT_EQ(botlab_pid_integral(&pid), 1.0f);
    EXPECT_EQ(botlab_pid_step(&pid, 0.0f, 0.0f, 0.0f), 1.0f);
}

TEST(Pid, ResetToNonFiniteIgnored)
{
    botlab_pid_t pid = make_pid(config(2.0f, 8.0f, 0.0f, 1.0f));
    botlab_pid_reset_to(&pid, 0.5f, 0.0f);
    for (float bad : {kNaN, kInf, -kInf}) {
        botlab_pid_reset_to(&pid, bad, 0.0f);
        botlab_pid_reset_to(&pid, 0.25f, bad);
        EXPECT_EQ(botlab_pid_output(&pid), 0.5f);
        EXPECT_EQ(botlab_pid_integral(&pid), 0.5f);
    }
}

// --- non-finite input ----------------------------------------------------

namespace {

enum class Input { Setpoint, Measurement, Feedforward };

// A PID (P, I, D, ff) runs a few steps, then gets one bad value on one input.
// The step is refused (NONFINITE), returns the previous output, and leaves the
// state alone: a twin that never saw the bad value then steps identically.
void expect_held(Input which, float bad)
{
    const botlab_pid_config_t cfg = config(1.0f, 8.0f, 0.25f, 1.0f);
    botlab_pid_t pid = make_pid(cfg);
    botlab_pid_t twin = make_pid(cfg);
    for (int k = 0; k < 3; ++k) {
        const float m = 0.125f * static_cast<float>(k);
        botlab_pid_step(&pid, 0.5f, m, 0.125f);
        botlab_pid_step(&twin, 0.5f, m, 0.125f);
    }
    const float previous = botlab_pid_output(&pid);
    const float integral = botlab_pid_integral(&pid);
    float sp = 0.5f, meas = 0.5f, ff = 0.125f;
    (which == Input::Setpoint ? sp : which == Input::Measurement ? meas : ff) = bad;
    float out = -123.0f;
    EXPECT_EQ(botlab_pid_step_checked(&pid, sp, meas, ff, &out), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(out, previous);
    EXPECT_TRUE(std::isfinite(out));
    EXPECT_GE(out, cfg.out_min);
    EXPECT_LE(out, cfg.out_max);
    EXPECT_EQ(botlab_pid_step(&pid, sp, meas, ff), previous);
    EXPECT_EQ(botlab_pid_integral(&pid), integral);
    EXPECT_EQ(botlab_pid_step(&pid, 0.5f, 0.5f, 0.125f), botlab_pid_step(&twin, 0.5f, 0.5f, 0.125f));
}

} // namespace

TEST(Pid, NonFiniteSetpointHeld)
{
    for (float bad : {kNaN, kInf, -kInf}) {
        SCOPED_TRACE(bad);
        expect_held(Input::Setpoint, bad);
    }
}

TEST(Pid, NonFiniteMeasurementHeld)
{
    for (float bad : {kNaN, kInf, -kInf}) {
        SCOPED_TRACE(bad);
        expect_held(Input::Measurement, bad);
    }
}

TEST(Pid, NonFiniteFeedforwardHeld)
{
    for (float bad : {kNaN, kInf, -kInf}) {
        SCOPED_TRACE(bad);
        expect_held(Input::Feedforward, bad);
    }
}

TEST(Pid, NonFiniteHeldAtSaturatedOutput)
{
    // Saturated at out_max = 1 (kp = 4, e = 1 -> u = 4); a NaN measurement
    // returns that 1: finite and within the limits.
    botlab_pid_t pid = make_pid(config(4.0f, 0.0f, 0.0f, 1.0f));
    EXPECT_EQ(botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f), 1.0f);
    float out = 0.0f;
    EXPECT_EQ(botlab_pid_step_checked(&pid, 1.0f, kNaN, 0.0f, &out), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(out, 1.0f);
}

TEST(Pid, OverflowingErrorHeld)
{
    // sp = FLT_MAX, meas = -FLT_MAX: e = 2 FLT_MAX = inf in float, refused
    // like a non-finite input; the state stays as it was (output 0 after init).
    botlab_pid_t pid = make_pid(config(1.0f, 8.0f, 0.0f, 1.0f));
    float out = -1.0f;
    EXPECT_EQ(botlab_pid_step_checked(&pid, FLT_MAX, -FLT_MAX, 0.0f, &out), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(out, 0.0f);
    EXPECT_EQ(botlab_pid_integral(&pid), 0.0f);
}

TEST(Pid, CheckedStepReportsOk)
{
    // P only, e = 0.25, kp = 2: 0.5 through both entry points; out may be NULL.
    botlab_pid_t pid = make_pid(config(2.0f, 0.0f, 0.0f));
    float out = 0.0f;
    EXPECT_EQ(botlab_pid_step_checked(&pid, 0.25f, 0.0f, 0.0f, &out), BOTLAB_OK);
    EXPECT_EQ(out, 0.5f);
    EXPECT_EQ(botlab_pid_step_checked(&pid, 0.5f, 0.0f, 0.0f, nullptr), BOTLAB_OK);
    EXPECT_EQ(botlab_pid_output(&pid), 1.0f);
}

// Integral separation: with integral_band b, the error is integrated only in
// steps with |e| <= b.  Pure I (ki = 4, dt = 1/64): a step of e = 1 > b = 0.5
// adds nothing; e = 0.25 adds 4 * 0.25 / 64 = 0.015625 exactly.
TEST(PidIntegralBand, IntegratesOnlyInsideTheBand)
{
    botlab_pid_config_t c = pid_defaults(1.0f / 64.0f);
    c.ki = 4.0f;
    c.integral_band = 0.5f;
    botlab_pid_t pid;
    ASSERT_EQ(botlab_pid_init(&pid, &c), BOTLAB_OK);
    EXPECT_EQ(botlab_pid_step(&pid, 1.0f, 0.0f, 0.0f), 0.0f);
    EXPECT_EQ(botlab_pid_integral(&pid), 0.0f);
    EXPECT_EQ(botlab_pid_step(&pid, 0.25f, 0.0f, 0.0f), 0.015625f);
    EXPECT_EQ(botlab_pid_step(&pid, -0.5f, 0.0f, 0.0f), 0.015625f - 0.03125f);  // |e| == b integrates
}

TEST(PidIntegralBand, ZeroBandAlwaysIntegratesAndNegativeIsRefused)
{
    botlab_pid_config_t c = pid_defaults(1.0f / 64.0f);
    c.ki = 4.0f;
    botlab_pid_t pid;
    ASSERT_EQ(botlab_pid_init(&pid, &c), BOTLAB_OK);
    EXPECT_EQ(botlab_pid_step(&pid, 0.125f, 0.0f, 0.0f), 4.0f * 0.125f / 64.0f);
    c.integral_band = -0.1f;
    const botlab_test::Refusal refused = botlab_test::refusal(botlab_pid_validate, c);
    EXPECT_EQ(refused.status, BOTLAB_ERR_GAIN);
    EXPECT_EQ(refused.path, "integral_band");
}
