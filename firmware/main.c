/* botlab's bare-metal bring-up image for the RP2040: the control loop that
 * the board runs, on synthetic encoder counts instead of the PIO counters.
 *
 * It initialises a botlab_firmware_t with the config generated from a robot
 * profile and, optionally, a calibration (botlab_config.h, written by
 * `python -m botlab.robot.firmware_config`, which firmware/Makefile runs:
 * `make firmware ROBOT=NAME|PATH [CALIBRATION=FILE]`, default mbot-105), then
 * runs BOTLAB_FW_TICKS control ticks in FRAME_ADVANCED mode against a crude
 * wheel model, and returns.  No number of the robot is written here: the
 * period, the geometry, the polarities and the calibration lines of the
 * wheel model are the config's.  There are no peripherals: no timer paces
 * the loop, no PWM takes the duties, no UART brings the commands.
 * bench/bench_firmware.py runs this image on an emulated Cortex-M0 and
 * counts the instructions of every botlab_firmware_step call; the globals
 * below are what it reads back, and tests/test_firmware_build.py reads
 * botlab_fw_config out of the image and compares it with the profile's.
 */
#include <stdint.h>

#include "botlab/drive.h"
#include "botlab/firmware.h"
#include "botlab/wheel_calibration.h"
#include "botlab_config.h"

#define BOTLAB_FW_TICKS 300u
/* Upstream commands arrive every 10 ticks (5 Hz), well inside the 1 s
 * command timeout, as a planner on the Pi would send them. */
#define BOTLAB_FW_COMMAND_EVERY 10u

/* The image's config, in flash: the profile's (and calibration's), field by
 * field (botlab_config.h). */
const botlab_firmware_config_t botlab_fw_config = BOTLAB_FW_CONFIG_INIT;

/* What the emulator reads back after the run. */
botlab_firmware_t botlab_fw_state;
botlab_pose_t botlab_fw_final_pose;
volatile uint32_t botlab_fw_init_status = 0xFFFFFFFFu;
volatile uint32_t botlab_fw_ticks_done;
volatile uint32_t botlab_fw_step_errors;

/* One wheel of the synthetic plant: a first-order lag towards the speed the
 * calibration line predicts for the applied duty, 5 % slower than the line
 * (a model error the PIDs have to take up), integrated into encoder counts. */
typedef struct {
    botlab_wheel_calibration_t line;
    float speed_m_s;      /* true rim speed, forward positive */
    float position_counts;/* counts since start, forward positive */
    int8_t encoder_polarity, motor_polarity;
    uint32_t raw_start;   /* counter value at start: near 2^32, so it wraps */
} fw_wheel_t;

#define FW_PLANT_GAIN 0.95f   /* true speed / calibrated speed */
#define FW_PLANT_ALPHA 0.18f  /* dt / tau, tau ~ 0.11 s */

/* Counts per metre of rim travel, from the config's geometry (encoder.h:
 * encoder_resolution * gear_ratio counts per revolution of 2 pi r). */
static float fw_counts_per_m(const botlab_firmware_config_t *cfg)
{
    return (float)cfg->encoder_resolution * cfg->gear_ratio / (2.0f * BOTLAB_PI_F * cfg->wheel_radius_m);
}

static void fw_wheel_step(fw_wheel_t *w, float duty_to_bridge, float dt_s, float counts_per_m)
{
    /* Undo the motor polarity: the bridge sees the wire-level duty. */
    const float duty_forward = (float)w->motor_polarity * duty_to_bridge;
    const float target = FW_PLANT_GAIN * botlab_wheel_calibration_speed(&w->line, duty_forward);
    w->speed_m_s += FW_PLANT_ALPHA * (target - w->speed_m_s);
    w->position_counts += w->speed_m_s * dt_s * counts_per_m;
}

static uint32_t fw_wheel_raw(const fw_wheel_t *w)
{
    const int32_t counts = (int32_t)w->position_counts; /* truncation: a count is whole */
    return w->raw_start + (uint32_t)((int32_t)w->encoder_polarity * counts);
}

/* A wheel wired as the config believes, starting at raw_start, its speed
 * following the calibration line the firmware holds. */
static fw_wheel_t fw_wheel(const botlab_wheel_calibration_config_t *line, int8_t encoder_polarity,
                           int8_t motor_polarity, uint32_t raw_start)
{
    fw_wheel_t w = {.speed_m_s = 0.0f, .position_counts = 0.0f, .encoder_polarity = encoder_polarity,
                    .motor_polarity = motor_polarity, .raw_start = raw_start};
    (void)botlab_wheel_calibration_init(&w.line, line);
    return w;
}

/* Forward, an arc, reverse, stop: every branch of FRAME_ADVANCED's
 * shaping and both calibration directions get exercised. */
static botlab_drive_command_t fw_command_at(uint32_t tick)
{
    botlab_drive_command_t cmd = {.mode = BOTLAB_DRIVE_FRAME_ADVANCED, .kind = BOTLAB_SETPOINT_BODY};
    if (tick < 100u) {
        cmd.vx_m_s = 0.3f;
    } else if (tick < 200u) {
        cmd.vx_m_s = 0.2f;
        cmd.wz_rad_s = 1.0f;
    } else if (tick < 250u) {
        cmd.vx_m_s = -0.2f;
    }
    return cmd;
}

int main(void)
{
    /* Measured periods jitter around the nominal period, as a timer read
     * in a busy main loop would. */
    static const float jitter_s[3] = {0.0f, 0.0001f, -0.0001f};
    const botlab_firmware_config_t *cfg = &botlab_fw_config;
    const float counts_per_m = fw_counts_per_m(cfg);
    /* Raw counters near 2^32 and near 0, so both wrap during the run. */
    fw_wheel_t left = fw_wheel(&cfg->drive.left_calibration, cfg->left_encoder.polarity,
                               cfg->left_motor_polarity, 0xFFFFFF00u);
    fw_wheel_t right = fw_wheel(&cfg->drive.right_calibration, cfg->right_encoder.polarity,
                                cfg->right_motor_polarity, 0x00000080u);
    botlab_firmware_output_t out = {0};

    botlab_fw_init_status = (uint32_t)botlab_firmware_init(&botlab_fw_state, cfg);
    if (botlab_fw_init_status != (uint32_t)BOTLAB_OK) {
        return 1;
    }
    for (uint32_t tick = 0u; tick < BOTLAB_FW_TICKS; ++tick) {
        const float dt_s = cfg->dt_s + jitter_s[tick % 3u];
        botlab_firmware_input_t in;
        if (tick % BOTLAB_FW_COMMAND_EVERY == 0u) {
            const botlab_drive_command_t cmd = fw_command_at(tick);
            if (botlab_firmware_command(&botlab_fw_state, &cmd) != BOTLAB_OK) {
                ++botlab_fw_step_errors;
            }
        }
        in.left_count = fw_wheel_raw(&left);
        in.right_count = fw_wheel_raw(&right);
        in.measured_dt_s = dt_s;
        in.gyro_new_sample = false; /* no IMU here: a gyrodometry profile sees a silent gyro */
        in.gyro_z_rad_s = 0.0f;
        if (botlab_firmware_step(&botlab_fw_state, &in, &out) != BOTLAB_OK) {
            ++botlab_fw_step_errors;
        }
        fw_wheel_step(&left, out.duty_left, dt_s, counts_per_m);
        fw_wheel_step(&right, out.duty_right, dt_s, counts_per_m);
        botlab_fw_ticks_done = tick + 1u;
    }
    botlab_fw_final_pose = out.pose;
    return 0;
}
