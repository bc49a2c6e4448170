"""Low-pass filter and PID controller of the core (core/include/botlab/pid.h).

Example:
    >>> from botlab.core.control import Pid, PidConfig
    >>> pid = Pid(PidConfig(kp=1.2, ki=0.4, dt_s=0.02))
    >>> round(pid.step(setpoint=0.5, measurement=0.0), 4)
    0.604
"""

from __future__ import annotations

from botlab import _core
from botlab.core._convert import owns_c, to_c
from botlab.core.params import config_dataclass



LowpassConfig = config_dataclass(_core.LowpassConfigC, __name__)  # the C table: lowpass.h

class Lowpass:
    """y[k] = y[k-1] + alpha (x[k] - y[k-1]), alpha = 1 - exp(-2 pi fc dt)."""

    def __init__(self, config: LowpassConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.LowpassC(to_c(config)))

    @property
    def alpha(self) -> float:
        return self._c.alpha

    @property
    def output(self) -> float:
        return self._c.output

    def step(self, x: float) -> float:
        return self._c.step(x)

    def reset(self, value: float | None = None) -> None:
        self._c.reset() if value is None else self._c.reset_to(value)


# fields, defaults, units and docs: the C field table in pid.h
PidConfig = config_dataclass(_core.PidConfigC, __name__)


class Pid:
    """One PID loop; non-finite inputs hold the previous (finite) output."""

    def __init__(self, config: PidConfig) -> None:
        self.config = config
        self._c = owns_c(self, _core.PidC(to_c(config)))

    def step(self, setpoint: float, measurement: float, feedforward: float = 0.0) -> float:
        return self._c.step(setpoint, measurement, feedforward)

    def step_checked(self, setpoint: float, measurement: float, feedforward: float = 0.0) -> tuple[_core.Status, float]:
        return self._c.step_checked(setpoint, measurement, feedforward)

    def reset(self) -> None:
        self._c.reset()

    def reset_to(self, output: float, feedforward: float = 0.0) -> None:
        """Bumpless: the next output (zero error) continues from ``output``."""
        self._c.reset_to(output, feedforward)

    def set_gains(self, kp: float, ki: float, kd: float) -> None:
        self._c.set_gains(kp, ki, kd)

    @property
    def output(self) -> float:
        return self._c.output

    @property
    def integral(self) -> float:
        return self._c.integral

    @property
    def tracking_time_s(self) -> float:
        return self._c.tracking_time_s
