#include "botlab/sim_jitter.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_sim_jitter_config_t, sim_jitter, BOTLAB_SIM_JITTER_CONFIG_FIELDS)

botlab_status_t botlab_sim_jitter_validate(const botlab_sim_jitter_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_JITTER_CONFIG_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_jitter_init(botlab_sim_jitter_t *jit, const botlab_sim_jitter_config_t *cfg,
                                       uint64_t seed)
{
    botlab_status_t st;
    if (jit == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_jitter_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    jit->cfg = *cfg;
    jit->seed = seed;
    botlab_sim_jitter_reset(jit);
    return BOTLAB_OK;
}

void botlab_sim_jitter_reset(botlab_sim_jitter_t *jit)
{
    botlab_sim_rng_seed(&jit->rng, jit->seed, BOTLAB_SIM_STREAM_JITTER);
    jit->tick = 0;
}

double botlab_sim_jitter_next_s(botlab_sim_jitter_t *jit)
{
    const double limit = 0.25 * jit->cfg.period_s;
    double offset = 0.0;
    jit->tick += 1;
    if (jit->cfg.std_s > 0.0) {
        offset = jit->cfg.std_s * botlab_sim_rng_gaussian(&jit->rng);
        offset = fmin(limit, fmax(-limit, offset));
    }
    return (double)jit->tick * jit->cfg.period_s + offset;
}
