/* PID controller with feed-forward, derivative filter and anti-windup.
 *
 * Parallel form, one fixed step of dt_s:
 *     e[k]  = setpoint - measurement
 *     P     = kp e[k]
 *     I[k]  = I[k-1] + ki e[k] dt_s         (stored as the integral *term*, in
 *                                            output units, so changing ki later
 *                                            does not bump the output)
 *     D     = kd * LP( d/dt of -measurement )   derivative on measurement, or
 *             kd * LP( d/dt of e )              derivative on error
 *             (backward difference over dt_s, through the low-pass of
 *              d_cutoff_hz; zero on the first step after init/reset)
 *     u     = P + I + D + feedforward      (feed-forward added before saturation)
 *     out   = clamp(u, out_min, out_max)
 *
 * The integral term that enters u is always clamped to
 * [integral_min, integral_max].
 * Anti-windup (when out saturates):
 *   NONE:              integrate always: the stored integral (accumulator)
 *                      is never clamped and winds up freely; only its
 *                      contribution to u is clamped (control_toolbox's legacy
 *                      antiwindup = false).  After a long saturation it must
 *                      unwind back inside the limits before u moves: windup.
 *   CLAMP:             the stored integral itself is clamped to the integral
 *                      limits, the default ("integral saturation").
 *   CONDITIONAL:       skip the integration in a step where the output is
 *                      saturated and the error would drive it further out:
 *                      skipped when u0 = P + I[k-1] + D + ff >= out_max and
 *                      ki e dt_s > 0, or u0 <= out_min and ki e dt_s < 0
 *                      (tested before this step's increment, so the output
 *                      does reach the limit).  Stored integral clamped.
 *   BACK_CALCULATION:  I[k] += dt_s / tracking_time_s * (out - u), u and out
 *                      of this step; stored integral clamped.  Tracking time
 *                      0 means the default sqrt(Ti Td) = sqrt(kd/ki) with
 *                      Ti = kp/ki, Td = kd/kp, or Ti when kd == 0
 *                      (control_toolbox, Astrom); +inf (no tracking) when
 *                      ki == 0.  The gain dt_s / Tt is capped at 1 (Tt < dt_s
 *                      would overshoot the limit, Tt < dt_s/2 diverge), so a
 *                      resolved Tt of 0 (kp == kd == 0) tracks in one step.
 *
 * Integral separation (any anti-windup mode): with integral_band > 0 the
 * error is integrated only in steps where |e| <= integral_band, so a large
 * transient error (a set-point step the feed-forward already answers) does
 * not charge the integral that must then unwind slowly; 0 = always.
 *
 * Degenerate input:
 *   - any non-finite setpoint, measurement or feed-forward: the state is left
 *     unchanged and the previous output is returned (finite, within limits);
 *     the step returns BOTLAB_ERR_NONFINITE through botlab_pid_step_checked.
 *     The same holds when finite but huge inputs overflow an intermediate
 *     (e, P, D, u or the integral): the state never becomes non-finite.
 *     The held step is skipped entirely, so the next derivative difference
 *     spans two periods but is still divided by dt_s.
 *   - init refuses: dt_s <= 0 (PERIOD), negative or non-finite gains (GAIN /
 *     NONFINITE), out_min > out_max or integral_min > integral_max (LIMITS),
 *     d_cutoff_hz at/above Nyquist (NYQUIST), unknown enum (MODE), negative
 *     tracking_time_s or integral_band (GAIN); NaN or inf in any float field (NONFINITE, so
 *     limits must be finite: use +-FLT_MAX for "unlimited").
 */
#ifndef BOTLAB_PID_H
#define BOTLAB_PID_H

#include <stdbool.h>
#include "botlab/status.h"
#include "botlab/params.h"
#include "botlab/period.h"
#include "botlab/lowpass.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_PID_ANTIWINDUP_VALUES(V) \
    V(BOTLAB_PID_ANTIWINDUP_, NONE, 0, "none: the integral runs free") \
    V(BOTLAB_PID_ANTIWINDUP_, CLAMP, 1, "the integral term is clamped to its limits") \
    V(BOTLAB_PID_ANTIWINDUP_, CONDITIONAL, 2, "no integration while the output saturates the same way") \
    V(BOTLAB_PID_ANTIWINDUP_, BACK_CALCULATION, 3, "the saturation excess bleeds the integral at 1 / Tt")
typedef enum {
    BOTLAB_PID_ANTIWINDUP_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_PID_ANTIWINDUP_COUNT
} botlab_pid_antiwindup_t;

#define BOTLAB_PID_DERIVATIVE_VALUES(V) \
    V(BOTLAB_PID_DERIVATIVE_, ON_MEASUREMENT, 0, "D acts on -measurement: no kick on set-point steps") \
    V(BOTLAB_PID_DERIVATIVE_, ON_ERROR, 1, "D acts on the error")
