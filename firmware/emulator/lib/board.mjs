// The emulated MBot control board: an RP2040 (rp2040js) running the image's ELF
// without a bootrom, with the board around it: the FRAM on I2C0, the battery
// divider on ADC channel 3, two (plus the spare) motors with quadrature
// encoders, and a USB host on the chip's USB port. Time is board time: virtual,
// in ns since the first boot, carried across watchdog resets.

import { RP2040 } from 'rp2040js';
import { ChipLogger } from './chip-logger.mjs';
import { signedDuty, pwmDuty, pinLevel } from './drive.mjs';
import { FLASH_BASE, loadFlashSegments, parseElf, parseSymbols } from './elf.mjs';
import { Fram } from './fram.mjs';
import { PioLockstep } from './pio-lockstep.mjs';
import { I2CBus } from './i2c-bus.mjs';
import { WheelModel } from './motor.mjs';
import { PlantWheel } from './plant-wheel.mjs';
import { PassMeter, StackMeter } from './measure.mjs';
import { UsbHost } from './usb-host.mjs';

// Boot stage 2 fills the first 256 bytes of flash; the vector table follows.
export const VECTOR_TABLE = FLASH_BASE + 0x100;
const WATCHDOG_PERIPHERAL = 0x40058; // rp2040js's key for WATCHDOG_BASE
const BATTERY_ADC_CHANNEL = 3;
const AIRCR = 0xd0c;
const AIRCR_VECTKEY = 0x05fa;
const AIRCR_SYSRESETREQ = 1 << 2;
const WATCHDOG_REASON_FORCE = 2;
const MAX_SLICE_NS = 20_000; // the longest the CPU runs between two looks at the pins
const EDGE_HORIZON_NS = 1_000_000; // how far ahead one edge search looks

export const WHEEL_PINS = Object.freeze([
  { name: 'left', pwmPin: 2, dirPin: 14, encA: 6, encB: 7 },
  { name: 'right', pwmPin: 3, dirPin: 15, encA: 8, encB: 9 },
  { name: 'spare', pwmPin: 12, dirPin: 13, encA: 10, encB: 11 },
]);

// The battery divider and the ADC's reference, as the image converts its code
// (docs/firmware.md): volts = code / 4096 x 3.0 V x 5.
export const BATTERY_DIVIDER = 5;
export const ADC_VREF_V = 3.0;

/** The ADC code the image reads for a battery at volts (its conversion's inverse). */
export function batteryCodeForVolts(volts, divider = BATTERY_DIVIDER, vref = ADC_VREF_V) {
  if (!(Number.isFinite(volts) && volts >= 0)) throw new RangeError(`battery volts must be finite and >= 0, got ${volts}`);
  return Math.max(0, Math.min(4095, Math.round((volts / divider / vref) * 4096)));
}

// The wheels a plant outside drives (plant-link.mjs); the spare keeps its model.
const PLANT_WHEELS = ['left', 'right'];

export const CDC0_IN = 2; // console
export const CDC0_OUT = 2;
export const CDC1_IN = 5; // frames
export const CDC1_OUT = 5;

