/* Time: the control ticks (what the board's main loop does) and the run
 * loop that places them among the physics steps (sim.h). */
#include "sim_internal.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

/* The battery's charge and terminal voltage follow the mean motor current
 * of the last control period: the voltage the motors see changes at the
 * ticks, with the duties.  (Updating it every physics step would chain the
 * whole step through the battery, serialising the two wheels.) */
static void battery_tick(botlab_sim_t *sim, double t_s)
{
    if (sim->battery_s > 0.0) {
        botlab_sim_battery_step(&sim->battery, sim->battery_as / sim->battery_s, sim->battery_s);
    }
    sim->battery_as = 0.0;
    sim->battery_s = 0.0;
    sim->supply_v = botlab_sim_faults_supply(sim, t_s, sim->battery.terminal_v);
    sim->battery_scale = sim->supply_v * sim->battery.inv_nominal_v;
}

static double clamp_duty(float duty)
{
    /* The core promises finite duties in [-1, 1]; the plant enforces it too,
     * as an H-bridge would. */
    double d = (double)duty;
    if (!isfinite(d)) {
        return 0.0;
    }
    return d > 1.0 ? 1.0 : (d < -1.0 ? -1.0 : d);
}

/* What the board hands the firmware at a tick at t_s: the counters as the
 * faults let them be read, the measured dt, the gyro. */
static void firmware_input(botlab_sim_t *sim, double t_s, const botlab_sim_imu_reading_t *gyro,
                           botlab_firmware_input_t *in)
{
    const botlab_sim_config_t *cfg = &sim->cfg;
    double dt_s = sim->ticks == 0 ? sim->period_s : t_s - sim->last_tick_s;
    if (cfg->timer_resolution_s > 0.0) {
        dt_s = cfg->timer_resolution_s * nearbyint(dt_s / cfg->timer_resolution_s);
    }
    uint32_t counts[2];
    counts[LEFT] = botlab_sim_encoder_raw(&sim->encoder[LEFT]);
    counts[RIGHT] = botlab_sim_encoder_raw(&sim->encoder[RIGHT]);
    botlab_sim_faults_sensors(sim, counts);
    memset(in, 0, sizeof(*in));
    in->left_count = counts[LEFT];
    in->right_count = counts[RIGHT];
    in->measured_dt_s = (float)dt_s;
    in->gyro_new_sample = gyro->new_samples > 0;
    in->gyro_z_rad_s = (float)gyro->gyro_z_rad_s;
}

/* Returns false for a tick a fault took away (no firmware step, no row). */
static bool control_tick(botlab_sim_t *sim, double t_s, botlab_sim_log_row_t *row)
{
    botlab_firmware_input_t in;
    botlab_sim_imu_reading_t gyro;
    const botlab_sim_config_t *cfg = &sim->cfg;

    if (sim->next_event < sim->event_count) {
        botlab_sim_apply_events(sim, t_s);
    }
    if (!botlab_sim_faults_tick(sim)) {
        return false; /* a tick a fault took away (a loop overrun) */
    }
    botlab_sim_body_resync(&sim->body);
    battery_tick(sim, t_s);
    gyro = botlab_sim_imu_read(&sim->imu);
    firmware_input(sim, t_s, &gyro, &in);
    if (!sim->board_outside) {
        (void)botlab_firmware_step(&sim->fw, &in, &sim->out);
        /* H-bridge duty to the wheel's forward sense, through the wiring. */
        sim->duty[LEFT] = clamp_duty(sim->out.duty_left) * (double)cfg->left_motor.polarity;
        sim->duty[RIGHT] = clamp_duty(sim->out.duty_right) * (double)cfg->right_motor.polarity;
    }
    botlab_sim_log_fill(&sim->last_row, sim, &in, &gyro, t_s);
    if (row != NULL) {
        *row = sim->last_row;
    }
    sim->last_tick_s = t_s;
    sim->ticks += 1;
    sim->next_tick_s = botlab_sim_jitter_next_s(&sim->jitter);
    return true;
}

/* The log being written by an advance(). */
typedef struct {
    botlab_sim_log_row_t *rows;
    uint32_t capacity, written;
    bool overflow;
} sim_log_sink_t;

static void tick_into(botlab_sim_t *sim, double t_s, sim_log_sink_t *sink)
{
    botlab_sim_log_row_t *row = sink->written < sink->capacity ? &sink->rows[sink->written] : NULL;
    if (control_tick(sim, t_s, row)) {
        if (row != NULL) {
            ++sink->written;
        } else {
            sink->overflow = true;
        }
        if (sim->plan != NULL) {
            botlab_sim_plan_tick(sim, t_s);
        }
    }
}

/* The factors of a piece from t_s of length span_s: the whole step's, the
 * first piece of a step split at a tick (its second piece goes to
 * pieces[1]), or (a second tick in one step) their own. */
static void physics_piece(botlab_sim_t *sim, double t0, double t_s, double span_end_s, bool whole,
                          botlab_sim_wheel_factors_t pieces[2][2], bool *split)
{
    if (whole) {
        botlab_sim_physics_step(sim, t0, sim->factors);
    } else if (t_s == t0) {
        botlab_sim_split_factors(sim, span_end_s - t0, pieces[0], pieces[1]);
        botlab_sim_physics_step(sim, t_s, pieces[0]);
        *split = true;
    } else {
        /* a second tick in one step (control faster than physics) */
        botlab_sim_wheel_factors_t f[2];
        botlab_sim_wheel_factors(&sim->wheel[0], span_end_s - t_s, &f[0]);
        botlab_sim_wheel_factors(&sim->wheel[1], span_end_s - t_s, &f[1]);
        botlab_sim_physics_step(sim, t_s, f);
        *split = false;
    }
}

