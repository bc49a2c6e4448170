#include "botlab/path_follower.h"
#include "validate.h"

#include <math.h>
#include <stddef.h>

#define PF_PI_F 3.14159265358979f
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

static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }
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
    return prev + clampf(target - prev, -rate * dt_s, rate * dt_s);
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
        p.t = clampf(p.t_raw, 0.0f, 1.0f);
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
    if (in.len2 < BOTLAB_PATH_MIN_SPACING_M * BOTLAB_PATH_MIN_SPACING_M) return PF_PI_F;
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

/* lo < value (or lo <= value when closed) and value <= hi. */
static botlab_status_t check(float value, float lo, bool lo_closed, float hi, botlab_status_t st,
                             const char *name, const char **field)
{
    if (!isfinite(value)) return botlab_fail(BOTLAB_ERR_NONFINITE, name, field);
    if (lo_closed ? value < lo : value <= lo) return botlab_fail(st, name, field);
    if (value > hi) return botlab_fail(st, name, field);
    return BOTLAB_OK;
}

#define CHECK(expr)                           \
    do {                                      \
        const botlab_status_t st_ = (expr);   \
        if (st_ != BOTLAB_OK) return st_;     \
    } while (0)

botlab_status_t botlab_path_follower_validate(const botlab_path_follower_config_t *cfg,
                                              const char **field)
{
    const float big = 3.4e38f;
    if (field != NULL) *field = NULL;
    if (cfg == NULL) return BOTLAB_ERR_NULL;
    switch (cfg->controller) {
    case BOTLAB_PATH_TURN_THEN_DRIVE:
    case BOTLAB_PATH_PURE_PURSUIT:
        break;
    default:
        return botlab_fail(BOTLAB_ERR_MODE, "controller", field);
    }
    CHECK(check(cfg->max_speed_m_s, 0.0f, false, big, BOTLAB_ERR_LIMITS, "max_speed_m_s", field));
    CHECK(check(cfg->max_turn_rate_rad_s, 0.0f, false, big, BOTLAB_ERR_LIMITS, "max_turn_rate_rad_s", field));
    CHECK(check(cfg->max_accel_m_s2, 0.0f, true, big, BOTLAB_ERR_LIMITS, "max_accel_m_s2", field));
    CHECK(check(cfg->max_angular_accel_rad_s2, 0.0f, true, big, BOTLAB_ERR_LIMITS,
                "max_angular_accel_rad_s2", field));
    CHECK(check(cfg->waypoint_tolerance_m, 0.0f, false, big, BOTLAB_ERR_RANGE, "waypoint_tolerance_m", field));
    CHECK(check(cfg->goal_tolerance_m, 0.0f, false, big, BOTLAB_ERR_RANGE, "goal_tolerance_m", field));
    CHECK(check(cfg->goal_heading_tolerance_rad, 0.0f, false, PF_PI_F, BOTLAB_ERR_RANGE,
                "goal_heading_tolerance_rad", field));
    CHECK(check(cfg->max_pose_jump_m, 0.0f, false, big, BOTLAB_ERR_RANGE, "max_pose_jump_m", field));
    CHECK(check(cfg->forward_kp, 0.0f, false, big, BOTLAB_ERR_GAIN, "forward_kp", field));
    CHECK(check(cfg->turn_kp, 0.0f, false, big, BOTLAB_ERR_GAIN, "turn_kp", field));
    CHECK(check(cfg->rotate_to_heading_threshold_rad, 0.0f, false, PF_PI_F, BOTLAB_ERR_RANGE,
                "rotate_to_heading_threshold_rad", field));
    /* align <= threshold: otherwise turn-then-drive could leave the rotation
     * and re-enter it on the same error, back and forth. */
    CHECK(check(cfg->align_tolerance_rad, 0.0f, false, cfg->rotate_to_heading_threshold_rad,
                BOTLAB_ERR_RANGE, "align_tolerance_rad", field));
    CHECK(check(cfg->track_lookahead_m, 0.0f, false, big, BOTLAB_ERR_RANGE, "track_lookahead_m", field));
    CHECK(check(cfg->lookahead_time_s, 0.0f, true, big, BOTLAB_ERR_RANGE, "lookahead_time_s", field));
    CHECK(check(cfg->min_lookahead_m, 0.0f, false, big, BOTLAB_ERR_RANGE, "min_lookahead_m", field));
    if (!isfinite(cfg->max_lookahead_m)) return botlab_fail(BOTLAB_ERR_NONFINITE, "max_lookahead_m", field);
    if (cfg->max_lookahead_m < cfg->min_lookahead_m) return botlab_fail(BOTLAB_ERR_LIMITS, "max_lookahead_m", field);
    CHECK(check(cfg->regulated_min_radius_m, 0.0f, true, big, BOTLAB_ERR_RANGE, "regulated_min_radius_m", field));
    CHECK(check(cfg->approach_distance_m, 0.0f, true, big, BOTLAB_ERR_RANGE, "approach_distance_m", field));
    CHECK(check(cfg->min_approach_speed_m_s, 0.0f, false, cfg->max_speed_m_s, BOTLAB_ERR_RANGE,
                "min_approach_speed_m_s", field));
    return BOTLAB_OK;
}

