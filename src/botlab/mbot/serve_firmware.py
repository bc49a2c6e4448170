"""The board in the loop: botlab's firmware image (``make firmware``) in the
RP2040 emulator (firmware/emulator/), with the simulator's C plant as its
robot, stepped from this process (docs/firmware.md, "The board in the loop").

Each coupling step (the largest whole number of physics steps within 1 ms of
board time): the board says what its pins drive at the step's start; the plant
(``Simulator.drive_board``, sim_board.h) runs the step with those duties held and
answers with the step's end and what the pins read there (the encoders' raw
counters, the battery); the board runs to that instant.  Both clocks count the
same steps, so they never drift.  CDC1 is the pseudo-terminal linked at the
path, as ``botlab serve`` links one.

    >>> with serve_firmware("/tmp/mbot", "mbot-105") as served:   # doctest: +SKIP
    ...     served.run(duration_s=5.0)
"""

from __future__ import annotations

import json
import math
import os
import select
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

from botlab import board_emulator
from botlab.mbot.serve import claim_link
from botlab.mbot.truth import TruthServer, offer_truth

#: The coupling step's bound (board time), the issue's.
COUPLING_MAX_S = 1e-3
#: How far the board may be past a step's end when it asks for the next:
#: one instruction at 125 MHz is 8-40 ns; more is a broken coupling.
MAX_SKEW_NS = 1_000.0
#: board -> plant and plant -> board (firmware/emulator/lib/plant-link.mjs).
REQUEST = struct.Struct("<dffII")
REPLY = struct.Struct("<dddd")
#: When the rate the machine sustains is first said (wall time after ready).
RATE_NOTE_AFTER_S = 5.0


class CouplingLost(RuntimeError):
    """The board asked for a step at another instant than the plant's."""


def image_manifest(elf: Path | str) -> dict[str, str]:
    """What the image was built for: the manifest firmware/Makefile writes
    beside it (botlab-mbot.json: version, commit, robot, calibration)."""
    path = Path(elf).with_suffix(".json")
    if not path.is_file():
        raise ValueError(f"{elf}: no build manifest {path} beside it (make firmware writes one); without it "
                         f"the robot the image was built for is not known")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: not a build manifest: {error}") from None
    for key in ("version", "commit", "robot"):
        if not isinstance(manifest.get(key), str) or not manifest[key]:
            raise ValueError(f"{path}: key '{key}': missing or not a string")
    return manifest


class PlantLoop:
    """The simulator's plant of `profile` (its [plant] truth, at the board's
    220 Hz loop for the battery's ticks) for a board outside; `step` answers
    one request of the board's."""

    def __init__(self, profile, seed: int = 1) -> None:
        from botlab.robot.profile import board_profile
        from botlab.sim.simulator import Simulator

        self.sim = Simulator(board_profile(profile), seed)
        h_s = 1.0 / self.sim.plant.physics_rate_hz
        if h_s > COUPLING_MAX_S * (1.0 + 1e-9):
            raise ValueError(f"{profile.name}: plant.physics_rate_hz {self.sim.plant.physics_rate_hz:g} is below "
                             f"1000 Hz: the board in the loop couples at most every 1 ms of board time")
        self.physics_steps = max(1, math.floor(COUPLING_MAX_S / h_s + 1e-9))
        self.step_s = self.physics_steps * h_s
        self.steps = 0
        self.max_skew_ns = 0.0
        self.watchdog_resets = 0

    @property
    def time_s(self) -> float:
        return self.sim.time_s

    def step(self, request: bytes) -> bytes:
        board_ns, duty_left, duty_right, resets, _ = REQUEST.unpack(request)
        skew_ns = board_ns - self.sim.time_s * 1e9
        if not (abs(skew_ns) <= MAX_SKEW_NS):  # NaN too
            raise CouplingLost(f"the board asked for a step at {board_ns:.0f} ns of board time, the plant is at "
                               f"{self.sim.time_s * 1e9:.0f} ns: board and plant no longer share one clock")
        self.max_skew_ns = max(self.max_skew_ns, abs(skew_ns))
        self.watchdog_resets = resets
        left, right, battery_v = self.sim.drive_board(duty_left, duty_right, self.step_s)
        self.steps += 1
        return REPLY.pack(self.sim.time_s * 1e9, left, right, battery_v)

    def truth(self) -> dict[str, float]:
        """The plant's pose at its last tick (the simulator's ground truth)."""
        from botlab.mbot.board import TRUTH_COLUMNS

        last = self.sim.last
        return {name: float(getattr(last, name)[0]) for name in TRUTH_COLUMNS}