export class EmulatedBoard {
  /**
   * @param {object} o
   * @param {Uint8Array} o.elf the image
   * @param {Uint8Array} [o.fram] 512 bytes of FRAM contents
   * @param {number} [o.batteryCode] 12-bit ADC code on channel 3
   * @param {object} [o.wheels] per wheel name: WheelModel params and forwardDirLevel
   * @param {boolean} [o.plant] the left and right encoders are a plant's outside (setPlantStep)
   */
  constructor({ elf, fram = null, batteryCode = 0, wheels = {}, logSink = null, pioCyclesPerStep = 8,
    pioSleep = true, plant = false, measure = false } = {}) {
    if (!(Number.isInteger(pioCyclesPerStep) && pioCyclesPerStep >= 1)) {
      throw new RangeError(`pioCyclesPerStep must be an integer >= 1, got ${pioCyclesPerStep}`);
    }
    this.pioCyclesPerStep = pioCyclesPerStep;
    this.pioCycleDebt = 0; // CPU cycles not yet given to the PIO
    this.pioSleep = pioSleep; // settled state machines sleep (pio-lockstep.mjs)
    this.elf = parseElf(elf);
    this.elfBytes = elf;
    this.symbolTable = null; // read on first use
    this.fram = new Fram(fram);
    this.bus = new I2CBus([this.fram]); // the IMU is absent: its address is NACKed
    this.batteryCode = 0;
    this.setBatteryCode(batteryCode);
    this.logger = new ChipLogger({ sink: logSink });
    this.onConsole = () => {};
    this.onFrames = () => {};
    this.onEnumerated = () => {};
    this.onReset = () => {};
    this.usbErrors = [];
    this.usb = new UsbHost({
      onData: (ep, bytes) => this.usbData(ep, bytes),
      onEnumerated: (d) => this.onEnumerated(d, this.nowNs),
      onError: (m) => this.usbErrors.push({ t_us: this.nowNs / 1000, message: m }),
    });
    this.wheels = WHEEL_PINS.map((pins) => {
      const { forwardDirLevel = 1, ...params } = wheels[pins.name] || {};
      if (forwardDirLevel !== 0 && forwardDirLevel !== 1) {
        throw new RangeError(`forwardDirLevel must be 0 or 1, got ${forwardDirLevel}`);
      }
      const model = plant && PLANT_WHEELS.includes(pins.name) ? new PlantWheel() : new WheelModel(params);
      return { ...pins, forwardDirLevel, model, next: null, searchedUntilNs: -1 };
    });
    this.epochNs = 0; // board time at the current chip's boot
    this.resets = [];
    this.resetPending = null;
    this.watchdogCarry = null;
    // measure.mjs: the pass's cycles and the stack's depth (the bench's figures)
    this.passMeter = measure ? new PassMeter(this) : null;
    this.stackMeter = measure ? new StackMeter(this) : null;
    this.boot();
  }

  /** The bench's figures (measure: true), or null. */
  measurements() {
    if (!this.passMeter) return null;
    return { pass: this.passMeter.summary(), stack_high_water_bytes: this.stackMeter.read(this.chip) };
  }

  get nowNs() {
    return this.epochNs + this.chip.clock.nanos;
  }

  get nowUs() {
    return this.nowNs / 1000;
  }

  setBatteryCode(code) {
    if (!Number.isInteger(code) || code < 0 || code > 4095) {
      throw new RangeError(`battery code must be an integer 0..4095, got ${code}`);
    }
    this.batteryCode = code;
    if (this.chip) this.chip.adc.channelValues[BATTERY_ADC_CHANNEL] = code;
  }

  setWheelLoad(name, load) {
    const w = this.wheel(name);
    w.model.beginSegment(this.nowNs, w.model.duty);
    w.model.setLoad(load);
    w.model.beginSegment(this.nowNs, w.model.duty);
    w.next = null;
    w.searchedUntilNs = -1;
  }

  /** The H-bridge duties the image drives now on the left and right motor pins. */
  plantDuties() {
    return PLANT_WHEELS.map((name) => {
      const w = this.wheel(name);
      return signedDuty(this.chip, w.pwmPin, w.dirPin, w.forwardDirLevel);
    });
  }

  /** The plant's next coupling step: its end (board ns), the encoders' counters there, the battery. */
  setPlantStep(endNs, leftCounts, rightCounts, batteryV) {
    const now = this.nowNs;
    for (const [name, counts] of [['left', leftCounts], ['right', rightCounts]]) {
      const w = this.wheel(name);
      w.model.setSegment(now, endNs, counts);
      w.next = null;
      w.searchedUntilNs = -1;
    }
    this.setBatteryCode(batteryCodeForVolts(batteryV));
  }

  /** The address of a symbol of the image (its ELF symbol table). */
  symbol(name) {
    if (!this.symbolTable) this.symbolTable = parseSymbols(this.elfBytes);
    const s = this.symbolTable.get(name);
    if (!s) throw new RangeError(`no symbol ${name} in the image`);
    return s.value;
  }

