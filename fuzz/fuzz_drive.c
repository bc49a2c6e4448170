/* libFuzzer harness: the drive tick (drive.h).
 *
 * Input: a gains preset and flags, up to 15 overrides of any float field of
 * a working config (so most inputs pass init and reach the control maths,
 * while any field can still be NaN, negative or huge), then a script of
 * commands (any mode and kind, valid or not), resets and steps with
 * arbitrary measured rim speeds.  A config init refuses ends the run.
 *
 * Checked: init agrees with validate and names a field when it refuses;
 * every step's duties are finite and within [-1, 1]; every other output is
 * finite; the duty is 0 before any accepted command and while timed out.
 */
#include "fuzz_input.h"

#include "botlab/drive.h"

enum { DRIVE_FLOAT_FIELDS = 38, MAX_OPS = 4096 };

static botlab_drive_config_t working_config(botlab_gains_preset_t preset, uint8_t flags) {
    botlab_drive_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.dt_s = 0.02f;
    cfg.wheel_base_m = 0.156f;
    cfg.left_calibration.forward.slope = 1.6f;
    cfg.left_calibration.forward.intercept = 0.08f;
    cfg.left_calibration.reverse.slope = 1.6f;
    cfg.left_calibration.reverse.intercept = -0.08f;
    cfg.right_calibration = cfg.left_calibration;
    cfg.gains = botlab_drive_preset_gains(preset);
    cfg.wheel_feedforward = (flags & 1u) != 0u;
    cfg.max_accel_m_s2 = (flags & 2u) ? 0.0f : 2.0f;
    cfg.max_angular_accel_rad_s2 = (flags & 4u) ? 0.0f : 8.0f;
    cfg.max_wheel_speed_m_s = 0.0f;
    cfg.command_timeout_s = (flags & 8u) ? 0.0f : 0.5f;
    return cfg;
}

static float *float_field(botlab_drive_config_t *cfg, unsigned index) {
    botlab_drive_loop_gains_t *loops[4] = {&cfg->gains.left_wheel, &cfg->gains.right_wheel,
                                           &cfg->gains.forward, &cfg->gains.turn};
    float *fixed[14] = {&cfg->dt_s,
                        &cfg->wheel_base_m,
                        &cfg->left_calibration.forward.slope,
                        &cfg->left_calibration.forward.intercept,
                        &cfg->left_calibration.reverse.slope,
                        &cfg->left_calibration.reverse.intercept,
                        &cfg->right_calibration.forward.slope,
                        &cfg->right_calibration.forward.intercept,
                        &cfg->right_calibration.reverse.slope,
                        &cfg->right_calibration.reverse.intercept,
                        &cfg->max_accel_m_s2,
                        &cfg->max_angular_accel_rad_s2,
                        &cfg->max_wheel_speed_m_s,
                        &cfg->command_timeout_s};
    index %= DRIVE_FLOAT_FIELDS;
    if (index < 14u) return fixed[index];
    index -= 14u;
    {
        botlab_drive_loop_gains_t *g = loops[index / 6u];
        float *gain[6] = {&g->kp, &g->ki, &g->kd, &g->d_cutoff_hz, &g->integral_limit,
                          &g->integral_band};
        return gain[index % 6u];
    }
}

static botlab_drive_command_t decode_command(fuzz_input_t *in) {
    botlab_drive_command_t cmd;
    /* One past each enum's last value, so unknown ones are fed too. */
    cmd.mode = (botlab_drive_mode_t)(fuzz_u8(in) % (BOTLAB_DRIVE_MODE_COUNT + 1));
    cmd.kind = (botlab_setpoint_kind_t)(fuzz_u8(in) % 3u);
    cmd.vx_m_s = fuzz_float(in);
    cmd.wz_rad_s = fuzz_float(in);
    cmd.left_m_s = fuzz_float(in);
    cmd.right_m_s = fuzz_float(in);
    cmd.duty_left = fuzz_float(in);
    cmd.duty_right = fuzz_float(in);
    return cmd;
}

static void check_output(const botlab_drive_output_t *out, bool has_command) {
    const float values[8] = {out->duty_left,          out->duty_right,     out->setpoint_left_m_s,
                             out->setpoint_right_m_s, out->v_m_s,          out->w_rad_s,
                             out->v_target_m_s,       out->w_target_rad_s};
    FUZZ_CHECK(fuzz_all_finite(values, 8));
    FUZZ_CHECK(fabsf(out->duty_left) <= 1.0f && fabsf(out->duty_right) <= 1.0f);
    if (!has_command || out->timed_out) {
        FUZZ_CHECK(out->duty_left == 0.0f && out->duty_right == 0.0f);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    fuzz_input_t in = {data, size, 0};
    static botlab_drive_t drive; /* static: the harness mirrors the firmware's storage */
    const botlab_gains_preset_t preset = (botlab_gains_preset_t)(fuzz_u8(&in) % 4u);
    botlab_drive_config_t cfg = working_config(preset, fuzz_u8(&in));
    const unsigned n_overrides = fuzz_u8(&in) % 16u;
    botlab_field_path_t where = {{0}};
    botlab_status_t validated, status;
    bool has_command = false;

    for (unsigned i = 0; i < n_overrides; ++i) {
        float *target = float_field(&cfg, fuzz_u8(&in));
        *target = fuzz_float(&in);
    }
    validated = botlab_drive_validate(&cfg, &where);
    status = botlab_drive_init(&drive, &cfg);
    FUZZ_CHECK(status == validated);
    if (status != BOTLAB_OK) {
        FUZZ_CHECK(where.path[0] != '\0');
        return 0;
    }
    for (unsigned op = 0; op < MAX_OPS && fuzz_more(&in); ++op) {
        const uint8_t kind = fuzz_u8(&in) % 8u;
        if (kind == 0u) {
            const botlab_drive_command_t cmd = decode_command(&in);
            has_command = botlab_drive_command(&drive, &cmd) == BOTLAB_OK;
        } else if (kind == 1u) {
            botlab_drive_reset(&drive);
            has_command = false;
        } else {
            botlab_drive_output_t out;
            const float speed_left_m_s = fuzz_float(&in);
            const float speed_right_m_s = fuzz_float(&in);
            (void)botlab_drive_step(&drive, speed_left_m_s, speed_right_m_s, &out);
            check_output(&out, has_command);
        }
    }
    return 0;
}
