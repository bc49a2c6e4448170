// Tests of botlab/mbot_serial.h: the MBot board's frames, topic table and
// packed payloads.
//
// Expected frames are built here by stock_frame(), a second writer of the
// frame formula as the reference states it (including the stock sender's
// `% 255` low bytes), never by the encoder under test.  Expected payload
// bytes are written out from the little-endian layout and the IEEE-754 bit
// patterns of the values (1.0f = 0x3F800000, ...).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "botlab/mbot_serial.h"

namespace {

using Bytes = std::vector<uint8_t>;

// The frame formula, written independently of mbot_serial.c:
// FF FE len_lo len_hi cs1 topic_lo topic_hi payload cs2, low bytes x % 255.
Bytes stock_frame(unsigned topic, const Bytes &payload)
{
    const unsigned len = static_cast<unsigned>(payload.size());
    const uint8_t len_lo = static_cast<uint8_t>(len % 255), len_hi = static_cast<uint8_t>(len >> 8);
    const uint8_t topic_lo = static_cast<uint8_t>(topic % 255), topic_hi = static_cast<uint8_t>(topic >> 8);
    Bytes f = {0xFF, 0xFE, len_lo, len_hi, static_cast<uint8_t>(255 - ((len_lo + len_hi) % 256)), topic_lo,
               topic_hi};
    unsigned sum = topic_lo + topic_hi;
    for (uint8_t b : payload) {
        f.push_back(b);
        sum += b;
    }
    f.push_back(static_cast<uint8_t>(255 - (sum % 256)));
    return f;
}

// A payload of n bytes with no FF in it (so it never looks like a frame start).
Bytes pattern(size_t n, unsigned seed = 0)
{
    Bytes p(n);
    for (size_t i = 0; i < n; ++i) {
        p[i] = static_cast<uint8_t>((seed * 31 + i * 7 + 1) % 255);
    }
    return p;
}

Bytes cat(std::initializer_list<Bytes> parts)
{
    Bytes out;
    for (const Bytes &p : parts) {
        out.insert(out.end(), p.begin(), p.end());
    }
    return out;
}

// n bytes of value v, little-endian (the expected payload bytes).
void le(Bytes &out, uint64_t v, int n)
{
    for (int i = 0; i < n; ++i) {
        out.push_back(static_cast<uint8_t>(v >> (8 * i)));
    }
}

Bytes encode(unsigned topic, const Bytes &payload)
{
    Bytes out(BOTLAB_MBOT_FRAME_BYTES(payload.size()));
    size_t written = 0;
    EXPECT_EQ(botlab_mbot_encode(static_cast<uint16_t>(topic), payload.data(), payload.size(), out.data(),
                                 out.size(), &written),
              BOTLAB_OK);
    EXPECT_EQ(written, out.size());
    return out;
}

struct Frame {
    unsigned topic;
    Bytes payload;
    bool operator==(const Frame &o) const { return topic == o.topic && payload == o.payload; }
};

// A decoder with its own buffer of max_payload + 8 bytes.
struct Decoder {
    Bytes buffer;
    botlab_mbot_decoder_t dec{};
    explicit Decoder(size_t max_payload = BOTLAB_MBOT_MAX_PAYLOAD_BYTES)
        : buffer(BOTLAB_MBOT_FRAME_BYTES(max_payload))
    {
        EXPECT_EQ(botlab_mbot_decoder_init(&dec, buffer.data(), buffer.size()), BOTLAB_OK);
    }
    // Feeds `bytes` in chunks of `chunk` (0: all at once), collecting frames.
    std::vector<Frame> feed(const Bytes &bytes, size_t chunk = 0)
    {
        std::vector<Frame> frames;
        size_t at = 0;
        while (at < bytes.size()) {
            const size_t n = (chunk == 0) ? bytes.size() - at : std::min(chunk, bytes.size() - at);
            size_t done = 0;
            while (done < n) {
                const size_t k = botlab_mbot_decoder_feed(&dec, bytes.data() + at + done, n - done);
                done += k;
                botlab_mbot_frame_t f{};
                while (botlab_mbot_decoder_next(&dec, &f)) {
                    frames.push_back({f.topic_id, Bytes(f.payload, f.payload + f.payload_bytes)});
                }
                if (k == 0 && done < n) {
                    ADD_FAILURE() << "feed took nothing after next returned false";
                    return frames;
                }
            }
            at += n;
        }
        return frames;
    }
    const botlab_mbot_counters_t &counters() const { return dec.counters; }
};

std::tuple<uint32_t, uint32_t, uint32_t, uint32_t, uint32_t> counts(const botlab_mbot_counters_t &c)
{
    return {c.frames_ok, c.bytes_skipped, c.dropped_bad_header, c.dropped_oversized, c.dropped_bad_checksum};
}

// The stock topics as the MBot's sources list them (the reference table).
struct StockTopic {
    unsigned id;
    const char *channel;
    const char *lcm_type;
    unsigned bytes;
    botlab_mbot_direction_t direction;
};
const StockTopic kStock[] = {
    {201, "MBOT_TIMESYNC", "timestamp_t", 8, BOTLAB_MBOT_HOST_TO_BOARD},
    {210, "MBOT_ODOMETRY", "pose2D_t", 20, BOTLAB_MBOT_BOARD_TO_HOST},
    {211, "MBOT_ODOMETRY_RESET", "pose2D_t", 20, BOTLAB_MBOT_HOST_TO_BOARD},
    {214, "MBOT_VEL_CMD", "twist2D_t", 20, BOTLAB_MBOT_HOST_TO_BOARD},
    {220, "MBOT_IMU", "mbot_imu_t", 76, BOTLAB_MBOT_BOARD_TO_HOST},
    {221, "MBOT_ENCODERS", "mbot_encoders_t", 48, BOTLAB_MBOT_BOARD_TO_HOST},
    {222, "MBOT_ENCODERS_RESET", "mbot_encoders_t", 48, BOTLAB_MBOT_HOST_TO_BOARD},
    {223, "MBOT_ANALOG_IN", "mbot_analog_t", 32, BOTLAB_MBOT_BOARD_TO_HOST},
    {230, "MBOT_MOTOR_PWM_CMD", "mbot_motor_pwm_t", 20, BOTLAB_MBOT_HOST_TO_BOARD},
    {231, "MBOT_MOTOR_VEL_CMD", "mbot_motor_vel_t", 20, BOTLAB_MBOT_HOST_TO_BOARD},
    {232, "MBOT_MOTOR_VEL", "mbot_motor_vel_t", 20, BOTLAB_MBOT_BOARD_TO_HOST},
    {233, "MBOT_MOTOR_PWM", "mbot_motor_pwm_t", 20, BOTLAB_MBOT_BOARD_TO_HOST},
    {234, "MBOT_VEL", "twist2D_t", 20, BOTLAB_MBOT_BOARD_TO_HOST},
};
constexpr size_t kStockCount = sizeof kStock / sizeof kStock[0];

// Every stock topic's frame, payload of its size, in table order.
Bytes every_stock_frame(std::vector<Frame> *frames = nullptr)
{
    Bytes stream;
    for (size_t i = 0; i < kStockCount; ++i) {
        const Bytes payload = pattern(kStock[i].bytes, static_cast<unsigned>(i));
        const Bytes f = stock_frame(kStock[i].id, payload);
        stream.insert(stream.end(), f.begin(), f.end());
        if (frames != nullptr) {
            frames->push_back({kStock[i].id, payload});
        }
    }
    return stream;
}

} // namespace

