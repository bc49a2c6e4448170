#include "botlab/sim_motor.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_sim_motor_line_t, sim_motor_line, BOTLAB_SIM_MOTOR_LINE_CONFIG_FIELDS)

botlab_status_t botlab_sim_motor_line_validate(const botlab_sim_motor_line_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_MOTOR_LINE_CONFIG_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

BOTLAB_DEFINE_DEFAULT(botlab_sim_motor_config_t, sim_motor, BOTLAB_SIM_MOTOR_CONFIG_FIELDS)

botlab_status_t botlab_sim_motor_validate(const botlab_sim_motor_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_MOTOR_CONFIG_FIELDS);
    /* The deadband sits on its own side of zero, and one that swallows full
     * duty never moves the wheel: refuse it. */
    if (cfg->forward.intercept < 0.0 || cfg->forward.intercept >= 1.0) {
        return botlab_field_path_set(where, BOTLAB_ERR_CALIBRATION, "forward.intercept");
    }
    if (cfg->reverse.intercept > 0.0 || cfg->reverse.intercept <= -1.0) {
        return botlab_field_path_set(where, BOTLAB_ERR_CALIBRATION, "reverse.intercept");
    }
    if (cfg->polarity == 0) {
        return botlab_field_path_set(where, BOTLAB_ERR_POLARITY, "polarity");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_motor_init(botlab_sim_motor_t *motor, const botlab_sim_motor_config_t *cfg,
                                      double equivalent_mass_kg)
{
    botlab_status_t st;
    if (motor == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_motor_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    if (!isfinite(equivalent_mass_kg)) {
        return BOTLAB_ERR_NONFINITE;
    }
    if (equivalent_mass_kg <= 0.0) {
        return BOTLAB_ERR_RANGE;
    }
    motor->cfg = *cfg;
    motor->equivalent_mass_kg = equivalent_mass_kg;
    motor->inv_slope_forward = 1.0 / cfg->forward.slope;
    motor->inv_slope_reverse = 1.0 / cfg->reverse.slope;
    motor->speed_per_load_m_s_n = cfg->tau_s / equivalent_mass_kg;
    motor->line[0].sign = 1.0;
    motor->line[0].slope = cfg->forward.slope;
    motor->line[0].inv_slope = motor->inv_slope_forward;
    motor->line[0].intercept = cfg->forward.intercept;
    motor->line[1].sign = -1.0;
    motor->line[1].slope = cfg->reverse.slope;
    motor->line[1].inv_slope = motor->inv_slope_reverse;
    motor->line[1].intercept = cfg->reverse.intercept;
    return BOTLAB_OK;
}

double botlab_sim_motor_force_per_duty_n(const botlab_sim_motor_t *motor, int dir)
{
    const double slope = dir >= 0 ? motor->cfg.forward.slope : motor->cfg.reverse.slope;
    return motor->equivalent_mass_kg / (motor->cfg.tau_s * slope);
}
