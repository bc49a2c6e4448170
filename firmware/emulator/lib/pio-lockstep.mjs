// Runs rp2040js's PIO blocks in step with the CPU's virtual clock, and lets a
// state machine that has settled sleep until something it can see changes.
//
// rp2040js runs a PIO block from a real-time setTimeout loop (1000 steps per
// turn of node's event loop), unrelated to the emulated clock, and steps all
// four state machines, enabled or not. In a synchronous run that loop never
// turns, and paced runs would count encoder edges at the host's speed. Here
// its loop is disabled and the enabled machines step with the CPU's cycles
// (rp2040js models neither clock dividers nor delay cycles, so a machine
// executes one instruction per step), once per `cyclesPerStep` cycles
// (board.mjs): the machines then run that much slower than on the chip, which
// a polling quadrature counter does not notice while one pass of its loop
// stays much shorter than the time between two edges.
//
// Sleep. A machine's next step depends only on its own registers, its block's
// shared state (IRQ flags, FIFO levels, pin outputs, instruction memory,
// configuration), and the GPIO inputs. When that whole state is the same at
// two visits of one program counter, nothing outside having changed in
// between, the machine is in a loop that changes nothing: an encoder counter
// sampling still pins into a full FIFO, or a `wait` on an unchanged pin.
// Stepping it on would repeat the same states, so it sleeps, and wakes as
// soon as the outside changes: a GPIO input, any CPU (or DMA) write to its
// block, a read of a RX FIFO, or its block's IRQ flags. A woken machine goes
// on from the state it slept in; the loop's phase it resumes at is one its
// program passes through anyway. A machine that never repeats a state (a
// counter, a loop that pushes into a FIFO with room) never sleeps.

const RXF_FIRST = 0x020; // RXF0..RXF3: reading one pops a FIFO
const RXF_LAST = 0x02c;
// Steps without a visit of the anchor's program counter before another is
// taken: a program has 32 instructions, so any loop is seen within this.
const REANCHOR_STEPS = 64;

/**
 * GPIO input levels, cached: rp2040js recomputes `gpioValues` (30 getters)
 * on every `in pins` and every SIO GPIO_IN read. An input level changes only
 * with a pin's raw input, its pad (input enable) or its CTRL (input
 * override); each of those is watched, and a change marks the cache stale
 * and counts as outside activity.
 */
function cacheGpioInputs(chip, lockstep) {
  let stale = true;
  let values = 0;
  const touch = () => {
    stale = true;
    lockstep.activity++;
  };
  for (const pin of chip.gpio) {
    for (const key of ['rawInputValue', 'padValue', 'ctrl']) {
      let held = pin[key];
      Object.defineProperty(pin, key, {
        configurable: true,
        enumerable: true,
        get: () => held,
        set: (v) => {
          if (v !== held) {
            held = v;
            touch();
          }
        },
      });
    }
  }
  Object.defineProperty(chip, 'gpioValues', {
    configurable: true,
    get: () => {
      if (stale) {
        const { gpio } = chip;
        let result = 0;
        for (let i = 0; i < gpio.length; i++) if (gpio[i].inputValue) result |= 1 << i;
        values = result;
        stale = false;
      }
      return values;
    },
  });
}

// One machine's state as the words compared between two visits (see Sleep).
const SNAPSHOT_WORDS = 24;

function snapshot(m, pio, activity, out) {
  out[0] = m.pc;
  out[1] = m.x;
  out[2] = m.y;
  out[3] = m.inputShiftReg;
  out[4] = m.inputShiftCount;
  out[5] = m.outputShiftReg;
  out[6] = m.outputShiftCount;
  out[7] = m.execValid ? 1 : 0;
  out[8] = m.execOpcode;
  out[9] = m.waiting ? 1 : 0;
  out[10] = m.waitType;
  out[11] = m.waitIndex;
  out[12] = m.waitPolarity ? 1 : 0;
  out[13] = m.waitDelay;
  out[14] = m.execCtrl;
  out[15] = m.rxFIFO.itemCount;
  out[16] = m.txFIFO.itemCount;
  out[17] = pio.irq;
  out[18] = pio.fdebug;
  out[19] = pio.pinValues;
  out[20] = pio.pinDirections;
  out[21] = pio.rxStall;
  out[22] = pio.txStall;
  out[23] = activity;
}