// --- the tables ------------------------------------------------------------

TEST(MbotSerial, PayloadSizesArePinned)
{
    // int64 utime + the members: 8; 8 + 3*4; ...; 8 + 3*8 + 3*4 + 4; 8 + 17*4; 8 + 4*2 + 4*4
    EXPECT_EQ(BOTLAB_MBOT_TIMESTAMP_BYTES, 8);
    EXPECT_EQ(BOTLAB_MBOT_POSE2D_BYTES, 20);
    EXPECT_EQ(BOTLAB_MBOT_TWIST2D_BYTES, 20);
    EXPECT_EQ(BOTLAB_MBOT_MOTOR_PWM_BYTES, 20);
    EXPECT_EQ(BOTLAB_MBOT_MOTOR_VEL_BYTES, 20);
    EXPECT_EQ(BOTLAB_MBOT_ENCODERS_BYTES, 48);
    EXPECT_EQ(BOTLAB_MBOT_IMU_BYTES, 76);
    EXPECT_EQ(BOTLAB_MBOT_ANALOG_BYTES, 32);
    const std::tuple<botlab_mbot_payload_t, const char *, unsigned> expected[] = {
        {BOTLAB_MBOT_PAYLOAD_TIMESTAMP, "timestamp_t", 8},      {BOTLAB_MBOT_PAYLOAD_POSE2D, "pose2D_t", 20},
        {BOTLAB_MBOT_PAYLOAD_TWIST2D, "twist2D_t", 20},         {BOTLAB_MBOT_PAYLOAD_MOTOR_PWM, "mbot_motor_pwm_t", 20},
        {BOTLAB_MBOT_PAYLOAD_MOTOR_VEL, "mbot_motor_vel_t", 20}, {BOTLAB_MBOT_PAYLOAD_ENCODERS, "mbot_encoders_t", 48},
        {BOTLAB_MBOT_PAYLOAD_IMU, "mbot_imu_t", 76},            {BOTLAB_MBOT_PAYLOAD_ANALOG, "mbot_analog_t", 32},
    };
    ASSERT_EQ(static_cast<size_t>(BOTLAB_MBOT_PAYLOAD_COUNT), sizeof expected / sizeof expected[0]);
    for (const auto &[payload, name, bytes] : expected) {
        const botlab_mbot_payload_info_t *info = botlab_mbot_payload_info(payload);
        ASSERT_NE(info, nullptr);
        EXPECT_STREQ(info->lcm_type, name);
        EXPECT_EQ(info->bytes, bytes) << name;
    }
    EXPECT_EQ(botlab_mbot_payload_info(BOTLAB_MBOT_PAYLOAD_COUNT), nullptr);
    EXPECT_EQ(botlab_mbot_payload_info(static_cast<botlab_mbot_payload_t>(-1)), nullptr);
}

TEST(MbotSerial, TopicTableIsTheStockOne)
{
    ASSERT_EQ(static_cast<size_t>(BOTLAB_MBOT_TOPIC_COUNT), kStockCount);
    for (size_t i = 0; i < kStockCount; ++i) {
        const botlab_mbot_topic_info_t *t = botlab_mbot_topic_at(i);
        ASSERT_NE(t, nullptr);
        EXPECT_EQ(t->id, kStock[i].id);
        EXPECT_STREQ(t->channel, kStock[i].channel);
        EXPECT_STREQ(botlab_mbot_payload_info(t->payload)->lcm_type, kStock[i].lcm_type);
        EXPECT_EQ(t->payload_bytes, kStock[i].bytes) << kStock[i].channel;
        EXPECT_EQ(t->direction, kStock[i].direction) << kStock[i].channel;
        EXPECT_EQ(botlab_mbot_topic_find(static_cast<uint16_t>(kStock[i].id)), t);
    }
    EXPECT_EQ(botlab_mbot_topic_at(kStockCount), nullptr);
    for (unsigned id : {0u, 200u, 202u, 235u, 255u, 65535u}) {
        EXPECT_EQ(botlab_mbot_topic_find(static_cast<uint16_t>(id)), nullptr) << id;
    }
    // the enum constants carry the ids
    EXPECT_EQ(BOTLAB_MBOT_TIMESYNC, 201);
    EXPECT_EQ(BOTLAB_MBOT_ENCODERS, 221);
    EXPECT_EQ(BOTLAB_MBOT_VEL, 234);
}

// --- encoding ----------------------------------------------------------------

TEST(MbotSerial, EncodesAVelocityCommandByHand)
{
    // VEL_CMD (214 = 0xD6), 20 zero bytes: cs1 = 255 - 20 = 0xEB, cs2 = 255 - 214 = 0x29
    Bytes expected = {0xFF, 0xFE, 0x14, 0x00, 0xEB, 0xD6, 0x00};
    expected.resize(7 + 20, 0x00);
    expected.push_back(0x29);
    EXPECT_EQ(encode(214, Bytes(20, 0)), expected);
    EXPECT_EQ(stock_frame(214, Bytes(20, 0)), expected); // the test's own writer agrees
}

