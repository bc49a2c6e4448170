// Tests of the path follower (core/include/botlab/path_follower.h).
//
// The closed-loop cases drive a kinematic unicycle integrated here at 50 Hz
// (Euler, in double):  x += v cos(th) dt,  y += v sin(th) dt,  th += w dt,
// so every expected value follows from the header's laws and plane geometry.
// Unless a test says otherwise the config is the slow preset: v <= 0.2 m/s,
// w <= pi/4 rad/s, 0.5 m/s^2, 4 rad/s^2, waypoint radius 0.05 m, goal radius
// 0.025 m, align tolerance 0.05 rad, rotate threshold 0.785 rad.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "botlab/path_follower.h"
#include "botlab_test.hpp"

namespace {

using botlab_test::kInf;
using botlab_test::kNaN;
using botlab_test::kPi;
constexpr float kDt = 0.02f;

botlab_test::Refusal refuse(const botlab_path_follower_config_t &cfg)
{
    return botlab_test::refusal(botlab_path_follower_validate, cfg);
}

// The status and refused path of validate_path.
botlab_test::Refusal refuse_path(const botlab_waypoint_t *path, uint32_t n)
{
    botlab_field_path_t where{};
    where.path[0] = '?';
    where.path[1] = '\0';
    const botlab_status_t status = botlab_path_follower_validate_path(path, n, &where);
    return {status, where.path};
}

botlab_path_follower_config_t slow(botlab_path_controller_t c)
{
    return botlab_path_follower_preset(c, BOTLAB_PATH_SPEED_SLOW);
}

botlab_pose_t pose(double x, double y, double th)
{
    return botlab_pose_t{static_cast<float>(x), static_cast<float>(y),
                         static_cast<float>(std::remainder(th, 2.0 * kPi)), static_cast<float>(th)};
}

struct Sample {
    double t, x, y, th;  // pose the step saw
    botlab_path_follower_output_t out;
    botlab_status_t st;
};

// Optional plant between the command and the unicycle: curvature-preserving
// wheel saturation (as the drive does) and a first-order lag.
struct Plant {
    double wheel_max_m_s = 0.0;  // 0 = none
    double wheel_base_m = 0.15;
    double tau_s = 0.0;          // 0 = the command acts at once
};

struct Trace {
    std::vector<Sample> samples;
    botlab_path_status_t status = BOTLAB_PATH_FOLLOWING;
    double x = 0, y = 0, th = 0;  // final pose after the robot has stopped
    double reached_t = -1.0;      // time of the first REACHED step
};

// Steps until REACHED and standing still (or max_s), from (x0, y0, th0).
Trace drive(const botlab_path_follower_config_t &cfg, const std::vector<botlab_waypoint_t> &path,
          double x0, double y0, double th0, double max_s = 120.0, Plant plant = {})
{
    botlab_path_follower_t pf{};
    Trace run;
    EXPECT_EQ(botlab_path_follower_init(&pf, &cfg, path.data(), static_cast<uint32_t>(path.size())),
              BOTLAB_OK);
    double x = x0, y = y0, th = th0, v = 0.0, w = 0.0;
    const int n = static_cast<int>(max_s / kDt);
    for (int k = 0; k < n; ++k) {
        const botlab_pose_t est = pose(x, y, th);
        botlab_path_follower_output_t out{};
        const botlab_status_t st = botlab_path_follower_step(&pf, &est, kDt, &out);
        run.samples.push_back({k * kDt, x, y, th, out, st});
        if (out.status == BOTLAB_PATH_REACHED && run.reached_t < 0) run.reached_t = k * kDt;
        if (out.status != BOTLAB_PATH_FOLLOWING && out.v_m_s == 0.0f && out.w_rad_s == 0.0f &&
            std::fabs(v) < 1e-6 && std::fabs(w) < 1e-6) {
            break;
        }
        double vc = out.v_m_s, wc = out.w_rad_s;
        if (plant.wheel_max_m_s > 0.0) {
            const double m = std::max(std::fabs(vc - wc * plant.wheel_base_m / 2),
                                      std::fabs(vc + wc * plant.wheel_base_m / 2));
            if (m > plant.wheel_max_m_s) {
                vc *= plant.wheel_max_m_s / m;
                wc *= plant.wheel_max_m_s / m;
            }
        }
        if (plant.tau_s > 0.0) {
            const double a = 1.0 - std::exp(-kDt / plant.tau_s);
            v += a * (vc - v);
            w += a * (wc - w);
        } else {
            v = vc;
            w = wc;
        }
        x += v * std::cos(th) * kDt;
        y += v * std::sin(th) * kDt;
        th += w * kDt;
    }
    run.status = botlab_path_follower_status(&pf);
    run.x = x;
    run.y = y;
    run.th = th;
    return run;
}

// Distance of (x, y) to the polyline through pts.
double distance_to_polyline(double x, double y, const std::vector<std::pair<double, double>> &pts)
{
    double best = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
        const double ax = pts[i].first, ay = pts[i].second;
        const double dx = pts[i + 1].first - ax, dy = pts[i + 1].second - ay;
        double t = ((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy);
        t = std::min(1.0, std::max(0.0, t));
        best = std::min(best, std::hypot(ax + t * dx - x, ay + t * dy - y));
    }
    return best;
}

double max_cross_track(const Trace &run, const std::vector<std::pair<double, double>> &pts)
{
    double worst = 0.0;
    for (const Sample &s : run.samples) worst = std::max(worst, distance_to_polyline(s.x, s.y, pts));
    return std::max(worst, distance_to_polyline(run.x, run.y, pts));
}

// The ramp of the header, on every step: |dv| <= a dt, |dw| <= alpha dt.
void expect_rate_limited(const Trace &run, const botlab_path_follower_config_t &cfg)
{
    float v = 0.0f, w = 0.0f;
    for (const Sample &s : run.samples) {
        EXPECT_LE(std::fabs(s.out.v_m_s - v), cfg.max_accel_m_s2 * kDt + 1e-6f) << "t=" << s.t;
        EXPECT_LE(std::fabs(s.out.w_rad_s - w), cfg.max_angular_accel_rad_s2 * kDt + 1e-6f) << "t=" << s.t;
        EXPECT_GE(s.out.v_m_s, 0.0f) << "never reverses, t=" << s.t;
        EXPECT_LE(s.out.v_m_s, cfg.max_speed_m_s + 1e-6f);
        EXPECT_LE(std::fabs(s.out.w_rad_s), cfg.max_turn_rate_rad_s + 1e-6f);
        v = s.out.v_m_s;
        w = s.out.w_rad_s;
    }
}

const botlab_path_controller_t kBoth[] = {BOTLAB_PATH_TURN_THEN_DRIVE, BOTLAB_PATH_PURE_PURSUIT};

// ---- presets ------------------------------------------------------------

TEST(PathFollowerPreset, ReportLimitsAndGains)
{
    for (botlab_path_controller_t c : kBoth) {
        const botlab_path_follower_config_t s = botlab_path_follower_preset(c, BOTLAB_PATH_SPEED_SLOW);
        const botlab_path_follower_config_t f = botlab_path_follower_preset(c, BOTLAB_PATH_SPEED_FAST);
        EXPECT_EQ(s.controller, c);
        EXPECT_EQ(f.controller, c);
        // The report's limits: slow 0.2 m/s and pi/4 rad/s, fast 0.8 m/s and pi rad/s.
        EXPECT_FLOAT_EQ(s.max_speed_m_s, 0.2f);
        EXPECT_FLOAT_EQ(s.max_turn_rate_rad_s, static_cast<float>(kPi / 4));
        EXPECT_FLOAT_EQ(f.max_speed_m_s, 0.8f);
        EXPECT_FLOAT_EQ(f.max_turn_rate_rad_s, static_cast<float>(kPi));
        // The report's motion-controller gains: forward Kp 1.2, turn Kp 3.0.
        EXPECT_FLOAT_EQ(s.forward_kp, 1.2f);
        EXPECT_FLOAT_EQ(s.turn_kp, 3.0f);
        EXPECT_FLOAT_EQ(f.forward_kp, 1.2f);
        EXPECT_FLOAT_EQ(f.turn_kp, 3.0f);
        // Nav2's rotate-to-heading threshold.
        EXPECT_FLOAT_EQ(f.rotate_to_heading_threshold_rad, 0.785f);
        EXPECT_EQ(refuse(s).status, BOTLAB_OK);
        EXPECT_EQ(refuse(s).path, "");
        EXPECT_EQ(refuse(f).status, BOTLAB_OK);
    }
}

// The table's defaults are the turn-then-drive slow preset, bit for bit.
TEST(PathFollowerPreset, DefaultIsTurnThenDriveSlow)
{
    const botlab_path_follower_config_t d = botlab_path_follower_default_config();
    const botlab_path_follower_config_t s = slow(BOTLAB_PATH_TURN_THEN_DRIVE);
#define PF_TEST_SAME_F(type, name, dflt, lo, hi, bounds, status, unit, ...) EXPECT_EQ(d.name, s.name) << #name;
#define PF_TEST_SAME_E(type, name, dflt, count, ...) EXPECT_EQ(d.name, s.name) << #name;
    BOTLAB_PATH_FOLLOWER_CONFIG_FIELDS(PF_TEST_SAME_F, PF_TEST_SAME_E, )
#undef PF_TEST_SAME_F
#undef PF_TEST_SAME_E
    EXPECT_EQ(refuse(d).status, BOTLAB_OK);
    // The header's pi is internal.h's (the float nearest pi), and the slow
    // turn-rate limit is its quarter.
    EXPECT_EQ(BOTLAB_PI_F, static_cast<float>(kPi));
    EXPECT_EQ(d.max_turn_rate_rad_s, 0.25f * static_cast<float>(kPi));
    // The rotate threshold is 0.785, not the float of pi/4 (0.785398).
    EXPECT_NE(d.rotate_to_heading_threshold_rad, static_cast<float>(kPi / 4));
}

TEST(PathFollowerPreset, UnknownIsInvalid)
{
    botlab_path_follower_config_t c =
        botlab_path_follower_preset(BOTLAB_PATH_CONTROLLER_COUNT, BOTLAB_PATH_SPEED_SLOW);
    EXPECT_EQ(refuse(c).status, BOTLAB_ERR_MODE);
    EXPECT_EQ(refuse(c).path, "controller");
    c = botlab_path_follower_preset(BOTLAB_PATH_PURE_PURSUIT, BOTLAB_PATH_SPEED_COUNT);
    EXPECT_EQ(refuse(c).status, BOTLAB_ERR_MODE);
}

// ---- config validation --------------------------------------------------

struct Bad {
    const char *field;
    std::function<void(botlab_path_follower_config_t &)> change;
    botlab_status_t status;
};

TEST(PathFollowerConfig, EachInvalidFieldIsNamed)
{
    using C = botlab_path_follower_config_t;
    const std::vector<Bad> cases = {
        {"controller", [](C &c) { c.controller = static_cast<botlab_path_controller_t>(7); }, BOTLAB_ERR_MODE},
        {"max_speed_m_s", [](C &c) { c.max_speed_m_s = 0.0f; }, BOTLAB_ERR_LIMITS},
        {"max_speed_m_s", [](C &c) { c.max_speed_m_s = -0.2f; }, BOTLAB_ERR_LIMITS},
        {"max_turn_rate_rad_s", [](C &c) { c.max_turn_rate_rad_s = 0.0f; }, BOTLAB_ERR_LIMITS},
        {"max_accel_m_s2", [](C &c) { c.max_accel_m_s2 = -1.0f; }, BOTLAB_ERR_LIMITS},
        {"max_angular_accel_rad_s2", [](C &c) { c.max_angular_accel_rad_s2 = -1.0f; }, BOTLAB_ERR_LIMITS},
        {"waypoint_tolerance_m", [](C &c) { c.waypoint_tolerance_m = 0.0f; }, BOTLAB_ERR_RANGE},
        {"goal_tolerance_m", [](C &c) { c.goal_tolerance_m = -0.01f; }, BOTLAB_ERR_RANGE},
        {"goal_heading_tolerance_rad", [](C &c) { c.goal_heading_tolerance_rad = 0.0f; }, BOTLAB_ERR_RANGE},
        {"goal_heading_tolerance_rad", [](C &c) { c.goal_heading_tolerance_rad = 4.0f; }, BOTLAB_ERR_RANGE},
        {"max_pose_jump_m", [](C &c) { c.max_pose_jump_m = 0.0f; }, BOTLAB_ERR_RANGE},
        {"forward_kp", [](C &c) { c.forward_kp = 0.0f; }, BOTLAB_ERR_GAIN},
        {"turn_kp", [](C &c) { c.turn_kp = -3.0f; }, BOTLAB_ERR_GAIN},
        {"rotate_to_heading_threshold_rad", [](C &c) { c.rotate_to_heading_threshold_rad = 0.0f; }, BOTLAB_ERR_RANGE},
        {"rotate_to_heading_threshold_rad", [](C &c) { c.rotate_to_heading_threshold_rad = 3.5f; }, BOTLAB_ERR_RANGE},
        {"align_tolerance_rad", [](C &c) { c.align_tolerance_rad = 0.0f; }, BOTLAB_ERR_RANGE},
        // Above the rotate threshold the rotation could end and restart on one error.
        {"align_tolerance_rad", [](C &c) { c.align_tolerance_rad = 0.9f; }, BOTLAB_ERR_RANGE},
        {"track_lookahead_m", [](C &c) { c.track_lookahead_m = 0.0f; }, BOTLAB_ERR_RANGE},
        {"lookahead_time_s", [](C &c) { c.lookahead_time_s = -1.0f; }, BOTLAB_ERR_RANGE},
        {"min_lookahead_m", [](C &c) { c.min_lookahead_m = 0.0f; }, BOTLAB_ERR_RANGE},
        {"max_lookahead_m", [](C &c) { c.max_lookahead_m = 0.1f; }, BOTLAB_ERR_LIMITS},  // < min 0.15
        {"regulated_min_radius_m", [](C &c) { c.regulated_min_radius_m = -0.5f; }, BOTLAB_ERR_RANGE},
        {"approach_distance_m", [](C &c) { c.approach_distance_m = -0.5f; }, BOTLAB_ERR_RANGE},
        {"min_approach_speed_m_s", [](C &c) { c.min_approach_speed_m_s = 0.0f; }, BOTLAB_ERR_RANGE},
        {"min_approach_speed_m_s", [](C &c) { c.min_approach_speed_m_s = 0.3f; }, BOTLAB_ERR_RANGE},  // > 0.2
    };
    const std::vector<botlab_waypoint_t> path = {{1.0f, 0.0f, 0.0f}};
    for (const Bad &b : cases) {
        botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_PURE_PURSUIT);
        b.change(cfg);
        EXPECT_EQ(refuse(cfg).status, b.status) << b.field;
        EXPECT_EQ(refuse(cfg).path, b.field);
        botlab_path_follower_t pf{};
        EXPECT_EQ(botlab_path_follower_init(&pf, &cfg, path.data(), 1), b.status) << b.field;
    }
}

