// Bindings of the firmware loop (core/include/botlab/firmware.h): bound
// last, since its config holds every other module's.
#include "bindings.h"
#include "params_bind.h"

#include <nanobind/stl/tuple.h>

extern "C" {
#include "botlab/firmware.h"
}

// (x, y, heading, unwrapped heading), as bind_core.cpp makes it for odometry.
nb::tuple pose_tuple(const botlab_pose_t &p);

namespace {

struct Firmware {
    botlab_firmware_t state{};
    explicit Firmware(const botlab_firmware_config_t &cfg)
    {
        // The C validate names the full path ("drive.gains.left_wheel.kp").
        validate_or_raise(cfg, botlab_firmware_validate, "FirmwareConfig");
        botlab_check(botlab_firmware_init(&state, &cfg), "FirmwareConfig", nullptr);
    }
};

// (("drive.dt_s", "dt_s"), ...): which sub-config field takes which
// firmware-level field (BOTLAB_FIRMWARE_HANDED_DOWN).
#define BOTLAB_BIND_HANDED_DOWN(sub, field, source) pairs.append(nb::make_tuple(#sub "." #field, #source));
nb::tuple handed_down()
{
    nb::list pairs;
    BOTLAB_FIRMWARE_HANDED_DOWN(BOTLAB_BIND_HANDED_DOWN)
    return nb::tuple(pairs);
}
#undef BOTLAB_BIND_HANDED_DOWN

// ("wheel_base_m", ...): the firmware rows that are the robot's nominal
// geometry (geometry.h), in row order; the profile -> firmware builder sets
// each from the profile's [geometry] key of the same name.
#define BOTLAB_BIND_GEOMETRY_F(type, name, dflt, lo, hi, bounds, status, unit, ...) names.append(#name);
#define BOTLAB_BIND_GEOMETRY_E(type, name, dflt, count, ...) names.append(#name);
#define BOTLAB_BIND_GEOMETRY_S(type, name, prefix, doc) names.append(#name);
nb::tuple geometry_rows()
{
    nb::list names;
    BOTLAB_GEOMETRY_FIELDS(BOTLAB_BIND_GEOMETRY_F, BOTLAB_BIND_GEOMETRY_E, BOTLAB_BIND_GEOMETRY_S)
    return nb::tuple(names);
}
#undef BOTLAB_BIND_GEOMETRY_F
#undef BOTLAB_BIND_GEOMETRY_E
#undef BOTLAB_BIND_GEOMETRY_S

} // namespace

void bind_firmware(nb::module_ &m)
{
    // HeadingSource is bound by bind_gyro (before this), with the gyro enums.
    auto cfg = params_bind::config_class<botlab_firmware_config_t>(
        m, "FirmwareConfigC", botlab_firmware_default_config,
        "The firmware loop's config (firmware.h); the sub-configs' copies of the "
        "fields in __handed_down__ are ignored: the firmware-level field is used");
    BOTLAB_BIND_FIELDS(cfg, botlab_firmware_config_t, BOTLAB_FIRMWARE_CONFIG_FIELDS);
    cfg.attr("__handed_down__") = handed_down();
    cfg.attr("__geometry__") = geometry_rows();
    cfg.def("used", [](const botlab_firmware_config_t &c) { return botlab_firmware_used_config(&c); },
            "this config with the handed-down fields copied into the sub-configs, as the firmware uses it");
    nb::class_<botlab_firmware_output_t>(m, "FirmwareOutputC")
        .def(nb::init<>())
        .def_ro("duty_left", &botlab_firmware_output_t::duty_left)
        .def_ro("duty_right", &botlab_firmware_output_t::duty_right)
        .def_ro("left", &botlab_firmware_output_t::left)
        .def_ro("right", &botlab_firmware_output_t::right)
        .def_ro("drive", &botlab_firmware_output_t::drive)
        .def_ro("status", &botlab_firmware_output_t::status)
        .def_ro("dtheta_odometry_rad", &botlab_firmware_output_t::dtheta_odometry_rad)
        .def_ro("dtheta_gyro_rad", &botlab_firmware_output_t::dtheta_gyro_rad)
        .def_ro("hold_yaw_rate_rad_s", &botlab_firmware_output_t::hold_yaw_rate_rad_s)
        .def_ro("dtheta_rad", &botlab_firmware_output_t::dtheta_rad)
        .def_ro("imu_state", &botlab_firmware_output_t::imu_state)
        .def_ro("imu_trusted", &botlab_firmware_output_t::imu_trusted)
        .def_ro("gyro_bias_rad_s", &botlab_firmware_output_t::gyro_bias_rad_s)
        .def_ro("heading_source_used", &botlab_firmware_output_t::heading_source_used)
        .def_prop_ro("pose", [](const botlab_firmware_output_t &o) { return pose_tuple(o.pose); });
    nb::class_<Firmware>(m, "FirmwareC")
        .def(nb::init<const botlab_firmware_config_t &>())
        .def("reset", [](Firmware &f) { botlab_firmware_reset(&f.state); })
        // as the board's ODOMETRY_RESET: the pose is set, nothing else changes
        .def("reset_odometry", [](Firmware &f, float x_m, float y_m, float heading_rad) {
            botlab_odometry_reset_to(&f.state.odometry, x_m, y_m, heading_rad);
        }, nb::arg("x_m") = 0.0f, nb::arg("y_m") = 0.0f, nb::arg("heading_rad") = 0.0f)
        .def("command", [](Firmware &f, const botlab_drive_command_t &c) { return botlab_firmware_command(&f.state, &c); })
        .def("step", [](Firmware &f, uint32_t left, uint32_t right, float dt_s, bool gyro_new, float gyro_z) {
            botlab_firmware_input_t in{left, right, dt_s, gyro_new, gyro_z};
            botlab_firmware_output_t out{};
            botlab_firmware_step(&f.state, &in, &out);
            return out;
        }, nb::arg("left"), nb::arg("right"), nb::arg("dt_s"), nb::arg("gyro_new") = false, nb::arg("gyro_z") = 0.0f);
}

