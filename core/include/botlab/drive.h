/* The robot-side drive controller: from a command to two wheel duties.
 *
 * Modes (per command): the mode table k_modes of drive.c, one row per mode
 * (its columns are the row's fields; "-" = false / none):
 *
 *   mode            takes_duties  frame_loops  frame_feedforward  wheel_loops  wheel_feedforward
 *   PWM             yes           -            -                  -            -
 *   OPEN_LOOP       -             -            -                  -            always
 *   WHEEL_PID       -             -            -                  yes          cfg.wheel_feedforward
 *   FRAME_SIMPLE    -             yes          -                  yes          -
 *   FRAME_ADVANCED  -             yes          yes                yes          always
 *
 *   PWM             duty_left/right passed through (clamped to [-1, 1]).
 *   OPEN_LOOP       wheel set-points -> calibration feed-forward only:
 *                       duty = cal(speed_sp)
 *   WHEEL_PID       duty = [cal(speed_sp) if wheel_feedforward] + PID_w(speed_sp - speed)
 *   FRAME_SIMPLE    ("Botlab: Motion and Odometry", Fig. 9) frame PIDs feed the wheel PIDs, no feed-forward:
 *                       v_cmd = PID_v(v_sp - v),  w_cmd = PID_w(w_sp - w)
 *                       wheel set-points = IK(v_cmd, w_cmd); duty = PID_wheel(...)
 *   FRAME_ADVANCED  (report Fig. 10) the same plus feed-forward at both levels
 *                   and integral saturation (the latter is in its gains,
 *                   BOTLAB_GAINS_FRAME_ADVANCED, not in the mode):
 *                       v_cmd = v_sp + PID_v(v_sp - v),  w_cmd = w_sp + PID_w(w_sp - w)
 *                       duty  = cal(speed_sp) + PID_wheel(speed_sp - speed)
 *                   (the heading hold below adds to w_cmd in both frame modes)
 *   Without frame loops the wheel set-points are IK(v_sp, w_sp); without
 *   wheel loops the duty is the feed-forward alone.
 *
 * Heading hold (both frame modes, when gains.heading.kp and .error_limit_rad
 * are > 0; every report preset has it off, the HEADING_HOLD preset on): the
 * commanded heading is the integral of the shaped w set-point, the measured
 * one the integral of the measured yaw rate r: the one given to
 * botlab_drive_step_yaw_rate when finite (the firmware gives the gyro's,
 * bias removed, while the IMU monitor trusts it: firmware.h), else the body
 * rate w of the wheel speeds (forward kinematics).  Why the gyro: a wheel
 * whose true radius is not the nominal one makes the wheels' rate lie (a
 * 0.5 % radius error is 1.8 deg per metre), the gyro's does not.  Only the
 * difference of the two headings is kept, so no large angle loses float
 * precision.  Each tick, with L = error_limit_rad, J =
 * integral_limit_rad_s:
 *     e_k = clamp(e_{k-1} + (w_sp - r) dt_s, -L, L)
 *     I_k = clamp(I_{k-1} + ki e_k dt_s, -J, J)
 *     w_cmd = [w_sp] + PID_w(w_sp - w) + kp e_k + I_k
 * The correction kp e + I enters the turn PID as feed-forward, inside its
 * output limits (below).  Anti-windup: e and I are clamped, so the reference
 * never runs further ahead than L (a saturated wheel drags it along) and the
 * correction is at most kp L + J.  The shaping (acceleration limits,
 * curvature-preserving saturation) acts on w_sp before, unchanged.  Reset
 * with the PIDs: a mode switch, the stop rule, the timeout, a refused
 * command, a non-finite speed, botlab_drive_reset.
 * Why: the turn loop's P alone (the report's Kp 0.26, no Ki) leaves a
 * feed-forward error's yaw rate divided by 1.26, and the error in heading
 * grows without bound; the wheel integrals (Ki 0.4 duty per m s, band
 * 0.05 m/s, limit 0.2) remove a wheel's error at about
 * Ki / (slope + Kp) = 0.4 / 2.7 per second, a 7 s time constant, by which
 * time the robot has turned by degrees (docs/core.md, "Heading hold").
 *
 * Turn priority (gains.heading.turn_priority, any velocity mode): the wheel
 * loops' outputs are limited to +-2 instead of +-1, and then, with dL, dR
 * the two duties and hi, lo the larger and the smaller:
 *     hi > 1 (and hi - lo < 2):   dL -= hi - 1,  dR -= hi - 1
 *     lo < -1 (and hi - lo < 2):  dL += -1 - lo, dR += -1 - lo
 *     hi - lo >= 2:               dL, dR -= (hi + lo) / 2, then clamped
 * so dR - dL, the turn, is kept and forward speed given up.  Why: a step that
 * asks more than the motors give (0.5 m/s on sand) saturates both duties at 1
 * and, clamped one by one, no loop can steer while the wheels slip
 * differently.  Without it each duty is clamped to [-1, 1] alone.
 *
 * Adding a drive mode: one row in BOTLAB_DRIVE_MODE_VALUES below (the next
 * value, before the count) and one row in k_modes (drive.c, indexed by the
 * enum; a static assertion there fails when the rows and the enum differ in
 * number), and a line in the table above.  The mode is then accepted by
 * botlab_drive_command and bound to Python as DriveMode.<NAME>.
 *
 * Set-points: PWM takes duties; OPEN_LOOP and WHEEL_PID take either wheel
 * speeds or a body velocity (vx, wz) through inverse kinematics; the frame
 * modes take a body velocity.  Wheel set-points (kind WHEELS, any velocity
 * mode) are turned into a body velocity by forward kinematics, shaped like
 * any body set-point, and turned back by inverse kinematics, so acceleration
 * limits and saturation apply to every velocity command.
 *
 * Every loop is a botlab_pid (derivative on measurement, D low-pass at
 * d_cutoff_hz, integral clamped to +-integral_limit; CLAMP anti-windup, or
 * BACK_CALCULATION with Tt = tracking_time_s when that is > 0, the value
 * `botlab tune` chooses by rule):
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
 *
 * Configuration: the field tables below (params.h) hold every default, range
 * and doc.  By hand in botlab_drive_validate, after the table: each loop's
 * d_cutoff_hz below 1 / (2 dt_s) (NYQUIST, "gains.turn.d_cutoff_hz"), and
 * the frame loops' limits 2 m and 4 m / b finite in float (m the resolved
 * max wheel speed): RANGE on "max_wheel_speed_m_s", then on "wheel_base_m".
 */
