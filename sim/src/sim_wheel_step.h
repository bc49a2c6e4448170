/* The per-step wheel dynamics of sim_wheel.h, as inline functions: the
 * sim's physics loop includes this file so both wheels' steps inline into
 * it (their latency chains then overlap); sim_wheel.c wraps the same code
 * as botlab_sim_wheel_step().  Private to sim/src.
 */
#ifndef BOTLAB_SIM_WHEEL_STEP_H
#define BOTLAB_SIM_WHEEL_STEP_H

#include <math.h>
#include <stdbool.h>
#include "botlab/sim_wheel.h"

static inline int sign_of(double x)
{
    return (x > 0.0) - (x < 0.0);
}

/* The exact first-order step from v towards v_ss (dir = the way the rim
 * turns); a rim that would pass through zero stops there (the time t0 of
 * the crossing solves v_ss + (v - v_ss) e^(-t0/tau) = 0). */
static inline double first_order(double v, double v_ss, int dir, double decay, double gain, double tau,
                          double h, double *distance)
{
    double v1 = v_ss + (v - v_ss) * decay;
    *distance = v_ss * h + (v - v_ss) * gain;
    if (v1 * (double)dir < 0.0) {
        const double t0 = -tau * log(v_ss / (v_ss - v));
        *distance = v_ss * t0 + tau * v;
        v1 = 0.0;
    }
    return v1;
}

/* Picks the line and the target for a rim at rest: forward if the forward
 * target leaves the deadband, reverse likewise, else 0 (held by friction).
 * coulomb_n opposes the motion either way; bias_n is a signed load. */
static inline int start_direction(const botlab_sim_motor_t *motor, double duty, double coulomb_n, double bias_n,
                           double *v_ss)
{
    const double forward = botlab_sim_motor_target_m_s(motor, duty, coulomb_n + bias_n, 1);
    double reverse;
    if (forward > 0.0) {
        *v_ss = forward;
        return 1;
    }
    reverse = botlab_sim_motor_target_m_s(motor, duty, -coulomb_n + bias_n, -1);
    if (reverse < 0.0) {
        *v_ss = reverse;
        return -1;
    }
    *v_ss = 0.0;
    return 0;
}

static inline double current_of(const botlab_sim_motor_t *motor, double duty, double v)
{
    int dir = sign_of(v);
    if (dir == 0) {
        dir = sign_of(duty);
    }
    return botlab_sim_motor_current_a(motor, duty, v, dir);
}

static inline double abs_d(double x)
{
    return x < 0.0 ? -x : x;
}

/* max(|v|, v_ref): the speed a slip ratio refers to. */
static inline double slip_reference(double v)
{
    const double a = abs_d(v);
    return a > BOTLAB_SIM_SLIP_REFERENCE_SPEED_M_S ? a : BOTLAB_SIM_SLIP_REFERENCE_SPEED_M_S;
}

/* The common case in few instructions and no state change: gripping,
 * turning, not stopping within the step, creep within its bounds.  Returns
 * false (and leaves *out undefined) when the general step is needed.  The
 * arithmetic is the general step's, so either path gives the same numbers. */
static inline bool botlab_sim_wheel_fast(const botlab_sim_wheel_t *wheel, const botlab_sim_motor_t *motor,
                                         const botlab_sim_wheel_factors_t *f, double duty_eff,
                                         double rub_force_n, const botlab_sim_contact_t *contact,
                                         botlab_sim_wheel_step_t *out)
{
    const double v = wheel->rim_m_s;
    const botlab_sim_motor_line_cache_t *line;
    double ss, u1, force_n, creep_m_s, g1, rim_m;
    if (wheel->slipping || v == 0.0) {
        return false;
    }
    line = &motor->line[v < 0.0];
    ss = (duty_eff - line->intercept) * line->inv_slope -
         (line->sign * (rub_force_n + contact->rolling_n)) * motor->speed_per_load_m_s_n;
    u1 = ss + (v - ss) * f->grip_decay;
    if (!(u1 * line->sign > 0.0)) {
        return false;
    }
    force_n = wheel->cfg.body_mass_kg * (u1 - v) * f->inv_h + line->sign * contact->rolling_n;
    if (!(abs_d(force_n) <= contact->traction_n)) {
        return false;
    }
    creep_m_s = force_n * contact->creep_per_n * slip_reference(u1);
    g1 = u1 - creep_m_s;
    if (!(g1 * u1 > 0.0)) {
        return false;
    }
    rim_m = ss * f->h_s + (v - ss) * f->grip_gain;
    out->rim_m_s = u1;
    out->ground_m_s = g1;
    out->rim_m = rim_m;
    out->ground_m = rim_m - 0.5 * ((v - wheel->ground_m_s) + creep_m_s) * f->h_s;
    out->current_a = motor->cfg.stall_current_a * (duty_eff - line->slope * u1);
    return true;
}

