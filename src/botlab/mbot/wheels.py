"""The MBot's wheel conventions on the link, and botlab's in its core.

On the link a wheel array has index 0 left, 1 right, 2 unused, each value in its
wheel's own sense (its H-bridge's and raw encoder's: the right wheel is mirrored,
so driving forward reports a negative right speed).  In the core a wheel's speed
and duty drive the robot forward when positive.  So a link speed is botlab's times
the motor polarity (``geometry.{left,right}_motor_polarity``); ticks and pwm pass
as they are.  docs/mbot.md, "The pieces".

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
