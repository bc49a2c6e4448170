"""The whole tune: identify, start from SIMC, refine in the simulator
(docs/tuning.md, which details each step).

1. Identify (identify.py): a FOPDT per wheel and direction from duty steps on the
   robot; for the frame loop also its forward and turn steps with the wheel loops closed.
2. Start (simc.py): SIMC on each wheel's conservative envelope of its two directions.
3. Refine (objective.py): Nelder-Mead on the logarithms of multipliers of the
   start's gains, the derivative filter and tracking time set again by rule; the
   cost is the nominal plant's or, robust, the worst over a Monte Carlo set
   (plants.py) of each plant's ITAE relative to its start (``robust_cost``).
4. The result is the refined gains if they beat the robot's present ones on the
   same cost, else those; validated by the core and found stable on every plant
   and within the margins before anything may write them."""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from botlab.calibration.store import Calibration
from botlab.core.drive import DriveCommand, DriveGains, LoopGains
from botlab.robot.config import drive_config, firmware_config
from botlab.robot.profile import RobotProfile, load_profile, resolve_profile_path
from botlab.robot.protocol import Robot, RobotFactory, Telemetry
from botlab.tune.identify import (DIRECTIONS, WHEELS, Fopdt, NoResponse, WheelModels, drive_steps, fit_fopdt,
                                  fit_steps)
from botlab.tune.objective import (LOOP_STEPS, LOOPS, TUNED_LOOPS, EvalContext, PlantScore, loop_margins,
                                   margins_ok, with_loop_gains)
from botlab.tune.plants import DEFAULT_MC_SIZE, PlantSpec, monte_carlo_plants
from botlab.tune.pool import Evaluator
from botlab.tune.simc import derivative_cutoff_hz, simc_gains, tau_c_rule, tracking_time_s

DEFAULT_MAX_EVALUATIONS = 60
INITIAL_STEP = 0.5            # the first simplex: each multiplier x e^0.5 (1.65)
TAU_C_FACTORS = (1.0, 2.0, 4.0, 8.0)
FRAME_STEP_V_M_S = 0.25
FRAME_STEP_W_RAD_S = math.pi / 2
FRAME_STEP_S = 1.5


class TuneFailed(RuntimeError):
    """No gains fit to write: unstable, outside the margins or refused by the core."""


@dataclass(frozen=True)
class TuneResult:
    robot: str
    loop: str
    terrain: str
    robust_profiles: tuple[str, ...]
    gains: DriveGains                 # what to write
    before: DriveGains                # what the robot had
    simc: DriveGains                  # the rule's start
    itae_before: float                # on the nominal plant (objective.py's ITAE, s^2)
    itae_simc: float
    itae_after: float
    overshoot_before_pct: float
    overshoot_after_pct: float
    cost_before: float
    cost_after: float
    improved: bool                    # False: the refined gains did not beat `before`; gains == before
    margins: dict                     # wheel -> direction -> {gain_margin, phase_margin_deg} (wheel loop)
    fit: WheelModels
    frame_fit: dict = field(default_factory=dict)  # "forward"/"turn" -> Fopdt (frame loop)
    plants: int = 1
    robust_worst_overshoot_pct: float | None = None
    robust_all_stable: bool | None = None
    robust_worst_cost: float | None = None
    evaluations: int = 0
    wall_time_s: float = 0.0
    backend: str = "serial"
    workers: int = 1

    def loop_gains(self, gains: DriveGains | None = None) -> dict[str, dict[str, float]]:
        g = self.gains if gains is None else gains
        return {name: dataclasses.asdict(getattr(g, name)) for name in TUNED_LOOPS[self.loop]}

    def as_dict(self) -> dict:
        return {
            "robot": self.robot, "loop": self.loop, "terrain": self.terrain, "robust": list(self.robust_profiles),
            "gains": self.loop_gains(), "gains_before": self.loop_gains(self.before),
            "gains_simc": self.loop_gains(self.simc),
            "itae_before": self.itae_before, "itae_simc": self.itae_simc, "itae_after": self.itae_after,
            "itae_reduction_pct": 100.0 * (1.0 - self.itae_after / self.itae_before) if self.itae_before else None,
            "overshoot_before_pct": self.overshoot_before_pct, "overshoot_after_pct": self.overshoot_after_pct,
            "cost_before": self.cost_before, "cost_after": self.cost_after, "improved": self.improved,
            "margins": self.margins,
            "fit": self.fit.as_dict(), "frame_fit": {k: v.as_dict() for k, v in self.frame_fit.items()},
            "plants": self.plants, "robust_worst_overshoot_pct": self.robust_worst_overshoot_pct,
            "robust_all_stable": self.robust_all_stable,
            "robust_worst_cost": self.robust_worst_cost,
            "evaluations": self.evaluations, "wall_time_s": self.wall_time_s, "backend": self.backend,
            "workers": self.workers,
        }


