/* The MBot control board's protocol logic: what the RP2040 image runs around
 * the firmware loop (firmware.h) on every pass of its main loop, and what it
 * does with every frame the host sends (mbot_serial.h).  The Rust glue of the
 * image only moves bytes and reads the hardware; the host tests this very code
 * (core/tests/test_mbot_board.cpp).  The Python reference of the behaviour is
 * the simulator served as a board, src/botlab/mbot/board.py; the differences
 * are marked [differs] below.
 *
 * Use (caller-owned memory, no heap, no clock: every time is the board's
 * microsecond timer since boot, now_us, given by the caller):
 *
 *     botlab_mbot_board_init(&b, &fw_cfg, &board_cfg, &identity, dec_buf, sizeof dec_buf, fram, 512);
 *     loop every fw_cfg.dt_s:
 *         botlab_mbot_board_receive(&b, rx, n, now_us);        bytes from USB
 *         botlab_mbot_board_pass(&b, &in, &out, tx, cap, &len); duties, frames
 *         write out.duty_left/right to the H-bridges, tx[0 .. len) to USB
 *         if (out.persist.pending) { FRAM write; botlab_mbot_board_persisted(&b, ok); }
 *         botlab_mbot_board_note_pass(&b, pass_us, overran);   the glue's timing
 *
 * --- The clock and the link ----------------------------------------------
 * Nothing is published before the first TIMESYNC.  A TIMESYNC (utime >= 0;
 * negative is refused) sets the clock:
 *     utime(now_us) = sync_utime + (now_us - now_us at that TIMESYNC)
 * and brings the link up.  At a pass with now_us - now_us_at_sync >
 * timesync_timeout_s (strictly more, as the stock MBOT_TIMEOUT_US test) the
 * link goes down: motors 0, publishing stops, the held command is dropped.
 *
 * --- Commands --------------------------------------------------------------
 * MOTOR_PWM_CMD  pwm[i] is the duty at wheel i's H-bridge: the firmware gets
 *                PWM mode duty = pwm[i] * motor_polarity[i] (it multiplies by
 *                the polarity again on the way out, so the bridge sees pwm[i]).
 * MOTOR_VEL_CMD  velocity[i] rad/s of wheel i in the link's sense (the wheel's
 *                own: docs/mbot.md, src/botlab/mbot/wheels.py): WHEEL_PID mode,
 *                WHEELS set-point rim speed = velocity[i] * motor_polarity[i]
 *                * wheel_radius_m (forward sense), with the calibration
 *                feed-forward as the drive config says (wheel_feedforward).
 * VEL_CMD        BODY set-point (vx, wz) in FRAME_ADVANCED mode; vy is
 *                checked, then ignored.
 * ENCODERS_RESET ticks[i] (|ticks| <= 2^62) becomes the count reported now:
 *                an offset on the unwrapped counts (the firmware's own
 *                counting is untouched).
 * ODOMETRY_RESET the firmware's pose is set (botlab_odometry_reset_to, as the
 *                simulator's reset_odometry); |x|, |y|, |theta| <= 1e4.
 * A command is given to the firmware ONCE (botlab_firmware_command) [differs:
 * board.py re-issues it every pass]; the firmware's own command timeout
 * (drive.command_timeout_s) then stops the motors (out.drive.timed_out).
 * A command received while the link is down (before the first TIMESYNC, or
 * after a timeout) is held and given to the firmware when a TIMESYNC brings
 * the link up, unless it is older than drive.command_timeout_s by then
 * (a stale command never starts the motors).
 * After ANY stop (link down, command timeout, battery low, a command the
 * firmware refused) the motors move again only on a fresh command, never on
 * a TIMESYNC alone [differs].  A stop resets the firmware's drive
 * (botlab_drive_reset): duties 0, PIDs cleared.
 *
 * Refused (counted per topic, the last reason and topic kept; the state is
 * left as it was, the motors keep the last command): a non-finite field;
 * |pwm| > 1; |velocity| > 10 * max_wheel_speed / r; |vx|, |vy| > 10 *
 * max_wheel_speed; |wz| > 10 * 2 max_wheel_speed / b (max_wheel_speed the
 * drive's resolved one: board.py's ABSURD_FACTOR; a merely unreachable speed
 * is accepted and saturated by the drive); utime < 0; a reset out of range;
 * a command while the battery is low.  A command the firmware refuses
 * (botlab_firmware_command not OK) is counted too (under TIMESYNC when it
 * was a held command the TIMESYNC gave); the firmware has then stopped
 * (drive.h), which is a stop as above.
 * Frames the decoder drops, unknown topics and wrong sizes are counted by the
 * decoder (botlab_mbot_decoder_classify; the botlab topics' wrong sizes in
 * its dropped_wrong_size); a board-to-host topic sent to the board is counted
 * in `ignored`.  None of them stops anything.
 *
 * --- The pass ---------------------------------------------------------------
 * measured dt = (now_us - now_us of the previous pass) * 1e-6 s (the first
 * pass: the nominal dt_s; a timer that went backwards gives 0, which the
 * firmware treats as "no period": firmware.h).  In order: the link watchdog,
 * the battery, the firmware step, the command-timeout check, then (link up)
 * the 7 stock frames in the stock image's order, ENCODERS 221, ODOMETRY 210,
 * IMU 220, VEL 234, MOTOR_VEL 232, ANALOG_IN 223, MOTOR_PWM 233, and every
 * status_every_passes passes BOTLAB_STATUS 240.  Fields as board.py fills
 * them:
 *   ENCODERS   ticks = raw signed counts unwrapped + the reset offset (no
 *              polarity: the link's sense), delta_ticks = counts since the
 *              previous ENCODERS frame (clamped to +-INT32_MAX), delta_time =
 *              now_us - now_us of the previous ENCODERS frame (boot: 0),
 *              clamped to INT32_MAX; index 2 is 0.
 *   ODOMETRY   the firmware's pose (x_m, y_m, wrapped heading).
 *   IMU        gyro, accel as given; angles_rpy = (0, 0, yaw), yaw the
 *              gyro z integrated over the measured dt, wrapped; angles_quat =
 *              (cos yaw/2, 0, 0, sin yaw/2); mag 0; temp as given.  With no
 *              IMU (present false) every field is 0, quaternion included:
 *              what the stock image sends when its sensor never answered (its
 *              data struct stays zero-initialised); the firmware then gets
 *              gyro_new_sample = false and its monitor reports the IMU failed.
 *   VEL        the drive's measured body velocity (vx, 0, wz).
 *   MOTOR_VEL  wheel rad/s in the link's sense: speed_m_s / r * motor_polarity.
 *   ANALOG_IN  raw codes (clamped to 4095), volts = code * adc_reference_v /
 *              4096 on channels 0-2, times battery_divider on channel 3.
 *   MOTOR_PWM  the duties written to the H-bridges this pass.
 *
 * --- Battery -----------------------------------------------------------------
 *     battery_v = code[3] / 4096 * adc_reference_v * battery_divider
 * The stock image (mbot-project/mbot_firmware, src/mbot_classic.c,
 * mbot_read_adc) converts with 3.0f / (1 << 12) and "last channel is battery
 * voltage (has 5x divider)": reference 3.0 V, 4096 codes, divider 5.  (board.py
 * uses 3.3 V over 4095: its codes are 10 % off the stock image's.)  Below
 * battery_low_v for battery_low_passes consecutive passes (one noisy sample
 * never stops the robot) the motors stop like a timeout; commands are refused
 * while it lasts, and once the battery is back a fresh command is needed.
 *
 * --- Calibration and the FRAM (MB85RC04V, 512 bytes) -------------------------
 * Stock block at address 0, 72 bytes, the stock image's mbot_params_t
 * (mbot-project/mbot_firmware, mbot/include/mbot/defs/mbot_params.h; written
 * by tests/mbot_calibrate_classic.c, read by src/mbot_classic.c with
 * mbot_read_fram(0, sizeof(params), &params)): little-endian, no padding,
 *     int32 motor_polarity[3], int32 encoder_polarity[3],
 *     float slope_pos[3], itrcpt_pos[3], slope_neg[3], itrcpt_neg[3]
 * index 0 the left motor (MOT_L), 1 the right (MOT_R), 2 unused
 * (include/config/mbot_classic_config.h).  The lines are
 *     d = slope * w + itrcpt,  w in rad/s of the wheel (2 pi / (gear *
 *     resolution) per count), "pos" for w > 0, "neg" for w < 0,
 * in the stock wheel sense, in which d > 0 on both wheels turns the robot
 * clockwise (the calibration's "CW" sweep): the left wheel's sense is
 * forward, the right wheel's backward (mirrored), and the bridge gets
 * motor_polarity * d.  Into botlab's forward sense (wheel_calibration.h,
 * rim speed v m/s, duty > 0 drives forward, bridge = polarity * duty), r the
 * wheel radius:
 *   left:  forward = (slope_pos / r, itrcpt_pos), reverse = (slope_neg / r, itrcpt_neg),
 *          motor and encoder polarity as stored;
 *   right: forward = (slope_neg / r, -itrcpt_neg), reverse = (slope_pos / r, -itrcpt_pos),
 *          motor and encoder polarity negated
 * (right: w = -v / r and d = -duty, so duty = -(slope (-v / r) + itrcpt)).
 * Plausible: polarities +-1 on both wheels, the converted lines pass
 * botlab_firmware_validate.  The stock block has no gains: the image's are kept.
 *
 * botlab's block at BOTLAB_MBOT_FRAM_BOTLAB_ADDRESS (0x80), 72 bytes:
 *     "BLCB" (42 4C 43 42), uint8 layout version 1, uint8 0, uint16 payload
 *     bytes (60), the BOTLAB_CALIBRATION payload (below), uint32 CRC-32
 *     (IEEE 802.3, reflected, init and final xor 0xFFFFFFFF) of the 68 bytes
 *     before it.
 * At init the calibration is: a botlab block that parses and validates;
 * else a plausible stock block, converted; else the image's config as given
 * (the profile's lines, or the image's generated calibration).  Which one is
 * calibration_source in the status topic.
 *
 * --- botlab's topics (not in the stock table BOTLAB_MBOT_TOPICS; stock hosts
 * ignore their ids) -----------------------------------------------------------
 * BOTLAB_STATUS 240, board -> host, BOTLAB_MBOT_STATUS_BYTES = 91, in order:
 *     int64 utime; uint8 version[3] (major, minor, patch); uint8 commit[8];
 *     uint32 passes, overruns, max_pass_us;
 *     uint32 decoder counters in BOTLAB_MBOT_COUNTERS order (7);
 *     uint32 refused, ignored; uint16 last_refused_topic; uint8 last_refusal;
 *     uint32 calibrations_accepted, calibrations_refused, persist_failures;
 *     uint8 link_up, stopped_by, drive_mode (255: none), calibration_source,
 *     watchdog_reset; float battery_v.
 * BOTLAB_CALIBRATION 241, host -> board, BOTLAB_MBOT_CALIBRATION_BYTES = 60:
 *     float left forward slope, intercept, left reverse slope, intercept,
 *     right forward slope, intercept, right reverse slope, intercept
 *     (duty per m/s of the rim, duty: wheel_calibration.h);
 *     int8 left encoder, right encoder, left motor, right motor polarity;
 *     float left wheel kp, ki, kd, right wheel kp, ki, kd (drive.h units).
 *   Validated by building the candidate firmware config (the image's with
 *   these fields) and botlab_firmware_validate.  Accepted: the firmware is
 *   re-initialised with it (the pose kept, motors stopped, a fresh command
 *   needed), and the next pass asks the glue to persist the botlab block
 *   (out.persist).  Refused: counted, nothing changes.
 * Multi-byte values little-endian, written byte by byte (floats as their
 * IEEE-754 bits).
 */
