// Bindings of the host-side controllers: the path follower
// (core/include/botlab/path_follower.h) and the maneuvers (maneuver.h).
//
// The C follower keeps a pointer to a caller-owned path: the handle owns a
// copy of the waypoints, so the Python list may go away after construction.
#include "bindings.h"
#include "params_bind.h"

#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <string>
#include <tuple>
#include <vector>

extern "C" {
#include "botlab/maneuver.h"
#include "botlab/path_follower.h"
}


void bind_path(nb::module_ &m);  // called from module.cpp

namespace {

using WaypointTuple = std::tuple<float, float, float>;  // x_m, y_m, heading_rad

struct PathFollower {
    std::vector<botlab_waypoint_t> path;  // the state points into it: never resized
    botlab_path_follower_t state{};

    PathFollower(const botlab_path_follower_config_t &cfg, const std::vector<WaypointTuple> &waypoints)
    {
        validate_or_raise(cfg, botlab_path_follower_validate, "PathFollowerConfig");
        path.reserve(waypoints.size());
        for (const WaypointTuple &w : waypoints) {
            path.push_back(botlab_waypoint_t{std::get<0>(w), std::get<1>(w), std::get<2>(w)});
        }
        botlab_field_path_t where{};
        const botlab_status_t st =
            botlab_path_follower_validate_path(path.data(), static_cast<uint32_t>(path.size()), &where);
        if (st != BOTLAB_OK) {
            // where names the waypoint ("path[3]") and, for a non-finite value, its member.
            const std::string named(where.path);
            const std::string why = path.empty()            ? "needs at least one waypoint"
                                    : named.back() == ']' ? "repeated waypoint"
                                                          : "non-finite value";
            throw nb::value_error((named + ": " + botlab_status_name(st) + " (" + why + ")").c_str());
        }
        botlab_check(botlab_path_follower_init(&state, &cfg, path.data(), static_cast<uint32_t>(path.size())),
                     "PathFollower", nullptr);
    }
    PathFollower(const PathFollower &) = delete;
    PathFollower &operator=(const PathFollower &) = delete;
};

} // namespace

void bind_path(nb::module_ &m)
{
    BOTLAB_BIND_ENUM(m, botlab_path_controller_t, "PathController", "the path follower's control law",
                     BOTLAB_PATH_CONTROLLER_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_path_speed_t, "PathSpeed", "the path follower's speed presets",
                     BOTLAB_PATH_SPEED_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_path_status_t, "PathStatus", "where the path follower is on its path",
                     BOTLAB_PATH_STATUS_VALUES);

    using C = botlab_path_follower_config_t;
    auto config = params_bind::config_class<C>(m, "PathFollowerConfigC", botlab_path_follower_default_config,
                                               "limits, tolerances and gains of the path follower (path_follower.h)");
    BOTLAB_BIND_FIELDS(config, botlab_path_follower_config_t, BOTLAB_PATH_FOLLOWER_CONFIG_FIELDS);
    m.def("path_follower_default_config", &botlab_path_follower_default_config);
    m.def("path_follower_preset", &botlab_path_follower_preset, nb::arg("controller"), nb::arg("speed"));

    using O = botlab_path_follower_output_t;
    nb::class_<O>(m, "PathFollowerOutputC")
        .def(nb::init<>())
        .def_ro("v_m_s", &O::v_m_s)
        .def_ro("w_rad_s", &O::w_rad_s)
        .def_ro("status", &O::status)
        .def_ro("target_index", &O::target_index)
        .def_ro("cross_track_m", &O::cross_track_m)
        .def_ro("remaining_m", &O::remaining_m)
        .def_ro("lookahead_m", &O::lookahead_m)
        .def_ro("carrot_x_m", &O::carrot_x_m)
        .def_ro("carrot_y_m", &O::carrot_y_m)
        .def_ro("rotating", &O::rotating);

    nb::class_<PathFollower>(m, "PathFollowerC")
        .def(nb::init<const C &, const std::vector<WaypointTuple> &>(), nb::arg("config"), nb::arg("path"),
             "path: a list of (x_m, y_m, heading_rad); heading is used at the goal only")
        .def("reset", [](PathFollower &p) { botlab_path_follower_reset(&p.state); })
        .def("step", [](PathFollower &p, float x_m, float y_m, float heading_rad, float dt_s) {
            const botlab_pose_t estimate{x_m, y_m, heading_rad, heading_rad};
            O out{};
            const botlab_status_t st = botlab_path_follower_step(&p.state, &estimate, dt_s, &out);
            return nb::make_tuple(st, out);
        }, nb::arg("x_m"), nb::arg("y_m"), nb::arg("heading_rad"), nb::arg("dt_s"))
        .def_prop_ro("status", [](const PathFollower &p) { return botlab_path_follower_status(&p.state); })
        .def_prop_ro("n_waypoints", [](const PathFollower &p) { return p.state.n_waypoints; })
        .def_prop_ro("config", [](const PathFollower &p) { return p.state.cfg; });

    BOTLAB_BIND_ENUM(m, botlab_maneuver_kind_t, "ManeuverKind", "drive a distance or turn an angle",
                     BOTLAB_MANEUVER_KIND_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_maneuver_status_t, "ManeuverStatus", "how a maneuver stands",
                     BOTLAB_MANEUVER_STATUS_VALUES);
    using MC = botlab_maneuver_config_t;
    auto mconfig = params_bind::config_class<MC>(m, "ManeuverConfigC", botlab_maneuver_default_config,
                                                 "a drive or turn leg on odometry (maneuver.h)");
    BOTLAB_BIND_FIELDS(mconfig, botlab_maneuver_config_t, BOTLAB_MANEUVER_CONFIG_FIELDS);
    using MO = botlab_maneuver_output_t;
    nb::class_<MO>(m, "ManeuverOutputC")
        .def(nb::init<>())
        .def_ro("vx_m_s", &MO::vx_m_s)
        .def_ro("wz_rad_s", &MO::wz_rad_s)
        .def_ro("status", &MO::status)
        .def_ro("progress", &MO::progress);
    nb::class_<botlab_maneuver_t>(m, "ManeuverC")
        .def("__init__", [](botlab_maneuver_t *self, const MC &cfg) {
            validate_or_raise(cfg, botlab_maneuver_validate, "ManeuverConfig");
            new (self) botlab_maneuver_t{};
            botlab_check(botlab_maneuver_init(self, &cfg), "Maneuver", nullptr);
        }, nb::arg("config"))
        .def("start", [](botlab_maneuver_t &mv, float x, float y, float heading_unwrapped) {
            botlab_check(botlab_maneuver_start(&mv, x, y, heading_unwrapped), "Maneuver.start", nullptr);
        }, nb::arg("x_m"), nb::arg("y_m"), nb::arg("heading_unwrapped_rad"))
        .def("step", [](botlab_maneuver_t &mv, float x, float y, float heading_unwrapped, float elapsed_s) {
            MO out{};
            const botlab_status_t st = botlab_maneuver_step(&mv, x, y, heading_unwrapped, elapsed_s, &out);
            return nb::make_tuple(st, out);
        }, nb::arg("x_m"), nb::arg("y_m"), nb::arg("heading_unwrapped_rad"), nb::arg("elapsed_s"));
}

// The follower a plan step drives (bind_sim.cpp builds plans of them).
botlab_path_follower_t *path_follower_state(nb::handle follower)
{
    return &nb::cast<PathFollower &>(follower).state;
}
