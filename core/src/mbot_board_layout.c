/* The MBot board's byte layouts (mbot_board.h): the BOTLAB_CALIBRATION and
 * BOTLAB_STATUS payloads, the stock and botlab FRAM blocks and their CRC.
 * Pure functions on caller-owned bytes, so tests and the host can use them on
 * known bytes; the board itself is mbot_board.c. */
#include "botlab/mbot_board.h"

#include <math.h>
#include <string.h>

static const uint8_t k_magic[4] = {0x42u, 0x4Cu, 0x43u, 0x42u}; /* "BLCB" */

/* --- little-endian bytes, one at a time (no alignment, any host) ----------- */

static void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    for (unsigned i = 0; i < 4u; ++i) {
        p[i] = (uint8_t)((v >> (8u * i)) & 0xFFu);
    }
}

static void put_u64(uint8_t *p, uint64_t v)
{
    for (unsigned i = 0; i < 8u; ++i) {
        p[i] = (uint8_t)((v >> (8u * i)) & 0xFFu);
    }
}

static void put_f32(uint8_t *p, float v)
{
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    put_u32(p, bits);
}

static uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (uint16_t)(p[1] << 8));
}

static uint32_t get_u32(const uint8_t *p)
{
    uint32_t v = 0u;
    for (unsigned i = 0; i < 4u; ++i) {
        v |= (uint32_t)p[i] << (8u * i);
    }
    return v;
}

static uint64_t get_u64(const uint8_t *p)
{
    uint64_t v = 0u;
    for (unsigned i = 0; i < 8u; ++i) {
        v |= (uint64_t)p[i] << (8u * i);
    }
    return v;
}

