"""The tuning experiment of the lab: the wheel loop tuned by measurement
(botlab.tune, docs/tuning.md) on the lab's calibrated robot, nominally and
robustly, then the report's gains, the tuned and the robust ones each run
on mbot-105 and mbot-26 on the mat and on sand.

The lab's budget is smaller than ``botlab tune``'s default (LAB_EVALUATIONS
evaluations instead of 60, a Monte Carlo set of LAB_MC_SIZE plants, one of
each robot, terrain and battery level, instead of 200), so that the whole
lab stays within seconds; ``botlab tune`` is the command for gains to keep.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from botlab.calibration.store import Calibration
from botlab.robot.profile import RobotProfile
from botlab.tune import EvalContext, PlantScore, PlantSpec, TuneResult, evaluate_plant, profile_ref, tune
from botlab.tune.objective import LOOP_STEPS

LAB_EVALUATIONS = 20
LAB_MC_SIZE = 24          # 2 robots x 3 terrains x 4 battery levels: each combination once
GAIN_SETS = ("report", "tuned", "robust")


@dataclass(frozen=True)
class TuningRun:
    robot: str
    tuned: TuneResult
    robust: TuneResult
    plants: tuple[PlantSpec, ...]
    scores: dict[str, list[PlantScore]] = field(repr=False)  # gain set -> per plant, with the responses


def section_plants(profiles: dict[str, RobotProfile], robot: str, seed: int) -> tuple[PlantSpec, ...]:
    """The robot on the mat and on sand, and every other shipped robot on the mat."""
    plants = [PlantSpec(profile_ref(profiles[robot]), "mat", None, seed),
              PlantSpec(profile_ref(profiles[robot]), "sand", None, seed)]
    plants += [PlantSpec(profile_ref(p), "mat", None, seed) for name, p in profiles.items() if name != robot]
    return tuple(plants)


def run_tuning(profiles: dict[str, RobotProfile], robot: str, calibrations: dict[str, Calibration | None], *,
               seed: int = 1, evaluations: int = LAB_EVALUATIONS, mc_size: int = LAB_MC_SIZE) -> TuningRun:
    profile = profiles[robot]
    calibration = calibrations.get(robot)
    tuned = tune(profile, "wheel", calibration=calibration, seed=seed, max_evaluations=evaluations)
    robust = tune(profile, "wheel", calibration=calibration, seed=seed, max_evaluations=evaluations,
                  robust=tuple(profile_ref(p) for p in profiles.values()), mc_size=mc_size)
    plants = section_plants(profiles, robot, seed)
    refs = {profile_ref(p): calibrations.get(name) for name, p in profiles.items()}
    scores = {}
    for name, gains in zip(GAIN_SETS, (tuned.before, tuned.gains, robust.gains)):
        context = EvalContext("wheel", plants, gains, refs, LOOP_STEPS["wheel"])
        scores[name] = [evaluate_plant(spec, gains, context, keep=True) for spec in plants]
    return TuningRun(profile.name, tuned, robust, plants, scores)


__all__ = ["GAIN_SETS", "LAB_EVALUATIONS", "LAB_MC_SIZE", "TuningRun", "run_tuning", "section_plants"]
