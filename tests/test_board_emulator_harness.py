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
  leading B forward, the wiring sign and the deadband), a PIO program that
  sees every edge in step with the CPU, watchdog resets that
  boot the chip anew keeping FRAM and the watchdog's scratch, and malformed
  ELF files refused.
- The image's board I/O against the harness: the battery code it reports, the
  duty it drives, its encoder counts equal to the true counts, the FRAM read at
  boot; and a host on the served pty through botlab's own Link.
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

# Skipped only without node or without the image (the brief's rule); missing
# node_modules is a failure that names `make emulator`.
needs_node = pytest.mark.skipif(NODE is None, reason="needs node (make emulator)")
needs_image = pytest.mark.skipif(
    NODE is None or not ELF.is_file(),
    reason=f"needs node and the image {ELF} (`make firmware`)",
)


def run_check(name: str, params: dict[str, Any] | None = None) -> Any:
    if not HAVE_MODULES:
        pytest.fail(f"{EMULATOR_DIR / 'node_modules'} has no rp2040js: run `make emulator`")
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


# 11.35 V by the image's conversion (code / 4096 x 3.0 V x 5): above the core's
# battery_low_v 10.5 V (mbot_board.h), so drive commands are taken.
BATTERY_CODE = 3100
DRIVE_FROM_US, DRIVE_UNTIL_US, RUN_US = 100_000, 500_000, 1_000_000
BOARD_RATE_HZ = 220


@pytest.fixture(scope="module")
def image_run() -> dict[str, Any]:
    """One run of the image as a host drives it: TIMESYNC every 50 ms from 50 ms
    (the link), MBOT_MOTOR_PWM_CMD 0.5 on both wheels from 100 to 500 ms, then 0
    so the wheels come to rest (0.5 s is 10 time constants) before the end."""
    if NODE is None or not ELF.is_file():
        pytest.skip(f"needs node and the image {ELF} (`make firmware`)")
    from botlab.mbot.frame import encode

    actions: list[dict[str, Any]] = []
    for i, t_us in enumerate(range(50_000, RUN_US, 50_000)):
        data = encode("MBOT_TIMESYNC", {"utime": t_us})
        if t_us >= DRIVE_FROM_US:
            pwm = [0.5, 0.5, 0.0] if t_us < DRIVE_UNTIL_US else [0.0, 0.0, 0.0]
            data += encode("MBOT_MOTOR_PWM_CMD", {"utime": t_us, "pwm": pwm})
        actions.append({"t_us": t_us, "action": "write", "cdc": 1, "hex": data.hex()})
    fram = bytes(range(256)) * 2
    return board_emulator.run_script(actions, RUN_US, sample_every_us=50_000, battery_code=BATTERY_CODE, fram=fram)


def decoded(run: dict[str, Any]) -> tuple[list[tuple[float, str, dict[str, Any]]], dict[str, int]]:
    from botlab.mbot.frame import FrameDecoder

    decoder = FrameDecoder()
    out = []
    for frame in run["frames"]:
        out += [(frame["t_us"], t, m) for t, m in decoder.feed(bytes.fromhex(frame["hex"]))]
    return out, dict(decoder.counters)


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
def test_the_image_runs_without_resets_or_drive_before_commands(image_run: dict[str, Any]) -> None:
    assert image_run["resets"] == [] and image_run["usb_errors"] == []
    assert image_run["end_us"] == pytest.approx(RUN_US, abs=1)
    for sample in image_run["samples"]:
        if sample["t_us"] < DRIVE_FROM_US:
            assert all(w["pwm_duty"] == 0 and w["true_count"] == 0 for w in sample["wheels"])
    assert len(bytes.fromhex(image_run["fram_hex"])) == 512


@needs_image
def test_the_images_frames_arrive_at_the_board_rate_and_decode_cleanly(image_run: dict[str, Any]) -> None:
    messages, counters = decoded(image_run)
    assert {k: v for k, v in counters.items() if k.startswith("dropped") or k == "bytes_skipped"} == {
        k: 0 for k in counters if k.startswith("dropped") or k == "bytes_skipped"}
    times = [t for t, topic, _ in messages if topic == "MBOT_ENCODERS"]
    assert times == sorted(times)
    assert times[0] < 100_000  # the link is up after the first TIMESYNC at 50 ms
    mean_period_us = (times[-1] - times[0]) / (len(times) - 1)
    assert mean_period_us == pytest.approx(1e6 / BOARD_RATE_HZ, rel=0.01)


