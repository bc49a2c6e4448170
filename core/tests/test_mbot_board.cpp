// Tests of botlab/mbot_board.h: the MBot board's protocol logic around the
// firmware loop.
//
// The board under test runs MBot #105's lines (mbot105_lines.h) on the
// report's geometry (r 0.042 m, b 0.15 m) at the stock 220 Hz pass, with the
// MBot's polarities (right motor and encoder -1, as the profiles) and a
// firmware command timeout of 0.5 s, distinct from the 1 s TIMESYNC timeout.
// Passes are 4545 µs apart unless a test says otherwise.  Expected values are
// worked out in the comments from the header's formulas; frames sent to the
// board are built with botlab_mbot_encode (tested in test_mbot_serial.cpp),
// frames it writes are read back with the decoder.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "botlab/mbot_board.h"
#include "botlab_test.hpp"

namespace {

using Bytes = std::vector<uint8_t>;
using botlab_test::kInf;
using botlab_test::kNaN;

constexpr uint64_t kPassUs = 4545;           // 1/220 s, to the µs
constexpr uint16_t kBatteryCode = 3331;      // 3331 / 4096 * 3.0 * 5 = 12.198486328125 V
constexpr float kRadius = 0.042f;

botlab_firmware_config_t make_fw_config()
{
    botlab_firmware_config_t c{};
    botlab_test::set_nominal_geometry(c, 1.0f / 220.0f);
    c.right_encoder.polarity = -1;
    c.right_motor_polarity = -1;
    c.odometry.left_radius_factor = 1.0f;
    c.odometry.right_radius_factor = 1.0f;
    c.odometry.wheel_base_factor = 1.0f;
    c.odometry.integrator = BOTLAB_ODOMETRY_MIDPOINT;
    c.drive.left_calibration = botlab_test::mbot105_left_lines();
    c.drive.right_calibration = botlab_test::mbot105_right_lines();
    c.drive.gains = botlab_drive_preset_gains(BOTLAB_GAINS_FRAME_ADVANCED);
    c.drive.wheel_feedforward = true;
    c.drive.command_timeout_s = 0.5f;
    return c;
}

botlab_mbot_board_config_t make_board_config()
{
    botlab_mbot_board_config_t c = botlab_mbot_board_default_config();
    c.status_every_passes = 1000u;  // no status frame in the first 999 passes
    return c;
}

Bytes frame(uint16_t topic, const uint8_t *payload, size_t n)
{
    Bytes out(BOTLAB_MBOT_FRAME_BYTES(n));
    size_t written = 0;
    EXPECT_EQ(botlab_mbot_encode(topic, payload, n, out.data(), out.size(), &written), BOTLAB_OK);
    out.resize(written);
    return out;
}

Bytes timesync(int64_t utime)
{
    botlab_mbot_timestamp_t m{utime};
    uint8_t p[BOTLAB_MBOT_TIMESTAMP_BYTES];
    botlab_mbot_timestamp_pack(&m, p, sizeof p);
    return frame(BOTLAB_MBOT_TIMESYNC, p, sizeof p);
}

Bytes pwm_cmd(float left, float right, float unused = 0.0f)
{
    botlab_mbot_motor_pwm_t m{0, {left, right, unused}};
    uint8_t p[BOTLAB_MBOT_MOTOR_PWM_BYTES];
    botlab_mbot_motor_pwm_pack(&m, p, sizeof p);
    return frame(BOTLAB_MBOT_MOTOR_PWM_CMD, p, sizeof p);
}

Bytes motor_vel_cmd(float left, float right, float unused = 0.0f)
{
    botlab_mbot_motor_vel_t m{0, {left, right, unused}};
    uint8_t p[BOTLAB_MBOT_MOTOR_VEL_BYTES];
    botlab_mbot_motor_vel_pack(&m, p, sizeof p);
    return frame(BOTLAB_MBOT_MOTOR_VEL_CMD, p, sizeof p);
}

Bytes vel_cmd(float vx, float vy, float wz)
{
    botlab_mbot_twist2d_t m{0, vx, vy, wz};
    uint8_t p[BOTLAB_MBOT_TWIST2D_BYTES];
    botlab_mbot_twist2d_pack(&m, p, sizeof p);
    return frame(BOTLAB_MBOT_VEL_CMD, p, sizeof p);
}

Bytes odometry_reset(float x, float y, float theta)
{
    botlab_mbot_pose2d_t m{0, x, y, theta};
    uint8_t p[BOTLAB_MBOT_POSE2D_BYTES];
    botlab_mbot_pose2d_pack(&m, p, sizeof p);
    return frame(BOTLAB_MBOT_ODOMETRY_RESET, p, sizeof p);
}

Bytes encoders_reset(int64_t left, int64_t right)
{
    botlab_mbot_encoders_t m{};
    m.ticks[0] = left;
    m.ticks[1] = right;
    uint8_t p[BOTLAB_MBOT_ENCODERS_BYTES];
    botlab_mbot_encoders_pack(&m, p, sizeof p);
    return frame(BOTLAB_MBOT_ENCODERS_RESET, p, sizeof p);
}

Bytes calibration_frame(const botlab_mbot_calibration_t &cal)
{
    uint8_t p[BOTLAB_MBOT_CALIBRATION_BYTES];
    EXPECT_EQ(botlab_mbot_calibration_pack(&cal, p, sizeof p), BOTLAB_OK);
    return frame(BOTLAB_MBOT_BOTLAB_CALIBRATION, p, sizeof p);
}

struct Frame {
    uint16_t topic;
    Bytes payload;
};

std::vector<Frame> decode_all(const uint8_t *bytes, size_t n)
{
    std::vector<uint8_t> buf(BOTLAB_MBOT_FRAME_BYTES(254));
    botlab_mbot_decoder_t dec{};
    EXPECT_EQ(botlab_mbot_decoder_init(&dec, buf.data(), buf.size()), BOTLAB_OK);
    std::vector<Frame> out;
    botlab_mbot_frame_t f{};
    while (n > 0) {
        const size_t k = botlab_mbot_decoder_feed(&dec, bytes, n);
        bytes += k;
        n -= k;
        while (botlab_mbot_decoder_next(&dec, &f)) {
            out.push_back({f.topic_id, Bytes(f.payload, f.payload + f.payload_bytes)});
        }
    }
    EXPECT_EQ(botlab_mbot_decoder_pending(&dec), 0u);
    EXPECT_EQ(dec.counters.bytes_skipped + dec.counters.dropped_bad_header + dec.counters.dropped_bad_checksum, 0u);
    return out;
}

// Little-endian writers of the stock mbot_params_t, written here from the
// layout in the header (not with the module's compose).
void put_le32(Bytes &b, size_t at, uint32_t v)
{
    for (int i = 0; i < 4; ++i) b[at + i] = uint8_t(v >> (8 * i));
}
uint32_t float_bits(float f)
{
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

class Board : public ::testing::Test {
protected:
    void SetUp() override
    {
        fw_cfg = make_fw_config();
        init();
    }

    void init(const uint8_t *fram = nullptr, size_t fram_len = 0,
              const botlab_mbot_board_identity_t *id = nullptr)
    {
        ASSERT_EQ(botlab_mbot_board_init(&board, &fw_cfg, &board_cfg, id, dec_buf, sizeof dec_buf, fram, fram_len),
                  BOTLAB_OK);
    }
    void send(const Bytes &b) { botlab_mbot_board_receive(&board, b.data(), b.size(), now_us); }
    // One pass at now_us (then now_us += step_us); the frames it wrote.
    std::vector<Frame> pass(uint64_t step_us = kPassUs)
    {
        in.now_us = now_us;
        size_t len = 12345;
        const botlab_status_t st = botlab_mbot_board_pass(&board, &in, &out, tx, sizeof tx, &len);
        EXPECT_TRUE(st == BOTLAB_OK || st == BOTLAB_ERR_PERIOD) << botlab_status_name(st);
        now_us += step_us;
        return decode_all(tx, len);
    }
    void passes(int n)
    {
        for (int i = 0; i < n; ++i) pass();
    }
    // Boot, one pass, a TIMESYNC: the link is up.
    void link_up(int64_t utime = 1000000000)
    {
        pass();
        send(timesync(utime));
    }

    botlab_firmware_config_t fw_cfg{};
    botlab_mbot_board_config_t board_cfg = make_board_config();
    botlab_mbot_board_t board{};
    uint8_t dec_buf[BOTLAB_MBOT_BOARD_DECODER_BYTES]{};
    uint8_t tx[BOTLAB_MBOT_BOARD_TX_BYTES]{};
    botlab_mbot_board_input_t in{0, 0u, 0u, false, false, {0, 0, 0}, {0, 0, 0}, 0.0f, {0, 0, 0, kBatteryCode}};
    botlab_mbot_board_output_t out{};
    uint64_t now_us = 5000000;
};

// --- pure functions ------------------------------------------------------------

TEST(MbotBoardCrc, KnownAnswers)
{
    const uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    EXPECT_EQ(botlab_mbot_crc32(check, sizeof check), 0xCBF43926u);  // the CRC-32 check value
    EXPECT_EQ(botlab_mbot_crc32(check, 0), 0x00000000u);
    EXPECT_EQ(botlab_mbot_crc32(nullptr, 5), 0x00000000u);
}

TEST(MbotBoardConfig, DefaultsAndRefusals)
{
    botlab_mbot_board_config_t c = botlab_mbot_board_default_config();
    EXPECT_EQ(c.timesync_timeout_s, 1.0f);
    EXPECT_EQ(c.adc_reference_v, 3.0f);
    EXPECT_EQ(c.battery_divider, 5.0f);
    EXPECT_EQ(c.battery_low_v, 10.5f);
    EXPECT_EQ(botlab_test::refusal(botlab_mbot_board_validate, c).status, BOTLAB_OK);
    c.timesync_timeout_s = 0.0f;
    EXPECT_EQ(botlab_test::refusal(botlab_mbot_board_validate, c).path, "timesync_timeout_s");
    c = botlab_mbot_board_default_config();
    c.battery_low_v = kNaN;
    const auto r = botlab_test::refusal(botlab_mbot_board_validate, c);
    EXPECT_EQ(r.status, BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(r.path, "battery_low_v");
    c = botlab_mbot_board_default_config();
    c.status_every_passes = 0u;
    EXPECT_EQ(botlab_test::refusal(botlab_mbot_board_validate, c).path, "status_every_passes");
    EXPECT_EQ(botlab_mbot_board_validate(nullptr, nullptr), BOTLAB_ERR_NULL);
}

TEST(MbotBoardInit, Refusals)
{
    botlab_mbot_board_t b{};
    const botlab_firmware_config_t fw = make_fw_config();
    const botlab_mbot_board_config_t bc = make_board_config();
    uint8_t buf[BOTLAB_MBOT_BOARD_DECODER_BYTES];
    EXPECT_EQ(botlab_mbot_board_init(nullptr, &fw, &bc, nullptr, buf, sizeof buf, nullptr, 0), BOTLAB_ERR_NULL);
    EXPECT_EQ(botlab_mbot_board_init(&b, &fw, &bc, nullptr, nullptr, sizeof buf, nullptr, 0), BOTLAB_ERR_NULL);
    // a decoder that could not take a BOTLAB_STATUS payload (91 bytes)
    EXPECT_EQ(botlab_mbot_board_init(&b, &fw, &bc, nullptr, buf, sizeof buf - 1, nullptr, 0), BOTLAB_ERR_RANGE);
    botlab_firmware_config_t bad = fw;
    bad.drive.left_calibration.forward.slope = 0.0f;
    EXPECT_EQ(botlab_mbot_board_init(&b, &bad, &bc, nullptr, buf, sizeof buf, nullptr, 0), BOTLAB_ERR_CALIBRATION);
    botlab_mbot_board_config_t bad_bc = bc;
    bad_bc.adc_reference_v = kInf;
    EXPECT_EQ(botlab_mbot_board_init(&b, &fw, &bad_bc, nullptr, buf, sizeof buf, nullptr, 0), BOTLAB_ERR_NONFINITE);
    // pass with NULLs
    botlab_mbot_board_output_t o{};
    botlab_mbot_board_input_t i{};
    EXPECT_EQ(botlab_mbot_board_pass(nullptr, &i, &o, nullptr, 0, nullptr), BOTLAB_ERR_NULL);
}

TEST(MbotBoardPayloads, CalibrationLayoutAndRoundTrip)
{
    botlab_mbot_calibration_t c{};
    c.left.forward = {1.5f, 0.1f};
    c.left.reverse = {1.6f, -0.2f};
    c.right.forward = {1.7f, 0.3f};
    c.right.reverse = {1.8f, -0.4f};
    c.left_encoder_polarity = 1;
    c.right_encoder_polarity = -1;
    c.left_motor_polarity = -1;
    c.right_motor_polarity = 1;
    c.left_kp = 1.2f;
    c.left_ki = 4.0f;
    c.left_kd = 0.001f;
    c.right_kp = 1.3f;
    c.right_ki = 5.0f;
    c.right_kd = 0.002f;
    uint8_t p[BOTLAB_MBOT_CALIBRATION_BYTES];
    ASSERT_EQ(botlab_mbot_calibration_pack(&c, p, sizeof p), BOTLAB_OK);
    // 1.5f = 0x3FC00000, little-endian; the polarities at 32..35 as int8
    EXPECT_EQ(p[0], 0x00);
    EXPECT_EQ(p[2], 0xC0);
    EXPECT_EQ(p[3], 0x3F);
    EXPECT_EQ(p[32], 0x01);
    EXPECT_EQ(p[33], 0xFF);
    EXPECT_EQ(p[34], 0xFF);
    EXPECT_EQ(p[35], 0x01);
    // 4.0f = 0x40800000 at 40 (left ki)
    EXPECT_EQ(p[43], 0x40);
    EXPECT_EQ(p[42], 0x80);
    botlab_mbot_calibration_t back{};
    ASSERT_EQ(botlab_mbot_calibration_unpack(p, sizeof p, &back), BOTLAB_OK);
    EXPECT_EQ(std::memcmp(&back, &c, sizeof c), 0);
    EXPECT_EQ(botlab_mbot_calibration_unpack(p, sizeof p - 1, &back), BOTLAB_ERR_RANGE);
    EXPECT_EQ(botlab_mbot_calibration_pack(&c, p, sizeof p - 1), BOTLAB_ERR_RANGE);

    // the botlab block: magic, version, length, payload, CRC of the 68 before
    uint8_t block[BOTLAB_MBOT_FRAM_BOTLAB_BYTES];
    ASSERT_EQ(botlab_mbot_botlab_block_compose(&c, block, sizeof block), BOTLAB_OK);
    EXPECT_EQ(Bytes(block, block + 8), (Bytes{0x42, 0x4C, 0x43, 0x42, 1, 0, 60, 0}));
    EXPECT_EQ(std::memcmp(block + 8, p, sizeof p), 0);
    const uint32_t crc = botlab_mbot_crc32(block, 68);
    EXPECT_EQ(block[68] | block[69] << 8 | block[70] << 16 | uint32_t(block[71]) << 24, crc);
    ASSERT_EQ(botlab_mbot_botlab_block_parse(block, sizeof block, &back), BOTLAB_OK);
    EXPECT_EQ(std::memcmp(&back, &c, sizeof c), 0);
    for (size_t i : {size_t(0), size_t(4), size_t(6), size_t(20), size_t(71)}) {
        uint8_t bad[sizeof block];
        std::memcpy(bad, block, sizeof block);
        bad[i] ^= 0x01;
        EXPECT_EQ(botlab_mbot_botlab_block_parse(bad, sizeof bad, &back), BOTLAB_ERR_RANGE) << i;
    }
}

TEST(MbotBoardPayloads, StatusRoundTrip)
{
    botlab_mbot_status_t s{};
    s.utime = -3;
    s.version[0] = 1;
    s.version[2] = 9;
    s.commit[7] = 0xAB;
    s.passes = 0x01020304u;
    s.decoder.dropped_wrong_size = 77;
    s.last_refused_topic = 231;
    s.last_refusal = 2;
    s.persist_failures = 5;
    s.stopped_by = 3;
    s.drive_mode = 255;
    s.battery_v = 12.5f;
    uint8_t p[BOTLAB_MBOT_STATUS_BYTES];
    ASSERT_EQ(botlab_mbot_status_pack(&s, p, sizeof p), BOTLAB_OK);
    EXPECT_EQ(p[0], 0xFD);  // -3 little-endian
    EXPECT_EQ(p[7], 0xFF);
    EXPECT_EQ(p[19], 0x04);  // passes after utime 8, version 3, commit 8
    EXPECT_EQ(p[22], 0x01);
    botlab_mbot_status_t back{};
    ASSERT_EQ(botlab_mbot_status_unpack(p, sizeof p, &back), BOTLAB_OK);
    EXPECT_EQ(std::memcmp(&back, &s, sizeof s), 0);
    EXPECT_EQ(botlab_mbot_status_unpack(p, 60, &back), BOTLAB_ERR_RANGE);
}

// --- the stock FRAM block -------------------------------------------------------

// A stock block as tests/mbot_calibrate_classic.c writes it: slopes in duty
// per rad/s of the wheel, left index 0, right index 1.
Bytes stock_block(int32_t mot_l, int32_t mot_r, int32_t enc_l, int32_t enc_r)
{
    Bytes b(72, 0);
    const int32_t mot[3] = {mot_l, mot_r, 0}, enc[3] = {enc_l, enc_r, 0};
    const float sp[3] = {0.0735f, 0.0700f, 0}, ip[3] = {0.05f, 0.06f, 0};
    const float sn[3] = {0.0720f, 0.0710f, 0}, in[3] = {-0.055f, -0.065f, 0};
    for (int i = 0; i < 3; ++i) {
        put_le32(b, 0 + 4 * i, uint32_t(mot[i]));
        put_le32(b, 12 + 4 * i, uint32_t(enc[i]));
        put_le32(b, 24 + 4 * i, float_bits(sp[i]));
        put_le32(b, 36 + 4 * i, float_bits(ip[i]));
        put_le32(b, 48 + 4 * i, float_bits(sn[i]));
        put_le32(b, 60 + 4 * i, float_bits(in[i]));
    }
    return b;
}

TEST(MbotBoardStock, ParseMatchesTheLayout)
{
    const Bytes b = stock_block(1, -1, -1, 1);
    botlab_mbot_stock_params_t p{};
    ASSERT_EQ(botlab_mbot_stock_params_parse(b.data(), b.size(), &p), BOTLAB_OK);
    EXPECT_EQ(p.motor_polarity[0], 1);
    EXPECT_EQ(p.motor_polarity[1], -1);
    EXPECT_EQ(p.encoder_polarity[0], -1);
    EXPECT_EQ(p.slope_pos[1], 0.0700f);
    EXPECT_EQ(p.itrcpt_neg[0], -0.055f);
    uint8_t again[72];
    ASSERT_EQ(botlab_mbot_stock_params_compose(&p, again, sizeof again), BOTLAB_OK);
    EXPECT_EQ(Bytes(again, again + 72), b);
    EXPECT_EQ(botlab_mbot_stock_params_parse(b.data(), 71, &p), BOTLAB_ERR_RANGE);
}

// Left: forward = (slope_pos / r, itrcpt_pos), reverse = (slope_neg / r,
// itrcpt_neg).  Right, whose stock sense is backward: forward = (slope_neg /
// r, -itrcpt_neg), reverse = (slope_pos / r, -itrcpt_pos); its polarities
// negated.  A stock MBot with motor polarities (1, 1) is botlab's (1, -1).
TEST_F(Board, StockFramIsConverted)
{
    const Bytes fram = stock_block(1, 1, 1, 1);
    init(fram.data(), fram.size());
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_STOCK_FRAM);
    const botlab_drive_config_t &d = board.fw.cfg.drive;
    EXPECT_EQ(d.left_calibration.forward.slope, 0.0735f / kRadius);
    EXPECT_EQ(d.left_calibration.forward.intercept, 0.05f);
    EXPECT_EQ(d.left_calibration.reverse.slope, 0.0720f / kRadius);
    EXPECT_EQ(d.left_calibration.reverse.intercept, -0.055f);
    EXPECT_EQ(d.right_calibration.forward.slope, 0.0710f / kRadius);
    EXPECT_EQ(d.right_calibration.forward.intercept, 0.065f);
    EXPECT_EQ(d.right_calibration.reverse.slope, 0.0700f / kRadius);
    EXPECT_EQ(d.right_calibration.reverse.intercept, -0.06f);
    EXPECT_EQ(board.fw.cfg.left_motor_polarity, 1);
    EXPECT_EQ(board.fw.cfg.right_motor_polarity, -1);
    EXPECT_EQ(board.fw.cfg.left_encoder.polarity, 1);
    EXPECT_EQ(board.fw.cfg.right_encoder.polarity, -1);
    // the stock block has no gains: the image's stay
    EXPECT_EQ(d.gains.left_wheel.kp, fw_cfg.drive.gains.left_wheel.kp);
    EXPECT_EQ(botlab_mbot_board_status(&board, 0).calibration_source, BOTLAB_MBOT_CALIBRATION_STOCK_FRAM);
}

TEST_F(Board, ImplausibleStockFramFallsBackToTheProfile)
{
    Bytes fram = stock_block(1, 0, 1, 1);  // a polarity 0
    init(fram.data(), fram.size());
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_PROFILE);
    EXPECT_EQ(board.fw.cfg.drive.left_calibration.forward.slope, fw_cfg.drive.left_calibration.forward.slope);
    fram = Bytes(512, 0xFF);  // a blank FRAM: polarities -1, lines NaN
    init(fram.data(), fram.size());
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_PROFILE);
    fram = stock_block(1, 1, 1, 1);
    put_le32(fram, 24, float_bits(-0.07f));  // a negative left slope: refused by the firmware's validate
    init(fram.data(), fram.size());
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_PROFILE);
    init(nullptr, 512);
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_PROFILE);
}