TEST(PathFollowerConfig, ZeroAccelerationMeansUnlimited)
{
    botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_PURE_PURSUIT);
    cfg.max_accel_m_s2 = 0.0f;
    cfg.max_angular_accel_rad_s2 = 0.0f;
    cfg.regulated_min_radius_m = 0.0f;
    cfg.approach_distance_m = 0.0f;
    EXPECT_EQ(botlab_path_follower_validate(&cfg, nullptr), BOTLAB_OK);
    const std::vector<botlab_waypoint_t> path = {{2.0f, 0.0f, 0.0f}};
    botlab_path_follower_t pf{};
    ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, path.data(), 1), BOTLAB_OK);
    const botlab_pose_t p = pose(0, 0, 0);
    botlab_path_follower_output_t out{};
    ASSERT_EQ(botlab_path_follower_step(&pf, &p, kDt, &out), BOTLAB_OK);
    EXPECT_FLOAT_EQ(out.v_m_s, 0.2f);  // no ramp: the full 0.2 m/s on the first step
}

TEST(PathFollowerConfig, NonFiniteFieldsAreNamed)
{
    using C = botlab_path_follower_config_t;
    const std::vector<std::pair<const char *, float C::*>> fields = {
        {"max_speed_m_s", &C::max_speed_m_s},
        {"max_turn_rate_rad_s", &C::max_turn_rate_rad_s},
        {"max_accel_m_s2", &C::max_accel_m_s2},
        {"max_angular_accel_rad_s2", &C::max_angular_accel_rad_s2},
        {"waypoint_tolerance_m", &C::waypoint_tolerance_m},
        {"goal_tolerance_m", &C::goal_tolerance_m},
        {"goal_heading_tolerance_rad", &C::goal_heading_tolerance_rad},
        {"max_pose_jump_m", &C::max_pose_jump_m},
        {"forward_kp", &C::forward_kp},
        {"turn_kp", &C::turn_kp},
        {"align_tolerance_rad", &C::align_tolerance_rad},
        {"rotate_to_heading_threshold_rad", &C::rotate_to_heading_threshold_rad},
        {"track_lookahead_m", &C::track_lookahead_m},
        {"lookahead_time_s", &C::lookahead_time_s},
        {"min_lookahead_m", &C::min_lookahead_m},
        {"max_lookahead_m", &C::max_lookahead_m},
        {"regulated_min_radius_m", &C::regulated_min_radius_m},
        {"approach_distance_m", &C::approach_distance_m},
        {"min_approach_speed_m_s", &C::min_approach_speed_m_s},
    };
    for (const auto &f : fields) {
        for (float bad : {kNaN, kInf}) {
            botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_TURN_THEN_DRIVE);
            cfg.*(f.second) = bad;
            EXPECT_EQ(refuse(cfg).status, BOTLAB_ERR_NONFINITE) << f.first;
            EXPECT_EQ(refuse(cfg).path, f.first);
        }
    }
    EXPECT_EQ(botlab_path_follower_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
}