#ifndef BOTLAB_MBOT_BOARD_H
#define BOTLAB_MBOT_BOARD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "botlab/firmware.h"
#include "botlab/mbot_serial.h"
#include "botlab/params.h"
#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* --- botlab's topics ------------------------------------------------------- */

/* X(id, channel, bytes, direction): ids no stock topic uses. */
#define BOTLAB_MBOT_BOARD_TOPICS(X)                              \
    X(240, BOTLAB_STATUS, 91, BOARD_TO_HOST)                     \
    X(241, BOTLAB_CALIBRATION, 60, HOST_TO_BOARD)

#define BOTLAB_MBOT_BOARD_DECLARE_TOPIC_ID(id, channel, bytes, direction) BOTLAB_MBOT_##channel = (id),
typedef enum { BOTLAB_MBOT_BOARD_TOPICS(BOTLAB_MBOT_BOARD_DECLARE_TOPIC_ID) } botlab_mbot_board_topic_id_t;

enum {
    BOTLAB_MBOT_STATUS_BYTES = 91,
    BOTLAB_MBOT_CALIBRATION_BYTES = 60
};

/* Where the stop comes from (out.stopped_by, the status topic). */
#define BOTLAB_MBOT_STOP_VALUES(V)                                                      \
    V(BOTLAB_MBOT_STOP_, NONE, 0, "driving: the firmware follows a command")            \
    V(BOTLAB_MBOT_STOP_, NO_TIMESYNC, 1, "the link is down (no TIMESYNC yet, or too old)") \
    V(BOTLAB_MBOT_STOP_, COMMAND_TIMEOUT, 2, "the firmware's command timeout")            \
    V(BOTLAB_MBOT_STOP_, BATTERY_LOW, 3, "the battery is below battery_low_v")            \
    V(BOTLAB_MBOT_STOP_, NO_COMMAND, 4, "no command since boot or the last stop")
