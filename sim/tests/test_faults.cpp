// Faults in the simulator (issue 9, "Hardening"): each fault injected
// through the schedule, each with its figure, asserted against a bound
// derived without the fault (closed form, or a second run of the same seed
// without it).  The figures are printed so the reliability page can quote
// them.  Plant: the quiet #105 of sim_fixture.h, core in FRAME_ADVANCED.
#include <gtest/gtest.h>

#include "botlab_test.hpp"
#include <string>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "sim_test_util.hpp"

namespace {

constexpr double kT = 0.02;                                  // control period
constexpr double kCountM = 2.0 * botlab_test::kPi * 0.042 / (20.0 * 78.0); // rim travel per count, 0.169 mm

botlab_sim_event_t fault_at(double t_s, int32_t kind, int32_t value, double amount = 0.0,
                            double duration_s = 0.0)
{
    botlab_sim_event_t e = value_event_at(t_s, kind, value);
    e.amount = amount;
    e.duration_s = duration_s;
    return e;
}

// A command re-sent every every_s from t0 until before t1 (a host streaming
// MBOT_VEL_CMD), as botlab.sim.Schedule.hold does.
void hold(std::vector<botlab_sim_event_t> &ev, double t0, double t1, const botlab_drive_command_t &cmd,
          double every_s = 0.1)
{
    for (double t = t0; t < t1 - 1e-9; t += every_s) ev.push_back(command_at(t, cmd));
}

std::vector<botlab_sim_event_t> sorted(std::vector<botlab_sim_event_t> ev)
{
    std::stable_sort(ev.begin(), ev.end(), [](const auto &a, const auto &b) { return a.time_s < b.time_s; });
    return ev;
}

// The drive's integrals after a tick, read from the core's own state.
struct Integrals {
    double left, right, forward, turn;
};

struct ProbedRun {
    SimRun run;
    std::vector<Integrals> integrals;  // one per row
};

// Runs tick by tick (advance of one period: the ticks fall on physics
// boundaries without jitter) to read the PID integrals after each tick.
ProbedRun run_probed(const botlab_sim_config_t &cfg, const std::vector<botlab_sim_event_t> &events,
                     double duration_s)
{
    ProbedRun p;
    p.run.status = botlab_sim_init(p.run.sim.get(), &cfg);
    if (p.run.status != BOTLAB_OK) return p;
    p.run.status = botlab_sim_set_schedule(p.run.sim.get(), events.data(), static_cast<uint32_t>(events.size()));
    if (p.run.status != BOTLAB_OK) return p;
    const int n = static_cast<int>(std::lround(duration_s / kT));
    botlab_sim_log_row_t buf[4];
    for (int k = 0; k < n; ++k) {
        uint32_t rows = 0;
        const botlab_status_t st = botlab_sim_advance(p.run.sim.get(), kT, buf, 4, &rows);
        if (st != BOTLAB_OK) {
            p.run.status = st;
            return p;
        }
        const botlab_drive_t &d = p.run.sim->fw.drive;
        for (uint32_t i = 0; i < rows; ++i) {
            p.run.rows.push_back(buf[i]);
            p.integrals.push_back({d.left_pid.integral, d.right_pid.integral, d.forward_pid.integral,
                                   d.turn_pid.integral});
        }
    }
    return p;
}

bool row_finite(const botlab_sim_log_row_t &r)
{
    const double *v = &r.time_s;
    for (int i = 0; i < BOTLAB_SIM_LOG_COLUMNS; ++i) {
        if (!std::isfinite(v[i])) return false;
    }
    return true;
}

size_t index_at(const SimRun &r, double t_s)
{
    for (size_t i = 0; i < r.rows.size(); ++i) {
        if (r.rows[i].time_s >= t_s - 1e-9) return i;
    }
    return r.rows.size();
}

double pose_gap_m(const botlab_sim_log_row_t &a, const botlab_sim_log_row_t &b)
{
    return std::hypot(a.odo_x_m - b.odo_x_m, a.odo_y_m - b.odo_y_m);
}

// The first time from t0 on after which |v_meas - v_sp| stays within band
// until t1 (the end of the window); NaN if never.
double settle_time_s(const SimRun &r, double t0, double t1, double v_sp, double band)
{
    double settled = NAN;
    for (const auto &row : r.rows) {
        if (row.time_s < t0 - 1e-9 || row.time_s > t1 + 1e-9) continue;
        const double v = 0.5 * (row.measured_left_m_s + row.measured_right_m_s);
        if (std::fabs(v - v_sp) > band) {
            settled = NAN;
        } else if (std::isnan(settled)) {
            settled = row.time_s - t0;
        }
    }
    return settled;
}

botlab_sim_config_t straight_config()
{
    // A symmetric plant (both wheels on #105's left line) so the reference
    // run drives straight and the figures are the fault's alone.
    botlab_sim_config_t cfg = fixture_config();
    cfg.right_motor = cfg.left_motor;
    cfg.right_motor.polarity = -1;
    cfg.firmware.drive.right_calibration = cfg.firmware.drive.left_calibration;
    return cfg;
}

} // namespace

