/* A wheel's quadrature encoder as the board reads it: an integer counter.
 *
 *     position = rim distance / (2 pi r_true) * counts_per_rev   (counts, real)
 *     raw      = initial_count + polarity * floor(position)      (mod 2^32)
 * counts_per_rev = encoder resolution * gear ratio (20 * 78 = 1560 for the
 * report's ("Botlab: Motion and Odometry") robots).  The count is a whole number of edges (floor), so the
 * counter moves by exactly counts_per_rev per wheel revolution; polarity is
 * the sign of the raw count for forward rotation (the MBot's right wheel
 * counts down when driving forward); initial_count lets a test start the
 * 32-bit counter just below its wrap.
 */
#ifndef BOTLAB_SIM_ENCODER_H
#define BOTLAB_SIM_ENCODER_H

#include <stdint.h>
#include "botlab/params.h"
#include "botlab/geometry.h"
#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The plant's truth; counts_per_rev defaults to the nominal geometry's
 * (geometry.h).  Rule by hand: polarity is +1 or -1 (0 is BOTLAB_ERR_POLARITY). */
#define BOTLAB_SIM_ENCODER_CONFIG_FIELDS(F, E, S) \
    F(double, counts_per_rev, BOTLAB_NOMINAL_ENCODER_RESOLUTION * BOTLAB_NOMINAL_GEAR_RATIO, 0.0, BOTLAB_INF_D, \
      BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RESOLUTION, "counts", \
      "counts per wheel revolution (encoder resolution x gear ratio)") \
    F(int32_t, polarity, 1, -1, 1, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_POLARITY, "", \
      "sign of the raw count for forward rotation, +1 or -1") \
    F(uint32_t, initial_count, 0u, 0u, UINT32_MAX, BOTLAB_BOUNDS_ANY, BOTLAB_ERR_RANGE, "counts", \
      "raw 32-bit counter at start")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_ENCODER_CONFIG_FIELDS)
} botlab_sim_encoder_config_t;

typedef struct {
    botlab_sim_encoder_config_t cfg;
    double counts_per_m;   /* counts_per_rev / (2 pi r_true) */
    double distance_m;     /* rim distance since reset */
} botlab_sim_encoder_t;

botlab_sim_encoder_config_t botlab_sim_encoder_default_config(void);
botlab_status_t botlab_sim_encoder_validate(const botlab_sim_encoder_config_t *cfg, botlab_field_path_t *where);
/* wheel_radius_m is the true rim radius (> 0). */
botlab_status_t botlab_sim_encoder_init(botlab_sim_encoder_t *enc, const botlab_sim_encoder_config_t *cfg,
                                        double wheel_radius_m);
void botlab_sim_encoder_reset(botlab_sim_encoder_t *enc);
void botlab_sim_encoder_step(botlab_sim_encoder_t *enc, double rim_distance_m);
uint32_t botlab_sim_encoder_raw(const botlab_sim_encoder_t *enc);
/* Wheel angle since reset, rad (forward positive). */
double botlab_sim_encoder_angle_rad(const botlab_sim_encoder_t *enc);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_ENCODER_H */