botlab_status_t botlab_path_follower_validate_path(const botlab_waypoint_t *path, uint32_t n,
                                                   uint32_t *bad_index)
{
    uint32_t k;
    if (bad_index != NULL) *bad_index = 0u;
    if (n < 1u) return BOTLAB_ERR_PATH;
    if (path == NULL) return BOTLAB_ERR_NULL;
    for (k = 0u; k < n; ++k) {
        const botlab_waypoint_t *w = &path[k];
        bool repeated = false;
        if (!isfinite(w->x_m) || !isfinite(w->y_m) || !isfinite(w->heading_rad)) {
            if (bad_index != NULL) *bad_index = k;
            return BOTLAB_ERR_PATH;
        }
        if (k > 0u) {
            /* Per axis first: the distance of two huge finite points can overflow. */
            const float dx = fabsf(w->x_m - path[k - 1u].x_m), dy = fabsf(w->y_m - path[k - 1u].y_m);
            repeated = dx < BOTLAB_PATH_MIN_SPACING_M && dy < BOTLAB_PATH_MIN_SPACING_M &&
                       dx * dx + dy * dy < BOTLAB_PATH_MIN_SPACING_M * BOTLAB_PATH_MIN_SPACING_M;
        }
        if (repeated) {
            if (bad_index != NULL) *bad_index = k;
            return BOTLAB_ERR_PATH;
        }
    }
    return BOTLAB_OK;
}

botlab_status_t botlab_path_follower_init(botlab_path_follower_t *pf,
                                          const botlab_path_follower_config_t *cfg,
                                          const botlab_waypoint_t *path, uint32_t n)
{
    if (pf == NULL || cfg == NULL) return BOTLAB_ERR_NULL;
    CHECK(botlab_path_follower_validate(cfg, NULL));
    CHECK(botlab_path_follower_validate_path(path, n, NULL));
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
        c.w = clampf(cfg->turn_kp * a_carrot, -cfg->max_turn_rate_rad_s, cfg->max_turn_rate_rad_s);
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
    c.w = ramp(pf->w_rad_s, clampf(c.v * kappa, -cfg->max_turn_rate_rad_s, cfg->max_turn_rate_rad_s),
               cfg->max_angular_accel_rad_s2, dt_s);
    if (fabsf(c.w) < fabsf(c.v * kappa)) c.v = fabsf(c.w) / abs_kappa;
    return c;
}

