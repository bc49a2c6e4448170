/* Per-wheel motor calibration lines (see wheel_calibration.h). */
#include "botlab/wheel_calibration.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_calibration_line_t, calibration_line, BOTLAB_CALIBRATION_LINE_CONFIG_FIELDS)
BOTLAB_DEFINE_DEFAULT(botlab_wheel_calibration_config_t, wheel_calibration, BOTLAB_WHEEL_CALIBRATION_CONFIG_FIELDS)

botlab_status_t botlab_calibration_line_validate(const botlab_calibration_line_t *cfg,
                                                 botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    /* finite first (the table's order), so a NaN slope is reported as
     * non-finite rather than as "slope <= 0" */
    BOTLAB_CHECK_FIELDS(BOTLAB_CALIBRATION_LINE_CONFIG_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_wheel_calibration_validate(const botlab_wheel_calibration_config_t *cfg,
                                                  botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_WHEEL_CALIBRATION_CONFIG_FIELDS);
    /* The deadband is crossed away from zero in each direction. */
    if (!(cfg->forward.intercept >= 0.0f)) {
        return botlab_field_path_set(where, BOTLAB_ERR_CALIBRATION, "forward.intercept");
    }
    if (!(cfg->reverse.intercept <= 0.0f)) {
        return botlab_field_path_set(where, BOTLAB_ERR_CALIBRATION, "reverse.intercept");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_wheel_calibration_init(botlab_wheel_calibration_t *cal,
                                              const botlab_wheel_calibration_config_t *cfg)
{
    botlab_status_t st;
    if (cal == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_wheel_calibration_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    cal->cfg = *cfg;
    return BOTLAB_OK;
}

float botlab_wheel_calibration_duty(const botlab_wheel_calibration_t *cal, float rim_speed_m_s)
{
    const botlab_calibration_line_t *line;
    /* A NaN command must never reach the motor as "full duty": no motion. */
    if (cal == NULL || !botlab_isfinite(rim_speed_m_s) || rim_speed_m_s == 0.0f) {
        return 0.0f;
    }
    line = rim_speed_m_s > 0.0f ? &cal->cfg.forward : &cal->cfg.reverse;
    return line->slope * rim_speed_m_s + line->intercept;
}

float botlab_wheel_calibration_speed(const botlab_wheel_calibration_t *cal, float duty)
{
    if (cal == NULL || !botlab_isfinite(duty)) {
        return 0.0f;
    }
    if (duty > cal->cfg.forward.intercept) {
        return (duty - cal->cfg.forward.intercept) / cal->cfg.forward.slope;
    }
    if (duty < cal->cfg.reverse.intercept) {
        return (duty - cal->cfg.reverse.intercept) / cal->cfg.reverse.slope;
    }
    return 0.0f; /* inside the deadband the motor does not turn */
}

float botlab_wheel_calibration_max_forward_m_s(const botlab_wheel_calibration_t *cal)
{
    /* An intercept >= 1 means full duty cannot overcome the deadband. */
    return botlab_wheel_calibration_speed(cal, 1.0f);
}

float botlab_wheel_calibration_max_reverse_m_s(const botlab_wheel_calibration_t *cal)
{
    /* 0 - v rather than -v: a blocked reverse reports +0, not -0. */
    return 0.0f - botlab_wheel_calibration_speed(cal, -1.0f);
}
