/* libFuzzer harness: the path follower (path_follower.h).
 *
 * Input: a preset (either controller, either speed, or the invalid all-zero
 * one), overrides of any float field and use_goal_heading, a path of 0 to
 * 16 waypoints (repeats, NaN and huge coordinates included), then a script
 * of steps: a pose estimate that either moves a little from the last one (so
 * the follower makes progress along the path) or jumps anywhere, and a dt.
 *
 * Checked: init agrees with validate and validate_path; every step's v and
 * w are finite, v >= 0 (it never reverses), |v| and |w| within the
 * configured limits; the target index inside the path; ABORTED is sticky
 * and commands a stop.
 */
#include "fuzz_input.h"

#include "botlab/path_follower.h"

enum { PF_FLOAT_FIELDS = 20, MAX_WAYPOINTS = 16, MAX_OPS = 4096 };

static float *float_field(botlab_path_follower_config_t *c, unsigned index) {
    float *fields[PF_FLOAT_FIELDS] = {
        &c->max_speed_m_s,        &c->max_turn_rate_rad_s,   &c->max_accel_m_s2,
        &c->max_angular_accel_rad_s2, &c->waypoint_tolerance_m, &c->goal_tolerance_m,
        &c->goal_heading_tolerance_rad, &c->max_pose_jump_m, &c->forward_kp,
        &c->turn_kp,              &c->align_tolerance_rad,   &c->rotate_to_heading_threshold_rad,
        &c->track_lookahead_m,    &c->lookahead_time_s,      &c->min_lookahead_m,
        &c->max_lookahead_m,      &c->regulated_min_radius_m, &c->approach_distance_m,
        &c->min_approach_speed_m_s, &c->max_speed_m_s};
    return fields[index % PF_FLOAT_FIELDS];
}

static float small_step(fuzz_input_t *in, float scale) {
    return (float)(int8_t)fuzz_u8(in) * scale;
}

static void check_output(const botlab_path_follower_config_t *cfg, uint32_t n,
                         const botlab_path_follower_output_t *out) {
    /* The ramp and the clamps work in float: allow a few ulps over the limit. */
    const float slack = 1.0f + 1e-5f;
    FUZZ_CHECK(isfinite(out->v_m_s) && isfinite(out->w_rad_s));
    FUZZ_CHECK(out->v_m_s >= 0.0f);
    FUZZ_CHECK(out->v_m_s <= cfg->max_speed_m_s * slack);
    FUZZ_CHECK(fabsf(out->w_rad_s) <= cfg->max_turn_rate_rad_s * slack);
    FUZZ_CHECK(out->target_index < n);
    FUZZ_CHECK((unsigned)out->status <= (unsigned)BOTLAB_PATH_ABORTED);
    if (out->status == BOTLAB_PATH_ABORTED) FUZZ_CHECK(out->v_m_s == 0.0f && out->w_rad_s == 0.0f);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    fuzz_input_t in = {data, size, 0};
    static botlab_path_follower_t pf;
    static botlab_waypoint_t path[MAX_WAYPOINTS];
    const uint8_t preset = fuzz_u8(&in);
    botlab_path_follower_config_t cfg = botlab_path_follower_preset(
        (botlab_path_controller_t)(preset % 3u), (botlab_path_speed_t)((preset >> 2) % 2u));
    const unsigned n_overrides = fuzz_u8(&in) % 8u;
    const uint32_t n = fuzz_u8(&in) % (MAX_WAYPOINTS + 1u);
    botlab_field_path_t where = {{0}};
    botlab_status_t cfg_status, path_status, status;
    botlab_pose_t pose = {0.0f, 0.0f, 0.0f, 0.0f};
    bool aborted = false;

    for (unsigned i = 0; i < n_overrides; ++i) {
        float *target = float_field(&cfg, fuzz_u8(&in));
        *target = fuzz_float(&in);
    }
    cfg.use_goal_heading = (preset & 8u) != 0u;
    for (uint32_t i = 0; i < n; ++i) {
        /* Mostly a walk on a 5 cm grid (a maze path); sometimes any value. */
        if (fuzz_u8(&in) & 1u) {
            path[i].x_m = fuzz_float(&in);
            path[i].y_m = fuzz_float(&in);
        } else {
            path[i].x_m = small_step(&in, 0.05f) + (i ? path[i - 1].x_m : 0.0f);
            path[i].y_m = small_step(&in, 0.05f) + (i ? path[i - 1].y_m : 0.0f);
        }
        path[i].heading_rad = small_step(&in, 0.03f);
    }
    cfg_status = botlab_path_follower_validate(&cfg, &where);
    path_status = botlab_path_follower_validate_path(path, n, &where);
    status = botlab_path_follower_init(&pf, &cfg, path, n);
    FUZZ_CHECK((status == BOTLAB_OK) == (cfg_status == BOTLAB_OK && path_status == BOTLAB_OK));
    if (status != BOTLAB_OK) return 0;

    for (unsigned op = 0; op < MAX_OPS && fuzz_more(&in); ++op) {
        const uint8_t kind = fuzz_u8(&in);
        botlab_path_follower_output_t out;
        float dt_s = 0.02f;
        if (kind % 16u == 0u) {
            botlab_path_follower_reset(&pf);
            aborted = false;
            continue;
        }
        if (kind & 16u) {
            pose.x_m = fuzz_float(&in);
            pose.y_m = fuzz_float(&in);
            pose.heading_rad = fuzz_float(&in);
        } else {
            pose.x_m += small_step(&in, 0.002f);
            pose.y_m += small_step(&in, 0.002f);
            pose.heading_rad = botlab_wrap_angle(pose.heading_rad + small_step(&in, 0.01f));
        }
        if (kind & 32u) dt_s = fuzz_float(&in);
        (void)botlab_path_follower_step(&pf, &pose, dt_s, &out);
        check_output(&cfg, n, &out);
        if (aborted) FUZZ_CHECK(out.status == BOTLAB_PATH_ABORTED);
        aborted = out.status == BOTLAB_PATH_ABORTED;
    }
    return 0;
}
