/* Decoding of libFuzzer's bytes into the values a harness feeds core, and
 * the invariant check every harness aborts on.
 *
 * A float costs one tag byte and up to four value bytes, so mutations reach
 * all three kinds of value a robot can be handed: arbitrary bit patterns
 * (NaN payloads, denormals, FLT_MAX), plausible small numbers (where init
 * accepts a config and the maths actually runs), and the edge values a
 * random bit pattern hits too rarely.  Reads past the end give 0, so every
 * input is a complete scenario.
 */
#ifndef BOTLAB_FUZZ_INPUT_H
#define BOTLAB_FUZZ_INPUT_H

#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FUZZ_PI_F 3.14159265358979f

/* abort() rather than assert(): the check must hold in every build type. */
#define FUZZ_CHECK(cond)                                                           \
    do {                                                                           \
        if (!(cond)) {                                                             \
            fprintf(stderr, "invariant violated: %s (%s:%d)\n", #cond, __FILE__, \
                    __LINE__);                                                     \
            abort();                                                               \
        }                                                                          \
    } while (0)

typedef struct {
    const uint8_t *data;
    size_t size;
    size_t pos;
} fuzz_input_t;

static inline bool fuzz_more(const fuzz_input_t *in) { return in->pos < in->size; }

static inline uint8_t fuzz_u8(fuzz_input_t *in) {
    return in->pos < in->size ? in->data[in->pos++] : 0u;
}

static inline uint16_t fuzz_u16(fuzz_input_t *in) {
    uint16_t lo = fuzz_u8(in);
    return (uint16_t)(lo | ((uint16_t)fuzz_u8(in) << 8));
}

static inline uint32_t fuzz_u32(fuzz_input_t *in) {
    uint32_t lo = fuzz_u16(in);
    return lo | ((uint32_t)fuzz_u16(in) << 16);
}

static inline float fuzz_float(fuzz_input_t *in) {
    static const float edge[] = {
        0.0f, -0.0f, 1.0f, -1.0f, 0.02f, 0.5f, FUZZ_PI_F, -FUZZ_PI_F, 1e-7f, -1e-7f,
        FLT_MIN, -FLT_MIN, 1e-45f, FLT_EPSILON, 1e30f, -1e30f, FLT_MAX, -FLT_MAX,
        (float)INFINITY, -(float)INFINITY, (float)NAN, 2.0f * FUZZ_PI_F, 1e6f, 16777217.0f};
    uint32_t bits;
    float value;
    switch (fuzz_u8(in) % 4u) {
    case 0:
        bits = fuzz_u32(in);
        memcpy(&value, &bits, sizeof value);
        return value;
    case 1: /* +-32.767 in steps of 1e-3: gains, speeds, geometry */
        return (float)(int16_t)fuzz_u16(in) / 1000.0f;
    case 2: /* +-2048 in steps of 1/16: large but plausible */
        return (float)(int16_t)fuzz_u16(in) / 16.0f;
    default:
        return edge[fuzz_u8(in) % (sizeof edge / sizeof edge[0])];
    }
}

static inline bool fuzz_all_finite(const float *values, size_t n) {
    for (size_t i = 0; i < n; ++i) {
        if (!isfinite(values[i])) return false;
    }
    return true;
}

static inline bool fuzz_heading_wrapped(float heading_rad) {
    return heading_rad > -FUZZ_PI_F && heading_rad <= FUZZ_PI_F;
}

#endif /* BOTLAB_FUZZ_INPUT_H */
