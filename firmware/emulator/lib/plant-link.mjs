// The board's side of the coupling to the simulator's plant (docs/firmware.md
// "The board in the loop"): two pipes to the process that steps the plant.
// Board time leads: at each step's start the board says what its pins drive,
// the plant runs one coupling step with those duties held, and answers with
// the step's end in board time and what the pins read there.  Little-endian:
//
//   board -> plant, 24 bytes: f64 board_ns, f32 duty_left, f32 duty_right,
//                             u32 watchdog resets so far, u32 0
//   plant -> board, 32 bytes: f64 step_end_ns, f64 left_counts, f64 right_counts,
//                             f64 battery_v
//
// Duties are the H-bridge's, signed by the DIR pin (drive.mjs); counts are the
// encoder's raw counter as a real number (plant-wheel.mjs).

import fs from 'node:fs';

export const REQUEST_BYTES = 24;
export const REPLY_BYTES = 32;

function readExactly(fd, buffer) {
  let got = 0;
  while (got < buffer.length) {
    let n;
    try {
      n = fs.readSync(fd, buffer, got, buffer.length - got, null);
    } catch (e) {
      if (e.code === 'EAGAIN') continue; // a non-blocking pipe: the plant is still stepping
      if (e.code === 'EOF' || e.code === 'EPIPE') return false;
      throw e;
    }
    if (n === 0) return false;
    got += n;
  }
  return true;
}

function writeExactly(fd, buffer) {
  let put = 0;
  while (put < buffer.length) {
    try {
      put += fs.writeSync(fd, buffer, put, buffer.length - put);
    } catch (e) {
      if (e.code === 'EAGAIN') continue;
      if (e.code === 'EPIPE') return false;
      throw e;
    }
  }
  return true;
}

export class PlantLink {
  constructor(inFd, outFd) {
    this.inFd = inFd;
    this.outFd = outFd;
    this.request = Buffer.alloc(REQUEST_BYTES);
    this.reply = Buffer.alloc(REPLY_BYTES);
    this.steps = 0;
  }

  /**
   * One coupling step: the pins' duties out, the plant's answer in, the
   * wheels set to run to it.  Returns the step's end (board ns), or null when
   * the plant has gone (its pipe closed).
   */
  exchange(board) {
    const [left, right] = board.plantDuties();
    this.request.writeDoubleLE(board.nowNs, 0);
    this.request.writeFloatLE(left, 8);
    this.request.writeFloatLE(right, 12);
    this.request.writeUInt32LE(board.resets.length, 16);
    this.request.writeUInt32LE(0, 20);
    if (!writeExactly(this.outFd, this.request)) return null;
    if (!readExactly(this.inFd, this.reply)) return null;
    const endNs = this.reply.readDoubleLE(0);
    board.setPlantStep(endNs, this.reply.readDoubleLE(8), this.reply.readDoubleLE(16), this.reply.readDoubleLE(24));
    this.steps += 1;
    return endNs;
  }
}
