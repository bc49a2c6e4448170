/* Gyro bias while the wheels are still (see gyro_bias.h). */
#include "botlab/gyro_bias.h"
#include "internal.h"

#include <math.h>
#include <stddef.h>

/* ceil(settle / dt) tolerates this relative rounding, so 0.2 s at 0.02 s is
 * 10 ticks even though 0.2f / 0.02f is 10.000001 in float. */
#define BOTLAB_GYRO_BIAS_TICK_TOL 1e-4f
#define BOTLAB_GYRO_BIAS_MAX_SETTLE_TICKS 2147483648.0f /* 2^31 */

static float settle_ticks_f(const botlab_gyro_bias_config_t *cfg)
{
    return ceilf(cfg->settle_time_s / cfg->dt_s * (1.0f - BOTLAB_GYRO_BIAS_TICK_TOL));
}

BOTLAB_DEFINE_DEFAULT(botlab_gyro_bias_config_t, gyro_bias, BOTLAB_GYRO_BIAS_CONFIG_FIELDS)

botlab_status_t botlab_gyro_bias_validate(const botlab_gyro_bias_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_GYRO_BIAS_CONFIG_FIELDS);
    /* settle_ticks is a uint32_t: the tick count must fit (NaN fails too). */
    if (!(settle_ticks_f(cfg) < BOTLAB_GYRO_BIAS_MAX_SETTLE_TICKS)) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "settle_time_s");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_gyro_bias_init(botlab_gyro_bias_t *b, const botlab_gyro_bias_config_t *cfg)
{
    botlab_status_t st;
    if (b == NULL) return BOTLAB_ERR_NULL;
    st = botlab_gyro_bias_validate(cfg, NULL);
    if (st != BOTLAB_OK) return st;
    b->cfg = *cfg;
    /* -expm1f(-x) is 1 - exp(-x) without cancellation for dt << tau. */
    b->alpha = -expm1f(-cfg->dt_s / cfg->time_constant_s);
    b->settle_ticks = (uint32_t)settle_ticks_f(cfg);
    {
        /* Largest n with 1/n >= alpha.  alpha can underflow to 0 for
         * dt_s << time_constant_s (1/alpha = inf): clamp before converting. */
        const float inverse = 1.0f / b->alpha;
        b->mean_samples = (inverse < 4294967040.0f) ? (uint32_t)inverse : UINT32_MAX;
    }
    botlab_gyro_bias_reset(b);
    return BOTLAB_OK;
}

void botlab_gyro_bias_reset(botlab_gyro_bias_t *b)
{
    if (b == NULL) return;
    b->still_ticks = 0u;
    b->samples = 0u;
    b->bias_rad_s = 0.0f;
    b->moved = false;
    b->held = 0u;
    b->held_mean_rad_s = 0.0f;
}

float botlab_gyro_bias_step(botlab_gyro_bias_t *b, float gyro_z_rad_s, bool sample_trusted,
                            bool wheels_still)
{
    float a;
    if (b == NULL) return 0.0f;
    if (!wheels_still) {
        b->still_ticks = 0u;
        return b->bias_rad_s;
    }
    if (b->still_ticks < UINT32_MAX) b->still_ticks++;
    if (b->still_ticks <= b->settle_ticks) return b->bias_rad_s;
    /* The comparison is false for NaN: a non-finite sample never enters. */
    if (!sample_trusted || !(fabsf(gyro_z_rad_s) <= b->cfg.max_abs_rate_rad_s)) {
        return b->bias_rad_s;
    }
    if (b->samples < UINT32_MAX) b->samples++;
    /* max(1/n, alpha) without a per-tick division once n > 1/alpha (the
     * M0+ has no FPU). */
    a = (b->samples <= b->mean_samples) ? 1.0f / (float)b->samples : b->alpha;
    if (a < b->alpha) a = b->alpha;
    b->bias_rad_s += a * (gyro_z_rad_s - b->bias_rad_s);
    return b->bias_rad_s;
}

/* One update of weight max(m / (n + m), alpha) towards the mean of m
 * samples (m = 1: the single-sample rule of gyro_bias.h). */
static void take(botlab_gyro_bias_t *b, float mean_rad_s, uint32_t m)
{
    const uint32_t before = b->samples;
    float a;
    b->samples = (before <= UINT32_MAX - m) ? before + m : UINT32_MAX;
    a = (b->samples <= b->mean_samples) ? (float)m / (float)b->samples : b->alpha;
    if (a < b->alpha) a = b->alpha;
    b->bias_rad_s += a * (mean_rad_s - b->bias_rad_s);
}

float botlab_gyro_bias_step_power_up(botlab_gyro_bias_t *b, float gyro_z_rad_s, bool sample_trusted,
                                     bool sample_good, bool imu_fault, bool wheels_still)
{
    /* NaN fails the comparison: never held, never taken. */
    const bool plausible = fabsf(gyro_z_rad_s) <= (b != NULL ? b->cfg.max_abs_rate_rad_s : 0.0f);
    if (b == NULL) return 0.0f;
    if (!b->cfg.from_power_up) {
        return botlab_gyro_bias_step(b, gyro_z_rad_s, sample_trusted, wheels_still);
    }
    if (!wheels_still) b->moved = true;
    if (imu_fault) {
        b->held = 0u; /* the monitor condemned what it had not yet trusted */
        b->held_mean_rad_s = 0.0f;
    }
    if (!b->moved && sample_good && !sample_trusted && plausible) {
        if (b->held < UINT32_MAX) b->held++;
        b->held_mean_rad_s += (gyro_z_rad_s - b->held_mean_rad_s) / (float)b->held;
        if (b->still_ticks < UINT32_MAX) b->still_ticks++;
        return b->bias_rad_s;
    }
    if (sample_trusted && b->held > 0u) {
        /* Still samples from before the first wheel turn: commit them now. */
        take(b, b->held_mean_rad_s, b->held);
        b->held = 0u;
        b->held_mean_rad_s = 0.0f;
    }
    if (!b->moved) {
        /* Still since power-up: nothing to settle. */
        if (b->still_ticks < UINT32_MAX) b->still_ticks++;
        if (sample_trusted && plausible) take(b, gyro_z_rad_s, 1u);
        return b->bias_rad_s;
    }
    return botlab_gyro_bias_step(b, gyro_z_rad_s, sample_trusted, wheels_still);
}

float botlab_gyro_bias_provisional(const botlab_gyro_bias_t *b)
{
    botlab_gyro_bias_t copy;
    if (b == NULL) return 0.0f;
    if (b->held == 0u) return b->bias_rad_s;
    copy = *b;
    take(&copy, copy.held_mean_rad_s, copy.held);
    return copy.bias_rad_s;
}

uint32_t botlab_gyro_bias_held(const botlab_gyro_bias_t *b)
{
    return (b != NULL) ? b->held : 0u;
}

float botlab_gyro_bias_estimate(const botlab_gyro_bias_t *b)
{
    return (b != NULL) ? b->bias_rad_s : 0.0f;
}

uint32_t botlab_gyro_bias_samples(const botlab_gyro_bias_t *b)
{
    return (b != NULL) ? b->samples : 0u;
}