// --- 1. The command stream stops ------------------------------------------
// The drive ages a command by dt_s per tick, counting the tick that takes it
// (drive.h): the k-th tick after it sees age k T and the first zero-duty tick
// is the first k with k T > timeout.  With the command arriving between two
// ticks (off the grid, as a message does) the first tick that sees it is the
// next grid point t1, so the duties are zero from t1 + (k0 - 1) T,
// k0 = floor(timeout / T) + 1: after the timeout, and at most one control
// period plus the arrival's offset after it.
TEST(Faults, CommandStreamStopsAndTheMotorsAreAtZeroWithinTheTimeoutPlusOneTick)
{
    auto cfg = straight_config();
    const double timeout_s = 0.25;
    cfg.firmware.drive.command_timeout_s = static_cast<float>(timeout_s);
    const double t_last = 3.005;  // the last command, 5 ms after a tick
    std::vector<botlab_sim_event_t> ev;
    hold(ev, 0.005, t_last + 0.05, fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3, 0.0));
    ASSERT_NEAR(ev.back().time_s, t_last, 1e-9);
    auto r = run_sim(cfg, ev, 6.0);
    ASSERT_EQ(r.status, BOTLAB_OK);

    const double t_seen = 3.02;  // the first tick at or after t_last
    const int k0 = static_cast<int>(std::floor(timeout_s / kT)) + 1;
    const double t_zero_expected = t_seen + (k0 - 1) * kT;
    double t_zero = NAN;
    for (const auto &row : r.rows) {
        if (row.time_s < t_last) continue;
        if (std::isnan(t_zero) && row.duty_left == 0.0 && row.duty_right == 0.0) t_zero = row.time_s;
        if (!std::isnan(t_zero)) {
            // Once zero, zero for good (no command comes), and flagged.
            ASSERT_EQ(row.duty_left, 0.0) << row.time_s;
            ASSERT_EQ(row.duty_right, 0.0) << row.time_s;
            ASSERT_EQ(row.timed_out, 1.0) << row.time_s;
        } else {
            ASSERT_NE(row.duty_left, 0.0) << row.time_s;  // still driving before the timeout
        }
    }
    std::printf("[figure] command stop: last command %.3f s, duties 0 at %.3f s: %.3f s after "
                "(timeout %.3f, bound timeout + T = %.3f)\n",
                t_last, t_zero, t_zero - t_last, timeout_s, timeout_s + kT);
    EXPECT_NEAR(t_zero, t_zero_expected, 1e-9);
    EXPECT_GT(t_zero - t_last, timeout_s);
    EXPECT_LE(t_zero - t_last, timeout_s + kT);
    // Released, the robot rolls to rest (the deadband's friction holds it).
    EXPECT_EQ(r.rows.back().rim_left_m_s, 0.0);
    EXPECT_EQ(r.rows.back().rim_right_m_s, 0.0);
}

// --- 2. One encoder sample jumps by a million counts ------------------------
// The reference is the same run without the glitch.  The encoder's
// plausibility guard (core/include/botlab/encoder.h) drops the sample: the
// tick holds the last speed and its arc comes in with the next sample, so
// the odometry lags by at most one tick's travel at the glitch tick and
// catches up at the next.
TEST(Faults, AnEncoderGlitchOfAMillionCountsCorruptsNeitherSpeedNorOdometry)
{
    const auto cfg = straight_config();
    const double v_sp = 0.3, t_glitch = 5.005;
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, v_sp, 0.0))};
    auto clean = run_sim(cfg, ev, 8.0);
    for (int32_t wheel : {0, 1}) {
        for (double counts : {1e6, -1e6}) {
            auto with = ev;
            with.push_back(fault_at(t_glitch, fault_kind("ENCODER_GLITCH"), wheel, counts));
            auto r = run_sim(cfg, with, 8.0);
            ASSERT_EQ(r.status, BOTLAB_OK);
            ASSERT_EQ(r.rows.size(), clean.rows.size());
            const size_t k = index_at(r, t_glitch);  // the tick that read the glitch
            ASSERT_NEAR(r.rows[k].time_s, 5.02, 1e-9);
            const double raw = wheel == 0 ? r.rows[k].count_left : r.rows[k].count_right;
            const double raw_clean = wheel == 0 ? clean.rows[k].count_left : clean.rows[k].count_right;
            ASSERT_EQ(std::fmod(raw - raw_clean + 4294967296.0, 4294967296.0),
                      std::fmod(counts + 4294967296.0, 4294967296.0));  // the glitch did reach the core

            const double travel_m = v_sp * kT;  // one tick's travel, 6 mm
            double max_gap = 0.0, max_speed_err = 0.0, max_abs_duty = 0.0;
            for (size_t i = k; i < r.rows.size(); ++i) {
                const auto &a = r.rows[i];
                ASSERT_TRUE(row_finite(a)) << a.time_s;
                max_abs_duty = std::max({max_abs_duty, std::fabs(a.duty_left), std::fabs(a.duty_right)});
                const double gap = pose_gap_m(a, clean.rows[i]);
                if (i == k) {
                    EXPECT_LT(gap, travel_m) << "glitch tick";
                } else {
                    max_gap = std::max(max_gap, gap);
                    // The speed estimate against the truth: within one count
                    // per period of the rim speed, as in the clean run.
                    max_speed_err = std::max(max_speed_err, std::fabs(a.measured_left_m_s - a.rim_left_m_s));
                    max_speed_err = std::max(max_speed_err, std::fabs(a.measured_right_m_s - a.rim_right_m_s));
                }
            }
            std::printf("[figure] encoder glitch %+.0f counts on wheel %d: odometry gap to the clean run "
                        "after the next tick %.3g m (bound one tick's travel %.3g m), speed error %.3g m/s "
                        "(bound one count per period %.3g m/s), max |duty| %.3f\n",
                        counts, wheel, max_gap, travel_m, max_speed_err, kCountM / kT, max_abs_duty);
            EXPECT_LT(max_gap, travel_m);
            EXPECT_LE(max_speed_err, kCountM / kT);
            EXPECT_LE(max_abs_duty, 1.0);
            EXPECT_LT(std::fabs(r.rows.back().x_m - clean.rows.back().x_m), travel_m);
        }
    }
}

