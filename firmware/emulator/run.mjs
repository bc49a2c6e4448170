#!/usr/bin/env node
// botlab's MBot board emulator (docs/firmware.md, "The emulator").
//   node firmware/emulator/run.mjs --script FILE.json     one JSON document on stdout
//   node firmware/emulator/run.mjs --pty-fd N             CDC1 bridged to fd N, paced
// Run with --help for the options.

import { readFileSync, writeFileSync, existsSync } from 'node:fs';
import { parseArgs } from 'node:util';
import { isatty } from 'node:tty';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { EmulatedBoard, batteryCodeForVolts } from './lib/board.mjs';
import { PlantLink } from './lib/plant-link.mjs';
import { runScript } from './lib/script.mjs';
import { serve } from './lib/serve.mjs';
import { FRAM_SIZE_BYTES } from './lib/fram.mjs';

const HELP = `usage: node run.mjs [--elf PATH] (--script FILE.json | --pty-fd N | --duration-us N) [options]
  --elf PATH              the image (default: the repository's build/firmware/botlab-mbot.elf)
  --fram FILE             512 bytes loaded into the FRAM at start (default: zeros); with
                          --fram-save a missing FILE is created at exit
  --fram-save             write the FRAM back to --fram at exit
  --battery-code N        ADC channel 3 code, 0..4095 (default 2048)
  --battery-v V           or the battery voltage, with --battery-divider (default 5) and --adc-vref
                          (default 3.0): code = round(V / divider / vref x 4096), the inverse of the
                          image's volts = code / 4096 x 3.0 V x 5 (docs/firmware.md)
  --free-speed C          motor free speed, quadrature edges/s at |duty| 1 (default 20000)
  --time-constant-s S     motor time constant (default 0.05)
  --deadband D            |duty| below which a wheel does not turn (default 0.05)
  --left-wiring-sign S    1 or -1 (-1: A/B swapped), also --right-wiring-sign, --spare-wiring-sign
  --dir-forward-level L   DIR level for forward, 0 or 1 (default 1)
  --pty-slave-fd N        the pty's slave, held open here so the pty outlives each client's
                          close: the serving process then holds both ends, as botlab serve does; what a
                          client left unread is dropped 1.1 s of board time after its last write
  --ready-timeout-us N    board time to wait for USB enumeration in --pty-fd mode (default 10000000)
  --plant-fds IN,OUT      with --pty-fd: the left and right encoders and the battery are a plant's, stepped
                          by the process at the other end of these pipes (lib/plant-link.mjs; botlab serve
                          --firmware); the motor options then do not apply to them
  --rate X                with --pty-fd: board time runs at most X times the wall clock's pace; max: as fast
                          as it runs (default 1)
  --measure               with --pty-fd: at the end, one JSON line on stdout with the control pass's cycles
                          (botlab_shim_pass: mean, worst, p99) and the stack's high-water mark (lib/measure.mjs)
  --pio-cycles-per-step N PIO state machines step once per N clk_sys cycles (default 8; 1 is the
                          chip's rate, slower to emulate)
  --no-pio-sleep          step settled state machines too (lib/pio-lockstep.mjs; slower, the same counts)
  --chip-log              pass rp2040js's warnings to stderr`;

function fail(message, code = 2) {
  process.stderr.write(`run.mjs: ${message}\n`);
  process.exit(code);
}

// The default image is the repository's, wherever this is run from.
const REPO = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');
const DEFAULT_ELF = path.join(REPO, 'build', 'firmware', 'botlab-mbot.elf');

let opt;
try {
  ({ values: opt } = parseArgs({ options: {
    elf: { type: 'string', default: DEFAULT_ELF },
    fram: { type: 'string' },
    'fram-save': { type: 'boolean', default: false },
    'battery-code': { type: 'string' },
    'battery-v': { type: 'string' },
    'battery-divider': { type: 'string', default: '5' },
    'adc-vref': { type: 'string', default: '3.0' },
    'free-speed': { type: 'string' },
    'time-constant-s': { type: 'string' },
    deadband: { type: 'string' },
    'left-wiring-sign': { type: 'string' },
    'right-wiring-sign': { type: 'string' },
    'spare-wiring-sign': { type: 'string' },
    'dir-forward-level': { type: 'string' },
    script: { type: 'string' },
    'pty-fd': { type: 'string' },
    'pty-slave-fd': { type: 'string' },
    'duration-us': { type: 'string' },
    'ready-timeout-us': { type: 'string', default: '10000000' },
    'plant-fds': { type: 'string' },
    rate: { type: 'string', default: '1' },
    measure: { type: 'boolean', default: false },
    'pio-cycles-per-step': { type: 'string', default: '8' },
    'no-pio-sleep': { type: 'boolean', default: false },
    'chip-log': { type: 'boolean', default: false },
    help: { type: 'boolean', default: false },
  },
  strict: true }));
} catch (e) {
  fail(`${e.message}\n${HELP}`);
}
if (opt.help) { process.stdout.write(HELP + '\n'); process.exit(0); }