#ifndef BOTLAB_DRIVE_H
#define BOTLAB_DRIVE_H

#include <stdbool.h>
#include "botlab/params.h"
#include "botlab/period.h"
#include "botlab/geometry.h"
#include "botlab/status.h"
#include "botlab/pid.h"
#include "botlab/wheel_calibration.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_DRIVE_MODE_VALUES(V) \
    V(BOTLAB_DRIVE_, PWM, 0, "duty_left/right passed through, clamped to [-1, 1]") \
    V(BOTLAB_DRIVE_, OPEN_LOOP, 1, "calibration feed-forward only: duty = cal(speed set-point)") \
    V(BOTLAB_DRIVE_, WHEEL_PID, 2, "wheel PIDs, plus the calibration feed-forward if wheel_feedforward") \
    V(BOTLAB_DRIVE_, FRAME_SIMPLE, 3, "frame PIDs feed the wheel PIDs, no feed-forward (report Fig. 9)") \
    V(BOTLAB_DRIVE_, FRAME_ADVANCED, 4, "frame and wheel PIDs with feed-forward at both levels (report Fig. 10)")
typedef enum {
    BOTLAB_DRIVE_MODE_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_DRIVE_MODE_COUNT
} botlab_drive_mode_t;

#define BOTLAB_SETPOINT_KIND_VALUES(V) \
    V(BOTLAB_SETPOINT_, BODY, 0, "a body velocity: vx_m_s, wz_rad_s") \
    V(BOTLAB_SETPOINT_, WHEELS, 1, "two rim speeds: left_m_s, right_m_s")
