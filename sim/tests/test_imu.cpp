#include <gtest/gtest.h>

#include "botlab_test.hpp"

#include <cmath>
#include <vector>

extern "C" {
#include "botlab/sim_imu.h"
}

namespace {

botlab_sim_imu_config_t quiet(double rate_hz = 100.0)
{
    return botlab_sim_imu_config_t{rate_hz, 0.0, 0.0, 0.0, 0.0, 0.0};
}

// Samples a body turning at omega for n periods; returns the delivered values.
std::vector<double> sample(botlab_sim_imu_t &imu, double omega, int n, double t0 = 0.0)
{
    std::vector<double> values;
    const double period = imu.period_s;
    for (int k = 1; k <= n; ++k) {
        const double t = t0 + k * period;
        botlab_sim_imu_sample(&imu, t, omega * t);
        const auto r = botlab_sim_imu_read(&imu);
        if (r.new_samples > 0) values.push_back(r.gyro_z_rad_s);
    }
    return values;
}

} // namespace

TEST(SimImu, QuietGyroReadsTheTrueRatePlusBias)
{
    botlab_sim_imu_t imu;
    auto c = quiet();
    c.bias_rad_s = 0.01;
    ASSERT_EQ(botlab_sim_imu_init(&imu, &c, 1), BOTLAB_OK);
    for (double v : sample(imu, 0.5, 50)) EXPECT_NEAR(v, 0.51, 1e-12);
}

TEST(SimImu, WhiteNoiseHasTheDensitysStandardDeviation)
{
    // sigma = ND sqrt(rate) = 0.002 * sqrt(200) = 0.02828 rad/s; 20000 samples:
    // std estimate's relative std 1/sqrt(2n) = 0.5 %; mean's std sigma/sqrt(n) = 2e-4.
    botlab_sim_imu_t imu;
    auto c = quiet(200.0);
    c.noise_density_rad_s_sqrt_hz = 0.002;
    c.bias_rad_s = -0.003;
    ASSERT_EQ(botlab_sim_imu_init(&imu, &c, 5), BOTLAB_OK);
    const auto v = sample(imu, 0.0, 20000);
    double sum = 0.0, sum2 = 0.0, lag = 0.0;
    for (size_t i = 0; i < v.size(); ++i) {
        sum += v[i];
        sum2 += v[i] * v[i];
        if (i > 0) lag += (v[i] + 0.003) * (v[i - 1] + 0.003);
    }
    const double n = static_cast<double>(v.size());
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    const double sigma = 0.002 * std::sqrt(200.0);
    EXPECT_NEAR(sd, sigma, 0.03 * sigma);
    EXPECT_NEAR(mean, -0.003, 5 * sigma / std::sqrt(n));
    // White: lag-1 correlation ~ 0 (std 1/sqrt(n) = 0.007).
    EXPECT_NEAR(lag / (n - 1) / (sigma * sigma), 0.0, 0.04);
}

TEST(SimImu, QuantisationAndRange)
{
    botlab_sim_imu_t imu;
    auto c = quiet();
    c.resolution_rad_s = 0.001;
    c.range_rad_s = 0.5;
    ASSERT_EQ(botlab_sim_imu_init(&imu, &c, 1), BOTLAB_OK);
    // 0.12345 rad/s -> nearest multiple of 0.001: 0.123
    for (double v : sample(imu, 0.12345, 5)) EXPECT_NEAR(v, 0.123, 1e-12);
    botlab_sim_imu_reset(&imu, 0.0, 0.0);
    for (double v : sample(imu, 3.0, 5)) EXPECT_DOUBLE_EQ(v, 0.5);
}

TEST(SimImu, BiasDriftIsARandomWalk)
{
    // After t = 100 s the bias has moved by N(0, drift^2 t); over 400 seeds
    // the variance of the move estimates drift^2 t = (1e-3)^2 * 100 = 1e-4
    // with a relative std of sqrt(2/400) = 7 %.
    const double drift = 1e-3, t_end = 100.0;
    double sum2 = 0.0;
    const int seeds = 400;
    for (int s = 0; s < seeds; ++s) {
        botlab_sim_imu_t imu;
        auto c = quiet(100.0);
        c.bias_drift_rad_s_sqrt_s = drift;
        ASSERT_EQ(botlab_sim_imu_init(&imu, &c, 1000 + s), BOTLAB_OK);
        for (int k = 1; k <= static_cast<int>(t_end * 100.0); ++k) {
            botlab_sim_imu_sample(&imu, k * 0.01, 0.0);
        }
        sum2 += imu.bias * imu.bias;
    }
    EXPECT_NEAR(sum2 / seeds, drift * drift * t_end, 0.25 * drift * drift * t_end);
}

TEST(SimImu, FreezeRepeatsTheLastValue)
{
    botlab_sim_imu_t imu;
    auto c = quiet();
    c.noise_density_rad_s_sqrt_hz = 0.01;
    ASSERT_EQ(botlab_sim_imu_init(&imu, &c, 3), BOTLAB_OK);
    const auto before = sample(imu, 0.2, 10);
    ASSERT_EQ(botlab_sim_imu_set_fault(&imu, BOTLAB_SIM_IMU_FREEZE), BOTLAB_OK);
    const auto after = sample(imu, 0.2, 20, 0.1);
    ASSERT_EQ(after.size(), 20u);  // samples keep arriving...
    for (double v : after) EXPECT_EQ(v, before.back());  // ...bit for bit the same
}

