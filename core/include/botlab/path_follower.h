/* Path follower: from a path of waypoints and the pose estimate to the
 * drive's body-velocity command (v, w), on the host at 20-50 Hz or on the
 * board.  The path lives in caller-owned memory; the follower keeps a
 * pointer to it.
 *
 * Path and segments.  The path is n >= 1 waypoints W_0 .. W_{n-1}; W_{n-1}
 * is the goal.  Segment 0 runs from the robot's position at the first step
 * after init/reset (the start, P_s) to W_0; segment k >= 1 from W_{k-1} to
 * W_k.  The target index i is the end waypoint of the current segment
 * A -> B = W_i.  For a robot at P (heading theta):
 *     D = B - A,  t = clamp(((P - A) . D) / |D|^2, 0, 1)     (projection)
 *     cross-track e = (D x (P - A)) / |D|      (> 0: robot left of the path)
 *     remaining   s = |B - (A + t D)| + sum_{k > i} |W_k - W_{k-1}|
 * Angles to a point Q: alpha(Q) = wrap(atan2(Qy - Py, Qx - Px) - theta),
 * counter-clockwise positive (REP 103).  The follower never reverses: v >= 0.
 *
 * TURN_THEN_DRIVE (the report's ("Botlab: Motion and Odometry") and the MBot course's motion controller):
 *   ROTATE: v -> 0, w = rot(alpha(W_i)); leaves when |alpha(W_i)| <= align_tolerance_rad.
 *   DRIVE:  carrot C = A + min(t + track_lookahead_m / |D|, 1) D, a point on the
 *           segment ahead of the projection, so the robot steers back onto the
 *           segment rather than only towards its end (cross-track dynamics
 *           e'' + turn_kp e' + turn_kp v / track_lookahead_m e = 0, linearised):
 *               w = clamp(turn_kp alpha(C), +-max_turn_rate_rad_s)
 *               v = min(max_speed_m_s, forward_kp d_stop, brake(max_accel_m_s2, d_stop))
 *                   * max(0, cos alpha(C))
 *           with d_stop = |W_i - P| plus the segments after W_i up to the next
 *           waypoint where the path turns by more than align_tolerance_rad
 *           (the robot stops there to turn in place).  Back to ROTATE when
 *           |alpha(C)| > rotate_to_heading_threshold_rad.
 *   W_i (i < n-1) is passed when |W_i - P| <= waypoint_tolerance_m; the next
 *   segment starts in ROTATE if the path turns at W_i by more than
 *   align_tolerance_rad, else in DRIVE.  The first step starts in ROTATE
 *   when |alpha(W_0)| > align_tolerance_rad.
 *
 * PURE_PURSUIT (regulated, after Nav2's Regulated Pure Pursuit):
 *   lookahead L = clamp(lookahead_time_s |v_prev|, min_lookahead_m, max_lookahead_m)
 *   carrot C: the first point along the path, from the projection on, at
 *     distance L from P (circle-segment intersection, the farther root); the
 *     goal when the rest of the path lies within L; when the circle misses
 *     the current segment (robot more than L off it), A + min(t + L/|D|, 1) D.
 *   In the robot frame C = (xr, yr), l = |C - P|:
 *     curvature  kappa = 2 yr / l^2    (0 when l < 1e-4 m)
 *     if |alpha(C)| > rotate_to_heading_threshold_rad: rotate in place,
 *        v -> 0, w = rot(alpha(C));
 *     else
 *        v = max_speed_m_s
 *        v *= (1/|kappa|) / regulated_min_radius_m   if 1/|kappa| < regulated_min_radius_m
 *        v  = min(v, max(min_approach_speed_m_s, max_speed_m_s s / approach_distance_m))
 *                                                     if s < approach_distance_m
 *        v  = min(v, brake(max_accel_m_s2, s))      (stops at the goal within the
 *                                                      deceleration limit)
 *        v  = ramp(v),  w = ramp(clamp(v kappa, +-max_turn_rate_rad_s))
 *        if |w| < |v kappa|: v = max(|w| / |kappa|, v_prev - max_accel_m_s2 dt_s)
 *          (the turn-rate limit or the angular ramp holds w back: v slows down
 *           as far as its own limit allows, to stay on the arc of curvature kappa)
 *   The target advances from W_i to W_{i+1} when |W_i - P| <= waypoint_tolerance_m,
 *   or t = 1 (passed the end), or (|W_i - P| <= L and P is strictly closer to
 *   segment i+1 than to segment i): a cut corner still moves on.
 *
 * Common to both:
 *   rot(a) = sign(a) min(turn_kp |a|, max_turn_rate_rad_s, brake(max_angular_accel_rad_s2, |a|))
 *   brake(r, d) = sqrt((r dt_s / 2)^2 + 2 r d) - r dt_s / 2: the largest speed
 *     from which a ramp of r dt_s per step stops within d (d = u^2/(2r) + u dt_s/2,
 *     the discrete form of sqrt(2 r d)), so a rotation ends at a = 0 and a drive
 *     at the goal without overshoot; no brake when r = 0 (unlimited).
 *   ramp: v moves towards its target by at most max_accel_m_s2 dt_s, w by at
 *     most max_angular_accel_rad_s2 dt_s per step (0 = unlimited); applied to
 *     every output, including the stop after REACHED.
 *   Goal: when i = n-1 and |W_{n-1} - P| <= goal_tolerance_m, then, if
 *     use_goal_heading, rotate in place (v -> 0, w = rot(wrap(heading_goal - theta)))
 *     until |wrap(heading_goal - theta)| <= goal_heading_tolerance_rad; then
 *     REACHED: targets v = w = 0 (ramped), sticky until reset.
 *
 * Degenerate input:
 *   - init refuses a path with n < 1, two consecutive waypoints closer than
 *     BOTLAB_PATH_MIN_SPACING_M (repeated) or a non-finite x, y or heading:
 *     BOTLAB_ERR_PATH (validate_path names the index); path == NULL with n >= 1:
 *     ERR_NULL.
 *   - dt_s <= 0 or non-finite: out has v = w = 0 and the current status, the
 *     state is unchanged (the tick is skipped), BOTLAB_ERR_PERIOD.
 *   - a pose estimate with a non-finite x, y or heading (ERR_NONFINITE), or
 *     one farther than max_pose_jump_m from the previous step's (ERR_RANGE):
 *     v = w = 0 at once (no ramp) and status ABORTED, sticky until reset;
 *     later steps return BOTLAB_OK with status ABORTED and v = w = 0.  The
 *     jump is the distance between consecutive accepted estimates (the
 *     heading is not checked for jumps); the checks run after REACHED too.
 *     Finite coordinates so large that the geometry overflows float (v or
 *     w would be NaN) abort the same way (ERR_NONFINITE).
 * A real MBot at 50 Hz moves at most 0.8 m/s * 0.02 s = 16 mm per tick, so
 * the presets' 0.1 m jump limit only trips on a faulty estimate.
 */
