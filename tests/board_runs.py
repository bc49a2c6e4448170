"""Helpers of the board image's emulator tests: frames to send, and the
frames the emulated board sent, decoded with botlab's own decoder and timed in
board time (tests/test_board_emulated.py)."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from botlab.mbot.frame import FrameDecoder, encode

ROOT = Path(__file__).resolve().parents[1]
import os
ELF = Path(os.environ.get("BOTLAB_TEST_ELF", ROOT / "build" / "firmware" / "botlab-mbot.elf"))

def expected_commit() -> str:
    """The commit the image reports: what firmware/Makefile took when it built it
    (the first 8 characters of HEAD's id, or "unknown" where git was missing, as
    in a fresh root before npm brings git in), which it writes beside the image."""
    path = ROOT / "build" / "firmware" / "board" / "commit.txt"
    assert path.is_file(), f"{path} is missing: build the image with make firmware"
    return path.read_text().strip()


#: The board's pass (1/220 s) in µs.
PASS_US = 1e6 / 220.0


def needs_emulator():
    """Skips only when the machine cannot run the emulator at all (no node);
    a missing image or node_modules fails (make test builds both)."""
    return pytest.mark.skipif(shutil.which("node") is None,
                              reason="node is not installed: `make emulator` installs it")


def write(t_s: float, channel: str, fields: dict[str, Any], cdc: int = 1) -> dict[str, Any]:
    return {"t_us": round(t_s * 1e6), "action": "write", "cdc": cdc, "hex": encode(channel, fields).hex()}


def raw(t_s: float, data: bytes, cdc: int = 1) -> dict[str, Any]:
    return {"t_us": round(t_s * 1e6), "action": "write", "cdc": cdc, "hex": data.hex()}


def timesync(t_s: float, utime: int) -> dict[str, Any]:
    return write(t_s, "MBOT_TIMESYNC", {"utime": utime})


def pwm(t_s: float, left: float, right: float) -> dict[str, Any]:
    return write(t_s, "MBOT_MOTOR_PWM_CMD", {"utime": 0, "pwm": [left, right, 0.0]})


@dataclass
class Message:
    t_us: float          # board time the USB packet completing it arrived at the host
    channel: str
    fields: dict[str, Any]


def messages(result: dict[str, Any]) -> tuple[list[Message], dict[str, int]]:
    """Every frame of CDC1, in order, and the decoder's counters."""
    decoder = FrameDecoder()
    out = []
    for chunk in result["frames"]:
        for channel, fields in decoder.feed(bytes.fromhex(chunk["hex"])):
            out.append(Message(chunk["t_us"], channel, fields))
    return out, decoder.counters


def of(msgs: list[Message], channel: str, start_us: float = 0.0, end_us: float = float("inf")) -> list[Message]:
    return [m for m in msgs if m.channel == channel and start_us <= m.t_us < end_us]


def duties_at(result: dict[str, Any], t_s: float) -> dict[str, tuple[float, int]]:
    """(PWM duty, DIR level) of each wheel at the sample nearest t_s."""
    sample = min(result["samples"], key=lambda s: abs(s["t_us"] - t_s * 1e6))
    return {w["wheel"]: (w["pwm_duty"], w["dir"]) for w in sample["wheels"]}