/* One physics step [t0, t1) with the ticks that fall in it: the step is
 * cut at each tick, so the duties change exactly there. */
static void general_step(botlab_sim_t *sim, sim_log_sink_t *sink)
{
    const double t0 = (double)sim->step * sim->h_s;
    const double t1 = (double)(sim->step + 1) * sim->h_s;
    double t = t0;
    botlab_sim_wheel_factors_t pieces[2][2];
    bool split = false;
    while (sim->next_tick_s <= t1 + BOTLAB_SIM_TIME_EPS_S) {
        double tick = sim->next_tick_s;
        if (tick > t1 - BOTLAB_SIM_TIME_EPS_S) {
            tick = t1;
        }
        if (tick > t + BOTLAB_SIM_TIME_EPS_S) {
            physics_piece(sim, t0, t, tick, t == t0 && tick == t1, pieces, &split);
            t = tick;
        }
        tick_into(sim, t, sink);
    }
    if (t == t0) {
        botlab_sim_physics_step(sim, t0, sim->factors);
    } else if (t1 > t + BOTLAB_SIM_TIME_EPS_S) {
        if (split) {
            botlab_sim_physics_step(sim, t, pieces[1]);
        } else {
            physics_piece(sim, t0, t, t1, false, pieces, &split);
        }
    }
    sim->step += 1;
}

/* Steps done by the fast run from here (0: take the general step). */
static int64_t fast_steps(botlab_sim_t *sim, int64_t remaining)
{
    int64_t free;
    /* The fast path knows neither regions, a hand turn nor a fault acting
     * between the ticks (a held wheel, a frozen counter). */
    if (sim->cfg.region_count != 0 || sim->hand_turn_rad_s != 0.0 || botlab_sim_faults_general(sim)) {
        return 0;
    }
    free = botlab_sim_free_steps(sim, (double)sim->step * sim->h_s);
    if (free > remaining) {
        free = remaining;
    }
    return free > 0 ? botlab_sim_run_fast(sim, free) : 0;
}

botlab_status_t botlab_sim_advance(botlab_sim_t *sim, double duration_s, botlab_sim_log_row_t *log,
                                   uint32_t capacity, uint32_t *rows)
{
    int64_t n, k;
    sim_log_sink_t sink = {log, capacity, 0, false};
    if (rows != NULL) {
        *rows = 0;
    }
    if (sim == NULL || (log == NULL && capacity > 0)) {
        return BOTLAB_ERR_NULL;
    }
    if (!isfinite(duration_s)) {
        return BOTLAB_ERR_NONFINITE;
    }
    if (duration_s < 0.0) {
        return BOTLAB_ERR_RANGE;
    }
    n = (int64_t)llround(duration_s / sim->h_s);
    for (k = 0; k < n; ++k) {
        const int64_t done = fast_steps(sim, n - k);
        if (done > 0) {
            sim->step += done;
            k += done - 1;
            continue;
        }
        general_step(sim, &sink);
        if (sim->plan != NULL && sim->plan->done) {
            break;
        }
    }
    if (rows != NULL) {
        *rows = sink.written;
    }
    return sink.overflow ? BOTLAB_ERR_RANGE : BOTLAB_OK;
}

botlab_status_t botlab_sim_run(botlab_sim_t *sim, const botlab_sim_event_t *events, uint32_t event_count,
                               double duration_s, botlab_sim_log_row_t *log, uint32_t capacity,
                               uint32_t *rows)
{
    botlab_status_t st;
    if (rows != NULL) {
        *rows = 0;
    }
    if (sim == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_set_schedule(sim, events, event_count);
    if (st != BOTLAB_OK) {
        return st;
    }
    return botlab_sim_advance(sim, duration_s, log, capacity, rows);
}

botlab_status_t botlab_sim_run_plan(botlab_sim_t *sim, botlab_plan_t *plan, botlab_sim_log_row_t *log,
                                    uint32_t capacity, uint32_t *rows)
{
    botlab_status_t st;
    if (rows != NULL) {
        *rows = 0;
    }
    if (sim == NULL || plan == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_plan_start(sim, plan);
    if (st != BOTLAB_OK) {
        return st;
    }
    st = botlab_sim_advance(sim, botlab_plan_max_duration_s(plan), log, capacity, rows);
    sim->plan = NULL;
    return st;
}

uint32_t botlab_sim_max_rows(const botlab_sim_t *sim, double duration_s)
{
    /* Ticks stay within T/4 of their grid points, so a span of D holds at
     * most D / T + 2 of them (+1 for rounding). */
    double n;
    if (!(duration_s >= 0.0) || !isfinite(duration_s)) {
        return 0;
    }
    n = floor(duration_s / sim->period_s) + 3.0;
    return n > 4294967295.0 ? 4294967295u : (uint32_t)n;
}

double botlab_sim_time_s(const botlab_sim_t *sim)
{
    return (double)sim->step * sim->h_s;
}

const botlab_sim_log_row_t *botlab_sim_last_row(const botlab_sim_t *sim)
{
    return &sim->last_row;
}
