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
 * generated from the groups by BOTLAB_HAND_DOWN (params.h): a new geometry row
 * is one line here and reaches every module of its group, the firmware, the
 * Python binding (FirmwareConfigC.__geometry__), the profile -> firmware
 * builder (botlab.robot.config) and the firmware image's config.  Each row
 * is a required [geometry] key of the profile of the same name, with its
 * plausible range for an MBot-class robot (its BOTLAB_PROFILE_KEY_REQUIRED
 * tail, params.h; docs/profile.md, "Plausible ranges"): the profile's key,
 * its check and its docs row follow from the row too.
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
      BOTLAB_ERR_BASE, "m", "nominal wheel base (track width)", \
      BOTLAB_PROFILE_KEY_REQUIRED(geometry, BOTLAB_BOUNDS_CLOSED, 0.03, 1.0, \
                                  "nominal distance between the wheels' contact points"))

#define BOTLAB_GEOMETRY_WHEEL_FIELDS(F, E, S) \
    F(int32_t, encoder_resolution, BOTLAB_NOMINAL_ENCODER_RESOLUTION, 0, INT32_MAX, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RESOLUTION, "counts/rev", "counts per motor-shaft revolution", \
      BOTLAB_PROFILE_KEY_REQUIRED(geometry, BOTLAB_BOUNDS_CLOSED, 1.0, 20000.0, "")) \
    F(float, gear_ratio, (float)BOTLAB_NOMINAL_GEAR_RATIO, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RESOLUTION, "", "motor revolutions per wheel revolution", \
      BOTLAB_PROFILE_KEY_REQUIRED(geometry, BOTLAB_BOUNDS_CLOSED, 1.0, 1000.0, "")) \
    F(float, wheel_radius_m, (float)BOTLAB_NOMINAL_WHEEL_RADIUS_M, 0.0f, BOTLAB_INF_F, BOTLAB_BOUNDS_ABOVE, \
      BOTLAB_ERR_RADIUS, "m", "nominal wheel radius", \
      BOTLAB_PROFILE_KEY_REQUIRED(geometry, BOTLAB_BOUNDS_CLOSED, 0.005, 0.25, "nominal wheel radius (both wheels)"))

#define BOTLAB_GEOMETRY_FIELDS(F, E, S) \
    BOTLAB_GEOMETRY_BODY_FIELDS(F, E, S) \
    BOTLAB_GEOMETRY_WHEEL_FIELDS(F, E, S)

#endif /* BOTLAB_GEOMETRY_H */