TEST(MbotSerial, EncodesEveryStockTopicAsTheStockSender)
{
    for (size_t i = 0; i < kStockCount; ++i) {
        for (unsigned seed : {0u, 7u, 200u}) {
            Bytes payload = pattern(kStock[i].bytes, seed);
            payload[0] = 0xFF; // any byte value, FF included
            EXPECT_EQ(encode(kStock[i].id, payload), stock_frame(kStock[i].id, payload)) << kStock[i].channel;
        }
    }
}

TEST(MbotSerial, EncodesAnEmptyPayload)
{
    // FF FE 00 00 cs1 = 255, topic 201 = 0xC9, cs2 = 255 - 201 = 0x36
    const Bytes expected = {0xFF, 0xFE, 0x00, 0x00, 0xFF, 0xC9, 0x00, 0x36};
    EXPECT_EQ(encode(201, {}), expected);
    uint8_t out[8];
    size_t written = 99;
    EXPECT_EQ(botlab_mbot_encode(201, nullptr, 0, out, sizeof out, &written), BOTLAB_OK);
    EXPECT_EQ(written, 8u);
    EXPECT_EQ(Bytes(out, out + 8), expected);
}

TEST(MbotSerial, LargestTopicAndPayloadAreWhereModulo255IsStillTheLowByte)
{
    // 254: 254 % 255 == 254 == 254 & 0xFF, so the stock bytes are the real ones
    EXPECT_EQ(encode(254, pattern(254)), stock_frame(254, pattern(254)));
    const Bytes f = encode(254, pattern(254));
    EXPECT_EQ(f[2], 0xFE);
    EXPECT_EQ(f[3], 0x00);
    EXPECT_EQ(f[5], 0xFE);
    EXPECT_EQ(f[6], 0x00);
}

TEST(MbotSerial, RefusesWhereModulo255IsNotTheLowByte)
{
    // The stock sender's bytes for a 255-byte payload announce len 0 (255 % 255
    // = 0, 255 >> 8 = 0): the header of an empty frame, so no receiver could
    // read the frame as meant.  Topics 255 and 256 would be read as 0 and 257.
    const Bytes stock255 = stock_frame(201, pattern(255)), stock0 = stock_frame(201, {});
    EXPECT_EQ(Bytes(stock255.begin(), stock255.begin() + 7), Bytes(stock0.begin(), stock0.begin() + 7));
    EXPECT_NE(255 & 0xFF, 255 % 255);
    const Bytes s255 = stock_frame(255, {}), s256 = stock_frame(256, {});
    EXPECT_EQ(s255[5] | (s255[6] << 8), 0);
    EXPECT_EQ(s256[5] | (s256[6] << 8), 257);

    Bytes out(400, 0xAA);
    size_t written = 99;
    const Bytes big = pattern(255);
    EXPECT_EQ(botlab_mbot_encode(201, big.data(), big.size(), out.data(), out.size(), &written), BOTLAB_ERR_RANGE);
    EXPECT_EQ(written, 0u);
    for (unsigned topic : {255u, 256u, 300u, 65535u}) {
        written = 99;
        EXPECT_EQ(botlab_mbot_encode(static_cast<uint16_t>(topic), nullptr, 0, out.data(), out.size(), &written),
                  BOTLAB_ERR_RANGE)
            << topic;
        EXPECT_EQ(written, 0u);
    }
    EXPECT_EQ(out, Bytes(400, 0xAA)); // nothing written
}

TEST(MbotSerial, EncodeRefusesABufferTooSmall)
{
    const Bytes payload = pattern(20);
    Bytes out(27, 0xAA); // a 20-byte payload needs 28
    size_t written = 99;
    EXPECT_EQ(botlab_mbot_encode(210, payload.data(), 20, out.data(), out.size(), &written), BOTLAB_ERR_RANGE);
    EXPECT_EQ(written, 0u);
    EXPECT_EQ(out, Bytes(27, 0xAA));
    out.resize(28);
    EXPECT_EQ(botlab_mbot_encode(210, payload.data(), 20, out.data(), out.size(), nullptr), BOTLAB_OK);
    EXPECT_EQ(out, stock_frame(210, payload));
    EXPECT_EQ(botlab_mbot_encode(201, nullptr, 0, out.data(), 7, &written), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_mbot_encode(201, nullptr, 0, out.data(), 0, &written), BOTLAB_ERR_RANGE);
}

TEST(MbotSerial, EncodeRefusesNullPointers)
{
    uint8_t out[64];
    size_t written = 99;
    EXPECT_EQ(botlab_mbot_encode(210, nullptr, 20, out, sizeof out, &written), BOTLAB_ERR_NULL);
    EXPECT_EQ(written, 0u);
    const Bytes payload = pattern(20);
    EXPECT_EQ(botlab_mbot_encode(210, payload.data(), 20, nullptr, 64, &written), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_mbot_encode(210, nullptr, 0, nullptr, 64, nullptr), BOTLAB_ERR_NULL);
}

// --- decoding ----------------------------------------------------------------

TEST(MbotSerial, DecodesEveryStockFrame)
{
    std::vector<Frame> sent;
    const Bytes stream = every_stock_frame(&sent);
    Decoder d;
    EXPECT_EQ(d.feed(stream), sent);
    EXPECT_EQ(counts(d.counters()), std::make_tuple(13u, 0u, 0u, 0u, 0u));
    EXPECT_EQ(botlab_mbot_decoder_pending(&d.dec), 0u);
    // and each one through classify: known, of its size
    Decoder e;
    size_t at = 0;
    for (size_t i = 0; i < kStockCount; ++i) {
        const size_t n = BOTLAB_MBOT_FRAME_BYTES(kStock[i].bytes);
        ASSERT_EQ(botlab_mbot_decoder_feed(&e.dec, stream.data() + at, n), n);
        at += n;
        botlab_mbot_frame_t f{};
        ASSERT_TRUE(botlab_mbot_decoder_next(&e.dec, &f));
        EXPECT_EQ(botlab_mbot_decoder_classify(&e.dec, &f), botlab_mbot_topic_at(i));
        EXPECT_FALSE(botlab_mbot_decoder_next(&e.dec, &f));
    }
    EXPECT_EQ(e.counters().dropped_unknown_topic + e.counters().dropped_wrong_size, 0u);
}

