// Shared declarations of the binding files.
#pragma once

#include <nanobind/nanobind.h>
#include <new>
#include <optional>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

extern "C" {
#include "botlab/params.h"
#include "botlab/path_follower.h"
#include "botlab/plan.h"
#include "botlab/status.h"
}

namespace nb = nanobind;

// A read-write attribute named like the C struct's field.
#define RW(type, field) def_rw(#field, &type::field)

void bind_core(nb::module_ &m);
void bind_drive(nb::module_ &m);
void bind_firmware(nb::module_ &m);
void bind_gyro(nb::module_ &m);
void bind_mbot(nb::module_ &m);
void bind_mbot_board(nb::module_ &m);
void bind_path(nb::module_ &m);
void bind_plan(nb::module_ &m);
void bind_sim(nb::module_ &m);

// The C state of a botlab._core.PathFollowerC (bind_path.cpp), which owns
// it and its path: a plan step (bind_sim.cpp) drives it.
botlab_path_follower_t *path_follower_state(nb::handle follower);

// A plan step from Python (botlab.robot.plan.c_steps): kind, command,
// duration_s, settle_s, lead_ticks, maneuver or None, PathFollowerC or None.
using PlanStepTuple = std::tuple<int32_t, botlab_drive_command_t, double, double, uint32_t,
                                 std::optional<botlab_maneuver_config_t>, nb::object>;
// A plan's C steps and the followers they point into (kept alive with them).
struct PlanSteps {
    std::vector<botlab_plan_step_t> steps;
    std::vector<nb::object> followers;
};
// bind_plan.cpp: the C steps of the tuples (ValueError "Plan.steps[i].field"
// for a refused one); the results and trace of a plan as Python values.
void plan_steps(const std::vector<PlanStepTuple> &list, PlanSteps &out);
nb::list plan_results(const botlab_plan_t &plan);
nb::object plan_trace(const botlab_plan_t &plan);

// Raises ValueError("<what>.<field>: <reason>") for a non-OK status, so the
// Python API names the field that C validation refused.
inline void botlab_check(botlab_status_t status, const char *what, const char *field)
{
    if (status == BOTLAB_OK) {
        return;
    }
    std::string message = what;
    if (field != nullptr) {
        message += ".";
        message += field;
    }
    message += ": ";
    message += botlab_status_name(status);
    throw nb::value_error(message.c_str());
}

// Validates a config, raising ValueError("<what>.<field>: ...") when refused.
template <typename Config, typename Validate>
void validate_or_raise(const Config &cfg, Validate validate, const char *what)
{
    if constexpr (std::is_invocable_v<Validate, const Config *, botlab_field_path_t *>) {
        botlab_field_path_t where{};
        const botlab_status_t status = validate(&cfg, &where); // before reading the path
        botlab_check(status, what, where.path[0] != '\0' ? where.path : nullptr);
    } else {
        const char *field = nullptr;
        const botlab_status_t status = validate(&cfg, &field); // before reading field
        botlab_check(status, what, field);
    }
}

// A core module's caller-owned state, as a Python object.
template <typename State>
struct Handle {
    State state{};
};

// The constructor of a handle (nanobind "__init__"): validate, then init.
template <typename H, typename Config, typename Validate, typename Init>
void construct_handle(H *self, const Config &cfg, Validate validate, Init init, const char *what)
{
    new (self) H();
    validate_or_raise(cfg, validate, what);
    botlab_check(init(&self->state, &cfg), what, nullptr);
}
