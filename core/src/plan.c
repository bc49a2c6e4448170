/* The plan runner: a host program stepped at the control ticks (plan.h). */
#include "botlab/plan.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

enum { PHASE_LEAD = 0, PHASE_RUN = 1, PHASE_SETTLE = 2, PHASE_FAULT_STOP = 3 };

static bool command_finite(const botlab_drive_command_t *c)
{
    return botlab_isfinite(c->vx_m_s) && botlab_isfinite(c->wz_rad_s) && botlab_isfinite(c->left_m_s) && botlab_isfinite(c->right_m_s) &&
           botlab_isfinite(c->duty_left) && botlab_isfinite(c->duty_right);
}

static botlab_status_t check_step(const botlab_plan_step_t *s, botlab_field_path_t *where)
{
    botlab_status_t st;
    if (s->kind < 0 || s->kind >= BOTLAB_PLAN_KIND_COUNT) {
        return botlab_field_path_set(where, BOTLAB_ERR_MODE, "kind");
    }
    if ((unsigned)s->command.mode >= (unsigned)BOTLAB_DRIVE_MODE_COUNT) {
        return botlab_field_path_set(where, BOTLAB_ERR_MODE, "command.mode");
    }
    if (!command_finite(&s->command)) {
        return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "command");
    }
    if (!botlab_isfinite(s->duration_s)) return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "duration_s");
    if (s->duration_s < 0.0) return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "duration_s");
    if (!botlab_isfinite(s->settle_s)) return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "settle_s");
    if (s->settle_s < 0.0) return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "settle_s");
    if (s->kind == BOTLAB_PLAN_HOLD || s->kind == BOTLAB_PLAN_WAIT) {
        return BOTLAB_OK;
    }
    if (s->lead_ticks < 1u) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "lead_ticks");
    }
    if (s->kind == BOTLAB_PLAN_MANEUVER) {
        st = botlab_maneuver_validate(&s->maneuver, where);
        return st == BOTLAB_OK ? st : botlab_field_path_prefix(where, st, "maneuver");
    }
    if (s->follower == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "follower");
    }
    return BOTLAB_OK;
}

/* "steps[12]" into the path's front (no stdio in the core). */
static botlab_status_t prefix_step(botlab_field_path_t *where, botlab_status_t st, uint32_t index)
{
    char element[24] = "steps[";
    char digits[11];
    size_t n = 0, at = 6;
    do {
        digits[n++] = (char)('0' + index % 10u);
        index /= 10u;
    } while (index > 0u);
    while (n > 0) {
        element[at++] = digits[--n];
    }
    element[at++] = ']';
    element[at] = '\0';
    return botlab_field_path_prefix(where, st, element);
}

