// Checks of the harness's own parts on a tiny looping image, driven from outside
// the CPU (register writes as a debugger would do them). Prints one JSON object
// per check; tests/test_board_emulator_harness.py compares it with values it
// derives itself.
//   node harness-checks.mjs fram|motor|watchdog|elf-errors [json-params]

import { readFileSync } from 'node:fs';
import { EmulatedBoard } from '../lib/board.mjs';
import { parseElf } from '../lib/elf.mjs';
import { tinyLoopElf } from './tiny-elf.mjs';

const I2C0 = 0x40044000;
const IC_CON = 0x00, IC_TAR = 0x04, IC_DATA_CMD = 0x10, IC_ENABLE = 0x6c, IC_RXFLR = 0x78;
const IC_TX_ABRT_SOURCE = 0x80, IC_CLR_TX_ABRT = 0x54;
const CMD_READ = 1 << 8, CMD_STOP = 1 << 9, CMD_RESTART = 1 << 10;

const check = process.argv[2];
const params = process.argv[3] ? JSON.parse(process.argv[3]) : {};

function i2cTransfer(board, address, commands) {
  const w = (o, v) => board.chip.writeUint32(I2C0 + o, v);
  const r = (o) => board.chip.readUint32(I2C0 + o);
  w(IC_ENABLE, 0);
  w(IC_TAR, address);
  w(IC_ENABLE, 1);
  const got = [];
  for (const c of commands) {
    w(IC_DATA_CMD, c);
    board.runForUs(40); // a byte's bus time (9 bits at 400 kHz is 22.5 us) and margin
    while (r(IC_RXFLR) > 0) got.push(r(IC_DATA_CMD) & 0xff);
  }
  board.runForUs(100);
  while (r(IC_RXFLR) > 0) got.push(r(IC_DATA_CMD) & 0xff);
  const abort = r(IC_TX_ABRT_SOURCE);
  r(IC_CLR_TX_ABRT);
  return { got, abort };
}

function framCheck() {
  const fram = new Uint8Array(512).map((_, i) => (i * 7 + 3) & 0xff);
  const board = new EmulatedBoard({ elf: tinyLoopElf(), fram });
  board.runForUs(10);
  const steps = {};
  // Write two bytes at 0x110 (device 0x51: A8 = 1, word address 0x10).
  steps.write = i2cTransfer(board, 0x51, [0x10, 0xa5, CMD_STOP | 0x5a]);
  // Random read of 4 bytes from 0x10f: word address, then a restarted read.
  steps.random_read = i2cTransfer(board, 0x51, [0x0f, CMD_RESTART | CMD_READ, CMD_READ, CMD_READ, CMD_READ | CMD_STOP]);
  // Current-address read: continues after the last byte read (0x113).
  steps.current_read = i2cTransfer(board, 0x51, [CMD_READ, CMD_READ | CMD_STOP]);
  // A write across the top of memory wraps to 0.
  steps.wrap_write = i2cTransfer(board, 0x51, [0xff, 0x11, CMD_STOP | 0x22]);
  // Device 0x50 reads the lower page.
  steps.low_read = i2cTransfer(board, 0x50, [0x00, CMD_RESTART | CMD_READ, CMD_READ | CMD_STOP]);
  // Nobody at the IMU's address: NACK.
  steps.absent = i2cTransfer(board, 0x68, [CMD_STOP | 0x75]);
  return { initial: Array.from(fram), steps, final: Array.from(board.fram.memory) };
}

