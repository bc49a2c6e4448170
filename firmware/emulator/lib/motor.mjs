// One wheel: a DC motor driven sign/magnitude (PWM duty on one pin, direction on
// another) with a first-order speed response, and its quadrature encoder.
//
// Units: a "count" is one quadrature edge (a change of A or B), so a decoder
// counting every edge (x4) reads exactly `trueCount`. Speeds are counts/s.
//
// Steady speed at duty d (-1..1): 0 when |d| <= deadband, else
//   freeSpeed * (1 - load) * sign(d) * (|d| - deadband) / (1 - deadband)
// and the speed approaches it as v' = (vss - v) / tau. Between two updates the
// drive is held, so position over an interval of length h is the closed form
//   x(h) = x0 + vss*h + (v0 - vss)*tau*(1 - exp(-h/tau)).

export const DEFAULT_MOTOR = Object.freeze({
  freeSpeedCountsPerS: 20000, // edges/s at |duty| = 1 with no load
  timeConstantS: 0.05,
  deadband: 0.05, // |duty| below this does not turn the wheel
  wiringSign: 1, // -1: A and B swapped on the board (forward then B leads A)
});

// Quadrature states for count mod 4, forward order: A rises first, then B
// (A leads B), then A falls, then B falls.
const PHASE_A = [0, 1, 1, 0];
const PHASE_B = [0, 0, 1, 1];

export function quadraturePins(count) {
  const phase = ((count % 4) + 4) % 4;
  return { a: PHASE_A[phase], b: PHASE_B[phase] };
}

export function steadySpeed(params, duty, load) {
  const mag = Math.min(1, Math.abs(duty));
  if (!(mag > params.deadband)) return 0; // also 0 for NaN
  const drive = (mag - params.deadband) / (1 - params.deadband);
  return Math.sign(duty) * params.freeSpeedCountsPerS * (1 - load) * drive;
}

export class WheelModel {
  constructor(params = {}) {
    this.params = { ...DEFAULT_MOTOR, ...params };
    if (!(this.params.freeSpeedCountsPerS >= 0 && Number.isFinite(this.params.freeSpeedCountsPerS))) {
      throw new RangeError('freeSpeedCountsPerS must be a finite number >= 0');
    }
    if (!(this.params.timeConstantS > 0 && Number.isFinite(this.params.timeConstantS))) {
      throw new RangeError('timeConstantS must be > 0');
    }
    if (!(this.params.deadband >= 0 && this.params.deadband < 1)) {
      throw new RangeError('deadband must be in [0, 1)');
    }
    if (this.params.wiringSign !== 1 && this.params.wiringSign !== -1) {
      throw new RangeError('wiringSign must be 1 or -1');
    }
    this.load = 0; // fraction of free speed lost to load, 0..1
    this.speed = 0; // counts/s, true shaft
    // counts, continuous; the count is floor(position), starting mid-state so
    // the first edge comes after half a count either way.
    this.position = 0.5;
    this.trueCount = 0; // integer edges emitted (signed, shaft forward positive)
    this.duty = 0;
    this.segmentStartNs = 0;
    this.segmentVss = 0;
    this.segmentV0 = 0;
    this.segmentX0 = this.position;
  }

  setLoad(load) {
    if (!(typeof load === 'number' && load >= 0 && load <= 1)) {
      throw new RangeError(`load must be in [0, 1], got ${load}`);
    }
    this.load = load;
  }

  /** Position (counts) at board time tNs within the current segment. */
  positionAt(tNs) {
    const h = (tNs - this.segmentStartNs) / 1e9;
    const tau = this.params.timeConstantS;
    return this.segmentX0 + this.segmentVss * h + (this.segmentV0 - this.segmentVss) * tau * (1 - Math.exp(-h / tau));
  }

  speedAt(tNs) {
    const h = (tNs - this.segmentStartNs) / 1e9;
    return this.segmentVss + (this.segmentV0 - this.segmentVss) * Math.exp(-h / this.params.timeConstantS);
  }

  /** Starts a new constant-drive segment at tNs with the duty the image drives now. */
  beginSegment(tNs, duty) {
    this.position = this.positionAt(tNs);
    this.speed = this.speedAt(tNs);
    this.duty = Number.isFinite(duty) ? duty : 0;
    this.segmentStartNs = tNs;
    this.segmentX0 = this.position;
    this.segmentV0 = this.speed;
    this.segmentVss = steadySpeed(this.params, this.duty, this.load);
  }

  /**
   * The next edge after `fromNs` and no later than `untilNs`, as {tNs, dir}, or
   * null. The count is floor(position): an edge forward where position reaches
   * trueCount + 1, back where it drops below trueCount. Found by bisection on
   * the closed form, on a sub-interval where the speed keeps its sign.
   */
  nextEdge(fromNs, untilNs) {
    let lo = fromNs;
    let hi = untilNs;
    // The speed changes sign at most once in a segment; search up to there first.
    const v0 = this.speedAt(lo);
    const v1 = this.speedAt(hi);
    if (v0 !== 0 && v1 !== 0 && Math.sign(v0) !== Math.sign(v1)) {
      const ratio = (this.segmentV0 - this.segmentVss) / -this.segmentVss;
      const tZero = this.segmentStartNs + this.params.timeConstantS * Math.log(ratio) * 1e9;
      if (tZero > lo && tZero < hi) hi = tZero;
    }
    const xHi = this.positionAt(hi);
    let dir;
    if (xHi >= this.trueCount + 1) dir = 1;
    else if (xHi < this.trueCount) dir = -1;
    else return hi < untilNs ? this.nextEdge(hi, untilNs) : null;
    const crossed = dir > 0 ? (x) => x >= this.trueCount + 1 : (x) => x < this.trueCount;
    for (let i = 0; i < 64 && hi - lo > 0.5; i++) {
      const mid = (lo + hi) / 2;
      if (crossed(this.positionAt(mid))) hi = mid;
      else lo = mid;
    }
    return { tNs: hi, dir };
  }

  /** Records an edge found by nextEdge; returns the pin levels to drive. */
  takeEdge(dir) {
    this.trueCount += dir;
    return this.pins();
  }

  /** Pin levels for the current count, after the wiring sign. */
  pins() {
    return quadraturePins(this.params.wiringSign * this.trueCount);
  }
}
