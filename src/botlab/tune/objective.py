"""What a gain set costs on a plant: the report's step set-points
(botlab.robot.steps) run in the simulator, scored by ITAE with penalties, and a
stability margin.

The wheel loop ("wheel") is scored on the forward speeds as wheel speeds, forward
and in reverse; the frame loop ("frame") on those speeds and the turn rates.  The
cost is J = sum ITAE + W_OVERSHOOT sum max(0, overshoot - 5 %) + W_SATURATION s_sat
+ W_NOISE n, on the simulator's truth of what the loop controls; an unstable or
non-finite response costs +inf, and so do gains whose discrete loop on the
identified FOPDTs has a gain margin below 2 or a phase margin below 35 degrees
(not simulated).  The step sets, each term and the margin: docs/tuning.md,
"3. The objective and its penalties"."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from botlab.core.drive import DriveCommand, DriveGains, LoopGains
from botlab.robot.config import firmware_config
from botlab.robot.steps import REPORT_ANGULAR_STEPS, REPORT_LINEAR_STEPS
from botlab.sim.log import SimLog
from botlab.sim.schedule import Schedule
from botlab.sim.simulator import Simulator
from botlab.tune.identify import Fopdt
from botlab.tune.plants import PlantSpec, build_plant, cached_profile

LOOPS = ("wheel", "frame")
LOOP_MODES = {"wheel": "wheel-pid", "frame": "frame-advanced"}
# which DriveGains loops a tune of each loop changes
TUNED_LOOPS = {"wheel": ("left_wheel", "right_wheel"), "frame": ("forward", "turn")}

OVERSHOOT_LIMIT_PCT = 5.0
W_OVERSHOOT = 0.05         # per % of overshoot above the limit, summed over steps (s^2 per %)
W_SATURATION = 0.02        # per second of saturated duty (s^2 per s)
W_NOISE = 2.0              # per unit of RMS duty change per tick (s^2 per duty)
GAIN_MARGIN_MIN = 2.0
PHASE_MARGIN_MIN_DEG = 35.0
UNSTABLE_STD_FRACTION = 0.10
UNSTABLE_STD_FLOOR = 0.01

LEAD_S = 0.3
REST_S = 0.7
RESEND_S = 0.5             # the commands are re-sent (the firmware's 1 s timeout)


@dataclass(frozen=True)
class StepSpec:
    vx_m_s: float
    wz_rad_s: float
    duration_s: float

    @property
    def quantity(self) -> str:
        return "v" if self.vx_m_s != 0.0 else "w"


REPORT_STEPS: tuple[StepSpec, ...] = (
    *(StepSpec(v, 0.0, d) for v, d in REPORT_LINEAR_STEPS),
    *(StepSpec(0.0, w, d) for w, d in REPORT_ANGULAR_STEPS),
)
# The wheel loop's set: the report's forward speeds as wheel speeds, forward
# and in reverse (one PID serves both directions of its motor).
WHEEL_STEPS: tuple[StepSpec, ...] = (
    *(StepSpec(v, 0.0, d) for v, d in REPORT_LINEAR_STEPS),
    *(StepSpec(-v, 0.0, d) for v, d in REPORT_LINEAR_STEPS),
)
LOOP_STEPS = {"wheel": WHEEL_STEPS, "frame": REPORT_STEPS}


@dataclass(frozen=True)
class EvalContext:
    """What every evaluation shares (shipped once to each worker)."""

    loop: str
    plants: tuple[PlantSpec, ...]
    base_gains: DriveGains                      # the loops the tune leaves alone come from here
    calibrations: dict = field(default_factory=dict)  # profile -> Calibration or None
    steps: tuple[StepSpec, ...] = WHEEL_STEPS     # LOOP_STEPS[loop]


@dataclass(frozen=True)
class StepResponse:
    """One step of one controlled variable, for plotting: t from the command."""

    label: str
    t_s: np.ndarray
    setpoint: float
    y: np.ndarray
    duty: np.ndarray


@dataclass(frozen=True)
class PlantScore:
    cost: float
    itae: float
    overshoot_pct: float           # the largest over the steps
    saturation_s: float
    duty_noise: float
    stable: bool
    responses: tuple[StepResponse, ...] = ()

    def as_dict(self) -> dict:
        return {"cost": self.cost, "itae": self.itae, "overshoot_pct": self.overshoot_pct,
                "saturation_s": self.saturation_s, "duty_noise": self.duty_noise, "stable": self.stable}


INFEASIBLE = PlantScore(math.inf, math.inf, math.inf, math.inf, math.inf, False)


def with_loop_gains(base: DriveGains, loop: str, loops: dict[str, LoopGains]) -> DriveGains:
    """base with the tuned loops replaced (loops: DriveGains field -> LoopGains)."""
    unknown = set(loops) - set(TUNED_LOOPS[loop])
    if unknown:
        raise ValueError(f"the {loop} loop tunes {TUNED_LOOPS[loop]}, not {sorted(unknown)}")
    return dataclasses.replace(base, **loops)


# ------------------------------------------------------------------ the run

@lru_cache(maxsize=8)
def step_schedule(loop: str, steps: tuple[StepSpec, ...]) -> tuple[Schedule, tuple[float, ...], float]:
    """The steps one after the other: (schedule, command times, duration)."""
    mode = LOOP_MODES[loop]
    schedule = Schedule()
    t, starts = LEAD_S, []
    for step in steps:
        starts.append(t)
        schedule.hold(t, t + step.duration_s, DriveCommand.body(mode, step.vx_m_s, step.wz_rad_s), every_s=RESEND_S)
        t += step.duration_s
        schedule.command(t, DriveCommand.body(mode, 0.0, 0.0))
        t += REST_S
    return schedule, tuple(starts), t


def simulate(spec: PlantSpec, gains: DriveGains, context: EvalContext) -> SimLog:
    profile = cached_profile(spec.profile)
    firmware = firmware_config(profile, context.calibrations.get(spec.profile), gains=gains)
    schedule, _, duration = step_schedule(context.loop, context.steps)
    return Simulator(profile, spec.seed, firmware=firmware, plant=build_plant(spec)).run(duration, schedule)


def rim_speeds(log: SimLog, radii_m: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Each wheel's true rim speed averaged over each control period: the
    wheel's angle change times its true radius over the tick's time, what
    an encoder of infinite resolution would measure (0 on the first row)."""
    t = log.time_s
    out = []
    for angle, radius in ((log.wheel_angle_left_rad, radii_m[0]), (log.wheel_angle_right_rad, radii_m[1])):
        speed = np.zeros_like(angle)
        speed[1:] = np.diff(angle) * radius / np.diff(t)
        out.append(speed)
    return out[0], out[1]


