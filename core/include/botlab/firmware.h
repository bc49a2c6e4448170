/* The firmware's control loop: what the RP2040 runs every control tick.
 *
 *   read sensors  ->  encoders (counts -> arcs, speeds)
 *                 ->  odometry increments (arcs -> dd, dtheta_odo)
 *                 ->  [heading_source GYRODOMETRY]
 *                       IMU health (is the gyro alive?)
 *                       gyro bias (learnt while both wheels are still;
 *                       from power-up: gyro_bias.h)
 *                       dtheta_gyro = (gyro_z - bias) * measured_dt
 *                       gyrodometry (Algorithm 1 on the increments; a tick the
 *                       monitor cannot judge yet is held aside: imu_health.h)
 *                 ->  odometry pose (dd, fused dtheta)
 *                 ->  drive    (command, speeds -> duties)
 *   apply duties
 *
 * With heading_source ODOMETRY and heading_hold_gyro false the gyro is
 * ignored (and its configs are neither validated nor used): the MBot
 * firmware's behaviour.
 *
 * The drive's yaw rate (heading_hold_gyro): with it, the IMU monitor and the
 * gyro bias run (with either heading source) and the drive step is given
 *     yaw_rate = gyro_z - bias    while the monitor trusts the IMU,
 *     NaN (none: the wheels' rate) otherwise,
 * for its heading hold (drive.h, "Heading hold"), and with
 * gyro_bias.from_power_up, until the monitor first trusts the IMU,
 *     yaw_rate = gyro_z - provisional bias   (botlab_gyro_bias_provisional)
 * on a tick whose sample is good while the monitor is RECOVERING with no
 * fault since power-up and no sample yet committed: a step commanded
 * before the monitor trusts (0.2 s after power-up in the lab) would else
 * hold the wheels' rate of a first spin-up, which on sand is no turn at
 * all (docs/core.md, "From power-up"); the pose's heading is
 * still the heading source's.  Why: the odometry's heading is only as good
 * as its wheel radii, and holding it turns a robot whose radii are not the
 * nominal ones (mbot-26: 0.48 %, 1.8 deg per metre; docs/core.md).  The gyro
 * input is the latest sample the IMU delivered; gyro_new_sample says whether
 * it arrived since the previous tick (the health monitor needs that to see a
 * stale or frozen IMU).  A measured dt that is not finite or <= 0 is
 * replaced by the nominal period for the gyro increment.
 *
 * Encoder plausibility (encoder.h): an encoder config whose max_speed_m_s
 * is 0 gets the guard at
 *     BOTLAB_FIRMWARE_ENCODER_SPEED_MARGIN * max(v_free, max_wheel_speed_m_s)
 * with v_free that wheel's calibration speed at |duty| = 1 (the faster
 * direction) and max_wheel_speed_m_s the drive's configured limit: four
 * times the fastest the motor can drive the rim (a battery above nominal,
 * a push, a slipping wheel stay far inside it), while a corrupted count of
 * thousands of counts per tick is far outside (#105: 4 * 0.63 m/s = 2.5 m/s,
 * 300 counts per 20 ms tick).  A calibration whose full duty stays in the
 * deadband gives 0: no guard.  A positive max_speed_m_s is used as given.
 *
 * Command timeout: the drive ages its command by its nominal dt_s per step
 * (drive.h); the firmware adds the rest of the measured dt before the step,
 * so the command's age is the time measured since it arrived, not ticks
 * times T.  Why: a loop that overruns (every tick three periods late)
 * would otherwise stop the motors after three times the timeout (#105's
 * 1 s timeout took 3.0 s in the sim).  A measured dt that is not finite
 * or <= 0 counts as the nominal period.  Age is never decreased below
 * what the drive adds (measured dt > 0).
 *
 * Motor polarity: the drive computes duties positive for "this wheel drives
 * the robot forward"; the firmware multiplies each by its motor polarity
 * (+1 or -1, BOTLAB_ERR_POLARITY otherwise) on the way to the H-bridge, as
 * the encoder polarity does on the way in.
 *
 * The caller (the board's main loop, or the simulator) supplies the raw
 * sensor readings and the measured time since the previous tick, and applies
 * the duties it gets back.  Nothing here knows whether it is simulated.
 */
#ifndef BOTLAB_FIRMWARE_H
#define BOTLAB_FIRMWARE_H