function motorCheck() {
  const { dutyCompare = 6250, top = 12499, dirHigh = true, durationUs = 500000, wiringSign = 1,
    freeSpeed = 20000, tau = 0.05, deadband = 0.05, load = 0, pioCyclesPerStep = 8, pioSleep = true } = params;
  const board = new EmulatedBoard({
    elf: tinyLoopElf(), pioCyclesPerStep, pioSleep,
    wheels: { left: { freeSpeedCountsPerS: freeSpeed, timeConstantS: tau, deadband, wiringSign } },
  });
  if (load) board.setWheelLoad('left', load);
  // Pin 2 to PWM (function 4), pin 14 to SIO (5) as an output; pads input-enabled.
  board.chip.writeUint32(0x40014000 + 8 * 2 + 4, 4);
  board.chip.writeUint32(0x40014000 + 8 * 14 + 4, 5);
  board.chip.writeUint32(0xd0000024, 1 << 14); // GPIO_OE_SET
  board.chip.writeUint32(dirHigh ? 0xd0000014 : 0xd0000018, 1 << 14);
  const slice1 = 0x40050000 + 0x14;
  board.chip.writeUint32(slice1 + 0x04, 1 << 4); // DIV 1
  board.chip.writeUint32(slice1 + 0x10, top);
  board.chip.writeUint32(slice1 + 0x0c, dutyCompare); // A
  if (params.pio) loadEdgeCounter(board);
  const startNs = board.nowNs;
  board.chip.writeUint32(slice1 + 0x00, 1); // enable
  // Record every change of the encoder pins with its board time.
  const edges = [];
  const a = board.chip.gpio[6];
  const b = board.chip.gpio[7];
  const origA = a.setInputValue.bind(a);
  const origB = b.setInputValue.bind(b);
  a.setInputValue = (v) => { edges.push({ t_ns: board.nowNs - startNs, pin: 'A', v: v ? 1 : 0 }); origA(v); };
  b.setInputValue = (v) => { edges.push({ t_ns: board.nowNs - startNs, pin: 'B', v: v ? 1 : 0 }); origB(v); };
  const realStart = process.hrtime.bigint();
  let pioLast = null;
  if (params.pio) {
    // Drain SM0's 4-deep RX FIFO every 100 us as the image's loop would (a full
    // FIFO drops new pushes); the last value read is the count.
    for (let t = 0; t < durationUs; t += 100) {
      board.runForUs(Math.min(100, durationUs - t));
      pioLast = drainEdgeCounter(board) ?? pioLast;
    }
  } else {
    board.runForUs(durationUs);
  }
  return {
    ...(params.pio ? { pio_a_edges: pioLast === null ? null : -pioLast,
      pio_x: board.chip.pio[0].machines[0].x | 0,
      sm1_rx_empty: !!(board.chip.readUint32(PIO0 + 0x004) & (1 << 9)),
      pio_steps_run: board.pio.stepsRun, pio_steps_slept: board.pio.stepsSlept } : {}),
    start_ns: startNs,
    end_ns: board.nowNs - startNs,
    true_count: board.wheel('left').model.trueCount,
    duty_read: board.sampleDrives()[0].pwm_duty,
    dir_read: board.sampleDrives()[0].dir,
    first_edges: edges.slice(0, 8),
    edge_count: edges.length,
    last_edge_ns: edges.length ? edges[edges.length - 1].t_ns : null,
    pins: { a: a.rawInputValue ? 1 : 0, b: b.rawInputValue ? 1 : 0 },
    real_ns: Number(process.hrtime.bigint() - realStart),
  };
}

// A PIO program counting both edges of A (GPIO 6) in X, pushing X after each:
//   0: wait 1 pin 0   1: jmp x-- 2   2: mov isr, x   3: push noblock
//   4: wait 0 pin 0   5: jmp x-- 6   6: mov isr, x   7: push noblock   (wrap 7 -> 0)
// loaded into PIO0, run on SM0 only; SM1 gets the same program but stays
// disabled, and must not run.
const PIO0 = 0x50200000;
const EDGE_COUNTER = [0x20a0, 0x0042, 0xa0c1, 0x8000, 0x2020, 0x0046, 0xa0c1, 0x8000];

function loadEdgeCounter(board) {
  const w = (o, v) => board.chip.writeUint32(PIO0 + o, v);
  board.chip.writeUint32(0x4001c000 + 4 + 4 * 6, 0x56); // GPIO 6 pad: input enabled
  EDGE_COUNTER.forEach((ins, i) => w(0x048 + 4 * i, ins));
  for (const sm of [0, 1]) {
    const base = 0x0c8 + 0x18 * sm;
    w(base + 0x04, 7 << 12); // EXECCTRL: wrap top 7, bottom 0
    w(base + 0x14, 6 << 15); // PINCTRL: IN_BASE 6
  }
  w(0x000, 1); // CTRL: SM0 enabled
}