TEST(MbotSerial, DecodesAnEmptyPayload)
{
    Decoder d;
    EXPECT_EQ(d.feed(stock_frame(201, {})), (std::vector<Frame>{{201, {}}}));
    // a decoder of max payload 0 takes empty frames only
    Decoder tiny(0);
    EXPECT_EQ(tiny.feed(cat({stock_frame(201, {}), stock_frame(210, pattern(1)), stock_frame(202, {})})),
              (std::vector<Frame>{{201, {}}, {202, {}}}));
    EXPECT_EQ(tiny.counters().dropped_oversized, 1u);
}

// A stream with every kind of trouble: garbage, false starts, each bad check.
Bytes troubled_stream(std::vector<Frame> *good)
{
    Bytes s;
    auto add_good = [&](unsigned topic, const Bytes &payload) {
        const Bytes f = stock_frame(topic, payload);
        s.insert(s.end(), f.begin(), f.end());
        good->push_back({topic, payload});
    };
    auto add = [&](const Bytes &b) { s.insert(s.end(), b.begin(), b.end()); };
    add({0x00, 0x13, 0x37});                 // garbage
    add_good(221, pattern(48, 1));
    add({0xFF});                             // a lone FF right before a frame
    add_good(210, pattern(20, 2));
    Bytes bad_fe = stock_frame(214, pattern(20, 3));
    bad_fe[1] = 0xFD;
    add(bad_fe);
    Bytes bad_cs1 = stock_frame(214, pattern(20, 4));
    bad_cs1[4] ^= 0x01;
    add(bad_cs1);
    Bytes bad_cs2 = stock_frame(214, pattern(20, 5));
    bad_cs2.back() ^= 0x80;
    add(bad_cs2);
    add_good(234, pattern(20, 6));
    add({0xFF, 0xFE, 0x00, 0x01, 0xFE});     // a valid header announcing 256 bytes: oversized
    add_good(220, pattern(76, 7));
    add({0x42});
    add_good(201, {});
    return s;
}

TEST(MbotSerial, AnyChunkingGivesTheSameFramesAndCounters)
{
    std::vector<Frame> good;
    const Bytes stream = troubled_stream(&good);
    Decoder whole;
    EXPECT_EQ(whole.feed(stream), good);
    for (size_t chunk : {1u, 2u, 3u, 5u, 7u, 8u, 13u, 64u}) {
        Decoder d;
        EXPECT_EQ(d.feed(stream, chunk), good) << chunk;
        EXPECT_EQ(counts(d.counters()), counts(whole.counters())) << chunk;
    }
    // random chunk sizes, and a small decoder that must cycle its buffer
    std::mt19937 rng(11);
    Decoder d;
    std::vector<Frame> frames;
    size_t at = 0;
    while (at < stream.size()) {
        const size_t n = std::min<size_t>(rng() % 40, stream.size() - at);
        const Bytes part(stream.begin() + at, stream.begin() + at + n);
        const std::vector<Frame> got = d.feed(part);
        frames.insert(frames.end(), got.begin(), got.end());
        at += n;
    }
    EXPECT_EQ(frames, good);
    EXPECT_EQ(counts(d.counters()), counts(whole.counters()));
}

TEST(MbotSerial, CountsEachKindOfTrouble)
{
    std::vector<Frame> good;
    const Bytes stream = troubled_stream(&good);
    Decoder d;
    EXPECT_EQ(d.feed(stream), good);
    const botlab_mbot_counters_t &c = d.counters();
    EXPECT_EQ(c.frames_ok, 5u);
    // the lone FF and the FE-less frame (FF FD: the FD itself is then garbage)
    // + the frame with a wrong cs1
    EXPECT_EQ(c.dropped_bad_header, 3u);
    EXPECT_EQ(c.dropped_oversized, 1u);
    EXPECT_EQ(c.dropped_bad_checksum, 1u);
    // every byte is in a frame, a drop's FF, skipped garbage or pending
    size_t in_frames = 0;
    for (const Frame &f : good) {
        in_frames += BOTLAB_MBOT_FRAME_BYTES(f.payload.size());
    }
    EXPECT_EQ(in_frames + c.bytes_skipped + c.dropped_bad_header + c.dropped_oversized + c.dropped_bad_checksum +
                  botlab_mbot_decoder_pending(&d.dec),
              stream.size());
}

TEST(MbotSerial, SkipsGarbageBeforeAndBetweenFrames)
{
    const Bytes garbage = {0x00, 0x01, 0xFE, 0x7F, 0x80, 0xFD};
    const Bytes f1 = stock_frame(210, pattern(20, 1)), f2 = stock_frame(232, pattern(20, 2));
    Decoder d;
    EXPECT_EQ(d.feed(cat({garbage, f1, garbage, garbage, f2, garbage})),
              (std::vector<Frame>{{210, pattern(20, 1)}, {232, pattern(20, 2)}}));
    EXPECT_EQ(counts(d.counters()), std::make_tuple(2u, 24u, 0u, 0u, 0u));
}

TEST(MbotSerial, FindsARealFrameHiddenInsideAFalseOne)
{
    // A false start whose header is valid (len 5, cs1 = 255 - 5 = 0xFA)
    // directly followed by a real frame: the false candidate swallows the real
    // frame's first bytes as its payload and fails on cs2; the search must
    // resume right after the false FF, not after the false frame.
    const Bytes real = stock_frame(223, pattern(32, 9));
    const Bytes false_start = {0xFF, 0xFE, 0x05, 0x00, 0xFA, 0x00, 0x00};
    const Bytes swallowed(real.begin(), real.begin() + 5);
    ASSERT_NE(stock_frame(0, swallowed).back(), real[5]); // the false cs2 check really fails
    Decoder d;
    EXPECT_EQ(d.feed(cat({false_start, real})), (std::vector<Frame>{{223, pattern(32, 9)}}));
    // FE 05 00 FA 00 00 after the false FF are skipped
    EXPECT_EQ(counts(d.counters()), std::make_tuple(1u, 6u, 0u, 0u, 1u));

    // An FF FE interrupted by a real frame: FF FE FF FE 20 ..., cs1 fails.
    Decoder e;
    EXPECT_EQ(e.feed(cat({{0xFF, 0xFE}, real})), (std::vector<Frame>{{223, pattern(32, 9)}}));
    EXPECT_EQ(counts(e.counters()), std::make_tuple(1u, 1u, 1u, 0u, 0u));

    // A false header announcing more than fits, right before a real frame.
    Decoder f(76);
    EXPECT_EQ(f.feed(cat({{0xFF, 0xFE, 0x00, 0x01, 0xFE}, real})), (std::vector<Frame>{{223, pattern(32, 9)}}));
    EXPECT_EQ(counts(f.counters()), std::make_tuple(1u, 4u, 0u, 1u, 0u));
}

