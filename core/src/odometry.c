/* Differential-drive odometry from wheel arcs (see odometry.h). */
#include "botlab/odometry.h"
#include "internal.h"

#include <math.h>
#include <stddef.h>

/* Below this |dtheta| the exact arc is replaced by its limit (header). */
#define BOTLAB_ODOMETRY_STRAIGHT_RAD 1e-6f

BOTLAB_DEFINE_DEFAULT(botlab_odometry_config_t, odometry, BOTLAB_ODOMETRY_CONFIG_FIELDS)

botlab_status_t botlab_odometry_validate(const botlab_odometry_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_ODOMETRY_CONFIG_FIELDS);
    /* Each positive, the product can still overflow or underflow to 0. */
    const float effective_base_m = cfg->wheel_base_factor * cfg->wheel_base_m;
    if (!botlab_isfinite(effective_base_m)) {
        return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "wheel_base_factor");
    }
    if (effective_base_m <= 0.0f) {
        return botlab_field_path_set(where, BOTLAB_ERR_BASE, "wheel_base_factor");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_odometry_init(botlab_odometry_t *odo, const botlab_odometry_config_t *cfg)
{
    botlab_status_t st;
    if (odo == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_odometry_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    odo->cfg = *cfg;
    odo->effective_base_m = cfg->wheel_base_factor * cfg->wheel_base_m;
    botlab_odometry_reset(odo);
    return BOTLAB_OK;
}

void botlab_odometry_reset(botlab_odometry_t *odo)
{
    if (odo == NULL) {
        return;
    }
    odo->pose.x_m = 0.0f;
    odo->pose.y_m = 0.0f;
    odo->pose.heading_rad = 0.0f;
    odo->pose.heading_unwrapped_rad = 0.0f;
    odo->last_distance_m = 0.0f;
    odo->last_dtheta_rad = 0.0f;
}

void botlab_odometry_reset_to(botlab_odometry_t *odo, float x_m, float y_m, float heading_rad)
{
    if (odo == NULL || !botlab_isfinite(x_m) || !botlab_isfinite(y_m) || !botlab_isfinite(heading_rad)) {
        return;
    }
    odo->pose.x_m = x_m;
    odo->pose.y_m = y_m;
    odo->pose.heading_rad = botlab_wrap_angle(heading_rad);
    odo->pose.heading_unwrapped_rad = heading_rad;
    odo->last_distance_m = 0.0f;
    odo->last_dtheta_rad = 0.0f;
}

void botlab_odometry_increments(const botlab_odometry_t *odo, float arc_left_m, float arc_right_m,
                                float *distance_m, float *dtheta_rad)
{
    float s_left_m, s_right_m;
    if (odo == NULL) {
        return;
    }
    s_left_m = odo->cfg.left_radius_factor * arc_left_m;
    s_right_m = odo->cfg.right_radius_factor * arc_right_m;
    if (distance_m != NULL) {
        /* Halve before adding: two large arcs cannot overflow the sum. */
        *distance_m = 0.5f * s_right_m + 0.5f * s_left_m;
    }
    if (dtheta_rad != NULL) {
        *dtheta_rad = (s_right_m - s_left_m) / odo->effective_base_m;
    }
}

botlab_status_t botlab_odometry_step(botlab_odometry_t *odo, float arc_left_m, float arc_right_m)
{
    float distance_m = 0.0f, dtheta_rad = 0.0f;
    if (odo == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (!botlab_isfinite(arc_left_m) || !botlab_isfinite(arc_right_m)) {
        return BOTLAB_ERR_NONFINITE;
    }
    botlab_odometry_increments(odo, arc_left_m, arc_right_m, &distance_m, &dtheta_rad);
    return botlab_odometry_step_increments(odo, distance_m, dtheta_rad);
}

botlab_status_t botlab_odometry_step_increments(botlab_odometry_t *odo, float distance_m,
                                                float dtheta_rad)
{
    const float theta_rad = odo != NULL ? odo->pose.heading_rad : 0.0f;
    float direction_rad, length_m, x_m, y_m, unwrapped_rad;

    if (odo == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (!botlab_isfinite(distance_m) || !botlab_isfinite(dtheta_rad)) {
        return BOTLAB_ERR_NONFINITE;
    }

    /* All three move along one direction by one length.  The exact arc is
     * written as its chord: sin(a + d) - sin(a) = 2 sin(d/2) cos(a + d/2) and
     * cos(a + d) - cos(a) = -2 sin(d/2) sin(a + d/2), so
     *     dx = dd * sin(d/2)/(d/2) * cos(a + d/2),  dy = ... * sin(a + d/2),
     * the header's equation without its cancellation of two nearly equal
     * sines (which costs digits exactly when dtheta is small). */
    switch (odo->cfg.integrator) {
    case BOTLAB_ODOMETRY_EULER:
        direction_rad = theta_rad;
        length_m = distance_m;
        break;
    case BOTLAB_ODOMETRY_MIDPOINT:
        direction_rad = theta_rad + 0.5f * dtheta_rad;
        length_m = distance_m;
        break;
    case BOTLAB_ODOMETRY_EXACT_ARC:
    default: {
        const float half_rad = 0.5f * dtheta_rad;
        direction_rad = theta_rad + half_rad;
        length_m = fabsf(dtheta_rad) < BOTLAB_ODOMETRY_STRAIGHT_RAD
                       ? distance_m
                       : distance_m * (sinf(half_rad) / half_rad);
        break;
    }
    }

    /* Theta is the wrapped heading: its trig stays accurate however many
     * turns the unwrapped one has summed. */
    x_m = odo->pose.x_m + length_m * cosf(direction_rad);
    y_m = odo->pose.y_m + length_m * sinf(direction_rad);
    unwrapped_rad = odo->pose.heading_unwrapped_rad + dtheta_rad;
    if (!botlab_isfinite(x_m) || !botlab_isfinite(y_m) || !botlab_isfinite(unwrapped_rad)) {
        return BOTLAB_ERR_NONFINITE; /* overflow: keep the last good pose */
    }
    odo->pose.x_m = x_m;
    odo->pose.y_m = y_m;
    odo->pose.heading_rad = botlab_wrap_angle(theta_rad + dtheta_rad);
    odo->pose.heading_unwrapped_rad = unwrapped_rad;
    odo->last_distance_m = distance_m;
    odo->last_dtheta_rad = dtheta_rad;
    return BOTLAB_OK;
}

const botlab_pose_t *botlab_odometry_pose(const botlab_odometry_t *odo)
{
    return odo == NULL ? NULL : &odo->pose;
}

float botlab_wrap_angle(float angle_rad)
{
    float r;
    if (!botlab_isfinite(angle_rad)) {
        return angle_rad; /* nothing sensible to wrap to; let NaN show */
    }
    if (angle_rad > -BOTLAB_PI_F && angle_rad <= BOTLAB_PI_F) {
        return angle_rad;
    }
    /* fmodf is exact, and so is each +-2pi below (Sterbenz): the result is
     * in (-pi, pi] with pi and -pi both mapping to pi. */
    r = fmodf(angle_rad, BOTLAB_TWO_PI_F);
    if (r > BOTLAB_PI_F) {
        r -= BOTLAB_TWO_PI_F;
    } else if (r <= -BOTLAB_PI_F) {
        r += BOTLAB_TWO_PI_F;
    }
    return r;
}