/* The fast path once more, for a run of steps with the same duty, loads
 * and terrain: what does not depend on the speed is computed once (the
 * targets of both lines), so a step's dependency chain is only the
 * first-order update.  Same expressions, same numbers as above. */
typedef struct {
    double target[2];  /* v_ss on the forward [0] and reverse [1] line */
    double sign[2], slope[2];
    double rolling_n, traction_n, creep_per_n, body_mass_kg;
    double decay, gain, h_s, inv_h, stall_current_a, duty_eff;
} botlab_sim_wheel_run_t;

static inline void botlab_sim_wheel_run_prepare(botlab_sim_wheel_run_t *run, const botlab_sim_wheel_t *wheel,
                                                const botlab_sim_motor_t *motor,
                                                const botlab_sim_wheel_factors_t *f, double duty_eff,
                                                double rub_force_n, const botlab_sim_contact_t *contact)
{
    int d;
    for (d = 0; d < 2; ++d) {
        const botlab_sim_motor_line_cache_t *line = &motor->line[d];
        run->target[d] = (duty_eff - line->intercept) * line->inv_slope -
                         (line->sign * (rub_force_n + contact->rolling_n)) * motor->speed_per_load_m_s_n;
        run->sign[d] = line->sign;
        run->slope[d] = line->slope;
    }
    run->rolling_n = contact->rolling_n;
    run->traction_n = contact->traction_n;
    run->creep_per_n = contact->creep_per_n;
    run->body_mass_kg = wheel->cfg.body_mass_kg;
    run->decay = f->grip_decay;
    run->gain = f->grip_gain;
    run->h_s = f->h_s;
    run->inv_h = f->inv_h;
    run->stall_current_a = motor->cfg.stall_current_a;
    run->duty_eff = duty_eff;
}

/* v, g: the wheel's rim and ground speeds now (gripping).  False when the
 * general step is needed. */
static inline bool botlab_sim_wheel_run_step(const botlab_sim_wheel_run_t *run, double v, double g,
                                             botlab_sim_wheel_step_t *out)
{
    const int reverse = v < 0.0;
    const double ss = run->target[reverse];
    const double sign = run->sign[reverse];
    const double u1 = ss + (v - ss) * run->decay;
    double force_n, creep_m_s, g1, rim_m;
    if (v == 0.0 || !(u1 * sign > 0.0)) {
        return false;
    }
    force_n = run->body_mass_kg * (u1 - v) * run->inv_h + sign * run->rolling_n;
    if (!(abs_d(force_n) <= run->traction_n)) {
        return false;
    }
    creep_m_s = force_n * run->creep_per_n * slip_reference(u1);
    g1 = u1 - creep_m_s;
    if (!(g1 * u1 > 0.0)) {
        return false;
    }
    rim_m = ss * run->h_s + (v - ss) * run->gain;
    out->rim_m_s = u1;
    out->ground_m_s = g1;
    out->rim_m = rim_m;
    out->ground_m = rim_m - 0.5 * ((v - g) + creep_m_s) * run->h_s;
    out->current_a = run->stall_current_a * (run->duty_eff - run->slope[reverse] * u1);
    return true;
}

/* The wheel's speeds after a step of the run above (gripping throughout). */
static inline void botlab_sim_wheel_take(botlab_sim_wheel_t *wheel, const botlab_sim_wheel_step_t *out)
{
    wheel->rim_m_s = out->rim_m_s;
    wheel->ground_m_s = out->ground_m_s;
}