typedef enum {
    BOTLAB_SETPOINT_KIND_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_SETPOINT_KIND_COUNT
} botlab_setpoint_kind_t;

/* A command is not a config (botlab_drive_command checks it, refusing a
 * non-finite value before an unknown mode); its table gives the binding. */
#define BOTLAB_DRIVE_COMMAND_FIELDS(F, E, S) \
    E(botlab_drive_mode_t, mode, BOTLAB_DRIVE_PWM, BOTLAB_DRIVE_MODE_COUNT, "how the command is followed") \
    E(botlab_setpoint_kind_t, kind, BOTLAB_SETPOINT_BODY, BOTLAB_SETPOINT_KIND_COUNT, \
      "velocity modes: which set-point is given") \
    F(float, vx_m_s, 0.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NONFINITE, "m/s", \
      "body set-point, forward speed") \
    F(float, wz_rad_s, 0.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NONFINITE, "rad/s", \
      "body set-point, yaw rate") \
    F(float, left_m_s, 0.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NONFINITE, "m/s", \
      "wheel set-point, left rim speed") \
    F(float, right_m_s, 0.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NONFINITE, "m/s", \
      "wheel set-point, right rim speed") \
    F(float, duty_left, 0.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NONFINITE, "", \
      "PWM mode: left duty, clamped to [-1, 1]") \
    F(float, duty_right, 0.0f, 0.0f, 0.0f, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NONFINITE, "", \
      "PWM mode: right duty, clamped to [-1, 1]")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_DRIVE_COMMAND_FIELDS)
} botlab_drive_command_t;

/* Gains of one loop, in the loop's units (wheels: duty per m/s; forward:
 * m/s per m/s; turn: rad/s per rad/s).  By hand in botlab_drive_validate:
 * d_cutoff_hz below 1 / (2 dt_s), NYQUIST (the period is the drive's). */
#define BOTLAB_DRIVE_LOOP_GAINS_FIELDS(F, E, S) \
    F(float, kp, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "output/error", \
      "proportional gain") \
    F(float, ki, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "output/(error s)", \
      "integral gain") \
    F(float, kd, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "output s/error", \
      "derivative gain") \
    F(float, d_cutoff_hz, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NYQUIST, "Hz", \
      "derivative low-pass cutoff, below 1 / (2 dt_s); 0 = unfiltered") \
    F(float, integral_limit, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_LIMITS, "output", \
      "the integral term is clamped to [-integral_limit, +integral_limit]") \
    F(float, integral_band, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "error", \
      "integrate only while |error| <= band (pid.h); 0 = always") \
    F(float, tracking_time_s, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "s", \
      "back-calculation anti-windup with this tracking time Tt (pid.h); 0 = CLAMP anti-windup")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_DRIVE_LOOP_GAINS_FIELDS)
} botlab_drive_loop_gains_t;

/* The frame modes' heading hold (header comment, "Heading hold"): the turn
 * command gains kp rad/s per rad of heading error and ki rad/s per rad s of
 * its integral, the error clamped to +-error_limit_rad, the integral term to
 * +-integral_limit_rad_s.  kp or error_limit_rad 0 switches it off.  By hand
 * in botlab_drive_heading_gains_validate: kp * error_limit_rad, the largest
 * proportional correction, a finite float (RANGE, "kp"). */
#define BOTLAB_DRIVE_HEADING_GAINS_FIELDS(F, E, S) \
    F(float, kp, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "1/s", \
      "turn command per heading error (rad/s per rad); 0 = no heading hold") \
    F(float, ki, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_GAIN, "1/s^2", \
      "turn command per integral of the heading error (rad/s per rad s)") \
    F(float, error_limit_rad, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_LIMITS, "rad", \
      "the heading error is clamped to +-this (anti-windup); 0 = no heading hold") \
    F(float, integral_limit_rad_s, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_LIMITS, "rad/s", \
      "the integral term is clamped to +-this (anti-windup)") \
    F(bool, turn_priority, false, false, true, BOTLAB_BOUNDS_ANY, BOTLAB_OK, "", \
      "a duty beyond +-1 shifts both duties, keeping their difference (speed is given up, not the turn)")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_DRIVE_HEADING_GAINS_FIELDS)
} botlab_drive_heading_gains_t;

