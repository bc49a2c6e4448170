"""A flash UF2 for the RP2040 from the image's ELF (docs/firmware.md, "The image").

    python -m botlab.firmware.uf2 IMAGE.elf OUT.uf2

UF2 (Microsoft's USB flashing format, as the RP2040's bootrom reads it): 512-byte
blocks, each carrying 256 bytes of flash at a 256-aligned address, with the
family id of the RP2040, so that `picotool load` and the BOOTSEL drive accept it.
The bytes are the ELF's loadable segments at their load (physical) addresses that
fall in the flash window, .data's initial values included; gaps inside a page are
zero, pages with no byte are left out.
"""

from __future__ import annotations

import argparse
import struct
import sys
from pathlib import Path

from botlab.atomic import atomic_write_bytes

MAGIC_START0 = 0x0A324655
MAGIC_START1 = 0x9E5D5157
MAGIC_END = 0x0AB16F30
FLAG_FAMILY_ID_PRESENT = 0x00002000
RP2040_FAMILY_ID = 0xE48BFF56
BLOCK_BYTES = 512
PAYLOAD_BYTES = 256
DATA_FIELD_BYTES = 476
FLASH_BASE = 0x10000000
FLASH_BYTES = 2 * 1024 * 1024

_PT_LOAD = 1


class ImageError(ValueError):
    """An ELF that cannot become a flash UF2 (not ARM ELF32, nothing in flash)."""


def flash_segments(elf: bytes, name: str = "image") -> list[tuple[int, bytes]]:
    """(load address, bytes) of every PT_LOAD segment with file bytes in flash."""
    if len(elf) < 52 or elf[:4] != b"\x7fELF":
        raise ImageError(f"{name}: not an ELF file")
    if elf[4] != 1 or elf[5] != 1:
        raise ImageError(f"{name}: not a 32-bit little-endian ELF (the RP2040's)")
    e_machine = struct.unpack_from("<H", elf, 18)[0]
    if e_machine != 40:  # EM_ARM
        raise ImageError(f"{name}: ELF machine {e_machine}, not ARM (40)")
    e_phoff, = struct.unpack_from("<I", elf, 28)
    e_phentsize, e_phnum = struct.unpack_from("<HH", elf, 42)
    segments = []
    for i in range(e_phnum):
        offset = e_phoff + i * e_phentsize
        if offset + 32 > len(elf):
            raise ImageError(f"{name}: program header {i} past the end of the file")
        p_type, p_offset, _vaddr, p_paddr, p_filesz = struct.unpack_from("<IIIII", elf, offset)
        if p_type != _PT_LOAD or p_filesz == 0:
            continue
        if p_offset + p_filesz > len(elf):
            raise ImageError(f"{name}: segment {i} past the end of the file")
        if not (FLASH_BASE <= p_paddr and p_paddr + p_filesz <= FLASH_BASE + FLASH_BYTES):
            if FLASH_BASE <= p_paddr < FLASH_BASE + FLASH_BYTES:
                raise ImageError(f"{name}: segment {i} runs past the end of the 2 MB flash")
            continue
        segments.append((p_paddr, elf[p_offset:p_offset + p_filesz]))
    if not segments:
        raise ImageError(f"{name}: no loadable segment in flash (0x{FLASH_BASE:08x}..)")
    return segments


def pages(segments: list[tuple[int, bytes]]) -> dict[int, bytearray]:
    """The flash's 256-byte pages that hold any byte, by address."""
    out: dict[int, bytearray] = {}
    for address, data in segments:
        for i, byte in enumerate(data):
            page = (address + i) & ~(PAYLOAD_BYTES - 1)
            buf = out.setdefault(page, bytearray(PAYLOAD_BYTES))
            buf[(address + i) - page] = byte
    return out


def uf2_from_elf(elf: bytes, name: str = "image") -> bytes:
    """The UF2 file's bytes."""
    by_page = pages(flash_segments(elf, name))
    addresses = sorted(by_page)
    blocks = []
    for number, address in enumerate(addresses):
        header = struct.pack("<8I", MAGIC_START0, MAGIC_START1, FLAG_FAMILY_ID_PRESENT, address,
                             PAYLOAD_BYTES, number, len(addresses), RP2040_FAMILY_ID)
        data = bytes(by_page[address]) + bytes(DATA_FIELD_BYTES - PAYLOAD_BYTES)
        blocks.append(header + data + struct.pack("<I", MAGIC_END))
    return b"".join(blocks)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m botlab.firmware.uf2", description=__doc__.splitlines()[0])
    parser.add_argument("elf", type=Path)
    parser.add_argument("out", type=Path)
    args = parser.parse_args(argv)
    try:
        data = uf2_from_elf(args.elf.read_bytes(), str(args.elf))
    except (OSError, ImageError) as error:
        print(f"{parser.prog}: {error}", file=sys.stderr)
        return 2
    atomic_write_bytes(args.out, data)
    print(f"{args.out}: {len(data) // BLOCK_BYTES} blocks, family 0x{RP2040_FAMILY_ID:08X}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
