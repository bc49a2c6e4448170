/* IMU health monitor (rules in imu_health.h). */
#include "botlab/imu_health.h"
#include "internal.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

/* A timeout is reached when the float sum of dt_s is within this relative
 * margin of it: k additions round by up to about k * 6e-8. */
#define BOTLAB_IMU_HEALTH_TIME_TOL 1e-4f

BOTLAB_DEFINE_DEFAULT(botlab_imu_health_config_t, imu_health, BOTLAB_IMU_HEALTH_CONFIG_FIELDS)

botlab_status_t botlab_imu_health_validate(const botlab_imu_health_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_IMU_HEALTH_CONFIG_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_imu_health_init(botlab_imu_health_t *mon, const botlab_imu_health_config_t *cfg)
{
    botlab_status_t st;
    if (mon == NULL) return BOTLAB_ERR_NULL;
    st = botlab_imu_health_validate(cfg, NULL);
    if (st != BOTLAB_OK) return st;
    mon->cfg = *cfg;
    mon->stale_after_s = cfg->sample_timeout_s * (1.0f - BOTLAB_IMU_HEALTH_TIME_TOL);
    mon->not_started_after_s = cfg->startup_timeout_s * (1.0f - BOTLAB_IMU_HEALTH_TIME_TOL);
    botlab_imu_health_reset(mon);
    return BOTLAB_OK;
}

void botlab_imu_health_reset(botlab_imu_health_t *mon)
{
    if (mon == NULL) return;
    mon->state = BOTLAB_IMU_STARTING;
    mon->trusted = false;
    mon->changed = false;
    mon->started = false;
    mon->have_previous = false;
    mon->previous_bits = 0u;
    mon->identical_count = 0u;
    mon->good_count = 0u;
    mon->since_sample_s = 0.0f;
    mon->fault_count = 0u;
    mon->provisional = false;
    mon->good = false;
}

bool botlab_imu_state_is_fault(botlab_imu_state_t state)
{
    switch (state) {
    case BOTLAB_IMU_NOT_STARTED:
    case BOTLAB_IMU_STALE:
    case BOTLAB_IMU_FROZEN:
    case BOTLAB_IMU_OUT_OF_RANGE:
    case BOTLAB_IMU_NONFINITE:
        return true;
    default:
        return false;
    }
}

static uint32_t saturating_increment(uint32_t n)
{
    return (n < UINT32_MAX) ? n + 1u : n;
}

static void enter_fault(botlab_imu_health_t *mon, botlab_imu_state_t fault)
{
    if (mon->state != fault) mon->fault_count = saturating_increment(mon->fault_count);
    mon->state = fault;
    mon->good_count = 0u;
}

static void judge_sample(botlab_imu_health_t *mon, float gyro_z_rad_s)
{
    uint32_t bits;
    mon->started = true;
    mon->since_sample_s = 0.0f;
    if (!botlab_isfinite(gyro_z_rad_s)) {
        mon->have_previous = false; /* a bad sample ends the identical run */
        mon->identical_count = 0u;
        enter_fault(mon, BOTLAB_IMU_NONFINITE);
        return;
    }
    if (fabsf(gyro_z_rad_s) > mon->cfg.max_abs_rate_rad_s) {
        mon->have_previous = false;
        mon->identical_count = 0u;
        enter_fault(mon, BOTLAB_IMU_OUT_OF_RANGE);
        return;
    }
    memcpy(&bits, &gyro_z_rad_s, sizeof bits);
    if (mon->have_previous && bits == mon->previous_bits) {
        mon->identical_count = saturating_increment(mon->identical_count);
        if (mon->identical_count >= mon->cfg.frozen_count) enter_fault(mon, BOTLAB_IMU_FROZEN);
        /* a repeat is never trusted, even before FROZEN: only provisional */
        mon->provisional = (mon->state == BOTLAB_IMU_OK);
        return;
    }
    mon->have_previous = true;
    mon->previous_bits = bits;
    mon->identical_count = 1u;
    mon->good = true;
    if (mon->state != BOTLAB_IMU_OK) {
        if (mon->state != BOTLAB_IMU_RECOVERING) {
            mon->state = BOTLAB_IMU_RECOVERING;
            mon->good_count = 0u;
        }
        mon->good_count = saturating_increment(mon->good_count);
        if (mon->good_count >= mon->cfg.recover_count) mon->state = BOTLAB_IMU_OK;
    }
    mon->trusted = (mon->state == BOTLAB_IMU_OK);
}

static void no_sample(botlab_imu_health_t *mon, float dt_s)
{
    const float limit_s = mon->started ? mon->stale_after_s : mon->not_started_after_s;
    /* Stop adding once the limit is reached, so the sum can never overflow. */
    if (botlab_isfinite(dt_s) && dt_s > 0.0f && mon->since_sample_s < limit_s) {
        mon->since_sample_s += dt_s;
    }
    if (mon->since_sample_s < limit_s) {
        mon->provisional = mon->started && mon->state == BOTLAB_IMU_OK;
        return;
    }
    enter_fault(mon, mon->started ? BOTLAB_IMU_STALE : BOTLAB_IMU_NOT_STARTED);
}

botlab_imu_state_t botlab_imu_health_step(botlab_imu_health_t *mon, bool new_sample,
                                          float gyro_z_rad_s, float dt_s)
{
    botlab_imu_state_t before;
    if (mon == NULL) return BOTLAB_IMU_NOT_STARTED;
    before = mon->state;
    mon->trusted = false;
    mon->provisional = false;
    mon->good = false;
    if (new_sample) {
        judge_sample(mon, gyro_z_rad_s);
    } else {
        no_sample(mon, dt_s);
    }
    mon->changed = (mon->state != before);
    return mon->state;
}

botlab_imu_state_t botlab_imu_health_state(const botlab_imu_health_t *mon)
{
    return (mon != NULL) ? mon->state : BOTLAB_IMU_NOT_STARTED;
}

bool botlab_imu_health_trusted(const botlab_imu_health_t *mon)
{
    return (mon != NULL) && mon->trusted;
}

bool botlab_imu_health_provisional(const botlab_imu_health_t *mon)
{
    return (mon != NULL) && mon->provisional;
}

bool botlab_imu_health_good(const botlab_imu_health_t *mon)
{
    return (mon != NULL) && mon->good;
}

const char *botlab_imu_state_name(botlab_imu_state_t state)
{
    switch (state) {
    case BOTLAB_IMU_OK: return "ok";
    case BOTLAB_IMU_STARTING: return "starting";
    case BOTLAB_IMU_NOT_STARTED: return "not_started";
    case BOTLAB_IMU_STALE: return "stale";
    case BOTLAB_IMU_FROZEN: return "frozen";
    case BOTLAB_IMU_OUT_OF_RANGE: return "out_of_range";
    case BOTLAB_IMU_NONFINITE: return "nonfinite";
    case BOTLAB_IMU_RECOVERING: return "recovering";
    default: return "unknown";
    }
}
