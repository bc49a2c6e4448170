/* The schedule and the immediate actions: commands, IMU faults, terrain,
 * and the hardware faults (their checks and starts through the fault
 * table: sim_faults.c). */
#include "sim_internal.h"

#include <math.h>
#include <stddef.h>

bool botlab_sim_command_finite(const botlab_drive_command_t *c)
{
    return isfinite(c->vx_m_s) && isfinite(c->wz_rad_s) && isfinite(c->left_m_s) &&
           isfinite(c->right_m_s) && isfinite(c->duty_left) && isfinite(c->duty_right);
}

/* One event, after one at last_s; the path is the event's field. */
static botlab_status_t check_event(const botlab_sim_event_t *e, double last_s, botlab_field_path_t *where)
{
    if (!isfinite(e->time_s)) return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "time_s");
    if (e->time_s < 0.0) return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "time_s");
    if (e->time_s < last_s) return botlab_field_path_set(where, BOTLAB_ERR_LIMITS, "time_s");
    if (e->kind < 0 || (e->kind >= BOTLAB_SIM_EVENT_FIRST_FAULT && !botlab_sim_is_fault(e->kind))) {
        return botlab_field_path_set(where, BOTLAB_ERR_MODE, "kind");
    }
    if (e->kind == BOTLAB_SIM_EVENT_IMU_FAULT && (e->value < 0 || e->value >= BOTLAB_SIM_IMU_FAULT_COUNT)) {
        return botlab_field_path_set(where, BOTLAB_ERR_MODE, "value");
    }
    if (e->kind == BOTLAB_SIM_EVENT_TERRAIN && (e->value < 0 || e->value >= BOTLAB_SIM_TERRAIN_COUNT)) {
        return botlab_field_path_set(where, BOTLAB_ERR_MODE, "value");
    }
    if (e->kind == BOTLAB_SIM_EVENT_COMMAND) {
        if ((int)e->command.mode < 0 || (int)e->command.mode >= BOTLAB_DRIVE_MODE_COUNT) {
            return botlab_field_path_set(where, BOTLAB_ERR_MODE, "command.mode");
        }
        if (!botlab_sim_command_finite(&e->command)) {
            return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "command");
        }
    }
    return botlab_sim_fault_validate(e, where);
}

botlab_status_t botlab_sim_validate_events(const botlab_sim_event_t *events, uint32_t count,
                                           botlab_field_path_t *where)
{
    uint32_t i;
    double last = 0.0;
    if (count > 0 && events == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "events");
    }
    for (i = 0; i < count; ++i) {
        const botlab_status_t st = check_event(&events[i], last, where);
        if (st != BOTLAB_OK) {
            return botlab_sim_path_prefix_index(where, st, "events", i);
        }
        last = events[i].time_s;
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_set_schedule(botlab_sim_t *sim, const botlab_sim_event_t *events,
                                        uint32_t count)
{
    botlab_status_t st = botlab_sim_validate_events(events, count, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    sim->events = events;
    sim->event_count = count;
    sim->next_event = 0;
    return BOTLAB_OK;
}

static void apply_event(botlab_sim_t *sim, const botlab_sim_event_t *e)
{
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
    default:
        botlab_sim_fault_start(sim, e);
        break;
    }
}

void botlab_sim_apply_events(botlab_sim_t *sim, double t_s)
{
    while (sim->next_event < sim->event_count &&
           sim->events[sim->next_event].time_s <= t_s + BOTLAB_SIM_TIME_EPS_S) {
        apply_event(sim, &sim->events[sim->next_event++]);
    }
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
    botlab_sim_update_terrain(sim);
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

void botlab_sim_reset_odometry(botlab_sim_t *sim, float x_m, float y_m, float heading_rad)
{
    botlab_odometry_reset_to(&sim->fw.odometry, x_m, y_m, heading_rad);
}