static float get_f32(const uint8_t *p)
{
    const uint32_t bits = get_u32(p);
    float v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

uint32_t botlab_mbot_crc32(const uint8_t *bytes, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;
    if (bytes == NULL) {
        n = 0;
    }
    for (size_t i = 0; i < n; ++i) {
        crc ^= bytes[i];
        for (unsigned bit = 0; bit < 8u; ++bit) {
            /* reflected: shift right, the polynomial where the low bit was set */
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return crc ^ 0xFFFFFFFFu;
}

/* --- the calibration payload ------------------------------------------------- */

botlab_status_t botlab_mbot_calibration_pack(const botlab_mbot_calibration_t *cal, uint8_t *out, size_t out_capacity)
{
    if (cal == NULL || out == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (out_capacity < BOTLAB_MBOT_CALIBRATION_BYTES) {
        return BOTLAB_ERR_RANGE;
    }
    const float lines[8] = {cal->left.forward.slope,  cal->left.forward.intercept,
                            cal->left.reverse.slope,  cal->left.reverse.intercept,
                            cal->right.forward.slope, cal->right.forward.intercept,
                            cal->right.reverse.slope, cal->right.reverse.intercept};
    const float gains[6] = {cal->left_kp, cal->left_ki, cal->left_kd, cal->right_kp, cal->right_ki, cal->right_kd};
    for (unsigned i = 0; i < 8u; ++i) {
        put_f32(out + 4u * i, lines[i]);
    }
    out[32] = (uint8_t)cal->left_encoder_polarity;
    out[33] = (uint8_t)cal->right_encoder_polarity;
    out[34] = (uint8_t)cal->left_motor_polarity;
    out[35] = (uint8_t)cal->right_motor_polarity;
    for (unsigned i = 0; i < 6u; ++i) {
        put_f32(out + 36u + 4u * i, gains[i]);
    }
    return BOTLAB_OK;
}

botlab_status_t botlab_mbot_calibration_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_calibration_t *cal)
{
    if (in == NULL || cal == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (in_bytes != BOTLAB_MBOT_CALIBRATION_BYTES) {
        return BOTLAB_ERR_RANGE;
    }
    botlab_mbot_calibration_t c;
    c.left.forward.slope = get_f32(in + 0);
    c.left.forward.intercept = get_f32(in + 4);
    c.left.reverse.slope = get_f32(in + 8);
    c.left.reverse.intercept = get_f32(in + 12);
    c.right.forward.slope = get_f32(in + 16);
    c.right.forward.intercept = get_f32(in + 20);
    c.right.reverse.slope = get_f32(in + 24);
    c.right.reverse.intercept = get_f32(in + 28);
    c.left_encoder_polarity = (int8_t)in[32];
    c.right_encoder_polarity = (int8_t)in[33];
    c.left_motor_polarity = (int8_t)in[34];
    c.right_motor_polarity = (int8_t)in[35];
    c.left_kp = get_f32(in + 36);
    c.left_ki = get_f32(in + 40);
    c.left_kd = get_f32(in + 44);
    c.right_kp = get_f32(in + 48);
    c.right_ki = get_f32(in + 52);
    c.right_kd = get_f32(in + 56);
    *cal = c;
    return BOTLAB_OK;
}

botlab_mbot_calibration_t botlab_mbot_calibration_of(const botlab_firmware_config_t *cfg)
{
    botlab_mbot_calibration_t c;
    memset(&c, 0, sizeof c);
    if (cfg == NULL) {
        return c;
    }
    c.left = cfg->drive.left_calibration;
    c.right = cfg->drive.right_calibration;
    c.left_encoder_polarity = cfg->left_encoder.polarity;
    c.right_encoder_polarity = cfg->right_encoder.polarity;
    c.left_motor_polarity = cfg->left_motor_polarity;
    c.right_motor_polarity = cfg->right_motor_polarity;
    c.left_kp = cfg->drive.gains.left_wheel.kp;
    c.left_ki = cfg->drive.gains.left_wheel.ki;
    c.left_kd = cfg->drive.gains.left_wheel.kd;
    c.right_kp = cfg->drive.gains.right_wheel.kp;
    c.right_ki = cfg->drive.gains.right_wheel.ki;
    c.right_kd = cfg->drive.gains.right_wheel.kd;
    return c;
}

botlab_firmware_config_t botlab_mbot_calibration_apply(const botlab_firmware_config_t *base,
                                                       const botlab_mbot_calibration_t *cal)
{
    botlab_firmware_config_t c = botlab_firmware_used_config(base);
    if (cal == NULL) {
        return c;
    }
    c.drive.left_calibration = cal->left;
    c.drive.right_calibration = cal->right;
    c.left_encoder.polarity = cal->left_encoder_polarity;
    c.right_encoder.polarity = cal->right_encoder_polarity;
    c.left_motor_polarity = cal->left_motor_polarity;
    c.right_motor_polarity = cal->right_motor_polarity;
    c.drive.gains.left_wheel.kp = cal->left_kp;
    c.drive.gains.left_wheel.ki = cal->left_ki;
    c.drive.gains.left_wheel.kd = cal->left_kd;
    c.drive.gains.right_wheel.kp = cal->right_kp;
    c.drive.gains.right_wheel.ki = cal->right_ki;
    c.drive.gains.right_wheel.kd = cal->right_kd;
    return c;
}

/* --- the stock FRAM block -------------------------------------------------------- */

botlab_status_t botlab_mbot_stock_params_parse(const uint8_t *in, size_t in_bytes, botlab_mbot_stock_params_t *p)
{
    if (in == NULL || p == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (in_bytes < BOTLAB_MBOT_FRAM_STOCK_BYTES) {
        return BOTLAB_ERR_RANGE;
    }
    botlab_mbot_stock_params_t s;
    for (unsigned i = 0; i < 3u; ++i) {
        s.motor_polarity[i] = (int32_t)get_u32(in + 4u * i);
        s.encoder_polarity[i] = (int32_t)get_u32(in + 12u + 4u * i);
        s.slope_pos[i] = get_f32(in + 24u + 4u * i);
        s.itrcpt_pos[i] = get_f32(in + 36u + 4u * i);
        s.slope_neg[i] = get_f32(in + 48u + 4u * i);
        s.itrcpt_neg[i] = get_f32(in + 60u + 4u * i);
    }
    *p = s;
    return BOTLAB_OK;
}

botlab_status_t botlab_mbot_stock_params_compose(const botlab_mbot_stock_params_t *p, uint8_t *out,
                                                 size_t out_capacity)
{
    if (p == NULL || out == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (out_capacity < BOTLAB_MBOT_FRAM_STOCK_BYTES) {
        return BOTLAB_ERR_RANGE;
    }
    for (unsigned i = 0; i < 3u; ++i) {
        put_u32(out + 4u * i, (uint32_t)p->motor_polarity[i]);
        put_u32(out + 12u + 4u * i, (uint32_t)p->encoder_polarity[i]);
        put_f32(out + 24u + 4u * i, p->slope_pos[i]);
        put_f32(out + 36u + 4u * i, p->itrcpt_pos[i]);
        put_f32(out + 48u + 4u * i, p->slope_neg[i]);
        put_f32(out + 60u + 4u * i, p->itrcpt_neg[i]);
    }
    return BOTLAB_OK;
}

static bool unit_polarity(int32_t p)
{
    return p == 1 || p == -1;
}

botlab_status_t botlab_mbot_stock_to_calibration(const botlab_mbot_stock_params_t *p, float wheel_radius_m,
                                                 const botlab_firmware_config_t *base,
                                                 botlab_mbot_calibration_t *cal)
{
    if (p == NULL || base == NULL || cal == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (!(botlab_isfinite(wheel_radius_m) && wheel_radius_m > 0.0f)) {
        return BOTLAB_ERR_RADIUS;
    }
    for (unsigned w = 0; w < 2u; ++w) {
        if (!unit_polarity(p->motor_polarity[w]) || !unit_polarity(p->encoder_polarity[w])) {
            return BOTLAB_ERR_POLARITY;
        }
        if (!(botlab_isfinite(p->slope_pos[w]) && botlab_isfinite(p->itrcpt_pos[w]) && botlab_isfinite(p->slope_neg[w]) &&
              botlab_isfinite(p->itrcpt_neg[w]))) {
            return BOTLAB_ERR_NONFINITE;
        }
    }
    botlab_mbot_calibration_t c = botlab_mbot_calibration_of(base);
    /* duty per rad/s over r = duty per m/s of the rim */
    c.left.forward.slope = p->slope_pos[0] / wheel_radius_m;
    c.left.forward.intercept = p->itrcpt_pos[0];
    c.left.reverse.slope = p->slope_neg[0] / wheel_radius_m;
    c.left.reverse.intercept = p->itrcpt_neg[0];
    /* the right wheel's stock sense is backward: its "neg" line is botlab's forward */
    c.right.forward.slope = p->slope_neg[1] / wheel_radius_m;
    c.right.forward.intercept = -p->itrcpt_neg[1];
    c.right.reverse.slope = p->slope_pos[1] / wheel_radius_m;
    c.right.reverse.intercept = -p->itrcpt_pos[1];
    c.left_motor_polarity = (int8_t)p->motor_polarity[0];
    c.left_encoder_polarity = (int8_t)p->encoder_polarity[0];
    c.right_motor_polarity = (int8_t)(-p->motor_polarity[1]);
    c.right_encoder_polarity = (int8_t)(-p->encoder_polarity[1]);
    if (!(botlab_isfinite(c.left.forward.slope) && botlab_isfinite(c.left.reverse.slope) && botlab_isfinite(c.right.forward.slope) &&
          botlab_isfinite(c.right.reverse.slope))) {
        return BOTLAB_ERR_NONFINITE; /* a slope / r overflowing */
    }
    *cal = c;
    return BOTLAB_OK;
}

/* --- botlab's FRAM block ----------------------------------------------------------- */

botlab_status_t botlab_mbot_botlab_block_compose(const botlab_mbot_calibration_t *cal, uint8_t *out,
                                                 size_t out_capacity)
{
    if (cal == NULL || out == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (out_capacity < BOTLAB_MBOT_FRAM_BOTLAB_BYTES) {
        return BOTLAB_ERR_RANGE;
    }
    memcpy(out, k_magic, sizeof k_magic);
    out[4] = (uint8_t)BOTLAB_MBOT_FRAM_BOTLAB_VERSION;
    out[5] = 0u;
    put_u16(out + 6, (uint16_t)BOTLAB_MBOT_CALIBRATION_BYTES);
    (void)botlab_mbot_calibration_pack(cal, out + 8, BOTLAB_MBOT_CALIBRATION_BYTES);
    put_u32(out + 8 + BOTLAB_MBOT_CALIBRATION_BYTES, botlab_mbot_crc32(out, 8u + BOTLAB_MBOT_CALIBRATION_BYTES));
    return BOTLAB_OK;
}

botlab_status_t botlab_mbot_botlab_block_parse(const uint8_t *in, size_t in_bytes, botlab_mbot_calibration_t *cal)
{
    if (in == NULL || cal == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (in_bytes < BOTLAB_MBOT_FRAM_BOTLAB_BYTES || memcmp(in, k_magic, sizeof k_magic) != 0 ||
        in[4] != BOTLAB_MBOT_FRAM_BOTLAB_VERSION || get_u16(in + 6) != BOTLAB_MBOT_CALIBRATION_BYTES ||
        get_u32(in + 8 + BOTLAB_MBOT_CALIBRATION_BYTES) != botlab_mbot_crc32(in, 8u + BOTLAB_MBOT_CALIBRATION_BYTES)) {
        return BOTLAB_ERR_RANGE;
    }
    return botlab_mbot_calibration_unpack(in + 8, BOTLAB_MBOT_CALIBRATION_BYTES, cal);
}

/* --- the status payload --------------------------------------------------------------- */

#define K_DECODER_COUNTER_PUT(name, doc) put_u32(p, st->decoder.name); p += 4;
#define K_DECODER_COUNTER_GET(name, doc) s.decoder.name = get_u32(p); p += 4;

botlab_status_t botlab_mbot_status_pack(const botlab_mbot_status_t *st, uint8_t *out, size_t out_capacity)
{
    if (st == NULL || out == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (out_capacity < BOTLAB_MBOT_STATUS_BYTES) {
        return BOTLAB_ERR_RANGE;
    }
    uint8_t *p = out;
    put_u64(p, (uint64_t)st->utime);
    p += 8;
    memcpy(p, st->version, 3);
    p += 3;
    memcpy(p, st->commit, 8);
    p += 8;
    put_u32(p, st->passes);
    put_u32(p + 4, st->overruns);
    put_u32(p + 8, st->max_pass_us);
    p += 12;
    BOTLAB_MBOT_COUNTERS(K_DECODER_COUNTER_PUT)
    put_u32(p, st->refused);
    put_u32(p + 4, st->ignored);
    put_u16(p + 8, st->last_refused_topic);
    p[10] = st->last_refusal;
    p += 11;
    put_u32(p, st->calibrations_accepted);
    put_u32(p + 4, st->calibrations_refused);
    put_u32(p + 8, st->persist_failures);
    p += 12;
    p[0] = st->link_up;
    p[1] = st->stopped_by;
    p[2] = st->drive_mode;
    p[3] = st->calibration_source;
    p[4] = st->watchdog_reset;
    p += 5;
    put_f32(p, st->battery_v);
    return BOTLAB_OK;
}

botlab_status_t botlab_mbot_status_unpack(const uint8_t *in, size_t in_bytes, botlab_mbot_status_t *st)
{
    if (in == NULL || st == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (in_bytes != BOTLAB_MBOT_STATUS_BYTES) {
        return BOTLAB_ERR_RANGE;
    }
    botlab_mbot_status_t s;
    memset(&s, 0, sizeof s); /* padding too: a status compares with memcmp */
    const uint8_t *p = in;
    s.utime = (int64_t)get_u64(p);
    p += 8;
    memcpy(s.version, p, 3);
    p += 3;
    memcpy(s.commit, p, 8);
    p += 8;
    s.passes = get_u32(p);
    s.overruns = get_u32(p + 4);
    s.max_pass_us = get_u32(p + 8);
    p += 12;
    BOTLAB_MBOT_COUNTERS(K_DECODER_COUNTER_GET)
    s.refused = get_u32(p);
    s.ignored = get_u32(p + 4);
    s.last_refused_topic = get_u16(p + 8);
    s.last_refusal = p[10];
    p += 11;
    s.calibrations_accepted = get_u32(p);
    s.calibrations_refused = get_u32(p + 4);
    s.persist_failures = get_u32(p + 8);
    p += 12;
    s.link_up = p[0];
    s.stopped_by = p[1];
    s.drive_mode = p[2];
    s.calibration_source = p[3];
    s.watchdog_reset = p[4];
    p += 5;
    s.battery_v = get_f32(p);
    *st = s;
    return BOTLAB_OK;
}