  /** Writes a 32-bit word as a debugger would (RAM or a register), by address or symbol. */
  pokeU32(target, value) {
    const address = typeof target === 'string' ? this.symbol(target) : target;
    if (!Number.isInteger(address) || address % 4 !== 0) {
      throw new RangeError(`poke needs a word-aligned address, got ${target}`);
    }
    this.chip.writeUint32(address >>> 0, value >>> 0);
  }

  wheel(name) {
    const w = this.wheels.find((x) => x.name === name);
    if (!w) throw new RangeError(`no wheel ${name}`);
    return w;
  }

  /** A fresh chip, as after power-on or a watchdog reset: flash loaded, core at the reset vector. */
  boot() {
    const chip = new RP2040();
    chip.logger = this.logger;
    loadFlashSegments(this.elf, chip.flash);
    // No bootrom: start as the bootrom would hand over after boot stage 2.
    chip.core.VTOR = VECTOR_TABLE;
    chip.core.reset(); // SP, PC (thumb bit cleared) from the vector table
    const watchdog = chip.peripherals[WATCHDOG_PERIPHERAL];
    if (this.watchdogCarry) {
      // Scratch registers and the reason survive a watchdog reset (datasheet 4.7).
      watchdog.scratchData.set(this.watchdogCarry.scratch);
      watchdog.reason = this.watchdogCarry.reason;
    }
    watchdog.onWatchdogTrigger = () => {
      // The chip resets here. Stop the watchdog's timer first: rp2040js keeps it
      // running, and its periodic alarm would fire again at the same instant.
      watchdog.alarm.enable = false;
      watchdog.timer.enable = false;
      this.resetPending = { reason: watchdog.reason, scratch: Uint32Array.from(watchdog.scratchData) };
    };
    // SCB.AIRCR SYSRESETREQ (cortex-m's sys_reset) resets the chip too;
    // rp2040js does not model it.
    const ppbWrite = chip.ppb.writeUint32.bind(chip.ppb);
    chip.ppb.writeUint32 = (offset, value) => {
      if (offset === AIRCR && (value >>> 16) === AIRCR_VECTKEY && value & AIRCR_SYSRESETREQ) {
        this.resetPending = { reason: 0, scratch: Uint32Array.from(watchdog.scratchData), cause: 'sysresetreq' };
        return;
      }
      ppbWrite(offset, value);
    };
    if (this.stackMeter) {
      if (this.chip) this.stackMeter.read(this.chip); // the chip before a reset
      this.stackMeter.paint(chip);
      this.passMeter.reset();
    }
    this.pio = new PioLockstep(chip, { sleep: this.pioSleep });
    this.bus.attach(chip, 0);
    this.usb.attach(chip);
    chip.adc.channelValues[BATTERY_ADC_CHANNEL] = this.batteryCode;
    this.chip = chip;
    for (const w of this.wheels) this.driveEncoderPins(w);
  }

  resetChip() {
    const { reason, scratch, cause } = this.resetPending;
    this.resetPending = null;
    const tNs = this.nowNs;
    const pc = this.chip.core.PC;
    this.epochNs = tNs;
    this.watchdogCarry = { reason, scratch };
    const why = cause || (reason === WATCHDOG_REASON_FORCE ? 'force' : 'timer');
    this.resets.push({ t_us: tNs / 1000, reason: why, pc });
    this.boot();
    this.onReset(this.resets[this.resets.length - 1]);
  }

  driveEncoderPins(w) {
    const { a, b } = w.model.pins();
    const pa = this.chip.gpio[w.encA];
    const pb = this.chip.gpio[w.encB];
    if (pa.rawInputValue !== !!a) pa.setInputValue(!!a);
    if (pb.rawInputValue !== !!b) pb.setInputValue(!!b);
  }

  usbData(ep, bytes) {
    if (ep === CDC0_IN) this.onConsole(bytes, this.nowNs);
    else if (ep === CDC1_IN) this.onFrames(bytes, this.nowNs);
  }

  writeCdc(index, bytes) {
    this.usb.write(index === 0 ? CDC0_OUT : CDC1_OUT, bytes);
  }

