/* Path follower: turn-then-drive and regulated pure pursuit (see path_follower.h). */
#include "botlab/path_follower.h"
#include "internal.h"

#include <math.h>
#include <stddef.h>
/* Below this carrot distance the curvature 2 yr / l^2 is meaningless. */
#define PF_MIN_CARROT_M 1e-4f

typedef struct {
    float ax, ay, bx, by; /* segment A -> B */
    float dx, dy, len2;   /* D = B - A, |D|^2 */
} segment_t;

typedef struct {
    float t_raw;       /* unclamped projection parameter */
    float t;           /* clamped to [0, 1] */
    float dist_m;      /* distance to the (clamped) segment */
    float cross_m;     /* signed distance to the line, > 0 left */
    float to_end_m;    /* |B - (A + t D)| */
} projection_t;

/* ---- small helpers --------------------------------------------------- */

static float minf(float a, float b) { return a < b ? a : b; }
static float maxf(float a, float b) { return a > b ? a : b; }
static float dist2(float ax, float ay, float bx, float by)
{
    const float dx = bx - ax, dy = by - ay;
    return sqrtf(dx * dx + dy * dy);
}

/* Moves prev towards target by at most rate * dt (rate 0 = unlimited). */
static float ramp(float prev, float target, float rate, float dt_s)
{
    if (rate <= 0.0f) return target;
    return prev + botlab_clampf(target - prev, -rate * dt_s, rate * dt_s);
}

/* The largest speed from which steps that each slow down by rate * dt stop
 * within dist: dist = u^2 / (2 rate) + u dt / 2, solved for u.  It is the
 * discrete form of u = sqrt(2 rate dist): along a braking run it falls by
 * exactly rate * dt per step, so a ramp limited to that can follow it and the
 * run ends on the spot (the continuous form overshoots by a few steps). */
static float brake_speed(float rate, float dist, float dt_s)
{
    const float h = 0.5f * rate * dt_s;
    return sqrtf(h * h + 2.0f * rate * dist) - h;
}

/* Rotation in place towards an angle error a: P law, saturated, and braked so
 * that w, limited by max_angular_accel, reaches 0 at a = 0. */
static float rotate_rate(const botlab_path_follower_config_t *cfg, float a, float dt_s)
{
    float mag = minf(cfg->turn_kp * fabsf(a), cfg->max_turn_rate_rad_s);
    if (cfg->max_angular_accel_rad_s2 > 0.0f) {
        mag = minf(mag, brake_speed(cfg->max_angular_accel_rad_s2, fabsf(a), dt_s));
    }
    return a < 0.0f ? -mag : mag;
}

static segment_t segment(const botlab_path_follower_t *pf, uint32_t k)
{
    segment_t s;
    if (k == 0u) {
        s.ax = pf->start_x_m;
        s.ay = pf->start_y_m;
    } else {
        s.ax = pf->path[k - 1u].x_m;
        s.ay = pf->path[k - 1u].y_m;
    }
    s.bx = pf->path[k].x_m;
    s.by = pf->path[k].y_m;
    s.dx = s.bx - s.ax;
    s.dy = s.by - s.ay;
    s.len2 = s.dx * s.dx + s.dy * s.dy;
    return s;
}

static projection_t project(const segment_t *s, float px, float py)
{
    projection_t p;
    const float fx = px - s->ax, fy = py - s->ay;
    if (s->len2 < BOTLAB_PATH_MIN_SPACING_M * BOTLAB_PATH_MIN_SPACING_M) {
        /* A degenerate segment 0 (the start on W_0): a point. */
        p.t_raw = 1.0f;
        p.t = 1.0f;
        p.cross_m = 0.0f;
    } else {
        p.t_raw = (fx * s->dx + fy * s->dy) / s->len2;
        p.t = botlab_clampf(p.t_raw, 0.0f, 1.0f);
        p.cross_m = (s->dx * fy - s->dy * fx) / sqrtf(s->len2);
    }
    {
        const float qx = s->ax + p.t * s->dx, qy = s->ay + p.t * s->dy;
        p.dist_m = dist2(px, py, qx, qy);
        p.to_end_m = dist2(qx, qy, s->bx, s->by);
    }
    return p;
}

/* |turn| of the path at W_k between segment k and k+1 (k < n - 1); pi when
 * segment k is degenerate (no incoming direction: treat as a turn). */
