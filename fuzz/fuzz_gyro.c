/* libFuzzer harness: gyrodometry with the IMU health monitor and the gyro
 * bias estimator, through the firmware tick that wires them (firmware.h,
 * gyrodometry.h, imu_health.h, gyro_bias.h).
 *
 * Input: overrides of a working GYRODOMETRY config (every float and count
 * of the monitor, the bias estimator and gyrodometry, its use_health flag,
 * and the heading source), then a script of ticks: raw encoder counts, the
 * measured dt, whether a gyro sample arrived and its value (live noise,
 * repeats that look frozen, NaN, beyond full scale), and drive commands.
 *
 * Checked: init agrees with validate; duties finite within [-1, 1]; the
 * pose finite with heading in (-pi, pi]; the bias estimate finite and never
 * beyond the bias gate (only samples inside it enter the running mean); the
 * monitor's state a known one, trusted only in OK, and with use_health the
 * gyro's increment never chosen on a tick the monitor does not trust.
 */
#include "fuzz_input.h"

#include "botlab/firmware.h"

enum { GYRO_FIELDS = 13, MAX_OPS = 4096 };

static botlab_firmware_config_t working_config(void) {
    const float dt_s = 0.02f;
    botlab_firmware_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.left_encoder = (botlab_encoder_config_t){
        .encoder_resolution = 20, .gear_ratio = 78.0f, .wheel_radius_m = 0.042f, .polarity = 1};
    cfg.right_encoder = cfg.left_encoder;
    cfg.right_encoder.polarity = -1;
    cfg.odometry = (botlab_odometry_config_t){.wheel_base_m = 0.156f,
                                              .left_radius_factor = 1.0f,
                                              .right_radius_factor = 1.0f,
                                              .wheel_base_factor = 1.0f,
                                              .integrator = BOTLAB_ODOMETRY_MIDPOINT};
    cfg.drive.dt_s = dt_s;
    cfg.drive.wheel_base_m = 0.156f;
    cfg.drive.left_calibration.forward = (botlab_calibration_line_t){1.6f, 0.08f};
    cfg.drive.left_calibration.reverse = (botlab_calibration_line_t){1.6f, -0.08f};
    cfg.drive.right_calibration = cfg.drive.left_calibration;
    cfg.drive.gains = botlab_drive_preset_gains(BOTLAB_GAINS_WHEEL_PID);
    cfg.drive.wheel_feedforward = true;
    cfg.drive.command_timeout_s = 0.5f;
    cfg.left_motor_polarity = 1;
    cfg.right_motor_polarity = -1;
    cfg.heading_source = BOTLAB_HEADING_GYRODOMETRY;
    cfg.imu_health = botlab_imu_health_default_config();
    cfg.gyro_bias = botlab_gyro_bias_default_config();
    cfg.gyrodometry = botlab_gyrodometry_report_config(dt_s);
    return cfg;
}

static void override_field(botlab_firmware_config_t *cfg, fuzz_input_t *in) {
    const unsigned field = fuzz_u8(in) % GYRO_FIELDS;
    switch (field) {
    case 0: cfg->imu_health.startup_timeout_s = fuzz_float(in); break;
    case 1: cfg->imu_health.sample_timeout_s = fuzz_float(in); break;
    case 2: cfg->imu_health.frozen_count = fuzz_u8(in) & 1u ? fuzz_u32(in) : fuzz_u8(in); break;
    case 3: cfg->imu_health.max_abs_rate_rad_s = fuzz_float(in); break;
    case 4: cfg->imu_health.recover_count = fuzz_u8(in) & 1u ? fuzz_u32(in) : fuzz_u8(in); break;
    case 5: cfg->gyro_bias.dt_s = fuzz_float(in); break;
    case 6: cfg->gyro_bias.time_constant_s = fuzz_float(in); break;
    case 7: cfg->gyro_bias.settle_time_s = fuzz_float(in); break;
    case 8: cfg->gyro_bias.max_abs_rate_rad_s = fuzz_float(in); break;
    case 9: cfg->gyrodometry.threshold_per_step_rad = fuzz_float(in); break;
    case 10: cfg->gyrodometry.threshold_rate_rad_s = fuzz_float(in); break;
    case 11: cfg->gyrodometry.dt_s = fuzz_float(in); break;
    default:
        cfg->gyrodometry.use_health = (fuzz_u8(in) & 1u) != 0u;
        cfg->heading_source = (botlab_heading_source_t)(fuzz_u8(in) % 3u);
        break;
    }
}

