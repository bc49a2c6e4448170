// Reads the loadable segments of a 32-bit little-endian ARM ELF (the board image).
// Only what the harness needs: PT_LOAD program headers with their physical address
// (LMA), since initialised RAM data is stored in flash and copied by the image's own
// reset handler.

const PT_LOAD = 1;
const EM_ARM = 40;

export class ElfError extends Error {}

/** @returns {{entry: number, segments: {paddr: number, vaddr: number, data: Uint8Array, memsz: number}[]}} */
export function parseElf(bytes) {
  const buf = bytes instanceof Uint8Array ? bytes : new Uint8Array(bytes);
  if (buf.length < 52) throw new ElfError(`ELF too short: ${buf.length} bytes`);
  if (buf[0] !== 0x7f || buf[1] !== 0x45 || buf[2] !== 0x4c || buf[3] !== 0x46) {
    throw new ElfError('not an ELF file (bad magic)');
  }
  if (buf[4] !== 1) throw new ElfError('not a 32-bit ELF (EI_CLASS != 1)');
  if (buf[5] !== 1) throw new ElfError('not a little-endian ELF (EI_DATA != 1)');
  const view = new DataView(buf.buffer, buf.byteOffset, buf.byteLength);
  const machine = view.getUint16(18, true);
  if (machine !== EM_ARM) throw new ElfError(`not an ARM ELF (e_machine ${machine})`);
  const entry = view.getUint32(24, true);
  const phoff = view.getUint32(28, true);
  const phentsize = view.getUint16(42, true);
  const phnum = view.getUint16(44, true);
  if (phentsize < 32 || phoff + phnum * phentsize > buf.length) {
    throw new ElfError('program header table outside the file');
  }
  const segments = [];
  for (let i = 0; i < phnum; i++) {
    const at = phoff + i * phentsize;
    if (view.getUint32(at, true) !== PT_LOAD) continue;
    const offset = view.getUint32(at + 4, true);
    const vaddr = view.getUint32(at + 8, true);
    const paddr = view.getUint32(at + 12, true);
    const filesz = view.getUint32(at + 16, true);
    const memsz = view.getUint32(at + 20, true);
    if (offset + filesz > buf.length) throw new ElfError(`segment ${i} data outside the file`);
    if (filesz === 0) continue;
    segments.push({ paddr, vaddr, memsz, data: buf.subarray(offset, offset + filesz) });
  }
  return { entry, segments };
}

export const FLASH_BASE = 0x10000000;
export const FLASH_SIZE = 16 * 1024 * 1024;

/** Copies the segments stored in flash into `flash` (a Uint8Array of the flash). */
export function loadFlashSegments(elf, flash) {
  let loaded = 0;
  for (const seg of elf.segments) {
    const start = seg.paddr >>> 0;
    if (start < FLASH_BASE || start >= FLASH_BASE + FLASH_SIZE) continue;
    const offset = start - FLASH_BASE;
    if (offset + seg.data.length > flash.length) {
      throw new ElfError(`segment at 0x${start.toString(16)} overruns the flash`);
    }
    flash.set(seg.data, offset);
    loaded += seg.data.length;
  }
  if (loaded === 0) throw new ElfError('no loadable segment in flash (0x10000000..)');
  return loaded;
}

const SHT_SYMTAB = 2;

/** name -> {value, size} from the ELF's symbol table (empty when stripped). */
export function parseSymbols(bytes) {
  const buf = bytes instanceof Uint8Array ? bytes : new Uint8Array(bytes);
  const view = new DataView(buf.buffer, buf.byteOffset, buf.byteLength);
  const shoff = view.getUint32(32, true);
  const shentsize = view.getUint16(46, true);
  const shnum = view.getUint16(48, true);
  const symbols = new Map();
  if (shoff === 0 || shentsize < 40 || shoff + shnum * shentsize > buf.length) return symbols;
  const section = (i) => {
    const at = shoff + i * shentsize;
    return {
      type: view.getUint32(at + 4, true),
      offset: view.getUint32(at + 16, true),
      size: view.getUint32(at + 20, true),
      link: view.getUint32(at + 24, true),
      entsize: view.getUint32(at + 36, true),
    };
  };
  for (let i = 0; i < shnum; i++) {
    const symtab = section(i);
    if (symtab.type !== SHT_SYMTAB || symtab.entsize < 16 || symtab.link >= shnum) continue;
    const strtab = section(symtab.link);
    if (symtab.offset + symtab.size > buf.length || strtab.offset + strtab.size > buf.length) continue;
    for (let at = symtab.offset; at + 16 <= symtab.offset + symtab.size; at += symtab.entsize) {
      const nameAt = strtab.offset + view.getUint32(at, true);
      let end = nameAt;
      while (end < strtab.offset + strtab.size && buf[end] !== 0) end++;
      const name = new TextDecoder().decode(buf.subarray(nameAt, end));
      if (name) symbols.set(name, { value: view.getUint32(at + 4, true), size: view.getUint32(at + 8, true) });
    }
  }
  return symbols;
}