// ---- path validation ----------------------------------------------------

TEST(PathFollowerPath, RefusesEmptyRepeatedAndNonFinite)
{
    const botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_TURN_THEN_DRIVE);
    botlab_path_follower_t pf{};
    const botlab_waypoint_t one[] = {{1.0f, 0.0f, 0.0f}};
    // Fewer than one waypoint.
    EXPECT_EQ(refuse_path(one, 0).status, BOTLAB_ERR_PATH);
    EXPECT_EQ(refuse_path(one, 0).path, "path");
    EXPECT_EQ(botlab_path_follower_init(&pf, &cfg, one, 0), BOTLAB_ERR_PATH);
    EXPECT_EQ(refuse_path(nullptr, 0).status, BOTLAB_ERR_PATH);  // empty either way
    EXPECT_EQ(botlab_path_follower_init(&pf, &cfg, nullptr, 0), BOTLAB_ERR_PATH);
    EXPECT_EQ(refuse_path(nullptr, 1).status, BOTLAB_ERR_NULL);
    EXPECT_EQ(refuse_path(nullptr, 1).path, "path");
    EXPECT_EQ(botlab_path_follower_init(&pf, &cfg, nullptr, 1), BOTLAB_ERR_NULL);
    // A repeated waypoint: identical, and closer than BOTLAB_PATH_MIN_SPACING_M (1e-4 m).
    const botlab_waypoint_t same[] = {{1.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 0.0f}, {1.0f, 1.0f, 0.0f}};
    EXPECT_EQ(refuse_path(same, 3).status, BOTLAB_ERR_PATH);
    EXPECT_EQ(refuse_path(same, 3).path, "path[2]");
    EXPECT_EQ(botlab_path_follower_init(&pf, &cfg, same, 3), BOTLAB_ERR_PATH);
    const botlab_waypoint_t close[] = {{1.0f, 0.0f, 0.0f}, {1.00005f, 0.00005f, 0.0f}};  // 7.1e-5 m apart
    EXPECT_EQ(refuse_path(close, 2).status, BOTLAB_ERR_PATH);
    EXPECT_EQ(refuse_path(close, 2).path, "path[1]");
    const botlab_waypoint_t apart[] = {{1.0f, 0.0f, 0.0f}, {1.0002f, 0.0f, 0.0f}};  // 2e-4 m apart
    EXPECT_EQ(refuse_path(apart, 2).status, BOTLAB_OK);
    EXPECT_EQ(refuse_path(apart, 2).path, "");
    // A waypoint visited twice, not consecutively, is a loop, not a repeat.
    const botlab_waypoint_t loop[] = {{1.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 0.0f}, {1.0f, 0.0f, 0.0f}};
    EXPECT_EQ(refuse_path(loop, 3).status, BOTLAB_OK);
    // Non-finite x, y or heading, named with the index.
    const char *const names[3] = {"path[1].x_m", "path[1].y_m", "path[1].heading_rad"};
    for (int field = 0; field < 3; ++field) {
        for (float value : {kNaN, kInf, -kInf}) {
            botlab_waypoint_t p[] = {{1.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 0.0f}};
            (field == 0 ? p[1].x_m : field == 1 ? p[1].y_m : p[1].heading_rad) = value;
            EXPECT_EQ(refuse_path(p, 2).status, BOTLAB_ERR_PATH);
            EXPECT_EQ(refuse_path(p, 2).path, names[field]);
            EXPECT_EQ(botlab_path_follower_init(&pf, &cfg, p, 2), BOTLAB_ERR_PATH);
        }
    }
    // Two huge finite points far apart: their distance overflows, yet they are no repeat.
    const botlab_waypoint_t huge[] = {{-3e38f, 0.0f, 0.0f}, {3e38f, 0.0f, 0.0f}};
    EXPECT_EQ(refuse_path(huge, 2).status, BOTLAB_OK);
    // An index of several digits.
    std::vector<botlab_waypoint_t> line;
    for (int k = 0; k < 12; ++k) line.push_back({static_cast<float>(k), 0.0f, 0.0f});
    line[11].y_m = kNaN;
    EXPECT_EQ(refuse_path(line.data(), 12).path, "path[11].y_m");
    EXPECT_EQ(botlab_path_follower_init(nullptr, &cfg, one, 1), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_path_follower_init(&pf, nullptr, one, 1), BOTLAB_ERR_NULL);
}

// ---- straight line ------------------------------------------------------

TEST(PathFollowerStraight, ReachesGoalOnTheLine)
{
    // Goal 1 m ahead.  w stays exactly 0 (the carrot is dead ahead: alpha = 0),
    // so y = 0 and the cross-track error is 0 on every step.
    for (botlab_path_controller_t c : kBoth) {
        const botlab_path_follower_config_t cfg = slow(c);
        const Trace run = drive(cfg, {{1.0f, 0.0f, 0.0f}}, 0, 0, 0);
        ASSERT_EQ(run.status, BOTLAB_PATH_REACHED) << c;
        // First step: v ramps from 0 by a dt = 0.5 * 0.02 = 0.01 m/s.
        EXPECT_FLOAT_EQ(run.samples.front().out.v_m_s, 0.01f);
        for (const Sample &s : run.samples) {
            EXPECT_EQ(s.out.w_rad_s, 0.0f);
            EXPECT_EQ(s.y, 0.0);
            EXPECT_EQ(s.out.cross_track_m, 0.0f);
            EXPECT_EQ(s.out.target_index, 0u);
        }
        // Stops inside the goal circle: REACHED at s <= 0.025 m, then the stop
        // ramp from v <= 0.05 m/s adds at most v^2 / (2a) + v dt = 0.0035 m.
        EXPECT_LT(std::fabs(run.x - 1.0), cfg.goal_tolerance_m);
        EXPECT_GT(run.x, 1.0 - cfg.goal_tolerance_m);
        // No faster than the limits allow: the 0.975 m to the goal circle at
        // 0.2 m/s, plus v / (2a) = 0.2 s lost accelerating:
        // T >= 0.975 / 0.2 + 0.2 / (2 * 0.5) = 5.075 s (decelerating adds more).
        EXPECT_GE(run.reached_t, 5.075 - kDt);
        expect_rate_limited(run, cfg);
    }
}

TEST(PathFollowerStraight, TurnThenDriveTimeFollowsItsLaw)
{
    // v = min(0.2, 1.2 s, sqrt(2 a s)) with s the distance left (sqrt(s) >= 1.2 s
    // for s <= 0.69, so the P law rules the end).  Phases:
    //   accelerate 0 -> 0.2 m/s at 0.5 m/s^2: 0.4 s, 0.04 m;
    //   cruise until 1.2 s = 0.2, s = 1/6 m: (1 - 0.04 - 1/6) / 0.2 = 3.967 s;
    //   s' = -1.2 s from 1/6 m to 0.025 m: ln(6.667) / 1.2 = 1.581 s.
    // Total 5.948 s (the Euler steps make the exponential 0.02 s shorter).
    const Trace run = drive(slow(BOTLAB_PATH_TURN_THEN_DRIVE), {{1.0f, 0.0f, 0.0f}}, 0, 0, 0);
    EXPECT_NEAR(run.reached_t, 5.948, 0.06);
}

TEST(PathFollowerStraight, PursuitApproachSlowsDownAsTheFormulaSays)
{
    // Within approach_distance (0.2 m) of the goal:
    //   v = min(0.2, max(0.05, 0.2 s / 0.2), brake(0.5, s))
    //   brake(a, s) = sqrt((a dt / 2)^2 + 2 a s) - a dt / 2
    // (no curvature on the line, and the ramp does not bind: the law asks for a
    // deceleration of (0.2 / 0.2) v <= 0.2 m/s^2 < 0.5 m/s^2).
    const botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_PURE_PURSUIT);
    const Trace run = drive(cfg, {{1.0f, 0.0f, 0.0f}}, 0, 0, 0);
    int checked = 0;
    for (const Sample &s : run.samples) {
        const double left = 1.0 - s.x;
        if (s.out.status != BOTLAB_PATH_FOLLOWING || left >= 0.2) continue;
        const double h = 0.5 * 0.5 * kDt;
        const double brake = std::sqrt(h * h + 2 * 0.5 * left) - h;
        const double expected = std::min({0.2, std::max(0.05, 0.2 * left / 0.2), brake});
        EXPECT_NEAR(s.out.v_m_s, expected, 1e-5) << "s=" << left;
        EXPECT_LT(s.out.v_m_s, cfg.max_speed_m_s);
        EXPECT_NEAR(s.out.remaining_m, left, 1e-6);
        ++checked;
    }
    // From 0.2 m the exponential s' = -s takes ln(0.2 / 0.05) = 1.39 s to
    // 0.05 m, then 0.025 m at 0.05 m/s takes 0.5 s: about 94 steps.
    EXPECT_GT(checked, 80);
    // And the whole run: 0.4 s accelerating (0.04 m), cruise (1 - 0.04 - 0.2) / 0.2
    // = 3.8 s, then 1.39 + 0.5 s: 6.09 s.
    EXPECT_NEAR(run.reached_t, 6.09, 0.06);
}

