/* Quadrature encoder counts to angle, arc and speed (see encoder.h). */
#include "botlab/encoder.h"
#include "internal.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_encoder_config_t, encoder, BOTLAB_ENCODER_CONFIG_FIELDS)

/* The rules between fields, once each field is valid: the counts per
 * revolution, the angle and the arc of the largest step the counter can
 * show (2^31 counts) must all stay finite. */
static botlab_status_t check_products(const botlab_encoder_config_t *cfg, botlab_field_path_t *where)
{
    /* Each factor valid, resolution * gear ratio can still overflow float
     * (2 pi / inf = 0 would silently freeze the wheel): blame the float one. */
    if (!botlab_isfinite((float)cfg->encoder_resolution * cfg->gear_ratio)) {
        return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "gear_ratio");
    }
    /* ... or be so small that the angle of 2^31 counts overflows: a
     * denormal gear ratio gives inf rad. */
    if (!botlab_isfinite(BOTLAB_TWO_PI_F / ((float)cfg->encoder_resolution * cfg->gear_ratio) * 2147483648.0f)) {
        return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "gear_ratio");
    }
    /* Likewise that step's arc, or odometry would be handed an infinite arc. */
    if (!botlab_isfinite(cfg->wheel_radius_m * (BOTLAB_TWO_PI_F / ((float)cfg->encoder_resolution * cfg->gear_ratio)) *
                  2147483648.0f)) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "wheel_radius_m");
    }
    return BOTLAB_OK;
}

botlab_status_t botlab_encoder_validate(const botlab_encoder_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_ENCODER_CONFIG_FIELDS);
    if (cfg->polarity == 0) { /* the table allows -1 .. 1 */
        return botlab_field_path_set(where, BOTLAB_ERR_POLARITY, "polarity");
    }
    const botlab_status_t st = check_products(cfg, where);
    if (st != BOTLAB_OK) {
        return st;
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_encoder_init(botlab_encoder_t *enc, const botlab_encoder_config_t *cfg)
{
    botlab_status_t st;
    if (enc == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_encoder_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    enc->cfg = *cfg;
    enc->rad_per_count = BOTLAB_TWO_PI_F / ((float)cfg->encoder_resolution * cfg->gear_ratio);
    enc->m_per_count = cfg->wheel_radius_m * enc->rad_per_count;
    botlab_encoder_reset(enc);
    return BOTLAB_OK;
}

void botlab_encoder_reset(botlab_encoder_t *enc)
{
    if (enc == NULL) {
        return;
    }
    enc->last_raw = 0u;
    enc->primed = false;
    enc->total_counts = 0;
    enc->speed_m_s = 0.0f;
    enc->rejected = false;
    enc->held_dt_s = 0.0f;
    enc->implausible_samples = 0u;
}

/* (int32_t)(raw - last) without the implementation-defined conversion of an
 * out-of-range unsigned value: the difference mod 2^32, read as signed. */
static int32_t wrapped_difference(uint32_t raw, uint32_t last)
{
    const uint32_t diff = raw - last;
    if (diff <= (uint32_t)INT32_MAX) {
        return (int32_t)diff;
    }
    return -(int32_t)(UINT32_MAX - diff) - 1;
}

/* The guard of encoder.h: may a rim have turned dcounts over span_s? */
static bool plausible(const botlab_encoder_t *enc, int64_t dcounts, float span_s)
{
    const float limit = enc->cfg.max_speed_m_s * span_s / enc->m_per_count + 1.0f;
    const float magnitude = (float)(dcounts < 0 ? -dcounts : dcounts);
    return !(magnitude > limit);
}

botlab_status_t botlab_encoder_step(botlab_encoder_t *enc, uint32_t raw_count, float measured_dt_s,
                                    botlab_encoder_sample_t *out)
{
    botlab_status_t st = BOTLAB_OK;
    int64_t dcounts = 0;
    float dphi_rad = 0.0f;
    float arc_m = 0.0f;

    if (enc == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (enc->primed) {
        const bool dt_ok = measured_dt_s > 0.0f && botlab_isfinite(measured_dt_s);
        const float span_s = enc->rejected ? enc->held_dt_s + measured_dt_s : measured_dt_s;
        /* In int64 so that polarity -1 on a half-turn (-2^31) cannot overflow. */
        dcounts = (int64_t)enc->cfg.polarity * (int64_t)wrapped_difference(raw_count, enc->last_raw);
        if (enc->cfg.max_speed_m_s > 0.0f && dt_ok && !plausible(enc, dcounts, span_s)) {
            enc->implausible_samples += 1u;
            if (enc->rejected) {
                enc->last_raw = raw_count; /* the counter did jump: re-latch */
                enc->rejected = false;
            } else {
                enc->rejected = true;
                enc->held_dt_s = measured_dt_s;
            }
            if (out != NULL) {
                out->delta_counts = 0;
                out->delta_angle_rad = 0.0f;
                out->arc_m = 0.0f;
                out->speed_m_s = enc->speed_m_s;
            }
            return BOTLAB_ERR_RANGE;
        }
        enc->total_counts += dcounts;
        dphi_rad = (float)dcounts * enc->rad_per_count;
        arc_m = enc->cfg.wheel_radius_m * dphi_rad;
        /* A denormal dt can make arc / dt overflow: treat it as no period. */
        if (dt_ok && botlab_isfinite(arc_m / span_s)) {
            enc->speed_m_s = arc_m / span_s;
        } else {
            st = BOTLAB_ERR_PERIOD;
        }
    }
    /* The first step has no previous sample: it only latches, whatever its dt. */
    enc->last_raw = raw_count;
    enc->primed = true;
    enc->rejected = false;

    if (out != NULL) {
        /* Only +2^31 (a half-turn seen through polarity -1) does not fit. */
        out->delta_counts = dcounts > INT32_MAX ? INT32_MAX : (int32_t)dcounts;
        out->delta_angle_rad = dphi_rad;
        out->arc_m = arc_m;
        out->speed_m_s = enc->speed_m_s;
    }
    return st;
}

float botlab_encoder_counts_per_rev(const botlab_encoder_t *enc)
{
    if (enc == NULL) {
        return 0.0f;
    }
    return (float)enc->cfg.encoder_resolution * enc->cfg.gear_ratio;
}

int64_t botlab_encoder_total_counts(const botlab_encoder_t *enc)
{
    return enc == NULL ? 0 : enc->total_counts;
}

float botlab_encoder_angle_rad(const botlab_encoder_t *enc)
{
    if (enc == NULL) {
        return 0.0f;
    }
    /* From the exact integer total, never from a running float sum: the
     * error stays one rounding, whatever the number of steps. */
    return (float)enc->total_counts * enc->rad_per_count;
}
