/* The plan: a host program stepped at the control ticks (sim_plan.h). */
#include "sim_internal.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

enum { PHASE_LEAD = 0, PHASE_RUN = 1, PHASE_SETTLE = 2, PHASE_FAULT_STOP = 3 };

static botlab_status_t check_step(const botlab_sim_plan_step_t *s, botlab_field_path_t *where)
{
    botlab_status_t st;
    if (s->kind < 0 || s->kind >= BOTLAB_SIM_PLAN_KIND_COUNT) {
        return botlab_field_path_set(where, BOTLAB_ERR_MODE, "kind");
    }
    if ((unsigned)s->command.mode >= (unsigned)BOTLAB_DRIVE_MODE_COUNT) {
        return botlab_field_path_set(where, BOTLAB_ERR_MODE, "command.mode");
    }
    if (!botlab_sim_command_finite(&s->command)) {
        return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "command");
    }
    if (!isfinite(s->duration_s)) return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "duration_s");
    if (s->duration_s < 0.0) return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "duration_s");
    if (!isfinite(s->settle_s)) return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "settle_s");
    if (s->settle_s < 0.0) return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "settle_s");
    if (s->kind == BOTLAB_SIM_PLAN_HOLD || s->kind == BOTLAB_SIM_PLAN_WAIT) {
        return BOTLAB_OK;
    }
    if (s->lead_ticks < 1u) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "lead_ticks");
    }
    if (s->kind == BOTLAB_SIM_PLAN_MANEUVER) {
        st = botlab_maneuver_validate(&s->maneuver, where);
        return st == BOTLAB_OK ? st : botlab_field_path_prefix(where, st, "maneuver");
    }
    if (s->follower == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "follower");
    }
    return BOTLAB_OK;
}