TEST(PathFollowerStraight, CollinearWaypointIsNoStop)
{
    // Turn-then-drive stops only where the path turns: at (0.5, 0) it keeps
    // v = min(0.2, 1.2 (0.5 + 0.5)) = 0.2 m/s and never rotates.
    const botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_TURN_THEN_DRIVE);
    const Trace run = drive(cfg, {{0.5f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f}}, 0, 0, 0);
    ASSERT_EQ(run.status, BOTLAB_PATH_REACHED);
    for (const Sample &s : run.samples) {
        EXPECT_FALSE(s.out.rotating);
        if (s.x > 0.3 && s.x < 0.7) {
            EXPECT_FLOAT_EQ(s.out.v_m_s, 0.2f) << s.x;
        }
    }
}

// ---- right angle --------------------------------------------------------

const std::vector<botlab_waypoint_t> kCorner = {{1.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 0.0f}};
const std::vector<std::pair<double, double>> kCornerLine = {{0, 0}, {1, 0}, {1, 1}};

TEST(PathFollowerRightAngle, TurnThenDriveRotatesInPlaceAtTheCorner)
{
    const botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_TURN_THEN_DRIVE);
    const Trace run = drive(cfg, kCorner, 0, 0, 0);
    ASSERT_EQ(run.status, BOTLAB_PATH_REACHED);
    // The rotation at the corner: the robot arrives within 0.05 m of (1, 0)
    // at v <= 1.2 * 0.05 = 0.06 m/s, so v reaches 0 within 0.06 / (a dt) =
    // 6 steps, and stays 0 while it turns.
    int rotating = 0, moving_while_rotating = 0;
    double w_max = 0.0, th_start = 0.0, th_end = 0.0;
    for (const Sample &s : run.samples) {
        if (!s.out.rotating || s.out.target_index != 1u) continue;
        if (rotating == 0) th_start = s.th;
        th_end = s.th;
        ++rotating;
        if (s.out.v_m_s != 0.0f) ++moving_while_rotating;
        w_max = std::max(w_max, static_cast<double>(s.out.w_rad_s));
    }
    EXPECT_GT(rotating, 50);  // pi/2 at <= pi/4 rad/s takes more than 2 s
    EXPECT_LE(moving_while_rotating, 6);
    // turn_kp * pi/2 = 4.7 rad/s > pi/4: the rate saturates at the limit.
    EXPECT_FLOAT_EQ(static_cast<float>(w_max), cfg.max_turn_rate_rad_s);
    // It turns to face (1, 1) from within 0.05 m of (1, 0): a bearing in
    // [pi/2 - atan(0.05 / 0.95), pi/2 + atan(0.05 / 0.95)], reached to within
    // the align tolerance (0.05 rad) plus the braking of w from 3 * 0.05 rad/s
    // at 4 rad/s^2 (0.0028 rad).
    EXPECT_NEAR(th_end - th_start, kPi / 2, std::atan(0.05 / 0.95) + 0.05 + 0.003);
    // In total the heading turns by pi/2, without overshoot.
    EXPECT_NEAR(run.th, kPi / 2, 0.05);
    double th_max = 0.0;
    for (const Sample &s : run.samples) th_max = std::max(th_max, s.th);
    EXPECT_LT(th_max, kPi / 2 + 0.06);
    // The path it drove stays within the waypoint radius of the line (it
    // turns inside the 0.05 m circle) plus the 2 mm it rolls while braking.
    EXPECT_LT(max_cross_track(run, kCornerLine), 0.055);
    expect_rate_limited(run, cfg);
}

TEST(PathFollowerRightAngle, PursuitCutsTheCornerByAboutAQuarterLookahead)
{
    // A fixed lookahead L = 0.3 m, no rate limit on w and a w limit it never
    // reaches, so the path is the geometric pure-pursuit curve.  Bound: the
    // carrot is a point of the path at distance L, so the cross-track error
    // is < L.  The facts file gives about 0.26 L for pure pursuit on a 1 m
    // square; integrating the continuous law (kappa = 2 yr / L^2 on the
    // corner) gives 0.272 L.  We ask for 0.22 L .. 0.32 L.
    botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_PURE_PURSUIT);
    cfg.min_lookahead_m = cfg.max_lookahead_m = 0.3f;
    cfg.max_turn_rate_rad_s = 20.0f;
    cfg.max_angular_accel_rad_s2 = 0.0f;
    cfg.regulated_min_radius_m = 0.0f;
    const Trace run = drive(cfg, kCorner, 0, 0, 0);
    ASSERT_EQ(run.status, BOTLAB_PATH_REACHED);
    const double cut = max_cross_track(run, kCornerLine);
    EXPECT_GT(cut, 0.22 * 0.3);
    EXPECT_LT(cut, 0.32 * 0.3);
    // It never turns in place on a right angle: the carrot stays within 45 deg.
    for (const Sample &s : run.samples) EXPECT_FALSE(s.out.rotating) << s.t;
    // The target moves on from W_0 to W_1 before the robot gets near the
    // corner or past x = 1 (it never does either): once it is closer to the
    // second segment than to the first, on the bisector 1 - x = y.
    EXPECT_EQ(run.samples.back().out.target_index, 1u);
    for (const Sample &s : run.samples) {
        if (s.out.target_index != 1u) continue;
        EXPECT_LT(s.x, 1.0);
        EXPECT_GT(std::hypot(s.x - 1.0, s.y), cfg.waypoint_tolerance_m);
        EXPECT_LE(1.0 - s.x, s.y + 1e-9);
        break;
    }
    EXPECT_NEAR(run.x, 1.0, 0.025);
    EXPECT_NEAR(run.y, 1.0, 0.025);
}

TEST(PathFollowerRightAngle, PursuitIsFasterThanTurnThenDrive)
{
    // Same limits: pursuit keeps moving through the corner, turn-then-drive
    // slows to 0.06 m/s, stops, turns pi/2 at <= pi/4 rad/s (>= 2 s) and starts again.
    for (botlab_path_speed_t speed : {BOTLAB_PATH_SPEED_SLOW, BOTLAB_PATH_SPEED_FAST}) {
        const botlab_path_follower_config_t ttd = botlab_path_follower_preset(BOTLAB_PATH_TURN_THEN_DRIVE, speed);
        const botlab_path_follower_config_t pp = botlab_path_follower_preset(BOTLAB_PATH_PURE_PURSUIT, speed);
        const Trace a = drive(ttd, kCorner, 0, 0, 0), b = drive(pp, kCorner, 0, 0, 0);
        ASSERT_EQ(a.status, BOTLAB_PATH_REACHED);
        ASSERT_EQ(b.status, BOTLAB_PATH_REACHED);
        EXPECT_LT(b.reached_t, a.reached_t - 1.0) << speed;
        expect_rate_limited(a, ttd);
        expect_rate_limited(b, pp);
    }
}

// ---- goal behind the robot ----------------------------------------------

TEST(PathFollowerBehind, BothRotateFirstAndNeverDriveAway)
{
    // Goal 1 m behind: alpha = pi.  Neither controller reverses (v >= 0), and
    // both turn in place while the error exceeds their threshold, so the
    // robot never moves towards +x: once |alpha| is below 0.785 rad the
    // heading is within pi/4 of pi and cos(theta) < 0.
    for (botlab_path_controller_t c : kBoth) {
        const botlab_path_follower_config_t cfg = slow(c);
        const float threshold = c == BOTLAB_PATH_TURN_THEN_DRIVE ? cfg.align_tolerance_rad
                                                                  : cfg.rotate_to_heading_threshold_rad;
        const Trace run = drive(cfg, {{-1.0f, 0.0f, 0.0f}}, 0, 0, 0);
        ASSERT_EQ(run.status, BOTLAB_PATH_REACHED) << c;
        EXPECT_NE(run.samples.front().out.w_rad_s, 0.0f);
        EXPECT_TRUE(run.samples.front().out.rotating);
        double x_max = 0.0;
        for (const Sample &s : run.samples) {
            x_max = std::max(x_max, s.x);
            const double alpha = std::remainder(std::atan2(-s.y, -1.0 - s.x) - s.th, 2 * kPi);
            if (std::fabs(alpha) > threshold + 1e-6) {
                EXPECT_EQ(s.out.v_m_s, 0.0f) << "alpha=" << alpha;
            }
        }
        EXPECT_LE(x_max, 0.0);
        EXPECT_NEAR(run.x, -1.0, cfg.goal_tolerance_m);
        expect_rate_limited(run, cfg);
    }
}

// ---- sign conventions (REP 103) -----------------------------------------

