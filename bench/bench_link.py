"""The MBot link at the board's full rate (run by `make bench`, never by the tests).

`botlab serve --serial-link` plays the board on a pseudo-terminal in real time:
7 topics every main-loop pass at 220 Hz.  This process is the host: it opens the
port as `--link serial:PATH` does and runs botlab's core on the host from the
board's ENCODERS, commanding MOTOR_PWM_CMD every control tick (a frame-advanced
step held for the run).  Figures:

- frames lost: what the board says it published (its --json summary), less
  what the host decoded, per channel (target 0);
- host CPU for the link: this process's user + system time over the wall time
  of the run (target under 10 % of one core);
- latency from reading the ENCODERS frame that completes a control period to
  writing the PWM frame it gave: median and 99th percentile (target: median
  under 1 ms).

    python bench/bench_link.py [--duration S] [--json]
"""

from __future__ import annotations

import argparse
import json
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def run(duration_s: float) -> dict:
    from botlab.core.drive import DriveCommand
    from botlab.mbot.link import Link, LinkRobot
    from botlab.robot.config import firmware_config
    from botlab.robot.profile import load_profile

    with tempfile.TemporaryDirectory() as folder:
        port = Path(folder) / "mbot_lcm"
        board = subprocess.Popen(
            [sys.executable, "-m", "botlab.cli", "serve", "--robot", "mbot-105", "--serial-link", str(port),
             "--json"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 30.0
            while not port.exists():
                if board.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"botlab serve did not start: {board.stderr.read()}")
                time.sleep(0.02)
            profile = load_profile("mbot-105")
            link = Link.open(f"serial:{port}")
            robot = LinkRobot(link, profile, firmware_config(profile))
            robot.latencies_s = []
            robot.command(DriveCommand.body("frame-advanced", 0.3, 0.0))
            wall0, cpu0 = time.monotonic(), cpu_s()
            robot.advance(duration_s)
            wall, cpu = time.monotonic() - wall0, cpu_s() - cpu0
            link.stop_motors()
            # stop the TIMESYNCs: the board's watchdog stops its publishing 1 s
            # later; read until it has, so that every frame it sent is counted
            link.send_timesync = False
            quiet_since = time.monotonic()
            while time.monotonic() - quiet_since < 1.5:
                if link.receive(0.1):
                    quiet_since = time.monotonic()
            board.send_signal(signal.SIGTERM)
            out, err = board.communicate(timeout=30)
        finally:
            if board.poll() is None:
                board.kill()
    summary = json.loads(out)
    sent = summary["messages_sent"]
    lost = {channel: sent[channel] - link.received.get(channel, 0) for channel in sent}
    latencies = robot.latencies_s
    return {
        "duration_s": duration_s, "sent": sent, "received": dict(link.received), "lost": lost,
        "frames_lost": sum(lost.values()), "frames_sent": sum(sent.values()),
        "host_cpu_pct_of_one_core": 100.0 * cpu / wall,
        "latency_median_ms": 1e3 * statistics.median(latencies),
        "latency_p99_ms": 1e3 * percentile(latencies, 0.99),
        "latency_max_ms": 1e3 * max(latencies), "control_ticks": len(latencies),
        "decoder": link.transport.counters,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=20.0, help="seconds of the run (default 20)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = run(args.duration)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"MBot link over a pseudo-terminal, {args.duration:g} s in real time, 7 topics at the board's 220 Hz:")
    print(f"  frames sent by the board {result['frames_sent']}, lost {result['frames_lost']} "
          f"({', '.join(f'{c} {n}' for c, n in result['lost'].items() if n) or 'none on any channel'})")
    print(f"  host CPU for the link: {result['host_cpu_pct_of_one_core']:.1f} % of one core (goal < 10 %)")
    print(f"  ENCODERS read -> PWM written, {result['control_ticks']} control ticks: median "
          f"{result['latency_median_ms']:.3f} ms, p99 {result['latency_p99_ms']:.3f} ms, max "
          f"{result['latency_max_ms']:.3f} ms (goal: median < 1 ms)")
    print(f"  host decoder: {result['decoder']}")
    return 0 if result["frames_lost"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
