"""Speed of the simulator (the issue's benchmark; run by `make bench`).

1. The full plant: a 60 s run of mbot-105 with everything on (1 kHz physics,
   the core at the profile's 50 Hz in frame_advanced, gyro noise, bias walk and
   quantisation, loop jitter, battery, rubbing, an 8 m walled arena, a terrain
   change to sand at 30 s and a gyro freeze at 45 s), one C call through
   botlab.sim: simulated seconds per wall second (goal: >= 20,000, i.e. a 60 s
   run in <= 3 ms).  Best of N runs.
2. The same wheel-speed loop (first-order motor and PID) simulated with
   python-control's input_output_response: a discrete 1 kHz motor (the same
   exact exponential step and deadband) and the report's wheel PID (Kp 1.2,
   Ki 0.4, Kd 0.001 with a 20 Hz derivative filter, feed-forward from the
   line) updating every 20th step, 60 s.  Printed with the ratio (goal >= 100).
3. The C benchmark executable (sim/bench/bench_sim.c) when it is built.

    python bench/bench_sim.py [--runs N] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DURATION_S = 60.0


def arena(cells: int = 16):
    from botlab.experiments.maze.world import parse_maze

    rows = ["#" * cells]
    for r in range(1, cells - 1):
        row = [" "] * cells
        row[0] = row[-1] = "#"
        rows.append("".join(row))
    rows.append("#" * cells)
    # S on the fourth row from the bottom (y = 2.25 m), G somewhere free
    s_row = cells - 5
    rows[s_row] = rows[s_row][:8] + "S" + rows[s_row][9:]
    rows[2] = rows[2][:3] + "G" + rows[2][4:]
    return parse_maze("# cell_m: 0.5\n" + "\n".join(rows) + "\n", "bench-arena")


def full_plant(runs: int) -> dict:
    from botlab.core.drive import DriveCommand
    from botlab.robot.profile import load_profile
    from botlab.sim import Schedule, Simulator, read_plant

    profile = load_profile("mbot-105")
    plant = read_plant(profile)
    plant = replace(plant, left_rub=replace(plant.left_rub, force_n=0.3, mean_interval_s=3.0, mean_duration_s=0.4))
    sim = Simulator(profile, seed=1, plant=plant, maze=arena())
    schedule = (Schedule()
                .hold(0.0, DURATION_S, DriveCommand.body("frame_advanced", 0.3, 0.2))
                .terrain(30.0, "sand")
                .imu_fault(45.0, "freeze"))
    best = math.inf
    total = 0.0
    log = None
    for _ in range(runs):
        t0 = time.perf_counter()
        log = sim.run(DURATION_S, schedule)
        dt = time.perf_counter() - t0
        best = min(best, dt)
        total += dt
    assert log is not None
    return {
        "runs": runs, "rows": len(log), "best_run_s": best, "mean_run_s": total / runs,
        "sim_s_per_wall_s": DURATION_S / best, "ns_per_physics_step": best / (DURATION_S * 1000.0) * 1e9,
        "collisions": int(log.collisions[-1]), "final_x_m": float(log.x_m[-1]),
    }


def wheel_loop_botlab(runs: int) -> dict:
    """The same wheel loop in botlab: one wheel-speed set-point, wheel_pid."""
    from botlab.core.drive import DriveCommand
    from botlab.robot.profile import load_profile
    from botlab.sim import Schedule, Simulator

    sim = Simulator(load_profile("mbot-105"), seed=1)
    schedule = Schedule().hold(0.0, DURATION_S, DriveCommand.wheels("wheel_pid", 0.3, 0.3))
    best = math.inf
    for _ in range(runs):
        t0 = time.perf_counter()
        log = sim.run(DURATION_S, schedule)
        best = min(best, time.perf_counter() - t0)
    return {"best_run_s": best, "sim_s_per_wall_s": DURATION_S / best,
            "final_speed_m_s": float(log.measured_left_m_s[-1])}


def wheel_loop_python_control() -> dict:
    import control as ct

    dt = 0.001
    every = 20                     # the PID runs at 50 Hz
    slope, intercept, tau = 1.449, 0.0922, 0.1
    decay = math.exp(-dt / tau)
    kp, ki, kd, cutoff_hz = 1.2, 0.4, 0.001, 20.0
    period = dt * every
    alpha = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * period)

    def motor_update(t, x, u, params):
        v, duty = x[0], u[0]
        target = (duty - intercept) / slope if duty > intercept else 0.0
        return [target + (v - target) * decay]

    motor = ct.nlsys(motor_update, lambda t, x, u, p: x[:1], inputs=["duty"], outputs=["v"], states=1, dt=dt,
                     name="motor")

    # state: [integral, previous measurement, filtered derivative, held duty, step counter]
    def pid_update(t, x, u, params):
        integral, prev, dfilt, duty, count = x
        if int(round(count)) % every == 0:
            sp, v = u[0], u[1]
            e = sp - v
            integral = min(1.0, max(-1.0, integral + ki * e * period))
            dfilt = dfilt + alpha * ((-(v - prev) / period) - dfilt) if count > 0 else 0.0
            ff = slope * sp + intercept if sp > 0 else 0.0
            duty = min(1.0, max(-1.0, ff + kp * e + integral + kd * dfilt))
            prev = v
        return [integral, prev, dfilt, duty, count + 1.0]

    pid = ct.nlsys(pid_update, lambda t, x, u, p: x[3:4], inputs=["sp", "v"], outputs=["duty"], states=5, dt=dt,
                   name="pid")
    loop = ct.interconnect([motor, pid], connections=[["motor.duty", "pid.duty"], ["pid.v", "motor.v"]],
                           inplist=["pid.sp"], outlist=["motor.v"], dt=dt)
    t = np.arange(0.0, DURATION_S, dt)
    u = np.full_like(t, 0.3)
    t0 = time.perf_counter()
    response = ct.input_output_response(loop, t, u)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "sim_s_per_wall_s": DURATION_S / wall, "final_speed_m_s": float(response.outputs[-1]),
            "version": ct.__version__}


def c_benchmark(runs: int) -> dict | None:
    for build in ("build/c", "build/sim"):
        exe = ROOT / build / "sim" / "sim_bench"
        if exe.is_file():
            out = subprocess.run([str(exe), str(runs)], check=True, capture_output=True, text=True).stdout
            result = json.loads(out)
            result["executable"] = str(exe.relative_to(ROOT))
            return result
    return None


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=20, help="runs of the full plant; the best counts (default 20)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    result = {"machine": machine(), "duration_s": DURATION_S}
    result["full_plant"] = full_plant(args.runs)
    result["wheel_loop_botlab"] = wheel_loop_botlab(args.runs)
    try:
        result["wheel_loop_python_control"] = wheel_loop_python_control()
    except ImportError:
        result["wheel_loop_python_control"] = None
    result["c_bench"] = c_benchmark(30)
    pc = result["wheel_loop_python_control"]
    if pc is not None:
        result["ratio_full_plant_vs_python_control"] = result["full_plant"]["sim_s_per_wall_s"] / pc["sim_s_per_wall_s"]
        result["ratio_wheel_loop_vs_python_control"] = (result["wheel_loop_botlab"]["sim_s_per_wall_s"]
                                                       / pc["sim_s_per_wall_s"])
    if args.json:
        print(json.dumps(result))
        return 0
    fp, wl = result["full_plant"], result["wheel_loop_botlab"]
    print(f"machine: {result['machine']}")
    print(f"botlab.sim, full plant, 60 s run: best {fp['best_run_s'] * 1e3:.2f} ms (mean {fp['mean_run_s'] * 1e3:.2f}) "
          f"= {fp['sim_s_per_wall_s']:,.0f} sim s / wall s, {fp['ns_per_physics_step']:.1f} ns per physics step "
          f"(goal >= 20,000: {'met' if fp['sim_s_per_wall_s'] >= 20000 else 'NOT met'})")
    print(f"botlab.sim, wheel loop only (wheel_pid), 60 s: best {wl['best_run_s'] * 1e3:.2f} ms "
          f"= {wl['sim_s_per_wall_s']:,.0f} sim s / wall s")
    if pc is not None:
        print(f"python-control {pc['version']} input_output_response, wheel loop, 60 s: {pc['wall_s']:.2f} s "
              f"= {pc['sim_s_per_wall_s']:,.1f} sim s / wall s")
        print(f"ratio: full plant {result['ratio_full_plant_vs_python_control']:,.0f}x, "
              f"wheel loop {result['ratio_wheel_loop_vs_python_control']:,.0f}x faster (goal >= 100)")
    else:
        print("python-control not installed (the bench extra): no comparison", file=sys.stderr)
    if result["c_bench"] is not None:
        cb = result["c_bench"]
        print(f"C sim_bench ({cb['executable']}): best {cb['best_run_s'] * 1e3:.2f} ms = "
              f"{cb['sim_s_per_wall_s']:,.0f} sim s / wall s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