TEST(SimImu, StopNeverStartsAndZero)
{
    botlab_sim_imu_t imu;
    auto c = quiet();
    c.bias_rad_s = 0.05;
    ASSERT_EQ(botlab_sim_imu_init(&imu, &c, 3), BOTLAB_OK);
    sample(imu, 0.0, 3);
    ASSERT_EQ(botlab_sim_imu_set_fault(&imu, BOTLAB_SIM_IMU_STOP), BOTLAB_OK);
    EXPECT_TRUE(sample(imu, 0.0, 10, 0.03).empty());
    auto r = botlab_sim_imu_read(&imu);
    EXPECT_TRUE(r.valid);                       // the stale value stays readable
    EXPECT_NEAR(r.gyro_z_rad_s, 0.05, 1e-12);

    ASSERT_EQ(botlab_sim_imu_set_fault(&imu, BOTLAB_SIM_IMU_ZERO), BOTLAB_OK);
    const auto zeros = sample(imu, 0.3, 10, 0.13);
    ASSERT_EQ(zeros.size(), 10u);
    for (double v : zeros) EXPECT_EQ(v, 0.0);

    ASSERT_EQ(botlab_sim_imu_set_fault(&imu, BOTLAB_SIM_IMU_NEVER_STARTS), BOTLAB_OK);
    EXPECT_TRUE(sample(imu, 0.3, 10, 0.23).empty());
    r = botlab_sim_imu_read(&imu);
    EXPECT_FALSE(r.valid);
    EXPECT_EQ(r.gyro_z_rad_s, 0.0);

    ASSERT_EQ(botlab_sim_imu_set_fault(&imu, BOTLAB_SIM_IMU_OK), BOTLAB_OK);
    const auto back = sample(imu, 0.3, 3, 0.33);
    ASSERT_EQ(back.size(), 3u);
    EXPECT_NEAR(back.back(), 0.35, 1e-12);
    EXPECT_EQ(botlab_sim_imu_set_fault(&imu, BOTLAB_SIM_IMU_FAULT_COUNT), BOTLAB_ERR_MODE);
    EXPECT_EQ(botlab_sim_imu_set_fault(&imu, -1), BOTLAB_ERR_MODE);
}

TEST(SimImu, AFaultDoesNotShiftLaterNoise)
{
    auto c = quiet();
    c.noise_density_rad_s_sqrt_hz = 0.01;
    botlab_sim_imu_t a, b;
    ASSERT_EQ(botlab_sim_imu_init(&a, &c, 9), BOTLAB_OK);
    ASSERT_EQ(botlab_sim_imu_init(&b, &c, 9), BOTLAB_OK);
    sample(a, 0.0, 10);
    sample(b, 0.0, 10);
    botlab_sim_imu_set_fault(&b, BOTLAB_SIM_IMU_STOP);
    sample(a, 0.0, 10, 0.1);
    sample(b, 0.0, 10, 0.1);
    botlab_sim_imu_set_fault(&b, BOTLAB_SIM_IMU_OK);
    EXPECT_EQ(sample(a, 0.0, 10, 0.2), sample(b, 0.0, 10, 0.2));
}

TEST(SimImu, DeltaHeadingSumsTheDeliveredSamples)
{
    botlab_sim_imu_t imu;
    auto c = quiet(100.0);
    ASSERT_EQ(botlab_sim_imu_init(&imu, &c, 1), BOTLAB_OK);
    for (int k = 1; k <= 4; ++k) botlab_sim_imu_sample(&imu, k * 0.01, 0.7 * k * 0.01);
    const auto r = botlab_sim_imu_read(&imu);
    EXPECT_EQ(r.new_samples, 4u);
    // 4 samples of 0.7 rad/s * 0.01 s
    EXPECT_NEAR(r.delta_heading_rad, 0.028, 1e-12);
    EXPECT_EQ(botlab_sim_imu_read(&imu).new_samples, 0u);
}

TEST(SimImu, Validates)
{
    botlab_field_path_t field{};
    auto c = quiet();
    EXPECT_EQ(botlab_sim_imu_validate(&c, &field), BOTLAB_OK);
    c = quiet(0.0);
    EXPECT_EQ(botlab_sim_imu_validate(&c, &field), BOTLAB_ERR_PERIOD); EXPECT_STREQ(field.path, "sample_rate_hz");
    c = quiet(); c.noise_density_rad_s_sqrt_hz = -1;
    EXPECT_EQ(botlab_sim_imu_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "noise_density_rad_s_sqrt_hz");
    c = quiet(); c.bias_drift_rad_s_sqrt_s = -1;
    EXPECT_EQ(botlab_sim_imu_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "bias_drift_rad_s_sqrt_s");
    c = quiet(); c.resolution_rad_s = -1;
    EXPECT_EQ(botlab_sim_imu_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "resolution_rad_s");
    c = quiet(); c.range_rad_s = -1;
    EXPECT_EQ(botlab_sim_imu_validate(&c, &field), BOTLAB_ERR_RANGE); EXPECT_STREQ(field.path, "range_rad_s");
    c = quiet(); c.bias_rad_s = NAN;
    EXPECT_EQ(botlab_sim_imu_validate(&c, &field), BOTLAB_ERR_NONFINITE); EXPECT_STREQ(field.path, "bias_rad_s");
    EXPECT_EQ(botlab_sim_imu_validate(nullptr, &field), BOTLAB_ERR_NULL);
    EXPECT_STREQ(botlab_sim_imu_fault_name(BOTLAB_SIM_IMU_FREEZE), "freeze");
    EXPECT_STREQ(botlab_sim_imu_fault_name(99), "unknown");
}