# ------------------------------------------------------------------ identification

def envelope_model(models: WheelModels, wheel: str) -> Fopdt:
    """The wheel's conservative envelope: larger gain and dead time, shorter
    time constant of its two directions (one PID serves both)."""
    f, r = models.model(wheel, "forward"), models.model(wheel, "reverse")
    return Fopdt(max(f.gain_m_s_per_duty, r.gain_m_s_per_duty), min(f.tau_s, r.tau_s),
                 max(f.dead_time_s, r.dead_time_s), 0.0, max(f.residual_rms_m_s, r.residual_rms_m_s),
                 min(f.r2, r.r2), f.n_points + r.n_points)


def identify_frame(robot: Robot) -> dict[str, Fopdt]:
    """The frame loops' plant: a forward and a turn step with the wheel loops
    closed (WHEEL_PID), a FOPDT of the measured body velocity each."""
    return fit_frame_steps(drive_frame_steps(robot))


def drive_frame_steps(robot: Robot) -> list:
    runs = []
    for name, vx, wz, column in (("forward", FRAME_STEP_V_M_S, 0.0, "measured_v_m_s"),
                                 ("turn", 0.0, FRAME_STEP_W_RAD_S, "measured_w_rad_s")):
        robot.command(DriveCommand.body("wheel-pid", 0.0, 0.0))
        parts = [robot.advance(0.3)]
        t_step = robot.time_s
        robot.command(DriveCommand.body("wheel-pid", vx, wz))
        parts.append(robot.advance(FRAME_STEP_S))
        robot.command(DriveCommand.body("wheel-pid", 0.0, 0.0))
        robot.advance(0.7)
        runs.append((name, vx or wz, column, t_step, Telemetry.concat(parts)))
    return runs


def fit_frame_steps(runs: list) -> dict[str, Fopdt]:
    out = {}
    for name, step, column, t_step, log in runs:
        out[name] = fit_fopdt(log.time_s, log.columns[column], step, t_step)
    return out


def plant_lines_of(models: WheelModels, profile: RobotProfile) -> tuple[tuple[float, float], ...]:
    """Motor lines for the simulator from an identified model: slope 1/K, and
    the intercept that puts the step's final speed on the line."""
    from botlab.tune.identify import STEP_TO_DUTY

    lines = []
    for wheel in WHEELS:
        for direction, sign in (("forward", 1.0), ("reverse", -1.0)):
            m = models.model(wheel, direction)
            slope = 1.0 / m.gain_m_s_per_duty
            final_speed = m.y0_m_s + m.gain_m_s_per_duty * sign * (STEP_TO_DUTY - 0.3)
            intercept = sign * STEP_TO_DUTY - slope * final_speed
            intercept = min(max(intercept, 0.0), 0.9) if sign > 0 else max(min(intercept, 0.0), -0.9)
            lines.append((float(slope), float(intercept)))
    return tuple(lines)


# ------------------------------------------------------------------ gains

def _rule_loop(base: LoopGains, kp: float, ki: float, kd: float, dt_s: float, back_calculation: bool) -> LoopGains:
    """A loop with these gains, the derivative filter and tracking time by rule
    (tracking time 0, clamping, without back-calculation)."""
    td = kd / kp if kp > 0.0 else 0.0
    tt = tracking_time_s(kp, ki, kd, dt_s) if back_calculation else 0.0
    return dataclasses.replace(base, kp=float(kp), ki=float(ki), kd=float(kd),
                               d_cutoff_hz=float(derivative_cutoff_hz(td, dt_s)) if kd > 0.0 else base.d_cutoff_hz,
                               tracking_time_s=float(tt))


