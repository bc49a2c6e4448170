/* The simulated MBot: plant, sensors, faults and world around the core.
 *
 * Time runs in physics steps of h = 1 / physics_rate_hz (1 kHz default).
 * The firmware ticks at the control period T = 1 / control_rate_hz (in
 * double: the board's timer; firmware.dt_s is the same period as the
 * firmware's float) plus the loop's jitter (sim_jitter.h); a tick that falls inside a physics step
 * splits it, so the duty changes exactly at the tick.  At every tick the sim
 * does what the board's main loop does, and nothing else:
 *     raw counts <- encoders;  measured dt <- timer (rounded to its resolution)
 *     botlab_firmware_step(counts, dt)  ->  duties
 *     the duties drive the motors until the next tick (zero-order hold)
 * Commands reach the core through botlab_firmware_command(), as a message
 * from the host would.  The core never learns that it is simulated.
 *
 * Each physics (sub)step of length h, with the duties held:
 *   1. events due (time <= t) are applied: commands, IMU faults, terrain,
 *      faults (the fault table: sim_faults.c), and the faults' ends;
 *   2. rubbing (sim_rub.h) and the terrain under each wheel (sim_terrain.h);
 *   3. duty_eff = duty * V_t / V_nominal (sim_battery.h; the battery is
 *      stepped at each tick with the mean current of the period before);
 *   4. each wheel: motor, rim and ground speeds (sim_wheel.h, sim_motor.h);
 *   5. battery current (accumulated);  6. encoders from the rim distances;
 *   7. body from the ground distances with the true geometry (sim_body.h),
 *      then a hand turn if one is set (botlab_sim_set_hand_turn);
 *   8. walls (sim_world.h): push out, kill the speed into the wall;
 *   9. the gyro samples when one is due (sim_imu.h).
 * Wheel masses: m_b = mass_kg / 2 per wheel, m_w = rim_mass_kg, normal load
 * N = mass_kg g drive_load_fraction / 2 (g = 9.80665 m/s^2).
 *
 * Determinism: a run depends only on the config (seed included), the
 * schedule and the calls made; every noise source has its own stream.
 *
 * Durations are whole physics steps (rounded to the nearest).  Events are
 * applied at the first physics boundary or tick at or after their time.
 *
 * Speed: between discrete instants (ticks, events, rub toggles) the steps
 * of gripping wheels run through a fast path with the same arithmetic (same
 * numbers) and the state in locals; wall checks wait until the body may
 * have reached a wall (sim_world.h).
 */
#ifndef BOTLAB_SIM_H
#define BOTLAB_SIM_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/status.h"
#include "botlab/firmware.h"
#include "botlab/sim_battery.h"
#include "botlab/sim_body.h"
#include "botlab/sim_encoder.h"
#include "botlab/sim_imu.h"
#include "botlab/sim_jitter.h"
#include "botlab/sim_log.h"
#include "botlab/sim_motor.h"
#include "botlab/sim_plan.h"
#include "botlab/sim_rub.h"
#include "botlab/sim_terrain.h"
#include "botlab/sim_wheel.h"
#include "botlab/sim_world.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_SIM_GRAVITY_M_S2 9.80665

/* Event kinds: the three that are not faults, then the fault table's.
 *
 * The fault table (sim/src/sim_faults.c, wholly there) is what the hardware
 * does to the loop, never what the core is told (the core sees only the
 * consequences: a wrong count, a late tick, less voltage, a wheel that does
 * not turn).  Each row is one fault kind: its name, what its event's value,
 * amount and duration mean, what happens (docs/simulator.md's fault table is
 * generated from it), and its hooks (validate, start, its effect on the
 * sensors, the loop or the plant, its end).  Row i is the event kind
 * BOTLAB_SIM_EVENT_FIRST_FAULT + i; callers find a row by name or index at
 * run time (botlab_sim_fault_count / _info / _kind below), so a new fault is
 * its row there and nothing here.  Times: events are applied at the first
 * physics boundary or tick at or after time_s. */
#define BOTLAB_SIM_EVENT_KIND_VALUES(V) \
    V(BOTLAB_SIM_EVENT_, COMMAND, 0, "command: handed to botlab_firmware_command()") \
    V(BOTLAB_SIM_EVENT_, IMU_FAULT, 1, "value: a botlab_sim_imu_fault_t") \
    V(BOTLAB_SIM_EVENT_, TERRAIN, 2, "value: the base terrain from now on")

/* Room for the fault table's rows (the state slots of botlab_sim_t); a
 * table with more rows does not compile (sim_faults.c). */
