/* DC gearmotor of one wheel, identified by its calibration lines.
 *
 * The profile's lines ("Botlab: Motion and Odometry", eq. 1-8) say where the motor settles:
 *     duty = slope_dir * v + intercept_dir        (v = rim speed, m/s)
 * Read as a DC motor with negligible inductance, the duty (at the nominal
 * battery voltage) splits into a back-EMF part proportional to speed
 * (slope * v: the "viscous" term, 1/slope is the speed per unit of duty) and
 * a resistive part that carries the torque (intercept: the Coulomb friction
 * of motor, gearbox and wheel on the rubber mat).  With the robot's
 * equivalent mass m_eq at the rim the speed obeys a first-order law:
 *     tau dv/dt = v_ss - v
 *     v_ss      = (duty_eff - intercept_dir) / slope_dir - load_n * tau / m_eq
 * where load_n is any further force opposing the rim (rubbing, extra rolling
 * resistance, the ground's traction reaction), signed along forward motion.
 * The force per unit of duty is F_d = m_eq / (tau * slope_dir), so a load of
 * load_n newtons costs load_n / F_d of duty.  dir is the direction the rim
 * turns (+1 forward line, -1 reverse line); at rest the rim starts only when
 * the target on that side leaves the deadband (see botlab_sim_wheel_step).
 *
 * Duties here are in the wheel's forward sense: the sim multiplies the
 * H-bridge duty from the firmware by the motor's polarity (how the motor is
 * wired and mounted) first.
 *
 * Winding current (for the battery), positive when motoring:
 *     i = stall_current_a * (duty_eff - slope_dir * v)
 * i.e. the resistive share of the voltage over the winding resistance.
 */
#ifndef BOTLAB_SIM_MOTOR_H
#define BOTLAB_SIM_MOTOR_H

#include <stdint.h>
#include "botlab/params.h"
#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The intercept's side is the motor's rule (forward [0, 1), reverse (-1, 0]). */
#define BOTLAB_SIM_MOTOR_LINE_CONFIG_FIELDS(F, E, S) \
    F(double, slope, 1.5, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_CALIBRATION, "duty/(m/s)", \
      "duty per m/s of rim speed") \
    F(double, intercept, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_CALIBRATION, "duty", \
      "duty at zero speed; >= 0 on the forward line, <= 0 on the reverse line")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_MOTOR_LINE_CONFIG_FIELDS)
} botlab_sim_motor_line_t;

/* Rules by hand: the intercepts' sides and |intercept| < 1 (a deadband that
 * swallows full duty never moves), polarity +1 or -1. */
#define BOTLAB_SIM_MOTOR_CONFIG_FIELDS(F, E, S) \
    S(botlab_sim_motor_line_t, forward, sim_motor_line, "the forward calibration line") \
    S(botlab_sim_motor_line_t, reverse, sim_motor_line, "the reverse calibration line") \
    F(double, tau_s, 0.1, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_GAIN, "s", \
      "time constant with the wheel gripping") \
    F(double, stall_current_a, 2.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "A", \
      "winding current at rest, duty 1, nominal voltage") \
    F(int32_t, polarity, 1, -1, 1, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_POLARITY, "", \
      "+1 if a positive H-bridge duty drives the wheel forward, else -1")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_MOTOR_CONFIG_FIELDS)
} botlab_sim_motor_config_t;

/* One line, ready for the hot path: index 0 forward, 1 reverse. */
typedef struct {
    double sign;      /* +1 forward, -1 reverse */
    double slope, inv_slope, intercept;
} botlab_sim_motor_line_cache_t;

typedef struct {
    botlab_sim_motor_config_t cfg;
    botlab_sim_motor_line_cache_t line[2];
    double equivalent_mass_kg;   /* m_eq at the rim */
    double inv_slope_forward, inv_slope_reverse;
    double speed_per_load_m_s_n; /* tau / m_eq */
} botlab_sim_motor_t;

botlab_sim_motor_line_t botlab_sim_motor_line_default_config(void);
botlab_status_t botlab_sim_motor_line_validate(const botlab_sim_motor_line_t *cfg, botlab_field_path_t *where);
botlab_sim_motor_config_t botlab_sim_motor_default_config(void);
botlab_status_t botlab_sim_motor_validate(const botlab_sim_motor_config_t *cfg, botlab_field_path_t *where);
/* equivalent_mass_kg (> 0) is the mass the motor accelerates when the wheel
 * grips: its share of the robot plus the rim's reflected inertia. */
botlab_status_t botlab_sim_motor_init(botlab_sim_motor_t *motor, const botlab_sim_motor_config_t *cfg,
                                      double equivalent_mass_kg);
/* v_ss on the line of direction dir (+1 or -1) for a signed load (inline:
 * it runs twice per wheel and physics step). */
static inline double botlab_sim_motor_target_m_s(const botlab_sim_motor_t *motor, double duty_eff,
                                                 double load_n, int dir)
{
    if (dir >= 0) {
        return (duty_eff - motor->cfg.forward.intercept) * motor->inv_slope_forward -
               load_n * motor->speed_per_load_m_s_n;
    }
    return (duty_eff - motor->cfg.reverse.intercept) * motor->inv_slope_reverse -
           load_n * motor->speed_per_load_m_s_n;
}
/* Winding current at rim speed v (dir picks the line). */
static inline double botlab_sim_motor_current_a(const botlab_sim_motor_t *motor, double duty_eff,
                                                double rim_m_s, int dir)
{
    const double slope = dir >= 0 ? motor->cfg.forward.slope : motor->cfg.reverse.slope;
    return motor->cfg.stall_current_a * (duty_eff - slope * rim_m_s);
}
/* Rim force per unit of duty on the line of dir, N. */
double botlab_sim_motor_force_per_duty_n(const botlab_sim_motor_t *motor, int dir);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_MOTOR_H */
