/* The robot's nominal geometry: each fact shared by several modules declared
 * once, as one row (params.h), and handed to the modules by one path.
 *
 * Two groups, by the modules that read them:
 *   BOTLAB_GEOMETRY_BODY_FIELDS   the wheel base: odometry and drive;
 *   BOTLAB_GEOMETRY_WHEEL_FIELDS  a wheel (counts per revolution = encoder
 *                                 resolution x gear ratio, radius): each encoder.
 * A module's field table includes its group in place (odometry.h, drive.h,
 * encoder.h), so a standalone config keeps its fields, paths and defaults
 * ("wheel_base_m"), and no module writes a row of its own for them.  The
 * firmware's table includes BOTLAB_GEOMETRY_FIELDS (both groups) as its
 * shared rows, and its hand-down (BOTLAB_FIRMWARE_HANDED_DOWN, firmware.h) is
 * generated from the groups by BOTLAB_GEOMETRY_HAND_DOWN: a new geometry row
 * is one line here and reaches every module of its group, the firmware, the
 * Python binding (FirmwareConfigC.__geometry__), the profile -> firmware
 * builder (botlab.robot.config) and the firmware image's config.
 *
 * Nominal is what the robot's software believes.  The simulator's *true*
 * plant (sim.h: left_wheel_radius_m, right_wheel_radius_m, wheel_base_m of
 * the plant; sim_encoder.h counts_per_rev) is a different fact, a plant row
 * of its own; its default is the nominal value below (a robot built to spec).
 *
 * Polarities are not here: each is one row already, per wheel (encoder.h's
 * polarity, firmware.h's motor polarities), not a value several modules share.
 */
#ifndef BOTLAB_GEOMETRY_H
#define BOTLAB_GEOMETRY_H

#include "botlab/params.h"
#include "botlab/status.h"

/* The nominal numbers (MBot: report, eqs. 9-12), as decimal constants: the
 * float rows below round them once, the sim's double plant rows take them
 * exactly. */
#define BOTLAB_NOMINAL_WHEEL_BASE_M 0.15
#define BOTLAB_NOMINAL_WHEEL_RADIUS_M 0.042
#define BOTLAB_NOMINAL_GEAR_RATIO 78.0
#define BOTLAB_NOMINAL_ENCODER_RESOLUTION 20

#define BOTLAB_GEOMETRY_BODY_FIELDS(F, E, S) \
    F(float, wheel_base_m, (float)BOTLAB_NOMINAL_WHEEL_BASE_M, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_BASE, "m", "nominal wheel base (track width)")

#define BOTLAB_GEOMETRY_WHEEL_FIELDS(F, E, S) \
    F(int32_t, encoder_resolution, BOTLAB_NOMINAL_ENCODER_RESOLUTION, 0, INT32_MAX, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RESOLUTION, "counts/rev", "counts per motor-shaft revolution") \
    F(float, gear_ratio, (float)BOTLAB_NOMINAL_GEAR_RATIO, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RESOLUTION, "", "motor revolutions per wheel revolution") \
    F(float, wheel_radius_m, (float)BOTLAB_NOMINAL_WHEEL_RADIUS_M, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RADIUS, "m", "nominal wheel radius")

#define BOTLAB_GEOMETRY_FIELDS(F, E, S) \
    BOTLAB_GEOMETRY_BODY_FIELDS(F, E, S) \
    BOTLAB_GEOMETRY_WHEEL_FIELDS(F, E, S)

/* BOTLAB_GEOMETRY_HAND_DOWN(H, sub, GROUP): H(sub, name, name) for each row
 * of GROUP, in row order ("sub-config `sub` takes the firmware's `name`").
 * The rows' names become a macro argument list, which a fixed-arity step
 * walks: a group holds at most 8 rows (a 9th is a compile error, not a
 * silently dropped row). */
#define BOTLAB_GEOMETRY_NAME_F_(type, name, dflt, lo, hi, bounds, status, unit, doc) , name
#define BOTLAB_GEOMETRY_NAME_E_(type, name, dflt, count, doc) , name
#define BOTLAB_GEOMETRY_NAME_S_(type, name, prefix, doc) , name
#define BOTLAB_GEOMETRY_HAND_DOWN(H, sub, GROUP)                                             \
    BOTLAB_GEOMETRY_APPLY_(BOTLAB_GEOMETRY_EACH_,                                            \
                           (H, sub GROUP(BOTLAB_GEOMETRY_NAME_F_, BOTLAB_GEOMETRY_NAME_E_,   \
                                         BOTLAB_GEOMETRY_NAME_S_)))
#define BOTLAB_GEOMETRY_APPLY_(macro, args) macro args
#define BOTLAB_GEOMETRY_CAT_(a, b) a##b
#define BOTLAB_GEOMETRY_CAT(a, b) BOTLAB_GEOMETRY_CAT_(a, b)
#define BOTLAB_GEOMETRY_COUNT_(a1, a2, a3, a4, a5, a6, a7, a8, n, ...) n
#define BOTLAB_GEOMETRY_COUNT(...) BOTLAB_GEOMETRY_COUNT_(__VA_ARGS__, 8, 7, 6, 5, 4, 3, 2, 1, 0)
#define BOTLAB_GEOMETRY_EACH_(H, sub, ...) \
    BOTLAB_GEOMETRY_CAT(BOTLAB_GEOMETRY_EACH_, BOTLAB_GEOMETRY_COUNT(__VA_ARGS__))(H, sub, __VA_ARGS__)
#define BOTLAB_GEOMETRY_EACH_1(H, s, a) H(s, a, a)
#define BOTLAB_GEOMETRY_EACH_2(H, s, a, ...) H(s, a, a) BOTLAB_GEOMETRY_EACH_1(H, s, __VA_ARGS__)
#define BOTLAB_GEOMETRY_EACH_3(H, s, a, ...) H(s, a, a) BOTLAB_GEOMETRY_EACH_2(H, s, __VA_ARGS__)
#define BOTLAB_GEOMETRY_EACH_4(H, s, a, ...) H(s, a, a) BOTLAB_GEOMETRY_EACH_3(H, s, __VA_ARGS__)
#define BOTLAB_GEOMETRY_EACH_5(H, s, a, ...) H(s, a, a) BOTLAB_GEOMETRY_EACH_4(H, s, __VA_ARGS__)
#define BOTLAB_GEOMETRY_EACH_6(H, s, a, ...) H(s, a, a) BOTLAB_GEOMETRY_EACH_5(H, s, __VA_ARGS__)
#define BOTLAB_GEOMETRY_EACH_7(H, s, a, ...) H(s, a, a) BOTLAB_GEOMETRY_EACH_6(H, s, __VA_ARGS__)
#define BOTLAB_GEOMETRY_EACH_8(H, s, a, ...) H(s, a, a) BOTLAB_GEOMETRY_EACH_7(H, s, __VA_ARGS__)

#endif /* BOTLAB_GEOMETRY_H */
