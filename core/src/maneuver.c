/* Drive-distance and turn-angle legs on odometry (see maneuver.h). */
#include "botlab/maneuver.h"

#include <math.h>
#include <stddef.h>

#include "botlab/odometry.h"

BOTLAB_DEFINE_DEFAULT(botlab_maneuver_config_t, maneuver, BOTLAB_MANEUVER_CONFIG_FIELDS)

botlab_status_t botlab_maneuver_validate(const botlab_maneuver_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_MANEUVER_CONFIG_FIELDS);
    if (cfg->amount == 0.0f || (cfg->kind == BOTLAB_MANEUVER_DRIVE && cfg->amount < 0.0f)) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "amount");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_maneuver_init(botlab_maneuver_t *m, const botlab_maneuver_config_t *cfg)
{
    if (m == NULL) {
        return BOTLAB_ERR_NULL;
    }
    const botlab_status_t st = botlab_maneuver_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    m->cfg = *cfg;
    m->started = false;
    m->x0_m = m->y0_m = m->heading0_rad = 0.0f;
    m->cos0 = 1.0f;
    m->sin0 = 0.0f;
    m->status = BOTLAB_MANEUVER_RUNNING;
    m->progress = 0.0f;
    return BOTLAB_OK;
}

botlab_status_t botlab_maneuver_start(botlab_maneuver_t *m, float x_m, float y_m, float heading_unwrapped_rad)
{
    if (m == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (!botlab_isfinite(x_m) || !botlab_isfinite(y_m) || !botlab_isfinite(heading_unwrapped_rad)) {
        return BOTLAB_ERR_NONFINITE;
    }
    m->x0_m = x_m;
    m->y0_m = y_m;
    m->heading0_rad = heading_unwrapped_rad;
    m->cos0 = cosf(heading_unwrapped_rad);
    m->sin0 = sinf(heading_unwrapped_rad);
    m->started = true;
    m->status = BOTLAB_MANEUVER_RUNNING;
    m->progress = 0.0f;
    return BOTLAB_OK;
}

static float clampf_to(float x, float lo, float hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* The speed of the proportional law for what remains (> tolerance). */
static float leg_speed(const botlab_maneuver_config_t *cfg, float remaining)
{
    const float floor_speed = cfg->floor < cfg->top ? cfg->floor : cfg->top;
    return clampf_to(cfg->gain_per_s * remaining, floor_speed, cfg->top);
}

static void stopped(botlab_maneuver_output_t *out, botlab_maneuver_status_t status, float progress)
{
    out->vx_m_s = 0.0f;
    out->wz_rad_s = 0.0f;
    out->status = status;
    out->progress = progress;
}

botlab_status_t botlab_maneuver_step(botlab_maneuver_t *m, float x_m, float y_m, float heading_unwrapped_rad,
                                     float elapsed_s, botlab_maneuver_output_t *out)
{
    float remaining, sign;
    if (m == NULL || out == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (!m->started) {
        stopped(out, m->status, 0.0f);
        return BOTLAB_ERR_RANGE;
    }
    if (!botlab_isfinite(x_m) || !botlab_isfinite(y_m) || !botlab_isfinite(heading_unwrapped_rad) || !botlab_isfinite(elapsed_s)) {
        stopped(out, m->status, m->progress);
        return BOTLAB_ERR_NONFINITE;
    }
    if (m->status != BOTLAB_MANEUVER_RUNNING) {
        stopped(out, m->status, m->progress);
        return BOTLAB_OK;
    }
    sign = 1.0f;
    if (m->cfg.kind == BOTLAB_MANEUVER_DRIVE) {
        m->progress = (x_m - m->x0_m) * m->cos0 + (y_m - m->y0_m) * m->sin0;
        remaining = m->cfg.amount - m->progress;
    } else {
        sign = m->cfg.amount > 0.0f ? 1.0f : -1.0f;
        m->progress = heading_unwrapped_rad - m->heading0_rad;
        remaining = sign * (m->cfg.amount - m->progress);
    }
    if (remaining < m->cfg.tolerance) {
        m->status = BOTLAB_MANEUVER_DONE;
    } else if (elapsed_s >= m->cfg.time_limit_s) {
        m->status = m->cfg.give_up ? BOTLAB_MANEUVER_GAVE_UP : BOTLAB_MANEUVER_TIMED_OUT;
    }
    if (m->status != BOTLAB_MANEUVER_RUNNING) {
        stopped(out, m->status, m->progress);
        return BOTLAB_OK;
    }
    out->status = BOTLAB_MANEUVER_RUNNING;
    out->progress = m->progress;
    if (m->cfg.kind == BOTLAB_MANEUVER_DRIVE) {
        out->vx_m_s = leg_speed(&m->cfg, remaining);
        out->wz_rad_s = m->cfg.heading_hold_gain_per_s * botlab_wrap_angle(m->heading0_rad - heading_unwrapped_rad);
    } else {
        out->vx_m_s = 0.0f;
        out->wz_rad_s = sign * leg_speed(&m->cfg, remaining);
    }
    return BOTLAB_OK;
}
