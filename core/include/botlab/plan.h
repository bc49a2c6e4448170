/* The plan runner: a host program of held commands, waits, maneuvers
 * (maneuver.h) and path following (path_follower.h), stepped once per
 * control tick from that tick's odometry pose.  One sequencer for every
 * loop that runs a plan: the simulator's (sim_plan.h, inside one C call),
 * the link host's (botlab._core.Plan, tick by tick over the serial link)
 * and the board image's.  The core reads no clock: each step is given the
 * tick's time t_s (the time of the pose) and returns the commands to send,
 * which the firmware takes at its next tick.
 *
 * Every tick belongs to one step.  A step is entered after the last tick of
 * the one before (the first at botlab_plan_start, before the first tick):
 *   HOLD      command sent on entering and re-sent every tick (a streaming
 *             host keeps the firmware's command timeout from stopping it),
 *             for lround(duration_s / T) ticks (0: none).
 *   WAIT      no new command for lround(duration_s / T) ticks: the output's
 *             keep_last asks the host to re-send its last command, if it
 *             has one (a streaming host); none is made up before the first.
 *   MANEUVER  lead_ticks ticks with the command before (the pose settles;
 *             nothing sent); at the last of them the maneuver starts from
 *             that tick's pose and is stepped at once, then every tick, its
 *             (v, w) sent in command.mode (kind BODY).  DONE or GAVE_UP: a
 *             stop in that mode, then lround(settle_s / T) ticks at rest
 *             (the stop re-sent).  TIMED_OUT: a stop, one tick, and the plan
 *             ends there (a fault: the steps after are not run, failed).
 *   FOLLOW    lead_ticks ticks; then every tick: past duration_s since the
 *             start, TIMED_OUT; else the follower steps on the tick's pose
 *             (x, y and the wrapped heading, dt = T) and its (v, w) is sent;
 *             ABORTED ends the leg at once; once REACHED, the leg ends when
 *             the follower's ramped command is v = w = 0.  Then a stop and
 *             settle_s at rest.  A timed-out or aborted path is a result,
 *             not a fault: the plan goes on.
 * T is the control period given to init.  The maneuver takes the pose's
 * heading_unwrapped_rad and t_s - (the leg's start) as its elapsed time.
 * Times and durations are doubles, an exception to the core's single
 * precision: a tick time of an hour-long run in float would be off by a
 * quarter of a millisecond, and the loops' logs (double times) must give
 * the same ticks to every loop; it costs a few soft-double operations per
 * tick on the M0+ (no double libm: the rounding is by hand).
 *
 * One tick may send more than one command, in order: the stop that ends a
 * leg, then a HOLD entered on the same tick (a leg with settle_s = 0).  Of
 * holds of no ticks entered on one tick each sends its command; past
 * BOTLAB_PLAN_MAX_COMMANDS the last slot holds the latest (the firmware
 * keeps only the last command anyway; only a mode switch between them
 * would be lost).
 *
 * The results and the follower trace are the plan's bookkeeping, kept here
 * rather than in each loop so that every loop reports the same numbers:
 * per step what ended it, its first and last tick, and its ticks counted
 * from the start ([first_row, first_row + rows) in a log of one row per
 * tick); per FOLLOW tick the follower's output, into a caller-owned trace.
 */
#ifndef BOTLAB_PLAN_H
#define BOTLAB_PLAN_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/drive.h"
#include "botlab/maneuver.h"
#include "botlab/odometry.h"
#include "botlab/params.h"
#include "botlab/path_follower.h"
#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_PLAN_MAX_COMMANDS 4
/* A FOLLOW leg times out at the first tick at or past duration_s, within
 * this (the tick times are sums of doubles). */
#define BOTLAB_PLAN_TIME_EPS_S 1e-9

#define BOTLAB_PLAN_KIND_VALUES(V) \
    V(BOTLAB_PLAN_, HOLD, 0, "command held for duration_s") \
    V(BOTLAB_PLAN_, MANEUVER, 1, "a drive or a turn on odometry, then stop and settle") \
    V(BOTLAB_PLAN_, FOLLOW, 2, "a path to its goal, then stop and settle") \
    V(BOTLAB_PLAN_, WAIT, 3, "no new command for duration_s: the last one stands")
typedef enum {
    BOTLAB_PLAN_KIND_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_PLAN_KIND_COUNT
} botlab_plan_kind_t;

#define BOTLAB_PLAN_OUTCOME_VALUES(V) \
    V(BOTLAB_PLAN_, NOT_RUN, 0, "not reached: an earlier step failed, or the run ended first") \
    V(BOTLAB_PLAN_, COMPLETED, 1, "a hold's time is up, a maneuver is done, a path is reached") \
    V(BOTLAB_PLAN_, TIMED_OUT, 2, "a maneuver (a fault: the plan ends) or a path ran out of time") \
    V(BOTLAB_PLAN_, GAVE_UP, 3, "a maneuver with give_up ran out of time") \
    V(BOTLAB_PLAN_, ABORTED, 4, "the path follower refused the pose estimate")