static float turn_at(const botlab_path_follower_t *pf, uint32_t k)
{
    const segment_t in = segment(pf, k), out = segment(pf, k + 1u);
    if (in.len2 < BOTLAB_PATH_MIN_SPACING_M * BOTLAB_PATH_MIN_SPACING_M) return BOTLAB_PI_F;
    return fabsf(atan2f(in.dx * out.dy - in.dy * out.dx, in.dx * out.dx + in.dy * out.dy));
}

static float segment_length(const botlab_path_follower_t *pf, uint32_t k)
{
    const segment_t s = segment(pf, k);
    return sqrtf(s.len2);
}

/* Recomputed (not decremented) at every change of index: no drift. */
static void update_tails(botlab_path_follower_t *pf)
{
    uint32_t k;
    pf->tail_m = 0.0f;
    for (k = pf->index + 1u; k < pf->n_waypoints; ++k) {
        pf->tail_m += segment_length(pf, k);
    }
    pf->stop_tail_m = 0.0f;
    for (k = pf->index; k + 1u < pf->n_waypoints; ++k) {
        if (turn_at(pf, k) > pf->cfg.align_tolerance_rad) break;
        pf->stop_tail_m += segment_length(pf, k + 1u);
    }
}

static void advance(botlab_path_follower_t *pf)
{
    if (pf->cfg.controller == BOTLAB_PATH_TURN_THEN_DRIVE) {
        pf->phase = turn_at(pf, pf->index) > pf->cfg.align_tolerance_rad ? BOTLAB_PATH_PHASE_ROTATE
                                                                          : BOTLAB_PATH_PHASE_DRIVE;
    }
    pf->index += 1u;
    update_tails(pf);
}

/* ---- validation ------------------------------------------------------ */

BOTLAB_DEFINE_DEFAULT(botlab_path_follower_config_t, path_follower, BOTLAB_PATH_FOLLOWER_CONFIG_FIELDS)

