/* The drive controller (see drive.h): validation from the field tables,
 * and one control step driven by the table of modes. */
#include "botlab/drive.h"
#include "botlab/lowpass.h"
#include "internal.h"

#include <math.h>
#include <stddef.h>

/* ---------------------------------------------------------------- presets */

static botlab_drive_loop_gains_t loop_gains(float kp, float ki, float kd, float d_cutoff_hz,
                                            float integral_limit, float integral_band)
{
    botlab_drive_loop_gains_t g;
    g.integral_band = integral_band;
    g.kp = kp;
    g.ki = ki;
    g.kd = kd;
    g.d_cutoff_hz = d_cutoff_hz;
    g.integral_limit = integral_limit;
    g.tracking_time_s = 0.0f; /* the report's loops: CLAMP anti-windup */
    return g;
}

botlab_drive_gains_t botlab_drive_preset_gains(botlab_gains_preset_t preset)
{
    botlab_drive_gains_t g;
    const botlab_drive_loop_gains_t zero = loop_gains(0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f);
    g.left_wheel = zero;
    g.right_wheel = zero;
    g.forward = zero;
    g.turn = zero;
    g.heading = botlab_drive_heading_gains_default_config(); /* every report preset: no heading hold */
    switch (preset) {
    case BOTLAB_GAINS_WHEEL_PID:
        /* Table 1.  The wheel integral may have to supply the whole duty
         * when the feed-forward is off (wheel_feedforward = false), so its
         * limit is the full duty range.  The frame loops are unused. */
        g.left_wheel = loop_gains(1.2f, 0.4f, 0.001f, 20.0f, 1.0f, 0.0f);
        g.right_wheel = g.left_wheel;
        break;
    case BOTLAB_GAINS_FRAME_SIMPLE:
        /* Table 3.  The "simple" controller of the report has no integral
         * saturation: a limit of 10 (duty, m/s, rad/s) is never reached in
         * practice, so the integrals wind up freely as they did on the robot
         * (the overshoot the report complains about). */
        g.left_wheel = loop_gains(1.8f, 0.4f, 0.001f, 20.0f, 10.0f, 0.0f);
        g.right_wheel = g.left_wheel;
        g.forward = loop_gains(0.9f, 0.05f, 0.0f, 20.0f, 10.0f, 0.0f);
        g.turn = loop_gains(0.3f, 0.0f, 0.0f, 20.0f, 10.0f, 0.0f);
        break;
    case BOTLAB_GAINS_FRAME_ADVANCED:
        /* Table 4, with the report's "integral saturation": the feed-forward
         * carries the bulk of the command, so the integrals only correct the
         * model error and are kept tight (0.2 duty, 0.1 m/s, 0.5 rad/s), and
         * they integrate only near the set-point (bands of 0.05 m/s and
         * 0.2 rad/s): charged during a step's rise, Ki 0.4 would take ~8 s
         * to unwind the ~1 % overshoot it leaves (measured in the sim). */
        g.left_wheel = loop_gains(1.2f, 0.4f, 0.001f, 20.0f, 0.2f, 0.05f);
        g.right_wheel = g.left_wheel;
        g.forward = loop_gains(1.1f, 0.05f, 0.0f, 20.0f, 0.1f, 0.05f);
        g.turn = loop_gains(0.26f, 0.0f, 0.0f, 20.0f, 0.5f, 0.2f);
        break;
    case BOTLAB_GAINS_HEADING_HOLD:
        /* Table 4's structure with wheel integrals forty times faster (Ki 16:
         * a steady error below 0.5 % within 0.5 s; the band stays 0.05 m/s,
         * a wider one charges the integral in the rise: 2.8 % overshoot at
         * 0.1 m/s, measured), the heading
         * hold at kp 20 /s, ki 100 /s^2 (e'' + kp e' + ki e = 0: critically
         * damped at 10 rad/s) and turn priority, the best of the sweep of
         * tools/drive_straight_sweep.py (docs/core.md, "Heading hold").  Not
         * yet the profiles' default: it does not meet every target of issue
         * 20 (docs/core.md says which). */
        g = botlab_drive_preset_gains(BOTLAB_GAINS_FRAME_ADVANCED);
        g.left_wheel = loop_gains(1.2f, 16.0f, 0.001f, 20.0f, 0.2f, 0.05f);
        g.right_wheel = g.left_wheel;
        g.heading.kp = 20.0f;
        g.heading.ki = 100.0f;
        g.heading.turn_priority = true;
        g.heading.error_limit_rad = 0.1f;
        g.heading.integral_limit_rad_s = 1.0f;
        break;
    case BOTLAB_GAINS_PRESET_COUNT:
    default:
        break;
    }
    return g;
}

