/* Helpers shared by the sim's own files (private to sim/src): the wheel
 * indices, the time tolerance, the error paths, and the functions by which
 * the sim's parts (sim_config.c, sim_events.c, sim_faults.c, sim_kernel.c,
 * sim_tick.c, sim_log.c) call one another. */
#ifndef BOTLAB_SIM_INTERNAL_H
#define BOTLAB_SIM_INTERNAL_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/params.h"
#include "botlab/sim.h"

/* Times closer than this are the same instant (k * h and k * T rounding). */
#define BOTLAB_SIM_TIME_EPS_S 1e-9

enum { LEFT = 0, RIGHT = 1 };

/* Puts "name[index]." in front of the path and returns st (params.h's
 * botlab_field_path_prefix for an element of an array). */
botlab_status_t botlab_sim_path_prefix_index(botlab_field_path_t *where, botlab_status_t st, const char *name,
                                             uint32_t index);

/* sim_events.c: applies the events due at t_s (time <= t_s). */
void botlab_sim_apply_events(botlab_sim_t *sim, double t_s);
/* Every set-point of the command finite (a plan's or a schedule's). */
bool botlab_sim_command_finite(const botlab_drive_command_t *c);

/* sim_faults.c: the fault table, through which the sim calls each fault's
 * hooks, in row order. */
bool botlab_sim_is_fault(int32_t kind);
/* The event's own fields by its row (OK for a kind that is not a fault). */
botlab_status_t botlab_sim_fault_validate(const botlab_sim_event_t *e, botlab_field_path_t *where);
/* The fault starts (nothing for a kind that is not a fault). */
void botlab_sim_fault_start(botlab_sim_t *sim, const botlab_sim_event_t *e);
/* At a control tick, first: false when a fault takes the tick away. */
bool botlab_sim_faults_tick(botlab_sim_t *sim);
/* At a tick, after the battery step: the supply the motors see. */
double botlab_sim_faults_supply(botlab_sim_t *sim, double t_s, double supply_v);
/* The counts the firmware reads at a tick, from the counters' raw values. */
void botlab_sim_faults_sensors(botlab_sim_t *sim, uint32_t counts[2]);
/* At the start of each general physics step at t_s: the faults' ends. */
void botlab_sim_faults_step(botlab_sim_t *sim, double t_s);
/* True while a fault needs every physics step to be a general one. */
bool botlab_sim_faults_general(const botlab_sim_t *sim);
/* Every fault's state back to none. */
void botlab_sim_faults_reset(botlab_sim_t *sim);

/* sim_plan.c: the plan's host step after the tick at t_s, on the sim's
 * last_row; start enters its first step (ERR_PERIOD: not at the sim's
 * control period; ERR_RANGE: already started). */
void botlab_sim_plan_tick(botlab_sim_t *sim, double t_s);
botlab_status_t botlab_sim_plan_start(botlab_sim_t *sim, botlab_plan_t *plan);

/* sim_kernel.c */
/* The terrain under each wheel from the regions (or the base terrain). */
void botlab_sim_update_terrain(botlab_sim_t *sim);
/* One physics (sub)step from t_s, of length f[w].h_s, with the duties held. */
void botlab_sim_physics_step(botlab_sim_t *sim, double t_s, const botlab_sim_wheel_factors_t *f);
/* Up to max_steps whole steps while nothing discrete is due; returns the
 * steps done (0: the general step is needed now). */
int64_t botlab_sim_run_fast(botlab_sim_t *sim, int64_t max_steps);
/* Whole steps from t0 that run_fast may take. */
int64_t botlab_sim_free_steps(const botlab_sim_t *sim, double t0_s);
/* The factors of a physics step split at h1_s into two pieces. */
void botlab_sim_split_factors(const botlab_sim_t *sim, double h1_s, botlab_sim_wheel_factors_t first[2],
                              botlab_sim_wheel_factors_t second[2]);

/* sim_log.c: the row of a control tick, from the sim after the firmware
 * step and what the firmware was given. */
void botlab_sim_log_fill(botlab_sim_log_row_t *r, const botlab_sim_t *sim, const botlab_firmware_input_t *in,
                         const botlab_sim_imu_reading_t *gyro, double t_s);

#endif /* BOTLAB_SIM_INTERNAL_H */
