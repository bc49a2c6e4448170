// A wheel whose encoder is the simulator's (the board in the loop,
// docs/firmware.md "The board in the loop"): the plant gives the encoder's
// raw counter as a real number at the end of each coupling step, and the
// counter runs linearly to it over the step, so an edge falls where
// floor(counter) changes:
//     q(t) = q0 + (q1 - q0) (t - t0) / (t1 - t0),   t0 <= t <= t1
// held at q1 after t1 (a board that ran a few ns past the step).  At each
// step's end the pins are exactly the plant's count; between, the edges are
// where a constant speed over the step puts them.
//
// The interface is WheelModel's (motor.mjs) as board.mjs uses it.

import { quadraturePins } from './motor.mjs';

export class PlantWheel {
  constructor() {
    this.trueCount = 0; // floor(q) as the pins show it
    this.duty = 0; // what the image drives (board.mjs sets it); the plant reads it, not this model
    this.t0 = 0;
    this.q0 = 0;
    this.t1 = 0;
    this.q1 = 0;
  }

  /** Counter (counts, real) at board time tNs. */
  positionAt(tNs) {
    if (tNs >= this.t1 || this.t1 <= this.t0) return this.q1;
    if (tNs <= this.t0) return this.q0;
    return this.q0 + ((this.q1 - this.q0) * (tNs - this.t0)) / (this.t1 - this.t0);
  }

  speedAt(tNs) {
    if (tNs >= this.t1 || this.t1 <= this.t0) return 0;
    return ((this.q1 - this.q0) * 1e9) / (this.t1 - this.t0);
  }

  /** The next coupling step: from where the counter is at nowNs to q1 at t1Ns. */
  setSegment(nowNs, t1Ns, q1) {
    if (!Number.isFinite(q1) || !Number.isFinite(t1Ns)) {
      throw new RangeError(`the plant's counter must be finite, got ${q1} at ${t1Ns} ns`);
    }
    this.q0 = this.positionAt(nowNs);
    this.t0 = nowNs;
    this.t1 = Math.max(t1Ns, nowNs);
    this.q1 = q1;
  }

  beginSegment(_tNs, duty) {
    this.duty = Number.isFinite(duty) ? duty : 0;
  }

  /** The time q(t) reaches level within the step (its start when q is constant). */
  timeAt(level) {
    if (this.q1 === this.q0) return this.t0;
    return this.t0 + ((level - this.q0) / (this.q1 - this.q0)) * (this.t1 - this.t0);
  }

  /**
   * The next edge after fromNs and no later than untilNs, {tNs, dir}, or null.
   * The count runs monotonically to the step's end, floor(q1): forward where q
   * reaches trueCount + 1, back where it falls below trueCount, never before
   * fromNs (a count left behind is caught up at once). Deciding the direction
   * by the target, not by q(t) near a level, keeps rounding from ever turning
   * an edge back.
   */
  nextEdge(fromNs, untilNs) {
    const target = Math.floor(this.q1);
    if (target === this.trueCount) return null;
    const dir = target > this.trueCount ? 1 : -1;
    const t = Math.max(fromNs, this.timeAt(dir > 0 ? this.trueCount + 1 : this.trueCount));
    return t <= untilNs ? { tNs: t, dir } : null;
  }

  takeEdge(dir) {
    this.trueCount += dir;
    return this.pins();
  }

  pins() {
    return quadraturePins(this.trueCount);
  }
}
