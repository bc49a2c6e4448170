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
 *
 * From power-up (from_power_up, botlab_gyro_bias_step_power_up): a robot
 * still since power-up (init or reset) has no rocking to wait for, so the
 * settle time is waived until its wheels first turn; and a sample the
 * health monitor judged good but does not trust yet (RECOVERING: the first
 * recover_count samples after power-up) is held aside, its running mean
 * kept, while the robot has not moved.  The first trusted sample commits
 * the held ones (m of them, mean h) as one update,
 *   a = max(m / (n + m), alpha),   bias += a * (h - bias),   n += m
 * (the running mean of all n + m samples while n + m <= 1/alpha), even if
 * the wheels turn by then; a fault drops them.  Why: a step commanded
 * 0.2 s after power-up (the lab's lead) comes before the monitor trusts the
 * IMU and before any settled still sample, so the bias (0.002 rad/s on the
 * profiles) was never learnt and turned a heading hold on the gyro by
 * 0.57 deg in 5 s; a stock MBot calibrates its gyro while still at boot
 * (docs/core.md, "Heading hold").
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
      "readings beyond are motion, not bias (above a MEMS zero-rate offset, below a hand turn)") \
    F(bool, from_power_up, false, false, true, BOTLAB_BOUNDS_ANY, BOTLAB_OK, "", \
      "still since power-up: no settle time, and the monitor's not-yet-trusted good samples held until it trusts")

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
    bool moved;             /* a wheel turned since init/reset (from_power_up) */
    uint32_t held;          /* good samples held until the monitor trusts (saturates) */
    float held_mean_rad_s;  /* their running mean */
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
/* The same with from_power_up's rules (header comment); without
 * from_power_up it is botlab_gyro_bias_step.  sample_good: this tick's new
 * sample was judged good by the monitor, trusted or not yet
 * (botlab_imu_health_good); imu_fault: the monitor is in a fault state. */
float botlab_gyro_bias_step_power_up(botlab_gyro_bias_t *b, float gyro_z_rad_s, bool sample_trusted,
                                     bool sample_good, bool imu_fault, bool wheels_still);
/* The estimate as the held samples would commit it now (the estimate
 * itself when none are held): the bias of a gyro the monitor has not yet
 * trusted since power-up (firmware.h, the hold's provisional rate). */
float botlab_gyro_bias_provisional(const botlab_gyro_bias_t *b);
/* Samples held from power-up, not yet committed. */
uint32_t botlab_gyro_bias_held(const botlab_gyro_bias_t *b);
float botlab_gyro_bias_estimate(const botlab_gyro_bias_t *b);
uint32_t botlab_gyro_bias_samples(const botlab_gyro_bias_t *b);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_GYRO_BIAS_H */