#ifndef BOTLAB_PATH_FOLLOWER_H
#define BOTLAB_PATH_FOLLOWER_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/status.h"
#include "botlab/params.h"
#include "botlab/odometry.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Consecutive waypoints closer than this are a repeated waypoint. */
#define BOTLAB_PATH_MIN_SPACING_M 1e-4f

#define BOTLAB_PATH_CONTROLLER_VALUES(V) \
    V(BOTLAB_PATH_, TURN_THEN_DRIVE, 0, "rotate in place to the waypoint, then drive to it") \
    V(BOTLAB_PATH_, PURE_PURSUIT, 1, "regulated pure pursuit (after Nav2)")
typedef enum {
    BOTLAB_PATH_CONTROLLER_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_PATH_CONTROLLER_COUNT
} botlab_path_controller_t;

#define BOTLAB_PATH_SPEED_VALUES(V) \
    V(BOTLAB_PATH_SPEED_, SLOW, 0, "the report's slow limits: 0.2 m/s, pi/4 rad/s") \
    V(BOTLAB_PATH_SPEED_, FAST, 1, "the report's fast limits: 0.8 m/s, pi rad/s")
typedef enum {
    BOTLAB_PATH_SPEED_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_PATH_SPEED_COUNT
} botlab_path_speed_t;

#define BOTLAB_PATH_STATUS_VALUES(V) \
    V(BOTLAB_PATH_, FOLLOWING, 0, "on the way") \
    V(BOTLAB_PATH_, REACHED, 1, "at the goal (and its heading): stopping, sticky until reset") \
    V(BOTLAB_PATH_, ABORTED, 2, "a bad pose estimate: stopped, sticky until reset")
