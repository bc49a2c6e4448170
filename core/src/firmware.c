/* The firmware's control loop (see firmware.h). */
#include "botlab/firmware.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_firmware_config_t, firmware, BOTLAB_FIRMWARE_CONFIG_FIELDS)

#define BOTLAB_FIRMWARE_HAND_DOWN(sub, field, source) used.sub.field = used.source;

botlab_firmware_config_t botlab_firmware_used_config(const botlab_firmware_config_t *cfg)
{
    botlab_firmware_config_t used = (cfg != NULL) ? *cfg : botlab_firmware_default_config();
    BOTLAB_FIRMWARE_HANDED_DOWN(BOTLAB_FIRMWARE_HAND_DOWN)
    return used;
}

/* The table's checks on the used config: the shared fields first, so a bad
 * one is named at the firmware level before any sub-config sees it. */
static botlab_status_t check_used(const botlab_firmware_config_t *cfg, botlab_field_path_t *where)
{
    BOTLAB_CHECK_FIELDS(BOTLAB_FIRMWARE_SHARED_FIELDS);
    BOTLAB_CHECK_FIELDS(BOTLAB_FIRMWARE_WHEEL_FIELDS);
    /* The table allows -1 .. 1 (checked after the sub-configs, as before). */
    if (cfg->left_motor_polarity == 0) {
        return botlab_field_path_set(where, BOTLAB_ERR_POLARITY, "left_motor_polarity");
    }
    if (cfg->right_motor_polarity == 0) {
        return botlab_field_path_set(where, BOTLAB_ERR_POLARITY, "right_motor_polarity");
    }
    /* Without fusion or the gyro hold the gyro configs are neither used nor checked. */
    if (cfg->heading_source == BOTLAB_HEADING_GYRODOMETRY || cfg->heading_hold_gyro) {
        BOTLAB_CHECK_FIELDS(BOTLAB_FIRMWARE_GYRO_FIELDS);
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

static bool path_equals(const char *path, const char *name)
{
    size_t i = 0;
    while (path[i] != '\0' && path[i] == name[i]) {
        i++;
    }
    return path[i] == name[i];
}

/* A sub-config's rule between fields (an encoder's counts per revolution
 * overflowing, say) may refuse a handed-down value: name the firmware field
 * the caller set, not the ignored copy. */
#define BOTLAB_FIRMWARE_BLAME(sub, field, source)                  \
    if (path_equals(where->path, #sub "." #field)) {               \
        (void)botlab_field_path_set(where, BOTLAB_OK, #source);    \
        return;                                                    \
    }

static void blame_shared_field(botlab_field_path_t *where)
{
    BOTLAB_FIRMWARE_HANDED_DOWN(BOTLAB_FIRMWARE_BLAME)
}

botlab_status_t botlab_firmware_validate(const botlab_firmware_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    botlab_field_path_t local;
    botlab_field_path_t *path = (where != NULL) ? where : &local;
    const botlab_firmware_config_t used = botlab_firmware_used_config(cfg);
    const botlab_status_t st = check_used(&used, path);
    if (st != BOTLAB_OK) {
        blame_shared_field(path);
    }
    return st;
}

static bool gyro_fusion(const botlab_firmware_t *fw)
{
    return fw->cfg.heading_source == BOTLAB_HEADING_GYRODOMETRY;
}

/* The IMU monitor and the bias estimator run for fusion or the gyro hold. */
static bool gyro_monitored(const botlab_firmware_t *fw)
{
    return gyro_fusion(fw) || fw->cfg.heading_hold_gyro;
}

/* The encoder guard's speed of firmware.h for one wheel. */
static float guard_speed(const botlab_wheel_calibration_t *cal, float max_wheel_speed_m_s)
{
    const float fwd = botlab_wheel_calibration_max_forward_m_s(cal);
    const float rev = botlab_wheel_calibration_max_reverse_m_s(cal);
    float v = fwd > rev ? fwd : rev;
    if (max_wheel_speed_m_s > v) {
        v = max_wheel_speed_m_s;
    }
    v *= BOTLAB_FIRMWARE_ENCODER_SPEED_MARGIN;
    return botlab_isfinite(v) && v > 0.0f ? v : 0.0f;
}

botlab_status_t botlab_firmware_init(botlab_firmware_t *fw, const botlab_firmware_config_t *cfg)
{
    botlab_encoder_config_t left, right;
    botlab_status_t st;
    if (fw == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_firmware_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    /* Every module from the used config, never from the ignored copies. */
    fw->cfg = botlab_firmware_used_config(cfg);
    const botlab_firmware_config_t *used = &fw->cfg;
    (void)botlab_drive_init(&fw->drive, &used->drive);
    left = used->left_encoder;
    right = used->right_encoder;
    if (!(left.max_speed_m_s > 0.0f)) {
        left.max_speed_m_s = guard_speed(&fw->drive.left_cal, used->drive.max_wheel_speed_m_s);
    }
    if (!(right.max_speed_m_s > 0.0f)) {
        right.max_speed_m_s = guard_speed(&fw->drive.right_cal, used->drive.max_wheel_speed_m_s);
    }
    (void)botlab_encoder_init(&fw->left_encoder, &left);
    (void)botlab_encoder_init(&fw->right_encoder, &right);
    (void)botlab_odometry_init(&fw->odometry, &used->odometry);
    if (gyro_monitored(fw)) {
        (void)botlab_imu_health_init(&fw->imu_health, &used->imu_health);
        (void)botlab_gyro_bias_init(&fw->gyro_bias, &used->gyro_bias);
    }
    if (gyro_fusion(fw)) {
        (void)botlab_gyrodometry_init(&fw->gyrodometry, &used->gyrodometry);
    }
    return BOTLAB_OK;
}

void botlab_firmware_reset(botlab_firmware_t *fw)
{
    if (fw == NULL) {
        return;
    }
    botlab_encoder_reset(&fw->left_encoder);
    botlab_encoder_reset(&fw->right_encoder);
    botlab_odometry_reset(&fw->odometry);
    botlab_drive_reset(&fw->drive);
    if (gyro_monitored(fw)) {
        botlab_imu_health_reset(&fw->imu_health);
        botlab_gyro_bias_reset(&fw->gyro_bias);
    }
    if (gyro_fusion(fw)) {
        botlab_gyrodometry_reset(&fw->gyrodometry);
    }
}

botlab_status_t botlab_firmware_command(botlab_firmware_t *fw, const botlab_drive_command_t *cmd)
{
    if (fw == NULL) {
        return BOTLAB_ERR_NULL;
    }
    return botlab_drive_command(&fw->drive, cmd);
}

static botlab_status_t first_error(botlab_status_t current, botlab_status_t next)
{
    return current != BOTLAB_OK ? current : next;
}

/* From power-up until the monitor first trusts the IMU (gyro_bias
 * from_power_up): a good sample while RECOVERING, no fault ever. */
static bool power_up_gyro(const botlab_firmware_t *fw, const botlab_firmware_input_t *in)
{
    return fw->cfg.gyro_bias.from_power_up && in->gyro_new_sample &&
           botlab_imu_health_state(&fw->imu_health) == BOTLAB_IMU_RECOVERING &&
           fw->imu_health.fault_count == 0u && botlab_imu_health_good(&fw->imu_health) &&
           botlab_gyro_bias_samples(&fw->gyro_bias) == 0u;
}

/* Moves the pose by this tick's distance and heading increment, fusing the
 * gyro when configured (order of firmware.h). */
static botlab_status_t heading_step(botlab_firmware_t *fw, const botlab_firmware_input_t *in,
                                    botlab_firmware_output_t *out)
{
    float distance_m = 0.0f;
    float dtheta_odo = 0.0f;
    botlab_odometry_increments(&fw->odometry, out->left.arc_m, out->right.arc_m, &distance_m, &dtheta_odo);
    out->dtheta_odometry_rad = dtheta_odo;
    out->dtheta_gyro_rad = 0.0f;
    out->dtheta_rad = dtheta_odo;
    out->imu_state = BOTLAB_IMU_STARTING;
    out->imu_trusted = false;
    out->gyro_bias_rad_s = 0.0f;
    out->heading_source_used = BOTLAB_GYRODOMETRY_SOURCE_ODOMETRY;
    out->hold_yaw_rate_rad_s = NAN;
    if (gyro_monitored(fw)) {
        const bool still = out->left.delta_counts == 0 && out->right.delta_counts == 0;
        float dt_s = in->measured_dt_s;
        float bias;
        if (!(botlab_isfinite(dt_s) && dt_s > 0.0f)) {
            dt_s = fw->cfg.drive.dt_s;
        }
        out->imu_state = botlab_imu_health_step(&fw->imu_health, in->gyro_new_sample, in->gyro_z_rad_s, dt_s);
        out->imu_trusted = botlab_imu_health_trusted(&fw->imu_health);
        bias = botlab_gyro_bias_step_power_up(&fw->gyro_bias, in->gyro_z_rad_s,
                                              out->imu_trusted && in->gyro_new_sample,
                                              in->gyro_new_sample && botlab_imu_health_good(&fw->imu_health),
                                              botlab_imu_state_is_fault(out->imu_state), still);
        out->gyro_bias_rad_s = bias;
        /* An untrusted or non-finite reading still yields an increment here;
         * gyrodometry refuses it (and never lets NaN through). */
        out->dtheta_gyro_rad = (in->gyro_z_rad_s - bias) * dt_s;
        if (fw->cfg.heading_hold_gyro && out->imu_trusted) {
            /* Non-finite is the drive's rule: the wheels' rate then. */
            out->hold_yaw_rate_rad_s = in->gyro_z_rad_s - bias;
        } else if (fw->cfg.heading_hold_gyro && power_up_gyro(fw, in)) {
            /* Not yet trusted, never faulted since power-up (firmware.h): the
             * wheels' rate of a first spin-up on sand is no turn at all. */
            out->hold_yaw_rate_rad_s = in->gyro_z_rad_s - botlab_gyro_bias_provisional(&fw->gyro_bias);
        }
    }
    if (gyro_fusion(fw)) {
        if (botlab_imu_health_provisional(&fw->imu_health) && fw->cfg.gyrodometry.use_health) {
            out->dtheta_rad = botlab_gyrodometry_step_provisional(&fw->gyrodometry, dtheta_odo,
                                                                  out->dtheta_gyro_rad);
        } else {
            out->dtheta_rad = botlab_gyrodometry_step(&fw->gyrodometry, dtheta_odo, out->dtheta_gyro_rad,
                                                      out->imu_trusted);
        }
        out->heading_source_used = botlab_gyrodometry_source(&fw->gyrodometry);
    }
    return botlab_odometry_step_increments(&fw->odometry, distance_m, out->dtheta_rad);
}

/* The command timeout in time, not ticks (firmware.h): the drive ages the
 * command by dt_s in its step; the rest of the measured period is added
 * here first, so the step ages it by the measured dt in all. */
static void age_command(botlab_firmware_t *fw, float measured_dt_s)
{
    botlab_drive_t *d = &fw->drive;
    if (!(measured_dt_s > 0.0f) || !botlab_isfinite(measured_dt_s)) {
        return; /* no period: the nominal one, as the gyro increment does */
    }
    if (d->has_command && d->cfg.command_timeout_s > 0.0f && !(d->command_age_s > d->cfg.command_timeout_s)) {
        d->command_age_s += measured_dt_s - d->cfg.dt_s;
    }
}

botlab_status_t botlab_firmware_step(botlab_firmware_t *fw, const botlab_firmware_input_t *in,
                                     botlab_firmware_output_t *out)
{
    botlab_status_t st = BOTLAB_OK;
    if (fw == NULL || in == NULL || out == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = first_error(st, botlab_encoder_step(&fw->left_encoder, in->left_count, in->measured_dt_s,
                                             &out->left));
    st = first_error(st, botlab_encoder_step(&fw->right_encoder, in->right_count, in->measured_dt_s,
                                             &out->right));
    st = first_error(st, heading_step(fw, in, out));
    out->pose = *botlab_odometry_pose(&fw->odometry);
    age_command(fw, in->measured_dt_s);
    st = first_error(st, botlab_drive_step_yaw_rate(&fw->drive, out->left.speed_m_s, out->right.speed_m_s,
                                                    out->hold_yaw_rate_rad_s, &out->drive));
    out->duty_left = (float)fw->cfg.left_motor_polarity * out->drive.duty_left;
    out->duty_right = (float)fw->cfg.right_motor_polarity * out->drive.duty_right;
    out->status = st;
    return st;
}