typedef enum {
    BOTLAB_MBOT_STOP_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_MBOT_STOP_COUNT
} botlab_mbot_stop_t;

/* Why the last command was refused (status topic's last_refusal). */
#define BOTLAB_MBOT_REFUSAL_VALUES(V)                                               \
    V(BOTLAB_MBOT_REFUSAL_, NONE, 0, "nothing refused yet")                        \
    V(BOTLAB_MBOT_REFUSAL_, NONFINITE, 1, "a NaN or infinite field")               \
    V(BOTLAB_MBOT_REFUSAL_, RANGE, 2, "a field beyond its limit")                  \
    V(BOTLAB_MBOT_REFUSAL_, NEGATIVE_UTIME, 3, "a TIMESYNC with utime < 0")        \
    V(BOTLAB_MBOT_REFUSAL_, FIRMWARE, 4, "botlab_firmware_command refused it")    \
    V(BOTLAB_MBOT_REFUSAL_, BATTERY_LOW, 5, "a drive command while the battery is low") \
    V(BOTLAB_MBOT_REFUSAL_, CALIBRATION, 6, "a calibration botlab_firmware_validate refused")
typedef enum {
    BOTLAB_MBOT_REFUSAL_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_MBOT_REFUSAL_COUNT
} botlab_mbot_refusal_t;

