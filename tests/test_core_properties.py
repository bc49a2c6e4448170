"""Properties of the core, through the binding (hypothesis)."""

import math

import numpy as np
from hypothesis import given, settings, strategies as st

from botlab.core.control import Pid, PidConfig
from botlab.core.odometry import Encoder, EncoderConfig, Odometry, OdometryConfig
from botlab.core.wheel_calibration import CalibrationLine, WheelCalibration, WheelCalibrationConfig

def f32(lo, hi):
    """Floats exactly representable in single precision, as the core stores them."""
    return st.floats(float(np.float32(lo)), float(np.float32(hi)), width=32)


any_float = st.floats(allow_nan=True, allow_infinity=True, width=32)
gain = f32(0.0, 50.0)
INTEGRATORS = ("euler", "midpoint", "exact_arc")


@st.composite
def pid_configs(draw):
    out_min = draw(f32(-10.0, 0.0))
    out_max = draw(f32(0.0, 10.0))
    i_lim = draw(f32(0.0, 10.0))
    return PidConfig(kp=draw(gain), ki=draw(gain), kd=draw(f32(0.0, 1.0)), dt_s=0.02,
                     d_cutoff_hz=draw(st.sampled_from([0.0, 5.0, 20.0])), out_min=out_min, out_max=out_max,
                     integral_min=-i_lim, integral_max=i_lim,
                     antiwindup=draw(st.sampled_from(["none", "clamp", "conditional", "back_calculation"])),
                     derivative=draw(st.sampled_from(["on_measurement", "on_error"])))


@settings(max_examples=300, deadline=None)
@given(pid_configs(), st.lists(st.tuples(any_float, any_float, any_float), min_size=1, max_size=40))
def test_pid_output_finite_and_within_limits(config, inputs):
    pid = Pid(config)
    for setpoint, measurement, feedforward in inputs:
        out = pid.step(setpoint, measurement, feedforward)
        assert math.isfinite(out)
        # float32 limits: compare against the limits as the core stores them
        assert np.float32(config.out_min) <= out <= np.float32(config.out_max)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(INTEGRATORS), f32(-0.05, 0.05), st.integers(1, 200),
       f32(-math.pi, math.pi))
def test_odometry_straight_line_exact(integrator, arc_m, steps, heading):
    odo = Odometry(OdometryConfig(wheel_base_m=0.15, integrator=integrator))
    odo.reset(0.0, 0.0, heading)
    for _ in range(steps):
        odo.step(arc_m, arc_m)
    x, y, h, _ = odo.pose
    # equal arcs: a straight line of length steps * arc along the heading
    distance = steps * float(np.float32(arc_m))
    h32 = float(np.float32(heading))
    tol = 1e-5 + 1e-5 * abs(distance)
    assert abs(x - distance * math.cos(h32)) <= tol
    assert abs(y - distance * math.sin(h32)) <= tol
    # the heading is kept, wrapped into (-pi, pi] (so -pi reads as +pi)
    assert -math.pi < h <= math.pi + 1e-6
    assert abs(math.remainder(h - h32, 2 * math.pi)) < 1e-6


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(INTEGRATORS), f32(-0.02, 0.02), st.integers(1, 300))
def test_odometry_pure_rotation_exact(integrator, arc_m, steps):
    base = 0.15
    odo = Odometry(OdometryConfig(wheel_base_m=base, integrator=integrator))
    for _ in range(steps):
        odo.step(-arc_m, arc_m)
    x, y, h, unwrapped = odo.pose
    # opposite arcs: no translation, dtheta = 2 arc / base per step
    assert x == 0.0 and y == 0.0
    expected = steps * 2.0 * float(np.float32(arc_m)) / base
    assert math.isclose(unwrapped, expected, rel_tol=1e-4, abs_tol=1e-5)
    wrapped = math.remainder(expected, 2 * math.pi)
    assert -math.pi < h <= math.pi
    assert abs(math.remainder(h - wrapped, 2 * math.pi)) < 1e-3


@st.composite
def calibrations(draw):
    def line(sign):
        return CalibrationLine(draw(f32(0.5, 3.0)), sign * draw(f32(0.0, 0.3)))
    return WheelCalibrationConfig(line(+1), line(-1))


@settings(max_examples=300, deadline=None)
@given(calibrations(), f32(-1.0, 1.0))
def test_calibration_inverse_round_trips(config, speed):
    cal = WheelCalibration(config)
    duty = cal.duty(speed)
    if speed == 0.0:
        assert duty == 0.0
        return
    assert math.isclose(cal.speed(duty), speed, rel_tol=1e-5, abs_tol=1e-6)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-5000, 5000), min_size=1, max_size=60), st.integers(0, 2**32 - 1),
       st.sampled_from([1, -1]))
def test_encoder_wrap_gives_the_same_increments(deltas, offset, polarity):
    config = EncoderConfig(encoder_resolution=20, gear_ratio=78.0, wheel_radius_m=0.042, polarity=polarity)
    plain, wrapped = Encoder(config), Encoder(config)
    count = 10**6  # far from any wrap
    plain.step(count, 0.02)
    wrapped.step((count + offset) % 2**32, 0.02)
    for delta in deltas:
        count += delta
        _, a = plain.step(count, 0.02)
        _, b = wrapped.step((count + offset) % 2**32, 0.02)
        assert a.delta_counts == b.delta_counts == polarity * delta
        assert a.arc_m == b.arc_m and a.speed_m_s == b.speed_m_s
