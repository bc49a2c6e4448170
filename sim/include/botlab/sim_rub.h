/* Intermittent rubbing of a wheel against the chassis (MBot #26).
 *
 * A two-state (telegraph) process per wheel: free, or rubbing with an extra
 * Coulomb force force_n on the rim against its motion.  The time spent in
 * each state is exponential, with means mean_interval_s (free) and
 * mean_duration_s (rubbing), drawn from the wheel's own seeded stream, so
 * the episodes are sporadic, repeatable for a seed, and independent of
 * every other noise source.  force_n = 0 disables the process (no draws).
 * The wheel starts free.
 */
#ifndef BOTLAB_SIM_RUB_H
#define BOTLAB_SIM_RUB_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/params.h"
#include "botlab/status.h"
#include "botlab/sim_rng.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Rule by hand: both means > 0 when force_n > 0 (BOTLAB_ERR_RANGE). */
#define BOTLAB_SIM_RUB_CONFIG_FIELDS(F, E, S) \
    F(double, force_n, 0.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "N", \
      "extra Coulomb force on the rim while rubbing; 0 = never rubs") \
    F(double, mean_interval_s, 5.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "s", \
      "mean free time between episodes, > 0 when force_n > 0") \
    F(double, mean_duration_s, 0.3, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "s", \
      "mean length of an episode, > 0 when force_n > 0")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_RUB_CONFIG_FIELDS)
} botlab_sim_rub_config_t;

typedef struct {
    botlab_sim_rub_config_t cfg;
    botlab_sim_rng_t rng;
    uint64_t seed, stream;
    bool rubbing;
    double next_toggle_s; /* time of the next change of state */
    double episodes;      /* episodes begun since reset */
} botlab_sim_rub_t;

botlab_sim_rub_config_t botlab_sim_rub_default_config(void);
botlab_status_t botlab_sim_rub_validate(const botlab_sim_rub_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_sim_rub_init(botlab_sim_rub_t *rub, const botlab_sim_rub_config_t *cfg,
                                    uint64_t seed, uint64_t stream);
void botlab_sim_rub_reset(botlab_sim_rub_t *rub);
/* Advances the process to t_s (non-decreasing) and returns the force now. */
double botlab_sim_rub_force_n(botlab_sim_rub_t *rub, double t_s);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_RUB_H */
