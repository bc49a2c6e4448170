#include "botlab/sim_world.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_sim_world_config_t, sim_world, BOTLAB_SIM_WORLD_CONFIG_FIELDS)

botlab_status_t botlab_sim_world_validate(const botlab_sim_world_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    if (cfg->walls == NULL) {
        return botlab_field_path_set(where, BOTLAB_OK, NULL); /* an open floor */
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_WORLD_CONFIG_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_world_init(botlab_sim_world_t *world, const botlab_sim_world_config_t *cfg)
{
    botlab_status_t st;
    if (world == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_world_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    world->cfg = *cfg;
    world->inv_cell = cfg->walls != NULL ? 1.0 / cfg->cell_m : 0.0;
    botlab_sim_world_reset(world);
    return BOTLAB_OK;
}

void botlab_sim_world_reset(botlab_sim_world_t *world)
{
    world->in_contact = false;
    world->collisions = 0;
    world->contact_time_s = 0.0;
}

bool botlab_sim_world_is_wall(const botlab_sim_world_t *world, int32_t i, int32_t j)
{
    const botlab_sim_world_config_t *c = &world->cfg;
    if (c->walls == NULL || i < 0 || j < 0 || i >= c->width_cells || j >= c->height_cells) {
        return false;
    }
    return c->walls[(int64_t)j * c->width_cells + i] != 0;
}

static double clamp_d(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* floor() as an int without the libm call (the hot path runs it 4 times a
 * physics step). */
static int32_t floor_i(double v)
{
    int32_t i = (int32_t)v;
    return (double)i > v ? i - 1 : i;
}

/* Pushes (x, y) out of one cell; returns whether it touched, and the
 * normal; *gap_m is the distance from the (pushed) centre to the cell. */
static bool resolve_cell(double x0, double y0, double x1, double y1, double *x, double *y, double r,
                         double *nx, double *ny, double *gap_m)
{
    const double qx = clamp_d(*x, x0, x1);
    const double qy = clamp_d(*y, y0, y1);
    const double dx = *x - qx, dy = *y - qy;
    const double d2 = dx * dx + dy * dy;
    const double reach = r + BOTLAB_SIM_WORLD_SKIN_M;
    double d;
    if (d2 >= reach * reach) {
        *gap_m = sqrt(d2);
        return false;
    }
    *gap_m = r;
    if (d2 > 0.0) {
        d = sqrt(d2);
        *nx = dx / d;
        *ny = dy / d;
        if (d < r) {
            *x += *nx * (r - d);
            *y += *ny * (r - d);
        } else {
            *gap_m = d;
        }
        return true;
    }
    /* The centre is inside the cell (or on its edge): out through the
     * nearest face. */
    {
        const double left = *x - x0, right = x1 - *x, bottom = *y - y0, top = y1 - *y;
        double best = left;
        *nx = -1.0;
        *ny = 0.0;
        if (right < best) { best = right; *nx = 1.0; *ny = 0.0; }
        if (bottom < best) { best = bottom; *nx = 0.0; *ny = -1.0; }
        if (top < best) { best = top; *nx = 0.0; *ny = 1.0; }
        *x += *nx * (best + r);
        *y += *ny * (best + r);
    }
    return true;
}

void botlab_sim_world_resolve(const botlab_sim_world_t *world, double *x_m, double *y_m, double radius_m,
                              botlab_sim_contacts_t *contacts)
{
    const botlab_sim_world_config_t *c = &world->cfg;
    const double margin_m = 0.5 * c->cell_m;
    double nearest_m = radius_m + margin_m;
    int32_t i0, i1, j0, j1, i, j;
    contacts->count = 0;
    contacts->clearance_m = INFINITY;
    if (c->walls == NULL) {
        return;
    }
    contacts->clearance_m = margin_m;
    {
        /* Far outside the grid: nothing to hit (and no int overflow below). */
        const double fx = (*x_m - c->origin_x_m) * world->inv_cell;
        const double fy = (*y_m - c->origin_y_m) * world->inv_cell;
        const double rc = (radius_m + margin_m) * world->inv_cell;
        if (!(fx + rc >= 0.0 && fy + rc >= 0.0 && fx - rc < (double)c->width_cells &&
              fy - rc < (double)c->height_cells)) {
            return;
        }
        i0 = floor_i(fx - rc);
        i1 = floor_i(fx + rc);
        j0 = floor_i(fy - rc);
        j1 = floor_i(fy + rc);
    }
    if (i0 < 0) i0 = 0;
    if (j0 < 0) j0 = 0;
    if (i1 >= c->width_cells) i1 = c->width_cells - 1;
    if (j1 >= c->height_cells) j1 = c->height_cells - 1;
    for (j = j0; j <= j1; ++j) {
        const uint8_t *row = c->walls + (int64_t)j * c->width_cells;
        for (i = i0; i <= i1; ++i) {
            double nx, ny, gap_m;
            if (row[i] == 0) {
                continue;
            }
            if (resolve_cell(c->origin_x_m + i * c->cell_m, c->origin_y_m + j * c->cell_m,
                             c->origin_x_m + (i + 1) * c->cell_m, c->origin_y_m + (j + 1) * c->cell_m,
                             x_m, y_m, radius_m, &nx, &ny, &gap_m) &&
                contacts->count < BOTLAB_SIM_WORLD_MAX_CONTACTS) {
                contacts->nx[contacts->count] = nx;
                contacts->ny[contacts->count] = ny;
                contacts->count += 1;
            }
            if (gap_m < nearest_m) {
                nearest_m = gap_m;
            }
        }
    }
    if (contacts->count > 0) {
        contacts->clearance_m = 0.0;
    } else if (nearest_m - radius_m < contacts->clearance_m) {
        contacts->clearance_m = nearest_m - radius_m;
    }
}

void botlab_sim_world_account(botlab_sim_world_t *world, bool contact, double h_s)
{
    if (contact) {
        if (!world->in_contact) {
            world->collisions += 1;
        }
        world->contact_time_s += h_s;
    }
    world->in_contact = contact;
}
