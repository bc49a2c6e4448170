"""botlab tune: a drive loop's gains by measurement (docs/tuning.md).

Identifies a first-order-plus-dead-time model per wheel and direction from duty
steps, starts from Skogestad's SIMC rule and refines in the simulator (Nelder-Mead
on ITAE over the report's step set, with penalties and stability margins);
--robust minimises the worst case over a Monte Carlo set of plants.  The gains go
into the calibration file, validated and atomically.  With --link the
identification runs on that robot and the tuning in the simulator on its model.

    botlab tune --robot mbot-105 --loop wheel --calibration calib.toml
    botlab tune --robot mbot-105 --loop wheel --robust mbot-105 mbot-26 --workers 2 --out tuned.toml
"""

from __future__ import annotations

import argparse
import sys

from botlab.cli.commands._common import (add_force_argument, add_link_arguments, add_terrain_argument,
                                         check_output_file, factory_for, progress)

NAME = "tune"
HELP = "tune the wheel or frame loop: identify, SIMC, refine in the simulator; gains into the calibration file"
LOOPS = ("wheel", "frame")


def configure(parser: argparse.ArgumentParser) -> None:
    add_link_arguments(parser)
    parser.add_argument("--loop", choices=LOOPS, required=True,
                        help="wheel: the two wheel-speed PIDs; frame: the forward and turn PIDs (frame-advanced)")
    add_terrain_argument(parser)
    parser.add_argument("--robust", nargs="+", metavar="PROFILE",
                        help="minimise the worst case over a Monte Carlo set of these profiles' plants (terrains, "
                             "battery levels, motor time constants, seeds)")
    parser.add_argument("--plants", type=int, default=200, metavar="N",
                        help="size of the --robust Monte Carlo set (default 200)")
    parser.add_argument("--max-evaluations", type=int, default=60, metavar="N",
                        help="budget of the refinement: gain sets evaluated (default 60)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="evaluation processes, 1 to 64 (default: this machine's cores, at most 8; 1: in this "
                             "process); never more than the plants, nor, locally, than the cores (with a note)")
    parser.add_argument("--ray", metavar="ADDRESS",
                        help="evaluate on Ray: local (a Ray instance on this machine) or a cluster's address "
                             "(HOST:PORT, ray://HOST:PORT); needs pip install 'botlab[ray]'")
    parser.add_argument("--calibration", metavar="FILE",
                        help="the robot's calibration file: its lines feed the feed-forward, and the tuned gains "
                             "are written back into it unless --out is given")
    add_force_argument(parser)
    parser.add_argument("--out", metavar="FILE",
                        help="calibration file to write (default: the --calibration file, in place)")
    from botlab.cli.commands._common import declare_output
    declare_output(parser, "--out", fallback="--calibration")


def run(args: argparse.Namespace) -> dict:
    from botlab.calibration.store import write_calibration
    from botlab.cli.commands._common import robot_and_calibration
    from botlab.tune import TuneFailed, tune
    from botlab.tune.pool import MAX_WORKERS, check_reachable, default_workers, plan_workers

    out = args.out or args.calibration
    if not out:
        raise ValueError("give --out FILE (the calibration file to write) or --calibration FILE to update")
    check_output_file(out, "--out" if args.out else "--calibration")
    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise ValueError(f"--workers must be in [1, {MAX_WORKERS}], got {args.workers}")
    if args.plants < 1:
        raise ValueError(f"--plants must be >= 1, got {args.plants}")
    if args.max_evaluations < 1:
        raise ValueError(f"--max-evaluations must be >= 1, got {args.max_evaluations}")
    if args.ray not in (None, "local"):
        check_reachable(args.ray)  # before anything runs: a wrong address fails in seconds, naming it
    profile, calibration = robot_and_calibration(args)
    if args.robust:
        from botlab.robot.profile import resolve_profile_path

        for name in args.robust:
            resolve_profile_path(name)  # an unknown profile is refused before anything runs
    on_link = (getattr(args, "link", "sim") or "sim") != "sim"
    if calibration is None:
        calibration = _fresh_calibration(args, profile, on_link)
    factory = factory_for(profile, args)
    requested = args.workers or (1 if not args.robust else default_workers())
    workers, fewer = plan_workers(requested, 1 + (args.plants if args.robust else 0), args.ray)
    if fewer and args.workers is not None:
        print(f"botlab tune: note: --workers {args.workers}: {fewer}", file=sys.stderr)
    with progress(f"tuning the {args.loop} loop of {profile.name}") as update:
        try:
            result = tune(profile, args.loop, calibration=calibration, terrain=args.terrain,
                          robust=args.robust, workers=workers, ray=args.ray, seed=args.seed,
                          max_evaluations=args.max_evaluations, mc_size=args.plants, robot_factory=factory,
                          on_link=on_link, progress=update)
        except TuneFailed as error:
            raise RuntimeError(f"{error}; {out} is unchanged") from None
    path = write_calibration(out, calibration.with_gains(result.gains, **tune_meta(args, result, on_link)))
    report = result.as_dict()
    report["workers_requested"] = args.workers
    report["calibration"] = str(path)
    if not args.json:
        print_summary(report)
    print(f"wrote {path}", file=sys.stderr)
    return report


def tune_meta(args: argparse.Namespace, result, on_link: bool) -> dict:
    """The calibration file's [meta] tune_* keys: where the gains came from."""
    from datetime import datetime, timezone

    from botlab import __version__

    return {"tune_date": datetime.now(timezone.utc).replace(microsecond=0).isoformat(),
            "tune_botlab_version": __version__, "tune_seed": args.seed, "tune_loop": result.loop,
            "tune_terrain": result.terrain, "tune_robust": list(result.robust_profiles), "tune_plants": result.plants,
            "tune_source": f"botlab tune --link {args.link}" if on_link else "botlab tune (simulator)",
            "tune_itae_before": result.itae_before, "tune_itae_after": result.itae_after}


def _fresh_calibration(args: argparse.Namespace, profile, on_link: bool):
    """No --calibration: the gains need a file to go into; the motors are
    calibrated first (as `botlab calibrate`), on the same robot."""
    from botlab.experiments.calibrate.run import run_calibration

    print("no --calibration: calibrating the motors first", file=sys.stderr)
    return run_calibration(factory_for(profile, args), profile, seed=args.seed, terrain=args.terrain).calibration


def print_summary(r: dict) -> None:
    print(f"{r['loop']} loop of {r['robot']} on {r['terrain']}"
          + (f", robust over {r['plants']} plants ({', '.join(r['robust'])})" if r["robust"] else ""))
    for wheel, directions in r["fit"].items():
        for direction, m in directions.items():
            print(f"  model {wheel:5s} {direction:7s} K {m['gain_m_s_per_duty']:.4f} m/s per duty  tau "
                  f"{m['tau_s'] * 1000:.1f} ms  dead time {m['dead_time_s'] * 1000:.1f} ms  residual "
                  f"{m['residual_rms_m_s'] * 1000:.2f} mm/s (R2 {m['r2']:.4f})")
    for name in r["gains"]:
        for label, key in (("before", "gains_before"), ("SIMC  ", "gains_simc"), ("after ", "gains")):
            g = r[key][name]
            print(f"  {name:11s} {label} kp {g['kp']:.4g}  ki {g['ki']:.4g}  kd {g['kd']:.4g}  D filter "
                  f"{g['d_cutoff_hz']:.3g} Hz  Tt {g['tracking_time_s']:.3g} s")
    print(f"  ITAE before {r['itae_before']:.4f}  SIMC {r['itae_simc']:.4f}  after {r['itae_after']:.4f} s^2"
          f"  ({r['itae_reduction_pct']:.0f} % lower); overshoot before {r['overshoot_before_pct']:.1f} %, "
          f"after {r['overshoot_after_pct']:.1f} %")
    if r["robust"]:
        print(f"  over the Monte Carlo set: worst overshoot {r['robust_worst_overshoot_pct']:.1f} %, "
              f"{'all stable' if r['robust_all_stable'] else 'NOT all stable'}")
    if not r["improved"]:
        print("  the refined gains did not beat the robot's: its gains are kept")
    print(f"  {r['evaluations']} evaluations in {r['wall_time_s']:.1f} s ({r['backend']}, {r['workers']} worker{'s' if r['workers'] != 1 else ''})")