static inline void slip_step(botlab_sim_wheel_t *wheel, const botlab_sim_motor_t *motor,
                      const botlab_sim_wheel_factors_t *f, double duty, double rub_n,
                      const botlab_sim_contact_t *contact, int traction_dir,
                      botlab_sim_wheel_step_t *out)
{
    const double rolling_n = contact->rolling_n;
    const double traction_n = (double)traction_dir * contact->traction_n;
    const double v = wheel->rim_m_s;
    const double vg = wheel->ground_m_s;
    const double h = f->h_s;
    double v1 = 0.0, vg1, v_ss, rim_m = 0.0, ground_m, force_n, accel;
    int dir = sign_of(v);

    /* The rim, on its own small inertia, against rubbing and the traction. */
    if (dir == 0) {
        dir = start_direction(motor, duty, rub_n, traction_n, &v_ss);
    } else {
        v_ss = botlab_sim_motor_target_m_s(motor, duty, (double)dir * rub_n + traction_n, dir);
    }
    if (dir != 0) {
        v1 = first_order(v, v_ss, dir, f->slip_decay, f->slip_gain, wheel->rim_tau_s, h, &rim_m);
    }

    /* The body's share, pushed by the traction against the terrain. */
    if (vg > 0.0) {
        force_n = traction_n - rolling_n;
    } else if (vg < 0.0) {
        force_n = traction_n + rolling_n;
    } else if (abs_d(traction_n) <= rolling_n) {
        force_n = 0.0;
    } else {
        force_n = traction_n - (double)sign_of(traction_n) * rolling_n;
    }
    accel = force_n / wheel->cfg.body_mass_kg;
    vg1 = vg + accel * h;
    if (vg1 * vg < 0.0) {
        /* Stops at t0 = -vg / accel; restarts (if pushed) next step. */
        ground_m = -0.5 * vg * vg / accel;
        vg1 = 0.0;
    } else {
        ground_m = 0.5 * (vg + vg1) * h;
    }

    wheel->slipping = (v1 - vg1) * (double)traction_dir > contact->slip_ratio_limit * slip_reference(v1);
    wheel->rim_m_s = v1;
    wheel->ground_m_s = vg1;
    out->rim_m = rim_m;
    out->ground_m = ground_m;
    out->current_a = current_of(motor, duty, v1);
    out->rim_m_s = v1;
    out->ground_m_s = vg1;
}

static inline void botlab_sim_wheel_step_inline(botlab_sim_wheel_t *wheel, const botlab_sim_motor_t *motor,
                                                const botlab_sim_wheel_factors_t *f, double duty_eff,
                                                double rub_force_n, const botlab_sim_contact_t *contact,
                                                botlab_sim_wheel_step_t *out)
{
    const double rolling_n = contact->rolling_n;
    const double coulomb_n = rub_force_n + rolling_n;
    const double v = wheel->rim_m_s;
    const double slip_before = v - wheel->ground_m_s;
    double v_ss, v1, rim_m, traction_n, slip_m_s, vg1;
    int dir;

    if (botlab_sim_wheel_fast(wheel, motor, f, duty_eff, rub_force_n, contact, out)) {
        wheel->rim_m_s = out->rim_m_s;
        wheel->ground_m_s = out->ground_m_s;
        return;
    }

    if (wheel->slipping) {
        int traction_dir = sign_of(slip_before);
        if (traction_dir != 0) {
            slip_step(wheel, motor, f, duty_eff, rub_force_n, contact, traction_dir, out);
            return;
        }
        wheel->slipping = false;
    }

    dir = sign_of(v);
    if (dir == 0) {
        dir = start_direction(motor, duty_eff, coulomb_n, 0.0, &v_ss);
        if (dir == 0) {
            /* Held at rest by Coulomb friction. */
            out->rim_m = 0.0;
            out->ground_m = -0.5 * slip_before * f->h_s;
            wheel->ground_m_s = 0.0;
            out->current_a = current_of(motor, duty_eff, 0.0);
            out->rim_m_s = 0.0;
            out->ground_m_s = 0.0;
            return;
        }
    } else {
        v_ss = botlab_sim_motor_target_m_s(motor, duty_eff, (double)dir * coulomb_n, dir);
    }
    v1 = first_order(v, v_ss, dir, f->grip_decay, f->grip_gain, wheel->tau_s, f->h_s, &rim_m);

    /* The force the ground has to transmit to keep the grip. */
    traction_n = wheel->cfg.body_mass_kg * (v1 - v) * f->inv_h + (double)dir * rolling_n;
    if (abs_d(traction_n) > contact->traction_n) {
        slip_step(wheel, motor, f, duty_eff, rub_force_n, contact, sign_of(traction_n), out);
        return;
    }

    /* Creep: the tyre slips in proportion to the force it transmits. */
    slip_m_s = traction_n * contact->creep_per_n * slip_reference(v1);
    vg1 = v1 - slip_m_s;
    if (vg1 * v1 <= 0.0) {
        vg1 = 0.0;
        slip_m_s = v1;
    }
    wheel->rim_m_s = v1;
    wheel->ground_m_s = vg1;
    out->rim_m = rim_m;
    out->ground_m = rim_m - 0.5 * (slip_before + slip_m_s) * f->h_s;
    out->current_a = current_of(motor, duty_eff, v1);
    out->rim_m_s = v1;
    out->ground_m_s = vg1;
}

#endif /* BOTLAB_SIM_WHEEL_STEP_H */
