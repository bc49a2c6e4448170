/* The IMU's z gyro, as the board receives it.
 *
 * Samples come at sample_rate_hz (period T = 1 / rate).  Sample k is the
 * true yaw rate averaged over its period (what an integrating MEMS gyro
 * with its anti-alias filter delivers) plus bias and noise:
 *     raw_k  = (theta(t_k) - theta(t_{k-1})) / (t_k - t_{k-1}) + b_k + sigma_w n_k
 *     b_k+1  = b_k + sigma_b m_k,       b_0 = bias_rad_s
 *     sigma_w = noise_density_rad_s_sqrt_hz * sqrt(rate)    (white noise of that
 *               density averaged over T has this standard deviation)
 *     sigma_b = bias_drift_rad_s_sqrt_s * sqrt(T)          (bias random walk: its
 *               std after t seconds is bias_drift * sqrt(t))
 *     value  = clamp(resolution * round(raw / resolution), -range, range)
 * n_k and m_k are N(0, 1) from two seeded streams of their own.
 *
 * Faults (the report's ("Botlab: Motion and Odometry") IMU trouble), set at a time, change only what is
 * delivered (the sensor model keeps running, so a fault never shifts the
 * noise of later samples):
 *   OK            samples delivered as above;
 *   NEVER_STARTS  no sample is delivered, and there is no value (reads 0,
 *                 valid 0): the IMU that did not turn on with the robot;
 *   FREEZE        samples keep arriving but repeat the last delivered value;
 *   STOP          samples stop arriving; the last value stays readable;
 *   ZERO          samples arrive and read exactly 0.
 */
#ifndef BOTLAB_SIM_IMU_H
#define BOTLAB_SIM_IMU_H

#include <stdbool.h>
#include <stdint.h>
#include "botlab/params.h"
#include "botlab/status.h"
#include "botlab/sim_rng.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BOTLAB_SIM_IMU_FAULT_VALUES(V) \
    V(BOTLAB_SIM_IMU_, OK, 0, "samples delivered") \
    V(BOTLAB_SIM_IMU_, NEVER_STARTS, 1, "no sample, no value: the IMU did not turn on") \
    V(BOTLAB_SIM_IMU_, FREEZE, 2, "samples arrive but repeat the last delivered value") \
    V(BOTLAB_SIM_IMU_, STOP, 3, "samples stop arriving; the last value stays readable") \
    V(BOTLAB_SIM_IMU_, ZERO, 4, "samples arrive and read exactly 0")

typedef enum {
    BOTLAB_SIM_IMU_FAULT_VALUES(BOTLAB_DECLARE_ENUM_VALUE)
    BOTLAB_SIM_IMU_FAULT_COUNT
} botlab_sim_imu_fault_t;

#define BOTLAB_SIM_IMU_CONFIG_FIELDS(F, E, S) \
    F(double, sample_rate_hz, 100.0, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_ABOVE, BOTLAB_ERR_PERIOD, "Hz", \
      "gyro sample rate") \
    F(double, noise_density_rad_s_sqrt_hz, 1.2e-4, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, \
      "rad/s/sqrt(Hz)", "white-noise density of the rate") \
    F(double, bias_rad_s, 0.002, 0.0, 0.0, BOTLAB_BOUNDS_FINITE, BOTLAB_ERR_RANGE, "rad/s", \
      "bias at start") \
    F(double, bias_drift_rad_s_sqrt_s, 5e-5, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, \
      "rad/s/sqrt(s)", "bias random walk: its std after t seconds is drift sqrt(t)") \
    F(double, resolution_rad_s, 1.0653e-3, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "rad/s", \
      "quantisation step (LSB); 0 = none") \
    F(double, range_rad_s, 34.9, 0.0, BOTLAB_INF_D, BOTLAB_BOUNDS_CLOSED, BOTLAB_ERR_RANGE, "rad/s", \
      "full scale; 0 = unlimited")

typedef struct {
    BOTLAB_DECLARE_FIELDS(BOTLAB_SIM_IMU_CONFIG_FIELDS)
} botlab_sim_imu_config_t;

/* What a control tick reads. */
typedef struct {
    double gyro_z_rad_s;   /* latest delivered value (0 before the first) */
    uint32_t new_samples;  /* delivered since the previous read */
    bool valid;            /* a value has been delivered */
    double delta_heading_rad; /* sum of value * T of the samples delivered since the previous read */
} botlab_sim_imu_reading_t;

typedef struct {
    botlab_sim_imu_config_t cfg;
    uint64_t seed;
    botlab_sim_rng_t noise_rng, bias_rng;
    double period_s, noise_std, drift_std;
    double next_sample_s, last_sample_s, last_heading_rad;
    double bias;
    int32_t fault;
    botlab_sim_imu_reading_t pending;
    uint64_t sample_count; /* sensor samples produced (delivered or not) */
} botlab_sim_imu_t;

botlab_sim_imu_config_t botlab_sim_imu_default_config(void);
botlab_status_t botlab_sim_imu_validate(const botlab_sim_imu_config_t *cfg, botlab_field_path_t *where);
botlab_status_t botlab_sim_imu_init(botlab_sim_imu_t *imu, const botlab_sim_imu_config_t *cfg, uint64_t seed);
/* Restarts the sensor at t_s with the body's heading (noise streams too). */
void botlab_sim_imu_reset(botlab_sim_imu_t *imu, double t_s, double heading_rad);
botlab_status_t botlab_sim_imu_set_fault(botlab_sim_imu_t *imu, int32_t fault);
/* Time of the next sample. */
double botlab_sim_imu_next_sample_s(const botlab_sim_imu_t *imu);
/* Produces the sample due at t_s (>= next_sample_s) from the unwrapped heading. */
void botlab_sim_imu_sample(botlab_sim_imu_t *imu, double t_s, double heading_rad);
/* Returns what arrived since the last read and clears the new-sample count. */
botlab_sim_imu_reading_t botlab_sim_imu_read(botlab_sim_imu_t *imu);
const char *botlab_sim_imu_fault_name(int32_t fault);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_IMU_H */
