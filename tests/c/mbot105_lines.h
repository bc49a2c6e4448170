/* MBot #105's measured motor lines, the truth of src/botlab/robots/mbot-105.toml
 * ([plant.motor.*], equations 5-8 of "Botlab: Motion and Odometry"):
 * duty = slope * rim speed (m/s) + intercept.  Plain C, for the GoogleTest
 * helpers (botlab_test.hpp), the sim's fixture and the C benchmark alike;
 * written here once. */
#ifndef BOTLAB_TEST_MBOT105_LINES_H
#define BOTLAB_TEST_MBOT105_LINES_H

#define MBOT105_LEFT_FORWARD_SLOPE 1.449
#define MBOT105_LEFT_FORWARD_INTERCEPT 0.0922
#define MBOT105_LEFT_REVERSE_SLOPE 1.5149
#define MBOT105_LEFT_REVERSE_INTERCEPT (-0.0924)
#define MBOT105_RIGHT_FORWARD_SLOPE 1.5339
#define MBOT105_RIGHT_FORWARD_INTERCEPT 0.1102
#define MBOT105_RIGHT_REVERSE_SLOPE 1.5583
#define MBOT105_RIGHT_REVERSE_INTERCEPT (-0.0975)

#endif