function same(a, b) {
  for (let i = 0; i < SNAPSHOT_WORDS; i++) if (a[i] !== b[i]) return false;
  return true;
}

/** The two PIO blocks of one chip, stepped by the board's run loop. */
export class PioLockstep {
  constructor(chip, { sleep = true } = {}) {
    this.pios = chip.pio;
    this.sleepEnabled = sleep;
    // Bumped by anything outside a machine that it could see change.
    this.activity = 0;
    // Steps executed and steps skipped asleep, for the speed report.
    this.stepsRun = 0;
    this.stepsSlept = 0;
    this.state = [];
    for (const pio of this.pios) {
      pio.run = () => {}; // no setTimeout loop
      const read = pio.readUint32.bind(pio);
      const write = pio.writeUint32.bind(pio);
      pio.readUint32 = (offset) => {
        if (offset >= RXF_FIRST && offset <= RXF_LAST) this.activity++;
        return read(offset);
      };
      pio.writeUint32 = (offset, value) => {
        this.activity++;
        write(offset, value);
      };
      this.state.push(pio.machines.map(() => ({
        asleep: false,
        sleptAt: -1, // activity when it fell asleep
        sleptIrq: 0,
        anchorPc: -1,
        sinceAnchor: 0,
        anchor: new Float64Array(SNAPSHOT_WORDS),
        now: new Float64Array(SNAPSHOT_WORDS),
      })));
    }
    cacheGpioInputs(chip, this);
    // Whether some enabled machine may need a step (false: all asleep, and
    // the activity they slept at is still the current one).
    this.quietAt = -1;
  }

  /** True when some block runs (a machine enabled). */
  get running() {
    return !(this.pios[0].stopped && this.pios[1].stopped);
  }

  /** True when stepping could change something: a machine is awake, or the outside moved. */
  get busy() {
    return this.quietAt !== this.activity;
  }

  /** Steps every enabled, awake state machine of the running blocks `cycles` times. */
  step(cycles) {
    if (cycles <= 0) return;
    let allAsleep = true;
    for (let p = 0; p < this.pios.length; p++) {
      const pio = this.pios[p];
      if (pio.stopped) continue;
      const machines = pio.machines;
      const states = this.state[p];
      for (let c = 0; c < cycles; c++) {
        for (let i = 0; i < 4; i++) {
          const m = machines[i];
          if (!m.enabled) continue;
          const s = states[i];
          if (s.asleep) {
            if (s.sleptAt === this.activity && s.sleptIrq === pio.irq) {
              this.stepsSlept++;
              continue;
            }
            s.asleep = false;
            s.anchorPc = -1;
          }
          m.step();
          this.stepsRun++;
          if (!this.sleepEnabled) continue;
          if (m.pc === s.anchorPc) {
            snapshot(m, pio, this.activity, s.now);
            if (same(s.now, s.anchor)) {
              s.asleep = true;
              s.sleptAt = this.activity;
              s.sleptIrq = pio.irq;
              continue;
            }
            s.anchor.set(s.now);
            s.sinceAnchor = 0;
          } else if (s.anchorPc < 0 || ++s.sinceAnchor > REANCHOR_STEPS) {
            s.anchorPc = m.pc;
            s.sinceAnchor = 0;
            snapshot(m, pio, this.activity, s.anchor);
          }
        }
      }
      pio.checkChangedPins();
      if (allAsleep) {
        for (let i = 0; i < 4; i++) {
          if (machines[i].enabled && !states[i].asleep) allAsleep = false;
        }
      }
    }
    this.quietAt = allAsleep ? this.activity : -1;
  }
}
