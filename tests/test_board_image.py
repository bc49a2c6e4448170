"""The board image (firmware/board/, docs/firmware.md "The image"): the files
`make firmware` makes for the MBot's RP2040, checked as the bootrom and
picotool would read them.

- build/firmware/botlab-mbot.uf2 is a flash UF2 for the RP2040: every block's
  magics, flags and family id, 256-byte payloads at 256-aligned flash addresses,
  numbered in order; its bytes are the ELF's, as objcopy (a second reader) gives
  them.
- The first 256 bytes of flash are a boot stage 2 whose CRC the bootrom accepts
  (CRC-32 MSB-first, polynomial 0x04C11DB7, init 0xFFFFFFFF, no final xor, over
  bytes 0-251, stored little-endian at 252), and the vector table is at
  0x10000100: an initial stack pointer in SRAM, a Thumb reset vector in flash.
- The image's config is the one botlab makes of the profile for the board's
  220 Hz main loop, bit for bit.
- The UF2 writer refuses what is not an RP2040 ELF, naming the file.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
from pathlib import Path

import pytest

from botlab import _core
from botlab.core import params
from botlab.firmware import uf2
from tests.test_firmware_build import FLASH, RAM, _layout, _value

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build" / "firmware"
ELF = BUILD / "botlab-mbot.elf"
UF2 = BUILD / "botlab-mbot.uf2"

pytestmark = pytest.mark.skipif(
    shutil.which("arm-none-eabi-gcc") is None or not Path("/usr/bin/cargo").exists(),
    reason="the board image needs arm-none-eabi-gcc and Debian's cargo: `make firmware` installs them",
)


@pytest.fixture(scope="module")
def image() -> Path:
    """The image as `make firmware` builds it (a no-op when it is up to date)."""
    result = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), "board",
                             f"PYTHON={ROOT / '.venv' / 'bin' / 'python'}"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    return ELF


def flash_bytes(elf: Path) -> bytes:
    """The flash from 0x10000000 as objcopy writes it (a reader other than botlab's)."""
    out = elf.with_suffix(".test.bin")
    subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", str(elf), str(out)], check=True)
    try:
        return out.read_bytes()
    finally:
        out.unlink()


def boot2_crc(data: bytes) -> int:
    """CRC-32/MPEG-2 bit by bit: MSB first, poly 0x04C11DB7, init all ones, no final xor."""
    crc = 0xFFFFFFFF
    for byte in data:
        crc ^= byte << 24
        for _ in range(8):
            crc = ((crc << 1) ^ 0x04C11DB7) if crc & 0x80000000 else crc << 1
            crc &= 0xFFFFFFFF
    return crc


def test_boot2_crc_routine_matches_the_known_check_value() -> None:
    # CRC-32/MPEG-2's published check value for "123456789".
    assert boot2_crc(b"123456789") == 0x0376E6E7


def test_the_uf2_is_a_flash_uf2_for_the_rp2040_holding_the_elfs_bytes(image: Path) -> None:
    data = UF2.read_bytes()
    assert len(data) % 512 == 0 and data
    flash = flash_bytes(image)
    blocks = [data[i:i + 512] for i in range(0, len(data), 512)]
    previous = -1
    for number, block in enumerate(blocks):
        m0, m1, flags, address, size, block_no, count, family = struct.unpack_from("<8I", block)
        assert (m0, m1, struct.unpack_from("<I", block, 508)[0]) == (0x0A324655, 0x9E5D5157, 0x0AB16F30)
        assert flags == 0x2000 and family == 0xE48BFF56  # family id present; RP2040
        assert size == 256 and address % 256 == 0 and address in FLASH and address > previous
        assert (block_no, count) == (number, len(blocks))
        offset = address - FLASH.start
        want = flash[offset:offset + 256].ljust(256, b"\0")
        assert block[32:32 + 256] == want, f"block {number} at {address:#x}"
        assert block[32 + 256:508] == bytes(476 - 256)
        previous = address
    # Every byte objcopy writes is in some block (no page left out).
    covered = {struct.unpack_from("<I", b, 12)[0] for b in blocks}
    for page in range(0, len(flash), 256):
        if any(flash[page:page + 256]):
            assert FLASH.start + page in covered, f"page {FLASH.start + page:#x} missing"


def test_boot2_passes_the_bootroms_crc_check_and_the_vectors_follow(image: Path) -> None:
    flash = flash_bytes(image)
    boot2 = flash[:256]
    assert any(boot2[:252]), "the boot2 slot is empty"
    assert boot2_crc(boot2[:252]) == struct.unpack_from("<I", boot2, 252)[0]
    initial_sp, reset = struct.unpack_from("<II", flash, 0x100)
    assert RAM.start < initial_sp <= RAM.stop
    assert reset & 1 == 1, "the reset vector must be a Thumb address"
    assert (reset & ~1) in FLASH and (reset & ~1) >= FLASH.start + 0x100 + 4 * 48


def test_the_boards_config_is_the_profiles_at_the_main_loop_rate(image: Path) -> None:
    from botlab.mbot.board import BOARD_RATE_HZ, board_profile
    from botlab.core._convert import to_c
    from botlab.robot.config import firmware_config

    nm = subprocess.run(["arm-none-eabi-nm", "-S", "--defined-only", str(image)], check=True,
                        capture_output=True, text=True).stdout
    rows = [line.split() for line in nm.splitlines() if line.endswith(" botlab_fw_config")]
    assert len(rows) == 1, "the image holds no botlab_fw_config"
    address, size = int(rows[0][0], 16), int(rows[0][1], 16)
    data = flash_bytes(image)[address - FLASH.start:address - FLASH.start + size]
    leaves, layout_size, _ = _layout(_core.FirmwareConfigC)
    assert size == layout_size
    want = to_c(firmware_config(board_profile("mbot-105"), None))
    assert abs(_value(want, "dt_s") - 1.0 / BOARD_RATE_HZ) < 1e-9
    differ = [path for path, offset, fmt in leaves
              if data[offset:offset + struct.calcsize(fmt)] != struct.pack(fmt, _value(want, path))]
    assert differ == []
    assert len(leaves) == len(params.flat_rows(_core.FirmwareConfigC))


@pytest.mark.parametrize("content, message", [
    (b"", "not an ELF"),
    (b"\x7fELF" + bytes(60), "not a 32-bit little-endian ELF"),
    (b"\x7fELF\x01\x01" + bytes(12) + struct.pack("<H", 62) + bytes(40), "not ARM"),
])
def test_the_uf2_writer_refuses_a_file_that_is_not_an_rp2040_elf(tmp_path: Path, content: bytes,
                                                                  message: str) -> None:
    path = tmp_path / "bad.elf"
    path.write_bytes(content)
    out = tmp_path / "out.uf2"
    assert uf2.main([str(path), str(out)]) == 2
    assert not out.exists()
    with pytest.raises(uf2.ImageError, match=message):
        uf2.uf2_from_elf(content, str(path))


def test_the_board_image_has_no_double_precision_no_heap_and_no_stdio(image: Path) -> None:
    """As the bench image (test_firmware_build): the core runs float only on the
    board too. The board's link found one way back to double: libgcc's int64 ->
    float went through it until botlab's __aeabi_l2f sat with the core."""
    from tests.test_firmware_build import forbidden_double, forbidden_heap_stdio

    nm = subprocess.run(["arm-none-eabi-nm", "--defined-only", str(image)], check=True,
                        capture_output=True, text=True).stdout
    symbols = {line.split()[-1] for line in nm.splitlines() if line.strip()}
    assert forbidden_double(symbols) == set()
    assert forbidden_heap_stdio(symbols) == set()
    assert "__aeabi_l2f" in symbols and "__aeabi_ul2f" in symbols