TEST(MbotSerial, DropsABadProtocolByte)
{
    Bytes bad = stock_frame(210, pattern(20));
    bad[1] = 0x00;
    Decoder d;
    EXPECT_TRUE(d.feed(bad).empty());
    EXPECT_EQ(d.counters().dropped_bad_header, 1u);
    EXPECT_EQ(d.counters().bytes_skipped, bad.size() - 1); // pattern() has no FF
}

TEST(MbotSerial, DropsABadHeaderChecksum)
{
    for (int bit = 0; bit < 8; ++bit) {
        Bytes bad = stock_frame(210, pattern(20));
        bad[4] ^= static_cast<uint8_t>(1u << bit);
        Decoder d;
        EXPECT_TRUE(d.feed(cat({bad, stock_frame(211, pattern(20))})).size() == 1) << bit;
        EXPECT_EQ(counts(d.counters()), std::make_tuple(1u, static_cast<uint32_t>(bad.size() - 1), 1u, 0u, 0u));
    }
    // a wrong length byte is caught by cs1 too
    Bytes bad_len = stock_frame(210, pattern(20));
    bad_len[2] = 21;
    Decoder d;
    EXPECT_TRUE(d.feed(bad_len).empty());
    EXPECT_EQ(d.counters().dropped_bad_header, 1u);
}

TEST(MbotSerial, DropsABadPayloadChecksum)
{
    const Bytes good = stock_frame(221, pattern(48, 3));
    for (size_t at : {5u, 6u, 7u, 30u, 54u, 55u}) { // topic, payload and cs2 bytes
        Bytes bad = good;
        bad[at] ^= 0x10;
        Decoder d;
        EXPECT_EQ(d.feed(cat({bad, good})), (std::vector<Frame>{{221, pattern(48, 3)}})) << at;
        EXPECT_EQ(d.counters().dropped_bad_checksum, 1u) << at;
        EXPECT_EQ(d.counters().frames_ok, 1u) << at;
    }
}

TEST(MbotSerial, DropsOversizedFrames)
{
    Decoder d(20);
    EXPECT_EQ(botlab_mbot_decoder_max_payload(&d.dec), 20u);
    const Bytes big = stock_frame(221, pattern(48)), fits = stock_frame(210, pattern(20));
    EXPECT_EQ(d.feed(cat({big, fits, stock_frame(201, pattern(21))})), (std::vector<Frame>{{210, pattern(20)}}));
    EXPECT_EQ(d.counters().dropped_oversized, 2u);
    EXPECT_EQ(d.counters().frames_ok, 1u);
}

TEST(MbotSerial, FeedTakesWhatFitsAndNextMakesRoom)
{
    Decoder d(20); // 28-byte buffer
    const Bytes stream = cat({stock_frame(210, pattern(20, 1)), stock_frame(211, pattern(20, 2))});
    EXPECT_EQ(botlab_mbot_decoder_feed(&d.dec, stream.data(), stream.size()), 28u);
    EXPECT_EQ(botlab_mbot_decoder_feed(&d.dec, stream.data() + 28, 28), 0u); // full
    botlab_mbot_frame_t f{};
    ASSERT_TRUE(botlab_mbot_decoder_next(&d.dec, &f));
    EXPECT_EQ(Bytes(f.payload, f.payload + f.payload_bytes), pattern(20, 1)); // valid until the next call
    EXPECT_EQ(botlab_mbot_decoder_pending(&d.dec), 0u);
    EXPECT_EQ(botlab_mbot_decoder_feed(&d.dec, stream.data() + 28, 10), 10u);
    EXPECT_FALSE(botlab_mbot_decoder_next(&d.dec, &f));
    EXPECT_EQ(botlab_mbot_decoder_pending(&d.dec), 10u);
    EXPECT_EQ(botlab_mbot_decoder_feed(&d.dec, stream.data() + 38, 18), 18u);
    ASSERT_TRUE(botlab_mbot_decoder_next(&d.dec, &f));
    EXPECT_EQ(f.topic_id, 211);
    EXPECT_EQ(Bytes(f.payload, f.payload + f.payload_bytes), pattern(20, 2));
}

TEST(MbotSerial, ResetForgetsBytesAndCounters)
{
    Decoder d;
    const Bytes f = stock_frame(210, pattern(20));
    d.feed(cat({{0x01, 0x02}, Bytes(f.begin(), f.begin() + 10)}));
    EXPECT_EQ(botlab_mbot_decoder_pending(&d.dec), 10u);
    botlab_mbot_decoder_reset(&d.dec);
    EXPECT_EQ(botlab_mbot_decoder_pending(&d.dec), 0u);
    EXPECT_EQ(counts(d.counters()), std::make_tuple(0u, 0u, 0u, 0u, 0u));
    // the rest of the cut frame is garbage now, the next frame decodes
    EXPECT_EQ(d.feed(cat({Bytes(f.begin() + 10, f.end()), f})), (std::vector<Frame>{{210, pattern(20)}}));
}