#define BOTLAB_SIM_MAX_FAULTS 16

typedef enum {
    BOTLAB_SIM_EVENT_KIND_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_SIM_EVENT_FIRST_FAULT, /* the fault table's row 0 */
    /* past the last kind any table can have: the enum's range holds them all */
    BOTLAB_SIM_EVENT_KIND_LIMIT = BOTLAB_SIM_EVENT_FIRST_FAULT + BOTLAB_SIM_MAX_FAULTS
} botlab_sim_event_kind_t;

/* A row of the fault table as callers see it.  Each param says what the
 * event's field means, for botlab.sim.Schedule, whose method
 * .name_in_lower_case(t_s, params...) is made from the row: "name:type" or
 * "name:type=default", "" when the field is unused; type is wheel (0 left,
 * 1 right), wheels (a mask: 1 left, 2 right, 3 both), integer or number. */
typedef struct {
    const char *name;           /* "STUCK_ENCODER" */
    const char *value_param;    /* "wheel:wheel" */
    const char *amount_param;   /* "" */
    const char *duration_param; /* "duration_s:number" */
    const char *doc;            /* what happens */
} botlab_sim_fault_info_t;

/* The fault table's rows, in row order: row i is event kind
 * BOTLAB_SIM_EVENT_FIRST_FAULT + i. */
uint32_t botlab_sim_fault_count(void);
/* Row `row` of the table; NULL past its end. */
const botlab_sim_fault_info_t *botlab_sim_fault_info(uint32_t row);
/* The event kind of the row named `name` ("STALL"); -1 when none is. */
int32_t botlab_sim_fault_kind(const char *name);

#define BOTLAB_SIM_MAX_OVERRUN_TICKS 1000

typedef struct {
    double time_s;   /* sim time (since init/reset), >= 0; non-decreasing in a schedule */
    int32_t kind;    /* botlab_sim_event_kind_t */
    int32_t value;   /* IMU fault, terrain id, or a fault's value param */
    botlab_drive_command_t command;
    double amount;     /* a fault's amount param; else unused */
    double duration_s; /* a fault's duration param; else unused */
} botlab_sim_event_t;

/* What a fault keeps, one per kind, zero at reset; sim_faults.c gives each
 * field its meaning for its kind (so a new fault needs no new field). */
typedef struct {
    bool active;           /* acting (a brown-out, a stall) */
    int32_t value;         /* the event's value: ticks still to miss, wheels held */
    double amount;         /* the event's amount: a supply cap */
    double end_s;          /* when it ends: time_s + duration_s */
    bool wheel_active[2];  /* per wheel: acting (a frozen counter) */
    double wheel_end_s[2]; /* per wheel: when it ends */
    uint32_t counts[2];    /* per wheel, mod 2^32: counts pending for the next read, a frozen count */
    uint32_t offset[2];    /* per wheel, mod 2^32: added to every read from now on (counts lost) */
} botlab_sim_fault_state_t;

/* Rules by hand, after the table (botlab_sim_validate):
 *   control_rate_hz agrees with firmware.dt_s (a float) to 1e-6  (PERIOD);
 *   h = 1 / physics_rate_hz <= T = 1 / control_rate_hz          (PERIOD);
 *   imu.sample_rate_hz <= physics_rate_hz: one sample per step  (RANGE);
 *   the terrains ("mat.traction"), regions ("regions[2].x_max_m") and the
 *   world ("world.cell_m"), which are outside the table. */
