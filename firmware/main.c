/* botlab's bare-metal bring-up image for the RP2040: the control loop that
 * the board runs, on synthetic encoder counts instead of the PIO counters.
 *
 * It initialises a botlab_firmware_t like MBot #105 (the report's robot:
 * 50 Hz, wheel radius 0.042 m, base 0.15 m, 20 x 78 counts per wheel
 * revolution, the report's calibration lines, eqs. 5-8, and the
 * FRAME_ADVANCED gains of table 4), then runs BOTLAB_FW_TICKS control ticks
 * in FRAME_ADVANCED mode against a crude wheel model, and returns.  There
 * are no peripherals: no timer paces the loop, no PWM takes the duties, no
 * UART brings the commands.  bench/bench_firmware.py runs this image on an
 * emulated Cortex-M0 and counts the instructions of every
 * botlab_firmware_step call; the globals below are what it reads back.
 *
 * The numbers mirror src/botlab/robots/mbot-105.toml (geometry, polarities,
 * timeout, integrator) but with the report's measured lines as the
 * firmware's calibration: this image has no profile loader, and it is a
 * measurement fixture, not a second source of the robot's parameters.
 */
#include <stdint.h>

#include "botlab/drive.h"
#include "botlab/firmware.h"
#include "botlab/wheel_calibration.h"

#define BOTLAB_FW_TICKS 300u
#define BOTLAB_FW_DT_S 0.02f
/* Upstream commands arrive every 10 ticks (5 Hz), well inside the 1 s
 * command timeout, as a planner on the Pi would send them. */
#define BOTLAB_FW_COMMAND_EVERY 10u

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
/* counts per metre of rim travel: 20 * 78 / (2 pi 0.042 m) */
#define FW_COUNTS_PER_M (1560.0f / (2.0f * 3.14159265f * 0.042f))

static void fw_wheel_step(fw_wheel_t *w, float duty_to_bridge, float dt_s)
{
    /* Undo the motor polarity: the bridge sees the wire-level duty. */
    const float duty_forward = (float)w->motor_polarity * duty_to_bridge;
    const float target = FW_PLANT_GAIN * botlab_wheel_calibration_speed(&w->line, duty_forward);
    w->speed_m_s += FW_PLANT_ALPHA * (target - w->speed_m_s);
    w->position_counts += w->speed_m_s * dt_s * FW_COUNTS_PER_M;
}

static uint32_t fw_wheel_raw(const fw_wheel_t *w)
{
    const int32_t counts = (int32_t)w->position_counts; /* truncation: a count is whole */
    return w->raw_start + (uint32_t)((int32_t)w->encoder_polarity * counts);
}

static botlab_firmware_config_t fw_config(void)
{
    /* The defaults of the field tables, then MBot #105: the period and the
     * geometry are set once, on the firmware, which hands them down. */
    botlab_firmware_config_t cfg = botlab_firmware_default_config();
    cfg.dt_s = BOTLAB_FW_DT_S;
    cfg.wheel_base_m = 0.15f;
    cfg.wheel_radius_m = 0.042f;
    cfg.gear_ratio = 78.0f;
    cfg.encoder_resolution = 20;
    cfg.left_encoder.polarity = 1;
    cfg.right_encoder.polarity = -1;
    cfg.left_motor_polarity = 1;
    cfg.right_motor_polarity = -1;
    cfg.odometry.integrator = BOTLAB_ODOMETRY_MIDPOINT;
    /* Report eqs. 5-8, MBot #105 on the rubber mat. */
    cfg.drive.left_calibration.forward = (botlab_calibration_line_t){1.449f, 0.0922f};
    cfg.drive.left_calibration.reverse = (botlab_calibration_line_t){1.5149f, -0.0924f};
    cfg.drive.right_calibration.forward = (botlab_calibration_line_t){1.5339f, 0.1102f};
    cfg.drive.right_calibration.reverse = (botlab_calibration_line_t){1.5583f, -0.0975f};
    cfg.drive.wheel_feedforward = true;
    cfg.drive.command_timeout_s = 1.0f;
    cfg.drive.gains = botlab_drive_preset_gains(BOTLAB_GAINS_FRAME_ADVANCED);
    return cfg;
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
    /* Measured periods jitter around the nominal 20 ms, as a timer read
     * in a busy main loop would. */
    static const float jitter_s[3] = {0.0f, 0.0001f, -0.0001f};
    const botlab_firmware_config_t cfg = fw_config();
    fw_wheel_t left = {.speed_m_s = 0.0f, .position_counts = 0.0f,
                       .encoder_polarity = 1, .motor_polarity = 1, .raw_start = 0xFFFFFF00u};
    fw_wheel_t right = {.speed_m_s = 0.0f, .position_counts = 0.0f,
                        .encoder_polarity = -1, .motor_polarity = -1, .raw_start = 0x00000080u};
    botlab_firmware_output_t out = {0};

    (void)botlab_wheel_calibration_init(&left.line, &cfg.drive.left_calibration);
    (void)botlab_wheel_calibration_init(&right.line, &cfg.drive.right_calibration);
    botlab_fw_init_status = (uint32_t)botlab_firmware_init(&botlab_fw_state, &cfg);
    if (botlab_fw_init_status != (uint32_t)BOTLAB_OK) {
        return 1;
    }
    for (uint32_t tick = 0u; tick < BOTLAB_FW_TICKS; ++tick) {
        const float dt_s = BOTLAB_FW_DT_S + jitter_s[tick % 3u];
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
        if (botlab_firmware_step(&botlab_fw_state, &in, &out) != BOTLAB_OK) {
            ++botlab_fw_step_errors;
        }
        fw_wheel_step(&left, out.duty_left, dt_s);
        fw_wheel_step(&right, out.duty_right, dt_s);
        botlab_fw_ticks_done = tick + 1u;
    }
    botlab_fw_final_pose = out.pose;
    return 0;
}
