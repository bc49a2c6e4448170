/* The physics: one kernel, plant_integrate(), takes the two wheels' step
 * results into the encoders, the battery's charge, the body and the wall
 * travel.  Both stepping paths call it: the general step
 * (botlab_sim_physics_step: every case, one (sub)step) and the fast run
 * (botlab_sim_run_fast: gripping wheels between discrete instants, the
 * state in locals so consecutive steps overlap in the CPU).  The paths
 * differ only in how the wheels are stepped (sim_wheel_step.h: the same
 * arithmetic) and in when walls and gyro samples are looked at. */
#include "sim_internal.h"
#include "sim_wheel_step.h"

#include <math.h>
#include <stddef.h>

/* The state a physics step advances. */
typedef struct {
    botlab_sim_wheel_t wheel[2];
    botlab_sim_body_t body;
    double distance_m[2];         /* the encoders' rim distances */
    double battery_as, battery_s; /* charge drawn and time since the last tick */
    double travel_m;              /* since the last wall check */
} sim_plant_t;

static void plant_load(const botlab_sim_t *sim, sim_plant_t *p)
{
    p->wheel[LEFT] = sim->wheel[LEFT];
    p->wheel[RIGHT] = sim->wheel[RIGHT];
    p->body = sim->body;
    p->distance_m[LEFT] = sim->encoder[LEFT].distance_m;
    p->distance_m[RIGHT] = sim->encoder[RIGHT].distance_m;
    p->battery_as = sim->battery_as;
    p->battery_s = sim->battery_s;
    p->travel_m = sim->travel_m;
}

static void plant_store(botlab_sim_t *sim, const sim_plant_t *p)
{
    sim->wheel[LEFT] = p->wheel[LEFT];
    sim->wheel[RIGHT] = p->wheel[RIGHT];
    sim->body = p->body;
    sim->encoder[LEFT].distance_m = p->distance_m[LEFT];
    sim->encoder[RIGHT].distance_m = p->distance_m[RIGHT];
    sim->battery_as = p->battery_as;
    sim->battery_s = p->battery_s;
    sim->travel_m = p->travel_m;
}

/* THE kernel: a (sub)step of length h whose wheel results are ws. */
static inline void plant_integrate(sim_plant_t *p, const double duty[2], const botlab_sim_wheel_step_t ws[2],
                                   double h, bool walls)
{
    double current_a = 0.0;
    int w;
    for (w = 0; w < 2; ++w) {
        /* PWM: the battery carries the winding current for the on-time only. */
        const double battery_a = duty[w] * ws[w].current_a;
        current_a += battery_a > 0.0 ? battery_a : 0.0;
        p->distance_m[w] += ws[w].rim_m; /* botlab_sim_encoder_step, inlined */
    }
    /* The battery integrates this at the next tick (sim_tick.c). */
    p->battery_as += current_a * h;
    p->battery_s += h;
    botlab_sim_body_step(&p->body, ws[LEFT].ground_m, ws[RIGHT].ground_m);
    if (walls) {
        p->travel_m += fabs(0.5 * (ws[LEFT].ground_m + ws[RIGHT].ground_m));
    }
}

void botlab_sim_update_terrain(botlab_sim_t *sim)
{
    const botlab_sim_config_t *cfg = &sim->cfg;
    if (cfg->region_count == 0) {
        sim->terrain[LEFT] = sim->terrain[RIGHT] = sim->base_terrain;
    } else {
        /* The contact points: half the true base to each side of the centre. */
        const double half = 0.5 * cfg->wheel_base_m;
        const double ox = -half * sim->body.sin_h, oy = half * sim->body.cos_h;
        sim->terrain[LEFT] = botlab_sim_terrain_at(cfg->regions, cfg->region_count, sim->base_terrain,
                                                   sim->body.x_m + ox, sim->body.y_m + oy);
        sim->terrain[RIGHT] = botlab_sim_terrain_at(cfg->regions, cfg->region_count, sim->base_terrain,
                                                    sim->body.x_m - ox, sim->body.y_m - oy);
    }
}

/* The body turned about its centre by an outside hand: the heading only. */
static void hand_turn(botlab_sim_body_t *body, double dtheta_rad)
{
    const double c = body->cos_h, s = body->sin_h;
    const double cos_d = cos(dtheta_rad), sin_d = sin(dtheta_rad);
    body->cos_h = c * cos_d - s * sin_d;
    body->sin_h = s * cos_d + c * sin_d;
    body->heading_rad += dtheta_rad;
}

/* Removes the body's speed into each wall it touches. */
static void stop_at_walls(botlab_sim_t *sim, const botlab_sim_contacts_t *contacts)
{
    int k;
    for (k = 0; k < contacts->count; ++k) {
        const double v = 0.5 * (sim->wheel[LEFT].ground_m_s + sim->wheel[RIGHT].ground_m_s);
        const double into = sim->body.cos_h * contacts->nx[k] + sim->body.sin_h * contacts->ny[k];
        if (v * into < 0.0) {
            const double dv = -v * into * into;
            botlab_sim_wheel_push(&sim->wheel[LEFT], dv);
            botlab_sim_wheel_push(&sim->wheel[RIGHT], dv);
        }
    }
}