// --- 3. Loop overrun: one tick arrives at three times the period -----------
// Two ticks missed: the duties are held for 3 T and the tick after measures
// dt = 3 T.  Speeds are arcs over the measured dt, so the speed estimate is
// the rim's mean over the 3 T; the odometry integrates arcs (no dt), so it
// follows the truth exactly as in the reference run.  The overrun falls in
// the rise of a set-point step (0.3 -> 0.5 m/s at 5.0 s), where the two
// missed corrections matter: the step settles no later than in the
// reference run plus the two missed periods.
TEST(Faults, ALoopOverrunOfThreePeriodsKeepsOutputsBoundedAndOdometryRight)
{
    const auto cfg = fixture_config();  // #105's own lines: it curves, odometry has a heading to track
    const double v_sp = 0.3, w_sp = 0.5;
    const double v_step = 0.5;
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, v_sp, w_sp)),
                                       command_at(5.0, fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, v_step, w_sp))};
    auto clean = run_probed(cfg, ev, 8.0);
    auto with = ev;
    with.push_back(fault_at(5.005, fault_kind("LOOP_OVERRUN"), 2));
    auto p = run_probed(cfg, with, 8.0);
    auto &r = p.run;
    ASSERT_EQ(r.status, BOTLAB_OK);
    ASSERT_EQ(r.rows.size() + 2, clean.run.rows.size());  // two ticks missed
    const size_t k = index_at(r, 5.01);
    ASSERT_NEAR(r.rows[k].time_s, 5.06, 1e-9);
    ASSERT_NEAR(r.rows[k - 1].time_s, 5.00, 1e-9);
    EXPECT_NEAR(r.rows[k].measured_dt_s, 3.0 * kT, 1e-6);

    // The speed estimate at the late tick: the rim's mean over the 3 T
    // (wheel angle difference), within one count over the 3 T.
    const double mean_rim_left = (r.rows[k].wheel_angle_left_rad - r.rows[k - 1].wheel_angle_left_rad) * 0.042 / (3 * kT);
    EXPECT_NEAR(r.rows[k].measured_left_m_s, mean_rim_left, kCountM / (3 * kT));

    double max_abs_duty = 0.0;
    for (size_t i = 0; i < r.rows.size(); ++i) {
        ASSERT_TRUE(row_finite(r.rows[i])) << r.rows[i].time_s;
        max_abs_duty = std::max({max_abs_duty, std::fabs(r.rows[i].duty_left), std::fabs(r.rows[i].duty_right)});
        ASSERT_LE(std::fabs(p.integrals[i].left), 0.2f);
        ASSERT_LE(std::fabs(p.integrals[i].right), 0.2f);
    }
    EXPECT_LE(max_abs_duty, 1.0);

    // Odometry against the truth across the overrun: the error grows no more
    // over [5.0, 5.06] than in the clean run over the same span (+ one count
    // per wheel of quantisation).
    auto drift = [](const botlab_sim_log_row_t &a, const botlab_sim_log_row_t &b) {
        const double dx_true = b.x_m - a.x_m, dy_true = b.y_m - a.y_m;
        const double dx_odo = b.odo_x_m - a.odo_x_m, dy_odo = b.odo_y_m - a.odo_y_m;
        return std::hypot(dx_odo - dx_true, dy_odo - dy_true);
    };
    const size_t kc = index_at(clean.run, 5.06);
    const double drift_over = drift(r.rows[k - 1], r.rows[k]);
    const double drift_clean = drift(clean.run.rows[kc - 3], clean.run.rows[kc]);
    EXPECT_LE(drift_over, drift_clean + kCountM);
    const double heading_err = std::fabs((r.rows[k].odo_heading_unwrapped_rad - r.rows[k - 1].odo_heading_unwrapped_rad) -
                                         (r.rows[k].heading_unwrapped_rad - r.rows[k - 1].heading_unwrapped_rad));
    EXPECT_LE(heading_err, 2.0 * kCountM / 0.15);  // one count per wheel over the base

    // Tracking recovers: the body speed settles into the band around the new
    // set-point (2.5 % of it) no later than in the reference run + 2 T.
    const double band = 0.025 * v_step;
    auto settle = [&](const SimRun &run) {
        double t = NAN;
        for (const auto &row : run.rows) {
            if (row.time_s < 5.0 - 1e-9) continue;
            if (std::fabs(row.measured_v_m_s - v_step) > band) t = NAN;
            else if (std::isnan(t)) t = row.time_s - 5.0;
        }
        return t;
    };
    const double back_s = settle(r), clean_s = settle(clean.run);
    const double gap = pose_gap_m(r.rows.back(), clean.run.rows.back());
    std::printf("[figure] loop overrun 3T: dt seen %.4f s, |duty| <= %.3f, speed error at the late tick %.3g m/s "
                "(bound %.3g), odometry drift over it %.3g m (clean %.3g m), heading %.3g rad, step settled to "
                "+-%.4f m/s in %.3f s (clean %.3f s), end pose gap to the clean run %.3g m\n",
                r.rows[k].measured_dt_s, max_abs_duty, std::fabs(r.rows[k].measured_left_m_s - mean_rim_left),
                kCountM / (3 * kT), drift_over, drift_clean, heading_err, band, back_s, clean_s, gap);
    ASSERT_FALSE(std::isnan(back_s));
    ASSERT_FALSE(std::isnan(clean_s));
    EXPECT_LE(back_s, clean_s + 2 * kT + 1e-9);
}

