"""The plants a tune evaluates gains on: the nominal one (the robot's profile
on its terrain) and, for --robust, a Monte Carlo set over profiles,
terrains, battery levels, motor time constants and noise seeds.

A plant is a PlantSpec: small, frozen and picklable, so a worker process
(or a Ray task) builds its Simulator from it; the same spec always builds
the same plant, whatever process builds it.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from botlab.robot.profile import RobotProfile, load_profile
from botlab.sim.plant import PlantConfig, read_plant

DEFAULT_MC_SIZE = 200
DEFAULT_TERRAINS = ("mat", "sand", "asphalt")
# initial battery charge: full, the profiles' 0.75, half, and low (0.05:
# about 11.5 V open-circuit, the motors' lines scaled down by the voltage)
BATTERY_LEVELS = (1.0, 0.75, 0.5, 0.05)
LOW_BATTERY = 0.05
# the motors' time constant varies from unit to unit and with temperature:
# drawn uniformly in this band around the profile's
TAU_SCALE_RANGE = (0.8, 1.25)


@dataclass(frozen=True)
class PlantSpec:
    """One simulated plant: a profile's [plant] with these changes."""

    profile: str                              # shipped name or profile path
    terrain: str = "mat"
    battery_charge: float | None = None       # plant.battery.initial_charge; None: the profile's
    seed: int = 1                             # the simulator's noise streams
    tau_scale: float = 1.0                    # times plant.motor.tau_s
    # an identified model in place of the profile's motors (--link):
    # ((left forward slope, intercept), (left reverse ...), (right forward ...), (right reverse ...))
    lines: tuple[tuple[float, float], ...] | None = None
    tau_s: float | None = None                # plant.motor.tau_s of the identified model

    @property
    def label(self) -> str:
        battery = "" if self.battery_charge is None else f", battery {self.battery_charge:g}"
        tau = "" if self.tau_scale == 1.0 else f", tau x{self.tau_scale:.3g}"
        model = ", identified model" if self.lines is not None else ""
        return f"{profile_name(self.profile)} on {self.terrain}{battery}{tau}{model}, seed {self.seed}"


def profile_name(profile: str) -> str:
    return cached_profile(profile).name


@lru_cache(maxsize=16)
def cached_profile(profile: str) -> RobotProfile:
    return load_profile(profile)


@lru_cache(maxsize=4096)
def build_plant(spec: PlantSpec) -> PlantConfig:
    """The spec's PlantConfig: the profile's [plant] with the spec's changes."""
    plant = read_plant(cached_profile(spec.profile))
    changes: dict = {"initial_terrain": spec.terrain}
    if spec.battery_charge is not None:
        changes["battery"] = dataclasses.replace(plant.battery, initial_charge=float(spec.battery_charge))
    left, right = plant.left_motor, plant.right_motor
    if spec.lines is not None:
        (lf, lr, rf, rr) = spec.lines
        left = dataclasses.replace(left, forward=dataclasses.replace(left.forward, slope=lf[0], intercept=lf[1]),
                                   reverse=dataclasses.replace(left.reverse, slope=lr[0], intercept=lr[1]))
        right = dataclasses.replace(right, forward=dataclasses.replace(right.forward, slope=rf[0], intercept=rf[1]),
                                    reverse=dataclasses.replace(right.reverse, slope=rr[0], intercept=rr[1]))
    tau = spec.tau_s if spec.tau_s is not None else left.tau_s
    tau *= spec.tau_scale
    left = dataclasses.replace(left, tau_s=tau)
    right = dataclasses.replace(right, tau_s=tau)
    changes["left_motor"], changes["right_motor"] = left, right
    return dataclasses.replace(plant, **changes)


def nominal_plant(profile: str, terrain: str = "mat", seed: int = 1) -> PlantSpec:
    return PlantSpec(profile, terrain, None, int(seed))


def monte_carlo_plants(profiles: tuple[str, ...] | list[str], size: int = DEFAULT_MC_SIZE, seed: int = 1,
                       terrains: tuple[str, ...] = DEFAULT_TERRAINS,
                       batteries: tuple[float, ...] = BATTERY_LEVELS) -> list[PlantSpec]:
    """`size` plants drawn from `seed`: every (profile, terrain, battery)
    combination in turn (so each is covered, the low battery on sand on
    each robot included, as soon as size >= their number), each with its
    own noise seed and motor time constant drawn at random."""
    if size < 1:
        raise ValueError(f"a Monte Carlo set needs at least 1 plant, got {size}")
    if not profiles:
        raise ValueError("a Monte Carlo set needs at least one profile")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x7475_6E65]))  # "tune"
    grid = list(itertools.product(profiles, terrains, batteries))
    out = []
    for k in range(size):
        profile, terrain, battery = grid[k % len(grid)]
        plant_seed = int(rng.integers(0, 2**62))
        tau_scale = float(rng.uniform(*TAU_SCALE_RANGE))
        out.append(PlantSpec(str(profile), terrain, float(battery), plant_seed, round(tau_scale, 6)))
    return out


__all__ = ["BATTERY_LEVELS", "DEFAULT_MC_SIZE", "DEFAULT_TERRAINS", "LOW_BATTERY", "PlantSpec", "build_plant",
           "cached_profile", "monte_carlo_plants", "nominal_plant", "profile_name"]
