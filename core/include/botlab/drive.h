/* The robot-side drive controller: from a command to two wheel duties.
 *
 * Modes (per command):
 *   PWM             duty_left/right passed through (clamped to [-1, 1]).
 *   OPEN_LOOP       wheel set-points -> calibration feed-forward only:
 *                       duty = cal(speed_sp)
 *   WHEEL_PID       duty = [cal(speed_sp) if wheel_feedforward] + PID_w(speed_sp - speed)
 *   FRAME_SIMPLE    (report Fig. 9) frame PIDs feed the wheel PIDs, no feed-forward:
 *                       v_cmd = PID_v(v_sp - v),  w_cmd = PID_w(w_sp - w)
 *                       wheel set-points = IK(v_cmd, w_cmd); duty = PID_wheel(...)
 *   FRAME_ADVANCED  (report Fig. 10) the same plus feed-forward at both levels
 *                   and integral saturation:
 *                       v_cmd = v_sp + PID_v(v_sp - v),  w_cmd = w_sp + PID_w(w_sp - w)
 *                       duty  = cal(speed_sp) + PID_wheel(speed_sp - speed)
 *
 * Set-points: PWM takes duties; OPEN_LOOP and WHEEL_PID take either wheel
 * speeds or a body velocity (vx, wz) through inverse kinematics; the frame
 * modes take a body velocity.  Wheel set-points (kind WHEELS, any velocity
 * mode) are turned into a body velocity by forward kinematics, shaped like
 * any body set-point, and turned back by inverse kinematics, so acceleration
 * limits and saturation apply to every velocity command.
 *
 * Every loop is a botlab_pid (CLAMP anti-windup, derivative on measurement,
 * D low-pass at d_cutoff_hz, integral clamped to +-integral_limit):
 *   wheel loops   output duty, limits [-1, 1] (feed-forward included);
 *   forward loop  output m/s,   limits +-2 max_wheel_speed;
 *   turn loop     output rad/s, limits +-4 max_wheel_speed / wheel_base.
 * The frame limits are twice the reachable range (|v| <= m, |w| <= 2 m / b):
 * wide enough for a correction to take the command from one end of the
 * range to the other, and no wider, so a saturated wheel cannot make the
 * frame loop's output run away.
 *
 * Inverse kinematics (nominal geometry):
 *     speed_left = v - w b / 2,   speed_right = v + w b / 2
 * Forward kinematics of the measured wheel speeds:
 *     v = (sR + sL) / 2,          w = (sR - sL) / b
 *
 * Body velocity shaping, each tick, in this order:
 *   1. acceleration limits: v moves towards the target by at most
 *      max_accel_m_s2 dt_s, w by at most max_angular_accel_rad_s2 dt_s
 *      (0 = unlimited);
 *   2. curvature-preserving saturation: if IK asks a wheel for more than it
 *      can reach (max_wheel_speed_m_s; 0 = derived from the calibration at
 *      |duty| = 1, the smallest of the four), v and w are scaled by the same
 *      factor, so the path's curvature w / v is kept:
 *          k = m / max(|v - w b/2|, |v + w b/2|)  when that max exceeds m.
 *   The target is also scaled before step 1, so the ramp aims at a reachable
 *   point and ends on exactly the target's curvature (v and w ramp
 *   independently, so step 2 is still needed on the way).  The shaped state
 *   (v_shaped_m_s, w_shaped_rad_s) is the result of step 2: the ramp never
 *   runs ahead of what the wheels can do.  While no velocity loop runs (no
 *   command, timed out, PWM mode) the shaped state follows the measured body
 *   velocity, so a new velocity command ramps from where the robot is.
 *
 * Stop: in a velocity mode, once the shaped body set-point is exactly zero
 * (v = w = 0, after the acceleration ramp), the duties are 0 and the PIDs
 * reset: the motors are released and the robot rolls to rest, instead of
 * the loops chattering on encoder quantisation (any tiny set-point would get
 * the whole deadband as feed-forward).
 *
 * Command timeout: each step ages the command by dt_s; once it is older than
 * command_timeout_s (0 disables) the duty is 0 on that very tick and the PIDs
 * are reset, until a new command arrives.  The age is incremented before the
 * check, so the k-th step after a command sees age k dt_s and the first
 * zero-duty step is the first k with k dt_s > command_timeout_s.
 * Before the first command (and after reset or a refused command) the duty
 * is 0.  A command whose mode differs from the current one resets the PIDs:
 * no integral or derivative history crosses a mode switch.
 *
 * Degenerate input (never reaches the motors):
 *   - a command with a non-finite value (any of its six floats, or wheel
 *     set-points whose forward kinematics overflow) is refused
 *     (BOTLAB_ERR_NONFINITE) and acts as a stop: set-points 0, duty 0, PIDs
 *     reset; an unknown mode or set-point kind likewise (BOTLAB_ERR_MODE);
 *   - a non-finite measured wheel speed (in any mode, PWM included): duty 0
 *     on that tick, PIDs reset, BOTLAB_ERR_NONFINITE returned; the output's
 *     v_m_s and w_rad_s are 0 then;
 *   - duties are always finite and within [-1, 1].
 */
#ifndef BOTLAB_DRIVE_H
#define BOTLAB_DRIVE_H

#include <stdbool.h>
#include "botlab/status.h"
#include "botlab/pid.h"
#include "botlab/wheel_calibration.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    BOTLAB_DRIVE_PWM = 0,
    BOTLAB_DRIVE_OPEN_LOOP = 1,
    BOTLAB_DRIVE_WHEEL_PID = 2,
    BOTLAB_DRIVE_FRAME_SIMPLE = 3,
    BOTLAB_DRIVE_FRAME_ADVANCED = 4,
    BOTLAB_DRIVE_MODE_COUNT = 5
} botlab_drive_mode_t;