typedef enum {
    BOTLAB_PID_DERIVATIVE_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_PID_DERIVATIVE_COUNT
} botlab_pid_derivative_t;

/* Field table (params.h).  By hand in validate, after the table:
 * d_cutoff_hz below Nyquist (the lowpass rule, NYQUIST); out_min <= out_max
 * and integral_min <= integral_max (LIMITS, naming the *_min field). */
#define BOTLAB_PID_CONFIG_FIELDS(F, E, S) \
    F(float, kp, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "output/error", \
      "proportional gain") \
    F(float, ki, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "output/(error s)", \
      "integral gain") \
    F(float, kd, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "output s/error", \
      "derivative gain") \
    BOTLAB_CONTROL_PERIOD_FIELDS(F, E, S) \
    F(float, d_cutoff_hz, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NYQUIST, "Hz", \
      "derivative low-pass cutoff, below 1 / (2 dt_s); 0 = unfiltered") \
    F(float, out_min, -1.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_LIMITS, "output", \
      "output saturation, low end") \
    F(float, out_max, 1.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_LIMITS, "output", \
      "output saturation, high end") \
    F(float, integral_min, -1.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_LIMITS, "output", \
      "clamp of the integral term, low end") \
    F(float, integral_max, 1.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_LIMITS, "output", \
      "clamp of the integral term, high end") \
    F(float, tracking_time_s, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "s", \
      "back-calculation tracking time Tt; 0 = sqrt(Ti Td), or Ti without D") \
    F(float, integral_band, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "error", \
      "integrate only while |error| <= band; 0 = always") \
    E(botlab_pid_antiwindup_t, antiwindup, BOTLAB_PID_ANTIWINDUP_CLAMP, BOTLAB_PID_ANTIWINDUP_COUNT, \
      "how the integral is kept from winding up") \
    E(botlab_pid_derivative_t, derivative, BOTLAB_PID_DERIVATIVE_ON_MEASUREMENT, BOTLAB_PID_DERIVATIVE_COUNT, \
      "what the derivative acts on")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_PID_CONFIG_FIELDS)
} botlab_pid_config_t;

typedef struct {
    botlab_pid_config_t cfg;
    botlab_lowpass_t d_filter;
    float tracking_time_s; /* resolved Tt (init, set_gains); +inf when ki == 0 */
    float tracking_gain;   /* min(dt_s / Tt, 1); 0 when Tt is infinite */
    float integral;        /* integral term, output units (NONE: the
                              unclamped accumulator, may exceed the limits) */
    float prev_signal;     /* previous -measurement or error for the derivative */
    bool has_prev;
    float output;          /* last saturated output */
    float p_term, d_term;  /* last terms, for logging */
} botlab_pid_t;

/* The table's defaults: gains 0, out limits +-1, integral limits +-1,
 * CLAMP, derivative on measurement, no D filter, dt_s 0.02. */
botlab_pid_config_t botlab_pid_default_config(void);

/* Checks the table's rows in order, then the rules between fields, and
 * writes the first refused field's path into *where (params.h; NULL
 * allowed); a NULL cfg is "cfg".  init returns the same status and leaves
 * *pid untouched on error. */
botlab_status_t botlab_pid_validate(const botlab_pid_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_pid_init(botlab_pid_t *pid, const botlab_pid_config_t *cfg);
/* Clears integral, derivative history and output (output = clamp(0), and
 * integral = clamp(0) to the integral limits). */
void botlab_pid_reset(botlab_pid_t *pid);
/* Bumpless reset: preloads the integral so that, with zero error and no
 * derivative, the next output equals `output` (less feed-forward):
 * I = clamp(clamp(output, out limits) - feedforward, integral limits), and
 * output is set to clamp(output).  Derivative history and filter are cleared
 * (so D = 0 on the next step).  Non-finite arguments are ignored. */
void botlab_pid_reset_to(botlab_pid_t *pid, float output, float feedforward);
/* Changes gains without a bump: the stored integral term is kept as is.
 * Refuses negative (GAIN) or non-finite (NONFINITE) gains, state unchanged;
 * re-resolves the default tracking time. */
botlab_status_t botlab_pid_set_gains(botlab_pid_t *pid, float kp, float ki, float kd);

float botlab_pid_step(botlab_pid_t *pid, float setpoint, float measurement, float feedforward);
/* Same as step; returns BOTLAB_ERR_NONFINITE (and holds) on non-finite input.
 * out may be NULL; pid NULL gives BOTLAB_ERR_NULL. */
botlab_status_t botlab_pid_step_checked(botlab_pid_t *pid, float setpoint, float measurement,
                                        float feedforward, float *out);

float botlab_pid_output(const botlab_pid_t *pid);
float botlab_pid_integral(const botlab_pid_t *pid);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_PID_H */
