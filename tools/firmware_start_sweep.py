"""How the emulated firmware's responses vary with the pass the first command
lands on (docs/firmware.md, "The stock host's view"; docs/reliability.md).

    .venv/bin/python tools/firmware_start_sweep.py                  # both sweeps
    .venv/bin/python tools/firmware_start_sweep.py --only vel-cmd --delays 0 0.25 1 2.5

For each delay (wall time between the plant's start and the host's first
frame), a fresh `serve --firmware` of mbot-105 (seed 1, its default FRAM
calibration) and:
- vel-cmd: the stock host of tests/test_serve_firmware.py (VEL_CMD 0.2 m/s), and
  the mean of MBOT_VEL's vx over 0.7-1.2 s after the start, the test's window;
- step: `botlab step --board-control` frame-advanced at 0.5 m/s, its overshoot
  and settling time against the report's 5 % and 0.3 s.
Needs the image and the emulator (`make firmware emulator`), and the machine to
itself (a host starved for 0.1 s fails its link).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.test_serve_firmware import (BOTLAB, plant_served_meanwhile, run_stock_loop,  # noqa: E402
                                       serve_firmware, vel_window_m_s)

DEFAULT_DELAYS_S = [0.0, 0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0]


def vel_cmd_mean_m_s(delay_s: float, scratch: Path) -> float:
    window = vel_window_m_s(run_stock_loop(scratch / "mbot", first_command_after_s=delay_s))
    return sum(window) / len(window)


def step_figures(delay_s: float, scratch: Path) -> dict:
    from botlab.mbot.board_calibration import self_calibration
    from botlab.robot.profile import load_profile

    link = scratch / "mbot"
    # the FRAM `botlab serve --firmware` gives by default, as the step test's serve has
    with serve_firmware(link, "mbot-105", 1, calibration=self_calibration(load_profile("mbot-105"))) as served:
        with plant_served_meanwhile(served):
            time.sleep(delay_s)
            step = subprocess.run([BOTLAB, "step", "--robot", "mbot-105", "--link", f"serial:{link}",
                                   "--controller", "frame-advanced", "--board-control", "--vx", "0.5",
                                   "--duration", "1", "--json"], capture_output=True, text=True, timeout=300)
    if step.returncode != 0:
        raise RuntimeError(f"botlab step failed: {step.stderr.strip()[-300:]}")
    return json.loads(step.stdout)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--delays", type=float, nargs="+", default=DEFAULT_DELAYS_S, metavar="S",
                        help="wall seconds before the host's first frame, one fresh serve each")
    parser.add_argument("--only", choices=["vel-cmd", "step"], help="one sweep (default: both)")
    args = parser.parse_args()
    for delay_s in args.delays:
        with tempfile.TemporaryDirectory(prefix="botlab-sweep-") as scratch:
            if args.only in (None, "vel-cmd"):
                print(f"delay {delay_s:.2f} s  vel-cmd mean {vel_cmd_mean_m_s(delay_s, Path(scratch)):.5f} m/s",
                      flush=True)
        with tempfile.TemporaryDirectory(prefix="botlab-sweep-") as scratch:
            if args.only in (None, "step"):
                r = step_figures(delay_s, Path(scratch))
                print(f"delay {delay_s:.2f} s  step overshoot {r['overshoot_pct']:.2f} % "
                      f"settling {r['settling_time_s']:.3f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
