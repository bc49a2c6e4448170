// The board outside the simulator (sim_board.h): the plant driven by duties
// from elsewhere, and what the board's pins read.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "sim_fixture.h"

extern "C" {
#include "botlab/sim_board.h"
}

namespace {

struct Sim {
    botlab_sim_t s;
    explicit Sim(const botlab_sim_config_t &c) { EXPECT_EQ(botlab_sim_init(&s, &c), BOTLAB_OK); }
    void advance(double seconds)
    {
        // no log: a tick in the span reports the rows it could not keep (RANGE)
        const botlab_status_t st = botlab_sim_advance(&s, seconds, nullptr, 0, nullptr);
        ASSERT_TRUE(st == BOTLAB_OK || st == BOTLAB_ERR_RANGE) << st;
    }
    botlab_sim_board_pins_t pins() const
    {
        botlab_sim_board_pins_t p;
        botlab_sim_board_pins(&s, &p);
        return p;
    }
};

} // namespace

TEST(SimBoard, TheBoardsDutiesDriveThePlantAsTheCoresWould)
{
    // Second method: the core in PWM mode hands its duties to the plant at
    // its tick; both hold them from t = 0, so the plant runs the same.  The
    // board drives H-bridge duties: the core's output, the wheel's duty
    // through the firmware's motor polarity (the right one is -1).
    const double left = 0.5, right = -0.375; // exact in float, as the core's duties are
    Sim by_core(fixture_config()), by_board(fixture_config());
    const botlab_drive_command_t pwm = fixture_pwm(left, right);
    ASSERT_EQ(botlab_sim_command(&by_core.s, &pwm), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_set_board_duties(&by_board.s, left, -right), BOTLAB_OK);
    for (int i = 0; i < 100; ++i) { // 1 s in 10 ms calls, as a coupled board would step it
        by_core.advance(0.01);
        by_board.advance(0.01);
        ASSERT_EQ(by_board.pins().encoder_counts[0], by_core.pins().encoder_counts[0]) << i;
        ASSERT_EQ(by_board.pins().encoder_counts[1], by_core.pins().encoder_counts[1]) << i;
    }
    EXPECT_GT(by_board.pins().encoder_counts[0], 1000.0);
    EXPECT_EQ(by_core.s.out.duty_left, left);
    EXPECT_EQ(by_core.s.out.duty_right, -right);
}

TEST(SimBoard, SteadySpeedFollowsTheTrueLine)
{
    // duty = slope v + intercept at the nominal voltage, no load on the mat
    // but the body's inertia: after 10 tau the rim speed is the line's.
    Sim sim(fixture_config());
    const double duty = 0.6;
    ASSERT_EQ(botlab_sim_set_board_duties(&sim.s, duty, duty), BOTLAB_OK);
    sim.advance(1.5);
    const double c0 = sim.pins().encoder_counts[0];
    sim.advance(0.5);
    const double c1 = sim.pins().encoder_counts[0];
    const double counts_per_m = 20.0 * 78.0 / (2.0 * M_PI * 0.042);
    const double v = (c1 - c0) / counts_per_m / 0.5;
    EXPECT_NEAR(v, (duty - FIX_LF_INTERCEPT) / FIX_LF_SLOPE, 1e-3 * v);
    // the right motor is mirrored (polarity -1) and its encoder too: a positive
    // H-bridge duty turns it backwards, and its counter then counts up
    EXPECT_GT(sim.pins().encoder_counts[1], 1000.0);
    EXPECT_EQ(sim.pins().battery_v, 12.0);
}

TEST(SimBoard, TheCoreNoLongerDrives)
{
    Sim sim(fixture_config());
    const botlab_drive_command_t pwm = fixture_pwm(0.8, 0.8);
    ASSERT_EQ(botlab_sim_command(&sim.s, &pwm), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_set_board_duties(&sim.s, 0.0, 0.0), BOTLAB_OK);
    sim.advance(1.0);
    EXPECT_EQ(sim.pins().encoder_counts[0], 0.0);
    EXPECT_EQ(sim.pins().encoder_counts[1], 0.0);
}

TEST(SimBoard, PinsAreTheRawCounterBeforeItsFloor)
{
    botlab_sim_config_t c = fixture_config();
    c.left_encoder.initial_count = 0xFFFFFF00u; // wraps on the way
    Sim sim(c);
    ASSERT_EQ(botlab_sim_set_board_duties(&sim.s, 0.7, 0.7), BOTLAB_OK);
    for (int i = 0; i < 50; ++i) {
        sim.advance(0.013);
        const botlab_sim_board_pins_t p = sim.pins();
        const int32_t left = static_cast<int32_t>(botlab_sim_encoder_raw(&sim.s.encoder[0]) - c.left_encoder.initial_count);
        const int32_t right = static_cast<int32_t>(botlab_sim_encoder_raw(&sim.s.encoder[1]));
        EXPECT_EQ(std::floor(p.encoder_counts[0]), left) << i;
        // polarity -1: raw = -floor(x), the pins' floor(-x) = -ceil(x)
        EXPECT_LE(std::fabs(p.encoder_counts[1] - right), 1.0) << i;
    }
}

TEST(SimBoard, DutiesAreClampedAsAnHBridgeDoes)
{
    Sim full(fixture_config()), over(fixture_config());
    ASSERT_EQ(botlab_sim_set_board_duties(&full.s, 1.0, -1.0), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_set_board_duties(&over.s, 3.0, -7.5), BOTLAB_OK);
    full.advance(0.5);
    over.advance(0.5);
    EXPECT_EQ(over.pins().encoder_counts[0], full.pins().encoder_counts[0]);
    EXPECT_EQ(over.pins().encoder_counts[1], full.pins().encoder_counts[1]);
}

TEST(SimBoard, NonFiniteDutiesChangeNothing)
{
    Sim sim(fixture_config());
    const botlab_drive_command_t pwm = fixture_pwm(0.5, 0.5);
    ASSERT_EQ(botlab_sim_command(&sim.s, &pwm), BOTLAB_OK);
    EXPECT_EQ(botlab_sim_set_board_duties(&sim.s, NAN, 0.2), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_sim_set_board_duties(&sim.s, 0.2, INFINITY), BOTLAB_ERR_NONFINITE);
    EXPECT_EQ(botlab_sim_set_board_duties(nullptr, 0.2, 0.2), BOTLAB_ERR_NULL);
    sim.advance(0.5); // the core still drives: its 0.5
    EXPECT_FALSE(sim.s.board_outside);
    EXPECT_GT(sim.pins().encoder_counts[0], 500.0);
}

TEST(SimBoard, ResetHandsTheWheelsBackToTheCore)
{
    Sim sim(fixture_config());
    ASSERT_EQ(botlab_sim_set_board_duties(&sim.s, 0.0, 0.0), BOTLAB_OK);
    botlab_sim_reset(&sim.s);
    const botlab_drive_command_t pwm = fixture_pwm(0.5, 0.5);
    ASSERT_EQ(botlab_sim_command(&sim.s, &pwm), BOTLAB_OK);
    sim.advance(0.5);
    EXPECT_GT(sim.pins().encoder_counts[0], 500.0);
}
