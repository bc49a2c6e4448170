/* A complete sim config for the tests and the C benchmark: MBot #105 of the
 * report (lines of eq. 5-8, nominal geometry of its parameter table) with a
 * quiet plant: no jitter, no rubbing, an ideal battery at the nominal
 * voltage, a noiseless gyro, the mat everywhere, no walls.  Each test
 * switches on what it examines.  Not a test file (no test_ prefix).
 */
#ifndef BOTLAB_SIM_FIXTURE_H
#define BOTLAB_SIM_FIXTURE_H

#include <string.h>
#include "botlab/sim.h"
#include "../../tests/c/mbot105_lines.h"

/* The report's #105 lines, duty = slope * v + intercept. */
#define FIX_LF_SLOPE MBOT105_LEFT_FORWARD_SLOPE
#define FIX_LF_INTERCEPT MBOT105_LEFT_FORWARD_INTERCEPT
#define FIX_LR_SLOPE MBOT105_LEFT_REVERSE_SLOPE
#define FIX_LR_INTERCEPT MBOT105_LEFT_REVERSE_INTERCEPT
#define FIX_RF_SLOPE MBOT105_RIGHT_FORWARD_SLOPE
#define FIX_RF_INTERCEPT MBOT105_RIGHT_FORWARD_INTERCEPT
#define FIX_RR_SLOPE MBOT105_RIGHT_REVERSE_SLOPE
#define FIX_RR_INTERCEPT MBOT105_RIGHT_REVERSE_INTERCEPT
#define FIX_TAU_S 0.1
#define FIX_MASS_KG 1.5
#define FIX_RIM_MASS_KG 0.2
#define FIX_LOAD_FRACTION 0.8

static inline botlab_wheel_calibration_config_t fixture_core_line(double fs, double fi, double rs, double ri)
{
    botlab_wheel_calibration_config_t c;
    c.forward.slope = (float)fs;
    c.forward.intercept = (float)fi;
    c.reverse.slope = (float)rs;
    c.reverse.intercept = (float)ri;
    return c;
}

static inline botlab_sim_motor_config_t fixture_motor(double fs, double fi, double rs, double ri)
{
    botlab_sim_motor_config_t m;
    m.forward.slope = fs;
    m.forward.intercept = fi;
    m.reverse.slope = rs;
    m.reverse.intercept = ri;
    m.tau_s = FIX_TAU_S;
    m.stall_current_a = 2.0;
    m.polarity = 1;
    return m;
}

static inline botlab_firmware_config_t fixture_firmware(void)
{
    botlab_firmware_config_t f;
    memset(&f, 0, sizeof(f));
    f.left_encoder.encoder_resolution = 20;
    f.left_encoder.gear_ratio = 78.0f;
    f.left_encoder.wheel_radius_m = 0.042f;
    f.left_encoder.polarity = 1;
    f.right_encoder = f.left_encoder;
    f.right_encoder.polarity = -1;
    f.odometry.wheel_base_m = 0.15f;
    f.odometry.left_radius_factor = 1.0f;
    f.odometry.right_radius_factor = 1.0f;
    f.odometry.wheel_base_factor = 1.0f;
    f.odometry.integrator = BOTLAB_ODOMETRY_MIDPOINT;
    /* The firmware-level geometry and period, handed down to the modules. */
    f.dt_s = 0.02f;
    f.wheel_base_m = 0.15f;
    f.wheel_radius_m = 0.042f;
    f.gear_ratio = 78.0f;
    f.encoder_resolution = 20;
    f.drive.dt_s = 0.02f;
    f.drive.wheel_base_m = 0.15f;
    f.drive.left_calibration = fixture_core_line(FIX_LF_SLOPE, FIX_LF_INTERCEPT, FIX_LR_SLOPE, FIX_LR_INTERCEPT);
    f.drive.right_calibration = fixture_core_line(FIX_RF_SLOPE, FIX_RF_INTERCEPT, FIX_RR_SLOPE, FIX_RR_INTERCEPT);
    f.drive.gains = botlab_drive_preset_gains(BOTLAB_GAINS_FRAME_ADVANCED);
    f.drive.wheel_feedforward = true;
    f.drive.max_accel_m_s2 = 0.0f;
    f.drive.max_angular_accel_rad_s2 = 0.0f;
    f.drive.max_wheel_speed_m_s = 0.0f;
    f.drive.command_timeout_s = 0.0f;
    f.left_motor_polarity = 1;
    f.right_motor_polarity = -1;
    return f;
}

