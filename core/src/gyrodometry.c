/* Gyrodometry, Algorithm 1 on per-step increments (see gyrodometry.h). */
#include "botlab/gyrodometry.h"
#include "internal.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_gyrodometry_config_t, gyrodometry, BOTLAB_GYRODOMETRY_CONFIG_FIELDS)

botlab_gyrodometry_config_t botlab_gyrodometry_report_config(float dt_s)
{
    botlab_gyrodometry_config_t cfg = botlab_gyrodometry_default_config();
    cfg.dt_s = dt_s;
    return cfg;
}

botlab_status_t botlab_gyrodometry_validate(const botlab_gyrodometry_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_GYRODOMETRY_CONFIG_FIELDS);
    const bool per_step = cfg->threshold_per_step_rad > 0.0f;
    const bool per_rate = cfg->threshold_rate_rad_s > 0.0f;
    if (per_step == per_rate) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "threshold");
    }
    if (per_rate) {
        /* The product can overflow, or underflow to 0 (a threshold of 0
         * would make every gyro increment win). */
        const float threshold_rad = cfg->threshold_rate_rad_s * cfg->dt_s;
        if (!botlab_isfinite(threshold_rad) || threshold_rad <= 0.0f) {
            return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "threshold");
        }
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_gyrodometry_init(botlab_gyrodometry_t *g, const botlab_gyrodometry_config_t *cfg)
{
    botlab_status_t st;
    if (g == NULL) return BOTLAB_ERR_NULL;
    st = botlab_gyrodometry_validate(cfg, NULL);
    if (st != BOTLAB_OK) return st;
    g->cfg = *cfg;
    g->threshold_rad = (cfg->threshold_per_step_rad > 0.0f)
                           ? cfg->threshold_per_step_rad
                           : cfg->threshold_rate_rad_s * cfg->dt_s;
    botlab_gyrodometry_reset(g);
    return BOTLAB_OK;
}

void botlab_gyrodometry_reset(botlab_gyrodometry_t *g)
{
    if (g == NULL) return;
    g->heading_rad = 0.0f;
    g->pending_rad = 0.0f;
    g->difference_rad = 0.0f;
    g->source = BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY;
    g->gyro_steps = 0u;
    g->odometry_steps = 0u;
    g->ignored_gyro_steps = 0u;
}

static uint32_t saturating_increment(uint32_t n)
{
    return (n < UINT32_MAX) ? n + 1u : n;
}

float botlab_gyrodometry_step(botlab_gyrodometry_t *g, float dtheta_odometry_rad,
                              float dtheta_gyro_rad, bool imu_trusted)
{
    bool gyro_usable;
    float dtheta;
    if (g == NULL) return dtheta_odometry_rad;
    g->difference_rad = 0.0f;
    if (!botlab_isfinite(dtheta_odometry_rad)) {
        g->source = BOTLAB_GYRODOMETRY_SOURCE_NONE;
        return dtheta_odometry_rad;
    }
    gyro_usable = botlab_isfinite(dtheta_gyro_rad) && (imu_trusted || !g->cfg.use_health);
    dtheta = dtheta_odometry_rad;
    g->source = BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY;
    if (gyro_usable) {
        const float difference = dtheta_gyro_rad - dtheta_odometry_rad;
        /* Both finite, but their difference can still overflow: then they
         * certainly disagree by more than any threshold. */
        g->difference_rad = difference;
        if (!(fabsf(difference) <= g->threshold_rad)) {
            dtheta = dtheta_gyro_rad;
            g->source = BOTLAB_GYRODOMETRY_SOURCE_GYRO;
        }
    }
    if (g->source == BOTLAB_GYRODOMETRY_SOURCE_GYRO) {
        g->gyro_steps = saturating_increment(g->gyro_steps);
    } else {
        g->odometry_steps = saturating_increment(g->odometry_steps);
        if (!gyro_usable) g->ignored_gyro_steps = saturating_increment(g->ignored_gyro_steps);
    }
    if (g->cfg.use_health) {
        if (imu_trusted && botlab_isfinite(dtheta + g->pending_rad)) {
            dtheta += g->pending_rad; /* the held ticks were a live gyro */
        }
        g->pending_rad = 0.0f;
    }
    {
        const float heading_rad = g->heading_rad + dtheta;
        if (botlab_isfinite(heading_rad)) g->heading_rad = heading_rad; /* never poisoned */
    }
    return dtheta;
}

float botlab_gyrodometry_step_provisional(botlab_gyrodometry_t *g, float dtheta_odometry_rad,
                                          float dtheta_gyro_rad)
{
    float pending;
    if (g == NULL) return dtheta_odometry_rad;
    if (!botlab_isfinite(dtheta_odometry_rad) || !botlab_isfinite(dtheta_gyro_rad) || !g->cfg.use_health) {
        /* nothing to hold (or no monitor): an ordinary untrusted step */
        return botlab_gyrodometry_step(g, dtheta_odometry_rad, dtheta_gyro_rad, !g->cfg.use_health);
    }
    g->difference_rad = dtheta_gyro_rad - dtheta_odometry_rad;
    pending = g->pending_rad;
    g->source = BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY;
    if (!(fabsf(g->difference_rad) <= g->threshold_rad)) {
        pending += g->difference_rad; /* rule(...) - dtheta_odometry */
        g->source = BOTLAB_GYRODOMETRY_SOURCE_PENDING;
    }
    if (botlab_isfinite(pending)) g->pending_rad = pending;
    g->odometry_steps = saturating_increment(g->odometry_steps);
    {
        const float heading_rad = g->heading_rad + dtheta_odometry_rad;
        if (botlab_isfinite(heading_rad)) g->heading_rad = heading_rad;
    }
    return dtheta_odometry_rad;
}

float botlab_gyrodometry_heading(const botlab_gyrodometry_t *g)
{
    return (g != NULL) ? g->heading_rad : 0.0f;
}

botlab_gyrodometry_source_t botlab_gyrodometry_source(const botlab_gyrodometry_t *g)
{
    return (g != NULL) ? g->source : BOTLAB_GYRODOMETRY_SOURCE_NONE;
}

float botlab_gyrodometry_threshold(const botlab_gyrodometry_t *g)
{
    return (g != NULL) ? g->threshold_rad : 0.0f;
}

const char *botlab_gyrodometry_source_name(botlab_gyrodometry_source_t source)
{
    switch (source) {
    case BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY: return "odometry";
    case BOTLAB_GYRODOMETRY_SOURCE_GYRO: return "gyro";
    case BOTLAB_GYRODOMETRY_SOURCE_NONE: return "none";
    case BOTLAB_GYRODOMETRY_SOURCE_PENDING: return "pending";
    default: return "unknown";
    }
}