typedef enum {
    BOTLAB_PATH_STATUS_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_PATH_STATUS_COUNT
} botlab_path_status_t;

typedef struct {
    float x_m, y_m;
    float heading_rad; /* used at the goal only, when cfg.use_goal_heading */
} botlab_waypoint_t;

/* Field table (params.h).  The defaults are the turn-then-drive slow preset
 * (the report's gains and slow limits; tolerances and lookaheads for 0.5 m
 * corridors, docs/path_follower.md).  By hand in validate, after the table:
 * align_tolerance_rad <= rotate_to_heading_threshold_rad (RANGE, align:
 * otherwise turn-then-drive could leave the rotation and re-enter it on the
 * same error), max_lookahead_m >= min_lookahead_m (LIMITS, max_lookahead_m),
 * min_approach_speed_m_s <= max_speed_m_s (RANGE, min_approach_speed_m_s). */
#define BOTLAB_PATH_FOLLOWER_CONFIG_FIELDS(F, E, S) \
    E(botlab_path_controller_t, controller, BOTLAB_PATH_TURN_THEN_DRIVE, BOTLAB_PATH_CONTROLLER_COUNT, \
      "the control law") \
    F(float, max_speed_m_s, 0.2f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_LIMITS, "m/s", \
      "forward speed limit (both controllers)") \
    F(float, max_turn_rate_rad_s, 0.25f * BOTLAB_PI_F, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_LIMITS, "rad/s", "turn rate limit (both controllers)") \
    F(float, max_accel_m_s2, 0.5f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_LIMITS, "m/s^2", \
      "ramp of v per second; 0 = unlimited") \
    F(float, max_angular_accel_rad_s2, 4.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_LIMITS, \
      "rad/s^2", "ramp of w per second; 0 = unlimited") \
    F(float, waypoint_tolerance_m, 0.05f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "m", \
      "a waypoint is passed within this radius") \
    F(float, goal_tolerance_m, 0.025f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "m", \
      "the goal is reached within this radius") \
    F(bool, use_goal_heading, false, false, true, BOTLAB_BOUNDS_ANY, BOTLAB_OK, "", \
      "turn to the goal's heading_rad at the end") \
    F(float, goal_heading_tolerance_rad, 0.05f, 0.0f, BOTLAB_PI_F, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RANGE, "rad", "the goal heading is reached within this angle") \
    F(float, max_pose_jump_m, 0.1f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "m", \
      "a larger step of the estimate between two ticks aborts") \
    F(float, forward_kp, 1.2f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_GAIN, "1/s", \
      "turn-then-drive's v law: v = forward_kp * distance to stop") \
    F(float, turn_kp, 3.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_GAIN, "1/s", \
      "w = turn_kp * angle error (both controllers)") \
    F(float, align_tolerance_rad, 0.05f, 0.0f, BOTLAB_PI_F, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RANGE, "rad", "turn-then-drive's rotation ends here; at most rotate_to_heading_threshold_rad") \
    F(float, rotate_to_heading_threshold_rad, 0.785f, 0.0f, BOTLAB_PI_F, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RANGE, "rad", "rotate in place above this angle error (0.785, not the float of pi/4)") \
    F(float, track_lookahead_m, 0.25f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "m", \
      "turn-then-drive: carrot distance ahead on the segment") \
    F(float, lookahead_time_s, 1.5f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "s", \
      "pure pursuit: lookahead = this * |v|, clamped") \
    F(float, min_lookahead_m, 0.15f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "m", \
      "pure pursuit: shortest lookahead") \
    F(float, max_lookahead_m, 0.2f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_LIMITS, "m", \
      "pure pursuit: longest lookahead, >= min_lookahead_m") \
    F(float, regulated_min_radius_m, 0.25f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "m", \
      "pure pursuit: slow down on arcs tighter than this; 0 = never") \
    F(float, approach_distance_m, 0.2f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "m", \
      "pure pursuit: slow down this close to the goal; 0 = never") \
    F(float, min_approach_speed_m_s, 0.05f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "m/s", \
      "pure pursuit: the approach slow-down's floor, at most max_speed_m_s")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_PATH_FOLLOWER_CONFIG_FIELDS)
} botlab_path_follower_config_t;

