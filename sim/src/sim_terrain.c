#include "botlab/sim_terrain.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_sim_terrain_t, sim_terrain, BOTLAB_SIM_TERRAIN_CONFIG_FIELDS)

botlab_status_t botlab_sim_terrain_validate(const botlab_sim_terrain_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_TERRAIN_CONFIG_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

BOTLAB_DEFINE_DEFAULT(botlab_sim_region_t, sim_region, BOTLAB_SIM_REGION_FIELDS)

botlab_status_t botlab_sim_region_validate(const botlab_sim_region_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_REGION_FIELDS);
    if (cfg->x_min_m > cfg->x_max_m) {
        return botlab_field_path_set(where, BOTLAB_ERR_LIMITS, "x_max_m");
    }
    if (cfg->y_min_m > cfg->y_max_m) {
        return botlab_field_path_set(where, BOTLAB_ERR_LIMITS, "y_max_m");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

int32_t botlab_sim_terrain_at(const botlab_sim_region_t *regions, uint32_t region_count,
                              int32_t base_terrain, double x_m, double y_m)
{
    uint32_t i = region_count;
    while (i > 0) {
        const botlab_sim_region_t *r = &regions[--i];
        if (x_m >= r->x_min_m && x_m <= r->x_max_m && y_m >= r->y_min_m && y_m <= r->y_max_m) {
            return r->terrain;
        }
    }
    return base_terrain;
}

const char *botlab_sim_terrain_name(int32_t terrain)
{
    switch (terrain) {
    case BOTLAB_SIM_TERRAIN_MAT: return "mat";
    case BOTLAB_SIM_TERRAIN_SAND: return "sand";
    case BOTLAB_SIM_TERRAIN_ASPHALT: return "asphalt";
    default: return "unknown";
    }
}
