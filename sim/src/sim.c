#include "botlab/sim.h"
#include "sim_wheel_step.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

/* Times closer than this are the same instant (k * h and k * T rounding). */
#define BOTLAB_SIM_TIME_EPS_S 1e-9

enum { LEFT = 0, RIGHT = 1 };

static botlab_status_t fail(const char **section, const char **field, const char *sec,
                            const char *name, botlab_status_t status)
{
    if (section != NULL) {
        *section = sec;
    }
    if (field != NULL) {
        *field = name;
    }
    return status;
}

static botlab_status_t check_part(botlab_status_t st, const char **section, const char *sec)
{
    if (st != BOTLAB_OK && section != NULL) {
        *section = sec;
    }
    return st;
}

botlab_status_t botlab_sim_validate(const botlab_sim_config_t *cfg, const char **section,
                                    const char **field)
{
    botlab_status_t st;
    int i;
    double period_s;
    if (section != NULL) *section = NULL;
    if (field != NULL) *field = NULL;
    if (cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_firmware_validate(&cfg->firmware, field);
    if (st != BOTLAB_OK) return check_part(st, section, "firmware");
    if (!isfinite(cfg->control_rate_hz)) return fail(section, field, "sim", "control_rate_hz", BOTLAB_ERR_NONFINITE);
    if (cfg->control_rate_hz <= 0.0) return fail(section, field, "sim", "control_rate_hz", BOTLAB_ERR_PERIOD);
    period_s = 1.0 / cfg->control_rate_hz;
    if (fabs((double)cfg->firmware.drive.dt_s - period_s) > 1e-6 * period_s) {
        return fail(section, field, "sim", "control_rate_hz", BOTLAB_ERR_PERIOD);
    }

    if (!isfinite(cfg->physics_rate_hz)) return fail(section, field, "sim", "physics_rate_hz", BOTLAB_ERR_NONFINITE);
    if (cfg->physics_rate_hz <= 0.0) return fail(section, field, "sim", "physics_rate_hz", BOTLAB_ERR_PERIOD);
    if (1.0 / cfg->physics_rate_hz > period_s * (1.0 + 1e-9)) {
        return fail(section, field, "sim", "physics_rate_hz", BOTLAB_ERR_PERIOD);
    }
    if (!isfinite(cfg->jitter_std_s)) return fail(section, field, "sim", "jitter_std_s", BOTLAB_ERR_NONFINITE);
    if (cfg->jitter_std_s < 0.0) return fail(section, field, "sim", "jitter_std_s", BOTLAB_ERR_RANGE);
    if (!isfinite(cfg->timer_resolution_s)) return fail(section, field, "sim", "timer_resolution_s", BOTLAB_ERR_NONFINITE);
    if (cfg->timer_resolution_s < 0.0) return fail(section, field, "sim", "timer_resolution_s", BOTLAB_ERR_RANGE);

    if (!isfinite(cfg->left_wheel_radius_m)) return fail(section, field, "plant", "left_wheel_radius_m", BOTLAB_ERR_NONFINITE);
    if (!isfinite(cfg->right_wheel_radius_m)) return fail(section, field, "plant", "right_wheel_radius_m", BOTLAB_ERR_NONFINITE);
    if (!isfinite(cfg->wheel_base_m)) return fail(section, field, "plant", "wheel_base_m", BOTLAB_ERR_NONFINITE);
    if (!isfinite(cfg->body_radius_m)) return fail(section, field, "plant", "body_radius_m", BOTLAB_ERR_NONFINITE);
    if (cfg->left_wheel_radius_m <= 0.0) return fail(section, field, "plant", "left_wheel_radius_m", BOTLAB_ERR_RADIUS);
    if (cfg->right_wheel_radius_m <= 0.0) return fail(section, field, "plant", "right_wheel_radius_m", BOTLAB_ERR_RADIUS);
    if (cfg->wheel_base_m <= 0.0) return fail(section, field, "plant", "wheel_base_m", BOTLAB_ERR_BASE);
    if (cfg->body_radius_m <= 0.0) return fail(section, field, "plant", "body_radius_m", BOTLAB_ERR_RADIUS);

    if (!isfinite(cfg->mass_kg)) return fail(section, field, "plant", "mass_kg", BOTLAB_ERR_NONFINITE);
    if (!isfinite(cfg->drive_load_fraction)) return fail(section, field, "plant", "drive_load_fraction", BOTLAB_ERR_NONFINITE);
    if (!isfinite(cfg->rim_mass_kg)) return fail(section, field, "plant", "rim_mass_kg", BOTLAB_ERR_NONFINITE);
    if (cfg->mass_kg <= 0.0) return fail(section, field, "plant", "mass_kg", BOTLAB_ERR_RANGE);
    if (cfg->drive_load_fraction <= 0.0 || cfg->drive_load_fraction > 1.0) {
        return fail(section, field, "plant", "drive_load_fraction", BOTLAB_ERR_RANGE);
    }
    if (cfg->rim_mass_kg <= 0.0) return fail(section, field, "plant", "rim_mass_kg", BOTLAB_ERR_RANGE);

    st = botlab_sim_motor_validate(&cfg->left_motor, field);
    if (st != BOTLAB_OK) return check_part(st, section, "left_motor");
    st = botlab_sim_motor_validate(&cfg->right_motor, field);
    if (st != BOTLAB_OK) return check_part(st, section, "right_motor");
    st = botlab_sim_encoder_validate(&cfg->left_encoder, field);
    if (st != BOTLAB_OK) return check_part(st, section, "left_encoder");
    st = botlab_sim_encoder_validate(&cfg->right_encoder, field);
    if (st != BOTLAB_OK) return check_part(st, section, "right_encoder");
    st = botlab_sim_rub_validate(&cfg->left_rub, field);
    if (st != BOTLAB_OK) return check_part(st, section, "left_rub");
    st = botlab_sim_rub_validate(&cfg->right_rub, field);
    if (st != BOTLAB_OK) return check_part(st, section, "right_rub");
    st = botlab_sim_battery_validate(&cfg->battery, field);
    if (st != BOTLAB_OK) return check_part(st, section, "battery");
    st = botlab_sim_imu_validate(&cfg->imu, field);
    if (st != BOTLAB_OK) return check_part(st, section, "imu");
    if (cfg->imu.sample_rate_hz > cfg->physics_rate_hz * (1.0 + 1e-9)) {
        /* At most one gyro sample per physics step. */
        return fail(section, field, "imu", "sample_rate_hz", BOTLAB_ERR_RANGE);
    }
    for (i = 0; i < BOTLAB_SIM_TERRAIN_COUNT; ++i) {
        st = botlab_sim_terrain_validate(&cfg->terrains[i], field);
        if (st != BOTLAB_OK) return check_part(st, section, botlab_sim_terrain_name(i));
    }
    if (cfg->initial_terrain < 0 || cfg->initial_terrain >= BOTLAB_SIM_TERRAIN_COUNT) {
        return fail(section, field, "sim", "initial_terrain", BOTLAB_ERR_MODE);
    }
    if (cfg->region_count > 0 && cfg->regions == NULL) {
        return fail(section, field, "sim", "regions", BOTLAB_ERR_NULL);
    }
    for (i = 0; i < (int)cfg->region_count; ++i) {
        st = botlab_sim_region_validate(&cfg->regions[i], field);
        if (st != BOTLAB_OK) return check_part(st, section, "regions");
    }
    st = botlab_sim_world_validate(&cfg->world, field);
    if (st != BOTLAB_OK) return check_part(st, section, "world");
    if (!isfinite(cfg->initial_x_m)) return fail(section, field, "sim", "initial_x_m", BOTLAB_ERR_NONFINITE);
    if (!isfinite(cfg->initial_y_m)) return fail(section, field, "sim", "initial_y_m", BOTLAB_ERR_NONFINITE);
    if (!isfinite(cfg->initial_heading_rad)) return fail(section, field, "sim", "initial_heading_rad", BOTLAB_ERR_NONFINITE);
    return BOTLAB_OK;
}

botlab_status_t botlab_sim_init(botlab_sim_t *sim, const botlab_sim_config_t *cfg)
{
    botlab_status_t st;
    botlab_sim_wheel_config_t wheel_cfg;
    botlab_sim_jitter_config_t jitter_cfg;
    double equivalent_mass_kg;
    int w;
    if (sim == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_validate(cfg, NULL, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    memset(sim, 0, sizeof(*sim));
    sim->cfg = *cfg;
    sim->h_s = 1.0 / cfg->physics_rate_hz;
    sim->period_s = 1.0 / cfg->control_rate_hz;

    wheel_cfg.body_mass_kg = 0.5 * cfg->mass_kg;
    wheel_cfg.rim_mass_kg = cfg->rim_mass_kg;
    wheel_cfg.normal_load_n = 0.5 * cfg->mass_kg * BOTLAB_SIM_GRAVITY_M_S2 * cfg->drive_load_fraction;
    equivalent_mass_kg = wheel_cfg.body_mass_kg + wheel_cfg.rim_mass_kg;
    st = botlab_sim_motor_init(&sim->motor[LEFT], &cfg->left_motor, equivalent_mass_kg);
    if (st == BOTLAB_OK) st = botlab_sim_motor_init(&sim->motor[RIGHT], &cfg->right_motor, equivalent_mass_kg);
    for (w = 0; w < 2 && st == BOTLAB_OK; ++w) {
        int t;
        st = botlab_sim_wheel_init(&sim->wheel[w], &wheel_cfg, &sim->motor[w]);
        botlab_sim_wheel_factors(&sim->wheel[w], sim->h_s, &sim->factors[w]);
        for (t = 0; t < BOTLAB_SIM_TERRAIN_COUNT; ++t) {
            botlab_sim_wheel_contact(&sim->wheel[w], &cfg->terrains[t], &sim->contact[w][t]);
        }
    }
    if (st == BOTLAB_OK) st = botlab_sim_encoder_init(&sim->encoder[LEFT], &cfg->left_encoder, cfg->left_wheel_radius_m);
    if (st == BOTLAB_OK) st = botlab_sim_encoder_init(&sim->encoder[RIGHT], &cfg->right_encoder, cfg->right_wheel_radius_m);
    if (st == BOTLAB_OK) st = botlab_sim_rub_init(&sim->rub[LEFT], &cfg->left_rub, cfg->seed, BOTLAB_SIM_STREAM_RUB_LEFT);
    if (st == BOTLAB_OK) st = botlab_sim_rub_init(&sim->rub[RIGHT], &cfg->right_rub, cfg->seed, BOTLAB_SIM_STREAM_RUB_RIGHT);
    if (st == BOTLAB_OK) st = botlab_sim_battery_init(&sim->battery, &cfg->battery);
    if (st == BOTLAB_OK) st = botlab_sim_imu_init(&sim->imu, &cfg->imu, cfg->seed);
    if (st == BOTLAB_OK) st = botlab_sim_world_init(&sim->world, &cfg->world);
    jitter_cfg.period_s = sim->period_s;
    jitter_cfg.std_s = cfg->jitter_std_s;
    if (st == BOTLAB_OK) st = botlab_sim_jitter_init(&sim->jitter, &jitter_cfg, cfg->seed);
    if (st == BOTLAB_OK) st = botlab_firmware_init(&sim->fw, &cfg->firmware);
    if (st != BOTLAB_OK) {
        return st;
    }
    botlab_sim_reset(sim);
    return BOTLAB_OK;
}

void botlab_sim_reset(botlab_sim_t *sim)
{
    const botlab_sim_config_t *cfg = &sim->cfg;
    int w;
    for (w = 0; w < 2; ++w) {
        botlab_sim_wheel_reset(&sim->wheel[w]);
        botlab_sim_encoder_reset(&sim->encoder[w]);
        botlab_sim_rub_reset(&sim->rub[w]);
        sim->duty[w] = 0.0;
        sim->rub_n[w] = 0.0;
    }
    sim->rub_n[LEFT] = botlab_sim_rub_force_n(&sim->rub[LEFT], 0.0);
    sim->rub_n[RIGHT] = botlab_sim_rub_force_n(&sim->rub[RIGHT], 0.0);
    botlab_sim_battery_reset(&sim->battery);
    sim->battery_as = 0.0;
    sim->battery_s = 0.0;
    sim->battery_scale = botlab_sim_battery_scale(&sim->battery);
    (void)botlab_sim_body_init(&sim->body, cfg->wheel_base_m, cfg->initial_x_m, cfg->initial_y_m,
                               cfg->initial_heading_rad);
    botlab_sim_imu_reset(&sim->imu, 0.0, cfg->initial_heading_rad);
    botlab_sim_world_reset(&sim->world);
    botlab_sim_jitter_reset(&sim->jitter);
    botlab_firmware_reset(&sim->fw);
    sim->step = 0;
    sim->next_tick_s = 0.0;
    sim->last_tick_s = 0.0;
    sim->ticks = 0;
    sim->clearance_m = 0.0; /* check at the first step */
    sim->travel_m = 0.0;
    sim->base_terrain = cfg->initial_terrain;
    sim->terrain[LEFT] = sim->terrain[RIGHT] = cfg->initial_terrain;
    memset(&sim->out, 0, sizeof(sim->out));
    memset(&sim->last_row, 0, sizeof(sim->last_row));
    sim->events = NULL;
    sim->event_count = 0;
    sim->next_event = 0;
    sim->hand_turn_rad_s = 0.0;
    sim->glitch_counts[LEFT] = sim->glitch_counts[RIGHT] = 0u;
    sim->overrun_ticks = 0;
    sim->brownout_v = 0.0;
    sim->brownout_end_s = -1.0;
    sim->supply_v = sim->battery.terminal_v;
    sim->stall_mask = 0;
    sim->stall_end_s = 0.0;
}

static void update_terrain(botlab_sim_t *sim);

static bool command_finite(const botlab_drive_command_t *c)
{
    return isfinite(c->vx_m_s) && isfinite(c->wz_rad_s) && isfinite(c->left_m_s) &&
           isfinite(c->right_m_s) && isfinite(c->duty_left) && isfinite(c->duty_right);
}

/* The rules of the fault kinds (sim.h); *name is the refused field. */
static botlab_status_t check_fault(const botlab_sim_event_t *e, const char **name)
{
    switch (e->kind) {
    case BOTLAB_SIM_EVENT_ENCODER_GLITCH:
        if (e->value < 0 || e->value > 1) { *name = "value"; return BOTLAB_ERR_MODE; }
        if (!isfinite(e->amount)) { *name = "amount"; return BOTLAB_ERR_NONFINITE; }
        if (e->amount != floor(e->amount) || e->amount == 0.0 || fabs(e->amount) > 2147483647.0) {
            *name = "amount";
            return BOTLAB_ERR_RANGE;
        }
        return BOTLAB_OK;
    case BOTLAB_SIM_EVENT_LOOP_OVERRUN:
        if (e->value < 1 || e->value > BOTLAB_SIM_MAX_OVERRUN_TICKS) { *name = "value"; return BOTLAB_ERR_RANGE; }
        return BOTLAB_OK;
    case BOTLAB_SIM_EVENT_BROWNOUT:
    case BOTLAB_SIM_EVENT_STALL:
        if (e->kind == BOTLAB_SIM_EVENT_BROWNOUT) {
            if (!isfinite(e->amount)) { *name = "amount"; return BOTLAB_ERR_NONFINITE; }
            if (e->amount < 0.0) { *name = "amount"; return BOTLAB_ERR_RANGE; }
        } else if (e->value < 1 || e->value > 3) {
            *name = "value";
            return BOTLAB_ERR_MODE;
        }
        if (!isfinite(e->duration_s)) { *name = "duration_s"; return BOTLAB_ERR_NONFINITE; }
        if (e->duration_s <= 0.0) { *name = "duration_s"; return BOTLAB_ERR_RANGE; }
        return BOTLAB_OK;
    default:
        return BOTLAB_OK;
    }
}

botlab_status_t botlab_sim_validate_events(const botlab_sim_event_t *events, uint32_t count,
                                           uint32_t *bad_index, const char **field)
{
    uint32_t i;
    double last = 0.0;
    if (count > 0 && events == NULL) {
        return BOTLAB_ERR_NULL;
    }
    for (i = 0; i < count; ++i) {
        const botlab_sim_event_t *e = &events[i];
        const char *name = NULL;
        botlab_status_t st = BOTLAB_OK;
        if (!isfinite(e->time_s)) {
            name = "time_s"; st = BOTLAB_ERR_NONFINITE;
        } else if (e->time_s < 0.0) {
            name = "time_s"; st = BOTLAB_ERR_RANGE;
        } else if (e->time_s < last) {
            name = "time_s"; st = BOTLAB_ERR_LIMITS;
        } else if (e->kind < 0 || e->kind >= BOTLAB_SIM_EVENT_KIND_COUNT) {
            name = "kind"; st = BOTLAB_ERR_MODE;
        } else if (e->kind == BOTLAB_SIM_EVENT_IMU_FAULT &&
                   (e->value < 0 || e->value >= BOTLAB_SIM_IMU_FAULT_COUNT)) {
            name = "value"; st = BOTLAB_ERR_MODE;
        } else if (e->kind == BOTLAB_SIM_EVENT_TERRAIN &&
                   (e->value < 0 || e->value >= BOTLAB_SIM_TERRAIN_COUNT)) {
            name = "value"; st = BOTLAB_ERR_MODE;
        } else if (e->kind == BOTLAB_SIM_EVENT_COMMAND &&
                   ((int)e->command.mode < 0 || (int)e->command.mode >= BOTLAB_DRIVE_MODE_COUNT)) {
            name = "command.mode"; st = BOTLAB_ERR_MODE;
        } else if (e->kind == BOTLAB_SIM_EVENT_COMMAND && !command_finite(&e->command)) {
            name = "command"; st = BOTLAB_ERR_NONFINITE;
        } else {
            st = check_fault(e, &name);
        }
        if (st != BOTLAB_OK) {
            if (bad_index != NULL) *bad_index = i;
            if (field != NULL) *field = name;
            return st;
        }
        last = e->time_s;
    }
    return BOTLAB_OK;
}

botlab_status_t botlab_sim_set_schedule(botlab_sim_t *sim, const botlab_sim_event_t *events,
                                        uint32_t count)
{
    botlab_status_t st = botlab_sim_validate_events(events, count, NULL, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    sim->events = events;
    sim->event_count = count;
    sim->next_event = 0;
    return BOTLAB_OK;
}

botlab_status_t botlab_sim_command(botlab_sim_t *sim, const botlab_drive_command_t *cmd)
{
    return botlab_firmware_command(&sim->fw, cmd);
}

botlab_status_t botlab_sim_set_imu_fault(botlab_sim_t *sim, int32_t fault)
{
    return botlab_sim_imu_set_fault(&sim->imu, fault);
}

botlab_status_t botlab_sim_set_terrain(botlab_sim_t *sim, int32_t terrain)
{
    if (terrain < 0 || terrain >= BOTLAB_SIM_TERRAIN_COUNT) {
        return BOTLAB_ERR_MODE;
    }
    sim->base_terrain = terrain;
    update_terrain(sim);
    return BOTLAB_OK;
}

botlab_status_t botlab_sim_set_hand_turn(botlab_sim_t *sim, double rate_rad_s)
{
    if (!isfinite(rate_rad_s)) {
        return BOTLAB_ERR_NONFINITE;
    }
    sim->hand_turn_rad_s = rate_rad_s;
    return BOTLAB_OK;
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

void botlab_sim_reset_odometry(botlab_sim_t *sim, float x_m, float y_m, float heading_rad)
{
    botlab_odometry_reset_to(&sim->fw.odometry, x_m, y_m, heading_rad);
}

double botlab_sim_time_s(const botlab_sim_t *sim)
{
    return (double)sim->step * sim->h_s;
}

const botlab_sim_log_row_t *botlab_sim_last_row(const botlab_sim_t *sim)
{
    return &sim->last_row;
}

uint32_t botlab_sim_max_rows(const botlab_sim_t *sim, double duration_s)
{
    /* Ticks stay within T/4 of their grid points, so a span of D holds at
     * most D / T + 2 of them (+1 for rounding). */
    double n;
    if (!(duration_s >= 0.0) || !isfinite(duration_s)) {
        return 0;
    }
    n = floor(duration_s / sim->period_s) + 3.0;
    return n > 4294967295.0 ? 4294967295u : (uint32_t)n;
}

static void apply_events(botlab_sim_t *sim, double t_s)
{
    while (sim->next_event < sim->event_count &&
           sim->events[sim->next_event].time_s <= t_s + BOTLAB_SIM_TIME_EPS_S) {
        const botlab_sim_event_t *e = &sim->events[sim->next_event++];
        switch (e->kind) {
        case BOTLAB_SIM_EVENT_COMMAND:
            (void)botlab_firmware_command(&sim->fw, &e->command);
            break;
        case BOTLAB_SIM_EVENT_IMU_FAULT:
            (void)botlab_sim_imu_set_fault(&sim->imu, e->value);
            break;
        case BOTLAB_SIM_EVENT_TERRAIN:
            sim->base_terrain = e->value;
            break;
        case BOTLAB_SIM_EVENT_ENCODER_GLITCH:
            /* The two's complement of a negative amount: mod 2^32 as the counter. */
            sim->glitch_counts[e->value] += (uint32_t)(int64_t)e->amount;
            break;
        case BOTLAB_SIM_EVENT_LOOP_OVERRUN:
            sim->overrun_ticks += e->value;
            break;
        case BOTLAB_SIM_EVENT_BROWNOUT:
            sim->brownout_v = e->amount;
            sim->brownout_end_s = e->time_s + e->duration_s;
            break;
        case BOTLAB_SIM_EVENT_STALL:
            sim->stall_mask = e->value;
            sim->stall_end_s = e->time_s + e->duration_s;
            break;
        default:
            break;
        }
    }
}

static void update_terrain(botlab_sim_t *sim)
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

/* One physics (sub)step from t_s, of length f[w].h_s, with the duties held. */
static void physics_step(botlab_sim_t *sim, double t_s, const botlab_sim_wheel_factors_t *f)
{
    const double h = f[LEFT].h_s;
    const double scale = sim->battery_scale;
    botlab_sim_wheel_step_t ws[2];
    double current_a = 0.0;
    int w;

    if (sim->next_event < sim->event_count) {
        apply_events(sim, t_s);
    }
    for (w = 0; w < 2; ++w) {
        if (t_s >= sim->rub[w].next_toggle_s) {
            sim->rub_n[w] = botlab_sim_rub_force_n(&sim->rub[w], t_s);
        }
    }
    update_terrain(sim);

    if (sim->stall_mask != 0 && t_s >= sim->stall_end_s - BOTLAB_SIM_TIME_EPS_S) {
        sim->stall_mask = 0;
    }
    for (w = 0; w < 2; ++w) {
        double battery_a;
        if (sim->stall_mask & (1 << w)) {
            held_wheel(&sim->wheel[w], &sim->motor[w], sim->duty[w] * scale, &ws[w]);
        } else {
            botlab_sim_wheel_step_inline(&sim->wheel[w], &sim->motor[w], &f[w], sim->duty[w] * scale,
                                         sim->rub_n[w], &sim->contact[w][sim->terrain[w]], &ws[w]);
        }
        /* PWM: the battery carries the winding current for the on-time only. */
        battery_a = sim->duty[w] * ws[w].current_a;
        current_a += battery_a > 0.0 ? battery_a : 0.0;
        sim->encoder[w].distance_m += ws[w].rim_m; /* botlab_sim_encoder_step, inlined */
    }
    /* The battery integrates this at the next tick (see battery_tick). */
    sim->battery_as += current_a * h;
    sim->battery_s += h;
    botlab_sim_body_step(&sim->body, ws[LEFT].ground_m, ws[RIGHT].ground_m);
    if (sim->hand_turn_rad_s != 0.0) {
        hand_turn(&sim->body, sim->hand_turn_rad_s * h);
    }

    if (sim->cfg.world.walls != NULL) {
        sim->travel_m += fabs(0.5 * (ws[LEFT].ground_m + ws[RIGHT].ground_m));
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
 * gyro samples, by physics_step's own test. */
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

/* Whole physics steps while nothing discrete is due (no tick, event or rub
 * toggle: the caller bounds max_steps; gyro samples are taken here, as
 * physics_step takes them) and both wheels take
 * their fast path: physics_step's arithmetic in the same order, with the
 * state in locals so consecutive steps overlap in the CPU.  Returns the
 * steps done (0 when the general step is needed now). */
static int64_t run_fast(botlab_sim_t *sim, int64_t max_steps)
{
    const botlab_sim_wheel_factors_t *f = sim->factors;
    const double h = sim->h_s;
    const double duty_l = sim->duty[LEFT], duty_r = sim->duty[RIGHT];
    const double eff_l = duty_l * sim->battery_scale, eff_r = duty_r * sim->battery_scale;
    const double rub_l = sim->rub_n[LEFT], rub_r = sim->rub_n[RIGHT];
    const botlab_sim_contact_t *contact_l = &sim->contact[LEFT][sim->terrain[LEFT]];
    const botlab_sim_contact_t *contact_r = &sim->contact[RIGHT][sim->terrain[RIGHT]];
    const botlab_sim_motor_t *motor_l = &sim->motor[LEFT], *motor_r = &sim->motor[RIGHT];
    const bool walls = sim->cfg.world.walls != NULL;
    const double clearance = sim->clearance_m;
    botlab_sim_wheel_t wl = sim->wheel[LEFT], wr = sim->wheel[RIGHT];
    botlab_sim_body_t body = sim->body;
    double dist_l = sim->encoder[LEFT].distance_m, dist_r = sim->encoder[RIGHT].distance_m;
    double charge_as = sim->battery_as, elapsed_s = sim->battery_s, travel = sim->travel_m;
    bool wall_check = false;
    int64_t k = 0;
    int64_t imu_k = next_sample_step(sim, 0);
    botlab_sim_wheel_run_t run_l, run_r;
    botlab_sim_wheel_step_t last[2];

    if (wl.slipping || wr.slipping) {
        return 0;
    }
    botlab_sim_wheel_run_prepare(&run_l, &wl, motor_l, &f[LEFT], eff_l, rub_l, contact_l);
    botlab_sim_wheel_run_prepare(&run_r, &wr, motor_r, &f[RIGHT], eff_r, rub_r, contact_r);
    while (k < max_steps) {
        botlab_sim_wheel_step_t ol, orr;
        double a_l, a_r;
        if (!botlab_sim_wheel_run_step(&run_l, wl.rim_m_s, wl.ground_m_s, &ol) ||
            !botlab_sim_wheel_run_step(&run_r, wr.rim_m_s, wr.ground_m_s, &orr)) {
            break;
        }
        wl.rim_m_s = ol.rim_m_s;
        wl.ground_m_s = ol.ground_m_s;
        wr.rim_m_s = orr.rim_m_s;
        wr.ground_m_s = orr.ground_m_s;
        a_l = duty_l * ol.current_a;
        a_r = duty_r * orr.current_a;
        dist_l += ol.rim_m;
        dist_r += orr.rim_m;
        charge_as += ((a_l > 0.0 ? a_l : 0.0) + (a_r > 0.0 ? a_r : 0.0)) * h;
        elapsed_s += h;
        botlab_sim_body_step(&body, ol.ground_m, orr.ground_m);
        last[LEFT] = ol;
        last[RIGHT] = orr;
        if (k == imu_k) {
            botlab_sim_imu_sample(&sim->imu, (double)(sim->step + k) * h + h, body.heading_rad);
            imu_k = next_sample_step(sim, k + 1);
        }
        ++k;
        if (walls) {
            travel += fabs(0.5 * (ol.ground_m + orr.ground_m));
            if (travel >= clearance) {
                wall_check = true;
                break;
            }
        }
    }
    if (k == 0) {
        return 0;
    }
    sim->wheel[LEFT] = wl;
    sim->wheel[RIGHT] = wr;
    sim->body = body;
    sim->encoder[LEFT].distance_m = dist_l;
    sim->encoder[RIGHT].distance_m = dist_r;
    sim->battery_as = charge_as;
    sim->battery_s = elapsed_s;
    sim->travel_m = travel;
    if (walls) {
        if (k > 1 || !wall_check) {
            sim->world.in_contact = false; /* steps without a check touch nothing */
        }
        if (wall_check) {
            check_walls(sim, h, last);
        }
    }
    return k;
}

/* Whole steps from t0 that the fast run may take: those that end before
 * the next tick, and start before the next rub toggle or event (1e-7 of a
 * step of margin against rounding).  Gyro samples are taken inside the run. */
static int64_t free_steps(const botlab_sim_t *sim, double t0_s)
{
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

/* Factors of the two pieces of a physics step split at a tick: the first
 * from exp(), the second from the whole step's, e^(-h2/tau) = e^(-h/tau) /
 * e^(-h1/tau) (one exp per time constant instead of two). */
static void split_factors(const botlab_sim_t *sim, double h1_s, botlab_sim_wheel_factors_t first[2],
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

/* The battery's charge and terminal voltage follow the mean motor current
 * of the last control period: the voltage the motors see changes at the
 * ticks, with the duties.  (Updating it every physics step would chain the
 * whole step through the battery, serialising the two wheels.) */
static void battery_tick(botlab_sim_t *sim, double t_s)
{
    if (sim->battery_s > 0.0) {
        botlab_sim_battery_step(&sim->battery, sim->battery_as / sim->battery_s, sim->battery_s);
    }
    sim->battery_as = 0.0;
    sim->battery_s = 0.0;
    sim->supply_v = sim->battery.terminal_v;
    if (sim->brownout_end_s >= 0.0) {
        if (t_s < sim->brownout_end_s - BOTLAB_SIM_TIME_EPS_S) {
            sim->supply_v = fmin(sim->supply_v, sim->brownout_v);
        } else {
            sim->brownout_end_s = -1.0;
        }
    }
    sim->battery_scale = sim->supply_v * sim->battery.inv_nominal_v;
}

static double clamp_duty(float duty)
{
    /* The core promises finite duties in [-1, 1]; the plant enforces it too,
     * as an H-bridge would. */
    double d = (double)duty;
    if (!isfinite(d)) {
        return 0.0;
    }
    return d > 1.0 ? 1.0 : (d < -1.0 ? -1.0 : d);
}

/* Returns false for a tick missed by a loop overrun (no firmware step, no row). */
static bool control_tick(botlab_sim_t *sim, double t_s, botlab_sim_log_row_t *row)
{
    botlab_firmware_input_t in;
    botlab_sim_imu_reading_t gyro;
    double dt_s;
    const botlab_sim_config_t *cfg = &sim->cfg;
    botlab_sim_log_row_t *r = &sim->last_row;

    if (sim->next_event < sim->event_count) {
        apply_events(sim, t_s);
    }
    if (sim->overrun_ticks > 0) {
        /* Still on the timer's grid: the tick after is where it would have been. */
        sim->overrun_ticks -= 1;
        sim->next_tick_s = botlab_sim_jitter_next_s(&sim->jitter);
        return false;
    }
    botlab_sim_body_resync(&sim->body);
    battery_tick(sim, t_s);
    dt_s = sim->ticks == 0 ? sim->period_s : t_s - sim->last_tick_s;
    if (cfg->timer_resolution_s > 0.0) {
        dt_s = cfg->timer_resolution_s * nearbyint(dt_s / cfg->timer_resolution_s);
    }
    gyro = botlab_sim_imu_read(&sim->imu);
    memset(&in, 0, sizeof(in));
    in.left_count = botlab_sim_encoder_raw(&sim->encoder[LEFT]) + sim->glitch_counts[LEFT];
    in.right_count = botlab_sim_encoder_raw(&sim->encoder[RIGHT]) + sim->glitch_counts[RIGHT];
    sim->glitch_counts[LEFT] = sim->glitch_counts[RIGHT] = 0u;
    in.measured_dt_s = (float)dt_s;
    in.gyro_new_sample = gyro.new_samples > 0;
    in.gyro_z_rad_s = (float)gyro.gyro_z_rad_s;
    (void)botlab_firmware_step(&sim->fw, &in, &sim->out);
    /* H-bridge duty to the wheel's forward sense, through the wiring. */
    sim->duty[LEFT] = clamp_duty(sim->out.duty_left) * (double)cfg->left_motor.polarity;
    sim->duty[RIGHT] = clamp_duty(sim->out.duty_right) * (double)cfg->right_motor.polarity;

    r->time_s = t_s;
    r->x_m = sim->body.x_m;
    r->y_m = sim->body.y_m;
    r->heading_rad = botlab_sim_body_heading(&sim->body);
    r->heading_unwrapped_rad = sim->body.heading_rad;
    r->rim_left_m_s = sim->wheel[LEFT].rim_m_s;
    r->rim_right_m_s = sim->wheel[RIGHT].rim_m_s;
    r->ground_left_m_s = sim->wheel[LEFT].ground_m_s;
    r->ground_right_m_s = sim->wheel[RIGHT].ground_m_s;
    r->wheel_angle_left_rad = botlab_sim_encoder_angle_rad(&sim->encoder[LEFT]);
    r->wheel_angle_right_rad = botlab_sim_encoder_angle_rad(&sim->encoder[RIGHT]);
    r->odo_x_m = (double)sim->out.pose.x_m;
    r->odo_y_m = (double)sim->out.pose.y_m;
    r->odo_heading_rad = (double)sim->out.pose.heading_rad;
    r->odo_heading_unwrapped_rad = (double)sim->out.pose.heading_unwrapped_rad;
    r->measured_left_m_s = (double)sim->out.left.speed_m_s;
    r->measured_right_m_s = (double)sim->out.right.speed_m_s;
    r->duty_left = sim->duty[LEFT];
    r->duty_right = sim->duty[RIGHT];
    r->count_left = (double)in.left_count;
    r->count_right = (double)in.right_count;
    r->gyro_z_rad_s = gyro.gyro_z_rad_s;
    r->gyro_new = (double)gyro.new_samples;
    r->gyro_valid = gyro.valid ? 1.0 : 0.0;
    r->gyro_delta_heading_rad = gyro.delta_heading_rad;
    r->mode = sim->fw.drive.has_command ? (double)sim->fw.drive.command.mode : -1.0;
    r->setpoint_left_m_s = (double)sim->out.drive.setpoint_left_m_s;
    r->setpoint_right_m_s = (double)sim->out.drive.setpoint_right_m_s;
    r->v_target_m_s = (double)sim->out.drive.v_target_m_s;
    r->w_target_rad_s = (double)sim->out.drive.w_target_rad_s;
    r->measured_v_m_s = (double)sim->out.drive.v_m_s;
    r->measured_w_rad_s = (double)sim->out.drive.w_rad_s;
    r->measured_dt_s = (double)in.measured_dt_s;
    r->status = (double)sim->out.status;
    r->timed_out = sim->out.drive.timed_out ? 1.0 : 0.0;
    r->collisions = (double)sim->world.collisions;
    r->in_contact = sim->world.in_contact ? 1.0 : 0.0;
    r->contact_time_s = sim->world.contact_time_s;
    r->terrain_left = (double)sim->terrain[LEFT];
    r->terrain_right = (double)sim->terrain[RIGHT];
    r->battery_v = sim->supply_v;
    r->battery_charge = sim->battery.charge;
    r->rub_left_n = sim->rub_n[LEFT];
    r->rub_right_n = sim->rub_n[RIGHT];
    r->slip_left = sim->wheel[LEFT].slipping ? 1.0 : 0.0;
    r->slip_right = sim->wheel[RIGHT].slipping ? 1.0 : 0.0;
    r->dtheta_odometry_rad = (double)sim->out.dtheta_odometry_rad;
    r->dtheta_gyro_rad = (double)sim->out.dtheta_gyro_rad;
    r->imu_state = (double)sim->out.imu_state;
    r->imu_trusted = sim->out.imu_trusted ? 1.0 : 0.0;
    r->gyro_bias_rad_s = (double)sim->out.gyro_bias_rad_s;
    r->heading_source_used = (double)sim->out.heading_source_used;
    if (row != NULL) {
        *row = *r;
    }

    sim->last_tick_s = t_s;
    sim->ticks += 1;
    sim->next_tick_s = botlab_sim_jitter_next_s(&sim->jitter);
    return true;
}

botlab_status_t botlab_sim_advance(botlab_sim_t *sim, double duration_s, botlab_sim_log_row_t *log,
                                   uint32_t capacity, uint32_t *rows)
{
    int64_t n, k;
    uint32_t written = 0;
    bool overflow = false;
    if (rows != NULL) {
        *rows = 0;
    }
    if (sim == NULL || (log == NULL && capacity > 0)) {
        return BOTLAB_ERR_NULL;
    }
    if (!isfinite(duration_s)) {
        return BOTLAB_ERR_NONFINITE;
    }
    if (duration_s < 0.0) {
        return BOTLAB_ERR_RANGE;
    }
    n = (int64_t)llround(duration_s / sim->h_s);
    for (k = 0; k < n; ++k) {
        const double t0 = (double)sim->step * sim->h_s;
        const double t1 = (double)(sim->step + 1) * sim->h_s;
        double t = t0;
        botlab_sim_wheel_factors_t pieces[2][2];
        bool split = false;
        /* The fast path knows neither regions, a hand turn nor a held wheel. */
        if (sim->cfg.region_count == 0 && sim->hand_turn_rad_s == 0.0 && sim->stall_mask == 0) {
            int64_t free = free_steps(sim, t0);
            if (free > n - k) {
                free = n - k;
            }
            if (free > 0) {
                const int64_t done = run_fast(sim, free);
                if (done > 0) {
                    sim->step += done;
                    k += done - 1;
                    continue;
                }
            }
        }
        while (sim->next_tick_s <= t1 + BOTLAB_SIM_TIME_EPS_S) {
            double tick = sim->next_tick_s;
            botlab_sim_log_row_t *row = NULL;
            if (tick > t1 - BOTLAB_SIM_TIME_EPS_S) {
                tick = t1;
            }
            if (tick > t + BOTLAB_SIM_TIME_EPS_S) {
                if (t == t0 && tick == t1) {
                    physics_step(sim, t0, sim->factors);
                } else if (t == t0) {
                    split_factors(sim, tick - t0, pieces[0], pieces[1]);
                    physics_step(sim, t, pieces[0]);
                    split = true;
                } else {
                    /* a second tick in one step (control faster than physics) */
                    botlab_sim_wheel_factors_t f[2];
                    botlab_sim_wheel_factors(&sim->wheel[0], tick - t, &f[0]);
                    botlab_sim_wheel_factors(&sim->wheel[1], tick - t, &f[1]);
                    physics_step(sim, t, f);
                    split = false;
                }
                t = tick;
            }
            if (written < capacity) {
                row = &log[written];
            }
            if (control_tick(sim, t, row)) {
                if (row != NULL) {
                    ++written;
                } else {
                    overflow = true;
                }
            }
        }
        if (t == t0) {
            physics_step(sim, t0, sim->factors);
        } else if (t1 > t + BOTLAB_SIM_TIME_EPS_S) {
            if (split) {
                physics_step(sim, t, pieces[1]);
            } else {
                botlab_sim_wheel_factors_t f[2];
                botlab_sim_wheel_factors(&sim->wheel[0], t1 - t, &f[0]);
                botlab_sim_wheel_factors(&sim->wheel[1], t1 - t, &f[1]);
                physics_step(sim, t, f);
            }
        }
        sim->step += 1;
    }
    if (rows != NULL) {
        *rows = written;
    }
    return overflow ? BOTLAB_ERR_RANGE : BOTLAB_OK;
}

botlab_status_t botlab_sim_run(botlab_sim_t *sim, const botlab_sim_event_t *events, uint32_t event_count,
                               double duration_s, botlab_sim_log_row_t *log, uint32_t capacity,
                               uint32_t *rows)
{
    botlab_status_t st;
    if (rows != NULL) {
        *rows = 0;
    }
    if (sim == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_set_schedule(sim, events, event_count);
    if (st != BOTLAB_OK) {
        return st;
    }
    return botlab_sim_advance(sim, duration_s, log, capacity, rows);
}