/* The jump and finiteness checks of the estimate (header, degenerate input). */
static botlab_status_t check_estimate(const botlab_path_follower_t *pf, const botlab_pose_t *p)
{
    const float jump = pf->cfg.max_pose_jump_m;
    if (!isfinite(p->x_m) || !isfinite(p->y_m) || !isfinite(p->heading_rad)) return BOTLAB_ERR_NONFINITE;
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

botlab_status_t botlab_path_follower_step(botlab_path_follower_t *pf, const botlab_pose_t *estimate,
                                          float dt_s, botlab_path_follower_output_t *out)
{
    const botlab_path_follower_config_t *cfg;
    botlab_status_t st;
    robot_t r;
    float lookahead_m;
    segment_t seg;
    projection_t proj;
    command_t c = {0.0f, 0.0f, 0.0f, 0.0f, false, false};

    if (pf == NULL || estimate == NULL || out == NULL || pf->path == NULL) return BOTLAB_ERR_NULL;
    cfg = &pf->cfg;
    if (!isfinite(dt_s) || dt_s <= 0.0f) {
        zero_output(pf, out);
        return BOTLAB_ERR_PERIOD;
    }
    if (pf->status == BOTLAB_PATH_ABORTED) {
        zero_output(pf, out);
        return BOTLAB_OK;
    }
    st = check_estimate(pf, estimate);
    if (st != BOTLAB_OK) return abort_run(pf, st, out);
    r.x = pf->last_x_m = estimate->x_m;
    r.y = pf->last_y_m = estimate->y_m;
    r.th = estimate->heading_rad;
    r.cos_th = cosf(r.th);
    r.sin_th = sinf(r.th);
    if (!pf->started) start(pf, &r);

    lookahead_m = cfg->controller == BOTLAB_PATH_PURE_PURSUIT
                      ? clampf(cfg->lookahead_time_s * fabsf(pf->v_m_s), cfg->min_lookahead_m, cfg->max_lookahead_m)
                      : cfg->track_lookahead_m;
    if (pf->status == BOTLAB_PATH_FOLLOWING) {
        proj = pass_waypoints(pf, &r, lookahead_m, &seg);
        check_goal(pf, &r);
    } else {
        seg = segment(pf, pf->index);
        proj = project(&seg, r.x, r.y);
    }

    if (pf->status == BOTLAB_PATH_REACHED) {
        /* targets 0: the stop, ramped */
        c.cx = seg.bx;
        c.cy = seg.by;
    } else if (pf->phase == BOTLAB_PATH_PHASE_GOAL_HEADING) {
        const botlab_waypoint_t *goal = &pf->path[pf->n_waypoints - 1u];
        c.rotating = true;
        c.w = rotate_rate(cfg, botlab_wrap_angle(goal->heading_rad - r.th), dt_s);
        c.cx = goal->x_m;
        c.cy = goal->y_m;
    } else if (cfg->controller == BOTLAB_PATH_TURN_THEN_DRIVE) {
        c = turn_then_drive(pf, &r, &seg, &proj, dt_s);
    } else {
        c = pure_pursuit(pf, &r, &proj, lookahead_m, dt_s);
    }

    /* Finite but huge coordinates (a waypoint near FLT_MAX) overflow a
     * segment's vector to inf and its projection to 0 * inf = NaN: as
     * unusable as a NaN estimate. */
    if (!isfinite(c.v) || !isfinite(c.w)) return abort_run(pf, BOTLAB_ERR_NONFINITE, out);

    pf->v_m_s = maxf(0.0f, ramp(pf->v_m_s, c.v, cfg->max_accel_m_s2, dt_s));
    pf->w_rad_s = c.w_ramped ? c.w : ramp(pf->w_rad_s, c.w, cfg->max_angular_accel_rad_s2, dt_s);

    out->v_m_s = pf->v_m_s;
    out->w_rad_s = pf->w_rad_s;
    out->status = pf->status;
    out->target_index = pf->index;
    out->cross_track_m = proj.cross_m;
    out->remaining_m = proj.to_end_m + pf->tail_m;
    out->lookahead_m = lookahead_m;
    out->carrot_x_m = c.cx;
    out->carrot_y_m = c.cy;
    out->rotating = c.rotating;
    return BOTLAB_OK;
}

/* ---- presets (values and reasons: docs/path_follower.md) -------------- */

botlab_path_follower_config_t botlab_path_follower_preset(botlab_path_controller_t controller,
                                                          botlab_path_speed_t speed)
{
    botlab_path_follower_config_t c = {0};
    if ((controller != BOTLAB_PATH_TURN_THEN_DRIVE && controller != BOTLAB_PATH_PURE_PURSUIT) ||
        (speed != BOTLAB_PATH_SPEED_SLOW && speed != BOTLAB_PATH_SPEED_FAST)) {
        c.controller = BOTLAB_PATH_CONTROLLER_COUNT;
        return c;
    }
    c.controller = controller;
    /* common: the report's gains, MBot-like tolerances (radii, not boxes) */
    c.waypoint_tolerance_m = 0.05f;
    c.goal_tolerance_m = 0.025f;
    c.use_goal_heading = false;
    c.goal_heading_tolerance_rad = 0.05f;
    c.max_pose_jump_m = 0.1f;
    c.forward_kp = 1.2f;
    c.turn_kp = 3.0f;
    c.align_tolerance_rad = 0.05f;
    c.rotate_to_heading_threshold_rad = 0.785f;
    c.track_lookahead_m = 0.25f;
    c.lookahead_time_s = 1.5f;
    c.min_lookahead_m = 0.15f;
    c.min_approach_speed_m_s = 0.05f;
    if (speed == BOTLAB_PATH_SPEED_SLOW) {
        c.max_speed_m_s = 0.2f;
        c.max_turn_rate_rad_s = 0.25f * PF_PI_F;
        c.max_accel_m_s2 = 0.5f;
        c.max_angular_accel_rad_s2 = 4.0f;
        c.max_lookahead_m = 0.2f;
        c.regulated_min_radius_m = 0.25f;
        c.approach_distance_m = 0.2f;
    } else {
        c.max_speed_m_s = 0.8f;
        c.max_turn_rate_rad_s = PF_PI_F;
        c.max_accel_m_s2 = 1.0f;
        c.max_angular_accel_rad_s2 = 12.0f;
        c.max_lookahead_m = 0.3f;
        c.regulated_min_radius_m = 0.5f;
        c.approach_distance_m = 0.5f;
    }
    return c;
}