// --- 4. Battery brown-out: the supply drops to half for 2 s -----------------
// At 6 V of a 12 V nominal a full duty reaches duty_eff 0.5, so the wheel
// can reach (0.5 - c) / s = 0.282 m/s of the 0.4 asked: the loops saturate.
// Bounded: duty in [-1, 1], integrals within their limits, nothing NaN.
// Recovery once the voltage is back: no slower than the same robot's start
// from rest to the same set-point (at t = 0 of the same run), plus 0.1 s.
TEST(Faults, ABrownOutSaturatesBoundedAndTheSpeedRecoversWhenTheVoltageReturns)
{
    const auto cfg = straight_config();
    const double v_sp = 0.4, t0 = 5.005, duration_s = 2.0, supply_v = 6.0;
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, v_sp, 0.0)),
                                       fault_at(t0, fault_kind("BROWNOUT"), 0, supply_v, duration_s)};
    auto p = run_probed(cfg, ev, 12.0);
    auto &r = p.run;
    ASSERT_EQ(r.status, BOTLAB_OK);
    const auto gains = cfg.firmware.drive.gains;
    double max_abs_duty = 0.0, min_rim = 1e9, max_int = 0.0;
    for (size_t i = 0; i < r.rows.size(); ++i) {
        const auto &row = r.rows[i];
        ASSERT_TRUE(row_finite(row)) << row.time_s;
        max_abs_duty = std::max({max_abs_duty, std::fabs(row.duty_left), std::fabs(row.duty_right)});
        ASSERT_LE(std::fabs(p.integrals[i].left), gains.left_wheel.integral_limit);
        ASSERT_LE(std::fabs(p.integrals[i].right), gains.right_wheel.integral_limit);
        ASSERT_LE(std::fabs(p.integrals[i].forward), gains.forward.integral_limit);
        ASSERT_LE(std::fabs(p.integrals[i].turn), gains.turn.integral_limit);
        if (row.time_s > t0 && row.time_s < t0 + duration_s) {
            EXPECT_EQ(row.battery_v, supply_v) << row.time_s;
            min_rim = std::min(min_rim, row.rim_left_m_s);
            max_int = std::max(max_int, std::fabs(p.integrals[i].left));
        }
    }
    EXPECT_LE(max_abs_duty, 1.0);
    // The reachable speed at full duty and half voltage (closed form).
    const double v_reach = (0.5 - FIX_LF_INTERCEPT) / FIX_LF_SLOPE;
    const size_t k_end = index_at(r, t0 + duration_s) - 1;
    EXPECT_NEAR(r.rows[k_end].rim_left_m_s, v_reach, 0.002);
    EXPECT_EQ(r.rows[k_end].duty_left, 1.0);

    const double band = 0.01;  // 2.5 % of the set-point
    const double start_s = settle_time_s(r, 0.0, 4.0, v_sp, band);
    const double t_back = r.rows[k_end + 1].time_s;
    const double recover_s = settle_time_s(r, t_back, 11.0, v_sp, band);
    std::printf("[figure] brown-out to %.1f V for %.1f s: rim %.4f m/s (closed form %.4f), max |duty| %.3f, "
                "max |wheel integral| %.3f (limit %.2f), recovery to +-%.2f m/s in %.3f s (start from rest: %.3f s)\n",
                supply_v, duration_s, r.rows[k_end].rim_left_m_s, v_reach, max_abs_duty, max_int,
                gains.left_wheel.integral_limit, band, recover_s, start_s);
    ASSERT_FALSE(std::isnan(start_s));
    ASSERT_FALSE(std::isnan(recover_s));
    EXPECT_LE(recover_s, start_s + 0.1);
}

