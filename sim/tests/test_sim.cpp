// The simulator as a whole, around the real core: the validation
// tests plus the top level's own contract.  Expected values come from the
// profile's lines and the plant's closed-form equations, never from a run.
#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <cstring>
#include <vector>

#include "sim_test_util.hpp"

namespace {

constexpr double kTwoPi = 2.0 * botlab_test::kPi;

// MBot #26's lines (report eq. 1-4) in the plant and in the core.
botlab_sim_config_t mbot26()
{
    botlab_sim_config_t c = fixture_config();
    c.left_motor = fixture_motor(1.6411, 0.1214, 1.7047, -0.0991);
    c.right_motor = fixture_motor(1.5508, 0.09, 1.55, -0.0942);
    c.right_motor.polarity = -1;
    c.firmware.drive.left_calibration = fixture_core_line(1.6411, 0.1214, 1.7047, -0.0991);
    c.firmware.drive.right_calibration = fixture_core_line(1.5508, 0.09, 1.55, -0.0942);
    return c;
}

// Steady-state rim speed of a line at a duty (forward if duty > 0).
double line_speed(double slope, double intercept, double duty)
{
    return (duty - intercept) / slope;
}

} // namespace

// --- The validation tests -----------------------------------------

TEST(SimValidation, SteadyStatePerWheelAndDirectionFollowsTheLineAtFiveSpeeds)
{
    struct Case { double duty, left, right; };
    std::vector<Case> cases;
    for (double d : {0.3, 0.45, 0.6, 0.75, 0.9}) {
        cases.push_back({d, line_speed(FIX_LF_SLOPE, FIX_LF_INTERCEPT, d),
                         line_speed(FIX_RF_SLOPE, FIX_RF_INTERCEPT, d)});
        cases.push_back({-d, line_speed(FIX_LR_SLOPE, FIX_LR_INTERCEPT, -d),
                         line_speed(FIX_RR_SLOPE, FIX_RR_INTERCEPT, -d)});
    }
    for (const auto &c : cases) {
        // PWM mode: the core passes the duty through (times its motor
        // polarity, undone by the plant's).  2 s = 20 tau to settle.
        auto r = run_sim(fixture_config(), {command_at(0.0, fixture_pwm(c.duty, c.duty))}, 3.0);
        ASSERT_EQ(r.status, BOTLAB_OK);
        const auto &end = r.rows.back();
        // The issue asks for 1 %; with an ideal battery the plant is exact.
        EXPECT_NEAR(end.rim_left_m_s, c.left, 1e-6 * std::fabs(c.left)) << c.duty;
        EXPECT_NEAR(end.rim_right_m_s, c.right, 1e-6 * std::fabs(c.right)) << c.duty;
        // What the firmware measures (quantised counts over 1 s) agrees within 1 %.
        const double ml = mean_over(r, 2.0, 3.0, [](const auto &w) { return w.measured_left_m_s; });
        const double mr = mean_over(r, 2.0, 3.0, [](const auto &w) { return w.measured_right_m_s; });
        EXPECT_NEAR(ml, c.left, 0.01 * std::fabs(c.left)) << c.duty;
        EXPECT_NEAR(mr, c.right, 0.01 * std::fabs(c.right)) << c.duty;
    }
}

TEST(SimValidation, StepTimeConstantAsConfigured)
{
    for (double tau : {0.05, 0.1, 0.2}) {
        auto cfg = fixture_config();
        cfg.left_motor.tau_s = tau;
        cfg.right_motor.tau_s = tau;
        auto r = run_sim(cfg, {command_at(0.0, fixture_pwm(0.6, 0.6))}, 1.0);
        ASSERT_EQ(r.status, BOTLAB_OK);
        const double v_ss = line_speed(FIX_LF_SLOPE, FIX_LF_INTERCEPT, 0.6);
        for (const auto &row : r.rows) {
            if (row.time_s <= 0.0 || row.time_s > 3 * tau) continue;
            // v(t) = v_ss (1 - e^(-t/tau)), so tau = -t / ln(1 - v / v_ss).
            const double tau_est = -row.time_s / std::log(1.0 - row.rim_left_m_s / v_ss);
            ASSERT_NEAR(tau_est, tau, 1e-6 * tau) << row.time_s;
        }
    }
}