@needs_image
def test_after_a_watchdog_reset_the_image_boots_anew_and_enumerates_again() -> None:
    out = run_check("image-reset", {"elf": str(ELF)})
    assert [(r["t_us"], r["reason"]) for r in out["resets"]] == [(pytest.approx(100_000, abs=1), "force")]
    first, second = out["enumerations_us"]
    # a new chip from the reset vector: the same boot, so the same time to enumerate
    assert second - 100_000 == pytest.approx(first, abs=1)
    assert out["usb_errors"] == []


HANG_MAGIC = int.from_bytes(b"HANG", "big")  # 0x48414E47, firmware/board/src/hang.rs
IMAGE_WATCHDOG_US = 100_000


@needs_image
def test_a_hung_image_is_reset_by_its_watchdog_and_says_so_after_the_reboot() -> None:
    """The image's hang request (a RAM word, as a debugger writes it) stops its loop
    feeding the watchdog: 100 ms later the chip resets, boots anew, enumerates
    again, and its status reports a watchdog reset once the link is back."""
    from botlab.mbot.frame import encode

    hang_us = 300_000
    actions: list[dict[str, Any]] = [
        {"t_us": t, "action": "write", "cdc": 1, "hex": encode("MBOT_TIMESYNC", {"utime": t}).hex()}
        for t in range(50_000, 1_200_000, 50_000)]
    actions.append({"t_us": hang_us, "action": "poke", "symbol": "BOTLAB_HANG_REQUEST", "u32": HANG_MAGIC})
    run = board_emulator.run_script(actions, 1_200_000)
    assert [r["reason"] for r in run["resets"]] == ["timer"]
    # fed last within a pass (1/220 s) before the hang, so it fires 100 ms after, less up to a pass
    reset_us = run["resets"][0]["t_us"]
    assert hang_us + IMAGE_WATCHDOG_US - 1e6 / BOARD_RATE_HZ <= reset_us <= hang_us + IMAGE_WATCHDOG_US
    first, second = run["enumerations_us"]
    assert second - reset_us == pytest.approx(first, abs=1)
    messages, _ = decoded(run)
    statuses = [(t, m) for t, topic, m in messages if topic == "BOTLAB_STATUS"]
    assert any(not m["watchdog_reset"] for t, m in statuses if t < reset_us)
    after = [m for t, m in statuses if t > reset_us]
    assert after and all(m["watchdog_reset"] for m in after)


@needs_image
def test_the_image_reports_the_battery_adc_code(image_run: dict[str, Any]) -> None:
    messages, _ = decoded(image_run)
    analog = [m for _, topic, m in messages if topic == "MBOT_ANALOG_IN"]
    assert analog and analog[-1]["raw"][3] == BATTERY_CODE


@needs_image
def test_the_image_drives_the_commanded_duty(image_run: dict[str, Any]) -> None:
    driving = [s for s in image_run["samples"] if DRIVE_FROM_US + 50_000 <= s["t_us"] < DRIVE_UNTIL_US]
    assert driving
    for sample in driving:
        left, right = sample["wheels"][:2]
        assert left["pwm_duty"] == pytest.approx(0.5, abs=0.01)
        assert right["pwm_duty"] == pytest.approx(0.5, abs=0.01)


@needs_image
def test_the_images_encoder_count_is_the_harness_count(image_run: dict[str, Any]) -> None:
    messages, _ = decoded(image_run)
    encoders = [m for _, topic, m in messages if topic == "MBOT_ENCODERS"]
    true = image_run["true_counts"]
    assert abs(true["left"]) > 500 and abs(true["right"]) > 500
    assert [abs(t) for t in encoders[-1]["ticks"][:2]] == [abs(true["left"]), abs(true["right"])]


@needs_image
def test_the_image_reads_the_fram_at_boot(image_run: dict[str, Any]) -> None:
    assert image_run["i2c0_addressed"].get("0x50", {}).get("ack", 0) >= 1
    assert image_run["fram_bytes_read"] >= 256


# --- the harness on its own tiny image ------------------------------------

