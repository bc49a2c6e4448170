/* The fault table, wholly: one row per fault kind (k_faults, at the end),
 * each its name, what its event's fields mean, what happens (the docs'
 * text) and the hooks the sim calls through (sim_internal.h): the event's
 * check, its start, its effect on the loop (a tick taken away), on the
 * motors' supply, on the counter reads, and its end at the physics
 * boundaries.  Row i is event kind BOTLAB_SIM_EVENT_FIRST_FAULT + i (sim.h),
 * and its state is slot i of sim->fault (botlab_sim_fault_state_t), so a new
 * fault is its hooks and its row here, nothing elsewhere: the binding, the
 * Python Schedule and the docs' table read the rows at run time.  Hooks run
 * in row order; their effects on a read add (mod 2^32), so the order does
 * not change a count. */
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

/* A row: what callers see (sim.h) and what the sim calls. */
typedef struct {
    botlab_sim_fault_info_t info;
    sim_fault_ops_t ops;
} sim_fault_row_t;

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


/* The rows, in kind order (row i: kind BOTLAB_SIM_EVENT_FIRST_FAULT + i;
 * a row's place is its kind, so append new ones).  Params and doc: sim.h,
 * botlab_sim_fault_info_t; a hook not named is not called. */
static const sim_fault_row_t k_faults[] = {
    {{"ENCODER_GLITCH", "wheel:wheel", "counts:integer", "",
      "the next counter read of `wheel` is off by `counts` (an integer, 0 < |counts| < 2^31), "
      "mod 2^32; the counter itself is untouched, so the read after is right (a corrupted transfer, "
      "not lost counts)"},
     {.validate = glitch_validate, .start = glitch_start, .sensors = glitch_sensors}},
    {{"LOOP_OVERRUN", "missed_ticks:integer=2", "", "",
      "the next `missed_ticks` (1-1000) ticks do not happen (the loop is busy elsewhere): the duties "
      "are held, no row is logged, and the tick after measures dt = (missed + 1) T (2: three periods), "
      "plus jitter; the timer grid and the jitter stream are kept"},
     {.validate = overrun_validate, .start = overrun_start, .tick = overrun_tick}},
    {{"BROWNOUT", "", "voltage_v:number", "duration_s:number",
      "the motors see min(V_t, `voltage_v`) (finite, >= 0) from the first tick at or after t until "
      "the first tick at or after t + `duration_s` (> 0; the battery is stepped at the ticks); its own "
      "charge and sag go on; the board is assumed to stay up; the log's `battery_v` is the capped "
      "supply; a second one replaces the first"},
     {.validate = brownout_validate, .start = brownout_start, .supply = brownout_supply}},
    {{"STALL", "wheels:wheels", "", "duration_s:number",
      "`wheels` (left, right, both) held still: rim and contact point do not move, the motor draws its "
      "stall current, the encoder stops; released from rest at the first physics boundary at or after "
      "t + `duration_s` (> 0); a jammed gearbox, a wheel pressed into an obstacle (a real wall is the "
      "world's); a second one replaces the first; no fast path while held"},
     {.validate = stall_validate, .start = stall_start, .step = stall_step, .general = stall_general}},
    {{"STUCK_ENCODER", "wheel:wheel", "", "duration_s:number",
      "the counter of `wheel` counts no edges from the first physics boundary at or after t until the "
      "first at or after t + `duration_s` (> 0): every read in between is the count at the start "
      "(a loose connector, a fouled code wheel); after, it counts on from that frozen value: the edges "
      "missed are lost for good, as a quadrature counter cannot know them (no jump at the resume; the "
      "odometry stays short by the wheel's travel meanwhile); a second one on a frozen wheel replaces "
      "its end; no fast path while frozen"},
     {.validate = stuck_validate, .start = stuck_start, .sensors = stuck_sensors, .step = stuck_step,
      .general = stuck_general}},
};

#define SIM_FAULT_COUNT ((uint32_t)(sizeof(k_faults) / sizeof(k_faults[0])))
_Static_assert(sizeof(k_faults) / sizeof(k_faults[0]) <= BOTLAB_SIM_MAX_FAULTS,
               "more fault rows than BOTLAB_SIM_MAX_FAULTS (sim.h) has state slots for");

uint32_t botlab_sim_fault_count(void)
{
    return SIM_FAULT_COUNT;
}

const botlab_sim_fault_info_t *botlab_sim_fault_info(uint32_t row)
{
    return row < SIM_FAULT_COUNT ? &k_faults[row].info : NULL;
}

int32_t botlab_sim_fault_kind(const char *name)
{
    uint32_t i;
    if (name == NULL) {
        return -1;
    }
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        if (strcmp(k_faults[i].info.name, name) == 0) {
            return (int32_t)BOTLAB_SIM_EVENT_FIRST_FAULT + (int32_t)i;
        }
    }
    return -1;
}

bool botlab_sim_is_fault(int32_t kind)
{
    return kind >= (int32_t)BOTLAB_SIM_EVENT_FIRST_FAULT &&
           kind - (int32_t)BOTLAB_SIM_EVENT_FIRST_FAULT < (int32_t)SIM_FAULT_COUNT;
}

/* The row of a fault kind (botlab_sim_is_fault(kind) holds). */
static uint32_t row_of(int32_t kind)
{
    return (uint32_t)(kind - (int32_t)BOTLAB_SIM_EVENT_FIRST_FAULT);
}

botlab_status_t botlab_sim_fault_validate(const botlab_sim_event_t *e, botlab_field_path_t *where)
{
    if (!botlab_sim_is_fault(e->kind) || k_faults[row_of(e->kind)].ops.validate == NULL) {
        return BOTLAB_OK;
    }
    return k_faults[row_of(e->kind)].ops.validate(e, where);
}

void botlab_sim_fault_start(botlab_sim_t *sim, const botlab_sim_event_t *e)
{
    if (botlab_sim_is_fault(e->kind) && k_faults[row_of(e->kind)].ops.start != NULL) {
        const uint32_t row = row_of(e->kind);
        k_faults[row].ops.start(sim, &sim->fault[row], e);
    }
}

bool botlab_sim_faults_tick(botlab_sim_t *sim)
{
    uint32_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        if (k_faults[i].ops.tick != NULL && !k_faults[i].ops.tick(sim, &sim->fault[i])) {
            return false;
        }
    }
    return true;
}

double botlab_sim_faults_supply(botlab_sim_t *sim, double t_s, double supply_v)
{
    uint32_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        if (k_faults[i].ops.supply != NULL) {
            k_faults[i].ops.supply(&sim->fault[i], t_s, &supply_v);
        }
    }
    return supply_v;
}

void botlab_sim_faults_sensors(botlab_sim_t *sim, uint32_t counts[2])
{
    uint32_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        if (k_faults[i].ops.sensors != NULL) {
            k_faults[i].ops.sensors(sim, &sim->fault[i], counts);
        }
    }
}

void botlab_sim_faults_step(botlab_sim_t *sim, double t_s)
{
    uint32_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        if (k_faults[i].ops.step != NULL) {
            k_faults[i].ops.step(sim, &sim->fault[i], t_s);
        }
    }
}

bool botlab_sim_faults_general(const botlab_sim_t *sim)
{
    uint32_t i;
    for (i = 0; i < SIM_FAULT_COUNT; ++i) {
        if (k_faults[i].ops.general != NULL && k_faults[i].ops.general(&sim->fault[i])) {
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
