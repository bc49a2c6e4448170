/* Terrains and terrain regions.
 *
 * A terrain is what the ground adds to, or takes from, the wheel:
 *   rolling_resistance  c_rr, extra rolling-resistance coefficient over the
 *                       rubber mat: a Coulomb force c_rr * N against the
 *                       wheel's ground motion (N = the wheel's normal load).
 *                       The mat is where the calibration lines were measured,
 *                       so its own resistance is inside the lines: mat's c_rr
 *                       is 0 by definition.
 *   traction            mu, friction coefficient: the ground transmits at
 *                       most mu * N per wheel before the wheel slips.
 *   slip_stiffness      C_s: traction force per normal load per unit of slip
 *                       ratio in the creep (gripping) regime, F = C_s N s.
 *
 * Regions are axis-aligned rectangles [x_min, x_max] x [y_min, y_max] with a
 * terrain; a point takes the terrain of the *last* region that contains it
 * (later regions are drawn on top), else the base terrain of the run (which
 * events may change over time).
 */
#ifndef BOTLAB_SIM_TERRAIN_H
#define BOTLAB_SIM_TERRAIN_H

#include <stdint.h>
#include "botlab/params.h"
#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_SIM_TERRAIN_VALUES(V) \
    V(BOTLAB_SIM_TERRAIN_, MAT, 0, "rubber floor mat: the calibration reference") \
    V(BOTLAB_SIM_TERRAIN_, SAND, 1, "sand: soft, slippery, high rolling resistance") \
    V(BOTLAB_SIM_TERRAIN_, ASPHALT, 2, "asphalt")

typedef enum {
    BOTLAB_SIM_TERRAIN_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_SIM_TERRAIN_COUNT
} botlab_sim_terrain_id_t;

/* Defaults: the mat's (sim.h gives sand and asphalt their own). */
#define BOTLAB_SIM_TERRAIN_CONFIG_FIELDS(F, E, S) \
    F(double, rolling_resistance, 0.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "", \
      "extra rolling-resistance coefficient c_rr over the mat (x normal load)") \
    F(double, traction, 1.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "", \
      "friction coefficient mu") \
    F(double, slip_stiffness, 30.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "", \
      "traction per normal load per unit slip ratio C_s")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_TERRAIN_CONFIG_FIELDS)
} botlab_sim_terrain_t;

/* Rules by hand: x_min_m <= x_max_m, y_min_m <= y_max_m (BOTLAB_ERR_LIMITS,
 * on the max). */
#define BOTLAB_SIM_REGION_FIELDS(F, E, S) \
    F(double, x_min_m, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_LIMITS, "m", "left edge") \
    F(double, y_min_m, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_LIMITS, "m", "bottom edge") \
    F(double, x_max_m, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_LIMITS, "m", "right edge") \
    F(double, y_max_m, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_LIMITS, "m", "top edge") \
    F(int32_t, terrain, BOTLAB_SIM_TERRAIN_MAT, 0, BOTLAB_SIM_TERRAIN_COUNT - 1, BOTLAB_BOUNDS_CLOSED, \
      BOTLAB_ERR_MODE, "", "the region's terrain, a botlab_sim_terrain_id_t")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_REGION_FIELDS)
} botlab_sim_region_t;

/* The table's defaults: an empty rectangle of mat at the origin. */
botlab_sim_region_t botlab_sim_region_default_config(void);

botlab_sim_terrain_t botlab_sim_terrain_default_config(void);
botlab_status_t botlab_sim_terrain_validate(const botlab_sim_terrain_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_sim_region_validate(const botlab_sim_region_t *cfg, botlab_field_path_t *where);
/* The terrain id at (x, y). */
int32_t botlab_sim_terrain_at(const botlab_sim_region_t *regions, uint32_t region_count,
                              int32_t base_terrain, double x_m, double y_m);
/* Stable lower-case name ("mat", "sand", "asphalt"), or "unknown". */
const char *botlab_sim_terrain_name(int32_t terrain);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_TERRAIN_H */
