/* The MBot board's serial protocol: frames, topics, payloads (see mbot_serial.h). */
#include "botlab/mbot_serial.h"

#include <stddef.h>

/* --- payload bytes ---------------------------------------------------------- */

/* The wire sizes below are sizeof of the member types, so those must be
 * the sizes of the wire format's fields. */
_Static_assert(sizeof(float) == 4, "payload floats are IEEE-754 binary32");

#define WIRE_S(type, name) +(int)sizeof(type)
#define WIRE_A(type, name, count) +(int)sizeof(type) * (count)
#define ASSERT_PAYLOAD_BYTES(NAME, name, lcm_type, bytes)                                   \
    _Static_assert((0 BOTLAB_MBOT_##NAME##_MEMBERS(WIRE_S, WIRE_A)) == BOTLAB_MBOT_##NAME##_BYTES, \
                   lcm_type ": the members' sizes must add up to the declared size");
BOTLAB_MBOT_PAYLOADS(ASSERT_PAYLOAD_BYTES)

/* Bits of a float, without string.h: reading the other member of a union is
 * defined in C11 (6.5.2.3) and copies the bits unchanged (a NaN stays that
 * NaN: no float operation is involved). */
typedef union {
    float value;
    uint32_t bits;
} float_bits_t;

/* Little-endian, one byte at a time: the host's own byte order never
 * matters. */
static uint8_t *put_le32(uint8_t *p, uint32_t v, unsigned n_bytes)
{
    for (unsigned i = 0; i < n_bytes; ++i) {
        p[i] = (uint8_t)(v >> (8u * i));
    }
    return p + n_bytes;
}

static uint32_t get_le32(const uint8_t *p, unsigned n_bytes)
{
    uint32_t v = 0;
    for (unsigned i = 0; i < n_bytes; ++i) {
        v |= (uint32_t)p[i] << (8u * i);
    }
    return v;
}

/* Conversions to unsigned are defined modulo 2^n, so these are two's
 * complement bytes on any host. */
static uint8_t *put_int16_t(uint8_t *p, int16_t v) { return put_le32(p, (uint16_t)v, 2); }
static uint8_t *put_int32_t(uint8_t *p, int32_t v) { return put_le32(p, (uint32_t)v, 4); }
static uint8_t *put_int64_t(uint8_t *p, int64_t v)
{
    const uint64_t u = (uint64_t)v;
    p = put_le32(p, (uint32_t)u, 4);
    return put_le32(p, (uint32_t)(u >> 32), 4);
}
static uint8_t *put_float(uint8_t *p, float v)
{
    float_bits_t f;
    f.value = v;
    return put_le32(p, f.bits, 4);
}

/* The reverse conversion, unsigned to signed, is implementation-defined
 * above the signed maximum: negative values are built arithmetically
 * instead, -(~u) - 1 being the value whose two's complement bits are u. */
static const uint8_t *get_int16_t(const uint8_t *p, int16_t *v)
{
    const uint32_t u = get_le32(p, 2);
    *v = (u <= 0x7FFFu) ? (int16_t)u : (int16_t)(-(int32_t)(~u & 0xFFFFu) - 1);
    return p + 2;
}
static const uint8_t *get_int32_t(const uint8_t *p, int32_t *v)
{
    const uint32_t u = get_le32(p, 4);
    *v = (u <= 0x7FFFFFFFu) ? (int32_t)u : -(int32_t)(~u) - 1;
    return p + 4;
}
static const uint8_t *get_int64_t(const uint8_t *p, int64_t *v)
{
    const uint64_t u = (uint64_t)get_le32(p, 4) | ((uint64_t)get_le32(p + 4, 4) << 32);
    *v = (u <= 0x7FFFFFFFFFFFFFFFu) ? (int64_t)u : -(int64_t)(~u) - 1;
    return p + 8;
}
static const uint8_t *get_float(const uint8_t *p, float *v)
{
    float_bits_t f;
    f.bits = get_le32(p, 4);
    *v = f.value;
    return p + 4;
}

/* pack and unpack of each payload type, from its member list. */
#define PACK_S(type, name) p = put_##type(p, msg->name);
#define PACK_A(type, name, count)                \
    for (size_t i_ = 0; i_ < (count); ++i_) {    \
        p = put_##type(p, msg->name[i_]);        \
    }
#define UNPACK_S(type, name) q = get_##type(q, &m.name);
#define UNPACK_A(type, name, count)              \
    for (size_t i_ = 0; i_ < (count); ++i_) {    \
        q = get_##type(q, &m.name[i_]);          \
    }
#define DEFINE_PACK_UNPACK(NAME, name, lcm_type, bytes)                                                  \
    botlab_status_t botlab_mbot_##name##_pack(const botlab_mbot_##name##_t *msg, uint8_t *out,           \
                                              size_t out_capacity)                                      \
    {                                                                                                    \
        if (msg == NULL || out == NULL) {                                                                \
            return BOTLAB_ERR_NULL;                                                                      \
        }                                                                                                \
        if (out_capacity < (size_t)BOTLAB_MBOT_##NAME##_BYTES) {                                         \
            return BOTLAB_ERR_RANGE;                                                                     \
        }                                                                                                \
        uint8_t *p = out;                                                                                \
        BOTLAB_MBOT_##NAME##_MEMBERS(PACK_S, PACK_A)                                                     \
        (void)p;                                                                                         \
        return BOTLAB_OK;                                                                                \
    }                                                                                                    \
    botlab_status_t botlab_mbot_##name##_unpack(const uint8_t *in, size_t in_bytes,                      \
                                                botlab_mbot_##name##_t *msg)                             \
    {                                                                                                    \
        if (in == NULL || msg == NULL) {                                                                 \
            return BOTLAB_ERR_NULL;                                                                      \
        }                                                                                                \
        if (in_bytes != (size_t)BOTLAB_MBOT_##NAME##_BYTES) {                                            \
            return BOTLAB_ERR_RANGE;                                                                     \
        }                                                                                                \
        botlab_mbot_##name##_t m;                                                                        \
        const uint8_t *q = in;                                                                           \
        BOTLAB_MBOT_##NAME##_MEMBERS(UNPACK_S, UNPACK_A)                                                 \
        (void)q;                                                                                         \
        *msg = m;                                                                                        \
        return BOTLAB_OK;                                                                                \
    }
