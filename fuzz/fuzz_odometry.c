/* libFuzzer harness: encoders and odometry (encoder.h, odometry.h).
 *
 * Input: overrides of a working config (two encoders: resolution, gear
 * ratio, radius, plausibility speed, polarity; odometry: base, the three UMBmark factors and
 * the integrator, unknown ones included), then a script of ticks (raw
 * 32-bit counts, which may jump or wrap, and a measured dt of any value),
 * pose resets to arbitrary poses, and direct increments.
 *
 * Checked: init agrees with validate; every encoder sample is finite, and
 * a refused dt keeps the previous speed and an implausible jump counts no
 * arc; the pose stays finite with its
 * heading in (-pi, pi] after every step, and a refused step leaves it
 * exactly as it was; wrap_angle maps any finite angle into (-pi, pi].
 */
#include "fuzz_input.h"

#include "botlab/encoder.h"
#include "botlab/odometry.h"

enum { MAX_OPS = 4096 };

typedef struct {
    botlab_encoder_config_t left, right;
    botlab_odometry_config_t odometry;
} odometry_rig_config_t;

static void override_encoder(botlab_encoder_config_t *enc, fuzz_input_t *in, unsigned field) {
    switch (field % 5u) {
    case 0:
        enc->encoder_resolution = (fuzz_u8(in) & 1u) ? (int32_t)fuzz_u32(in) : (int32_t)(int8_t)fuzz_u8(in);
        break;
    case 1: enc->gear_ratio = fuzz_float(in); break;
    case 2: enc->wheel_radius_m = fuzz_float(in); break;
    case 3: enc->max_speed_m_s = fuzz_float(in); break;
    default: enc->polarity = (int8_t)fuzz_u8(in); break;
    }
}

static void override_field(odometry_rig_config_t *cfg, fuzz_input_t *in) {
    const unsigned field = fuzz_u8(in) % 15u;
    if (field < 5u) {
        override_encoder(&cfg->left, in, field);
    } else if (field < 10u) {
        override_encoder(&cfg->right, in, field - 5u);
    } else if (field == 10u) {
        cfg->odometry.wheel_base_m = fuzz_float(in);
    } else if (field == 11u) {
        cfg->odometry.left_radius_factor = fuzz_float(in);
    } else if (field == 12u) {
        cfg->odometry.right_radius_factor = fuzz_float(in);
    } else if (field == 13u) {
        cfg->odometry.wheel_base_factor = fuzz_float(in);
    } else {
        cfg->odometry.integrator = (botlab_odometry_integrator_t)(fuzz_u8(in) % 4u);
    }
}

static void check_pose(const botlab_pose_t *pose) {
    const float values[4] = {pose->x_m, pose->y_m, pose->heading_rad, pose->heading_unwrapped_rad};
    FUZZ_CHECK(fuzz_all_finite(values, 4));
    FUZZ_CHECK(fuzz_heading_wrapped(pose->heading_rad));
}

static float encoder_tick(botlab_encoder_t *enc, uint32_t raw_count, float dt_s) {
    botlab_encoder_sample_t sample;
    const float previous_speed_m_s = enc->speed_m_s;
    const botlab_status_t status = botlab_encoder_step(enc, raw_count, dt_s, &sample);
    const float values[3] = {sample.delta_angle_rad, sample.arc_m, sample.speed_m_s};
    FUZZ_CHECK(fuzz_all_finite(values, 3));
    if (status == BOTLAB_ERR_PERIOD) {
        FUZZ_CHECK(sample.speed_m_s == previous_speed_m_s);
    } else if (status == BOTLAB_ERR_RANGE) { /* an implausible jump is not counted */
        FUZZ_CHECK(sample.arc_m == 0.0f && sample.speed_m_s == previous_speed_m_s);
    }
    return sample.arc_m;
}