#include <stdint.h>
#include "botlab/status.h"
#include "botlab/params.h"
#include "botlab/period.h"
#include "botlab/geometry.h"
#include "botlab/encoder.h"
#include "botlab/odometry.h"
#include "botlab/drive.h"
#include "botlab/gyro_bias.h"
#include "botlab/gyrodometry.h"
#include "botlab/imu_health.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_FIRMWARE_ENCODER_SPEED_MARGIN 4.0f

#define BOTLAB_HEADING_SOURCE_VALUES(V) \
    V(BOTLAB_HEADING_, ODOMETRY, 0, "wheels only (the MBot firmware)") \
    V(BOTLAB_HEADING_, GYRODOMETRY, 1, "wheels and gyro, with the IMU monitor")
typedef enum {
    BOTLAB_HEADING_SOURCE_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_HEADING_SOURCE_COUNT
} botlab_heading_source_t;

/* Field table of the firmware config (params.h), in three parts:
 *
 * SHARED: the control period (period.h) and the robot's nominal geometry
 *   (geometry.h, BOTLAB_GEOMETRY_FIELDS): each fact one row there, set once here and
 *   handed down into the sub-configs whose tables include the same rows
 *   (BOTLAB_FIRMWARE_HANDED_DOWN below).  In a firmware config the
 *   sub-configs' own copies of these fields are IGNORED: validate and init
 *   work on a copy of the config in which each handed-down field has been
 *   overwritten with the firmware field (botlab_firmware_used_config), and a
 *   handed-down value that a sub-config refuses is reported at the firmware
 *   field ("wheel_base_m", not "drive.wheel_base_m").  The standalone
 *   configs (drive, odometry, encoder) keep their fields for standalone use.
 * WHEELS: always validated, in row order; nested paths are full
 *   ("drive.gains.left_wheel.kp", "left_encoder.polarity").
 * GYRO: validated and used only with heading_source GYRODOMETRY or
 *   heading_hold_gyro (the monitor and the bias estimator; gyrodometry
 *   itself only with GYRODOMETRY).
 * By hand in validate: a motor polarity of 0 (POLARITY). */
#define BOTLAB_FIRMWARE_SHARED_FIELDS(F, E, S) \
    BOTLAB_CONTROL_PERIOD_FIELDS(F, E, S) \
    BOTLAB_GEOMETRY_FIELDS(F, E, S)

#define BOTLAB_FIRMWARE_WHEEL_FIELDS(F, E, S) \
    S(botlab_encoder_config_t, left_encoder, encoder, "left wheel's encoder (geometry handed down)") \
    S(botlab_encoder_config_t, right_encoder, encoder, "right wheel's encoder (geometry handed down)") \
    S(botlab_odometry_config_t, odometry, odometry, "odometry (wheel_base_m handed down)") \
    S(botlab_drive_config_t, drive, drive, "drive controller (dt_s, wheel_base_m handed down)") \
    F(int8_t, left_motor_polarity, 1, -1, 1, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_POLARITY, "", \
      "+1 or -1: sign from a 'drives forward' duty to the left H-bridge") \
    F(int8_t, right_motor_polarity, 1, -1, 1, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_POLARITY, "", \
      "+1 or -1: sign from a 'drives forward' duty to the right H-bridge") \
    E(botlab_heading_source_t, heading_source, BOTLAB_HEADING_ODOMETRY, BOTLAB_HEADING_SOURCE_COUNT, \
      "where the heading increment comes from", \
      BOTLAB_PROFILE_KEY(control, BOTLAB_BOUNDS_ANY, 0.0, 0.0, \
                         "wheels only, or Algorithm 1 with the IMU monitor (docs/gyrodometry.md)")) \
    F(bool, heading_hold_gyro, false, false, true, BOTLAB_BOUNDS_ANY, BOTLAB_OK, "", \
      "the drive's heading hold takes the gyro's yaw rate (bias removed) while the IMU monitor trusts it")

#define BOTLAB_FIRMWARE_GYRO_FIELDS(F, E, S) \
    S(botlab_imu_health_config_t, imu_health, imu_health, "IMU monitor, used with GYRODOMETRY") \
    S(botlab_gyro_bias_config_t, gyro_bias, gyro_bias, "gyro bias estimator, used with GYRODOMETRY (dt_s handed down)") \
    S(botlab_gyrodometry_config_t, gyrodometry, gyrodometry, "gyrodometry, used with GYRODOMETRY (dt_s handed down)")

#define BOTLAB_FIRMWARE_CONFIG_FIELDS(F, E, S) \
    BOTLAB_FIRMWARE_SHARED_FIELDS(F, E, S) \
    BOTLAB_FIRMWARE_WHEEL_FIELDS(F, E, S) \
    BOTLAB_FIRMWARE_GYRO_FIELDS(F, E, S)

