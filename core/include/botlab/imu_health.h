/* IMU health monitor: decides, every control tick, whether the gyro may be
 * trusted by gyrodometry (gyrodometry.h) and the bias estimator (gyro_bias.h).
 *
 * The report ("Botlab: Motion and Odometry") switched gyrodometry off because its IMU often did not start or
 * froze, and a gyro reading zero was then trusted.  This monitor makes those
 * failures visible and keeps them out of the heading.
 *
 * Inputs of one tick: new_sample (the IMU delivered a sample since the
 * previous tick), gyro_z_rad_s (that sample; ignored when new_sample is
 * false) and dt_s (time since the previous tick, measured).
 *
 * A new sample is judged, in this order:
 *   non-finite                          -> NONFINITE      (fault)
 *   |gyro_z| > max_abs_rate_rad_s       -> OUT_OF_RANGE   (fault)
 *   bits equal to the previous valid sample's (memcpy to uint32: a live gyro
 *   always shows noise, so bit-identical readings mean a frozen driver):
 *       the identical run grows; when it reaches frozen_count samples
 *       (the first one plus frozen_count - 1 repeats)
 *                                       -> FROZEN         (fault)
 *       before that the state is unchanged, but the tick is NOT trusted:
 *       a freeze is therefore never trusted from its first repeat on,
 *       while FROZEN (the logged fault) waits for frozen_count samples.
 *   otherwise the sample is good:
 *       in OK it stays OK; after anything else -> RECOVERING, and OK again
 *       after recover_count consecutive good samples (the one that reaches
 *       the count is trusted).  A repeat while RECOVERING neither counts nor
 *       resets the count; a fault resets it.
 *   Only valid (finite, in range) samples enter the frozen comparison; a
 *   non-finite or out-of-range sample ends the identical run.
 * A tick without a new sample:
 *   time since the last sample (or since init) += dt_s;
 *   no sample ever:   STARTING, then NOT_STARTED (fault) once that time
 *                     reaches startup_timeout_s;
 *   otherwise:        STALE (fault) once that time reaches sample_timeout_s,
 *                     else the state is unchanged;
 *   the tick is never trusted (there is no gyro increment to trust).
 * So with a fixed dt_s, STALE comes after exactly ceil(sample_timeout_s /
 * dt_s) ticks without a sample, NOT_STARTED after ceil(startup_timeout_s /
 * dt_s) ticks; "reaches" allows a relative 1e-4 for the rounding of the
 * float sum of dt_s (5 * 0.02f must reach 0.1f).
 * dt_s <= 0 or non-finite: the time does not advance; a sample is still
 * judged.
 *
 * trusted == (state == OK) && a good sample arrived this tick.
 * provisional: in OK, a tick that is not trusted only because it cannot be
 * judged yet: the sample repeats the previous one (fewer than frozen_count
 * identical so far: a live gyro quantised to about its noise repeats often)
 * or no new sample came (not yet stale).  Gyrodometry holds such ticks'
 * gyro increments aside and commits them when the next good sample proves
 * the gyro alive, or drops them when a fault is declared: a freeze never
 * reaches the heading, and a live gyro loses nothing.
 * changed is true on the tick the state changes (for the log), and
 * fault_count counts entries into a fault state.
 *
 * A freeze that holds the last value is never trusted.  A freeze to a new
 * constant (e.g. the driver returns 0.0) is trusted for its first sample
 * only: it cannot be told apart from a live reading until it repeats.  The
 * worst case is one tick of the turn rate in the fused heading.
 */
#ifndef BOTLAB_IMU_HEALTH_H
#define BOTLAB_IMU_HEALTH_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/status.h"
#include "botlab/params.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_IMU_STATE_VALUES(V) \
    V(BOTLAB_IMU_, OK, 0, "trusted: good samples") \
    V(BOTLAB_IMU_, STARTING, 1, "no sample yet, startup_timeout_s not reached") \
    V(BOTLAB_IMU_, NOT_STARTED, 2, "fault: no sample for startup_timeout_s since init") \
    V(BOTLAB_IMU_, STALE, 3, "fault: no new sample for sample_timeout_s") \
    V(BOTLAB_IMU_, FROZEN, 4, "fault: frozen_count bit-identical samples") \
    V(BOTLAB_IMU_, OUT_OF_RANGE, 5, "fault: |gyro_z| > max_abs_rate_rad_s") \
    V(BOTLAB_IMU_, NONFINITE, 6, "fault: NaN or infinite sample") \
    V(BOTLAB_IMU_, RECOVERING, 7, "good samples, fewer than recover_count yet")
