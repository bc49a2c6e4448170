// Serve mode: the board runs paced to real time (never ahead of the wall clock:
// it sleeps when ahead, and otherwise runs as fast as it can), CDC1 is bridged
// to an open pseudo-terminal master fd, CDC0's console lines go to stderr.

import net from 'node:net';
import tty from 'node:tty';
import { setTimeout as sleep } from 'node:timers/promises';

const CHUNK_NS = 1_000_000; // board time run between two turns of the event loop
const MAX_QUEUED_OUT = 1 << 20; // bytes held for a pty nobody reads, then dropped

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
  log = (line) => process.stderr.write(line + '\n'), stop = { requested: false } }) {
  const pty = ptyFd != null ? openPty(ptyFd, log) : null;
  let dropped = 0;
  if (pty) {
    pty.on('data', (d) => board.writeCdc(1, d));
    // EIO once the other side closed the slave: the bridge is over, the board goes on.
    pty.on('error', (e) => log(`[emulator] pty: ${e.code || e.message}`));
  }
  board.onFrames = (bytes) => {
    if (!pty || pty.destroyed) return;
    if (pty.writableLength > MAX_QUEUED_OUT) { dropped += bytes.length; return; }
    pty.write(Buffer.from(bytes));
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
    board.runUntilNs(board.nowNs + CHUNK_NS);
    const wallNs = Number(process.hrtime.bigint() - wallStart);
    const aheadNs = board.nowNs - boardStartNs - wallNs;
    if (aheadNs > 1_000_000) await sleep(aheadNs / 1e6);
    else await new Promise((r) => setImmediate(r));
  }
  if (dropped) log(`[emulator] ${dropped} bytes of CDC1 dropped: nobody read the pty`);
  if (pty) pty.destroy();
  return 0;
}