// --- 5. A wheel stalled: both held (against a wall) or one (jammed) ---------
// While held: duty within [-1, 1], every integral within its limit.  Once
// free: back to the set-point no slower than the start from rest (the
// wheel is released from rest, as at t = 0), plus 0.1 s.
TEST(Faults, AStalledWheelStaysBoundedAndRecoversOnceFree)
{
    const auto cfg = straight_config();
    const double v_sp = 0.3, t0 = 5.005, duration_s = 2.0;
    const auto gains = cfg.firmware.drive.gains;
    for (int32_t mask : {3, 1}) {
        std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, v_sp, 0.0)),
                                           fault_at(t0, fault_kind("STALL"), mask, 0.0, duration_s)};
        auto p = run_probed(cfg, ev, 12.0);
        auto &r = p.run;
        ASSERT_EQ(r.status, BOTLAB_OK);
        double max_abs_duty = 0.0, max_wheel_int = 0.0, max_fwd_int = 0.0, max_turn_int = 0.0;
        for (size_t i = 0; i < r.rows.size(); ++i) {
            const auto &row = r.rows[i];
            ASSERT_TRUE(row_finite(row)) << row.time_s;
            max_abs_duty = std::max({max_abs_duty, std::fabs(row.duty_left), std::fabs(row.duty_right)});
            ASSERT_LE(std::fabs(p.integrals[i].left), gains.left_wheel.integral_limit);
            ASSERT_LE(std::fabs(p.integrals[i].right), gains.right_wheel.integral_limit);
            ASSERT_LE(std::fabs(p.integrals[i].forward), gains.forward.integral_limit);
            ASSERT_LE(std::fabs(p.integrals[i].turn), gains.turn.integral_limit);
            if (row.time_s > t0 + kT && row.time_s < t0 + duration_s) {
                ASSERT_EQ(row.rim_left_m_s, 0.0) << row.time_s;  // held
                ASSERT_EQ(row.measured_left_m_s, 0.0) << row.time_s;
                if (mask == 3) ASSERT_EQ(row.rim_right_m_s, 0.0) << row.time_s;
                max_wheel_int = std::max({max_wheel_int, std::fabs(p.integrals[i].left), std::fabs(p.integrals[i].right)});
                max_fwd_int = std::max(max_fwd_int, std::fabs(p.integrals[i].forward));
                max_turn_int = std::max(max_turn_int, std::fabs(p.integrals[i].turn));
            }
        }
        EXPECT_LE(max_abs_duty, 1.0);
        const double band = 0.0075;  // 2.5 % of the set-point
        const double start_s = settle_time_s(r, 0.0, 4.0, v_sp, band);
        const double t_free = t0 + duration_s;
        const double recover_s = settle_time_s(r, t_free, 11.0, v_sp, band);
        std::printf("[figure] stall mask %d for %.1f s: max |duty| %.3f, max |integral| wheel %.3f (limit %.2f), "
                    "forward %.3f (%.2f), turn %.3f (%.2f); recovery to +-%.4f m/s in %.3f s "
                    "(start from rest: %.3f s)\n",
                    mask, duration_s, max_abs_duty, max_wheel_int, gains.left_wheel.integral_limit, max_fwd_int,
                    gains.forward.integral_limit, max_turn_int, gains.turn.integral_limit, band, recover_s, start_s);
        ASSERT_FALSE(std::isnan(start_s));
        ASSERT_FALSE(std::isnan(recover_s)) << "mask " << mask;
        EXPECT_LE(recover_s, start_s + 0.1) << "mask " << mask;
    }
}

// --- The fault events themselves ----------------------------------------------

