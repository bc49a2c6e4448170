/* One driven wheel: motor, rim and wheel-ground contact (longitudinal slip).
 *
 * Two speeds per wheel: the rim speed v_r (what the encoder sees) and the
 * ground speed v_g (how fast the wheel's contact point moves over the
 * ground: what moves the body).  Masses: m_b, the share of the robot this
 * wheel pushes; m_w, the rotor, gearbox and wheel reflected to the rim;
 * m_eq = m_b + m_w.  N is the wheel's normal load, F_rr = c_rr N the
 * terrain's extra rolling resistance, F_rub the rubbing force (sim_rub.h).
 *
 * Grip (the default): rim and body move together, with the motor law of
 * sim_motor.h on the whole m_eq and the Coulomb loads F_rub + F_rr against
 * the motion, discretised exactly for a step h with duty held:
 *     v_r[k+1] = v_ss + (v_r[k] - v_ss) e^(-h/tau)
 *     rim distance = v_ss h + (v_r[k] - v_ss) tau (1 - e^(-h/tau))
 * The ground must transmit the force that accelerates the body and
 * overcomes the terrain:  F_t = m_b dv_r/dt + F_rr sgn(v).  In this regime
 * the tyre creeps: slip ratio s = F_t / (C_s N), and
 *     v_g = v_r - s max(|v_r|, v_ref)       (v_ref = 0.05 m/s keeps s finite at rest)
 * so on the mat at constant speed (F_t = 0) v_g = v_r exactly.
 *
 * Slip (when |F_t| would exceed mu N): rim and body separate, the traction
 * is saturated at F_t = mu N sgn(v_r - v_g), and
 *     m_w dv_r/dt = F_d (duty - intercept - slope v_r) - F_rub sgn(v_r) - F_t
 *          (the motor law with tau_w = tau m_w / m_eq and load F_rub + F_t)
 *     m_b dv_g/dt = F_t - F_rr sgn(v_g)
 * The wheel grips again once the slip speed falls to the creep limit,
 * |v_r - v_g| <= (mu / C_s) max(|v_r|, v_ref).
 *
 * Coulomb friction holds a wheel at rest: it starts only when the target of
 * the forward line is > 0 or that of the reverse line is < 0; a wheel that
 * would pass through zero within a step stops there for the rest of it.
 */
#ifndef BOTLAB_SIM_WHEEL_H
#define BOTLAB_SIM_WHEEL_H

#include <stdbool.h>
#include "botlab/params.h"
#include "botlab/status.h"
#include "botlab/sim_motor.h"
#include "botlab/sim_terrain.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_SIM_SLIP_REFERENCE_SPEED_M_S 0.05

/* Defaults: the MBot of sim.h's defaults (mass 1.5 kg, 0.8 of it on the
 * drive wheels); the sim derives these from its own config. */
#define BOTLAB_SIM_WHEEL_CONFIG_FIELDS(F, E, S) \
    F(double, body_mass_kg, 0.75, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "kg", \
      "m_b, the share of the robot this wheel pushes") \
    F(double, rim_mass_kg, 0.2, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "kg", \
      "m_w, rotor, gearbox and wheel reflected to the rim") \
    F(double, normal_load_n, 5.88399, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "N", \
      "N, the wheel's normal load")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_WHEEL_CONFIG_FIELDS)
} botlab_sim_wheel_config_t;

/* Exponential factors of one step length, precomputed. */
typedef struct {
    double h_s, inv_h;
    double grip_decay, grip_gain; /* e^(-h/tau),   tau   (1 - e^(-h/tau)) */
    double slip_decay, slip_gain; /* e^(-h/tau_w), tau_w (1 - e^(-h/tau_w)) */
} botlab_sim_wheel_factors_t;

/* A terrain's forces on this wheel, precomputed (N is fixed). */
typedef struct {
    double rolling_n;        /* F_rr = c_rr N */
    double traction_n;       /* mu N */
    double creep_per_n;      /* 1 / (C_s N): slip ratio per newton transmitted */
    double slip_ratio_limit; /* mu / C_s: the slip ratio at the traction limit */
} botlab_sim_contact_t;

typedef struct {
    double rim_m;     /* rim distance of the step (encoder) */
    double ground_m;  /* ground distance of the step (body) */
    double current_a; /* winding current at the end of the step */
    double rim_m_s, ground_m_s; /* speeds at the end of the step */
} botlab_sim_wheel_step_t;

typedef struct {
    botlab_sim_wheel_config_t cfg;
    double tau_s, rim_tau_s;
    double rim_m_s, ground_m_s;
    bool slipping;
} botlab_sim_wheel_t;

botlab_sim_wheel_config_t botlab_sim_wheel_default_config(void);
botlab_status_t botlab_sim_wheel_validate(const botlab_sim_wheel_config_t *cfg, botlab_field_path_t *where);
/* The motor must have been initialised with m_eq = body_mass_kg + rim_mass_kg. */
botlab_status_t botlab_sim_wheel_init(botlab_sim_wheel_t *wheel, const botlab_sim_wheel_config_t *cfg,
                                      const botlab_sim_motor_t *motor);
void botlab_sim_wheel_reset(botlab_sim_wheel_t *wheel);
void botlab_sim_wheel_factors(const botlab_sim_wheel_t *wheel, double h_s,
                              botlab_sim_wheel_factors_t *factors);
void botlab_sim_wheel_contact(const botlab_sim_wheel_t *wheel, const botlab_sim_terrain_t *terrain,
                              botlab_sim_contact_t *contact);
void botlab_sim_wheel_step(botlab_sim_wheel_t *wheel, const botlab_sim_motor_t *motor,
                           const botlab_sim_wheel_factors_t *factors, double duty_eff,
                           double rub_force_n, const botlab_sim_contact_t *contact,
                           botlab_sim_wheel_step_t *out);
/* An external impulse (a wall) changes the ground speed by dv; a gripping
 * rim takes the new ground speed (no creep against an obstacle), a
 * slipping one keeps its own. */
void botlab_sim_wheel_push(botlab_sim_wheel_t *wheel, double dv_m_s);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_WHEEL_H */
