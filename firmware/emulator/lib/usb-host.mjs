// A small USB host on rp2040js's device-mode controller model (rp2040.usbCtrl).
// Control transfers go one stage at a time: SETUP, then the data stage, then the
// status stage, and only once that completed is the next SETUP sent, after a
// gap (real hosts schedule transfers in later frames). It enumerates the device,
// configures both CDC-ACM functions (line coding and DTR|RTS on each comm
// interface), then moves bulk data: what the device sends on an IN endpoint is
// handed to onData(endpoint, bytes); bytes queued with write(endpoint, bytes)
// go out in packets of at most 64 bytes whenever the device arms that OUT
// endpoint.

import { createSetupPacket } from 'rp2040js';
import {
  DESC_CONFIGURATION, DESC_DEVICE, DESC_STRING,
  parseConfiguration, parseDeviceDescriptor, parseLangIds, parseString,
} from './descriptors.mjs';

const EP0_PACKET = 64;
const BULK_PACKET = 64;
const REQ_GET_DESCRIPTOR = 6;
const REQ_SET_ADDRESS = 5;
const REQ_SET_CONFIGURATION = 9;
const CDC_SET_LINE_CODING = 0x20;
const CDC_SET_CONTROL_LINE_STATE = 0x22;
const CDC_DTR = 1;
const CDC_RTS = 2;
const CLASS_COMM = 2;
const SUBCLASS_ACM = 2;
const LANG_EN_US = 0x0409;
const DEVICE_ADDRESS = 1;
const GAP_NS = 200_000; // between two control transfers
const STAGE_TIMEOUT_NS = 200_000_000; // a stage the device never answers

const IN = 1;
const OUT = 0;
const STANDARD = 0;
const CLASS = 1;
const TO_DEVICE = 0;
const TO_INTERFACE = 1;

function setup(direction, type, recipient, bRequest, wValue, wIndex, wLength) {
  return createSetupPacket({ dataDirection: direction, type, recipient, bRequest, wValue, wIndex, wLength });
}

export function lineCoding(baud = 115200) {
  // dwDTERate, bCharFormat 0 (1 stop bit), bParityType 0 (none), bDataBits 8
  return Uint8Array.of(baud & 0xff, (baud >> 8) & 0xff, (baud >> 16) & 0xff, (baud >>> 24) & 0xff, 0, 0, 8);
}

export class UsbHost {
  constructor({ onData = () => {}, onEnumerated = () => {}, onError = () => {} } = {}) {
    this.onData = onData;
    this.onEnumerated = onEnumerated;
    this.onError = onError;
    this.txQueues = new Map(); // OUT endpoint number -> array of bytes waiting
    this.reset();
  }

  reset() {
    this.enumerated = false;
    this.descriptors = null;
    this.transfers = [];
    this.current = null;
    this.ep0OutArmed = false;
    this.outArmed = new Map(); // OUT endpoint -> size the device armed
    this.errors = [];
    this.raw = {};
  }

  attach(rp2040) {
    this.rp2040 = rp2040;
    const usb = rp2040.usbCtrl;
    this.usb = usb;
    this.reset();
    const clock = rp2040.clock;
    this.gapAlarm = clock.createAlarm(() => this.startNext());
    this.timeoutAlarm = clock.createAlarm(() =>
      this.fail(`stage ${this.current?.stage} of ${this.current?.name} timed out`));
    usb.onUSBEnabled = () => usb.resetDevice();
    usb.onResetReceived = () => this.beginEnumeration();
    usb.onEndpointWrite = (ep, buffer) => this.onInPacket(ep, buffer);
    usb.onEndpointRead = (ep, size) => this.onOutArmed(ep, size);
  }

  write(endpoint, bytes) {
    const q = this.txQueues.get(endpoint) || [];
    for (const b of bytes) q.push(b & 0xff);
    this.txQueues.set(endpoint, q);
    if (this.enumerated) this.pumpOut(endpoint);
  }

