// Bindings of the gyro modules: IMU health, gyro bias, gyrodometry.
#include "bindings.h"
#include "params_bind.h"

#include <nanobind/stl/tuple.h>

extern "C" {
#include "botlab/firmware.h"
#include "botlab/gyro_bias.h"
#include "botlab/gyrodometry.h"
#include "botlab/imu_health.h"
}


namespace {

using ImuHealth = Handle<botlab_imu_health_t>;
using GyroBias = Handle<botlab_gyro_bias_t>;
using Gyrodometry = Handle<botlab_gyrodometry_t>;

} // namespace

void bind_gyro(nb::module_ &m)
{
    BOTLAB_BIND_ENUM(m, botlab_imu_state_t, "ImuState", "state of the IMU health monitor (imu_health.h)",
                     BOTLAB_IMU_STATE_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_gyrodometry_source_t, "GyrodometrySource",
                     "where a gyrodometry step's heading increment came from (gyrodometry.h)",
                     BOTLAB_GYRODOMETRY_SOURCE_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_heading_source_t, "HeadingSource", "where the firmware's heading comes from (firmware.h)",
                     BOTLAB_HEADING_SOURCE_VALUES);

    auto health_config = params_bind::config_class<botlab_imu_health_config_t>(
        m, "ImuHealthConfigC", botlab_imu_health_default_config, "IMU health monitor limits (imu_health.h)");
    BOTLAB_BIND_FIELDS(health_config, botlab_imu_health_config_t, BOTLAB_IMU_HEALTH_CONFIG_FIELDS);
    m.def("imu_health_default_config", &botlab_imu_health_default_config);
    nb::class_<ImuHealth>(m, "ImuHealthC")
        .def("__init__", [](ImuHealth *self, const botlab_imu_health_config_t &cfg) {
            construct_handle(self, cfg, botlab_imu_health_validate, botlab_imu_health_init, "ImuHealthConfig");
        })
        .def("reset", [](ImuHealth &h) { botlab_imu_health_reset(&h.state); })
        .def("step", [](ImuHealth &h, bool new_sample, float gyro_z, float dt_s) {
            return botlab_imu_health_step(&h.state, new_sample, gyro_z, dt_s);
        })
        .def_prop_ro("state", [](const ImuHealth &h) { return botlab_imu_health_state(&h.state); })
        .def_prop_ro("trusted", [](const ImuHealth &h) { return botlab_imu_health_trusted(&h.state); })
        .def_prop_ro("provisional", [](const ImuHealth &h) { return botlab_imu_health_provisional(&h.state); })
        .def_prop_ro("fault_count", [](const ImuHealth &h) { return h.state.fault_count; });

    auto bias_config = params_bind::config_class<botlab_gyro_bias_config_t>(
        m, "GyroBiasConfigC", botlab_gyro_bias_default_config, "gyro bias estimator (gyro_bias.h)");
    BOTLAB_BIND_FIELDS(bias_config, botlab_gyro_bias_config_t, BOTLAB_GYRO_BIAS_CONFIG_FIELDS);
    m.def("gyro_bias_default_config", &botlab_gyro_bias_default_config);
    nb::class_<GyroBias>(m, "GyroBiasC")
        .def("__init__", [](GyroBias *self, const botlab_gyro_bias_config_t &cfg) {
            construct_handle(self, cfg, botlab_gyro_bias_validate, botlab_gyro_bias_init, "GyroBiasConfig");
        })
        .def("reset", [](GyroBias &b) { botlab_gyro_bias_reset(&b.state); })
        .def("step", [](GyroBias &b, float gyro_z, bool trusted, bool still) {
            return botlab_gyro_bias_step(&b.state, gyro_z, trusted, still);
        })
        .def_prop_ro("estimate", [](const GyroBias &b) { return botlab_gyro_bias_estimate(&b.state); })
        .def_prop_ro("samples", [](const GyroBias &b) { return botlab_gyro_bias_samples(&b.state); });

    auto gyrodometry_config = params_bind::config_class<botlab_gyrodometry_config_t>(
        m, "GyrodometryConfigC", botlab_gyrodometry_default_config,
        "gyrodometry threshold and monitor use (gyrodometry.h)");
    BOTLAB_BIND_FIELDS(gyrodometry_config, botlab_gyrodometry_config_t, BOTLAB_GYRODOMETRY_CONFIG_FIELDS);
    m.def("gyrodometry_default_config", &botlab_gyrodometry_default_config);
    m.def("gyrodometry_report_config", &botlab_gyrodometry_report_config, nb::arg("dt_s"));
    nb::class_<Gyrodometry>(m, "GyrodometryC")
        .def("__init__", [](Gyrodometry *self, const botlab_gyrodometry_config_t &cfg) {
            construct_handle(self, cfg, botlab_gyrodometry_validate, botlab_gyrodometry_init, "GyrodometryConfig");
        })
        .def("reset", [](Gyrodometry &g) { botlab_gyrodometry_reset(&g.state); })
        .def("step", [](Gyrodometry &g, float d_odo, float d_gyro, bool trusted) {
            return botlab_gyrodometry_step(&g.state, d_odo, d_gyro, trusted);
        })
        .def("step_provisional", [](Gyrodometry &g, float d_odo, float d_gyro) {
            return botlab_gyrodometry_step_provisional(&g.state, d_odo, d_gyro);
        })
        .def_prop_ro("heading_rad", [](const Gyrodometry &g) { return botlab_gyrodometry_heading(&g.state); })
        .def_prop_ro("source", [](const Gyrodometry &g) { return botlab_gyrodometry_source(&g.state); })
        .def_prop_ro("threshold_rad", [](const Gyrodometry &g) { return botlab_gyrodometry_threshold(&g.state); });
}