TEST(PathFollowerSigns, CounterClockwiseIsPositive)
{
    for (botlab_path_controller_t c : kBoth) {
        const botlab_path_follower_config_t cfg = slow(c);
        botlab_path_follower_t pf{};
        botlab_path_follower_output_t out{};
        const botlab_pose_t origin = pose(0, 0, 0);
        // A goal to the left (+y) turns counter-clockwise: w > 0; to the right, w < 0.
        const botlab_waypoint_t left[] = {{0.0f, 1.0f, 0.0f}}, right[] = {{0.0f, -1.0f, 0.0f}};
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, left, 1), BOTLAB_OK);
        ASSERT_EQ(botlab_path_follower_step(&pf, &origin, kDt, &out), BOTLAB_OK);
        EXPECT_GT(out.w_rad_s, 0.0f);
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, right, 1), BOTLAB_OK);
        ASSERT_EQ(botlab_path_follower_step(&pf, &origin, kDt, &out), BOTLAB_OK);
        EXPECT_LT(out.w_rad_s, 0.0f);
        // Robot 0.05 m left of the segment (0,0) -> (2,0): e = +0.05 m, and it steers right.
        const botlab_waypoint_t ahead[] = {{2.0f, 0.0f, 0.0f}};
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, ahead, 1), BOTLAB_OK);
        ASSERT_EQ(botlab_path_follower_step(&pf, &origin, kDt, &out), BOTLAB_OK);
        const botlab_pose_t off = pose(0.02, 0.05, 0);
        ASSERT_EQ(botlab_path_follower_step(&pf, &off, kDt, &out), BOTLAB_OK);
        EXPECT_NEAR(out.cross_track_m, 0.05f, 1e-6f);
        EXPECT_LT(out.w_rad_s, 0.0f);
        EXPECT_NEAR(out.remaining_m, 1.98f, 1e-6f);  // 2 - 0.02 along the segment
    }
}

// ---- one step of each law, by hand ----------------------------------------

// First step at the origin (heading 0) on the segment (0,0) -> (2,0), then
// the estimate (x1, y1, 0).  No acceleration limits unless given, so each
// output is the law itself.
botlab_path_follower_output_t second_step(botlab_path_follower_config_t cfg, double x1, double y1)
{
    static const botlab_waypoint_t goal[] = {{2.0f, 0.0f, 0.0f}};
    botlab_path_follower_t pf{};
    botlab_path_follower_output_t out{};
    EXPECT_EQ(botlab_path_follower_init(&pf, &cfg, goal, 1), BOTLAB_OK);
    const botlab_pose_t a = pose(0, 0, 0), b = pose(x1, y1, 0);
    EXPECT_EQ(botlab_path_follower_step(&pf, &a, kDt, &out), BOTLAB_OK);
    EXPECT_FLOAT_EQ(out.v_m_s, cfg.max_speed_m_s);  // straight ahead, nothing limits it
    EXPECT_EQ(botlab_path_follower_step(&pf, &b, kDt, &out), BOTLAB_OK);
    return out;
}

botlab_path_follower_config_t unlimited(botlab_path_controller_t c)
{
    botlab_path_follower_config_t cfg = slow(c);
    cfg.max_accel_m_s2 = 0.0f;
    cfg.max_angular_accel_rad_s2 = 0.0f;
    return cfg;
}

TEST(PathFollowerOneStep, TurnThenDriveSteersAtAPointAheadOnTheSegment)
{
    // P = (0.02, 0.05): projection (0.02, 0), carrot 0.25 m further: (0.27, 0).
    // alpha = atan2(-0.05, 0.25) = -0.19740 rad, inside the 0.785 rad threshold.
    //   w = 3 alpha = -0.59219 rad/s (below pi/4)
    //   v = min(0.2, 1.2 * 1.98, sqrt(...)) cos(alpha) = 0.2 / sqrt(1.04) = 0.19612 m/s
    const botlab_path_follower_output_t out = second_step(unlimited(BOTLAB_PATH_TURN_THEN_DRIVE), 0.02, 0.05);
    const double alpha = std::atan2(-0.05, 0.25);
    EXPECT_NEAR(out.w_rad_s, 3.0 * alpha, 1e-5);
    EXPECT_NEAR(out.v_m_s, 0.2 * std::cos(alpha), 1e-6);
    EXPECT_NEAR(out.carrot_x_m, 0.27, 1e-6);
    EXPECT_NEAR(out.carrot_y_m, 0.0, 1e-6);
    EXPECT_FALSE(out.rotating);
}

TEST(PathFollowerOneStep, PursuitCurvatureIsTwoYOverLSquared)
{
    // After a first step at 0.2 m/s: L = clamp(1.5 * 0.2, 0.15, 0.2) = 0.2 m.
    // P = (0.02, 0.05): carrot where the circle of radius 0.2 meets y = 0,
    // x = 0.02 + sqrt(0.04 - 0.0025) = 0.21365; in the robot frame yr = -0.05, so
    //   kappa = 2 (-0.05) / 0.2^2 = -2.5 1/m (radius 0.4 m > 0.25 m: no slow-down)
    //   v = 0.2 m/s, w = v kappa = -0.5 rad/s.
    const botlab_path_follower_output_t out = second_step(unlimited(BOTLAB_PATH_PURE_PURSUIT), 0.02, 0.05);
    EXPECT_NEAR(out.lookahead_m, 0.2f, 1e-6f);
    EXPECT_NEAR(out.carrot_x_m, 0.02 + std::sqrt(0.04 - 0.0025), 1e-5);
    EXPECT_NEAR(out.carrot_y_m, 0.0, 1e-6);
    EXPECT_NEAR(out.v_m_s, 0.2, 1e-6);
    EXPECT_NEAR(out.w_rad_s, -0.5, 1e-4);
}

TEST(PathFollowerOneStep, PursuitSlowsDownBelowTheRegulatedRadius)
{
    // Same step, regulated_min_radius 0.8 m: the radius 1 / 2.5 = 0.4 m is below it,
    //   v = 0.2 * 0.4 / 0.8 = 0.1 m/s,  w = 0.1 * -2.5 = -0.25 rad/s.
    botlab_path_follower_config_t cfg = unlimited(BOTLAB_PATH_PURE_PURSUIT);
    cfg.regulated_min_radius_m = 0.8f;
    const botlab_path_follower_output_t out = second_step(cfg, 0.02, 0.05);
    EXPECT_NEAR(out.v_m_s, 0.1, 1e-5);
    EXPECT_NEAR(out.w_rad_s, -0.25, 1e-4);
}

TEST(PathFollowerOneStep, PursuitKeepsTheCurvatureWhenTheTurnRateSaturates)
{
    // P = (0.01, 0.09) (a 0.0906 m step, under the 0.1 m jump limit), L = 0.2:
    //   yr = -0.09, kappa = 2 (-0.09) / 0.04 = -4.5 1/m; no regulated radius.
    //   v kappa = 0.9 > pi/4, so v = (pi/4) / 4.5 = 0.174533 m/s, w = -pi/4.
    botlab_path_follower_config_t cfg = unlimited(BOTLAB_PATH_PURE_PURSUIT);
    cfg.regulated_min_radius_m = 0.0f;
    const botlab_path_follower_output_t out = second_step(cfg, 0.01, 0.09);
    EXPECT_NEAR(out.v_m_s, (kPi / 4) / 4.5, 1e-5);
    EXPECT_NEAR(out.w_rad_s, -kPi / 4, 1e-5);
}

TEST(PathFollowerOneStep, PursuitSlowsDownWhileTheAngularRampHoldsWBack)
{
    // The first case with a 4 rad/s^2 angular limit: w may move 4 * 0.02 =
    // 0.08 rad/s from 0, so w = -0.08 and, to stay on the arc kappa = -2.5,
    // v = 0.08 / 2.5 = 0.032 m/s (v itself is not rate-limited here).
    botlab_path_follower_config_t cfg = unlimited(BOTLAB_PATH_PURE_PURSUIT);
    cfg.max_angular_accel_rad_s2 = 4.0f;
    const botlab_path_follower_output_t out = second_step(cfg, 0.02, 0.05);
    EXPECT_NEAR(out.w_rad_s, -0.08, 1e-6);
    EXPECT_NEAR(out.v_m_s, 0.032, 1e-5);
}

TEST(PathFollowerOneStep, RotationBrakesSoItDoesNotOvershoot)
{
    // A final-heading turn of pi/2 in place with a stiff turn_kp (20) and a
    // soft angular limit (1 rad/s^2).  Without braking, w = min(20 a, pi/4)
    // would only start to fall at a = 0.04 rad and the ramp would need
    // (pi/4)^2 / (2 * 1) = 0.31 rad to stop: an overshoot of about 0.27 rad.
    // With w <= brake(1, |a|) = sqrt((dt/2)^2 + 2 |a|) - dt/2, w falls by
    // exactly 1 * dt per step along the way and reaches 0 at a = 0: the
    // heading ends within float rounding of pi/2 (ask 1e-4 rad).
    botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_TURN_THEN_DRIVE);
    cfg.use_goal_heading = true;
    cfg.turn_kp = 20.0f;
    cfg.max_angular_accel_rad_s2 = 1.0f;
    cfg.goal_heading_tolerance_rad = 0.001f;
    const Trace run = drive(cfg, {{0.0f, 0.0f, static_cast<float>(kPi / 2)}}, 0, 0, 0);
    ASSERT_EQ(run.status, BOTLAB_PATH_REACHED);
    double th_max = 0.0;
    for (const Sample &s : run.samples) th_max = std::max(th_max, s.th);
    th_max = std::max(th_max, run.th);
    EXPECT_LT(th_max, kPi / 2 + 1e-4);
    EXPECT_NEAR(run.th, kPi / 2, 1e-3);
    expect_rate_limited(run, cfg);
}

