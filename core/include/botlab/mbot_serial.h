/* The MBot board's serial protocol, both ends: frames, the topic table and
 * the packed payloads, as the stock firmware and its host bridge speak them
 * on /dev/mbot_lcm (the MBot firmware, mbot-project/mbot_firmware).
 *
 * Frame (rosserial style), 8 bytes around the payload:
 *
 *     FF FE len_lo len_hi cs1 topic_lo topic_hi payload[len] cs2
 *     cs1 = 255 - ((len_lo + len_hi) % 256)
 *     cs2 = 255 - ((topic_lo + topic_hi + sum(payload)) % 256)
 *
 * len and topic are read little-endian (lo | hi << 8).  The stock sender
 * writes them as `x % 255` and `x >> 8`, which is the same for x <= 254 only:
 * a 255-byte payload goes out as len 0.  The encoder writes the stock
 * sender's bytes and refuses topic ids and lengths above 254, where those
 * bytes would be read as another frame (see botlab_mbot_encode).
 *
 * Payload: the message's fields in the .lcm file's order (package
 * mbot_lcm_msgs), as a packed little-endian struct: no padding, no LCM
 * fingerprint.  The C structs below have the natural C layout; the
 * pack/unpack functions write and read the bytes one by one, so they give
 * the same bytes on any host (float must be IEEE-754 binary32, as on every
 * target botlab has).  Values are not checked here: a NaN packs and unpacks
 * as it is; refusing one is the caller's (the command's) business.
 *
 * Decoder: a handle over a caller-owned buffer of max_payload + 8 bytes.
 * Bytes go in with botlab_mbot_decoder_feed (any chunking: one byte at a
 * time gives the same frames and counters as the whole stream at once);
 * complete frames come out one at a time with botlab_mbot_decoder_next.  A
 * candidate frame starts at an FF byte; it is dropped, and counted, when
 *   - the byte after FF is not FE, or cs1 is wrong       (dropped_bad_header)
 *   - len exceeds the buffer's max_payload               (dropped_oversized)
 *   - cs2 is wrong                                       (dropped_bad_checksum)
 * and the search for FF resumes at the byte after the dropped candidate's
 * FF, so a real frame that starts inside a false one is still found.  Bytes
 * skipped while searching for FF are counted in bytes_skipped.  Every byte
 * fed is thus in exactly one of: a frame returned (8 + len bytes), a
 * skipped byte, the FF of a dropped candidate (one per drop), or the
 * pending bytes of a frame not yet complete.
 *
 * Unknown topic ids and wrong payload sizes are for the dispatcher:
 * botlab_mbot_topic_find says whether a topic is known and its payload
 * size, and botlab_mbot_decoder_classify does the check and counts
 * dropped_unknown_topic / dropped_wrong_size in the decoder.
 *
 * No heap, no stdio, no clock, no float arithmetic (floats are copied bit
 * for bit): the board image can use this module as it is.
 */
#ifndef BOTLAB_MBOT_SERIAL_H
#define BOTLAB_MBOT_SERIAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "botlab/params.h"
#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* --- the frame ------------------------------------------------------------ */

#define BOTLAB_MBOT_SYNC_BYTE 0xFFu     /* first byte of every frame */
#define BOTLAB_MBOT_PROTOCOL_BYTE 0xFEu /* second byte (rosserial's protocol version) */
#define BOTLAB_MBOT_HEADER_BYTES 7u     /* FF FE len_lo len_hi cs1 topic_lo topic_hi */
#define BOTLAB_MBOT_OVERHEAD_BYTES 8u   /* header + cs2 */
/* The largest topic id and payload the encoder writes: above 254, the stock
 * sender's `% 255` low byte is not the value's low byte. */
#define BOTLAB_MBOT_MAX_TOPIC_ID 254u
#define BOTLAB_MBOT_MAX_PAYLOAD_BYTES 254u
/* Bytes of a frame carrying payload_bytes; also the decoder buffer that
 * accepts payloads up to payload_bytes. */
