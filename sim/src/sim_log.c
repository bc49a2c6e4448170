#include "botlab/sim_log.h"
#include "sim_internal.h"

/* The row must be exactly its columns, with no padding. */
typedef char botlab_sim_log_row_size_check[sizeof(botlab_sim_log_row_t) ==
                                                   BOTLAB_SIM_LOG_COLUMNS * sizeof(double) ? 1 : -1];

const char *const botlab_sim_log_column_names[BOTLAB_SIM_LOG_COLUMNS] = {
    "time_s",
    "x_m", "y_m", "heading_rad", "heading_unwrapped_rad",
    "rim_left_m_s", "rim_right_m_s",
    "ground_left_m_s", "ground_right_m_s",
    "wheel_angle_left_rad", "wheel_angle_right_rad",
    "odo_x_m", "odo_y_m", "odo_heading_rad", "odo_heading_unwrapped_rad",
    "measured_left_m_s", "measured_right_m_s",
    "duty_left", "duty_right",
    "count_left", "count_right",
    "gyro_z_rad_s", "gyro_new", "gyro_valid", "gyro_delta_heading_rad",
    "mode",
    "setpoint_left_m_s", "setpoint_right_m_s",
    "v_target_m_s", "w_target_rad_s",
    "measured_v_m_s", "measured_w_rad_s",
    "measured_dt_s",
    "status",
    "timed_out",
    "collisions", "in_contact", "contact_time_s",
    "terrain_left", "terrain_right",
    "battery_v", "battery_charge",
    "rub_left_n", "rub_right_n",
    "slip_left", "slip_right",
    "dtheta_odometry_rad", "dtheta_gyro_rad",
    "imu_state", "imu_trusted", "gyro_bias_rad_s", "heading_source_used",
};

/* Truth: the plant as it is at the tick. */
static void fill_truth(botlab_sim_log_row_t *r, const botlab_sim_t *sim)
{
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
}

/* The core's view: this tick's firmware output and what it was given. */
static void fill_core(botlab_sim_log_row_t *r, const botlab_sim_t *sim, const botlab_firmware_input_t *in,
                      const botlab_sim_imu_reading_t *gyro)
{
    const botlab_firmware_output_t *out = &sim->out;
    r->odo_x_m = (double)out->pose.x_m;
    r->odo_y_m = (double)out->pose.y_m;
    r->odo_heading_rad = (double)out->pose.heading_rad;
    r->odo_heading_unwrapped_rad = (double)out->pose.heading_unwrapped_rad;
    r->measured_left_m_s = (double)out->left.speed_m_s;
    r->measured_right_m_s = (double)out->right.speed_m_s;
    r->duty_left = sim->duty[LEFT];
    r->duty_right = sim->duty[RIGHT];
    r->count_left = (double)in->left_count;
    r->count_right = (double)in->right_count;
    r->gyro_z_rad_s = gyro->gyro_z_rad_s;
    r->gyro_new = (double)gyro->new_samples;
    r->gyro_valid = gyro->valid ? 1.0 : 0.0;
    r->gyro_delta_heading_rad = gyro->delta_heading_rad;
    r->mode = sim->fw.drive.has_command ? (double)sim->fw.drive.command.mode : -1.0;
    r->setpoint_left_m_s = (double)out->drive.setpoint_left_m_s;
    r->setpoint_right_m_s = (double)out->drive.setpoint_right_m_s;
    r->v_target_m_s = (double)out->drive.v_target_m_s;
    r->w_target_rad_s = (double)out->drive.w_target_rad_s;
    r->measured_v_m_s = (double)out->drive.v_m_s;
    r->measured_w_rad_s = (double)out->drive.w_rad_s;
    r->measured_dt_s = (double)in->measured_dt_s;
    r->status = (double)out->status;
    r->timed_out = out->drive.timed_out ? 1.0 : 0.0;
}

/* World and plant state, and the core's heading fusion. */
static void fill_world(botlab_sim_log_row_t *r, const botlab_sim_t *sim)
{
    const botlab_firmware_output_t *out = &sim->out;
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
    r->dtheta_odometry_rad = (double)out->dtheta_odometry_rad;
    r->dtheta_gyro_rad = (double)out->dtheta_gyro_rad;
    r->imu_state = (double)out->imu_state;
    r->imu_trusted = out->imu_trusted ? 1.0 : 0.0;
    r->gyro_bias_rad_s = (double)out->gyro_bias_rad_s;
    r->heading_source_used = (double)out->heading_source_used;
}

void botlab_sim_log_fill(botlab_sim_log_row_t *r, const botlab_sim_t *sim, const botlab_firmware_input_t *in,
                         const botlab_sim_imu_reading_t *gyro, double t_s)
{
    r->time_s = t_s;
    fill_truth(r, sim);
    fill_core(r, sim, in, gyro);
    fill_world(r, sim);
}