#define BOTLAB_MBOT_CALIBRATION_SOURCE_VALUES(V)                                   \
    V(BOTLAB_MBOT_CALIBRATION_, PROFILE, 0, "the image's generated config")        \
    V(BOTLAB_MBOT_CALIBRATION_, STOCK_FRAM, 1, "the stock mbot_params_t at FRAM 0") \
    V(BOTLAB_MBOT_CALIBRATION_, BOTLAB_FRAM, 2, "botlab's block at FRAM 0x80 (or a BOTLAB_CALIBRATION)")
typedef enum {
    BOTLAB_MBOT_CALIBRATION_SOURCE_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_MBOT_CALIBRATION_SOURCE_COUNT
} botlab_mbot_calibration_source_t;

/* --- the board's config ------------------------------------------------------ */

/* battery_low_v 10.5 V: the MBot's pack is 3S Li-ion (src/botlab/robots/
 * mbot-*.toml: 12.6 V full, 12.2 V nominal, 11.4 V empty), so 3.5 V a cell:
 * below the profiles' "empty" (a pack that sags under a motor start at 11 V
 * still drives) and well above the 3.0 V a cell that damages the cells.  On
 * USB power alone (no pack, code ~0) the motors stay off, as they should.
 * battery_low_passes 11 = 50 ms at 220 Hz: one or two noisy ADC samples never
 * stop the robot, a real sag does within a twentieth of a second. */