botlab_status_t botlab_path_follower_validate(const botlab_path_follower_config_t *cfg,
                                              botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_PATH_FOLLOWER_CONFIG_FIELDS);
    /* align <= threshold: otherwise turn-then-drive could leave the rotation
     * and re-enter it on the same error, back and forth. */
    if (cfg->align_tolerance_rad > cfg->rotate_to_heading_threshold_rad) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "align_tolerance_rad");
    }
    if (cfg->max_lookahead_m < cfg->min_lookahead_m) {
        return botlab_field_path_set(where, BOTLAB_ERR_LIMITS, "max_lookahead_m");
    }
    if (cfg->min_approach_speed_m_s > cfg->max_speed_m_s) {
        return botlab_field_path_set(where, BOTLAB_ERR_RANGE, "min_approach_speed_m_s");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

/* Writes "path[k]" + member (e.g. ".x_m") as the refused path: the index is
 * the information a caller needs to find the waypoint. */
static botlab_status_t refuse_waypoint(botlab_field_path_t *where, uint32_t k, const char *member)
{
    char name[BOTLAB_FIELD_PATH_CAPACITY] = "path[";
    char digits[10];
    size_t len = 5u, n_digits = 0u;
    do {
        digits[n_digits++] = (char)('0' + (char)(k % 10u));
        k /= 10u;
    } while (k > 0u);
    while (n_digits > 0u) {
        name[len++] = digits[--n_digits];
    }
    name[len++] = ']';
    while (*member != '\0' && len + 1u < sizeof name) {
        name[len++] = *member++;
    }
    name[len] = '\0';
    return botlab_field_path_set(where, BOTLAB_ERR_PATH, name);
}

/* The first non-finite member of w, or NULL. */
static const char *nonfinite_member(const botlab_waypoint_t *w)
{
    if (!botlab_isfinite(w->x_m)) return ".x_m";
    if (!botlab_isfinite(w->y_m)) return ".y_m";
    if (!botlab_isfinite(w->heading_rad)) return ".heading_rad";
    return NULL;
}

/* Closer than BOTLAB_PATH_MIN_SPACING_M to the previous waypoint. */
static bool repeats_previous(const botlab_waypoint_t *w)
{
    /* Per axis first: the distance of two huge finite points can overflow. */
    const float dx = fabsf(w->x_m - w[-1].x_m), dy = fabsf(w->y_m - w[-1].y_m);
    return dx < BOTLAB_PATH_MIN_SPACING_M && dy < BOTLAB_PATH_MIN_SPACING_M &&
           dx * dx + dy * dy < BOTLAB_PATH_MIN_SPACING_M * BOTLAB_PATH_MIN_SPACING_M;
}

botlab_status_t botlab_path_follower_validate_path(const botlab_waypoint_t *path, uint32_t n,
                                                   botlab_field_path_t *where)
{
    uint32_t k;
    if (n < 1u) return botlab_field_path_set(where, BOTLAB_ERR_PATH, "path");
    if (path == NULL) return botlab_field_path_set(where, BOTLAB_ERR_NULL, "path");
    for (k = 0u; k < n; ++k) {
        const char *member = nonfinite_member(&path[k]);
        if (member != NULL) return refuse_waypoint(where, k, member);
        if (k > 0u && repeats_previous(&path[k])) return refuse_waypoint(where, k, "");
    }
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_path_follower_init(botlab_path_follower_t *pf,
                                          const botlab_path_follower_config_t *cfg,
                                          const botlab_waypoint_t *path, uint32_t n)
{
    botlab_status_t st;
    if (pf == NULL || cfg == NULL) return BOTLAB_ERR_NULL;
    st = botlab_path_follower_validate(cfg, NULL);
    if (st != BOTLAB_OK) return st;
    st = botlab_path_follower_validate_path(path, n, NULL);
    if (st != BOTLAB_OK) return st;
    pf->cfg = *cfg;
    pf->path = path;
    pf->n_waypoints = n;
    botlab_path_follower_reset(pf);
    return BOTLAB_OK;
}

void botlab_path_follower_reset(botlab_path_follower_t *pf)
{
    if (pf == NULL) return;
    pf->status = BOTLAB_PATH_FOLLOWING;
    pf->phase = BOTLAB_PATH_PHASE_DRIVE;
    pf->index = 0u;
    pf->started = false;
    pf->start_x_m = pf->start_y_m = 0.0f;
    pf->tail_m = pf->stop_tail_m = 0.0f;
    pf->last_x_m = pf->last_y_m = 0.0f;
    pf->v_m_s = pf->w_rad_s = 0.0f;
}

botlab_path_status_t botlab_path_follower_status(const botlab_path_follower_t *pf)
{
    return pf != NULL ? pf->status : BOTLAB_PATH_ABORTED;
}

/* ---- step ------------------------------------------------------------ */

static void zero_output(const botlab_path_follower_t *pf, botlab_path_follower_output_t *out)
{
    out->v_m_s = 0.0f;
    out->w_rad_s = 0.0f;
    out->status = pf->status;
    out->target_index = pf->index;
    out->cross_track_m = 0.0f;
    out->remaining_m = 0.0f;
    out->lookahead_m = 0.0f;
    out->carrot_x_m = pf->path[pf->index].x_m;
    out->carrot_y_m = pf->path[pf->index].y_m;
    out->rotating = false;
}

static botlab_status_t abort_run(botlab_path_follower_t *pf, botlab_status_t why,
                                 botlab_path_follower_output_t *out)
{
    pf->status = BOTLAB_PATH_ABORTED;
    pf->v_m_s = pf->w_rad_s = 0.0f;
    zero_output(pf, out);
    return why;
}

/* The robot as one step sees it. */
typedef struct {
    float x, y, th, cos_th, sin_th;
} robot_t;

/* What a law asks for, before the ramp. */
typedef struct {
    float v, w;      /* targets */
    float cx, cy;    /* the point steered at */
    bool rotating;
    bool w_ramped;   /* w is already ramped (pure pursuit) */
} command_t;

/* Angle of the point (qx, qy) seen from the robot, CCW positive. */
static float bearing_error(const robot_t *r, float qx, float qy)
{
    const float dx = qx - r->x, dy = qy - r->y;
    return atan2f(-r->sin_th * dx + r->cos_th * dy, r->cos_th * dx + r->sin_th * dy);
}

/* Pure pursuit's carrot: the first point along the path, from the
 * projection on, at distance L from P (see the header). */
static void find_carrot(const botlab_path_follower_t *pf, const robot_t *r, float t_lo_first,
                        float lookahead_m, float *cx, float *cy)
{
    uint32_t k;
    for (k = pf->index; k < pf->n_waypoints; ++k) {
        const segment_t s = segment(pf, k);
        const float t_lo = k == pf->index ? t_lo_first : 0.0f;
        if (s.len2 < BOTLAB_PATH_MIN_SPACING_M * BOTLAB_PATH_MIN_SPACING_M) continue;
        if (dist2(r->x, r->y, s.bx, s.by) >= lookahead_m) {
            /* |A - P + t D|^2 = L^2:  len2 t^2 + 2 b t + c = 0, the larger root */
            const float fx = s.ax - r->x, fy = s.ay - r->y;
            const float b = fx * s.dx + fy * s.dy;
            const float c = fx * fx + fy * fy - lookahead_m * lookahead_m;
            const float disc = b * b - s.len2 * c;
            float t = -1.0f;
            if (disc >= 0.0f) t = (-b + sqrtf(disc)) / s.len2;
            if (t < t_lo || t > 1.0f) {
                /* The circle misses the rest of the segment: aim L ahead of
                 * the projection, which steers back to the path. */
                t = minf(t_lo + lookahead_m / sqrtf(s.len2), 1.0f);
            }
            *cx = s.ax + t * s.dx;
            *cy = s.ay + t * s.dy;
            return;
        }
    }
    *cx = pf->path[pf->n_waypoints - 1u].x_m;
    *cy = pf->path[pf->n_waypoints - 1u].y_m;
}

/* Moves the target on past the waypoints already passed (header rules);
 * returns the projection on the segment it ends on. */
static projection_t pass_waypoints(botlab_path_follower_t *pf, const robot_t *r, float lookahead_m,
                                   segment_t *seg)
{
    const botlab_path_follower_config_t *cfg = &pf->cfg;
    projection_t proj;
    *seg = segment(pf, pf->index);
    proj = project(seg, r->x, r->y);
    while (pf->index + 1u < pf->n_waypoints) {
        const float d_wp = dist2(r->x, r->y, seg->bx, seg->by);
        bool pass = d_wp <= cfg->waypoint_tolerance_m;
        if (!pass && cfg->controller == BOTLAB_PATH_PURE_PURSUIT) {
            if (proj.t_raw >= 1.0f) {
                pass = true;
            } else if (d_wp <= lookahead_m) {
                const segment_t next = segment(pf, pf->index + 1u);
                pass = project(&next, r->x, r->y).dist_m < proj.dist_m;
            }
        }
        if (!pass) break;
        advance(pf);
        *seg = segment(pf, pf->index);
        proj = project(seg, r->x, r->y);
    }
    return proj;
}

/* Goal position, then (optionally) its heading. */
static void check_goal(botlab_path_follower_t *pf, const robot_t *r)
{
    const botlab_path_follower_config_t *cfg = &pf->cfg;
    const botlab_waypoint_t *goal = &pf->path[pf->n_waypoints - 1u];
    if (pf->index + 1u == pf->n_waypoints && pf->phase != BOTLAB_PATH_PHASE_GOAL_HEADING &&
        dist2(r->x, r->y, goal->x_m, goal->y_m) <= cfg->goal_tolerance_m) {
        if (cfg->use_goal_heading) {
            pf->phase = BOTLAB_PATH_PHASE_GOAL_HEADING;
        } else {
            pf->status = BOTLAB_PATH_REACHED;
        }
    }
    if (pf->status == BOTLAB_PATH_FOLLOWING && pf->phase == BOTLAB_PATH_PHASE_GOAL_HEADING &&
        fabsf(botlab_wrap_angle(goal->heading_rad - r->th)) <= cfg->goal_heading_tolerance_rad) {
        pf->status = BOTLAB_PATH_REACHED;
    }
}

static command_t turn_then_drive(botlab_path_follower_t *pf, const robot_t *r, const segment_t *seg,
                                 const projection_t *proj, float dt_s)
{
    const botlab_path_follower_config_t *cfg = &pf->cfg;
    command_t c = {0.0f, 0.0f, 0.0f, 0.0f, false, false};
    const float tc = seg->len2 > 0.0f ? minf(proj->t + cfg->track_lookahead_m / sqrtf(seg->len2), 1.0f) : 1.0f;
    float a_carrot;
    c.cx = seg->ax + tc * seg->dx;
    c.cy = seg->ay + tc * seg->dy;
    a_carrot = bearing_error(r, c.cx, c.cy);
    if (pf->phase == BOTLAB_PATH_PHASE_DRIVE && fabsf(a_carrot) > cfg->rotate_to_heading_threshold_rad) {
        pf->phase = BOTLAB_PATH_PHASE_ROTATE;
    }
    if (pf->phase == BOTLAB_PATH_PHASE_ROTATE) {
        const float a_wp = bearing_error(r, seg->bx, seg->by);
        if (fabsf(a_wp) > cfg->align_tolerance_rad) {
            c.rotating = true;
            c.w = rotate_rate(cfg, a_wp, dt_s);
            c.cx = seg->bx;
            c.cy = seg->by;
            return c;
        }
        pf->phase = BOTLAB_PATH_PHASE_DRIVE;
    }
    {
        const float d_stop = dist2(r->x, r->y, seg->bx, seg->by) + pf->stop_tail_m;
        c.v = minf(cfg->max_speed_m_s, cfg->forward_kp * d_stop);
        if (cfg->max_accel_m_s2 > 0.0f) c.v = minf(c.v, brake_speed(cfg->max_accel_m_s2, d_stop, dt_s));
        c.v *= maxf(0.0f, cosf(a_carrot));
        c.w = botlab_clampf(cfg->turn_kp * a_carrot, -cfg->max_turn_rate_rad_s, cfg->max_turn_rate_rad_s);
    }
    return c;
}

static command_t pure_pursuit(const botlab_path_follower_t *pf, const robot_t *r, const projection_t *proj,
                              float lookahead_m, float dt_s)
{
    const botlab_path_follower_config_t *cfg = &pf->cfg;
    command_t c = {0.0f, 0.0f, 0.0f, 0.0f, false, true};
    float a_carrot, dx, dy, l2, kappa, abs_kappa, s;
    find_carrot(pf, r, proj->t, lookahead_m, &c.cx, &c.cy);
    a_carrot = bearing_error(r, c.cx, c.cy);
    if (fabsf(a_carrot) > cfg->rotate_to_heading_threshold_rad) {
        c.rotating = true;
        c.w_ramped = false;
        c.w = rotate_rate(cfg, a_carrot, dt_s);
        return c;
    }
    dx = c.cx - r->x;
    dy = c.cy - r->y;
    l2 = dx * dx + dy * dy;
    kappa = l2 >= PF_MIN_CARROT_M * PF_MIN_CARROT_M ? 2.0f * (-r->sin_th * dx + r->cos_th * dy) / l2 : 0.0f;
    abs_kappa = fabsf(kappa);
    s = proj->to_end_m + pf->tail_m;
    c.v = cfg->max_speed_m_s;
    if (cfg->regulated_min_radius_m > 0.0f && abs_kappa * cfg->regulated_min_radius_m > 1.0f) {
        c.v *= 1.0f / (abs_kappa * cfg->regulated_min_radius_m);
    }
    if (cfg->approach_distance_m > 0.0f && s < cfg->approach_distance_m) {
        c.v = minf(c.v, maxf(cfg->min_approach_speed_m_s, cfg->max_speed_m_s * s / cfg->approach_distance_m));
    }
    if (cfg->max_accel_m_s2 > 0.0f) c.v = minf(c.v, brake_speed(cfg->max_accel_m_s2, s, dt_s));
    /* w follows the ramped v, so the arc is the one asked for; when the
     * turn-rate limit or the angular ramp holds w back, v slows down to stay
     * on the arc (the final ramp bounds how fast). */
    c.v = ramp(pf->v_m_s, c.v, cfg->max_accel_m_s2, dt_s);
    c.w = ramp(pf->w_rad_s, botlab_clampf(c.v * kappa, -cfg->max_turn_rate_rad_s, cfg->max_turn_rate_rad_s),
               cfg->max_angular_accel_rad_s2, dt_s);
    if (fabsf(c.w) < fabsf(c.v * kappa)) c.v = fabsf(c.w) / abs_kappa;
    return c;
}

/* The jump and finiteness checks of the estimate (header, degenerate input). */
static botlab_status_t check_estimate(const botlab_path_follower_t *pf, const botlab_pose_t *p)
{
    const float jump = pf->cfg.max_pose_jump_m;
    if (!botlab_isfinite(p->x_m) || !botlab_isfinite(p->y_m) || !botlab_isfinite(p->heading_rad)) return BOTLAB_ERR_NONFINITE;
    if (pf->started) {
        /* Per axis first: the squared distance of far-apart points can overflow. */
        const float jx = fabsf(p->x_m - pf->last_x_m), jy = fabsf(p->y_m - pf->last_y_m);
        if (jx > jump || jy > jump || jx * jx + jy * jy > jump * jump) return BOTLAB_ERR_RANGE;
    }
    return BOTLAB_OK;
}

static void start(botlab_path_follower_t *pf, const robot_t *r)
{
    pf->started = true;
    pf->start_x_m = r->x;
    pf->start_y_m = r->y;
    update_tails(pf);
    if (pf->cfg.controller == BOTLAB_PATH_TURN_THEN_DRIVE) {
        const float a = bearing_error(r, pf->path[0].x_m, pf->path[0].y_m);
        pf->phase = fabsf(a) > pf->cfg.align_tolerance_rad ? BOTLAB_PATH_PHASE_ROTATE : BOTLAB_PATH_PHASE_DRIVE;
    }
}

/* The accepted estimate as the step sees it; the first one is the start P_s. */
static robot_t accept_estimate(botlab_path_follower_t *pf, const botlab_pose_t *estimate)
{
    robot_t r;
    r.x = pf->last_x_m = estimate->x_m;
    r.y = pf->last_y_m = estimate->y_m;
    r.th = estimate->heading_rad;
    r.cos_th = cosf(r.th);
    r.sin_th = sinf(r.th);
    if (!pf->started) start(pf, &r);
    return r;
}

/* L of pure pursuit (from the previous speed), or the track lookahead. */
static float lookahead_of(const botlab_path_follower_t *pf)
{
    const botlab_path_follower_config_t *cfg = &pf->cfg;
    return cfg->controller == BOTLAB_PATH_PURE_PURSUIT
               ? botlab_clampf(cfg->lookahead_time_s * fabsf(pf->v_m_s), cfg->min_lookahead_m, cfg->max_lookahead_m)
               : cfg->track_lookahead_m;
}

/* While following, the target moves on and the goal is checked; the
 * projection on the current segment either way. */
static projection_t locate(botlab_path_follower_t *pf, const robot_t *r, float lookahead_m, segment_t *seg)
{
    projection_t proj;
    if (pf->status == BOTLAB_PATH_FOLLOWING) {
        proj = pass_waypoints(pf, r, lookahead_m, seg);
        check_goal(pf, r);
        return proj;
    }
    *seg = segment(pf, pf->index);
    return project(seg, r->x, r->y);
}

/* The law of this step: the stop after REACHED, the turn to the goal's
 * heading, or the controller's. */
static command_t choose_command(botlab_path_follower_t *pf, const robot_t *r, const segment_t *seg,
                                const projection_t *proj, float lookahead_m, float dt_s)
{
    command_t c = {0.0f, 0.0f, 0.0f, 0.0f, false, false};
    if (pf->status == BOTLAB_PATH_REACHED) {
        /* targets 0: the stop, ramped */
        c.cx = seg->bx;
        c.cy = seg->by;
    } else if (pf->phase == BOTLAB_PATH_PHASE_GOAL_HEADING) {
        const botlab_waypoint_t *goal = &pf->path[pf->n_waypoints - 1u];
        c.rotating = true;
        c.w = rotate_rate(&pf->cfg, botlab_wrap_angle(goal->heading_rad - r->th), dt_s);
        c.cx = goal->x_m;
        c.cy = goal->y_m;
    } else if (pf->cfg.controller == BOTLAB_PATH_TURN_THEN_DRIVE) {
        c = turn_then_drive(pf, r, seg, proj, dt_s);
    } else {
        c = pure_pursuit(pf, r, proj, lookahead_m, dt_s);
    }
    return c;
}

static void write_output(const botlab_path_follower_t *pf, const projection_t *proj, float lookahead_m,
                         const command_t *c, botlab_path_follower_output_t *out)
{
    out->v_m_s = pf->v_m_s;
    out->w_rad_s = pf->w_rad_s;
    out->status = pf->status;
    out->target_index = pf->index;
    out->cross_track_m = proj->cross_m;
    out->remaining_m = proj->to_end_m + pf->tail_m;
    out->lookahead_m = lookahead_m;
    out->carrot_x_m = c->cx;
    out->carrot_y_m = c->cy;
    out->rotating = c->rotating;
}

botlab_status_t botlab_path_follower_step(botlab_path_follower_t *pf, const botlab_pose_t *estimate,
                                          float dt_s, botlab_path_follower_output_t *out)
{
    const botlab_path_follower_config_t *cfg;
    botlab_status_t st;
    robot_t r;
    float lookahead_m;
    segment_t seg;
    projection_t proj;
    command_t c;

    if (pf == NULL || estimate == NULL || out == NULL || pf->path == NULL) return BOTLAB_ERR_NULL;
    cfg = &pf->cfg;
    if (!botlab_isfinite(dt_s) || dt_s <= 0.0f) {
        zero_output(pf, out);
        return BOTLAB_ERR_PERIOD;
    }
    if (pf->status == BOTLAB_PATH_ABORTED) {
        zero_output(pf, out);
        return BOTLAB_OK;
    }
    st = check_estimate(pf, estimate);
    if (st != BOTLAB_OK) return abort_run(pf, st, out);
    r = accept_estimate(pf, estimate);
    lookahead_m = lookahead_of(pf);
    proj = locate(pf, &r, lookahead_m, &seg);
    c = choose_command(pf, &r, &seg, &proj, lookahead_m, dt_s);

    /* Finite but huge coordinates (a waypoint near FLT_MAX) overflow a
     * segment's vector to inf and its projection to 0 * inf = NaN: as
     * unusable as a NaN estimate. */
    if (!botlab_isfinite(c.v) || !botlab_isfinite(c.w)) return abort_run(pf, BOTLAB_ERR_NONFINITE, out);

    pf->v_m_s = maxf(0.0f, ramp(pf->v_m_s, c.v, cfg->max_accel_m_s2, dt_s));
    pf->w_rad_s = c.w_ramped ? c.w : ramp(pf->w_rad_s, c.w, cfg->max_angular_accel_rad_s2, dt_s);
    write_output(pf, &proj, lookahead_m, &c, out);
    return BOTLAB_OK;
}

/* ---- presets (values and reasons: docs/path_follower.md) -------------- */

/* The report's fast limits and what goes with them; the slow ones are the
 * table's defaults. */
#define PF_FAST_MAX_SPEED_M_S 0.8f
#define PF_FAST_MAX_TURN_RATE_RAD_S BOTLAB_PI_F
#define PF_FAST_MAX_ACCEL_M_S2 1.0f
#define PF_FAST_MAX_ANGULAR_ACCEL_RAD_S2 12.0f
#define PF_FAST_MAX_LOOKAHEAD_M 0.3f
#define PF_FAST_REGULATED_MIN_RADIUS_M 0.5f
#define PF_FAST_APPROACH_DISTANCE_M 0.5f

botlab_path_follower_config_t botlab_path_follower_preset(botlab_path_controller_t controller,
                                                          botlab_path_speed_t speed)
{
    botlab_path_follower_config_t c = botlab_path_follower_default_config();
    if ((unsigned)controller >= (unsigned)BOTLAB_PATH_CONTROLLER_COUNT ||
        (unsigned)speed >= (unsigned)BOTLAB_PATH_SPEED_COUNT) {
        const botlab_path_follower_config_t refused = {.controller = BOTLAB_PATH_CONTROLLER_COUNT};
        return refused;
    }
    c.controller = controller;
    if (speed == BOTLAB_PATH_SPEED_FAST) {
        c.max_speed_m_s = PF_FAST_MAX_SPEED_M_S;
        c.max_turn_rate_rad_s = PF_FAST_MAX_TURN_RATE_RAD_S;
        c.max_accel_m_s2 = PF_FAST_MAX_ACCEL_M_S2;
        c.max_angular_accel_rad_s2 = PF_FAST_MAX_ANGULAR_ACCEL_RAD_S2;
        c.max_lookahead_m = PF_FAST_MAX_LOOKAHEAD_M;
        c.regulated_min_radius_m = PF_FAST_REGULATED_MIN_RADIUS_M;
        c.approach_distance_m = PF_FAST_APPROACH_DISTANCE_M;
    }
    return c;
}