@dataclass(frozen=True)
class _Space:
    """Candidate gains from log multipliers of the start's gains."""

    loop: str
    start: dict[str, LoopGains]
    before: DriveGains
    dt_s: float
    back_calculation: bool = True   # the rule's tracking time, or clamping (tracking time 0)

    @property
    def dimension(self) -> int:
        return 3 if self.loop == "wheel" else 4

    def x_of(self, loops: dict[str, LoopGains]) -> np.ndarray:
        """The point of the space nearest to these loops' gains (the wheels'
        multipliers averaged in log; a zero gain at the space's edge)."""
        def log_ratio(value: float, start: float) -> float:
            return math.log(value / start) if value > 0.0 and start > 0.0 else -8.0

        if self.loop == "wheel":
            names = TUNED_LOOPS["wheel"]
            return np.array([np.mean([log_ratio(getattr(loops[n], k), getattr(self.start[n], k)) for n in names])
                             for k in ("kp", "ki", "kd")])
        return np.array([log_ratio(getattr(loops[n], k), getattr(self.start[n], k))
                         for n in TUNED_LOOPS["frame"] for k in ("kp", "ki")])

    def gains(self, x: np.ndarray) -> DriveGains:
        m = np.exp(np.clip(np.asarray(x, dtype=float), -8.0, 8.0))
        loops = {}
        if self.loop == "wheel":
            for name in TUNED_LOOPS["wheel"]:
                s = self.start[name]
                loops[name] = _rule_loop(s, s.kp * m[0], s.ki * m[1], s.kd * m[2], self.dt_s, self.back_calculation)
        else:
            for k, name in enumerate(TUNED_LOOPS["frame"]):
                s = self.start[name]
                loops[name] = _rule_loop(s, s.kp * m[2 * k], s.ki * m[2 * k + 1], 0.0, self.dt_s,
                                         self.back_calculation)
        return with_loop_gains(self.before, self.loop, loops)


def simc_start(loop: str, before: DriveGains, models: WheelModels, frame_models: dict[str, Fopdt],
               dt_s: float, tau_c_factor: float = 1.0) -> dict[str, LoopGains]:
    """SIMC's gains of the tuned loops, tau_c = tau_c_factor times the rule's."""
    start = {}
    if loop == "wheel":
        for wheel, name in zip(WHEELS, TUNED_LOOPS["wheel"]):
            model = envelope_model(models, wheel)
            s = simc_gains(model, dt_s, tau_c_s=tau_c_factor * tau_c_rule(model.dead_time_s, dt_s))
            start[name] = dataclasses.replace(getattr(before, name), kp=s.kp, ki=s.ki, kd=s.kd,
                                              d_cutoff_hz=s.d_cutoff_hz, tracking_time_s=s.tracking_time_s)
    else:
        for name in TUNED_LOOPS["frame"]:
            model = frame_models[name]
            s = simc_gains(model, dt_s, tau_c_s=tau_c_factor * tau_c_rule(model.dead_time_s, dt_s),
                           derivative=False)
            start[name] = dataclasses.replace(getattr(before, name), kp=s.kp, ki=s.ki, kd=0.0,
                                              tracking_time_s=s.tracking_time_s)
    return start


def wheel_margins(gains: DriveGains, models: WheelModels, dt_s: float) -> dict:
    out = {}
    for wheel, name in zip(WHEELS, TUNED_LOOPS["wheel"]):
        out[wheel] = {}
        for direction in DIRECTIONS:
            gm, pm = loop_margins(getattr(gains, name), models.model(wheel, direction), dt_s)
            out[wheel][direction] = {"gain_margin": gm, "phase_margin_deg": pm}
    return out


def _margins_hold(margins: dict) -> bool:
    return all(margins_ok(m["gain_margin"], m["phase_margin_deg"]) for w in margins.values() for m in w.values())