// The table is the one list (sim_faults.c): its rows are the kinds from
// FIRST_FAULT on, one per row in row order, each found by its name, and a
// kind past the last row is no fault (the schedule refuses it).
TEST(Faults, TheTableIsFoundByIndexAndNameFromTheFirstFaultKind)
{
    const uint32_t n = botlab_sim_fault_count();
    ASSERT_GE(n, 5u);  // the glitch, the overrun, the brown-out, the stall, the stuck encoder
    ASSERT_LE(n, static_cast<uint32_t>(BOTLAB_SIM_MAX_FAULTS));
    std::vector<std::string> names;
    for (uint32_t i = 0; i < n; ++i) {
        const botlab_sim_fault_info_t *row = botlab_sim_fault_info(i);
        ASSERT_NE(row, nullptr) << i;
        ASSERT_NE(row->name, nullptr);
        ASSERT_NE(row->doc, nullptr);
        EXPECT_GT(std::strlen(row->doc), 0u) << row->name;
        EXPECT_EQ(botlab_sim_fault_kind(row->name), BOTLAB_SIM_EVENT_FIRST_FAULT + static_cast<int32_t>(i))
            << row->name;
        names.push_back(row->name);
    }
    EXPECT_EQ(botlab_sim_fault_info(n), nullptr);
    EXPECT_EQ(botlab_sim_fault_kind("GREMLIN"), -1);
    EXPECT_EQ(botlab_sim_fault_kind(nullptr), -1);
    std::sort(names.begin(), names.end());
    EXPECT_EQ(std::adjacent_find(names.begin(), names.end()), names.end()) << "a name given to two rows";
    std::vector<botlab_sim_event_t> ev = {fault_at(0.0, BOTLAB_SIM_EVENT_FIRST_FAULT + static_cast<int32_t>(n), 1,
                                                   1.0, 1.0)};
    botlab_field_path_t where;
    EXPECT_EQ(botlab_sim_validate_events(ev.data(), 1, &where), BOTLAB_ERR_MODE);
    EXPECT_STREQ(where.path, "events[0].kind");
}

TEST(Faults, FaultEventsAreValidated)
{
    struct Case {
        botlab_sim_event_t e;
        botlab_status_t st;
        const char *field;
    };
    const Case cases[] = {
        {fault_at(0, fault_kind("ENCODER_GLITCH"), 2, 5.0), BOTLAB_ERR_MODE, "value"},
        {fault_at(0, fault_kind("ENCODER_GLITCH"), -1, 5.0), BOTLAB_ERR_MODE, "value"},
        {fault_at(0, fault_kind("ENCODER_GLITCH"), 0, NAN), BOTLAB_ERR_NONFINITE, "amount"},
        {fault_at(0, fault_kind("ENCODER_GLITCH"), 0, 0.5), BOTLAB_ERR_RANGE, "amount"},
        {fault_at(0, fault_kind("ENCODER_GLITCH"), 0, 0.0), BOTLAB_ERR_RANGE, "amount"},
        {fault_at(0, fault_kind("ENCODER_GLITCH"), 0, 2147483648.0), BOTLAB_ERR_RANGE, "amount"},
        {fault_at(0, fault_kind("LOOP_OVERRUN"), 0), BOTLAB_ERR_RANGE, "value"},
        {fault_at(0, fault_kind("LOOP_OVERRUN"), BOTLAB_SIM_MAX_OVERRUN_TICKS + 1), BOTLAB_ERR_RANGE, "value"},
        {fault_at(0, fault_kind("BROWNOUT"), 0, -1.0, 1.0), BOTLAB_ERR_RANGE, "amount"},
        {fault_at(0, fault_kind("BROWNOUT"), 0, INFINITY, 1.0), BOTLAB_ERR_NONFINITE, "amount"},
        {fault_at(0, fault_kind("BROWNOUT"), 0, 6.0, 0.0), BOTLAB_ERR_RANGE, "duration_s"},
        {fault_at(0, fault_kind("BROWNOUT"), 0, 6.0, NAN), BOTLAB_ERR_NONFINITE, "duration_s"},
        {fault_at(0, fault_kind("STALL"), 0, 0.0, 1.0), BOTLAB_ERR_MODE, "value"},
        {fault_at(0, fault_kind("STALL"), 4, 0.0, 1.0), BOTLAB_ERR_MODE, "value"},
        {fault_at(0, fault_kind("STALL"), 3, 0.0, -1.0), BOTLAB_ERR_RANGE, "duration_s"},
    };
    for (const auto &c : cases) {
        botlab_field_path_t where{};
        EXPECT_EQ(botlab_sim_validate_events(&c.e, 1, &where), c.st) << c.e.kind << " " << c.field;
        EXPECT_EQ(std::string(where.path), std::string("events[0].") + c.field);
    }
    const botlab_sim_event_t good[] = {
        fault_at(0, fault_kind("ENCODER_GLITCH"), 1, -2147483647.0),
        fault_at(0, fault_kind("LOOP_OVERRUN"), BOTLAB_SIM_MAX_OVERRUN_TICKS),
        fault_at(0, fault_kind("BROWNOUT"), 0, 0.0, 1e-3),
        fault_at(0, fault_kind("STALL"), 2, 0.0, 1e-3),
    };
    EXPECT_EQ(botlab_sim_validate_events(good, 4, nullptr), BOTLAB_OK);
}