function drainEdgeCounter(board) {
  const r = (o) => board.chip.readUint32(PIO0 + o);
  let last = null;
  while (!(r(0x004) & (1 << 8))) last = r(0x020) | 0; // SM0's RX FIFO until empty
  return last;
}

function watchdogCheck() {
  const fram = new Uint8Array(512).fill(0x5c);
  const board = new EmulatedBoard({ elf: tinyLoopElf(), fram });
  board.runForUs(100);
  board.fram.memory[7] = 0x42; // as if the image had written it
  const WD = 0x40058000;
  board.chip.writeUint32(WD + 0x0c, 0xcafe0001); // SCRATCH0
  board.chip.writeUint32(WD + 0x04, 1000); // LOAD: 500 us at the model's 2 MHz decrement (RP2040-E1)
  board.chip.writeUint32(WD + 0x00, 1 << 30); // ENABLE
  board.runForUs(400);
  const before = board.resets.length;
  board.runForUs(400);
  const after = { resets: board.resets.map((r) => ({ ...r })), scratch0: board.chip.readUint32(WD + 0x0c) >>> 0,
    reason: board.chip.readUint32(WD + 0x08), pc: board.chip.core.PC, fram7: board.fram.memory[7] };
  // A forced reset (CTRL.TRIGGER) too.
  board.chip.writeUint32(WD + 0x00, 1 << 31);
  board.runForUs(10);
  const afterTrigger = board.resets.map((r) => ({ ...r }));
  // SYSRESETREQ through SCB.AIRCR; a write without the key does nothing.
  board.chip.writeUint32(0xe000ed0c, 1 << 2);
  board.runForUs(10);
  const unkeyed = board.resets.length;
  board.chip.writeUint32(0xe000ed0c, (0x05fa << 16) | (1 << 2));
  board.runForUs(10);
  return { before, ...after, resets_after_trigger: afterTrigger, resets_unkeyed: unkeyed,
    resets_final: board.resets, reason_final: board.chip.readUint32(WD + 0x08), now_us: board.nowUs };
}

// The board image after a watchdog reset forced from outside (CTRL.TRIGGER, as
// if the image had asked for it): the chip boots anew and the host enumerates
// it again.
function imageReset() {
  const board = new EmulatedBoard({ elf: readFileSync(params.elf) });
  const enumerations = [];
  board.onEnumerated = (_d, tNs) => enumerations.push(tNs / 1000);
  board.runUntilUs(100_000);
  board.chip.writeUint32(0x40058000, 1 << 31);
  board.runUntilUs(300_000);
  return { enumerations_us: enumerations, resets: board.resets, usb_errors: board.usbErrors };
}

function elfErrors() {
  const out = {};
  const cases = {
    empty: new Uint8Array(0),
    bad_magic: new Uint8Array(64).fill(1),
    elf64: Uint8Array.from([0x7f, 0x45, 0x4c, 0x46, 2, 1, ...new Array(58).fill(0)]),
    truncated: tinyLoopElf().subarray(0, 90),
  };
  for (const [name, bytes] of Object.entries(cases)) {
    try {
      parseElf(bytes);
      new EmulatedBoard({ elf: bytes });
      out[name] = null;
    } catch (e) {
      out[name] = e.message;
    }
  }
  return out;
}

const checks = {
  fram: framCheck, motor: motorCheck, watchdog: watchdogCheck, 'elf-errors': elfErrors, 'image-reset': imageReset,
};
if (!checks[check]) {
  process.stderr.write(`unknown check ${check}; one of ${Object.keys(checks).join(', ')}\n`);
  process.exit(2);
}
process.stdout.write(JSON.stringify(checks[check]()) + '\n');
