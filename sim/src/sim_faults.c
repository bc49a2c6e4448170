/* The fault table's behaviour: one entry per row of sim.h's
 * BOTLAB_SIM_FAULT_ROWS, each a set of hooks the sim calls through
 * (sim_internal.h): the event's check, its start, its effect on the loop
 * (a tick taken away), on the motors' supply, on the counter reads, and its
 * end at the physics boundaries.  A fault's state is its own slot of
 * sim->fault (botlab_sim_fault_state_t), so a new fault is its row in sim.h
 * and its entry here.  Hooks run in row order; their effects on a read add
 * (mod 2^32), so the order does not change a count. */
#include "sim_internal.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

typedef struct {
    /* The event's own fields (time and kind are checked before). */
    botlab_status_t (*validate)(const botlab_sim_event_t *e, botlab_field_path_t *where);
    /* At the physics boundary or tick the event is applied at. */
    void (*start)(botlab_sim_t *sim, botlab_sim_fault_state_t *f, const botlab_sim_event_t *e);
    /* At a control tick at t_s, first: false takes the tick away. */
    bool (*tick)(botlab_sim_t *sim, botlab_sim_fault_state_t *f);
    /* At a tick, after the battery step: the supply the motors see. */
    void (*supply)(botlab_sim_fault_state_t *f, double t_s, double *supply_v);
    /* The counts the firmware reads at a tick (raw counter values in). */
    void (*sensors)(const botlab_sim_t *sim, botlab_sim_fault_state_t *f, uint32_t counts[2]);
    /* At the start of each general physics step at t_s: ends, plant effects. */
    void (*step)(botlab_sim_t *sim, botlab_sim_fault_state_t *f, double t_s);
    /* True while the fault needs every physics step to be a general one. */
    bool (*general)(const botlab_sim_fault_state_t *f);
} sim_fault_ops_t;

static botlab_status_t check_wheel(const botlab_sim_event_t *e, botlab_field_path_t *where)
{
    return e->value < 0 || e->value > 1 ? botlab_field_path_set(where, BOTLAB_ERR_MODE, "value") : BOTLAB_OK;
}

static botlab_status_t check_duration(const botlab_sim_event_t *e, botlab_field_path_t *where)
{
    if (!isfinite(e->duration_s)) return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "duration_s");
    if (e->duration_s <= 0.0) return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "duration_s");
    return BOTLAB_OK;
}

/* ENCODER_GLITCH: counts pending for the next read of a wheel. */
static botlab_status_t glitch_validate(const botlab_sim_event_t *e, botlab_field_path_t *where)
{
    const botlab_status_t st = check_wheel(e, where);
    if (st != BOTLAB_OK) return st;
    if (!isfinite(e->amount)) return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "amount");
    if (e->amount != floor(e->amount) || e->amount == 0.0 || fabs(e->amount) > 2147483647.0) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "amount");
    }
    return BOTLAB_OK;
}

static void glitch_start(botlab_sim_t *sim, botlab_sim_fault_state_t *f, const botlab_sim_event_t *e)
{
    (void)sim;
    /* The two's complement of a negative amount: mod 2^32 as the counter. */
    f->counts[e->value] += (uint32_t)(int64_t)e->amount;
}

static void glitch_sensors(const botlab_sim_t *sim, botlab_sim_fault_state_t *f, uint32_t counts[2])
{
    (void)sim;
    counts[LEFT] += f->counts[LEFT];
    counts[RIGHT] += f->counts[RIGHT];
    f->counts[LEFT] = f->counts[RIGHT] = 0u; /* once: the read after is right again */
}

#define ENCODER_GLITCH_OPS {glitch_validate, glitch_start, NULL, NULL, glitch_sensors, NULL, NULL}

/* LOOP_OVERRUN: ticks still to miss (value). */
static botlab_status_t overrun_validate(const botlab_sim_event_t *e, botlab_field_path_t *where)
{
    if (e->value < 1 || e->value > BOTLAB_SIM_MAX_OVERRUN_TICKS) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "value");
    }
    return BOTLAB_OK;
}

static void overrun_start(botlab_sim_t *sim, botlab_sim_fault_state_t *f, const botlab_sim_event_t *e)
{
    (void)sim;
    f->value += e->value;
}

