"""Runs botlab's MBot board image in the RP2040 emulator (firmware/emulator/,
docs/firmware.md "The emulator") from Python.

- `run_script(actions, duration_us, ...)`: one deterministic run in board time
  with timed actions; returns the emulator's JSON document (frames read from
  CDC1 with their board arrival time, console text, PWM/DIR samples, true
  encoder counts, watchdog resets, the FRAM at the end, the USB descriptors).
- `serve_on_pty(...)`: the board paced to real time, its CDC1 bridged to a
  pseudo-terminal; yields the slave's path (or a symlink to it) that
  `open_serial` / `Link.open("serial:PATH")` take as they take
  `botlab serve --serial-link`'s.

Both need node (18 or later) and the emulator's node_modules (`make emulator`:
npm ci in firmware/emulator), and the image (`make firmware`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import select
import shutil
import signal
import subprocess
import tempfile
import termios
import time
import tty
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
EMULATOR_DIR = ROOT / "firmware" / "emulator"
RUN_MJS = EMULATOR_DIR / "run.mjs"
DEFAULT_ELF = ROOT / "build" / "firmware" / "botlab-mbot.elf"
FRAM_SIZE_BYTES = 512
NPM_CI = "make emulator"  # npm ci in firmware/emulator, from its lock file


class EmulatorUnavailable(RuntimeError):
    """node, the emulator's packages or the image is missing; the message names
    what and how to get it."""


class EmulatorFailed(RuntimeError):
    """The emulator ran but exited with an error (its stderr is in the message)."""


def node_path() -> str:
    node = shutil.which("node")
    if node is None:
        raise EmulatorUnavailable("node is not on PATH: the board emulator needs node 18 or later (make emulator)")
    return node


def check_ready(elf: Path | str | None = None) -> Path:
    """The image's path, after checking node, node_modules and the image exist."""
    node_path()
    if not (EMULATOR_DIR / "node_modules" / "rp2040js").is_dir():
        raise EmulatorUnavailable(f"{EMULATOR_DIR / 'node_modules'} has no rp2040js: run `{NPM_CI}`")
    path = Path(elf) if elf is not None else DEFAULT_ELF
    if not path.is_file():
        raise EmulatorUnavailable(f"no board image at {path}: build it with `make firmware`")
    return path


def _common_args(elf: Path, fram: Path | None, fram_save: bool, battery_code: int | None,
                 motor: Mapping[str, float] | None, battery_v: float | None = None) -> list[str]:
    args = [node_path(), str(RUN_MJS), "--elf", str(elf)]
    if fram is not None:
        args += ["--fram", str(fram)]
        if fram_save:
            args.append("--fram-save")
    if battery_code is not None:
        if not 0 <= battery_code <= 4095:
            raise ValueError(f"battery_code must be 0..4095, got {battery_code}")
        args += ["--battery-code", str(int(battery_code))]
    if battery_v is not None:
        # run.mjs turns it into the code the image converts back to these volts
        if not (battery_v >= 0 and math.isfinite(battery_v)):
            raise ValueError(f"battery_v must be a finite voltage >= 0, got {battery_v}")
        args += ["--battery-v", repr(float(battery_v))]
    for key, value in (motor or {}).items():
        args += [f"--{key.replace('_', '-')}", str(value)]
    return args


def run_script(actions: Sequence[Mapping[str, Any]], duration_us: int, *, elf: Path | str | None = None,
               fram: bytes | None = None, battery_code: int | None = None, sample_every_us: int = 0,
               motor: Mapping[str, float] | None = None, battery_v: float | None = None,
               timeout_s: float = 600.0) -> dict[str, Any]:
    """Runs the image for `duration_us` of board time with `actions` (see
    firmware/emulator/lib/script.mjs for their form) and returns the JSON result.
    `fram` (512 bytes) is the FRAM at power-on; `motor` holds run.mjs's motor
    options by name (free_speed, time_constant_s, deadband, left_wiring_sign...);
    `battery_v`, instead of `battery_code`, the battery's volts as the image
    converts its ADC code."""
    path = check_ready(elf)
    if fram is not None and len(fram) != FRAM_SIZE_BYTES:
        raise ValueError(f"fram must be {FRAM_SIZE_BYTES} bytes, got {len(fram)}")
    with tempfile.TemporaryDirectory(prefix="botlab-emu-") as tmp:
        script = Path(tmp) / "script.json"
        script.write_text(json.dumps({"duration_us": duration_us, "sample_every_us": sample_every_us,
                                      "actions": list(actions)}))
        fram_path = None
        if fram is not None:
            fram_path = Path(tmp) / "fram.bin"
            fram_path.write_bytes(fram)
        args = _common_args(path, fram_path, False, battery_code, motor, battery_v) + ["--script", str(script)]
        proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s, check=False)
    if proc.returncode != 0:
        raise EmulatorFailed(f"emulator exited {proc.returncode}: {proc.stderr.strip()}")
    result: dict[str, Any] = json.loads(proc.stdout)
    return result


