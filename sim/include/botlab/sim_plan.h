/* A host program in the simulator's loop: a plan of held commands,
 * maneuvers (maneuver.h) and path following (path_follower.h), run at the
 * control ticks inside botlab_sim_run_plan() so a whole experiment is one C
 * call.  It does what a host program on the MBot does, and nothing more: at
 * each control tick it reads the firmware's odometry from that tick and
 * sends the next command, which the firmware takes at its next tick.
 *
 * Every tick belongs to one step.  A step is entered after the last tick of
 * the one before (the first before the first tick):
 *   HOLD      command sent on entering and re-sent every tick (a streaming
 *             host keeps the firmware's command timeout from stopping it),
 *             for lround(duration_s / T) ticks (0: none).
 *   WAIT      no new command for lround(duration_s / T) ticks: the
 *             firmware's last command, if it has one, is re-sent every
 *             tick (the host keeps streaming it); none before the first.
 *   MANEUVER  lead_ticks ticks with the command before (the pose settles);
 *             at the last of them the maneuver starts from that tick's pose
 *             and is stepped at once, then every tick, its (v, w) sent in
 *             command.mode (kind BODY).  DONE or GAVE_UP: a stop in that
 *             mode, then lround(settle_s / T) ticks at rest.  TIMED_OUT: a
 *             stop, one tick, and the plan ends there (a fault: the steps
 *             after are not run).
 *   FOLLOW    lead_ticks ticks; then every tick: past duration_s since the
 *             start, TIMED_OUT; else the follower steps on the tick's pose
 *             (odo_x_m, odo_y_m, odo_heading_rad, dt = T) and its (v, w) is
 *             sent; ABORTED ends the leg at once; once REACHED, the leg ends
 *             when the follower's ramped command is v = w = 0.  Then a stop
 *             and settle_s at rest.  A timed-out or aborted path is a result,
 *             not a fault: the plan goes on.
 * T is the sim's control period.  Results are per step: what ended it,
 * when, and its rows in the call's log; FOLLOW steps may record their
 * follower outputs per tick into a caller-owned trace.
 */
#ifndef BOTLAB_SIM_PLAN_H
#define BOTLAB_SIM_PLAN_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/drive.h"
#include "botlab/maneuver.h"
#include "botlab/path_follower.h"
#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_SIM_PLAN_KIND_VALUES(V) \
    V(BOTLAB_SIM_PLAN_, HOLD, 0, "command held for duration_s") \
    V(BOTLAB_SIM_PLAN_, MANEUVER, 1, "a drive or a turn on odometry, then stop and settle") \
    V(BOTLAB_SIM_PLAN_, FOLLOW, 2, "a path to its goal, then stop and settle") \
    V(BOTLAB_SIM_PLAN_, WAIT, 3, "no new command for duration_s: the last one stands")
typedef enum {
    BOTLAB_SIM_PLAN_KIND_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_SIM_PLAN_KIND_COUNT
} botlab_sim_plan_kind_t;

#define BOTLAB_SIM_PLAN_OUTCOME_VALUES(V) \
    V(BOTLAB_SIM_PLAN_, NOT_RUN, 0, "not reached: an earlier step failed, or the run ended first") \
    V(BOTLAB_SIM_PLAN_, COMPLETED, 1, "a hold's time is up, a maneuver is done, a path is reached") \
    V(BOTLAB_SIM_PLAN_, TIMED_OUT, 2, "a maneuver (a fault: the plan ends) or a path ran out of time") \
    V(BOTLAB_SIM_PLAN_, GAVE_UP, 3, "a maneuver with give_up ran out of time") \
    V(BOTLAB_SIM_PLAN_, ABORTED, 4, "the path follower refused the pose estimate")
typedef enum {
    BOTLAB_SIM_PLAN_OUTCOME_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_SIM_PLAN_OUTCOME_COUNT
} botlab_sim_plan_outcome_t;

typedef struct {
    int32_t kind;                      /* botlab_sim_plan_kind_t */
    botlab_drive_command_t command;    /* HOLD: the command; legs: its mode is the leg's; WAIT: unused */
    double duration_s;                 /* HOLD, WAIT: how long; FOLLOW: the timeout */
    double settle_s;                   /* MANEUVER, FOLLOW: at rest after the stop */
    uint32_t lead_ticks;               /* MANEUVER, FOLLOW: ticks before the leg starts, >= 1 */
    botlab_maneuver_config_t maneuver; /* MANEUVER */
    botlab_path_follower_t *follower;  /* FOLLOW: caller-owned, initialised; reset on entry */
} botlab_sim_plan_step_t;

typedef struct {
    int32_t outcome;     /* botlab_sim_plan_outcome_t */
    double start_s;      /* its first tick (-1: not run) */
    double end_s;        /* its last tick */
    double leg_start_s;  /* MANEUVER, FOLLOW: the tick the leg started */
    double reached_s;    /* FOLLOW: the tick REACHED was first seen (-1: never) */
    uint32_t first_row;  /* its rows in the call's log: [first_row, first_row + rows) */
    uint32_t rows;
    float progress;      /* MANEUVER: along (m) or turned (rad) at the end */
} botlab_sim_plan_result_t;

typedef struct {         /* one FOLLOW tick */
    double time_s;
    float v_m_s, w_rad_s, cross_track_m;
    int32_t status;      /* botlab_path_status_t */
} botlab_sim_follow_sample_t;

typedef struct {
    const botlab_sim_plan_step_t *steps; /* caller-owned, count of them */
    uint32_t count;
    botlab_sim_plan_result_t *results;   /* caller-owned, count of them */
    botlab_sim_follow_sample_t *trace;   /* caller-owned, may be NULL when trace_capacity is 0 */
    uint32_t trace_capacity, trace_rows;
    /* state */
    uint32_t index, phase, phase_ticks, phase_length;
    bool done, failed;
    botlab_maneuver_t maneuver;
} botlab_sim_plan_t;

/* Checks the steps: known kinds, finite non-negative durations, a finite
 * command of a known mode, lead_ticks >= 1 for the legs, the maneuver's
 * table (maneuver.h), a follower for FOLLOW.  The path names the step and
 * field: "steps[2].duration_s", "steps[0].maneuver.amount". */
botlab_status_t botlab_sim_plan_validate(const botlab_sim_plan_step_t *steps, uint32_t count,
                                         botlab_field_path_t *where);
botlab_status_t botlab_sim_plan_init(botlab_sim_plan_t *plan, const botlab_sim_plan_step_t *steps,
                                     uint32_t count, botlab_sim_plan_result_t *results,
                                     botlab_sim_follow_sample_t *trace, uint32_t trace_capacity);
/* An upper bound of the time the plan runs at the control period
 * period_s: the holds, and every leg's lead, limit and settle, plus a tick
 * each. */
double botlab_sim_plan_max_duration_s(const botlab_sim_plan_t *plan, double period_s);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_PLAN_H */
