/* libFuzzer harness: the MBot serial frame decoder and encoder (mbot_serial.h).
 *
 * Input: one byte choosing the decoder's max payload (254 for half the
 * inputs, else 0..127), one choosing a chunk size, then the stream itself:
 * arbitrary bytes, in which the seeds put real frames, garbage and false
 * starts.
 *
 * Checked: the stream decodes to the same frames and counters whole, one
 * byte at a time, and in chunks; no frame is longer than the max payload;
 * every byte fed is in a frame, skipped, the FF of a dropped candidate or
 * pending; a decoded frame re-encodes (topic <= 254) to bytes that decode to
 * that same frame alone, and is refused for a higher topic; a frame of a
 * known topic and size unpacks and packs back to the same bytes.
 */
#include "fuzz_input.h"

#include "botlab/mbot_serial.h"

enum { MAX_STREAM = 8192, MAX_FRAMES = MAX_STREAM / BOTLAB_MBOT_OVERHEAD_BYTES + 1 };

typedef struct {
    uint16_t topic_id;
    uint16_t payload_bytes;
    size_t offset; /* into g_payloads */
} recorded_frame_t;

/* The frames of the whole-stream run, to compare the other runs with. */
static recorded_frame_t g_frames[MAX_FRAMES];
static uint8_t g_payloads[MAX_STREAM];
static size_t g_n_frames;

static uint8_t g_buffer[BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_MAX_PAYLOAD_BYTES)];

typedef struct {
    size_t n_frames;  /* frames seen so far */
    size_t frame_bytes; /* their bytes, 8 + len each */
    bool record;      /* the reference run: store; else compare */
} run_t;

static void check_reencode(const botlab_mbot_frame_t *f) {
    static uint8_t encoded[BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_MAX_PAYLOAD_BYTES)];
    static uint8_t buffer[BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_MAX_PAYLOAD_BYTES)];
    size_t written = 1;
    const botlab_status_t st =
        botlab_mbot_encode(f->topic_id, f->payload, f->payload_bytes, encoded, sizeof encoded, &written);
    if (f->topic_id > BOTLAB_MBOT_MAX_TOPIC_ID) {
        FUZZ_CHECK(st == BOTLAB_ERR_RANGE && written == 0);
        return;
    }
    FUZZ_CHECK(st == BOTLAB_OK && written == BOTLAB_MBOT_FRAME_BYTES(f->payload_bytes));
    botlab_mbot_decoder_t dec;
    FUZZ_CHECK(botlab_mbot_decoder_init(&dec, buffer, sizeof buffer) == BOTLAB_OK);
    FUZZ_CHECK(botlab_mbot_decoder_feed(&dec, encoded, written) == written);
    botlab_mbot_frame_t g;
    FUZZ_CHECK(botlab_mbot_decoder_next(&dec, &g));
    FUZZ_CHECK(g.topic_id == f->topic_id && g.payload_bytes == f->payload_bytes);
    FUZZ_CHECK(memcmp(g.payload, f->payload, f->payload_bytes) == 0);
    FUZZ_CHECK(!botlab_mbot_decoder_next(&dec, &g));
    const botlab_mbot_counters_t *c = &dec.counters;
    FUZZ_CHECK(c->frames_ok == 1 && c->bytes_skipped == 0 && c->dropped_bad_header == 0 &&
               c->dropped_oversized == 0 && c->dropped_bad_checksum == 0);
    FUZZ_CHECK(botlab_mbot_decoder_pending(&dec) == 0);
}