#define BOTLAB_MBOT_FRAME_BYTES(payload_bytes) ((size_t)(payload_bytes) + BOTLAB_MBOT_OVERHEAD_BYTES)

/* --- payloads ------------------------------------------------------------- */

/* Members of each payload, in the .lcm file's order: S(type, name) a scalar,
 * A(type, name, count) an array; type is int16_t, int32_t, int64_t or float.
 * utime is in microseconds; index 0 of the wheel arrays is the left wheel,
 * 1 the right, 2 unused.  The C structs, pack/unpack and the Python
 * binding's dict keys all come from these lists. */
#define BOTLAB_MBOT_TIMESTAMP_MEMBERS(S, A) S(int64_t, utime)
#define BOTLAB_MBOT_POSE2D_MEMBERS(S, A) S(int64_t, utime) S(float, x) S(float, y) S(float, theta)
#define BOTLAB_MBOT_TWIST2D_MEMBERS(S, A) S(int64_t, utime) S(float, vx) S(float, vy) S(float, wz)
#define BOTLAB_MBOT_MOTOR_PWM_MEMBERS(S, A) S(int64_t, utime) A(float, pwm, 3)
#define BOTLAB_MBOT_MOTOR_VEL_MEMBERS(S, A) S(int64_t, utime) A(float, velocity, 3)
#define BOTLAB_MBOT_ENCODERS_MEMBERS(S, A) \
    S(int64_t, utime) A(int64_t, ticks, 3) A(int32_t, delta_ticks, 3) S(int32_t, delta_time)
#define BOTLAB_MBOT_IMU_MEMBERS(S, A)                                                          \
    S(int64_t, utime) A(float, gyro, 3) A(float, accel, 3) A(float, mag, 3) A(float, angles_rpy, 3) \
    A(float, angles_quat, 4) S(float, temp)
#define BOTLAB_MBOT_ANALOG_MEMBERS(S, A) S(int64_t, utime) A(int16_t, raw, 4) A(float, volts, 4)

/* The payload types: P(NAME, name, lcm_type, bytes).  NAME names the
 * constants (BOTLAB_MBOT_PAYLOAD_<NAME>, BOTLAB_MBOT_<NAME>_BYTES) and the
 * member list, name the struct botlab_mbot_<name>_t and its
 * botlab_mbot_<name>_pack / _unpack, lcm_type is the mbot_lcm_msgs type and
 * bytes its packed size (mbot_serial.c asserts it is the members' sum). */
#define BOTLAB_MBOT_PAYLOADS(P)                              \
    P(TIMESTAMP, timestamp, "timestamp_t", 8)                \
    P(POSE2D, pose2d, "pose2D_t", 20)                        \
    P(TWIST2D, twist2d, "twist2D_t", 20)                     \
    P(MOTOR_PWM, motor_pwm, "mbot_motor_pwm_t", 20)          \
    P(MOTOR_VEL, motor_vel, "mbot_motor_vel_t", 20)          \
    P(ENCODERS, encoders, "mbot_encoders_t", 48)             \
    P(IMU, imu, "mbot_imu_t", 76)                            \
    P(ANALOG, analog, "mbot_analog_t", 32)

#define BOTLAB_MBOT_DECLARE_PAYLOAD(NAME, name, lcm_type, bytes) BOTLAB_MBOT_PAYLOAD_##NAME,
typedef enum {
    BOTLAB_MBOT_PAYLOADS(BOTLAB_MBOT_DECLARE_PAYLOAD)
    BOTLAB_MBOT_PAYLOAD_COUNT
} botlab_mbot_payload_t;

/* BOTLAB_MBOT_TIMESTAMP_BYTES = 8, ..._POSE2D_BYTES = 20, ..._IMU_BYTES = 76, ... */
#define BOTLAB_MBOT_DECLARE_PAYLOAD_BYTES(NAME, name, lcm_type, bytes) BOTLAB_MBOT_##NAME##_BYTES = (bytes),
enum { BOTLAB_MBOT_PAYLOADS(BOTLAB_MBOT_DECLARE_PAYLOAD_BYTES) };