def _controlled(log: SimLog, loop: str, quantity: str, wheel_base_m: float,
                radii_m: tuple[float, float]) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, set-point column, truth) of each variable the loop controls in a step."""
    left, right = rim_speeds(log, radii_m)
    if loop == "wheel":
        return [("left", log.setpoint_left_m_s, left), ("right", log.setpoint_right_m_s, right)]
    if quantity == "v":
        return [("v", log.v_target_m_s, 0.5 * (left + right))]
    return [("w", log.w_target_rad_s, (right - left) / wheel_base_m)]


def score_log(log: SimLog, context: EvalContext, wheel_base_m: float, radii_m: tuple[float, float],
              keep: bool = False) -> PlantScore:
    """The cost of one run of the step set (module docstring)."""
    data = log.data
    if not np.all(np.isfinite(data)):
        return INFEASIBLE
    _, starts, _ = step_schedule(context.loop, context.steps)
    t = log.time_s
    dt = float(np.median(np.diff(t)))
    duty = np.stack([log.duty_left, log.duty_right])
    itae = excess = saturated = 0.0
    overshoot = 0.0
    noise_sq, noise_n = 0.0, 0
    stable = True
    responses = []
    for step, t0 in zip(context.steps, starts):
        rows = (t >= t0) & (t < t0 + step.duration_s)
        tau = t[rows] - t0
        d = duty[:, rows]
        saturated += float(np.count_nonzero(np.any(np.abs(d) >= 0.999, axis=0))) * dt
        half = tau >= 0.5 * step.duration_s
        changes = np.diff(d[:, half], axis=1)
        noise_sq += float(np.sum(changes ** 2))
        noise_n += changes.size
        for name, setpoint, truth in _controlled(log, context.loop, step.quantity, wheel_base_m, radii_m):
            r = float(setpoint[rows][-1])
            y = truth[rows]
            if r == 0.0:
                continue
            e = np.abs(r - y)
            itae += float(np.sum(tau * e) * dt) / abs(r)
            os_pct = max(0.0, 100.0 * (float(np.max(y / r)) - 1.0))
            overshoot = max(overshoot, os_pct)
            excess += max(0.0, os_pct - OVERSHOOT_LIMIT_PCT)
            if float(np.std(y[half])) > UNSTABLE_STD_FRACTION * abs(r) + UNSTABLE_STD_FLOOR:
                stable = False
            if keep:
                responses.append(StepResponse(f"{name} {'v' if step.quantity == 'v' else 'w'}="
                                              f"{step.vx_m_s or step.wz_rad_s:.4g}", tau.copy(), r, y.copy(),
                                              d.copy()))
    noise = math.sqrt(noise_sq / noise_n) if noise_n else 0.0
    cost = itae + W_OVERSHOOT * excess + W_SATURATION * saturated + W_NOISE * noise
    if not stable or not math.isfinite(cost):
        cost = math.inf
    return PlantScore(cost, itae, overshoot, saturated, noise, stable, tuple(responses))


def evaluate_plant(spec: PlantSpec, gains: DriveGains, context: EvalContext, keep: bool = False) -> PlantScore:
    """One plant, one gain set: the step set simulated and scored."""
    try:
        log = simulate(spec, gains, context)
    except ValueError:
        return INFEASIBLE  # gains the core refuses (beyond its validated ranges)
    base = cached_profile(spec.profile).geometry.wheel_base_m
    plant = build_plant(spec)
    return score_log(log, context, base, (plant.left_wheel_radius_m, plant.right_wheel_radius_m), keep)


def evaluate_indices(context: EvalContext, gains: DriveGains, indices: tuple[int, ...] | range,
                     keep: bool = False) -> list[PlantScore]:
    """The plants context.plants[i] for i in indices, in that order (a pool task)."""
    return [evaluate_plant(context.plants[i], gains, context, keep) for i in indices]


# ------------------------------------------------------------------ margins

def pid_frequency_response(g: LoopGains, dt_s: float, omega: np.ndarray) -> np.ndarray:
    """C(e^{j w T}) of the core's discrete PID (pid.h): kp + ki T / (1 - z^-1)
    + kd (1 - z^-1) / T through the derivative's low-pass alpha / (1 - (1 - alpha) z^-1)."""
    z1 = np.exp(-1j * omega * dt_s)  # z^-1
    alpha = 1.0 - math.exp(-2.0 * math.pi * g.d_cutoff_hz * dt_s) if g.d_cutoff_hz > 0.0 else 1.0
    lowpass = alpha / (1.0 - (1.0 - alpha) * z1)
    return g.kp + g.ki * dt_s / (1.0 - z1) + g.kd * (1.0 - z1) / dt_s * lowpass