Transfer = tuple[int, list[tuple[str, int]]]  # device address, [("w", byte) | ("r", 0)]


def fram_model(initial: list[int], transfers: list[Transfer]) -> tuple[list[int], list[list[int]]]:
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
def test_a_pio_state_machine_sees_every_edge_in_step_with_the_cpu() -> None:
    """rp2040js alone runs PIO from a real-time timer (never, in a synchronous
    run) and steps disabled machines too; the harness steps enabled ones with
    the CPU's clock. A program counting both edges of A must see all of them."""
    out = run_check("motor", {"pio": True, "durationUs": 200_000})
    n = out["true_count"]
    assert n > 1000
    # A changes on the way into phases 1 and 3: the odd counts in 1..n
    assert out["pio_a_edges"] == (n + 1) // 2 == -out["pio_x"]
    assert out["sm1_rx_empty"]  # loaded but disabled: it never pushed


# The motor model's fastest wheel: free speed at |duty| 1, 20 000 edges/s, 50 us
# between edges; 200 ms from rest is 4 time constants, near that speed.
@needs_node
@pytest.mark.parametrize("cycles_per_step, sleep", [(8, True), (8, False), (128, True), (1, True)])
def test_pio_sees_every_edge_at_the_fastest_wheel_asleep_or_not(cycles_per_step: int, sleep: bool) -> None:
    """A settled machine (waiting on an unchanged pin) sleeps until a pin, a
    register write or a FIFO read changes; asleep or stepped, at the chip's rate
    or 128 times slower, the edge counter sees every edge."""
    duration_us = 200_000
    out = run_check("motor", {"pio": True, "dutyCompare": TOP + 1, "durationUs": duration_us,
                              "pioCyclesPerStep": cycles_per_step, "pioSleep": sleep})
    n = out["true_count"]
    assert n == math.floor(closed_form_position(duration_us / 1e6, FREE, TAU))
    assert out["pio_a_edges"] == (n + 1) // 2 == -out["pio_x"]
    assert out["sm1_rx_empty"]
    steps_due = duration_us * 1000 / 8 / cycles_per_step  # 8 ns a clk_sys cycle
    if sleep and cycles_per_step <= 8:
        # between edges the machine waits on its pin: most of its steps are not run
        assert out["pio_steps_run"] < steps_due / 10
    elif not sleep:
        assert out["pio_steps_slept"] == 0 and out["pio_steps_run"] == pytest.approx(steps_due, rel=0.01)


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
def test_a_reset_boots_the_chip_anew_and_keeps_fram_and_scratch() -> None:
    out = run_check("watchdog")
    # LOAD 1000 at the model's 2 MHz decrement, enabled at 100 us: fires at 600 us.
    assert out["before"] == 0
    assert [(r["t_us"], r["reason"]) for r in out["resets"]] == [(pytest.approx(600, abs=1), "timer")]
    assert out["scratch0"] == 0xCAFE0001 and out["reason"] == 1  # REASON.TIMER
    assert out["fram7"] == 0x42
    assert out["pc"] == 0x10000108  # the reset handler's loop of the new boot
    assert [r["reason"] for r in out["resets_after_trigger"]] == ["timer", "force"]
    # SCB.AIRCR.SYSRESETREQ resets too, only with the 0x05FA key; REASON then reads 0
    assert out["resets_unkeyed"] == 2
    assert [r["reason"] for r in out["resets_final"]] == ["timer", "force", "sysresetreq"]
    assert out["reason_final"] == 0


@needs_node
def test_malformed_elf_files_are_refused_with_a_reason() -> None:
    out = run_check("elf-errors")
    assert "too short" in out["empty"]
    assert "bad magic" in out["bad_magic"]
    assert "32-bit" in out["elf64"]
    assert "outside the file" in out["truncated"]


# --- the Python side --------------------------------------------------------

@needs_node
def test_a_missing_image_names_the_path_and_the_make_target(tmp_path: Path) -> None:
    if not HAVE_MODULES:
        pytest.fail(f"{EMULATOR_DIR / 'node_modules'} has no rp2040js: run `make emulator`")
    missing = tmp_path / "none.elf"
    with pytest.raises(EmulatorUnavailable, match=r"none\.elf.*make firmware"):
        board_emulator.run_script([], 1000, elf=missing)