TEST_F(Board, BotlabBlockWinsAndABadCrcFallsBackToStock)
{
    Bytes fram(512, 0xFF);
    const Bytes stock = stock_block(1, 1, 1, 1);
    std::copy(stock.begin(), stock.end(), fram.begin());
    botlab_mbot_calibration_t cal = botlab_mbot_calibration_of(&fw_cfg);
    cal.left.forward.slope = 2.25f;
    uint8_t block[72];
    ASSERT_EQ(botlab_mbot_botlab_block_compose(&cal, block, sizeof block), BOTLAB_OK);
    std::copy(block, block + 72, fram.begin() + 0x80);
    init(fram.data(), fram.size());
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_BOTLAB_FRAM);
    EXPECT_EQ(board.fw.cfg.drive.left_calibration.forward.slope, 2.25f);

    fram[0x80 + 71] ^= 0x80;  // the CRC's top bit
    init(fram.data(), fram.size());
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_STOCK_FRAM);
    EXPECT_EQ(board.fw.cfg.drive.left_calibration.forward.slope, 0.0735f / kRadius);
    init(fram.data(), 0x80 + 71);  // the block cut short by a short read
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_STOCK_FRAM);
}

// --- the clock and the link -------------------------------------------------------

TEST_F(Board, NothingBeforeTimesync)
{
    for (int i = 0; i < 500; ++i) {
        EXPECT_TRUE(pass().empty());
    }
    EXPECT_FALSE(out.link_up);
    EXPECT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_NO_TIMESYNC);
    send(pwm_cmd(0.5f, 0.5f));  // held, not driving
    EXPECT_TRUE(pass().empty());
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(botlab_mbot_board_utime(&board, now_us), 0);
}

