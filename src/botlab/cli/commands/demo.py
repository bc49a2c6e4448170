"""botlab demo: a closed-loop wheel-speed step on a first-order motor.

The core's drive controller (open loop, then wheel PID with the report's
gains) runs against a first-order motor whose steady state is the profile's
left-forward plant line, while the controller only knows the profile's
nominal (uncalibrated) line.  Prints the step metrics of both.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from botlab.cli.commands._common import load_robot

NAME = "demo"
HELP = "closed-loop wheel-speed step of the core on a first-order motor"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--speed", type=float, default=0.5, help="set-point rim speed in m/s (default 0.5)")
    parser.add_argument("--duration", type=float, default=2.0, help="seconds (default 2)")
    parser.add_argument("--tau", type=float, default=0.08, help="motor time constant in s (default 0.08)")


def simulate_wheel_step(mode: str, speed_m_s: float, duration_s: float, tau_s: float, profile) -> dict:
    """First-order motor: v += (1 - exp(-dt/tau)) (line^-1(duty) - v), exact for constant duty."""
    import numpy as np

    from botlab.core.drive import Drive, DriveCommand
    from botlab.core.wheel_calibration import WheelCalibration
    from botlab.metrics import step_metrics
    from botlab.robot.config import drive_config

    dt = profile.dt_s
    truth = WheelCalibration(profile.plant_motors.left)
    # the firmware's drive as the robot would have it, on the nominal lines; the
    # demo commands once and never resends, so no command timeout
    config = replace(drive_config(profile, gains="wheel-pid"), command_timeout_s=0.0)
    drive = Drive(config)
    drive.command(DriveCommand.wheels(mode, speed_m_s, speed_m_s))
    decay = 1.0 - np.exp(-dt / tau_s)
    n = int(round(duration_s / dt))
    t = np.arange(1, n + 1) * dt
    v = 0.0
    speeds = np.empty(n)
    for k in range(n):
        _, out = drive.step(v, v)
        v += decay * (truth.speed(out.duty_left) - v)
        speeds[k] = v
    return step_metrics(np.concatenate([[0.0], t]), np.concatenate([[0.0], speeds]), speed_m_s).as_dict()


def run(args: argparse.Namespace) -> dict:
    from botlab.robot.protocol import check_run_fits, check_run_ticks

    if not args.speed > 0 or not args.duration > 0 or not args.tau > 0:
        raise ValueError("--speed, --duration and --tau must be > 0")
    profile = load_robot(args.robot)
    check_run_fits(args.duration, profile.control_rate_hz, "the demo")
    check_run_ticks(args.duration, profile.control_rate_hz, "--duration")  # a step needs ticks to measure
    # JSON keys are identifiers (snake_case, as in metrics.json); the values name the modes
    result = {mode.replace("-", "_"): simulate_wheel_step(mode, args.speed, args.duration, args.tau, profile)
              for mode in ("open-loop", "wheel-pid")}
    if not args.json:
        print(f"wheel-speed step to {args.speed} m/s on {profile.name} (first-order motor, tau {args.tau} s)")
        for mode, m in result.items():
            print(f"  {mode:10s} rise {m['rise_time_s']:.3f} s  overshoot {m['overshoot_pct']:.1f} %  "
                  f"settling {m['settling_time_s']:.3f} s  steady-state error {m['steady_state_error']:+.4f} m/s  "
                  f"IAE {m['iae']:.4f}  ITAE {m['itae']:.4f}")
    return result
