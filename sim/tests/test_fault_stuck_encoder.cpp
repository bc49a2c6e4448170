// The stuck encoder (sim.h's fault table, STUCK_ENCODER; sim_faults.c): a
// wheel's counter counts no edges for a while, then counts on from the
// frozen value.  The drive is PWM, so the duties and hence the plant do not
// depend on what the core reads: the run without the fault is the truth,
// step for step, and the counts are compared exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "botlab_test.hpp"
#include "sim_test_util.hpp"

namespace {

constexpr double kT = 0.02;       // control period of the fixture (no jitter: ticks on k T)
constexpr double kStart = 2.005;  // a physics boundary between two ticks
constexpr double kDuration = 0.5;

botlab_sim_event_t stuck_at(double t_s, int32_t wheel, double duration_s)
{
    botlab_sim_event_t e = value_event_at(t_s, fault_kind("STUCK_ENCODER"), wheel);
    e.duration_s = duration_s;
    return e;
}

std::vector<botlab_sim_event_t> drive(double until_s)
{
    std::vector<botlab_sim_event_t> ev;
    for (double t = 0.0; t < until_s - 1e-9; t += 0.1) ev.push_back(command_at(t, fixture_pwm(0.5, 0.5)));
    return ev;
}

// Runs in pieces ending at each of cuts (physics boundaries), and keeps the
// raw left counter (the encoder's truth) at each cut.
struct PiecewiseRun {
    SimRun run;
    std::vector<uint32_t> raw_left_at_cut;
};

PiecewiseRun run_cut(const std::vector<botlab_sim_event_t> &ev, const std::vector<double> &cuts)
{
    PiecewiseRun p;
    const auto cfg = fixture_config();
    p.run.status = botlab_sim_init(p.run.sim.get(), &cfg);
    if (p.run.status == BOTLAB_OK) {
        p.run.status = botlab_sim_set_schedule(p.run.sim.get(), ev.data(), static_cast<uint32_t>(ev.size()));
    }
    double t = 0.0;
    for (double cut : cuts) {
        if (p.run.status != BOTLAB_OK) return p;
        std::vector<botlab_sim_log_row_t> rows(botlab_sim_max_rows(p.run.sim.get(), cut - t));
        uint32_t n = 0;
        p.run.status = botlab_sim_advance(p.run.sim.get(), cut - t, rows.data(),
                                          static_cast<uint32_t>(rows.size()), &n);
        p.run.rows.insert(p.run.rows.end(), rows.begin(), rows.begin() + n);
        p.raw_left_at_cut.push_back(botlab_sim_encoder_raw(&p.run.sim->encoder[0]));
        t = cut;
    }
    return p;
}

uint32_t count_of(double column)
{
    return static_cast<uint32_t>(column);
}

} // namespace

// The reads hold the count at the start (the raw counter at the physics
// boundary the event is applied at) for the duration; after the end (the
// physics boundary at start + duration) they count on from it: every read
// is the truth minus the edges of the freeze, exactly, for good.  The other
// wheel is untouched; the core's plausibility guard sees nothing (a still
// wheel is plausible, and there is no jump at the resume).
TEST(FaultStuckEncoder, TheCountHoldsForTheDurationAndCountsOnFromTheFrozenValue)
{
    const double end = kStart + kDuration, total = 4.0;
    auto ev = drive(total);
    auto clean = run_cut(ev, {kStart, end, total});
    ev.push_back(stuck_at(kStart, 0, kDuration));
    std::stable_sort(ev.begin(), ev.end(), [](const auto &a, const auto &b) { return a.time_s < b.time_s; });
    auto stuck = run_cut(ev, {kStart, end, total});
    ASSERT_EQ(clean.run.status, BOTLAB_OK);
    ASSERT_EQ(stuck.run.status, BOTLAB_OK);
    ASSERT_EQ(stuck.run.rows.size(), clean.run.rows.size());

    const uint32_t frozen = clean.raw_left_at_cut[0];
    const uint32_t missed = clean.raw_left_at_cut[1] - clean.raw_left_at_cut[0];
    ASSERT_GT(missed, 100u);  // the wheel does turn meanwhile (0.5 duty)
    int held = 0, after = 0;
    for (size_t k = 0; k < clean.run.rows.size(); ++k) {
        const auto &s = stuck.run.rows[k];
        const auto &c = clean.run.rows[k];
        ASSERT_EQ(s.wheel_angle_left_rad, c.wheel_angle_left_rad) << s.time_s;  // the same plant
        ASSERT_EQ(s.count_right, c.count_right) << s.time_s;
        if (s.time_s < kStart) {
            ASSERT_EQ(s.count_left, c.count_left) << s.time_s;
        } else if (s.time_s < end) {
            ASSERT_EQ(count_of(s.count_left), frozen) << s.time_s;
            ++held;
        } else {
            ASSERT_EQ(count_of(s.count_left), count_of(c.count_left) - missed) << s.time_s;
            ++after;
        }
    }
    EXPECT_EQ(held, 25);  // the ticks 2.02 .. 2.50
    EXPECT_GT(after, 0);
    EXPECT_EQ(stuck.run.sim->fw.left_encoder.implausible_samples, 0u);
    std::printf("[figure] stuck left encoder %.3f s from %.3f s at 0.5 duty: %u counts lost (%.1f mm of rim), "
                "%d reads held, the guard refused %u samples\n",
                kDuration, kStart, missed, 1e3 * missed * 2.0 * botlab_test::kPi * 0.042 / 1560.0, held,
                stuck.run.sim->fw.left_encoder.implausible_samples);
}

