// Bindings of the drive controller (core/include/botlab/drive.h).
#include "bindings.h"
#include "params_bind.h"

#include <nanobind/stl/tuple.h>

extern "C" {
#include "botlab/drive.h"
}

namespace {

using Drive = Handle<botlab_drive_t>;

} // namespace

void bind_drive(nb::module_ &m)
{
    BOTLAB_BIND_ENUM(m, botlab_drive_mode_t, "DriveMode", "how a drive command is followed",
                     BOTLAB_DRIVE_MODE_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_setpoint_kind_t, "SetpointKind", "which set-point a velocity command gives",
                     BOTLAB_SETPOINT_KIND_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_gains_preset_t, "GainsPreset", "the report's gain tables",
                     BOTLAB_GAINS_PRESET_VALUES);

    auto loop_gains = params_bind::config_class<botlab_drive_loop_gains_t>(
        m, "DriveLoopGainsC", botlab_drive_loop_gains_default_config, "Gains of one drive loop (drive.h)");
    BOTLAB_BIND_FIELDS(loop_gains, botlab_drive_loop_gains_t, BOTLAB_DRIVE_LOOP_GAINS_FIELDS);
    auto heading_gains = params_bind::config_class<botlab_drive_heading_gains_t>(
        m, "DriveHeadingGainsC", botlab_drive_heading_gains_default_config,
        "The frame modes' heading hold (drive.h)");
    BOTLAB_BIND_FIELDS(heading_gains, botlab_drive_heading_gains_t, BOTLAB_DRIVE_HEADING_GAINS_FIELDS);
    auto gains = params_bind::config_class<botlab_drive_gains_t>(
        m, "DriveGainsC", botlab_drive_gains_default_config, "Gains of the drive's four loops and its heading hold (drive.h)");
    BOTLAB_BIND_FIELDS(gains, botlab_drive_gains_t, BOTLAB_DRIVE_GAINS_FIELDS);
    m.def("drive_preset_gains", &botlab_drive_preset_gains);
    // after WheelCalibrationConfigC (bind_core), which it holds
    auto config = params_bind::config_class<botlab_drive_config_t>(
        m, "DriveConfigC", botlab_drive_default_config, "The drive controller's configuration (drive.h)");
    BOTLAB_BIND_FIELDS(config, botlab_drive_config_t, BOTLAB_DRIVE_CONFIG_FIELDS);
    // a command is not a config: zero-initialised, which is its table's defaults
    auto command = nb::class_<botlab_drive_command_t>(m, "DriveCommandC", "One drive command (drive.h)");
    command.def(nb::init<>());
    BOTLAB_BIND_FIELDS(command, botlab_drive_command_t, BOTLAB_DRIVE_COMMAND_FIELDS);
    nb::class_<botlab_drive_output_t>(m, "DriveOutputC")
        .def(nb::init<>())
        .def_ro("duty_left", &botlab_drive_output_t::duty_left)
        .def_ro("duty_right", &botlab_drive_output_t::duty_right)
        .def_ro("setpoint_left_m_s", &botlab_drive_output_t::setpoint_left_m_s)
        .def_ro("setpoint_right_m_s", &botlab_drive_output_t::setpoint_right_m_s)
        .def_ro("v_m_s", &botlab_drive_output_t::v_m_s)
        .def_ro("w_rad_s", &botlab_drive_output_t::w_rad_s)
        .def_ro("v_target_m_s", &botlab_drive_output_t::v_target_m_s)
        .def_ro("w_target_rad_s", &botlab_drive_output_t::w_target_rad_s)
        .def_ro("heading_error_rad", &botlab_drive_output_t::heading_error_rad)
        .def_ro("heading_from_gyro", &botlab_drive_output_t::heading_from_gyro)
        .def_ro("timed_out", &botlab_drive_output_t::timed_out);
    nb::class_<Drive>(m, "DriveC")
        .def("__init__", [](Drive *self, const botlab_drive_config_t &cfg) {
            construct_handle(self, cfg, botlab_drive_validate, botlab_drive_init, "DriveConfig");
        })
        .def("reset", [](Drive &d) { botlab_drive_reset(&d.state); })
        .def("command", [](Drive &d, const botlab_drive_command_t &c) { return botlab_drive_command(&d.state, &c); })
        .def("step", [](Drive &d, float l, float r) {
            botlab_drive_output_t out{};
            botlab_status_t st = botlab_drive_step(&d.state, l, r, &out);
            return nb::make_tuple(st, out);
        })
        .def("step_yaw_rate", [](Drive &d, float l, float r, float yaw_rate_rad_s) {
            botlab_drive_output_t out{};
            botlab_status_t st = botlab_drive_step_yaw_rate(&d.state, l, r, yaw_rate_rad_s, &out);
            return nb::make_tuple(st, out);
        })
        .def_prop_ro("max_wheel_speed_m_s", [](const Drive &d) { return d.state.max_wheel_speed_m_s; });
}

