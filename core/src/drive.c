#include "botlab/drive.h"
#include "validate.h"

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
    case BOTLAB_GAINS_PRESET_COUNT:
    default:
        break;
    }
    return g;
}

/* ------------------------------------------------------------- validation */

static void set_field(const char **field, const char *name)
{
    if (field != NULL) {
        *field = name;
    }
}

/* Field names are literals (no string building on the robot); one row per
 * calibration and per loop, in the order of the checks. */
typedef struct {
    const char *slope_fwd, *intercept_fwd, *slope_rev, *intercept_rev, *whole;
} calibration_names_t;

static const calibration_names_t k_left_cal_names = {
    "left_calibration.forward.slope", "left_calibration.forward.intercept",
    "left_calibration.reverse.slope", "left_calibration.reverse.intercept",
    "left_calibration"};
static const calibration_names_t k_right_cal_names = {
    "right_calibration.forward.slope", "right_calibration.forward.intercept",
    "right_calibration.reverse.slope", "right_calibration.reverse.intercept",
    "right_calibration"};

typedef struct {
    const char *kp, *ki, *kd, *d_cutoff_hz, *integral_limit, *integral_band, *whole;
} loop_names_t;

static const loop_names_t k_loop_names[4] = {
    {"gains.left_wheel.kp", "gains.left_wheel.ki", "gains.left_wheel.kd",
     "gains.left_wheel.d_cutoff_hz", "gains.left_wheel.integral_limit", "gains.left_wheel.integral_band", "gains.left_wheel"},
    {"gains.right_wheel.kp", "gains.right_wheel.ki", "gains.right_wheel.kd",
     "gains.right_wheel.d_cutoff_hz", "gains.right_wheel.integral_limit", "gains.right_wheel.integral_band", "gains.right_wheel"},
    {"gains.forward.kp", "gains.forward.ki", "gains.forward.kd", "gains.forward.d_cutoff_hz",
     "gains.forward.integral_limit", "gains.forward.integral_band", "gains.forward"},
    {"gains.turn.kp", "gains.turn.ki", "gains.turn.kd", "gains.turn.d_cutoff_hz",
     "gains.turn.integral_limit", "gains.turn.integral_band", "gains.turn"},
};

/* The sub-validators name fields inside their own struct; rather than
 * depending on their spelling, find the field of ours that explains the
 * status they returned (the status itself stays theirs). */
static const char *calibration_field(const botlab_wheel_calibration_config_t *c,
                                     botlab_status_t st, const calibration_names_t *n)
{
    if (st == BOTLAB_ERR_NONFINITE) {
        if (!isfinite(c->forward.slope)) return n->slope_fwd;
        if (!isfinite(c->forward.intercept)) return n->intercept_fwd;
        if (!isfinite(c->reverse.slope)) return n->slope_rev;
        if (!isfinite(c->reverse.intercept)) return n->intercept_rev;
    } else if (st == BOTLAB_ERR_CALIBRATION) {
        if (!(c->forward.slope > 0.0f)) return n->slope_fwd;
        if (!(c->forward.intercept >= 0.0f)) return n->intercept_fwd;
        if (!(c->reverse.slope > 0.0f)) return n->slope_rev;
        if (!(c->reverse.intercept <= 0.0f)) return n->intercept_rev;
    }
    return n->whole;
}

static const char *loop_field(const botlab_drive_loop_gains_t *g, botlab_status_t st,
                              const loop_names_t *n)
{
    switch (st) {
    case BOTLAB_ERR_NONFINITE:
        if (!isfinite(g->kp)) return n->kp;
        if (!isfinite(g->ki)) return n->ki;
        if (!isfinite(g->kd)) return n->kd;
        if (!isfinite(g->d_cutoff_hz)) return n->d_cutoff_hz;
        if (!isfinite(g->integral_limit)) return n->integral_limit;
        if (!isfinite(g->integral_band)) return n->integral_band;
        break;
    case BOTLAB_ERR_GAIN:
        if (g->kp < 0.0f) return n->kp;
        if (g->ki < 0.0f) return n->ki;
        if (g->kd < 0.0f) return n->kd;
        if (g->integral_band < 0.0f) return n->integral_band;
        break;
    case BOTLAB_ERR_NYQUIST:
        return n->d_cutoff_hz;
    case BOTLAB_ERR_LIMITS:
        return n->integral_limit;
    default:
        break;
    }
    return n->whole;
}

/* The PID of one loop: output limits per the header (duty +-1 for the
 * wheels, +-out_limit for the frame loops), integral +-integral_limit,
 * CLAMP anti-windup, derivative on measurement. */
