/* Control-loop timing: when the firmware's ticks really happen.
 *
 * The loop is driven by a timer, so the ticks sit on the nominal grid plus
 * a latency that varies from tick to tick:
 *     t_0 = 0,    t_k = k T + e_k,    e_k = clamp(sigma n_k, -T/4, T/4)
 * with n_k ~ N(0, 1) from the jitter's own stream (no draws when sigma = 0).
 * The clamp keeps the ticks in order.  The firmware gets the measured
 *     dt_k = t_k - t_{k-1} = T + e_k - e_{k-1}
 * (std sigma sqrt(2)), rounded to the board timer's resolution by the sim.
 */
#ifndef BOTLAB_SIM_JITTER_H
#define BOTLAB_SIM_JITTER_H

#include <stdint.h>
#include "botlab/params.h"
#include "botlab/status.h"
#include "botlab/sim_rng.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_SIM_JITTER_CONFIG_FIELDS(F, E, S) \
    F(double, period_s, 0.02, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_PERIOD, "s", \
      "nominal control period T") \
    F(double, std_s, 0.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "s", \
      "std of the tick latency, sigma")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_JITTER_CONFIG_FIELDS)
} botlab_sim_jitter_config_t;

typedef struct {
    botlab_sim_jitter_config_t cfg;
    uint64_t seed;
    botlab_sim_rng_t rng;
    uint64_t tick;  /* index of the last tick handed out */
} botlab_sim_jitter_t;

botlab_sim_jitter_config_t botlab_sim_jitter_default_config(void);
botlab_status_t botlab_sim_jitter_validate(const botlab_sim_jitter_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_sim_jitter_init(botlab_sim_jitter_t *jit, const botlab_sim_jitter_config_t *cfg,
                                       uint64_t seed);
/* Back to tick 0 (at t = 0). */
void botlab_sim_jitter_reset(botlab_sim_jitter_t *jit);
/* Time of the next tick t_{k+1}; advances k. */
double botlab_sim_jitter_next_s(botlab_sim_jitter_t *jit);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_JITTER_H */