/* Only when the centre may have reached a wall since the last check
 * (sim_world.h: clearance); a step without a check has no contact. */
static void check_walls(botlab_sim_t *sim, double h_s, const botlab_sim_wheel_step_t ws[2])
{
    botlab_sim_contacts_t contacts;
    const double x0 = sim->body.x_m, y0 = sim->body.y_m;
    botlab_sim_world_resolve(&sim->world, &sim->body.x_m, &sim->body.y_m, sim->cfg.body_radius_m, &contacts);
    if (contacts.count > 0) {
        /* Held by the wall, a gripping wheel turns exactly as far as its
         * contact point moved along the heading this step: the push-out and
         * the step's creep are taken off its rim (else a robot stalled
         * against a wall would creep on its encoders). */
        const double along = (sim->body.x_m - x0) * sim->body.cos_h + (sim->body.y_m - y0) * sim->body.sin_h;
        int w;
        for (w = 0; w < 2; ++w) {
            if (!sim->wheel[w].slipping) {
                sim->encoder[w].distance_m += along - (ws[w].rim_m - ws[w].ground_m);
            }
        }
    }
    stop_at_walls(sim, &contacts);
    sim->clearance_m = contacts.clearance_m;
    sim->travel_m = 0.0;
    botlab_sim_world_account(&sim->world, contacts.count > 0, h_s);
}

/* A wheel held still (STALL): no motion, the winding at its stall current. */
static void held_wheel(botlab_sim_wheel_t *wheel, const botlab_sim_motor_t *motor, double duty_eff,
                       botlab_sim_wheel_step_t *out)
{
    wheel->rim_m_s = 0.0;
    wheel->ground_m_s = 0.0;
    wheel->slipping = false;
    out->rim_m = 0.0;
    out->ground_m = 0.0;
    out->rim_m_s = 0.0;
    out->ground_m_s = 0.0;
    out->current_a = current_of(motor, duty_eff, 0.0);
}

/* What is due at the start of a general step: events, rub toggles, the
 * terrain under the wheels, the faults' ends (sim_faults.c). */
static void discrete_updates(botlab_sim_t *sim, double t_s)
{
    int w;
    if (sim->next_event < sim->event_count) {
        botlab_sim_apply_events(sim, t_s);
    }
    for (w = 0; w < 2; ++w) {
        if (t_s >= sim->rub[w].next_toggle_s) {
            sim->rub_n[w] = botlab_sim_rub_force_n(&sim->rub[w], t_s);
        }
    }
    botlab_sim_update_terrain(sim);
    botlab_sim_faults_step(sim, t_s);
}

void botlab_sim_physics_step(botlab_sim_t *sim, double t_s, const botlab_sim_wheel_factors_t *f)
{
    const double h = f[LEFT].h_s;
    const double scale = sim->battery_scale;
    const bool walls = sim->cfg.world.walls != NULL;
    botlab_sim_wheel_step_t ws[2];
    sim_plant_t p;
    int w;

    discrete_updates(sim, t_s);
    plant_load(sim, &p);
    for (w = 0; w < 2; ++w) {
        if (sim->held_mask & (1 << w)) {
            held_wheel(&p.wheel[w], &sim->motor[w], sim->duty[w] * scale, &ws[w]);
        } else {
            botlab_sim_wheel_step_inline(&p.wheel[w], &sim->motor[w], &f[w], sim->duty[w] * scale,
                                         sim->rub_n[w], &sim->contact[w][sim->terrain[w]], &ws[w]);
        }
    }
    plant_integrate(&p, sim->duty, ws, h, walls);
    if (sim->hand_turn_rad_s != 0.0) {
        hand_turn(&p.body, sim->hand_turn_rad_s * h);
    }
    plant_store(sim, &p);
    if (walls) {
        if (sim->travel_m >= sim->clearance_m) {
            check_walls(sim, h, ws);
        } else {
            sim->world.in_contact = false;
        }
    }
    if (t_s + h >= sim->imu.next_sample_s - BOTLAB_SIM_TIME_EPS_S) {
        botlab_sim_imu_sample(&sim->imu, t_s + h, sim->body.heading_rad);
    }
}

/* The first step k >= k0 of a fast run (from sim->step) at whose end the
 * gyro samples, by botlab_sim_physics_step's own test. */
static int64_t next_sample_step(const botlab_sim_t *sim, int64_t k0)
{
    const double h = sim->h_s;
    const double due = sim->imu.next_sample_s - BOTLAB_SIM_TIME_EPS_S;
    int64_t k = (int64_t)floor((due - h) / h) - sim->step - 1;
    if (k < k0) {
        k = k0;
    }
    while ((double)(sim->step + k) * h + h < due) {
        ++k;
    }
    return k;
}

/* After a fast run of k steps: a step without a wall check touches
 * nothing; the last one is checked when the travel reached the clearance. */
static void fast_run_walls(botlab_sim_t *sim, int64_t k, bool wall_check, const botlab_sim_wheel_step_t last[2])
{
    if (k > 1 || !wall_check) {
        sim->world.in_contact = false;
    }
    if (wall_check) {
        check_walls(sim, sim->h_s, last);
    }
}

