/* Quadrature encoder: raw tick counts to wheel angle, arc and speed.
 *
 *     counts_per_rev = encoder_resolution * gear_ratio         (20 * 78 = 1560)
 *     dcounts        = polarity * (int32_t)(raw[k] - raw[k-1])  (mod 2^32: the
 *                      32-bit counter may wrap; any |dcounts| < 2^31 is exact)
 *     dphi_rad       = 2 pi dcounts / counts_per_rev            ("Botlab: Motion and Odometry", eq. 9)
 *     arc_m          = wheel_radius_m * dphi_rad                (report eq. 10)
 *     speed_m_s      = arc_m / measured_dt_s
 *
 * Speed uses the *measured* time between the two samples, not the nominal
 * loop period, so loop jitter does not become speed error.  The first step
 * after init/reset only latches the count (zero increment, speed 0) and
 * returns BOTLAB_OK whatever its measured_dt_s (there is no previous sample).
 *
 * Plausibility guard (max_speed_m_s > 0): a rim cannot turn faster than
 * max_speed_m_s, so over the time span_s since the last accepted sample
 * (this tick's measured dt plus that of a tick just rejected) a sample is
 * implausible when
 *     |dcounts| > max_speed_m_s span_s / m_per_count + 1
 *     m_per_count = wheel_radius_m 2 pi / counts_per_rev
 * (the + 1: a count edge can fall on either side of a sample).  Why: one
 * corrupted read (noise on the counter's bus, a torn 32-bit read) of
 * 10^6 counts is 169 m of arc at once; counted, it moves the odometry by
 * that and back, through the heading, leaving the pose metres off for good,
 * and a speed of 8,000 m/s hits every loop that uses it.  An implausible
 * sample is not counted: zero increment, the speed holds its previous value,
 * the previous raw count stays the reference, and BOTLAB_ERR_RANGE is
 * returned.  Then
 *   - a plausible next sample (the read was corrupted, the counter was not):
 *     counted against the old reference, so the dropped tick's motion comes
 *     in with it, and the speed is arc / span_s over both ticks: nothing is
 *     lost, the pose lags one tick and catches up;
 *   - an implausible next sample too (the counter really jumped: a reset, a
 *     swapped wire): the new raw count becomes the reference (re-latched),
 *     the two ticks' motion is lost, BOTLAB_ERR_RANGE again.  A jump costs at
 *     most two ticks of travel, whatever its size; the wheel is never frozen.
 * A measured dt that is not valid (below) gives no span: the guard cannot
 * judge and the sample is counted as without it.  0 = no guard.
 * implausible_samples counts the samples refused since init/reset.
 *
 * Degenerate input: measured_dt_s <= 0 or non-finite (or so small that
 * arc / dt overflows): the arc is still counted, the speed keeps its previous
 * value, and BOTLAB_ERR_PERIOD is returned.  out may be NULL.
 */
#ifndef BOTLAB_ENCODER_H
#define BOTLAB_ENCODER_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/status.h"
#include "botlab/params.h"
#include "botlab/geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Field table (params.h), the MBot's numbers as defaults: the wheel's
 * geometry is the geometry's rows (geometry.h: encoder_resolution,
 * gear_ratio, wheel_radius_m), then the encoder's own.  By hand in
 * validate, after the table: polarity 0 (POLARITY); the product
 * encoder_resolution * gear_ratio and the angle of 2^31 counts overflowing
 * float (NONFINITE "gear_ratio"), the arc of 2^31 counts overflowing
 * (RANGE "wheel_radius_m"). */
#define BOTLAB_ENCODER_CONFIG_FIELDS(F, E, S) \
    BOTLAB_GEOMETRY_WHEEL_FIELDS(F, E, S) \
    F(int8_t, polarity, 1, -1, 1, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_POLARITY, "", \
      "+1 or -1: the sign that makes forward positive") \
    F(float, max_speed_m_s, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "m/s", \
      "plausibility guard: fastest believable rim speed; 0 = no guard")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_ENCODER_CONFIG_FIELDS)
} botlab_encoder_config_t;

typedef struct {
    int32_t delta_counts;  /* polarity applied */
    float delta_angle_rad;
    float arc_m;
    float speed_m_s;
} botlab_encoder_sample_t;

typedef struct {
    botlab_encoder_config_t cfg;
    float rad_per_count;   /* 2 pi / counts_per_rev, precomputed */
    uint32_t last_raw;
    bool primed;
    int64_t total_counts;  /* polarity applied, unwrapped */
    float speed_m_s;
    float m_per_count;     /* wheel_radius_m * rad_per_count */
    bool rejected;         /* the last sample was implausible */
    float held_dt_s;       /* measured dt of that rejected sample */
    uint32_t implausible_samples;
} botlab_encoder_t;

/* The table's defaults (MBot: 20 counts, 78:1, 42 mm, no guard). */
botlab_encoder_config_t botlab_encoder_default_config(void);
/* Checks cfg (rules at the table); the refused field's path goes to *where
 * (if not NULL), "" on success, "cfg" for a NULL cfg. */
botlab_status_t botlab_encoder_validate(const botlab_encoder_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_encoder_init(botlab_encoder_t *enc, const botlab_encoder_config_t *cfg);
void botlab_encoder_reset(botlab_encoder_t *enc);
botlab_status_t botlab_encoder_step(botlab_encoder_t *enc, uint32_t raw_count, float measured_dt_s,
                                    botlab_encoder_sample_t *out);
float botlab_encoder_counts_per_rev(const botlab_encoder_t *enc);
int64_t botlab_encoder_total_counts(const botlab_encoder_t *enc);
/* Wheel angle since init/reset, rad. */
float botlab_encoder_angle_rad(const botlab_encoder_t *enc);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_ENCODER_H */