botlab_status_t botlab_plan_validate(const botlab_plan_step_t *steps, uint32_t count, botlab_field_path_t *where)
{
    uint32_t i;
    if (count > 0 && steps == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "steps");
    }
    for (i = 0; i < count; ++i) {
        const botlab_status_t st = check_step(&steps[i], where);
        if (st != BOTLAB_OK) {
            return prefix_step(where, st, i);
        }
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_plan_reset(botlab_plan_t *plan)
{
    uint32_t i;
    if (plan == NULL) {
        return BOTLAB_ERR_NULL;
    }
    for (i = 0; i < plan->count; ++i) {
        botlab_plan_result_t *r = &plan->results[i];
        memset(r, 0, sizeof(*r));
        r->outcome = BOTLAB_PLAN_NOT_RUN;
        r->start_s = r->end_s = r->leg_start_s = r->reached_s = -1.0;
    }
    plan->trace_rows = 0;
    plan->index = plan->phase = plan->phase_ticks = plan->phase_length = plan->ticks = 0;
    plan->started = plan->failed = false;
    plan->done = plan->count == 0;
    memset(&plan->maneuver, 0, sizeof(plan->maneuver));
    return BOTLAB_OK;
}

botlab_status_t botlab_plan_init(botlab_plan_t *plan, const botlab_plan_step_t *steps, uint32_t count,
                                 double period_s, botlab_plan_result_t *results,
                                 botlab_plan_follow_sample_t *trace, uint32_t trace_capacity)
{
    botlab_status_t st;
    if (plan == NULL || (count > 0 && results == NULL) || (trace == NULL && trace_capacity > 0)) {
        return BOTLAB_ERR_NULL;
    }
    if (!botlab_isfinite(period_s) || !(period_s > 0.0)) {
        return BOTLAB_ERR_PERIOD;
    }
    st = botlab_plan_validate(steps, count, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    memset(plan, 0, sizeof(*plan));
    plan->steps = steps;
    plan->count = count;
    plan->period_s = period_s;
    plan->results = results;
    plan->trace = trace;
    plan->trace_capacity = trace_capacity;
    return botlab_plan_reset(plan);
}

double botlab_plan_max_duration_s(const botlab_plan_t *plan)
{
    double total = 0.0;
    uint32_t i;
    if (plan == NULL) {
        return 0.0;
    }
    for (i = 0; i < plan->count; ++i) {
        const botlab_plan_step_t *s = &plan->steps[i];
        const double period_s = plan->period_s;
        if (s->kind == BOTLAB_PLAN_HOLD || s->kind == BOTLAB_PLAN_WAIT) {
            total += s->duration_s;
        } else {
            const double limit_s = s->kind == BOTLAB_PLAN_MANEUVER ? (double)s->maneuver.time_limit_s
                                                                  : s->duration_s;
            total += ((double)s->lead_ticks + 2.0) * period_s + limit_s + s->settle_s;
        }
        total += period_s;
    }
    return total;
}

/* lround(duration_s / period_s) for a finite ratio >= 0, without libm's
 * double functions (the core's rule): the fraction is exact below 2^52. */
static uint32_t ticks_of(double duration_s, double period_s)
{
    const double ratio = duration_s / period_s;
    uint32_t whole;
    if (!(ratio < 4294967295.0)) {
        return 4294967295u;
    }
    whole = (uint32_t)ratio;
    return ratio - (double)whole >= 0.5 ? whole + 1u : whole;
}

static botlab_drive_command_t body_command(int32_t mode, float vx_m_s, float wz_rad_s)
{
    botlab_drive_command_t c;
    memset(&c, 0, sizeof(c));
    c.mode = (botlab_drive_mode_t)mode;
    c.kind = BOTLAB_SETPOINT_BODY;
    c.vx_m_s = vx_m_s;
    c.wz_rad_s = wz_rad_s;
    return c;
}

/* Appends a command to the tick's; past the capacity the last slot takes the latest. */
static void send(botlab_plan_output_t *out, const botlab_drive_command_t *c)
{
    if (out->count < BOTLAB_PLAN_MAX_COMMANDS) {
        out->count += 1;
    }
    out->commands[out->count - 1] = *c;
}

/* The step at plan->index starts: HOLD sends its command, a FOLLOW's
 * follower starts afresh.  Steps of no ticks (a zero hold) end here. */
static void enter(botlab_plan_t *plan, double t_s, botlab_plan_output_t *out)
{
    while (plan->index < plan->count) {
        const botlab_plan_step_t *s = &plan->steps[plan->index];
        botlab_plan_result_t *r = &plan->results[plan->index];
        plan->phase = PHASE_LEAD;
        plan->phase_ticks = 0;
        r->first_row = plan->ticks;
        r->rows = 0;
        if (s->kind == BOTLAB_PLAN_HOLD || s->kind == BOTLAB_PLAN_WAIT) {
            if (s->kind == BOTLAB_PLAN_HOLD) {
                send(out, &s->command);
            }
            plan->phase_length = ticks_of(s->duration_s, plan->period_s);
            if (plan->phase_length == 0) {
                r->outcome = BOTLAB_PLAN_COMPLETED;
                r->start_s = r->end_s = t_s;
                plan->index += 1;
                continue;
            }
        } else {
            plan->phase_length = s->lead_ticks;
            if (s->kind == BOTLAB_PLAN_FOLLOW) {
                botlab_path_follower_reset(s->follower);
            } else {
                (void)botlab_maneuver_init(&plan->maneuver, &s->maneuver); /* validated by plan_init */
            }
        }
        return;
    }
    plan->done = true;
}

/* The leg is over with outcome: a stop, then settle (or the fault's tick). */
static void end_leg(botlab_plan_t *plan, int32_t outcome, botlab_plan_output_t *out)
{
    const botlab_plan_step_t *s = &plan->steps[plan->index];
    const botlab_drive_command_t stop = body_command(s->command.mode, 0.0f, 0.0f);
    send(out, &stop);
    plan->results[plan->index].outcome = outcome;
    plan->phase_ticks = 0;
    if (s->kind == BOTLAB_PLAN_MANEUVER && outcome == BOTLAB_PLAN_TIMED_OUT) {
        plan->phase = PHASE_FAULT_STOP;
        plan->phase_length = 1;
    } else {
        plan->phase = PHASE_SETTLE;
        plan->phase_length = ticks_of(s->settle_s, plan->period_s);
    }
}

static int32_t maneuver_outcome(botlab_maneuver_status_t status)
{
    switch (status) {
    case BOTLAB_MANEUVER_DONE: return BOTLAB_PLAN_COMPLETED;
    case BOTLAB_MANEUVER_GAVE_UP: return BOTLAB_PLAN_GAVE_UP;
    default: return BOTLAB_PLAN_TIMED_OUT;
    }
}

static void maneuver_tick(botlab_plan_t *plan, const botlab_pose_t *pose, double t_s, botlab_plan_output_t *out)
{
    const botlab_plan_step_t *s = &plan->steps[plan->index];
    botlab_plan_result_t *r = &plan->results[plan->index];
    botlab_maneuver_output_t m;
    const float x = pose->x_m, y = pose->y_m, h = pose->heading_unwrapped_rad;
    if (plan->phase == PHASE_LEAD) {
        (void)botlab_maneuver_start(&plan->maneuver, x, y, h);
        r->leg_start_s = t_s;
        plan->phase = PHASE_RUN;
    }
    (void)botlab_maneuver_step(&plan->maneuver, x, y, h, (float)(t_s - r->leg_start_s), &m);
    r->progress = m.progress;
    if (m.status == BOTLAB_MANEUVER_RUNNING) {
        const botlab_drive_command_t c = body_command(s->command.mode, m.vx_m_s, m.wz_rad_s);
        send(out, &c);
    } else {
        end_leg(plan, maneuver_outcome(m.status), out);
    }
}

static void record(botlab_plan_t *plan, double t_s, const botlab_path_follower_output_t *f)
{
    if (plan->trace_rows < plan->trace_capacity) {
        botlab_plan_follow_sample_t *sample = &plan->trace[plan->trace_rows++];
        sample->time_s = t_s;
        sample->v_m_s = f->v_m_s;
        sample->w_rad_s = f->w_rad_s;
        sample->cross_track_m = f->cross_track_m;
        sample->status = (int32_t)f->status;
    }
}

static void follow_tick(botlab_plan_t *plan, const botlab_pose_t *pose, double t_s, botlab_plan_output_t *out)
{
    const botlab_plan_step_t *s = &plan->steps[plan->index];
    botlab_plan_result_t *r = &plan->results[plan->index];
    botlab_path_follower_output_t f;
    botlab_pose_t wrapped = *pose;
    if (plan->phase == PHASE_LEAD) {
        r->leg_start_s = t_s;
        plan->phase = PHASE_RUN;
    }
    if (t_s - r->leg_start_s >= s->duration_s - BOTLAB_PLAN_TIME_EPS_S) {
        end_leg(plan, BOTLAB_PLAN_TIMED_OUT, out);
        return;
    }
    /* the follower works on the wrapped heading alone */
    wrapped.heading_unwrapped_rad = pose->heading_rad;
    (void)botlab_path_follower_step(s->follower, &wrapped, (float)plan->period_s, &f);
    record(plan, t_s, &f);
    if (f.status == BOTLAB_PATH_ABORTED) {
        end_leg(plan, BOTLAB_PLAN_ABORTED, out);
        return;
    }
    if (f.status == BOTLAB_PATH_REACHED && r->reached_s < 0.0) {
        r->reached_s = t_s;
    }
    if (r->reached_s >= 0.0 && f.v_m_s == 0.0f && f.w_rad_s == 0.0f) {
        end_leg(plan, BOTLAB_PLAN_COMPLETED, out);
        return;
    }
    {
        const botlab_drive_command_t c = body_command(s->command.mode, f.v_m_s, f.w_rad_s);
        send(out, &c);
    }
}

/* The phase's ticks are counted; true when the step is over after this tick. */
static bool counted_out(botlab_plan_t *plan)
{
    plan->phase_ticks += 1;
    return plan->phase_ticks >= plan->phase_length;
}

/* HOLD or WAIT: true when the step is over after this tick. */
static bool timed_tick(botlab_plan_t *plan, const botlab_plan_step_t *s, botlab_plan_output_t *out)
{
    if (counted_out(plan)) {
        plan->results[plan->index].outcome = BOTLAB_PLAN_COMPLETED;
        return true;
    }
    if (s->kind == BOTLAB_PLAN_HOLD) {
        send(out, &s->command);
    } else {
        out->keep_last = true;
    }
    return false;
}

/* MANEUVER or FOLLOW: true when the step is over after this tick. */
static bool leg_tick(botlab_plan_t *plan, const botlab_plan_step_t *s, const botlab_pose_t *pose, double t_s,
                     botlab_plan_output_t *out)
{
    if (plan->phase == PHASE_LEAD && !counted_out(plan)) {
        return false; /* still leading in; the lead's last tick falls through to the leg */
    }
    if (plan->phase == PHASE_LEAD || plan->phase == PHASE_RUN) {
        if (s->kind == BOTLAB_PLAN_MANEUVER) {
            maneuver_tick(plan, pose, t_s, out);
        } else {
            follow_tick(plan, pose, t_s, out);
        }
        return plan->phase == PHASE_SETTLE && plan->phase_length == 0;
    }
    if (counted_out(plan)) {
        return true;
    }
    {
        const botlab_drive_command_t stop = body_command(s->command.mode, 0.0f, 0.0f);
        send(out, &stop);
    }
    return false;
}

static void clear_output(const botlab_plan_t *plan, botlab_plan_output_t *out)
{
    out->count = 0;
    out->keep_last = false;
    out->done = plan->done;
}

botlab_status_t botlab_plan_start(botlab_plan_t *plan, double t_s, botlab_plan_output_t *out)
{
    if (plan == NULL || out == NULL) {
        return BOTLAB_ERR_NULL;
    }
    clear_output(plan, out);
    if (plan->started) {
        return BOTLAB_ERR_RANGE;
    }
    if (!botlab_isfinite(t_s)) {
        return BOTLAB_ERR_NONFINITE;
    }
    plan->started = true;
    if (!plan->done) {
        enter(plan, t_s, out);
    }
    out->done = plan->done;
    return BOTLAB_OK;
}

botlab_status_t botlab_plan_step(botlab_plan_t *plan, double t_s, const botlab_pose_t *pose,
                                 botlab_plan_output_t *out)
{
    const botlab_plan_step_t *s;
    botlab_plan_result_t *r;
    bool over;
    if (plan == NULL || pose == NULL || out == NULL) {
        return BOTLAB_ERR_NULL;
    }
    clear_output(plan, out);
    if (!plan->started) {
        return BOTLAB_ERR_RANGE;
    }
    if (!botlab_isfinite(t_s)) {
        return BOTLAB_ERR_NONFINITE;
    }
    if (plan->done) {
        return BOTLAB_OK;
    }
    s = &plan->steps[plan->index];
    r = &plan->results[plan->index];
    plan->ticks += 1;
    if (r->start_s < 0.0) {
        r->start_s = t_s;
    }
    r->end_s = t_s;
    r->rows += 1;
    if (s->kind == BOTLAB_PLAN_HOLD || s->kind == BOTLAB_PLAN_WAIT) {
        over = timed_tick(plan, s, out);
    } else {
        over = leg_tick(plan, s, pose, t_s, out);
    }
    if (over && plan->phase == PHASE_FAULT_STOP) {
        plan->failed = true;
        plan->done = true;
    } else if (over) {
        plan->index += 1;
        enter(plan, t_s, out);
    }
    out->done = plan->done;
    return BOTLAB_OK;
}
