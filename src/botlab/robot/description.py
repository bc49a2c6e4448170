"""A robot's description as its software believes it: the profile's keys
outside ``[plant]`` (name, control rate, ``[geometry]``, ``[control]``,
``[calibration]``), their dataclasses (made from the keys) and the
``RobotProfile`` that holds them.  Loading a file and checking it against the
simulator is ``botlab.robot.profile``'s job, the ``[plant]`` keys are
``botlab.sim.plant``'s (docs/profile.md, docs/architecture.md "Layers")."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from botlab import _core
from botlab.calibration.lines import LINE, MotorLines, motor_lines, read_motor_lines
from botlab.core.drive import preset_gains
from botlab.core.keys import REQUIRED, Key, declared, key_dataclass, row, row_keys
from botlab.tomlkeys import Table

# The profile's keys, each declared once.  A key that sets a C row is that
# row's declaration (its BOTLAB_PROFILE_KEY tail, params.h: the key's table,
# default, plausible range and meaning), read through the binding
# (botlab.core.keys.row_keys), so a new profile-settable field is its C row
# and no line here.  The plausible ranges are those of an MBot-class robot
# (docs/profile.md, "Plausible ranges"): wider than any MBot, narrow enough
# that a value in the wrong unit is refused and nothing derived from them
# overflows in the core.  Written here: the keys of no C row, and the
# polarities (a choice of +1 or -1; the encoder's one row is two keys).
_FW = _core.FirmwareConfigC
_POLARITY = (1, -1)
NAME = Key("name", declared("name", str, "the robot's name, recorded in every result"), REQUIRED)
CONTROL_RATE = Key("control_rate_hz", declared(
    "control_rate_hz", float, "the firmware's control loop rate (its dt_s is the inverse); above twice the "
    "preset's derivative-filter cutoff (40 Hz for every shipped preset)", "Hz", lo=0.0, hi=1000.0,
    bounds="above"), REQUIRED)
GEOMETRY = {**row_keys(_FW, "geometry"), **{key.leaf: key for key in (
    Key("geometry.left_encoder_polarity", row(_core.EncoderConfigC, "polarity"), choices=_POLARITY,
        doc="sign that makes the left wheel's forward motion count up"),
    Key("geometry.right_encoder_polarity", row(_core.EncoderConfigC, "polarity"), choices=_POLARITY,
        doc="same for the right wheel (the MBot's right axis points outward: -1)"),
    Key("geometry.left_motor_polarity", row(_FW, "left_motor_polarity"), choices=_POLARITY),
    Key("geometry.right_motor_polarity", row(_FW, "right_motor_polarity"), choices=_POLARITY,
        doc="sign from a 'drive forward' duty to the right H-bridge (the MBot's right motor: -1)"),
    Key("geometry.body_radius_m", declared("body_radius_m", float, "the robot body as a circle, for walls",
                                           "m", lo=0.01, hi=1.0, bounds="closed"), 0.1),
)}}
CONTROL = {**{key.leaf: key for key in (
    Key("control.gains_preset", declared("gains_preset", _core.GainsPreset,
                                         "the gain table the drive starts with (docs/core.md)"), "heading-hold"),
)}, **row_keys(_FW, "control")}


def plausible(key: Key) -> tuple[float, float]:
    """A key's plausible (minimum, maximum): shared with the plant's keys of
    the same fact (botlab.sim.plant)."""
    return key.minimum, key.maximum


def _within(bounds: tuple[float, float]) -> dict[str, float]:
    """A Key's plausible minimum and maximum."""
    return {"minimum": bounds[0], "maximum": bounds[1]}


WHEEL_RADIUS_M = plausible(GEOMETRY["wheel_radius_m"])
WHEEL_BASE_M = plausible(GEOMETRY["wheel_base_m"])
GEAR_RATIO = plausible(GEOMETRY["gear_ratio"])
ENCODER_RESOLUTION = plausible(GEOMETRY["encoder_resolution"])  # x GEAR_RATIO: plant.encoder's range
# The docs' table of the software's keys (docs/profile.md)
SOFTWARE_KEYS = (NAME, CONTROL_RATE, *GEOMETRY.values(), *CONTROL.values(), *LINE.values())


def _counts_per_wheel_rev(self) -> float:
    return self.encoder_resolution * self.gear_ratio


Geometry = key_dataclass("Geometry", GEOMETRY, __name__, "Nominal geometry (what controllers and odometry believe).",
                         namespace={"counts_per_wheel_rev": property(_counts_per_wheel_rev)})
ControlSettings = key_dataclass("ControlSettings", CONTROL, __name__,
                                "Firmware settings of the drive and odometry.")


@dataclass(frozen=True)
class RobotProfile:
    name: str
    path: str
    control_rate_hz: float
    geometry: Geometry
    control: ControlSettings
    calibration: MotorLines   # what the firmware believes before `botlab calibrate`
    plant: Table              # the whole [plant] table, read by botlab.sim.plant only
    raw: dict[str, Any]
    truth: Any = None         # the [plant] as read (a botlab.sim.plant.PlantConfig), set by load_profile

    @property
    def dt_s(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def plant_geometry(self) -> Any:
        """The true wheel radii and base (``left_wheel_radius_m``, ...)."""
        return self._truth()

    @property
    def plant_motors(self) -> MotorLines:
        """The simulated robot's true motor lines."""
        truth = self._truth()
        return motor_lines(truth.left_motor, truth.right_motor)

    def _truth(self) -> Any:
        if self.truth is None:
            raise ValueError(f"{self.path}: this profile's [plant] was not read (botlab.robot.profile.load_profile "
                             f"reads it)")
        return self.truth


def _control_rate_hz(root: Table, control: ControlSettings) -> float:
    rate = CONTROL_RATE.read(root)
    # the drive's derivative filters must sit below Nyquist at this rate
    gains = preset_gains(control.gains_preset)
    cutoff_hz = max(getattr(gains, loop).d_cutoff_hz for loop in ("left_wheel", "right_wheel", "forward", "turn"))
    if not rate > 2.0 * cutoff_hz:
        raise root.error("control_rate_hz", f"must be > {2.0 * cutoff_hz:g} Hz, twice the {cutoff_hz:g} Hz "
                                            f"derivative-filter cutoff of gains_preset {control.gains_preset}; "
                                            f"got {rate:g}")
    return rate


def read_description(root: Table) -> RobotProfile:
    """The profile's own keys (not [plant]'s: its table is kept for the plant's reader)."""
    g, c = root.table("geometry"), root.table("control", required=False)
    geometry = Geometry(**{name: key.read(g) for name, key in GEOMETRY.items()})
    control = ControlSettings(**{name: key.read(c) for name, key in CONTROL.items()})
    rate = _control_rate_hz(root, control)
    return RobotProfile(name=NAME.read(root), path=str(root.path), control_rate_hz=rate, geometry=geometry,
                        control=control, calibration=read_motor_lines(root.table("calibration")),
                        plant=root.table("plant"), raw=root.data)
