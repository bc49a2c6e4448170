#include "botlab/sim_imu.h"

#include <math.h>
#include <stddef.h>

BOTLAB_DEFINE_DEFAULT(botlab_sim_imu_config_t, sim_imu, BOTLAB_SIM_IMU_CONFIG_FIELDS)

botlab_status_t botlab_sim_imu_validate(const botlab_sim_imu_config_t *cfg, botlab_field_path_t *where)
{
    if (cfg == NULL) {
        return botlab_field_path_set(where, BOTLAB_ERR_NULL, "cfg");
    }
    BOTLAB_CHECK_FIELDS(BOTLAB_SIM_IMU_CONFIG_FIELDS);
    return botlab_field_path_set(where, BOTLAB_OK, NULL);
}

botlab_status_t botlab_sim_imu_init(botlab_sim_imu_t *imu, const botlab_sim_imu_config_t *cfg, uint64_t seed)
{
    botlab_status_t st;
    if (imu == NULL || cfg == NULL) {
        return BOTLAB_ERR_NULL;
    }
    st = botlab_sim_imu_validate(cfg, NULL);
    if (st != BOTLAB_OK) {
        return st;
    }
    imu->cfg = *cfg;
    imu->seed = seed;
    imu->period_s = 1.0 / cfg->sample_rate_hz;
    imu->noise_std = cfg->noise_density_rad_s_sqrt_hz * sqrt(cfg->sample_rate_hz);
    imu->drift_std = cfg->bias_drift_rad_s_sqrt_s * sqrt(imu->period_s);
    botlab_sim_imu_reset(imu, 0.0, 0.0);
    return BOTLAB_OK;
}

void botlab_sim_imu_reset(botlab_sim_imu_t *imu, double t_s, double heading_rad)
{
    botlab_sim_rng_seed(&imu->noise_rng, imu->seed, BOTLAB_SIM_STREAM_GYRO_NOISE);
    botlab_sim_rng_seed(&imu->bias_rng, imu->seed, BOTLAB_SIM_STREAM_GYRO_BIAS);
    imu->last_sample_s = t_s;
    imu->next_sample_s = t_s + imu->period_s;
    imu->last_heading_rad = heading_rad;
    imu->bias = imu->cfg.bias_rad_s;
    imu->fault = BOTLAB_SIM_IMU_OK;
    imu->pending.gyro_z_rad_s = 0.0;
    imu->pending.new_samples = 0;
    imu->pending.valid = false;
    imu->pending.delta_heading_rad = 0.0;
    imu->sample_count = 0;
}

botlab_status_t botlab_sim_imu_set_fault(botlab_sim_imu_t *imu, int32_t fault)
{
    if (fault < 0 || fault >= BOTLAB_SIM_IMU_FAULT_COUNT) {
        return BOTLAB_ERR_MODE;
    }
    imu->fault = fault;
    if (fault == BOTLAB_SIM_IMU_NEVER_STARTS) {
        imu->pending.gyro_z_rad_s = 0.0;
        imu->pending.valid = false;
    }
    return BOTLAB_OK;
}

double botlab_sim_imu_next_sample_s(const botlab_sim_imu_t *imu)
{
    return imu->next_sample_s;
}

static double quantise(const botlab_sim_imu_config_t *cfg, double raw)
{
    double value = raw;
    if (cfg->resolution_rad_s > 0.0) {
        value = cfg->resolution_rad_s * nearbyint(raw / cfg->resolution_rad_s);
    }
    if (cfg->range_rad_s > 0.0) {
        value = fmin(cfg->range_rad_s, fmax(-cfg->range_rad_s, value));
    }
    return value;
}

static void deliver(botlab_sim_imu_t *imu, double value)
{
    imu->pending.gyro_z_rad_s = value;
    imu->pending.valid = true;
    imu->pending.new_samples += 1;
    imu->pending.delta_heading_rad += value * imu->period_s;
}

void botlab_sim_imu_sample(botlab_sim_imu_t *imu, double t_s, double heading_rad)
{
    const double elapsed = t_s - imu->last_sample_s;
    const double rate = elapsed > 0.0 ? (heading_rad - imu->last_heading_rad) / elapsed : 0.0;
    double raw = rate + imu->bias;
    if (imu->noise_std > 0.0) {
        raw += imu->noise_std * botlab_sim_rng_gaussian(&imu->noise_rng);
    }
    if (imu->drift_std > 0.0) {
        imu->bias += imu->drift_std * botlab_sim_rng_gaussian(&imu->bias_rng);
    }
    imu->last_sample_s = t_s;
    imu->last_heading_rad = heading_rad;
    imu->next_sample_s += imu->period_s;
    imu->sample_count += 1;

    switch (imu->fault) {
    case BOTLAB_SIM_IMU_OK:
        deliver(imu, quantise(&imu->cfg, raw));
        break;
    case BOTLAB_SIM_IMU_FREEZE:
        deliver(imu, imu->pending.gyro_z_rad_s);
        break;
    case BOTLAB_SIM_IMU_ZERO:
        deliver(imu, 0.0);
        break;
    default: /* NEVER_STARTS, STOP: nothing arrives */
        break;
    }
}

botlab_sim_imu_reading_t botlab_sim_imu_read(botlab_sim_imu_t *imu)
{
    botlab_sim_imu_reading_t reading = imu->pending;
    imu->pending.new_samples = 0;
    imu->pending.delta_heading_rad = 0.0;
    return reading;
}

const char *botlab_sim_imu_fault_name(int32_t fault)
{
    switch (fault) {
    case BOTLAB_SIM_IMU_OK: return "ok";
    case BOTLAB_SIM_IMU_NEVER_STARTS: return "never_starts";
    case BOTLAB_SIM_IMU_FREEZE: return "freeze";
    case BOTLAB_SIM_IMU_STOP: return "stop";
    case BOTLAB_SIM_IMU_ZERO: return "zero";
    default: return "unknown";
    }
}
