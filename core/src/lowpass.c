/* First-order low-pass, exact zero-order-hold discretisation (see lowpass.h). */
#include "botlab/lowpass.h"

#include <math.h>
#include <stddef.h>

static const float k_two_pi = 6.28318530718f;

BOTLAB_DEFINE_DEFAULT(botlab_lowpass_config_t, lowpass, BOTLAB_LOWPASS_CONFIG_FIELDS)

botlab_status_t botlab_lowpass_validate(const botlab_lowpass_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_LOWPASS_CONFIG_FIELDS);
    /* The Nyquist test needs the valid period the table has checked. */
    if (cfg->cutoff_hz < 0.0f || cfg->cutoff_hz >= 0.5f / cfg->dt_s) {
        return botlab_field_path_set(where, BOTLAB_ERR_NYQUIST, "cutoff_hz");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_lowpass_init(botlab_lowpass_t *lp, const botlab_lowpass_config_t *cfg)
{
    if (lp == NULL) {
        return BOTLAB_ERR_NULL;
    }
    const botlab_status_t status = botlab_lowpass_validate(cfg, NULL);
    if (status != BOTLAB_OK) {
        return status;
    }
    if (cfg->cutoff_hz == 0.0f) {
        lp->alpha = 1.0f; /* the documented "no filtering", not the formula's alpha = 0 */
    } else {
        /* 1 - exp(-x) written as -expm1(-x): same value, but no cancellation
         * when the cutoff is far below the loop rate (x small). */
        lp->alpha = -expm1f(-k_two_pi * cfg->cutoff_hz * cfg->dt_s);
    }
    lp->output = 0.0f;
    return BOTLAB_OK;
}

void botlab_lowpass_reset(botlab_lowpass_t *lp)
{
    if (lp != NULL) {
        lp->output = 0.0f;
    }
}

void botlab_lowpass_reset_to(botlab_lowpass_t *lp, float value)
{
    if (lp != NULL && botlab_isfinite(value)) {
        lp->output = value;
    }
}

float botlab_lowpass_step(botlab_lowpass_t *lp, float x)
{
    if (lp == NULL) {
        return 0.0f;
    }
    if (!botlab_isfinite(x)) {
        return lp->output; /* a bad sample must not poison the state */
    }
    /* alpha == 1 is assigned, never computed, so the pass-through is exact. */
    const float y = (lp->alpha >= 1.0f) ? x : lp->output + lp->alpha * (x - lp->output);
    if (botlab_isfinite(y)) { /* x - y may overflow for finite x near +-FLT_MAX */
        lp->output = y;
    }
    return lp->output;
}

float botlab_lowpass_output(const botlab_lowpass_t *lp)
{
    return (lp != NULL) ? lp->output : 0.0f;
}
