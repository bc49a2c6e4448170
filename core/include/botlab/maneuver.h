/* Maneuvers on the robot's own odometry: drive a distance, turn an angle.
 * A host program's law (the lab's legs, UMBmark's squares), stepped once per
 * control tick with the latest pose estimate; its output is the body
 * velocity for the frame controller.
 *
 * DRIVE (amount = distance d > 0, along the start heading h0 from P0):
 *     along     = (P - P0) . (cos h0, sin h0)    (an overshoot makes remaining < 0)
 *     remaining = d - along
 *     v = clamp(gain_per_s remaining, min(floor, top), top)
 *     w = heading_hold_gain_per_s wrap(h0 - heading)            (holds the heading)
 * TURN (amount = angle a != 0, counter-clockwise positive, s = sign(a)):
 *     remaining = s (a - (heading_unwrapped - h0))
 *     v = 0,  w = s clamp(gain_per_s remaining, min(floor, top), top)
 * Both end DONE when remaining < tolerance (v = w = 0 from then on); past
 * time_limit_s since the start they end TIMED_OUT (a blocked, stalled or
 * slipping robot: a fault), or GAVE_UP when give_up (an experiment that
 * expects an estimate may never arrive and checks how far it got).  The
 * proportional law cruises at top to within top / gain of the end, closes
 * exponentially, then creeps at the floor, so it never stalls short of the
 * tolerance on a robot that follows its command.
 *
 * Degenerate input: a non-finite pose or elapsed time leaves the state
 * unchanged and returns v = w = 0 with ERR_NONFINITE (the host keeps the
 * robot still for that tick); a step before start returns v = w = 0 and
 * ERR_RANGE.
 */
#ifndef BOTLAB_MANEUVER_H
#define BOTLAB_MANEUVER_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/status.h"
#include "botlab/params.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_MANEUVER_KIND_VALUES(V) \
    V(BOTLAB_MANEUVER_, DRIVE, 0, "drive straight ahead by amount metres") \
    V(BOTLAB_MANEUVER_, TURN, 1, "turn in place by amount radians, counter-clockwise positive")
typedef enum {
    BOTLAB_MANEUVER_KIND_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_MANEUVER_KIND_COUNT
} botlab_maneuver_kind_t;

#define BOTLAB_MANEUVER_STATUS_VALUES(V) \
    V(BOTLAB_MANEUVER_, RUNNING, 0, "on the way") \
    V(BOTLAB_MANEUVER_, DONE, 1, "within the tolerance: stopped, sticky until start") \
    V(BOTLAB_MANEUVER_, TIMED_OUT, 2, "past time_limit_s: stopped, a fault") \
    V(BOTLAB_MANEUVER_, GAVE_UP, 3, "past time_limit_s with give_up: stopped, check how far it got")
typedef enum {
    BOTLAB_MANEUVER_STATUS_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_MANEUVER_STATUS_COUNT
} botlab_maneuver_status_t;

/* Field table (params.h).  By hand in validate, after the table: amount
 * non-zero, and > 0 for DRIVE (RANGE, amount). */
#define BOTLAB_MANEUVER_CONFIG_FIELDS(F, E, S) \
    E(botlab_maneuver_kind_t, kind, BOTLAB_MANEUVER_DRIVE, BOTLAB_MANEUVER_KIND_COUNT, "drive or turn") \
    F(float, amount, 1.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE, "m or rad", \
      "distance (> 0) or angle (non-zero, CCW positive)") \
    F(float, top, 0.25f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_LIMITS, "m/s or rad/s", \
      "speed limit of the leg") \
    F(float, floor, 0.03f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_LIMITS, "m/s or rad/s", \
      "creeping speed near the end (capped at top)") \
    F(float, gain_per_s, 2.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_GAIN, "1/s", \
      "speed per unit remaining") \
    F(float, heading_hold_gain_per_s, 2.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "1/s", \
      "DRIVE: turn rate per radian off the start heading") \
    F(float, tolerance, 0.002f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "m or rad", \
      "done when less than this remains") \
    F(float, time_limit_s, 10.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "s", \
      "longest the leg may take") \
    F(bool, give_up, false, false, true, BOTLAB_BOUNDS_ANY, BOTLAB_OK, "", \
      "past the limit: GAVE_UP (a result) rather than TIMED_OUT (a fault)")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_MANEUVER_CONFIG_FIELDS)
} botlab_maneuver_config_t;

typedef struct {
    float vx_m_s, wz_rad_s;
    botlab_maneuver_status_t status;
    float progress; /* along (m) or turned (rad, signed) since the start */
} botlab_maneuver_output_t;

typedef struct {
    botlab_maneuver_config_t cfg;
    bool started;
    float x0_m, y0_m, heading0_rad; /* the start pose (heading unwrapped) */
    float cos0, sin0;
    botlab_maneuver_status_t status;
    float progress;
} botlab_maneuver_t;

botlab_maneuver_config_t botlab_maneuver_default_config(void);
/* "kind", "amount", ... or "cfg"; "" on success.  init leaves *m untouched on error. */
botlab_status_t botlab_maneuver_validate(const botlab_maneuver_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_maneuver_init(botlab_maneuver_t *m, const botlab_maneuver_config_t *cfg);
/* The leg starts from this pose (heading unwrapped): RUNNING.  Non-finite: ERR_NONFINITE, not started. */
botlab_status_t botlab_maneuver_start(botlab_maneuver_t *m, float x_m, float y_m, float heading_unwrapped_rad);
/* One tick: the pose now and the time since the start. */
botlab_status_t botlab_maneuver_step(botlab_maneuver_t *m, float x_m, float y_m, float heading_unwrapped_rad,
                                     float elapsed_s, botlab_maneuver_output_t *out);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_MANEUVER_H */