const num = (name) => {
  if (opt[name] === undefined) return undefined;
  const v = Number(opt[name]);
  if (!Number.isFinite(v)) fail(`--${name} must be a number, got ${JSON.stringify(opt[name])}`);
  return v;
};

if (!existsSync(opt.elf)) fail(`no image at ${opt.elf} (build it: make firmware)`);
let fram = null;
if (opt.fram && existsSync(opt.fram)) {
  fram = readFileSync(opt.fram);
  if (fram.length !== FRAM_SIZE_BYTES) fail(`--fram ${opt.fram}: ${fram.length} bytes, want ${FRAM_SIZE_BYTES}`);
} else if (opt.fram && !opt['fram-save']) {
  fail(`--fram ${opt.fram}: no such file`);
}
let batteryCode = num('battery-code');
if (opt['battery-v'] !== undefined) {
  try {
    batteryCode = batteryCodeForVolts(num('battery-v'), num('battery-divider'), num('adc-vref'));
  } catch (e) {
    fail(`--battery-v: ${e.message}`);
  }
}
const motor = {};
if (num('free-speed') !== undefined) motor.freeSpeedCountsPerS = num('free-speed');
if (num('time-constant-s') !== undefined) motor.timeConstantS = num('time-constant-s');
if (num('deadband') !== undefined) motor.deadband = num('deadband');
if (num('dir-forward-level') !== undefined) motor.forwardDirLevel = num('dir-forward-level');
const wheels = {};
for (const name of ['left', 'right', 'spare']) {
  wheels[name] = { ...motor };
  const s = num(`${name}-wiring-sign`);
  if (s !== undefined) wheels[name].wiringSign = s;
}

let plant = null;
if (opt['plant-fds'] !== undefined) {
  const fds = opt['plant-fds'].split(',').map(Number);
  if (fds.length !== 2 || !fds.every((fd) => Number.isInteger(fd) && fd >= 0)) {
    fail(`--plant-fds must be two file descriptors IN,OUT, got ${JSON.stringify(opt['plant-fds'])}`);
  }
  if (opt['pty-fd'] === undefined) fail('--plant-fds needs --pty-fd (the plant steps a served board)');
  plant = new PlantLink(fds[0], fds[1]);
}
const rate = opt.rate === 'max' ? Infinity : num('rate');
if (!(rate > 0)) fail(`--rate must be a number > 0 or max, got ${JSON.stringify(opt.rate)}`);

let board;
try {
  board = new EmulatedBoard({
    elf: readFileSync(opt.elf), fram, batteryCode: batteryCode ?? 2048, wheels,
    pioCyclesPerStep: num('pio-cycles-per-step'), pioSleep: !opt['no-pio-sleep'], plant: plant !== null,
    measure: opt.measure,
    logSink: opt['chip-log'] ? (m) => process.stderr.write(`[rp2040js] ${m}\n`) : null,
  });
} catch (e) {
  fail(`${opt.elf}: ${e.message}`);
}

function saveFram() {
  if (opt.fram && opt['fram-save']) writeFileSync(opt.fram, board.fram.memory);
}

if (opt.script) {
  let script;
  try {
    script = JSON.parse(readFileSync(opt.script, 'utf8'));
  } catch (e) {
    fail(`--script ${opt.script}: ${e.message}`);
  }
  let result;
  try {
    result = runScript(board, script);
  } catch (e) {
    fail(`--script ${opt.script}: ${e.message}`);
  }
  saveFram();
  process.stdout.write(JSON.stringify(result) + '\n');
} else {
  const stop = { requested: false };
  for (const sig of ['SIGTERM', 'SIGINT']) process.on(sig, () => { stop.requested = true; });
  const ptyFd = opt['pty-fd'] !== undefined ? num('pty-fd') : null;
  // Only held: an inherited fd stays open for the process's life.
  if (opt['pty-slave-fd'] !== undefined && !isatty(num('pty-slave-fd'))) {
    fail(`--pty-slave-fd ${opt['pty-slave-fd']}: not a terminal`);
  }
  const durationUs = num('duration-us') ?? Infinity;
  const slaveFd = opt['pty-slave-fd'] !== undefined ? num('pty-slave-fd') : null;
  const code = await serve(board, { ptyFd, stop, durationUs, readyTimeoutUs: num('ready-timeout-us'), plant, rate,
    slaveFd });
  saveFram();
  process.exit(code);
}