botlab_status_t botlab_sim_plan_validate(const botlab_sim_plan_step_t *steps, uint32_t count,
                                         botlab_field_path_t *where)
{
    uint32_t i;
    if (count > 0 && steps == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "steps");
    }
    for (i = 0; i < count; ++i) {
        const botlab_status_t st = check_step(&steps[i], where);
        if (st != BOTLAB_OK) {
            return botlab_sim_path_prefix_index(where, st, "steps", i);
        }
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_plan_init(botlab_sim_plan_t *plan, const botlab_sim_plan_step_t *steps,
                                     uint32_t count, botlab_sim_plan_result_t *results,
                                     botlab_sim_follow_sample_t *trace, uint32_t trace_capacity)
{
    uint32_t i;
    botlab_status_t st;
    if (plan == NULL || (count > 0 && results == NULL) || (trace == NULL && trace_capacity > 0)) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_plan_validate(steps, count, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    memset(plan, 0, sizeof(*plan));
    plan->steps = steps;
    plan->count = count;
    plan->results = results;
    plan->trace = trace;
    plan->trace_capacity = trace_capacity;
    for (i = 0; i < count; ++i) {
        memset(&results[i], 0, sizeof(results[i]));
        results[i].outcome = BOTLAB_SIM_PLAN_NOT_RUN;
        results[i].start_s = results[i].end_s = results[i].leg_start_s = results[i].reached_s = -1.0;
    }
    plan->done = count == 0;
    return BOTLAB_OK;
}

double botlab_sim_plan_max_duration_s(const botlab_sim_plan_t *plan, double period_s)
{
    double total = 0.0;
    uint32_t i;
    if (plan == NULL) {
        return 0.0;
    }
    for (i = 0; i < plan->count; ++i) {
        const botlab_sim_plan_step_t *s = &plan->steps[i];
        if (s->kind == BOTLAB_SIM_PLAN_HOLD || s->kind == BOTLAB_SIM_PLAN_WAIT) {
            total += s->duration_s;
        } else {
            const double limit_s = s->kind == BOTLAB_SIM_PLAN_MANEUVER ? (double)s->maneuver.time_limit_s
                                                                      : s->duration_s;
            total += ((double)s->lead_ticks + 2.0) * period_s + limit_s + s->settle_s;
        }
        total += period_s;
    }
    return total;
}

static uint32_t ticks_of(double duration_s, double period_s)
{
    return (uint32_t)llround(duration_s / period_s);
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

static void send(botlab_sim_t *sim, const botlab_drive_command_t *c)
{
    (void)botlab_firmware_command(&sim->fw, c);
}

/* The step at plan->index starts: HOLD sends its command, a FOLLOW's
 * follower starts afresh.  Steps of no ticks (a zero hold) end here. */
static void enter(botlab_sim_t *sim, botlab_sim_plan_t *plan, double t_s, uint32_t next_row)
{
    while (plan->index < plan->count) {
        const botlab_sim_plan_step_t *s = &plan->steps[plan->index];
        botlab_sim_plan_result_t *r = &plan->results[plan->index];
        plan->phase = PHASE_LEAD;
        plan->phase_ticks = 0;
        r->first_row = next_row;
        r->rows = 0;
        if (s->kind == BOTLAB_SIM_PLAN_HOLD || s->kind == BOTLAB_SIM_PLAN_WAIT) {
            if (s->kind == BOTLAB_SIM_PLAN_HOLD) {
                send(sim, &s->command);
            }
            plan->phase_length = ticks_of(s->duration_s, sim->period_s);
            if (plan->phase_length == 0) {
                r->outcome = BOTLAB_SIM_PLAN_COMPLETED;
                r->start_s = r->end_s = t_s;
                plan->index += 1;
                continue;
            }
        } else {
            plan->phase_length = s->lead_ticks;
            if (s->kind == BOTLAB_SIM_PLAN_FOLLOW) {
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
static void end_leg(botlab_sim_t *sim, botlab_sim_plan_t *plan, int32_t outcome)
{
    const botlab_sim_plan_step_t *s = &plan->steps[plan->index];
    const botlab_drive_command_t stop = body_command(s->command.mode, 0.0f, 0.0f);
    send(sim, &stop);
    plan->results[plan->index].outcome = outcome;
    plan->phase_ticks = 0;
    if (s->kind == BOTLAB_SIM_PLAN_MANEUVER && outcome == BOTLAB_SIM_PLAN_TIMED_OUT) {
        plan->phase = PHASE_FAULT_STOP;
        plan->phase_length = 1;
    } else {
        plan->phase = PHASE_SETTLE;
        plan->phase_length = ticks_of(s->settle_s, sim->period_s);
    }
}

static int32_t maneuver_outcome(botlab_maneuver_status_t status)
{
    switch (status) {
    case BOTLAB_MANEUVER_DONE: return BOTLAB_SIM_PLAN_COMPLETED;
    case BOTLAB_MANEUVER_GAVE_UP: return BOTLAB_SIM_PLAN_GAVE_UP;
    default: return BOTLAB_SIM_PLAN_TIMED_OUT;
    }
}

static void maneuver_tick(botlab_sim_t *sim, botlab_sim_plan_t *plan, const botlab_sim_log_row_t *row, double t_s)
{
    const botlab_sim_plan_step_t *s = &plan->steps[plan->index];
    botlab_sim_plan_result_t *r = &plan->results[plan->index];
    botlab_maneuver_output_t out;
    const float x = (float)row->odo_x_m, y = (float)row->odo_y_m, h = (float)row->odo_heading_unwrapped_rad;
    if (plan->phase == PHASE_LEAD) {
        (void)botlab_maneuver_start(&plan->maneuver, x, y, h);
        r->leg_start_s = t_s;
        plan->phase = PHASE_RUN;
    }
    (void)botlab_maneuver_step(&plan->maneuver, x, y, h, (float)(t_s - r->leg_start_s), &out);
    r->progress = out.progress;
    if (out.status == BOTLAB_MANEUVER_RUNNING) {
        const botlab_drive_command_t c = body_command(s->command.mode, out.vx_m_s, out.wz_rad_s);
        send(sim, &c);
    } else {
        end_leg(sim, plan, maneuver_outcome(out.status));
    }
}

static void record(botlab_sim_plan_t *plan, double t_s, const botlab_path_follower_output_t *out)
{
    if (plan->trace_rows < plan->trace_capacity) {
        botlab_sim_follow_sample_t *f = &plan->trace[plan->trace_rows++];
        f->time_s = t_s;
        f->v_m_s = out->v_m_s;
        f->w_rad_s = out->w_rad_s;
        f->cross_track_m = out->cross_track_m;
        f->status = (int32_t)out->status;
    }
}

static void follow_tick(botlab_sim_t *sim, botlab_sim_plan_t *plan, const botlab_sim_log_row_t *row, double t_s)
{
    const botlab_sim_plan_step_t *s = &plan->steps[plan->index];
    botlab_sim_plan_result_t *r = &plan->results[plan->index];
    botlab_path_follower_output_t out;
    botlab_pose_t pose;
    if (plan->phase == PHASE_LEAD) {
        r->leg_start_s = t_s;
        plan->phase = PHASE_RUN;
    }
    if (t_s - r->leg_start_s >= s->duration_s - BOTLAB_SIM_TIME_EPS_S) {
        end_leg(sim, plan, BOTLAB_SIM_PLAN_TIMED_OUT);
        return;
    }
    pose.x_m = (float)row->odo_x_m;
    pose.y_m = (float)row->odo_y_m;
    pose.heading_rad = pose.heading_unwrapped_rad = (float)row->odo_heading_rad;
    (void)botlab_path_follower_step(s->follower, &pose, (float)sim->period_s, &out);
    record(plan, t_s, &out);
    if (out.status == BOTLAB_PATH_ABORTED) {
        end_leg(sim, plan, BOTLAB_SIM_PLAN_ABORTED);
        return;
    }
    if (out.status == BOTLAB_PATH_REACHED && r->reached_s < 0.0) {
        r->reached_s = t_s;
    }
    if (r->reached_s >= 0.0 && out.v_m_s == 0.0f && out.w_rad_s == 0.0f) {
        end_leg(sim, plan, BOTLAB_SIM_PLAN_COMPLETED);
        return;
    }
    {
        const botlab_drive_command_t c = body_command(s->command.mode, out.v_m_s, out.w_rad_s);
        send(sim, &c);
    }
}

/* The phase's ticks are counted; true when the step is over after this tick. */
static bool counted_out(botlab_sim_plan_t *plan)
{
    plan->phase_ticks += 1;
    return plan->phase_ticks >= plan->phase_length;
}

void botlab_sim_plan_tick(botlab_sim_t *sim, double t_s, uint32_t row_index)
{
    botlab_sim_plan_t *plan = sim->plan;
    const botlab_sim_plan_step_t *s;
    botlab_sim_plan_result_t *r;
    bool over = false;
    if (plan == NULL || plan->done) {
        return;
    }
    s = &plan->steps[plan->index];
    r = &plan->results[plan->index];
    if (r->start_s < 0.0) {
        r->start_s = t_s;
    }
    r->end_s = t_s;
    r->rows += 1;
    if (s->kind == BOTLAB_SIM_PLAN_HOLD || s->kind == BOTLAB_SIM_PLAN_WAIT) {
        over = counted_out(plan);
        if (over) {
            r->outcome = BOTLAB_SIM_PLAN_COMPLETED;
        } else if (s->kind == BOTLAB_SIM_PLAN_HOLD) {
            send(sim, &s->command);
        } else if (sim->fw.drive.has_command) {
            const botlab_drive_command_t last = sim->fw.drive.command;
            send(sim, &last);
        }
    } else if (plan->phase == PHASE_LEAD && !counted_out(plan)) {
        over = false; /* still leading in; the lead's last tick falls through to the leg */
    } else if (plan->phase == PHASE_LEAD || plan->phase == PHASE_RUN) {
        if (s->kind == BOTLAB_SIM_PLAN_MANEUVER) {
            maneuver_tick(sim, plan, &sim->last_row, t_s);
        } else {
            follow_tick(sim, plan, &sim->last_row, t_s);
        }
        over = plan->phase == PHASE_SETTLE && plan->phase_length == 0;
    } else {
        over = counted_out(plan);
        if (!over) {
            const botlab_drive_command_t stop = body_command(s->command.mode, 0.0f, 0.0f);
            send(sim, &stop);
        }
    }
    if (!over) {
        return;
    }
    if (plan->phase == PHASE_FAULT_STOP) {
        plan->failed = true;
        plan->done = true;
        return;
    }
    plan->index += 1;
    enter(sim, plan, t_s, row_index + 1);
}

void botlab_sim_plan_start(botlab_sim_t *sim, botlab_sim_plan_t *plan)
{
    sim->plan = plan;
    if (plan != NULL && !plan->done) {
        enter(sim, plan, botlab_sim_time_s(sim), 0);
    }
}