// A missed tick is not logged and the jitter stream is not shifted: the
// ticks after the overrun are those of the run without it.
TEST(Faults, AnOverrunKeepsTheTimerGridAndTheJitterStream)
{
    auto cfg = fixture_config();
    cfg.jitter_std_s = 0.0005;
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_pwm(0.4, 0.4))};
    auto clean = run_sim(cfg, ev, 2.0);
    ev.push_back(fault_at(1.0, fault_kind("LOOP_OVERRUN"), 1));
    auto r = run_sim(cfg, ev, 2.0);
    ASSERT_EQ(r.rows.size() + 1, clean.rows.size());
    const size_t k = index_at(r, 1.0 - 0.006);  // the tick near 1.0 falls within T/4 of it
    ASSERT_NEAR(r.rows[k].time_s, clean.rows[k + 1].time_s, 1e-12);   // the tick after the missed one
    EXPECT_NEAR(r.rows[k].measured_dt_s, clean.rows[k].measured_dt_s + clean.rows[k + 1].measured_dt_s, 2e-6);
    EXPECT_EQ(r.rows.back().time_s, clean.rows.back().time_s);
}

// The brown-out caps what the motors see; the battery's own state goes on
// and the cap lifts at the first tick at or after its end.
TEST(Faults, ABrownOutCapsTheSupplyForItsDuration)
{
    auto cfg = fixture_config();
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_pwm(0.8, 0.8)),
                                       fault_at(1.0, fault_kind("BROWNOUT"), 0, 3.0, 0.5)};
    auto r = run_sim(cfg, ev, 2.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    EXPECT_EQ(row_at(r, 0.98).battery_v, 12.0);
    EXPECT_EQ(row_at(r, 1.0).battery_v, 3.0);
    EXPECT_EQ(row_at(r, 1.48).battery_v, 3.0);
    EXPECT_EQ(row_at(r, 1.5).battery_v, 12.0);
    // Duty 0.8 at a quarter of the voltage: duty_eff 0.2 from the tick at
    // 1.0 on, so the rim decays from its speed there to the line's at 0.2
    // with the plant's time constant.
    const double v_ss = (0.2 - FIX_LF_INTERCEPT) / FIX_LF_SLOPE, v0 = row_at(r, 1.0).rim_left_m_s;
    EXPECT_NEAR(row_at(r, 1.48).rim_left_m_s, v_ss + (v0 - v_ss) * std::exp(-0.48 / FIX_TAU_S), 1e-3);
    // A cap above the battery's voltage changes nothing.
    ev.back().amount = 20.0;
    auto high = run_sim(cfg, ev, 2.0);
    auto plain = run_sim(cfg, {ev[0]}, 2.0);
    EXPECT_EQ(high.rows.back().x_m, plain.rows.back().x_m);
}

// An open-loop wheel held and released: still while held, then from rest
// to the line's speed with the plant's own time constant.
TEST(Faults, AHeldWheelIsStillAndStartsFromRestWhenReleased)
{
    auto cfg = fixture_config();
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_pwm(0.6, 0.6)),
                                       fault_at(1.0, fault_kind("STALL"), 2, 0.0, 1.0)};
    auto r = run_sim(cfg, ev, 3.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    const auto &held = row_at(r, 1.5);
    EXPECT_EQ(held.rim_right_m_s, 0.0);
    EXPECT_EQ(held.count_right, row_at(r, 1.98).count_right);
    EXPECT_GT(held.rim_left_m_s, 0.3);  // the other wheel drives on (the robot pivots)
    // Released at 2.0 from rest: v(t) = v_ss (1 - e^(-t/tau)) on the whole m_eq.
    const double v_ss = (0.6 - FIX_RF_INTERCEPT) / FIX_RF_SLOPE;
    EXPECT_NEAR(row_at(r, 2.1).rim_right_m_s, v_ss * (1.0 - std::exp(-0.1 / FIX_TAU_S)), 0.01 * v_ss);
}