BOTLAB_MBOT_PAYLOADS(DEFINE_PACK_UNPACK)

#define PAYLOAD_ROW(NAME, name, lcm_type, bytes) {lcm_type, (uint16_t)(bytes)},
static const botlab_mbot_payload_info_t k_payloads[BOTLAB_MBOT_PAYLOAD_COUNT] = {BOTLAB_MBOT_PAYLOADS(PAYLOAD_ROW)};

const botlab_mbot_payload_info_t *botlab_mbot_payload_info(botlab_mbot_payload_t payload)
{
    const int index = (int)payload;
    return (index >= 0 && index < (int)BOTLAB_MBOT_PAYLOAD_COUNT) ? &k_payloads[index] : NULL;
}

/* --- topics ------------------------------------------------------------------- */

#define TOPIC_ROW(id, channel, PAYLOAD, direction) \
    {(uint16_t)(id), #channel, BOTLAB_MBOT_PAYLOAD_##PAYLOAD, (uint16_t)BOTLAB_MBOT_##PAYLOAD##_BYTES, BOTLAB_MBOT_##direction},
static const botlab_mbot_topic_info_t k_topics[BOTLAB_MBOT_TOPIC_COUNT] = {BOTLAB_MBOT_TOPICS(TOPIC_ROW)};

/* Every stock id is one the encoder writes. */
#define ASSERT_TOPIC_ID(id, channel, PAYLOAD, direction) \
    _Static_assert((id) <= BOTLAB_MBOT_MAX_TOPIC_ID, #channel ": id above what the stock sender can write");
BOTLAB_MBOT_TOPICS(ASSERT_TOPIC_ID)

const botlab_mbot_topic_info_t *botlab_mbot_topic_at(size_t index)
{
    return (index < (size_t)BOTLAB_MBOT_TOPIC_COUNT) ? &k_topics[index] : NULL;
}

const botlab_mbot_topic_info_t *botlab_mbot_topic_find(uint16_t id)
{
    for (size_t i = 0; i < (size_t)BOTLAB_MBOT_TOPIC_COUNT; ++i) {
        if (k_topics[i].id == id) {
            return &k_topics[i];
        }
    }
    return NULL;
}

/* --- frames ------------------------------------------------------------------- */

static uint8_t header_checksum(uint8_t len_lo, uint8_t len_hi)
{
    return (uint8_t)(255u - ((unsigned)len_lo + len_hi) % 256u);
}

/* cs2 over topic_lo, topic_hi and the payload. */
static uint8_t payload_checksum(uint8_t topic_lo, uint8_t topic_hi, const uint8_t *payload, size_t n)
{
    unsigned sum = (unsigned)topic_lo + topic_hi;
    for (size_t i = 0; i < n; ++i) {
        sum = (sum + payload[i]) % 256u;
    }
    return (uint8_t)(255u - sum % 256u);
}

botlab_status_t botlab_mbot_encode(uint16_t topic_id, const uint8_t *payload, size_t payload_bytes, uint8_t *out,
                                   size_t out_capacity, size_t *written)
{
    if (written != NULL) {
        *written = 0;
    }
    if (out == NULL || (payload == NULL && payload_bytes > 0)) {
        return BOTLAB_ERR_NULL;
    }
    if (topic_id > BOTLAB_MBOT_MAX_TOPIC_ID || payload_bytes > BOTLAB_MBOT_MAX_PAYLOAD_BYTES) {
        return BOTLAB_ERR_RANGE;
    }
    const size_t frame_bytes = BOTLAB_MBOT_FRAME_BYTES(payload_bytes);
    if (out_capacity < frame_bytes) {
        return BOTLAB_ERR_RANGE;
    }
    /* The stock sender's spelling of the low bytes is `x % 255`, not
     * `x & 0xFF` (mbot_firmware's frame writer), and its high bytes `x >> 8`.
     * Written the same way so the bytes are the stock sender's by
     * construction; for the x <= 254 accepted above, x % 255 == x and
     * x >> 8 == 0, which is also the little-endian x every receiver reads.
     * Above 254 they part: 255 % 255 == 0 announces a 255-byte payload as
     * empty and topic 300 as 301, a frame no receiver reads as meant, hence
     * the refusal rather than those bytes. */
    const uint8_t len_lo = (uint8_t)(payload_bytes % 255u);
    const uint8_t len_hi = (uint8_t)(payload_bytes >> 8);
    const uint8_t topic_lo = (uint8_t)(topic_id % 255u);
    const uint8_t topic_hi = (uint8_t)(topic_id >> 8);
    out[0] = BOTLAB_MBOT_SYNC_BYTE;
    out[1] = BOTLAB_MBOT_PROTOCOL_BYTE;
    out[2] = len_lo;
    out[3] = len_hi;
    out[4] = header_checksum(len_lo, len_hi);
    out[5] = topic_lo;
    out[6] = topic_hi;
    for (size_t i = 0; i < payload_bytes; ++i) {
        out[BOTLAB_MBOT_HEADER_BYTES + i] = payload[i];
    }
    out[BOTLAB_MBOT_HEADER_BYTES + payload_bytes] = payload_checksum(topic_lo, topic_hi, payload, payload_bytes);
    if (written != NULL) {
        *written = frame_bytes;
    }
    return BOTLAB_OK;
}

/* --- the decoder ---------------------------------------------------------------- */

botlab_status_t botlab_mbot_decoder_init(botlab_mbot_decoder_t *dec, uint8_t *buffer, size_t buffer_bytes)
{
    if (dec == NULL || buffer == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (buffer_bytes < BOTLAB_MBOT_OVERHEAD_BYTES || buffer_bytes > BOTLAB_MBOT_FRAME_BYTES(0xFFFFu)) {
        return BOTLAB_ERR_RANGE;
    }
    dec->buffer = buffer;
    dec->capacity = buffer_bytes;
    botlab_mbot_decoder_reset(dec);
    return BOTLAB_OK;
}

void botlab_mbot_decoder_reset(botlab_mbot_decoder_t *dec)
{
    if (dec == NULL) {
        return;
    }
    dec->start = 0;
    dec->end = 0;
    dec->release = 0;
    const botlab_mbot_counters_t zero = {0};
    dec->counters = zero;
}

/* The frame returned last is the caller's until the next call: dropped here. */
static void release_frame(botlab_mbot_decoder_t *dec)
{
    dec->start += dec->release;
    dec->release = 0;
    if (dec->start == dec->end) {
        dec->start = 0; /* empty: reuse the buffer from its start, no move */
        dec->end = 0;
    }
}

size_t botlab_mbot_decoder_feed(botlab_mbot_decoder_t *dec, const uint8_t *bytes, size_t n)
{
    if (dec == NULL || bytes == NULL) {
        return 0;
    }
    release_frame(dec);
    if (dec->capacity - dec->end < n && dec->start > 0) {
        /* Move the held bytes to the front (forward copy: the regions may
         * overlap, and every byte is read before it is overwritten). */
        const size_t held = dec->end - dec->start;
        for (size_t i = 0; i < held; ++i) {
            dec->buffer[i] = dec->buffer[dec->start + i];
        }
        dec->start = 0;
        dec->end = held;
    }
    const size_t room = dec->capacity - dec->end;
    const size_t taken = (n < room) ? n : room;
    for (size_t i = 0; i < taken; ++i) {
        dec->buffer[dec->end + i] = bytes[i];
    }
    dec->end += taken;
    return taken;
}

/* Drops the candidate frame that starts at buffer[start] (its FF): the
 * search resumes at the next byte. */
static void drop_candidate(botlab_mbot_decoder_t *dec, uint32_t *counter)
{
    ++*counter;
    ++dec->start;
}

bool botlab_mbot_decoder_next(botlab_mbot_decoder_t *dec, botlab_mbot_frame_t *frame)
{
    if (dec == NULL || frame == NULL) {
        return false;
    }
    release_frame(dec);
    botlab_mbot_counters_t *c = &dec->counters;
    const size_t max_payload = dec->capacity - BOTLAB_MBOT_OVERHEAD_BYTES;
    for (;;) {
        const uint8_t *p = dec->buffer + dec->start;
        const size_t held = dec->end - dec->start;
        /* Each check runs as soon as its bytes are here, and depends on
         * those bytes only: the outcome cannot depend on the chunking. */
        if (held == 0) {
            return false;
        }
        if (p[0] != BOTLAB_MBOT_SYNC_BYTE) {
            ++c->bytes_skipped;
            ++dec->start;
            continue;
        }
        if (held < 2) {
            return false;
        }
        if (p[1] != BOTLAB_MBOT_PROTOCOL_BYTE) {
            drop_candidate(dec, &c->dropped_bad_header);
            continue;
        }
        if (held < 5) {
            return false;
        }
        if (p[4] != header_checksum(p[2], p[3])) {
            drop_candidate(dec, &c->dropped_bad_header);
            continue;
        }
        const size_t len = (size_t)p[2] | ((size_t)p[3] << 8);
        if (len > max_payload) {
            drop_candidate(dec, &c->dropped_oversized);
            continue;
        }
        const size_t frame_bytes = BOTLAB_MBOT_FRAME_BYTES(len);
        if (held < frame_bytes) {
            return false; /* fits the buffer (len <= max_payload): more bytes will come */
        }
        const uint8_t *payload = p + BOTLAB_MBOT_HEADER_BYTES;
        if (payload[len] != payload_checksum(p[5], p[6], payload, len)) {
            drop_candidate(dec, &c->dropped_bad_checksum);
            continue;
        }
        frame->topic_id = (uint16_t)(p[5] | (p[6] << 8));
        frame->payload_bytes = (uint16_t)len;
        frame->payload = payload;
        dec->release = frame_bytes;
        ++c->frames_ok;
        return true;
    }
}

size_t botlab_mbot_decoder_pending(const botlab_mbot_decoder_t *dec)
{
    return (dec != NULL) ? dec->end - dec->start - dec->release : 0;
}

size_t botlab_mbot_decoder_max_payload(const botlab_mbot_decoder_t *dec)
{
    return (dec != NULL) ? dec->capacity - BOTLAB_MBOT_OVERHEAD_BYTES : 0;
}

const botlab_mbot_topic_info_t *botlab_mbot_decoder_classify(botlab_mbot_decoder_t *dec,
                                                             const botlab_mbot_frame_t *frame)
{
    if (frame == NULL) {
        return NULL;
    }
    const botlab_mbot_topic_info_t *topic = botlab_mbot_topic_find(frame->topic_id);
    uint32_t *counter = NULL;
    if (topic == NULL) {
        counter = (dec != NULL) ? &dec->counters.dropped_unknown_topic : NULL;
    } else if (frame->payload_bytes != topic->payload_bytes) {
        counter = (dec != NULL) ? &dec->counters.dropped_wrong_size : NULL;
        topic = NULL;
    }
    if (counter != NULL) {
        ++*counter;
    }
    return topic;
}
