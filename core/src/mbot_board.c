/* The MBot board's protocol logic around the firmware loop (mbot_board.h);
 * its byte layouts are mbot_board_layout.c. */
#include "botlab/mbot_board.h"

#include <math.h>
#include <string.h>

#include "botlab/wheel_calibration.h"

#define K_INT32_MAX 2147483647LL
#define K_MAX_TICKS (1LL << 62)
#define K_MAX_POSE 1.0e4f
#define K_ABSURD_FACTOR 10.0f
#define K_ADC_CODES 4096.0f   /* the stock image's 1 << 12 */
#define K_ADC_MAX_CODE 4095u
#define K_BATTERY_CHANNEL 3u
#define K_DRIVE_MODE_NONE 255u

BOTLAB_DEFINE_DEFAULT(botlab_mbot_board_config_t, mbot_board, BOTLAB_MBOT_BOARD_CONFIG_FIELDS)

botlab_status_t botlab_mbot_board_validate(const botlab_mbot_board_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_MBOT_BOARD_CONFIG_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

/* --- the board ------------------------------------------------------------------------ */

/* The refusal limits from the firmware's resolved max wheel speed (board.py). */
static void set_limits(botlab_mbot_board_t *b)
{
    const float m = b->fw.drive.max_wheel_speed_m_s;
    b->limit_wheel_rad_s = K_ABSURD_FACTOR * m / b->fw.cfg.wheel_radius_m;
    b->limit_speed_m_s = K_ABSURD_FACTOR * m;
    b->limit_turn_rad_s = K_ABSURD_FACTOR * 2.0f * m / b->fw.cfg.wheel_base_m;
}

/* Inits the firmware from cfg, keeping the odometry pose when keep_pose. */
static botlab_status_t start_firmware(botlab_mbot_board_t *b, const botlab_firmware_config_t *cfg, bool keep_pose)
{
    const botlab_pose_t pose = b->fw.odometry.pose;
    const botlab_status_t st = botlab_firmware_init(&b->fw, cfg);
    if (st != BOTLAB_OK) {
        return st;
    }
    if (keep_pose) {
        botlab_odometry_reset_to(&b->fw.odometry, pose.x_m, pose.y_m, pose.heading_unwrapped_rad);
    }
    set_limits(b);
    return BOTLAB_OK;
}

/* The calibration in the FRAM image, if any usable one (header comment). */
static botlab_mbot_calibration_source_t choose_calibration(const botlab_firmware_config_t *base,
                                                           const uint8_t *fram, size_t fram_len,
                                                           botlab_firmware_config_t *chosen)
{
    botlab_mbot_calibration_t cal;
    botlab_firmware_config_t candidate;
    if (fram != NULL && fram_len >= BOTLAB_MBOT_FRAM_BOTLAB_ADDRESS + BOTLAB_MBOT_FRAM_BOTLAB_BYTES &&
        botlab_mbot_botlab_block_parse(fram + BOTLAB_MBOT_FRAM_BOTLAB_ADDRESS, BOTLAB_MBOT_FRAM_BOTLAB_BYTES,
                                       &cal) == BOTLAB_OK) {
        candidate = botlab_mbot_calibration_apply(base, &cal);
        if (botlab_firmware_validate(&candidate, NULL) == BOTLAB_OK) {
            *chosen = candidate;
            return BOTLAB_MBOT_CALIBRATION_BOTLAB_FRAM;
        }
    }
    botlab_mbot_stock_params_t stock;
    if (fram != NULL && fram_len >= BOTLAB_MBOT_FRAM_STOCK_ADDRESS + BOTLAB_MBOT_FRAM_STOCK_BYTES &&
        botlab_mbot_stock_params_parse(fram + BOTLAB_MBOT_FRAM_STOCK_ADDRESS, BOTLAB_MBOT_FRAM_STOCK_BYTES,
                                       &stock) == BOTLAB_OK &&
        botlab_mbot_stock_to_calibration(&stock, base->wheel_radius_m, base, &cal) == BOTLAB_OK) {
        candidate = botlab_mbot_calibration_apply(base, &cal);
        if (botlab_firmware_validate(&candidate, NULL) == BOTLAB_OK) {
            *chosen = candidate;
            return BOTLAB_MBOT_CALIBRATION_STOCK_FRAM;
        }
    }
    *chosen = *base;
    return BOTLAB_MBOT_CALIBRATION_PROFILE;
}

botlab_status_t botlab_mbot_board_init(botlab_mbot_board_t *board, const botlab_firmware_config_t *fw_cfg,
                                       const botlab_mbot_board_config_t *board_cfg,
                                       const botlab_mbot_board_identity_t *identity, uint8_t *decoder_buf,
                                       size_t decoder_buf_bytes, const uint8_t *fram_bytes, size_t fram_len)
{
    if (board == NULL || fw_cfg == NULL || board_cfg == NULL || decoder_buf == NULL) {
        return BOTLAB_ERR_NULL;
    }
    botlab_status_t st = botlab_mbot_board_validate(board_cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    st = botlab_firmware_validate(fw_cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    if (decoder_buf_bytes < BOTLAB_MBOT_BOARD_DECODER_BYTES) {
        return BOTLAB_ERR_RANGE;
    }
    memset(board, 0, sizeof *board);
    board->cfg = *board_cfg;
    board->base_cfg = *fw_cfg;
    if (identity != NULL) {
        board->identity = *identity;
    }
    botlab_firmware_config_t chosen;
    board->calibration_source = choose_calibration(fw_cfg, fram_bytes, fram_len, &chosen);
    st = start_firmware(board, &chosen, false);
    if (st == BOTLAB_OK) {
        st = botlab_mbot_decoder_init(&board->decoder, decoder_buf, decoder_buf_bytes);
    }
    if (st != BOTLAB_OK) {
        return st;
    }
    /* Rounded to the µs (1.0 s is exactly 1e6); at most 3600 s, so it fits in
     * 32 bits, and the float -> uint32 conversion needs no double helper on the
     * M0+ (float -> uint64 would pull libgcc's __aeabi_f2ulz). */
    board->timeout_us = (uint64_t)(uint32_t)(board_cfg->timesync_timeout_s * 1.0e6f + 0.5f);
    board->stop_reason = BOTLAB_MBOT_STOP_NO_COMMAND;
    board->last_refusal = BOTLAB_MBOT_REFUSAL_NONE;
    return BOTLAB_OK;
}

int64_t botlab_mbot_board_utime(const botlab_mbot_board_t *board, uint64_t now_us)
{
    if (board == NULL || !board->synced) {
        return 0;
    }
    /* the difference as signed: a now_us a little before the sync is a small negative */
    return board->sync_utime + (int64_t)(now_us - board->sync_now_us);
}

/* A stop (header comment): the drive released, the command forgotten. */
static void stop(botlab_mbot_board_t *b, botlab_mbot_stop_t reason)
{
    botlab_drive_reset(&b->fw.drive);
    b->driving = false;
    b->stop_reason = reason;
}

static void refuse(botlab_mbot_board_t *b, botlab_mbot_handled_t topic, uint16_t id, botlab_mbot_refusal_t why)
{
    b->refused[topic] += 1u;
    b->refused_total += 1u;
    b->last_refused_topic = id;
    b->last_refusal = why;
}

/* Gives cmd to the firmware now; false when the firmware refused it. */
static bool give(botlab_mbot_board_t *b, const botlab_drive_command_t *cmd)
{
    if (botlab_firmware_command(&b->fw, cmd) != BOTLAB_OK) {
        stop(b, BOTLAB_MBOT_STOP_NO_COMMAND); /* the drive has stopped itself (drive.h) */
        return false;
    }
    b->driving = true;
    b->stop_reason = BOTLAB_MBOT_STOP_NONE;
    return true;
}

static void drive_command(botlab_mbot_board_t *b, botlab_mbot_handled_t topic, uint16_t id,
                          const botlab_drive_command_t *cmd, uint64_t now_us)
{
    if (b->battery_low) {
        refuse(b, topic, id, BOTLAB_MBOT_REFUSAL_BATTERY_LOW);
        return;
    }
    if (!b->link_up) {
        b->held = true;
        b->held_cmd = *cmd;
        b->held_us = now_us;
        return;
    }
    b->held = false;
    if (!give(b, cmd)) {
        refuse(b, topic, id, BOTLAB_MBOT_REFUSAL_FIRMWARE);
    }
}

static botlab_drive_command_t zero_command(void)
{
    botlab_drive_command_t c;
    memset(&c, 0, sizeof c);
    return c;
}

/* NONE when every value is finite and within +-limit. */
static botlab_mbot_refusal_t check_values(const float *v, unsigned n, float limit)
{
    for (unsigned i = 0; i < n; ++i) {
        if (!botlab_isfinite(v[i])) {
            return BOTLAB_MBOT_REFUSAL_NONFINITE;
        }
    }
    for (unsigned i = 0; i < n; ++i) {
        if (fabsf(v[i]) > limit) {
            return BOTLAB_MBOT_REFUSAL_RANGE;
        }
    }
    return BOTLAB_MBOT_REFUSAL_NONE;
}

static void on_timesync(botlab_mbot_board_t *b, const uint8_t *payload, uint64_t now_us)
{
    botlab_mbot_timestamp_t m;
    (void)botlab_mbot_timestamp_unpack(payload, BOTLAB_MBOT_TIMESTAMP_BYTES, &m);
    if (m.utime < 0) {
        refuse(b, BOTLAB_MBOT_HANDLED_TIMESYNC, BOTLAB_MBOT_TIMESYNC, BOTLAB_MBOT_REFUSAL_NEGATIVE_UTIME);
        return;
    }
    b->synced = true;
    b->sync_utime = m.utime;
    b->sync_now_us = now_us;
    if (!b->link_up) {
        b->link_up = true;
        if (b->held) {
            /* a command held for longer than the firmware's timeout is stale */
            const float age_s = (float)(now_us - b->held_us) * 1.0e-6f;
            const float timeout_s = b->fw.cfg.drive.command_timeout_s;
            b->held = false;
            if (!(timeout_s > 0.0f) || !(age_s > timeout_s)) {
                if (!give(b, &b->held_cmd)) {
                    refuse(b, BOTLAB_MBOT_HANDLED_TIMESYNC, BOTLAB_MBOT_TIMESYNC, BOTLAB_MBOT_REFUSAL_FIRMWARE);
                }
            }
        }
    }
}

static void on_motor_pwm(botlab_mbot_board_t *b, const uint8_t *payload, uint64_t now_us)
{
    botlab_mbot_motor_pwm_t m;
    (void)botlab_mbot_motor_pwm_unpack(payload, BOTLAB_MBOT_MOTOR_PWM_BYTES, &m);
    const botlab_mbot_refusal_t why = check_values(m.pwm, 3u, 1.0f);
    if (why != BOTLAB_MBOT_REFUSAL_NONE) {
        refuse(b, BOTLAB_MBOT_HANDLED_MOTOR_PWM_CMD, BOTLAB_MBOT_MOTOR_PWM_CMD, why);
        return;
    }
    botlab_drive_command_t c = zero_command();
    c.mode = BOTLAB_DRIVE_PWM;
    /* the firmware multiplies by the polarity again: the bridge gets pwm */
    c.duty_left = m.pwm[0] * (float)b->fw.cfg.left_motor_polarity;
    c.duty_right = m.pwm[1] * (float)b->fw.cfg.right_motor_polarity;
    drive_command(b, BOTLAB_MBOT_HANDLED_MOTOR_PWM_CMD, BOTLAB_MBOT_MOTOR_PWM_CMD, &c, now_us);
}

static void on_motor_vel(botlab_mbot_board_t *b, const uint8_t *payload, uint64_t now_us)
{
    botlab_mbot_motor_vel_t m;
    (void)botlab_mbot_motor_vel_unpack(payload, BOTLAB_MBOT_MOTOR_VEL_BYTES, &m);
    const botlab_mbot_refusal_t why = check_values(m.velocity, 3u, b->limit_wheel_rad_s);
    if (why != BOTLAB_MBOT_REFUSAL_NONE) {
        refuse(b, BOTLAB_MBOT_HANDLED_MOTOR_VEL_CMD, BOTLAB_MBOT_MOTOR_VEL_CMD, why);
        return;
    }
    const float r = b->fw.cfg.wheel_radius_m;
    botlab_drive_command_t c = zero_command();
    c.mode = BOTLAB_DRIVE_WHEEL_PID;
    c.kind = BOTLAB_SETPOINT_WHEELS;
    c.left_m_s = m.velocity[0] * (float)b->fw.cfg.left_motor_polarity * r;
    c.right_m_s = m.velocity[1] * (float)b->fw.cfg.right_motor_polarity * r;
    drive_command(b, BOTLAB_MBOT_HANDLED_MOTOR_VEL_CMD, BOTLAB_MBOT_MOTOR_VEL_CMD, &c, now_us);
}

static void on_vel(botlab_mbot_board_t *b, const uint8_t *payload, uint64_t now_us)
{
    botlab_mbot_twist2d_t m;
    (void)botlab_mbot_twist2d_unpack(payload, BOTLAB_MBOT_TWIST2D_BYTES, &m);
    const float all[3] = {m.vx, m.vy, m.wz};
    botlab_mbot_refusal_t why = check_values(all, 3u, BOTLAB_INF_F);
    if (why == BOTLAB_MBOT_REFUSAL_NONE) {
        why = check_values(all, 2u, b->limit_speed_m_s);
    }
    if (why == BOTLAB_MBOT_REFUSAL_NONE) {
        why = check_values(&m.wz, 1u, b->limit_turn_rad_s);
    }
    if (why != BOTLAB_MBOT_REFUSAL_NONE) {
        refuse(b, BOTLAB_MBOT_HANDLED_VEL_CMD, BOTLAB_MBOT_VEL_CMD, why);
        return;
    }
    botlab_drive_command_t c = zero_command();
    c.mode = BOTLAB_DRIVE_FRAME_ADVANCED;
    c.kind = BOTLAB_SETPOINT_BODY;
    c.vx_m_s = m.vx;
    c.wz_rad_s = m.wz;
    drive_command(b, BOTLAB_MBOT_HANDLED_VEL_CMD, BOTLAB_MBOT_VEL_CMD, &c, now_us);
}

static void on_encoders_reset(botlab_mbot_board_t *b, const uint8_t *payload)
{
    botlab_mbot_encoders_t m;
    (void)botlab_mbot_encoders_unpack(payload, BOTLAB_MBOT_ENCODERS_BYTES, &m);
    for (unsigned i = 0; i < 3u; ++i) {
        if (m.ticks[i] > K_MAX_TICKS || m.ticks[i] < -K_MAX_TICKS) {
            refuse(b, BOTLAB_MBOT_HANDLED_ENCODERS_RESET, BOTLAB_MBOT_ENCODERS_RESET, BOTLAB_MBOT_REFUSAL_RANGE);
            return;
        }
    }
    for (unsigned w = 0; w < 2u; ++w) {
        b->offset[w] = m.ticks[w] - b->unwrapped[w];
    }
}

static void on_odometry_reset(botlab_mbot_board_t *b, const uint8_t *payload)
{
    botlab_mbot_pose2d_t m;
    (void)botlab_mbot_pose2d_unpack(payload, BOTLAB_MBOT_POSE2D_BYTES, &m);
    const float v[3] = {m.x, m.y, m.theta};
    const botlab_mbot_refusal_t why = check_values(v, 3u, K_MAX_POSE);
    if (why != BOTLAB_MBOT_REFUSAL_NONE) {
        refuse(b, BOTLAB_MBOT_HANDLED_ODOMETRY_RESET, BOTLAB_MBOT_ODOMETRY_RESET, why);
        return;
    }
    botlab_odometry_reset_to(&b->fw.odometry, m.x, m.y, m.theta);
}

static void on_calibration(botlab_mbot_board_t *b, const uint8_t *payload)
{
    botlab_mbot_calibration_t cal;
    (void)botlab_mbot_calibration_unpack(payload, BOTLAB_MBOT_CALIBRATION_BYTES, &cal);
    const botlab_firmware_config_t candidate = botlab_mbot_calibration_apply(&b->base_cfg, &cal);
    if (botlab_firmware_validate(&candidate, NULL) != BOTLAB_OK) {
        b->calibrations_refused += 1u;
        refuse(b, BOTLAB_MBOT_HANDLED_CALIBRATION, BOTLAB_MBOT_BOTLAB_CALIBRATION, BOTLAB_MBOT_REFUSAL_CALIBRATION);
        return;
    }
    /* validated above, so init succeeds; the motors stop (a fresh command needed) */
    (void)start_firmware(b, &candidate, true);
    b->driving = false;
    b->held = false;
    b->stop_reason = BOTLAB_MBOT_STOP_NO_COMMAND;
    b->calibration_source = BOTLAB_MBOT_CALIBRATION_BOTLAB_FRAM;
    b->calibrations_accepted += 1u;
    (void)botlab_mbot_botlab_block_compose(&cal, b->persist_bytes, sizeof b->persist_bytes);
    b->persist_pending = true;
}

static void dispatch(botlab_mbot_board_t *b, const botlab_mbot_frame_t *f, uint64_t now_us)
{
    if (f->topic_id == BOTLAB_MBOT_BOTLAB_CALIBRATION || f->topic_id == BOTLAB_MBOT_BOTLAB_STATUS) {
        const uint16_t want = f->topic_id == BOTLAB_MBOT_BOTLAB_STATUS ? BOTLAB_MBOT_STATUS_BYTES
                                                                       : BOTLAB_MBOT_CALIBRATION_BYTES;
        if (f->payload_bytes != want) {
            b->decoder.counters.dropped_wrong_size += 1u;
        } else if (f->topic_id == BOTLAB_MBOT_BOTLAB_CALIBRATION) {
            on_calibration(b, f->payload);
        } else {
            b->ignored += 1u; /* the board's own topic */
        }
        return;
    }
    const botlab_mbot_topic_info_t *t = botlab_mbot_decoder_classify(&b->decoder, f);
    if (t == NULL) {
        return; /* counted by classify */
    }
    switch (t->id) {
    case BOTLAB_MBOT_TIMESYNC:
        on_timesync(b, f->payload, now_us);
        break;
    case BOTLAB_MBOT_MOTOR_PWM_CMD:
        on_motor_pwm(b, f->payload, now_us);
        break;
    case BOTLAB_MBOT_MOTOR_VEL_CMD:
        on_motor_vel(b, f->payload, now_us);
        break;
    case BOTLAB_MBOT_VEL_CMD:
        on_vel(b, f->payload, now_us);
        break;
    case BOTLAB_MBOT_ENCODERS_RESET:
        on_encoders_reset(b, f->payload);
        break;
    case BOTLAB_MBOT_ODOMETRY_RESET:
        on_odometry_reset(b, f->payload);
        break;
    default:
        b->ignored += 1u; /* a board-to-host topic */
        break;
    }
}

void botlab_mbot_board_receive(botlab_mbot_board_t *board, const uint8_t *bytes, size_t n, uint64_t now_us)
{
    if (board == NULL || (bytes == NULL && n > 0u)) {
        return;
    }
    botlab_mbot_frame_t f;
    while (n > 0u) {
        const size_t k = botlab_mbot_decoder_feed(&board->decoder, bytes, n);
        bytes += k;
        n -= k;
        while (botlab_mbot_decoder_next(&board->decoder, &f)) {
            dispatch(board, &f, now_us);
        }
    }
}

/* --- the pass ------------------------------------------------------------------------------ */

static float wrap_rad(float a)
{
    const float two_pi = 2.0f * BOTLAB_PI_F;
    a = remainderf(a, two_pi);
    return (a <= -BOTLAB_PI_F) ? a + two_pi : a;
}

static int32_t clamp_i32(int64_t v)
{
    return (int32_t)(v > K_INT32_MAX ? K_INT32_MAX : (v < -K_INT32_MAX ? -K_INT32_MAX : v));
}

static void count_encoders(botlab_mbot_board_t *b, const botlab_mbot_board_input_t *in)
{
    const uint32_t raw[2] = {in->left_count, in->right_count};
    for (unsigned w = 0; w < 2u; ++w) {
        if (!b->have_raw) {
            b->unwrapped[w] = (int32_t)raw[w]; /* boot: the counter as it stands, signed */
        } else {
            const int64_t delta = (int32_t)(raw[w] - b->raw[w]); /* modulo 2^32 */
            b->unwrapped[w] += delta;
            b->since_message[w] += delta;
        }
        b->raw[w] = raw[w];
    }
    b->have_raw = true;
}

static void battery_check(botlab_mbot_board_t *b, const botlab_mbot_board_input_t *in)
{
    uint16_t code = in->adc_codes[K_BATTERY_CHANNEL];
    code = code > K_ADC_MAX_CODE ? (uint16_t)K_ADC_MAX_CODE : code;
    b->battery_v = (float)code / K_ADC_CODES * b->cfg.adc_reference_v * b->cfg.battery_divider;
    if (b->cfg.battery_low_v > 0.0f && b->battery_v < b->cfg.battery_low_v) {
        if (b->battery_low_run < b->cfg.battery_low_passes) {
            b->battery_low_run += 1u;
        }
        if (b->battery_low_run >= b->cfg.battery_low_passes && !b->battery_low) {
            b->battery_low = true;
            b->held = false;
            stop(b, BOTLAB_MBOT_STOP_BATTERY_LOW);
        }
    } else {
        b->battery_low_run = 0u;
        b->battery_low = false; /* the motors wait for a fresh command */
    }
}

/* Appends one frame if it fits; false (nothing written) when not. */
static bool emit(uint16_t topic, const uint8_t *payload, size_t bytes, uint8_t *tx, size_t cap, size_t *len)
{
    size_t written = 0;
    if (tx == NULL || botlab_mbot_encode(topic, payload, bytes, tx + *len, cap - *len, &written) != BOTLAB_OK) {
        return false;
    }
    *len += written;
    return true;
}

static bool publish(botlab_mbot_board_t *b, const botlab_mbot_board_input_t *in,
                    const botlab_mbot_board_output_t *out, uint8_t *tx, size_t cap, size_t *len)
{
    const int64_t utime = botlab_mbot_board_utime(b, in->now_us);
    const botlab_firmware_output_t *fo = &out->firmware;
    const float r = b->fw.cfg.wheel_radius_m;
    uint8_t buf[BOTLAB_MBOT_STATUS_BYTES];
    bool ok = true;

    botlab_mbot_encoders_t enc;
    memset(&enc, 0, sizeof enc);
    enc.utime = utime;
    for (unsigned w = 0; w < 2u; ++w) {
        enc.ticks[w] = b->unwrapped[w] + b->offset[w];
        enc.delta_ticks[w] = clamp_i32(b->since_message[w]);
        b->since_message[w] = 0;
    }
    const uint64_t dt_us = in->now_us - b->last_encoders_us;
    enc.delta_time = in->now_us < b->last_encoders_us ? 0 : clamp_i32(dt_us > (uint64_t)K_INT32_MAX
                                                                           ? K_INT32_MAX : (int64_t)dt_us);
    b->last_encoders_us = in->now_us;
    (void)botlab_mbot_encoders_pack(&enc, buf, sizeof buf);
    ok &= emit(BOTLAB_MBOT_ENCODERS, buf, BOTLAB_MBOT_ENCODERS_BYTES, tx, cap, len);

    const botlab_mbot_pose2d_t odo = {utime, fo->pose.x_m, fo->pose.y_m, fo->pose.heading_rad};
    (void)botlab_mbot_pose2d_pack(&odo, buf, sizeof buf);
    ok &= emit(BOTLAB_MBOT_ODOMETRY, buf, BOTLAB_MBOT_POSE2D_BYTES, tx, cap, len);

    botlab_mbot_imu_t imu;
    memset(&imu, 0, sizeof imu);
    imu.utime = utime;
    if (in->imu_present) {
        const float yaw = b->imu_yaw_rad;
        for (unsigned i = 0; i < 3u; ++i) {
            imu.gyro[i] = in->gyro_rad_s[i];
            imu.accel[i] = in->accel_m_s2[i];
        }
        imu.angles_rpy[2] = yaw;
        imu.angles_quat[0] = cosf(0.5f * yaw);
        imu.angles_quat[3] = sinf(0.5f * yaw);
        imu.temp = in->imu_temp_c;
    }
    (void)botlab_mbot_imu_pack(&imu, buf, sizeof buf);
    ok &= emit(BOTLAB_MBOT_IMU, buf, BOTLAB_MBOT_IMU_BYTES, tx, cap, len);

    const botlab_mbot_twist2d_t vel = {utime, fo->drive.v_m_s, 0.0f, fo->drive.w_rad_s};
    (void)botlab_mbot_twist2d_pack(&vel, buf, sizeof buf);
    ok &= emit(BOTLAB_MBOT_VEL, buf, BOTLAB_MBOT_TWIST2D_BYTES, tx, cap, len);

    const botlab_mbot_motor_vel_t mv = {utime,
                                        {fo->left.speed_m_s / r * (float)b->fw.cfg.left_motor_polarity,
                                         fo->right.speed_m_s / r * (float)b->fw.cfg.right_motor_polarity, 0.0f}};
    (void)botlab_mbot_motor_vel_pack(&mv, buf, sizeof buf);
    ok &= emit(BOTLAB_MBOT_MOTOR_VEL, buf, BOTLAB_MBOT_MOTOR_VEL_BYTES, tx, cap, len);

    botlab_mbot_analog_t an;
    memset(&an, 0, sizeof an);
    an.utime = utime;
    for (unsigned i = 0; i < 4u; ++i) {
        const uint16_t code = in->adc_codes[i] > K_ADC_MAX_CODE ? (uint16_t)K_ADC_MAX_CODE : in->adc_codes[i];
        an.raw[i] = (int16_t)code;
        an.volts[i] = (float)code / K_ADC_CODES * b->cfg.adc_reference_v;
    }
    an.volts[K_BATTERY_CHANNEL] = b->battery_v;
    (void)botlab_mbot_analog_pack(&an, buf, sizeof buf);
    ok &= emit(BOTLAB_MBOT_ANALOG_IN, buf, BOTLAB_MBOT_ANALOG_BYTES, tx, cap, len);

    const botlab_mbot_motor_pwm_t pwm = {utime, {out->duty_left, out->duty_right, 0.0f}};
    (void)botlab_mbot_motor_pwm_pack(&pwm, buf, sizeof buf);
    ok &= emit(BOTLAB_MBOT_MOTOR_PWM, buf, BOTLAB_MBOT_MOTOR_PWM_BYTES, tx, cap, len);

    if (b->passes % b->cfg.status_every_passes == 0u) {
        const botlab_mbot_status_t st = botlab_mbot_board_status(b, in->now_us);
        (void)botlab_mbot_status_pack(&st, buf, sizeof buf);
        ok &= emit(BOTLAB_MBOT_BOTLAB_STATUS, buf, BOTLAB_MBOT_STATUS_BYTES, tx, cap, len);
    }
    return ok;
}

static botlab_mbot_stop_t stopped_by(const botlab_mbot_board_t *b)
{
    if (!b->link_up) {
        return BOTLAB_MBOT_STOP_NO_TIMESYNC;
    }
    if (b->battery_low) {
        return BOTLAB_MBOT_STOP_BATTERY_LOW;
    }
    return b->driving ? BOTLAB_MBOT_STOP_NONE : b->stop_reason;
}

botlab_status_t botlab_mbot_board_pass(botlab_mbot_board_t *board, const botlab_mbot_board_input_t *in,
                                       botlab_mbot_board_output_t *out, uint8_t *tx, size_t tx_capacity,
                                       size_t *tx_len)
{
    size_t len = 0;
    if (tx_len != NULL) {
        *tx_len = 0;
    }
    if (board == NULL || in == NULL || out == NULL) {
        return BOTLAB_ERR_NULL;
    }
    botlab_mbot_board_t *b = board;
    memset(out, 0, sizeof *out);

    float dt_s = b->fw.cfg.dt_s;
    if (b->had_pass) {
        dt_s = in->now_us > b->last_pass_us ? (float)(in->now_us - b->last_pass_us) * 1.0e-6f : 0.0f;
    }
    b->had_pass = true;
    b->last_pass_us = in->now_us;

    /* the watchdog: strictly more than the timeout since the last TIMESYNC */
    if (b->link_up && in->now_us > b->sync_now_us && in->now_us - b->sync_now_us > b->timeout_us) {
        b->link_up = false;
        b->held = false;
        stop(b, BOTLAB_MBOT_STOP_NO_TIMESYNC);
    }
    battery_check(b, in);
    count_encoders(b, in);

    const bool gyro = in->imu_present;
    const botlab_firmware_input_t fin = {in->left_count, in->right_count, dt_s, gyro && in->imu_new_sample,
                                         gyro ? in->gyro_rad_s[2] : 0.0f};
    out->status = botlab_firmware_step(&b->fw, &fin, &out->firmware);
    if (b->driving && out->firmware.drive.timed_out) {
        stop(b, BOTLAB_MBOT_STOP_COMMAND_TIMEOUT);
    }
    if (gyro && botlab_isfinite(in->gyro_rad_s[2]) && dt_s > 0.0f) {
        b->imu_yaw_rad = wrap_rad(b->imu_yaw_rad + in->gyro_rad_s[2] * dt_s);
    }
    b->passes += 1u;

    const bool moving = b->link_up && b->driving && !b->battery_low;
    out->duty_left = moving ? out->firmware.duty_left : 0.0f;
    out->duty_right = moving ? out->firmware.duty_right : 0.0f;
    out->link_up = b->link_up;
    out->stopped_by = stopped_by(b);
    out->battery_v = b->battery_v;

    if (b->link_up && !publish(b, in, out, tx, tx_capacity, &len)) {
        out->status = out->status != BOTLAB_OK ? out->status : BOTLAB_ERR_RANGE;
    }
    if (tx_len != NULL) {
        *tx_len = len;
    }
    out->persist.pending = b->persist_pending;
    if (b->persist_pending) {
        out->persist.address = (uint16_t)BOTLAB_MBOT_FRAM_BOTLAB_ADDRESS;
        out->persist.bytes = b->persist_bytes;
        out->persist.bytes_len = BOTLAB_MBOT_FRAM_BOTLAB_BYTES;
    }
    return out->status;
}

void botlab_mbot_board_persisted(botlab_mbot_board_t *board, bool ok)
{
    if (board == NULL || !board->persist_pending) {
        return;
    }
    if (!ok) {
        board->persist_failures += 1u;
    }
    board->persist_pending = false;
}

void botlab_mbot_board_note_pass(botlab_mbot_board_t *board, uint32_t pass_us, bool overran)
{
    if (board == NULL) {
        return;
    }
    board->max_pass_us = pass_us > board->max_pass_us ? pass_us : board->max_pass_us;
    if (overran) {
        board->overruns += 1u;
    }
}

botlab_mbot_status_t botlab_mbot_board_status(const botlab_mbot_board_t *board, uint64_t now_us)
{
    botlab_mbot_status_t s;
    memset(&s, 0, sizeof s);
    if (board == NULL) {
        return s;
    }
    const botlab_mbot_board_t *b = board;
    s.utime = botlab_mbot_board_utime(b, now_us);
    memcpy(s.version, b->identity.version, sizeof s.version);
    memcpy(s.commit, b->identity.commit, sizeof s.commit);
    s.passes = b->passes;
    s.overruns = b->overruns;
    s.max_pass_us = b->max_pass_us;
    s.decoder = b->decoder.counters;
    s.refused = b->refused_total;
    s.ignored = b->ignored;
    s.last_refused_topic = b->last_refused_topic;
    s.last_refusal = (uint8_t)b->last_refusal;
    s.calibrations_accepted = b->calibrations_accepted;
    s.calibrations_refused = b->calibrations_refused;
    s.persist_failures = b->persist_failures;
    s.link_up = b->link_up ? 1u : 0u;
    s.stopped_by = (uint8_t)stopped_by(b);
    s.drive_mode = b->driving ? (uint8_t)b->fw.drive.command.mode : (uint8_t)K_DRIVE_MODE_NONE;
    s.calibration_source = (uint8_t)b->calibration_source;
    s.watchdog_reset = b->identity.watchdog_reset ? 1u : 0u;
    s.battery_v = b->battery_v;
    return s;
}