int64_t botlab_sim_run_fast(botlab_sim_t *sim, int64_t max_steps)
{
    const double h = sim->h_s;
    const double eff_l = sim->duty[LEFT] * sim->battery_scale, eff_r = sim->duty[RIGHT] * sim->battery_scale;
    const bool walls = sim->cfg.world.walls != NULL;
    const double clearance = sim->clearance_m;
    sim_plant_t p;
    bool wall_check = false;
    int64_t k = 0;
    int64_t imu_k = next_sample_step(sim, 0);
    botlab_sim_wheel_run_t run_l, run_r;
    botlab_sim_wheel_step_t ws[2];

    if (sim->wheel[LEFT].slipping || sim->wheel[RIGHT].slipping) {
        return 0;
    }
    plant_load(sim, &p);
    botlab_sim_wheel_run_prepare(&run_l, &p.wheel[LEFT], &sim->motor[LEFT], &sim->factors[LEFT], eff_l,
                                 sim->rub_n[LEFT], &sim->contact[LEFT][sim->terrain[LEFT]]);
    botlab_sim_wheel_run_prepare(&run_r, &p.wheel[RIGHT], &sim->motor[RIGHT], &sim->factors[RIGHT], eff_r,
                                 sim->rub_n[RIGHT], &sim->contact[RIGHT][sim->terrain[RIGHT]]);
    while (k < max_steps) {
        botlab_sim_wheel_step_t ol, orr;
        if (!botlab_sim_wheel_run_step(&run_l, p.wheel[LEFT].rim_m_s, p.wheel[LEFT].ground_m_s, &ol) ||
            !botlab_sim_wheel_run_step(&run_r, p.wheel[RIGHT].rim_m_s, p.wheel[RIGHT].ground_m_s, &orr)) {
            break;
        }
        ws[LEFT] = ol;
        ws[RIGHT] = orr;
        botlab_sim_wheel_take(&p.wheel[LEFT], &ol);
        botlab_sim_wheel_take(&p.wheel[RIGHT], &orr);
        plant_integrate(&p, sim->duty, ws, h, walls);
        if (k == imu_k) {
            botlab_sim_imu_sample(&sim->imu, (double)(sim->step + k) * h + h, p.body.heading_rad);
            imu_k = next_sample_step(sim, k + 1);
        }
        ++k;
        if (walls && p.travel_m >= clearance) {
            wall_check = true;
            break;
        }
    }
    if (k == 0) {
        return 0;
    }
    plant_store(sim, &p);
    if (walls) {
        fast_run_walls(sim, k, wall_check, ws);
    }
    return k;
}

int64_t botlab_sim_free_steps(const botlab_sim_t *sim, double t0_s)
{
    /* Those that end before the next tick, and start before the next rub
     * toggle or event (1e-7 of a step of margin against rounding).  Gyro
     * samples are taken inside the run. */
    const double inv_h = 1.0 / sim->h_s;
    double n = ceil((sim->next_tick_s - t0_s) * inv_h - 1e-7) - 1.0;
    double m = sim->rub[LEFT].next_toggle_s < sim->rub[RIGHT].next_toggle_s ? sim->rub[LEFT].next_toggle_s
                                                                             : sim->rub[RIGHT].next_toggle_s;
    if (sim->next_event < sim->event_count && sim->events[sim->next_event].time_s < m) {
        m = sim->events[sim->next_event].time_s;
    }
    m = ceil((m - t0_s) * inv_h - 1e-7);
    if (m < n) {
        n = m;
    }
    if (!(n > 0.0)) {
        return 0;
    }
    return n > 1e15 ? (int64_t)1e15 : (int64_t)n;
}

/* The first piece from exp(), the second from the whole step's,
 * e^(-h2/tau) = e^(-h/tau) / e^(-h1/tau) (one exp per time constant
 * instead of two). */
void botlab_sim_split_factors(const botlab_sim_t *sim, double h1_s, botlab_sim_wheel_factors_t first[2],
                              botlab_sim_wheel_factors_t second[2])
{
    int w;
    for (w = 0; w < 2; ++w) {
        const botlab_sim_wheel_t *wheel = &sim->wheel[w];
        const botlab_sim_wheel_factors_t *whole = &sim->factors[w];
        botlab_sim_wheel_factors_t *a = &first[w], *b = &second[w];
        if (w == 1 && wheel->tau_s == sim->wheel[0].tau_s && wheel->rim_tau_s == sim->wheel[0].rim_tau_s) {
            *a = first[0];
            *b = second[0];
            break;
        }
        botlab_sim_wheel_factors(wheel, h1_s, a);
        b->h_s = whole->h_s - h1_s;
        b->inv_h = 1.0 / b->h_s;
        b->grip_decay = whole->grip_decay / a->grip_decay;
        b->grip_gain = wheel->tau_s * (1.0 - b->grip_decay);
        b->slip_decay = whole->slip_decay / a->slip_decay;
        b->slip_gain = wheel->rim_tau_s * (1.0 - b->slip_decay);
    }
}