def fram_with(calibration, profile) -> bytes:
    """512 bytes of FRAM holding `calibration` in botlab's block (None: blank,
    the image then uses the lines it was built with)."""
    from botlab import _core
    from botlab.mbot.board_calibration import calibration_payload

    fram = bytearray(_core.MBOT_FRAM_BYTES)
    if calibration is not None:
        block = _core.mbot_fram_botlab_block(calibration_payload(calibration, profile))
        address = _core.MBOT_FRAM_BOTLAB_ADDRESS
        fram[address:address + len(block)] = block
    return bytes(fram)


class FirmwareServed:
    """The image served on a pseudo-terminal linked at `path`, driving the
    plant; ``ready`` (the emulator's ready line) once USB is enumerated."""

    def __init__(self, path, profile, seed: int = 1, *, elf: Path | str | None = None, calibration=None,
                 rate: float = 1.0, duration_s: float | None = None, stderr: Any = None,
                 measure: bool = False) -> None:
        if not (rate > 0.0):
            raise ValueError(f"rate must be > 0 (math.inf: as fast as the emulator runs), got {rate}")
        self.profile = profile
        self.elf = board_emulator.check_ready(elf)
        self.manifest = image_manifest(self.elf)
        if self.manifest["robot"] != profile.name:
            raise ValueError(f"{self.elf} was built for {self.manifest['robot']}, not {profile.name}: serve it with "
                             f"--robot {self.manifest['robot']}, or build one with make firmware ROBOT={profile.name}")
        self.rate = rate
        self.plant = PlantLoop(profile, seed)
        self.ready: dict[str, Any] | None = None
        self.measure = measure
        #: with measure: the control pass's cycles and the stack's high-water mark, once stopped
        self.measurements: dict[str, Any] | None = None
        self.notes: list[str] = []
        self.closed = False
        self._stdout = b""
        self._requests = b""
        self._wall_ready: float | None = None
        self._rate_noted = False
        self._tmp = tempfile.TemporaryDirectory(prefix="botlab-board-")
        self._claim = claim_link(path)
        self.name = str(self._claim.link)
        if self._claim.note:
            self.notes.append(self._claim.note)
        self._proc: subprocess.Popen[bytes] | None = None
        self._truth: TruthServer | None = None
        self.truth_socket: Path | None = None
        try:
            self._start(calibration, duration_s, stderr)
        except BaseException:
            self.close()
            raise

    @property
    def version(self) -> str:
        return f"{self.manifest['version']}, commit {self.manifest['commit']}"

    def _start(self, calibration, duration_s, stderr) -> None:
        fram = Path(self._tmp.name) / "fram.bin"
        fram.write_bytes(fram_with(calibration, self.plant.sim.profile))
        to_node_r, self._to_node = os.pipe()
        self._from_node, from_node_w = os.pipe()
        args = board_emulator._common_args(self.elf, fram, True, None, None)
        args += ["--plant-fds", f"{to_node_r},{from_node_w}"]
        if duration_s is not None:
            args += ["--duration-us", str(int(round(duration_s * 1e6)))]
        if self.measure:
            args.append("--measure")
        try:
            self._proc, self._slave_name = board_emulator.spawn_on_pty(
                args, self.rate, extra_fds=(to_node_r, from_node_w), stderr=stderr)
        finally:
            os.close(to_node_r)
            os.close(from_node_w)
        self._wall_start = time.monotonic()

    # --- the loop ---------------------------------------------------------------
    def serve_until(self, done: Callable[[], bool], timeout_s: float | None = None) -> bool:
        """Answers the board's steps until done() (True) or the emulator ends
        or timeout_s of wall time pass (False)."""
        assert self._proc is not None and self._proc.stdout is not None
        out_fd = self._proc.stdout.fileno()
        watch = [self._from_node, out_fd]
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not done():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return False
            readable, _, _ = select.select(watch, [], [], 0.5 if left is None else min(0.5, left))
            if out_fd in readable and not self._read_stdout(out_fd):
                watch.remove(out_fd)
            if self._from_node in readable and not self._answer():
                return done()
            if not readable and self._proc.poll() is not None:
                return done()
            self._note_rate()
        return True

    def _answer(self) -> bool:
        chunk = os.read(self._from_node, 64 * REQUEST.size)
        if not chunk:
            return False
        self._requests += chunk
        while len(self._requests) >= REQUEST.size:
            request, self._requests = self._requests[:REQUEST.size], self._requests[REQUEST.size:]
            os.write(self._to_node, self.plant.step(request))
        return True

    def _read_stdout(self, fd: int) -> bool:
        chunk = os.read(fd, 4096)
        if not chunk:
            return False
        self._stdout += chunk
        while b"\n" in self._stdout:
            line, self._stdout = self._stdout.split(b"\n", 1)
            message = json.loads(line)
            if "measurements" in message:
                self.measurements = message
                continue
            if not message.get("ready"):
                raise board_emulator.EmulatorFailed(f"the emulator is not ready: {message}")
            if self.ready is None:
                self.ready = message
                self._wall_ready = time.monotonic()
                self._board_ready_s = self.plant.time_s
                self._claim.link_to(self._slave_name)
                self._truth, note = offer_truth(self._claim.link, self.plant.truth)
                self.truth_socket = self._truth.path if self._truth is not None else None
                self.notes.append(note)
        return True

    def wait_ready(self, timeout_s: float = 120.0) -> dict[str, Any]:
        if not self.serve_until(lambda: self.ready is not None, timeout_s):
            code = self._proc.poll() if self._proc is not None else None
            raise board_emulator.EmulatorFailed(
                f"the emulated board was not ready within {timeout_s:g} s" if code is None else
                f"the emulator exited ({code}) before the board was ready")
        assert self.ready is not None
        return self.ready

    def run(self, duration_s: float | None = None) -> None:
        """Serves until the emulator's --duration (given at start) ends, or
        duration_s more of board time (None: until stopped)."""
        end_s = None if duration_s is None else self.plant.time_s + duration_s
        self.serve_until(lambda: end_s is not None and self.plant.time_s >= end_s - 1e-12)
        code = self._proc.poll() if self._proc is not None else None
        if code:  # a crash, not the end of its --duration
            raise board_emulator.EmulatorFailed(f"the emulator exited {code} after {self.plant.time_s:g} s of "
                                                f"board time (its messages are above)")

    # --- pacing -----------------------------------------------------------------
    def achieved_rate(self) -> float | None:
        """Board time per wall time since ready (None before ready)."""
        if self._wall_ready is None:
            return None
        wall = time.monotonic() - self._wall_ready
        return (self.plant.time_s - self._board_ready_s) / wall if wall > 0 else None

    def _note_rate(self) -> None:
        if self._rate_noted or self._wall_ready is None or time.monotonic() - self._wall_ready < RATE_NOTE_AFTER_S:
            return
        self._rate_noted = True
        rate = self.achieved_rate()
        if rate is None:
            return
        if math.isinf(self.rate):
            note = (f"board time runs at {rate:.2f}x the wall clock here (--rate max: as fast as this machine "
                    f"emulates the board)")
        elif rate < 0.95 * self.rate:
            note = (f"--rate {self.rate:g} is more than this machine emulates: board time runs at {rate:.2f}x "
                    f"the wall clock (--rate max says what it sustains)")
        else:
            return
        self.notes.append(note)
        print(f"botlab serve: note: {note}", file=sys.stderr, flush=True)

    # --- the end ----------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        rate = self.achieved_rate()
        return {
            "robot": self.profile.name, "on": self.name, "firmware": dict(self.manifest),
            "image": str(self.elf), "board_time_s": round(self.plant.time_s, 9),
            "rate": "max" if math.isinf(self.rate) else self.rate,
            "achieved_rate": None if rate is None else round(rate, 4),
            "coupling_step_s": self.plant.step_s, "coupling_steps": self.plant.steps,
            "coupling_max_skew_ns": self.plant.max_skew_ns, "watchdog_resets": self.plant.watchdog_resets,
            "truth": self.plant.truth(),
            "truth_socket": None if self.truth_socket is None else str(self.truth_socket),
            **({"measurements": self.measurements} if self.measurements is not None else {}),
        }

    def close(self) -> None:
        """Stops the emulator (its plant pipe closed first: a board waiting for
        a step then ends its loop), removes the link."""
        if self.closed:
            return
        self.closed = True
        for fd in (getattr(self, "_to_node", -1), getattr(self, "_from_node", -1)):
            if fd >= 0:
                os.close(fd)
        try:
            if self._proc is not None:
                if self.measure and self._proc.stdout is not None:
                    self._read_until_exit(10.0)  # its last line: the measurements
                board_emulator._stop(self._proc)
                if self._proc.stdout is not None:
                    self._proc.stdout.close()
        finally:
            try:
                if self._truth is not None:
                    self._truth.close()
            finally:
                self._claim.release()
                self._tmp.cleanup()

    def _read_until_exit(self, timeout_s: float) -> None:
        assert self._proc is not None and self._proc.stdout is not None
        fd = self._proc.stdout.fileno()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            readable, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
            if not readable or not self._read_stdout(fd):
                return

    def __enter__(self) -> FirmwareServed:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve_firmware(path, robot="mbot-105", seed: int = 1, **options) -> FirmwareServed:
    """The image served at `path` for `robot` (a name or a loaded profile),
    ready (USB enumerated) when it returns; options: FirmwareServed's."""
    from botlab.robot.profile import RobotProfile, load_profile

    profile = robot if isinstance(robot, RobotProfile) else load_profile(robot)
    served = FirmwareServed(path, profile, seed, **options)
    try:
        served.wait_ready()
    except BaseException:
        served.close()
        raise
    return served


__all__ = ["COUPLING_MAX_S", "CouplingLost", "FirmwareServed", "PlantLoop", "fram_with", "image_manifest",
           "serve_firmware"]