// Steps the follower through a list of estimates (no plant), jumps allowed.
botlab_path_follower_output_t step_through(botlab_path_follower_config_t cfg,
                                           const std::vector<botlab_waypoint_t> &path,
                                           const std::vector<botlab_pose_t> &poses)
{
    cfg.max_pose_jump_m = 10.0f;
    botlab_path_follower_t pf{};
    botlab_path_follower_output_t out{};
    EXPECT_EQ(botlab_path_follower_init(&pf, &cfg, path.data(), static_cast<uint32_t>(path.size())), BOTLAB_OK);
    for (const botlab_pose_t &p : poses) EXPECT_EQ(botlab_path_follower_step(&pf, &p, kDt, &out), BOTLAB_OK);
    return out;
}

TEST(PathFollowerOneStep, PursuitFarOffThePathAimsAheadOfTheProjection)
{
    // P = (0.5, 0.5), 0.5 m off the segment (0,0) -> (2,0), L = 0.2 m: the
    // circle misses the segment, so the carrot is the projection (0.5, 0)
    // plus L along it: (0.7, 0).  Its angle atan2(-0.5, 0.2) = -1.19 rad is
    // beyond 0.785: turn in place, clockwise.
    const botlab_path_follower_output_t out =
        step_through(unlimited(BOTLAB_PATH_PURE_PURSUIT), {{2.0f, 0.0f, 0.0f}}, {pose(0, 0, 0), pose(0.5, 0.5, 0)});
    EXPECT_NEAR(out.carrot_x_m, 0.7f, 1e-6f);
    EXPECT_NEAR(out.carrot_y_m, 0.0f, 1e-6f);
    EXPECT_TRUE(out.rotating);
    EXPECT_EQ(out.v_m_s, 0.0f);
    EXPECT_FLOAT_EQ(out.w_rad_s, -static_cast<float>(kPi / 4));  // min(3 * 1.19, pi/4)
}

TEST(PathFollowerOneStep, PursuitMovesOnPastTheEndOfASegment)
{
    // Path (0.5,0) (1,0) (1,-1).  At (0.6, 0.07) the robot is closer to the
    // second segment (0.07 m) than to the first (0.122 m): target 1.  At
    // (1.01, 0.07) it is 0.0707 m from (1, 0), outside the 0.05 m circle and
    // as far from segment 2 as from segment 1, but past the end (t = 1.02):
    // target 2.
    const std::vector<botlab_waypoint_t> path = {{0.5f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f}, {1.0f, -1.0f, 0.0f}};
    const botlab_path_follower_config_t cfg = unlimited(BOTLAB_PATH_PURE_PURSUIT);
    EXPECT_EQ(step_through(cfg, path, {pose(0, 0, 0), pose(0.6, 0.07, 0)}).target_index, 1u);
    EXPECT_EQ(step_through(cfg, path, {pose(0, 0, 0), pose(0.6, 0.07, 0), pose(1.01, 0.07, 0)}).target_index, 2u);
}

TEST(PathFollowerOneStep, TurnThenDriveStopsToTurnWhenTheErrorGrows)
{
    // Driving along (0,0) -> (2,0), the estimate's heading becomes 1 rad: the
    // carrot (0.25, 0) is at -1 rad, beyond the 0.785 rad threshold, so it
    // turns in place again: v = 0, w = -min(3 * 1, pi/4) = -pi/4 (aimed at W_0,
    // also at -1 rad).
    const botlab_path_follower_output_t out = step_through(
        unlimited(BOTLAB_PATH_TURN_THEN_DRIVE), {{2.0f, 0.0f, 0.0f}}, {pose(0, 0, 0), pose(0, 0, 1.0)});
    EXPECT_TRUE(out.rotating);
    EXPECT_EQ(out.v_m_s, 0.0f);
    EXPECT_FLOAT_EQ(out.w_rad_s, -static_cast<float>(kPi / 4));
    // At 0.5 rad it keeps driving (with w = 3 * -0.5 clamped to -pi/4).
    const botlab_path_follower_output_t on = step_through(
        unlimited(BOTLAB_PATH_TURN_THEN_DRIVE), {{2.0f, 0.0f, 0.0f}}, {pose(0, 0, 0), pose(0, 0, 0.5)});
    EXPECT_FALSE(on.rotating);
    EXPECT_NEAR(on.v_m_s, 0.2 * std::cos(0.5), 1e-6);
    EXPECT_FLOAT_EQ(on.w_rad_s, -static_cast<float>(kPi / 4));
}

TEST(PathFollowerOneStep, PursuitStaysOnTheArcWithinTheDecelerationLimit)
{
    // As above, but v is rate-limited too (0.5 m/s^2) and was 0.2 m/s: to stay
    // on the arc v would have to drop to 0.032 m/s, but it may only drop by
    // 0.5 * 0.02 = 0.01 m/s: v = 0.19 m/s, w = -0.08 rad/s.  Twenty steps along
    // the line first ramp v up by 0.01 m/s each to 0.2 m/s.
    botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_PURE_PURSUIT);
    std::vector<botlab_pose_t> poses;
    for (int k = 0; k < 20; ++k) poses.push_back(pose(0.0, 0, 0));
    poses.push_back(pose(0.02, 0.05, 0));
    const botlab_path_follower_output_t out = step_through(cfg, {{2.0f, 0.0f, 0.0f}}, poses);
    EXPECT_NEAR(out.w_rad_s, -0.08, 1e-6);
    EXPECT_NEAR(out.v_m_s, 0.19, 1e-6);
}

TEST(PathFollowerOneStep, TurnThenDriveDoesNotStopAtAStraightWaypoint)
{
    // Path (0.5,0) (1,0): at (0.47, 0.03) W_0 is 0.042 m away, passed; the path
    // does not turn there, so it keeps driving although the bearing to W_1,
    // atan2(-0.03, 0.53) = -0.057 rad, is beyond the 0.05 rad align tolerance.
    const botlab_path_follower_output_t out =
        step_through(unlimited(BOTLAB_PATH_TURN_THEN_DRIVE), {{0.5f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f}},
                     {pose(0, 0, 0), pose(0.47, 0.03, 0)});
    EXPECT_EQ(out.target_index, 1u);
    EXPECT_FALSE(out.rotating);
    EXPECT_GT(out.v_m_s, 0.19f);
}

TEST(PathFollowerOneStep, TurnThenDriveFacesTheFirstWaypointBeforeDriving)
{
    // W_0 at bearing 0.5 rad (beyond the 0.05 rad align tolerance, inside the
    // 0.785 rad threshold): the first step already turns in place, towards it.
    const botlab_path_follower_output_t out = step_through(
        unlimited(BOTLAB_PATH_TURN_THEN_DRIVE),
        {{static_cast<float>(std::cos(0.5)), static_cast<float>(std::sin(0.5)), 0.0f}}, {pose(0, 0, 0)});
    EXPECT_TRUE(out.rotating);
    EXPECT_EQ(out.v_m_s, 0.0f);
    EXPECT_FLOAT_EQ(out.w_rad_s, static_cast<float>(kPi / 4));  // min(3 * 0.5, pi/4)
}

TEST(PathFollowerStraight, DecelerationLimitStopsOnTheGoal)
{
    // With nothing else slowing it (pursuit without approach slow-down,
    // turn-then-drive with forward_kp 100), the speed near the goal is the
    // brake: v = brake(0.5, s) = sqrt((0.5 dt / 2)^2 + 2 * 0.5 s) - 0.5 dt / 2,
    // from which steps of 0.5 dt stop exactly at s = 0.  REACHED comes at
    // s <= 0.025 and the ramp then stops the robot on the goal: |x - 1| is a
    // few mm (without the brake it would overshoot by 0.2^2 / (2 * 0.5) = 0.04 m).
    for (botlab_path_controller_t c : kBoth) {
        botlab_path_follower_config_t cfg = slow(c);
        cfg.approach_distance_m = 0.0f;
        cfg.forward_kp = 100.0f;
        const Trace run = drive(cfg, {{1.0f, 0.0f, 0.0f}}, 0, 0, 0);
        ASSERT_EQ(run.status, BOTLAB_PATH_REACHED);
        int checked = 0;
        for (const Sample &s : run.samples) {
            const double left = 1.0 - s.x, h = 0.5 * 0.5 * kDt;
            if (s.out.status != BOTLAB_PATH_FOLLOWING || left > 0.03) continue;
            EXPECT_NEAR(s.out.v_m_s, std::sqrt(h * h + 2 * 0.5 * left) - h, 1e-4) << c << " s=" << left;
            ++checked;
        }
        EXPECT_GE(checked, 1);
        EXPECT_NEAR(run.x, 1.0, 0.005) << c;
        expect_rate_limited(run, cfg);
    }
}