#define BOTLAB_MBOT_BOARD_CONFIG_FIELDS(F, E, S)                                                            \
    F(float, timesync_timeout_s, 1.0f, 0.0f, 3600.0f, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "s",            \
      "no TIMESYNC for longer than this: link down (1 s as the stock MBOT_TIMEOUT_US)")                     \
    F(float, battery_low_v, 10.5f, 0.0f, 100.0f, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "V",                \
      "the motors stop below this battery voltage; 0 = off")                                                \
    F(uint32_t, battery_low_passes, 11u, 1u, 1000000u, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "passes",     \
      "consecutive passes below battery_low_v before the stop")                                             \
    F(float, adc_reference_v, 3.0f, 0.0f, 10.0f, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "V",                 \
      "ADC full scale (the stock image's 3.0 V)")                                                           \
    F(float, battery_divider, 5.0f, 0.0f, 100.0f, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "",                 \
      "battery volts per volt at ADC channel 3 (the stock image's 5)")                                      \
    F(uint32_t, status_every_passes, 22u, 1u, 1000000u, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "passes",    \
      "one BOTLAB_STATUS frame every this many passes (22: 10 Hz at 220 Hz)")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_MBOT_BOARD_CONFIG_FIELDS)
} botlab_mbot_board_config_t;

botlab_mbot_board_config_t botlab_mbot_board_default_config(void);
/* The table's checks; path "battery_low_v", ..., "cfg" for NULL. */
botlab_status_t botlab_mbot_board_validate(const botlab_mbot_board_config_t *cfg, botlab_field_path_t *where);

/* --- the calibration payload and the FRAM layouts ----------------------------- */

typedef struct {
    botlab_wheel_calibration_config_t left, right;  /* duty per m/s of the rim */
    int8_t left_encoder_polarity, right_encoder_polarity;
    int8_t left_motor_polarity, right_motor_polarity;
    float left_kp, left_ki, left_kd, right_kp, right_ki, right_kd;
} botlab_mbot_calibration_t;

/* The payload of BOTLAB_CALIBRATION (60 bytes).  NULL: BOTLAB_ERR_NULL;
 * capacity / size not 60 (unpack: exactly 60): BOTLAB_ERR_RANGE. */
botlab_status_t botlab_mbot_calibration_pack(const botlab_mbot_calibration_t *cal, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_calibration_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_calibration_t *cal);
/* The calibration a firmware config holds (lines, polarities, wheel gains). */
botlab_mbot_calibration_t botlab_mbot_calibration_of(const botlab_firmware_config_t *cfg);
/* base with the calibration's fields set: the candidate config. */
botlab_firmware_config_t botlab_mbot_calibration_apply(const botlab_firmware_config_t *base,
                                                       const botlab_mbot_calibration_t *cal);

#define BOTLAB_MBOT_FRAM_BYTES 512u
#define BOTLAB_MBOT_FRAM_STOCK_ADDRESS 0x00u
#define BOTLAB_MBOT_FRAM_STOCK_BYTES 72u
#define BOTLAB_MBOT_FRAM_BOTLAB_ADDRESS 0x80u
#define BOTLAB_MBOT_FRAM_BOTLAB_BYTES 72u
#define BOTLAB_MBOT_FRAM_BOTLAB_VERSION 1u

/* The stock mbot_params_t (header comment), as stored. */
typedef struct {
    int32_t motor_polarity[3], encoder_polarity[3];
    float slope_pos[3], itrcpt_pos[3], slope_neg[3], itrcpt_neg[3];
} botlab_mbot_stock_params_t;

/* 72 bytes <-> the struct (in_bytes / capacity below 72: RANGE). */
botlab_status_t botlab_mbot_stock_params_parse(const uint8_t *in, size_t in_bytes, botlab_mbot_stock_params_t *p);
botlab_status_t botlab_mbot_stock_params_compose(const botlab_mbot_stock_params_t *p, uint8_t *out,
                                                 size_t out_capacity);
/* The stock lines and polarities in botlab's sense (header comment) with
 * base's wheel gains, written to *cal.  Refused (cal untouched): a polarity
 * of wheel 0 or 1 not +-1 (POLARITY), a non-finite value (NONFINITE),
 * wheel_radius_m not > 0 (RADIUS).  Whether the lines are usable is the
 * firmware's validate's to say. */
botlab_status_t botlab_mbot_stock_to_calibration(const botlab_mbot_stock_params_t *p, float wheel_radius_m,
                                                 const botlab_firmware_config_t *base,
                                                 botlab_mbot_calibration_t *cal);
/* botlab's 72-byte block: compose writes it; parse checks magic, version,
 * length and CRC (any mismatch: BOTLAB_ERR_RANGE) and unpacks the payload. */
