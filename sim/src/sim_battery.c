#include "botlab/sim_battery.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_sim_battery_config_t, sim_battery, BOTLAB_SIM_BATTERY_CONFIG_FIELDS)

botlab_status_t botlab_sim_battery_validate(const botlab_sim_battery_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_BATTERY_CONFIG_FIELDS);
    if (cfg->empty_voltage_v > cfg->full_voltage_v) {
        return botlab_field_path_set(where, BOTLAB_ERR_LIMITS, "empty_voltage_v");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_battery_init(botlab_sim_battery_t *bat, const botlab_sim_battery_config_t *cfg)
{
    botlab_status_t st;
    if (bat == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_battery_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    bat->cfg = *cfg;
    bat->inv_nominal_v = 1.0 / cfg->nominal_voltage_v;
    bat->drain_per_as = cfg->capacity_ah > 0.0 ? 1.0 / (3600.0 * cfg->capacity_ah) : 0.0;
    botlab_sim_battery_reset(bat);
    return BOTLAB_OK;
}

double botlab_sim_battery_open_circuit_v(const botlab_sim_battery_t *bat)
{
    return bat->cfg.empty_voltage_v + (bat->cfg.full_voltage_v - bat->cfg.empty_voltage_v) * bat->charge;
}

static void update_terminal(botlab_sim_battery_t *bat)
{
    bat->terminal_v = fmax(0.0, botlab_sim_battery_open_circuit_v(bat) -
                                    bat->current_a * bat->cfg.internal_resistance_ohm);
}

void botlab_sim_battery_reset(botlab_sim_battery_t *bat)
{
    bat->charge = bat->cfg.initial_charge;
    bat->current_a = bat->cfg.idle_current_a;
    update_terminal(bat);
}

double botlab_sim_battery_scale(const botlab_sim_battery_t *bat)
{
    return bat->terminal_v * bat->inv_nominal_v;
}

void botlab_sim_battery_step(botlab_sim_battery_t *bat, double motor_current_a, double h_s)
{
    double charge, v;
    bat->current_a = bat->cfg.idle_current_a + (motor_current_a > 0.0 ? motor_current_a : 0.0);
    charge = bat->charge - bat->current_a * h_s * bat->drain_per_as;
    bat->charge = charge > 0.0 ? charge : 0.0;
    v = bat->cfg.empty_voltage_v + (bat->cfg.full_voltage_v - bat->cfg.empty_voltage_v) * bat->charge -
        bat->current_a * bat->cfg.internal_resistance_ohm;
    bat->terminal_v = v > 0.0 ? v : 0.0;
}