/* The handed-down fields: H(sub_config, sub_field, firmware_field) sets
 * cfg.sub_config.sub_field = cfg.firmware_field (the same type, so the same
 * value reaches the same place as when the caller set each copy).  The
 * pairs are generated from the shared groups (period.h, geometry.h), one
 * line per sub-config that includes a group: a new row of a group needs no
 * line here. */
#define BOTLAB_FIRMWARE_HANDED_DOWN(H) \
    BOTLAB_HAND_DOWN(H, drive, BOTLAB_CONTROL_PERIOD_FIELDS) \
    BOTLAB_HAND_DOWN(H, gyro_bias, BOTLAB_CONTROL_PERIOD_FIELDS) \
    BOTLAB_HAND_DOWN(H, gyrodometry, BOTLAB_CONTROL_PERIOD_FIELDS) \
    BOTLAB_HAND_DOWN(H, odometry, BOTLAB_GEOMETRY_BODY_FIELDS) \
    BOTLAB_HAND_DOWN(H, drive, BOTLAB_GEOMETRY_BODY_FIELDS) \
    BOTLAB_HAND_DOWN(H, left_encoder, BOTLAB_GEOMETRY_WHEEL_FIELDS) \
    BOTLAB_HAND_DOWN(H, right_encoder, BOTLAB_GEOMETRY_WHEEL_FIELDS)

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_FIRMWARE_CONFIG_FIELDS)
} botlab_firmware_config_t;

typedef struct {
    uint32_t left_count, right_count; /* raw 32-bit encoder counters */
    float measured_dt_s;              /* time since the previous tick, measured */
    bool gyro_new_sample;             /* a gyro sample arrived since the last tick */
    float gyro_z_rad_s;               /* the latest gyro z sample (CCW positive) */
} botlab_firmware_input_t;

typedef struct {
    float duty_left, duty_right;        /* to the H-bridges, in [-1, 1], polarity applied */
    botlab_encoder_sample_t left, right;/* this tick's encoder samples */
    botlab_pose_t pose;                 /* odometry */
    botlab_drive_output_t drive;
    float hold_yaw_rate_rad_s;          /* given to the drive's heading hold; NaN = the wheels' */
    float dtheta_odometry_rad;          /* the wheels' heading increment */
    float dtheta_gyro_rad;              /* the gyro's, bias removed (0 without fusion) */
    float dtheta_rad;                   /* the increment that moved the pose */
    botlab_imu_state_t imu_state;       /* IMU_STARTING when fusion is off */
    bool imu_trusted;
    float gyro_bias_rad_s;
    botlab_gyrodometry_source_t heading_source_used;
    botlab_status_t status;             /* first non-OK status of this tick */
} botlab_firmware_output_t;

typedef struct {
    botlab_firmware_config_t cfg;
    botlab_encoder_t left_encoder, right_encoder;
    botlab_odometry_t odometry;
    botlab_drive_t drive;
    botlab_imu_health_t imu_health;
    botlab_gyro_bias_t gyro_bias;
    botlab_gyrodometry_t gyrodometry;
} botlab_firmware_t;

/* The table's defaults (the sub-configs' own defaults inside). */
botlab_firmware_config_t botlab_firmware_default_config(void);
/* The config as the firmware uses it: *cfg with the handed-down fields
 * copied into the sub-configs (a NULL cfg gives the defaults, handed down). */
botlab_firmware_config_t botlab_firmware_used_config(const botlab_firmware_config_t *cfg);
/* Checks the used config (above); the refused field's full path goes to
 * *where (if not NULL): "dt_s", "left_encoder.polarity",
 * "drive.gains.left_wheel.kp", "gyro_bias.time_constant_s"; "" on success,
 * "cfg" for a NULL cfg. */
botlab_status_t botlab_firmware_validate(const botlab_firmware_config_t *cfg, botlab_field_path_t *where);
/* Validates, then initialises every module from the used config (fw->cfg
 * is the used config). */
botlab_status_t botlab_firmware_init(botlab_firmware_t *fw, const botlab_firmware_config_t *cfg);
void botlab_firmware_reset(botlab_firmware_t *fw);
botlab_status_t botlab_firmware_command(botlab_firmware_t *fw, const botlab_drive_command_t *cmd);
botlab_status_t botlab_firmware_step(botlab_firmware_t *fw, const botlab_firmware_input_t *in,
                                     botlab_firmware_output_t *out);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_FIRMWARE_H */