// A glitch during the freeze adds to the frozen read (a corrupted transfer
// of a stuck counter); a second freeze on a frozen wheel moves its end and
// keeps the frozen value; a reset forgets the counts lost.
TEST(FaultStuckEncoder, AGlitchAddsASecondFreezeMovesTheEndAndAResetForgets)
{
    auto ev = drive(3.0);
    auto clean = run_sim(fixture_config(), ev, 3.0);
    ev.push_back(stuck_at(1.005, 0, 0.5));
    botlab_sim_event_t glitch = value_event_at(1.205, fault_kind("ENCODER_GLITCH"), 0);
    glitch.amount = 7.0;
    ev.push_back(glitch);
    ev.push_back(stuck_at(1.305, 0, 0.5));  // the end moves to 1.805
    std::stable_sort(ev.begin(), ev.end(), [](const auto &a, const auto &b) { return a.time_s < b.time_s; });
    auto r = run_sim(fixture_config(), ev, 3.0);
    ASSERT_EQ(r.status, BOTLAB_OK);
    const uint32_t frozen = count_of(row_at(r, 1.02).count_left);
    EXPECT_LE(count_of(row_at(clean, 1.0).count_left), frozen);
    EXPECT_LE(frozen, count_of(row_at(clean, 1.02).count_left));
    EXPECT_EQ(count_of(row_at(r, 1.22).count_left), frozen + 7u);
    EXPECT_EQ(count_of(row_at(r, 1.24).count_left), frozen);
    EXPECT_EQ(count_of(row_at(r, 1.80).count_left), frozen);  // still held past the first end
    EXPECT_NE(count_of(row_at(r, 1.84).count_left), frozen);
    EXPECT_LT(count_of(row_at(r, 2.5).count_left), count_of(row_at(clean, 2.5).count_left));

    botlab_sim_reset(r.sim.get());
    std::vector<botlab_sim_log_row_t> rows(botlab_sim_max_rows(r.sim.get(), 1.0));
    uint32_t n = 0;
    ASSERT_EQ(botlab_sim_run(r.sim.get(), ev.data(), 1, 1.0, rows.data(), static_cast<uint32_t>(rows.size()), &n),
              BOTLAB_OK);
    ASSERT_GT(n, 0u);
    EXPECT_EQ(rows[n - 1].count_left, row_at(clean, rows[n - 1].time_s).count_left);
}

// The row's validate: the wheel (0 or 1) and a finite duration > 0, each
// refusal naming the event's field.
TEST(FaultStuckEncoder, TheEventIsValidatedNamingTheField)
{
    struct Case {
        int32_t wheel;
        double duration_s;
        botlab_status_t status;
        const char *path;
    };
    const Case cases[] = {
        {2, 1.0, BOTLAB_ERR_MODE, "events[0].value"},
        {-1, 1.0, BOTLAB_ERR_MODE, "events[0].value"},
        {0, 0.0, BOTLAB_ERR_RANGE, "events[0].duration_s"},
        {1, -1.0, BOTLAB_ERR_RANGE, "events[0].duration_s"},
        {1, NAN, BOTLAB_ERR_NONFINITE, "events[0].duration_s"},
    };
    for (const Case &c : cases) {
        const botlab_sim_event_t e = stuck_at(0.0, c.wheel, c.duration_s);
        botlab_field_path_t where;
        EXPECT_EQ(botlab_sim_validate_events(&e, 1, &where), c.status) << c.path;
        EXPECT_STREQ(where.path, c.path);
    }
    const botlab_sim_event_t ok = stuck_at(0.0, 1, 0.25);
    EXPECT_EQ(botlab_sim_validate_events(&ok, 1, nullptr), BOTLAB_OK);
}
