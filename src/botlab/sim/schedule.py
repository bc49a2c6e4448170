"""What happens during a run, and when: drive commands, IMU faults, terrain
changes, and the hardware's faults (an encoder glitch, a loop overrun, a
brown-out, a stalled wheel; sim/include/botlab/sim.h, docs/simulator.md).
Times are seconds of sim time; events at the same time keep the order they
were added in."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from botlab import _core
from botlab.core._convert import to_c_cached
from botlab.core.drive import DriveCommand
from botlab.names import parse_choice
from botlab.sim.plant import IMU_FAULTS, TERRAINS


WHEELS = ("left", "right")          # ENCODER_GLITCH value 0, 1
STALL_WHEELS = ("left", "right", "both")


def _index(name: str, names: tuple[str, ...], what: str) -> int:
    return names.index(parse_choice(name, names, what))


def _time(t_s: float) -> float:
    t = float(t_s)
    if not math.isfinite(t) or t < 0.0:
        raise ValueError(f"event time must be finite and >= 0, got {t_s!r}")
    return t


@dataclass
class Schedule:
    """Builder: ``Schedule().command(0, cmd).terrain(5, "sand").imu_fault(8, "freeze")``."""

    # (time_s, kind, value, command, amount, duration_s): botlab_sim_event_t
    _events: list[tuple[float, int, int, DriveCommand | None, float, float]] = field(default_factory=list)
    # c_events() of the last call, kept while the schedule is unchanged (a
    # schedule run thousands of times converts once).
    _cache: tuple[int, float, list] | None = field(default=None, repr=False, compare=False)

    def command(self, t_s: float, command: DriveCommand) -> "Schedule":
        if not isinstance(command, DriveCommand):
            raise TypeError(f"expected a DriveCommand, got {type(command).__name__}")
        self._events.append((_time(t_s), _core.SIM_EVENT_COMMAND, 0, command, 0.0, 0.0))
        return self

    def hold(self, t_start_s: float, t_end_s: float, command: DriveCommand, every_s: float = 0.1) -> "Schedule":
        """The command re-sent every every_s from t_start_s until before
        t_end_s, as a host streams MBOT_VEL_CMD: it keeps the firmware's
        command timeout from stopping the motors."""
        t0, t1 = _time(t_start_s), _time(t_end_s)
        if not every_s > 0.0:
            raise ValueError(f"every_s must be > 0, got {every_s!r}")
        n = max(1, int(math.ceil((t1 - t0) / every_s - 1e-9)))
        for k in range(n):
            self.command(t0 + k * every_s, command)
        return self

    def imu_fault(self, t_s: float, fault: str) -> "Schedule":
        self._events.append((_time(t_s), _core.SIM_EVENT_IMU_FAULT, _index(fault, IMU_FAULTS, "IMU fault"), None,
                             0.0, 0.0))
        return self

    def terrain(self, t_s: float, terrain: str) -> "Schedule":
        self._events.append((_time(t_s), _core.SIM_EVENT_TERRAIN, _index(terrain, TERRAINS, "terrain"), None,
                             0.0, 0.0))
        return self

    # --- faults (the C simulator checks the values: sim.h) -------------------
    def encoder_glitch(self, t_s: float, wheel: str, counts: int) -> "Schedule":
        """The next counter read of wheel ("left" or "right") after t_s is off
        by counts (an integer, 0 < |counts| < 2^31), mod 2^32; the read after
        is right again: one corrupted sample, not lost counts."""
        if isinstance(counts, bool) or not float(counts).is_integer():
            raise ValueError(f"encoder glitch counts must be an integer, got {counts!r}")
        self._events.append((_time(t_s), _core.SIM_EVENT_ENCODER_GLITCH, _index(wheel, WHEELS, "wheel"), None,
                             float(counts), 0.0))
        return self

    def loop_overrun(self, t_s: float, missed_ticks: int = 2) -> "Schedule":
        """The next missed_ticks control ticks after t_s do not happen: the
        duties are held and the tick after measures dt = (missed_ticks + 1) T
        (2, the default: three times the period)."""
        if isinstance(missed_ticks, bool) or int(missed_ticks) != missed_ticks:
            raise ValueError(f"missed_ticks must be an integer, got {missed_ticks!r}")
        self._events.append((_time(t_s), _core.SIM_EVENT_LOOP_OVERRUN, int(missed_ticks), None, 0.0, 0.0))
        return self

    def brownout(self, t_s: float, voltage_v: float, duration_s: float) -> "Schedule":
        """The motors' supply is at most voltage_v from the first tick at or
        after t_s for duration_s (the battery's own state goes on)."""
        self._events.append((_time(t_s), _core.SIM_EVENT_BROWNOUT, 0, None, float(voltage_v), float(duration_s)))
        return self

    def stall(self, t_s: float, wheels: str, duration_s: float) -> "Schedule":
        """wheels ("left", "right" or "both") held still from t_s for
        duration_s: the rim and the contact point do not move, the motor
        draws its stall current; released from rest."""
        mask = {"left": 1, "right": 2, "both": 3}[parse_choice(wheels, STALL_WHEELS, "wheels")]
        self._events.append((_time(t_s), _core.SIM_EVENT_STALL, mask, None, 0.0, float(duration_s)))
        return self

    def __len__(self) -> int:
        return len(self._events)

    def c_events(self, offset_s: float = 0.0) -> list:
        """Sorted (stable) tuples for the binding, times shifted by offset_s.
        Each distinct command is converted once (a held command repeats)."""
        if self._cache is not None and self._cache[0] == len(self._events) and self._cache[1] == offset_s:
            return self._cache[2]
        ordered = sorted(self._events, key=lambda e: e[0])
        converted: dict[DriveCommand, object] = {}

        def c_command(cmd: DriveCommand | None):
            if cmd is None:
                return None
            if cmd not in converted:
                converted[cmd] = to_c_cached(cmd)
            return converted[cmd]

        events = [(t + offset_s, kind, value, c_command(cmd), amount, duration)
                  for t, kind, value, cmd, amount, duration in ordered]
        self._cache = (len(self._events), offset_s, events)
        return events


__all__ = ["Schedule"]