  pending(endpoint) {
    return (this.txQueues.get(endpoint) || []).length;
  }

  // --- control transfers -------------------------------------------------

  control(name, packet, { dataOut = null, onDone = () => {} } = {}) {
    this.transfers.push({ name, packet, dataOut, onDone });
  }

  beginEnumeration() {
    this.reset();
    const getDesc = (type, index, length, langId = 0) =>
      setup(IN, STANDARD, TO_DEVICE, REQ_GET_DESCRIPTOR, (type << 8) | index, langId, length);
    this.control('GET_DESCRIPTOR device (64)', getDesc(DESC_DEVICE, 0, 64));
    this.control('SET_ADDRESS', setup(OUT, STANDARD, TO_DEVICE, REQ_SET_ADDRESS, DEVICE_ADDRESS, 0, 0));
    this.control('GET_DESCRIPTOR device', getDesc(DESC_DEVICE, 0, 18), {
      onDone: (d) => { this.raw.device = d; },
    });
    this.control('GET_DESCRIPTOR configuration (9)', getDesc(DESC_CONFIGURATION, 0, 9), {
      onDone: (d) => {
        const total = d[2] | (d[3] << 8);
        this.transfers.unshift({
          name: 'GET_DESCRIPTOR configuration (full)',
          packet: getDesc(DESC_CONFIGURATION, 0, total),
          onDone: (full) => { this.raw.configuration = full; this.queueAfterConfiguration(getDesc); },
        });
      },
    });
    this.gapAlarm.schedule(GAP_NS);
  }

  queueAfterConfiguration(getDesc) {
    const device = parseDeviceDescriptor(this.raw.device);
    const config = parseConfiguration(this.raw.configuration);
    this.raw.strings = {};
    const indices = new Set([device.iManufacturer, device.iProduct, device.iSerialNumber, config.iConfiguration]);
    for (const f of config.associations) indices.add(f.iFunction);
    for (const i of config.interfaces) indices.add(i.iInterface);
    indices.delete(0);
    const later = [];
    later.push({
      name: 'GET_DESCRIPTOR string 0', packet: getDesc(DESC_STRING, 0, 255),
      onDone: (d) => { this.raw.langIds = d; },
    });
    for (const index of [...indices].sort((a, b) => a - b)) {
      later.push({
        name: `GET_DESCRIPTOR string ${index}`, packet: getDesc(DESC_STRING, index, 255, LANG_EN_US),
        onDone: (d) => { this.raw.strings[index] = d; },
      });
    }
    later.push({
      name: 'SET_CONFIGURATION 1',
      packet: setup(OUT, STANDARD, TO_DEVICE, REQ_SET_CONFIGURATION, config.bConfigurationValue, 0, 0),
    });
    for (const i of config.interfaces) {
      if (i.bInterfaceClass !== CLASS_COMM || i.bInterfaceSubClass !== SUBCLASS_ACM) continue;
      const n = i.bInterfaceNumber;
      const coding = lineCoding();
      later.push({
        name: `SET_LINE_CODING interface ${n}`,
        packet: setup(OUT, CLASS, TO_INTERFACE, CDC_SET_LINE_CODING, 0, n, coding.length),
        dataOut: coding,
      });
      later.push({
        name: `SET_CONTROL_LINE_STATE interface ${n}`,
        packet: setup(OUT, CLASS, TO_INTERFACE, CDC_SET_CONTROL_LINE_STATE, CDC_DTR | CDC_RTS, n, 0),
      });
    }
    later.push({ name: 'enumerated', packet: null, onDone: () => this.finishEnumeration() });
    this.transfers.unshift(...later.map((t) => ({ onDone: () => {}, dataOut: null, ...t })));
  }