// TIMESYNC utime 1e9 at now 5 004 545: the pass at that now is utime 1e9,
// the next (5 009 090) 1e9 + 4545, then 1e9 + 9090.  The stock order of topics.
TEST_F(Board, SevenFramesInTheStockOrderWithExactUtime)
{
    link_up(1000000000);
    const std::vector<uint16_t> order = {221, 210, 220, 234, 232, 223, 233};
    for (int k = 1; k <= 3; ++k) {
        const std::vector<Frame> frames = pass();
        ASSERT_EQ(frames.size(), 7u);
        for (size_t i = 0; i < 7; ++i) {
            EXPECT_EQ(frames[i].topic, order[i]);
            const botlab_mbot_topic_info_t *t = botlab_mbot_topic_find(frames[i].topic);
            ASSERT_NE(t, nullptr);
            EXPECT_EQ(frames[i].payload.size(), t->payload_bytes);
            botlab_mbot_timestamp_t ts{};  // every payload starts with its utime
            ASSERT_EQ(botlab_mbot_timestamp_unpack(frames[i].payload.data(), 8, &ts), BOTLAB_OK);
            EXPECT_EQ(ts.utime, 1000000000 + int64_t(k - 1) * 4545);
        }
    }
    EXPECT_TRUE(out.link_up);
    EXPECT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_NO_COMMAND);
    // a negative utime is refused, the clock kept
    send(timesync(-1));
    EXPECT_EQ(board.refused[BOTLAB_MBOT_HANDLED_TIMESYNC], 1u);
    EXPECT_EQ(board.last_refusal, BOTLAB_MBOT_REFUSAL_NEGATIVE_UTIME);
    EXPECT_EQ(botlab_mbot_board_utime(&board, now_us), 1000000000 + 3 * 4545);  // now = sync + 3 passes
}

