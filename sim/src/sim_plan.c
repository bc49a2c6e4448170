/* The plan in the simulator's loop (sim_plan.h): the core's runner at each
 * control tick, its commands sent into the firmware. */
#include "sim_internal.h"

static void send_output(botlab_sim_t *sim, const botlab_plan_output_t *out)
{
    uint32_t i;
    for (i = 0; i < out->count; ++i) {
        (void)botlab_firmware_command(&sim->fw, &out->commands[i]);
    }
    if (out->keep_last && sim->fw.drive.has_command) {
        const botlab_drive_command_t last = sim->fw.drive.command;
        (void)botlab_firmware_command(&sim->fw, &last);
    }
}

void botlab_sim_plan_tick(botlab_sim_t *sim, double t_s)
{
    const botlab_sim_log_row_t *row = &sim->last_row;
    botlab_plan_output_t out;
    botlab_pose_t pose;
    pose.x_m = (float)row->odo_x_m;
    pose.y_m = (float)row->odo_y_m;
    pose.heading_rad = (float)row->odo_heading_rad;
    pose.heading_unwrapped_rad = (float)row->odo_heading_unwrapped_rad;
    if (botlab_plan_step(sim->plan, t_s, &pose, &out) == BOTLAB_OK) {
        send_output(sim, &out);
    }
}

botlab_status_t botlab_sim_plan_start(botlab_sim_t *sim, botlab_plan_t *plan)
{
    botlab_plan_output_t out;
    botlab_status_t st;
    if (plan->period_s != sim->period_s) {
        return BOTLAB_ERR_PERIOD; /* the runner counts the sim's ticks */
    }
    st = botlab_plan_start(plan, botlab_sim_time_s(sim), &out);
    if (st == BOTLAB_OK) {
        sim->plan = plan;
        send_output(sim, &out);
    }
    return st;
}