  finishEnumeration() {
    const device = parseDeviceDescriptor(this.raw.device);
    const configuration = parseConfiguration(this.raw.configuration);
    const strings = {};
    for (const [i, d] of Object.entries(this.raw.strings)) strings[i] = parseString(d);
    this.descriptors = {
      device,
      configuration,
      langIds: this.raw.langIds ? parseLangIds(this.raw.langIds) : [],
      strings,
      raw: {
        device: Array.from(this.raw.device),
        configuration: Array.from(this.raw.configuration),
      },
    };
    this.enumerated = true;
    this.onEnumerated(this.descriptors);
    for (const ep of this.txQueues.keys()) this.pumpOut(ep);
  }

  startNext() {
    if (this.current) return;
    const t = this.transfers.shift();
    if (!t) return;
    if (!t.packet) { t.onDone(); this.startNext(); return; }
    const p = t.packet;
    const direction = p[0] >> 7;
    const wLength = p[6] | (p[7] << 8);
    this.current = { ...t, direction, wLength, received: [], sentOut: 0 };
    this.setStage('setup');
    this.usb.sendSetupPacket(p);
    if (direction === IN && wLength > 0) this.setStage('data-in');
    else if (wLength > 0) { this.setStage('data-out'); this.tryControlOut(); }
    else this.setStage('status-in');
  }

  setStage(stage) {
    this.current.stage = stage;
    this.timeoutAlarm.schedule(STAGE_TIMEOUT_NS);
  }

  complete() {
    const t = this.current;
    this.current = null;
    this.timeoutAlarm.cancel();
    try {
      t.onDone(Uint8Array.from(t.received));
    } catch (e) {
      this.fail(`${t.name}: ${e.message}`);
      return;
    }
    this.gapAlarm.schedule(GAP_NS);
  }

  fail(message) {
    this.errors.push(message);
    this.current = null;
    this.transfers = [];
    this.onError(message);
  }

  onInPacket(ep, buffer) {
    if (ep !== 0) {
      this.onData(ep, buffer);
      return;
    }
    const t = this.current;
    if (!t) return; // an IN packet nobody asked for: ignore, like a host would NAK
    if (t.stage === 'data-in') {
      for (const b of buffer) t.received.push(b);
      if (buffer.length < EP0_PACKET || t.received.length >= t.wLength) {
        t.received.length = Math.min(t.received.length, t.wLength);
        this.setStage('status-out');
        this.tryStatusOut();
      }
    } else if (t.stage === 'status-in') {
      if (buffer.length === 0) this.complete();
      else this.fail(`${t.name}: ${buffer.length}-byte packet in the status stage`);
    }
  }

  onOutArmed(ep, size) {
    if (ep === 0) {
      this.ep0OutArmed = true;
      const t = this.current;
      if (t && t.stage === 'status-out') this.tryStatusOut();
      else if (t && t.stage === 'data-out') this.tryControlOut();
      return;
    }
    this.outArmed.set(ep, size);
    if (this.enumerated) this.pumpOut(ep);
  }

  tryStatusOut() {
    if (!this.ep0OutArmed) return;
    this.ep0OutArmed = false;
    this.usb.endpointReadDone(0, new Uint8Array(0));
    // The zero-length packet reaches the device's buffer after the controller's
    // read delay; the transfer is complete then, and the gap follows.
    this.complete();
  }

  tryControlOut() {
    const t = this.current;
    if (!this.ep0OutArmed) return;
    this.ep0OutArmed = false;
    const chunk = t.dataOut.subarray(t.sentOut, t.sentOut + EP0_PACKET);
    t.sentOut += chunk.length;
    this.usb.endpointReadDone(0, Uint8Array.from(chunk));
    if (t.sentOut >= t.dataOut.length) this.setStage('status-in');
  }

  pumpOut(ep) {
    const size = this.outArmed.get(ep);
    const q = this.txQueues.get(ep);
    if (!size || !q || q.length === 0) return;
    const n = Math.min(size, BULK_PACKET, q.length);
    const chunk = Uint8Array.from(q.splice(0, n));
    this.outArmed.delete(ep);
    this.usb.endpointReadDone(ep, chunk);
  }
}
