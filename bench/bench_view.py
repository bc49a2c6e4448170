"""What a Foxglove view costs (run by `make bench`, never by the tests).

1. --mcap on a maze run: the wall time of `botlab maze` (the shipped botlab
   world, the pursuit follower) with and without `--mcap FILE`, medians of
   --repeats runs each, alternated, wall and CPU time (the CPU time is the
   steadier figure on a shared machine).  Target: the file adds at most 20 %.
   For information, the same for `botlab maze --calibrate` (the wheel lines and
   UMBmark first: 24 robots on one timeline, whose ticks cost the simulator less
   than the maze's, so the same per-tick recording weighs more).
2. --live at the board's rate: `botlab serve --lcm memq:// --live 0` for
   --duration s of real time, a Foxglove WebSocket client on loopback
   subscribed to every channel.  Figures: the passes the board published, the
   /tf messages received between the first and the last, the passes missing
   there (target 0), the other channels' counts, and the spread of the
   messages' arrival behind the board's clock.

    python bench/bench_view.py [--repeats N] [--duration S] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

from botlab.view import SUBPROTOCOL

ROOT = Path(__file__).resolve().parents[1]
BOARD_RATE_HZ = 220.0
ANNOUNCE = re.compile(r"live view on (ws://[0-9.]+:\d+)")


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


# The commands run as on a user's machine, where Python caches the modules'
# bytecode: a PYTHONDONTWRITEBYTECODE in this environment (as this project's
# sandbox sets) would make every run compile every module it imports again,
# which weighs on the --mcap runs' extra modules (about 12 ms) and is no cost
# of the view.  The warm-up runs write the caches.
CHILD_ENV = {name: value for name, value in os.environ.items() if name != "PYTHONDONTWRITEBYTECODE"}


def _botlab(*args: str) -> tuple[float, float]:
    """(wall s, CPU s) of one command."""
    cpu0, start = _children_cpu_s(), time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "botlab.cli", *args], stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True, env=CHILD_ENV)
    wall_s, cpu_s = time.perf_counter() - start, _children_cpu_s() - cpu0
    if done.returncode not in (0, 1):  # 1: a maze that missed its goal still ran
        sys.exit(f"bench_view: botlab {' '.join(args)} failed ({done.returncode}): {done.stderr[-800:]}")
    return wall_s, cpu_s


def mcap_overhead(args: list[str], repeats: int) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        target = str(Path(folder) / "run.mcap")
        plain, viewed = [], []
        _botlab(*args)  # warm the file and bytecode caches
        _botlab(*args, "--mcap", target)
        for _ in range(repeats):
            plain.append(_botlab(*args))
            viewed.append(_botlab(*args, "--mcap", target))
        size = Path(target).stat().st_size
    p, v = (statistics.median(w for w, _ in runs) for runs in (plain, viewed))
    pc, vc = (statistics.median(c for _, c in runs) for runs in (plain, viewed))
    return {"command": "botlab " + " ".join(args), "plain_s": round(p, 3), "mcap_s": round(v, 3),
            "overhead_pct": round(100.0 * (v - p) / p, 1), "plain_cpu_s": round(pc, 3), "mcap_cpu_s": round(vc, 3),
            "cpu_overhead_pct": round(100.0 * (vc - pc) / pc, 1), "file_bytes": size, "repeats": repeats}


def live_at_board_rate(duration_s: float) -> dict:
    from websockets.sync.client import connect

    serve = subprocess.Popen([sys.executable, "-m", "botlab.cli", "serve", "--lcm", "memq://", "--live", "0",
                              "--duration", f"{duration_s:g}", "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    url: list[str] = []
    ready = threading.Event()

    def read_stderr() -> None:
        for line in serve.stderr:
            match = ANNOUNCE.search(line)
            if match and not url:
                url.append(match[1])
                ready.set()
        ready.set()

    threading.Thread(target=read_stderr, daemon=True).start()
    if not ready.wait(30.0) or not url:
        serve.kill()
        sys.exit("bench_view: botlab serve --live did not announce its server")
    received: dict[str, list[tuple[int, float]]] = defaultdict(list)
    channels: dict[int, str] = {}
    with connect(url[0], subprotocols=[SUBPROTOCOL], open_timeout=5) as ws:
        subscribed = False
        while True:
            try:
                message = ws.recv(timeout=1.0)
            except TimeoutError:
                if serve.poll() is not None:
                    break
                continue
            except Exception:  # closed: the server stopped with the command
                break
            if isinstance(message, str):
                data = json.loads(message)
                if data["op"] == "advertise" and not subscribed:
                    channels = {c["id"]: c["topic"] for c in data["channels"]}
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": cid, "channelId": cid} for cid in channels]}))
                    subscribed = True
            elif message[0] == 0x01:
                sid, log_time = struct.unpack_from("<IQ", message, 1)
                received[channels[sid]].append((log_time, time.monotonic()))
    out, _ = serve.communicate(timeout=30.0)
    summary = json.loads(out)
    tf = received["/tf"]
    period_ns = 1e9 / BOARD_RATE_HZ
    # the passes sit on the grid k T, each early or late by at most T/4: the window holds
    # round(window / T) + 1 of them
    missing = (round((tf[-1][0] - tf[0][0]) / period_ns) + 1 - len(tf)) if tf else None
    lag = [(wall - tf[0][1]) - (t - tf[0][0]) * 1e-9 for t, wall in tf]
    return {"duration_s": duration_s, "board_passes_published": summary["messages_sent"].get("MBOT_ENCODERS", 0),
            "tf_received": len(tf), "tf_missing_between_first_and_last": missing,
            "window_s": round((tf[-1][0] - tf[0][0]) * 1e-9, 3) if tf else 0.0,
            "received_per_channel": {topic: len(v) for topic, v in sorted(received.items())},
            "messages_per_s": round(sum(len(v) for v in received.values()) / duration_s),
            "max_lag_s": round(max(lag) - min(lag), 4) if lag else None}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="runs of each command, with and without (default 9)")
    parser.add_argument("--duration", type=float, default=5.0, help="seconds of `botlab serve --live` (default 5)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = parser.parse_args()
    result = {
        "maze": mcap_overhead(["maze", "--world", "botlab", "--json"], args.repeats),
        "maze_calibrate": mcap_overhead(["maze", "--world", "botlab", "--calibrate", "--json"],
                                        max(1, args.repeats // 2)),
        "live_220hz": live_at_board_rate(args.duration),
    }
    if args.json:
        print(json.dumps(result))
        return 0
    for key in ("maze", "maze_calibrate"):
        r = result[key]
        verdict = ("ok" if r["overhead_pct"] <= 20.0 else "OVER the 20 % target") if key == "maze" else \
            "for information: 24 robots, the calibration and UMBmark first"
        print(f"{r['command']}: {r['plain_s']:.3f} s, with --mcap {r['mcap_s']:.3f} s: {r['overhead_pct']:+.1f} % "
              f"({verdict}; CPU {r['plain_cpu_s']:.3f} -> {r['mcap_cpu_s']:.3f} s, {r['cpu_overhead_pct']:+.1f} %; "
              f"file {r['file_bytes'] / 1e6:.2f} MB; medians of {r['repeats']})")
    live = result["live_220hz"]
    verdict = "ok" if live["tf_missing_between_first_and_last"] == 0 else "DROPPED"
    print(f"botlab serve --live, {live['duration_s']:g} s at 220 Hz: board published {live['board_passes_published']} "
          f"passes; client received {live['tf_received']} /tf over {live['window_s']} s, "
          f"{live['tf_missing_between_first_and_last']} missing ({verdict}); {live['messages_per_s']} messages/s "
          f"on {len(live['received_per_channel'])} channels; lag spread {live['max_lag_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
