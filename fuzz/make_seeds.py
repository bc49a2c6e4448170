"""Writes the checked-in seed corpus, fuzz/corpus/<harness>/ (run by hand:
python3 fuzz/make_seeds.py).  Each C seed is a short, named scenario in the
byte encoding of fuzz_input.h and its harness, so the fuzzer starts from
runs that reach the control maths (a command followed, a turn integrated, a
gyro that freezes) instead of from init's refusals.  The loader seeds are
the shipped profiles and mazes and a calibration file as botlab writes it.
"""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

FUZZ = Path(__file__).resolve().parent
ROOT = FUZZ.parent
EDGE_NAN = 20  # index of NaN in fuzz_input.h's edge table


def small(x: float) -> bytes:
    """Tag 1: int16 thousandths, +-32.767."""
    return bytes([1]) + struct.pack("<h", round(x * 1000))


def edge(index: int) -> bytes:
    return bytes([3, index])


def i8(x: int) -> bytes:
    return struct.pack("<b", x)


def drive_seeds() -> dict[str, bytes]:
    step = lambda left, right: bytes([2]) + small(left) + small(right)  # noqa: E731
    body = lambda mode, vx, wz: bytes([0, mode, 0]) + small(vx) + small(wz) + small(0) * 4  # noqa: E731
    wheels = lambda left, right: bytes([0, 2, 1]) + small(0) * 2 + small(left) + small(right) + small(0) * 2  # noqa: E731
    return {
        # frame_advanced gains, feed-forward on: a body command followed, then a stop
        "frame-advanced-follow": bytes([2, 1, 0]) + body(4, 0.3, 0.5) + step(0.25, 0.28) * 60
        + body(4, 0.0, 0.0) + step(0.1, 0.1) * 20,
        # wheel_pid on wheel set-points, then silence until the 0.5 s timeout
        "wheel-pid-timeout": bytes([0, 1, 0]) + wheels(0.2, 0.3) + step(0.2, 0.3) * 40,
        # PWM beyond full duty, a NaN measurement, a reset
        "pwm-nan-reset": bytes([0, 0, 0]) + bytes([0, 0, 0]) + small(0) * 4 + small(2.0) + small(-3.0)
        + step(0.0, 0.0) * 3 + bytes([2]) + edge(EDGE_NAN) + small(0.0) + bytes([1]) + step(0.0, 0.0),
        # frame_simple with a 2 ms loop overridden in (dt_s is field 0)
        "frame-simple-fast-loop": bytes([1, 0, 1, 0]) + small(0.002) + body(3, -0.2, -1.0) + step(-0.2, -0.2) * 50,
    }


def odometry_seeds() -> dict[str, bytes]:
    def tick(dl: int, dr: int, dt: float = 0.02) -> bytes:
        return bytes([3]) + small(dt) + bytes([0]) + struct.pack("<h", dl) + bytes([0]) + struct.pack("<h", dr)

    return {
        "straight": bytes([0]) + tick(0, 0) + tick(12, -12) * 80,
        # exact-arc integrator (field 14), a turn in place past +-pi
        "exact-arc-spin": bytes([1, 14, 2]) + tick(0, 0) + tick(-15, -15) * 200,
        # a pose reset next to pi, a zero and a negative dt, a counter jump
        "reset-near-pi-bad-dt": bytes([0]) + bytes([0]) + small(1.0) + small(2.0) + small(3.14)
        + tick(0, 0) + tick(10, 0) * 10 + tick(10, 0, 0.0) + tick(10, 0, -0.02)
        + bytes([3]) + small(0.02) + bytes([1]) + struct.pack("<I", 0x7FFFFFFF) + bytes([0, 0, 0]),
    }


def gyro_seeds() -> dict[str, bytes]:
    def tick(dl: int, dr: int, gyro: float | None) -> bytes:
        if gyro is None:
            return bytes([2]) + i8(dl) + i8(dr)
        return bytes([2 | 16]) + i8(dl) + i8(dr) + bytes([1]) + small(gyro)

    repeat = bytes([2 | 16]) + i8(0) + i8(0) + bytes([0])
    command = bytes([0, 2]) + small(0.3) + small(0.8)
    noisy = [0.011, 0.009, 0.012, 0.010, 0.008]
    return {
        # still (the bias is learnt), then a commanded turn with a live gyro
        "bias-then-turn": bytes([0]) + b"".join(tick(0, 0, noisy[k % 5]) for k in range(40)) + command
        + b"".join(tick(8, -6, 0.9 + noisy[k % 5]) for k in range(60)),
        # a live gyro that freezes on its last value while the wheels turn
        "frozen-gyro": bytes([0]) + b"".join(tick(5, -5, 0.5 + noisy[k % 5]) for k in range(15)) + repeat * 30,
        # no sample ever: STARTING, then NOT_STARTED after 1 s
        "never-started": bytes([0]) + tick(3, -3, None) * 60,
        # the report's unmonitored algorithm (use_health false: field 12)
        "unmonitored": bytes([1, 12, 0, 1]) + b"".join(tick(4, -4, 0.0) for _ in range(30)),
    }


