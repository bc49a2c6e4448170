/* Differential-drive odometry from per-step wheel arc lengths.
 *
 * Corrected arcs (UMBmark factors, 1 = none):
 *     sL = left_radius_factor * arc_left_m,  sR = right_radius_factor * arc_right_m
 *     b  = wheel_base_factor * wheel_base_m
 * Increments ("Botlab: Motion and Odometry", eq. 11-12):
 *     dtheta = (sR - sL) / b,   dd = (sR + sL) / 2
 * Integration of the pose (x, y, theta), selectable:
 *   EULER:     dx = dd cos(theta),               dy = dd sin(theta)
 *   MIDPOINT:  dx = dd cos(theta + dtheta/2),    dy = dd sin(theta + dtheta/2)  (eq. 13-15)
 *   EXACT_ARC: dx = dd/dtheta (sin(theta+dtheta) - sin(theta)),
 *              dy = -dd/dtheta (cos(theta+dtheta) - cos(theta));
 *              for |dtheta| < 1e-6 rad the midpoint form (the arc's limit).
 *   theta += dtheta
 * The reported heading is wrapped to (-pi, pi]; heading_unwrapped_rad is the
 * continuous sum of dtheta.
 *
 * step_increments() takes (dd, dtheta) directly so a fused heading
 * increment (gyrodometry) can replace the wheels' one.
 *
 * Degenerate input: any non-finite arc or increment, or a step whose new
 * pose would overflow, leaves the pose unchanged and returns
 * BOTLAB_ERR_NONFINITE.  reset_to() with a non-finite argument does nothing.
 */
#ifndef BOTLAB_ODOMETRY_H
#define BOTLAB_ODOMETRY_H

#include "botlab/status.h"
#include "botlab/params.h"
#include "botlab/geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_ODOMETRY_INTEGRATOR_VALUES(V) \
    V(BOTLAB_ODOMETRY_, EULER, 0, "the heading at the step's start") \
    V(BOTLAB_ODOMETRY_, MIDPOINT, 1, "the heading half-way through the step (report eq. 13-15)") \
    V(BOTLAB_ODOMETRY_, EXACT_ARC, 2, "the step as a circular arc")
typedef enum {
    BOTLAB_ODOMETRY_INTEGRATOR_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_ODOMETRY_INTEGRATOR_COUNT
} botlab_odometry_integrator_t;

/* Field table (params.h); wheel_base_m is the geometry's row (geometry.h).
 * By hand in validate, after the table: the effective base
 * wheel_base_factor * wheel_base_m must neither overflow (NONFINITE) nor
 * underflow to 0 (BASE), both named "wheel_base_factor". */
#define BOTLAB_ODOMETRY_CONFIG_FIELDS(F, E, S) \
    BOTLAB_GEOMETRY_BODY_FIELDS(F, E, S) \
    F(float, left_radius_factor, 1.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_FACTOR, "", \
      "UMBmark correction of the left arc; 1 = nominal") \
    F(float, right_radius_factor, 1.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_FACTOR, "", \
      "UMBmark correction of the right arc; 1 = nominal") \
    F(float, wheel_base_factor, 1.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_FACTOR, "", \
      "UMBmark correction of the wheel base; 1 = nominal") \
    E(botlab_odometry_integrator_t, integrator, BOTLAB_ODOMETRY_MIDPOINT, BOTLAB_ODOMETRY_INTEGRATOR_COUNT, \
      "how a step's increments move the pose", \
      BOTLAB_PROFILE_KEY(control.odometry_integrator, BOTLAB_BOUNDS_ANY, 0.0, 0.0, ""))

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_ODOMETRY_CONFIG_FIELDS)
} botlab_odometry_config_t;

typedef struct {
    float x_m, y_m;
    float heading_rad;           /* wrapped to (-pi, pi] */
    float heading_unwrapped_rad; /* continuous */
} botlab_pose_t;

typedef struct {
    botlab_odometry_config_t cfg;
    float effective_base_m; /* wheel_base_factor * wheel_base_m */
    botlab_pose_t pose;
    float last_distance_m, last_dtheta_rad;
} botlab_odometry_t;

/* The table's defaults (0.15 m base, no correction, midpoint). */
botlab_odometry_config_t botlab_odometry_default_config(void);
/* Checks cfg (rules at the table); the refused field's path goes to *where
 * (if not NULL), "" on success, "cfg" for a NULL cfg. */
botlab_status_t botlab_odometry_validate(const botlab_odometry_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_odometry_init(botlab_odometry_t *odo, const botlab_odometry_config_t *cfg);
/* Pose back to the origin, heading 0. */
void botlab_odometry_reset(botlab_odometry_t *odo);
/* Pose to (x, y, heading): heading_rad is reported wrapped, and the
 * unwrapped heading starts at heading_rad as given. */
void botlab_odometry_reset_to(botlab_odometry_t *odo, float x_m, float y_m, float heading_rad);
/* Increments of one step from corrected arcs (eq. 11-12), without moving the pose. */
void botlab_odometry_increments(const botlab_odometry_t *odo, float arc_left_m, float arc_right_m,
                                float *distance_m, float *dtheta_rad);
botlab_status_t botlab_odometry_step(botlab_odometry_t *odo, float arc_left_m, float arc_right_m);
botlab_status_t botlab_odometry_step_increments(botlab_odometry_t *odo, float distance_m,
                                                float dtheta_rad);
const botlab_pose_t *botlab_odometry_pose(const botlab_odometry_t *odo);
/* Wraps an angle to (-pi, pi] (pi and -pi map to pi; pi is the float
 * nearest pi).  A non-finite angle is returned as it is. */
float botlab_wrap_angle(float angle_rad);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_ODOMETRY_H */