TEST(SimValidation, CountsPerWheelRevolutionAreExact)
{
    auto r = run_sim(fixture_config(), {command_at(0.0, fixture_pwm(0.5, 0.7))}, 4.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    int left_revs_seen = 0;
    for (const auto &row : r.rows) {
        // raw = polarity * floor(angle * 20 * 78 / 2 pi) (mod 2^32), each wheel.
        const double left = std::floor(row.wheel_angle_left_rad * 1560.0 / kTwoPi);
        const double right = std::floor(row.wheel_angle_right_rad * 1560.0 / kTwoPi);
        ASSERT_EQ(static_cast<uint32_t>(row.count_left), static_cast<uint32_t>(static_cast<int64_t>(left)));
        ASSERT_EQ(static_cast<uint32_t>(row.count_right), static_cast<uint32_t>(-static_cast<int64_t>(right)));
        const int revs = static_cast<int>(row.wheel_angle_left_rad / kTwoPi);
        if (revs > left_revs_seen) {
            // Past k whole turns the counter is past k * 1560.
            EXPECT_GE(static_cast<int64_t>(row.count_left), 1560LL * revs);
            left_revs_seen = revs;
        }
    }
    EXPECT_GE(left_revs_seen, 3);
}

TEST(SimValidation, GyroNoiseStatisticsAsConfigured)
{
    auto cfg = fixture_config();
    cfg.imu.sample_rate_hz = 50.0;  // one sample per control tick
    cfg.imu.noise_density_rad_s_sqrt_hz = 0.004;
    cfg.imu.bias_rad_s = 0.002;
    auto r = run_sim(cfg, {}, 120.0);  // at rest
    ASSERT_EQ(r.status, BOTLAB_OK);
    double sum = 0.0, sum2 = 0.0;
    int n = 0;
    for (const auto &row : r.rows) {
        if (row.gyro_new < 1.0) continue;
        sum += row.gyro_z_rad_s;
        sum2 += row.gyro_z_rad_s * row.gyro_z_rad_s;
        ++n;
    }
    ASSERT_GT(n, 5900);
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    const double sigma = 0.004 * std::sqrt(50.0);  // ND sqrt(rate) = 0.0283 rad/s
    // std of the std estimate: sigma / sqrt(2n) = 0.9 %: allow 4 %.
    EXPECT_NEAR(sd, sigma, 0.04 * sigma);
    EXPECT_NEAR(mean, 0.002, 5 * sigma / std::sqrt(n));
}

TEST(SimValidation, OpenLoopStraightOnMbot26VeersAsItsLinesImply)
{
    // Equal duty 0.5: the left wheel (steeper, higher deadband) is slower.
    //   v_L = (0.5 - 0.1214) / 1.6411 = 0.23070,  v_R = (0.5 - 0.09) / 1.5508 = 0.26438
    //   w = (v_R - v_L) / b = 0.2245 rad/s: a left (counter-clockwise) turn,
    // the "veered heavily to the left" of the report.
    auto r = run_sim(mbot26(), {command_at(0.0, fixture_pwm(0.5, 0.5))}, 10.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    const double vl = line_speed(1.6411, 0.1214, 0.5), vr = line_speed(1.5508, 0.09, 0.5);
    const double w = (vr - vl) / 0.15;
    const auto &a = row_at(r, 5.0), &b = row_at(r, 10.0);
    const double w_sim = (b.heading_unwrapped_rad - a.heading_unwrapped_rad) / (b.time_s - a.time_s);
    EXPECT_GT(w_sim, 0.0);
    EXPECT_NEAR(w_sim, w, 0.01 * w);
    // The odometry (which believes the same geometry here) sees the turn too.
    EXPECT_NEAR(b.odo_heading_unwrapped_rad - a.odo_heading_unwrapped_rad, w * (b.time_s - a.time_s),
                0.02 * w * (b.time_s - a.time_s));
}

TEST(SimValidation, AWallStopsTheRobot)
{
    // A wall column at x in [2.0, 2.5]; the robot (radius 0.1) starts at x = 1.
    std::vector<uint8_t> walls(6 * 4, 0);
    for (int j = 0; j < 4; ++j) walls[j * 6 + 4] = 1;
    auto cfg = fixture_config();
    cfg.right_motor = cfg.left_motor;  // a symmetric plant drives straight at the wall
    cfg.right_motor.polarity = -1;
    cfg.world = {walls.data(), 6, 4, 0.5, 0.0, 0.0};
    cfg.initial_x_m = 1.0;
    cfg.initial_y_m = 1.0;
    auto r = run_sim(cfg, {command_at(0.0, fixture_pwm(0.6, 0.6))}, 8.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    for (const auto &row : r.rows) {
        ASSERT_LE(row.x_m, 2.0 - 0.1 + 1e-9) << row.time_s;  // never passes through
    }
    const auto &end = r.rows.back();
    EXPECT_NEAR(end.x_m, 1.9, 1e-6);
    EXPECT_EQ(end.collisions, 1.0);
    EXPECT_EQ(end.in_contact, 1.0);
    // At 0.35 m/s the 0.9 m gap closes by t ~ 2.7 s: in contact ~5 s of the 8.
    EXPECT_GT(end.contact_time_s, 4.0);
    EXPECT_LT(end.contact_time_s, 6.0);
    // Stopped: the motors stall (the mat's grip holds the wheels), the
    // encoders stop, and so does the odometry.
    EXPECT_LT(std::fabs(end.rim_left_m_s), 0.01);
    EXPECT_LT(std::fabs(end.measured_left_m_s), 0.01);
    EXPECT_NEAR(end.odo_x_m, row_at(r, 7.0).odo_x_m, 2e-4);  // about one count (0.17 mm)

    // #105's own lines veer right: it meets the wall at an angle and slides
    // along it (no wall friction is modelled), still never through it.
    cfg = fixture_config();
    cfg.world = {walls.data(), 6, 4, 0.5, 0.0, 0.0};
    cfg.initial_x_m = 1.0;
    cfg.initial_y_m = 1.0;
    auto slide = run_sim(cfg, {command_at(0.0, fixture_pwm(0.6, 0.6))}, 8.0);
    for (const auto &row : slide.rows) ASSERT_LE(row.x_m, 1.9 + 1e-9) << row.time_s;
    EXPECT_EQ(slide.rows.back().collisions, 1.0);
    EXPECT_LT(slide.rows.back().y_m, row_at(slide, 3.5).y_m - 0.005);
}

TEST(SimValidation, OnSandOpenLoopErrorGrowsWhileClosedLoopConverges)
{
    const double sp = 0.3;
    auto sand = fixture_config();
    sand.initial_terrain = BOTLAB_SIM_TERRAIN_SAND;
    const auto open = fixture_wheels(BOTLAB_DRIVE_OPEN_LOOP, sp, sp);
    const auto pid = fixture_wheels(BOTLAB_DRIVE_WHEEL_PID, sp, sp);

    // The report's wheel gains (Kp 1.2, Ki 0.4) integrate the missing duty
    // slowly, ~ (Kp + slope) / Ki = 6.6 s: look at 25-30 s.
    auto mat_open = run_sim(fixture_config(), {command_at(0.0, open)}, 30.0);
    auto sand_open = run_sim(sand, {command_at(0.0, open)}, 30.0);
    auto sand_pid = run_sim(sand, {command_at(0.0, pid)}, 30.0);
    ASSERT_EQ(sand_pid.status, BOTLAB_OK);

    auto speed = [](const SimRun &r) {
        return mean_over(r, 25.0, 30.0, [](const auto &w) { return 0.5 * (w.rim_left_m_s + w.rim_right_m_s); });
    };
    const double err_mat = std::fabs(speed(mat_open) - sp);
    const double err_sand = std::fabs(speed(sand_open) - sp);
    // On the mat the feed-forward is the plant's own line: exact but for the
    // core's float arithmetic.
    EXPECT_LT(err_mat, 0.002 * sp);
    // On sand the extra rolling resistance costs F_rr tau / m_eq per wheel:
    // 0.1 * (1.5 * 9.80665 * 0.8 / 2) * 0.1 / (0.75 + 0.2) = 0.06194 m/s.
    const double loss = 0.1 * (FIX_MASS_KG * BOTLAB_SIM_GRAVITY_M_S2 * FIX_LOAD_FRACTION / 2.0) * FIX_TAU_S /
                        (FIX_MASS_KG / 2.0 + FIX_RIM_MASS_KG);
    EXPECT_NEAR(err_sand, loss, 0.01 * loss);
    EXPECT_GT(err_sand, 20 * err_mat);
    // Closed loop: the wheels' PID finds the extra duty; the measured speed
    // converges to the set-point.
    const double measured = mean_over(sand_pid, 25.0, 30.0, [](const auto &w) {
        return 0.5 * (w.measured_left_m_s + w.measured_right_m_s);
    });
    EXPECT_NEAR(measured, sp, 0.01 * sp);
    // ...and was still closing in: the error at 5 s is larger.
    const double early = mean_over(sand_pid, 4.0, 5.0, [](const auto &w) { return w.rim_left_m_s; });
    EXPECT_GT(std::fabs(early - sp), std::fabs(speed(sand_pid) - sp));
    EXPECT_NEAR(speed(sand_pid), sp, 0.01 * sp);
    // ...while the ground, carrying F_rr, creeps by s = c_rr / C_s = 0.1 / 8.
    const auto &end = sand_pid.rows.back();
    EXPECT_NEAR(end.ground_left_m_s, end.rim_left_m_s * (1.0 - 0.1 / 8.0), 0.003 * sp);
}

TEST(SimValidation, AFrozenGyroRepeatsItsValue)
{
    auto cfg = fixture_config();
    cfg.imu.noise_density_rad_s_sqrt_hz = 0.002;
    auto r = run_sim(cfg, {command_at(0.0, fixture_pwm(-0.5, 0.5)),
                           value_event_at(2.0, BOTLAB_SIM_EVENT_IMU_FAULT, BOTLAB_SIM_IMU_FREEZE)},
                     4.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    const double frozen = row_at(r, 2.0).gyro_z_rad_s;
    EXPECT_GT(std::fabs(frozen), 1.0);  // spinning: ~ -(0.28 + 0.27) / 0.15 rad/s... but counter-clockwise
    int ticks = 0;
    for (const auto &row : r.rows) {
        if (row.time_s <= 2.0 + 1e-9) continue;
        EXPECT_EQ(row.gyro_z_rad_s, frozen) << row.time_s;  // bit for bit
        EXPECT_EQ(row.gyro_new, 2.0);                        // samples still arrive at 100 Hz
        ++ticks;
    }
    EXPECT_EQ(ticks, 100);
    // The truth keeps turning.
    EXPECT_GT(std::fabs(r.rows.back().heading_unwrapped_rad - row_at(r, 2.0).heading_unwrapped_rad), 1.0);
}

TEST(SimValidation, SameSeedSameBitsOtherSeedOtherNoise)
{
    auto cfg = fixture_config();
    cfg.imu.noise_density_rad_s_sqrt_hz = 0.002;
    cfg.imu.bias_drift_rad_s_sqrt_s = 1e-4;
    cfg.jitter_std_s = 0.0005;
    cfg.left_rub = {0.3, 0.5, 0.2};
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3, 0.5))};
    auto a = run_sim(cfg, ev, 10.0);
    auto b = run_sim(cfg, ev, 10.0);
    ASSERT_EQ(a.rows.size(), b.rows.size());
    EXPECT_EQ(std::memcmp(a.rows.data(), b.rows.data(), a.rows.size() * sizeof(botlab_sim_log_row_t)), 0);
    cfg.seed = 2;
    auto c = run_sim(cfg, ev, 10.0);
    int gyro_differs = 0, dt_differs = 0;
    for (size_t i = 0; i < std::min(a.rows.size(), c.rows.size()); ++i) {
        gyro_differs += a.rows[i].gyro_z_rad_s != c.rows[i].gyro_z_rad_s;
        dt_differs += a.rows[i].measured_dt_s != c.rows[i].measured_dt_s;
    }
    EXPECT_GT(gyro_differs, 400);
    EXPECT_GT(dt_differs, 400);
}

// --- The rest of the plant through the sim ----------------------------------

TEST(Sim, TrueGeometryIsWhereOdometryErrorComesFrom)
{
    // The core believes r = 0.042 on both wheels; the left is really 0.0425.
    // Open-loop PWM straight: both rims turn at the same angular rate only
    // if... so compare distances instead: the core's arc is r_nominal * phi,
    // the truth r_true * phi.  Over the run the left truth/odometry ratio is
    // 0.0425 / 0.042.
    auto cfg = fixture_config();
    cfg.left_wheel_radius_m = 0.0425;
    auto r = run_sim(cfg, {command_at(0.0, fixture_pwm(0.5, 0.5))}, 5.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    const auto &end = r.rows.back();
    const double true_left_m = end.wheel_angle_left_rad * 0.0425;
    const double core_left_m = static_cast<double>(static_cast<int64_t>(end.count_left)) * kTwoPi / 1560.0 * 0.042;
    EXPECT_NEAR(true_left_m / core_left_m, 0.0425 / 0.042, 2e-3);
    // The true heading and the odometry's heading part ways.
    EXPECT_GT(std::fabs(end.heading_unwrapped_rad - end.odo_heading_unwrapped_rad), 0.05);
}

TEST(Sim, CounterWrapIsInvisibleToTheCore)
{
    auto base = fixture_config();
    auto wrap = base;
    wrap.left_encoder.initial_count = 0xFFFFFFFFu - 500u;
    wrap.right_encoder.initial_count = 300u;  // counts down: wraps below 0
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_body(BOTLAB_DRIVE_WHEEL_PID, 0.3, 0.0))};
    auto a = run_sim(base, ev, 3.0);
    auto b = run_sim(wrap, ev, 3.0);
    ASSERT_EQ(a.rows.size(), b.rows.size());
    for (size_t i = 0; i < a.rows.size(); ++i) {
        ASSERT_EQ(a.rows[i].odo_x_m, b.rows[i].odo_x_m);
        ASSERT_EQ(a.rows[i].measured_left_m_s, b.rows[i].measured_left_m_s);
    }
    EXPECT_LT(b.rows.back().count_left, 1e6);  // it did wrap
}