#define BOTLAB_MBOT_MEMBER_S(type, name) type name;
#define BOTLAB_MBOT_MEMBER_A(type, name, count) type name[count];
#define BOTLAB_MBOT_DECLARE_MEMBERS(MEMBERS) MEMBERS(BOTLAB_MBOT_MEMBER_S, BOTLAB_MBOT_MEMBER_A)

typedef struct { BOTLAB_MBOT_DECLARE_MEMBERS(BOTLAB_MBOT_TIMESTAMP_MEMBERS) } botlab_mbot_timestamp_t;
typedef struct { BOTLAB_MBOT_DECLARE_MEMBERS(BOTLAB_MBOT_POSE2D_MEMBERS) } botlab_mbot_pose2d_t;
typedef struct { BOTLAB_MBOT_DECLARE_MEMBERS(BOTLAB_MBOT_TWIST2D_MEMBERS) } botlab_mbot_twist2d_t;
typedef struct { BOTLAB_MBOT_DECLARE_MEMBERS(BOTLAB_MBOT_MOTOR_PWM_MEMBERS) } botlab_mbot_motor_pwm_t;
typedef struct { BOTLAB_MBOT_DECLARE_MEMBERS(BOTLAB_MBOT_MOTOR_VEL_MEMBERS) } botlab_mbot_motor_vel_t;
typedef struct { BOTLAB_MBOT_DECLARE_MEMBERS(BOTLAB_MBOT_ENCODERS_MEMBERS) } botlab_mbot_encoders_t;
typedef struct { BOTLAB_MBOT_DECLARE_MEMBERS(BOTLAB_MBOT_IMU_MEMBERS) } botlab_mbot_imu_t;
typedef struct { BOTLAB_MBOT_DECLARE_MEMBERS(BOTLAB_MBOT_ANALOG_MEMBERS) } botlab_mbot_analog_t;

/* pack writes exactly BOTLAB_MBOT_<NAME>_BYTES bytes to out: NULL (msg or
 * out) is BOTLAB_ERR_NULL, out_capacity below the size BOTLAB_ERR_RANGE.
 * unpack reads exactly that many: in_bytes of any other size is
 * BOTLAB_ERR_RANGE.  On an error nothing is written. */
botlab_status_t botlab_mbot_timestamp_pack(const botlab_mbot_timestamp_t *msg, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_timestamp_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_timestamp_t *msg);
botlab_status_t botlab_mbot_pose2d_pack(const botlab_mbot_pose2d_t *msg, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_pose2d_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_pose2d_t *msg);
botlab_status_t botlab_mbot_twist2d_pack(const botlab_mbot_twist2d_t *msg, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_twist2d_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_twist2d_t *msg);
botlab_status_t botlab_mbot_motor_pwm_pack(const botlab_mbot_motor_pwm_t *msg, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_motor_pwm_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_motor_pwm_t *msg);
botlab_status_t botlab_mbot_motor_vel_pack(const botlab_mbot_motor_vel_t *msg, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_motor_vel_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_motor_vel_t *msg);
botlab_status_t botlab_mbot_encoders_pack(const botlab_mbot_encoders_t *msg, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_encoders_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_encoders_t *msg);
botlab_status_t botlab_mbot_imu_pack(const botlab_mbot_imu_t *msg, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_imu_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_imu_t *msg);
botlab_status_t botlab_mbot_analog_pack(const botlab_mbot_analog_t *msg, uint8_t *out, size_t out_capacity);
botlab_status_t botlab_mbot_analog_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_analog_t *msg);

typedef struct {
    const char *lcm_type; /* "pose2D_t" */
    uint16_t bytes;       /* packed size */
} botlab_mbot_payload_info_t;

/* NULL for a value outside the enum. */
const botlab_mbot_payload_info_t *botlab_mbot_payload_info(botlab_mbot_payload_t payload);

/* --- the topics ----------------------------------------------------------- */

#define BOTLAB_MBOT_DIRECTION_VALUES(V)                                       \
    V(BOTLAB_MBOT_, HOST_TO_BOARD, 0, "a command or request the host sends") \
    V(BOTLAB_MBOT_, BOARD_TO_HOST, 1, "a measurement the board publishes")