def test_missing_node_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(EmulatorUnavailable, match=r"node is not on PATH.*make emulator"):
        board_emulator.check_ready()


@needs_node
def test_missing_node_modules_name_the_path_and_the_make_target(monkeypatch: pytest.MonkeyPatch,
                                                               tmp_path: Path) -> None:
    monkeypatch.setattr(board_emulator, "EMULATOR_DIR", tmp_path)
    with pytest.raises(EmulatorUnavailable, match=r"node_modules has no rp2040js: run `make emulator`"):
        board_emulator.check_ready()


@needs_image
def test_a_fram_image_of_the_wrong_size_is_refused() -> None:
    with pytest.raises(ValueError, match="512 bytes"):
        board_emulator.run_script([], 1000, elf=ELF, fram=b"\0" * 100)


@needs_image
@pytest.mark.parametrize("actions, duration_us, motor, message", [
    ([{"t_us": 0, "action": "teleport"}], 1000, None, "unknown action"),
    ([{"t_us": 0, "action": "write", "cdc": 1, "hex": "abc"}], 1000, None, "even-length hex"),
    ([{"t_us": 0, "action": "write", "cdc": 1, "hex": "zz"}], 1000, None, "hex"),
    ([{"t_us": 0, "action": "write", "cdc": 2, "hex": "00"}], 1000, None, "cdc must be 0 or 1"),
    ([{"t_us": 0, "action": "battery_code", "code": 4096}], 1000, None, "0..4095"),
    ([{"t_us": 0, "action": "battery_code", "code": 1.5}], 1000, None, "0..4095"),
    ([{"t_us": 0, "action": "wheel_load", "wheel": "left", "load": None}], 1000, None, r"load must be in \[0, 1\]"),
    ([{"t_us": 0, "action": "wheel_load", "wheel": "left", "load": 1.5}], 1000, None, r"load must be in \[0, 1\]"),
    ([{"t_us": 0, "action": "wheel_load", "wheel": "middle", "load": 0}], 1000, None, "no wheel middle"),
    ([{"t_us": -1, "action": "battery_code", "code": 0}], 1000, None, "t_us must be >= 0"),
    ([], 0, None, "duration_us must be a number > 0"),
    ([], 1000, {"time_constant_s": 0}, "timeConstantS must be > 0"),
    ([], 1000, {"deadband": 1}, r"deadband must be in \[0, 1\)"),
    ([], 1000, {"left_wiring_sign": 0}, "wiringSign must be 1 or -1"),
    ([], 1000, {"free_speed": "nan"}, "must be a number"),
    ([{"t_us": 0, "action": "poke", "symbol": "NO_SUCH_SYMBOL", "u32": 1}], 1000, None, "no symbol NO_SUCH_SYMBOL"),
    ([{"t_us": 0, "action": "poke", "address": 0x20000001, "u32": 1}], 1000, None, "word-aligned"),
    ([{"t_us": 0, "action": "poke", "symbol": "BOTLAB_HANG_REQUEST", "u32": -1}], 1000, None, "0..0xFFFFFFFF"),
])
def test_a_bad_script_or_option_fails_naming_it(actions: list[dict[str, Any]], duration_us: int,
                                                motor: dict[str, Any] | None, message: str) -> None:
    with pytest.raises(board_emulator.EmulatorFailed, match=message):
        board_emulator.run_script(actions, duration_us, motor=motor)


@needs_image
def test_a_battery_code_out_of_range_is_refused_before_running() -> None:
    with pytest.raises(ValueError, match="0..4095"):
        board_emulator.run_script([], 1000, battery_code=5000)


@needs_image
def test_serve_on_pty_bridges_cdc1_both_ways_paced_and_stops() -> None:
    import select

    from botlab.mbot.frame import FrameDecoder, encode

    start = time.monotonic()
    with board_emulator.serve_on_pty() as slave:
        ready = slave.ready
        wall_s = time.monotonic() - start
        assert os.path.exists(slave)
        assert (ready["vid"], ready["pid"], ready["product"]) == (VID, PID, PRODUCT)
        # never ahead of real time: board time at ready is no more than the wall time
        assert ready["t_us"] / 1e6 <= wall_s
        fd = os.open(slave, os.O_RDWR | os.O_NOCTTY)
        try:
            os.write(fd, encode("MBOT_TIMESYNC", {"utime": 1}))  # brings the image's link up
            decoder = FrameDecoder()
            topics: set[str] = set()
            deadline = time.monotonic() + 60
            while "MBOT_ENCODERS" not in topics and time.monotonic() < deadline:
                if select.select([fd], [], [], 1.0)[0]:
                    topics |= {t for t, _ in decoder.feed(os.read(fd, 4096))}
            assert "MBOT_ENCODERS" in topics
        finally:
            os.close(fd)