typedef enum {
    BOTLAB_IMU_STATE_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_IMU_STATE_COUNT
} botlab_imu_state_t;

/* Field table (params.h); no rule between fields.  Defaults for a
 * BHI160B-class gyro (full scale 2000 deg/s = 34.906585 rad/s). */
#define BOTLAB_IMU_HEALTH_CONFIG_FIELDS(F, E, S) \
    F(float, startup_timeout_s, 1.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "s", \
      "no first sample by then: NOT_STARTED") \
    F(float, sample_timeout_s, 0.1f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "s", \
      "no new sample for this long: STALE") \
    F(uint32_t, frozen_count, 10u, 2u, UINT32_MAX, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "samples", \
      "this many bit-identical samples: FROZEN") \
    F(float, max_abs_rate_rad_s, 34.906585f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_LIMITS, \
      "rad/s", "the gyro's full scale: beyond is OUT_OF_RANGE") \
    F(uint32_t, recover_count, 10u, 1u, UINT32_MAX, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "samples", \
      "consecutive good samples to trust again")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_IMU_HEALTH_CONFIG_FIELDS)
} botlab_imu_health_config_t;

typedef struct {
    botlab_imu_health_config_t cfg;
    float stale_after_s, not_started_after_s; /* timeouts less the 1e-4 tolerance */
    botlab_imu_state_t state;
    bool trusted;
    bool provisional;       /* see above */
    bool good;              /* this tick's new sample was judged good (trusted or not yet) */
    bool changed;
    bool started;           /* a sample arrived since init/reset */
    bool have_previous;     /* previous_bits holds a valid sample */
    uint32_t previous_bits;
    uint32_t identical_count; /* run of bit-identical valid samples (saturates) */
    uint32_t good_count;      /* consecutive good samples while RECOVERING */
    float since_sample_s;     /* time since the last sample, or since init */
    uint32_t fault_count;     /* entries into a fault state (saturates) */
} botlab_imu_health_t;

/* The table's defaults. */
botlab_imu_health_config_t botlab_imu_health_default_config(void);
/* Checks the table's rows in order and writes the refused field's path into
 * *where (params.h; NULL allowed); a NULL cfg is ERR_NULL, "cfg". */
botlab_status_t botlab_imu_health_validate(const botlab_imu_health_config_t *cfg, botlab_field_path_t *where);
/* Validates and starts in STARTING; *mon is untouched on error. */
botlab_status_t botlab_imu_health_init(botlab_imu_health_t *mon, const botlab_imu_health_config_t *cfg);
/* Back to STARTING, as after init (counters cleared). */
void botlab_imu_health_reset(botlab_imu_health_t *mon);
/* One tick (rules above); returns the new state.  A NULL mon does nothing
 * and returns BOTLAB_IMU_NOT_STARTED. */
botlab_imu_state_t botlab_imu_health_step(botlab_imu_health_t *mon, bool new_sample,
                                          float gyro_z_rad_s, float dt_s);
botlab_imu_state_t botlab_imu_health_state(const botlab_imu_health_t *mon);
/* May this tick's gyro sample be used?  false for a NULL mon. */
bool botlab_imu_health_trusted(const botlab_imu_health_t *mon);
bool botlab_imu_health_provisional(const botlab_imu_health_t *mon);
/* Was this tick's new sample good (finite, in range, not a repeat), whether
 * or not the state trusts it yet (RECOVERING counts it)?  The bias
 * estimator holds such samples from power-up until the monitor trusts the
 * IMU (gyro_bias.h, from_power_up).  false for a NULL mon. */
bool botlab_imu_health_good(const botlab_imu_health_t *mon);
/* true for NOT_STARTED, STALE, FROZEN, OUT_OF_RANGE, NONFINITE. */
bool botlab_imu_state_is_fault(botlab_imu_state_t state);
/* Stable name ("ok", "starting", "not_started", "stale", "frozen",
 * "out_of_range", "nonfinite", "recovering"); "unknown" otherwise. */
const char *botlab_imu_state_name(botlab_imu_state_t state);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_IMU_HEALTH_H */
