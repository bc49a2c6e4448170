// Connects target devices (objects with answers/connect/writeByte/readByte/stop)
// to one of rp2040js's I2C controllers. An address nobody answers is NACKed, as
// the absent IMU is on the emulated board. Each byte takes its bus time (9 SCL
// periods from the controller's HCNT/LCNT), so the image's transfers last as on
// the board rather than completing in zero time.

const DEFAULT_BIT_NS = 2500; // 400 kHz, used until the controller is configured

export class I2CBus {
  constructor(devices = []) {
    this.devices = devices;
    this.active = null;
    this.addressed = {}; // 7-bit address -> {ack, nack}: who the image talked to
  }

  attach(rp2040, controller) {
    const i2c = rp2040.i2c[controller];
    const clock = rp2040.clock;
    const bitNs = () => {
      const cycles = (i2c.sclHighPeriod || 0) + (i2c.sclLowPeriod || 0);
      return cycles > 0 ? (cycles * 1e9) / rp2040.clkSys : DEFAULT_BIT_NS;
    };
    // One pending completion at a time: the controller issues the next command
    // only after the previous one completed.
    let pending = null;
    const alarm = clock.createAlarm(() => {
      const fn = pending;
      pending = null;
      if (fn) fn();
    });
    const later = (bits, fn) => {
      pending = fn;
      alarm.schedule(bits * bitNs());
    };
    i2c.onStart = () => later(1, () => i2c.completeStart());
    i2c.onConnect = (address, mode) => {
      const read = mode === 1;
      const dev = this.devices.find((d) => d.answers(address)) || null;
      this.active = dev;
      const ack = dev ? dev.connect(address, read) : false;
      const key = `0x${address.toString(16).padStart(2, '0')}`;
      const seen = (this.addressed[key] ||= { ack: 0, nack: 0 });
      seen[ack ? 'ack' : 'nack']++;
      later(9, () => i2c.completeConnect(ack));
    };
    i2c.onWriteByte = (value) => {
      const ack = this.active ? this.active.writeByte(value) : false;
      later(9, () => i2c.completeWrite(ack));
    };
    i2c.onReadByte = () => {
      const value = this.active ? this.active.readByte() : 0xff;
      later(9, () => i2c.completeRead(value));
    };
    i2c.onStop = () => {
      if (this.active) this.active.stop();
      this.active = null;
      later(1, () => i2c.completeStop());
    };
  }
}