static uint32_t next_count(fuzz_input_t *in, uint32_t previous) {
    /* Mostly small moves (a real tick), sometimes any counter value. */
    if (fuzz_u8(in) & 1u) return fuzz_u32(in);
    return previous + (uint32_t)(int32_t)(int16_t)fuzz_u16(in);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    fuzz_input_t in = {data, size, 0};
    static botlab_encoder_t left, right;
    static botlab_odometry_t odo;
    odometry_rig_config_t cfg = {
        .left = {.encoder_resolution = 20, .gear_ratio = 78.0f, .wheel_radius_m = 0.042f, .polarity = 1,
                 .max_speed_m_s = 2.0f},
        .right = {.encoder_resolution = 20, .gear_ratio = 78.0f, .wheel_radius_m = 0.042f, .polarity = -1},
        .odometry = {.wheel_base_m = 0.156f,
                     .left_radius_factor = 1.0f,
                     .right_radius_factor = 1.0f,
                     .wheel_base_factor = 1.0f,
                     .integrator = BOTLAB_ODOMETRY_MIDPOINT}};
    const unsigned n_overrides = fuzz_u8(&in) % 8u;
    uint32_t count_left = 0, count_right = 0;
    botlab_field_path_t where = {{0}};
    botlab_status_t status;

    for (unsigned i = 0; i < n_overrides; ++i) override_field(&cfg, &in);
    status = botlab_encoder_init(&left, &cfg.left);
    FUZZ_CHECK(status == botlab_encoder_validate(&cfg.left, &where));
    if (status != BOTLAB_OK) return 0;
    status = botlab_encoder_init(&right, &cfg.right);
    FUZZ_CHECK(status == botlab_encoder_validate(&cfg.right, &where));
    if (status != BOTLAB_OK) return 0;
    status = botlab_odometry_init(&odo, &cfg.odometry);
    FUZZ_CHECK(status == botlab_odometry_validate(&cfg.odometry, &where));
    if (status != BOTLAB_OK) {
        FUZZ_CHECK(where.path[0] != '\0');
        return 0;
    }
    check_pose(botlab_odometry_pose(&odo));

    for (unsigned op = 0; op < MAX_OPS && fuzz_more(&in); ++op) {
        const uint8_t kind = fuzz_u8(&in) % 8u;
        const botlab_pose_t before = *botlab_odometry_pose(&odo);
        if (kind == 0u) {
            const float x_m = fuzz_float(&in), y_m = fuzz_float(&in), heading_rad = fuzz_float(&in);
            botlab_odometry_reset_to(&odo, x_m, y_m, heading_rad);
            if (!(isfinite(x_m) && isfinite(y_m) && isfinite(heading_rad))) {
                FUZZ_CHECK(memcmp(&before, botlab_odometry_pose(&odo), sizeof before) == 0);
            }
        } else if (kind == 1u) {
            const float angle_rad = fuzz_float(&in);
            const float wrapped_rad = botlab_wrap_angle(angle_rad);
            if (isfinite(angle_rad)) FUZZ_CHECK(fuzz_heading_wrapped(wrapped_rad));
        } else if (kind == 2u) {
            const float distance_m = fuzz_float(&in), dtheta_rad = fuzz_float(&in);
            if (botlab_odometry_step_increments(&odo, distance_m, dtheta_rad) != BOTLAB_OK) {
                FUZZ_CHECK(memcmp(&before, botlab_odometry_pose(&odo), sizeof before) == 0);
            }
        } else {
            float arc_left_m, arc_right_m;
            const float dt_s = fuzz_float(&in);
            count_left = next_count(&in, count_left);
            count_right = next_count(&in, count_right);
            arc_left_m = encoder_tick(&left, count_left, dt_s);
            arc_right_m = encoder_tick(&right, count_right, dt_s);
            if (botlab_odometry_step(&odo, arc_left_m, arc_right_m) != BOTLAB_OK) {
                FUZZ_CHECK(memcmp(&before, botlab_odometry_pose(&odo), sizeof before) == 0);
            }
        }
        check_pose(botlab_odometry_pose(&odo));
    }
    return 0;
}
