// The MB85RC04V FRAM (512 bytes, I2C) as the board's controller sees it.
// Device address 0b1010_00x: bit 0 of the 7-bit address is the 9th memory
// address bit (A8), so it answers at 0x50 (bytes 0..255) and 0x51 (256..511).
// A write transfer is: word address (A7..A0), then data bytes, auto-incrementing.
// A read transfer continues at the current address (the one after the last byte
// written or read, or the word address just sent), also auto-incrementing, and
// wraps from 511 to 0 like the part.

export const FRAM_SIZE_BYTES = 512;
export const FRAM_BASE_ADDRESS = 0x50;

export class Fram {
  constructor(contents) {
    this.memory = new Uint8Array(FRAM_SIZE_BYTES);
    if (contents) this.load(contents);
    this.currentAddress = 0;
    this.expectWordAddress = false;
    this.writeMode = false;
    this.bytesRead = 0; // data bytes, for tests of what the image did
    this.bytesWritten = 0;
  }

  load(contents) {
    if (contents.length !== FRAM_SIZE_BYTES) {
      throw new RangeError(`FRAM image must be ${FRAM_SIZE_BYTES} bytes, got ${contents.length}`);
    }
    this.memory.set(contents);
  }

  answers(address7) {
    return (address7 & 0x7e) === FRAM_BASE_ADDRESS;
  }

  /** A START (or repeated START) addressed to us, in write or read mode. */
  connect(address7, read) {
    const a8 = (address7 & 1) << 8;
    this.writeMode = !read;
    if (read) {
      // The device address of a read selects the page too (datasheet: A8 of a
      // current-address read comes from the device address word).
      this.currentAddress = a8 | (this.currentAddress & 0xff);
    } else {
      this.pendingA8 = a8;
      this.expectWordAddress = true;
    }
    return true; // ACK
  }

  writeByte(value) {
    if (!this.writeMode) return false;
    if (this.expectWordAddress) {
      this.currentAddress = this.pendingA8 | (value & 0xff);
      this.expectWordAddress = false;
      return true;
    }
    this.memory[this.currentAddress] = value & 0xff;
    this.bytesWritten++;
    this.currentAddress = (this.currentAddress + 1) % FRAM_SIZE_BYTES;
    return true;
  }

  readByte() {
    const value = this.memory[this.currentAddress];
    this.bytesRead++;
    this.currentAddress = (this.currentAddress + 1) % FRAM_SIZE_BYTES;
    return value;
  }

  stop() {
    this.expectWordAddress = false;
  }
}
