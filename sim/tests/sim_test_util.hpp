// Helpers shared by the sim tests (not a test file: no test_ prefix).
#pragma once

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

extern "C" {
#include "sim_fixture.h"
#include "botlab/gyro_bias.h"
#include "botlab/gyrodometry.h"
}

// botlab_sim_t is large; keep it off the stack.
struct SimRun {
    std::unique_ptr<botlab_sim_t> sim{new botlab_sim_t()};
    std::vector<botlab_sim_log_row_t> rows;
    botlab_status_t status = BOTLAB_OK;
};

inline botlab_sim_event_t command_at(double t_s, const botlab_drive_command_t &cmd)
{
    botlab_sim_event_t e;
    std::memset(&e, 0, sizeof(e));
    e.time_s = t_s;
    e.kind = BOTLAB_SIM_EVENT_COMMAND;
    e.command = cmd;
    return e;
}

inline botlab_sim_event_t value_event_at(double t_s, int32_t kind, int32_t value)
{
    botlab_sim_event_t e;
    std::memset(&e, 0, sizeof(e));
    e.time_s = t_s;
    e.kind = kind;
    e.value = value;
    return e;
}

// The event kind of the fault row named `name` (sim_faults.c: the table is
// found by name at run time, as the binding finds it); a name no row has
// fails the test.
inline int32_t fault_kind(const char *name)
{
    const int32_t kind = botlab_sim_fault_kind(name);
    EXPECT_GE(kind, 0) << "no fault row named " << name;
    return kind;
}

// Initialises a sim from cfg and runs the schedule for duration_s.
inline SimRun run_sim(const botlab_sim_config_t &cfg, const std::vector<botlab_sim_event_t> &events,
                      double duration_s)
{
    SimRun r;
    r.status = botlab_sim_init(r.sim.get(), &cfg);
    if (r.status != BOTLAB_OK) {
        return r;
    }
    r.rows.resize(botlab_sim_max_rows(r.sim.get(), duration_s));
    uint32_t n = 0;
    r.status = botlab_sim_run(r.sim.get(), events.empty() ? nullptr : events.data(),
                              static_cast<uint32_t>(events.size()), duration_s, r.rows.data(),
                              static_cast<uint32_t>(r.rows.size()), &n);
    r.rows.resize(n);
    return r;
}

// The row whose time is nearest to t_s.
inline const botlab_sim_log_row_t &row_at(const SimRun &r, double t_s)
{
    size_t best = 0;
    for (size_t i = 0; i < r.rows.size(); ++i) {
        if (std::fabs(r.rows[i].time_s - t_s) < std::fabs(r.rows[best].time_s - t_s)) {
            best = i;
        }
    }
    return r.rows[best];
}

// Mean of a column over rows with t0 <= time <= t1.
template <typename F>
double mean_over(const SimRun &r, double t0, double t1, F column)
{
    double sum = 0.0;
    int n = 0;
    for (const auto &row : r.rows) {
        if (row.time_s >= t0 - 1e-9 && row.time_s <= t1 + 1e-9) {
            sum += column(row);
            ++n;
        }
    }
    return n > 0 ? sum / n : NAN;
}