botlab_status_t botlab_mbot_botlab_block_compose(const botlab_mbot_calibration_t *cal, uint8_t *out,
                                                 size_t out_capacity);
botlab_status_t botlab_mbot_botlab_block_parse(const uint8_t *in, size_t in_bytes, botlab_mbot_calibration_t *cal);
/* CRC-32 (IEEE, reflected 0xEDB88320, init / final xor 0xFFFFFFFF): "123456789" -> 0xCBF43926. */
uint32_t botlab_mbot_crc32(const uint8_t *bytes, size_t n);

/* --- the status payload ---------------------------------------------------------- */

typedef struct {
    int64_t utime;
    uint8_t version[3];
    uint8_t commit[8];
    uint32_t passes, overruns, max_pass_us;
    botlab_mbot_counters_t decoder;
    uint32_t refused, ignored;
    uint16_t last_refused_topic;
    uint8_t last_refusal;
    uint32_t calibrations_accepted, calibrations_refused, persist_failures;
    uint8_t link_up, stopped_by, drive_mode, calibration_source, watchdog_reset;
    float battery_v;
} botlab_mbot_status_t;

botlab_status_t botlab_mbot_status_pack(const botlab_mbot_status_t *st, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_status_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_status_t *st);

/* --- the board ------------------------------------------------------------------ */

/* What the build knows and the glue passes in at init. */
typedef struct {
    uint8_t version[3];    /* major, minor, patch */
    uint8_t commit[8];     /* the first 8 bytes of the commit id */
    bool watchdog_reset;   /* the last reset was the watchdog's */
} botlab_mbot_board_identity_t;

typedef struct {
    uint64_t now_us;                     /* the board's timer, µs since boot */
    uint32_t left_count, right_count;    /* raw 32-bit PIO counters (no polarity) */
    bool imu_present;                    /* the sensor answered at boot */
    bool imu_new_sample;                 /* a sample arrived since the last pass */
    float gyro_rad_s[3];                 /* latest sample, rad/s (z CCW positive) */
    float accel_m_s2[3];
    float imu_temp_c;
    uint16_t adc_codes[4];               /* raw 12-bit codes, channel 3 the battery */
} botlab_mbot_board_input_t;

typedef struct {
    bool pending;                        /* a block to write */
    uint16_t address;                    /* FRAM byte address */
    const uint8_t *bytes;                /* valid until persisted() or the next accepted calibration */
    size_t bytes_len;
} botlab_mbot_board_persist_t;

typedef struct {
    float duty_left, duty_right;         /* at the H-bridges, polarity applied, [-1, 1]; exactly 0 when stopped */
    bool link_up;
    botlab_mbot_stop_t stopped_by;
    float battery_v;
    botlab_mbot_board_persist_t persist;
    botlab_firmware_output_t firmware;   /* this pass's firmware output */
    botlab_status_t status;              /* the firmware step's; RANGE when a frame did not fit in tx */
} botlab_mbot_board_output_t;

/* The tx bytes a pass may need: the 7 stock frames and the status frame. */
#define BOTLAB_MBOT_BOARD_TX_BYTES                                                                         \
    (BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_ENCODERS_BYTES) + BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_POSE2D_BYTES) + \
     BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_IMU_BYTES) + 3u * BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_TWIST2D_BYTES) + \
     BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_ANALOG_BYTES) + BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_STATUS_BYTES))
/* The decoder buffer for the largest payload the board reads (the status, 91, is the largest of all). */
#define BOTLAB_MBOT_BOARD_DECODER_BYTES BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_STATUS_BYTES)

/* Refusal counts per host-to-board topic, in this order. */
#define BOTLAB_MBOT_BOARD_HANDLED_TOPICS(X) \
    X(TIMESYNC, 201) X(ODOMETRY_RESET, 211) X(VEL_CMD, 214) X(ENCODERS_RESET, 222) \
    X(MOTOR_PWM_CMD, 230) X(MOTOR_VEL_CMD, 231) X(CALIBRATION, 241)
#define BOTLAB_MBOT_BOARD_DECLARE_HANDLED(name, id) BOTLAB_MBOT_HANDLED_##name,
typedef enum {
    BOTLAB_MBOT_BOARD_HANDLED_TOPICS(BOTLAB_MBOT_BOARD_DECLARE_HANDLED)
    BOTLAB_MBOT_HANDLED_COUNT
} botlab_mbot_handled_t;