class ServedPty(str):
    """The pseudo-terminal's slave path or the symlink to it (a str, to open as a
    serial port), with the emulator's ready line as `ready` (board time, VID/PID,
    strings)."""

    ready: dict[str, Any]

    def __new__(cls, path: str, ready: dict[str, Any]) -> ServedPty:
        self = super().__new__(cls, path)
        self.ready = ready
        return self


def _stop(proc: subprocess.Popen[bytes], grace_s: float = 3.0) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextlib.contextmanager
def serve_on_pty(elf: Path | str | None = None, *, fram: Path | str | None = None, fram_save: bool = False,
                 battery_code: int | None = None, motor: Mapping[str, float] | None = None,
                 link: Path | str | None = None, battery_v: float | None = None, stderr: Any = None,
                 ready_timeout_s: float = 120.0, rate: float = 1.0) -> Iterator[ServedPty]:
    """Runs the board on a pseudo-terminal: yields the slave's path (a ServedPty,
    whose `ready` is the emulator's ready line) once USB is enumerated; with
    `link`, a symlink there to the slave is made (as `botlab serve
    --serial-link PATH` makes one) and yielded instead, and removed at exit.

    The port opens as the board's: `open_serial` / `Link.open("serial:PATH")`
    take it, and refuse a second open naming its holder. Node gets both ends
    and this process keeps neither: the board's end of a pty is a process
    holding its master (transport.holders_of leaves it out), and one holding
    the slave too keeps the pty alive between two clients, as `botlab serve`
    does. Had this process kept the slave, the holder scan would name it as a
    competitor of every client. Node's console (the board's CDC0 lines and
    its own) goes to `stderr` (a file, fd or subprocess constant; default
    this process's stderr).
    `rate`: board time per wall time at most (math.inf: as fast as node
    runs it).  On exit node is stopped (SIGTERM, then kill)."""
    path = check_ready(elf)
    link_path = Path(link) if link is not None else None
    if link_path is not None and (link_path.exists() or link_path.is_symlink()):
        raise FileExistsError(f"{link_path} exists: serve_on_pty makes its link only where nothing is")
    proc: subprocess.Popen[bytes] | None = None
    made_link = False
    try:
        args = _common_args(path, Path(fram) if fram is not None else None, fram_save, battery_code, motor,
                            battery_v)
        proc, slave_name = spawn_on_pty(args, rate, stderr=stderr)
        ready = _wait_ready(proc, ready_timeout_s)
        if link_path is not None:
            os.symlink(slave_name, link_path)
            made_link = True
        yield ServedPty(str(link_path) if link_path is not None else slave_name, ready)
    finally:
        if made_link and link_path is not None and link_path.is_symlink():
            link_path.unlink()
        if proc is not None:
            _stop(proc)
            if proc.stdout is not None:
                proc.stdout.close()


def spawn_on_pty(args: list[str], rate: float, *, extra_fds: Sequence[int] = (),
                 stderr: Any = None) -> tuple[subprocess.Popen[bytes], str]:
    """run.mjs (`args`) serving CDC1 on a new pseudo-terminal at `rate` (math.inf:
    max), both ends handed to node (serve_on_pty's docstring says why) and
    closed here; `extra_fds` are passed too.  Returns node, its stdout a pipe
    (the ready line), and the slave's path."""
    master, slave = os.openpty()
    try:
        # Raw, so frame bytes pass unchanged (no echo, no CR/LF mapping).
        tty.setraw(slave, termios.TCSANOW)
        tty.setraw(master, termios.TCSANOW)
        slave_name = os.ttyname(slave)
        args = [*args, "--pty-fd", str(master), "--pty-slave-fd", str(slave),
                "--rate", "max" if math.isinf(rate) else repr(float(rate))]
        proc = subprocess.Popen(args, pass_fds=(master, slave, *extra_fds), stdout=subprocess.PIPE, stderr=stderr)
    finally:
        os.close(master)
        os.close(slave)
    return proc, slave_name


def _wait_ready(proc: subprocess.Popen[bytes], timeout_s: float) -> dict[str, Any]:
    assert proc.stdout is not None
    deadline = time.monotonic() + timeout_s
    fd = proc.stdout.fileno()
    line = b""
    while not line.endswith(b"\n"):
        left = deadline - time.monotonic()
        if left <= 0:
            raise EmulatorFailed(f"the emulator was not ready within {timeout_s} s")
        readable, _, _ = select.select([fd], [], [], left)
        if not readable:
            continue
        chunk = os.read(fd, 4096)
        if not chunk:
            raise EmulatorFailed(f"the emulator exited ({proc.wait()}) before it was ready")
        line += chunk
    first = line.split(b"\n", 1)[0]
    ready: dict[str, Any] = json.loads(first)
    if not ready.get("ready"):
        raise EmulatorFailed(f"the emulator is not ready: {ready}")
    return ready
