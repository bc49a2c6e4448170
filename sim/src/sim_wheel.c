#include "botlab/sim_wheel.h"
#include "sim_wheel_step.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_sim_wheel_config_t, sim_wheel, BOTLAB_SIM_WHEEL_CONFIG_FIELDS)

botlab_status_t botlab_sim_wheel_validate(const botlab_sim_wheel_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_WHEEL_CONFIG_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_wheel_init(botlab_sim_wheel_t *wheel, const botlab_sim_wheel_config_t *cfg,
                                      const botlab_sim_motor_t *motor)
{
    botlab_status_t st;
    if (wheel == NULL || cfg == NULL || motor == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_wheel_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    wheel->cfg = *cfg;
    wheel->tau_s = motor->cfg.tau_s;
    wheel->rim_tau_s = motor->cfg.tau_s * cfg->rim_mass_kg / (cfg->body_mass_kg + cfg->rim_mass_kg);
    botlab_sim_wheel_reset(wheel);
    return BOTLAB_OK;
}

void botlab_sim_wheel_reset(botlab_sim_wheel_t *wheel)
{
    wheel->rim_m_s = 0.0;
    wheel->ground_m_s = 0.0;
    wheel->slipping = false;
}

void botlab_sim_wheel_factors(const botlab_sim_wheel_t *wheel, double h_s,
                              botlab_sim_wheel_factors_t *factors)
{
    factors->h_s = h_s;
    factors->inv_h = h_s > 0.0 ? 1.0 / h_s : 0.0;
    factors->grip_decay = exp(-h_s / wheel->tau_s);
    factors->grip_gain = wheel->tau_s * (1.0 - factors->grip_decay);
    factors->slip_decay = exp(-h_s / wheel->rim_tau_s);
    factors->slip_gain = wheel->rim_tau_s * (1.0 - factors->slip_decay);
}

void botlab_sim_wheel_contact(const botlab_sim_wheel_t *wheel, const botlab_sim_terrain_t *terrain,
                              botlab_sim_contact_t *contact)
{
    const double n = wheel->cfg.normal_load_n;
    contact->rolling_n = terrain->rolling_resistance * n;
    contact->traction_n = terrain->traction * n;
    contact->creep_per_n = 1.0 / (terrain->slip_stiffness * n);
    contact->slip_ratio_limit = terrain->traction / terrain->slip_stiffness;
}

void botlab_sim_wheel_step(botlab_sim_wheel_t *wheel, const botlab_sim_motor_t *motor,
                           const botlab_sim_wheel_factors_t *f, double duty_eff,
                           double rub_force_n, const botlab_sim_contact_t *contact,
                           botlab_sim_wheel_step_t *out)
{
    botlab_sim_wheel_step_inline(wheel, motor, f, duty_eff, rub_force_n, contact, out);
}

void botlab_sim_wheel_push(botlab_sim_wheel_t *wheel, double dv_m_s)
{
    wheel->ground_m_s += dv_m_s;
    if (!wheel->slipping) {
        /* The obstacle holds the contact point: a gripping rim turns with the
         * ground and the creep goes (else the v_ref regularisation of the slip
         * ratio would let a wheel stalled against a wall creep on). */
        wheel->rim_m_s = wheel->ground_m_s;
    }
}
