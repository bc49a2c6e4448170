// Serve mode: the board runs paced to `rate` times real time (never ahead of
// it: it sleeps when ahead, and otherwise runs as fast as it can; Infinity:
// never sleeps), CDC1 is bridged to an open pseudo-terminal master fd, CDC0's
// console lines go to stderr. With a plant (plant-link.mjs), each turn is
// one coupling step of the plant's choosing instead of CHUNK_NS.

import fs from 'node:fs';
import net from 'node:net';
import tty from 'node:tty';
import { setTimeout as sleep } from 'node:timers/promises';

const CHUNK_NS = 1_000_000; // board time run between two turns of the event loop
const MAX_QUEUED_OUT = 1 << 20; // bytes held for a pty nobody reads, then dropped
// The board's own watchdog: 1 s of board time without a TIMESYNC stops it
// publishing. Past that (and a margin) with nothing from the host, the host is
// gone: what it left unread is dropped, as botlab serve's port does at its
// watchdog, so that the next program on the port reads none of it.
const HOST_GONE_NS = 1_100_000_000;

/** Drops what waits unread on the pty's slave (tcflush's work), by reading it. */
function flushSlave(slaveFd, log) {
  let fd = -1;
  try {
    fd = fs.openSync(`/proc/self/fd/${slaveFd}`, fs.constants.O_RDONLY | fs.constants.O_NONBLOCK
      | fs.constants.O_NOCTTY);
    const sink = Buffer.alloc(65536);
    let dropped = 0;
    for (;;) {
      let n;
      try {
        n = fs.readSync(fd, sink, 0, sink.length, null);
      } catch (e) {
        if (e.code === 'EAGAIN') break;
        throw e;
      }
      if (n === 0) break;
      dropped += n;
    }
    return dropped;
  } catch (e) {
    log(`[emulator] could not drop the pty's unread frames: ${e.message}`);
    return 0;
  } finally {
    if (fd >= 0) fs.closeSync(fd);
  }
}

/**
 * A stream on the pty master that never blocks the emulator. Node's tty stream
 * writes a pty master synchronously (libuv cannot reopen a master, so it keeps
 * the fd blocking), and a host that stops reading would then stall the board
 * and its SIGTERM handler. A pipe handle opened on the fd makes it
 * non-blocking and queues writes instead.
 */
function openPty(fd, log) {
  try {
    const { Pipe, constants } = process.binding('pipe_wrap');
    const handle = new Pipe(constants.SOCKET);
    const err = handle.open(fd);
    if (err) throw new Error(`pipe open: ${err}`);
    return new net.Socket({ handle, readable: true, writable: true });
  } catch (e) {
    log(`[emulator] pty fd ${fd} opened as a tty (${e.message}): writes may block if nobody reads`);
    return new tty.ReadStream(fd);
  }
}

export async function serve(board, { ptyFd, readyExtra = {}, readyTimeoutUs = 10_000_000, durationUs = Infinity,
  log = (line) => process.stderr.write(line + '\n'), stop = { requested: false }, plant = null, rate = 1,
  slaveFd = null }) {
  if (!(rate > 0)) throw new RangeError(`rate must be > 0 (Infinity: as fast as it runs), got ${rate}`);
  const pty = ptyFd != null ? openPty(ptyFd, log) : null;
  let lastHostNs = 0;
  let hostGone = true;
  let dropped = 0;
  if (pty) {
    pty.on('data', (d) => {
      lastHostNs = board.nowNs;
      hostGone = false;
      board.writeCdc(1, d);
    });
    // EIO once the other side closed the slave: the bridge is over, the board goes on.
    pty.on('error', (e) => log(`[emulator] pty: ${e.code || e.message}`));
  }
  // CDC1's bytes wait here, not in the socket, until the pty has taken the last
  // write: what waits can then be dropped when the host goes.
  const waiting = [];
  let waitingBytes = 0;
  const pump = () => {
    while (waiting.length && pty.writableLength === 0 && !pty.destroyed) {
      const chunk = waiting.shift();
      waitingBytes -= chunk.length;
      pty.write(chunk);
    }
  };
  if (pty) pty.on('drain', pump);
  board.onFrames = (bytes) => {
    if (!pty || pty.destroyed) return;
    if (waitingBytes > MAX_QUEUED_OUT) { dropped += bytes.length; return; }
    waiting.push(Buffer.from(bytes));
    waitingBytes += bytes.length;
    pump();
  };
  let consoleLine = '';
  board.onConsole = (bytes) => {
    consoleLine += Buffer.from(bytes).toString('utf8');
    let nl;
    while ((nl = consoleLine.indexOf('\n')) >= 0) {
      log(`[board] ${consoleLine.slice(0, nl).replace(/\r$/, '')}`);
      consoleLine = consoleLine.slice(nl + 1);
    }
  };
  let ready = false;
  board.onEnumerated = (d, tNs) => {
    ready = true;
    const line = {
      ready: true, t_us: tNs / 1000,
      vid: d.device.idVendor, pid: d.device.idProduct,
      manufacturer: d.strings[d.device.iManufacturer] ?? null,
      product: d.strings[d.device.iProduct] ?? null,
      ...readyExtra,
    };
    process.stdout.write(JSON.stringify(line) + '\n');
  };
  board.onReset = (r) => log(`[emulator] watchdog reset at ${r.t_us} us (${r.reason})`);
  const wallStart = process.hrtime.bigint();
  const boardStartNs = board.nowNs;
  while (!stop.requested && board.nowNs - boardStartNs < durationUs * 1000) {
    if (!ready && board.nowNs - boardStartNs > readyTimeoutUs * 1000) {
      const errors = board.usbErrors.map((e) => e.message);
      const line = { ready: false, error: 'USB not enumerated', t_us: board.nowUs, usb_errors: errors };
      process.stdout.write(JSON.stringify(line) + '\n');
      return 3;
    }
    let endNs = board.nowNs + CHUNK_NS;
    if (plant) {
      endNs = plant.exchange(board);
      if (endNs === null) { log('[emulator] the plant closed its pipe: stopping'); break; }
    }
    board.runUntilNs(endNs);
    if (pty) pump(); // a write the pty finished after the last frame came
    if (!hostGone && board.nowNs - lastHostNs > HOST_GONE_NS) {
      hostGone = true;
      if (slaveFd != null && pty) {
        const unread = flushSlave(slaveFd, log) + waitingBytes;
        waiting.length = 0;
        waitingBytes = 0;
        log(`[emulator] no host on the port for ${HOST_GONE_NS / 1e9} s of board time: the ${unread} bytes it `
          + 'left unread dropped');
      }
    }
    if (rate === Infinity) { await new Promise((r) => setImmediate(r)); continue; }
    const wallNs = Number(process.hrtime.bigint() - wallStart);
    const aheadNs = (board.nowNs - boardStartNs) / rate - wallNs;
    if (aheadNs > 1_000_000) await sleep(aheadNs / 1e6);
    else await new Promise((r) => setImmediate(r));
  }
  if (dropped) log(`[emulator] ${dropped} bytes of CDC1 dropped: nobody read the pty`);
  const measured = board.measurements();
  if (measured) process.stdout.write(JSON.stringify({ measurements: measured, cdc1_dropped_bytes: dropped }) + '\n');
  if (pty) pty.destroy();
  return 0;
}
