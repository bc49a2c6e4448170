// Bindings of core: config structs as plain classes, modules as handles whose
// constructor runs init (and raises ValueError naming the refused field).
#include "bindings.h"

#include <nanobind/stl/tuple.h>

extern "C" {
#include "botlab/drive.h"
#include "botlab/encoder.h"
#include "botlab/firmware.h"
#include "botlab/lowpass.h"
#include "botlab/odometry.h"
#include "botlab/pid.h"
#include "botlab/wheel_calibration.h"
}


namespace {

using Lowpass = Handle<botlab_lowpass_t>;
using Pid = Handle<botlab_pid_t>;
using WheelCalibration = Handle<botlab_wheel_calibration_t>;
using Encoder = Handle<botlab_encoder_t>;
using Odometry = Handle<botlab_odometry_t>;
using Drive = Handle<botlab_drive_t>;
struct Firmware {
    botlab_firmware_t state{};
    explicit Firmware(const botlab_firmware_config_t &cfg)
    {
        // Each part is validated on its own so the error names the part too.
        validate_or_raise(cfg.left_encoder, botlab_encoder_validate, "FirmwareConfig.left_encoder");
        validate_or_raise(cfg.right_encoder, botlab_encoder_validate, "FirmwareConfig.right_encoder");
        validate_or_raise(cfg.odometry, botlab_odometry_validate, "FirmwareConfig.odometry");
        validate_or_raise(cfg.drive, botlab_drive_validate, "FirmwareConfig.drive");
        if (cfg.heading_source == BOTLAB_HEADING_GYRODOMETRY) {
            validate_or_raise(cfg.imu_health, botlab_imu_health_validate, "FirmwareConfig.imu_health");
            validate_or_raise(cfg.gyro_bias, botlab_gyro_bias_validate, "FirmwareConfig.gyro_bias");
            validate_or_raise(cfg.gyrodometry, botlab_gyrodometry_validate, "FirmwareConfig.gyrodometry");
        }
        validate_or_raise(cfg, botlab_firmware_validate, "FirmwareConfig");
        botlab_check(botlab_firmware_init(&state, &cfg), "FirmwareConfig", nullptr);
    }
};

nb::tuple pose_tuple(const botlab_pose_t &p)
{
    return nb::make_tuple(p.x_m, p.y_m, p.heading_rad, p.heading_unwrapped_rad);
}

void bind_enums(nb::module_ &m)
{
    nb::enum_<botlab_status_t>(m, "Status")
        .value("OK", BOTLAB_OK)
        .value("NULL", BOTLAB_ERR_NULL)
        .value("NONFINITE", BOTLAB_ERR_NONFINITE)
        .value("RADIUS", BOTLAB_ERR_RADIUS)
        .value("BASE", BOTLAB_ERR_BASE)
        .value("PERIOD", BOTLAB_ERR_PERIOD)
        .value("NYQUIST", BOTLAB_ERR_NYQUIST)
        .value("LIMITS", BOTLAB_ERR_LIMITS)
        .value("GAIN", BOTLAB_ERR_GAIN)
        .value("MODE", BOTLAB_ERR_MODE)
        .value("CALIBRATION", BOTLAB_ERR_CALIBRATION)
        .value("RESOLUTION", BOTLAB_ERR_RESOLUTION)
        .value("POLARITY", BOTLAB_ERR_POLARITY)
        .value("FACTOR", BOTLAB_ERR_FACTOR)
        .value("RANGE", BOTLAB_ERR_RANGE)
        .value("PATH", BOTLAB_ERR_PATH);
    m.def("status_name", [](botlab_status_t s) { return botlab_status_name(s); });

    nb::enum_<botlab_pid_antiwindup_t>(m, "PidAntiwindup")
        .value("NONE", BOTLAB_PID_ANTIWINDUP_NONE)
        .value("CLAMP", BOTLAB_PID_ANTIWINDUP_CLAMP)
        .value("CONDITIONAL", BOTLAB_PID_ANTIWINDUP_CONDITIONAL)
        .value("BACK_CALCULATION", BOTLAB_PID_ANTIWINDUP_BACK_CALCULATION);
    nb::enum_<botlab_pid_derivative_t>(m, "PidDerivative")
        .value("ON_MEASUREMENT", BOTLAB_PID_DERIVATIVE_ON_MEASUREMENT)
        .value("ON_ERROR", BOTLAB_PID_DERIVATIVE_ON_ERROR);
    nb::enum_<botlab_odometry_integrator_t>(m, "OdometryIntegrator")
        .value("EULER", BOTLAB_ODOMETRY_EULER)
        .value("MIDPOINT", BOTLAB_ODOMETRY_MIDPOINT)
        .value("EXACT_ARC", BOTLAB_ODOMETRY_EXACT_ARC);
    nb::enum_<botlab_drive_mode_t>(m, "DriveMode")
        .value("PWM", BOTLAB_DRIVE_PWM)
        .value("OPEN_LOOP", BOTLAB_DRIVE_OPEN_LOOP)
        .value("WHEEL_PID", BOTLAB_DRIVE_WHEEL_PID)
        .value("FRAME_SIMPLE", BOTLAB_DRIVE_FRAME_SIMPLE)
        .value("FRAME_ADVANCED", BOTLAB_DRIVE_FRAME_ADVANCED);
    nb::enum_<botlab_setpoint_kind_t>(m, "SetpointKind")
        .value("BODY", BOTLAB_SETPOINT_BODY)
        .value("WHEELS", BOTLAB_SETPOINT_WHEELS);
    nb::enum_<botlab_gains_preset_t>(m, "GainsPreset")
        .value("WHEEL_PID", BOTLAB_GAINS_WHEEL_PID)
        .value("FRAME_SIMPLE", BOTLAB_GAINS_FRAME_SIMPLE)
        .value("FRAME_ADVANCED", BOTLAB_GAINS_FRAME_ADVANCED);
}

void bind_filters(nb::module_ &m)
{
    nb::class_<botlab_lowpass_config_t>(m, "LowpassConfigC")
        .def(nb::init<>())
        .RW(botlab_lowpass_config_t, cutoff_hz)
        .RW(botlab_lowpass_config_t, dt_s);
    nb::class_<Lowpass>(m, "LowpassC")
        .def("__init__", [](Lowpass *self, const botlab_lowpass_config_t &cfg) {
            construct_handle(self, cfg, botlab_lowpass_validate, botlab_lowpass_init, "LowpassConfig");
        })
        .def("reset", [](Lowpass &f) { botlab_lowpass_reset(&f.state); })
        .def("reset_to", [](Lowpass &f, float v) { botlab_lowpass_reset_to(&f.state, v); })
        .def("step", [](Lowpass &f, float x) { return botlab_lowpass_step(&f.state, x); })
        .def_prop_ro("alpha", [](const Lowpass &f) { return f.state.alpha; })
        .def_prop_ro("output", [](const Lowpass &f) { return botlab_lowpass_output(&f.state); });

    nb::class_<botlab_pid_config_t>(m, "PidConfigC")
        .def(nb::init<>())
        .RW(botlab_pid_config_t, kp).RW(botlab_pid_config_t, ki).RW(botlab_pid_config_t, kd)
        .RW(botlab_pid_config_t, dt_s).RW(botlab_pid_config_t, d_cutoff_hz)
        .RW(botlab_pid_config_t, out_min).RW(botlab_pid_config_t, out_max)
        .RW(botlab_pid_config_t, integral_min).RW(botlab_pid_config_t, integral_max)
        .RW(botlab_pid_config_t, tracking_time_s).RW(botlab_pid_config_t, integral_band)
        .RW(botlab_pid_config_t, antiwindup).RW(botlab_pid_config_t, derivative);
    nb::class_<Pid>(m, "PidC")
        .def("__init__", [](Pid *self, const botlab_pid_config_t &cfg) {
            construct_handle(self, cfg, botlab_pid_validate, botlab_pid_init, "PidConfig");
        })
        .def("reset", [](Pid &p) { botlab_pid_reset(&p.state); })
        .def("reset_to", [](Pid &p, float out, float ff) { botlab_pid_reset_to(&p.state, out, ff); })
        .def("set_gains", [](Pid &p, float kp, float ki, float kd) {
            botlab_check(botlab_pid_set_gains(&p.state, kp, ki, kd), "Pid.set_gains", nullptr);
        })
        .def("step", [](Pid &p, float sp, float meas, float ff) {
            return botlab_pid_step(&p.state, sp, meas, ff);
        })
        .def("step_checked", [](Pid &p, float sp, float meas, float ff) {
            float out = 0.0f;
            botlab_status_t st = botlab_pid_step_checked(&p.state, sp, meas, ff, &out);
            return nb::make_tuple(st, out);
        })
        .def_prop_ro("output", [](const Pid &p) { return botlab_pid_output(&p.state); })
        .def_prop_ro("integral", [](const Pid &p) { return botlab_pid_integral(&p.state); })
        .def_prop_ro("p_term", [](const Pid &p) { return p.state.p_term; })
        .def_prop_ro("d_term", [](const Pid &p) { return p.state.d_term; })
        .def_prop_ro("tracking_time_s", [](const Pid &p) { return p.state.tracking_time_s; });
}

void bind_wheels(nb::module_ &m)
{
    nb::class_<botlab_calibration_line_t>(m, "CalibrationLineC")
        .def(nb::init<>())
        .RW(botlab_calibration_line_t, slope)
        .RW(botlab_calibration_line_t, intercept);
    nb::class_<botlab_wheel_calibration_config_t>(m, "WheelCalibrationConfigC")
        .def(nb::init<>())
        .RW(botlab_wheel_calibration_config_t, forward)
        .RW(botlab_wheel_calibration_config_t, reverse);
    nb::class_<WheelCalibration>(m, "WheelCalibrationC")
        .def("__init__", [](WheelCalibration *self, const botlab_wheel_calibration_config_t &cfg) {
            construct_handle(self, cfg, botlab_wheel_calibration_validate, botlab_wheel_calibration_init, "WheelCalibrationConfig");
        })
        .def("duty", [](const WheelCalibration &c, float v) {
            return botlab_wheel_calibration_duty(&c.state, v);
        })
        .def("speed", [](const WheelCalibration &c, float d) {
            return botlab_wheel_calibration_speed(&c.state, d);
        })
        .def_prop_ro("max_forward_m_s", [](const WheelCalibration &c) {
            return botlab_wheel_calibration_max_forward_m_s(&c.state);
        })
        .def_prop_ro("max_reverse_m_s", [](const WheelCalibration &c) {
            return botlab_wheel_calibration_max_reverse_m_s(&c.state);
        });

    nb::class_<botlab_encoder_config_t>(m, "EncoderConfigC")
        .def(nb::init<>())
        .RW(botlab_encoder_config_t, encoder_resolution)
        .RW(botlab_encoder_config_t, gear_ratio)
        .RW(botlab_encoder_config_t, wheel_radius_m)
        .RW(botlab_encoder_config_t, polarity)
        .RW(botlab_encoder_config_t, max_speed_m_s);
    nb::class_<botlab_encoder_sample_t>(m, "EncoderSampleC")
        .def(nb::init<>())
        .def_ro("delta_counts", &botlab_encoder_sample_t::delta_counts)
        .def_ro("delta_angle_rad", &botlab_encoder_sample_t::delta_angle_rad)
        .def_ro("arc_m", &botlab_encoder_sample_t::arc_m)
        .def_ro("speed_m_s", &botlab_encoder_sample_t::speed_m_s);
    nb::class_<Encoder>(m, "EncoderC")
        .def("__init__", [](Encoder *self, const botlab_encoder_config_t &cfg) {
            construct_handle(self, cfg, botlab_encoder_validate, botlab_encoder_init, "EncoderConfig");
        })
        .def("reset", [](Encoder &e) { botlab_encoder_reset(&e.state); })
        .def("step", [](Encoder &e, uint32_t raw, float dt_s) {
            botlab_encoder_sample_t sample{};
            botlab_status_t st = botlab_encoder_step(&e.state, raw, dt_s, &sample);
            return nb::make_tuple(st, sample);
        })
        .def_prop_ro("counts_per_rev", [](const Encoder &e) { return botlab_encoder_counts_per_rev(&e.state); })
        .def_prop_ro("total_counts", [](const Encoder &e) { return botlab_encoder_total_counts(&e.state); })
        .def_prop_ro("angle_rad", [](const Encoder &e) { return botlab_encoder_angle_rad(&e.state); });
}

void bind_odometry(nb::module_ &m)
{
    nb::class_<botlab_odometry_config_t>(m, "OdometryConfigC")
        .def(nb::init<>())
        .RW(botlab_odometry_config_t, wheel_base_m)
        .RW(botlab_odometry_config_t, left_radius_factor)
        .RW(botlab_odometry_config_t, right_radius_factor)
        .RW(botlab_odometry_config_t, wheel_base_factor)
        .RW(botlab_odometry_config_t, integrator);
    nb::class_<Odometry>(m, "OdometryC")
        .def("__init__", [](Odometry *self, const botlab_odometry_config_t &cfg) {
            construct_handle(self, cfg, botlab_odometry_validate, botlab_odometry_init, "OdometryConfig");
        })
        .def("reset", [](Odometry &o) { botlab_odometry_reset(&o.state); })
        .def("reset_to", [](Odometry &o, float x, float y, float h) { botlab_odometry_reset_to(&o.state, x, y, h); })
        .def("step", [](Odometry &o, float l, float r) { return botlab_odometry_step(&o.state, l, r); })
        .def("step_increments", [](Odometry &o, float d, float th) {
            return botlab_odometry_step_increments(&o.state, d, th);
        })
        .def("increments", [](const Odometry &o, float l, float r) {
            float d = 0.0f, th = 0.0f;
            botlab_odometry_increments(&o.state, l, r, &d, &th);
            return nb::make_tuple(d, th);
        })
        .def_prop_ro("pose", [](const Odometry &o) { return pose_tuple(*botlab_odometry_pose(&o.state)); });
    m.def("wrap_angle", &botlab_wrap_angle);
}

void bind_drive(nb::module_ &m)
{
    nb::class_<botlab_drive_loop_gains_t>(m, "DriveLoopGainsC")
        .def(nb::init<>())
        .RW(botlab_drive_loop_gains_t, kp).RW(botlab_drive_loop_gains_t, ki)
        .RW(botlab_drive_loop_gains_t, kd).RW(botlab_drive_loop_gains_t, d_cutoff_hz)
        .RW(botlab_drive_loop_gains_t, integral_limit).RW(botlab_drive_loop_gains_t, integral_band);
    nb::class_<botlab_drive_gains_t>(m, "DriveGainsC")
        .def(nb::init<>())
        .RW(botlab_drive_gains_t, left_wheel).RW(botlab_drive_gains_t, right_wheel)
        .RW(botlab_drive_gains_t, forward).RW(botlab_drive_gains_t, turn);
    m.def("drive_preset_gains", &botlab_drive_preset_gains);
    nb::class_<botlab_drive_config_t>(m, "DriveConfigC")
        .def(nb::init<>())
        .RW(botlab_drive_config_t, dt_s).RW(botlab_drive_config_t, wheel_base_m)
        .RW(botlab_drive_config_t, left_calibration).RW(botlab_drive_config_t, right_calibration)
        .RW(botlab_drive_config_t, gains).RW(botlab_drive_config_t, wheel_feedforward)
        .RW(botlab_drive_config_t, max_accel_m_s2).RW(botlab_drive_config_t, max_angular_accel_rad_s2)
        .RW(botlab_drive_config_t, max_wheel_speed_m_s).RW(botlab_drive_config_t, command_timeout_s);
    nb::class_<botlab_drive_command_t>(m, "DriveCommandC")
        .def(nb::init<>())
        .RW(botlab_drive_command_t, mode).RW(botlab_drive_command_t, kind)
        .RW(botlab_drive_command_t, vx_m_s).RW(botlab_drive_command_t, wz_rad_s)
        .RW(botlab_drive_command_t, left_m_s).RW(botlab_drive_command_t, right_m_s)
        .RW(botlab_drive_command_t, duty_left).RW(botlab_drive_command_t, duty_right);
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
        .def_prop_ro("max_wheel_speed_m_s", [](const Drive &d) { return d.state.max_wheel_speed_m_s; });
}

void bind_firmware(nb::module_ &m)
{
    nb::class_<botlab_firmware_config_t>(m, "FirmwareConfigC")
        .def(nb::init<>())
        .RW(botlab_firmware_config_t, left_encoder).RW(botlab_firmware_config_t, right_encoder)
        .RW(botlab_firmware_config_t, odometry).RW(botlab_firmware_config_t, drive)
        .RW(botlab_firmware_config_t, left_motor_polarity).RW(botlab_firmware_config_t, right_motor_polarity)
        .RW(botlab_firmware_config_t, heading_source).RW(botlab_firmware_config_t, imu_health)
        .RW(botlab_firmware_config_t, gyro_bias).RW(botlab_firmware_config_t, gyrodometry);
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
        .def_ro("dtheta_rad", &botlab_firmware_output_t::dtheta_rad)
        .def_ro("imu_state", &botlab_firmware_output_t::imu_state)
        .def_ro("imu_trusted", &botlab_firmware_output_t::imu_trusted)
        .def_ro("gyro_bias_rad_s", &botlab_firmware_output_t::gyro_bias_rad_s)
        .def_ro("heading_source_used", &botlab_firmware_output_t::heading_source_used)
        .def_prop_ro("pose", [](const botlab_firmware_output_t &o) { return pose_tuple(o.pose); });
    nb::class_<Firmware>(m, "FirmwareC")
        .def(nb::init<const botlab_firmware_config_t &>())
        .def("reset", [](Firmware &f) { botlab_firmware_reset(&f.state); })
        .def("command", [](Firmware &f, const botlab_drive_command_t &c) { return botlab_firmware_command(&f.state, &c); })
        .def("step", [](Firmware &f, uint32_t left, uint32_t right, float dt_s, bool gyro_new, float gyro_z) {
            botlab_firmware_input_t in{left, right, dt_s, gyro_new, gyro_z};
            botlab_firmware_output_t out{};
            botlab_firmware_step(&f.state, &in, &out);
            return out;
        }, nb::arg("left"), nb::arg("right"), nb::arg("dt_s"), nb::arg("gyro_new") = false, nb::arg("gyro_z") = 0.0f);
}

} // namespace

void bind_core(nb::module_ &m)
{
    bind_enums(m);
    bind_filters(m);
    bind_wheels(m);
    bind_odometry(m);
    bind_drive(m);
    bind_firmware(m);
}
