#include "botlab/sim_rub.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_sim_rub_config_t, sim_rub, BOTLAB_SIM_RUB_CONFIG_FIELDS)

botlab_status_t botlab_sim_rub_validate(const botlab_sim_rub_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_RUB_CONFIG_FIELDS);
    /* A process that rubs needs both of its exponential means. */
    if (cfg->force_n > 0.0 && cfg->mean_interval_s <= 0.0) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "mean_interval_s");
    }
    if (cfg->force_n > 0.0 && cfg->mean_duration_s <= 0.0) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "mean_duration_s");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_rub_init(botlab_sim_rub_t *rub, const botlab_sim_rub_config_t *cfg,
                                    uint64_t seed, uint64_t stream)
{
    botlab_status_t st;
    if (rub == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_rub_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    rub->cfg = *cfg;
    rub->seed = seed;
    rub->stream = stream;
    botlab_sim_rub_reset(rub);
    return BOTLAB_OK;
}

void botlab_sim_rub_reset(botlab_sim_rub_t *rub)
{
    botlab_sim_rng_seed(&rub->rng, rub->seed, rub->stream);
    rub->rubbing = false;
    rub->episodes = 0.0;
    rub->next_toggle_s = rub->cfg.force_n > 0.0
                             ? botlab_sim_rng_exponential(&rub->rng, rub->cfg.mean_interval_s)
                             : INFINITY;
}

double botlab_sim_rub_force_n(botlab_sim_rub_t *rub, double t_s)
{
    while (t_s >= rub->next_toggle_s) {
        rub->rubbing = !rub->rubbing;
        if (rub->rubbing) {
            rub->episodes += 1.0;
        }
        rub->next_toggle_s += botlab_sim_rng_exponential(
            &rub->rng, rub->rubbing ? rub->cfg.mean_duration_s : rub->cfg.mean_interval_s);
    }
    return rub->rubbing ? rub->cfg.force_n : 0.0;
}