// The same stall under WHEEL_PID (report table 1): no integral band, so
// the stall charges the wheel integral at ki e = 0.4 * 0.3 = 0.12 per
// second into its clamp of 1 (8.3 s), where it stays: bounded by its limit,
// not by luck.  Released, the wound-up integral costs a slow recovery, in
// closed form (c, s the line, ff = c + s v_sp the feed-forward):
//   1. saturated: duty 1, the wheel at v_f = (1 - c) / s, the integral
//      unwinds at ki (v_f - v_sp) until ff + kp (v_sp - v_f) + I < 1, i.e.
//      down to I_1 = 1 - ff + kp (v_f - v_sp):  t_1 = (I_lim - I_1) / (ki (v_f - v_sp));
//   2. linear: at steady state v - v_sp = (kp e + I) / s, so e = -I / (s + kp)
//      and dI/dt = ki e = -I ki / (s + kp): the error decays from
//      e_1 = I_1 / (s + kp) with tau_I = (s + kp) / ki (6.6 s), into the
//      band b after t_2 = tau_I ln(e_1 / b);
// plus the motor's own lag (a few tau).  FRAME_ADVANCED's integral band
// (above: 0.135 s) is what spares the shipped mode this.
TEST(Faults, AStallUnderWheelPidWindsTheIntegralOnlyToItsClampAndUnwinds)
{
    auto cfg = straight_config();
    cfg.firmware.drive.gains = botlab_drive_preset_gains(BOTLAB_GAINS_WHEEL_PID);
    const auto g = cfg.firmware.drive.gains.left_wheel;
    const double v_sp = 0.3, t0 = 2.005, duration_s = 12.0;
    std::vector<botlab_sim_event_t> ev{command_at(0.0, fixture_wheels(BOTLAB_DRIVE_WHEEL_PID, v_sp, v_sp)),
                                       fault_at(t0, fault_kind("STALL"), 3, 0.0, duration_s)};
    auto p = run_probed(cfg, ev, 40.0);
    auto &r = p.run;
    ASSERT_EQ(r.status, BOTLAB_OK);
    double max_int = 0.0, max_abs_duty = 0.0;
    for (size_t i = 0; i < r.rows.size(); ++i) {
        ASSERT_TRUE(row_finite(r.rows[i]));
        max_int = std::max({max_int, std::fabs(p.integrals[i].left), std::fabs(p.integrals[i].right)});
        max_abs_duty = std::max({max_abs_duty, std::fabs(r.rows[i].duty_left), std::fabs(r.rows[i].duty_right)});
    }
    const size_t k_end = index_at(r, t0 + duration_s) - 1;
    EXPECT_FLOAT_EQ(p.integrals[k_end].left, g.integral_limit);  // the clamp binds
    EXPECT_LE(max_int, g.integral_limit);
    EXPECT_LE(max_abs_duty, 1.0);
    const double c = FIX_LF_INTERCEPT, sl = FIX_LF_SLOPE, band = 0.0075;
    const double v_f = (1.0 - c) / sl, ff = c + sl * v_sp;
    const double i_1 = 1.0 - ff + g.kp * (v_f - v_sp);
    const double t_1 = (g.integral_limit - i_1) / (g.ki * (v_f - v_sp));
    const double tau_i = (sl + g.kp) / g.ki;
    const double t_2 = tau_i * std::log(i_1 / (sl + g.kp) / band);
    const double estimate_s = t_1 + t_2;
    const double recover_s = settle_time_s(r, t0 + duration_s, 40.0, v_sp, band);
    std::printf("[figure] wheel-pid stall %.0f s: max |I| %.4f (limit %.2f), max |duty| %.3f, recovery to +-%.4f "
                "m/s in %.2f s (closed form t_1 + t_2 = %.2f + %.2f = %.2f s)\n",
                duration_s, max_int, g.integral_limit, max_abs_duty, band, recover_s, t_1, t_2, estimate_s);
    ASSERT_FALSE(std::isnan(recover_s));
    // Margin: 3 tau of the motor's lag above, one second below (the closed
    // form ignores the lag, so the run cannot be much faster).
    EXPECT_LE(recover_s, estimate_s + 3.0 * FIX_TAU_S);
    EXPECT_GE(recover_s, estimate_s - 1.0);
}

// The command stream stops while the loop overruns at every tick (each
// tick three periods late): the timeout is in time (firmware.h), so the
// motors stop within the timeout plus one (late) tick of 3 T, not after
// three timeouts.
TEST(Faults, CommandStreamStopsDuringASustainedOverrunWithinTheTimeoutPlusOneLateTick)
{
    auto cfg = straight_config();
    const double timeout_s = 0.25;
    cfg.firmware.drive.command_timeout_s = static_cast<float>(timeout_s);
    const double t_last = 3.005;
    std::vector<botlab_sim_event_t> ev;
    hold(ev, 0.005, t_last + 0.05, fixture_body(BOTLAB_DRIVE_FRAME_ADVANCED, 0.3, 0.0));
    for (double t = 2.001; t < 5.0; t += 3 * kT) ev.push_back(fault_at(t, fault_kind("LOOP_OVERRUN"), 2));
    auto r = run_sim(cfg, sorted(ev), 6.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    double t_zero = NAN;
    for (const auto &row : r.rows) {
        if (row.time_s >= t_last && row.duty_left == 0.0 && row.duty_right == 0.0) {
            t_zero = row.time_s;
            break;
        }
    }
    std::printf("[figure] command stop under a sustained 3T overrun: duties 0 %.3f s after the last command "
                "(timeout %.3f, bound timeout + 3T = %.3f; aged in ticks it would be ~%.2f)\n",
                t_zero - t_last, timeout_s, timeout_s + 3 * kT, 3 * timeout_s);
    ASSERT_FALSE(std::isnan(t_zero));
    EXPECT_GT(t_zero - t_last, timeout_s - 3 * kT);
    EXPECT_LE(t_zero - t_last, timeout_s + 3 * kT);
}