// ---- tolerances are radii -----------------------------------------------

TEST(PathFollowerTolerance, WaypointAndGoalAreCircles)
{
    // (0.96, 0.04) is inside a 0.05 m box around (1, 0) but 0.0566 m away: not
    // passed; (0.951, 0) is 0.049 m away: passed.
    const botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_TURN_THEN_DRIVE);
    botlab_path_follower_t pf{};
    botlab_path_follower_output_t out{};
    ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, kCorner.data(), 2), BOTLAB_OK);
    const botlab_pose_t a = pose(0.9, 0, 0), b = pose(0.96, 0.04, 0), c = pose(0.951, 0, 0);
    ASSERT_EQ(botlab_path_follower_step(&pf, &a, kDt, &out), BOTLAB_OK);
    ASSERT_EQ(botlab_path_follower_step(&pf, &b, kDt, &out), BOTLAB_OK);
    EXPECT_EQ(out.target_index, 0u);
    ASSERT_EQ(botlab_path_follower_step(&pf, &c, kDt, &out), BOTLAB_OK);
    EXPECT_EQ(out.target_index, 1u);
    // Goal radius 0.025 m: (0.98, 0.02) is 0.028 m from (1, 0): still following;
    // (0.985, 0.01) is 0.018 m away: reached.
    const botlab_waypoint_t goal[] = {{1.0f, 0.0f, 0.0f}};
    ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, goal, 1), BOTLAB_OK);
    const botlab_pose_t d = pose(0.98, 0.02, 0), e = pose(0.985, 0.01, 0);
    ASSERT_EQ(botlab_path_follower_step(&pf, &a, kDt, &out), BOTLAB_OK);
    ASSERT_EQ(botlab_path_follower_step(&pf, &d, kDt, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_PATH_FOLLOWING);
    ASSERT_EQ(botlab_path_follower_step(&pf, &e, kDt, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_PATH_REACHED);
}

TEST(PathFollowerTolerance, StartInsideTheGoalIsReachedAtOnce)
{
    const botlab_waypoint_t goal[] = {{0.01f, 0.0f, 0.0f}};
    for (botlab_path_controller_t c : kBoth) {
        const botlab_path_follower_config_t cfg = slow(c);
        botlab_path_follower_t pf{};
        botlab_path_follower_output_t out{};
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, goal, 1), BOTLAB_OK);
        const botlab_pose_t p = pose(0, 0, 0);
        ASSERT_EQ(botlab_path_follower_step(&pf, &p, kDt, &out), BOTLAB_OK);
        EXPECT_EQ(out.status, BOTLAB_PATH_REACHED);
        EXPECT_EQ(out.v_m_s, 0.0f);
        EXPECT_EQ(out.w_rad_s, 0.0f);
    }
}

TEST(PathFollowerTolerance, FinalHeadingWhenAsked)
{
    // Goal (1, 0) with heading pi/2: after the position, a rotation in place
    // until |pi/2 - theta| <= 0.05 rad, then REACHED.
    for (botlab_path_controller_t c : kBoth) {
        botlab_path_follower_config_t cfg = slow(c);
        cfg.use_goal_heading = true;
        const Trace run = drive(cfg, {{1.0f, 0.0f, static_cast<float>(kPi / 2)}}, 0, 0, 0);
        ASSERT_EQ(run.status, BOTLAB_PATH_REACHED);
        EXPECT_NEAR(run.th, kPi / 2, cfg.goal_heading_tolerance_rad + 0.01);
        EXPECT_NEAR(run.x, 1.0, cfg.goal_tolerance_m);
        bool turned = false;
        for (const Sample &s : run.samples) {
            if (s.out.rotating && s.out.status == BOTLAB_PATH_FOLLOWING && s.th > 0.1) turned = true;
        }
        EXPECT_TRUE(turned);
        expect_rate_limited(run, cfg);
        // Without use_goal_heading the same path ends facing +x.
        cfg.use_goal_heading = false;
        EXPECT_NEAR(drive(cfg, {{1.0f, 0.0f, static_cast<float>(kPi / 2)}}, 0, 0, 0).th, 0.0, 0.01);
    }
}

// ---- bad pose estimates and periods -------------------------------------

TEST(PathFollowerFaults, NonFinitePoseAborts)
{
    for (botlab_path_controller_t c : kBoth) {
        for (int field = 0; field < 3; ++field) {
            const botlab_path_follower_config_t cfg = slow(c);
            botlab_path_follower_t pf{};
            botlab_path_follower_output_t out{};
            const botlab_waypoint_t goal[] = {{2.0f, 0.0f, 0.0f}};
            ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, goal, 1), BOTLAB_OK);
            botlab_pose_t p = pose(0, 0, 0);
            for (int k = 0; k < 20; ++k) ASSERT_EQ(botlab_path_follower_step(&pf, &p, kDt, &out), BOTLAB_OK);
            EXPECT_GT(out.v_m_s, 0.0f);
            botlab_pose_t bad = p;
            (field == 0 ? bad.x_m : field == 1 ? bad.y_m : bad.heading_rad) = kNaN;
            EXPECT_EQ(botlab_path_follower_step(&pf, &bad, kDt, &out), BOTLAB_ERR_NONFINITE);
            EXPECT_EQ(out.status, BOTLAB_PATH_ABORTED);
            EXPECT_EQ(out.v_m_s, 0.0f);  // at once, not ramped
            EXPECT_EQ(out.w_rad_s, 0.0f);
            // Sticky: a good estimate does not restart it.
            EXPECT_EQ(botlab_path_follower_step(&pf, &p, kDt, &out), BOTLAB_OK);
            EXPECT_EQ(out.status, BOTLAB_PATH_ABORTED);
            EXPECT_EQ(out.v_m_s, 0.0f);
            EXPECT_EQ(botlab_path_follower_status(&pf), BOTLAB_PATH_ABORTED);
            // Until reset: then it ramps up again from 0.
            botlab_path_follower_reset(&pf);
            EXPECT_EQ(botlab_path_follower_step(&pf, &p, kDt, &out), BOTLAB_OK);
            EXPECT_EQ(out.status, BOTLAB_PATH_FOLLOWING);
            EXPECT_FLOAT_EQ(out.v_m_s, 0.01f);
        }
        // An infinite coordinate too.
        const botlab_path_follower_config_t cfg = slow(c);
        botlab_path_follower_t pf{};
        botlab_path_follower_output_t out{};
        const botlab_waypoint_t goal[] = {{2.0f, 0.0f, 0.0f}};
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, goal, 1), BOTLAB_OK);
        const botlab_pose_t inf_pose{kInf, 0.0f, 0.0f, 0.0f};
        EXPECT_EQ(botlab_path_follower_step(&pf, &inf_pose, kDt, &out), BOTLAB_ERR_NONFINITE);
        EXPECT_EQ(out.status, BOTLAB_PATH_ABORTED);
    }
}

// A finite estimate so far from a valid (finite) path that the geometry
// overflows: segment 0 runs from the start P_s = (-5e33, 0) to the goal
// W_0 = (FLT_MAX, 0), so D_x = 3.4028e38 + 5e33 = 3.40287e38 > FLT_MAX is inf
// (5e33 is more than half an ulp of FLT_MAX, 2^103 = 1.0e31), and with it
// |D|^2; the projection (P - A) . D / |D|^2 = 0 * inf / inf is NaN, and so
// are v and w.  (On an ordinary path, e.g. W_0 = (2, 0), D = 5e33 is finite
// and the step stays finite.)  Aborted like a NaN estimate: v = w = 0 at once,
// ERR_NONFINITE, sticky.
TEST(PathFollowerFaults, FarFiniteEstimateThatOverflowsTheGeometryAborts)
{
    const float kFltMax = std::numeric_limits<float>::max();
    ASSERT_TRUE(std::isinf(kFltMax - (-5e33f)));
    const botlab_waypoint_t goal[] = {{kFltMax, 0.0f, 0.0f}};
    ASSERT_EQ(botlab_path_follower_validate_path(goal, 1, nullptr), BOTLAB_OK);
    for (botlab_path_controller_t c : kBoth) {
        const botlab_path_follower_config_t cfg = slow(c);
        botlab_path_follower_t pf{};
        botlab_path_follower_output_t out{};
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, goal, 1), BOTLAB_OK);
        const botlab_pose_t far{-5e33f, 0.0f, 0.0f, 0.0f};  // facing the goal
        EXPECT_EQ(botlab_path_follower_step(&pf, &far, kDt, &out), BOTLAB_ERR_NONFINITE) << c;
        EXPECT_EQ(out.status, BOTLAB_PATH_ABORTED) << c;
        EXPECT_EQ(out.v_m_s, 0.0f) << c;  // exactly: not NaN, not ramped
        EXPECT_EQ(out.w_rad_s, 0.0f) << c;
        EXPECT_EQ(botlab_path_follower_status(&pf), BOTLAB_PATH_ABORTED) << c;
        // Sticky: later steps return OK, ABORTED, v = w = 0.
        for (int k = 0; k < 3; ++k) {
            EXPECT_EQ(botlab_path_follower_step(&pf, &far, kDt, &out), BOTLAB_OK) << c;
            EXPECT_EQ(out.status, BOTLAB_PATH_ABORTED) << c;
            EXPECT_EQ(out.v_m_s, 0.0f) << c;
            EXPECT_EQ(out.w_rad_s, 0.0f) << c;
        }
    }
}

