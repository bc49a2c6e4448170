"""The board in the loop (run by `make bench`, never by the tests): botlab's board
image in the RP2040 emulator driving the simulator's plant (`botlab serve
--firmware`, docs/firmware.md "The board in the loop"), with botlab's own
commands as the host over the pseudo-terminal.  Figures and targets:

- the calibration fitted through the firmware (`calibrate --to-board
  --assume-polarity`) against the plant's true lines: within 1 % in slope and
  0.005 in intercept;
- a frame-advanced 0.5 m/s step (`step --board-control`): overshoot at most 5 %,
  settling within 0.3 s;
- the maze with --calibrate on every shipped world: it completes; per run the
  control pass in cycles (botlab_shim_pass: mean, worst), the stack's
  high-water mark and the link's frames lost;
- the pace: wall time per 20 s of board time, at most 2 minutes.

    python bench/bench_board_loop.py [--json] [--worlds NAME ...]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BOTLAB = str(Path(sys.executable).parent / "botlab")
ROBOT = "mbot-105"
SLOPE_MAX_REL, INTERCEPT_MAX = 0.01, 0.005
OVERSHOOT_MAX_PCT, SETTLING_MAX_S = 5.0, 0.3
WALL_PER_20_S_MAX = 120.0


def served_run(tmp: Path, argv: list[str]) -> tuple[dict, dict, float]:
    """One command against a fresh `serve --firmware` (as fast as it emulates,
    measuring, with the calibration `botlab serve --firmware` gives the board
    by default): its JSON result, the serve's summary, the wall time."""
    from botlab.mbot.board_calibration import self_calibration
    from botlab.mbot.serve_firmware import serve_firmware
    from botlab.robot.profile import load_profile

    link = tmp / "mbot"
    calibration = self_calibration(load_profile(ROBOT))
    with serve_firmware(link, ROBOT, 1, rate=math.inf, measure=True, calibration=calibration) as served:
        start_s, wall = served.plant.time_s, time.monotonic()
        proc = subprocess.Popen([BOTLAB, *argv, "--robot", ROBOT, "--link", f"serial:{link}", "--json"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        served.serve_until(lambda: proc.poll() is not None)
        out, err = proc.communicate()
        wall = time.monotonic() - wall
        board_s = served.plant.time_s - start_s
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"botlab {' '.join(argv)}: exit {proc.returncode}: {err[-2000:]}")
    summary = served.summary()
    summary["command_board_s"] = board_s
    return json.loads(out), summary, wall


def calibration(tmp: Path) -> dict:
    from botlab.calibration.store import load_calibration
    from botlab.robot.profile import load_profile
    from botlab.sim.plant import read_plant

    out = tmp / "cal.toml"
    _, summary, wall = served_run(tmp, ["calibrate", "--to-board", "--assume-polarity", "--out", str(out)])
    truth, fit = read_plant(load_profile(ROBOT)), load_calibration(out)
    lines = {}
    for side in ("left", "right"):
        for direction in ("forward", "reverse"):
            got, true = fit.lines[side][direction], getattr(getattr(truth, f"{side}_motor"), direction)
            lines[f"{side} {direction}"] = {"slope_rel": got.slope / true.slope - 1.0,
                                            "intercept_diff": got.intercept - true.intercept}
    worst_slope = max(abs(v["slope_rel"]) for v in lines.values())
    worst_intercept = max(abs(v["intercept_diff"]) for v in lines.values())
    return {"lines": lines, "worst_slope_rel": worst_slope, "worst_intercept": worst_intercept,
            "ok": worst_slope <= SLOPE_MAX_REL and worst_intercept <= INTERCEPT_MAX, "wall_s": wall,
            "board_s": summary["command_board_s"]}


def step(tmp: Path) -> dict:
    result, summary, wall = served_run(tmp, ["step", "--controller", "frame-advanced", "--board-control",
                                             "--vx", "0.5", "--duration", "2"])
    return {"overshoot_pct": result["overshoot_pct"], "settling_time_s": result["settling_time_s"],
            "frames_lost": result["link"]["frames_lost"], "wall_s": wall, "board_s": summary["command_board_s"],
            "ok": result["overshoot_pct"] <= OVERSHOOT_MAX_PCT and result["settling_time_s"] <= SETTLING_MAX_S}


def maze(tmp: Path, world: str) -> dict:
    result, summary, wall = served_run(tmp, ["maze", "--world", world, "--calibrate"])
    measured = summary["measurements"]["measurements"]
    pass_cycles = measured["pass"]
    return {"world": world, "completed": bool(result.get("completed")), "time_s": result.get("time_s"),
            "frames_lost": result.get("link", {}).get("frames_lost"),
            "pass_mean_cycles": pass_cycles.get("mean_cycles"), "pass_worst_cycles": pass_cycles.get("worst_cycles"),
            "passes": pass_cycles.get("passes"), "stack_high_water_bytes": measured["stack_high_water_bytes"],
            "wall_s": wall, "board_s": summary["command_board_s"]}


def main() -> int:
    from botlab.experiments.maze.world import shipped_worlds

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--worlds", nargs="*", default=None, help="shipped worlds to drive (default: all)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-board-loop-") as tmp_name:
        tmp = Path(tmp_name)
        figures = {"calibration": calibration(tmp), "step": step(tmp),
                   "mazes": [maze(tmp, w) for w in (args.worlds or shipped_worlds())]}
    runs = [figures["calibration"], figures["step"], *figures["mazes"]]
    board_s, wall_s = sum(r["board_s"] for r in runs), sum(r["wall_s"] for r in runs)
    figures["pace"] = {"board_s": board_s, "wall_s": wall_s, "wall_per_20_board_s": 20.0 * wall_s / board_s,
                       "ok": 20.0 * wall_s / board_s <= WALL_PER_20_S_MAX}
    ok = (figures["calibration"]["ok"] and figures["step"]["ok"] and figures["pace"]["ok"]
          and all(m["completed"] for m in figures["mazes"]))
    if args.json:
        print(json.dumps(figures, indent=1))
    else:
        c, s, p = figures["calibration"], figures["step"], figures["pace"]
        print(f"calibration through the firmware: slope within {100 * c['worst_slope_rel']:.2f} % "
              f"(target {100 * SLOPE_MAX_REL:g} %), intercept within {c['worst_intercept']:.4f} (target "
              f"{INTERCEPT_MAX:g})")
        print(f"frame-advanced 0.5 m/s step: overshoot {s['overshoot_pct']:.2f} % (target <= {OVERSHOOT_MAX_PCT:g}), "
              f"settling {s['settling_time_s']:.3f} s (target <= {SETTLING_MAX_S:g}), {s['frames_lost']} frames lost")
        for m in figures["mazes"]:
            print(f"maze {m['world']}: {'completed' if m['completed'] else 'NOT completed'} in {m['time_s']} s, "
                  f"{m['frames_lost']} frames lost; pass {m['pass_mean_cycles']:.0f} cycles mean, "
                  f"{m['pass_worst_cycles']:.0f} worst over {m['passes']} passes; stack high-water "
                  f"{m['stack_high_water_bytes']} B")
        print(f"pace: {p['board_s']:.1f} s of board time in {p['wall_s']:.1f} s of wall time: "
              f"{p['wall_per_20_board_s']:.1f} s per 20 s (target <= {WALL_PER_20_S_MAX:g})")
        print("all targets met" if ok else "TARGET MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
