// A minimal RP2040 ELF for checking the harness without the board image: a
// vector table at 0x10000100 whose reset handler is `b .` (an endless loop), so
// the CPU runs while a check drives the peripherals from outside, as a debugger
// would. Built byte by byte here; no compiler needed.

const FLASH = 0x10000000;
const CODE = FLASH + 0x108; // after the two vector words at 0x100
const STACK_TOP = 0x20042000;

export function tinyLoopElf() {
  const image = new Uint8Array(0x10c); // boot2 area, vectors, code
  const v = new DataView(image.buffer);
  v.setUint32(0x100, STACK_TOP, true);
  v.setUint32(0x104, CODE | 1, true); // Thumb
  v.setUint16(0x108, 0xe7fe, true); // b .
  const ehdr = 52;
  const phdr = 32;
  const out = new Uint8Array(ehdr + phdr + image.length);
  const d = new DataView(out.buffer);
  out.set([0x7f, 0x45, 0x4c, 0x46, 1, 1, 1]);
  d.setUint16(16, 2, true); // ET_EXEC
  d.setUint16(18, 40, true); // EM_ARM
  d.setUint32(20, 1, true);
  d.setUint32(24, CODE | 1, true);
  d.setUint32(28, ehdr, true); // e_phoff
  d.setUint16(40, ehdr, true);
  d.setUint16(42, phdr, true);
  d.setUint16(44, 1, true);
  const p = ehdr;
  d.setUint32(p, 1, true); // PT_LOAD
  d.setUint32(p + 4, ehdr + phdr, true);
  d.setUint32(p + 8, FLASH, true);
  d.setUint32(p + 12, FLASH, true);
  d.setUint32(p + 16, image.length, true);
  d.setUint32(p + 20, image.length, true);
  d.setUint32(p + 24, 5, true);
  out.set(image, ehdr + phdr);
  return out;
}