// Sync at now S: a pass at S + 1 000 000 still publishes (not more than 1 s),
// one at S + 1 000 001 does not.  The link back up by a TIMESYNC does not
// restart the motors; a fresh command does.
TEST_F(Board, LinkDownAtExactlyTheTimeoutAndNoRestartOnTimesyncAlone)
{
    fw_cfg.drive.command_timeout_s = 0.0f;  // never: only the link stops the motors here
    init();
    link_up();
    const uint64_t s = now_us;  // the TIMESYNC's
    send(pwm_cmd(0.3f, -0.2f));
    now_us = s + 999999;
    pass(1);  // at s + 999 999; the next at s + 1 000 000
    EXPECT_FALSE(pass(1).empty());
    EXPECT_TRUE(out.link_up);
    EXPECT_EQ(out.duty_left, 0.3f);
    EXPECT_EQ(out.duty_right, -0.2f);
    EXPECT_TRUE(pass().empty());  // s + 1 000 001
    EXPECT_FALSE(out.link_up);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(out.duty_right, 0.0f);
    EXPECT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_NO_TIMESYNC);
    send(timesync(8));
    EXPECT_EQ(pass().size(), 7u);
    EXPECT_TRUE(out.link_up);
    EXPECT_EQ(out.duty_left, 0.0f);  // no restart on a TIMESYNC alone
    EXPECT_NE(out.stopped_by, BOTLAB_MBOT_STOP_NONE);
    send(pwm_cmd(0.25f, 0.0f));
    pass();
    EXPECT_EQ(out.duty_left, 0.25f);
    EXPECT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_NONE);
}

TEST_F(Board, CommandHeldWhileDownDrivesWhenTheLinkComesUpUnlessStale)
{
    pass();
    send(pwm_cmd(0.4f, 0.4f));
    pass();
    EXPECT_EQ(out.duty_left, 0.0f);
    send(timesync(1));
    pass();
    EXPECT_EQ(out.duty_left, 0.4f);
    EXPECT_EQ(out.duty_right, 0.4f);

    init();
    pass();
    send(pwm_cmd(0.4f, 0.4f));
    now_us += 500001;  // older than the firmware's 0.5 s timeout at the TIMESYNC
    send(timesync(1));
    pass();
    EXPECT_TRUE(out.link_up);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_NO_COMMAND);
}

// The firmware's command timeout, 0.5 s, in measured time: k passes of
// 4545 µs age the command by k * 0.004545 s; 110 passes are 0.49995 s (not
// older), 111 are 0.504495 s.  The board gives the command once and never
// re-issues it.
TEST_F(Board, FirmwareCommandTimeoutStopsTheMotors)
{
    link_up();
    pass();
    send(pwm_cmd(0.3f, 0.3f));
    for (int k = 1; k <= 110; ++k) {
        if (k % 40 == 0) send(timesync(k));  // the link stays up
        pass();
        ASSERT_EQ(out.duty_left, 0.3f) << k;
        ASSERT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_NONE);
    }
    pass();
    EXPECT_TRUE(out.firmware.drive.timed_out);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(out.duty_right, 0.0f);
    EXPECT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_COMMAND_TIMEOUT);
    EXPECT_TRUE(out.link_up);
    passes(50);
    EXPECT_EQ(out.duty_left, 0.0f);
    send(pwm_cmd(-0.3f, 0.3f));
    pass();
    EXPECT_EQ(out.duty_left, -0.3f);
}

// --- commands ----------------------------------------------------------------

// pwm is the duty at the bridge: the firmware gets pwm * polarity (forward
// sense), and multiplies by the polarity again, so the bridge sees pwm.
TEST_F(Board, PwmDutyAtTheBridgeWithBothPolarities)
{
    link_up();
    send(pwm_cmd(0.4f, -0.3f));
    const std::vector<Frame> frames = pass();
    EXPECT_EQ(out.duty_left, 0.4f);
    EXPECT_EQ(out.duty_right, -0.3f);
    EXPECT_EQ(board.fw.drive.command.mode, BOTLAB_DRIVE_PWM);
    EXPECT_EQ(board.fw.drive.command.duty_left, 0.4f);   // left polarity +1
    EXPECT_EQ(board.fw.drive.command.duty_right, 0.3f);  // right polarity -1: forward
    ASSERT_EQ(frames.size(), 7u);
    botlab_mbot_motor_pwm_t m{};
    ASSERT_EQ(botlab_mbot_motor_pwm_unpack(frames[6].payload.data(), frames[6].payload.size(), &m), BOTLAB_OK);
    EXPECT_EQ(m.pwm[0], 0.4f);
    EXPECT_EQ(m.pwm[1], -0.3f);
    EXPECT_EQ(m.pwm[2], 0.0f);
}