#define BOTLAB_SIM_CONFIG_FIELDS(F, E, S) \
    F(double, physics_rate_hz, 1000.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_PERIOD, "Hz", \
      "physics steps per second; h = 1 / rate <= the control period") \
    F(double, control_rate_hz, 50.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_PERIOD, "Hz", \
      "the firmware's loop rate, T = 1 / rate; agrees with firmware.dt_s") \
    F(double, jitter_std_s, 0.0005, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "s", \
      "std of the control tick latency") \
    F(double, timer_resolution_s, 1e-6, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "s", \
      "resolution of the measured dt; 0 = exact") \
    S(botlab_firmware_config_t, firmware, firmware, "the core, as the robot's software is configured") \
    F(double, left_wheel_radius_m, BOTLAB_NOMINAL_WHEEL_RADIUS_M, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RADIUS, "m", "true radius of the left wheel (plant truth; the nominal radius is the firmware's)") \
    F(double, right_wheel_radius_m, BOTLAB_NOMINAL_WHEEL_RADIUS_M, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RADIUS, "m", "true radius of the right wheel (plant truth; the nominal radius is the firmware's)") \
    F(double, wheel_base_m, BOTLAB_NOMINAL_WHEEL_BASE_M, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_BASE, \
      "m", "true wheel base (plant truth; the nominal base is the firmware's)") \
    F(double, body_radius_m, 0.1, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RADIUS, "m", \
      "the body as a circle, for walls") \
    F(double, mass_kg, 1.5, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "kg", \
      "the robot's mass") \
    F(double, drive_load_fraction, 0.8, 0.0, 1.0, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "", \
      "share of the weight on the drive wheels, (0, 1]") \
    F(double, rim_mass_kg, 0.2, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "kg", \
      "per wheel: rotor, gearbox and wheel reflected to the rim") \
    S(botlab_sim_motor_config_t, left_motor, sim_motor, "the left gearmotor") \
    S(botlab_sim_motor_config_t, right_motor, sim_motor, "the right gearmotor") \
    S(botlab_sim_encoder_config_t, left_encoder, sim_encoder, "the left encoder's truth") \
    S(botlab_sim_encoder_config_t, right_encoder, sim_encoder, "the right encoder's truth") \
    S(botlab_sim_rub_config_t, left_rub, sim_rub, "rubbing of the left wheel") \
    S(botlab_sim_rub_config_t, right_rub, sim_rub, "rubbing of the right wheel") \
    S(botlab_sim_battery_config_t, battery, sim_battery, "the battery") \
    S(botlab_sim_imu_config_t, imu, sim_imu, "the z gyro") \
    F(int32_t, initial_terrain, BOTLAB_SIM_TERRAIN_MAT, 0, BOTLAB_SIM_TERRAIN_COUNT - 1, \
      BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_MODE, "", "the base terrain at start, a botlab_sim_terrain_id_t") \
    F(double, initial_x_m, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE, "m", "start x") \
    F(double, initial_y_m, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE, "m", "start y") \
    F(double, initial_heading_rad, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE, "rad", \
      "start heading")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_CONFIG_FIELDS)
    /* Outside the table (no row kind for them): checked by hand. */
    botlab_sim_terrain_t terrains[BOTLAB_SIM_TERRAIN_COUNT]; /* by botlab_sim_terrain_id_t */
    const botlab_sim_region_t *regions; /* caller-owned, may be NULL when region_count is 0 */
    uint32_t region_count;
    botlab_sim_world_config_t world;    /* walls NULL: open floor */
    uint64_t seed;                      /* of every noise stream (sim_rng.h) */
} botlab_sim_config_t;

typedef struct {
    botlab_sim_config_t cfg;
    botlab_firmware_t fw;
    botlab_sim_motor_t motor[2];
    botlab_sim_wheel_t wheel[2];
    botlab_sim_wheel_factors_t factors[2]; /* for a whole physics step */
    botlab_sim_contact_t contact[2][BOTLAB_SIM_TERRAIN_COUNT]; /* per wheel and terrain */
    botlab_sim_encoder_t encoder[2];
    botlab_sim_rub_t rub[2];
    botlab_sim_battery_t battery;
    botlab_sim_imu_t imu;
    botlab_sim_body_t body;
    botlab_sim_world_t world;
    botlab_sim_jitter_t jitter;

    double h_s, period_s;
    int64_t step;               /* physics steps done */
    double next_tick_s, last_tick_s;
    uint64_t ticks;
    double duty[2];
    double rub_n[2];
    int32_t base_terrain, terrain[2];
    double clearance_m, travel_m; /* wall checks: skip while travel < clearance */
    double battery_as, battery_s;  /* motor charge drawn and time since the last tick */
    double battery_scale;          /* V_t / V_nominal until the next tick */
    botlab_firmware_output_t out;
    botlab_sim_log_row_t last_row;

    const botlab_sim_event_t *events; /* caller-owned schedule */
    uint32_t event_count, next_event;
    double hand_turn_rad_s;        /* botlab_sim_set_hand_turn; 0 = not carried */

    /* faults (the fault table; sim_faults.c), by row */
    botlab_sim_fault_state_t fault[BOTLAB_SIM_MAX_FAULTS];
    double supply_v;               /* what the motors see until the next tick */
    int32_t held_mask;             /* wheels the plant holds still (1 left, 2 right): a fault's doing */
    botlab_plan_t *plan;           /* while botlab_sim_run_plan runs; else NULL */
    bool board_outside;            /* the duties come from a board outside the sim (sim_board.h) */
} botlab_sim_t;

/* The table's defaults, the terrains' own (mat, sand, asphalt), no
 * regions, no walls, seed 1. */