def loop_margins(g: LoopGains, model: Fopdt, dt_s: float) -> tuple[float, float]:
    """(gain margin, phase margin in degrees) of the PID around the model,
    its dead time plus dt/2 for the zero-order hold; inf where the loop has
    no crossing below Nyquist."""
    omega = np.logspace(-2, math.log10(math.pi / dt_s), 4000)
    theta = model.dead_time_s + 0.5 * dt_s
    plant = model.gain_m_s_per_duty * np.exp(-1j * omega * theta) / (1.0 + 1j * omega * model.tau_s)
    loop = pid_frequency_response(g, dt_s, omega) * plant
    magnitude = np.abs(loop)
    phase = np.unwrap(np.angle(loop))
    gm = math.inf
    below = np.nonzero(phase <= -math.pi)[0]
    if below.size:
        k = int(below[0])
        if k == 0:
            gm = 0.0
        else:  # interpolate the -180 degree crossing
            f = (-math.pi - phase[k - 1]) / (phase[k] - phase[k - 1])
            gm = 1.0 / float(magnitude[k - 1] + f * (magnitude[k] - magnitude[k - 1]))
    pm = math.inf
    crossings = np.nonzero((magnitude[:-1] >= 1.0) & (magnitude[1:] < 1.0))[0]
    if crossings.size:
        k = int(crossings[-1])
        f = (magnitude[k] - 1.0) / (magnitude[k] - magnitude[k + 1])
        pm = math.degrees(float(phase[k] + f * (phase[k + 1] - phase[k])) + math.pi)
    return gm, pm


def margins_ok(gm: float, pm: float) -> bool:
    return gm >= GAIN_MARGIN_MIN and pm >= PHASE_MARGIN_MIN_DEG


__all__ = ["EvalContext", "GAIN_MARGIN_MIN", "INFEASIBLE", "LOOPS", "LOOP_STEPS", "WHEEL_STEPS", "PHASE_MARGIN_MIN_DEG", "PlantScore",
           "REPORT_STEPS", "StepResponse", "StepSpec", "TUNED_LOOPS", "evaluate_indices", "evaluate_plant",
           "loop_margins", "margins_ok", "pid_frequency_response", "score_log", "simulate", "with_loop_gains"]