// velocity (2, -2) rad/s in the link's sense with polarities (1, -1) and
// r = 0.042 m: both rims 2 * 0.042 = 0.084 m/s forward.
TEST_F(Board, MotorVelCmdSignAndUnits)
{
    link_up();
    send(motor_vel_cmd(2.0f, -2.0f));
    const botlab_drive_command_t &c = board.fw.drive.command;
    EXPECT_EQ(c.mode, BOTLAB_DRIVE_WHEEL_PID);
    EXPECT_EQ(c.kind, BOTLAB_SETPOINT_WHEELS);
    EXPECT_FLOAT_EQ(c.left_m_s, 0.084f);
    EXPECT_FLOAT_EQ(c.right_m_s, 0.084f);
    pass();
    // at rest the wheel loops start from the feed-forward: forward on both
    // wheels, so the right bridge's duty is negative (polarity -1)
    EXPECT_GT(out.duty_left, 0.0f);
    EXPECT_LT(out.duty_right, 0.0f);
    EXPECT_EQ(botlab_mbot_board_status(&board, now_us).drive_mode, BOTLAB_DRIVE_WHEEL_PID);
}

TEST_F(Board, VelCmdIsAFrameAdvancedBodySetpoint)
{
    link_up();
    send(vel_cmd(0.2f, 5.0f, -0.5f));
    const botlab_drive_command_t &c = board.fw.drive.command;
    EXPECT_EQ(c.mode, BOTLAB_DRIVE_FRAME_ADVANCED);
    EXPECT_EQ(c.kind, BOTLAB_SETPOINT_BODY);
    EXPECT_EQ(c.vx_m_s, 0.2f);
    EXPECT_EQ(c.wz_rad_s, -0.5f);
}

