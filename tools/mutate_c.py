#!/usr/bin/env python3
"""Deliberate bugs in the C core and the simulator, one at a time, against their GoogleTests.

Usage: python3 tools/mutate_c.py [--work DIR] [--only SUBSTRING] [--list]

The core and the simulator (core/, sim/, and the tests' shared header in
tests/c/) are copied into a scratch directory (default build/mutate-c), built
there once with a minimal CMake project (core and sim, tests on), and their
ctest run must pass.  Then each mutation of MUTATIONS below is applied to the
scratch copy -- never to the working tree --, the core and its tests rebuilt,
and `ctest` run: a failing test kills the mutant, a passing suite lets it
survive, and a mutant that does not compile (-Werror) is reported as not
viable and left out of the score.  Each mutation names one exact text that must
occur exactly once in its file, so a mutation made stale by an edit of the
source is reported as such instead of silently testing nothing.

Exit status 0 when the run completed (whatever the score); 1 on a set-up
failure (the clean build or the clean tests fail, a stale mutation).
The docs/reliability.md write-up judges the survivors.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutation:
    name: str
    file: str      # from the repository's root
    old: str
    new: str
    why: str       # the deliberate bug, in words


MUTATIONS = [
    # odometry.c
    Mutation("odometry-distance-sign", "core/src/odometry.c", "*distance_m = 0.5f * s_right_m + 0.5f * s_left_m;",
             "*distance_m = 0.5f * s_right_m - 0.5f * s_left_m;", "dd = (sR - sL)/2: sign of a term"),
    Mutation("odometry-dtheta-sign", "core/src/odometry.c", "*dtheta_rad = (s_right_m - s_left_m) / odo->effective_base_m;",
             "*dtheta_rad = (s_left_m - s_right_m) / odo->effective_base_m;", "heading increment sign flipped"),
    Mutation("odometry-left-factor-dropped", "core/src/odometry.c", "s_left_m = odo->cfg.left_radius_factor * arc_left_m;",
             "s_left_m = arc_left_m;", "UMBmark's left radius factor ignored"),
    Mutation("odometry-midpoint-as-euler", "core/src/odometry.c", "direction_rad = theta_rad + 0.5f * dtheta_rad;\n        length_m = distance_m;\n        break;\n    case BOTLAB_ODOMETRY_EXACT_ARC:",
             "direction_rad = theta_rad;\n        length_m = distance_m;\n        break;\n    case BOTLAB_ODOMETRY_EXACT_ARC:",
             "midpoint integrator uses the start heading"),
    Mutation("odometry-arc-chord-dropped", "core/src/odometry.c", ": distance_m * (sinf(half_rad) / half_rad);",
             ": distance_m * 1.0f;", "exact arc without its chord factor (= midpoint)"),
    Mutation("odometry-wrap-dropped", "core/src/odometry.c", "odo->pose.heading_rad = botlab_wrap_angle(theta_rad + dtheta_rad);",
             "odo->pose.heading_rad = theta_rad + dtheta_rad;", "heading never wrapped"),
    Mutation("odometry-overflow-check-y", "core/src/odometry.c", "if (!botlab_isfinite(x_m) || !botlab_isfinite(y_m) || !botlab_isfinite(unwrapped_rad)) {",
             "if (!botlab_isfinite(x_m) || !botlab_isfinite(unwrapped_rad)) {", "overflow of y not caught"),
    # pid.c
    Mutation("clamp-lower-limit-dropped", "core/src/internal.h", "return (x < lo) ? lo : ((x > hi) ? hi : x);",
             "return (x < lo) ? x : ((x > hi) ? hi : x);", "every clamp ignores its lower limit"),
    Mutation("pid-output-clamp-dropped", "core/src/pid.c", "const float o = botlab_clampf(u, c->out_min, c->out_max);",
             "const float o = u + 0.0f * c->out_min;", "output not saturated"),
    Mutation("pid-integral-band-flipped", "core/src/pid.c", "fabsf(e) > c->integral_band;", "fabsf(e) < c->integral_band;",
             "integral separation inverted"),
    Mutation("pid-integral-dt-dropped", "core/src/pid.c", "const float increment = separated ? 0.0f : c->ki * e * c->dt_s;",
             "const float increment = separated ? 0.0f : c->ki * e;", "integral gain not scaled by dt"),
    Mutation("pid-derivative-sign", "core/src/pid.c", "const float slope = (signal - pid->prev_signal) / c->dt_s;",
             "const float slope = (pid->prev_signal - signal) / c->dt_s;", "derivative sign flipped"),
    Mutation("pid-back-calculation-sign", "core/src/pid.c", "pid->tracking_gain * (o - u)", "pid->tracking_gain * (u - o)",
             "back-calculation winds up instead of down"),
    Mutation("pid-conditional-direction", "core/src/pid.c", "(u0 >= c->out_max && increment > 0.0f)",
             "(u0 >= c->out_max && increment < 0.0f)", "conditional integration stops the wrong way"),
    Mutation("pid-tracking-time-inverted", "core/src/pid.c", "tt = c->kp / c->ki; /* Ti */", "tt = c->ki / c->kp; /* Ti */",
             "tracking time Ti = ki/kp"),
    Mutation("nonnegative-zero-refused", "core/src/internal.h", "return (value < 0.0f) ? st_negative : BOTLAB_OK;",
             "return (value <= 0.0f) ? st_negative : BOTLAB_OK;", "a zero gain or time constant refused (boundary)"),
    # lowpass.c
    Mutation("lowpass-alpha-half-cutoff", "core/src/lowpass.c", "-expm1f(-k_two_pi * cfg->cutoff_hz * cfg->dt_s)",
             "-expm1f(-0.5f * k_two_pi * cfg->cutoff_hz * cfg->dt_s)", "cutoff halved"),
    Mutation("lowpass-update-sign", "core/src/lowpass.c", "lp->output + lp->alpha * (x - lp->output)",
             "lp->output + lp->alpha * (lp->output - x)", "filter runs away from the input"),
    Mutation("lowpass-nyquist-boundary", "core/src/lowpass.c", "cfg->cutoff_hz >= 0.5f / cfg->dt_s", "cfg->cutoff_hz > 0.5f / cfg->dt_s",
             "the Nyquist frequency itself accepted (boundary)"),
    # encoder.c
    Mutation("encoder-wrap-off-by-one", "core/src/encoder.c", "return -(int32_t)(UINT32_MAX - diff) - 1;",
             "return -(int32_t)(UINT32_MAX - diff);", "counter wrap one count off"),
    Mutation("encoder-plausible-slack-dropped", "core/src/encoder.c", "enc->cfg.max_speed_m_s * span_s / enc->m_per_count + 1.0f;",
             "enc->cfg.max_speed_m_s * span_s / enc->m_per_count + 0.0f;", "no one-count slack in the jump guard"),
    Mutation("encoder-held-span-dropped", "core/src/encoder.c", "const float span_s = enc->rejected ? enc->held_dt_s + measured_dt_s : measured_dt_s;",
             "const float span_s = enc->rejected ? measured_dt_s : measured_dt_s;", "a rejected sample's period forgotten"),
    Mutation("encoder-radius-dropped", "core/src/encoder.c", "arc_m = enc->cfg.wheel_radius_m * dphi_rad;", "arc_m = dphi_rad;",
             "arc without the wheel radius"),
    # wheel_calibration.c
    Mutation("calibration-direction-flipped", "core/src/wheel_calibration.c",
             "line = rim_speed_m_s > 0.0f ? &cal->cfg.forward : &cal->cfg.reverse;",
             "line = rim_speed_m_s < 0.0f ? &cal->cfg.forward : &cal->cfg.reverse;", "forward line used in reverse"),
    Mutation("calibration-deadband-boundary", "core/src/wheel_calibration.c", "if (duty > cal->cfg.forward.intercept) {",
             "if (duty >= cal->cfg.forward.intercept) {", "duty equal to the intercept (boundary)"),
    Mutation("calibration-zero-intercept-refused", "core/src/wheel_calibration.c", "if (!(cfg->forward.intercept >= 0.0f)) {",
             "if (!(cfg->forward.intercept > 0.0f)) {", "a zero forward intercept refused (boundary)"),
    # gyrodometry.c
    Mutation("gyrodometry-threshold-flipped", "core/src/gyrodometry.c", "if (!(fabsf(difference) <= g->threshold_rad)) {",
             "if (!(fabsf(difference) >= g->threshold_rad)) {", "gyro used when it agrees, odometry when not"),
    Mutation("gyrodometry-pending-sign", "core/src/gyrodometry.c", "dtheta += g->pending_rad;", "dtheta -= g->pending_rad;",
             "held provisional ticks subtracted"),
    # imu_health.c
    Mutation("imu-frozen-off-by-one", "core/src/imu_health.c", "if (mon->identical_count >= mon->cfg.frozen_count) enter_fault",
             "if (mon->identical_count > mon->cfg.frozen_count) enter_fault", "frozen declared one sample late"),
    Mutation("imu-rate-abs-dropped", "core/src/imu_health.c", "if (fabsf(gyro_z_rad_s) > mon->cfg.max_abs_rate_rad_s) {",
             "if (gyro_z_rad_s > mon->cfg.max_abs_rate_rad_s) {", "large negative rates accepted"),
    Mutation("imu-recover-off-by-one", "core/src/imu_health.c", "if (mon->good_count >= mon->cfg.recover_count) mon->state",
             "if (mon->good_count > mon->cfg.recover_count) mon->state", "recovery one sample late"),
    # gyro_bias.c
    Mutation("gyro-bias-settle-boundary", "core/src/gyro_bias.c", "if (b->still_ticks <= b->settle_ticks) return b->bias_rad_s;",
             "if (b->still_ticks < b->settle_ticks) return b->bias_rad_s;", "one settling tick too few"),
    Mutation("gyro-bias-update-sign", "core/src/gyro_bias.c", "b->bias_rad_s += a * (gyro_z_rad_s - b->bias_rad_s);",
             "b->bias_rad_s -= a * (gyro_z_rad_s - b->bias_rad_s);", "bias estimate runs away"),
    # drive.c
    Mutation("drive-duty-clamp-dropped", "core/src/drive.c", "botlab_clampf(duty, -1.0f, 1.0f) : 0.0f;",
             "botlab_clampf(duty, -1.0f, 2.0f) : 0.0f;", "duty above 1 reaches the motors"),
    Mutation("drive-wheel-split-sign", "core/src/drive.c", "*left_m_s = v_m_s - w_rad_s * half_base_m;",
             "*left_m_s = v_m_s + w_rad_s * half_base_m;", "a body command's left wheel turns the wrong way"),
    Mutation("drive-turn-rate-sign", "core/src/drive.c", "*w_rad_s = (right_m_s - left_m_s) / wheel_base_m;",
             "*w_rad_s = (left_m_s - right_m_s) / wheel_base_m;", "turn rate from the wheels' speeds: sign"),
    # path_follower.c
    Mutation("follower-ramp-doubled", "core/src/path_follower.c",
             "return prev + botlab_clampf(target - prev, -rate * dt_s, rate * dt_s);",
             "return prev + botlab_clampf(target - prev, -rate * dt_s, 2.0f * rate * dt_s);", "acceleration limit doubled"),
    Mutation("follower-brake-sign", "core/src/path_follower.c", "return sqrtf(h * h + 2.0f * rate * dist) - h;",
             "return sqrtf(h * h + 2.0f * rate * dist) + h;", "braking speed one step too high"),
    Mutation("follower-goal-tolerance-doubled", "core/src/path_follower.c", "goal->x_m, goal->y_m) <= cfg->goal_tolerance_m) {",
             "goal->x_m, goal->y_m) <= 2.0f * cfg->goal_tolerance_m) {", "goal declared reached twice as far"),
    Mutation("follower-lookahead-max-dropped", "core/src/path_follower.c",
             "cfg->min_lookahead_m, cfg->max_lookahead_m)\n", "cfg->min_lookahead_m, 1e9f)\n",
             "pursuit's lookahead unbounded"),
    # maneuver.c
    Mutation("maneuver-progress-projection-sign", "core/src/maneuver.c",
             "m->progress = (x_m - m->x0_m) * m->cos0 + (y_m - m->y0_m) * m->sin0;",
             "m->progress = (x_m - m->x0_m) * m->cos0 - (y_m - m->y0_m) * m->sin0;", "progress off the leg's line"),
    Mutation("maneuver-tolerance-doubled", "core/src/maneuver.c", "if (remaining < m->cfg.tolerance) {",
             "if (remaining < 2.0f * m->cfg.tolerance) {", "a leg declared done twice as early"),
    Mutation("maneuver-give-up-swapped", "core/src/maneuver.c",
             "m->cfg.give_up ? BOTLAB_MANEUVER_GAVE_UP : BOTLAB_MANEUVER_TIMED_OUT",
             "m->cfg.give_up ? BOTLAB_MANEUVER_TIMED_OUT : BOTLAB_MANEUVER_GAVE_UP", "give-up and time-out swapped"),
    Mutation("maneuver-heading-hold-sign", "core/src/maneuver.c",
             "botlab_wrap_angle(m->heading0_rad - heading_unwrapped_rad)",
             "botlab_wrap_angle(heading_unwrapped_rad - m->heading0_rad)", "heading hold turns away"),
    Mutation("maneuver-floor-dropped", "core/src/maneuver.c",
             "clampf_to(cfg->gain_per_s * remaining, floor_speed, cfg->top)",
             "clampf_to(cfg->gain_per_s * remaining, 0.0f * floor_speed, cfg->top)", "no floor speed near the end"),
    Mutation("maneuver-turn-sign-dropped", "core/src/maneuver.c", "out->wz_rad_s = sign * leg_speed(&m->cfg, remaining);",
             "out->wz_rad_s = leg_speed(&m->cfg, remaining);", "clockwise turns turn counter-clockwise"),
    # mbot_serial.c
    Mutation("mbot-header-checksum-off-by-one", "core/src/mbot_serial.c",
             "return (uint8_t)(255u - ((unsigned)len_lo + len_hi) % 256u);",
             "return (uint8_t)(254u - ((unsigned)len_lo + len_hi) % 256u);", "header checksum one off"),
    Mutation("mbot-payload-checksum-topic-dropped", "core/src/mbot_serial.c", "unsigned sum = (unsigned)topic_lo + topic_hi;",
             "unsigned sum = (unsigned)topic_lo + 0u * topic_hi;", "topic's high byte outside the checksum"),
    Mutation("mbot-int32-negative-off-by-one", "core/src/mbot_serial.c", "(int32_t)u : -(int32_t)(~u) - 1;",
             "(int32_t)u : -(int32_t)(~u);", "negative int32 one off"),
    Mutation("mbot-big-endian", "core/src/mbot_serial.c", "p[i] = (uint8_t)(v >> (8u * i));",
             "p[n_bytes - 1u - i] = (uint8_t)(v >> (8u * i));", "payload written big-endian"),
    Mutation("mbot-oversize-boundary", "core/src/mbot_serial.c", "if (len > max_payload) {",
             "if (len >= max_payload) {", "a frame filling the buffer refused (boundary)"),
    Mutation("mbot-compaction-dropped", "core/src/mbot_serial.c", "if (dec->capacity - dec->end < n && dec->start > 0) {",
             "if (dec->capacity - dec->end < n && dec->start > 0 && 0) {", "held bytes never moved to the front"),
    Mutation("mbot-topic-id-boundary", "core/src/mbot_serial.c",
             "if (topic_id > BOTLAB_MBOT_MAX_TOPIC_ID || payload_bytes > BOTLAB_MBOT_MAX_PAYLOAD_BYTES) {",
             "if (topic_id >= BOTLAB_MBOT_MAX_TOPIC_ID || payload_bytes > BOTLAB_MBOT_MAX_PAYLOAD_BYTES) {",
             "the highest topic id refused (boundary)"),
    Mutation("mbot-wrong-size-accepted", "core/src/mbot_serial.c",
             "} else if (frame->payload_bytes != topic->payload_bytes) {",
             "} else if (frame->payload_bytes > topic->payload_bytes) {", "a short payload accepted for its topic"),
    Mutation("mbot-resync-skips-a-byte", "core/src/mbot_serial.c", "    ++*counter;\n    ++dec->start;",
             "    ++*counter;\n    dec->start += 2;", "resynchronisation skips the byte after a bad FF"),
    # plan.c (the core's plan runner: the simulator's loop and the link host's)
    Mutation("plan-phase-ticks-off-by-one", "core/src/plan.c", "return plan->phase_ticks >= plan->phase_length;",
             "return plan->phase_ticks > plan->phase_length;", "every hold, lead and settle one tick long"),
    Mutation("plan-hold-not-streamed", "core/src/plan.c",
             "if (s->kind == BOTLAB_PLAN_HOLD) {\n        send(out, &s->command);\n    } else {",
             "if (s->kind == BOTLAB_PLAN_HOLD) {\n        (void)s;\n    } else {", "a hold's command sent once only"),
    Mutation("plan-wait-not-streamed", "core/src/plan.c", "out->keep_last = true;",
             "out->keep_last = false;", "a wait lets the command time out"),
    Mutation("plan-time-out-no-fault-stop", "core/src/plan.c",
             "if (s->kind == BOTLAB_PLAN_MANEUVER && outcome == BOTLAB_PLAN_TIMED_OUT) {",
             "if (s->kind == BOTLAB_PLAN_MANEUVER && outcome == BOTLAB_PLAN_GAVE_UP) {",
             "a timed-out leg goes on to the next step"),
    Mutation("plan-gave-up-as-timed-out", "core/src/plan.c", "case BOTLAB_MANEUVER_GAVE_UP: return BOTLAB_PLAN_GAVE_UP;",
             "case BOTLAB_MANEUVER_GAVE_UP: return BOTLAB_PLAN_TIMED_OUT;", "a give-up reported as a time-out"),
    Mutation("plan-abort-as-completed", "core/src/plan.c", "end_leg(plan, BOTLAB_PLAN_ABORTED, out);",
             "end_leg(plan, BOTLAB_PLAN_COMPLETED, out);", "an aborted path reported completed"),
    Mutation("plan-settle-stop-dropped", "core/src/plan.c",
             "body_command(s->command.mode, 0.0f, 0.0f);\n        send(out, &stop);\n    }\n    return false;",
             "body_command(s->command.mode, 0.0f, 0.0f);\n        (void)stop;\n    }\n    return false;",
             "settling not commanded to a stop"),
    Mutation("plan-duration-lead-dropped", "core/src/plan.c",
             "total += ((double)s->lead_ticks + 2.0) * period_s + limit_s + s->settle_s;",
             "total += limit_s + s->settle_s;", "the log sized without a leg's lead ticks"),
]

COPIED = ("core", "sim", "tests/c")  # what the scratch project builds and includes
CMAKE_PROJECT = """cmake_minimum_required(VERSION 3.20)
project(botlab_mutate C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(BOTLAB_BUILD_TESTS ON)
enable_testing()
find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(core)
add_subdirectory(sim)
"""


def run(cmd: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def stale_mutations(root: Path, mutations: list[Mutation]) -> list[str]:
    """Every mutation must still match its source exactly once."""
    counts = ((m, (root / m.file).read_text().count(m.old)) for m in mutations)
    return [f"{m.name}: {m.file} has the text {count} times" for m, count in counts if count != 1]


def build_and_test(work: Path, jobs: int) -> tuple[str, str]:
    """('ok' | 'build' | 'tests', output tail)."""
    built = run(["cmake", "--build", "build", "-j", str(jobs)], work)
    if built.returncode != 0:
        return "build", (built.stdout + built.stderr)[-2000:]
    try:
        tested = run(["ctest", "--test-dir", "build", "-j", str(jobs), "--timeout", "60"], work, timeout=900)
    except subprocess.TimeoutExpired:
        return "tests", "ctest timed out"
    return ("ok" if tested.returncode == 0 else "tests"), (tested.stdout + tested.stderr)[-2000:]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--work", default=str(ROOT / "build" / "mutate-c"), help="scratch directory")
    parser.add_argument("--only", default="", help="run the mutations whose name contains this")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--check", action="store_true",
                        help="only check that every mutation matches its source once (pytest runs this)")
    args = parser.parse_args()
    mutations = [m for m in MUTATIONS if args.only in m.name]
    if args.list:
        for m in mutations:
            print(f"{m.name:38s} {m.file}: {m.why}")
        return 0
    if args.check:
        stale = stale_mutations(ROOT, mutations)
        print("\n".join(stale) or f"{len(mutations)} mutations, none stale", file=sys.stderr if stale else sys.stdout)
        return 1 if stale else 0

    work = Path(args.work).resolve()
    if work in (ROOT, ROOT / "core", ROOT / "build"):
        print(f"refusing to use {work} as scratch", file=sys.stderr)
        return 1
    work.mkdir(parents=True, exist_ok=True)
    for tree in COPIED:
        if (work / tree).exists():
            shutil.rmtree(work / tree)
        shutil.copytree(ROOT / tree, work / tree, ignore=shutil.ignore_patterns("bench"))
    (work / "CMakeLists.txt").write_text(CMAKE_PROJECT)

    stale = stale_mutations(work, mutations)
    if stale:
        print("stale mutations (update tools/mutate_c.py):\n  " + "\n  ".join(stale), file=sys.stderr)
        return 1

    configured = run(["cmake", "-S", ".", "-B", "build", "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release"], work)
    if configured.returncode != 0:
        print(configured.stdout + configured.stderr, file=sys.stderr)
        return 1
    start = time.monotonic()
    status, tail = build_and_test(work, args.jobs)
    if status != "ok":
        print(f"the unmutated sources do not pass ({status}):\n{tail}", file=sys.stderr)
        return 1
    print(f"clean build and tests: {time.monotonic() - start:.1f} s; {len(mutations)} mutations", flush=True)

    results = {"killed": [], "survived": [], "not viable": []}
    for m in mutations:
        path = work / m.file
        original = path.read_text()
        path.write_text(original.replace(m.old, m.new))
        t0 = time.monotonic()
        try:
            status, tail = build_and_test(work, args.jobs)
        finally:
            path.write_text(original)
            os.utime(path)  # newer than the mutant's objects: the next build recompiles it
        verdict = {"ok": "survived", "tests": "killed", "build": "not viable"}[status]
        results[verdict].append(m)
        print(f"{verdict:10s} {m.name:38s} ({time.monotonic() - t0:4.1f} s) {m.why}", flush=True)

    killed, survived = len(results["killed"]), len(results["survived"])
    viable = killed + survived
    print()
    print(f"C core mutation score: {killed}/{viable} killed"
          + (f" ({100.0 * killed / viable:.0f} %)" if viable else "")
          + f"; {len(results['not viable'])} not viable (did not compile)")
    for m in results["survived"]:
        print(f"  survived: {m.name} ({m.file}): {m.why}")
    for m in results["not viable"]:
        print(f"  not viable: {m.name} ({m.file})")
    # Leave the scratch copy as the source is, built.
    build_and_test(work, args.jobs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
