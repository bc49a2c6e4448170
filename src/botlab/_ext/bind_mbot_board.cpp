// Bindings of botlab's own board topics and FRAM layouts (core/include/botlab/
// mbot_board.h): the status the board image publishes, the calibration the host
// writes to it, and the two FRAM blocks, as dicts, through the C pack/unpack
// functions the image itself runs (one implementation for host and board).
#include "bindings.h"
#include "params_bind.h"

#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>

extern "C" {
#include "botlab/mbot_board.h"
}

void bind_mbot_board(nb::module_ &m); // called from module.cpp

namespace {

[[noreturn]] void key_error(const char *what, const std::string &key, const std::string &why)
{
    throw nb::value_error((std::string(what) + "." + key + ": " + why).c_str());
}

// d[key] as a float; path names it in an error (the key within its nested
// tables: "left.forward.slope"), key itself when empty.
float get_float(nb::dict d, const char *what, const std::string &key, const std::string &path = {})
{
    const std::string &named = path.empty() ? key : path;
    if (!d.contains(key.c_str())) {
        key_error(what, named, "missing");
    }
    double v = 0.0;
    if (!nb::try_cast<double>(d[key.c_str()], v)) {
        key_error(what, named, "a number is needed");
    }
    return static_cast<float>(v);
}

int8_t get_polarity(nb::dict d, const char *what, const std::string &key)
{
    if (!d.contains(key.c_str())) {
        key_error(what, key, "missing");
    }
    long long v = 0;
    if (!nb::try_cast<long long>(d[key.c_str()], v) || (v != 1 && v != -1)) {
        key_error(what, key, "+1 or -1 is needed");
    }
    return static_cast<int8_t>(v);
}

// {"left": {"forward": {"slope", "intercept"}, "reverse": ...}, "right": ...,
//  "polarity": {"left_encoder", "right_encoder", "left_motor", "right_motor"},
//  "gains": {"left": {"kp", "ki", "kd"}, "right": ...}}
botlab_mbot_calibration_t calibration_from_py(nb::dict d)
{
    const char *what = "calibration";
    botlab_mbot_calibration_t cal{};
    auto section = [&](nb::dict parent, const char *key) -> nb::dict {
        if (!parent.contains(key) || !nb::isinstance<nb::dict>(parent[key])) {
            key_error(what, key, "a table is needed");
        }
        return nb::cast<nb::dict>(parent[key]);
    };
    for (int side = 0; side < 2; ++side) {
        const char *name = side == 0 ? "left" : "right";
        nb::dict wheel = section(d, name);
        botlab_wheel_calibration_config_t &w = side == 0 ? cal.left : cal.right;
        nb::dict fwd = section(wheel, "forward"), rev = section(wheel, "reverse");
        w.forward.slope = get_float(fwd, what, "slope", std::string(name) + ".forward.slope");
        w.forward.intercept = get_float(fwd, what, "intercept", std::string(name) + ".forward.intercept");
        w.reverse.slope = get_float(rev, what, "slope", std::string(name) + ".reverse.slope");
        w.reverse.intercept = get_float(rev, what, "intercept", std::string(name) + ".reverse.intercept");
    }
    nb::dict pol = section(d, "polarity");
    cal.left_encoder_polarity = get_polarity(pol, what, "left_encoder");
    cal.right_encoder_polarity = get_polarity(pol, what, "right_encoder");
    cal.left_motor_polarity = get_polarity(pol, what, "left_motor");
    cal.right_motor_polarity = get_polarity(pol, what, "right_motor");
    nb::dict gains = section(d, "gains");
    nb::dict lg = section(gains, "left"), rg = section(gains, "right");
    cal.left_kp = get_float(lg, what, "kp", "gains.left.kp");
    cal.left_ki = get_float(lg, what, "ki", "gains.left.ki");
    cal.left_kd = get_float(lg, what, "kd", "gains.left.kd");
    cal.right_kp = get_float(rg, what, "kp", "gains.right.kp");
    cal.right_ki = get_float(rg, what, "ki", "gains.right.ki");
    cal.right_kd = get_float(rg, what, "kd", "gains.right.kd");
    return cal;
}

nb::dict line_dict(const botlab_calibration_line_t &line)
{
    nb::dict d;
    d["slope"] = static_cast<double>(line.slope);
    d["intercept"] = static_cast<double>(line.intercept);
    return d;
}

nb::dict calibration_to_py(const botlab_mbot_calibration_t &cal)
{
    nb::dict d, pol, gains, lg, rg;
    for (int side = 0; side < 2; ++side) {
        const botlab_wheel_calibration_config_t &w = side == 0 ? cal.left : cal.right;
        nb::dict wheel;
        wheel["forward"] = line_dict(w.forward);
        wheel["reverse"] = line_dict(w.reverse);
        d[side == 0 ? "left" : "right"] = wheel;
    }
    pol["left_encoder"] = cal.left_encoder_polarity;
    pol["right_encoder"] = cal.right_encoder_polarity;
    pol["left_motor"] = cal.left_motor_polarity;
    pol["right_motor"] = cal.right_motor_polarity;
    d["polarity"] = pol;
    lg["kp"] = static_cast<double>(cal.left_kp);
    lg["ki"] = static_cast<double>(cal.left_ki);
    lg["kd"] = static_cast<double>(cal.left_kd);
    rg["kp"] = static_cast<double>(cal.right_kp);
    rg["ki"] = static_cast<double>(cal.right_ki);
    rg["kd"] = static_cast<double>(cal.right_kd);
    gains["left"] = lg;
    gains["right"] = rg;
    d["gains"] = gains;
    return d;
}

const uint8_t *bytes_of(nb::bytes b) { return static_cast<const uint8_t *>(b.data()); }

nb::dict status_to_py(const botlab_mbot_status_t &st)
{
    nb::dict d, decoder;
    d["utime"] = st.utime;
    d["version"] = nb::make_tuple(st.version[0], st.version[1], st.version[2]);
    size_t commit_len = 0;
    while (commit_len < sizeof st.commit && st.commit[commit_len] != 0) {
        ++commit_len;
    }
    std::string commit;
    for (size_t i = 0; i < commit_len; ++i) {
        commit += (st.commit[i] >= 0x20 && st.commit[i] < 0x7F) ? static_cast<char>(st.commit[i]) : '?';
    }
    d["commit"] = commit;
    d["passes"] = st.passes;
    d["overruns"] = st.overruns;
    d["max_pass_us"] = st.max_pass_us;
#define STATUS_COUNTER(name, doc) decoder[#name] = st.decoder.name;
    BOTLAB_MBOT_COUNTERS(STATUS_COUNTER)
#undef STATUS_COUNTER
    d["decoder"] = decoder;
    d["refused"] = st.refused;
    d["ignored"] = st.ignored;
    d["last_refused_topic"] = st.last_refused_topic;
    d["last_refusal"] = st.last_refusal;
    d["calibrations_accepted"] = st.calibrations_accepted;
    d["calibrations_refused"] = st.calibrations_refused;
    d["persist_failures"] = st.persist_failures;
    d["link_up"] = st.link_up != 0;
    d["stopped_by"] = st.stopped_by;
    d["drive_mode"] = st.drive_mode;
    d["calibration_source"] = st.calibration_source;
    d["watchdog_reset"] = st.watchdog_reset != 0;
    d["battery_v"] = static_cast<double>(st.battery_v);
    return d;
}

// The inverse of status_to_py (the same keys), for a host that plays a
// botlab board (tests): each key must be there; integers are range-checked
// by their cast, the commit is up to 8 printable characters.
botlab_mbot_status_t status_from_py(nb::dict d)
{
    const char *what = "status";
    auto item = [&](nb::dict parent, const char *key) -> nb::object {
        if (!parent.contains(key)) {
            key_error(what, key, "missing");
        }
        return parent[key];
    };
    auto integer = [&](nb::dict parent, const char *key, auto *out) {
        using T = std::remove_pointer_t<decltype(out)>;
        if (!nb::try_cast<T>(item(parent, key), *out)) {
            key_error(what, key, "an integer in the field's range is needed");
        }
    };
    botlab_mbot_status_t st{};
    integer(d, "utime", &st.utime);
    nb::object version = item(d, "version");
    if (!nb::isinstance<nb::sequence>(version) || nb::len(version) != 3) {
        key_error(what, "version", "3 values (major, minor, patch) are needed");
    }
    for (size_t i = 0; i < 3; ++i) {
        if (!nb::try_cast<uint8_t>(version[i], st.version[i])) {
            key_error(what, "version", "integers in 0..255 are needed");
        }
    }
    std::string commit;
    if (!nb::try_cast<std::string>(item(d, "commit"), commit) || commit.size() > sizeof st.commit) {
        key_error(what, "commit", "a string of up to 8 characters is needed");
    }
    for (size_t i = 0; i < commit.size(); ++i) {
        st.commit[i] = static_cast<uint8_t>(commit[i]);
    }
    integer(d, "passes", &st.passes);
    integer(d, "overruns", &st.overruns);
    integer(d, "max_pass_us", &st.max_pass_us);
    nb::object decoder = item(d, "decoder");
    if (!nb::isinstance<nb::dict>(decoder)) {
        key_error(what, "decoder", "a table of the decoder's counters is needed");
    }
#define STATUS_COUNTER_FROM(name, doc) integer(nb::cast<nb::dict>(decoder), #name, &st.decoder.name);
    BOTLAB_MBOT_COUNTERS(STATUS_COUNTER_FROM)
#undef STATUS_COUNTER_FROM
    integer(d, "refused", &st.refused);
    integer(d, "ignored", &st.ignored);
    integer(d, "last_refused_topic", &st.last_refused_topic);
    integer(d, "last_refusal", &st.last_refusal);
    integer(d, "calibrations_accepted", &st.calibrations_accepted);
    integer(d, "calibrations_refused", &st.calibrations_refused);
    integer(d, "persist_failures", &st.persist_failures);
    bool flag = false;
    if (!nb::try_cast<bool>(item(d, "link_up"), flag)) {
        key_error(what, "link_up", "true or false is needed");
    }
    st.link_up = flag ? 1u : 0u;
    integer(d, "stopped_by", &st.stopped_by);
    integer(d, "drive_mode", &st.drive_mode);
    integer(d, "calibration_source", &st.calibration_source);
    if (!nb::try_cast<bool>(item(d, "watchdog_reset"), flag)) {
        key_error(what, "watchdog_reset", "true or false is needed");
    }
    st.watchdog_reset = flag ? 1u : 0u;
    st.battery_v = get_float(d, what, "battery_v");
    return st;
}

botlab_mbot_stock_params_t stock_from_py(nb::dict d)
{
    botlab_mbot_stock_params_t p{};
    auto three = [&](const char *key) -> nb::sequence {
        if (!d.contains(key) || !nb::isinstance<nb::sequence>(d[key])) {
            key_error("stock params", key, "3 values are needed");
        }
        nb::sequence values = nb::cast<nb::sequence>(d[key]);
        if (nb::len(values) != 3) {
            key_error("stock params", key, "3 values are needed");
        }
        return values;
    };
    auto ints = [&](const char *key, int32_t *out) {
        nb::sequence values = three(key);
        for (size_t i = 0; i < 3; ++i) {
            out[i] = nb::cast<int32_t>(values[i]);
        }
    };
    auto floats = [&](const char *key, float *out) {
        nb::sequence values = three(key);
        for (size_t i = 0; i < 3; ++i) {
            out[i] = static_cast<float>(nb::cast<double>(values[i]));
        }
    };
    ints("motor_polarity", p.motor_polarity);
    ints("encoder_polarity", p.encoder_polarity);
    floats("slope_pos", p.slope_pos);
    floats("itrcpt_pos", p.itrcpt_pos);
    floats("slope_neg", p.slope_neg);
    floats("itrcpt_neg", p.itrcpt_neg);
    return p;
}

// The bytes of a C struct through its pack function (N: its packed size).
template <typename T, size_t N, botlab_status_t (*Pack)(const T *, uint8_t *, size_t)>
nb::bytes packed(const T &value, const char *what)
{
    uint8_t out[N];
    botlab_check(Pack(&value, out, sizeof out), what, nullptr);
    return nb::bytes(out, sizeof out);
}

// A C struct from its packed bytes; ValueError naming the topic when the size is not its own.
template <typename T, botlab_status_t (*Unpack)(const uint8_t *, size_t, T *)>
T unpacked(nb::bytes data, const char *name, size_t bytes)
{
    T value{};
    if (Unpack(static_cast<const uint8_t *>(data.data()), data.size(), &value) != BOTLAB_OK) {
        throw nb::value_error((std::string(name) + " packs to " + std::to_string(bytes) + " bytes, got " +
                               std::to_string(data.size())).c_str());
    }
    return value;
}

} // namespace