static botlab_pid_config_t loop_pid_config(const botlab_drive_loop_gains_t *g, float dt_s,
                                           float out_limit)
{
    botlab_pid_config_t pc = botlab_pid_default_config(dt_s);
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
    pc.tracking_time_s = 0.0f;
    pc.antiwindup = BOTLAB_PID_ANTIWINDUP_CLAMP;
    pc.derivative = BOTLAB_PID_DERIVATIVE_ON_MEASUREMENT;
    return pc;
}

static botlab_status_t validate_loop(const botlab_drive_loop_gains_t *g, float dt_s,
                                     const loop_names_t *n, const char **field)
{
    /* The output limits are derived (ordered by construction); 1 keeps this
     * check independent of the calibration. */
    botlab_pid_config_t pc;
    botlab_status_t st;
    /* Checked here, whatever the PID's order of checks: NaN would slip
     * through a min <= max comparison, and a negative limit reaches the PID
     * as min > max, which it reports as LIMITS too. */
    if (isnan(g->integral_limit)) {
        set_field(field, n->integral_limit);
        return BOTLAB_ERR_NONFINITE;
    }
    if (g->integral_limit < 0.0f) {
        set_field(field, n->integral_limit);
        return BOTLAB_ERR_LIMITS;
    }
    pc = loop_pid_config(g, dt_s, 1.0f);
    st = botlab_pid_validate(&pc, NULL);
    if (st != BOTLAB_OK) {
        set_field(field, loop_field(g, st, n));
    }
    return st;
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

botlab_status_t botlab_drive_validate(const botlab_drive_config_t *cfg, const char **field)
{
    float m;
    botlab_status_t st;
    if (cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (!isfinite(cfg->dt_s)) {
        set_field(field, "dt_s");
        return BOTLAB_ERR_NONFINITE;
    }
    if (cfg->dt_s <= 0.0f) {
        set_field(field, "dt_s");
        return BOTLAB_ERR_PERIOD;
    }
    if (!isfinite(cfg->wheel_base_m)) {
        set_field(field, "wheel_base_m");
        return BOTLAB_ERR_NONFINITE;
    }
    if (cfg->wheel_base_m <= 0.0f) {
        set_field(field, "wheel_base_m");
        return BOTLAB_ERR_BASE;
    }
    st = botlab_wheel_calibration_validate(&cfg->left_calibration, NULL);
    if (st != BOTLAB_OK) {
        set_field(field, calibration_field(&cfg->left_calibration, st, &k_left_cal_names));
        return st;
    }
    st = botlab_wheel_calibration_validate(&cfg->right_calibration, NULL);
    if (st != BOTLAB_OK) {
        set_field(field, calibration_field(&cfg->right_calibration, st, &k_right_cal_names));
        return st;
    }
    /* init's frame-loop limits, 2 m and 4 m / b, must be finite floats: a
     * denormal base or slope would otherwise pass here and fail in init. */
    m = resolved_max_wheel_speed(cfg);
    if (!isfinite(2.0f * m)) {
        set_field(field, "max_wheel_speed_m_s");
        return BOTLAB_ERR_RANGE;
    }
    if (!isfinite(4.0f * m / cfg->wheel_base_m)) {
        set_field(field, "wheel_base_m");
        return BOTLAB_ERR_RANGE;
    }
    st = validate_loop(&cfg->gains.left_wheel, cfg->dt_s, &k_loop_names[0], field);
    if (st != BOTLAB_OK) return st;
    st = validate_loop(&cfg->gains.right_wheel, cfg->dt_s, &k_loop_names[1], field);
    if (st != BOTLAB_OK) return st;
    st = validate_loop(&cfg->gains.forward, cfg->dt_s, &k_loop_names[2], field);
    if (st != BOTLAB_OK) return st;
    st = validate_loop(&cfg->gains.turn, cfg->dt_s, &k_loop_names[3], field);
    if (st != BOTLAB_OK) return st;
    st = botlab_check_nonnegative(cfg->max_accel_m_s2, "max_accel_m_s2", field);
    if (st != BOTLAB_OK) return st;
    st = botlab_check_nonnegative(cfg->max_angular_accel_rad_s2, "max_angular_accel_rad_s2", field);
    if (st != BOTLAB_OK) return st;
    st = botlab_check_nonnegative(cfg->max_wheel_speed_m_s, "max_wheel_speed_m_s", field);
    if (st != BOTLAB_OK) return st;
    return botlab_check_nonnegative(cfg->command_timeout_s, "command_timeout_s", field);
}

/* ------------------------------------------------------------------ state */

static void reset_pids(botlab_drive_t *drive)
{
    botlab_pid_reset(&drive->left_pid);
    botlab_pid_reset(&drive->right_pid);
    botlab_pid_reset(&drive->forward_pid);
    botlab_pid_reset(&drive->turn_pid);
}

botlab_status_t botlab_drive_init(botlab_drive_t *drive, const botlab_drive_config_t *cfg)
{
    botlab_status_t st;
    botlab_pid_config_t pc;
    float m;
    float forward_limit, turn_limit;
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

    m = resolved_max_wheel_speed(cfg);
    drive->max_wheel_speed_m_s = m;

    forward_limit = 2.0f * m;
    turn_limit = 4.0f * m / cfg->wheel_base_m;
    pc = loop_pid_config(&cfg->gains.left_wheel, cfg->dt_s, 1.0f);
    st = botlab_pid_init(&drive->left_pid, &pc);
    if (st != BOTLAB_OK) return st;
    pc = loop_pid_config(&cfg->gains.right_wheel, cfg->dt_s, 1.0f);
    st = botlab_pid_init(&drive->right_pid, &pc);
    if (st != BOTLAB_OK) return st;
    pc = loop_pid_config(&cfg->gains.forward, cfg->dt_s, forward_limit);
    st = botlab_pid_init(&drive->forward_pid, &pc);
    if (st != BOTLAB_OK) return st;
    pc = loop_pid_config(&cfg->gains.turn, cfg->dt_s, turn_limit);
    st = botlab_pid_init(&drive->turn_pid, &pc);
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
    if (!isfinite(cmd->vx_m_s) || !isfinite(cmd->wz_rad_s) || !isfinite(cmd->left_m_s) ||
        !isfinite(cmd->right_m_s) || !isfinite(cmd->duty_left) || !isfinite(cmd->duty_right)) {
        stop(drive);
        return BOTLAB_ERR_NONFINITE;
    }
    /* Compared as unsigned: a value from C++ or Python may be any int (a
     * negative one wraps to a large one), and on arm-none-eabi, whose enums
     * are short and unsigned, an "(int)mode < 0" test is always false
     * (-Wtype-limits, an error there). */
    if ((unsigned)cmd->mode >= (unsigned)BOTLAB_DRIVE_MODE_COUNT ||
        ((int)cmd->kind != (int)BOTLAB_SETPOINT_BODY &&
         (int)cmd->kind != (int)BOTLAB_SETPOINT_WHEELS)) {
        stop(drive);
        return BOTLAB_ERR_MODE;
    }
    /* Finite wheel speeds can still overflow forward kinematics (w of
     * +-3e38 m/s wheels); shaping must never start from an infinity. */
    if (cmd->kind == BOTLAB_SETPOINT_WHEELS &&
        (!isfinite(0.5f * (cmd->right_m_s + cmd->left_m_s)) ||
         !isfinite((cmd->right_m_s - cmd->left_m_s) / drive->cfg.wheel_base_m))) {
        stop(drive);
        return BOTLAB_ERR_NONFINITE;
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

/* ------------------------------------------------------------------- step */

static float clamp_duty(float duty)
{
    if (!isfinite(duty)) {
        return 0.0f; /* never reaches the motors */
    }
    if (duty > 1.0f) return 1.0f;
    if (duty < -1.0f) return -1.0f;
    return duty;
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
static void saturate_body(float half_base_m, float max_speed_m_s, float *v, float *w)
{
    const float left = *v - *w * half_base_m;
    const float right = *v + *w * half_base_m;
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
    const float half_base = 0.5f * drive->cfg.wheel_base_m;
    const float m = drive->max_wheel_speed_m_s;
    float v = v_sp;
    float w = w_sp;
    saturate_body(half_base, m, &v, &w);
    v = approach(drive->v_shaped_m_s, v, drive->cfg.max_accel_m_s2 * drive->cfg.dt_s);
    w = approach(drive->w_shaped_rad_s, w, drive->cfg.max_angular_accel_rad_s2 * drive->cfg.dt_s);
    saturate_body(half_base, m, &v, &w);
    drive->v_shaped_m_s = v;
    drive->w_shaped_rad_s = w;
}

botlab_status_t botlab_drive_step(botlab_drive_t *drive, float speed_left_m_s, float speed_right_m_s,
                                  botlab_drive_output_t *out)
{
    const botlab_drive_command_t *c;
    botlab_drive_output_t o;
    botlab_status_t st = BOTLAB_OK;
    float half_base, v_meas, w_meas;
    bool measured_ok;

    if (drive == NULL) {
        return BOTLAB_ERR_NULL;
    }
    c = &drive->command;
    half_base = 0.5f * drive->cfg.wheel_base_m;
    clear_output(&o);

    measured_ok = isfinite(speed_left_m_s) && isfinite(speed_right_m_s);
    v_meas = 0.0f;
    w_meas = 0.0f;
    if (measured_ok) {
        v_meas = 0.5f * (speed_right_m_s + speed_left_m_s);
        w_meas = (speed_right_m_s - speed_left_m_s) / drive->cfg.wheel_base_m;
        /* Finite but absurd speeds can overflow here: same fault. */
        measured_ok = isfinite(v_meas) && isfinite(w_meas);
    }
    if (measured_ok) {
        o.v_m_s = v_meas;
        o.w_rad_s = w_meas;
    } else {
        v_meas = 0.0f;
        w_meas = 0.0f;
    }

    if (drive->has_command && drive->cfg.command_timeout_s > 0.0f) {
        if (!(drive->command_age_s > drive->cfg.command_timeout_s)) {
            /* Stops ageing once timed out: no float creep, no overflow. */
            drive->command_age_s += drive->cfg.dt_s;
        }
        o.timed_out = drive->command_age_s > drive->cfg.command_timeout_s;
    }

    if (!measured_ok) {
        reset_pids(drive);
        st = BOTLAB_ERR_NONFINITE;
    } else if (!drive->has_command || o.timed_out || c->mode == BOTLAB_DRIVE_PWM) {
        /* No velocity loop runs: the ramp follows the robot, so the next
         * velocity command starts from the measured velocity, not a jump. */
        drive->v_shaped_m_s = v_meas;
        drive->w_shaped_rad_s = w_meas;
        if (!drive->has_command || o.timed_out) {
            reset_pids(drive);
        } else {
            o.duty_left = clamp_duty(c->duty_left);
            o.duty_right = clamp_duty(c->duty_right);
        }
    } else {
        float v_sp, w_sp, sp_left, sp_right;
        if (c->kind == BOTLAB_SETPOINT_WHEELS) {
            v_sp = 0.5f * (c->right_m_s + c->left_m_s);
            w_sp = (c->right_m_s - c->left_m_s) / drive->cfg.wheel_base_m;
        } else {
            v_sp = c->vx_m_s;
            w_sp = c->wz_rad_s;
        }
        shape(drive, v_sp, w_sp);
        o.v_target_m_s = drive->v_shaped_m_s;
        o.w_target_rad_s = drive->w_shaped_rad_s;

        if (o.v_target_m_s == 0.0f && o.w_target_rad_s == 0.0f) {
            /* Stopped: the loops would only chatter on the encoders' counts
             * (any tiny set-point gets the whole deadband as feed-forward),
             * so the motors are released and the robot rolls to rest. */
            reset_pids(drive);
        } else {
            if (c->mode == BOTLAB_DRIVE_FRAME_SIMPLE || c->mode == BOTLAB_DRIVE_FRAME_ADVANCED) {
                const bool ff = c->mode == BOTLAB_DRIVE_FRAME_ADVANCED;
                const float v_cmd = botlab_pid_step(&drive->forward_pid, o.v_target_m_s, v_meas,
                                                    ff ? o.v_target_m_s : 0.0f);
                const float w_cmd = botlab_pid_step(&drive->turn_pid, o.w_target_rad_s, w_meas,
                                                    ff ? o.w_target_rad_s : 0.0f);
                sp_left = v_cmd - w_cmd * half_base;
                sp_right = v_cmd + w_cmd * half_base;
            } else {
                sp_left = o.v_target_m_s - o.w_target_rad_s * half_base;
                sp_right = o.v_target_m_s + o.w_target_rad_s * half_base;
            }
            o.setpoint_left_m_s = sp_left;
            o.setpoint_right_m_s = sp_right;

            if (c->mode == BOTLAB_DRIVE_OPEN_LOOP) {
                o.duty_left = botlab_wheel_calibration_duty(&drive->left_cal, sp_left);
                o.duty_right = botlab_wheel_calibration_duty(&drive->right_cal, sp_right);
            } else {
                const bool ff = c->mode == BOTLAB_DRIVE_FRAME_ADVANCED ||
                                (c->mode == BOTLAB_DRIVE_WHEEL_PID && drive->cfg.wheel_feedforward);
                const float ff_left = ff ? botlab_wheel_calibration_duty(&drive->left_cal, sp_left) : 0.0f;
                const float ff_right =
                    ff ? botlab_wheel_calibration_duty(&drive->right_cal, sp_right) : 0.0f;
                o.duty_left = botlab_pid_step(&drive->left_pid, sp_left, speed_left_m_s, ff_left);
                o.duty_right = botlab_pid_step(&drive->right_pid, sp_right, speed_right_m_s, ff_right);
            }
            o.duty_left = clamp_duty(o.duty_left);
            o.duty_right = clamp_duty(o.duty_right);
        }
    }

    drive->last = o;
    if (out != NULL) {
        *out = o;
    }
    return st;
}
