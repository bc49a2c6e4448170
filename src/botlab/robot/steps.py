"""The report's step set: the set-points and durations of its step tests,
shared by the step experiment (botlab.experiments.step) and the tune's
objective (botlab.tune.objective); docs/tuning.md."""

import math

# (set-point, duration_s): forward speeds in m/s, turn rates in rad/s
REPORT_LINEAR_STEPS = ((0.25, 2.0), (0.5, 2.0), (1.0, 1.0))
REPORT_ANGULAR_STEPS = ((math.pi / 8, 2.0), (math.pi / 2, 2.0), (math.pi, 2.0))