def path_follower_seeds() -> dict[str, bytes]:
    def waypoint(dx: int, dy: int, heading: int = 0) -> bytes:  # 5 cm grid steps
        return bytes([0]) + i8(dx) + i8(dy) + i8(heading)

    def moves(n: int, dx: int, dy: int, dh: int) -> bytes:  # 2 mm, 0.01 rad steps
        return (bytes([1]) + i8(dx) + i8(dy) + i8(dh)) * n

    square = waypoint(10, 0) + waypoint(0, 10) + waypoint(-10, 0) + waypoint(0, -10)
    return {
        "turn-then-drive-slow": bytes([0, 0, 3]) + waypoint(10, 0) + waypoint(0, 10) + waypoint(10, 0)
        + moves(120, 4, 0, 0) + moves(40, 0, 0, 4) + moves(120, 0, 4, 0),
        "pursuit-fast-square": bytes([5, 0, 4]) + square + moves(200, 5, 1, 1),
        "goal-heading": bytes([8, 0, 1]) + waypoint(2, 0, 50) + moves(20, 5, 0, 0) + moves(60, 0, 0, 3),
        # a jump beyond max_pose_jump_m (abort), then a reset
        "jump-abort": bytes([0, 0, 2]) + waypoint(10, 0) + waypoint(10, 0) + moves(5, 3, 0, 0)
        + bytes([1]) + i8(120) + i8(0) + i8(0) + moves(3, 1, 0, 0) + bytes([16]) + moves(5, 3, 0, 0),
    }


def mbot_frame_seeds() -> dict[str, bytes]:
    """First byte: max payload (< 128: 254, else byte - 128); second: chunk size."""
    def frame(topic: int, payload: bytes) -> bytes:  # the stock formula, low bytes % 255
        n = len(payload)
        header = bytes([0xFF, 0xFE, n % 255, n >> 8, 255 - ((n % 255 + (n >> 8)) % 256), topic % 255, topic >> 8])
        return header + payload + bytes([255 - ((topic % 255 + (topic >> 8) + sum(payload)) % 256)])

    sizes = {201: 8, 210: 20, 211: 20, 214: 20, 220: 76, 221: 48, 222: 48, 223: 32,
             230: 20, 231: 20, 232: 20, 233: 20, 234: 20}
    stock = b"".join(frame(topic, bytes((topic + i) % 251 for i in range(n))) for topic, n in sizes.items())
    vel = frame(214, struct.pack("<qfff", 1_000_000, 0.25, 0.0, 0.5))
    bad_cs2 = bytearray(vel)
    bad_cs2[-1] ^= 0x40
    return {
        "stock-frames": bytes([0, 7]) + stock,
        # garbage, a lone FF, a valid header announcing 5 bytes over a real frame, FF FE cut short
        "garbage-false-starts": bytes([0, 3]) + b"\x00\x13" + b"\xff" + vel + bytes([0xFF, 0xFE, 5, 0, 0xFA, 0, 0])
        + vel + b"\xff\xfe" + vel + bytes(bad_cs2) + vel,
        # max payload 20: the IMU and encoder frames are oversized, the rest decode
        "small-buffer": bytes([128 + 20, 1]) + stock,
        # unknown topics, a wrong size for a known one, an empty payload
        "unknown-and-wrong-size": bytes([0, 16]) + frame(209, bytes(20)) + frame(210, bytes(19))
        + frame(201, b"") + frame(254, bytes(range(254))) + vel,
    }


def loader_seeds() -> dict[str, dict[str, bytes]]:
    profiles = {p.stem: p.read_bytes() for p in sorted((ROOT / "src/botlab/robots").glob("*.toml"))}
    mazes = {p.stem: p.read_bytes() for p in sorted((ROOT / "src/botlab/worlds").glob("*.txt"))}
    calibration = (b'[meta]\nrobot = "mbot-105"\nseed = 3\n\n[polarity]\nleft_encoder = 1\n'
                   b'right_encoder = -1\nleft_motor = 1\nright_motor = -1\n\n')
    for side, slope in (("left", 1.45), ("right", 1.55)):
        for direction, sign in (("forward", 1), ("reverse", -1)):
            calibration += (f"[{side}.{direction}]\nslope = {slope}\nintercept = {sign * 0.09}\nr2 = 0.9999\n"
                            f"n_points = 19\ndeadband_duty = {sign * 0.1}\nn_rejected = 1\n\n").encode()
    calibration += (b"[odometry]\nleft_radius_factor = 1.002\nright_radius_factor = 0.998\n"
                    b"wheel_base_factor = 1.02\ndistance_scale = 1.001\n")
    for loop in ("left_wheel", "right_wheel", "forward", "turn"):
        calibration += (f"\n[gains.{loop}]\nkp = 1.2\nki = 0.4\nkd = 0.001\nd_cutoff_hz = 20.0\n"
                        f"integral_limit = 0.2\nintegral_band = 0.0\n").encode()
    return {"profile": profiles, "maze": mazes, "calibration": {"mbot-105": calibration}}


def main() -> None:
    harnesses = {"drive": drive_seeds(), "odometry": odometry_seeds(), "gyro": gyro_seeds(),
                 "path_follower": path_follower_seeds(), "mbot_frame": mbot_frame_seeds(), **loader_seeds()}
    for harness, seeds in harnesses.items():
        folder = FUZZ / "corpus" / harness
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        for name, data in seeds.items():
            (folder / name).write_bytes(data)
        print(f"{folder.relative_to(ROOT)}: {len(seeds)} seeds")


if __name__ == "__main__":
    main()
