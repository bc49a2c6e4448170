"""botlab step: a step response of one drive controller.

    botlab step --robot mbot-105 --controller frame-advanced --vx 0.5 --duration 2
    botlab step --controller wheel-pid --wz 1.5708 --calibration calib.toml --json

Metrics (on the robot's measured velocity): rise time 10-90 %, overshoot %,
settling time (2 %), steady-state error (set-point minus measured), IAE, ITAE.
The open-loop test drives forward, then reverses (as the report did).
"""

from __future__ import annotations

import argparse

from botlab.cli.commands._common import (add_calibration_argument, add_link_arguments, add_terrain_argument,
                                         factory_for, robot_and_calibration)
from botlab.experiments.step.options import CONTROLLERS
from botlab.names import add_choice_argument

NAME = "step"
HELP = "step response of a drive controller (rise, overshoot, settling, steady-state error, IAE, ITAE)"


def configure(parser: argparse.ArgumentParser) -> None:
    from botlab.cli.commands._common import add_html_argument

    add_link_arguments(parser)
    add_choice_argument(parser, "--controller", tuple(CONTROLLERS), required=True,
                        help="the drive controller (its drive mode and gains)")
    parser.add_argument("--vx", type=float, default=0.0, help="forward set-point in m/s")
    parser.add_argument("--wz", type=float, default=0.0, help="turn set-point in rad/s")
    parser.add_argument("--duration", type=float, default=2.0, help="seconds of the step (default 2)")
    add_calibration_argument(parser)
    add_terrain_argument(parser)
    add_html_argument(parser)


def run(args: argparse.Namespace) -> dict:
    from botlab.cli.commands._common import check_html_argument, write_html_page
    from botlab.experiments.step.run import run_step
    from botlab.robot.protocol import check_run_ticks

    check_html_argument(args)  # a bad --html path is refused before the robot moves
    if (args.vx == 0.0) == (args.wz == 0.0):
        raise ValueError("give exactly one non-zero set-point: --vx or --wz")
    profile, calibration = robot_and_calibration(args)
    check_run_ticks(args.duration, profile.control_rate_hz, "--duration")  # a step needs ticks to measure
    result = run_step(factory_for(profile, args), profile, args.controller, vx_m_s=args.vx, wz_rad_s=args.wz,
                      duration_s=args.duration, seed=args.seed, terrain=args.terrain, calibration=calibration)
    from botlab.experiments.step.section import step_metrics_document

    out = step_metrics_document(result)
    if not args.json:
        unit = "m/s" if result.quantity == "v" else "rad/s"
        m = result.metrics
        print(f"{args.controller} step to {result.setpoint:g} {unit} on {profile.name} ({args.terrain}):")
        print(f"  rise {m.rise_time_s:.3f} s  overshoot {m.overshoot_pct:.1f} %  settling {m.settling_time_s:.3f} s"
              f"  steady-state error {m.steady_state_error:+.4f} {unit}  IAE {m.iae:.4f}  ITAE {m.itae:.4f}")
        if result.drift is not None:
            print(f"  true heading change {out['heading_change_deg']:+.2f} deg, cross-track "
                  f"{100.0 * result.drift.cross_track_m:+.2f} cm over the forward leg")
    if args.html:
        from botlab.experiments.step.section import step_section

        write_html_page(args, profile, [step_section(result)])
    return out