/* ------------------------------------------------------------- validation */

BOTLAB_DEFINE_DEFAULT(botlab_drive_loop_gains_t, drive_loop_gains, BOTLAB_DRIVE_LOOP_GAINS_FIELDS)
BOTLAB_DEFINE_DEFAULT(botlab_drive_heading_gains_t, drive_heading_gains, BOTLAB_DRIVE_HEADING_GAINS_FIELDS)
BOTLAB_DEFINE_DEFAULT(botlab_drive_gains_t, drive_gains, BOTLAB_DRIVE_GAINS_FIELDS)
BOTLAB_DEFINE_DEFAULT(botlab_drive_config_t, drive, BOTLAB_DRIVE_CONFIG_FIELDS)

botlab_status_t botlab_drive_loop_gains_validate(const botlab_drive_loop_gains_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_DRIVE_LOOP_GAINS_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_drive_heading_gains_validate(const botlab_drive_heading_gains_t *cfg,
                                                    botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_DRIVE_HEADING_GAINS_FIELDS);
    /* The largest correction must be a float, or the turn command overflows. */
    if (!botlab_isfinite(cfg->kp * cfg->error_limit_rad)) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "kp");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_drive_gains_validate(const botlab_drive_gains_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_DRIVE_GAINS_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

/* The rule of a loop that needs the drive's period: its derivative filter's
 * cutoff below Nyquist, the lowpass rule (as pid.c applies it), so init's
 * PIDs never refuse what validate accepted.  Path inside the loop. */
static botlab_status_t validate_loop(const botlab_drive_loop_gains_t *gains, float dt_s,
                                     botlab_field_path_t *where)
{
    const botlab_lowpass_config_t filter = {.cutoff_hz = gains->d_cutoff_hz, .dt_s = dt_s};
    const botlab_status_t status = botlab_lowpass_validate(&filter, NULL);
    if (status != BOTLAB_OK) {
        return botlab_field_path_set(where, status, "d_cutoff_hz");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

static float min_f(float a, float b)
{
    return a < b ? a : b;
}

/* max_wheel_speed_m_s, or when 0 the speed both wheels reach in both
 * directions at |duty| = 1 (calibrations already validated). */
static float resolved_max_wheel_speed(const botlab_drive_config_t *cfg)
{
    botlab_wheel_calibration_t left, right;
    float m;
    if (cfg->max_wheel_speed_m_s > 0.0f) return cfg->max_wheel_speed_m_s;
    left.cfg = cfg->left_calibration;
    right.cfg = cfg->right_calibration;
    m = min_f(min_f(botlab_wheel_calibration_max_forward_m_s(&left),
                    botlab_wheel_calibration_max_reverse_m_s(&left)),
              min_f(botlab_wheel_calibration_max_forward_m_s(&right),
                    botlab_wheel_calibration_max_reverse_m_s(&right)));
    return m > 0.0f ? m : 0.0f; /* duty 1 stays in the deadband: no velocity is reachable */
}

/* The heading hold has no filter: nothing depends on the period. */
static botlab_status_t validate_heading(const botlab_drive_heading_gains_t *gains, float dt_s,
                                        botlab_field_path_t *where)
{
    (void)gains;
    (void)dt_s;
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

/* The period's rules over the S rows of the gains table, so the loops' names
 * come from the table: "gains.<loop>.d_cutoff_hz"; the row's type picks its
 * rule (a heading row has none). */
#define VALIDATE_PERIOD_RULES(gains) \
    _Generic((gains), const botlab_drive_heading_gains_t *: validate_heading, default: validate_loop)
#define DRIVE_CHECK_LOOP_F(type, name, dflt, lo, hi, bounds, status, unit, ...)
#define DRIVE_CHECK_LOOP_E(type, name, dflt, count, ...)
#define DRIVE_CHECK_LOOP_S(type, name, prefix, doc)                                               \
    if ((status = VALIDATE_PERIOD_RULES(&cfg->gains.name)(&cfg->gains.name, cfg->dt_s, where)) != BOTLAB_OK) { \
        return botlab_field_path_prefix(where, botlab_field_path_prefix(where, status, #name), "gains"); \
    }

botlab_status_t botlab_drive_validate(const botlab_drive_config_t *cfg, botlab_field_path_t *where)
{
    botlab_status_t status;
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_DRIVE_CONFIG_FIELDS);
    /* init's frame-loop limits, 2 m and 4 m / b, must be finite floats: a
     * denormal base or slope would otherwise pass here and fail in init. */
    const float m = resolved_max_wheel_speed(cfg);
    if (!botlab_isfinite(2.0f * m)) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "max_wheel_speed_m_s");
    }
    if (!botlab_isfinite(4.0f * m / cfg->wheel_base_m)) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "wheel_base_m");
    }
    BOTLAB_DRIVE_GAINS_FIELDS(DRIVE_CHECK_LOOP_F, DRIVE_CHECK_LOOP_E, DRIVE_CHECK_LOOP_S)
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

/* ------------------------------------------------------------------ state */

/* The PID of one loop: output limits per the header (duty +-1 for the
 * wheels, +-out_limit for the frame loops), integral +-integral_limit,
 * derivative on measurement; CLAMP anti-windup, or back-calculation when a
 * tracking time is given (0 keeps the report's loops exactly as they were). */
static botlab_pid_config_t loop_pid_config(const botlab_drive_loop_gains_t *g, float dt_s,
                                           float out_limit)
{
    botlab_pid_config_t pc = botlab_pid_default_config();
    pc.kp = g->kp;
    pc.ki = g->ki;
    pc.kd = g->kd;
    pc.dt_s = dt_s;
    pc.d_cutoff_hz = g->d_cutoff_hz;
    pc.out_min = -out_limit;
    pc.out_max = out_limit;
    pc.integral_min = -g->integral_limit;
    pc.integral_max = g->integral_limit;
    pc.integral_band = g->integral_band;
    pc.tracking_time_s = g->tracking_time_s;
    pc.antiwindup = g->tracking_time_s > 0.0f ? BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION
                                              : BOTLAB_PID_ANTIWINDUP_CLAMP;
    pc.derivative = BOTLAB_PID_DERIVATIVE_ON_MEASUREMENT;
    return pc;
}

static botlab_status_t init_loop(botlab_pid_t *pid, const botlab_drive_loop_gains_t *g, float dt_s,
                                 float out_limit)
{
    const botlab_pid_config_t pc = loop_pid_config(g, dt_s, out_limit);
    return botlab_pid_init(pid, &pc);
}

/* Every loop's memory, the heading hold's error included: whatever resets
 * the PIDs (mode switch, stop, timeout, a fault) resets the heading too. */
static void reset_pids(botlab_drive_t *drive)
{
    botlab_pid_reset(&drive->left_pid);
    botlab_pid_reset(&drive->right_pid);
    botlab_pid_reset(&drive->forward_pid);
    botlab_pid_reset(&drive->turn_pid);
    drive->heading_error_rad = 0.0f;
    drive->heading_integral_rad_s = 0.0f;
}

botlab_status_t botlab_drive_init(botlab_drive_t *drive, const botlab_drive_config_t *cfg)
{
    botlab_status_t st;
    if (drive == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_drive_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    drive->cfg = *cfg;
    (void)botlab_wheel_calibration_init(&drive->left_cal, &cfg->left_calibration);
    (void)botlab_wheel_calibration_init(&drive->right_cal, &cfg->right_calibration);

    const float m = resolved_max_wheel_speed(cfg);
    drive->max_wheel_speed_m_s = m;
    /* Frame limits: twice the reachable range (drive.h). */
    const float forward_limit = 2.0f * m;
    const float turn_limit = 4.0f * m / cfg->wheel_base_m;
    /* Turn priority needs the duties' difference beyond +-1 (drive.h): the
     * desaturation, not the PIDs, brings them within range then. */
    const float wheel_limit = cfg->gains.heading.turn_priority ? 2.0f : 1.0f;
    st = init_loop(&drive->left_pid, &cfg->gains.left_wheel, cfg->dt_s, wheel_limit);
    if (st != BOTLAB_OK) return st;
    st = init_loop(&drive->right_pid, &cfg->gains.right_wheel, cfg->dt_s, wheel_limit);
    if (st != BOTLAB_OK) return st;
    st = init_loop(&drive->forward_pid, &cfg->gains.forward, cfg->dt_s, forward_limit);
    if (st != BOTLAB_OK) return st;
    st = init_loop(&drive->turn_pid, &cfg->gains.turn, cfg->dt_s, turn_limit);
    if (st != BOTLAB_OK) return st;

    botlab_drive_reset(drive);
    return BOTLAB_OK;
}

static void clear_output(botlab_drive_output_t *o)
{
    o->duty_left = 0.0f;
    o->duty_right = 0.0f;
    o->setpoint_left_m_s = 0.0f;
    o->setpoint_right_m_s = 0.0f;
    o->v_m_s = 0.0f;
    o->w_rad_s = 0.0f;
    o->v_target_m_s = 0.0f;
    o->w_target_rad_s = 0.0f;
    o->heading_error_rad = 0.0f;
    o->heading_from_gyro = false;
    o->timed_out = false;
}

static void clear_command(botlab_drive_t *drive)
{
    botlab_drive_command_t *c = &drive->command;
    c->mode = BOTLAB_DRIVE_PWM;
    c->kind = BOTLAB_SETPOINT_BODY;
    c->vx_m_s = 0.0f;
    c->wz_rad_s = 0.0f;
    c->left_m_s = 0.0f;
    c->right_m_s = 0.0f;
    c->duty_left = 0.0f;
    c->duty_right = 0.0f;
    drive->command_age_s = 0.0f;
    drive->has_command = false;
}

void botlab_drive_reset(botlab_drive_t *drive)
{
    if (drive == NULL) {
        return;
    }
    reset_pids(drive);
    clear_command(drive);
    drive->v_shaped_m_s = 0.0f;
    drive->w_shaped_rad_s = 0.0f;
    clear_output(&drive->last);
}

/* ------------------------------------------------------------- kinematics */

/* Body velocity of two rim speeds (drive.h).  The one form of every call
 * site (measured speeds, wheel set-points, the command's overflow check):
 * 0.5f * (right + left), not (right + left) / 2, so results stay bit-exact
 * with the code this replaced. */
static void forward_kinematics(float left_m_s, float right_m_s, float wheel_base_m, float *v_m_s,
                               float *w_rad_s)
{
    *v_m_s = 0.5f * (right_m_s + left_m_s);
    *w_rad_s = (right_m_s - left_m_s) / wheel_base_m;
}

/* Rim speeds of a body velocity (drive.h), with the half base computed as
 * 0.5f * b at every call site (saturation and the set-points alike). */
static void inverse_kinematics(float v_m_s, float w_rad_s, float wheel_base_m, float *left_m_s,
                               float *right_m_s)
{
    const float half_base_m = 0.5f * wheel_base_m;
    *left_m_s = v_m_s - w_rad_s * half_base_m;
    *right_m_s = v_m_s + w_rad_s * half_base_m;
}

/* ---------------------------------------------------------------- command */

/* A refused command stops the robot, as a lost link would. */
static void stop(botlab_drive_t *drive)
{
    clear_command(drive);
    reset_pids(drive);
}

botlab_status_t botlab_drive_command(botlab_drive_t *drive, const botlab_drive_command_t *cmd)
{
    if (drive == NULL || cmd == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (!botlab_isfinite(cmd->vx_m_s) || !botlab_isfinite(cmd->wz_rad_s) || !botlab_isfinite(cmd->left_m_s) ||
        !botlab_isfinite(cmd->right_m_s) || !botlab_isfinite(cmd->duty_left) || !botlab_isfinite(cmd->duty_right)) {
        stop(drive);
        return BOTLAB_ERR_NONFINITE;
    }
    /* Compared as unsigned: a value from C++ or Python may be any int (a
     * negative one wraps to a large one), and on arm-none-eabi, whose enums
     * are short and unsigned, an "(int)mode < 0" test is always false
     * (-Wtype-limits, an error there). */
    if ((unsigned)cmd->mode >= (unsigned)BOTLAB_DRIVE_MODE_COUNT ||
        (unsigned)cmd->kind >= (unsigned)BOTLAB_SETPOINT_KIND_COUNT) {
        stop(drive);
        return BOTLAB_ERR_MODE;
    }
    /* Finite wheel speeds can still overflow forward kinematics (w of
     * +-3e38 m/s wheels); shaping must never start from an infinity. */
    if (cmd->kind == BOTLAB_SETPOINT_WHEELS) {
        float v, w;
        forward_kinematics(cmd->left_m_s, cmd->right_m_s, drive->cfg.wheel_base_m, &v, &w);
        if (!botlab_isfinite(v) || !botlab_isfinite(w)) {
            stop(drive);
            return BOTLAB_ERR_NONFINITE;
        }
    }
    if (!drive->has_command || cmd->mode != drive->command.mode) {
        /* No integral or derivative history leaks from another mode. */
        reset_pids(drive);
    }
    drive->command = *cmd;
    drive->command_age_s = 0.0f;
    drive->has_command = true;
    return BOTLAB_OK;
}

/* ------------------------------------------------------------ mode table */

/* Where a mode's wheel feed-forward (the calibration duty) comes from. */
typedef enum {
    WHEEL_FF_NONE = 0,
    WHEEL_FF_ALWAYS,
    WHEEL_FF_FROM_CONFIG /* cfg.wheel_feedforward */
} wheel_feedforward_t;

/* What one mode does each tick; drive.h's mode table is this one. */
typedef struct {
    bool takes_duties;      /* the command's duties, no velocity loop (PWM) */
    bool frame_loops;       /* forward and turn PIDs make the body command */
    bool frame_feedforward; /* the shaped body set-point is their feed-forward */
    bool wheel_loops;       /* wheel PIDs make the duties (else the feed-forward alone) */
    wheel_feedforward_t wheel_feedforward;
} drive_mode_row_t;

static const drive_mode_row_t k_modes[] = {
    [BOTLAB_DRIVE_PWM] = {.takes_duties = true},
    [BOTLAB_DRIVE_OPEN_LOOP] = {.wheel_feedforward = WHEEL_FF_ALWAYS},
    [BOTLAB_DRIVE_WHEEL_PID] = {.wheel_loops = true, .wheel_feedforward = WHEEL_FF_FROM_CONFIG},
    [BOTLAB_DRIVE_FRAME_SIMPLE] = {.frame_loops = true, .wheel_loops = true},
    [BOTLAB_DRIVE_FRAME_ADVANCED] = {.frame_loops = true, .frame_feedforward = true, .wheel_loops = true,
                                     .wheel_feedforward = WHEEL_FF_ALWAYS},
};
/* One row per mode: a new enum value without its row fails here. */
_Static_assert(sizeof k_modes / sizeof k_modes[0] == BOTLAB_DRIVE_MODE_COUNT,
               "k_modes needs one row per botlab_drive_mode_t value");

/* ------------------------------------------------------------------- step */

/* Non-finite never reaches the motors; the range is [-1, 1]. */
static float clamp_duty(float duty)
{
    return botlab_isfinite(duty) ? botlab_clampf(duty, -1.0f, 1.0f) : 0.0f;
}

static float approach(float current, float target, float max_step)
{
    if (max_step <= 0.0f) {
        return target; /* 0 = unlimited */
    }
    if (target > current + max_step) return current + max_step;
    if (target < current - max_step) return current - max_step;
    return target;
}

/* Scales (v, w) by one factor so neither wheel exceeds the max speed. */
static void saturate_body(float wheel_base_m, float max_speed_m_s, float *v, float *w)
{
    float left, right;
    inverse_kinematics(*v, *w, wheel_base_m, &left, &right);
    const float peak = fabsf(left) > fabsf(right) ? fabsf(left) : fabsf(right);
    if (peak > max_speed_m_s) {
        const float k = max_speed_m_s / peak;
        *v *= k;
        *w *= k;
    }
}

/* The body set-point of a velocity command after shaping (header, steps 1-2).
 * The target itself is first brought within reach, so the ramp aims at a
 * reachable point and, once there, the curvature is exactly the target's;
 * the limited point is saturated again because a ramp between two reachable
 * points can pass outside (v and w move independently).  The stored state is
 * the saturated value, so the ramp never winds up beyond what the wheels do. */
static void shape(botlab_drive_t *drive, float v_sp, float w_sp)
{
    const float base = drive->cfg.wheel_base_m;
    const float m = drive->max_wheel_speed_m_s;
    float v = v_sp;
    float w = w_sp;
    saturate_body(base, m, &v, &w);
    v = approach(drive->v_shaped_m_s, v, drive->cfg.max_accel_m_s2 * drive->cfg.dt_s);
    w = approach(drive->w_shaped_rad_s, w, drive->cfg.max_angular_accel_rad_s2 * drive->cfg.dt_s);
    saturate_body(base, m, &v, &w);
    drive->v_shaped_m_s = v;
    drive->w_shaped_rad_s = w;
}

/* Ages the command by one tick; true once it is older than the timeout. */
static bool command_timed_out(botlab_drive_t *drive)
{
    const botlab_drive_config_t *cfg = &drive->cfg;
    if (!drive->has_command || !(cfg->command_timeout_s > 0.0f)) {
        return false; /* 0 = never */
    }
    if (!(drive->command_age_s > cfg->command_timeout_s)) {
        /* Stops ageing once timed out: no float creep, no overflow. */
        drive->command_age_s += cfg->dt_s;
    }
    return drive->command_age_s > cfg->command_timeout_s;
}

/* The stop rule: an exactly zero shaped set-point releases the motors,
 * since the loops would only chatter on the encoders' counts (any tiny
 * set-point gets the whole deadband as feed-forward); the robot rolls to rest. */
static bool is_stop(const botlab_drive_output_t *o)
{
    return o->v_target_m_s == 0.0f && o->w_target_rad_s == 0.0f;
}

/* The heading hold's turn correction (drive.h, "Heading hold"): the error
 * integrates the shaped turn set-point minus the measured turn rate and is
 * clamped to +-limit (so it never winds up beyond what kp may correct); the
 * correction is kp times it.  Off (0, error kept at 0) when kp or the limit
 * is 0. */
static float heading_hold(botlab_drive_t *drive, float w_target, float w_meas)
{
    const botlab_drive_heading_gains_t *h = &drive->cfg.gains.heading;
    const float dt_s = drive->cfg.dt_s;
    if (!(h->kp > 0.0f) || !(h->error_limit_rad > 0.0f)) {
        drive->heading_error_rad = 0.0f;
        drive->heading_integral_rad_s = 0.0f;
        return 0.0f;
    }
    const float e = drive->heading_error_rad + (w_target - w_meas) * dt_s;
    drive->heading_error_rad = botlab_clampf(e, -h->error_limit_rad, h->error_limit_rad);
    const float i = drive->heading_integral_rad_s + h->ki * drive->heading_error_rad * dt_s;
    drive->heading_integral_rad_s = botlab_clampf(i, -h->integral_limit_rad_s, h->integral_limit_rad_s);
    return h->kp * drive->heading_error_rad + drive->heading_integral_rad_s;
}

/* The wheel set-points from the shaped body set-point, through the frame
 * loops when the mode has them.  The heading hold's correction enters the
 * turn loop as feed-forward: inside its output limits, seen by its
 * anti-windup. */
static void wheel_setpoints(botlab_drive_t *drive, const drive_mode_row_t *mode, float v_meas,
                            float w_meas, float yaw_rate_rad_s, botlab_drive_output_t *o)
{
    float v_cmd = o->v_target_m_s;
    float w_cmd = o->w_target_rad_s;
    if (mode->frame_loops) {
        const bool ff = mode->frame_feedforward;
        /* The given rate when there is one (a gyro sees the true turn), the
         * wheels' otherwise; the turn PID keeps the wheels' (drive.h). */
        o->heading_from_gyro = botlab_isfinite(yaw_rate_rad_s);
        const float hold = heading_hold(drive, o->w_target_rad_s, o->heading_from_gyro ? yaw_rate_rad_s : w_meas);
        o->heading_error_rad = drive->heading_error_rad;
        v_cmd = botlab_pid_step(&drive->forward_pid, o->v_target_m_s, v_meas, ff ? o->v_target_m_s : 0.0f);
        w_cmd = botlab_pid_step(&drive->turn_pid, o->w_target_rad_s, w_meas,
                                (ff ? o->w_target_rad_s : 0.0f) + hold);
    }
    inverse_kinematics(v_cmd, w_cmd, drive->cfg.wheel_base_m, &o->setpoint_left_m_s, &o->setpoint_right_m_s);
}

/* Turn priority (drive.h): both duties shifted by one amount into [-1, 1],
 * so their difference is kept; centred, then clamped, when it exceeds 2.
 * Non-finite duties are left to clamp_duty. */
static void desaturate(float *left, float *right)
{
    if (!botlab_isfinite(*left) || !botlab_isfinite(*right)) {
        return;
    }
    const float hi = *left > *right ? *left : *right;
    const float lo = *left > *right ? *right : *left;
    float shift = 0.0f;
    if (hi - lo >= 2.0f) {
        shift = -0.5f * (hi + lo);
    } else if (hi > 1.0f) {
        shift = 1.0f - hi;
    } else if (lo < -1.0f) {
        shift = -1.0f - lo;
    }
    *left += shift;
    *right += shift;
}

/* The duties from the wheel set-points: feed-forward per the mode, plus the
 * wheel PIDs when the mode has them; desaturated with turn priority;
 * clamped. */
static void wheel_duties(botlab_drive_t *drive, const drive_mode_row_t *mode, float speed_left_m_s,
                         float speed_right_m_s, botlab_drive_output_t *o)
{
    const bool ff = mode->wheel_feedforward == WHEEL_FF_ALWAYS ||
                    (mode->wheel_feedforward == WHEEL_FF_FROM_CONFIG && drive->cfg.wheel_feedforward);
    const float sp_left = o->setpoint_left_m_s;
    const float sp_right = o->setpoint_right_m_s;
    const float ff_left = ff ? botlab_wheel_calibration_duty(&drive->left_cal, sp_left) : 0.0f;
    const float ff_right = ff ? botlab_wheel_calibration_duty(&drive->right_cal, sp_right) : 0.0f;
    if (mode->wheel_loops) {
        o->duty_left = botlab_pid_step(&drive->left_pid, sp_left, speed_left_m_s, ff_left);
        o->duty_right = botlab_pid_step(&drive->right_pid, sp_right, speed_right_m_s, ff_right);
    } else {
        o->duty_left = ff_left;
        o->duty_right = ff_right;
    }
    if (drive->cfg.gains.heading.turn_priority) {
        desaturate(&o->duty_left, &o->duty_right);
    }
    o->duty_left = clamp_duty(o->duty_left);
    o->duty_right = clamp_duty(o->duty_right);
}

/* One tick of a velocity mode: set-point, shaping, stop rule, loops. */
static void velocity_step(botlab_drive_t *drive, float speed_left_m_s, float speed_right_m_s,
                          float v_meas, float w_meas, float yaw_rate_rad_s, botlab_drive_output_t *o)
{
    const botlab_drive_command_t *c = &drive->command;
    const drive_mode_row_t *mode = &k_modes[c->mode];
    float v_sp = c->vx_m_s;
    float w_sp = c->wz_rad_s;
    if (c->kind == BOTLAB_SETPOINT_WHEELS) {
        /* Through the body velocity, so shaping applies to every command. */
        forward_kinematics(c->left_m_s, c->right_m_s, drive->cfg.wheel_base_m, &v_sp, &w_sp);
    }
    shape(drive, v_sp, w_sp);
    o->v_target_m_s = drive->v_shaped_m_s;
    o->w_target_rad_s = drive->w_shaped_rad_s;
    if (is_stop(o)) {
        reset_pids(drive);
        return;
    }
    wheel_setpoints(drive, mode, v_meas, w_meas, yaw_rate_rad_s, o);
    wheel_duties(drive, mode, speed_left_m_s, speed_right_m_s, o);
}

/* The measured body velocity, false (and 0) when a speed or the result is
 * not finite: finite but absurd speeds can overflow, the same fault. */
static bool measure(const botlab_drive_t *drive, float speed_left_m_s, float speed_right_m_s,
                    float *v_meas, float *w_meas)
{
    if (botlab_isfinite(speed_left_m_s) && botlab_isfinite(speed_right_m_s)) {
        forward_kinematics(speed_left_m_s, speed_right_m_s, drive->cfg.wheel_base_m, v_meas, w_meas);
        if (botlab_isfinite(*v_meas) && botlab_isfinite(*w_meas)) {
            return true;
        }
    }
    *v_meas = 0.0f;
    *w_meas = 0.0f;
    return false;
}

botlab_status_t botlab_drive_step(botlab_drive_t *drive, float speed_left_m_s, float speed_right_m_s,
                                  botlab_drive_output_t *out)
{
    return botlab_drive_step_yaw_rate(drive, speed_left_m_s, speed_right_m_s, NAN, out);
}

botlab_status_t botlab_drive_step_yaw_rate(botlab_drive_t *drive, float speed_left_m_s, float speed_right_m_s,
                                           float yaw_rate_rad_s, botlab_drive_output_t *out)
{
    botlab_drive_output_t o;
    botlab_status_t st = BOTLAB_OK;
    float v_meas, w_meas;
    if (drive == NULL) {
        return BOTLAB_ERR_NULL;
    }
    clear_output(&o);
    const bool measured_ok = measure(drive, speed_left_m_s, speed_right_m_s, &v_meas, &w_meas);
    o.v_m_s = v_meas;
    o.w_rad_s = w_meas;
    o.timed_out = command_timed_out(drive);
    const bool commanded = drive->has_command && !o.timed_out;

    if (!measured_ok) {
        reset_pids(drive);
        st = BOTLAB_ERR_NONFINITE;
    } else if (commanded && !k_modes[drive->command.mode].takes_duties) {
        velocity_step(drive, speed_left_m_s, speed_right_m_s, v_meas, w_meas, yaw_rate_rad_s, &o);
    } else {
        /* No velocity loop runs: the ramp follows the robot, so the next
         * velocity command starts from the measured velocity, not a jump. */
        drive->v_shaped_m_s = v_meas;
        drive->w_shaped_rad_s = w_meas;
        if (commanded) {
            o.duty_left = clamp_duty(drive->command.duty_left);
            o.duty_right = clamp_duty(drive->command.duty_right);
        } else {
            reset_pids(drive);
        }
    }

    drive->last = o;
    if (out != NULL) {
        *out = o;
    }
    return st;
}