typedef enum {
    BOTLAB_MBOT_DIRECTION_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_MBOT_DIRECTION_COUNT
} botlab_mbot_direction_t;

/* The stock topics: X(id, channel, PAYLOAD, direction).  The channel is also
 * the LCM channel's name; the payload's size comes from its P row. */
#define BOTLAB_MBOT_TOPICS(X)                                 \
    X(201, MBOT_TIMESYNC, TIMESTAMP, HOST_TO_BOARD)           \
    X(210, MBOT_ODOMETRY, POSE2D, BOARD_TO_HOST)              \
    X(211, MBOT_ODOMETRY_RESET, POSE2D, HOST_TO_BOARD)        \
    X(214, MBOT_VEL_CMD, TWIST2D, HOST_TO_BOARD)              \
    X(220, MBOT_IMU, IMU, BOARD_TO_HOST)                      \
    X(221, MBOT_ENCODERS, ENCODERS, BOARD_TO_HOST)            \
    X(222, MBOT_ENCODERS_RESET, ENCODERS, HOST_TO_BOARD)      \
    X(223, MBOT_ANALOG_IN, ANALOG, BOARD_TO_HOST)             \
    X(230, MBOT_MOTOR_PWM_CMD, MOTOR_PWM, HOST_TO_BOARD)      \
    X(231, MBOT_MOTOR_VEL_CMD, MOTOR_VEL, HOST_TO_BOARD)      \
    X(232, MBOT_MOTOR_VEL, MOTOR_VEL, BOARD_TO_HOST)          \
    X(233, MBOT_MOTOR_PWM, MOTOR_PWM, BOARD_TO_HOST)          \
    X(234, MBOT_VEL, TWIST2D, BOARD_TO_HOST)

/* BOTLAB_MBOT_TIMESYNC = 201, BOTLAB_MBOT_ODOMETRY = 210, ... */
#define BOTLAB_MBOT_DECLARE_TOPIC_ID(id, channel, PAYLOAD, direction) BOTLAB_##channel = (id),
typedef enum { BOTLAB_MBOT_TOPICS(BOTLAB_MBOT_DECLARE_TOPIC_ID) } botlab_mbot_topic_id_t;

#define BOTLAB_MBOT_COUNT_TOPIC(id, channel, PAYLOAD, direction) +1
#define BOTLAB_MBOT_TOPIC_COUNT (0 BOTLAB_MBOT_TOPICS(BOTLAB_MBOT_COUNT_TOPIC))

typedef struct {
    uint16_t id;
    const char *channel;             /* "MBOT_ODOMETRY" */
    botlab_mbot_payload_t payload;
    uint16_t payload_bytes;          /* the payload's packed size */
    botlab_mbot_direction_t direction;
} botlab_mbot_topic_info_t;

/* The table's row `index` (0 .. BOTLAB_MBOT_TOPIC_COUNT - 1, in table
 * order), NULL past the end. */
const botlab_mbot_topic_info_t *botlab_mbot_topic_at(size_t index);
/* The row of topic `id`, NULL when the id is not a stock topic. */
const botlab_mbot_topic_info_t *botlab_mbot_topic_find(uint16_t id);

/* --- encoding ------------------------------------------------------------- */

/* Writes the frame of `payload` (payload_bytes bytes; NULL allowed when 0)
 * on topic_id into out and its size, payload_bytes + 8, into *written
 * (NULL allowed; 0 on an error).  Refuses: out NULL, or payload NULL with
 * payload_bytes > 0 (BOTLAB_ERR_NULL); topic_id or payload_bytes above 254,
 * or out_capacity below the frame's size (BOTLAB_ERR_RANGE).  On an error
 * nothing is written to out.  The bytes are the stock sender's for every
 * frame it accepts. */
botlab_status_t botlab_mbot_encode(uint16_t topic_id, const uint8_t *payload, size_t payload_bytes, uint8_t *out,
                                   size_t out_capacity, size_t *written);

