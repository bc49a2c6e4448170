// Bindings of the simulator (sim/include/botlab/sim*.h): config structs as
// plain classes (field names are the C names, so botlab._convert.to_c fills
// them from dataclasses), and SimC, a handle that owns the sim, its walls,
// regions and schedule, runs whole durations in one C call and returns the
// log as a (rows x columns) float64 numpy array.
#include "bindings.h"
#include "params_bind.h"

#include <cctype>
#include <cstring>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

extern "C" {
#include "botlab/sim.h"
#include "botlab/sim_board.h"
}


namespace {

using LogArray = nb::ndarray<nb::numpy, double, nb::ndim<2>>;
using WallArray = nb::ndarray<const uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
// (time_s, kind, value, command or None, amount, duration_s)
using EventTuple = std::tuple<double, int32_t, int32_t, std::optional<botlab_drive_command_t>, double, double>;
// (x_min, y_min, x_max, y_max, terrain)
using RegionTuple = std::tuple<double, double, double, double, int32_t>;

LogArray make_log(const std::vector<botlab_sim_log_row_t> &rows, size_t n)
{
    auto *data = new double[n * BOTLAB_SIM_LOG_COLUMNS];
    if (n > 0) {
        std::memcpy(data, rows.data(), n * sizeof(botlab_sim_log_row_t));
    }
    nb::capsule owner(data, [](void *p) noexcept { delete[] static_cast<double *>(p); });
    return LogArray(data, {n, static_cast<size_t>(BOTLAB_SIM_LOG_COLUMNS)}, owner);
}

// ValueError("SimConfig.<path>: <reason>"), the path as the C validate
// names it ("left_motor.forward.slope", "regions[2].x_max_m").
void check_config(const botlab_sim_config_t &cfg)
{
    validate_or_raise(cfg, botlab_sim_validate, "SimConfig");
}

// An enum value table's names in lower case ("MAT" -> "mat"), in value order.
#define BOTLAB_SIM_NAME_OF_VALUE(prefix_, name_, value_, doc_) lower_name(#name_),
std::string lower_name(const char *name)
{
    std::string s(name);
    for (auto &c : s) {
        c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
    return s;
}

struct Sim {
    std::unique_ptr<botlab_sim_t> state{new botlab_sim_t()};
    std::vector<uint8_t> walls;
    std::vector<botlab_sim_region_t> regions;
    std::vector<botlab_sim_event_t> events;

    Sim(const botlab_sim_config_t &cfg_in, std::optional<WallArray> wall_grid, double cell_m,
        double origin_x_m, double origin_y_m, const std::vector<RegionTuple> &region_list)
    {
        botlab_sim_config_t cfg = cfg_in;
        cfg.world.walls = nullptr;
        cfg.world.width_cells = 0;
        cfg.world.height_cells = 0;
        cfg.world.cell_m = cell_m;
        cfg.world.origin_x_m = origin_x_m;
        cfg.world.origin_y_m = origin_y_m;
        if (wall_grid.has_value()) {
            const auto &g = *wall_grid;
            walls.assign(g.data(), g.data() + g.shape(0) * g.shape(1));
            cfg.world.walls = walls.data();
            cfg.world.height_cells = static_cast<int32_t>(g.shape(0));
            cfg.world.width_cells = static_cast<int32_t>(g.shape(1));
        }
        for (const auto &r : region_list) {
            regions.push_back(botlab_sim_region_t{std::get<0>(r), std::get<1>(r), std::get<2>(r),
                                                  std::get<3>(r), std::get<4>(r)});
        }
        cfg.regions = regions.empty() ? nullptr : regions.data();
        cfg.region_count = static_cast<uint32_t>(regions.size());
        check_config(cfg);
        botlab_check(botlab_sim_init(state.get(), &cfg), "SimConfig", nullptr);
    }

    void set_schedule(const std::vector<EventTuple> &list)
    {
        std::vector<botlab_sim_event_t> next;
        next.reserve(list.size());
        for (const auto &t : list) {
            botlab_sim_event_t e;
            std::memset(&e, 0, sizeof(e));
            e.time_s = std::get<0>(t);
            e.kind = std::get<1>(t);
            e.value = std::get<2>(t);
            if (std::get<3>(t).has_value()) {
                e.command = *std::get<3>(t);
            }
            e.amount = std::get<4>(t);
            e.duration_s = std::get<5>(t);
            next.push_back(e);
        }
        // ValueError("Schedule.events[3].time_s: <reason>")
        botlab_field_path_t where{};
        const botlab_status_t st =
            botlab_sim_validate_events(next.data(), static_cast<uint32_t>(next.size()), &where);
        botlab_check(st, "Schedule", where.path[0] != '\0' ? where.path : nullptr);
        events.swap(next);
        botlab_check(botlab_sim_set_schedule(state.get(), events.data(), static_cast<uint32_t>(events.size())),
                     "Schedule", nullptr);
    }

    // The C run writes straight into the array's memory (no copy); the few
    // rows of slack the bound leaves are not shown.
    // A plan: (kind, command, duration_s, settle_s, lead_ticks, maneuver or
    // None, PathFollowerC or None) per step.  Returns (log, results, trace,
    // failed); results: (outcome, start_s, end_s, leg_start_s, reached_s,
    // first_row, rows, progress) per step; trace: rows of (time_s, v_m_s,
    // w_rad_s, cross_track_m, status) of the FOLLOW ticks.
    nb::tuple run_plan(const std::vector<PlanStepTuple> &list, uint32_t trace_capacity)
    {
        PlanSteps steps;
        plan_steps(list, steps);  // the link host's conversion too (bind_plan.cpp)
        std::vector<botlab_plan_result_t> results(steps.steps.size());
        std::vector<botlab_plan_follow_sample_t> trace(trace_capacity);
        botlab_plan_t plan{};
        botlab_check(botlab_plan_init(&plan, steps.steps.data(), static_cast<uint32_t>(steps.steps.size()),
                                      state->period_s, results.data(), trace.data(), trace_capacity),
                     "Plan", nullptr);
        const uint32_t capacity = botlab_sim_max_rows(state.get(), botlab_plan_max_duration_s(&plan));
        std::unique_ptr<botlab_sim_log_row_t[]> rows_buf(new botlab_sim_log_row_t[capacity > 0 ? capacity : 1]);
        uint32_t rows = 0;
        botlab_status_t st;
        {
            nb::gil_scoped_release release;
            st = botlab_sim_run_plan(state.get(), &plan, rows_buf.get(), capacity, &rows);
        }
        botlab_check(st, "Sim.run_plan", nullptr);
        return nb::make_tuple(log_array(std::move(rows_buf), rows), plan_results(plan), plan_trace(plan),
                              plan.failed);
    }

    static LogArray log_array(std::unique_ptr<botlab_sim_log_row_t[]> rows_buf, uint32_t rows)
    {
        double *data = reinterpret_cast<double *>(rows_buf.release());
        nb::capsule owner(data, [](void *p) noexcept {
            delete[] reinterpret_cast<botlab_sim_log_row_t *>(p);
        });
        return LogArray(data, {static_cast<size_t>(rows), static_cast<size_t>(BOTLAB_SIM_LOG_COLUMNS)}, owner);
    }

    LogArray advance(double duration_s)
    {
        if (!(duration_s >= 0.0)) {
            throw nb::value_error("duration_s must be finite and >= 0");
        }
        const uint32_t capacity = botlab_sim_max_rows(state.get(), duration_s);
        std::unique_ptr<botlab_sim_log_row_t[]> rows_buf(new botlab_sim_log_row_t[capacity > 0 ? capacity : 1]);
        uint32_t rows = 0;
        botlab_status_t st;
        {
            nb::gil_scoped_release release;
            st = botlab_sim_advance(state.get(), duration_s, rows_buf.get(), capacity, &rows);
        }
        botlab_check(st, "Sim.advance", nullptr);
        return log_array(std::move(rows_buf), rows);
    }
};

// The core's internal state, read-only, for soak and fault checks (bounded
// integrators and filters, the encoder guard's count): names are the C
// fields, "<loop>_<field>" for the drive's four PIDs.
nb::dict core_state(const Sim &s)
{
    const botlab_firmware_t &fw = s.state->fw;
    nb::dict d;
    const std::pair<const char *, const botlab_pid_t *> loops[] = {
        {"left", &fw.drive.left_pid}, {"right", &fw.drive.right_pid},
        {"forward", &fw.drive.forward_pid}, {"turn", &fw.drive.turn_pid}};
    for (const auto &loop : loops) {
        const std::string name = loop.first;
        d[(name + "_integral").c_str()] = loop.second->integral;
        d[(name + "_integral_limit").c_str()] = loop.second->cfg.integral_max;
        d[(name + "_d_filter").c_str()] = loop.second->d_filter.output;
        d[(name + "_prev_signal").c_str()] = loop.second->prev_signal;
        d[(name + "_output").c_str()] = loop.second->output;
    }
    d["v_shaped_m_s"] = fw.drive.v_shaped_m_s;
    d["w_shaped_rad_s"] = fw.drive.w_shaped_rad_s;
    d["command_age_s"] = fw.drive.command_age_s;
    d["left_speed_m_s"] = fw.left_encoder.speed_m_s;
    d["right_speed_m_s"] = fw.right_encoder.speed_m_s;
    d["left_implausible_samples"] = fw.left_encoder.implausible_samples;
    d["right_implausible_samples"] = fw.right_encoder.implausible_samples;
    d["left_guard_speed_m_s"] = fw.left_encoder.cfg.max_speed_m_s;
    d["right_guard_speed_m_s"] = fw.right_encoder.cfg.max_speed_m_s;
    d["gyro_bias_rad_s"] = fw.gyro_bias.bias_rad_s;
    d["gyrodometry_heading_rad"] = fw.gyrodometry.heading_rad;
    d["battery_charge"] = s.state->battery.charge;
    return d;
}

void bind_configs(nb::module_ &m)
{
    BOTLAB_BIND_ENUM(m, botlab_sim_terrain_id_t, "SimTerrain", "terrains of the sim", BOTLAB_SIM_TERRAIN_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_sim_imu_fault_t, "SimImuFault", "faults of the sim's IMU", BOTLAB_SIM_IMU_FAULT_VALUES);
    // The three kinds that are not faults from their value table, then one
    // per row of the fault table, found at run time (sim_faults.c).
    auto kinds = BOTLAB_BIND_ENUM(m, botlab_sim_event_kind_t, "SimEventKind", "kinds of scheduled sim events",
                                  BOTLAB_SIM_EVENT_KIND_VALUES);
    for (uint32_t i = 0; i < botlab_sim_fault_count(); ++i) {
        const botlab_sim_fault_info_t *row = botlab_sim_fault_info(i);
        kinds.value(row->name, static_cast<botlab_sim_event_kind_t>(botlab_sim_fault_kind(row->name)), row->doc);
    }

    auto line = params_bind::config_class<botlab_sim_motor_line_t>(
        m, "SimMotorLineC", botlab_sim_motor_line_default_config, "a calibration line, duty = slope v + intercept");
    BOTLAB_BIND_FIELDS(line, botlab_sim_motor_line_t, BOTLAB_SIM_MOTOR_LINE_CONFIG_FIELDS);
    auto motor = params_bind::config_class<botlab_sim_motor_config_t>(
        m, "SimMotorConfigC", botlab_sim_motor_default_config, "a wheel's gearmotor (sim_motor.h)");
    BOTLAB_BIND_FIELDS(motor, botlab_sim_motor_config_t, BOTLAB_SIM_MOTOR_CONFIG_FIELDS);
    auto encoder = params_bind::config_class<botlab_sim_encoder_config_t>(
        m, "SimEncoderConfigC", botlab_sim_encoder_default_config, "a wheel's encoder truth (sim_encoder.h)");
    BOTLAB_BIND_FIELDS(encoder, botlab_sim_encoder_config_t, BOTLAB_SIM_ENCODER_CONFIG_FIELDS);
    auto rub = params_bind::config_class<botlab_sim_rub_config_t>(
        m, "SimRubConfigC", botlab_sim_rub_default_config, "intermittent rubbing of a wheel (sim_rub.h)");
    BOTLAB_BIND_FIELDS(rub, botlab_sim_rub_config_t, BOTLAB_SIM_RUB_CONFIG_FIELDS);
    auto battery = params_bind::config_class<botlab_sim_battery_config_t>(
        m, "SimBatteryConfigC", botlab_sim_battery_default_config, "the battery (sim_battery.h)");
    BOTLAB_BIND_FIELDS(battery, botlab_sim_battery_config_t, BOTLAB_SIM_BATTERY_CONFIG_FIELDS);
    auto imu = params_bind::config_class<botlab_sim_imu_config_t>(
        m, "SimImuConfigC", botlab_sim_imu_default_config, "the z gyro (sim_imu.h)");
    BOTLAB_BIND_FIELDS(imu, botlab_sim_imu_config_t, BOTLAB_SIM_IMU_CONFIG_FIELDS);
    auto terrain = params_bind::config_class<botlab_sim_terrain_t>(
        m, "SimTerrainC", botlab_sim_terrain_default_config, "a terrain (sim_terrain.h); defaults: the mat's");
    BOTLAB_BIND_FIELDS(terrain, botlab_sim_terrain_t, BOTLAB_SIM_TERRAIN_CONFIG_FIELDS);

    // Configs the simulator derives from its own at init (each part's view):
    // bound for their field tables (docs, metadata), not set from Python.
    auto jitter = params_bind::config_class<botlab_sim_jitter_config_t>(
        m, "SimJitterConfigC", botlab_sim_jitter_default_config, "control tick latency (sim_jitter.h)");
    BOTLAB_BIND_FIELDS(jitter, botlab_sim_jitter_config_t, BOTLAB_SIM_JITTER_CONFIG_FIELDS);
    auto wheel = params_bind::config_class<botlab_sim_wheel_config_t>(
        m, "SimWheelConfigC", botlab_sim_wheel_default_config, "one wheel's contact model (sim_wheel.h)");
    BOTLAB_BIND_FIELDS(wheel, botlab_sim_wheel_config_t, BOTLAB_SIM_WHEEL_CONFIG_FIELDS);
    auto world = params_bind::config_class<botlab_sim_world_config_t>(
        m, "SimWorldConfigC", botlab_sim_world_default_config, "the maze's walls (sim_world.h)");
    BOTLAB_BIND_FIELDS(world, botlab_sim_world_config_t, BOTLAB_SIM_WORLD_CONFIG_FIELDS);

    auto region = params_bind::config_class<botlab_sim_region_t>(
        m, "SimRegionC", botlab_sim_region_default_config, "a rectangle of another terrain (sim_terrain.h)");
    BOTLAB_BIND_FIELDS(region, botlab_sim_region_t, BOTLAB_SIM_REGION_FIELDS);

    auto terrain_prop = [](int id) {
        return std::make_pair(
            [id](const botlab_sim_config_t &c) { return c.terrains[id]; },
            [id](botlab_sim_config_t &c, const botlab_sim_terrain_t &t) { c.terrains[id] = t; });
    };
    auto mat = terrain_prop(BOTLAB_SIM_TERRAIN_MAT);
    auto sand = terrain_prop(BOTLAB_SIM_TERRAIN_SAND);
    auto asphalt = terrain_prop(BOTLAB_SIM_TERRAIN_ASPHALT);
    auto sim = params_bind::config_class<botlab_sim_config_t>(
        m, "SimConfigC", botlab_sim_default_config, "the simulated MBot (sim.h); walls and regions go to SimC");
    BOTLAB_BIND_FIELDS(sim, botlab_sim_config_t, BOTLAB_SIM_CONFIG_FIELDS);
    // Outside the table: the terrains by name, and the seed.
    sim.def_prop_rw("mat", mat.first, mat.second)
        .def_prop_rw("sand", sand.first, sand.second)
        .def_prop_rw("asphalt", asphalt.first, asphalt.second)
        .RW(botlab_sim_config_t, seed);
}

void bind_handle(nb::module_ &m)
{
    nb::class_<Sim>(m, "SimC")
        .def(nb::init<const botlab_sim_config_t &, std::optional<WallArray>, double, double, double,
                      const std::vector<RegionTuple> &>(),
             nb::arg("config"), nb::arg("walls").none(), nb::arg("cell_m") = 0.5, nb::arg("origin_x_m") = 0.0,
             nb::arg("origin_y_m") = 0.0, nb::arg("regions") = std::vector<RegionTuple>{})
        .def("reset", [](Sim &s) {
            botlab_sim_reset(s.state.get());
            s.events.clear();
        })
        .def("set_schedule", &Sim::set_schedule)
        .def("advance", &Sim::advance, nb::arg("duration_s"))
        .def("run_plan", &Sim::run_plan, nb::arg("steps"), nb::arg("trace_capacity") = 0)
        .def("command", [](Sim &s, const botlab_drive_command_t &c) { return botlab_sim_command(s.state.get(), &c); })
        .def("set_imu_fault", [](Sim &s, int32_t fault) {
            botlab_check(botlab_sim_set_imu_fault(s.state.get(), fault), "Sim.set_imu_fault", nullptr);
        })
        .def("set_terrain", [](Sim &s, int32_t terrain) {
            botlab_check(botlab_sim_set_terrain(s.state.get(), terrain), "Sim.set_terrain", nullptr);
        })
        .def("set_hand_turn", [](Sim &s, double rate_rad_s) {
            botlab_check(botlab_sim_set_hand_turn(s.state.get(), rate_rad_s), "Sim.set_hand_turn", nullptr);
        })
        .def("reset_odometry", [](Sim &s, float x, float y, float h) {
            botlab_sim_reset_odometry(s.state.get(), x, y, h);
        })
        .def_prop_ro("time_s", [](const Sim &s) { return botlab_sim_time_s(s.state.get()); })
        .def("last_row", [](const Sim &s) {
            std::vector<botlab_sim_log_row_t> one(1, *botlab_sim_last_row(s.state.get()));
            return make_log(one, 1);
        })
        .def("max_rows", [](const Sim &s, double d) { return botlab_sim_max_rows(s.state.get(), d); })
        .def("core_state", &core_state)
        // The board outside the sim (sim_board.h): its duties held for
        // duration_s, then what its pins read, (left counts, right counts,
        // battery V).  One call per coupling step of the board in the loop.
        .def("drive_board", [](Sim &s, double duty_left, double duty_right, double duration_s) {
            botlab_check(botlab_sim_set_board_duties(s.state.get(), duty_left, duty_right), "Sim.drive_board",
                         nullptr);
            const botlab_status_t st = botlab_sim_advance(s.state.get(), duration_s, nullptr, 0, nullptr);
            if (st != BOTLAB_ERR_RANGE) { // RANGE: the ticks' rows, unkept (no log asked for)
                botlab_check(st, "Sim.drive_board", nullptr);
            }
            botlab_sim_board_pins_t pins;
            botlab_sim_board_pins(s.state.get(), &pins);
            return std::make_tuple(pins.encoder_counts[0], pins.encoder_counts[1], pins.battery_v);
        }, nb::arg("duty_left"), nb::arg("duty_right"), nb::arg("duration_s"));

    std::vector<std::string> names(botlab_sim_log_column_names,
                                   botlab_sim_log_column_names + BOTLAB_SIM_LOG_COLUMNS);
    m.attr("SIM_LOG_COLUMNS") = nb::cast(names);
    // SIM_EVENT_COMMAND, SIM_EVENT_IMU_FAULT, SIM_EVENT_TERRAIN: from the value table.
#define BOTLAB_SIM_EVENT_ATTR(prefix_, name_, value_, doc_) m.attr("SIM_EVENT_" #name_) = static_cast<int>(prefix_##name_);
    BOTLAB_SIM_EVENT_KIND_VALUES(BOTLAB_SIM_EVENT_ATTR)
#undef BOTLAB_SIM_EVENT_ATTR
    m.attr("SIM_EVENT_FIRST_FAULT") = static_cast<int>(BOTLAB_SIM_EVENT_FIRST_FAULT);
    // The fault table (sim_faults.c), row by row, read at run time, for
    // botlab.sim.schedule's methods and the docs' fault table: name, kind,
    // the three fields' params, doc.
    nb::list fault_rows;
    for (uint32_t i = 0; i < botlab_sim_fault_count(); ++i) {
        const botlab_sim_fault_info_t *info = botlab_sim_fault_info(i);
        nb::dict row;
        row["name"] = lower_name(info->name);
        row["kind"] = static_cast<int>(botlab_sim_fault_kind(info->name));
        row["params"] = nb::make_tuple(info->value_param, info->amount_param, info->duration_param);
        row["doc"] = info->doc;
        fault_rows.append(row);
    }
    m.attr("SIM_FAULTS") = fault_rows;
    m.attr("SIM_MAX_OVERRUN_TICKS") = static_cast<int>(BOTLAB_SIM_MAX_OVERRUN_TICKS);
    // From the value tables, in value order (the tables are contiguous from 0).
    const std::vector<std::string> faults = {BOTLAB_SIM_IMU_FAULT_VALUES(BOTLAB_SIM_NAME_OF_VALUE)};
    const std::vector<std::string> terrains = {BOTLAB_SIM_TERRAIN_VALUES(BOTLAB_SIM_NAME_OF_VALUE)};
    m.attr("SIM_IMU_FAULTS") = nb::cast(faults);
    m.attr("SIM_TERRAINS") = nb::cast(terrains);
}

} // namespace

void bind_sim(nb::module_ &m)
{
    bind_configs(m);
    bind_handle(m);
}
