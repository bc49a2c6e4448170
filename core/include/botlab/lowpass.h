/* First-order low-pass filter, discretised exactly for a fixed loop period.
 *
 * Continuous:  tau dy/dt = x - y,  tau = 1 / (2 pi cutoff_hz)
 * Discrete (zero-order hold on x, exact for a piecewise-constant input):
 *     y[k] = y[k-1] + alpha (x[k] - y[k-1]),   alpha = 1 - exp(-2 pi cutoff_hz dt_s)
 *
 * cutoff_hz == 0 means "no filtering" (alpha = 1, y = x).
 * Validation (field table below): a non-finite field is BOTLAB_ERR_NONFINITE
 * (cutoff_hz first, in row order), dt_s <= 0 is BOTLAB_ERR_PERIOD; then, by
 * hand, a cutoff at or above Nyquist (cutoff_hz >= 1 / (2 dt_s)) or below 0
 * is BOTLAB_ERR_NYQUIST.
 *
 * A non-finite input sample is ignored: the filter state is unchanged and
 * the previous output is returned.  So is a finite sample whose update would
 * overflow (x - y beyond FLT_MAX): the state never becomes non-finite.
 * alpha is computed as -expm1f(-2 pi cutoff_hz dt_s), the same value as
 * 1 - expf(...) without its cancellation for cutoffs far below the loop rate.
 */
#ifndef BOTLAB_LOWPASS_H
#define BOTLAB_LOWPASS_H

#include <stdbool.h>
#include "botlab/status.h"
#include "botlab/params.h"
#include "botlab/period.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Field table (params.h).  By hand in validate, after the table (which has
 * made dt_s valid): 0 <= cutoff_hz < 1 / (2 dt_s) (NYQUIST). */
#define BOTLAB_LOWPASS_CONFIG_FIELDS(F, E, S) \
    F(float, cutoff_hz, 0.0f, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_NYQUIST, "Hz", \
      "cutoff frequency, below 1 / (2 dt_s); 0 = no filtering") \
    BOTLAB_CONTROL_PERIOD_FIELDS(F, E, S)

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_LOWPASS_CONFIG_FIELDS)
} botlab_lowpass_config_t;

typedef struct {
    float alpha;  /* precomputed by init */
    float output; /* y[k-1] */
} botlab_lowpass_t;

/* The table's defaults: no filtering at the 50 Hz control period. */
botlab_lowpass_config_t botlab_lowpass_default_config(void);
/* Checks cfg; on error writes the refused field's path into *where (if not
 * NULL): "cutoff_hz" (NONFINITE / NYQUIST), "dt_s" (NONFINITE / PERIOD), or
 * "cfg" when cfg is NULL (NULL); "" on success.
 * init returns the same status and leaves *lp untouched on error. */
botlab_status_t botlab_lowpass_validate(const botlab_lowpass_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_lowpass_init(botlab_lowpass_t *lp, const botlab_lowpass_config_t *cfg);
/* Clears the state: output = 0. */
void botlab_lowpass_reset(botlab_lowpass_t *lp);
/* Sets the state to value, so the next step starts from it (bumpless start).
 * A non-finite value is ignored (state unchanged). */
void botlab_lowpass_reset_to(botlab_lowpass_t *lp, float value);
/* One step with input x; returns y[k]. */
float botlab_lowpass_step(botlab_lowpass_t *lp, float x);
float botlab_lowpass_output(const botlab_lowpass_t *lp);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_LOWPASS_H */