static bool overrun_tick(botlab_sim_t *sim, botlab_sim_fault_state_t *f)
{
    if (f->value <= 0) {
        return true;
    }
    /* Still on the timer's grid: the tick after is where it would have been. */
    f->value -= 1;
    sim->next_tick_s = botlab_sim_jitter_next_s(&sim->jitter);
    return false;
}

#define LOOP_OVERRUN_OPS {overrun_validate, overrun_start, overrun_tick, NULL, NULL, NULL, NULL}

/* BROWNOUT: a supply cap (amount) until end_s, judged at the ticks. */
static botlab_status_t brownout_validate(const botlab_sim_event_t *e, botlab_field_path_t *where)
{
    if (!isfinite(e->amount)) return botlab_field_path_set(where, BOTLAB_ERR_NONFINITE, "amount");
    if (e->amount < 0.0) return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "amount");
    return check_duration(e, where);
}

static void brownout_start(botlab_sim_t *sim, botlab_sim_fault_state_t *f, const botlab_sim_event_t *e)
{
    (void)sim;
    f->active = true;
    f->amount = e->amount;
    f->end_s = e->time_s + e->duration_s;
}

static void brownout_supply(botlab_sim_fault_state_t *f, double t_s, double *supply_v)
{
    if (!f->active) {
        return;
    }
    if (t_s < f->end_s - BOTLAB_SIM_TIME_EPS_S) {
        *supply_v = fmin(*supply_v, f->amount);
    } else {
        f->active = false;
    }
}

#define BROWNOUT_OPS {brownout_validate, brownout_start, NULL, brownout_supply, NULL, NULL, NULL}

/* STALL: the plant holds the wheels of the mask (value) until end_s. */
static botlab_status_t stall_validate(const botlab_sim_event_t *e, botlab_field_path_t *where)
{
    if (e->value < 1 || e->value > 3) return botlab_field_path_set(where, BOTLAB_ERR_MODE, "value");
    return check_duration(e, where);
}

static void stall_start(botlab_sim_t *sim, botlab_sim_fault_state_t *f, const botlab_sim_event_t *e)
{
    f->active = true;
    f->value = e->value;
    f->end_s = e->time_s + e->duration_s;
    sim->held_mask = e->value;
}

static void stall_step(botlab_sim_t *sim, botlab_sim_fault_state_t *f, double t_s)
{
    if (f->active && t_s >= f->end_s - BOTLAB_SIM_TIME_EPS_S) {
        f->active = false;
        sim->held_mask = 0;
    }
}

static bool stall_general(const botlab_sim_fault_state_t *f)
{
    return f->active;
}

#define STALL_OPS {stall_validate, stall_start, NULL, NULL, NULL, stall_step, stall_general}

/* STUCK_ENCODER: per wheel, the counter's value at the start (counts) while
 * frozen, then the counts it lost (offset) for good. */
static botlab_status_t stuck_validate(const botlab_sim_event_t *e, botlab_field_path_t *where)
{
    const botlab_status_t st = check_wheel(e, where);
    return st != BOTLAB_OK ? st : check_duration(e, where);
}

static void stuck_start(botlab_sim_t *sim, botlab_sim_fault_state_t *f, const botlab_sim_event_t *e)
{
    const int w = e->value;
    if (!f->wheel_active[w]) {
        f->counts[w] = botlab_sim_encoder_raw(&sim->encoder[w]) + f->offset[w];
        f->wheel_active[w] = true;
    }
    f->wheel_end_s[w] = e->time_s + e->duration_s;
}

static void stuck_sensors(const botlab_sim_t *sim, botlab_sim_fault_state_t *f, uint32_t counts[2])
{
    int w;
    for (w = 0; w < 2; ++w) {
        /* As an offset to the raw count, so a glitch's counts add on top. */
        counts[w] += f->wheel_active[w] ? f->counts[w] - botlab_sim_encoder_raw(&sim->encoder[w]) : f->offset[w];
    }
}