typedef struct {
    botlab_mbot_board_config_t cfg;
    botlab_firmware_config_t base_cfg;   /* the image's config, as given */
    botlab_firmware_t fw;
    botlab_mbot_decoder_t decoder;
    botlab_mbot_board_identity_t identity;
    botlab_mbot_calibration_source_t calibration_source;
    float limit_wheel_rad_s, limit_speed_m_s, limit_turn_rad_s;  /* the refusal limits */
    uint64_t timeout_us;
    /* clock and link */
    bool synced, link_up;
    int64_t sync_utime;
    uint64_t sync_now_us;
    bool had_pass;
    uint64_t last_pass_us, last_encoders_us;
    /* commands */
    bool driving;                        /* a command is with the firmware, no stop since */
    bool held;                           /* a command waits for the link */
    botlab_drive_command_t held_cmd;
    uint64_t held_us;
    botlab_mbot_stop_t stop_reason;      /* of the last stop (the link up, not driving) */
    /* encoders */
    bool have_raw;
    uint32_t raw[2];
    int64_t unwrapped[2], offset[2], since_message[2];
    /* battery, IMU */
    uint32_t battery_low_run;
    bool battery_low;
    float battery_v;
    float imu_yaw_rad;
    /* counters */
    uint32_t passes, overruns, max_pass_us;
    uint32_t refused[BOTLAB_MBOT_HANDLED_COUNT];
    uint32_t refused_total, ignored;
    uint16_t last_refused_topic;
    botlab_mbot_refusal_t last_refusal;
    uint32_t calibrations_accepted, calibrations_refused, persist_failures;
    /* persistence */
    bool persist_pending;
    uint8_t persist_bytes[BOTLAB_MBOT_FRAM_BOTLAB_BYTES];
} botlab_mbot_board_t;

/* Validates both configs (fw_cfg with botlab_firmware_validate), chooses the
 * calibration from the FRAM image fram_bytes[0 .. fram_len) (NULL / short:
 * none; header comment), inits the firmware and a decoder over decoder_buf
 * (at least BOTLAB_MBOT_BOARD_DECODER_BYTES, so BOTLAB_CALIBRATION fits).
 * identity NULL: zeros.  NULL board / configs / buffer: NULL; a refused
 * config: its status; a short decoder buffer: RANGE. */
botlab_status_t botlab_mbot_board_init(botlab_mbot_board_t *board, const botlab_firmware_config_t *fw_cfg,
                                       const botlab_mbot_board_config_t *board_cfg,
                                       const botlab_mbot_board_identity_t *identity, uint8_t *decoder_buf,
                                       size_t decoder_buf_bytes, const uint8_t *fram_bytes, size_t fram_len);
/* Feeds n bytes to the decoder and acts on every complete frame at now_us. */
void botlab_mbot_board_receive(botlab_mbot_board_t *board, const uint8_t *bytes, size_t n, uint64_t now_us);
/* One main-loop pass (header comment).  tx may be NULL (tx_capacity 0):
 * nothing is written; a frame that does not fit is skipped (status RANGE).
 * *tx_len (NULL allowed) gets the bytes written.  NULL board / in / out: NULL. */
botlab_status_t botlab_mbot_board_pass(botlab_mbot_board_t *board, const botlab_mbot_board_input_t *in,
                                       botlab_mbot_board_output_t *out, uint8_t *tx, size_t tx_capacity,
                                       size_t *tx_len);
/* The glue wrote out.persist (ok) or failed (counted in persist_failures);
 * either way the request is cleared. */
void botlab_mbot_board_persisted(botlab_mbot_board_t *board, bool ok);
/* The previous pass took pass_us and overran its period (overran). */
void botlab_mbot_board_note_pass(botlab_mbot_board_t *board, uint32_t pass_us, bool overran);
/* The status as the topic would carry it at now_us. */
botlab_mbot_status_t botlab_mbot_board_status(const botlab_mbot_board_t *board, uint64_t now_us);
/* The board's clock at now_us (0 before the first TIMESYNC). */
int64_t botlab_mbot_board_utime(const botlab_mbot_board_t *board, uint64_t now_us);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_MBOT_BOARD_H */