TEST(Sim, JitterReachesTheCoreAsMeasuredDt)
{
    auto cfg = fixture_config();
    cfg.jitter_std_s = 0.001;
    auto r = run_sim(cfg, {command_at(0.0, fixture_pwm(0.5, 0.5))}, 20.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    double sum = 0.0, sum2 = 0.0;
    int n = 0;
    for (size_t i = 1; i < r.rows.size(); ++i) {
        const double dt = r.rows[i].measured_dt_s;
        // The board measures the real interval (to 1 us, as a float).
        ASSERT_NEAR(dt, r.rows[i].time_s - r.rows[i - 1].time_s, 1e-6 + 1e-7);
        sum += dt;
        sum2 += dt * dt;
        ++n;
    }
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    EXPECT_NEAR(mean, 0.02, 1e-5);
    EXPECT_NEAR(sd, 0.001 * std::sqrt(2.0), 0.1 * 0.001 * std::sqrt(2.0));
    // Speed uses the measured dt, so jitter does not become speed error.
    const double ml = mean_over(r, 10.0, 20.0, [](const auto &w) { return w.measured_left_m_s; });
    EXPECT_NEAR(ml, line_speed(FIX_LF_SLOPE, FIX_LF_INTERCEPT, 0.5), 0.005);
}

TEST(Sim, BatterySagsDrainsAndSlowsTheRobot)
{
    auto cfg = fixture_config();
    cfg.battery = {12.6, 11.4, 12.0, 0.2, 0.01, 0.5, 0.5};  // a tiny 10 mAh pack
    auto r = run_sim(cfg, {command_at(0.0, fixture_pwm(0.8, 0.8))}, 20.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    const auto &early = row_at(r, 2.0), &late = r.rows.back();
    // Drawing > 0.5 A idle: 20 s of it is > 10 mAs/3.6 = 2.8 mAh, > 27 % of the pack.
    EXPECT_LT(late.battery_charge, 0.5 - 0.27 * 0.5 * 0.0 - 0.13);
    EXPECT_LT(late.battery_v, early.battery_v);
    // Steady state scales with the voltage: v = (0.8 V/V_nom - c) / slope.
    const double v_expected = line_speed(FIX_LF_SLOPE, FIX_LF_INTERCEPT, 0.8 * late.battery_v / 12.0);
    EXPECT_NEAR(late.rim_left_m_s, v_expected, 0.003);
    EXPECT_LT(late.rim_left_m_s, early.rim_left_m_s);
}

TEST(Sim, TerrainChangesAtATimeAndOverARegion)
{
    auto cfg = fixture_config();
    auto r = run_sim(cfg, {command_at(0.0, fixture_pwm(0.6, 0.6)),
                           value_event_at(3.0, BOTLAB_SIM_EVENT_TERRAIN, BOTLAB_SIM_TERRAIN_SAND)},
                     6.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    EXPECT_EQ(row_at(r, 2.9).terrain_left, BOTLAB_SIM_TERRAIN_MAT);
    EXPECT_EQ(row_at(r, 3.1).terrain_left, BOTLAB_SIM_TERRAIN_SAND);
    EXPECT_LT(r.rows.back().rim_left_m_s, row_at(r, 2.9).rim_left_m_s - 0.05);

    // A sand strip across the path from x = 1 to 1.5, under the wheels only
    // there (a symmetric plant drives straight along y = 0).
    botlab_sim_region_t strip{1.0, -5.0, 1.5, 5.0, BOTLAB_SIM_TERRAIN_SAND};
    cfg.right_motor = cfg.left_motor;
    cfg.right_motor.polarity = -1;
    cfg.regions = &strip;
    cfg.region_count = 1;
    auto s = run_sim(cfg, {command_at(0.0, fixture_pwm(0.6, 0.6))}, 8.0);
    ASSERT_EQ(s.status, BOTLAB_OK);
    bool on_sand = false, after = false;
    for (const auto &row : s.rows) {
        const bool inside = row.x_m > 1.0 + 1e-3 && row.x_m < 1.5 - 1e-3;
        if (inside) {
            EXPECT_EQ(row.terrain_left, BOTLAB_SIM_TERRAIN_SAND);
            on_sand = true;
        }
        if (row.x_m > 1.51) {
            EXPECT_EQ(row.terrain_right, BOTLAB_SIM_TERRAIN_MAT);
            after = true;
        }
        EXPECT_NEAR(row.y_m, 0.0, 1e-9);
    }
    EXPECT_TRUE(on_sand);
    EXPECT_TRUE(after);
    // On the strip the wheels run slower by F_rr tau / m_eq = 0.0619 m/s.
    const double free_v = line_speed(FIX_LF_SLOPE, FIX_LF_INTERCEPT, 0.6);
    for (const auto &row : s.rows) {
        if (row.x_m > 1.3 && row.x_m < 1.5) EXPECT_NEAR(row.rim_left_m_s, free_v - 0.0619, 0.002);
    }
}

TEST(Sim, RubbingSlowsTheWheelInEpisodes)
{
    auto cfg = fixture_config();
    cfg.left_rub = {0.4, 1.0, 0.5};
    auto r = run_sim(cfg, {command_at(0.0, fixture_pwm(0.6, 0.6))}, 30.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    // While rubbing the target is lower by F tau / m_eq = 0.4 * 0.1 / 0.95 =
    // 0.0421 m/s: the speed dips towards it (episodes of mean 0.5 s = 5 tau),
    // never below it.
    const double free_v = line_speed(FIX_LF_SLOPE, FIX_LF_INTERCEPT, 0.6);
    double slowest = free_v;
    int rubbing = 0;
    for (const auto &row : r.rows) {
        rubbing += row.rub_left_n > 0.0;
        if (row.time_s > 1.0) slowest = std::min(slowest, row.rim_left_m_s);
        ASSERT_EQ(row.rub_right_n, 0.0);
    }
    EXPECT_GT(rubbing, 100);
    EXPECT_GT(slowest, free_v - 0.4 * 0.1 / 0.95 - 1e-6);
    EXPECT_LT(slowest, free_v - 0.5 * 0.4 * 0.1 / 0.95);
}

TEST(Sim, IncrementalAdvanceEqualsOneRun)
{
    auto cfg = fixture_config();
    cfg.jitter_std_s = 0.0007;
    cfg.imu.noise_density_rad_s_sqrt_hz = 0.002;
    const auto cmd = fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.25, 0.4);
    auto whole = run_sim(cfg, {command_at(0.0, cmd)}, 4.0);

    std::unique_ptr<botlab_sim_t> sim(new botlab_sim_t());
    ASSERT_EQ(botlab_sim_init(sim.get(), &cfg), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_command(sim.get(), &cmd), BOTLAB_OK);
    std::vector<botlab_sim_log_row_t> rows;
    for (int k = 0; k < 200; ++k) {
        botlab_sim_log_row_t buf[8];
        uint32_t n = 0;
        ASSERT_EQ(botlab_sim_advance(sim.get(), 0.02, buf, 8, &n), BOTLAB_OK);
        rows.insert(rows.end(), buf, buf + n);
    }
    ASSERT_EQ(rows.size(), whole.rows.size());
    EXPECT_EQ(std::memcmp(rows.data(), whole.rows.data(), rows.size() * sizeof(rows[0])), 0);
    EXPECT_NEAR(botlab_sim_time_s(sim.get()), 4.0, 1e-12);
    EXPECT_EQ(std::memcmp(botlab_sim_last_row(sim.get()), &rows.back(), sizeof(rows[0])), 0);
}

TEST(Sim, ResetRepeatsTheRun)
{
    auto cfg = fixture_config();
    cfg.imu.noise_density_rad_s_sqrt_hz = 0.002;
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_pwm(0.5, 0.3))};
    auto r = run_sim(cfg, ev, 2.0);
    botlab_sim_reset(r.sim.get());
    std::vector<botlab_sim_log_row_t> again(r.rows.size() + 3);
    uint32_t n = 0;
    ASSERT_EQ(botlab_sim_run(r.sim.get(), ev.data(), 1, 2.0, again.data(), static_cast<uint32_t>(again.size()), &n),
              BOTLAB_OK);
    ASSERT_EQ(n, r.rows.size());
    EXPECT_EQ(std::memcmp(again.data(), r.rows.data(), n * sizeof(again[0])), 0);
}

TEST(Sim, OneRowPerTickAndTheBoundHolds)
{
    auto cfg = fixture_config();
    auto r = run_sim(cfg, {}, 1.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    ASSERT_EQ(r.rows.size(), 51u);  // ticks at 0, 0.02, ..., 1.0
    for (size_t i = 0; i < r.rows.size(); ++i) EXPECT_NEAR(r.rows[i].time_s, 0.02 * i, 1e-12);
    EXPECT_EQ(r.rows[0].mode, -1.0);  // no command yet
    cfg.jitter_std_s = 1.0;  // every offset at its +-T/4 clamp
    auto j = run_sim(cfg, {}, 10.0);
    ASSERT_EQ(j.status, BOTLAB_OK);
    EXPECT_LE(j.rows.size(), botlab_sim_max_rows(j.sim.get(), 10.0));
}

TEST(Sim, AdvanceRefusesBadDurationsAndReportsAFullLog)
{
    auto cfg = fixture_config();
    std::unique_ptr<botlab_sim_t> sim(new botlab_sim_t());
    ASSERT_EQ(botlab_sim_init(sim.get(), &cfg), BOTLAB_OK);
    botlab_sim_log_row_t buf[4];
    uint32_t n = 99;
    EXPECT_EQ(botlab_sim_advance(sim.get(), -1.0, buf, 4, &n), BOTLAB_ERR_RANGE);
    EXPECT_EQ(n, 0u);
    EXPECT_EQ(botlab_sim_advance(sim.get(), NAN, buf, 4, &n), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_sim_advance(sim.get(), 1.0, nullptr, 4, &n), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_sim_time_s(sim.get()), 0.0);
    // 0.2 s has 11 ticks; 4 fit: logged, and the whole 0.2 s still ran.
    EXPECT_EQ(botlab_sim_advance(sim.get(), 0.2, buf, 4, &n), BOTLAB_ERR_RANGE);
    EXPECT_EQ(n, 4u);
    EXPECT_NEAR(botlab_sim_time_s(sim.get()), 0.2, 1e-12);
    EXPECT_EQ(botlab_sim_advance(sim.get(), 0.0, nullptr, 0, &n), BOTLAB_OK);
    EXPECT_EQ(botlab_sim_advance(sim.get(), 0.1, nullptr, 0, &n), BOTLAB_ERR_RANGE);  // no log: dropped rows
}

TEST(Sim, EventsAreValidated)
{
    std::vector<botlab_sim_event_t> ev{command_at(1.0, fixture_pwm(0.1, 0.1)), command_at(0.5, fixture_pwm(0, 0))};
    auto check = [](const botlab_sim_event_t *events, uint32_t count) {
        botlab_field_path_t where{};
        const botlab_status_t st = botlab_sim_validate_events(events, count, &where);
        return std::make_pair(st, std::string(where.path));
    };
    EXPECT_EQ(check(ev.data(), 2), std::make_pair(BOTLAB_ERR_LIMITS, std::string("events[1].time_s")));
    ev = {command_at(-1.0, fixture_pwm(0, 0))};
    EXPECT_EQ(check(ev.data(), 1), std::make_pair(BOTLAB_ERR_RANGE, std::string("events[0].time_s")));
    ev = {command_at(NAN, fixture_pwm(0, 0))};
    EXPECT_EQ(check(ev.data(), 1), std::make_pair(BOTLAB_ERR_NONFINITE, std::string("events[0].time_s")));
    ev = {command_at(0.0, fixture_pwm(NAN, 0))};
    EXPECT_EQ(check(ev.data(), 1), std::make_pair(BOTLAB_ERR_NONFINITE, std::string("events[0].command")));
    auto e = command_at(0.0, fixture_pwm(0, 0));
    e.command.mode = static_cast<botlab_drive_mode_t>(9);
    EXPECT_EQ(check(&e, 1), std::make_pair(BOTLAB_ERR_MODE, std::string("events[0].command.mode")));
    ev = {command_at(0.0, fixture_pwm(0, 0)), command_at(0.1, fixture_pwm(0, 0)),
          value_event_at(0.2, BOTLAB_SIM_EVENT_IMU_FAULT, 7)};
    EXPECT_EQ(check(ev.data(), 3), std::make_pair(BOTLAB_ERR_MODE, std::string("events[2].value")));
    ev = {value_event_at(0.0, BOTLAB_SIM_EVENT_TERRAIN, -1)};
    EXPECT_EQ(check(ev.data(), 1), std::make_pair(BOTLAB_ERR_MODE, std::string("events[0].value")));
    ev = {value_event_at(0.0, BOTLAB_SIM_EVENT_FIRST_FAULT + static_cast<int32_t>(botlab_sim_fault_count()),
                         0)};  // the first unknown kind, past the fault table's last row
    EXPECT_EQ(check(ev.data(), 1), std::make_pair(BOTLAB_ERR_MODE, std::string("events[0].kind")));
    EXPECT_EQ(check(nullptr, 1), std::make_pair(BOTLAB_ERR_NULL, std::string("events")));
    EXPECT_EQ(check(nullptr, 0), std::make_pair(BOTLAB_OK, std::string("")));
}

TEST(Sim, ConfigIsValidatedNamingTheFullPath)
{
    struct Case {
        void (*edit)(botlab_sim_config_t &);
        botlab_status_t status;
        const char *path;
    };
    const Case cases[] = {
        {[](botlab_sim_config_t &c) { c.physics_rate_hz = 0; }, BOTLAB_ERR_PERIOD, "physics_rate_hz"},
        {[](botlab_sim_config_t &c) { c.physics_rate_hz = 20; }, BOTLAB_ERR_PERIOD, "physics_rate_hz"},
        {[](botlab_sim_config_t &c) { c.jitter_std_s = -1; }, BOTLAB_ERR_RANGE, "jitter_std_s"},
        {[](botlab_sim_config_t &c) { c.control_rate_hz = 0; }, BOTLAB_ERR_PERIOD, "control_rate_hz"},
        {[](botlab_sim_config_t &c) { c.control_rate_hz = 25; }, BOTLAB_ERR_PERIOD, "control_rate_hz"},
        {[](botlab_sim_config_t &c) { c.control_rate_hz = NAN; }, BOTLAB_ERR_NONFINITE, "control_rate_hz"},
        {[](botlab_sim_config_t &c) { c.timer_resolution_s = NAN; }, BOTLAB_ERR_NONFINITE, "timer_resolution_s"},
        {[](botlab_sim_config_t &c) { c.left_wheel_radius_m = 0; }, BOTLAB_ERR_RADIUS, "left_wheel_radius_m"},
        {[](botlab_sim_config_t &c) { c.right_wheel_radius_m = -1; }, BOTLAB_ERR_RADIUS, "right_wheel_radius_m"},
        {[](botlab_sim_config_t &c) { c.wheel_base_m = 0; }, BOTLAB_ERR_BASE, "wheel_base_m"},
        {[](botlab_sim_config_t &c) { c.body_radius_m = 0; }, BOTLAB_ERR_RADIUS, "body_radius_m"},
        {[](botlab_sim_config_t &c) { c.mass_kg = 0; }, BOTLAB_ERR_RANGE, "mass_kg"},
        {[](botlab_sim_config_t &c) { c.drive_load_fraction = 1.5; }, BOTLAB_ERR_RANGE, "drive_load_fraction"},
        {[](botlab_sim_config_t &c) { c.rim_mass_kg = 0; }, BOTLAB_ERR_RANGE, "rim_mass_kg"},
        {[](botlab_sim_config_t &c) { c.left_motor.tau_s = 0; }, BOTLAB_ERR_GAIN, "left_motor.tau_s"},
        {[](botlab_sim_config_t &c) { c.right_motor.forward.slope = 0; }, BOTLAB_ERR_CALIBRATION, "right_motor.forward.slope"},
        {[](botlab_sim_config_t &c) { c.left_encoder.polarity = 0; }, BOTLAB_ERR_POLARITY, "left_encoder.polarity"},
        {[](botlab_sim_config_t &c) { c.right_encoder.counts_per_rev = 0; }, BOTLAB_ERR_RESOLUTION, "right_encoder.counts_per_rev"},
        {[](botlab_sim_config_t &c) { c.left_rub.force_n = -1; }, BOTLAB_ERR_RANGE, "left_rub.force_n"},
        {[](botlab_sim_config_t &c) { c.battery.nominal_voltage_v = 0; }, BOTLAB_ERR_RANGE, "battery.nominal_voltage_v"},
        {[](botlab_sim_config_t &c) { c.battery.capacity_ah = -1; }, BOTLAB_ERR_RANGE, "battery.capacity_ah"},
        {[](botlab_sim_config_t &c) { c.imu.sample_rate_hz = 0; }, BOTLAB_ERR_PERIOD, "imu.sample_rate_hz"},
        {[](botlab_sim_config_t &c) { c.imu.sample_rate_hz = 2000; }, BOTLAB_ERR_RANGE, "imu.sample_rate_hz"},
        {[](botlab_sim_config_t &c) { c.terrains[BOTLAB_SIM_TERRAIN_SAND].traction = 0; }, BOTLAB_ERR_RANGE, "sand.traction"},
        {[](botlab_sim_config_t &c) { c.initial_terrain = 3; }, BOTLAB_ERR_MODE, "initial_terrain"},
        {[](botlab_sim_config_t &c) { c.region_count = 1; }, BOTLAB_ERR_NULL, "regions"},
        {[](botlab_sim_config_t &c) { c.initial_heading_rad = INFINITY; }, BOTLAB_ERR_NONFINITE, "initial_heading_rad"},
        {[](botlab_sim_config_t &c) { c.firmware.dt_s = 0; }, BOTLAB_ERR_PERIOD, "firmware.dt_s"},
        {[](botlab_sim_config_t &c) { c.firmware.left_motor_polarity = 0; }, BOTLAB_ERR_POLARITY, "firmware.left_motor_polarity"},
        {[](botlab_sim_config_t &c) { c.firmware.drive.gains.left_wheel.kp = -1; }, BOTLAB_ERR_GAIN,
         "firmware.drive.gains.left_wheel.kp"},
    };
    for (const auto &c : cases) {
        auto cfg = fixture_config();
        c.edit(cfg);
        const auto r = botlab_test::refusal(botlab_sim_validate, cfg);
        EXPECT_EQ(r.status, c.status) << c.path;
        EXPECT_EQ(r.path, c.path);
        std::unique_ptr<botlab_sim_t> sim(new botlab_sim_t());
        EXPECT_EQ(botlab_sim_init(sim.get(), &cfg), c.status);
    }
    static const botlab_sim_region_t bad_regions[] = {{0, 0, 1, 1, 0}, {0, 0, 1, -1, 0}};
    auto cfg = fixture_config();
    cfg.regions = bad_regions;
    cfg.region_count = 2;
    EXPECT_EQ(botlab_test::refusal(botlab_sim_validate, cfg).path, "regions[1].y_max_m");
    cfg = fixture_config();
    EXPECT_EQ(botlab_test::refusal(botlab_sim_validate, cfg).status, BOTLAB_OK);
    EXPECT_EQ(botlab_test::refusal(botlab_sim_validate, cfg).path, "");
    EXPECT_EQ(botlab_sim_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
}

TEST(Sim, DefaultConfigIsValid)
{
    auto cfg = botlab_sim_default_config();
    EXPECT_EQ(botlab_test::refusal(botlab_sim_validate, cfg).status, BOTLAB_OK);
    EXPECT_EQ(cfg.terrains[BOTLAB_SIM_TERRAIN_SAND].traction, 0.45);
    EXPECT_EQ(cfg.seed, 1u);
}

TEST(Sim, ImmediateActions)
{
    auto cfg = fixture_config();
    std::unique_ptr<botlab_sim_t> sim(new botlab_sim_t());
    ASSERT_EQ(botlab_sim_init(sim.get(), &cfg), BOTLAB_OK);
    EXPECT_EQ(botlab_sim_set_terrain(sim.get(), 3), BOTLAB_ERR_MODE);
    EXPECT_EQ(botlab_sim_set_terrain(sim.get(), BOTLAB_SIM_TERRAIN_ASPHALT), BOTLAB_OK);
    EXPECT_EQ(botlab_sim_set_imu_fault(sim.get(), 9), BOTLAB_ERR_MODE);
    EXPECT_EQ(botlab_sim_set_imu_fault(sim.get(), BOTLAB_SIM_IMU_NEVER_STARTS), BOTLAB_OK);
    const auto cmd = fixture_pwm(0.5, 0.5);
    ASSERT_EQ(botlab_sim_command(sim.get(), &cmd), BOTLAB_OK);
    botlab_sim_reset_odometry(sim.get(), 1.0f, 2.0f, 0.5f);
    botlab_sim_log_row_t buf[60];
    uint32_t n = 0;
    ASSERT_EQ(botlab_sim_advance(sim.get(), 1.0, buf, 60, &n), BOTLAB_OK);
    EXPECT_EQ(buf[n - 1].terrain_left, BOTLAB_SIM_TERRAIN_ASPHALT);
    EXPECT_EQ(buf[n - 1].gyro_valid, 0.0);
    EXPECT_EQ(buf[n - 1].mode, BOTLAB_DRIVE_PWM);
    // The odometry started from (1, 2, 0.5) and moved along 0.5 rad.
    EXPECT_GT(buf[n - 1].odo_x_m, 1.0);
    EXPECT_GT(buf[n - 1].odo_y_m, 2.0);
}

TEST(Sim, TheGyroReachesTheCoreAndItsFaultsAreSeen)
{
    auto cfg = fixture_config();
    cfg.imu.noise_density_rad_s_sqrt_hz = 0.002;  // a live gyro always shows noise
    cfg.firmware.heading_source = BOTLAB_HEADING_GYRODOMETRY;
    cfg.firmware.imu_health = {0.5f, 0.1f, 3u, 34.9f, 5u};
    cfg.firmware.gyro_bias = botlab_gyro_bias_default_config();
    cfg.firmware.gyro_bias.dt_s = 0.02f;
    cfg.firmware.gyrodometry = botlab_gyrodometry_report_config(0.02f);
    const auto spin = fixture_pwm(-0.4, 0.4);
    struct Case { int32_t fault; botlab_imu_state_t state; };
    for (const Case c : {Case{BOTLAB_SIM_IMU_OK, BOTLAB_IMU_OK}, Case{BOTLAB_SIM_IMU_FREEZE, BOTLAB_IMU_FROZEN},
                         Case{BOTLAB_SIM_IMU_STOP, BOTLAB_IMU_STALE},
                         Case{BOTLAB_SIM_IMU_NEVER_STARTS, BOTLAB_IMU_NOT_STARTED}}) {
        std::vector<botlab_sim_event_t> ev{command_at(0.0, spin)};
        if (c.fault != BOTLAB_SIM_IMU_OK) {
            ev.push_back(value_event_at(c.fault == BOTLAB_SIM_IMU_NEVER_STARTS ? 0.0 : 1.0,
                                        BOTLAB_SIM_EVENT_IMU_FAULT, c.fault));
        }
        auto r = run_sim(cfg, ev, 2.0);
        ASSERT_EQ(r.status, BOTLAB_OK);
        EXPECT_EQ(r.rows.back().imu_state, c.state) << c.fault;
        if (c.fault == BOTLAB_SIM_IMU_OK) {
            // A live, healthy gyro is trusted; its increment is the turn rate
            // times the period (the true rate here is (v_R - v_L) / b).
            const auto &row = r.rows.back();
            EXPECT_EQ(row.imu_trusted, 1.0);
            const double rate = (row.ground_right_m_s - row.ground_left_m_s) / 0.15;
            EXPECT_NEAR(row.dtheta_gyro_rad, rate * 0.02, 0.05 * std::fabs(rate * 0.02));
        }
    }
}

TEST(Sim, AHandTurnsTheBodyWhileTheEncodersSeeNothing)
{
    // The report's "picked up and spun around": 0.5 s at rest, then turned
    // by hand at 0.8 rad/s for 1 s (1000 physics steps of h = 1 ms), then put
    // down for 0.5 s.  No command: the duties stay 0 and the wheels at rest.
    auto cfg = fixture_config();  // noiseless, bias-free gyro without quantisation
    std::unique_ptr<botlab_sim_t> sim(new botlab_sim_t());
    ASSERT_EQ(botlab_sim_init(sim.get(), &cfg), BOTLAB_OK);
    botlab_sim_log_row_t before[40], during[60], after[40];
    uint32_t n0 = 0, n1 = 0, n2 = 0;
    ASSERT_EQ(botlab_sim_advance(sim.get(), 0.5, before, 40, &n0), BOTLAB_OK);
    EXPECT_EQ(botlab_sim_set_hand_turn(sim.get(), NAN), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_sim_set_hand_turn(sim.get(), INFINITY), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(sim->hand_turn_rad_s, 0.0);  // refused: nothing changed
    ASSERT_EQ(botlab_sim_set_hand_turn(sim.get(), 0.8), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_advance(sim.get(), 1.0, during, 60, &n1), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_set_hand_turn(sim.get(), 0.0), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_advance(sim.get(), 0.5, after, 40, &n2), BOTLAB_OK);
    ASSERT_GT(n0, 0u);
    ASSERT_GT(n1, 10u);
    ASSERT_GT(n2, 0u);
    const auto &end = after[n2 - 1];
    // heading = 0.8 rad/s * 1000 steps * 1 ms = 0.8 rad, about the centre: x, y stay 0
    EXPECT_NEAR(end.heading_unwrapped_rad, 0.8, 1e-9);
    EXPECT_EQ(end.x_m, 0.0);
    EXPECT_EQ(end.y_m, 0.0);
    // The encoders saw nothing, so odometry still believes heading 0 ...
    EXPECT_EQ(end.count_left, before[0].count_left);
    EXPECT_EQ(end.count_right, before[0].count_right);
    EXPECT_EQ(end.odo_heading_unwrapped_rad, 0.0);
    // ... while the gyro, the true rate averaged over its 10 ms period, read
    // 0.8 rad/s in the middle of the turn and 0 again once put down.
    EXPECT_NEAR(during[n1 / 2].gyro_z_rad_s, 0.8, 1e-9);
    EXPECT_NEAR(end.gyro_z_rad_s, 0.0, 1e-9);
    // A reset puts the robot down.
    ASSERT_EQ(botlab_sim_set_hand_turn(sim.get(), 0.8), BOTLAB_OK);
    botlab_sim_reset(sim.get());
    EXPECT_EQ(sim->hand_turn_rad_s, 0.0);
}

TEST(Sim, GyrodometryFollowsAHandTurnThatOdometryCannotSee)
{
    auto cfg = fixture_config();
    cfg.imu.noise_density_rad_s_sqrt_hz = 0.002;  // a live gyro shows noise (the monitor wants it)
    cfg.firmware.heading_source = BOTLAB_HEADING_GYRODOMETRY;
    cfg.firmware.imu_health = botlab_imu_health_default_config();
    cfg.firmware.gyro_bias = botlab_gyro_bias_default_config();
    cfg.firmware.gyro_bias.dt_s = 0.02f;
    cfg.firmware.gyrodometry = botlab_gyrodometry_report_config(0.02f);
    std::unique_ptr<botlab_sim_t> sim(new botlab_sim_t());
    ASSERT_EQ(botlab_sim_init(sim.get(), &cfg), BOTLAB_OK);
    botlab_sim_log_row_t rows[160];
    uint32_t n = 0;
    ASSERT_EQ(botlab_sim_advance(sim.get(), 1.5, rows, 160, &n), BOTLAB_OK);  // the monitor trusts the gyro
    ASSERT_EQ(botlab_sim_set_hand_turn(sim.get(), 0.8), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_advance(sim.get(), 1.0, rows, 160, &n), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_set_hand_turn(sim.get(), 0.0), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_advance(sim.get(), 0.5, rows, 160, &n), BOTLAB_OK);
    const auto &end = rows[n - 1];
    EXPECT_NEAR(end.heading_unwrapped_rad, 0.8, 1e-9);
    // Each tick the gyro's increment, 0.8 rad/s * 20 ms = 0.016 rad, exceeds
    // the report's 0.005 rad threshold over odometry's 0, so the fused heading
    // takes it: 0.8 rad, within one tick at each end of the turn (0.016 rad)
    // and the noise (0.002 * sqrt(100) * 0.02 s * sqrt(50) = 0.003 rad).
    EXPECT_NEAR(end.odo_heading_unwrapped_rad, 0.8, 0.04);
    // The still robot turning at 0.8 rad/s is beyond the bias gate (0.1 rad/s):
    // the turn never leaks into the bias estimate.
    EXPECT_LT(std::fabs(end.gyro_bias_rad_s), 0.01);
}
