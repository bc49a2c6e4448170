"""The board emulator harness (firmware/emulator/, botlab.board_emulator): the
simulated MBot board around rp2040js's RP2040.

- On the board image (build/firmware/botlab-mbot.elf): the USB host enumerates
  it, and the descriptors it reads are the stock board's layout, built here
  field by field from the list (VID/PID, strings, two CDC-ACM functions with
  IADs on interfaces 0/1 and 2/3, their endpoints and packet sizes); serving on
  a pseudo-terminal gets ready and is paced to no faster than real time.
- On a tiny image made in the check script (a reset handler that loops), with
  the peripherals driven from outside: the FRAM's I2C semantics against a short
  known sequence, NACK at the absent IMU's address, the motor model's
  quadrature (count and edge times against the first-order closed form, A
  leading B forward, the wiring sign and the deadband), watchdog resets that
  boot the chip anew keeping FRAM and the watchdog's scratch, and malformed
  ELF files refused.
- Features the image does not have yet are xfail(strict=True): they fail once
  the feature lands, so the mark goes then.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest

from botlab import board_emulator
from botlab.board_emulator import EMULATOR_DIR, EmulatorUnavailable

ELF = board_emulator.DEFAULT_ELF
CHECKS = EMULATOR_DIR / "test" / "harness-checks.mjs"
NODE = shutil.which("node")
HAVE_MODULES = (EMULATOR_DIR / "node_modules" / "rp2040js").is_dir()

needs_node = pytest.mark.skipif(
    NODE is None or not HAVE_MODULES,
    reason=f"needs node and the emulator's packages (`{board_emulator.NPM_CI}`)",
)
needs_image = pytest.mark.skipif(
    NODE is None or not HAVE_MODULES or not ELF.is_file(),
    reason=f"needs node, the emulator's packages and the image {ELF} (`make firmware`)",
)


def run_check(name: str, params: dict[str, Any] | None = None) -> Any:
    args = [str(NODE), str(CHECKS), name] + ([json.dumps(params)] if params else [])
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300, check=True)
    return json.loads(proc.stdout)


# --- the stock board's USB layout, from the list --------------------------

VID, PID = 0x2E8A, 0x000B
MANUFACTURER, PRODUCT = "Raspberry Pi", "Pico"
INTERFACE_NAME = "Board CDC 2x"
EP0_PACKET = BULK_PACKET = 64
# (comm interface, data interface, notify IN, bulk OUT, bulk IN) per CDC function
CDC_FUNCTIONS = [(0, 1, 0x81, 0x02, 0x82), (2, 3, 0x84, 0x05, 0x85)]
CLASS_COMM, SUBCLASS_ACM, CLASS_DATA = 2, 2, 10
XFER_BULK, XFER_INTERRUPT = 2, 3
CDC_UNION, CDC_CALL_MANAGEMENT = 6, 1
# A composite device with IADs says so in its device class (the IAD ECN).
MISC_CLASS, COMMON_SUBCLASS, IAD_PROTOCOL = 0xEF, 0x02, 0x01


@pytest.fixture(scope="module")
def image_run() -> dict[str, Any]:
    if NODE is None or not HAVE_MODULES or not ELF.is_file():
        pytest.skip(f"needs node, the emulator's packages and the image {ELF}")
    return board_emulator.run_script([], 200_000, sample_every_us=50_000)


@needs_image
def test_the_image_enumerates_with_the_stock_device_descriptor(image_run: dict[str, Any]) -> None:
    assert image_run["usb_errors"] == []
    assert image_run["enumerated_us"] is not None and image_run["enumerated_us"] < 100_000
    d = image_run["descriptors"]
    dev = d["device"]
    assert (dev["idVendor"], dev["idProduct"]) == (VID, PID)
    assert dev["bMaxPacketSize0"] == EP0_PACKET
    assert (dev["bDeviceClass"], dev["bDeviceSubClass"], dev["bDeviceProtocol"]) == (
        MISC_CLASS, COMMON_SUBCLASS, IAD_PROTOCOL)
    assert dev["bNumConfigurations"] == 1
    strings = d["strings"]
    assert strings[str(dev["iManufacturer"])] == MANUFACTURER
    assert strings[str(dev["iProduct"])] == PRODUCT
    assert 0x0409 in d["langIds"]


@needs_image
def test_the_image_has_the_stock_two_cdc_acm_layout(image_run: dict[str, Any]) -> None:
    d = image_run["descriptors"]
    config = d["configuration"]
    assert config["bNumInterfaces"] == 2 * len(CDC_FUNCTIONS)
    assert config["wTotalLength"] == len(d["raw"]["configuration"])
    by_number = {i["bInterfaceNumber"]: i for i in config["interfaces"]}
    assert sorted(by_number) == [n for f in CDC_FUNCTIONS for n in f[:2]]
    assocs = {a["bFirstInterface"]: a for a in config["associations"]}
    for comm, data, notify, bulk_out, bulk_in in CDC_FUNCTIONS:
        iad = assocs[comm]
        assert (iad["bInterfaceCount"], iad["bFunctionClass"], iad["bFunctionSubClass"]) == (
            2, CLASS_COMM, SUBCLASS_ACM)
        c = by_number[comm]
        assert (c["bInterfaceClass"], c["bInterfaceSubClass"]) == (CLASS_COMM, SUBCLASS_ACM)
        assert d["strings"][str(c["iInterface"])] == INTERFACE_NAME
        assert [(e["bEndpointAddress"], e["bmAttributes"]) for e in c["endpoints"]] == [
            (notify, XFER_INTERRUPT)]
        functional = {f["bDescriptorSubtype"]: f["bytes"] for f in c["functional"]}
        assert functional[CDC_UNION] == [comm, data]
        assert functional[CDC_CALL_MANAGEMENT][1] == data
        t = by_number[data]
        assert t["bInterfaceClass"] == CLASS_DATA
        eps = {e["bEndpointAddress"]: e for e in t["endpoints"]}
        assert sorted(eps) == sorted([bulk_out, bulk_in])
        for e in eps.values():
            assert (e["bmAttributes"], e["wMaxPacketSize"]) == (XFER_BULK, BULK_PACKET)


@needs_image
def test_the_image_runs_without_resets_or_stray_drive(image_run: dict[str, Any]) -> None:
    assert image_run["resets"] == []
    assert image_run["end_us"] == pytest.approx(200_000, abs=1)
    for sample in image_run["samples"]:
        for wheel in sample["wheels"]:
            assert wheel["pwm_duty"] == 0 and wheel["true_count"] == 0
    assert len(bytes.fromhex(image_run["fram_hex"])) == 512


@needs_image
@pytest.mark.xfail(strict=True, reason="the image does not send MBOT_ENCODERS frames nor obey "
                   "MBOT_MOTOR_PWM_CMD yet (frame protocol pending)")
def test_the_images_encoder_count_is_the_harness_count() -> None:
    from botlab.mbot.frame import FrameDecoder, encode

    drive = encode("MBOT_MOTOR_PWM_CMD", {"utime": 0, "pwm": [0.5, 0.5, 0.0]}).hex()
    stop = encode("MBOT_MOTOR_PWM_CMD", {"utime": 0, "pwm": [0.0, 0.0, 0.0]}).hex()
    # Drive 1 s (commands repeated, as a host does), then stop long enough for the
    # first-order wheel to come to rest (1 s is 20 time constants).
    actions = [{"t_us": 100_000 + 50_000 * i, "action": "write", "cdc": 1, "hex": drive} for i in range(20)]
    actions += [{"t_us": 1_100_000 + 50_000 * i, "action": "write", "cdc": 1, "hex": stop} for i in range(20)]
    result = board_emulator.run_script(actions, 2_100_000, sample_every_us=100_000)
    decoder = FrameDecoder()
    encoders = []
    for frame in result["frames"]:
        encoders += [m for t, m in decoder.feed(bytes.fromhex(frame["hex"])) if t == "MBOT_ENCODERS"]
    assert encoders, "no MBOT_ENCODERS frame"
    true = result["true_counts"]
    assert true["left"] > 1000 and true["right"] > 1000
    assert encoders[-1]["ticks"][:2] == [true["left"], true["right"]]


# --- the harness on its own tiny image ------------------------------------

def fram_model(initial: list[int], transfers: list[tuple[int, list[tuple[str, int]]]]) -> tuple[list[int], list[list[int]]]:
    """The MB85RC04V as its datasheet reads: bit 0 of the device address is A8;
    a write is word address then data; reads go on at the current address;
    addresses wrap at 512."""
    mem = list(initial)
    address = 0
    reads = []
    for device, ops in transfers:
        got = []
        first_write = True
        for op, value in ops:
            if op == "w" and first_write:
                address = ((device & 1) << 8) | value
                first_write = False
            elif op == "w":
                mem[address] = value
                address = (address + 1) % 512
            else:
                address = ((device & 1) << 8) | (address & 0xFF) if not got else address
                got.append(mem[address])
                address = (address + 1) % 512
        reads.append(got)
    return mem, reads


@needs_node
def test_fram_follows_the_mb85rc04v_semantics() -> None:
    out = run_check("fram")
    initial = [(i * 7 + 3) & 0xFF for i in range(512)]
    assert out["initial"] == initial
    r = ("r", 0)
    transfers = [
        (0x51, [("w", 0x10), ("w", 0xA5), ("w", 0x5A)]),
        (0x51, [("w", 0x0F), r, r, r, r]),
        (0x51, [r, r]),
        (0x51, [("w", 0xFF), ("w", 0x11), ("w", 0x22)]),
        (0x50, [("w", 0x00), r, r]),
    ]
    mem, reads = fram_model(initial, transfers)
    steps = out["steps"]
    got = [steps[k]["got"] for k in ("write", "random_read", "current_read", "wrap_write", "low_read")]
    assert got == reads
    # the same, spelled out: 0x10F unchanged, the two bytes written, 0x112 unchanged
    assert got[1] == [initial[0x10F], 0xA5, 0x5A, initial[0x112]]
    assert got[2] == [initial[0x113], initial[0x114]]
    assert got[4] == [0x22, initial[1]]
    assert out["final"] == mem
    assert all(steps[k]["abort"] == 0 for k in ("write", "random_read", "current_read"))


@needs_node
def test_the_absent_imu_address_is_nacked() -> None:
    out = run_check("fram")
    abrt_7b_addr_noack = 1 << 0
    assert out["steps"]["absent"]["abort"] & abrt_7b_addr_noack


def closed_form_position(t_s: float, vss: float, tau_s: float) -> float:
    """Position in counts from rest, starting mid-state (0.5), under constant drive."""
    return 0.5 + vss * t_s - vss * tau_s * (1.0 - math.exp(-t_s / tau_s))


def edge_time_s(n: int, vss: float, tau_s: float) -> float:
    """When the n-th edge comes: the count is floor(position), so from 0.5 the
    n-th integer is reached after n - 0.5 counts travelled. By bisection."""
    lo, hi = 0.0, 10.0
    for _ in range(100):
        mid = (lo + hi) / 2
        if abs(closed_form_position(mid, vss, tau_s) - 0.5) >= n - 0.5:
            hi = mid
        else:
            lo = mid
    return hi


FREE, TAU, DEADBAND, TOP = 20_000.0, 0.05, 0.05, 12_499


@needs_node
@pytest.mark.parametrize("compare, load", [(6250, 0.0), (9375, 0.0), (6250, 0.5)])
def test_quadrature_count_and_edge_times_follow_the_closed_form(compare: int, load: float) -> None:
    duration_us = 500_000
    out = run_check("motor", {"dutyCompare": compare, "top": TOP, "durationUs": duration_us, "freeSpeed": FREE,
                              "tau": TAU, "deadband": DEADBAND, "load": load})
    duty = compare / (TOP + 1)
    assert out["duty_read"] == pytest.approx(duty) and out["dir_read"] == 1
    vss = FREE * (1 - load) * (duty - DEADBAND) / (1 - DEADBAND)
    expected = math.floor(closed_form_position(duration_us / 1e6, vss, TAU))
    assert out["true_count"] == expected
    assert out["edge_count"] == expected  # one pin change per count
    # forward: A rises, B rises, A falls, B falls (A leads B)
    assert [(e["pin"], e["v"]) for e in out["first_edges"][:4]] == [("A", 1), ("B", 1), ("A", 0), ("B", 0)]
    for n, e in enumerate(out["first_edges"], start=1):
        assert e["t_ns"] == pytest.approx(edge_time_s(n, vss, TAU) * 1e9, abs=100)


@needs_node
def test_reverse_and_wiring_sign_swap_the_phase_order() -> None:
    back = run_check("motor", {"dirHigh": False, "durationUs": 100_000})
    assert back["true_count"] < 0
    assert [(e["pin"], e["v"]) for e in back["first_edges"][:2]] == [("B", 1), ("A", 1)]
    swapped = run_check("motor", {"wiringSign": -1, "durationUs": 100_000})
    assert swapped["true_count"] == -back["true_count"] > 0
    assert [(e["pin"], e["v"]) for e in swapped["first_edges"][:2]] == [("B", 1), ("A", 1)]


@needs_node
def test_duty_inside_the_deadband_does_not_turn_the_wheel() -> None:
    inside = round(0.04 * (TOP + 1))
    out = run_check("motor", {"dutyCompare": inside, "durationUs": 200_000})
    assert out["duty_read"] == pytest.approx(0.04) and out["true_count"] == 0 and out["edge_count"] == 0


@needs_node
def test_a_watchdog_reset_boots_the_chip_anew_and_keeps_fram_and_scratch() -> None:
    out = run_check("watchdog")
    # LOAD 1000 at the model's 2 MHz decrement, enabled at 100 us: fires at 600 us.
    assert out["before"] == 0
    assert [(r["t_us"], r["reason"]) for r in out["resets"]] == [(pytest.approx(600, abs=1), "timer")]
    assert out["scratch0"] == 0xCAFE0001 and out["reason"] == 1  # REASON.TIMER
    assert out["fram7"] == 0x42
    assert out["pc"] == 0x10000108  # the reset handler's loop of the new boot
    assert [r["reason"] for r in out["resets_after_trigger"]] == ["timer", "force"]


@needs_node
def test_malformed_elf_files_are_refused_with_a_reason() -> None:
    out = run_check("elf-errors")
    assert "too short" in out["empty"]
    assert "bad magic" in out["bad_magic"]
    assert "32-bit" in out["elf64"]
    assert "outside the file" in out["truncated"]


# --- the Python side --------------------------------------------------------

def test_a_missing_image_names_the_path_and_the_make_target(tmp_path: Path) -> None:
    if NODE is None or not HAVE_MODULES:
        pytest.skip("needs node and the emulator's packages")
    missing = tmp_path / "none.elf"
    with pytest.raises(EmulatorUnavailable, match=r"none\.elf.*make firmware"):
        board_emulator.run_script([], 1000, elf=missing)


def test_missing_node_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(EmulatorUnavailable, match="node is not on PATH"):
        board_emulator.check_ready()


@needs_image
def test_a_fram_image_of_the_wrong_size_is_refused() -> None:
    with pytest.raises(ValueError, match="512 bytes"):
        board_emulator.run_script([], 1000, elf=ELF, fram=b"\0" * 100)


@needs_image
def test_a_script_with_an_unknown_action_fails_naming_it() -> None:
    with pytest.raises(board_emulator.EmulatorFailed, match="unknown action"):
        board_emulator.run_script([{"t_us": 0, "action": "teleport"}], 1000)


@needs_image
def test_serve_on_pty_gets_ready_paced_and_stops() -> None:
    start = time.monotonic()
    with board_emulator.serve_on_pty() as (slave, ready):
        wall_s = time.monotonic() - start
        assert os.path.exists(slave)
        assert (ready["vid"], ready["pid"], ready["product"]) == (VID, PID, PRODUCT)
        # never ahead of real time: board time at ready is no more than the wall time
        assert ready["t_us"] / 1e6 <= wall_s
