// What the bench measures of the image in the loop (docs/firmware.md, "The
// board in the loop"): each call of the control pass in cycles, and the stack's
// high-water mark.
//
// The pass: botlab_shim_pass (the C core's pass) from its first instruction to
// the instruction it returns to, counted in clk_sys cycles of board time.
// The stack: at each boot the RAM between the end of .bss and the initial stack
// pointer is painted with a word; the deepest word no longer painted is the
// stack's high-water mark (cortex-m-rt puts the stack at the top of RAM).

const PAINT = 0xa5c3_5a3c;
const RAM_BASE = 0x2000_0000;
const PASS_SYMBOL = 'botlab_shim_pass';

export class PassMeter {
  constructor(board) {
    this.start = board.symbol(PASS_SYMBOL) & ~1;
    this.cycles = [];
    this.returnTo = -1;
    this.enteredNs = 0;
  }

  /** Called before each instruction with the PC and the chip's clock. */
  step(pc, nanos, core, cycleNs) {
    if (this.returnTo < 0) {
      if (pc === this.start) {
        this.returnTo = core.registers[14] & ~1; // LR
        this.enteredNs = nanos;
      }
    } else if (pc === this.returnTo) {
      this.cycles.push(Math.round((nanos - this.enteredNs) / cycleNs));
      this.returnTo = -1;
    }
  }

  /** A reset mid-pass: that pass never ended. */
  reset() {
    this.returnTo = -1;
  }

  summary() {
    const n = this.cycles.length;
    if (n === 0) return { passes: 0 };
    const sorted = Float64Array.from(this.cycles).sort();
    const mean = this.cycles.reduce((a, b) => a + b, 0) / n;
    return { passes: n, mean_cycles: mean, worst_cycles: sorted[n - 1], p99_cycles: sorted[Math.floor(0.99 * (n - 1))] };
  }
}

export class StackMeter {
  constructor(board) {
    this.bottom = (board.symbol('__ebss') + 3) & ~3;
    this.top = board.symbol('_stack_start');
    this.highWater = 0;
  }

  paint(chip) {
    const view = new DataView(chip.sram.buffer, chip.sram.byteOffset, chip.sram.byteLength);
    for (let a = this.bottom; a < this.top - 64; a += 4) view.setUint32(a - RAM_BASE, PAINT, true);
  }

  /** The deepest the stack went since the last paint, kept as the most over boots. */
  read(chip) {
    const view = new DataView(chip.sram.buffer, chip.sram.byteOffset, chip.sram.byteLength);
    let a = this.bottom;
    while (a < this.top - 64 && view.getUint32(a - RAM_BASE, true) === PAINT) a += 4;
    this.highWater = Math.max(this.highWater, this.top - a);
    return this.highWater;
  }
}