typedef enum {
    BOTLAB_SETPOINT_BODY = 0,  /* vx_m_s, wz_rad_s */
    BOTLAB_SETPOINT_WHEELS = 1 /* left_m_s, right_m_s (rim speeds) */
} botlab_setpoint_kind_t;

typedef struct {
    botlab_drive_mode_t mode;
    botlab_setpoint_kind_t kind;
    float vx_m_s, wz_rad_s;       /* body set-point */
    float left_m_s, right_m_s;    /* wheel set-points */
    float duty_left, duty_right;  /* PWM mode */
} botlab_drive_command_t;

/* Gains of one loop; the integral limit clamps the integral term to
 * [-integral_limit, +integral_limit] in the loop's output units. */
typedef struct {
    float kp, ki, kd;
    float d_cutoff_hz;     /* 0 = unfiltered */
    float integral_limit;  /* >= 0 */
    float integral_band;   /* >= 0: integrate only while |error| <= band (pid.h); 0 = always */
} botlab_drive_loop_gains_t;

typedef struct {
    botlab_drive_loop_gains_t left_wheel, right_wheel; /* duty per m/s */
    botlab_drive_loop_gains_t forward;                 /* m/s per m/s */
    botlab_drive_loop_gains_t turn;                    /* rad/s per rad/s */
} botlab_drive_gains_t;

typedef enum {
    BOTLAB_GAINS_WHEEL_PID = 0,      /* report table 1 */
    BOTLAB_GAINS_FRAME_SIMPLE = 1,   /* report table 3 */
    BOTLAB_GAINS_FRAME_ADVANCED = 2, /* report table 4 */
    BOTLAB_GAINS_PRESET_COUNT = 3
} botlab_gains_preset_t;

typedef struct {
    float dt_s;                    /* nominal control period, > 0 */
    float wheel_base_m;            /* nominal, > 0 */
    botlab_wheel_calibration_config_t left_calibration, right_calibration;
    botlab_drive_gains_t gains;
    bool wheel_feedforward;        /* WHEEL_PID: add calibration feed-forward */
    float max_accel_m_s2;          /* >= 0, 0 = unlimited */
    float max_angular_accel_rad_s2;/* >= 0, 0 = unlimited */
    float max_wheel_speed_m_s;     /* >= 0, 0 = from calibration */
    float command_timeout_s;       /* >= 0, 0 = never */
} botlab_drive_config_t;

typedef struct {
    float duty_left, duty_right;
    float setpoint_left_m_s, setpoint_right_m_s; /* wheel set-points used this tick */
    float v_m_s, w_rad_s;                        /* measured body velocity (FK) */
    float v_target_m_s, w_target_rad_s;          /* body set-point after shaping */
    bool timed_out;
} botlab_drive_output_t;

typedef struct {
    botlab_drive_config_t cfg;
    botlab_wheel_calibration_t left_cal, right_cal;
    botlab_pid_t left_pid, right_pid, forward_pid, turn_pid;
    float max_wheel_speed_m_s; /* resolved at init */
    botlab_drive_command_t command;
    float command_age_s;
    bool has_command;
    float v_shaped_m_s, w_shaped_rad_s; /* acceleration-limited body set-point */
    botlab_drive_output_t last;
} botlab_drive_t;

/* The report's gain tables (unused loops all zero; an unknown preset gives
 * all zero).  Integral limits, which the report does not give: WHEEL_PID
 * wheels 1 (the integral may have to carry the whole duty without the
 * feed-forward); FRAME_SIMPLE 10 everywhere (the report's simple controller
 * has no integral saturation: a limit that is never reached); FRAME_ADVANCED
 * wheels 0.2 duty, forward 0.1 m/s, turn 0.5 rad/s (its integral saturation:
 * the feed-forward carries the command, the integral only the model error). */
botlab_drive_gains_t botlab_drive_preset_gains(botlab_gains_preset_t preset);

/* Checks cfg; on error *field (if field != NULL) names the field as a path:
 * "dt_s" (PERIOD), "wheel_base_m" (BASE), "left_calibration.forward.slope"
 * (CALIBRATION, the wheel_calibration rules), "gains.left_wheel.kp" (GAIN),
 * "gains.turn.d_cutoff_hz" (NYQUIST: must be below 1 / (2 dt_s)),
 * "gains.forward.integral_limit" (LIMITS when negative), "max_accel_m_s2",
 * "max_angular_accel_rad_s2", "max_wheel_speed_m_s", "command_timeout_s"
 * (RANGE when negative); "max_wheel_speed_m_s" and "wheel_base_m" (RANGE)
 * also when the frame loops' limits 2 m and 4 m / b overflow float (m the
 * resolved max wheel speed); any non-finite value: NONFINITE with its name. */
botlab_status_t botlab_drive_validate(const botlab_drive_config_t *cfg, const char **field);
botlab_status_t botlab_drive_init(botlab_drive_t *drive, const botlab_drive_config_t *cfg);
/* Clears PIDs, shaping and the command (duty 0 until the next command). */
void botlab_drive_reset(botlab_drive_t *drive);
/* Accepts a new command and restarts its age. */
botlab_status_t botlab_drive_command(botlab_drive_t *drive, const botlab_drive_command_t *cmd);
/* One control tick from measured rim speeds (m/s). */
botlab_status_t botlab_drive_step(botlab_drive_t *drive, float speed_left_m_s, float speed_right_m_s,
                                  botlab_drive_output_t *out);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_DRIVE_H */
