// Script mode: runs the board for a fixed board time, applying timed actions,
// and gathers what a test needs into one JSON-ready object.
//
// A script is {"duration_us": N, "sample_every_us": M (optional),
//              "actions": [{"t_us": T, "action": ..., ...}, ...]} with actions
//   {"action": "write", "cdc": 0|1, "hex": "..."}      bytes to the device
//   {"action": "battery_code", "code": 0..4095}
//   {"action": "wheel_load", "wheel": "left"|"right"|"spare", "load": 0..1}
//   {"action": "poke", "symbol": NAME | "address": N, "u32": V}   a word written
//       as a debugger would (the image's hang request, to prove its watchdog)
// Bytes written before enumeration wait in the host until it is configured.

const ACTIONS = new Set(['write', 'battery_code', 'wheel_load', 'poke']);

export class ScriptError extends Error {}

export function hexToBytes(hex) {
  if (typeof hex !== 'string' || hex.length % 2 !== 0 || /[^0-9a-fA-F]/.test(hex)) {
    throw new ScriptError(`not an even-length hex string: ${JSON.stringify(hex)}`);
  }
  const out = new Uint8Array(hex.length / 2);
  for (let i = 0; i < out.length; i++) out[i] = parseInt(hex.substr(2 * i, 2), 16);
  return out;
}

export const bytesToHex = (bytes) => Buffer.from(bytes).toString('hex');

export function validateScript(script) {
  if (typeof script !== 'object' || script === null) throw new ScriptError('script must be an object');
  const duration = script.duration_us;
  if (!(Number.isFinite(duration) && duration > 0)) throw new ScriptError('duration_us must be a number > 0');
  const every = script.sample_every_us ?? 0;
  if (!(Number.isFinite(every) && every >= 0)) throw new ScriptError('sample_every_us must be >= 0');
  const actions = script.actions ?? [];
  if (!Array.isArray(actions)) throw new ScriptError('actions must be a list');
  for (const [i, a] of actions.entries()) {
    if (!(Number.isFinite(a.t_us) && a.t_us >= 0)) throw new ScriptError(`action ${i}: t_us must be >= 0`);
    if (!ACTIONS.has(a.action)) throw new ScriptError(`action ${i}: unknown action ${JSON.stringify(a.action)}`);
    if (a.action === 'write') {
      if (a.cdc !== 0 && a.cdc !== 1) throw new ScriptError(`action ${i}: cdc must be 0 or 1`);
      hexToBytes(a.hex);
    } else if (a.action === 'battery_code') {
      if (!(Number.isInteger(a.code) && a.code >= 0 && a.code <= 4095)) {
        throw new ScriptError(`action ${i}: battery code must be an integer 0..4095, got ${a.code}`);
      }
    } else if (a.action === 'poke') {
      if (typeof a.symbol !== 'string' && !Number.isInteger(a.address)) {
        throw new ScriptError(`action ${i}: poke needs a symbol or an address`);
      }
      if (!(Number.isInteger(a.u32) && a.u32 >= 0 && a.u32 <= 0xffffffff)) {
        throw new ScriptError(`action ${i}: poke needs u32, an integer 0..0xFFFFFFFF`);
      }
    } else if (a.action === 'wheel_load') {
      if (!['left', 'right', 'spare'].includes(a.wheel)) throw new ScriptError(`action ${i}: no wheel ${a.wheel}`);
      if (!(typeof a.load === 'number' && a.load >= 0 && a.load <= 1)) {
        throw new ScriptError(`action ${i}: load must be in [0, 1], got ${a.load}`);
      }
    }
  }
  return { duration, every, actions: [...actions].sort((x, y) => x.t_us - y.t_us) };
}

function apply(board, a) {
  if (a.action === 'write') board.writeCdc(a.cdc, hexToBytes(a.hex));
  else if (a.action === 'battery_code') board.setBatteryCode(a.code);
  else if (a.action === 'wheel_load') board.setWheelLoad(a.wheel, a.load);
  else if (a.action === 'poke') board.pokeU32(a.symbol ?? a.address, a.u32);
}

export function runScript(board, script) {
  const { duration, every, actions } = validateScript(script);
  for (const a of actions) if (a.action === 'poke' && a.symbol !== undefined) board.symbol(a.symbol);
  const frames = [];
  const consoleChunks = [];
  let enumeratedUs = null;
  // Zero-length packets end a transfer but carry no bytes: left out.
  board.onFrames = (bytes, tNs) => {
    if (bytes.length) frames.push({ t_us: tNs / 1000, hex: bytesToHex(bytes) });
  };
  board.onConsole = (bytes) => consoleChunks.push(Buffer.from(bytes));
  const enumerations = [];
  board.onEnumerated = (_d, tNs) => {
    if (enumeratedUs === null) enumeratedUs = tNs / 1000;
    enumerations.push(tNs / 1000);
  };
  const samples = [];
  const startReal = process.hrtime.bigint();
  // Compared in whole ns, so a target always ends its wait (no float rounding).
  const ns = (us) => Math.round(us * 1000);
  const startNs = board.nowNs;
  const endNs = startNs + ns(duration);
  let nextSampleNs = every > 0 ? startNs : Infinity;
  let ai = 0;
  while (true) {
    while (ai < actions.length && startNs + ns(actions[ai].t_us) <= board.nowNs) apply(board, actions[ai++]);
    if (nextSampleNs <= board.nowNs) {
      samples.push({ t_us: board.nowUs, wheels: board.sampleDrives() });
      nextSampleNs += ns(every);
    }
    if (board.nowNs >= endNs) break;
    const nextActionNs = ai < actions.length ? startNs + ns(actions[ai].t_us) : Infinity;
    board.runUntilNs(Math.min(endNs, nextActionNs, nextSampleNs));
  }
  const realS = Number(process.hrtime.bigint() - startReal) / 1e9;
  return {
    duration_us: duration,
    end_us: board.nowUs,
    real_s: realS,
    enumerated_us: enumeratedUs,
    descriptors: board.usb.descriptors,
    usb_errors: board.usbErrors,
    frames,
    console: Buffer.concat(consoleChunks).toString('utf8'),
    samples,
    true_counts: board.trueCounts(),
    resets: board.resets,
    enumerations_us: enumerations,
    fram_hex: bytesToHex(board.fram.memory),
    fram_bytes_read: board.fram.bytesRead,
    fram_bytes_written: board.fram.bytesWritten,
    i2c0_addressed: board.bus.addressed,
    pending_out: { cdc0: board.usb.pending(2), cdc1: board.usb.pending(5) },
    chip_warnings: board.logger.summary(),
  };
}
