"""What happens during a run, and when: drive commands, IMU faults, terrain
changes, and the hardware's faults.  The fault methods (``encoder_glitch``,
``stall``, ...) and the docs' fault table are made from the C fault table,
read through the binding at import (sim/src/sim_faults.c; docs/simulator.md, Faults).
Times are seconds of sim time; events at the same time keep the order they
were added in."""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field

from botlab import _core
from botlab.core._convert import to_c_cached
from botlab.core.drive import DriveCommand
from botlab.calibration.lines import WHEELS  # a fault param of type wheel: 0, 1
from botlab.names import parse_choice
from botlab.sim.plant import IMU_FAULTS, TERRAINS


STALL_WHEELS = ("left", "right", "both")  # of type wheels: the mask 1, 2, 3
_EVENT_FIELDS = ("value", "amount", "duration_s")  # botlab_sim_event_t's, in a fault row's order


@dataclass(frozen=True)
class FaultParam:
    """One event field of a fault row, as its Schedule method takes it."""

    field: str            # "value", "amount" or "duration_s"
    name: str             # the method's argument
    type: str             # "wheel", "wheels", "integer" or "number"
    default: float | None = None

    def convert(self, fault: str, given: object) -> float:
        """The field's value for C (whose row checks the ranges: sim_faults.c)."""
        if self.type == "wheel":
            return WHEELS.index(parse_choice(given, WHEELS, "wheel"))
        if self.type == "wheels":
            return STALL_WHEELS.index(parse_choice(given, STALL_WHEELS, "wheels")) + 1
        if self.type == "integer" and (isinstance(given, bool) or not float(given).is_integer()):
            raise ValueError(f"{fault} {self.name} must be an integer, got {given!r}")
        return float(given)


@dataclass(frozen=True)
class Fault:
    """A row of the C fault table (sim_faults.c, as _core.SIM_FAULTS lists it)."""

    name: str             # the Schedule method: encoder_glitch
    kind: int             # botlab_sim_event_kind_t
    params: tuple[FaultParam, ...]
    doc: str              # what happens

    @property
    def call(self) -> str:
        """How it is scheduled: .loop_overrun(t, missed_ticks=2)"""
        args = ["t"] + [p.name if p.default is None else f"{p.name}={p.default:g}" for p in self.params]
        return f".{self.name}({', '.join(args)})"


_PARAM_TYPES = ("wheel", "wheels", "integer", "number")


def _param(event_field: str, spec: str) -> FaultParam:
    """A row's "name:type[=default]" (sim.h, botlab_sim_fault_info_t)."""
    name, _, rest = spec.partition(":")
    kind, _, default = rest.partition("=")
    if not name.isidentifier() or kind not in _PARAM_TYPES:
        raise RuntimeError(f"sim_faults.c's fault table: bad param {spec!r} (name:type, type one of {_PARAM_TYPES})")
    return FaultParam(event_field, name, kind, float(default) if default else None)


FAULTS: tuple[Fault, ...] = tuple(
    Fault(row["name"], row["kind"],
          tuple(_param(f, spec) for f, spec in zip(_EVENT_FIELDS, row["params"]) if spec), row["doc"])
    for row in _core.SIM_FAULTS)


def fault_table() -> str:
    """The docs' fault table (docs/simulator.md; python -m botlab.core.params --write)."""
    lines = ["| fault | `Schedule` | what happens |", "|---|---|---|"]
    for fault in FAULTS:
        cells = [fault.name.replace("_", " "), f"`{fault.call}`", fault.doc]
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines)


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

    # --- faults: one method per row of the C fault table, added below -------
    def fault(self, t_s: float, name: str, **params: object) -> "Schedule":
        """The fault `name` (a row of FAULTS) from t_s, with its params by
        name; the C fault row checks their values (sim_faults.c)."""
        by_name = {f.name: f for f in FAULTS}
        if name not in by_name:
            raise ValueError(f"unknown fault {name!r}; valid: {', '.join(by_name)}")
        fault = by_name[name]
        fields = {"value": 0.0, "amount": 0.0, "duration_s": 0.0}
        for p in fault.params:
            if p.name not in params and p.default is None:
                raise TypeError(f"{name} needs {p.name}")
            fields[p.field] = p.convert(name, params.pop(p.name, p.default))
        if params:
            raise TypeError(f"{name} takes no {', '.join(params)}")
        self._events.append((_time(t_s), fault.kind, int(fields["value"]), None, fields["amount"],
                             fields["duration_s"]))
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


def _fault_method(fault: Fault):
    """Schedule.<fault.name>(t_s, *params): fault() with the row's signature."""
    signature = inspect.Signature(
        [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD),
         inspect.Parameter("t_s", inspect.Parameter.POSITIONAL_OR_KEYWORD, annotation=float)]
        + [inspect.Parameter(p.name, inspect.Parameter.POSITIONAL_OR_KEYWORD,
                             default=inspect.Parameter.empty if p.default is None else p.default)
           for p in fault.params], return_annotation="Schedule")

    def method(self: Schedule, *args: object, **kwargs: object) -> Schedule:
        bound = signature.bind(self, *args, **kwargs)
        bound.apply_defaults()
        given = dict(bound.arguments)
        del given["self"]
        return self.fault(given.pop("t_s"), fault.name, **given)

    method.__signature__ = signature  # type: ignore[attr-defined]
    method.__name__ = fault.name
    method.__qualname__ = f"Schedule.{fault.name}"
    method.__doc__ = f"{fault.call[1:]}: {fault.doc} (the C fault table, sim_faults.c)."
    return method


for _fault in FAULTS:
    if hasattr(Schedule, _fault.name):
        raise RuntimeError(f"the fault {_fault.name!r} would hide Schedule.{_fault.name}")
    setattr(Schedule, _fault.name, _fault_method(_fault))
del _fault


__all__ = ["FAULTS", "Fault", "FaultParam", "Schedule", "fault_table"]