static float next_gyro(fuzz_input_t *in, float previous_rad_s) {
    /* A repeat (the frozen driver) must be bit-identical, so it is fed as one. */
    return (fuzz_u8(in) & 3u) == 0u ? previous_rad_s : fuzz_float(in);
}

static void check_tick(const botlab_firmware_config_t *cfg, const botlab_firmware_output_t *out) {
    const float values[6] = {out->duty_left, out->duty_right, out->pose.x_m, out->pose.y_m,
                             out->pose.heading_unwrapped_rad, out->gyro_bias_rad_s};
    FUZZ_CHECK(fuzz_all_finite(values, 6));
    FUZZ_CHECK(fabsf(out->duty_left) <= 1.0f && fabsf(out->duty_right) <= 1.0f);
    FUZZ_CHECK(fuzz_heading_wrapped(out->pose.heading_rad));
    FUZZ_CHECK((unsigned)out->imu_state < (unsigned)BOTLAB_IMU_STATE_COUNT);
    if (cfg->heading_source != BOTLAB_HEADING_GYRODOMETRY) return;
    /* A convex mix of gated samples and the initial 0; 1e-6 for rounding. */
    FUZZ_CHECK(fabsf(out->gyro_bias_rad_s) <= cfg->gyro_bias.max_abs_rate_rad_s * (1.0f + 1e-6f));
    if (out->imu_trusted) FUZZ_CHECK(out->imu_state == BOTLAB_IMU_OK);
    if (cfg->gyrodometry.use_health && out->heading_source_used == BOTLAB_GYRODOMETRY_SOURCE_GYRO) {
        FUZZ_CHECK(out->imu_trusted);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    fuzz_input_t in = {data, size, 0};
    static botlab_firmware_t fw;
    botlab_firmware_config_t cfg = working_config();
    const unsigned n_overrides = fuzz_u8(&in) % 8u;
    botlab_firmware_input_t tick = {0, 0, 0.02f, false, 0.0f};
    botlab_field_path_t where = {{0}};
    botlab_status_t status;

    for (unsigned i = 0; i < n_overrides; ++i) override_field(&cfg, &in);
    status = botlab_firmware_init(&fw, &cfg);
    FUZZ_CHECK(status == botlab_firmware_validate(&cfg, &where));
    if (status != BOTLAB_OK) {
        FUZZ_CHECK(where.path[0] != '\0');
        return 0;
    }
    for (unsigned op = 0; op < MAX_OPS && fuzz_more(&in); ++op) {
        const uint8_t kind = fuzz_u8(&in);
        if (kind % 8u == 0u) {
            const botlab_drive_command_t cmd = {
                (botlab_drive_mode_t)(fuzz_u8(&in) % BOTLAB_DRIVE_MODE_COUNT), BOTLAB_SETPOINT_BODY,
                fuzz_float(&in), fuzz_float(&in), 0.0f, 0.0f, 0.0f, 0.0f};
            (void)botlab_firmware_command(&fw, &cmd);
        } else if (kind % 8u == 1u) {
            botlab_firmware_reset(&fw);
        } else {
            botlab_firmware_output_t out;
            tick.left_count += (uint32_t)(int32_t)(int8_t)fuzz_u8(&in);
            tick.right_count += (uint32_t)(int32_t)(int8_t)fuzz_u8(&in);
            tick.measured_dt_s = (kind & 8u) ? fuzz_float(&in) : 0.02f;
            tick.gyro_new_sample = (kind & 16u) != 0u;
            if (tick.gyro_new_sample) tick.gyro_z_rad_s = next_gyro(&in, tick.gyro_z_rad_s);
            (void)botlab_firmware_step(&fw, &tick, &out);
            check_tick(&cfg, &out);
        }
    }
    return 0;
}