static void stuck_step(botlab_sim_t *sim, botlab_sim_fault_state_t *f, double t_s)
{
    int w;
    for (w = 0; w < 2; ++w) {
        if (f->wheel_active[w] && t_s >= f->wheel_end_s[w] - BOTLAB_SIM_TIME_EPS_S) {
            /* Counting on from the frozen value: the edges missed are lost. */
            f->offset[w] = f->counts[w] - botlab_sim_encoder_raw(&sim->encoder[w]);
            f->wheel_active[w] = false;
        }
    }
}

static bool stuck_general(const botlab_sim_fault_state_t *f)
{
    return f->wheel_active[LEFT] || f->wheel_active[RIGHT];
}

#define STUCK_ENCODER_OPS {stuck_validate, stuck_start, NULL, NULL, stuck_sensors, stuck_step, stuck_general}

/* The table, by kind, from sim.h's rows: a row without its NAME_OPS entry
 * above does not compile. */
#define SIM_FAULT_OPS_ENTRY(V, name_, value_, value_param_, amount_param_, duration_param_, doc_) \
    [BOTLAB_SIM_EVENT_##name_] = name_##_OPS,
static const sim_fault_ops_t fault_ops[BOTLAB_SIM_EVENT_KIND_COUNT] = {
    BOTLAB_SIM_FAULT_ROWS(SIM_FAULT_OPS_ENTRY, unused)
};
#undef SIM_FAULT_OPS_ENTRY

/* The kinds of the fault rows, in row order. */
#define SIM_FAULT_KIND_ENTRY(V, name_, value_, value_param_, amount_param_, duration_param_, doc_) \
    BOTLAB_SIM_EVENT_##name_,
static const int32_t fault_kinds[] = {BOTLAB_SIM_FAULT_ROWS(SIM_FAULT_KIND_ENTRY, unused)};
#undef SIM_FAULT_KIND_ENTRY
#define SIM_FAULT_COUNT (sizeof(fault_kinds) / sizeof(fault_kinds[0]))

bool botlab_sim_is_fault(int32_t kind)
{
    return kind >= 0 && kind < BOTLAB_SIM_EVENT_KIND_COUNT && fault_ops[kind].validate != NULL;
}

botlab_status_t botlab_sim_fault_validate(const botlab_sim_event_t *e, botlab_field_path_t *where)
{
    return botlab_sim_is_fault(e->kind) ? fault_ops[e->kind].validate(e, where) : BOTLAB_OK;
}

void botlab_sim_fault_start(botlab_sim_t *sim, const botlab_sim_event_t *e)
{
    if (botlab_sim_is_fault(e->kind)) {
        fault_ops[e->kind].start(sim, &sim->fault[e->kind], e);
    }
}

bool botlab_sim_faults_tick(botlab_sim_t *sim)
{
    size_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        const int32_t k = fault_kinds[i];
        if (fault_ops[k].tick != NULL && !fault_ops[k].tick(sim, &sim->fault[k])) {
            return false;
        }
    }
    return true;
}

double botlab_sim_faults_supply(botlab_sim_t *sim, double t_s, double supply_v)
{
    size_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        const int32_t k = fault_kinds[i];
        if (fault_ops[k].supply != NULL) {
            fault_ops[k].supply(&sim->fault[k], t_s, &supply_v);
        }
    }
    return supply_v;
}

void botlab_sim_faults_sensors(botlab_sim_t *sim, uint32_t counts[2])
{
    size_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        const int32_t k = fault_kinds[i];
        if (fault_ops[k].sensors != NULL) {
            fault_ops[k].sensors(sim, &sim->fault[k], counts);
        }
    }
}

void botlab_sim_faults_step(botlab_sim_t *sim, double t_s)
{
    size_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        const int32_t k = fault_kinds[i];
        if (fault_ops[k].step != NULL) {
            fault_ops[k].step(sim, &sim->fault[k], t_s);
        }
    }
}

bool botlab_sim_faults_general(const botlab_sim_t *sim)
{
    size_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        const int32_t k = fault_kinds[i];
        if (fault_ops[k].general != NULL && fault_ops[k].general(&sim->fault[k])) {
            return true;
        }
    }
    return false;
}

void botlab_sim_faults_reset(botlab_sim_t *sim)
{
    memset(sim->fault, 0, sizeof(sim->fault));
    sim->held_mask = 0;
}
