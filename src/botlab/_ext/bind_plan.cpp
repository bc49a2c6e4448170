// Binding of the plan runner (core/include/botlab/plan.h).  PlanC owns a
// plan's C steps, results and follower trace and keeps its followers
// alive; a host loop (botlab.robot.plan.run_plan_per_tick) starts it and
// steps it once per control tick.  The simulator's run_plan (bind_sim.cpp)
// takes the same step tuples through plan_steps, so one conversion feeds
// both loops.
#include "bindings.h"
#include "params_bind.h"

#include <cstring>
#include <optional>
#include <tuple>
#include <vector>

#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

namespace {

using TraceArray = nb::ndarray<nb::numpy, double, nb::ndim<2>>;

struct Plan {
    PlanSteps steps;
    std::vector<botlab_plan_result_t> results;
    std::vector<botlab_plan_follow_sample_t> trace;
    botlab_plan_t state{};
};

// (commands, keep_last, done): what the host sends after the tick.
nb::tuple output_tuple(const botlab_plan_output_t &out)
{
    nb::list commands;
    for (uint32_t i = 0; i < out.count; ++i) {
        commands.append(out.commands[i]);
    }
    return nb::make_tuple(commands, out.keep_last, out.done);
}

} // namespace

void plan_steps(const std::vector<PlanStepTuple> &list, PlanSteps &out)
{
    out.steps.assign(list.size(), botlab_plan_step_t{});
    out.followers.clear();
    for (size_t i = 0; i < list.size(); ++i) {
        botlab_plan_step_t &s = out.steps[i];
        std::memset(&s, 0, sizeof(s));
        s.kind = std::get<0>(list[i]);
        s.command = std::get<1>(list[i]);
        s.duration_s = std::get<2>(list[i]);
        s.settle_s = std::get<3>(list[i]);
        s.lead_ticks = std::get<4>(list[i]);
        s.maneuver = std::get<5>(list[i]).value_or(botlab_maneuver_default_config());
        if (!std::get<6>(list[i]).is_none()) {
            out.followers.push_back(std::get<6>(list[i]));
            s.follower = path_follower_state(out.followers.back());
        }
    }
    botlab_field_path_t where{};
    botlab_check(botlab_plan_validate(out.steps.data(), static_cast<uint32_t>(out.steps.size()), &where), "Plan",
                 where.path[0] != '\0' ? where.path : nullptr);
}

nb::list plan_results(const botlab_plan_t &plan)
{
    nb::list out;
    for (uint32_t i = 0; i < plan.count; ++i) {
        const botlab_plan_result_t &r = plan.results[i];
        out.append(nb::make_tuple(r.outcome, r.start_s, r.end_s, r.leg_start_s, r.reached_s, r.first_row, r.rows,
                                  r.progress));
    }
    return out;
}

nb::object plan_trace(const botlab_plan_t &plan)
{
    double *data = new double[plan.trace_rows * 5 + 1];
    for (uint32_t k = 0; k < plan.trace_rows; ++k) {
        const botlab_plan_follow_sample_t &f = plan.trace[k];
        const double row[5] = {f.time_s, f.v_m_s, f.w_rad_s, f.cross_track_m, static_cast<double>(f.status)};
        std::memcpy(data + 5 * k, row, sizeof(row));
    }
    nb::capsule owner(data, [](void *p) noexcept { delete[] static_cast<double *>(p); });
    return nb::cast(TraceArray(data, {static_cast<size_t>(plan.trace_rows), size_t{5}}, owner));
}

void bind_plan(nb::module_ &m)
{
    BOTLAB_BIND_ENUM(m, botlab_plan_kind_t, "PlanKind", "kinds of plan steps (plan.h)", BOTLAB_PLAN_KIND_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_plan_outcome_t, "PlanOutcome", "how a plan step ended (plan.h)",
                     BOTLAB_PLAN_OUTCOME_VALUES);
    m.attr("PLAN_TIME_EPS_S") = BOTLAB_PLAN_TIME_EPS_S;

    // steps: (kind, command, duration_s, settle_s, lead_ticks, maneuver or
    // None, PathFollowerC or None) per step; period_s: the control period.
    nb::class_<Plan>(m, "PlanC", "the plan runner (plan.h), stepped once per control tick")
        .def("__init__", [](Plan *self, const std::vector<PlanStepTuple> &list, double period_s,
                            uint32_t trace_capacity) {
            new (self) Plan();
            plan_steps(list, self->steps);
            self->results.resize(self->steps.steps.size());
            self->trace.resize(trace_capacity);
            botlab_check(botlab_plan_init(&self->state, self->steps.steps.data(),
                                          static_cast<uint32_t>(self->steps.steps.size()), period_s,
                                          self->results.data(), self->trace.data(), trace_capacity),
                         "Plan", nullptr);
        }, nb::arg("steps"), nb::arg("period_s"), nb::arg("trace_capacity") = 0)
        .def("start", [](Plan &p, double t_s) {
            botlab_plan_output_t out{};
            botlab_check(botlab_plan_start(&p.state, t_s, &out), "Plan.start", nullptr);
            return output_tuple(out);
        }, nb::arg("t_s"), "enters the first step before the first tick: (commands, keep_last, done)")
        .def("step", [](Plan &p, double t_s, float x_m, float y_m, float heading_rad, float heading_unwrapped_rad) {
            botlab_plan_output_t out{};
            const botlab_pose_t pose{x_m, y_m, heading_rad, heading_unwrapped_rad};
            botlab_check(botlab_plan_step(&p.state, t_s, &pose, &out), "Plan.step", nullptr);
            return output_tuple(out);
        }, nb::arg("t_s"), nb::arg("x_m"), nb::arg("y_m"), nb::arg("heading_rad"), nb::arg("heading_unwrapped_rad"),
           "one control tick at t_s on its odometry pose: (commands, keep_last, done)")
        .def("reset", [](Plan &p) { botlab_check(botlab_plan_reset(&p.state), "Plan.reset", nullptr); })
        .def("results", [](const Plan &p) { return plan_results(p.state); },
             "(outcome, start_s, end_s, leg_start_s, reached_s, first_row, rows, progress) per step")
        .def("trace", [](const Plan &p) { return plan_trace(p.state); },
             "rows of (time_s, v_m_s, w_rad_s, cross_track_m, status) of the FOLLOW ticks")
        .def_prop_ro("done", [](const Plan &p) { return p.state.done; })
        .def_prop_ro("failed", [](const Plan &p) { return p.state.failed; })
        .def_prop_ro("max_duration_s", [](const Plan &p) { return botlab_plan_max_duration_s(&p.state); });
}