typedef struct {
    float v_m_s, w_rad_s;          /* the command for the drive */
    botlab_path_status_t status;
    uint32_t target_index;         /* i: end waypoint of the current segment */
    float cross_track_m;           /* e, signed, to the current segment */
    float remaining_m;             /* s: path length left to the goal */
    float lookahead_m;             /* L (pursuit) or track_lookahead_m */
    float carrot_x_m, carrot_y_m;  /* the point steered at */
    bool rotating;                 /* turning in place this step */
} botlab_path_follower_output_t;

#define BOTLAB_PATH_PHASE_VALUES(V) \
    V(BOTLAB_PATH_PHASE_, ROTATE, 0, "turn-then-drive: rotating in place to the waypoint") \
    V(BOTLAB_PATH_PHASE_, DRIVE, 1, "driving along the segment") \
    V(BOTLAB_PATH_PHASE_, GOAL_HEADING, 2, "at the goal, turning to its heading")
typedef enum {
    BOTLAB_PATH_PHASE_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_PATH_PHASE_COUNT
} botlab_path_phase_t;

typedef struct {
    botlab_path_follower_config_t cfg;
    const botlab_waypoint_t *path; /* caller-owned, n_waypoints long */
    uint32_t n_waypoints;
    /* run state, cleared by reset */
    botlab_path_status_t status;
    botlab_path_phase_t phase;
    uint32_t index;                 /* current target waypoint */
    bool started;                   /* the start P_s is known */
    float start_x_m, start_y_m;     /* P_s */
    float tail_m;                   /* sum_{k > index} |W_k - W_{k-1}| */
    float stop_tail_m;              /* turn-then-drive: after W_index up to the next stop */
    float last_x_m, last_y_m;       /* previous accepted estimate */
    float v_m_s, w_rad_s;           /* previous output (acceleration limits) */
} botlab_path_follower_t;

/* The table's defaults: the turn-then-drive slow preset. */
botlab_path_follower_config_t botlab_path_follower_default_config(void);
/* The maze presets: the defaults with `controller`, and for FAST the
 * report's fast limits (0.8 m/s, pi rad/s) with the accelerations,
 * lookahead and slow-downs that go with them (docs/path_follower.md).
 * An unknown controller or speed gives an all-zero config with controller
 * BOTLAB_PATH_CONTROLLER_COUNT (refused: MODE). */
botlab_path_follower_config_t botlab_path_follower_preset(botlab_path_controller_t controller,
                                                          botlab_path_speed_t speed);

/* Checks the table's rows in order, then the rules between fields, and
 * writes the refused field's path into *where (params.h; NULL allowed); a
 * NULL cfg is ERR_NULL, "cfg". */
botlab_status_t botlab_path_follower_validate(const botlab_path_follower_config_t *cfg,
                                              botlab_field_path_t *where);
/* Checks a path and names the refused part in *where (NULL allowed):
 * n < 1 (whatever the pointer) -> ERR_PATH, "path"; a non-finite value ->
 * ERR_PATH, "path[k].x_m" / ".y_m" / ".heading_rad"; a repeated waypoint ->
 * ERR_PATH, "path[k]" (k the second of the two); path == NULL with n >= 1
 * -> ERR_NULL, "path".  On success the path is "". */
botlab_status_t botlab_path_follower_validate_path(const botlab_waypoint_t *path, uint32_t n,
                                                   botlab_field_path_t *where);
/* Validates cfg and the path, keeps the pointer, and resets. */
botlab_status_t botlab_path_follower_init(botlab_path_follower_t *pf,
                                          const botlab_path_follower_config_t *cfg,
                                          const botlab_waypoint_t *path, uint32_t n);
/* Back to the start of the path: FOLLOWING, index 0, v = w = 0; the next
 * step's estimate becomes the start P_s. */
void botlab_path_follower_reset(botlab_path_follower_t *pf);
/* One control step. */
botlab_status_t botlab_path_follower_step(botlab_path_follower_t *pf, const botlab_pose_t *estimate,
                                          float dt_s, botlab_path_follower_output_t *out);
botlab_path_status_t botlab_path_follower_status(const botlab_path_follower_t *pf);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_PATH_FOLLOWER_H */
