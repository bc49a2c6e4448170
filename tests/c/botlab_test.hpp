// Helpers shared by the GoogleTest suites of core/ and sim/ (not a test
// file): constants, the shipped robots' numbers, and the error path of a
// validate (core/include/botlab/params.h).
#pragma once

#include <limits>
#include <string>

#include "mbot105_lines.h"

extern "C" {
#include "botlab/firmware.h"
#include "botlab/params.h"
#include "botlab/wheel_calibration.h"
}

namespace botlab_test {

constexpr double kPi = 3.14159265358979323846;
const float kNaN = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

// MBot #105's motor lines (mbot105_lines.h) as the core's floats.
constexpr float kMbot105LeftForwardSlope = float(MBOT105_LEFT_FORWARD_SLOPE);
constexpr float kMbot105LeftForwardIntercept = float(MBOT105_LEFT_FORWARD_INTERCEPT);
constexpr float kMbot105LeftReverseSlope = float(MBOT105_LEFT_REVERSE_SLOPE);
constexpr float kMbot105LeftReverseIntercept = float(MBOT105_LEFT_REVERSE_INTERCEPT);
constexpr float kMbot105RightForwardSlope = float(MBOT105_RIGHT_FORWARD_SLOPE);
constexpr float kMbot105RightForwardIntercept = float(MBOT105_RIGHT_FORWARD_INTERCEPT);
constexpr float kMbot105RightReverseSlope = float(MBOT105_RIGHT_REVERSE_SLOPE);
constexpr float kMbot105RightReverseIntercept = float(MBOT105_RIGHT_REVERSE_INTERCEPT);

inline botlab_wheel_calibration_config_t mbot105_left_lines()
{
    botlab_wheel_calibration_config_t c{};
    c.forward = {kMbot105LeftForwardSlope, kMbot105LeftForwardIntercept};
    c.reverse = {kMbot105LeftReverseSlope, kMbot105LeftReverseIntercept};
    return c;
}

inline botlab_wheel_calibration_config_t mbot105_right_lines()
{
    botlab_wheel_calibration_config_t c{};
    c.forward = {kMbot105RightForwardSlope, kMbot105RightForwardIntercept};
    c.reverse = {kMbot105RightReverseSlope, kMbot105RightReverseIntercept};
    return c;
}

// The report's nominal MBot geometry (r 0.042 m, b 0.15 m, 78:1, 20 counts),
// set once at the firmware level, which hands it down (firmware.h); every
// polarity +1, so the tests' counts and duties need no sign.
inline void set_nominal_geometry(botlab_firmware_config_t &c, float dt_s)
{
    c.dt_s = dt_s;
    c.wheel_base_m = 0.15f;
    c.wheel_radius_m = 0.042f;
    c.gear_ratio = 78.0f;
    c.encoder_resolution = 20;
    c.left_encoder.polarity = 1;
    c.right_encoder.polarity = 1;
    c.left_motor_polarity = 1;
    c.right_motor_polarity = 1;
}

// The status and the refused field's path of validate(&cfg, &where).
struct Refusal {
    botlab_status_t status;
    std::string path;
};

template <typename Config, typename Validate>
Refusal refusal(Validate validate, const Config &cfg)
{
    botlab_field_path_t where{};
    where.path[0] = '?';  // validate must write it, "" on success
    where.path[1] = '\0';
    const botlab_status_t status = validate(&cfg, &where);
    return {status, where.path};
}

}  // namespace botlab_test
