/* Helpers shared by the core's modules (internal: not installed, not part of
 * any public header). */
#ifndef BOTLAB_CORE_INTERNAL_H
#define BOTLAB_CORE_INTERNAL_H

#include <math.h>
#include <stddef.h>

#include "botlab/params.h"
#include "botlab/status.h"

/* 2 pi in float, exact as 2 * BOTLAB_PI_F (params.h), so wrapping is exact
 * modulo BOTLAB_TWO_PI_F. */
#define BOTLAB_TWO_PI_F (2.0f * BOTLAB_PI_F)

/* NaN passes through unchanged, so callers can still catch it with isfinite. */
static inline float botlab_clampf(float x, float lo, float hi)
{
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

/* NONFINITE for NaN or inf, `st_negative` below 0: a gain or a time constant. */
static inline botlab_status_t botlab_check_nonnegative_as(float value, botlab_status_t st_negative)
{
    if (!botlab_isfinite(value)) {
        return BOTLAB_ERR_NONFINITE;
    }
    return (value < 0.0f) ? st_negative : BOTLAB_OK;
}

#endif /* BOTLAB_CORE_INTERNAL_H */
