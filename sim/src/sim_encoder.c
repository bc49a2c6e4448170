#include "botlab/sim_encoder.h"

#include <math.h>
#include <stddef.h>

#define BOTLAB_SIM_TWO_PI 6.283185307179586476925

BOTLAB_DEFINE_DEFAULT(botlab_sim_encoder_config_t, sim_encoder, BOTLAB_SIM_ENCODER_CONFIG_FIELDS)

botlab_status_t botlab_sim_encoder_validate(const botlab_sim_encoder_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_ENCODER_CONFIG_FIELDS);
    if (cfg->polarity == 0) {
        return botlab_field_path_set(where, BOTLAB_ERR_POLARITY, "polarity");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_encoder_init(botlab_sim_encoder_t *enc, const botlab_sim_encoder_config_t *cfg,
                                        double wheel_radius_m)
{
    botlab_status_t st;
    if (enc == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_encoder_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    if (!isfinite(wheel_radius_m)) {
        return BOTLAB_ERR_NONFINITE;
    }
    if (wheel_radius_m <= 0.0) {
        return BOTLAB_ERR_RADIUS;
    }
    enc->cfg = *cfg;
    enc->counts_per_m = cfg->counts_per_rev / (BOTLAB_SIM_TWO_PI * wheel_radius_m);
    botlab_sim_encoder_reset(enc);
    return BOTLAB_OK;
}

void botlab_sim_encoder_reset(botlab_sim_encoder_t *enc)
{
    enc->distance_m = 0.0;
}

void botlab_sim_encoder_step(botlab_sim_encoder_t *enc, double rim_distance_m)
{
    enc->distance_m += rim_distance_m;
}

uint32_t botlab_sim_encoder_raw(const botlab_sim_encoder_t *enc)
{
    /* Two's-complement arithmetic in uint32_t is the counter's wrap. */
    const int64_t counts = (int64_t)floor(enc->distance_m * enc->counts_per_m);
    const uint32_t magnitude = (uint32_t)((uint64_t)counts & 0xFFFFFFFFu);
    return enc->cfg.polarity > 0 ? enc->cfg.initial_count + magnitude : enc->cfg.initial_count - magnitude;
}

double botlab_sim_encoder_angle_rad(const botlab_sim_encoder_t *enc)
{
    return enc->distance_m * enc->counts_per_m * BOTLAB_SIM_TWO_PI / enc->cfg.counts_per_rev;
}