void bind_mbot_board(nb::module_ &m)
{
    auto board_config = params_bind::config_class<botlab_mbot_board_config_t>(
        m, "MbotBoardConfigC", botlab_mbot_board_default_config,
        "the MBot board's link watchdog, battery check and status rate (mbot_board.h)");
    BOTLAB_BIND_FIELDS(board_config, botlab_mbot_board_config_t, BOTLAB_MBOT_BOARD_CONFIG_FIELDS);
    m.def("mbot_board_default_config", &botlab_mbot_board_default_config);
    // the status's small-integer fields, by name (a host names them in its messages)
    BOTLAB_BIND_ENUM(m, botlab_mbot_stop_t, "MbotStop", "where the board's stop comes from (status stopped_by)",
                     BOTLAB_MBOT_STOP_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_mbot_refusal_t, "MbotRefusal", "why the board refused a message (status last_refusal)",
                     BOTLAB_MBOT_REFUSAL_VALUES);
    BOTLAB_BIND_ENUM(m, botlab_mbot_calibration_source_t, "MbotCalibrationSource",
                     "where the board's calibration came from (status calibration_source)",
                     BOTLAB_MBOT_CALIBRATION_SOURCE_VALUES);

    nb::list topics;
#define BOARD_TOPIC(id, channel, bytes, direction) \
    topics.append(nb::make_tuple(id, #channel, bytes, BOTLAB_MBOT_##direction));
    BOTLAB_MBOT_BOARD_TOPICS(BOARD_TOPIC)
#undef BOARD_TOPIC
    m.attr("MBOT_BOARD_TOPICS") = nb::tuple(topics);
    m.attr("MBOT_FRAM_BYTES") = BOTLAB_MBOT_FRAM_BYTES;
    m.attr("MBOT_FRAM_STOCK_ADDRESS") = BOTLAB_MBOT_FRAM_STOCK_ADDRESS;
    m.attr("MBOT_FRAM_BOTLAB_ADDRESS") = BOTLAB_MBOT_FRAM_BOTLAB_ADDRESS;

    m.def("mbot_status_unpack", [](nb::bytes data) {
        return status_to_py(unpacked<botlab_mbot_status_t, botlab_mbot_status_unpack>(
            data, "BOTLAB_STATUS", BOTLAB_MBOT_STATUS_BYTES));
    }, nb::arg("data"), "The dict of a BOTLAB_STATUS payload");
    m.def("mbot_status_pack", [](nb::dict d) {
        return packed<botlab_mbot_status_t, BOTLAB_MBOT_STATUS_BYTES, botlab_mbot_status_pack>(status_from_py(d),
                                                                                                 "status");
    }, nb::arg("status"), "The BOTLAB_STATUS payload of a status dict (mbot_status_unpack's keys)");
    m.def("mbot_calibration_pack", [](nb::dict d) {
        return packed<botlab_mbot_calibration_t, BOTLAB_MBOT_CALIBRATION_BYTES, botlab_mbot_calibration_pack>(
            calibration_from_py(d), "calibration");
    }, nb::arg("calibration"), "The BOTLAB_CALIBRATION payload of a calibration dict");
    m.def("mbot_calibration_unpack", [](nb::bytes data) {
        return calibration_to_py(unpacked<botlab_mbot_calibration_t, botlab_mbot_calibration_unpack>(
            data, "BOTLAB_CALIBRATION", BOTLAB_MBOT_CALIBRATION_BYTES));
    }, nb::arg("data"), "The calibration dict of a BOTLAB_CALIBRATION payload");
    m.def("mbot_fram_botlab_block", [](nb::dict d) {
        return packed<botlab_mbot_calibration_t, BOTLAB_MBOT_FRAM_BOTLAB_BYTES, botlab_mbot_botlab_block_compose>(
            calibration_from_py(d), "calibration");
    }, nb::arg("calibration"), "botlab's FRAM block (at MBOT_FRAM_BOTLAB_ADDRESS) holding a calibration");
    m.def("mbot_fram_botlab_parse", [](nb::bytes data) -> nb::object {
        botlab_mbot_calibration_t cal{};
        if (botlab_mbot_botlab_block_parse(bytes_of(data), data.size(), &cal) != BOTLAB_OK) {
            return nb::none();
        }
        return calibration_to_py(cal);
    }, nb::arg("data"), "The calibration in botlab's FRAM block, None when the block is not valid");
    m.def("mbot_fram_stock_block", [](nb::dict d) {
        const botlab_mbot_stock_params_t p = stock_from_py(d);
        uint8_t out[BOTLAB_MBOT_FRAM_STOCK_BYTES];
        botlab_check(botlab_mbot_stock_params_compose(&p, out, sizeof out), "stock params", nullptr);
        return nb::bytes(out, sizeof out);
    }, nb::arg("params"), "The stock image's 72-byte mbot_params_t of a dict of its six arrays");
}