def validate_gains(profile: RobotProfile, calibration: Calibration | None, gains: DriveGains) -> None:
    """The core's validation of the drive with these gains (ValueError naming the field)."""
    from botlab.core.firmware import Firmware

    for loop in ("left_wheel", "right_wheel", "forward", "turn"):
        for name, value in dataclasses.asdict(getattr(gains, loop)).items():
            if not math.isfinite(value):
                raise ValueError(f"gains.{loop}.{name} is not finite ({value})")
    Firmware(firmware_config(profile, calibration, gains=gains))


# ------------------------------------------------------------------ the tune

def robust_cost(scores: list[PlantScore], reference_itae: list[float]) -> float:
    """The worst case over the plants of each one's ITAE relative to its
    reference ITAE plus its penalties: a plant whose set-points are out of
    reach (low battery on sand) does not outweigh the others by size, and
    overshoot, saturation and noise count where they occur."""
    return max((s.itae / r + (s.cost - s.itae)) if s.stable else math.inf for s, r in zip(scores, reference_itae))


def profile_ref(profile: RobotProfile | str) -> str:
    """A string every process loads the same profile from: the file's path."""
    if isinstance(profile, RobotProfile):
        return str(resolve_profile_path(profile.path))
    return str(resolve_profile_path(profile))


@dataclass(frozen=True)
class _Plant:
    """What identification found: the models, the gains the robot has, the plants."""

    models: WheelModels
    frame_models: dict[str, Fopdt]
    before: DriveGains
    plants: tuple[PlantSpec, ...]
    robust: bool


def _identify_and_plan(profile: RobotProfile, loop: str, calibration: Calibration | None, terrain: str, seed: int,
                       robust_refs: tuple[str, ...], mc_size: int, robot_factory: RobotFactory | None,
                       on_link: bool) -> _Plant:
    """Step 1: the identification steps through the Robot protocol (every
    step driven before any fit: identify.drive_steps), and the plants."""
    if robot_factory is None:
        from botlab.sim.robot import sim_robot_factory

        robot_factory = sim_robot_factory(profile)
    robot = robot_factory(firmware_config(profile, calibration), terrain=terrain, seed=seed)
    wheel_runs = drive_steps(robot)
    frame_runs = drive_frame_steps(robot) if loop == "frame" else []
    models = fit_steps(wheel_runs, source="robot" if on_link else "simulator")
    frame_models = fit_frame_steps(frame_runs) if loop == "frame" else {}
    nominal = PlantSpec(profile_ref(profile), terrain, None, int(seed))
    if on_link:  # the simulator's plant is the identified model
        nominal = dataclasses.replace(nominal, lines=plant_lines_of(models, profile),
                                      tau_s=float(np.mean([m.tau_s for m in models.all()])))
    plants = [nominal] + (monte_carlo_plants(robust_refs, mc_size, seed) if robust_refs else [])
    return _Plant(models, frame_models, drive_config(profile, calibration).gains, tuple(plants), bool(robust_refs))


