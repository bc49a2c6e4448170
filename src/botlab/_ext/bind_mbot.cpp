// Bindings of the MBot serial protocol (core/include/botlab/mbot_serial.h).
//
// Frames as bytes, a decoder that owns its buffer, the topic table as data,
// and each payload type packed from / unpacked to a dict keyed by the LCM
// field names: the keys, their order and their C types all come from the
// member lists of mbot_serial.h, so nothing here names a field.
#include "bindings.h"
#include "params_bind.h"

#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

extern "C" {
#include "botlab/mbot_board.h"
#include "botlab/mbot_serial.h"
}

void bind_mbot(nb::module_ &m); // called from module.cpp

namespace {

// --- payload fields <-> Python -------------------------------------------

// "pose2D_t.x: ..." as a ValueError.
[[noreturn]] void field_error(const char *lcm_type, const char *field, const std::string &why)
{
    throw nb::value_error((std::string(lcm_type) + "." + field + ": " + why).c_str());
}

template <typename T> T from_py(nb::handle value, const char *lcm_type, const char *field)
{
    if constexpr (std::is_same_v<T, float>) {
        double d = 0.0;
        if (!nb::try_cast<double>(value, d)) {
            field_error(lcm_type, field, "a number is needed, got " + std::string(nb::repr(value).c_str()));
        }
        const float f = static_cast<float>(d);
        if (std::isfinite(d) && !std::isfinite(f)) {
            // would silently become inf: a float32 cannot hold it
            field_error(lcm_type, field, "beyond the float32 range: " + std::to_string(d));
        }
        return f;
    } else {
        T v{};
        if (!nb::try_cast<T>(value, v)) {
            field_error(lcm_type, field,
                        "an integer in [" + std::to_string(std::numeric_limits<T>::min()) + ", " +
                            std::to_string(std::numeric_limits<T>::max()) + "] is needed, got " +
                            std::string(nb::repr(value).c_str()));
        }
        return v;
    }
}

// The value of `field` in fields, which must be there.
nb::object take(nb::dict fields, const char *lcm_type, const char *field)
{
    if (!fields.contains(field)) {
        field_error(lcm_type, field, "missing");
    }
    return fields[field];
}

template <typename T>
void array_from_py(nb::handle value, T *out, size_t count, const char *lcm_type, const char *field)
{
    if (!nb::isinstance<nb::sequence>(value) || nb::isinstance<nb::str>(value) ||
        nb::len(value) != count) {
        field_error(lcm_type, field, "a sequence of " + std::to_string(count) + " values is needed");
    }
    for (size_t i = 0; i < count; ++i) {
        const nb::object item = value[i];
        out[i] = from_py<T>(item, lcm_type, field);
    }
}

template <typename T> nb::object to_py(T v)
{
    if constexpr (std::is_same_v<T, float>) {
        return nb::float_(static_cast<double>(v));
    } else {
        return nb::int_(static_cast<long long>(v));
    }
}

#define DICT_S(type, name) d[#name] = to_py<type>(msg.name);
#define DICT_A(type, name, count)                   \
    {                                               \
        nb::list values;                            \
        for (size_t i = 0; i < (count); ++i) {      \
            values.append(to_py<type>(msg.name[i])); \
        }                                           \
        d[#name] = values;                          \
    }
#define FROM_S(type, name) msg.name = from_py<type>(take(fields, lcm_type, #name), lcm_type, #name);
#define FROM_A(type, name, count) array_from_py<type>(take(fields, lcm_type, #name), msg.name, count, lcm_type, #name);
#define COUNT_S(type, name) +1
#define COUNT_A(type, name, count) +1
#define NAME_S(type, name) names.append(nb::make_tuple(#name, #type, 0));
#define NAME_A(type, name, count) names.append(nb::make_tuple(#name, #type, count));

// One payload type, from its member list.
struct Codec {
    const char *lcm_type;
    size_t bytes;
    nb::bytes (*pack)(nb::dict fields);
    nb::dict (*unpack)(const uint8_t *data, size_t n);
    nb::list (*members)();
};

// A key of fields that is not a member, if any: nullptr when all are members.
std::string unknown_key(nb::dict fields, nb::list members)
{
    for (auto [key, value] : fields) {
        bool known = false;
        for (nb::handle member : members) {
            known = known || key.equal(member[0]);
        }
        if (!known) {
            return nb::repr(key).c_str();
        }
    }
    return {};
}

#define CODEC(NAME, name, LCM_TYPE, BYTES)                                                              \
    Codec{                                                                                              \
        LCM_TYPE, BOTLAB_MBOT_##NAME##_BYTES,                                                           \
        [](nb::dict fields) {                                                                           \
            const char *lcm_type = LCM_TYPE;                                                            \
            botlab_mbot_##name##_t msg{};                                                               \
            BOTLAB_MBOT_##NAME##_MEMBERS(FROM_S, FROM_A)                                                \
            if (nb::len(fields) != (0 BOTLAB_MBOT_##NAME##_MEMBERS(COUNT_S, COUNT_A))) {                \
                nb::list names;                                                                         \
                BOTLAB_MBOT_##NAME##_MEMBERS(NAME_S, NAME_A)                                            \
                throw nb::value_error((std::string(lcm_type) + " has no field " +                       \
                                       unknown_key(fields, names)).c_str());                           \
            }                                                                                           \
            uint8_t out[BOTLAB_MBOT_##NAME##_BYTES];                                                    \
            botlab_check(botlab_mbot_##name##_pack(&msg, out, sizeof out), lcm_type, nullptr);         \
            return nb::bytes(out, sizeof out);                                                          \
        },                                                                                              \
        [](const uint8_t *data, size_t n) {                                                             \
            botlab_mbot_##name##_t msg{};                                                               \
            if (botlab_mbot_##name##_unpack(data, n, &msg) != BOTLAB_OK) {                              \
                throw nb::value_error((std::string(LCM_TYPE) + " packs to " +                           \
                                       std::to_string(BOTLAB_MBOT_##NAME##_BYTES) + " bytes, got " +    \
                                       std::to_string(n)).c_str());                                     \
            }                                                                                           \
            nb::dict d;                                                                                 \
            BOTLAB_MBOT_##NAME##_MEMBERS(DICT_S, DICT_A)                                                \
            return d;                                                                                   \
        },                                                                                              \
        []() {                                                                                          \
            nb::list names;                                                                             \
            BOTLAB_MBOT_##NAME##_MEMBERS(NAME_S, NAME_A)                                                \
            return names;                                                                               \
        }},

const Codec k_codecs[] = {BOTLAB_MBOT_PAYLOADS(CODEC)};

const Codec &codec(const std::string &lcm_type)
{
    std::string valid;
    for (const Codec &c : k_codecs) {
        if (lcm_type == c.lcm_type) {
            return c;
        }
        valid += valid.empty() ? "" : ", ";
        valid += c.lcm_type;
    }
    throw nb::value_error(("unknown MBot payload type '" + lcm_type + "'; valid: " + valid).c_str());
}

// --- frames ----------------------------------------------------------------

nb::bytes encode_frame(long long topic, nb::bytes payload)
{
    if (topic < 0 || topic > static_cast<long long>(BOTLAB_MBOT_MAX_TOPIC_ID)) {
        throw nb::value_error(("MBot frame: topic id " + std::to_string(topic) +
                               " outside 0..254 (the stock sender writes the low byte as id % 255)")
                                  .c_str());
    }
    if (payload.size() > BOTLAB_MBOT_MAX_PAYLOAD_BYTES) {
        throw nb::value_error(("MBot frame: payload of " + std::to_string(payload.size()) +
                               " bytes, above 254 (the stock sender writes the low byte as len % 255)")
                                  .c_str());
    }
    std::vector<uint8_t> out(BOTLAB_MBOT_FRAME_BYTES(payload.size()));
    size_t written = 0;
    botlab_check(botlab_mbot_encode(static_cast<uint16_t>(topic), static_cast<const uint8_t *>(payload.data()),
                                    payload.size(), out.data(), out.size(), &written),
                 "MBot frame", nullptr);
    return nb::bytes(out.data(), written);
}

struct FrameDecoder {
    std::vector<uint8_t> buffer; // the decoder points into it: never resized
    botlab_mbot_decoder_t state{};

    explicit FrameDecoder(long long max_payload_bytes)
    {
        if (max_payload_bytes < 0 || max_payload_bytes > 0xFFFF) {
            throw nb::value_error("FrameDecoder.max_payload_bytes: must be in 0..65535");
        }
        buffer.resize(BOTLAB_MBOT_FRAME_BYTES(max_payload_bytes));
        botlab_check(botlab_mbot_decoder_init(&state, buffer.data(), buffer.size()), "FrameDecoder", nullptr);
    }
    FrameDecoder(const FrameDecoder &) = delete;
    FrameDecoder &operator=(const FrameDecoder &) = delete;

    // Whether feed hands f out: a stock topic at its size (classify, which
    // counts the others), or with board_topics one of botlab's board topics
    // at its size; a board topic of another size is counted as classify
    // counts a stock one's, in dropped_wrong_size (not as an unknown topic).
    bool keep(const botlab_mbot_frame_t &f, bool board_topics)
    {
        if (board_topics) {
#define BOARD_TOPIC_SIZE(id, channel, bytes, direction)   \
    if (f.topic_id == (id)) {                             \
        if (f.payload_bytes == (bytes)) {                 \
            return true;                                  \
        }                                                 \
        state.counters.dropped_wrong_size += 1u;          \
        return false;                                     \
    }
            BOTLAB_MBOT_BOARD_TOPICS(BOARD_TOPIC_SIZE)
#undef BOARD_TOPIC_SIZE
        }
        return botlab_mbot_decoder_classify(&state, &f) != nullptr;
    }

    // Every complete frame in the bytes held plus data; known_only drops (and
    // counts) unknown topics and wrong sizes.  board_topics: botlab's own
    // topics (mbot_board.h) are known too, as mbot_board's dispatch knows
    // them (a wrong size in dropped_wrong_size), so a host can read a botlab
    // board's status and a stock board's frames through one decoder.
    nb::list feed(nb::bytes data, bool known_only, bool board_topics)
    {
        nb::list frames;
        const auto *p = static_cast<const uint8_t *>(data.data());
        size_t n = data.size();
        do {
            const size_t taken = botlab_mbot_decoder_feed(&state, p, n);
            p += taken;
            n -= taken;
            botlab_mbot_frame_t f{};
            while (botlab_mbot_decoder_next(&state, &f)) {
                if (known_only && !keep(f, board_topics)) {
                    continue;
                }
                frames.append(nb::make_tuple(f.topic_id, nb::bytes(f.payload, f.payload_bytes)));
            }
        } while (n > 0);
        return frames;
    }
};

nb::dict counters_dict(const botlab_mbot_counters_t &c)
{
    nb::dict d;
#define COUNTER_ITEM(name, doc) d[#name] = c.name;
    BOTLAB_MBOT_COUNTERS(COUNTER_ITEM)
#undef COUNTER_ITEM
    return d;
}

} // namespace

void bind_mbot(nb::module_ &m)
{
    BOTLAB_BIND_ENUM(m, botlab_mbot_direction_t, "MbotDirection", "which way an MBot topic travels (mbot_serial.h)",
                     BOTLAB_MBOT_DIRECTION_VALUES);

    nb::list topics;
    for (size_t i = 0; i < static_cast<size_t>(BOTLAB_MBOT_TOPIC_COUNT); ++i) {
        const botlab_mbot_topic_info_t *t = botlab_mbot_topic_at(i);
        topics.append(nb::make_tuple(t->id, t->channel, botlab_mbot_payload_info(t->payload)->lcm_type,
                                     t->payload_bytes, t->direction));
    }
    m.attr("MBOT_TOPICS") = nb::tuple(topics);
    nb::list payloads;
    for (const Codec &c : k_codecs) {
        payloads.append(nb::make_tuple(c.lcm_type, c.bytes, nb::tuple(c.members())));
    }
    m.attr("MBOT_PAYLOADS") = nb::tuple(payloads);
    nb::list counter_names;
#define COUNTER_NAME(name, doc) counter_names.append(nb::make_tuple(#name, doc));
    BOTLAB_MBOT_COUNTERS(COUNTER_NAME)
#undef COUNTER_NAME
    m.attr("MBOT_COUNTERS") = nb::tuple(counter_names);
    m.attr("MBOT_MAX_TOPIC_ID") = BOTLAB_MBOT_MAX_TOPIC_ID;
    m.attr("MBOT_MAX_PAYLOAD_BYTES") = BOTLAB_MBOT_MAX_PAYLOAD_BYTES;
    m.attr("MBOT_OVERHEAD_BYTES") = BOTLAB_MBOT_OVERHEAD_BYTES;

    m.def("mbot_encode_frame", &encode_frame, nb::arg("topic"), nb::arg("payload"),
          "The frame of payload on topic (0..254, payload up to 254 bytes), as the stock sender writes it");
    m.def("mbot_pack", [](const std::string &lcm_type, nb::dict fields) { return codec(lcm_type).pack(fields); },
          nb::arg("lcm_type"), nb::arg("fields"),
          "The packed little-endian payload of a dict keyed by the type's LCM field names");
    m.def("mbot_unpack", [](const std::string &lcm_type, nb::bytes data) {
        return codec(lcm_type).unpack(static_cast<const uint8_t *>(data.data()), data.size());
    }, nb::arg("lcm_type"), nb::arg("data"), "The dict of a packed payload");

    nb::class_<FrameDecoder>(m, "MbotFrameDecoderC")
        .def(nb::init<long long>(), nb::arg("max_payload_bytes") = BOTLAB_MBOT_MAX_PAYLOAD_BYTES)
        .def("feed", &FrameDecoder::feed, nb::arg("data"), nb::arg("known_only") = false,
             nb::arg("board_topics") = false,
             "[(topic id, payload bytes)] of the frames completed by data (known_only: the stock topics at "
             "their sizes, and with board_topics botlab's board topics too)")
        .def("reset", [](FrameDecoder &d) { botlab_mbot_decoder_reset(&d.state); })
        .def_prop_ro("counters", [](const FrameDecoder &d) { return counters_dict(d.state.counters); })
        .def_prop_ro("pending_bytes", [](const FrameDecoder &d) { return botlab_mbot_decoder_pending(&d.state); })
        .def_prop_ro("max_payload_bytes",
                     [](const FrameDecoder &d) { return botlab_mbot_decoder_max_payload(&d.state); })
#define COUNTER_PROP(name, doc) .def_prop_ro(#name, [](const FrameDecoder &d) { return d.state.counters.name; }, doc)
        BOTLAB_MBOT_COUNTERS(COUNTER_PROP)
#undef COUNTER_PROP
        ;
}