  /** Runs the board until board time tNs; exact to one instruction. */
  runUntilNs(tNs) {
    // Pick up what changed outside the CPU's run (a register poked from here).
    this.serviceWheels();
    while (this.nowNs < tNs) {
      if (this.resetPending) this.resetChip();
      let sliceEnd = Math.min(tNs, this.nowNs + MAX_SLICE_NS);
      for (const w of this.wheels) {
        if (w.next && w.next.tNs < sliceEnd) sliceEnd = Math.max(w.next.tNs, this.nowNs);
      }
      this.runChip(sliceEnd);
      this.serviceWheels();
    }
    if (this.resetPending) this.resetChip();
  }

  runUntilUs(tUs) {
    this.runUntilNs(tUs * 1000);
  }

  runForUs(dtUs) {
    this.runUntilNs(this.nowNs + dtUs * 1000);
  }

  runChip(endNs) {
    const { chip } = this;
    const { core, clock } = chip;
    const endLocal = endNs - this.epochNs;
    const cycleNs = 1e9 / chip.clkSys;
    const pio = this.pio;
    const per = this.pioCyclesPerStep;
    // Whether a PIO block runs is looked at once per slice (<= 20 us late).
    const pioRuns = pio.running;
    let debt = this.pioCycleDebt;
    const meter = this.passMeter;
    // clock.nanosCounter, not the clock.nanos getter: this loop runs once per instruction.
    while (clock.nanosCounter < endLocal && !this.resetPending) {
      if (core.waiting) {
        // WFI/WFE: jump to the next event, but not past the slice; with a
        // machine awake, one PIO step at a time.
        const toAlarm = clock.nextAlarm ? clock.nanosToNextAlarm : Infinity;
        let dt = Math.min(toAlarm, endLocal - clock.nanos);
        if (pioRuns && pio.busy) {
          pio.step(1);
          dt = Math.min(dt, cycleNs * per);
        }
        clock.tick(Math.max(0, dt));
        continue;
      }
      if (meter !== null) meter.step(core.PC, clock.nanosCounter, core, cycleNs);
      const cycles = core.executeInstruction();
      const dtNs = cycles * cycleNs;
      // clock.tick inlined for the common case of no alarm due: the call and
      // its loop are a tenth of the time an instruction takes here.
      const target = clock.nanosCounter + dtNs;
      const alarm = clock.nextAlarm;
      if (alarm && alarm.nanos <= target) clock.tick(dtNs);
      else clock.nanosCounter = target;
      if (pioRuns) {
        debt += cycles;
        if (debt >= per) {
          const steps = Math.floor(debt / per);
          debt -= steps * per;
          if (pio.busy) pio.step(steps);
        }
      }
    }
    this.pioCycleDebt = debt;
  }

  serviceWheels() {
    const now = this.nowNs;
    for (const w of this.wheels) {
      const m = w.model;
      // Edges due up to now, with the drive that held until now.
      while (w.next && w.next.tNs <= now) {
        m.takeEdge(w.next.dir);
        this.driveEncoderPins(w);
        w.next = m.nextEdge(w.next.tNs, w.next.tNs + EDGE_HORIZON_NS);
        w.searchedUntilNs = w.next ? w.next.tNs : now + EDGE_HORIZON_NS;
      }
      const duty = signedDuty(this.chip, w.pwmPin, w.dirPin, w.forwardDirLevel);
      if (duty !== m.duty) {
        m.beginSegment(now, duty);
        w.next = null;
        w.searchedUntilNs = -1;
      }
      if (!w.next && now + MAX_SLICE_NS > w.searchedUntilNs) {
        w.next = m.nextEdge(now, now + EDGE_HORIZON_NS);
        w.searchedUntilNs = w.next ? w.next.tNs : now + EDGE_HORIZON_NS;
      }
    }
  }

  /** What the image drives on the motor pins now, and the true encoder counts. */
  sampleDrives() {
    return this.wheels.map((w) => ({
      wheel: w.name,
      pwm_duty: pwmDuty(this.chip, w.pwmPin),
      dir: pinLevel(this.chip, w.dirPin),
      true_count: w.model.trueCount,
      speed_counts_per_s: w.model.speedAt(this.nowNs),
    }));
  }

  trueCounts() {
    return Object.fromEntries(this.wheels.map((w) => [w.name, w.model.trueCount]));
  }
}