class _Search:
    """Steps 2-3: the cost of candidate gains and the Nelder-Mead refinement,
    counting evaluations and keeping the best candidate seen."""

    def __init__(self, profile: RobotProfile, loop: str, calibration: Calibration | None, plant: _Plant,
                 evaluator: Evaluator, max_evaluations: int, report: Callable[[str, int, int], None]) -> None:
        self.profile, self.loop, self.calibration, self.plant = profile, loop, calibration, plant
        self.evaluator, self.max_evaluations, self.report = evaluator, max_evaluations, report
        self.total = max_evaluations + 3
        self.dt = profile.dt_s
        self.space = _Space(loop, simc_start(loop, plant.before, plant.models, plant.frame_models, self.dt),
                            plant.before, self.dt)
        self.evaluations = 0
        self.best: dict = {"gains": None, "f": math.inf, "scores": None}
        self.before_scores = evaluator.evaluate(plant.before)
        self.simc = self.space.gains(np.zeros(self.space.dimension))
        self.simc_scores = evaluator.evaluate(self.simc)
        # the robust cost's yardstick: each plant's ITAE with the rule's gains
        self.reference = [s.itae if math.isfinite(s.itae) and s.itae > 0.0 else 1.0 for s in self.simc_scores]
        report("SIMC start", 2, self.total)

    def scores_of(self, gains: DriveGains) -> list[PlantScore] | None:
        """None (cost +inf, not simulated) outside the margins or the core's ranges."""
        if self.loop == "wheel" and not _margins_hold(wheel_margins(gains, self.plant.models, self.dt)):
            return None
        try:
            validate_gains(self.profile, self.calibration, gains)
        except ValueError:
            return None
        self.evaluations += 1
        return self.evaluator.evaluate(gains)

    def aggregate(self, scores: list[PlantScore] | None) -> float:
        if scores is None:
            return math.inf
        return robust_cost(scores, self.reference) if self.plant.robust else scores[0].cost

    def objective(self, x: np.ndarray) -> float:
        gains = self.space.gains(x)
        scores = self.scores_of(gains)
        f = self.aggregate(scores)
        if f < self.best["f"]:
            self.best.update(gains=gains, f=f, scores=scores)
        self.report(f"refining ({self.evaluations} evaluations)", min(2 + self.evaluations, self.total - 1),
                    self.total)
        return f if math.isfinite(f) else 1e12

    def start_point(self) -> np.ndarray:
        """Where the simplex starts: the best of the rule's family (tau_c =
        theta, 2, 4 and 8 theta: SIMC's one knob, from tight to smooth) and
        the robot's own gains, each with the rule's tracking time and with
        clamping (back-calculation drains the integral against the feed-
        forward's excess in a saturated step, which can cost more than the
        windup it saves); within the budget: the rule's own start always,
        the rest while evaluations remain, one kept for the simplex."""
        p = self.plant
        candidates = [np.zeros(self.space.dimension)]
        candidates += [self.space.x_of(simc_start(self.loop, p.before, p.models, p.frame_models, self.dt,
                                                  tau_c_factor=f)) for f in TAU_C_FACTORS[1:]]
        candidates.append(self.space.x_of({name: getattr(p.before, name) for name in TUNED_LOOPS[self.loop]}))
        tried = []
        for back_calculation in (True, False):
            self.space = dataclasses.replace(self.space, back_calculation=back_calculation)
            for k, x in enumerate(candidates):
                if tried and self.evaluations >= self.max_evaluations - 1:
                    break
                tried.append((self.objective(x), k, not back_calculation, back_calculation, x))
        _, _, _, back_calculation, x0 = min(tried, key=lambda item: item[:3])
        self.space = dataclasses.replace(self.space, back_calculation=back_calculation)
        return x0

    def refine(self) -> None:
        from scipy.optimize import minimize

        x0 = self.start_point()
        n = self.space.dimension
        simplex = np.vstack([x0] + [x0 + INITIAL_STEP * np.eye(n)[i] for i in range(n)])
        minimize(self.objective, x0, method="Nelder-Mead",
                 options={"maxfev": max(1, self.max_evaluations - self.evaluations), "initial_simplex": simplex,
                          "xatol": 0.01, "fatol": 1e-4})


def tune(profile: RobotProfile | str, loop: str = "wheel", *, calibration: Calibration | None = None,
         terrain: str = "mat", robust: tuple[str, ...] | list[str] | None = None, workers: int = 1,
         ray: str | None = None, seed: int = 1, max_evaluations: int = DEFAULT_MAX_EVALUATIONS,
         mc_size: int = DEFAULT_MC_SIZE, robot_factory: RobotFactory | None = None, on_link: bool = False,
         progress: Callable[[str, int, int], None] | None = None) -> TuneResult:
    """Tunes one loop of the robot (module docstring).  robot_factory: where
    the identification steps run (default: the simulator of the profile);
    on_link: the robot is real, so the simulator's plant is the identified
    model instead of the profile's [plant].  progress(title, done, total).
    Raises NoResponse (a wheel without encoder counts) or TuneFailed (no
    gains fit to write)."""
    started = time.perf_counter()
    if loop not in LOOPS:
        raise ValueError(f"unknown loop {loop!r}; valid: {', '.join(LOOPS)}")
    if not (isinstance(max_evaluations, int) and max_evaluations >= 1):
        raise ValueError(f"max_evaluations must be >= 1, got {max_evaluations!r}")
    profile = profile if isinstance(profile, RobotProfile) else load_profile(profile)
    report = progress or (lambda title, done, total: None)
    report("identifying the plant", 0, max_evaluations + 3)
    robust_refs = tuple(profile_ref(p) for p in (robust or ()))
    plant = _identify_and_plan(profile, loop, calibration, terrain, seed, robust_refs, mc_size, robot_factory,
                               on_link)
    context = EvalContext(loop, plant.plants, plant.before, {profile_ref(profile): calibration}, LOOP_STEPS[loop])
    with Evaluator(context, workers=workers, ray_address=ray) as evaluator:
        search = _Search(profile, loop, calibration, plant, evaluator, max_evaluations, report)
        search.refine()
    result = _result(profile, loop, terrain, calibration, plant, search, robust_refs)
    report("done", search.total, search.total)
    return dataclasses.replace(result, wall_time_s=time.perf_counter() - started, backend=evaluator.backend,
                               workers=evaluator.workers)


