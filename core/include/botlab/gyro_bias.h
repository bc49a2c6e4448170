/* Gyro bias (zero-rate offset) estimated while the wheels are still.
 *
 * A sample enters the estimate only when all hold:
 *   sample_trusted         the health monitor trusts it (imu_health.h), so
 *                          stale, frozen, repeated, out-of-range and
 *                          non-finite samples never enter;
 *   wheels still           no encoder count on either wheel this tick, for
 *                          more than settle_ticks = ceil(settle_time_s / dt_s)
 *                          (to a relative 1e-4, so 0.2 s / 0.02 s is 10)
 *                          consecutive ticks (the body stops rocking first);
 *   |gyro_z| <= max_abs_rate_rad_s   a still robot rotating faster than any
 *                          plausible bias is being carried and turned by hand:
 *                          that is motion, not bias.
 * Update, with n the number of samples taken so far (this one included):
 *   a = max(1 / n, alpha),   alpha = 1 - exp(-dt_s / time_constant_s)
 *   bias += a * (gyro_z - bias)
 * i.e. the running mean of the first 1/alpha samples (fast convergence from
 * power-up), then a first-order low-pass of time constant time_constant_s
 * that follows the bias's slow thermal drift.  While the wheels turn the
 * estimate is frozen.  The estimate starts at 0 (samples == 0).
 * The caller subtracts it: dtheta_gyro = (gyro_z - bias) * measured dt.
 */
#ifndef BOTLAB_GYRO_BIAS_H
#define BOTLAB_GYRO_BIAS_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/status.h"
#include "botlab/params.h"
#include "botlab/period.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Field table (params.h).  By hand in validate, after the table:
 * ceil(settle_time_s / dt_s) below 2^31 ticks (RANGE, "settle_time_s"). */
#define BOTLAB_GYRO_BIAS_CONFIG_FIELDS(F, E, S) \
    BOTLAB_CONTROL_PERIOD_FIELDS(F, E, S) \
    F(float, time_constant_s, 10.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_GAIN, "s", \
      "low-pass time constant after the running-mean phase") \
    F(float, settle_time_s, 0.2f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "s", \
      "still this long before samples count (the body stops rocking)") \
    F(float, max_abs_rate_rad_s, 0.1f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_LIMITS, "rad/s", \
      "readings beyond are motion, not bias (above a MEMS zero-rate offset, below a hand turn)")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_GYRO_BIAS_CONFIG_FIELDS)
} botlab_gyro_bias_config_t;

typedef struct {
    botlab_gyro_bias_config_t cfg;
    float alpha;            /* 1 - exp(-dt_s / time_constant_s), precomputed */
    uint32_t settle_ticks;  /* ceil(settle_time_s / dt_s), precomputed */
    uint32_t mean_samples;  /* floor(1 / alpha): running-mean phase length, precomputed */
    uint32_t still_ticks;   /* consecutive still ticks (saturates) */
    uint32_t samples;       /* samples taken (saturates) */
    float bias_rad_s;
} botlab_gyro_bias_t;

/* The table's defaults (dt_s 0.02 s: callers running at another rate set
 * dt_s themselves). */
botlab_gyro_bias_config_t botlab_gyro_bias_default_config(void);
/* Checks the table's rows in order, then the settle-tick rule, and writes
 * the refused field's path into *where (params.h; NULL allowed); a NULL
 * cfg is ERR_NULL, "cfg". */
botlab_status_t botlab_gyro_bias_validate(const botlab_gyro_bias_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_gyro_bias_init(botlab_gyro_bias_t *b, const botlab_gyro_bias_config_t *cfg);
/* Estimate back to 0, no samples, not still. */
void botlab_gyro_bias_reset(botlab_gyro_bias_t *b);
/* One tick; returns the estimate after it.  NULL b returns 0. */
float botlab_gyro_bias_step(botlab_gyro_bias_t *b, float gyro_z_rad_s, bool sample_trusted,
                            bool wheels_still);
float botlab_gyro_bias_estimate(const botlab_gyro_bias_t *b);
uint32_t botlab_gyro_bias_samples(const botlab_gyro_bias_t *b);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_GYRO_BIAS_H */
