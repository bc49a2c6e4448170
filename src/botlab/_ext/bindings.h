// Shared declarations of the binding files.
#pragma once

#include <nanobind/nanobind.h>
#include <new>
#include <string>
#include <type_traits>

extern "C" {
#include "botlab/params.h"
#include "botlab/path_follower.h"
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
void bind_path(nb::module_ &m);
void bind_sim(nb::module_ &m);

// The C state of a botlab._core.PathFollowerC (bind_path.cpp), which owns
// it and its path: a plan step (bind_sim.cpp) drives it.
botlab_path_follower_t *path_follower_state(nb::handle follower);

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