botlab_sim_config_t botlab_sim_default_config(void);
/* The refused field's full path goes to *where (may be NULL):
 * "left_motor.forward.slope", "firmware.drive.gains.left_wheel.kp",
 * "sand.traction", "regions[2].x_max_m"; "" on success, "cfg" for NULL. */
botlab_status_t botlab_sim_validate(const botlab_sim_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_sim_init(botlab_sim_t *sim, const botlab_sim_config_t *cfg);
/* Back to t = 0 with the same config: plant, sensors, noise streams and the
 * firmware restart; the schedule is dropped. */
void botlab_sim_reset(botlab_sim_t *sim);

/* Checks a schedule: finite non-negative non-decreasing times, known kinds
 * and values, finite commands, the faults' values, amounts and durations
 * (each fault row's validate, sim_faults.c).
 * The path names the first bad event and its field: "events[3].time_s",
 * "events[0].command.mode", "events[2].amount"; "events" for a NULL array
 * with count > 0. */
botlab_status_t botlab_sim_validate_events(const botlab_sim_event_t *events, uint32_t count,
                                           botlab_field_path_t *where);
/* Replaces the schedule (caller-owned, must outlive its use); events
 * earlier than now are applied at the next step. */
botlab_status_t botlab_sim_set_schedule(botlab_sim_t *sim, const botlab_sim_event_t *events,
                                        uint32_t count);

/* Immediate actions (the incremental API). */
botlab_status_t botlab_sim_command(botlab_sim_t *sim, const botlab_drive_command_t *cmd);
botlab_status_t botlab_sim_set_imu_fault(botlab_sim_t *sim, int32_t fault);
botlab_status_t botlab_sim_set_terrain(botlab_sim_t *sim, int32_t terrain);
/* The robot lifted and turned by hand (the report's ("Botlab: Motion and Odometry") "picked up and spun
 * around"): from now on the body turns about its centre at rate_rad_s (CCW
 * positive), dtheta = rate_rad_s * h per physics step, until it is set to 0
 * (put back down).  Only the heading changes: the encoders see nothing, the
 * gyro sees the turn.  The wheels keep their contact model, so keep the
 * robot still while it is carried (a wheel driven meanwhile also moves it
 * along the floor).  Not finite: BOTLAB_ERR_NONFINITE, nothing changes.
 * botlab_sim_reset() puts the robot down. */
botlab_status_t botlab_sim_set_hand_turn(botlab_sim_t *sim, double rate_rad_s);
/* As the firmware's ODOMETRY_RESET message: the core's pose is set. */
void botlab_sim_reset_odometry(botlab_sim_t *sim, float x_m, float y_m, float heading_rad);

/* An upper bound of the rows that advance(duration_s) logs. */
uint32_t botlab_sim_max_rows(const botlab_sim_t *sim, double duration_s);
/* Runs for duration_s (whole physics steps) and logs one row per control
 * tick into log[0 .. capacity) (log may be NULL when capacity is 0).
 * *rows (may be NULL) gets the rows written.  A duration that is negative
 * or not finite is refused (BOTLAB_ERR_RANGE / NONFINITE) without running;
 * a full log stops the logging, not the run, and returns BOTLAB_ERR_RANGE. */
botlab_status_t botlab_sim_advance(botlab_sim_t *sim, double duration_s, botlab_sim_log_row_t *log,
                                   uint32_t capacity, uint32_t *rows);
/* set_schedule + advance: a whole run in one call. */
botlab_status_t botlab_sim_run(botlab_sim_t *sim, const botlab_sim_event_t *events, uint32_t event_count,
                               double duration_s, botlab_sim_log_row_t *log, uint32_t capacity,
                               uint32_t *rows);

/* Runs the plan (plan.h, sim_plan.h; initialised at the sim's control
 * period, not started, caller-owned) from now, on the pending schedule,
 * until it is done or failed, at most botlab_plan_max_duration_s; logs as
 * advance (the plan's rows are the log's).  The run ends at the
 * physics step of the plan's last tick.  A plan that has not finished in
 * its bound (it cannot happen for a valid plan) leaves its remaining steps
 * NOT_RUN. */
botlab_status_t botlab_sim_run_plan(botlab_sim_t *sim, botlab_plan_t *plan, botlab_sim_log_row_t *log,
                                    uint32_t capacity, uint32_t *rows);
double botlab_sim_time_s(const botlab_sim_t *sim);
/* The row of the last control tick (all zero before the first). */
const botlab_sim_log_row_t *botlab_sim_last_row(const botlab_sim_t *sim);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_H */
