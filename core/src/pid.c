/* PID with feed-forward, filtered derivative and anti-windup (see pid.h). */
#include "botlab/pid.h"
#include "internal.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_pid_config_t, pid, BOTLAB_PID_CONFIG_FIELDS)

botlab_status_t botlab_pid_validate(const botlab_pid_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_PID_CONFIG_FIELDS);
    /* With dt valid, the derivative filter's rules can only fail on its cutoff. */
    const botlab_lowpass_config_t filter = {.cutoff_hz = cfg->d_cutoff_hz, .dt_s = cfg->dt_s};
    botlab_status_t status = botlab_lowpass_validate(&filter, NULL);
    if (status != BOTLAB_OK) {
        return botlab_field_path_set(where, status, "d_cutoff_hz");
    }
    if (cfg->out_min > cfg->out_max) {
        return botlab_field_path_set(where, BOTLAB_ERR_LIMITS, "out_min");
    }
    if (cfg->integral_min > cfg->integral_max) {
        return botlab_field_path_set(where, BOTLAB_ERR_LIMITS, "integral_min");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

/* Tt and the per-step back-calculation gain from the current gains. */
static void resolve_tracking(botlab_pid_t *pid)
{
    const botlab_pid_config_t *c = &pid->cfg;
    float tt = c->tracking_time_s;
    if (tt <= 0.0f) {
        if (c->ki <= 0.0f) {
            tt = INFINITY; /* Ti = kp / 0: no integral action to track */
        } else if (c->kd <= 0.0f) {
            tt = c->kp / c->ki; /* Ti */
        } else {
            tt = sqrtf(c->kd / c->ki); /* sqrt(Ti Td), kp cancels */
        }
    }
    pid->tracking_time_s = tt;
    if (!botlab_isfinite(tt)) {
        pid->tracking_gain = 0.0f;
    } else if (tt <= c->dt_s) {
        pid->tracking_gain = 1.0f; /* beyond 1 the correction overshoots the limit */
    } else {
        pid->tracking_gain = c->dt_s / tt;
    }
}

botlab_status_t botlab_pid_init(botlab_pid_t *pid, const botlab_pid_config_t *cfg)
{
    if (pid == NULL) {
        return BOTLAB_ERR_NULL;
    }
    const botlab_status_t status = botlab_pid_validate(cfg, NULL);
    if (status != BOTLAB_OK) {
        return status;
    }
    const botlab_lowpass_config_t filter = {.cutoff_hz = cfg->d_cutoff_hz, .dt_s = cfg->dt_s};
    botlab_lowpass_t d_filter;
    if (botlab_lowpass_init(&d_filter, &filter) != BOTLAB_OK) {
        return BOTLAB_ERR_NYQUIST; /* unreachable: validated above */
    }
    pid->cfg = *cfg;
    pid->d_filter = d_filter;
    resolve_tracking(pid);
    botlab_pid_reset(pid);
    return BOTLAB_OK;
}

void botlab_pid_reset(botlab_pid_t *pid)
{
    if (pid == NULL) {
        return;
    }
    const botlab_pid_config_t *c = &pid->cfg;
    pid->integral = botlab_clampf(0.0f, c->integral_min, c->integral_max);
    pid->prev_signal = 0.0f;
    pid->has_prev = false;
    botlab_lowpass_reset(&pid->d_filter);
    pid->output = botlab_clampf(0.0f, c->out_min, c->out_max);
    pid->p_term = 0.0f;
    pid->d_term = 0.0f;
}

void botlab_pid_reset_to(botlab_pid_t *pid, float output, float feedforward)
{
    if (pid == NULL || !botlab_isfinite(output) || !botlab_isfinite(feedforward)) {
        return;
    }
    const botlab_pid_config_t *c = &pid->cfg;
    const float out = botlab_clampf(output, c->out_min, c->out_max);
    const float integral = botlab_clampf(out - feedforward, c->integral_min, c->integral_max);
    if (!botlab_isfinite(integral)) {
        return; /* out - feedforward overflowed */
    }
    botlab_pid_reset(pid);
    pid->integral = integral;
    pid->output = out;
}

botlab_status_t botlab_pid_set_gains(botlab_pid_t *pid, float kp, float ki, float kd)
{
    if (pid == NULL) {
        return BOTLAB_ERR_NULL;
    }
    const float gains[3] = {kp, ki, kd};
    for (int i = 0; i < 3; ++i) {
        const botlab_status_t status = botlab_check_nonnegative_as(gains[i], BOTLAB_ERR_GAIN);
        if (status != BOTLAB_OK) {
            return status;
        }
    }
    pid->cfg.kp = kp;
    pid->cfg.ki = ki;
    pid->cfg.kd = kd;
    resolve_tracking(pid);
    return BOTLAB_OK;
}

/* A refused step: nothing changes, the last (finite, limited) output stands. */
static botlab_status_t hold(const botlab_pid_t *pid, float *out)
{
    if (out != NULL) {
        *out = pid->output;
    }
    return BOTLAB_ERR_NONFINITE;
}

botlab_status_t botlab_pid_step_checked(botlab_pid_t *pid, float setpoint, float measurement,
                                        float feedforward, float *out)
{
    if (pid == NULL) {
        return BOTLAB_ERR_NULL;
    }
    const botlab_pid_config_t *c = &pid->cfg;
    const float e = setpoint - measurement;
    if (!botlab_isfinite(setpoint) || !botlab_isfinite(measurement) || !botlab_isfinite(feedforward) || !botlab_isfinite(e)) {
        return hold(pid, out);
    }
    const float p = c->kp * e;

    /* Derivative on -measurement has the sign of derivative on error for a
     * constant set-point, but no kick when the set-point jumps. */
    const float signal = (c->derivative == BOTLAB_PID_DERIVATIVE_ON_ERROR) ? e : -measurement;
    botlab_lowpass_t d_filter = pid->d_filter; /* committed only if the step succeeds */
    float d = 0.0f;
    if (pid->has_prev) {
        const float slope = (signal - pid->prev_signal) / c->dt_s;
        if (!botlab_isfinite(slope)) {
            return hold(pid, out);
        }
        d = c->kd * botlab_lowpass_step(&d_filter, slope);
    }

    const bool separated = c->integral_band > 0.0f && fabsf(e) > c->integral_band;
    const float increment = separated ? 0.0f : c->ki * e * c->dt_s;
    const float rest = p + d + feedforward; /* everything in u but the integral */
    float integral;
    float term; /* the integral's contribution to u */
    switch (c->antiwindup) {
    case BOTLAB_PID_ANTIWINDUP_NONE:
        integral = pid->integral + increment;
        term = botlab_clampf(integral, c->integral_min, c->integral_max);
        break;
    case BOTLAB_PID_ANTIWINDUP_CONDITIONAL: {
        const float u0 = rest + pid->integral;
        const bool pushes_out = (u0 >= c->out_max && increment > 0.0f) ||
                                (u0 <= c->out_min && increment < 0.0f);
        integral = pushes_out ? pid->integral
                              : botlab_clampf(pid->integral + increment, c->integral_min, c->integral_max);
        term = integral;
        break;
    }
    case BOTLAB_PID_ANTIWINDUP_CLAMP:
    case BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION:
    default:
        integral = botlab_clampf(pid->integral + increment, c->integral_min, c->integral_max);
        term = integral;
        break;
    }
    const float u = rest + term;
    const float o = botlab_clampf(u, c->out_min, c->out_max);
    if (c->antiwindup == BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION) {
        integral = botlab_clampf(integral + pid->tracking_gain * (o - u), c->integral_min,
                          c->integral_max);
    }
    if (!botlab_isfinite(p) || !botlab_isfinite(d) || !botlab_isfinite(u) || !botlab_isfinite(integral)) {
        return hold(pid, out); /* overflow of finite inputs: keep the state finite */
    }

    pid->d_filter = d_filter;
    pid->prev_signal = signal;
    pid->has_prev = true;
    pid->integral = integral;
    pid->output = o;
    pid->p_term = p;
    pid->d_term = d;
    if (out != NULL) {
        *out = o;
    }
    return BOTLAB_OK;
}

float botlab_pid_step(botlab_pid_t *pid, float setpoint, float measurement, float feedforward)
{
    float out = 0.0f;
    (void)botlab_pid_step_checked(pid, setpoint, measurement, feedforward, &out);
    return out;
}

float botlab_pid_output(const botlab_pid_t *pid)
{
    return (pid != NULL) ? pid->output : 0.0f;
}

float botlab_pid_integral(const botlab_pid_t *pid)
{
    return (pid != NULL) ? pid->integral : 0.0f;
}
