/* Per-wheel motor calibration: the steady-state line from rim speed to duty.
 *
 *     duty = slope * rim_speed_m_s + intercept       (one line per direction)
 *
 *   rim_speed > 0: forward line  (intercept >= 0: the deadband to overcome)
 *   rim_speed < 0: reverse line  (intercept <= 0)
 *   rim_speed = 0: duty 0 exactly (no creeping at rest)
 *
 * Inverse (duty to the steady-state speed it produces):
 *   duty > forward.intercept:  speed = (duty - forward.intercept) / forward.slope
 *   duty < reverse.intercept:  speed = (duty - reverse.intercept) / reverse.slope
 *   otherwise (inside the deadband): speed 0
 *
 * Validation is the MBot firmware's boot check: slopes > 0, forward
 * intercept >= 0, reverse intercept <= 0 (BOTLAB_ERR_CALIBRATION), all finite
 * (BOTLAB_ERR_NONFINITE); the path names the line ("forward.slope").  duty() is not clipped to [-1, 1]: the drive does
 * that.  A non-finite argument maps to 0 (no motion).
 */
#ifndef BOTLAB_WHEEL_CALIBRATION_H
#define BOTLAB_WHEEL_CALIBRATION_H

#include "botlab/status.h"
#include "botlab/params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One direction's line (params.h).  The intercept's sign depends on the
 * direction: the wheel's validate checks it. */
#define BOTLAB_CALIBRATION_LINE_CONFIG_FIELDS(F, E, S) \
    F(float, slope, 1.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_CALIBRATION, "duty/(m/s)", \
      "duty per rim speed") \
    F(float, intercept, 0.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_CALIBRATION, "duty", \
      "duty at zero speed: the deadband to overcome (>= 0 forward, <= 0 reverse)")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_CALIBRATION_LINE_CONFIG_FIELDS)
} botlab_calibration_line_t;

/* Field table (params.h).  By hand in validate, after the table:
 * forward.intercept >= 0, reverse.intercept <= 0 (CALIBRATION). */
#define BOTLAB_WHEEL_CALIBRATION_CONFIG_FIELDS(F, E, S) \
    S(botlab_calibration_line_t, forward, calibration_line, "line for rim speed > 0") \
    S(botlab_calibration_line_t, reverse, calibration_line, "line for rim speed < 0")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_WHEEL_CALIBRATION_CONFIG_FIELDS)
} botlab_wheel_calibration_config_t;

typedef struct {
    botlab_wheel_calibration_config_t cfg;
} botlab_wheel_calibration_t;

/* The tables' defaults: slope 1 duty per m/s, no deadband, both ways. */
botlab_calibration_line_t botlab_calibration_line_default_config(void);
botlab_wheel_calibration_config_t botlab_wheel_calibration_default_config(void);
/* One line on its own: slope > 0, intercept finite ("slope", "intercept"). */
botlab_status_t botlab_calibration_line_validate(const botlab_calibration_line_t *cfg,
                                                 botlab_field_path_t *where);
/* The boot check above; path "forward.slope", ..., "" on success, "cfg"
 * for a NULL cfg. */
botlab_status_t botlab_wheel_calibration_validate(const botlab_wheel_calibration_config_t *cfg,
                                                  botlab_field_path_t *where);
botlab_status_t botlab_wheel_calibration_init(botlab_wheel_calibration_t *cal,
                                              const botlab_wheel_calibration_config_t *cfg);
/* Feed-forward duty for a rim speed (m/s). */
float botlab_wheel_calibration_duty(const botlab_wheel_calibration_t *cal, float rim_speed_m_s);
/* Steady-state rim speed (m/s) for a duty. */
float botlab_wheel_calibration_speed(const botlab_wheel_calibration_t *cal, float duty);
/* Largest forward and reverse speed reachable at |duty| = 1 (both >= 0). */
float botlab_wheel_calibration_max_forward_m_s(const botlab_wheel_calibration_t *cal);
float botlab_wheel_calibration_max_reverse_m_s(const botlab_wheel_calibration_t *cal);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_WHEEL_CALIBRATION_H */
