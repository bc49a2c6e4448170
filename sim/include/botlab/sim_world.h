/* The world: walls of a maze grid, and the robot body as a circle.
 *
 * The grid is width x height square cells of side cell_m; cell (i, j) spans
 *     [origin_x + i cell, origin_x + (i+1) cell] x [origin_y + j cell, origin_y + (j+1) cell]
 * and is a wall when walls[j * width + i] != 0 (row j = 0 at the bottom, so
 * the first line of a maze file is row height-1).  Outside the grid is free.
 * The array belongs to the caller and must outlive the world.
 *
 * Collision of the circle (centre p, radius r) with a wall cell: q is the
 * point of the cell nearest to p; when |p - q| < r the circle is pushed out
 * along n = (p - q) / |p - q| by r - |p - q| (a centre inside the cell goes
 * out through the nearest face).  Only the cells under the circle's bounding
 * box are examined.  The contact normals are returned so the sim can remove
 * the velocity into the wall (the robot stops against it, sliding along it
 * if it comes in at an angle).  A contact is the circle within 1 um of a
 * wall; a collision is the start of a contact; contact time is the total
 * time spent in contact.
 *
 * Speed: resolve() also returns the clearance, a distance the centre can
 * travel before it could touch any wall: it examines the cells within
 * r + m of the centre (m = cell_m / 2) and returns min(m, d_min - r), where
 * d_min is the distance to the nearest of them (a wall cell outside that box
 * is farther than r + m).  The sim skips the check until the centre has
 * moved that far, so on open ground a check runs every few hundred steps.
 */
#ifndef BOTLAB_SIM_WORLD_H
#define BOTLAB_SIM_WORLD_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/params.h"
#include "botlab/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_SIM_WORLD_MAX_CONTACTS 8
#define BOTLAB_SIM_WORLD_SKIN_M 1e-6

/* Checked only when walls is set (NULL: an open floor, nothing to check). */
#define BOTLAB_SIM_WORLD_CONFIG_FIELDS(F, E, S) \
    F(int32_t, width_cells, 0, 0, INT32_MAX, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "cells", "grid width") \
    F(int32_t, height_cells, 0, 0, INT32_MAX, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "cells", "grid height") \
    F(double, cell_m, 0.5, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_RANGE, "m", "side of a cell") \
    F(double, origin_x_m, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE, "m", "x of the grid's corner") \
    F(double, origin_y_m, 0.0, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE, "m", "y of the grid's corner")

typedef struct {
    /* width * height, row-major from the bottom row; NULL = no walls.  Not a
     * parameter (the caller's array), so outside the table. */
    const uint8_t *walls;
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_WORLD_CONFIG_FIELDS)
} botlab_sim_world_config_t;

typedef struct {
    int count;
    double nx[BOTLAB_SIM_WORLD_MAX_CONTACTS], ny[BOTLAB_SIM_WORLD_MAX_CONTACTS];
    double clearance_m; /* the centre may move this far before the next check */
} botlab_sim_contacts_t;

typedef struct {
    botlab_sim_world_config_t cfg;
    double inv_cell;
    bool in_contact;
    uint32_t collisions;
    double contact_time_s;
} botlab_sim_world_t;

botlab_sim_world_config_t botlab_sim_world_default_config(void);
botlab_status_t botlab_sim_world_validate(const botlab_sim_world_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_sim_world_init(botlab_sim_world_t *world, const botlab_sim_world_config_t *cfg);
void botlab_sim_world_reset(botlab_sim_world_t *world);
bool botlab_sim_world_is_wall(const botlab_sim_world_t *world, int32_t i, int32_t j);
/* Pushes the circle out of the walls; fills the contact normals. */
void botlab_sim_world_resolve(const botlab_sim_world_t *world, double *x_m, double *y_m, double radius_m,
                              botlab_sim_contacts_t *contacts);
/* Books a step of h_s with or without contact (collision count, contact time). */
void botlab_sim_world_account(botlab_sim_world_t *world, bool contact, double h_s);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_WORLD_H */
