// A logger for rp2040js that keeps what the chip model complains about (reads of
// unimplemented registers, unknown instructions) instead of printing it all:
// each distinct message is counted, the first few are passed on.

export class ChipLogger {
  constructor({ sink = null, maxDistinct = 200, debug = false } = {}) {
    this.sink = sink;
    this.maxDistinct = maxDistinct;
    this.counts = new Map();
    this.debugEnabled = debug;
  }

  record(level, component, message) {
    const key = `${level} [${component}] ${message}`;
    const n = this.counts.get(key);
    if (n !== undefined) {
      this.counts.set(key, n + 1);
      return;
    }
    if (this.counts.size >= this.maxDistinct) return;
    this.counts.set(key, 1);
    if (this.sink) this.sink(key);
  }

  debug(component, message) { if (this.debugEnabled) this.record('debug', component, message); }
  info(component, message) { if (this.debugEnabled) this.record('info', component, message); }
  warn(component, message) { this.record('warn', component, message); }
  error(component, message) { this.record('error', component, message); }

  summary() {
    return [...this.counts.entries()].map(([message, count]) => ({ message, count }));
  }
}
