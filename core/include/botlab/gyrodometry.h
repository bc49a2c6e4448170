/* Gyrodometry: the report's ("Botlab: Motion and Odometry") Algorithm 1 on per-step heading increments,
 * guarded by the IMU health monitor (imu_health.h).
 *
 * Inputs of one step:
 *   dtheta_odometry_rad  odometry's heading increment (botlab_odometry_increments)
 *   dtheta_gyro_rad      the gyro's: (gyro_z - bias) * measured dt (gyro_bias.h)
 *   imu_trusted          botlab_imu_health_trusted() of this tick
 * Rule (Borenstein & Feng 1996; the report's Algorithm 1):
 *   gyro usable  =  isfinite(dtheta_gyro) && (imu_trusted || !use_health)
 *   if gyro usable && |dtheta_gyro - dtheta_odometry| > threshold_rad:
 *       dtheta = dtheta_gyro                      (source GYRO)
 *   else
 *       dtheta = dtheta_odometry                  (source ODOMETRY)
 *   heading_rad += dtheta
 * Provisional ticks (imu_health.h: a repeated sample, or none yet, while the
 * IMU is OK): botlab_gyrodometry_step_provisional() returns the odometry
 * increment but holds aside what the rule would have chosen with a trusted
 * gyro,
 *     pending_rad += rule(dtheta_odometry, dtheta_gyro) - dtheta_odometry;
 * the next trusted step adds pending_rad to its increment (the gyro proved
 * alive); an untrusted one drops it (the gyro froze or failed).
 * Increments are compared, never absolute headings: once absolute headings
 * drift apart, comparing them turns the filter into gyro-only.
 *
 * Threshold, one of two forms (the other 0):
 *   threshold_per_step_rad               e.g. the report's 0.005 rad per step
 *   threshold_rate_rad_s  -> threshold_rad = threshold_rate_rad_s * dt_s, so it
 *                            means the same at any loop rate (0.25 rad/s is
 *                            the report's 0.005 rad at 50 Hz).
 * use_health = false is the report's algorithm without the monitor (kept so
 * its stuck heading can be shown side by side): a gyro reading 0 while the
 * wheels turn is then trusted.  A non-finite gyro increment is refused in
 * both modes.
 *
 * A non-finite odometry increment is returned as it is (source NONE, the
 * heading sum unchanged) so that botlab_odometry_step_increments refuses it
 * and the tick's status reports it.  A sum that would overflow leaves
 * heading_rad unchanged.
 */
#ifndef BOTLAB_GYRODOMETRY_H
#define BOTLAB_GYRODOMETRY_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/status.h"
#include "botlab/params.h"
#include "botlab/period.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The report's threshold: 0.005 rad per step (tuned by hand at its loop rate). */
#define BOTLAB_GYRODOMETRY_REPORT_THRESHOLD_RAD 0.005f

#define BOTLAB_GYRODOMETRY_SOURCE_VALUES(V) \
    V(BOTLAB_GYRODOMETRY_SOURCE_, ODOMETRY, 0, "the odometry increment") \
    V(BOTLAB_GYRODOMETRY_SOURCE_, GYRO, 1, "the gyro increment (they disagreed by more than the threshold)") \
    V(BOTLAB_GYRODOMETRY_SOURCE_, NONE, 2, "odometry increment non-finite") \
    V(BOTLAB_GYRODOMETRY_SOURCE_, PENDING, 3, "provisional: the gyro's choice held aside")
typedef enum {
    BOTLAB_GYRODOMETRY_SOURCE_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_GYRODOMETRY_SOURCE_COUNT
} botlab_gyrodometry_source_t;

/* Field table (params.h); the defaults are the report's preset at 50 Hz.
 * By hand in validate, after the table: exactly one of the two thresholds
 * > 0, and threshold_rate_rad_s * dt_s a positive finite float (RANGE,
 * "threshold"). */
#define BOTLAB_GYRODOMETRY_CONFIG_FIELDS(F, E, S) \
    F(float, threshold_per_step_rad, BOTLAB_GYRODOMETRY_REPORT_THRESHOLD_RAD, 0.0f, BOTLAB_INF_F, \
      BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "rad", \
      "gyro wins when the increments differ by more; 0 = use the rate form") \
    F(float, threshold_rate_rad_s, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "rad/s", \
      "the threshold as a rate, times dt_s per step; 0 = use the per-step form", \
      BOTLAB_PROFILE_KEY_DEFAULT(control.gyro_threshold_rate_rad_s, 0.25, BOTLAB_BOUNDS_ABOVE, 0.0, 10.0, \
                                 "Algorithm 1's threshold as a rate: 0.005 rad per step at 50 Hz")) \
    BOTLAB_CONTROL_PERIOD_FIELDS(F, E, S) \
    F(bool, use_health, true, false, true, BOTLAB_BOUNDS_ANY, BOTLAB_OK, "", \
      "trust the gyro only when the IMU health monitor does; false: the report's unmonitored algorithm")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_GYRODOMETRY_CONFIG_FIELDS)
} botlab_gyrodometry_config_t;

typedef struct {
    botlab_gyrodometry_config_t cfg;
    float threshold_rad;       /* per step, precomputed by init */
    float heading_rad;         /* continuous sum of the fused increments */
    float difference_rad;      /* last dtheta_gyro - dtheta_odometry (0 when not compared) */
    botlab_gyrodometry_source_t source; /* of the last step */
    uint32_t gyro_steps;       /* steps that used the gyro (saturate) */
    uint32_t odometry_steps;   /* steps that used odometry */
    uint32_t ignored_gyro_steps; /* odometry steps where the gyro was not usable */
    float pending_rad;         /* provisional corrections held aside */
} botlab_gyrodometry_t;

/* The table's defaults: the report's preset at dt_s = 0.02 s. */
botlab_gyrodometry_config_t botlab_gyrodometry_default_config(void);
/* The report's preset at another loop period: the defaults with dt_s. */
botlab_gyrodometry_config_t botlab_gyrodometry_report_config(float dt_s);
/* Checks the table's rows in order, then the threshold rule, and writes the
 * refused field's path into *where (params.h; NULL allowed); a NULL cfg is
 * ERR_NULL, "cfg". */
botlab_status_t botlab_gyrodometry_validate(const botlab_gyrodometry_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_gyrodometry_init(botlab_gyrodometry_t *g, const botlab_gyrodometry_config_t *cfg);
/* Heading sum, difference, source and counters back to 0 / ODOMETRY. */
void botlab_gyrodometry_reset(botlab_gyrodometry_t *g);
/* One step (rule above); returns the fused heading increment.  A NULL g
 * returns dtheta_odometry_rad. */
float botlab_gyrodometry_step(botlab_gyrodometry_t *g, float dtheta_odometry_rad,
                              float dtheta_gyro_rad, bool imu_trusted);
float botlab_gyrodometry_heading(const botlab_gyrodometry_t *g);
botlab_gyrodometry_source_t botlab_gyrodometry_source(const botlab_gyrodometry_t *g);
float botlab_gyrodometry_threshold(const botlab_gyrodometry_t *g);
/* "odometry", "gyro", "none"; "unknown" otherwise. */
/* A provisional tick (see above): returns dtheta_odometry_rad. */
float botlab_gyrodometry_step_provisional(botlab_gyrodometry_t *g, float dtheta_odometry_rad,
                                          float dtheta_gyro_rad);
const char *botlab_gyrodometry_source_name(botlab_gyrodometry_source_t source);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_GYRODOMETRY_H */
