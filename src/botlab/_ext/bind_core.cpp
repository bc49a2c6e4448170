// Bindings of core: config structs as plain classes, modules as handles whose
// constructor runs init (and raises ValueError naming the refused field).
#include "bindings.h"
#include "params_bind.h"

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
} // namespace

nb::tuple pose_tuple(const botlab_pose_t &p)
{
    return nb::make_tuple(p.x_m, p.y_m, p.heading_rad, p.heading_unwrapped_rad);
}

namespace {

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

    BOTLAB_BIND_ENUM(m, botlab_pid_antiwindup_t, "PidAntiwindup", "anti-windup of a PID (pid.h)",
                     BOTLAB_PID_ANTIWINDUP_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_pid_derivative_t, "PidDerivative", "what a PID's derivative acts on (pid.h)",
                     BOTLAB_PID_DERIVATIVE_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_odometry_integrator_t, "OdometryIntegrator",
                     "how odometry integrates a step (odometry.h)", BOTLAB_ODOMETRY_INTEGRATOR_VALUES);
}

void bind_filters(nb::module_ &m)
{
    auto lowpass_config = params_bind::config_class<botlab_lowpass_config_t>(
        m, "LowpassConfigC", botlab_lowpass_default_config, "A first-order low-pass filter (lowpass.h)");
    BOTLAB_BIND_FIELDS(lowpass_config, botlab_lowpass_config_t, BOTLAB_LOWPASS_CONFIG_FIELDS);
    nb::class_<Lowpass>(m, "LowpassC")
        .def("__init__", [](Lowpass *self, const botlab_lowpass_config_t &cfg) {
            construct_handle(self, cfg, botlab_lowpass_validate, botlab_lowpass_init, "LowpassConfig");
        })
        .def("reset", [](Lowpass &f) { botlab_lowpass_reset(&f.state); })
        .def("reset_to", [](Lowpass &f, float v) { botlab_lowpass_reset_to(&f.state, v); })
        .def("step", [](Lowpass &f, float x) { return botlab_lowpass_step(&f.state, x); })
        .def_prop_ro("alpha", [](const Lowpass &f) { return f.state.alpha; })
        .def_prop_ro("output", [](const Lowpass &f) { return botlab_lowpass_output(&f.state); });

    auto pid_config = params_bind::config_class<botlab_pid_config_t>(
        m, "PidConfigC", botlab_pid_default_config, "Gains and limits of one PID loop (pid.h)");
    BOTLAB_BIND_FIELDS(pid_config, botlab_pid_config_t, BOTLAB_PID_CONFIG_FIELDS);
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
    auto line = params_bind::config_class<botlab_calibration_line_t>(
        m, "CalibrationLineC", botlab_calibration_line_default_config,
        "One direction's motor line: duty = slope * rim speed + intercept (wheel_calibration.h)");
    BOTLAB_BIND_FIELDS(line, botlab_calibration_line_t, BOTLAB_CALIBRATION_LINE_CONFIG_FIELDS);
    auto wheel = params_bind::config_class<botlab_wheel_calibration_config_t>(
        m, "WheelCalibrationConfigC", botlab_wheel_calibration_default_config,
        "A wheel's forward and reverse motor lines (wheel_calibration.h)");
    BOTLAB_BIND_FIELDS(wheel, botlab_wheel_calibration_config_t, BOTLAB_WHEEL_CALIBRATION_CONFIG_FIELDS);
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

    auto encoder = params_bind::config_class<botlab_encoder_config_t>(
        m, "EncoderConfigC", botlab_encoder_default_config, "A quadrature encoder (encoder.h)");
    BOTLAB_BIND_FIELDS(encoder, botlab_encoder_config_t, BOTLAB_ENCODER_CONFIG_FIELDS);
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
    auto odometry = params_bind::config_class<botlab_odometry_config_t>(
        m, "OdometryConfigC", botlab_odometry_default_config, "Differential-drive odometry (odometry.h)");
    BOTLAB_BIND_FIELDS(odometry, botlab_odometry_config_t, BOTLAB_ODOMETRY_CONFIG_FIELDS);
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

} // namespace

void bind_core(nb::module_ &m)
{
    bind_enums(m);
    bind_filters(m);
    bind_wheels(m);
    bind_odometry(m);
}
