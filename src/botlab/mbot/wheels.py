"""The MBot's wheel conventions on the link, and botlab's in its core.

On the link (the stock firmware's messages) a wheel array has index 0 the left
wheel, 1 the right, 2 unused, and every value is in that wheel's own sense, the
sense of its H-bridge and raw encoder: the MBot's right motor is mounted
mirrored (motor and encoder polarity -1), so driving forward reports a negative
right-wheel velocity and takes a negative right duty.  The stock firmware's
body velocity is accordingly ``vx = r (w_left - w_right) / 2``.

In botlab's core a wheel's speed and duty are in the robot's sense (positive
drives the robot forward) and the firmware applies the motor polarity on the
way out (its duties are the H-bridges', like the link's).  So:

    link value of a speed = botlab's forward-sense value * motor polarity
    link ticks            = the raw encoder counter (botlab's input as it is)
    link pwm              = the H-bridge duty (botlab's firmware output as it is)

The polarities are the profile's (``geometry.{left,right}_motor_polarity``).

    >>> to_link(0.5, 0.5, (1, -1))
    [0.5, -0.5, 0.0]
    >>> from_link([0.5, -0.5, 0.0], (1, -1))
    (0.5, 0.5)
"""

from __future__ import annotations

from typing import Sequence

LEFT, RIGHT = 0, 1
WHEEL_SLOTS = 3  # the stock arrays' length: left, right, unused


def to_link(left: float, right: float, polarity: tuple[int, int]) -> list[float]:
    """Forward-sense per-wheel values as the link's wheel-sense array."""
    return [float(left) * polarity[LEFT], float(right) * polarity[RIGHT], 0.0]


def from_link(values: Sequence[float], polarity: tuple[int, int]) -> tuple[float, float]:
    """The link's wheel-sense array as forward-sense (left, right)."""
    return float(values[LEFT]) * polarity[LEFT], float(values[RIGHT]) * polarity[RIGHT]


def motor_polarity(profile) -> tuple[int, int]:
    """The profile's motor polarities (what botlab believes about the H-bridges)."""
    return int(profile.geometry.left_motor_polarity), int(profile.geometry.right_motor_polarity)