@needs_image
def test_a_host_that_stops_reading_the_pty_neither_stalls_nor_keeps_node_from_stopping() -> None:
    """Node's tty stream writes a pty master synchronously: once the pty's buffer
    is full of unread frames, the emulator would block in write() and never see
    SIGTERM. The bridge writes without blocking (and drops past 1 MiB queued)."""
    import signal
    import termios
    import tty

    from botlab.mbot.frame import encode

    master, slave = os.openpty()
    tty.setraw(slave, termios.TCSANOW)
    proc = subprocess.Popen([str(NODE), str(board_emulator.RUN_MJS), "--elf", str(ELF), "--pty-fd", str(master)],
                            pass_fds=(master,), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    os.close(master)
    try:
        assert proc.stdout is not None and json.loads(proc.stdout.readline())["ready"]
        os.write(slave, encode("MBOT_TIMESYNC", {"utime": 1}))  # frames flow, nobody reads them
        time.sleep(10)
        assert proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=5) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()
        os.close(slave)


@needs_image
def test_link_open_takes_the_served_pty_and_a_second_open_is_refused_naming_its_holder(tmp_path: Path) -> None:
    """serve_on_pty's port opens as `botlab serve --serial-link`'s does: node holds
    both ends (the board's end is the master's holder, which open_serial's holder
    scan leaves out), this process neither, so Link.open takes it and hears the
    board; while that link is open a second open is refused naming this process."""
    from botlab.mbot.link import Link
    from botlab.mbot.transport import LinkClosed, open_serial

    port = tmp_path / "mbot"
    with board_emulator.serve_on_pty(link=port, battery_code=3300) as served:
        assert served == str(port) and os.path.islink(port)
        link = Link.open(f"serial:{port}", connect_timeout_s=60)
        try:
            assert link.received["MBOT_ENCODERS"] >= 1
            with pytest.raises(LinkClosed, match=rf"busy: already open in pid {os.getpid()} "):
                open_serial(str(port))
        finally:
            link.close()
        # closed, the port opens again: the pty outlived its first client
        again = open_serial(str(port))
        again.close()
    assert not os.path.lexists(port)  # the link goes with the server


@needs_image
def test_serve_on_pty_refuses_a_link_path_that_exists(tmp_path: Path) -> None:
    taken = tmp_path / "taken"
    taken.write_text("")
    with pytest.raises(FileExistsError, match="taken exists"):
        with board_emulator.serve_on_pty(link=taken):
            pass


IMAGE_BATTERY_SCALE_V = 3.0 * 5 / 4096  # the image's volts per code (docs/firmware.md)


@needs_image
def test_a_battery_voltage_reaches_the_image_as_the_code_it_converts_back() -> None:
    from botlab.mbot.frame import encode

    actions = [{"t_us": 50_000, "action": "write", "cdc": 1, "hex": encode("MBOT_TIMESYNC", {"utime": 1}).hex()}]
    run = board_emulator.run_script(actions, 150_000, battery_v=12.0)
    messages, _ = decoded(run)
    analog = [m for _, topic, m in messages if topic == "MBOT_ANALOG_IN"]
    assert analog and analog[-1]["raw"][3] == round(12.0 / IMAGE_BATTERY_SCALE_V) == 3277
    assert analog[-1]["volts"][3] == pytest.approx(12.0, abs=IMAGE_BATTERY_SCALE_V / 2)


@needs_node
@pytest.mark.parametrize("volts", [float("nan"), -1.0, float("inf")])
def test_a_battery_voltage_that_is_no_voltage_is_refused(volts: float) -> None:
    with pytest.raises(ValueError, match="battery_v must be a finite voltage >= 0"):
        board_emulator._common_args(ELF, None, False, None, None, volts)