typedef enum {
    BOTLAB_PLAN_OUTCOME_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_PLAN_OUTCOME_COUNT
} botlab_plan_outcome_t;

typedef struct {
    int32_t kind;                      /* botlab_plan_kind_t */
    botlab_drive_command_t command;    /* HOLD: the command; legs: its mode is the leg's; WAIT: unused */
    double duration_s;                 /* HOLD, WAIT: how long; FOLLOW: the timeout */
    double settle_s;                   /* MANEUVER, FOLLOW: at rest after the stop */
    uint32_t lead_ticks;               /* MANEUVER, FOLLOW: ticks before the leg starts, >= 1 */
    botlab_maneuver_config_t maneuver; /* MANEUVER */
    botlab_path_follower_t *follower;  /* FOLLOW: caller-owned, initialised; reset on entry */
} botlab_plan_step_t;

typedef struct {
    int32_t outcome;     /* botlab_plan_outcome_t */
    double start_s;      /* its first tick (-1: not run) */
    double end_s;        /* its last tick */
    double leg_start_s;  /* MANEUVER, FOLLOW: the tick the leg started (-1: none) */
    double reached_s;    /* FOLLOW: the tick REACHED was first seen (-1: never) */
    uint32_t first_row;  /* its ticks, counted from the start: [first_row, first_row + rows) */
    uint32_t rows;
    float progress;      /* MANEUVER: along (m) or turned (rad) at the end */
} botlab_plan_result_t;

typedef struct {         /* one FOLLOW tick */
    double time_s;
    float v_m_s, w_rad_s, cross_track_m;
    int32_t status;      /* botlab_path_status_t */
} botlab_plan_follow_sample_t;

typedef struct {
    uint32_t count;      /* commands to send after this tick, in order */
    botlab_drive_command_t commands[BOTLAB_PLAN_MAX_COMMANDS];
    bool keep_last;      /* a WAIT tick: no new command; re-send the last one, if any */
    bool done;           /* the plan is over (after this tick) */
} botlab_plan_output_t;

typedef struct {
    const botlab_plan_step_t *steps;     /* caller-owned, count of them */
    uint32_t count;
    double period_s;                     /* T */
    botlab_plan_result_t *results;       /* caller-owned, count of them */
    botlab_plan_follow_sample_t *trace;  /* caller-owned, may be NULL when trace_capacity is 0 */
    uint32_t trace_capacity, trace_rows;
    /* state */
    uint32_t index, phase, phase_ticks, phase_length, ticks;
    bool started, done, failed;
    botlab_maneuver_t maneuver;
} botlab_plan_t;

/* Checks the steps: known kinds, finite non-negative durations, a finite
 * command of a known mode, lead_ticks >= 1 for the legs, the maneuver's
 * table (maneuver.h), a follower for FOLLOW.  The path names the step and
 * field: "steps[2].duration_s", "steps[0].maneuver.amount". */
botlab_status_t botlab_plan_validate(const botlab_plan_step_t *steps, uint32_t count, botlab_field_path_t *where);
/* Binds the caller's steps, results and trace (none copied), at the control
 * period period_s (finite, > 0: ERR_PERIOD), and resets. */
botlab_status_t botlab_plan_init(botlab_plan_t *plan, const botlab_plan_step_t *steps, uint32_t count,
                                 double period_s, botlab_plan_result_t *results,
                                 botlab_plan_follow_sample_t *trace, uint32_t trace_capacity);
/* Back to before the start: every result NOT_RUN, the trace empty. */
botlab_status_t botlab_plan_reset(botlab_plan_t *plan);
/* Enters the first step at t_s, before the first tick (a HOLD's command is
 * in out).  ERR_RANGE if already started. */
botlab_status_t botlab_plan_start(botlab_plan_t *plan, double t_s, botlab_plan_output_t *out);
/* One control tick at t_s, whose odometry pose is pose: the commands to
 * send next.  After the plan is done: nothing (out->done).  ERR_RANGE
 * before start; ERR_NONFINITE for a non-finite t_s (the state unchanged,
 * nothing sent). */
botlab_status_t botlab_plan_step(botlab_plan_t *plan, double t_s, const botlab_pose_t *pose,
                                 botlab_plan_output_t *out);
/* An upper bound of the time the plan runs: the holds, and every leg's
 * lead, limit and settle, plus a tick each. */
double botlab_plan_max_duration_s(const botlab_plan_t *plan);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_PLAN_H */