TEST(MbotSerial, ClassifyCountsUnknownTopicsAndWrongSizes)
{
    Decoder d;
    const Bytes payload = pattern(20);
    botlab_mbot_frame_t known{210, 20, payload.data()}, unknown{209, 20, payload.data()},
        short_frame{210, 19, payload.data()}, long_frame{201, 20, payload.data()};
    EXPECT_EQ(botlab_mbot_decoder_classify(&d.dec, &known), botlab_mbot_topic_find(210));
    EXPECT_EQ(botlab_mbot_decoder_classify(&d.dec, &unknown), nullptr);
    EXPECT_EQ(botlab_mbot_decoder_classify(&d.dec, &short_frame), nullptr);
    EXPECT_EQ(botlab_mbot_decoder_classify(&d.dec, &long_frame), nullptr);
    EXPECT_EQ(d.counters().dropped_unknown_topic, 1u);
    EXPECT_EQ(d.counters().dropped_wrong_size, 2u);
    EXPECT_EQ(botlab_mbot_decoder_classify(nullptr, &unknown), nullptr); // no decoder: no count
    EXPECT_EQ(botlab_mbot_decoder_classify(nullptr, &known), botlab_mbot_topic_find(210));
    EXPECT_EQ(botlab_mbot_decoder_classify(&d.dec, nullptr), nullptr);
    EXPECT_EQ(d.counters().dropped_unknown_topic, 1u);
}

TEST(MbotSerial, DecoderRefusesDegenerateArguments)
{
    uint8_t buffer[16];
    botlab_mbot_decoder_t dec;
    std::memset(&dec, 0x5A, sizeof dec);
    botlab_mbot_decoder_t before;
    std::memcpy(&before, &dec, sizeof dec);
    EXPECT_EQ(botlab_mbot_decoder_init(nullptr, buffer, sizeof buffer), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_mbot_decoder_init(&dec, nullptr, sizeof buffer), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_mbot_decoder_init(&dec, buffer, 7), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_mbot_decoder_init(&dec, buffer, 0), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_mbot_decoder_init(&dec, buffer, BOTLAB_MBOT_FRAME_BYTES(65536)), BOTLAB_ERR_RANGE);
    EXPECT_EQ(std::memcmp(&dec, &before, sizeof dec), 0); // untouched
    EXPECT_EQ(botlab_mbot_decoder_init(&dec, buffer, 8), BOTLAB_OK);
    EXPECT_EQ(botlab_mbot_decoder_max_payload(&dec), 0u);
    std::vector<uint8_t> largest(BOTLAB_MBOT_FRAME_BYTES(65535));
    EXPECT_EQ(botlab_mbot_decoder_init(&dec, largest.data(), largest.size()), BOTLAB_OK);
    EXPECT_EQ(botlab_mbot_decoder_max_payload(&dec), 65535u);

    botlab_mbot_frame_t f{};
    const uint8_t byte = 0xFF;
    EXPECT_EQ(botlab_mbot_decoder_feed(nullptr, &byte, 1), 0u);
    EXPECT_EQ(botlab_mbot_decoder_feed(&dec, nullptr, 1), 0u);
    EXPECT_EQ(botlab_mbot_decoder_feed(&dec, &byte, 0), 0u);
    EXPECT_FALSE(botlab_mbot_decoder_next(nullptr, &f));
    EXPECT_FALSE(botlab_mbot_decoder_next(&dec, nullptr));
    EXPECT_FALSE(botlab_mbot_decoder_next(&dec, &f)); // empty
    EXPECT_EQ(botlab_mbot_decoder_pending(nullptr), 0u);
    EXPECT_EQ(botlab_mbot_decoder_max_payload(nullptr), 0u);
    botlab_mbot_decoder_reset(nullptr); // no crash
}

TEST(MbotSerial, EncodedFramesDecodeBack)
{
    std::mt19937 rng(5);
    for (int trial = 0; trial < 200; ++trial) {
        const unsigned topic = rng() % 255, len = rng() % 255;
        Bytes payload(len);
        for (uint8_t &b : payload) {
            b = static_cast<uint8_t>(rng());
        }
        Decoder d;
        EXPECT_EQ(d.feed(encode(topic, payload), 1 + trial % 9), (std::vector<Frame>{{topic, payload}}));
    }
}

// --- payloads ------------------------------------------------------------------

namespace {

uint32_t bits_of(float f)
{
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

template <typename T> using PackFn = botlab_status_t (*)(const T *, uint8_t *, size_t);
template <typename T> using UnpackFn = botlab_status_t (*)(const uint8_t *, size_t, T *);

// pack gives `expected`, unpack of it gives back msg bit for bit, and both
// refuse what they must.
template <typename T>
void check_codec(const T &msg, const Bytes &expected, PackFn<T> pack, UnpackFn<T> unpack, size_t size)
{
    ASSERT_EQ(expected.size(), size);
    Bytes out(size + 4, 0xAA);
    ASSERT_EQ(pack(&msg, out.data(), size), BOTLAB_OK);
    EXPECT_EQ(Bytes(out.begin(), out.begin() + static_cast<long>(size)), expected);
    EXPECT_EQ(Bytes(out.begin() + static_cast<long>(size), out.end()), Bytes(4, 0xAA)); // no more than size
    T back;
    std::memset(&back, 0, sizeof back);
    ASSERT_EQ(unpack(expected.data(), size, &back), BOTLAB_OK);
    Bytes repacked(size);
    ASSERT_EQ(pack(&back, repacked.data(), size), BOTLAB_OK);
    EXPECT_EQ(repacked, expected);

    // degenerate: NULLs, short buffer, wrong input size
    Bytes untouched(size, 0xAA);
    EXPECT_EQ(pack(nullptr, untouched.data(), size), BOTLAB_ERR_NULL);
    EXPECT_EQ(pack(&msg, nullptr, size), BOTLAB_ERR_NULL);
    EXPECT_EQ(pack(&msg, untouched.data(), size - 1), BOTLAB_ERR_RANGE);
    EXPECT_EQ(untouched, Bytes(size, 0xAA));
    T sentinel;
    std::memset(&sentinel, 0x5A, sizeof sentinel);
    T target = sentinel;
    EXPECT_EQ(unpack(nullptr, size, &target), BOTLAB_ERR_NULL);
    EXPECT_EQ(unpack(expected.data(), size, nullptr), BOTLAB_ERR_NULL);
    EXPECT_EQ(unpack(expected.data(), size - 1, &target), BOTLAB_ERR_RANGE);
    EXPECT_EQ(unpack(expected.data(), size + 1, &target), BOTLAB_ERR_RANGE);
    EXPECT_EQ(unpack(expected.data(), 0, &target), BOTLAB_ERR_RANGE);
    EXPECT_EQ(std::memcmp(&target, &sentinel, sizeof target), 0);
}

} // namespace

TEST(MbotSerialPayload, Timestamp)
{
    botlab_mbot_timestamp_t m{};
    m.utime = 0x0102030405060708;
    check_codec(m, {0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01}, botlab_mbot_timestamp_pack,
                botlab_mbot_timestamp_unpack, BOTLAB_MBOT_TIMESTAMP_BYTES);
    m.utime = -2; // two's complement: FE FF ... FF
    check_codec(m, {0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}, botlab_mbot_timestamp_pack,
                botlab_mbot_timestamp_unpack, BOTLAB_MBOT_TIMESTAMP_BYTES);
    m.utime = std::numeric_limits<int64_t>::min(); // 00 .. 00 80
    check_codec(m, {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80}, botlab_mbot_timestamp_pack,
                botlab_mbot_timestamp_unpack, BOTLAB_MBOT_TIMESTAMP_BYTES);
    botlab_mbot_timestamp_t back{};
    const Bytes max_bytes = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x7F};
    ASSERT_EQ(botlab_mbot_timestamp_unpack(max_bytes.data(), 8, &back), BOTLAB_OK);
    EXPECT_EQ(back.utime, std::numeric_limits<int64_t>::max());
}

