/* Battery: open-circuit voltage falling with the charge, internal resistance.
 *
 *     V_oc(q)  = empty_voltage_v + (full_voltage_v - empty_voltage_v) q,  q in [0, 1]
 *     V_t      = max(0, V_oc(q) - I R_int)          terminal voltage
 *     I        = idle_current_a + sum_wheels max(0, duty_i i_i)
 *                (PWM: the battery carries the winding current i only for
 *                 the on-time; braking energy is not returned)
 *     dq/dt    = -I / (3600 capacity_ah)            (capacity 0: never drains)
 *     duty_eff = duty V_t / nominal_voltage_v       what reaches the motor,
 *                in units of duty at the nominal voltage, where the
 *                calibration lines hold.
 * The sim steps the battery at each control tick with the mean current of
 * the period before, so the voltage that reaches the motors changes at the
 * ticks, as the duties do (a lag of one control period, far below the
 * battery's own drain and sag time scales).
 */
#ifndef BOTLAB_SIM_BATTERY_H
#define BOTLAB_SIM_BATTERY_H

#include "botlab/params.h"
#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Rule by hand: empty_voltage_v <= full_voltage_v (BOTLAB_ERR_LIMITS). */
#define BOTLAB_SIM_BATTERY_CONFIG_FIELDS(F, E, S) \
    F(double, full_voltage_v, 12.6, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "V", \
      "open-circuit voltage at full charge") \
    F(double, empty_voltage_v, 11.4, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "V", \
      "open-circuit voltage when empty, <= full_voltage_v") \
    F(double, nominal_voltage_v, 12.2, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "V", \
      "the voltage at which the calibration lines hold") \
    F(double, internal_resistance_ohm, 0.1, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "ohm", \
      "internal resistance") \
    F(double, capacity_ah, 6.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "Ah", \
      "capacity; 0 = never drains") \
    F(double, initial_charge, 0.75, 0.0, 1.0, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "", \
      "state of charge at start, 0 (empty) .. 1 (full)") \
    F(double, idle_current_a, 0.8, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "A", \
      "current of the electronics, drawn always")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_BATTERY_CONFIG_FIELDS)
} botlab_sim_battery_config_t;

typedef struct {
    botlab_sim_battery_config_t cfg;
    double inv_nominal_v;
    double drain_per_as;  /* 1 / (3600 capacity_ah), 0 when capacity is 0 */
    double charge;        /* q */
    double current_a;     /* of the last step */
    double terminal_v;
} botlab_sim_battery_t;

botlab_sim_battery_config_t botlab_sim_battery_default_config(void);
botlab_status_t botlab_sim_battery_validate(const botlab_sim_battery_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_sim_battery_init(botlab_sim_battery_t *bat, const botlab_sim_battery_config_t *cfg);
void botlab_sim_battery_reset(botlab_sim_battery_t *bat);
double botlab_sim_battery_open_circuit_v(const botlab_sim_battery_t *bat);
/* V_t / V_nominal for the current state. */
double botlab_sim_battery_scale(const botlab_sim_battery_t *bat);
/* Draws motor_current_a (the motors' battery current, >= 0) plus the idle
 * current for h_s seconds; updates the charge and the terminal voltage. */
void botlab_sim_battery_step(botlab_sim_battery_t *bat, double motor_current_a, double h_s);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_BATTERY_H */
