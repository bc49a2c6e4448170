/* The sim's configuration: defaults, validation, init and reset (sim.h). */
#include "sim_internal.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

BOTLAB_DEFINE_DEFAULT(botlab_sim_config_t, sim_table, BOTLAB_SIM_CONFIG_FIELDS)

/* Sand and asphalt, beside the mat of the terrain table's defaults. */
static botlab_sim_terrain_t terrain_of(double rolling_resistance, double traction, double slip_stiffness)
{
    botlab_sim_terrain_t t = botlab_sim_terrain_default_config();
    t.rolling_resistance = rolling_resistance;
    t.traction = traction;
    t.slip_stiffness = slip_stiffness;
    return t;
}

botlab_sim_config_t botlab_sim_default_config(void)
{
    botlab_sim_config_t cfg = botlab_sim_table_default_config();
    cfg.terrains[BOTLAB_SIM_TERRAIN_MAT] = botlab_sim_terrain_default_config();
    cfg.terrains[BOTLAB_SIM_TERRAIN_SAND] = terrain_of(0.1, 0.45, 8.0);
    cfg.terrains[BOTLAB_SIM_TERRAIN_ASPHALT] = terrain_of(0.01, 0.8, 25.0);
    cfg.regions = NULL;
    cfg.region_count = 0;
    cfg.world = botlab_sim_world_default_config();
    cfg.seed = 1;
    return cfg;
}

botlab_status_t botlab_sim_path_prefix_index(botlab_field_path_t *where, botlab_status_t st, const char *name,
                                             uint32_t index)
{
    char element[48];
    (void)snprintf(element, sizeof(element), "%s[%u]", name, (unsigned)index);
    return botlab_field_path_prefix(where, st, element);
}

/* The rates: T agrees with the firmware's own period, h fits in T, and the
 * gyro samples at most once per physics step. */
static botlab_status_t check_rates(const botlab_sim_config_t *cfg, botlab_field_path_t *where)
{
    const double period_s = 1.0 / cfg->control_rate_hz;
    if (fabs((double)cfg->firmware.dt_s - period_s) > 1e-6 * period_s) {
        return botlab_field_path_set(where, BOTLAB_ERR_PERIOD, "control_rate_hz");
    }
    if (1.0 / cfg->physics_rate_hz > period_s * (1.0 + 1e-9)) {
        return botlab_field_path_set(where, BOTLAB_ERR_PERIOD, "physics_rate_hz");
    }
    if (cfg->imu.sample_rate_hz > cfg->physics_rate_hz * (1.0 + 1e-9)) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "imu.sample_rate_hz");
    }
    return BOTLAB_OK;
}

/* What the table cannot hold: the terrains (by name), regions, walls. */
static botlab_status_t check_ground(const botlab_sim_config_t *cfg, botlab_field_path_t *where)
{
    botlab_status_t st;
    uint32_t i;
    for (i = 0; i < BOTLAB_SIM_TERRAIN_COUNT; ++i) {
        st = botlab_sim_terrain_validate(&cfg->terrains[i], where);
        if (st != BOTLAB_OK) {
            return botlab_field_path_prefix(where, st, botlab_sim_terrain_name((int32_t)i));
        }
    }
    if (cfg->region_count > 0 && cfg->regions == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "regions");
    }
    for (i = 0; i < cfg->region_count; ++i) {
        st = botlab_sim_region_validate(&cfg->regions[i], where);
        if (st != BOTLAB_OK) {
            return botlab_sim_path_prefix_index(where, st, "regions", i);
        }
    }
    st = botlab_sim_world_validate(&cfg->world, where);
    return botlab_field_path_prefix(where, st, "world");
}

botlab_status_t botlab_sim_validate(const botlab_sim_config_t *cfg, botlab_field_path_t *where)
{
    botlab_status_t st;
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_CONFIG_FIELDS);
    st = check_rates(cfg, where);
    if (st == BOTLAB_OK) {
        st = check_ground(cfg, where);
    }
    if (st != BOTLAB_OK) {
        return st;
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

/* Motors, wheels and their per-terrain contacts: m_b = mass / 2 per wheel,
 * N = mass g drive_load_fraction / 2. */
static botlab_status_t init_drive(botlab_sim_t *sim, const botlab_sim_config_t *cfg)
{
    botlab_sim_wheel_config_t wheel_cfg;
    double equivalent_mass_kg;
    botlab_status_t st;
    int w;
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
    return st;
}

/* Sensors, battery, world, loop timing and the firmware. */
static botlab_status_t init_parts(botlab_sim_t *sim, const botlab_sim_config_t *cfg)
{
    botlab_sim_jitter_config_t jitter_cfg = botlab_sim_jitter_default_config();
    botlab_status_t st;
    st = botlab_sim_encoder_init(&sim->encoder[LEFT], &cfg->left_encoder, cfg->left_wheel_radius_m);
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
    return st;
}

botlab_status_t botlab_sim_init(botlab_sim_t *sim, const botlab_sim_config_t *cfg)
{
    botlab_status_t st;
    if (sim == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    memset(sim, 0, sizeof(*sim));
    sim->cfg = *cfg;
    sim->h_s = 1.0 / cfg->physics_rate_hz;
    sim->period_s = 1.0 / cfg->control_rate_hz;
    st = init_drive(sim, cfg);
    if (st == BOTLAB_OK) {
        st = init_parts(sim, cfg);
    }
    if (st != BOTLAB_OK) {
        return st;
    }
    botlab_sim_reset(sim);
    return BOTLAB_OK;
}

/* The plant and its sensors back at t = 0. */
static void reset_plant(botlab_sim_t *sim)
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
}

void botlab_sim_reset(botlab_sim_t *sim)
{
    const botlab_sim_config_t *cfg = &sim->cfg;
    reset_plant(sim);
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
    sim->board_outside = false;
    botlab_sim_faults_reset(sim);
    sim->supply_v = sim->battery.terminal_v;
}