TEST(MbotSerialPayload, Pose2d)
{
    botlab_mbot_pose2d_t m{};
    m.utime = 1;
    m.x = 1.0f;      // 3F800000
    m.y = -2.0f;     // C0000000
    m.theta = 0.5f;  // 3F000000
    check_codec(m,
                {0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xC0,
                 0x00, 0x00, 0x00, 0x3F},
                botlab_mbot_pose2d_pack, botlab_mbot_pose2d_unpack, BOTLAB_MBOT_POSE2D_BYTES);
    botlab_mbot_pose2d_t back{};
    const Bytes b = {0x01, 0, 0, 0, 0, 0, 0, 0, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xC0, 0x00, 0x00, 0x00, 0x3F};
    ASSERT_EQ(botlab_mbot_pose2d_unpack(b.data(), b.size(), &back), BOTLAB_OK);
    EXPECT_EQ(back.utime, 1);
    EXPECT_EQ(back.x, 1.0f);
    EXPECT_EQ(back.y, -2.0f);
    EXPECT_EQ(back.theta, 0.5f);
}

TEST(MbotSerialPayload, Twist2d)
{
    botlab_mbot_twist2d_t m{};
    m.utime = 1000000;   // 0x0F4240
    m.vx = 0.25f;        // 3E800000
    m.vy = 0.0f;
    m.wz = -1.0f;        // BF800000
    Bytes e;
    le(e, 1000000, 8);
    le(e, 0x3E800000, 4);
    le(e, 0x00000000, 4);
    le(e, 0xBF800000, 4);
    EXPECT_EQ(Bytes(e.begin(), e.begin() + 3), (Bytes{0x40, 0x42, 0x0F}));
    check_codec(m, e, botlab_mbot_twist2d_pack, botlab_mbot_twist2d_unpack, BOTLAB_MBOT_TWIST2D_BYTES);
}

TEST(MbotSerialPayload, MotorPwmAndMotorVel)
{
    botlab_mbot_motor_pwm_t pwm{};
    pwm.utime = 0;
    pwm.pwm[0] = 1.0f;  // 3F800000
    pwm.pwm[1] = -1.0f; // BF800000
    pwm.pwm[2] = 0.5f;  // 3F000000
    Bytes e;
    le(e, 0, 8);
    le(e, 0x3F800000, 4);
    le(e, 0xBF800000, 4);
    le(e, 0x3F000000, 4);
    check_codec(pwm, e, botlab_mbot_motor_pwm_pack, botlab_mbot_motor_pwm_unpack, BOTLAB_MBOT_MOTOR_PWM_BYTES);

    botlab_mbot_motor_vel_t vel{};
    vel.utime = 2;
    vel.velocity[0] = 2.0f;  // 40000000
    vel.velocity[1] = -0.0f; // 80000000
    vel.velocity[2] = 1.5f;  // 3FC00000
    Bytes v;
    le(v, 2, 8);
    le(v, 0x40000000, 4);
    le(v, 0x80000000, 4);
    le(v, 0x3FC00000, 4);
    check_codec(vel, v, botlab_mbot_motor_vel_pack, botlab_mbot_motor_vel_unpack, BOTLAB_MBOT_MOTOR_VEL_BYTES);
}

TEST(MbotSerialPayload, Encoders)
{
    botlab_mbot_encoders_t m{};
    m.utime = 1;
    m.ticks[0] = 1;
    m.ticks[1] = -1;
    m.ticks[2] = 0x100000000; // above 32 bits
    m.delta_ticks[0] = 2;
    m.delta_ticks[1] = -2;
    m.delta_ticks[2] = std::numeric_limits<int32_t>::min();
    m.delta_time = 5000; // 0x1388
    Bytes e;
    le(e, 1, 8);
    le(e, 1, 8);
    le(e, 0xFFFFFFFFFFFFFFFF, 8);
    le(e, 0x100000000, 8);
    le(e, 2, 4);
    le(e, 0xFFFFFFFE, 4);
    le(e, 0x80000000, 4);
    le(e, 0x1388, 4);
    EXPECT_EQ(Bytes(e.end() - 4, e.end()), (Bytes{0x88, 0x13, 0x00, 0x00}));
    check_codec(m, e, botlab_mbot_encoders_pack, botlab_mbot_encoders_unpack, BOTLAB_MBOT_ENCODERS_BYTES);
    botlab_mbot_encoders_t back{};
    ASSERT_EQ(botlab_mbot_encoders_unpack(e.data(), e.size(), &back), BOTLAB_OK);
    EXPECT_EQ(back.ticks[1], -1);
    EXPECT_EQ(back.ticks[2], 0x100000000);
    EXPECT_EQ(back.delta_ticks[1], -2);
    EXPECT_EQ(back.delta_ticks[2], std::numeric_limits<int32_t>::min());
    EXPECT_EQ(back.delta_time, 5000);
}