// The limits of board.py: m = the slowest of the four lines at |duty| 1,
// (1 - intercept) / slope forward, (1 + intercept) / slope reverse; wheels
// 10 m / r rad/s, vx and vy 10 m, wz 10 * 2 m / b.
TEST_F(Board, EveryRefusalIsCountedAndLeavesTheLastState)
{
    const botlab_wheel_calibration_config_t l = fw_cfg.drive.left_calibration, r = fw_cfg.drive.right_calibration;
    const float m = std::min(std::min((1.0f - l.forward.intercept) / l.forward.slope,
                                      (1.0f + l.reverse.intercept) / l.reverse.slope),
                             std::min((1.0f - r.forward.intercept) / r.forward.slope,
                                      (1.0f + r.reverse.intercept) / r.reverse.slope));
    ASSERT_NEAR(board.fw.drive.max_wheel_speed_m_s, m, 1e-6f);
    const float w_lim = 10.0f * m / kRadius, v_lim = 10.0f * m, wz_lim = 10.0f * 2.0f * m / 0.15f;

    link_up();
    send(pwm_cmd(0.2f, 0.2f));
    pass();
    ASSERT_EQ(out.duty_left, 0.2f);
    struct Case {
        Bytes frame;
        botlab_mbot_handled_t topic;
        botlab_mbot_refusal_t why;
    };
    const std::vector<Case> cases = {
        {pwm_cmd(kNaN, 0.1f), BOTLAB_MBOT_HANDLED_MOTOR_PWM_CMD, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {pwm_cmd(0.1f, kInf), BOTLAB_MBOT_HANDLED_MOTOR_PWM_CMD, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {pwm_cmd(0.1f, 0.1f, kNaN), BOTLAB_MBOT_HANDLED_MOTOR_PWM_CMD, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {pwm_cmd(1.0001f, 0.1f), BOTLAB_MBOT_HANDLED_MOTOR_PWM_CMD, BOTLAB_MBOT_REFUSAL_RANGE},
        {pwm_cmd(0.1f, -1.5f), BOTLAB_MBOT_HANDLED_MOTOR_PWM_CMD, BOTLAB_MBOT_REFUSAL_RANGE},
        {motor_vel_cmd(kNaN, 0.0f), BOTLAB_MBOT_HANDLED_MOTOR_VEL_CMD, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {motor_vel_cmd(0.0f, -kInf), BOTLAB_MBOT_HANDLED_MOTOR_VEL_CMD, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {motor_vel_cmd(1.01f * w_lim, 0.0f), BOTLAB_MBOT_HANDLED_MOTOR_VEL_CMD, BOTLAB_MBOT_REFUSAL_RANGE},
        {motor_vel_cmd(0.0f, 0.0f, -1.01f * w_lim), BOTLAB_MBOT_HANDLED_MOTOR_VEL_CMD, BOTLAB_MBOT_REFUSAL_RANGE},
        {vel_cmd(kNaN, 0.0f, 0.0f), BOTLAB_MBOT_HANDLED_VEL_CMD, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {vel_cmd(0.0f, kInf, 0.0f), BOTLAB_MBOT_HANDLED_VEL_CMD, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {vel_cmd(1.01f * v_lim, 0.0f, kNaN), BOTLAB_MBOT_HANDLED_VEL_CMD, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {vel_cmd(-1.01f * v_lim, 0.0f, 0.0f), BOTLAB_MBOT_HANDLED_VEL_CMD, BOTLAB_MBOT_REFUSAL_RANGE},
        {vel_cmd(0.0f, 1.01f * v_lim, 0.0f), BOTLAB_MBOT_HANDLED_VEL_CMD, BOTLAB_MBOT_REFUSAL_RANGE},
        {vel_cmd(0.0f, 0.0f, 1.01f * wz_lim), BOTLAB_MBOT_HANDLED_VEL_CMD, BOTLAB_MBOT_REFUSAL_RANGE},
        {odometry_reset(kNaN, 0.0f, 0.0f), BOTLAB_MBOT_HANDLED_ODOMETRY_RESET, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {odometry_reset(0.0f, 1.0001e4f, 0.0f), BOTLAB_MBOT_HANDLED_ODOMETRY_RESET, BOTLAB_MBOT_REFUSAL_RANGE},
        {odometry_reset(0.0f, 0.0f, -kInf), BOTLAB_MBOT_HANDLED_ODOMETRY_RESET, BOTLAB_MBOT_REFUSAL_NONFINITE},
        {encoders_reset((int64_t(1) << 62) + 1, 0), BOTLAB_MBOT_HANDLED_ENCODERS_RESET, BOTLAB_MBOT_REFUSAL_RANGE},
        {encoders_reset(0, -(int64_t(1) << 62) - 1), BOTLAB_MBOT_HANDLED_ENCODERS_RESET, BOTLAB_MBOT_REFUSAL_RANGE},
        {timesync(INT64_MIN), BOTLAB_MBOT_HANDLED_TIMESYNC, BOTLAB_MBOT_REFUSAL_NEGATIVE_UTIME},
    };
    uint32_t total = 0;
    const botlab_pose_t pose = board.fw.odometry.pose;
    for (const Case &c : cases) {
        const uint32_t before = board.refused[c.topic];
        send(c.frame);
        ++total;
        EXPECT_EQ(board.refused[c.topic], before + 1u) << total;
        EXPECT_EQ(board.last_refusal, c.why) << total;
        EXPECT_EQ(board.refused_total, total);
        pass();
        EXPECT_EQ(out.duty_left, 0.2f) << total;  // the last command still drives
        EXPECT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_NONE);
        EXPECT_EQ(board.fw.drive.command.mode, BOTLAB_DRIVE_PWM);
    }
    EXPECT_EQ(board.fw.odometry.pose.x_m, pose.x_m);
    EXPECT_EQ(botlab_mbot_board_status(&board, now_us).refused, total);
    // just inside each limit: accepted
    send(vel_cmd(0.99f * v_lim, 0.99f * v_lim, 0.0f));
    send(vel_cmd(0.0f, 0.0f, -0.99f * wz_lim));
    send(motor_vel_cmd(0.99f * w_lim, -0.99f * w_lim));
    send(odometry_reset(1.0e4f, -1.0e4f, 0.5f));
    send(encoders_reset(int64_t(1) << 62, -(int64_t(1) << 62)));
    send(pwm_cmd(1.0f, -1.0f));
    EXPECT_EQ(board.refused_total, total);
    pass();
    EXPECT_EQ(out.duty_left, 1.0f);
    EXPECT_EQ(out.duty_right, -1.0f);
}

// ENCODERS_RESET: the reported ticks continue from the value set; ticks are
// raw counts (no polarity), delta_ticks the counts since the last frame.
TEST_F(Board, EncodersResetAndCounterWrap)
{
    in.left_count = 0xFFFFFFF0u;  // -16 as the signed counter
    in.right_count = 100u;
    link_up();
    in.left_count = 0x00000010u;  // +32 through the wrap
    in.right_count = 90u;
    std::vector<Frame> f = pass();
    botlab_mbot_encoders_t e{};
    ASSERT_EQ(botlab_mbot_encoders_unpack(f[0].payload.data(), f[0].payload.size(), &e), BOTLAB_OK);
    EXPECT_EQ(e.ticks[0], 16);
    EXPECT_EQ(e.ticks[1], 90);
    EXPECT_EQ(e.delta_ticks[0], 32);
    EXPECT_EQ(e.delta_ticks[1], -10);
    EXPECT_EQ(e.ticks[2], 0);
    send(encoders_reset(1000, -(int64_t(1) << 40)));
    in.left_count += 5u;
    in.right_count += 7u;
    f = pass();
    ASSERT_EQ(botlab_mbot_encoders_unpack(f[0].payload.data(), f[0].payload.size(), &e), BOTLAB_OK);
    EXPECT_EQ(e.ticks[0], 1005);
    EXPECT_EQ(e.ticks[1], -(int64_t(1) << 40) + 7);
    EXPECT_EQ(e.delta_ticks[0], 5);
}

TEST_F(Board, OdometryResetSetsThePose)
{
    link_up();
    send(odometry_reset(1.5f, -2.0f, 0.75f));
    const std::vector<Frame> f = pass();
    botlab_mbot_pose2d_t p{};
    ASSERT_EQ(botlab_mbot_pose2d_unpack(f[1].payload.data(), f[1].payload.size(), &p), BOTLAB_OK);
    EXPECT_EQ(p.x, 1.5f);
    EXPECT_EQ(p.y, -2.0f);
    EXPECT_EQ(p.theta, 0.75f);
}

// --- streams, sizes, topics ----------------------------------------------------------

TEST_F(Board, UnknownTopicsAndWrongSizesAreCountedAndStopNothing)
{
    link_up();
    send(pwm_cmd(0.2f, 0.2f));
    const uint8_t junk[20] = {};
    send(frame(250, junk, sizeof junk));                     // unknown id
    send(frame(BOTLAB_MBOT_MOTOR_PWM_CMD, junk, 19));        // a known topic, 19 bytes
    send(frame(BOTLAB_MBOT_BOTLAB_CALIBRATION, junk, 20));   // botlab's, wrong size
    send(frame(BOTLAB_MBOT_ENCODERS, junk, 0));              // a board topic, wrong size
    uint8_t enc[BOTLAB_MBOT_ENCODERS_BYTES] = {};
    send(frame(BOTLAB_MBOT_ENCODERS, enc, sizeof enc));      // a board topic sent to the board
    EXPECT_EQ(board.decoder.counters.dropped_unknown_topic, 1u);
    EXPECT_EQ(board.decoder.counters.dropped_wrong_size, 3u);
    EXPECT_EQ(board.ignored, 1u);
    EXPECT_EQ(board.refused_total, 0u);
    pass();
    EXPECT_EQ(out.duty_left, 0.2f);
    EXPECT_TRUE(out.link_up);
}

// Thousands of random chunks, each followed by 100 zero bytes (they finish
// any candidate the garbage began: a frame is at most 99 bytes here) and,
// every tenth, a valid TIMESYNC and a PWM command of a new duty, which the
// next pass must drive.
TEST_F(Board, RandomStreamNeverStopsTheLoopAndValidFramesStillAct)
{
    std::mt19937 rng(12345);
    std::uniform_int_distribution<int> byte(0, 255), size(1, 64), biased(0, 9);
    link_up();
    int commands = 0;
    for (int chunk = 0; chunk < 4000; ++chunk) {
        Bytes b(size_t(size(rng)));
        for (uint8_t &x : b) {
            // one byte in ten a sync byte, so headers are tried often
            x = biased(rng) == 0 ? 0xFF : (biased(rng) == 0 ? 0xFE : uint8_t(byte(rng)));
        }
        send(b);
        if (chunk % 10 == 9) {
            send(Bytes(100, 0x00));
            const float duty = float((chunk / 10) % 21 - 10) / 10.0f;  // -1.0 .. 1.0
            send(timesync(int64_t(chunk)));
            send(pwm_cmd(duty, -duty));
            ++commands;
            pass();
            ASSERT_TRUE(out.link_up) << chunk;
            ASSERT_EQ(out.duty_left, duty) << chunk;
            ASSERT_EQ(out.duty_right, -duty) << chunk;
        } else {
            pass();
        }
    }
    const botlab_mbot_counters_t &c = board.decoder.counters;
    EXPECT_GE(c.frames_ok, uint32_t(2 * commands + 1));
    EXPECT_GT(c.bytes_skipped, 10000u);
    EXPECT_GT(c.dropped_bad_header, 100u);
    const botlab_mbot_status_t s = botlab_mbot_board_status(&board, now_us);
    EXPECT_EQ(s.decoder.bytes_skipped, c.bytes_skipped);
    EXPECT_EQ(s.decoder.dropped_bad_header, c.dropped_bad_header);
}

// --- battery ---------------------------------------------------------------------------

// code 2800: 2800 / 4096 * 3 * 5 = 10.25390625 V, below 10.5 V.  Ten low
// passes do nothing, the eleventh (battery_low_passes) stops.
TEST_F(Board, BatteryLowStopsAfterConsecutivePassesAndNeedsAFreshCommand)
{
    link_up();
    pass();
    EXPECT_EQ(out.battery_v, 12.198486328125f);
    send(pwm_cmd(0.3f, 0.3f));
    in.adc_codes[3] = 2800;
    pass();
    in.adc_codes[3] = kBatteryCode;  // one noisy sample: nothing
    pass();
    EXPECT_EQ(out.duty_left, 0.3f);
    in.adc_codes[3] = 2800;
    for (int k = 1; k <= 10; ++k) {
        pass();
        ASSERT_EQ(out.duty_left, 0.3f) << k;
    }
    pass();
    EXPECT_EQ(out.battery_v, 10.25390625f);
    EXPECT_EQ(out.duty_left, 0.0f);
    EXPECT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_BATTERY_LOW);
    send(pwm_cmd(0.3f, 0.3f));  // refused while low
    EXPECT_EQ(board.last_refusal, BOTLAB_MBOT_REFUSAL_BATTERY_LOW);
    pass();
    EXPECT_EQ(out.duty_left, 0.0f);
    in.adc_codes[3] = kBatteryCode;
    pass();
    EXPECT_EQ(out.duty_left, 0.0f);  // back, but no fresh command yet
    send(pwm_cmd(0.35f, 0.3f));
    pass();
    EXPECT_EQ(out.duty_left, 0.35f);
}

TEST_F(Board, BatteryCheckOffAndAnalogFrame)
{
    board_cfg.battery_low_v = 0.0f;
    init();
    link_up();
    in.adc_codes[0] = 4095;
    in.adc_codes[1] = 2048;
    in.adc_codes[2] = 65535;  // no 12-bit code: clamped to 4095
    in.adc_codes[3] = 0;      // USB power alone
    send(pwm_cmd(0.3f, 0.3f));
    const std::vector<Frame> f = pass();
    EXPECT_EQ(out.duty_left, 0.3f);
    botlab_mbot_analog_t a{};
    ASSERT_EQ(botlab_mbot_analog_unpack(f[5].payload.data(), f[5].payload.size(), &a), BOTLAB_OK);
    EXPECT_EQ(a.raw[0], 4095);
    EXPECT_EQ(a.raw[2], 4095);
    EXPECT_EQ(a.volts[0], 4095.0f / 4096.0f * 3.0f);
    EXPECT_EQ(a.volts[1], 1.5f);  // 2048 / 4096 * 3
    EXPECT_EQ(a.volts[3], 0.0f);
}

// --- IMU -------------------------------------------------------------------------------------

TEST_F(Board, ImuAbsentIsAllZeroAndPresentIntegratesYaw)
{
    link_up();
    in.gyro_rad_s[2] = 0.5f;  // ignored: no sensor
    std::vector<Frame> f = pass();
    botlab_mbot_imu_t m{};
    ASSERT_EQ(botlab_mbot_imu_unpack(f[2].payload.data(), f[2].payload.size(), &m), BOTLAB_OK);
    const Bytes zeros(BOTLAB_MBOT_IMU_BYTES - 8, 0);
    EXPECT_EQ(Bytes(f[2].payload.begin() + 8, f[2].payload.end()), zeros);

    in.imu_present = true;
    in.imu_new_sample = true;
    in.accel_m_s2[2] = 9.81f;
    in.imu_temp_c = 31.0f;
    // yaw after 10 passes of 4545 µs at 0.5 rad/s: 10 * 0.5 * 0.004545 = 0.022725 rad
    for (int k = 0; k < 10; ++k) f = pass();
    ASSERT_EQ(botlab_mbot_imu_unpack(f[2].payload.data(), f[2].payload.size(), &m), BOTLAB_OK);
    EXPECT_EQ(m.gyro[2], 0.5f);
    EXPECT_EQ(m.accel[2], 9.81f);
    EXPECT_EQ(m.temp, 31.0f);
    EXPECT_NEAR(m.angles_rpy[2], 0.022725f, 1e-6f);
    EXPECT_NEAR(m.angles_quat[0], std::cos(0.022725 / 2), 1e-6);
    EXPECT_NEAR(m.angles_quat[3], std::sin(0.022725 / 2), 1e-6);
}

// With the gyro in use (heading_hold_gyro), a board without an IMU gives the
// firmware no sample: its monitor reports NOT_STARTED once startup_timeout_s
// (1 s) has passed, 221 passes of 4545 µs (1.004 s); a present IMU with
// fresh, varying samples is trusted after recover_count (10) of them.
TEST_F(Board, ImuAbsentMeansNoSampleForTheFirmwaresMonitor)
{
    fw_cfg.heading_hold_gyro = true;
    fw_cfg.imu_health = botlab_imu_health_default_config();
    fw_cfg.gyro_bias = botlab_gyro_bias_default_config();
    fw_cfg.gyrodometry = botlab_gyrodometry_default_config();
    init();
    in.imu_new_sample = true;  // no effect without the sensor
    in.gyro_rad_s[2] = 0.01f;
    for (int k = 0; k < 230; ++k) pass();
    EXPECT_EQ(out.firmware.imu_state, BOTLAB_IMU_NOT_STARTED);
    EXPECT_FALSE(out.firmware.imu_trusted);

    init();
    in.imu_present = true;
    for (int k = 0; k < 30; ++k) {
        in.gyro_rad_s[2] = 0.001f * float(k % 7);  // never frozen
        pass();
    }
    EXPECT_EQ(out.firmware.imu_state, BOTLAB_IMU_OK);
    EXPECT_TRUE(out.firmware.imu_trusted);
}

// --- timing -------------------------------------------------------------------------------------

// A jittered schedule: each ENCODERS frame's delta_time is exactly the µs
// since the previous one, and the firmware's measured dt the same in seconds.
TEST_F(Board, DeltaTimeIsMeasuredFromNowUs)
{
    link_up();
    pass();
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> jitter(3400, 5700);
    uint64_t last_us = now_us - kPassUs;  // the previous pass's
    for (int k = 0; k < 300; ++k) {
        const uint64_t step = uint64_t(jitter(rng));
        now_us = last_us + step;
        if (k % 100 == 0) send(timesync(int64_t(k)));
        in.now_us = now_us;
        size_t len = 0;
        botlab_mbot_board_pass(&board, &in, &out, tx, sizeof tx, &len);
        const std::vector<Frame> f = decode_all(tx, len);
        ASSERT_EQ(f.size(), 7u);
        botlab_mbot_encoders_t e{};
        ASSERT_EQ(botlab_mbot_encoders_unpack(f[0].payload.data(), f[0].payload.size(), &e), BOTLAB_OK);
        ASSERT_EQ(e.delta_time, int32_t(step)) << k;
        last_us = now_us;
    }
    // a timer that went backwards: dt 0 to the firmware, delta_time 0
    now_us = last_us - 10;
    in.now_us = now_us;
    size_t len = 0;
    botlab_mbot_board_pass(&board, &in, &out, tx, sizeof tx, &len);
    const std::vector<Frame> f = decode_all(tx, len);
    botlab_mbot_encoders_t e{};
    ASSERT_EQ(botlab_mbot_encoders_unpack(f[0].payload.data(), f[0].payload.size(), &e), BOTLAB_OK);
    EXPECT_EQ(e.delta_time, 0);
}

TEST_F(Board, TooSmallTxSkipsFramesAndSaysSo)
{
    link_up();
    in.now_us = now_us;
    size_t len = 0;
    uint8_t small[60];  // the ENCODERS frame (56) only
    EXPECT_EQ(botlab_mbot_board_pass(&board, &in, &out, small, sizeof small, &len), BOTLAB_ERR_RANGE);
    EXPECT_EQ(len, 56u);
    now_us += kPassUs;
    in.now_us = now_us;
    EXPECT_EQ(botlab_mbot_board_pass(&board, &in, &out, nullptr, 0, &len), BOTLAB_ERR_RANGE);
    EXPECT_EQ(len, 0u);
}

// --- the status topic ---------------------------------------------------------------------------

TEST_F(Board, StatusFrameEveryNPassesWithItsFields)
{
    board_cfg.status_every_passes = 5u;
    botlab_mbot_board_identity_t id{{1, 2, 3}, {0xDE, 0xAD, 0xBE, 0xEF, 0, 1, 2, 3}, true};
    init(nullptr, 0, &id);
    pass();  // pass 1, link down
    send(timesync(2000000));
    const uint64_t sync_us = now_us;
    send(pwm_cmd(0.1f, 0.1f));
    send(pwm_cmd(kNaN, 0.1f));
    botlab_mbot_board_note_pass(&board, 1200u, false);
    botlab_mbot_board_note_pass(&board, 5100u, true);
    botlab_mbot_board_note_pass(&board, 900u, false);
    std::vector<Frame> status;
    for (int k = 2; k <= 10; ++k) {
        const std::vector<Frame> f = pass();
        const bool due = k % 5 == 0;
        ASSERT_EQ(f.size(), due ? 8u : 7u) << k;
        if (due) {
            EXPECT_EQ(f[7].topic, 240);
            status.push_back(f[7]);
        }
    }
    ASSERT_EQ(status.size(), 2u);
    botlab_mbot_status_t s{};
    ASSERT_EQ(botlab_mbot_status_unpack(status[0].payload.data(), status[0].payload.size(), &s), BOTLAB_OK);
    EXPECT_EQ(s.utime, 2000000 + int64_t(3 * kPassUs));  // pass 5 is 3 passes after the sync
    (void)sync_us;
    EXPECT_EQ(s.version[0], 1);
    EXPECT_EQ(s.version[2], 3);
    EXPECT_EQ(s.commit[0], 0xDE);
    EXPECT_EQ(s.commit[7], 3);
    EXPECT_EQ(s.passes, 5u);
    EXPECT_EQ(s.overruns, 1u);
    EXPECT_EQ(s.max_pass_us, 5100u);
    EXPECT_EQ(s.decoder.frames_ok, 3u);
    EXPECT_EQ(s.refused, 1u);
    EXPECT_EQ(s.last_refused_topic, BOTLAB_MBOT_MOTOR_PWM_CMD);
    EXPECT_EQ(s.last_refusal, BOTLAB_MBOT_REFUSAL_NONFINITE);
    EXPECT_EQ(s.link_up, 1);
    EXPECT_EQ(s.stopped_by, BOTLAB_MBOT_STOP_NONE);
    EXPECT_EQ(s.drive_mode, BOTLAB_DRIVE_PWM);
    EXPECT_EQ(s.calibration_source, BOTLAB_MBOT_CALIBRATION_PROFILE);
    EXPECT_EQ(s.watchdog_reset, 1);
    EXPECT_EQ(s.battery_v, 12.198486328125f);
    ASSERT_EQ(botlab_mbot_status_unpack(status[1].payload.data(), status[1].payload.size(), &s), BOTLAB_OK);
    EXPECT_EQ(s.passes, 10u);
}

// --- the calibration topic ------------------------------------------------------------------------

TEST_F(Board, CalibrationAcceptedReinitsAndAsksToPersist)
{
    link_up();
    send(odometry_reset(0.5f, 0.25f, 0.0f));
    send(pwm_cmd(0.3f, 0.3f));
    pass();
    ASSERT_EQ(out.duty_left, 0.3f);
    EXPECT_FALSE(out.persist.pending);

    botlab_mbot_calibration_t cal = botlab_mbot_calibration_of(&fw_cfg);
    cal.left.forward = {1.25f, 0.125f};
    cal.right.reverse = {1.75f, -0.0625f};
    cal.right_kp = 2.5f;
    cal.left_motor_polarity = -1;
    send(calibration_frame(cal));
    EXPECT_EQ(board.calibrations_accepted, 1u);
    pass();
    EXPECT_EQ(out.duty_left, 0.0f);  // the motors stop: a fresh command needed
    EXPECT_EQ(out.stopped_by, BOTLAB_MBOT_STOP_NO_COMMAND);
    EXPECT_EQ(board.fw.cfg.drive.left_calibration.forward.slope, 1.25f);
    EXPECT_EQ(board.fw.cfg.drive.gains.right_wheel.kp, 2.5f);
    EXPECT_EQ(board.fw.cfg.left_motor_polarity, -1);
    EXPECT_EQ(board.fw.odometry.pose.x_m, 0.5f);  // the pose kept
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_BOTLAB_FRAM);
    ASSERT_TRUE(out.persist.pending);
    EXPECT_EQ(out.persist.address, 0x80);
    ASSERT_EQ(out.persist.bytes_len, 72u);
    botlab_mbot_calibration_t back{};
    ASSERT_EQ(botlab_mbot_botlab_block_parse(out.persist.bytes, out.persist.bytes_len, &back), BOTLAB_OK);
    EXPECT_EQ(back.left.forward.slope, 1.25f);
    EXPECT_EQ(back.left.forward.intercept, 0.125f);
    EXPECT_EQ(back.right.reverse.slope, 1.75f);
    EXPECT_EQ(back.right.reverse.intercept, -0.0625f);
    EXPECT_EQ(std::memcmp(&back, &cal, sizeof cal), 0);
    // a board booting on those bytes takes them
    Bytes fram(512, 0);
    std::copy(out.persist.bytes, out.persist.bytes + 72, fram.begin() + 0x80);
    botlab_mbot_board_persisted(&board, true);
    pass();
    EXPECT_FALSE(out.persist.pending);
    EXPECT_EQ(board.persist_failures, 0u);
    send(pwm_cmd(0.3f, 0.3f));  // now the left bridge is reversed
    pass();
    EXPECT_EQ(out.duty_left, 0.3f);
    EXPECT_EQ(board.fw.drive.command.duty_left, -0.3f);

    init(fram.data(), fram.size());
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_BOTLAB_FRAM);
    EXPECT_EQ(board.fw.cfg.drive.right_calibration.reverse.slope, 1.75f);
}

TEST_F(Board, CalibrationRefusedOnABadSlopeChangesNothing)
{
    link_up();
    send(pwm_cmd(0.3f, 0.3f));
    pass();
    for (float bad : {0.0f, -1.5f, kNaN, kInf}) {
        botlab_mbot_calibration_t cal = botlab_mbot_calibration_of(&fw_cfg);
        cal.right.forward.slope = bad;
        send(calibration_frame(cal));
        pass();
        EXPECT_EQ(out.duty_left, 0.3f);
        EXPECT_FALSE(out.persist.pending);
    }
    botlab_mbot_calibration_t cal = botlab_mbot_calibration_of(&fw_cfg);
    cal.left_encoder_polarity = 0;
    send(calibration_frame(cal));
    EXPECT_EQ(board.calibrations_refused, 5u);
    EXPECT_EQ(board.calibrations_accepted, 0u);
    EXPECT_EQ(board.refused[BOTLAB_MBOT_HANDLED_CALIBRATION], 5u);
    EXPECT_EQ(board.last_refusal, BOTLAB_MBOT_REFUSAL_CALIBRATION);
    EXPECT_EQ(board.fw.cfg.drive.right_calibration.forward.slope, fw_cfg.drive.right_calibration.forward.slope);
    EXPECT_EQ(board.calibration_source, BOTLAB_MBOT_CALIBRATION_PROFILE);
}

TEST_F(Board, PersistFailureIsCounted)
{
    botlab_mbot_calibration_t cal = botlab_mbot_calibration_of(&fw_cfg);
    send(calibration_frame(cal));
    pass();
    ASSERT_TRUE(out.persist.pending);
    botlab_mbot_board_persisted(&board, false);
    botlab_mbot_board_persisted(&board, false);  // nothing pending: not counted again
    EXPECT_EQ(board.persist_failures, 1u);
    pass();
    EXPECT_FALSE(out.persist.pending);
}

}  // namespace