#define BOTLAB_DRIVE_GAINS_FIELDS(F, E, S) \
    S(botlab_drive_loop_gains_t, left_wheel, drive_loop_gains, "left wheel loop: duty per m/s") \
    S(botlab_drive_loop_gains_t, right_wheel, drive_loop_gains, "right wheel loop: duty per m/s") \
    S(botlab_drive_loop_gains_t, forward, drive_loop_gains, "forward frame loop: m/s per m/s") \
    S(botlab_drive_loop_gains_t, turn, drive_loop_gains, "turn frame loop: rad/s per rad/s") \
    S(botlab_drive_heading_gains_t, heading, drive_heading_gains, \
      "frame modes' heading hold: rad/s per rad, error clamp (all 0 = off)")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_DRIVE_GAINS_FIELDS)
} botlab_drive_gains_t;

#define BOTLAB_GAINS_PRESET_VALUES(V) \
    V(BOTLAB_GAINS_, WHEEL_PID, 0, "report table 1") \
    V(BOTLAB_GAINS_, FRAME_SIMPLE, 1, "report table 3") \
    V(BOTLAB_GAINS_, FRAME_ADVANCED, 2, "report table 4, with integral saturation") \
    V(BOTLAB_GAINS_, HEADING_HOLD, 3, "table 4 with faster wheel integrals and the heading hold (the profiles' default: docs/core.md)")
typedef enum {
    BOTLAB_GAINS_PRESET_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_GAINS_PRESET_COUNT
} botlab_gains_preset_t;

/* dt_s is the control period's row (period.h); wheel_base_m is the
 * geometry's row (geometry.h); the default calibrations are
 * wheel_calibration's. */
#define BOTLAB_DRIVE_CONFIG_FIELDS(F, E, S) \
    BOTLAB_CONTROL_PERIOD_FIELDS(F, E, S) \
    BOTLAB_GEOMETRY_BODY_FIELDS(F, E, S) \
    S(botlab_wheel_calibration_config_t, left_calibration, wheel_calibration, \
      "left wheel's duty lines (feed-forward, max speed)") \
    S(botlab_wheel_calibration_config_t, right_calibration, wheel_calibration, \
      "right wheel's duty lines (feed-forward, max speed)") \
    S(botlab_drive_gains_t, gains, drive_gains, "the four loops' gains") \
    F(bool, wheel_feedforward, true, false, true, BOTLAB_BOUNDS_ANY, BOTLAB_OK, "", \
      "WHEEL_PID: add the calibration feed-forward to the wheel PIDs") \
    F(float, max_accel_m_s2, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "m/s^2", \
      "forward acceleration limit of the body set-point; 0 = unlimited", \
      BOTLAB_PROFILE_KEY(control, BOTLAB_BOUNDS_CLOSED, 0.0, 50.0, "")) \
    F(float, max_angular_accel_rad_s2, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, \
      "rad/s^2", "angular acceleration limit of the body set-point; 0 = unlimited", \
      BOTLAB_PROFILE_KEY(control, BOTLAB_BOUNDS_CLOSED, 0.0, 500.0, "")) \
    F(float, max_wheel_speed_m_s, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "m/s", \
      "saturation of the wheel set-points; 0 = from the calibrations at |duty| = 1") \
    F(float, command_timeout_s, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "s", \
      "duty 0 once the command is older; 0 = never", \
      BOTLAB_PROFILE_KEY_DEFAULT(control, 1.0, BOTLAB_BOUNDS_CLOSED, 0.0, 60.0, \
                                 "a command older than this zeroes the motors (0 = never; 1 s as the MBot firmware)"))

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_DRIVE_CONFIG_FIELDS)
} botlab_drive_config_t;