TEST(MbotSerialPayload, Imu)
{
    // gyro 1 2 3, accel 4 0.5 -1, mag -2 0.25 1.5, rpy 0 -0 2, quat 1 0 0 0.5, temp 25
    const uint32_t floats[17] = {0x3F800000, 0x40000000, 0x40400000, 0x40800000, 0x3F000000, 0xBF800000,
                                 0xC0000000, 0x3E800000, 0x3FC00000, 0x00000000, 0x80000000, 0x40000000,
                                 0x3F800000, 0x00000000, 0x00000000, 0x3F000000, 0x41C80000};
    botlab_mbot_imu_t m{};
    m.utime = 3;
    const float gyro[3] = {1, 2, 3}, accel[3] = {4, 0.5f, -1}, mag[3] = {-2, 0.25f, 1.5f}, rpy[3] = {0, -0.0f, 2},
                quat[4] = {1, 0, 0, 0.5f};
    std::memcpy(m.gyro, gyro, sizeof gyro);
    std::memcpy(m.accel, accel, sizeof accel);
    std::memcpy(m.mag, mag, sizeof mag);
    std::memcpy(m.angles_rpy, rpy, sizeof rpy);
    std::memcpy(m.angles_quat, quat, sizeof quat);
    m.temp = 25.0f;
    Bytes e;
    le(e, 3, 8);
    for (uint32_t f : floats) {
        le(e, f, 4);
    }
    check_codec(m, e, botlab_mbot_imu_pack, botlab_mbot_imu_unpack, BOTLAB_MBOT_IMU_BYTES);
    EXPECT_EQ(bits_of(25.0f), 0x41C80000u); // the table's patterns are the host's floats
}

TEST(MbotSerialPayload, Analog)
{
    botlab_mbot_analog_t m{};
    m.utime = 4;
    const int16_t raw[4] = {0, -1, std::numeric_limits<int16_t>::min(), std::numeric_limits<int16_t>::max()};
    const float volts[4] = {0.0f, 1.0f, 2.5f, 12.0f}; // 0, 3F800000, 40200000, 41400000
    std::memcpy(m.raw, raw, sizeof raw);
    std::memcpy(m.volts, volts, sizeof volts);
    const Bytes e = {0x04, 0, 0, 0, 0, 0, 0, 0,                                 // utime
                     0x00, 0x00, 0xFF, 0xFF, 0x00, 0x80, 0xFF, 0x7F,             // raw
                     0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, // volts
                     0x20, 0x40, 0x00, 0x00, 0x40, 0x41};
    check_codec(m, e, botlab_mbot_analog_pack, botlab_mbot_analog_unpack, BOTLAB_MBOT_ANALOG_BYTES);
    botlab_mbot_analog_t back{};
    ASSERT_EQ(botlab_mbot_analog_unpack(e.data(), e.size(), &back), BOTLAB_OK);
    for (int i = 0; i < 4; ++i) {
        EXPECT_EQ(back.raw[i], raw[i]);
        EXPECT_EQ(back.volts[i], volts[i]);
    }
}

TEST(MbotSerialPayload, NonFiniteFloatsKeepTheirBits)
{
    // A quiet NaN with a payload, infinities: copied bit for bit, never checked.
    const uint32_t patterns[3] = {0x7FC12345, 0x7F800000, 0xFF800000};
    Bytes e;
    le(e, 9, 8);
    for (uint32_t p : patterns) {
        le(e, p, 4);
    }
    botlab_mbot_pose2d_t m{};
    ASSERT_EQ(botlab_mbot_pose2d_unpack(e.data(), e.size(), &m), BOTLAB_OK);
    EXPECT_EQ(bits_of(m.x), patterns[0]);
    EXPECT_EQ(bits_of(m.y), patterns[1]);
    EXPECT_EQ(bits_of(m.theta), patterns[2]);
    Bytes out(20);
    ASSERT_EQ(botlab_mbot_pose2d_pack(&m, out.data(), out.size()), BOTLAB_OK);
    EXPECT_EQ(out, e);
}

TEST(MbotSerialPayload, PackedFramesOfEveryTypeDecodeToTheMessage)
{
    // pack -> encode -> decode -> classify -> unpack, for a board -> host message
    botlab_mbot_encoders_t m{};
    m.utime = 123456789;
    m.ticks[0] = 1000;
    m.ticks[1] = -1000;
    m.delta_ticks[0] = 12;
    m.delta_ticks[1] = -12;
    m.delta_time = 4545;
    uint8_t payload[BOTLAB_MBOT_ENCODERS_BYTES];
    ASSERT_EQ(botlab_mbot_encoders_pack(&m, payload, sizeof payload), BOTLAB_OK);
    uint8_t frame[BOTLAB_MBOT_FRAME_BYTES(BOTLAB_MBOT_ENCODERS_BYTES)];
    size_t n = 0;
    ASSERT_EQ(botlab_mbot_encode(BOTLAB_MBOT_ENCODERS, payload, sizeof payload, frame, sizeof frame, &n), BOTLAB_OK);
    uint8_t buffer[BOTLAB_MBOT_FRAME_BYTES(76)];
    botlab_mbot_decoder_t dec;
    ASSERT_EQ(botlab_mbot_decoder_init(&dec, buffer, sizeof buffer), BOTLAB_OK);
    ASSERT_EQ(botlab_mbot_decoder_feed(&dec, frame, n), n);
    botlab_mbot_frame_t f{};
    ASSERT_TRUE(botlab_mbot_decoder_next(&dec, &f));
    const botlab_mbot_topic_info_t *topic = botlab_mbot_decoder_classify(&dec, &f);
    ASSERT_NE(topic, nullptr);
    EXPECT_EQ(topic->payload, BOTLAB_MBOT_PAYLOAD_ENCODERS);
    botlab_mbot_encoders_t back{};
    ASSERT_EQ(botlab_mbot_encoders_unpack(f.payload, f.payload_bytes, &back), BOTLAB_OK);
    EXPECT_EQ(back.utime, m.utime);
    EXPECT_EQ(back.ticks[1], -1000);
    EXPECT_EQ(back.delta_ticks[1], -12);
    EXPECT_EQ(back.delta_time, 4545);
}