def _result(profile: RobotProfile, loop: str, terrain: str, calibration: Calibration | None, plant: _Plant,
            search: _Search, robust_refs: tuple[str, ...]) -> TuneResult:
    """Step 4: the refined gains if they beat the robot's, checked (stable on
    every plant, within the margins, validated by the core) before anything
    may write them."""
    cost_before = search.aggregate(search.before_scores)
    best = search.best
    improved = best["scores"] is not None and best["f"] < cost_before
    gains, scores = (best["gains"], best["scores"]) if improved else (plant.before, search.before_scores)
    if any(not s.stable for s in scores):
        raise TuneFailed(f"no gains stable on every plant: {sum(not s.stable for s in scores)} of {len(scores)} "
                         "unstable; nothing is written")
    margins = wheel_margins(gains, plant.models, profile.dt_s) if loop == "wheel" else {}
    if improved and margins and not _margins_hold(margins):
        raise TuneFailed("the tuned gains are outside the stability margins; nothing is written")
    validate_gains(profile, calibration, gains)
    cost_after = best["f"] if improved else cost_before
    before = search.before_scores[0]
    return TuneResult(
        robot=profile.name, loop=loop, terrain=terrain,
        robust_profiles=tuple(load_profile(p).name for p in robust_refs),
        gains=gains, before=plant.before, simc=search.simc,
        itae_before=before.itae, itae_simc=search.simc_scores[0].itae, itae_after=scores[0].itae,
        overshoot_before_pct=before.overshoot_pct, overshoot_after_pct=scores[0].overshoot_pct,
        cost_before=cost_before, cost_after=cost_after, improved=improved,
        margins=margins, fit=plant.models, frame_fit=plant.frame_models, plants=len(plant.plants),
        robust_worst_overshoot_pct=max(s.overshoot_pct for s in scores[1:]) if robust_refs else None,
        robust_all_stable=all(s.stable for s in scores) if robust_refs else None,
        robust_worst_cost=cost_after if robust_refs else None,
        evaluations=search.evaluations + 2)


def evaluate_gains(profile: RobotProfile | str, gain_sets: dict[str, DriveGains], plants: list[PlantSpec] | None = None,
                   *, loop: str = "wheel", calibration: Calibration | None = None, terrain: str = "mat", seed: int = 1,
                   keep_responses: bool = True) -> dict[str, list[PlantScore]]:
    """Each named gain set on each plant (default: the profile on terrain):
    the scores (ITAE, overshoot, saturation, duty noise, stability) and, with
    keep_responses, every step's response for plotting.  Serial: for a
    report section's handful of plants (a plant costs about 1.5 ms)."""
    from botlab.tune.objective import evaluate_plant

    ref = profile_ref(profile)
    specs = tuple(plants) if plants is not None else (PlantSpec(ref, terrain, None, int(seed)),)
    out = {}
    for name, gains in gain_sets.items():
        context = EvalContext(loop, specs, gains, {ref: calibration}, LOOP_STEPS[loop])
        out[name] = [evaluate_plant(spec, gains, context, keep_responses) for spec in specs]
    return out


__all__ = ["NoResponse", "TuneFailed", "TuneResult", "envelope_model", "evaluate_gains", "identify_frame",
           "plant_lines_of", "profile_ref", "tune", "validate_gains", "wheel_margins"]