typedef struct {
    float duty_left, duty_right;
    float setpoint_left_m_s, setpoint_right_m_s; /* wheel set-points used this tick */
    float v_m_s, w_rad_s;                        /* measured body velocity (FK) */
    float v_target_m_s, w_target_rad_s;          /* body set-point after shaping */
    float heading_error_rad;                     /* the heading hold's error after this tick */
    bool heading_from_gyro;                      /* the hold integrated the given yaw rate this tick */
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
    float heading_error_rad;            /* commanded minus measured heading, clamped */
    float heading_integral_rad_s;       /* the heading hold's integral term, clamped */
    botlab_drive_output_t last;
} botlab_drive_t;

/* The report's gain tables (unused loops all zero, the heading hold off; an
 * unknown preset gives all zero), and HEADING_HOLD: FRAME_ADVANCED with the
 * wheels' Ki 4.0 (ten times the report's) and the heading hold kp 5 /s,
 * ki 20 /s^2, error limit 0.1 rad, integral limit 1 rad/s, chosen by
 * measurement (docs/core.md, "Heading hold").  Integral limits, which the report does not give: WHEEL_PID
 * wheels 1 (the integral may have to carry the whole duty without the
 * feed-forward); FRAME_SIMPLE 10 everywhere (the report's simple controller
 * has no integral saturation: a limit that is never reached); FRAME_ADVANCED
 * wheels 0.2 duty, forward 0.1 m/s, turn 0.5 rad/s (its integral saturation:
 * the feed-forward carries the command, the integral only the model error). */
botlab_drive_gains_t botlab_drive_preset_gains(botlab_gains_preset_t preset);

/* The tables' defaults (all gains 0: use a preset to drive). */
botlab_drive_loop_gains_t botlab_drive_loop_gains_default_config(void);
botlab_drive_heading_gains_t botlab_drive_heading_gains_default_config(void);
botlab_drive_gains_t botlab_drive_gains_default_config(void);
botlab_drive_config_t botlab_drive_default_config(void);

/* Check the tables' rows in order, then the rules by hand (header comment),
 * and write the first refused field's path into *where (params.h; NULL
 * allowed): "dt_s", "left_calibration.forward.slope", "gains.left_wheel.kp",
 * "gains.turn.d_cutoff_hz", "max_wheel_speed_m_s", ...; a NULL cfg is
 * "cfg".  The loops' own validate cannot check d_cutoff_hz against a period
 * it does not hold: botlab_drive_validate does. */
botlab_status_t botlab_drive_loop_gains_validate(const botlab_drive_loop_gains_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_drive_heading_gains_validate(const botlab_drive_heading_gains_t *cfg,
                                                    botlab_field_path_t *where);
botlab_status_t botlab_drive_gains_validate(const botlab_drive_gains_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_drive_validate(const botlab_drive_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_drive_init(botlab_drive_t *drive, const botlab_drive_config_t *cfg);
/* Clears PIDs, shaping and the command (duty 0 until the next command). */
void botlab_drive_reset(botlab_drive_t *drive);
/* Accepts a new command and restarts its age. */
botlab_status_t botlab_drive_command(botlab_drive_t *drive, const botlab_drive_command_t *cmd);
/* One control tick from measured rim speeds (m/s): the heading hold
 * integrates the wheels' yaw rate (botlab_drive_step_yaw_rate with NaN). */
botlab_status_t botlab_drive_step(botlab_drive_t *drive, float speed_left_m_s, float speed_right_m_s,
                                  botlab_drive_output_t *out);
/* The same with a measured yaw rate (rad/s, CCW positive: a bias-corrected
 * gyro) for the heading hold; a non-finite one (NaN = none) is no fault: the
 * hold falls back to the wheels' rate (header, "Heading hold"). */
botlab_status_t botlab_drive_step_yaw_rate(botlab_drive_t *drive, float speed_left_m_s, float speed_right_m_s,
                                           float yaw_rate_rad_s, botlab_drive_output_t *out);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_DRIVE_H */