TEST(PathFollowerFaults, PoseJumpAborts)
{
    // max_pose_jump_m = 0.1: a step of 0.09 m is accepted, one of 0.11 m aborts.
    for (botlab_path_controller_t c : kBoth) {
        const botlab_path_follower_config_t cfg = slow(c);
        botlab_path_follower_t pf{};
        botlab_path_follower_output_t out{};
        const botlab_waypoint_t goal[] = {{2.0f, 0.0f, 0.0f}};
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, goal, 1), BOTLAB_OK);
        const botlab_pose_t a = pose(0, 0, 0), b = pose(0.09, 0, 0), d = pose(0.09, 0.11, 0);
        ASSERT_EQ(botlab_path_follower_step(&pf, &a, kDt, &out), BOTLAB_OK);
        EXPECT_EQ(botlab_path_follower_step(&pf, &b, kDt, &out), BOTLAB_OK);
        EXPECT_EQ(out.status, BOTLAB_PATH_FOLLOWING);
        EXPECT_GT(out.v_m_s, 0.0f);
        EXPECT_EQ(botlab_path_follower_step(&pf, &d, kDt, &out), BOTLAB_ERR_RANGE);
        EXPECT_EQ(out.status, BOTLAB_PATH_ABORTED);
        EXPECT_EQ(out.v_m_s, 0.0f);
        EXPECT_EQ(out.w_rad_s, 0.0f);
        EXPECT_EQ(botlab_path_follower_step(&pf, &b, kDt, &out), BOTLAB_OK);
        EXPECT_EQ(out.status, BOTLAB_PATH_ABORTED);
        // A diagonal jump of 0.08 m per axis: 0.113 m > 0.1 (a radius, not a box).
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, goal, 1), BOTLAB_OK);
        const botlab_pose_t diag = pose(0.08, 0.08, 0);
        ASSERT_EQ(botlab_path_follower_step(&pf, &a, kDt, &out), BOTLAB_OK);
        EXPECT_EQ(botlab_path_follower_step(&pf, &diag, kDt, &out), BOTLAB_ERR_RANGE);
    }
}

TEST(PathFollowerFaults, BadPeriodSkipsTheTick)
{
    for (botlab_path_controller_t c : kBoth) {
        const botlab_path_follower_config_t cfg = slow(c);
        const botlab_waypoint_t path[] = {{1.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 0.0f}};
        botlab_path_follower_t pf{}, twin{};
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, path, 2), BOTLAB_OK);
        ASSERT_EQ(botlab_path_follower_init(&twin, &cfg, path, 2), BOTLAB_OK);
        botlab_path_follower_output_t out{}, twin_out{};
        const botlab_pose_t p0 = pose(0, 0, 0), p1 = pose(0.01, 0.002, 0.01);
        ASSERT_EQ(botlab_path_follower_step(&pf, &p0, kDt, &out), BOTLAB_OK);
        ASSERT_EQ(botlab_path_follower_step(&twin, &p0, kDt, &twin_out), BOTLAB_OK);
        for (float dt : {0.0f, -kDt, kNaN, kInf, -kInf}) {
            EXPECT_EQ(botlab_path_follower_step(&pf, &p1, dt, &out), BOTLAB_ERR_PERIOD) << dt;
            EXPECT_EQ(out.v_m_s, 0.0f);
            EXPECT_EQ(out.w_rad_s, 0.0f);
            EXPECT_EQ(out.status, BOTLAB_PATH_FOLLOWING);
        }
        // The skipped ticks left no trace: both followers give the same output.
        ASSERT_EQ(botlab_path_follower_step(&pf, &p1, kDt, &out), BOTLAB_OK);
        ASSERT_EQ(botlab_path_follower_step(&twin, &p1, kDt, &twin_out), BOTLAB_OK);
        EXPECT_EQ(out.v_m_s, twin_out.v_m_s);
        EXPECT_EQ(out.w_rad_s, twin_out.w_rad_s);
        EXPECT_EQ(out.cross_track_m, twin_out.cross_track_m);
        // And a bad period after REACHED reports REACHED.
        const botlab_waypoint_t here[] = {{0.0f, 0.0f, 0.0f}};
        ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, here, 1), BOTLAB_OK);
        ASSERT_EQ(botlab_path_follower_step(&pf, &p0, kDt, &out), BOTLAB_OK);
        EXPECT_EQ(botlab_path_follower_step(&pf, &p0, 0.0f, &out), BOTLAB_ERR_PERIOD);
        EXPECT_EQ(out.status, BOTLAB_PATH_REACHED);
    }
}

TEST(PathFollowerFaults, NullArguments)
{
    const botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_PURE_PURSUIT);
    const botlab_waypoint_t goal[] = {{1.0f, 0.0f, 0.0f}};
    botlab_path_follower_t pf{};
    ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, goal, 1), BOTLAB_OK);
    const botlab_pose_t p = pose(0, 0, 0);
    botlab_path_follower_output_t out{};
    EXPECT_EQ(botlab_path_follower_step(nullptr, &p, kDt, &out), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_path_follower_step(&pf, nullptr, kDt, &out), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_path_follower_step(&pf, &p, kDt, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_path_follower_status(nullptr), BOTLAB_PATH_ABORTED);
    botlab_path_follower_reset(nullptr);  // no crash
}

TEST(PathFollowerReset, StartsOverFromTheNextPose)
{
    const botlab_path_follower_config_t cfg = slow(BOTLAB_PATH_TURN_THEN_DRIVE);
    botlab_path_follower_t pf{};
    botlab_path_follower_output_t out{};
    ASSERT_EQ(botlab_path_follower_init(&pf, &cfg, kCorner.data(), 2), BOTLAB_OK);
    const botlab_pose_t at_goal = pose(1, 1, kPi / 2);
    ASSERT_EQ(botlab_path_follower_step(&pf, &at_goal, kDt, &out), BOTLAB_OK);
    // From (1, 1) the first target (1, 0) is behind-right: segment 0 now starts at (1, 1).
    EXPECT_EQ(out.target_index, 0u);
    EXPECT_NEAR(out.remaining_m, 2.0f, 1e-6f);  // 1 back to (1, 0), 1 up again
    botlab_path_follower_reset(&pf);
    const botlab_pose_t origin = pose(0, 0, 0);
    ASSERT_EQ(botlab_path_follower_step(&pf, &origin, kDt, &out), BOTLAB_OK);
    EXPECT_EQ(out.status, BOTLAB_PATH_FOLLOWING);
    EXPECT_EQ(out.target_index, 0u);
    EXPECT_NEAR(out.remaining_m, 2.0f, 1e-6f);
    EXPECT_FLOAT_EQ(out.v_m_s, 0.01f);  // the ramp restarted from 0
}

// ---- the fast limits against the MBot's motors ---------------------------

TEST(PathFollowerSaturation, FastLimitsWithCurvaturePreservingSaturation)
{
    // The fast limits ask for 0.8 m/s; #105's wheels reach about 0.58 m/s, and
    // the drive scales v and w by one factor (curvature kept).  With that, and
    // a 0.1 s first-order lag of the drive, on a 1 m square of 0.5 m corridors
    // both controllers must meet the maze targets of the issue: reach the goal
    // within 5 cm, max cross-track < 10 cm, and pursuit faster than turn-then-drive.
    const std::vector<botlab_waypoint_t> square = {
        {1.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};
    const std::vector<std::pair<double, double>> line = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0, 0}};
    Plant plant;
    plant.wheel_max_m_s = 0.58;
    plant.tau_s = 0.1;
    double t[2] = {0, 0};
    for (botlab_path_controller_t c : kBoth) {
        const botlab_path_follower_config_t cfg = botlab_path_follower_preset(c, BOTLAB_PATH_SPEED_FAST);
        const Trace run = drive(cfg, square, 0, 0, 0, 60.0, plant);
        ASSERT_EQ(run.status, BOTLAB_PATH_REACHED) << c;
        EXPECT_LT(std::hypot(run.x, run.y), 0.05) << c;
        EXPECT_LT(max_cross_track(run, line), 0.10) << c;
        expect_rate_limited(run, cfg);
        t[c] = run.reached_t;
    }
    EXPECT_LT(t[BOTLAB_PATH_PURE_PURSUIT], t[BOTLAB_PATH_TURN_THEN_DRIVE]);
}

}  // namespace