/* A known topic's payload unpacks and packs back to the very same bytes. */
#define REPACK_CASE(NAME, name, lcm_type, bytes)                                              \
    case BOTLAB_MBOT_PAYLOAD_##NAME: {                                                         \
        botlab_mbot_##name##_t msg;                                                            \
        FUZZ_CHECK(botlab_mbot_##name##_unpack(f->payload, f->payload_bytes, &msg) == BOTLAB_OK); \
        FUZZ_CHECK(botlab_mbot_##name##_pack(&msg, packed, sizeof packed) == BOTLAB_OK);        \
        break;                                                                                 \
    }

static void check_payload(botlab_mbot_decoder_t *dec, const botlab_mbot_frame_t *f) {
    static uint8_t packed[BOTLAB_MBOT_MAX_PAYLOAD_BYTES];
    const botlab_mbot_topic_info_t *known = botlab_mbot_topic_find(f->topic_id);
    const botlab_mbot_topic_info_t *topic = botlab_mbot_decoder_classify(dec, f);
    FUZZ_CHECK(topic == ((known != NULL && known->payload_bytes == f->payload_bytes) ? known : NULL));
    if (topic == NULL) return;
    switch (topic->payload) {
        BOTLAB_MBOT_PAYLOADS(REPACK_CASE)
    default: FUZZ_CHECK(false);
    }
    FUZZ_CHECK(memcmp(packed, f->payload, f->payload_bytes) == 0);
}

static void on_frame(run_t *run, botlab_mbot_decoder_t *dec, const botlab_mbot_frame_t *f) {
    FUZZ_CHECK(f->payload_bytes <= botlab_mbot_decoder_max_payload(dec));
    if (run->record) {
        FUZZ_CHECK(g_n_frames < MAX_FRAMES);
        const size_t offset = g_n_frames == 0 ? 0
                                              : g_frames[g_n_frames - 1].offset + g_frames[g_n_frames - 1].payload_bytes;
        FUZZ_CHECK(offset + f->payload_bytes <= sizeof g_payloads);
        memcpy(g_payloads + offset, f->payload, f->payload_bytes);
        g_frames[g_n_frames++] = (recorded_frame_t){f->topic_id, f->payload_bytes, offset};
        check_reencode(f);
        check_payload(dec, f);
    } else {
        FUZZ_CHECK(run->n_frames < g_n_frames);
        const recorded_frame_t *r = &g_frames[run->n_frames];
        FUZZ_CHECK(r->topic_id == f->topic_id && r->payload_bytes == f->payload_bytes);
        FUZZ_CHECK(memcmp(g_payloads + r->offset, f->payload, f->payload_bytes) == 0);
    }
    ++run->n_frames;
    run->frame_bytes += BOTLAB_MBOT_FRAME_BYTES(f->payload_bytes);
}

/* Feeds the stream in chunks of `chunk` bytes (0: all at once), draining
 * every frame after each feed. */
static botlab_mbot_counters_t run_stream(const uint8_t *stream, size_t n, size_t buffer_bytes, size_t chunk,
                                         bool record) {
    botlab_mbot_decoder_t dec;
    run_t run = {0, 0, record};
    FUZZ_CHECK(botlab_mbot_decoder_init(&dec, g_buffer, buffer_bytes) == BOTLAB_OK);
    size_t at = 0;
    while (at < n) {
        const size_t want = (chunk == 0 || n - at < chunk) ? n - at : chunk;
        const size_t taken = botlab_mbot_decoder_feed(&dec, stream + at, want);
        FUZZ_CHECK(taken > 0 && taken <= want); /* the buffer was drained: room for a byte */
        at += taken;
        botlab_mbot_frame_t f;
        while (botlab_mbot_decoder_next(&dec, &f)) on_frame(&run, &dec, &f);
        FUZZ_CHECK(botlab_mbot_decoder_pending(&dec) < buffer_bytes);
    }
    const botlab_mbot_counters_t *c = &dec.counters;
    FUZZ_CHECK(run.frame_bytes + c->bytes_skipped + c->dropped_bad_header + c->dropped_oversized +
                   c->dropped_bad_checksum + botlab_mbot_decoder_pending(&dec) == n);
    FUZZ_CHECK(c->frames_ok == run.n_frames);
    if (!record) FUZZ_CHECK(run.n_frames == g_n_frames);
    return dec.counters;
}

static bool same_framing(const botlab_mbot_counters_t *a, const botlab_mbot_counters_t *b) {
    return a->frames_ok == b->frames_ok && a->bytes_skipped == b->bytes_skipped &&
           a->dropped_bad_header == b->dropped_bad_header && a->dropped_oversized == b->dropped_oversized &&
           a->dropped_bad_checksum == b->dropped_bad_checksum;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    fuzz_input_t in = {data, size, 0};
    const uint8_t capacity_byte = fuzz_u8(&in);
    const size_t max_payload = capacity_byte < 128u ? BOTLAB_MBOT_MAX_PAYLOAD_BYTES : capacity_byte - 128u;
    const size_t chunk = 1u + fuzz_u8(&in) % 64u;
    const uint8_t *stream = data + in.pos;
    size_t n = size - in.pos;
    if (n > MAX_STREAM) n = MAX_STREAM;
    const size_t buffer_bytes = BOTLAB_MBOT_FRAME_BYTES(max_payload);

    g_n_frames = 0;
    const botlab_mbot_counters_t whole = run_stream(stream, n, buffer_bytes, 0, true);
    const botlab_mbot_counters_t bytewise = run_stream(stream, n, buffer_bytes, 1, false);
    const botlab_mbot_counters_t chunked = run_stream(stream, n, buffer_bytes, chunk, false);
    FUZZ_CHECK(same_framing(&whole, &bytewise));
    FUZZ_CHECK(same_framing(&whole, &chunked));
    return 0;
}