/* --- decoding ------------------------------------------------------------- */

/* What the decoder dropped and delivered, C(name, doc) in counting order. */
#define BOTLAB_MBOT_COUNTERS(C)                                                        \
    C(frames_ok, "frames that passed every check, returned by next")                  \
    C(bytes_skipped, "bytes skipped while searching for FF (garbage)")                \
    C(dropped_bad_header, "candidates whose second byte was not FE or whose cs1 was wrong") \
    C(dropped_oversized, "candidates whose len exceeds the decoder's max payload")    \
    C(dropped_bad_checksum, "candidates whose cs2 was wrong")                         \
    C(dropped_unknown_topic, "frames of a topic id not in the table (classify)")      \
    C(dropped_wrong_size, "frames of a known topic with another payload size (classify)")

#define BOTLAB_MBOT_DECLARE_COUNTER(name, doc) uint32_t name;
typedef struct {
    BOTLAB_MBOT_COUNTERS(BOTLAB_MBOT_DECLARE_COUNTER)
} botlab_mbot_counters_t;

typedef struct {
    uint8_t *buffer;   /* caller-owned, capacity bytes */
    size_t capacity;   /* max_payload + 8 */
    size_t start, end; /* the bytes held: buffer[start .. end) */
    size_t release;    /* bytes of the frame last returned, dropped on the next call */
    botlab_mbot_counters_t counters;
} botlab_mbot_decoder_t;

/* A decoded frame.  payload points into the decoder's buffer and is valid
 * until the next call of feed, next or reset on that decoder. */
typedef struct {
    uint16_t topic_id;
    uint16_t payload_bytes;
    const uint8_t *payload;
} botlab_mbot_frame_t;

/* A decoder over buffer (buffer_bytes = BOTLAB_MBOT_FRAME_BYTES(max payload),
 * so frames whose len exceeds buffer_bytes - 8 are oversized).  Refuses a
 * NULL dec or buffer (BOTLAB_ERR_NULL) and buffer_bytes below 8 or above
 * BOTLAB_MBOT_FRAME_BYTES(65535), the largest frame len can announce
 * (BOTLAB_ERR_RANGE); *dec is untouched on an error. */
botlab_status_t botlab_mbot_decoder_init(botlab_mbot_decoder_t *dec, uint8_t *buffer, size_t buffer_bytes);
/* Forgets the bytes held and zeroes the counters. */
void botlab_mbot_decoder_reset(botlab_mbot_decoder_t *dec);
/* Takes as many of the n bytes as the buffer has room for and returns that
 * count: after next has returned false, at least one (when n > 0), so
 *     while (n > 0) { k = feed(dec, p, n); p += k; n -= k; while (next(dec, &f)) use(&f); }
 * reads any stream.  NULL dec or bytes (with n > 0) takes nothing. */
size_t botlab_mbot_decoder_feed(botlab_mbot_decoder_t *dec, const uint8_t *bytes, size_t n);
/* The next complete frame into *frame: true when there is one, false when
 * the bytes held are the start of a frame not yet complete (or none).
 * Drops and counts what fails a check on the way.  NULL arguments: false. */
bool botlab_mbot_decoder_next(botlab_mbot_decoder_t *dec, botlab_mbot_frame_t *frame);
/* Bytes held for a frame not yet complete (0 for NULL). */
size_t botlab_mbot_decoder_pending(const botlab_mbot_decoder_t *dec);
/* The largest payload the decoder accepts, buffer_bytes - 8 (0 for NULL). */
size_t botlab_mbot_decoder_max_payload(const botlab_mbot_decoder_t *dec);
/* The dispatcher's check: the frame's row in the topic table when its topic
 * is known and its payload has that topic's size; else NULL, counting
 * dropped_unknown_topic or dropped_wrong_size in dec (dec may be NULL: no
 * count).  A NULL frame gives NULL and counts nothing. */
const botlab_mbot_topic_info_t *botlab_mbot_decoder_classify(botlab_mbot_decoder_t *dec,
                                                             const botlab_mbot_frame_t *frame);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_MBOT_SERIAL_H */