static inline botlab_sim_config_t fixture_config(void)
{
    botlab_sim_config_t c;
    memset(&c, 0, sizeof(c));
    c.physics_rate_hz = 1000.0;
    c.control_rate_hz = 50.0;
    c.jitter_std_s = 0.0;
    c.timer_resolution_s = 1e-6;
    c.firmware = fixture_firmware();
    c.left_wheel_radius_m = 0.042;
    c.right_wheel_radius_m = 0.042;
    c.wheel_base_m = 0.15;
    c.body_radius_m = 0.1;
    c.mass_kg = FIX_MASS_KG;
    c.drive_load_fraction = FIX_LOAD_FRACTION;
    c.rim_mass_kg = FIX_RIM_MASS_KG;
    c.left_motor = fixture_motor(FIX_LF_SLOPE, FIX_LF_INTERCEPT, FIX_LR_SLOPE, FIX_LR_INTERCEPT);
    c.right_motor = fixture_motor(FIX_RF_SLOPE, FIX_RF_INTERCEPT, FIX_RR_SLOPE, FIX_RR_INTERCEPT);
    c.right_motor.polarity = -1; /* mirrored: the MBot's right motor */
    c.left_encoder.counts_per_rev = 20.0 * 78.0;
    c.left_encoder.polarity = 1;
    c.left_encoder.initial_count = 0;
    c.right_encoder = c.left_encoder;
    c.right_encoder.polarity = -1;
    /* rub: force 0 = never */
    c.battery.full_voltage_v = 12.0;
    c.battery.empty_voltage_v = 12.0;
    c.battery.nominal_voltage_v = 12.0;
    c.battery.internal_resistance_ohm = 0.0;
    c.battery.capacity_ah = 0.0;
    c.battery.initial_charge = 1.0;
    c.battery.idle_current_a = 0.0;
    c.imu.sample_rate_hz = 100.0;
    c.terrains[BOTLAB_SIM_TERRAIN_MAT].rolling_resistance = 0.0;
    c.terrains[BOTLAB_SIM_TERRAIN_MAT].traction = 1.0;
    c.terrains[BOTLAB_SIM_TERRAIN_MAT].slip_stiffness = 30.0;
    c.terrains[BOTLAB_SIM_TERRAIN_SAND].rolling_resistance = 0.1;
    c.terrains[BOTLAB_SIM_TERRAIN_SAND].traction = 0.45;
    c.terrains[BOTLAB_SIM_TERRAIN_SAND].slip_stiffness = 8.0;
    c.terrains[BOTLAB_SIM_TERRAIN_ASPHALT].rolling_resistance = 0.01;
    c.terrains[BOTLAB_SIM_TERRAIN_ASPHALT].traction = 0.8;
    c.terrains[BOTLAB_SIM_TERRAIN_ASPHALT].slip_stiffness = 25.0;
    c.initial_terrain = BOTLAB_SIM_TERRAIN_MAT;
    c.seed = 1;
    return c;
}

static inline botlab_drive_command_t fixture_pwm(double left, double right)
{
    botlab_drive_command_t cmd;
    memset(&cmd, 0, sizeof(cmd));
    cmd.mode = BOTLAB_DRIVE_PWM;
    cmd.duty_left = (float)left;
    cmd.duty_right = (float)right;
    return cmd;
}

static inline botlab_drive_command_t fixture_wheels(botlab_drive_mode_t mode, double left, double right)
{
    botlab_drive_command_t cmd;
    memset(&cmd, 0, sizeof(cmd));
    cmd.mode = mode;
    cmd.kind = BOTLAB_SETPOINT_WHEELS;
    cmd.left_m_s = (float)left;
    cmd.right_m_s = (float)right;
    return cmd;
}

static inline botlab_drive_command_t fixture_body(botlab_drive_mode_t mode, double vx, double wz)
{
    botlab_drive_command_t cmd;
    memset(&cmd, 0, sizeof(cmd));
    cmd.mode = mode;
    cmd.kind = BOTLAB_SETPOINT_BODY;
    cmd.vx_m_s = (float)vx;
    cmd.wz_rad_s = (float)wz;
    return cmd;
}

#endif /* BOTLAB_SIM_FIXTURE_H */
